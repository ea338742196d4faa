//! Clip events on a repeating clip timeline (used by blend-space states, whose
//! clips loop on a shared phase rather than through a montage).

use crate::clip::Clip;
use crate::events::{EventBuffer, EventKind, FiredEvent};
use crate::math::MathBackend;

/// Fires the events of `clip` crossed when its unbounded, repeating playhead
/// moves from `p0` to `p1` seconds: `(p0, p1]` forward, `[p1, p0)` reverse,
/// once per lap crossed (at most [`super::timeline::MAX_EVENT_LAPS`] laps).
pub(crate) fn fire_clip_events_repeating<M: MathBackend>(clip: &Clip<M>, p0: f64, p1: f64, out: &mut EventBuffer) {
    let d = clip.duration_seconds() as f64;
    if d <= 0.0 || p0 == p1 || clip.events().is_empty() {
        return;
    }
    let (k0, k1) = ((p0 / d).floor() as i64, (p1 / d).floor() as i64);
    let fire = |e: &crate::clip::ClipEvent, out: &mut EventBuffer| out.push(FiredEvent::new(EventKind::Clip(e.name.clone()), e.time_seconds, 0));
    if p1 > p0 {
        for k in k0.max(k1.saturating_sub(super::timeline::MAX_EVENT_LAPS))..=k1 {
            for e in clip.events() {
                let u = k as f64 * d + e.time_seconds as f64;
                if u > p0 && u <= p1 {
                    fire(e, out);
                }
            }
        }
    } else {
        for k in (k1.max(k0.saturating_sub(super::timeline::MAX_EVENT_LAPS))..=k0).rev() {
            for e in clip.events().iter().rev() {
                let u = k as f64 * d + e.time_seconds as f64;
                if u < p0 && u >= p1 {
                    fire(e, out);
                }
            }
        }
    }
}

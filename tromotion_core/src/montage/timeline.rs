//! Mapping the unbounded playhead onto the montage: local time, root motion
//! and event crossings for each loop mode.

use super::{BoundSection, Montage};
use crate::clip::Clip;
use crate::events::{EventBuffer, EventKind, FiredEvent};
use crate::math::MathBackend;
use crate::root_motion::{sample_joint, RootMotion};
use crate::sampling::LoopMode;
use crate::skeleton::Skeleton;

/// At most this many loop laps are scanned for events in one update; a bigger
/// step (thousands of loops in one frame) fires the events of the last laps.
pub(crate) const MAX_EVENT_LAPS: i64 = 4096;

impl<M: MathBackend> Montage<M> {
    /// Montage-local time (`0..=duration`) of the unbounded playhead `p`.
    pub(crate) fn local_time(&self, p: f64) -> f64 {
        let d = self.duration;
        if d <= 0.0 {
            return 0.0;
        }
        match self.loop_mode {
            LoopMode::Once => p.clamp(0.0, d),
            LoopMode::Repeat => {
                let t = p - d * (p / d).floor();
                if t >= d || t < 0.0 { 0.0 } else { t }
            }
            LoopMode::PingPong => {
                let u = p - 2.0 * d * (p / (2.0 * d)).floor();
                (if u <= d { u } else { 2.0 * d - u }).clamp(0.0, d)
            }
        }
    }

    /// The section and clip time at montage-local time `m`.
    pub(crate) fn section_at(&self, m: f64) -> (usize, f32) {
        let i = self.sections.partition_point(|s| s.timeline_start <= m).saturating_sub(1);
        let s: &BoundSection<M> = &self.sections[i];
        let clip_time = (s.start as f64 + (m - s.timeline_start)) as f32;
        (i, clip_time.clamp(s.start, s.end))
    }

    /// Root motion from the montage start to montage-local time `m`.
    fn motion_local(&self, skeleton: &Skeleton<M>, clips: &[Clip<M>], m: f64) -> RootMotion<M> {
        let Some(joint) = self.root_joint else { return RootMotion::identity() };
        let (i, clip_time) = self.section_at(m);
        let s = &self.sections[i];
        let now = self.root_frame.motion_of(&sample_joint(skeleton, &clips[s.clip], joint, clip_time));
        s.offset.then(&s.start_motion.delta_to(&now))
    }

    /// Root motion at the unbounded playhead `p`, as whole laps completed (repeat
    /// only) and the motion within the current lap. Keeping the lap count apart
    /// keeps the numbers small however long a character has been walking, so
    /// deltas between two playheads lose no precision.
    pub(crate) fn motion_at(&self, skeleton: &Skeleton<M>, clips: &[Clip<M>], p: f64) -> (i64, RootMotion<M>) {
        let d = self.duration;
        let laps = match self.loop_mode {
            LoopMode::Repeat if d > 0.0 => (p / d).floor() as i64,
            _ => 0,
        };
        (laps, self.motion_local(skeleton, clips, self.local_time(p)))
    }

    /// The root motion from `a` to `b` (values of [`Montage::motion_at`]),
    /// across any number of wraps and in either direction.
    pub(crate) fn motion_between(&self, a: &(i64, RootMotion<M>), b: &(i64, RootMotion<M>)) -> RootMotion<M> {
        // Saturating: lap indices saturate at i64::MIN/MAX for huge playheads.
        a.1.inverse().then(&self.lap.repeated(b.0.saturating_sub(a.0))).then(&b.1)
    }

    /// Fires the clip events and built-in loop events crossed when the playhead
    /// moves from `p0` to `p1`: half-open `(p0, p1]` forward, `[p1, p0)` in
    /// reverse; `include_start` also includes `p0` itself (after play/seek).
    pub(crate) fn fire_crossed(&self, p0: f64, p1: f64, include_start: bool, out: &mut EventBuffer) {
        let d = self.duration;
        if p0 == p1 && !include_start {
            return;
        }
        let forward = p1 >= p0;
        let crossed = |u: f64| {
            if forward {
                (u > p0 || (include_start && u == p0)) && u <= p1
            } else {
                (u < p0 || (include_start && u == p0)) && u >= p1
            }
        };
        let fire = |u: f64, e: &super::TimelineEvent, out: &mut EventBuffer| {
            if crossed(u) {
                out.push(FiredEvent::new(EventKind::Clip(e.name.clone()), e.clip_time, e.section));
            }
        };
        // The clip time where playback goes on: a repeat wraps to the start
        // (to the end in reverse), a ping-pong turns at the end or the start.
        let looped = |u: f64, out: &mut EventBuffer| {
            if u != p0 && crossed(u) {
                let m = if self.loop_mode == LoopMode::Repeat && !forward { d } else { self.local_time(u) };
                let (section, clip_time) = self.section_at(m);
                out.push(FiredEvent::new(EventKind::Looped, clip_time, section as u16));
            }
        };
        match self.loop_mode {
            LoopMode::Once => {
                let (a, b) = (p0.clamp(0.0, d), p1.clamp(0.0, d));
                let inside = |u: f64| if forward { (u > a || (include_start && u == a)) && u <= b } else { (u < a || (include_start && u == a)) && u >= b };
                let mut each = |e: &super::TimelineEvent| {
                    if inside(e.time) {
                        out.push(FiredEvent::new(EventKind::Clip(e.name.clone()), e.clip_time, e.section));
                    }
                };
                if forward {
                    self.events.iter().for_each(&mut each);
                } else {
                    self.events.iter().rev().for_each(&mut each);
                }
            }
            _ if d <= 0.0 => {}
            LoopMode::Repeat => {
                // Lap k spans [kd, (k+1)d) forward but (kd, (k+1)d] in reverse, so
                // a reverse playhead exactly on a wrap belongs to the lap below.
                let lap = |p: f64| (if forward { (p / d).floor() } else { (p / d).ceil() - 1.0 }) as i64;
                let (k0, k1) = (lap(p0), lap(p1));
                if forward {
                    for k in k0.max(k1.saturating_sub(MAX_EVENT_LAPS))..=k1 {
                        looped(k as f64 * d, out);
                        for e in &self.events {
                            fire(k as f64 * d + e.time, e, out);
                        }
                    }
                } else {
                    for k in (k1.max(k0.saturating_sub(MAX_EVENT_LAPS))..=k0).rev() {
                        for e in self.events.iter().rev() {
                            fire(k as f64 * d + e.time, e, out);
                        }
                        looped(k as f64 * d, out);
                    }
                }
            }
            LoopMode::PingPong => {
                // Period 2d: the forward leg at 2kd + e, the backward leg at 2kd + 2d - e.
                let period = 2.0 * d;
                // An event at a turn (time 0 or d) is touched once there: the
                // forward leg fires it, the backward leg only the interior ones.
                let interior = |e: &super::TimelineEvent| e.time > 0.0 && e.time < d;
                let (k0, k1) = ((p0 / period).floor() as i64, (p1 / period).floor() as i64);
                // Forward order within period k: turn at base, forward leg (e
                // ascending), turn at base + d, backward leg (e descending).
                let leg = |k: i64, out: &mut EventBuffer, forward_order: bool| {
                    let base = k as f64 * period;
                    if forward_order {
                        looped(base, out);
                        for e in self.events.iter() {
                            fire(base + e.time, e, out);
                        }
                        looped(base + d, out);
                        for e in self.events.iter().rev().filter(|e| interior(e)) {
                            fire(base + period - e.time, e, out);
                        }
                    } else {
                        for e in self.events.iter().filter(|e| interior(e)) {
                            fire(base + period - e.time, e, out);
                        }
                        looped(base + d, out);
                        for e in self.events.iter().rev() {
                            fire(base + e.time, e, out);
                        }
                        looped(base, out);
                    }
                };
                if forward {
                    for k in k0.max(k1.saturating_sub(MAX_EVENT_LAPS))..=k1 {
                        leg(k, out, true);
                    }
                } else {
                    for k in (k1.max(k0.saturating_sub(MAX_EVENT_LAPS))..=k0).rev() {
                        leg(k, out, false);
                    }
                }
            }
        }
    }
}

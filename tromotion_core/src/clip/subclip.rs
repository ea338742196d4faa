//! Cutting clips into sub-clips by time or frame range (the thesis's "split one
//! clip into several", e.g. a walk, a turn and a run baked into one take).

use super::interpolate::{hermite_derivative, segment, Interpolation};
use super::{ClipError, ClipEvent, RawClip, RawFloatCurve, RawTrack};
use crate::math::MathBackend;

/// Cuts one track to `start..=end`, re-based so `start` becomes time 0.
fn cut_track<V: Copy, const N: usize>(
    track: &RawTrack<V>,
    start: f32,
    end: f32,
    sample: impl Fn(&[f32], &[V], f32) -> V,
    to_array: impl Fn(V) -> [f32; N],
    from_array: impl Fn([f32; N]) -> V,
) -> RawTrack<V> {
    let times = &track.times;
    let cubic = track.interpolation == Interpolation::CubicSpline;
    let mut out = RawTrack { joint: track.joint, interpolation: track.interpolation, times: Vec::new(), values: Vec::new() };
    // Tangent (units per second) of a cubic track at `t`; `at_end` picks the
    // in-tangent when `t` is exactly on a key.
    let tangent = |t: f32, at_end: bool| -> V {
        let mut cursor = 0;
        let s = segment(times, t, &mut cursor);
        let v = &track.values;
        if let Some(k) = times.iter().position(|&x| x == t) {
            return if at_end { v[3 * k] } else { v[3 * k + 2] };
        }
        if !s.inside {
            return from_array([0.0; N]);
        }
        let k = 3 * s.key;
        from_array(hermite_derivative(to_array(v[k + 1]), to_array(v[k + 2]), to_array(v[k + 4]), to_array(v[k + 3]), s.alpha, s.span))
    };
    let mut push = |time: f32, value: V, in_tangent: V, out_tangent: V| {
        out.times.push(time - start);
        if cubic {
            out.values.extend_from_slice(&[in_tangent, value, out_tangent]);
        } else {
            out.values.push(value);
        }
    };
    let first = sample(times, &track.values, start);
    let (a, b) = if cubic { (tangent(start, false), tangent(start, false)) } else { (first, first) };
    push(start, first, a, b);
    for (k, &t) in times.iter().enumerate() {
        if t > start && t < end {
            if cubic {
                let v = &track.values;
                push(t, v[3 * k + 1], v[3 * k], v[3 * k + 2]);
            } else {
                push(t, track.values[k], track.values[k], track.values[k]);
            }
        }
    }
    let last = sample(times, &track.values, end);
    let (a, b) = if cubic { (tangent(end, true), tangent(end, true)) } else { (last, last) };
    push(end, last, a, b);
    out
}

impl<M: MathBackend> RawClip<M> {
    /// The part of this clip between `start_seconds` and `end_seconds`, as a new
    /// clip starting at 0 and lasting `end - start`. Values at the cut points are
    /// sampled, so the sub-clip plays exactly like the original over the range
    /// (cubic splines get matching tangents at the cuts).
    pub fn subclip_by_time(&self, name: impl Into<String>, start_seconds: f32, end_seconds: f32) -> Result<RawClip<M>, ClipError> {
        let (start, end) = (start_seconds, end_seconds);
        let duration = self.duration_seconds;
        if !(start.is_finite() && end.is_finite() && start >= 0.0 && start < end && end <= duration) {
            return Err(ClipError::BadRange { clip: self.name.clone(), start, end, duration });
        }
        let v3 = |tr: &RawTrack<M::Vec3>| {
            cut_track(
                tr,
                start,
                end,
                |times, values, t| super::sample_vec3::<M>(tr.interpolation, times, values, t, &mut 0),
                M::vec3_to_array,
                |a: [f32; 3]| M::vec3(a[0], a[1], a[2]),
            )
        };
        let q = |tr: &RawTrack<M::Quat>| {
            cut_track(
                tr,
                start,
                end,
                |times, values, t| super::sample_quat::<M>(tr.interpolation, times, values, t, &mut 0),
                M::quat_to_array,
                |a: [f32; 4]| M::quat(a[0], a[1], a[2], a[3]),
            )
        };
        let curves = self
            .curves
            .iter()
            .map(|c| {
                let track = RawTrack { joint: 0, interpolation: c.interpolation, times: c.times.clone(), values: c.values.clone() };
                let cut = cut_track(
                    &track,
                    start,
                    end,
                    |times, values, t| super::extras::sample_scalar(c.interpolation, times, values, t),
                    |v: f32| [v],
                    |a: [f32; 1]| a[0],
                );
                RawFloatCurve { name: c.name.clone(), interpolation: c.interpolation, times: cut.times, values: cut.values }
            })
            .collect();
        let events = self
            .events
            .iter()
            .filter(|e| e.time_seconds >= start && e.time_seconds <= end)
            .map(|e| ClipEvent { time_seconds: e.time_seconds - start, name: e.name.clone() })
            .collect();
        Ok(RawClip {
            name: name.into(),
            duration_seconds: end - start,
            translations: self.translations.iter().map(v3).collect(),
            rotations: self.rotations.iter().map(q).collect(),
            scales: self.scales.iter().map(v3).collect(),
            events,
            curves,
            additive: self.additive,
            loop_mode: self.loop_mode,
        })
    }

    /// [`RawClip::subclip_by_time`] with the range given as frames
    /// `first_frame..=last_frame` at `frames_per_second` (frame `f` is at `f / fps` s).
    pub fn subclip_by_frames(&self, name: impl Into<String>, first_frame: u32, last_frame: u32, frames_per_second: f32) -> Result<RawClip<M>, ClipError> {
        if !(frames_per_second.is_finite() && frames_per_second > 0.0) {
            return Err(ClipError::BadFrameRate { fps: frames_per_second });
        }
        let start = first_frame as f32 / frames_per_second;
        // Clamp the last frame onto the clip end to absorb float rounding of
        // `frames / fps` (e.g. 30 frames at 30 fps for a 1.0 s clip).
        let mut end = last_frame as f32 / frames_per_second;
        if (end - self.duration_seconds).abs() <= 1e-5 * self.duration_seconds.max(1.0) {
            end = self.duration_seconds;
        }
        self.subclip_by_time(name, start, end)
    }
}

//! Key search and interpolation with glTF channel semantics, shared by runtime
//! clips and raw clips.

use crate::math::MathBackend;
use serde::{Deserialize, Serialize};

/// How values between two keys are computed (glTF `sampler.interpolation`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Interpolation {
    /// The value of the key at or before the time.
    Step,
    /// Component-wise lerp for vectors, shortest-arc slerp for rotations.
    Linear,
    /// Cubic Hermite spline; each key stores `[in_tangent, value, out_tangent]`,
    /// tangents in units per second (glTF `CUBICSPLINE`).
    CubicSpline,
}

impl Interpolation {
    /// Values stored per key: 3 for cubic splines, 1 otherwise.
    #[inline]
    pub fn values_per_key(self) -> usize {
        match self {
            Interpolation::CubicSpline => 3,
            _ => 1,
        }
    }
    /// The glTF spelling (`STEP`, `LINEAR`, `CUBICSPLINE`).
    pub fn gltf_name(self) -> &'static str {
        match self {
            Interpolation::Step => "STEP",
            Interpolation::Linear => "LINEAR",
            Interpolation::CubicSpline => "CUBICSPLINE",
        }
    }
}

/// Forward/backward steps tried from the cached cursor before falling back to
/// a binary search.
const MAX_LINEAR_STEPS: usize = 4;

/// Returns `k` with `times[k] <= t < times[k + 1]` (0 before the first key, the
/// last index at or after the last key), starting from and updating `cursor`.
///
/// Forward playback moves the cursor by at most a key or two per frame, so this
/// is O(1) on average; seeks and reverse play fall back to a binary search.
#[inline(always)]
pub(crate) fn find_key(times: &[f32], t: f32, cursor: &mut u32) -> usize {
    let n = times.len();
    debug_assert!(n > 0);
    let mut k = (*cursor as usize).min(n - 1);
    if t >= times[k] {
        let mut steps = 0;
        while k + 1 < n && times[k + 1] <= t {
            k += 1;
            steps += 1;
            if steps == MAX_LINEAR_STEPS {
                k += times[k..].partition_point(|&x| x <= t).saturating_sub(1);
                break;
            }
        }
    } else {
        let mut steps = 0;
        while k > 0 && times[k] > t {
            k -= 1;
            steps += 1;
            if steps == MAX_LINEAR_STEPS && times[k] > t {
                k = times[..=k].partition_point(|&x| x <= t).saturating_sub(1);
                break;
            }
        }
    }
    *cursor = k as u32;
    k
}

/// Where `t` falls on a track: the key before it and the normalised position
/// towards the next key (`alpha = 0` when `t` is outside the key range).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Segment {
    pub key: usize,
    pub alpha: f32,
    /// Seconds between `key` and `key + 1` (0 outside the key range).
    pub span: f32,
    /// True when there is a next key to interpolate towards.
    pub inside: bool,
}

#[inline(always)]
pub(crate) fn segment(times: &[f32], t: f32, cursor: &mut u32) -> Segment {
    let k = find_key(times, t, cursor);
    if t <= times[0] || k + 1 >= times.len() {
        // Before the first key the first value holds; at/after the last, the last.
        let key = if t <= times[0] { 0 } else { k };
        return Segment { key, alpha: 0.0, span: 0.0, inside: false };
    }
    let span = times[k + 1] - times[k];
    Segment { key: k, alpha: (t - times[k]) / span, span, inside: true }
}

/// Hermite basis applied component-wise (glTF spec, Appendix C).
#[inline]
pub(crate) fn hermite<const N: usize>(v0: [f32; N], b0: [f32; N], v1: [f32; N], a1: [f32; N], t: f32, span: f32) -> [f32; N] {
    let t2 = t * t;
    let t3 = t2 * t;
    let h00 = 2.0 * t3 - 3.0 * t2 + 1.0;
    let h10 = (t3 - 2.0 * t2 + t) * span;
    let h01 = -2.0 * t3 + 3.0 * t2;
    let h11 = (t3 - t2) * span;
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = h00 * v0[i] + h10 * b0[i] + h01 * v1[i] + h11 * a1[i];
    }
    out
}

/// Derivative (per second) of the Hermite segment at `t`.
pub(crate) fn hermite_derivative<const N: usize>(v0: [f32; N], b0: [f32; N], v1: [f32; N], a1: [f32; N], t: f32, span: f32) -> [f32; N] {
    let t2 = t * t;
    let d00 = (6.0 * t2 - 6.0 * t) / span;
    let d10 = 3.0 * t2 - 4.0 * t + 1.0;
    let d01 = (-6.0 * t2 + 6.0 * t) / span;
    let d11 = 3.0 * t2 - 2.0 * t;
    let mut out = [0.0; N];
    for i in 0..N {
        out[i] = d00 * v0[i] + d10 * b0[i] + d01 * v1[i] + d11 * a1[i];
    }
    out
}

/// Samples a vector track (translation or scale).
#[inline]
pub(crate) fn sample_vec3<M: MathBackend>(interpolation: Interpolation, times: &[f32], values: &[M::Vec3], t: f32, cursor: &mut u32) -> M::Vec3 {
    vec3_in_segment::<M>(interpolation, values, segment(times, t, cursor))
}

/// A vector track's value in a [`Segment`] of its key times.
#[inline(always)]
pub(crate) fn vec3_in_segment<M: MathBackend>(interpolation: Interpolation, values: &[M::Vec3], s: Segment) -> M::Vec3 {
    match interpolation {
        Interpolation::Step => values[s.key],
        Interpolation::Linear => {
            if s.inside {
                M::vec3_lerp(values[s.key], values[s.key + 1], s.alpha)
            } else {
                values[s.key]
            }
        }
        Interpolation::CubicSpline => {
            if s.inside {
                let k = 3 * s.key;
                let r = hermite(
                    M::vec3_to_array(values[k + 1]),
                    M::vec3_to_array(values[k + 2]),
                    M::vec3_to_array(values[k + 4]),
                    M::vec3_to_array(values[k + 3]),
                    s.alpha,
                    s.span,
                );
                M::vec3(r[0], r[1], r[2])
            } else {
                values[3 * s.key + 1]
            }
        }
    }
}

/// Samples a rotation track.
#[inline]
pub(crate) fn sample_quat<M: MathBackend>(interpolation: Interpolation, times: &[f32], values: &[M::Quat], t: f32, cursor: &mut u32) -> M::Quat {
    quat_in_segment::<M>(interpolation, values, segment(times, t, cursor))
}

/// A rotation track's value in a [`Segment`] of its key times.
#[inline(always)]
pub(crate) fn quat_in_segment<M: MathBackend>(interpolation: Interpolation, values: &[M::Quat], s: Segment) -> M::Quat {
    match interpolation {
        Interpolation::Step => values[s.key],
        Interpolation::Linear => {
            // Exactly on a key the key is returned as stored (as glTF viewers do).
            if s.inside && s.alpha > 0.0 {
                M::quat_slerp(values[s.key], values[s.key + 1], s.alpha)
            } else {
                values[s.key]
            }
        }
        Interpolation::CubicSpline => {
            if s.inside {
                let k = 3 * s.key;
                let r = hermite(
                    M::quat_to_array(values[k + 1]),
                    M::quat_to_array(values[k + 2]),
                    M::quat_to_array(values[k + 4]),
                    M::quat_to_array(values[k + 3]),
                    s.alpha,
                    s.span,
                );
                M::quat_normalize(M::quat(r[0], r[1], r[2], r[3]))
            } else {
                values[3 * s.key + 1]
            }
        }
    }
}

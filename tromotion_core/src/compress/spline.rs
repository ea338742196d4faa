//! Cubic-spline tracks of a compressed clip: the source's own Hermite keys.
//!
//! A glTF `CUBICSPLINE` track stores, per key, an in-tangent, a value and an
//! out-tangent. Linear frames follow such a track only at a high rate (the
//! demo's Jump, whose hips accelerate at 50 m/s², needed 320 Hz frames for
//! 0.01 cm: 6× the source's bytes). Hand-keyed cubic tracks have few keys, so
//! the compressor can instead keep them as they are ([`Splines`]): `f32` keys
//! with time arrays shared between tracks keyed at the same times, sampled by
//! the exact sampler's own Hermite evaluation (bit-identical to
//! [`crate::SamplingJob`], so they add no error). The compressor tries both
//! forms on a clip with cubic tracks and keeps the smaller that meets the
//! bound (densely keyed cubic tracks usually end up as frames).

use crate::clip::{hermite, segment, Clip, Interpolation, TrackProperty};
use crate::math::MathBackend;

/// One cubic-spline track: its keys' place in [`Splines`]' shared arrays.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct SplineTrack {
    pub joint: u16,
    pub property: TrackProperty,
    /// First key time in [`Splines::times`].
    pub first_time: u32,
    /// Keys (at least one).
    pub key_count: u32,
    /// First value in [`Splines::values`]: per key `[in_tangent, value,
    /// out_tangent]`, each [`components`] floats.
    pub first_value: u32,
}

/// Floats per value of a track of `property`: 4 for rotations (`x, y, z,
/// w`), 3 otherwise.
#[inline(always)]
pub(crate) fn components(property: TrackProperty) -> usize {
    if property == TrackProperty::Rotation {
        4
    } else {
        3
    }
}

/// A compressed clip's cubic-spline tracks (none for most clips).
#[derive(Clone, Debug, Default, PartialEq)]
pub(crate) struct Splines {
    pub tracks: Box<[SplineTrack]>,
    /// Key times of every track, each distinct array once.
    pub times: Box<[f32]>,
    pub values: Box<[f32]>,
}

impl Splines {
    /// Every `CUBICSPLINE` track of `clip`, keys copied as they are.
    pub(crate) fn from_clip<M: MathBackend>(clip: &Clip<M>) -> Self {
        let mut tracks = Vec::new();
        let mut times: Vec<f32> = Vec::new();
        let mut values = Vec::new();
        let headers = clip
            .rotations
            .iter()
            .map(|h| (h, TrackProperty::Rotation))
            .chain(clip.translations.iter().map(|h| (h, TrackProperty::Translation)))
            .chain(clip.scales.iter().map(|h| (h, TrackProperty::Scale)));
        for (h, property) in headers.filter(|(h, _)| h.interpolation == Interpolation::CubicSpline) {
            let own = h.times(&clip.times);
            let shared = tracks.iter().find(|t: &&SplineTrack| t.key_count as usize == own.len() && times[t.first_time as usize..][..own.len()] == *own);
            let first_time = match shared {
                Some(t) => t.first_time,
                None => {
                    times.extend_from_slice(own);
                    (times.len() - own.len()) as u32
                }
            };
            let first_value = values.len() as u32;
            if property == TrackProperty::Rotation {
                values.extend(h.values(&clip.quat_values).iter().flat_map(|&q| M::quat_to_array(q)));
            } else {
                values.extend(h.values(&clip.vec3_values).iter().flat_map(|&v| M::vec3_to_array(v)));
            }
            tracks.push(SplineTrack { joint: h.joint, property, first_time, key_count: own.len() as u32, first_value });
        }
        Self { tracks: tracks.into(), times: times.into(), values: values.into() }
    }

    /// Heap bytes of the three tables.
    pub(crate) fn heap_bytes(&self) -> usize {
        use core::mem::size_of;
        self.tracks.len() * size_of::<SplineTrack>() + (self.times.len() + self.values.len()) * size_of::<f32>()
    }

    /// Track `track`'s value at clip time `t` (`x, y, z, w`; `w` unused for
    /// vectors), evaluated exactly as [`crate::SamplingJob`] evaluates a
    /// `CUBICSPLINE` track (the first key's value before it, the last
    /// key's after it, unit rotations between keys). The identity (zeros,
    /// `w = 1`) for a track whose keys are not in the tables, which
    /// [`Splines::check`] rules out.
    #[inline]
    pub(crate) fn value<M: MathBackend>(&self, track: &SplineTrack, t: f32) -> [f32; 4] {
        let n = components(track.property);
        let key_count = track.key_count as usize;
        let times = self.times.get(track.first_time as usize..).and_then(|s| s.get(..key_count));
        let values = self.values.get(track.first_value as usize..).and_then(|s| s.get(..key_count * 3 * n));
        let (Some(times), Some(values)) = (times, values) else { return [0.0, 0.0, 0.0, 1.0] };
        if times.is_empty() {
            return [0.0, 0.0, 0.0, 1.0];
        }
        let s = segment(times, t, &mut 0);
        let at = |i: usize| -> [f32; 4] {
            let mut v = [0.0; 4];
            v[..n].copy_from_slice(&values[i * n..(i + 1) * n]);
            v
        };
        if !s.inside {
            return at(3 * s.key + 1);
        }
        let k = 3 * s.key;
        if track.property == TrackProperty::Rotation {
            let r = hermite(at(k + 1), at(k + 2), at(k + 4), at(k + 3), s.alpha, s.span);
            M::quat_to_array(M::quat_normalize(M::quat(r[0], r[1], r[2], r[3])))
        } else {
            let [x, y, z, _] = at(k + 1);
            let [bx, by, bz, _] = at(k + 2);
            let [nx, ny, nz, _] = at(k + 4);
            let [ax, ay, az, _] = at(k + 3);
            let r = hermite([x, y, z], [bx, by, bz], [nx, ny, nz], [ax, ay, az], s.alpha, s.span);
            [r[0], r[1], r[2], 0.0]
        }
    }

    /// The rules [`Splines::value`] relies on, for a clip of `joints` joints
    /// and `duration_seconds`: every track's keys inside the tables, at
    /// least one key, key times finite, in `0..=duration_seconds` and
    /// strictly increasing, values finite.
    pub(crate) fn check(&self, joints: usize, duration_seconds: f32) -> Result<(), String> {
        if let Some(v) = self.values.iter().find(|v| !v.is_finite()) {
            return Err(format!("a spline value ({v}) is not finite"));
        }
        for (k, t) in self.tracks.iter().enumerate() {
            if t.joint as usize >= joints {
                return Err(format!("spline track {k} on joint {} of {joints}", t.joint));
            }
            let key_count = t.key_count as usize;
            if key_count == 0 {
                return Err(format!("spline track {k} has no keys"));
            }
            let times = self.times.get(t.first_time as usize..).and_then(|s| s.get(..key_count));
            let Some(times) = times else {
                return Err(format!("spline track {k}: keys {}..+{key_count} pass the {} key times", t.first_time, self.times.len()));
            };
            if let Some(i) = times.iter().position(|&x| !(x.is_finite() && (0.0..=duration_seconds).contains(&x))) {
                return Err(format!("spline track {k}: key time {} is outside 0..={duration_seconds} s", times[i]));
            }
            if let Some(i) = times.windows(2).position(|w| w[1] <= w[0]) {
                return Err(format!("spline track {k}: key time {} s does not follow {} s", times[i + 1], times[i]));
            }
            let needed = key_count.checked_mul(3 * components(t.property));
            if needed.and_then(|n| self.values.get(t.first_value as usize..).and_then(|s| s.get(..n))).is_none() {
                return Err(format!("spline track {k}: its {key_count} keys pass the {} spline values", self.values.len()));
            }
        }
        Ok(())
    }
}

//! Animation clips: data model, sampling helpers and the five demo clips.
//!
//! Clips are authored procedurally as functions of time that return poses
//! relative to the rest pose (see [`Skeleton::pose`]), then sampled at fixed
//! key times. Looping clips copy their first key into the last one so the
//! loop closes bit-exactly. Rotation keys are kept in one quaternion
//! hemisphere so linear interpolation never takes the long way round.

mod jump;
mod locomotion;
mod upper;

use crate::math::{to_f32, Quat, Vec3};
use crate::skeleton::Skeleton;

/// glTF sampler interpolation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Interpolation {
    /// `LINEAR` (slerp for rotations).
    Linear,
    /// `STEP`.
    Step,
    /// `CUBICSPLINE` (outputs are `[in-tangent, value, out-tangent]` per key).
    CubicSpline,
}

/// Animated node property.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Path {
    /// Local translation (VEC3).
    Translation,
    /// Local rotation (VEC4 unit quaternion).
    Rotation,
    /// Local scale (VEC3).
    Scale,
}

impl Path {
    /// Number of float components per output element.
    pub fn components(self) -> usize {
        match self {
            Path::Rotation => 4,
            Path::Translation | Path::Scale => 3,
        }
    }
}

/// One animated property of one joint (a glTF channel + its sampler).
#[derive(Clone, Debug)]
pub struct Channel {
    /// Target joint index.
    pub joint: usize,
    /// Target property.
    pub path: Path,
    /// Sampler interpolation.
    pub interpolation: Interpolation,
    /// Key times in seconds, strictly increasing from 0.
    pub times: Vec<f32>,
    /// Flattened output values (`components` per element; three elements
    /// per key for cubic splines).
    pub values: Vec<f32>,
}

/// A named animation clip.
#[derive(Clone, Debug)]
pub struct Clip {
    /// Animation name.
    pub name: &'static str,
    /// Channels, one per animated joint property.
    pub channels: Vec<Channel>,
}

impl Clip {
    /// Duration in seconds (the last key time over all channels).
    pub fn duration(&self) -> f32 {
        self.channels
            .iter()
            .filter_map(|c| c.times.last().copied())
            .fold(0.0, f32::max)
    }
}

/// Builds all clips, in file order: Idle, Walk, Run, Jump, Wave.
pub fn build(s: &Skeleton) -> Vec<Clip> {
    vec![
        upper::idle(s),
        locomotion::walk(s),
        locomotion::run(s),
        jump::jump(s),
        upper::wave(s),
    ]
}

/// `intervals + 1` evenly spaced key times from 0 to `duration` inclusive.
fn key_times(duration: f64, intervals: usize) -> Vec<f64> {
    (0..=intervals)
        .map(|i| duration * i as f64 / intervals as f64)
        .collect()
}

fn to_f32_times(times: &[f64]) -> Vec<f32> {
    let out: Vec<f32> = times.iter().map(|&t| t as f32).collect();
    assert_eq!(out[0], 0.0, "key times must start at 0");
    assert!(
        out.windows(2).all(|w| w[0] < w[1]),
        "key times must increase"
    );
    out
}

/// Flips quaternions into the hemisphere of their predecessor.
fn continuous(quats: &mut [Quat]) {
    for i in 1..quats.len() {
        if quats[i].dot(quats[i - 1]) < 0.0 {
            quats[i] = quats[i].negate();
        }
    }
}

/// Samples a rotation channel at `times`.
fn sample_rotation(
    joint: usize,
    interpolation: Interpolation,
    times: &[f64],
    looping: bool,
    f: impl Fn(f64) -> Quat,
) -> Channel {
    let mut quats: Vec<Quat> = times.iter().map(|&t| f(t).normalize()).collect();
    if looping {
        let last = quats.len() - 1;
        quats[last] = quats[0];
    }
    continuous(&mut quats);
    assert!(!looping || quats[0] == quats[quats.len() - 1]);
    Channel {
        joint,
        path: Path::Rotation,
        interpolation,
        times: to_f32_times(times),
        values: quats.iter().flat_map(|q| q.to_f32()).collect(),
    }
}

/// Samples a translation or scale channel at `times`.
fn sample_vec3(
    joint: usize,
    path: Path,
    times: &[f64],
    looping: bool,
    f: impl Fn(f64) -> Vec3,
) -> Channel {
    let mut vals: Vec<Vec3> = times.iter().map(|&t| f(t)).collect();
    if looping {
        let last = vals.len() - 1;
        vals[last] = vals[0];
    }
    Channel {
        joint,
        path,
        interpolation: Interpolation::Linear,
        times: to_f32_times(times),
        values: vals.iter().flat_map(|v| v.to_f32()).collect(),
    }
}

/// A cubic-spline VEC3 channel from key values and tangents (units per
/// second; the same tangent is used on both sides of a key).
fn cubic_vec3(
    joint: usize,
    path: Path,
    times: &[f64],
    values: &[Vec3],
    tangents: &[Vec3],
) -> Channel {
    assert_eq!(times.len(), values.len());
    assert_eq!(times.len(), tangents.len());
    let mut out = Vec::with_capacity(times.len() * 9);
    for (v, m) in values.iter().zip(tangents) {
        for e in [*m, *v, *m] {
            out.extend_from_slice(&e.to_f32());
        }
    }
    Channel {
        joint,
        path,
        interpolation: Interpolation::CubicSpline,
        times: to_f32_times(times),
        values: out,
    }
}

/// A cubic-spline rotation channel through `quats` with Catmull-Rom style
/// tangents (finite differences over non-uniform key spacing; zero at the
/// first and last key so the clip eases in and out). Runtimes normalise the
/// interpolated quaternion, as the glTF spec requires.
fn cubic_rotation(joint: usize, times: &[f64], quats: &[Quat]) -> Channel {
    assert_eq!(times.len(), quats.len());
    let mut q: Vec<Quat> = quats.iter().map(|q| q.normalize()).collect();
    continuous(&mut q);
    let n = q.len();
    let mut out = Vec::with_capacity(n * 12);
    for i in 0..n {
        let m = if i == 0 || i == n - 1 {
            Quat::new(0.0, 0.0, 0.0, 0.0)
        } else {
            let (a, b) = (q[i - 1], q[i + 1]);
            let dt = times[i + 1] - times[i - 1];
            Quat::new(
                (b.x - a.x) / dt,
                (b.y - a.y) / dt,
                (b.z - a.z) / dt,
                (b.w - a.w) / dt,
            )
        };
        let tangent = [m.x, m.y, m.z, m.w].map(to_f32);
        out.extend_from_slice(&tangent);
        out.extend_from_slice(&q[i].to_f32());
        out.extend_from_slice(&tangent);
    }
    Channel {
        joint,
        path: Path::Rotation,
        interpolation: Interpolation::CubicSpline,
        times: to_f32_times(times),
        values: out,
    }
}

/// Evaluates a cubic Hermite spline (glTF `CUBICSPLINE` semantics) on
/// scalars; used to keep sampled channels consistent with a spline channel.
fn hermite(times: &[f64], values: &[f64], tangents: &[f64], t: f64) -> f64 {
    let last = times.len() - 1;
    if t <= times[0] {
        return values[0];
    }
    if t >= times[last] {
        return values[last];
    }
    let k = times.windows(2).position(|w| t < w[1]).unwrap_or(last - 1);
    let dt = times[k + 1] - times[k];
    let s = (t - times[k]) / dt;
    let (s2, s3) = (s * s, s * s * s);
    (2.0 * s3 - 3.0 * s2 + 1.0) * values[k]
        + (s3 - 2.0 * s2 + s) * dt * tangents[k]
        + (-2.0 * s3 + 3.0 * s2) * values[k + 1]
        + (s3 - s2) * dt * tangents[k + 1]
}

/// World-space rotation axis that swings joint `j`'s rest bone direction
/// towards `target` (positive angles move the bone tip towards `target`).
fn towards(s: &Skeleton, j: usize, target: Vec3) -> Vec3 {
    let dir = s.rest_world_rot[j].rotate(Vec3::Y);
    dir.cross(target).normalize()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_hits_keys() {
        let t = [0.0, 0.5, 1.0];
        let v = [1.0, 3.0, 2.0];
        let m = [0.0, 1.0, 0.0];
        for i in 0..3 {
            assert!((hermite(&t, &v, &m, t[i]) - v[i]).abs() < 1e-12);
        }
    }
}

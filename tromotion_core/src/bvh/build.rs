//! A parsed BVH document as a [`Skeleton`] and a [`Clip`].

use super::error::BvhError;
use super::parse::{BvhChannel, Document};
use super::BvhOptions;
use crate::clip::{Interpolation, RawClip, RawTrack};
use crate::math::MathBackend;
use crate::skeleton::{RawSkeleton, Skeleton};
use crate::transform::JointTransform;
use crate::Clip;

/// A quaternion `(x, y, z, w)` in f64, for composing a joint's rotation channels.
type Q = [f64; 4];

fn mul(a: Q, b: Q) -> Q {
    [
        a[3] * b[0] + a[0] * b[3] + a[1] * b[2] - a[2] * b[1],
        a[3] * b[1] - a[0] * b[2] + a[1] * b[3] + a[2] * b[0],
        a[3] * b[2] + a[0] * b[1] - a[1] * b[0] + a[2] * b[3],
        a[3] * b[3] - a[0] * b[0] - a[1] * b[1] - a[2] * b[2],
    ]
}

fn rotate(q: Q, v: [f64; 3]) -> [f64; 3] {
    let p = mul(mul(q, [v[0], v[1], v[2], 0.0]), [-q[0], -q[1], -q[2], q[3]]);
    [p[0], p[1], p[2]]
}

/// One joint's local transform in one frame: `T(offset)`, then each channel
/// in file order (a position moves along the axes rotated so far, a rotation
/// turns about its axis), as BVH readers compose them.
pub(crate) fn local_transform(offset: [f64; 3], channels: &[BvhChannel], values: &[f32], scale: f64) -> ([f64; 3], Q) {
    let mut t = [offset[0] * scale, offset[1] * scale, offset[2] * scale];
    let mut q: Q = [0.0, 0.0, 0.0, 1.0];
    for (c, &v) in channels.iter().zip(values) {
        match *c {
            BvhChannel::Position(axis) => {
                let mut d = [0.0; 3];
                d[axis as usize] = v as f64 * scale;
                let d = rotate(q, d);
                for i in 0..3 {
                    t[i] += d[i];
                }
            }
            BvhChannel::Rotation(axis) => {
                let half = (v as f64).to_radians() * 0.5;
                let mut r = [0.0, 0.0, 0.0, half.cos()];
                r[axis as usize] = half.sin();
                q = mul(q, r);
            }
        }
    }
    (t, q)
}

pub(crate) fn build<M: MathBackend>(doc: &Document, file: &str, options: &BvhOptions) -> Result<(Skeleton<M>, Clip<M>, Vec<usize>), BvhError> {
    let scale = options.scale as f64;
    // Skeleton joints: every joint, end sites only when asked for.
    let mut raw = RawSkeleton::<M>::new();
    let mut joint_of = vec![None; doc.joints.len()];
    for (i, j) in doc.joints.iter().enumerate() {
        if j.end_site && !options.end_sites {
            continue;
        }
        let o = j.offset;
        let rest = JointTransform {
            translation: M::vec3((o[0] * scale) as f32, (o[1] * scale) as f32, (o[2] * scale) as f32),
            rotation: M::quat_identity(),
            scale: M::vec3(1.0, 1.0, 1.0),
        };
        joint_of[i] = Some(raw.add_joint(j.name.clone(), j.parent.and_then(|p| joint_of[p]), rest));
    }
    let skeleton = raw.build().map_err(|source| BvhError::Skeleton { file: file.to_owned(), source })?;
    let frames = doc.frame_count;
    let times: Vec<f32> = (0..frames).map(|k| (k as f64 * doc.frame_time_seconds) as f32).collect();
    let duration = times.last().copied().unwrap_or(0.0);
    let mut clip = RawClip::<M>::new(options.clip_name.clone().unwrap_or_else(|| clip_name(file)), duration);
    for (i, j) in doc.joints.iter().enumerate() {
        let Some(joint) = joint_of[i] else { continue };
        if j.channels.is_empty() || frames == 0 {
            continue;
        }
        let has_position = j.channels.iter().any(|c| matches!(c, BvhChannel::Position(_)));
        let has_rotation = j.channels.iter().any(|c| matches!(c, BvhChannel::Rotation(_)));
        let mut translations = Vec::with_capacity(if has_position { frames } else { 0 });
        let mut rotations = Vec::with_capacity(if has_rotation { frames } else { 0 });
        let mut previous: Q = [0.0, 0.0, 0.0, 1.0];
        for k in 0..frames {
            let start = k * doc.channel_count + j.first_value;
            let values = &doc.values[start..start + j.channels.len()];
            let (t, mut q) = local_transform(j.offset, &j.channels, values, scale);
            if has_position {
                translations.push(M::vec3(t[0] as f32, t[1] as f32, t[2] as f32));
            }
            if has_rotation {
                // One hemisphere from frame to frame (q and -q are one rotation).
                if q.iter().zip(&previous).map(|(a, b)| a * b).sum::<f64>() < 0.0 {
                    q = q.map(|x| -x);
                }
                previous = q;
                rotations.push(M::quat(q[0] as f32, q[1] as f32, q[2] as f32, q[3] as f32));
            }
        }
        if has_position {
            clip.translations.push(RawTrack { joint, interpolation: Interpolation::Linear, times: times.clone(), values: translations });
        }
        if has_rotation {
            clip.rotations.push(RawTrack { joint, interpolation: Interpolation::Linear, times: times.clone(), values: rotations });
        }
    }
    let built = clip.build(skeleton.joint_count()).map_err(|source| BvhError::Clip { file: file.to_owned(), source })?;
    let file_joints = joint_of.iter().enumerate().filter_map(|(i, j)| j.map(|_| i)).collect();
    Ok((skeleton, built, file_joints))
}

/// The clip's default name: the file name without its extension.
fn clip_name(file: &str) -> String {
    let name = std::path::Path::new(file).file_stem().and_then(|s| s.to_str()).unwrap_or(file);
    if name.is_empty() {
        "bvh".to_owned()
    } else {
        name.to_owned()
    }
}

//! Structure-of-arrays poses: four joints per [`SoaTransform`], one SIMD
//! register (`glam::Vec4`: SSE2 / NEON / WASM SIMD, scalar elsewhere) per
//! component, as ozz-animation's `SoaTransform`. The jobs on them do the
//! same work as their array-of-structures siblings four joints per
//! instruction:
//!
//! | job | sibling | what |
//! | --- | --- | --- |
//! | [`CompressedSoaSamplingJob`] | [`crate::CompressedSamplingJob`] | a compressed clip at a time |
//! | [`SoaBlendingJob`] | [`crate::BlendingJob`] | normalised, override and additive layers with per-joint weights |
//! | [`SoaLocalToModelJob`] | [`crate::LocalToModelJob`] | model-space matrices |
//!
//! A frame on SoA poses: sample each clip with [`CompressedSoaSamplingJob`],
//! blend with [`SoaBlendingJob`], then [`SoaLocalToModelJob`] writes the
//! model-space matrices the rest of the pipeline takes (skinning matrices,
//! IK, the engine). [`pose_to_soa`] and [`soa_to_pose`] convert.
//!
//! Conventions, stated once: joint `j` is lane `j % 4` of block `j / 4`
//! ([`soa_index`]); a pose of `n` joints is [`soa_block_count`]`(n)` blocks,
//! and the lanes past the last joint hold the identity transform (every job
//! keeps them finite, so they never produce NaN); rotations are unit
//! quaternions `x, y, z, w`; the transform order is the glTF node's
//! (`T * R * S`), as [`JointTransform`]'s. Lane values are `f32` whatever the
//! [`MathBackend`]: jobs read and write `M` types only at their edges
//! (the skeleton's rest pose, model-space matrices).

mod blend;
mod local_to_model;
mod sampling;

pub use crate::compress::CompressedSamplingContext;
pub use blend::{SoaBlendLayer, SoaBlendingJob};
pub use local_to_model::SoaLocalToModelJob;
pub use sampling::CompressedSoaSamplingJob;

use crate::job_error::JobError;
use crate::math::MathBackend;
use crate::transform::JointTransform;
use glam::Vec4;

/// Joints per [`SoaTransform`].
pub const SOA_LANES: usize = 4;

/// Four joints' local transforms, one `Vec4` of lanes per component
/// (joint `4b + l` of block `b` in lane `l`; see the [module docs](self)).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SoaTransform {
    /// Translation `x`, `y`, `z`, each four lanes.
    pub translation: [Vec4; 3],
    /// Rotation `x`, `y`, `z`, `w`, each four lanes.
    pub rotation: [Vec4; 4],
    /// Scale `x`, `y`, `z`, each four lanes.
    pub scale: [Vec4; 3],
}

impl SoaTransform {
    /// Four identity transforms.
    pub const IDENTITY: Self = Self { translation: [Vec4::ZERO; 3], rotation: [Vec4::ZERO, Vec4::ZERO, Vec4::ZERO, Vec4::ONE], scale: [Vec4::ONE; 3] };

    /// Lane `lane` (0 to 3) as a [`JointTransform`].
    #[inline]
    pub fn lane<M: MathBackend>(&self, lane: usize) -> JointTransform<M> {
        let l = lane & 3;
        let [tx, ty, tz] = self.translation;
        let [rx, ry, rz, rw] = self.rotation;
        let [sx, sy, sz] = self.scale;
        JointTransform { translation: M::vec3(tx[l], ty[l], tz[l]), rotation: M::quat(rx[l], ry[l], rz[l], rw[l]), scale: M::vec3(sx[l], sy[l], sz[l]) }
    }

    /// Sets lane `lane` (0 to 3) to `t`.
    #[inline]
    pub fn set_lane<M: MathBackend>(&mut self, lane: usize, t: &JointTransform<M>) {
        let l = lane & 3;
        let [tx, ty, tz] = M::vec3_to_array(t.translation);
        let [rx, ry, rz, rw] = M::quat_to_array(t.rotation);
        let [sx, sy, sz] = M::vec3_to_array(t.scale);
        for (c, v) in self.translation.iter_mut().zip([tx, ty, tz]) {
            c[l] = v;
        }
        for (c, v) in self.rotation.iter_mut().zip([rx, ry, rz, rw]) {
            c[l] = v;
        }
        for (c, v) in self.scale.iter_mut().zip([sx, sy, sz]) {
            c[l] = v;
        }
    }
}

/// Blocks of a pose of `joints` joints.
#[inline]
pub const fn soa_block_count(joints: usize) -> usize {
    joints.div_ceil(SOA_LANES)
}

/// The (block, lane) of joint `joint`.
#[inline]
pub const fn soa_index(joint: usize) -> (usize, usize) {
    (joint / SOA_LANES, joint % SOA_LANES)
}

/// Checks that `soa` has the blocks of `joints` joints.
pub(crate) fn check_blocks(what: &'static str, soa: &[SoaTransform], joints: usize) -> Result<(), JobError> {
    let expected = soa_block_count(joints);
    if soa.len() != expected {
        return Err(JobError::LengthMismatch { what, actual: soa.len(), expected });
    }
    Ok(())
}

/// Converts an array-of-structures pose into blocks (`soa` has
/// [`soa_block_count`]`(aos.len())` blocks; lanes past the last joint become
/// the identity).
pub fn pose_to_soa<M: MathBackend>(aos: &[JointTransform<M>], soa: &mut [SoaTransform]) -> Result<(), JobError> {
    check_blocks("SoA pose", soa, aos.len())?;
    fill_blocks(aos, soa);
    Ok(())
}

/// [`pose_to_soa`] once the lengths are known to match.
pub(crate) fn fill_blocks<M: MathBackend>(aos: &[JointTransform<M>], soa: &mut [SoaTransform]) {
    for (block, joints) in soa.iter_mut().zip(aos.chunks(SOA_LANES)) {
        *block = SoaTransform::IDENTITY;
        for (l, t) in joints.iter().enumerate() {
            block.set_lane(l, t);
        }
    }
}

/// Converts blocks back into an array-of-structures pose (`soa` has
/// [`soa_block_count`]`(aos.len())` blocks).
pub fn soa_to_pose<M: MathBackend>(soa: &[SoaTransform], aos: &mut [JointTransform<M>]) -> Result<(), JobError> {
    check_blocks("SoA pose", soa, aos.len())?;
    for (block, joints) in soa.iter().zip(aos.chunks_mut(SOA_LANES)) {
        for (l, t) in joints.iter_mut().enumerate() {
            *t = block.lane(l);
        }
    }
    Ok(())
}

/// Per-joint weights in lanes (for [`SoaBlendLayer::joint_weights`]): joint
/// `j`'s weight in lane `j % 4` of entry `j / 4`, 0 past the last joint.
pub fn soa_weights(weights: &[f32]) -> Vec<Vec4> {
    weights
        .chunks(SOA_LANES)
        .map(|c| {
            let mut v = [0.0f32; SOA_LANES];
            v[..c.len()].copy_from_slice(c);
            Vec4::from_array(v)
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::GlamBackend;

    #[test]
    fn poses_round_trip_through_blocks() {
        let pose: Vec<JointTransform<GlamBackend>> = (0..6)
            .map(|i| {
                let f = i as f32;
                JointTransform {
                    translation: glam::Vec3::new(f, 2.0 * f, -f),
                    rotation: glam::Quat::from_rotation_y(0.1 * f),
                    scale: glam::Vec3::splat(1.0 + f),
                }
            })
            .collect();
        let mut soa = vec![SoaTransform::IDENTITY; soa_block_count(pose.len())];
        assert_eq!(soa.len(), 2);
        pose_to_soa(&pose, &mut soa).unwrap();
        assert_eq!(soa[1].translation[0].to_array(), [4.0, 5.0, 0.0, 0.0], "lanes past the last joint are the identity");
        assert_eq!(soa[1].rotation[3][3], 1.0);
        let mut back = vec![JointTransform::identity(); pose.len()];
        soa_to_pose(&soa, &mut back).unwrap();
        assert_eq!(back, pose);
        assert!(matches!(soa_to_pose(&soa[..1], &mut back), Err(JobError::LengthMismatch { .. })));
        assert_eq!(soa_weights(&[0.5, 1.0, 0.25, 0.0, 2.0])[1].to_array(), [2.0, 0.0, 0.0, 0.0]);
    }
}

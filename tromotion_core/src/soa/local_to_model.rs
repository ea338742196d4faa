//! [`SoaLocalToModelJob`]: [`crate::LocalToModelJob`] from a
//! structure-of-arrays pose.

use super::{check_blocks, SoaTransform, SOA_LANES};
use crate::job_error::JobError;
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::{Skeleton, NO_PARENT};
use glam::{Mat4, Vec4};

/// Model-space joint matrices from a pose in blocks:
/// `local_to_model[j] = local_to_model[parent(j)] * local(j)` (roots:
/// `local(j)`), as [`crate::LocalToModelJob`] computes them. Each block's
/// four local matrices (scaled rotation columns and translation) are built
/// four joints per instruction and turned into matrices by one transpose per
/// column; the products with the parents, which chain joint to joint, stay
/// one joint at a time (affine: the last row of a local matrix is `0 0 0 1`).
///
/// Validation ([`SoaLocalToModelJob::validate`]): `input` has the skeleton's
/// block count ([`super::soa_block_count`]), `output` its joint count.
/// Allocation-free.
pub struct SoaLocalToModelJob<'a, M: MathBackend = GlamBackend> {
    /// The hierarchy.
    pub skeleton: &'a Skeleton<M>,
    /// Local pose, in blocks.
    pub input: &'a [SoaTransform],
    /// Output model-space matrices, one per joint.
    pub output: &'a mut [M::Mat4],
}

impl<M: MathBackend> SoaLocalToModelJob<'_, M> {
    /// Checks the buffer lengths.
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.skeleton.joint_count();
        check_blocks("SoA local-to-model input pose", self.input, n)?;
        if self.output.len() != n {
            return Err(JobError::LengthMismatch { what: "local-to-model output", actual: self.output.len(), expected: n });
        }
        Ok(())
    }

    /// Validates, then computes the matrices.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let parents = self.skeleton.parents();
        let n = parents.len();
        for (b, block) in self.input.iter().enumerate() {
            let locals = local_matrices(block);
            for (l, local) in locals.iter().enumerate() {
                let j = b * SOA_LANES + l;
                if j >= n {
                    break;
                }
                let local = M::mat4_from_cols_array(&local.to_cols_array());
                let parent = parents[j];
                self.output[j] = if parent == NO_PARENT {
                    local
                } else {
                    debug_assert!((parent as usize) < j);
                    M::mat4_mul_affine(&self.output[parent as usize], &local)
                };
            }
        }
        Ok(())
    }
}

/// The four local matrices (`T * R * S`) of a block.
#[inline(always)]
fn local_matrices(block: &SoaTransform) -> [Mat4; 4] {
    let [x, y, z, w] = block.rotation;
    let [sx, sy, sz] = block.scale;
    let [tx, ty, tz] = block.translation;
    let (x2, y2, z2) = (x + x, y + y, z + z);
    let (xx, xy, xz) = (x * x2, x * y2, x * z2);
    let (yy, yz, zz) = (y * y2, y * z2, z * z2);
    let (wx, wy, wz) = (w * x2, w * y2, w * z2);
    let one = Vec4::ONE;
    // Each column's components in lanes, transposed: column `l` of each
    // matrix below is that column of joint `l`'s local matrix.
    let c0 = Mat4::from_cols((one - (yy + zz)) * sx, (xy + wz) * sx, (xz - wy) * sx, Vec4::ZERO).transpose();
    let c1 = Mat4::from_cols((xy - wz) * sy, (one - (xx + zz)) * sy, (yz + wx) * sy, Vec4::ZERO).transpose();
    let c2 = Mat4::from_cols((xz + wy) * sz, (yz - wx) * sz, (one - (xx + yy)) * sz, Vec4::ZERO).transpose();
    let c3 = Mat4::from_cols(tx, ty, tz, one).transpose();
    std::array::from_fn(|l| Mat4::from_cols(c0.col(l), c1.col(l), c2.col(l), c3.col(l)))
}

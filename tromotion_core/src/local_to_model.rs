//! Local-to-model: concatenates local joint transforms down the hierarchy.

use crate::math::{GlamBackend, MathBackend};
use crate::sampling::JobError;
use crate::skeleton::{Skeleton, NO_PARENT};
use crate::transform::JointTransform;

/// Computes model-space joint matrices: `local_to_model[i] =
/// local_to_model[parent(i)] * local(i)` (roots: `local(i)`), one forward pass
/// thanks to the parents-first joint order. Full 4x4 products, so non-uniform
/// scale on a parent correctly shears its children.
pub struct LocalToModelJob<'a, M: MathBackend = GlamBackend> {
    /// The hierarchy.
    pub skeleton: &'a Skeleton<M>,
    /// Local pose, one transform per joint.
    pub input: &'a [JointTransform<M>],
    /// Output model-space matrices, one per joint.
    pub output: &'a mut [M::Mat4],
}

impl<M: MathBackend> LocalToModelJob<'_, M> {
    /// Checks the buffer lengths.
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.skeleton.joint_count();
        if self.input.len() != n {
            return Err(JobError::LengthMismatch { what: "local-to-model input pose", actual: self.input.len(), expected: n });
        }
        if self.output.len() != n {
            return Err(JobError::LengthMismatch { what: "local-to-model output", actual: self.output.len(), expected: n });
        }
        Ok(())
    }

    /// Validates, then computes the matrices.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let parents = self.skeleton.parents();
        for i in 0..parents.len() {
            let local = &self.input[i];
            let parent = parents[i];
            self.output[i] = if parent == NO_PARENT {
                local.to_matrix()
            } else {
                debug_assert!((parent as usize) < i);
                M::mat4_mul_trs(&self.output[parent as usize], local.translation, local.rotation, local.scale)
            };
        }
        Ok(())
    }
}

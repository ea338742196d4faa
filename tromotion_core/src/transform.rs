//! Local joint transforms (translation, rotation, scale) and poses.

use crate::math::{GlamBackend, MathBackend};
use serde::{Deserialize, Serialize};

/// A joint's local transform relative to its parent: scale, then rotate, then
/// translate (`T * R * S`, the glTF node convention).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct JointTransform<M: MathBackend = GlamBackend> {
    /// Translation in the parent's space.
    pub translation: M::Vec3,
    /// Rotation relative to the parent.
    pub rotation: M::Quat,
    /// Scale along the joint's own axes.
    pub scale: M::Vec3,
}

impl<M: MathBackend> Default for JointTransform<M> {
    fn default() -> Self {
        Self::identity()
    }
}

impl<M: MathBackend> JointTransform<M> {
    /// No translation, no rotation, unit scale.
    #[inline]
    pub fn identity() -> Self {
        Self {
            translation: M::vec3(0.0, 0.0, 0.0),
            rotation: M::quat_identity(),
            scale: M::vec3(1.0, 1.0, 1.0),
        }
    }

    /// Builds a transform from `[f32]` arrays (`rotation` is `(x, y, z, w)`).
    pub fn from_arrays(translation: [f32; 3], rotation: [f32; 4], scale: [f32; 3]) -> Self {
        Self {
            translation: M::vec3(translation[0], translation[1], translation[2]),
            rotation: M::quat(rotation[0], rotation[1], rotation[2], rotation[3]),
            scale: M::vec3(scale[0], scale[1], scale[2]),
        }
    }

    /// The `T * R * S` matrix of this transform.
    #[inline]
    pub fn to_matrix(&self) -> M::Mat4 {
        M::mat4_from_trs(self.translation, self.rotation, self.scale)
    }

    /// True when every component is finite.
    pub fn is_finite(&self) -> bool {
        crate::math::generic::vec3_is_finite::<M>(self.translation)
            && crate::math::generic::quat_is_finite::<M>(self.rotation)
            && crate::math::generic::vec3_is_finite::<M>(self.scale)
    }
}

/// A local-space pose: one [`JointTransform`] per joint, in skeleton joint order.
pub type Pose<M = GlamBackend> = Vec<JointTransform<M>>;

//! Inverse kinematics: two-bone IK for arms and legs ([`TwoBoneIkJob`]),
//! aim / look-at for one joint ([`AimIkJob`]) and spread over a spine, neck
//! and head ([`AimChainJob`]).
//!
//! ## Conventions
//! - **Inputs are model space**: joint matrices from
//!   [`LocalToModelJob`](crate::LocalToModelJob), targets and pole vectors in
//!   the same space (the skeleton's root space; transform world-space targets
//!   by the inverse of the character's world matrix first).
//! - **Outputs are local-space corrections**: quaternions to multiply onto
//!   the joints' local rotations, on the right:
//!   `local.rotation = local.rotation * correction` ([`apply_correction`]).
//!   They are unit length, with `w >= 0`, and never NaN for valid input.
//! - Like every job: a struct borrowing its inputs and outputs, `validate()`
//!   then `run()`, no allocation, typed errors ([`IkError`]).
//! - Joints are assumed uniformly scaled (non-uniform scale on an IK joint
//!   gives approximate results; scale never changes bone lengths here).
//!
//! ## Where IK goes in a frame
//! ```text
//! sample -> blend -> LocalToModelJob -> IK jobs (read model matrices,
//!   write corrections) -> multiply corrections into the local pose ->
//!   recompute model matrices of the corrected subtrees -> skinning
//! ```
//! Each solve reads model matrices, so when chains depend on each other
//! (legs after a pelvis offset, a hand after a spine aim) run them in
//! hierarchy order and refresh the model matrices in between:
//! [`update_model_subtree`] recomputes only a joint's subtree (much cheaper
//! than a whole [`LocalToModelJob`](crate::LocalToModelJob)); [`apply_two_bone`] does the multiply and
//! the refresh for a two-bone chain in one call. Corrections are local, so
//! they can also be blended like any other local pose.
//!
//! ```
//! use tromotion_core::*;
//! use tromotion_core::glam::{Mat4, Quat, Vec3};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut raw = RawSkeleton::<GlamBackend>::new();
//! let hip = raw.add_joint("hip", None, JointTransform::identity());
//! let knee = raw.add_joint("knee", Some(hip), JointTransform::from_arrays([0.0, -0.45, 0.02], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
//! let ankle = raw.add_joint("ankle", Some(knee), JointTransform::from_arrays([0.0, -0.45, -0.02], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
//! let skeleton = raw.build()?;
//! let mut pose = skeleton.rest_pose().to_vec();
//! let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
//! LocalToModelJob { skeleton: &skeleton, input: &pose, output: &mut model }.run()?;
//! // Once, at load: the knee's hinge axis from the rest pose.
//! let mid_axis = hinge_axis_from_pose::<GlamBackend>(&model[hip], &model[knee], &model[ankle], Vec3::Z);
//!
//! // Every frame, after sampling / blending and local-to-model:
//! let target = Vec3::new(0.1, -0.75, 0.15);
//! let (mut start_correction, mut mid_correction, mut reached) = (Quat::IDENTITY, Quat::IDENTITY, false);
//! TwoBoneIkJob::<GlamBackend> {
//!     start_joint: &model[hip], mid_joint: &model[knee], end_joint: &model[ankle],
//!     target, pole_vector: Vec3::Z, mid_axis, twist_angle: 0.0, soften: 1.0, weight: 1.0,
//!     start_correction: &mut start_correction, mid_correction: &mut mid_correction, reached: &mut reached,
//! }.run()?;
//! apply_two_bone(&skeleton, &mut pose, &mut model, [hip, knee, ankle], start_correction, mid_correction)?;
//! assert!(model[ankle].w_axis.truncate().distance(target) < 1e-4);
//! # Ok(())
//! # }
//! ```
//!
//! Configuration for a post-process stage (RON or code) lives in
//! [`TwoBoneIkSettings`], [`AimSettings`] and [`AimChainSettings`]; the
//! stage itself — named chains plus foot placement, bound once to a
//! skeleton and run after the animation — is [`rig`] ([`rig::RawIkRig`],
//! [`rig::IkRig`], [`rig::IkTargets`], [`rig::IkRigJob`]).

// `!(x > y)` on purpose throughout: true for NaN, so NaN falls to the safe branch.
#![allow(clippy::neg_cmp_op_on_partial_ord)]

mod aim;
mod apply;
pub(crate) mod math;
pub mod rig;
mod settings;
mod two_bone;

pub use aim::{AimChainJob, AimIkJob};
pub use apply::{apply_correction, apply_two_bone, update_model_subtree};
pub use settings::{AimChainSettings, AimSettings, TwoBoneIkSettings};
pub use two_bone::{hinge_axis_from_pose, TwoBoneIkJob};

/// Why an IK job (or helper) refused its input. The solvers themselves never
/// fail on awkward geometry; these are caller mistakes.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkError {
    /// An input is NaN or infinite. Check where it comes from: a NaN pose
    /// (run the pose jobs' validation), a target computed with a division by
    /// zero, an uninitialised matrix.
    #[error("IK input {what} is not finite (NaN or infinite); check how it is computed")]
    NonFinite {
        /// Which input.
        what: &'static str,
    },
    /// A ratio or limit is outside its range. Clamp it before passing it
    /// (weights and `soften` are in `0..=1`, angle limits `>= 0`).
    #[error("IK input {what} is {value}, outside {min}..={max}; clamp it into that range")]
    OutOfRange {
        /// Which input.
        what: &'static str,
        /// The value given.
        value: f32,
        /// Smallest allowed value.
        min: f32,
        /// Largest allowed value.
        max: f32,
    },
    /// An axis has zero length, so it has no direction. Pass a non-zero
    /// axis; for a two-bone hinge compute it once with
    /// [`hinge_axis_from_pose`].
    #[error("IK axis {what} has zero length; pass a non-zero axis (for a hinge, see hinge_axis_from_pose)")]
    ZeroAxis {
        /// Which axis.
        what: &'static str,
    },
    /// A slice has the wrong length. Give one element per chain joint
    /// (angle limits may also be empty for "no limits").
    #[error("{what} has {actual} elements but {expected} are required")]
    LengthMismatch {
        /// Which slice.
        what: &'static str,
        /// Its length.
        actual: usize,
        /// The required length.
        expected: usize,
    },
    /// An aim chain without joints. Pass at least one joint matrix.
    #[error("the aim chain has no joints; pass at least one joint matrix")]
    EmptyChain,
    /// A joint index is not in the skeleton. Resolve indices from this
    /// skeleton ([`Skeleton::joint_index`](crate::Skeleton::joint_index)).
    #[error("joint {joint} is out of range: the skeleton (or a buffer) has {joint_count} joints")]
    JointOutOfRange {
        /// The index given.
        joint: usize,
        /// The number of joints.
        joint_count: usize,
    },
    /// A chain's joints are not in one hierarchy line. Order them from the
    /// root side (start, mid, end), each below the previous one.
    #[error("joint {joint} is not below joint {ancestor}; give the chain's joints root first, each a descendant of the previous")]
    NotDescendant {
        /// The joint that should be a descendant.
        joint: usize,
        /// The joint it should be below.
        ancestor: usize,
    },
}

/// `Ok` when `value` is finite.
pub(crate) fn check_finite(what: &'static str, value: f32) -> Result<(), IkError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(IkError::NonFinite { what })
    }
}

/// `Ok` when `value` is finite and in `0..=1`.
pub(crate) fn check_unit_range(what: &'static str, value: f32) -> Result<(), IkError> {
    check_finite(what, value)?;
    if (0.0..=1.0).contains(&value) {
        Ok(())
    } else {
        Err(IkError::OutOfRange { what, value, min: 0.0, max: 1.0 })
    }
}

/// `Ok` when `value` is an angle limit: not NaN, `>= 0` (`+inf`: no limit).
pub(crate) fn check_angle_limit(what: &'static str, value: f32) -> Result<(), IkError> {
    if value.is_nan() {
        return Err(IkError::NonFinite { what });
    }
    if value >= 0.0 {
        Ok(())
    } else {
        Err(IkError::OutOfRange { what, value, min: 0.0, max: f32::INFINITY })
    }
}

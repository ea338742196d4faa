//! # tromotion_core
//!
//! The engine-independent runtime of TroMotion: skeletons, clips, sampling,
//! blending, blend spaces, montages, state machines, local-to-model,
//! skinning, inverse kinematics ([`ik`]), retargeting ([`retarget`]) and glTF
//! import. No engine dependency; all math goes
//! through [`MathBackend`] (glam by default, nalgebra with the `nalgebra` feature).
//!
//! ## Conventions (stated once, used everywhere)
//! - Right-handed coordinates, column vectors (`M * v`), column-major arrays,
//!   quaternions `(x, y, z, w)`, angles in radians, times in seconds
//!   (`time_seconds`; a `ratio` is a normalised time in `0..=1`).
//! - Local transforms are `T * R * S` (glTF). "Model space" is the space of the
//!   skeleton's roots; for glTF it is the scene-root space.
//! - Joints are ordered parents before children; arrays indexed by joint follow
//!   that order.
//!
//! ## Data and jobs
//! Offline, editable data ([`RawSkeleton`], [`RawClip`]) is validated once into
//! immutable runtime data ([`Skeleton`], [`Clip`]) held in flat joint-indexed
//! arrays. Per-frame work happens in jobs in the ozz-animation style: a struct
//! borrowing its inputs and outputs, with `validate()` and `run()`, and scratch
//! state in a caller-owned context ([`SamplingContext`]). Jobs never allocate.
//!
//! ```
//! use tromotion_core::*;
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut raw = RawSkeleton::<GlamBackend>::new();
//! let root = raw.add_joint("root", None, JointTransform::identity());
//! raw.add_joint("tip", Some(root), JointTransform::from_arrays([0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
//! let skeleton = raw.build()?;
//! let mut clip = RawClip::<GlamBackend>::new("bend", 1.0);
//! clip.rotations.push(RawTrack {
//!     joint: root,
//!     interpolation: Interpolation::Linear,
//!     times: vec![0.0, 1.0],
//!     values: vec![glam::Quat::IDENTITY, glam::Quat::from_rotation_z(1.0)],
//! });
//! let clip = clip.build(skeleton.joint_count())?;
//!
//! let mut context = SamplingContext::for_clip(&clip);
//! let mut pose = skeleton.rest_pose().to_vec();
//! let mut model = vec![glam::Mat4::IDENTITY; skeleton.joint_count()];
//! SamplingJob { skeleton: &skeleton, clip: &clip, time_seconds: 0.5, loop_mode: LoopMode::Once,
//!               context: &mut context, output: &mut pose }.run()?;
//! LocalToModelJob { skeleton: &skeleton, input: &pose, output: &mut model }.run()?;
//! assert!((model[1].w_axis.x + 0.5f32.sin()).abs() < 1e-5);
//! # Ok(())
//! # }
//! ```
#![warn(missing_docs)]
#![forbid(unsafe_code)]

pub mod accumulate;
pub mod additive;
pub mod blend;
pub mod blend_space;
pub mod bounded_read;
pub mod bvh;
pub mod character;
pub mod clip;
pub mod compress;
#[cfg(feature = "gltf")]
pub mod gltf;
pub mod events;
#[cfg(feature = "fbx")]
pub mod fbx;
pub mod ground;
pub mod ik;
pub mod job_error;
pub mod local_to_model;
pub mod loop_mode;
pub mod mask;
pub mod montage;
pub mod morph;
pub mod motion_matching;
pub mod retarget;
pub mod root_motion;
#[cfg(feature = "ron")]
pub mod ron_file;
pub mod math;
pub mod sampling;
pub mod skeleton;
pub mod skinning;
pub mod soa;
pub mod state_machine;
pub mod transform;

pub use accumulate::{reset_accumulator, AccumulateMode, NormalizeAccumulatorJob, SamplingAccumulateJob};
pub use blend::{BlendLayer, BlendingJob, DEFAULT_BLEND_THRESHOLD};
pub use blend_space::{BlendSample, BlendSpace, BlendSpaceContext, BlendSpaceError, BlendSpaceJob, BlendSpaceKind};
pub use additive::AdditiveReference;
pub use clip::{Clip, ClipError, ClipEvent, FloatCurve, Interpolation, RawClip, RawFloatCurve, RawTrack, TrackProperty};
pub use compress::{compress_clip, CompressedClip, CompressedClipMemory, CompressedSamplingContext, CompressedSamplingJob, CompressionReport, CompressionSettings};
pub use character::{CharacterDriver, CharacterError, CharacterIk, CharacterRuntime, Frame, FrameInput, Placement, SkinningOutput};
pub use ground::{FlatGround, GroundQuery, HeightfieldGround};
pub use mask::{JointMask, MaskEntry, MaskError, RawMask};
pub use events::{EventBuffer, EventKind, EventOrigin, FiredEvent};
pub use ik::{
    apply_correction, apply_two_bone, hinge_axis_from_pose, update_model_subtree, AimChainJob, AimChainSettings, AimIkJob, AimSettings, IkError,
    TwoBoneIkJob, TwoBoneIkSettings,
};
pub use ik::rig::{IkChainId, IkRig, IkRigError, IkRigJob, IkTargets, RawIkRig};
pub use local_to_model::LocalToModelJob;
pub use montage::{Montage, MontageDefinition, MontageError, MontagePlayer, MontageSection, PlaybackState};
pub use retarget::{retarget_clip, RawRetargetMap, RetargetError, RetargetJob, RetargetMap};
pub use root_motion::{ClipRootMotion, RootFrame, RootMotion, RootMotionMode, STATIONARY_TOLERANCE};
pub use math::{GlamBackend, MathBackend};
#[cfg(feature = "nalgebra")]
pub use math::NalgebraBackend;
pub use sampling::{JobError, LoopMode, SamplingContext, SamplingJob};
pub use skeleton::{RawJoint, RawSkeleton, Skeleton, SkeletonError};
pub use morph::{morph_curve_name, MorphTargets, MorphTargetsError, MorphedSkinningJob};
pub use soa::{pose_to_soa, soa_block_count, soa_to_pose, CompressedSoaSamplingJob, SoaBlendLayer, SoaBlendingJob, SoaLocalToModelJob, SoaTransform};
pub use skinning::{CpuSkinningJob, SkinnedVertices, SkinnedVerticesError, SkinningMatricesJob};
pub use transform::{Pose, JointTransform};

/// glam, re-exported at the version the default backend uses.
pub use glam;

/// What most programs use, for `use tromotion_core::prelude::*;`: a playing
/// character ([`CharacterRuntime::run_frame`] and its inputs and outputs),
/// its state machine or montage, skeletons, clips and their compressed form,
/// the jobs of one frame and glTF import. Every public item is also at the
/// crate root or in its module; this is the short list.
///
/// ```
/// use tromotion_core::prelude::*;
/// # fn main() -> Result<(), Box<dyn std::error::Error>> {
/// let mut raw = RawSkeleton::<GlamBackend>::new();
/// let root = raw.add_joint("root", None, JointTransform::identity());
/// let skeleton: Skeleton = raw.build()?;
/// let mut clip = RawClip::<GlamBackend>::new("slide", 1.0);
/// clip.translations.push(RawTrack { joint: root, interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![glam::Vec3::ZERO, glam::Vec3::X] });
/// let clip: Clip = clip.build(skeleton.joint_count())?;
/// let (compressed, _report) = compress_clip(&clip, &skeleton, &CompressionSettings::default())?;
/// let mut pose = skeleton.rest_pose().to_vec();
/// CompressedSamplingJob { skeleton: &skeleton, clip: &compressed, time_seconds: 0.5, loop_mode: LoopMode::Once, output: &mut pose }.run()?;
/// assert!((pose[0].translation.x - 0.5).abs() < 1e-3);
/// # Ok(())
/// # }
/// ```
pub mod prelude {
    pub use crate::character::{CharacterDriver, CharacterError, CharacterIk, CharacterRuntime, Frame, FrameInput, Placement, SkinningOutput};
    pub use crate::clip::{Clip, ClipError, Interpolation, RawClip, RawTrack};
    pub use crate::compress::{compress_clip, CompressedClip, CompressedSamplingJob, CompressionSettings};
    pub use crate::events::{EventBuffer, FiredEvent};
    pub use crate::math::{GlamBackend, MathBackend};
    pub use crate::montage::{Montage, MontageDefinition, MontagePlayer};
    pub use crate::root_motion::{RootMotion, RootMotionMode};
    pub use crate::sampling::{JobError, LoopMode, SamplingContext, SamplingJob};
    pub use crate::skeleton::{RawSkeleton, Skeleton, SkeletonError};
    pub use crate::state_machine::{StateMachine, StateMachineContext, StateMachineError, StateMachineInstance, Value};
    pub use crate::transform::JointTransform;
    pub use crate::{glam, BlendLayer, BlendingJob, JointMask, LocalToModelJob, SkinningMatricesJob};
    #[cfg(feature = "gltf")]
    pub use crate::gltf::{import_file, ImportOptions};
}

/// The backend guide (`docs/math-backend.md`), compiled so its example is tested.
#[cfg(doctest)]
#[doc = include_str!("../../docs/math-backend.md")]
pub struct MathBackendGuide;

//! Retargeting: playing a clip authored on skeleton A (the *source*) on a
//! skeleton B (the *target*) with a similar structure but different names,
//! proportions and rest poses.
//!
//! - [`RawRetargetMap`] (offline, serialisable, RON-friendly): which target
//!   joint follows which source joint — explicit `(source, target)` pairs,
//!   identical names ([`RawRetargetMap::by_name`]), an alias table
//!   ([`RawRetargetMap::with_aliases`]) or humanoid name matching
//!   ([`RawRetargetMap::humanoid`], [`humanoid`]) — plus the root / hips joint
//!   and the hip-height scale.
//! - [`RetargetMap`] (runtime, immutable, flat arrays indexed by target joint):
//!   built against both skeletons by [`RawRetargetMap::build`], with every
//!   rest-pose correction computed once.
//! - [`RetargetJob`]: a source local pose to a target local pose, every frame,
//!   allocation-free.
//! - [`retarget_clip`]: bakes a whole source clip onto the target skeleton
//!   (names, events, float curves, loop mode and duration kept), which is how
//!   blend spaces and state machines run on B: bake every clip, translate the
//!   state machine's mask joint names with [`translate_masks`], and compile the
//!   same definition against B's skeleton and the baked clips.
//!
//! ## Rotations: the motion relative to each rest pose
//!
//! Write `Q(j)` for a joint's model-space rotation (the product of the local
//! rotations from the model root down to it), `R(j)` for the same at rest,
//! `q(j)` for local rotations and `s(j)` for the source joint a target joint `j`
//! follows. Retargeting transfers each mapped joint's rotation *relative to its
//! rest orientation, in model space*:
//!
//! ```text
//! Q_B(j) = Q_A(s(j)) · R_A(s(j))⁻¹ · R_B(j)
//! ```
//!
//! so a bone that turns by some rotation away from its rest pose in A turns by
//! the same model-space rotation away from its rest pose in B, whatever the
//! two rigs' bone frames are (a bone rolled 90° about its axis, a Z-up parent
//! frame, …). Unmapped target joints keep their rest local rotation.
//!
//! The runtime works on local rotations only. For a target joint `j` with
//! parent `p`, let `m` be its nearest *mapped* target ancestor (`p` itself in
//! the common case) and `a = s(m)`. Every target joint between `m` and `j` is
//! unmapped, hence at rest, so `Q_B(p) = Q_B(m) · R_B(m)⁻¹ · R_B(p)`, and
//! substituting the model-space rule for `j` and `m` gives
//!
//! ```text
//! q_B(j) = Q_B(p)⁻¹ · Q_B(j) = [R_B(p)⁻¹ · R_A(a)] · [Q_A(a)⁻¹ · Q_A(s(j))] · [R_A(s(j))⁻¹ · R_B(j)]
//!        =       pre(j)        ·        rel(j)          ·        C(j)
//! ```
//!
//! `pre` and `C` are constants computed at build time (with `p = m` mapped,
//! `pre = C(p)⁻¹`; both snap to the exact identity when within 2e-7 rad of it,
//! so retargeting a skeleton onto itself is exact). `rel` is the source's
//! rotation of `s(j)` relative to `a`: the source's local rotation when `a` is
//! the source parent of `s(j)`, otherwise the product of the source local
//! rotations along the path between them (source joints the map skips are
//! folded in; when `a` is not an ancestor of `s(j)` — e.g. an IK foot parented
//! to the rig root — the path goes up from `a` to the common ancestor and
//! down to `s(j)`). When `j` has no mapped ancestor, `a` is the source model
//! root (`R_A(a) = Q_A(a) = 1`): `rel` is then `Q_A(s(j))` with every source
//! ancestor folded in and `pre = R_B(p)⁻¹`. Both skeletons' model spaces are
//! assumed to be aligned (glTF: Y up, scene-root space), and rotations are
//! composed without scale (exact for uniform scales, such as a 100× armature).
//!
//! ## Translations
//!
//! Target joints take their own rest translation, so characters of other
//! proportions do not stretch. The exception is the chain from the **root**
//! (default: the highest mapped joint above the hips) down to the **hips**
//! (default: the joint humanoid name matching recognises as hips, else the
//! root): those joints follow the source's translation *displacement from
//! rest*, scaled by the ratio of leg heights `k` (the target's upper legs'
//! rest height above its lowest foot over the source's; the hips when the
//! upper legs are unknown; overridable with [`RawRetargetMap::hip_scale`]).
//! With the same frames as above, a chain joint's translation is
//!
//! ```text
//! t_B(j) = f · pre(j) · x_A(j) + o(j),   f = k · scale_A(a) / scale_B(p),   o(j) = t_B,rest(j) − f · pre(j) · x_A,rest(j)
//! ```
//!
//! where `x_A(j)` is the position of `s(j)` in the frame of `a` (the source
//! local translation when `a` is its parent; the source model-space position
//! at the top of the chain) and `scale` is a rest frame's uniform model scale.
//! An idle source (at rest) leaves the target hips at the target's rest height;
//! root motion and hip bob are scaled by `k`.
//!
//! ## Scales
//!
//! Unmapped joints keep their rest scale. A mapped joint takes the source's
//! scale relative to rest: per axis (`s_B = s_A · rest_B / rest_A`) when the
//! two joint frames agree (`C(j)` is the identity), else only its uniform
//! part (the cube root of the volume ratio), since axes of different frames
//! do not correspond.
//!
//! ## Rigs with different rest poses
//!
//! Transferring rotations relative to rest reproduces A's motion *away from
//! A's rest pose*. When the rest poses themselves differ (knees bent forward
//! in one rig and backward in the other, A-pose against T-pose), B keeps that
//! difference and its feet do not meet the ground where A's do.
//! [`RawRetargetMap::align_bone_directions`] first turns each target bone
//! with a single mapped child to point like the source's rest bone, and
//! transfers rotations relative to that aligned pose instead
//! ([`RetargetMap::reference_rotation`] is `R_B` or the aligned rotation in
//! every formula above).
//!
//! The root and hips are *target* joints; the hips default to the joint the
//! upper legs hang from ([`classify_humanoid`]), the translated chain's
//! displacement comes from their source joints, and the hip scale `k` is
//! measured on the reference pose.

mod bake;
mod build;
mod error;
mod humanoid;
mod machine;
mod motion_capture;
mod raw;
mod runtime;

pub use bake::{retarget_clip, retarget_clip_with, translate_mask, translate_masks, BakeOptions};
pub use error::RetargetError;
pub use machine::{retarget_machine, RetargetMachineError, RetargetedMachine};
pub use motion_capture::{retarget_motion_capture_file, MotionCaptureError};
pub use humanoid::{classify_humanoid, humanoid, HumanoidBone, HumanoidMatch, HumanoidReport, HumanoidRig};
pub use raw::RawRetargetMap;
pub use runtime::{RetargetJob, RetargetMap};

//! The IK post-process stage: a per-character set of named chains (legs,
//! arms, a look-at spine) plus optional foot placement, authored in RON or
//! in code ([`RawIkRig`]), bound once to a skeleton ([`IkRig`]) and run every
//! frame after the animation ([`IkRigJob`]) with per-character inputs
//! ([`IkTargets`]).
//!
//! ```text
//! state machine / blending -> LocalToModelJob -> IkRigJob (foot placement,
//!   then the other chains in rig order; pose and model matrices corrected
//!   in place) -> skinning
//! ```
//!
//! ```
//! use tromotion_core::*;
//! use tromotion_core::ik::rig::{IkRigJob, IkTargets, RawIkRig};
//! use tromotion_core::glam::{Mat4, Vec3};
//! # fn main() -> Result<(), Box<dyn std::error::Error>> {
//! let mut raw = RawSkeleton::<GlamBackend>::new();
//! let hip = raw.add_joint("hip", None, JointTransform::from_arrays([0.0, 0.9, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
//! let knee = raw.add_joint("knee", Some(hip), JointTransform::from_arrays([0.0, -0.45, 0.02], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
//! raw.add_joint("ankle", Some(knee), JointTransform::from_arrays([0.0, -0.45, -0.02], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
//! let skeleton = raw.build()?;
//! // Once, at load: parse, then resolve every name against the skeleton.
//! let rig = RawIkRig::<GlamBackend>::from_ron(
//!     r#"(chains: [TwoBone(name: "leg", start: "hip", mid: "knee", end: "ankle", pole: (0.0, 0.0, 1.0))])"#,
//!     "leg.ik.ron",
//! )?
//! .build(&skeleton)?;
//! let leg = rig.chain_id("leg").unwrap();
//! let mut targets = IkTargets::new(&rig);
//! let mut pose = skeleton.rest_pose().to_vec();
//! let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
//! // Every frame: animation, local-to-model, then the stage.
//! LocalToModelJob { skeleton: &skeleton, input: &pose, output: &mut model }.run()?;
//! targets.set(leg, Vec3::new(0.1, 0.2, 0.1), 1.0);
//! IkRigJob { rig: &rig, skeleton: &skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run()?;
//! assert!(model[2].w_axis.truncate().distance(Vec3::new(0.1, 0.2, 0.1)) < 1e-4);
//! # Ok(())
//! # }
//! ```

mod build;
mod job;

pub use job::{Foot, IkRigJob, IkTargets};

use super::{AimChainSettings, IkError, TwoBoneIkSettings};
use crate::math::{GlamBackend, MathBackend};
use serde::{Deserialize, Serialize};

/// The longest aim chain a rig accepts (the job keeps its scratch on the stack).
pub const MAX_AIM_JOINTS: usize = 16;

fn forward() -> [f32; 3] {
    [0.0, 0.0, 1.0]
}
fn up() -> [f32; 3] {
    [0.0, 1.0, 0.0]
}
fn one() -> f32 {
    1.0
}
fn half() -> f32 {
    0.5
}
fn foot_angle() -> f32 {
    0.6
}

/// One chain of a [`RawIkRig`], as authored. Joint names are resolved by
/// [`RawIkRig::build`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "", deny_unknown_fields)]
pub enum RawIkChain<M: MathBackend = GlamBackend> {
    /// A two-bone chain (leg: thigh, shin, foot; arm: upper arm, forearm,
    /// hand) solved by [`TwoBoneIkJob`](super::TwoBoneIkJob): the `end`
    /// joint reaches the chain's target.
    TwoBone {
        /// The chain's name (unique in the rig).
        name: String,
        /// First joint (hip, shoulder).
        start: String,
        /// Middle joint (knee, elbow), below `start`.
        mid: String,
        /// End joint (ankle, wrist), below `mid`.
        end: String,
        /// Direction the middle joint bends towards, in the character's
        /// model space: forward (`(0, 0, 1)` for glTF) for knees, backwards
        /// for elbows. Default forward.
        #[serde(default = "forward")]
        pole: [f32; 3],
        /// Softening, weight, twist, hinge axis (derived from the rest pose
        /// when not given).
        #[serde(default)]
        settings: TwoBoneIkSettings<M>,
    },
    /// An aim / look-at chain (spine to head) solved by
    /// [`AimChainJob`](super::AimChainJob): the last joint's `forward` axis
    /// points at the chain's target, the turn spread over the joints.
    Aim {
        /// The chain's name (unique in the rig).
        name: String,
        /// The joints, root side first (`["spine", "chest", "neck", "head"]`),
        /// each below the previous one; 1 to [`MAX_AIM_JOINTS`].
        joints: Vec<String>,
        /// Each joint's share of the turn; empty: equal shares.
        #[serde(default)]
        weights: Vec<f32>,
        /// Each joint's largest correction in radians; empty: no limits.
        #[serde(default)]
        max_angles: Vec<f32>,
        /// The last joint's local axis to point at the target. Default `+Z`.
        #[serde(default = "forward")]
        forward: [f32; 3],
        /// The last joint's local up axis. Default `+Y`.
        #[serde(default = "up")]
        up: [f32; 3],
        /// The aiming point (eyes) in the last joint's space. Default zero.
        #[serde(default)]
        offset: [f32; 3],
        /// The model-space up the local `up` turns towards. Default `+Y`.
        #[serde(default = "up")]
        pole: [f32; 3],
        /// Overall amount in `0..=1`, multiplied with the per-frame weight.
        /// Default 1.
        #[serde(default = "one")]
        weight: f32,
        /// Extra rotation about the aim direction, radians. Default 0.
        #[serde(default)]
        twist_angle: f32,
    },
}

impl<M: MathBackend> RawIkChain<M> {
    /// The chain's name.
    pub fn name(&self) -> &str {
        match self {
            RawIkChain::TwoBone { name, .. } | RawIkChain::Aim { name, .. } => name,
        }
    }
}

/// Foot placement, as authored: both legs planted on the ground under them,
/// the pelvis lowered for the lower foot.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RawFootPlacement {
    /// The left leg: the name of a `TwoBone` chain ending at the ankle.
    pub left: String,
    /// The right leg.
    pub right: String,
    /// The joint moved down when a foot's ground is lower (hips, pelvis): an
    /// ancestor of both legs.
    pub pelvis: String,
    /// Height of the ankle joint above the sole, metres (the ankle's height in
    /// the rest pose standing on the ground).
    pub foot_height: f32,
    /// Largest lift of a foot above its animated height, metres. Default 0.5.
    #[serde(default = "half")]
    pub max_step_up: f32,
    /// Largest drop of a foot below its animated height, and of the pelvis,
    /// metres. Default 0.5.
    #[serde(default = "half")]
    pub max_step_down: f32,
    /// Names of two float curves (left, right) in the clips, 0 (foot in the
    /// air) to 1 (planted), multiplying each foot's weight. `None`: weight 1.
    #[serde(default)]
    pub contact_curves: Option<(String, String)>,
    /// How much of the ground's slope the feet take (ankle rotated so the
    /// foot's up follows the ground normal), `0..=1`. Default 1.
    #[serde(default = "one")]
    pub align_to_ground: f32,
    /// Largest foot tilt for the slope alignment, radians. Default 0.6.
    #[serde(default = "foot_angle")]
    pub max_foot_angle: f32,
}

/// A character's IK post-process stage, as authored (RON or code): named
/// chains, run in order after optional foot placement. See `docs/ik.md`.
///
/// ```ron
/// (
///     chains: [
///         TwoBone(name: "leg.L", start: "thigh.L", mid: "shin.L", end: "foot.L", pole: (0.0, 0.0, 1.0)),
///         TwoBone(name: "leg.R", start: "thigh.R", mid: "shin.R", end: "foot.R", pole: (0.0, 0.0, 1.0)),
///         Aim(name: "look", joints: ["chest", "neck", "head"], weights: [0.2, 0.3, 0.5]),
///     ],
///     foot_placement: (left: "leg.L", right: "leg.R", pelvis: "hips", foot_height: 0.08),
///     look_at: "look",
/// )
/// ```
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(bound = "", deny_unknown_fields)]
pub struct RawIkRig<M: MathBackend = GlamBackend> {
    /// The chains, in solve order (foot placement's legs are solved by it,
    /// first).
    pub chains: Vec<RawIkChain<M>>,
    /// Optional foot placement over two of the `TwoBone` chains.
    #[serde(default)]
    pub foot_placement: Option<RawFootPlacement>,
    /// The `Aim` chain an engine's look-at target drives; `None`: the first
    /// `Aim` chain.
    #[serde(default)]
    pub look_at: Option<String>,
}

impl<M: MathBackend> Default for RawIkRig<M> {
    fn default() -> Self {
        Self { chains: Vec::new(), foot_placement: None, look_at: None }
    }
}

#[cfg(feature = "ron")]
impl<M: MathBackend> RawIkRig<M> {
    /// Parses RON text (`file` names the source in errors, which carry
    /// `file:line:column`).
    pub fn from_ron(text: &str, file: &str) -> Result<Self, crate::ron_file::RonError> {
        crate::ron_file::parse(text, file)
    }

    /// Pretty RON that [`RawIkRig::from_ron`] reads back identically.
    pub fn to_ron(&self) -> String {
        let config = ron::ser::PrettyConfig::new().struct_names(false).extensions(ron::extensions::Extensions::IMPLICIT_SOME).indentor("    ".to_owned());
        crate::ron_file::options().to_string_pretty(self, config).unwrap_or_else(|e| format!("// serialisation failed: {e}\n"))
    }
}


/// Why a [`RawIkRig`] does not fit a skeleton.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum IkRigError {
    /// A joint name is not in the skeleton.
    #[error("IK chain '{chain}': joint '{joint}' is not in the skeleton; its joints are: {}", valid.join(", "))]
    UnknownJoint {
        /// The chain (or `foot_placement`).
        chain: String,
        /// The name given.
        joint: String,
        /// Every joint name of the skeleton.
        valid: Vec<String>,
    },
    /// A chain's joints are not one hierarchy line.
    #[error("IK chain '{chain}': joint '{joint}' is not below '{ancestor}'; list the chain's joints root first, each a descendant of the previous")]
    NotLinked {
        /// The chain.
        chain: String,
        /// The joint that should be below `ancestor`.
        joint: String,
        /// The joint it should be below.
        ancestor: String,
    },
    /// Two chains have the same name.
    #[error("two IK chains are called '{chain}'; chain names must be unique")]
    DuplicateChain {
        /// The name.
        chain: String,
    },
    /// A chain name (in `foot_placement` or `look_at`) names no chain of the
    /// right kind.
    #[error("{what} names '{chain}', which is not a {expected} chain of the rig; its {expected} chains are: {}", valid.join(", "))]
    UnknownChain {
        /// The field (`foot_placement.left`, `look_at`, …).
        what: &'static str,
        /// The name given.
        chain: String,
        /// `TwoBone` or `Aim`.
        expected: &'static str,
        /// The rig's chains of that kind.
        valid: Vec<String>,
    },
    /// A chain's settings are invalid.
    #[error("IK chain '{chain}': {source}")]
    Settings {
        /// The chain (or `foot_placement`).
        chain: String,
        /// What is wrong.
        source: IkError,
    },
    /// An aim chain with no joints or more than [`MAX_AIM_JOINTS`].
    #[error("IK chain '{chain}' has {count} joints; an aim chain takes 1 to {MAX_AIM_JOINTS}")]
    AimLength {
        /// The chain.
        chain: String,
        /// Its number of joints.
        count: usize,
    },
    /// More chains than a [`IkChainId`] can index.
    #[error("the rig has {count} chains; at most 65535 are supported")]
    TooManyChains {
        /// The number of chains.
        count: usize,
    },
    /// Foot placement is not well formed (same chain twice, a pelvis that is
    /// not above both legs, a negative height).
    #[error("foot_placement: {0}")]
    FootPlacement(String),
}

/// A chain of an [`IkRig`], by index (resolve names once with
/// [`IkRig::chain_id`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub struct IkChainId(pub(crate) u16);

impl IkChainId {
    /// The chain's index in the rig (its position in [`RawIkRig::chains`]).
    pub fn index(self) -> usize {
        self.0 as usize
    }
}

/// What kind of chain an [`IkChainId`] is.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum IkChainKind {
    /// Two-bone (target: where the end joint goes).
    TwoBone,
    /// Aim chain (target: the point to look at).
    Aim,
}

#[derive(Clone, Debug)]
pub(crate) struct TwoBoneChain<M: MathBackend> {
    pub joints: [usize; 3],
    pub pole: M::Vec3,
    pub mid_axis: M::Vec3,
    pub settings: TwoBoneIkSettings<M>,
}

#[derive(Clone, Debug)]
pub(crate) struct AimChain<M: MathBackend> {
    pub joints: Vec<usize>,
    pub pole: M::Vec3,
    pub settings: AimChainSettings<M>,
}

#[derive(Clone, Debug)]
pub(crate) enum Chain<M: MathBackend> {
    TwoBone(TwoBoneChain<M>),
    Aim(AimChain<M>),
}

/// Foot placement of an [`IkRig`], resolved.
#[derive(Clone, Debug, PartialEq)]
pub struct FootPlacement {
    pub(crate) legs: [IkChainId; 2],
    pub(crate) ankles: [usize; 2],
    pub(crate) pelvis: usize,
    pub(crate) foot_height: f32,
    pub(crate) max_step_up: f32,
    pub(crate) max_step_down: f32,
    pub(crate) contact_curves: Option<(String, String)>,
    pub(crate) align_to_ground: f32,
    pub(crate) max_foot_angle: f32,
}

impl FootPlacement {
    /// The leg chains, `[left, right]`.
    pub fn legs(&self) -> [IkChainId; 2] {
        self.legs
    }
    /// The ankle joints (the legs' end joints), `[left, right]`: where to
    /// query the ground.
    pub fn ankles(&self) -> [usize; 2] {
        self.ankles
    }
    /// The pelvis joint.
    pub fn pelvis(&self) -> usize {
        self.pelvis
    }
    /// Ankle height above the sole, metres.
    pub fn foot_height(&self) -> f32 {
        self.foot_height
    }
    /// Largest lift of a foot, metres.
    pub fn max_step_up(&self) -> f32 {
        self.max_step_up
    }
    /// Largest drop of a foot and of the pelvis, metres.
    pub fn max_step_down(&self) -> f32 {
        self.max_step_down
    }
    /// The contact curve names `(left, right)`, if the rig names them.
    pub fn contact_curves(&self) -> Option<(&str, &str)> {
        self.contact_curves.as_ref().map(|(l, r)| (l.as_str(), r.as_str()))
    }
}

/// A [`RawIkRig`] bound to one skeleton: joint indices, hinge axes and
/// settings resolved and validated once; immutable, shareable between every
/// character with that skeleton. Per-character inputs live in
/// [`IkTargets`].
#[derive(Clone, Debug)]
pub struct IkRig<M: MathBackend = GlamBackend> {
    pub(crate) chains: Vec<Chain<M>>,
    pub(crate) names: Vec<String>,
    pub(crate) foot: Option<FootPlacement>,
    pub(crate) look_at: Option<IkChainId>,
    pub(crate) joint_count: usize,
}

impl<M: MathBackend> IkRig<M> {
    /// The chain called `name` (resolve once, use the id every frame).
    pub fn chain_id(&self, name: &str) -> Option<IkChainId> {
        self.names.iter().position(|n| n == name).map(|i| IkChainId(i as u16))
    }
    /// A chain's name.
    pub fn chain_name(&self, id: IkChainId) -> Option<&str> {
        self.names.get(id.index()).map(String::as_str)
    }
    /// Every chain's id, in rig (solve) order.
    pub fn chain_ids(&self) -> impl Iterator<Item = IkChainId> + '_ {
        (0..self.chains.len()).map(|i| IkChainId(i as u16))
    }
    /// Number of chains.
    pub fn chain_count(&self) -> usize {
        self.chains.len()
    }
    /// A chain's kind.
    pub fn chain_kind(&self, id: IkChainId) -> Option<IkChainKind> {
        self.chains.get(id.index()).map(|c| match c {
            Chain::TwoBone(_) => IkChainKind::TwoBone,
            Chain::Aim(_) => IkChainKind::Aim,
        })
    }
    /// A chain's joints, root side first (`[start, mid, end]` for two-bone).
    pub fn chain_joints(&self, id: IkChainId) -> Option<&[usize]> {
        self.chains.get(id.index()).map(|c| match c {
            Chain::TwoBone(t) => &t.joints[..],
            Chain::Aim(a) => &a.joints[..],
        })
    }
    /// Foot placement, if the rig has it.
    pub fn foot_placement(&self) -> Option<&FootPlacement> {
        self.foot.as_ref()
    }
    /// The aim chain a look-at target drives (`look_at`, or the first aim
    /// chain), if any.
    pub fn look_at(&self) -> Option<IkChainId> {
        self.look_at
    }
    /// The number of joints of the skeleton it was built for.
    pub fn joint_count(&self) -> usize {
        self.joint_count
    }
    /// True when `id` is one of foot placement's legs (solved by it).
    pub(crate) fn is_leg(&self, index: usize) -> bool {
        self.foot.as_ref().is_some_and(|f| f.legs.iter().any(|l| l.index() == index))
    }
}

//! The per-character component: which glTF and state machine drive it, the
//! variables API for gameplay code, and a read-only status.

use crate::assets::{StateMachineAsset, TroMotionGltf};
use bevy::asset::Handle;
use bevy::ecs::component::Component;
use bevy::ecs::entity::Entity;
use bevy::math::Mat4;
use std::sync::Arc;
use tromotion_core::state_machine::{StateMachine, StateMachineContext, StateMachineInstance, Value, VariableError, VariableId};
use tromotion_core::{EventBuffer, RootMotion, Skeleton, Transform as Pose};

/// How the final joint matrices reach Bevy's skinning.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum WritebackMode {
    /// Fast (default): after transform propagation, joint `GlobalTransform`s
    /// are written from TroMotion's own model-space matrices (Bevy's skinning
    /// and skinned-mesh bounds read them). Joint `Transform`s are written only
    /// for joints with non-joint children ("sockets": a sword on a hand) or a
    /// [`Socket`] marker, so whatever hangs on them follows.
    #[default]
    GlobalTransforms,
    /// Compatible: every joint's local `Transform` is written before
    /// propagation, as bevy_animation does; Bevy recomputes the hierarchy.
    Transforms,
    /// Fastest: skinning matrices go straight into Bevy's skin uniforms in
    /// the render world (with the `render` feature), and the skeleton is taken
    /// out of Bevy's transform propagation: the `Transform` of each top-level
    /// skeleton node is parked in [`ParkedTransform`] (restored when the mode
    /// changes or the animator is removed), so Bevy neither propagates nor
    /// re-extracts the joints (except sockets, below). `pause_when_hidden`
    /// has no effect in this mode (the meshes are never frustum-culled), and a
    /// character riding on another character's socket is not moved.
    ///
    /// Sockets (joints with non-joint children, or a [`Socket`] marker) and
    /// everything below them still get `GlobalTransform`s, written by
    /// TroMotion. Other joints' `GlobalTransform`s are not updated: read
    /// joint positions from [`TroMotionAnimator::model_matrices`] instead.
    /// The skinned meshes get `NoFrustumCulling`, because Bevy computes
    /// skinned-mesh bounds from joint `GlobalTransform`s.
    SkinMatrices,
}

/// The `Transform` of a top-level skeleton node, parked while its character
/// uses [`WritebackMode::SkinMatrices`] (an entity without `Transform` is
/// skipped by Bevy's propagation, and so is everything below it).
#[derive(Component, Clone, Copy, Debug)]
pub struct ParkedTransform(pub bevy::prelude::Transform);

/// Where root motion goes.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum RootMotionTarget {
    /// Moves the character entity's `Transform`.
    #[default]
    Transform,
    /// Only reported (in [`RootMotionDelta`] and a [`crate::RootMotionMessage`]),
    /// e.g. for a physics character controller.
    Report,
}

/// Marks a joint entity whose `Transform` must stay in sync in
/// [`WritebackMode::GlobalTransforms`] mode (joints with non-joint children
/// are detected automatically).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct Socket;

/// Put on a joint entity at bind time: which character and joint it is.
#[derive(Component, Clone, Copy, Debug)]
pub struct JointOf {
    /// The character entity.
    pub character: Entity,
    /// The skeleton joint index.
    pub joint: u16,
}

/// The root motion of the last update, in the character's local frame.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct RootMotionDelta(pub RootMotion);

/// Drives a character from a glTF file's skeleton and a RON state machine.
///
/// Spawn it on the entity that also spawns the glTF scene (`WorldAssetRoot`);
/// once the scene and both assets are loaded the plugin binds the skeleton's
/// joints to the spawned joint entities by name and path.
///
/// ```ignore
/// commands.spawn((
///     WorldAssetRoot(asset_server.load(GltfAssetLabel::Scene(0).from_asset("character.glb"))),
///     TroMotionAnimator::new(asset_server.load("character.glb"), asset_server.load("character.sm.ron")),
/// ));
/// // gameplay:
/// animator.set_float("speed", 3.0);
/// animator.set_trigger("jump");
/// ```
#[derive(Component)]
pub struct TroMotionAnimator {
    /// The glTF, as imported by TroMotion (same file as the scene).
    pub gltf: Handle<TroMotionGltf>,
    /// The state machine.
    pub machine: Handle<StateMachineAsset>,
    /// Which skin of the glTF (default 0).
    pub skeleton: usize,
    /// How joint matrices are written back.
    pub writeback: WritebackMode,
    /// Where root motion goes.
    pub root_motion: RootMotionTarget,
    /// Skip updates entirely (the pose holds).
    pub paused: bool,
    /// Playback speed multiplier for this character.
    pub time_scale: f32,
    /// Play clips authored for another character: the state machine is
    /// written for the source glTF's skeleton and clips, which are retargeted
    /// onto this character's skeleton (humanoid name matching, rotations
    /// relative to each rest pose, hips translation scaled by hip height).
    pub retarget_from: Option<RetargetSource>,
    pub(crate) pending: Vec<(String, Pending)>,
    pub(crate) bound: Option<Box<Bound>>,
    pub(crate) error: Option<String>,
}

/// The character whose clips (and state machine) a retargeted character plays.
#[derive(Clone, Debug)]
pub struct RetargetSource {
    /// The glTF the clips come from.
    pub gltf: Handle<TroMotionGltf>,
    /// Which of its skins the clips are animated on.
    pub skeleton: usize,
    /// Align the bones first (see `RawRetargetMap::align_bone_directions`):
    /// for rigs whose rest poses differ (knees bent the other way, A-pose
    /// against T-pose), the target's bones then follow the source's bone
    /// directions. Off: rotations relative to each rest pose.
    pub align_bone_directions: bool,
}

#[derive(Clone, Debug)]
pub(crate) enum Pending {
    Float(f32),
    Bool(bool),
    Int(i32),
    Trigger,
}

/// A skinned mesh driven by a bound skeleton (for [`WritebackMode::SkinMatrices`]).
#[cfg_attr(not(feature = "render"), allow(dead_code))]
pub(crate) struct SkinMesh {
    pub entity: Entity,
    /// The skeleton joint of each of the mesh's skin joints.
    pub joints: Vec<u16>,
    /// The mesh's own inverse bind matrices when they differ from the
    /// skeleton's (another skin over the same joints, e.g. clothing).
    pub inverse_binds: Option<Vec<Mat4>>,
}

/// Runtime state of a bound character.
pub(crate) struct Bound {
    pub machine: Arc<StateMachine>,
    pub skeleton: Arc<Skeleton>,
    pub instance: StateMachineInstance,
    pub context: StateMachineContext,
    pub pose: Vec<Pose>,
    pub model: Vec<Mat4>,
    /// Joint entity per skeleton joint.
    pub joints: Vec<Entity>,
    /// Joints whose local `Transform` is written in fast mode.
    pub sockets: Vec<u16>,
    /// The character's skinned mesh entities (for pausing when hidden).
    #[cfg_attr(not(feature = "render"), allow(dead_code))]
    pub meshes: Vec<Entity>,
    /// Skinned meshes driven by this skeleton, with the skeleton joint of each
    /// of their skin joints (for [`WritebackMode::SkinMatrices`]).
    #[cfg_attr(not(feature = "render"), allow(dead_code))]
    pub skin_meshes: Vec<SkinMesh>,
    /// Model-space skinning matrices (`model × inverse bind`), skeleton order
    /// ([`WritebackMode::SkinMatrices`] only).
    pub skinning: Vec<Mat4>,
    /// World-space skinning matrices, skeleton order (SkinMatrices only).
    #[cfg_attr(not(feature = "render"), allow(dead_code))]
    pub skin_world: Vec<Mat4>,
    /// The character's world matrix the skin matrices were made with.
    #[cfg_attr(not(feature = "render"), allow(dead_code))]
    pub skin_root: Mat4,
    /// True while the top-level skeleton nodes' `Transform`s are parked.
    pub parked: bool,
    pub events: EventBuffer,
    pub root_delta: RootMotion,
    /// Accumulated time not yet simulated (level of detail).
    pub pending_dt: f32,
    /// Frames until the next update (level of detail).
    pub countdown: u32,
    /// True when this frame produced a new pose.
    pub updated: bool,
    /// Write the joints this frame even without a new pose (set at bind and
    /// when the writeback mode changes; cleared after `WriteGlobals`).
    pub force_write: bool,
}

impl TroMotionAnimator {
    /// An animator for `gltf` driven by `machine`.
    pub fn new(gltf: Handle<TroMotionGltf>, machine: Handle<StateMachineAsset>) -> Self {
        Self {
            gltf,
            machine,
            skeleton: 0,
            writeback: WritebackMode::default(),
            root_motion: RootMotionTarget::default(),
            paused: false,
            time_scale: 1.0,
            retarget_from: None,
            pending: Vec::new(),
            bound: None,
            error: None,
        }
    }
    /// Uses skin `index` of the glTF.
    pub fn with_skeleton(mut self, index: usize) -> Self {
        self.skeleton = index;
        self
    }
    /// Plays the clips of skin `skin` of `source` (and a state machine written
    /// for it) on this character, retargeted (see
    /// [`TroMotionAnimator::retarget_from`]).
    pub fn with_retarget_from(mut self, source: Handle<TroMotionGltf>, skin: usize) -> Self {
        self.retarget_from = Some(RetargetSource { gltf: source, skeleton: skin, align_bone_directions: false });
        self
    }
    /// Sets the writeback mode.
    pub fn with_writeback(mut self, mode: WritebackMode) -> Self {
        self.writeback = mode;
        self
    }
    /// Sets where root motion goes.
    pub fn with_root_motion(mut self, target: RootMotionTarget) -> Self {
        self.root_motion = target;
        self
    }

    fn set(&mut self, name: &str, value: Pending) -> Result<(), VariableError> {
        match &mut self.bound {
            Some(b) => {
                let m = &b.machine;
                match value {
                    Pending::Float(x) => b.instance.set_float(m, name, x),
                    Pending::Bool(x) => b.instance.set_bool(m, name, x),
                    Pending::Int(x) => b.instance.set_int(m, name, x),
                    Pending::Trigger => b.instance.set_trigger(m, name),
                }
            }
            None => {
                // Not bound yet: applied (and checked) when the character binds.
                self.pending.retain(|(n, _)| n != name);
                self.pending.push((name.to_owned(), value));
                Ok(())
            }
        }
    }
    /// Sets a float variable (checked once bound; queued before).
    pub fn set_float(&mut self, name: &str, value: f32) -> Result<(), VariableError> {
        self.set(name, Pending::Float(value))
    }
    /// Sets a bool variable.
    pub fn set_bool(&mut self, name: &str, value: bool) -> Result<(), VariableError> {
        self.set(name, Pending::Bool(value))
    }
    /// Sets an int variable.
    pub fn set_int(&mut self, name: &str, value: i32) -> Result<(), VariableError> {
        self.set(name, Pending::Int(value))
    }
    /// Fires a trigger.
    pub fn set_trigger(&mut self, name: &str) -> Result<(), VariableError> {
        self.set(name, Pending::Trigger)
    }
    /// Resolves a variable name once (after binding) for [`Self::set_by_id`].
    pub fn variable_id(&self, name: &str) -> Option<VariableId> {
        self.bound.as_ref().and_then(|b| b.machine.variable_id(name))
    }
    /// Sets a variable by id: no name lookup, the per-frame way.
    pub fn set_by_id(&mut self, id: VariableId, value: Value) -> Result<(), VariableError> {
        match &mut self.bound {
            Some(b) => b.instance.set_by_id(id, value),
            None => Err(VariableError::BadId(u16::MAX)),
        }
    }
    /// A variable's current value.
    pub fn get(&self, name: &str) -> Option<Value> {
        self.bound.as_ref().and_then(|b| b.instance.get(&b.machine, name))
    }

    /// True once bound to its joints and state machine.
    pub fn is_bound(&self) -> bool {
        self.bound.is_some()
    }
    /// Why binding or the last hot reload failed, if it did.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
    /// Number of state machine layers (0 until bound).
    pub fn layer_count(&self) -> usize {
        self.bound.as_ref().map_or(0, |b| b.machine.layer_count())
    }
    /// World-space skinning matrices (`character × model × inverse bind`), by
    /// skeleton joint, in [`WritebackMode::SkinMatrices`] (what goes into
    /// Bevy's skin uniforms); `None` in the other modes or before binding.
    pub fn world_skinning_matrices(&self) -> Option<&[Mat4]> {
        let b = self.bound.as_ref()?;
        (self.writeback == WritebackMode::SkinMatrices && b.parked).then_some(b.skin_world.as_slice())
    }
    /// The current state's name in `layer`.
    pub fn current_state(&self, layer: usize) -> Option<&str> {
        let b = self.bound.as_ref()?;
        let status = b.instance.layer_status(layer)?;
        b.machine.state_name(layer, status.state)
    }
    /// `(from state, progress 0..1)` of the transition blending in `layer`.
    pub fn transition(&self, layer: usize) -> Option<(Option<&str>, f32)> {
        let b = self.bound.as_ref()?;
        let status = b.instance.layer_status(layer)?;
        let (_, progress) = status.transition?;
        Some((status.source_state.and_then(|s| b.machine.state_name(layer, s)), progress))
    }
    /// The layer's name.
    pub fn layer_name(&self, layer: usize) -> Option<&str> {
        self.bound.as_ref().and_then(|b| b.machine.layer_name(layer))
    }
    /// Every variable with its value.
    pub fn variables(&self) -> Vec<(String, Value)> {
        self.bound.as_ref().map_or_else(Vec::new, |b| b.machine.variable_names().map(str::to_owned).zip(b.instance.values().iter().copied()).collect())
    }
    /// The last evaluated local pose (skeleton joint order).
    pub fn local_pose(&self) -> Option<&[Pose]> {
        self.bound.as_ref().map(|b| &*b.pose)
    }
    /// The last model-space joint matrices (relative to the character entity).
    pub fn model_matrices(&self) -> Option<&[Mat4]> {
        self.bound.as_ref().map(|b| &*b.model)
    }
    /// The joint entities, by skeleton joint (after binding).
    pub fn joint_entities(&self) -> Option<&[Entity]> {
        self.bound.as_ref().map(|b| &*b.joints)
    }
    /// The bound skeleton.
    pub fn skeleton(&self) -> Option<&Skeleton> {
        self.bound.as_ref().map(|b| &*b.skeleton)
    }
}

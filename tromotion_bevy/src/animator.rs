//! The user-facing component: which glTF and state machine drive a
//! character, its settings, and the variable / trigger API for gameplay code.
//! What the plugin computes lives in [`crate::TroMotionRuntime`], inserted at
//! bind time.

use crate::assets::{StateMachineAsset, TroMotionGltf};
use bevy::asset::Handle;
use bevy::ecs::component::Component;
use bevy::ecs::entity::Entity;
use std::sync::Arc;
use tromotion_core::state_machine::{StateMachine, Value, VariableError, VariableId};
use tromotion_core::RootMotion;

/// How the final joint matrices reach Bevy's skinning.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum WritebackMode {
    /// Fastest (default): skinning matrices go straight into Bevy's skin
    /// uniforms in the render world (with the `render` feature), and the
    /// skeleton is taken out of Bevy's transform propagation: the `Transform`
    /// of each top-level skeleton node is parked in [`ParkedTransform`]
    /// (restored when the mode changes or the animator is removed), so Bevy
    /// neither propagates nor re-extracts the joints. The skinned meshes'
    /// `Aabb`s are computed from the skinning matrices (Bevy's per-joint
    /// bounds of the mesh), so frustum culling and `pause_when_hidden` work.
    ///
    /// Sockets (joints with non-joint children, or a [`Socket`] marker) and
    /// everything below them still get `GlobalTransform`s, written by
    /// TroMotion. Other joints' `GlobalTransform`s are not updated: read
    /// joint positions from [`crate::TroMotionRuntime::model_matrices`]. A
    /// character riding on another character's socket is not moved.
    #[default]
    SkinMatrices,
    /// After transform propagation, joint `GlobalTransform`s are written from
    /// TroMotion's own model-space matrices (Bevy's skin extraction and
    /// skinned-mesh bounds read them). Joint `Transform`s are written only
    /// for sockets, so whatever hangs on them follows.
    GlobalTransforms,
    /// Compatible: every joint's local `Transform` is written before
    /// propagation, as bevy_animation does; Bevy recomputes the hierarchy.
    Transforms,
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

/// Marks a joint entity whose transform must stay in sync for what hangs
/// on it (joints with non-joint children are detected automatically).
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct Socket;

/// Put on a joint entity at bind time: which character and joint it is.
#[derive(Component, Clone, Copy, Debug, PartialEq, Eq)]
pub struct JointOf {
    /// The character entity.
    pub character: Entity,
    /// The skeleton joint index.
    pub joint: u16,
}

/// The root motion of the last update, in the character's local frame
/// (written only when it changes).
#[derive(Component, Clone, Copy, Debug, Default, PartialEq)]
pub struct RootMotionDelta(pub RootMotion);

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

/// A variable change waiting for the next update.
#[derive(Clone, Debug, PartialEq)]
pub(crate) enum Pending {
    /// Before binding: by name, checked when the character binds.
    Named(String, Value),
    /// After binding: checked, by id.
    Id(VariableId, Value),
}

/// Drives a character from a glTF file's skeleton and a RON state machine.
///
/// Spawn it on the entity that also spawns the glTF scene (`WorldAssetRoot`);
/// once the scene and both assets are loaded the plugin binds the skeleton's
/// joints to the spawned joint entities by name and path and inserts a
/// [`crate::TroMotionRuntime`] beside it (read state, poses and matrices
/// there).
///
/// Variables set here are checked at once (after binding) and applied at
/// the start of the next update, in order. Gameplay code that takes
/// `&mut TroMotionAnimator` marks it changed; the plugin itself writes to it
/// only when a character binds, rebinds or fails to.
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
    pub(crate) pending: Vec<Pending>,
    /// The compiled machine variables are checked against (set at bind).
    pub(crate) compiled: Option<Arc<StateMachine>>,
    pub(crate) error: Option<String>,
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
            compiled: None,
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

    fn queue(&mut self, change: Pending) {
        // One pending value per variable (triggers fire once however often
        // they are set), so the queue is bounded by the variable count.
        let same = |p: &Pending| match (p, &change) {
            (Pending::Named(a, _), Pending::Named(b, _)) => a == b,
            (Pending::Id(a, _), Pending::Id(b, _)) => a == b,
            _ => false,
        };
        match self.pending.iter_mut().find(|p| same(p)) {
            Some(slot) => *slot = change,
            None => self.pending.push(change),
        }
    }
    fn set(&mut self, name: &str, value: Value) -> Result<(), VariableError> {
        match &self.compiled {
            Some(machine) => {
                let id = machine.check_value(name, value)?;
                self.queue(Pending::Id(id, value));
            }
            // Not bound yet: applied (and checked) when the character binds.
            None => self.queue(Pending::Named(name.to_owned(), value)),
        }
        Ok(())
    }
    /// Sets a float variable (checked once bound; queued before).
    pub fn set_float(&mut self, name: &str, value: f32) -> Result<(), VariableError> {
        self.set(name, Value::Float(value))
    }
    /// Sets a bool variable.
    pub fn set_bool(&mut self, name: &str, value: bool) -> Result<(), VariableError> {
        self.set(name, Value::Bool(value))
    }
    /// Sets an int variable.
    pub fn set_int(&mut self, name: &str, value: i32) -> Result<(), VariableError> {
        self.set(name, Value::Int(value))
    }
    /// Fires a trigger.
    pub fn set_trigger(&mut self, name: &str) -> Result<(), VariableError> {
        self.set(name, Value::Trigger(true))
    }
    /// Resolves a variable name once (after binding) for [`Self::set_by_id`].
    pub fn variable_id(&self, name: &str) -> Option<VariableId> {
        self.compiled.as_ref().and_then(|m| m.variable_id(name))
    }
    /// Sets a variable by id: no name lookup, the per-frame way. The type is
    /// checked when the change is applied (a wrong type is logged there).
    pub fn set_by_id(&mut self, id: VariableId, value: Value) -> Result<(), VariableError> {
        let Some(machine) = &self.compiled else { return Err(VariableError::BadId(u16::MAX)) };
        if id.index() >= machine.variable_count() {
            return Err(VariableError::BadId(id.index().min(u16::MAX as usize) as u16));
        }
        if let Value::Float(x) = value {
            if !x.is_finite() {
                return Err(VariableError::NotFinite { name: format!("#{}", id.index()), value: x });
            }
        }
        self.queue(Pending::Id(id, value));
        Ok(())
    }
    /// True once bound to its joints and state machine.
    pub fn is_bound(&self) -> bool {
        self.compiled.is_some()
    }
    /// Why binding or the last hot reload failed, if it did.
    pub fn error(&self) -> Option<&str> {
        self.error.as_deref()
    }
    /// The compiled state machine (after binding).
    pub fn state_machine(&self) -> Option<&Arc<StateMachine>> {
        self.compiled.as_ref()
    }
}

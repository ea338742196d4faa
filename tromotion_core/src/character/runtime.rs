//! [`CharacterRuntime`]: everything one playing character needs per frame,
//! and [`CharacterRuntime::run_frame`], the per-frame path of the whole
//! library — state machine (or montage) update, evaluation into the local
//! pose, local-to-model, the IK post-process, skinning matrices (when built
//! with [`SkinningOutput::ModelSpace`]) — in one
//! function, top to bottom. Engines (the Bevy plugin), the CLI's `simulate`,
//! the benchmarks and the examples all run characters through it.

use super::driver::CharacterDriver;
use super::ik_stage::CharacterIk;
use crate::events::{EventBuffer, FiredEvent};
use crate::ground::GroundQuery;
use crate::local_to_model::LocalToModelJob;
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::RootMotion;
use crate::sampling::JobError;
use crate::skeleton::Skeleton;
use crate::skinning::SkinningMatricesJob;
use crate::state_machine::{StateMachine, StateMachineInstance};
use crate::transform::JointTransform;
use std::sync::Arc;

/// Events one frame can hold before further ones are counted as dropped
/// ([`EventBuffer::dropped`]).
pub const EVENT_CAPACITY: usize = 16;

/// Whether a character keeps a skinning-matrix buffer
/// (`local_to_model × inverse bind`, by skeleton joint) and fills it every
/// frame. Chosen when the runtime is built
/// ([`CharacterRuntime::with_skinning`]); [`CharacterRuntime::new`] starts
/// with [`SkinningOutput::None`].
///
/// | setting | buffer | who wants it |
/// | --- | --- | --- |
/// | [`SkinningOutput::ModelSpace`] | `joints × Mat4` | CPU skinning ([`crate::CpuSkinningJob`]), an engine that uploads a model-space palette, `tromotion simulate`, the benchmarks |
/// | [`SkinningOutput::None`] | none | an engine that skins from joint transforms, or that makes its own skin rows from [`Frame::local_to_model`] and [`Skeleton::inverse_bind_matrices`] in one pass (the Bevy plugin: `placement × model × inverse bind`) |
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub enum SkinningOutput {
    /// No skinning-matrix buffer and no skinning stage:
    /// [`Frame::skinning`] and [`CharacterRuntime::skinning_matrices`] are
    /// `None`.
    #[default]
    None,
    /// Model-space skinning matrices (`local_to_model × inverse bind`) every
    /// updated frame, in [`Frame::skinning`].
    ModelSpace,
}

/// Where the character stands this frame, for the stages that work in world
/// space (IK targets and ground): the parent's world matrix and the
/// character's own local transform *before* this frame's root motion.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Placement<M: MathBackend = GlamBackend> {
    /// World matrix of the character's parent (identity without a parent).
    pub parent_to_world: M::Mat4,
    /// The character's transform relative to its parent.
    pub local: JointTransform<M>,
    /// True when this frame's root motion will move `local` (so the IK sees
    /// the character where it will be drawn); false when root motion is only
    /// reported (e.g. to a physics controller).
    pub moved_by_root_motion: bool,
}

impl<M: MathBackend> Placement<M> {
    /// A character at `local` with no parent, moved by its root motion.
    pub fn at(local: JointTransform<M>) -> Self {
        Self { parent_to_world: M::mat4_identity(), local, moved_by_root_motion: true }
    }
}

/// The inputs of one frame.
#[derive(Clone, Copy)]
pub struct FrameInput<'a, M: MathBackend = GlamBackend> {
    /// Game time since the last frame, in seconds, after the character's
    /// time scale. Negative or non-finite times count as 0.
    pub delta_seconds: f32,
    /// Level of detail: the pose is recomputed every `update_interval`
    /// frames (1 or 0: every frame); skipped frames accumulate their time, so
    /// playback speed does not change.
    pub update_interval: u32,
    /// Where the character stands (world-space IK inputs). `None`: model
    /// space is world space.
    pub placement: Option<Placement<M>>,
    /// The ground for foot placement (`None`: feet stay as animated).
    pub ground: Option<&'a dyn GroundQuery<M>>,
}

impl<M: MathBackend> FrameInput<'_, M> {
    /// A frame of `delta_seconds`, updated, with no placement and no ground.
    pub fn new(delta_seconds: f32) -> Self {
        Self { delta_seconds, update_interval: 1, placement: None, ground: None }
    }
}

/// What a frame produced, for the engine.
pub struct Frame<'a, M: MathBackend = GlamBackend> {
    /// False when level of detail skipped this frame (the buffers hold the
    /// last pose, no events, no root motion).
    pub updated: bool,
    /// This frame's root motion in the character's frame (identity when skipped).
    pub root_motion: RootMotion<M>,
    /// Events fired this frame, in order.
    pub events: &'a [FiredEvent],
    /// The local pose (skeleton joint order).
    pub local_pose: &'a [JointTransform<M>],
    /// Model-space joint matrices.
    pub local_to_model: &'a [M::Mat4],
    /// Model-space skinning matrices (`local_to_model × inverse bind`, by
    /// skeleton joint) with [`SkinningOutput::ModelSpace`]; `None` when the
    /// runtime was built with [`SkinningOutput::None`] (no such buffer).
    pub skinning: Option<&'a [M::Mat4]>,
    /// True when the IK stage failed with an error it had not reported
    /// before ([`CharacterIk::last_error`]); the pose is then as animated.
    pub new_ik_error: bool,
}

/// Why a frame could not run. Only buffers resized from outside or a driver
/// built for another skeleton cause it: build the runtime with
/// [`CharacterRuntime::new`] and replace drivers with
/// [`CharacterRuntime::set_driver`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CharacterError {
    /// Evaluation or a matrix job refused its buffers.
    #[error("character frame: {0}")]
    Job(#[from] JobError),
}

/// One playing character: skeleton, motion source, pose and matrix buffers,
/// IK post-process, events and root motion. Allocated once
/// ([`CharacterRuntime::new`]); [`CharacterRuntime::run_frame`] allocates
/// nothing and looks nothing up by name.
pub struct CharacterRuntime<M: MathBackend = GlamBackend> {
    skeleton: Arc<Skeleton<M>>,
    driver: CharacterDriver<M>,
    /// Boxed: most characters have none, and it is large.
    ik: Option<Box<CharacterIk<M>>>,
    pose: Vec<JointTransform<M>>,
    local_to_model: Vec<M::Mat4>,
    /// `Some` exactly with [`SkinningOutput::ModelSpace`].
    skinning: Option<Vec<M::Mat4>>,
    events: EventBuffer,
    root_motion: RootMotion<M>,
    pending_seconds: f32,
    countdown: u32,
}

impl<M: MathBackend> CharacterRuntime<M> {
    /// A character on `skeleton` driven by `driver`, in the rest pose, with
    /// [`SkinningOutput::None`] (see [`CharacterRuntime::with_skinning`]).
    pub fn new(skeleton: Arc<Skeleton<M>>, driver: CharacterDriver<M>) -> Self {
        let n = skeleton.joint_count();
        let pose = skeleton.rest_pose().to_vec();
        let mut local_to_model = vec![M::mat4_identity(); n];
        let _ = LocalToModelJob { skeleton: &skeleton, input: &pose, output: &mut local_to_model }.run();
        Self {
            skeleton,
            driver,
            ik: None,
            pose,
            local_to_model,
            skinning: None,
            events: EventBuffer::with_capacity(EVENT_CAPACITY),
            root_motion: RootMotion::identity(),
            pending_seconds: 0.0,
            countdown: 0,
        }
    }
    /// The same character with the skinning stage `output` (builder, at
    /// build time: allocates the buffer for [`SkinningOutput::ModelSpace`]
    /// and fills it from the current pose at once; frees it for
    /// [`SkinningOutput::None`]).
    pub fn with_skinning(mut self, output: SkinningOutput) -> Self {
        self.skinning = match output {
            SkinningOutput::None => None,
            SkinningOutput::ModelSpace => {
                let mut skinning = vec![M::mat4_identity(); self.skeleton.joint_count()];
                let _ = SkinningMatricesJob { skeleton: &self.skeleton, local_to_model: &self.local_to_model, output: &mut skinning }.run();
                Some(skinning)
            }
        };
        self
    }
    /// The skinning stage this runtime was built with.
    pub fn skinning_output(&self) -> SkinningOutput {
        if self.skinning.is_some() {
            SkinningOutput::ModelSpace
        } else {
            SkinningOutput::None
        }
    }
    /// A character driven by `machine` from its initial state.
    pub fn with_state_machine(skeleton: Arc<Skeleton<M>>, machine: Arc<StateMachine<M>>) -> Self {
        let driver = CharacterDriver::state_machine(machine, &skeleton);
        Self::new(skeleton, driver)
    }

    /// Runs one frame: the per-frame path. See [`FrameInput`] and [`Frame`].
    pub fn run_frame(&mut self, input: &FrameInput<'_, M>) -> Result<Frame<'_, M>, CharacterError> {
        self.events.clear();
        self.root_motion = RootMotion::identity();

        // 1. Clock: level of detail accumulates time and runs every `interval` frames.
        if input.delta_seconds.is_finite() {
            self.pending_seconds += input.delta_seconds.max(0.0);
        }
        if self.countdown > 0 {
            self.countdown -= 1;
            return Ok(self.frame(false, false));
        }
        self.countdown = input.update_interval.max(1) - 1;
        let dt_seconds = core::mem::take(&mut self.pending_seconds);

        // 2. Update: transitions, clip times, events and root motion.
        self.root_motion = self.driver.update(&self.skeleton, dt_seconds, &mut self.events);

        // 3. Evaluate: sampling, blend spaces, cross-fades and layers into the local pose.
        self.driver.evaluate(&self.skeleton, &mut self.pose)?;

        // 4. Local to model.
        LocalToModelJob { skeleton: &self.skeleton, input: &self.pose, output: &mut self.local_to_model }.run()?;

        // 5. IK post-process, in the space the character is drawn in this
        //    frame (root motion applied as the engine will apply it).
        let mut new_ik_error = false;
        if let Some(ik) = &mut self.ik {
            let model_to_world = match &input.placement {
                Some(p) => {
                    let mut local = p.local;
                    if p.moved_by_root_motion {
                        self.root_motion.apply_to(&mut local);
                    }
                    M::mat4_mul(&p.parent_to_world, &local.to_matrix())
                }
                None => M::mat4_identity(),
            };
            new_ik_error = ik.run(&self.skeleton, &model_to_world, self.driver.machine(), input.ground, &mut self.pose, &mut self.local_to_model);
        }

        // 6. Skinning matrices (model space × inverse bind), when the engine
        //    takes them (`SkinningOutput::ModelSpace`).
        if let Some(skinning) = &mut self.skinning {
            SkinningMatricesJob { skeleton: &self.skeleton, local_to_model: &self.local_to_model, output: skinning }.run()?;
        }
        Ok(self.frame(true, new_ik_error))
    }

    fn frame(&self, updated: bool, new_ik_error: bool) -> Frame<'_, M> {
        Frame {
            updated,
            root_motion: self.root_motion,
            events: self.events.events(),
            local_pose: &self.pose,
            local_to_model: &self.local_to_model,
            skinning: self.skinning.as_deref(),
            new_ik_error,
        }
    }

    /// Adds (or replaces, or removes) the IK post-process. Its contact
    /// curves are bound to the current state machine.
    pub fn set_ik(&mut self, ik: Option<CharacterIk<M>>) {
        self.ik = ik.map(Box::new);
        let machine = self.driver.machine().map(|(m, _)| m);
        if let Some(ik) = &mut self.ik {
            ik.bind_curves(machine);
        }
    }
    /// Replaces the motion source (e.g. a hot-reloaded machine, with the
    /// instance restored from a snapshot). The pose is kept until the next
    /// frame; the IK's contact curves are rebound.
    pub fn set_driver(&mut self, driver: CharacterDriver<M>) {
        self.driver = driver;
        let machine = self.driver.machine().map(|(m, _)| m);
        if let Some(ik) = &mut self.ik {
            ik.bind_curves(machine);
        }
    }

    /// The skeleton.
    pub fn skeleton(&self) -> &Arc<Skeleton<M>> {
        &self.skeleton
    }
    /// The motion source.
    pub fn driver(&self) -> &CharacterDriver<M> {
        &self.driver
    }
    /// The motion source, to play montages or restore snapshots.
    pub fn driver_mut(&mut self) -> &mut CharacterDriver<M> {
        &mut self.driver
    }
    /// The state machine and this character's instance (state machine driver only).
    pub fn state_machine(&self) -> Option<(&Arc<StateMachine<M>>, &StateMachineInstance<M>)> {
        match &self.driver {
            CharacterDriver::StateMachine { machine, instance, .. } => Some((machine, instance)),
            CharacterDriver::Montage { .. } => None,
        }
    }
    /// The state machine and a mutable instance, to set variables.
    pub fn state_machine_mut(&mut self) -> Option<(&Arc<StateMachine<M>>, &mut StateMachineInstance<M>)> {
        match &mut self.driver {
            CharacterDriver::StateMachine { machine, instance, .. } => Some((machine, instance)),
            CharacterDriver::Montage { .. } => None,
        }
    }
    /// The IK post-process.
    pub fn ik(&self) -> Option<&CharacterIk<M>> {
        self.ik.as_deref()
    }
    /// The IK post-process, to set targets.
    pub fn ik_mut(&mut self) -> Option<&mut CharacterIk<M>> {
        self.ik.as_deref_mut()
    }
    /// The last local pose.
    pub fn local_pose(&self) -> &[JointTransform<M>] {
        &self.pose
    }
    /// The last model-space joint matrices.
    pub fn local_to_model(&self) -> &[M::Mat4] {
        &self.local_to_model
    }
    /// The last model-space skinning matrices; `None` with
    /// [`SkinningOutput::None`].
    pub fn skinning_matrices(&self) -> Option<&[M::Mat4]> {
        self.skinning.as_deref()
    }
    /// The last frame's events.
    pub fn events(&self) -> &EventBuffer {
        &self.events
    }
    /// The last frame's root motion.
    pub fn root_motion(&self) -> RootMotion<M> {
        self.root_motion
    }
    /// Bytes owned by this character, counting `Vec` capacities: pose,
    /// matrices, events, the driver's instance and scratch, the IK inputs.
    /// Shared data (skeleton, machine, clips, rig) is not counted.
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        size_of::<Self>()
            + self.pose.capacity() * size_of::<JointTransform<M>>()
            + (self.local_to_model.capacity() + self.skinning.as_ref().map_or(0, Vec::capacity)) * size_of::<M::Mat4>()
            + self.events.capacity() * size_of::<FiredEvent>()
            + self.driver.heap_bytes()
            + self.ik.as_ref().map_or(0, |ik| core::mem::size_of::<CharacterIk<M>>() + ik.heap_bytes())
    }
}

#[cfg(all(test, feature = "glam", feature = "ron"))]
mod tests {
    use super::*;
    use crate::{RawClip, RawJoint, RawSkeleton};
    use glam::{Mat4, Quat, Vec3};

    fn character() -> CharacterRuntime {
        let mut raw = RawSkeleton::<GlamBackend>::new();
        let rest = |x: f32| JointTransform { translation: Vec3::new(x, 1.0, 0.0), rotation: Quat::from_rotation_z(0.3), scale: Vec3::ONE };
        raw.joints.push(RawJoint { name: "root".into(), parent: None, rest: rest(0.0), inverse_bind: Some(Mat4::from_translation(Vec3::new(0.0, -1.0, 0.0))) });
        raw.joints.push(RawJoint { name: "arm".into(), parent: Some(0), rest: rest(0.5), inverse_bind: Some(Mat4::from_rotation_x(0.4) * Mat4::from_translation(Vec3::new(-0.5, -2.0, 0.0))) });
        let skeleton = Arc::new(raw.build().unwrap());
        let clip = RawClip::<GlamBackend>::new("still", 1.0).build(2).unwrap();
        let machine = StateMachine::from_ron(r#"(layers: [(name: "base", initial: "A", states: [(name: "A", motion: Clip((clip: "still")))])])"#, "inline.sm.ron", &skeleton, &[clip]).unwrap();
        CharacterRuntime::with_state_machine(skeleton, Arc::new(machine))
    }

    #[test]
    fn skinning_stage_is_chosen_at_build_time() {
        // Default: no buffer, and the frame says so.
        let mut none = character();
        assert_eq!(none.skinning_output(), SkinningOutput::None);
        assert!(none.run_frame(&FrameInput::new(0.1)).unwrap().skinning.is_none());
        assert!(none.skinning_matrices().is_none());
        // ModelSpace: model × inverse bind every frame, for every joint.
        let mut with = character().with_skinning(SkinningOutput::ModelSpace);
        assert_eq!(with.skinning_output(), SkinningOutput::ModelSpace);
        assert_eq!(with.skinning_matrices().map(<[_]>::len), Some(2), "filled at build time");
        let frame = with.run_frame(&FrameInput::new(0.1)).unwrap();
        let skinning = frame.skinning.expect("ModelSpace keeps skinning matrices").to_vec();
        let model = frame.local_to_model.to_vec();
        let ibm = with.skeleton().inverse_bind_matrices().to_vec();
        for j in 0..2 {
            assert!(skinning[j].abs_diff_eq(model[j] * ibm[j], 1e-6), "joint {j}");
        }
        assert!(!skinning[1].abs_diff_eq(model[1], 1e-3), "the inverse bind is applied");
        // The buffer is the whole memory difference; going back frees it.
        assert_eq!(with.memory_bytes() - none.memory_bytes(), 2 * core::mem::size_of::<Mat4>());
        let back = with.with_skinning(SkinningOutput::None);
        assert_eq!(back.memory_bytes(), none.memory_bytes());
        assert!(back.skinning_matrices().is_none());
    }
}

//! The IK post-process of a [`super::CharacterRuntime`]: the rig's inputs
//! given in world space (chain targets, the look-at point, the ground under
//! each foot), turned into model space with the character's placement for
//! this frame, then [`IkRigJob`] on the pose and model matrices.

use crate::ground::GroundQuery;
use crate::ik::rig::{Foot, IkChainId, IkRig, IkRigJob, IkTargets};
use crate::ik::IkError;
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use crate::state_machine::{CurveBinding, StateMachine, StateMachineInstance};
use crate::transform::JointTransform;
use std::sync::Arc;

/// What the IK aimed for and did to one foot in the last frame, for
/// debugging and checks. Positions in the placement's (world) space.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FootStatus<M: MathBackend = GlamBackend> {
    /// Height of the ground under the animated ankle; `None` without ground there.
    pub ground: Option<f32>,
    /// The ankle height above that ground foot placement aimed for:
    /// `max(animated ankle height, foot_height)` before the step limits.
    pub wanted_clearance: f32,
    /// Position of the ankle as animated (before the stage).
    pub animated_ankle: M::Vec3,
    /// Position of the ankle after the stage.
    pub ankle: M::Vec3,
}

impl<M: MathBackend> Default for FootStatus<M> {
    fn default() -> Self {
        let zero = M::vec3(0.0, 0.0, 0.0);
        Self { ground: None, wanted_clearance: 0.0, animated_ankle: zero, ankle: zero }
    }
}

/// A rig bound to one character, with its world-space inputs.
///
/// Targets set here are kept until changed; each frame they are converted to
/// model space with the frame's placement. Weights are clamped to `0..=1`
/// (NaN counts as 0); non-finite targets are ignored.
#[derive(Clone, Debug)]
pub struct CharacterIk<M: MathBackend = GlamBackend> {
    rig: Arc<IkRig<M>>,
    targets: IkTargets<M>,
    world_targets: Vec<Option<(M::Vec3, f32)>>,
    look: Option<(M::Vec3, f32)>,
    foot_weight: f32,
    feet: [FootStatus<M>; 2],
    last_error: Option<IkError>,
    /// The rig's contact curves resolved against the machine (rebound by
    /// [`CharacterIk::bind_curves`] when the machine changes).
    curves: [Option<CurveBinding>; 2],
}

fn unit_weight(w: f32) -> f32 {
    if w.is_finite() {
        w.clamp(0.0, 1.0)
    } else {
        0.0
    }
}

impl<M: MathBackend> CharacterIk<M> {
    /// The stage for `rig` (built for the character's skeleton).
    pub fn new(rig: Arc<IkRig<M>>) -> Self {
        let chains = rig.chain_count();
        Self { targets: IkTargets::new(&rig), world_targets: vec![None; chains], look: None, foot_weight: 1.0, feet: [FootStatus::default(); 2], last_error: None, curves: [None, None], rig }
    }
    /// The same stage with another rig (a reloaded `.ik.ron`): targets set on
    /// chains that keep their name survive, the others are dropped.
    pub fn with_rig(&self, rig: Arc<IkRig<M>>) -> Self {
        let mut next = Self::new(rig);
        for (i, t) in self.world_targets.iter().enumerate() {
            let renamed = self.rig.chain_name(IkChainId(i as u16)).and_then(|n| next.rig.chain_id(n));
            if let (Some(t), Some(id)) = (t, renamed) {
                next.world_targets[id.index()] = Some(*t);
            }
        }
        next.look = self.look;
        next.foot_weight = self.foot_weight;
        next.curves = self.curves.clone();
        next
    }
    /// Resolves the rig's contact curves against `machine` (done by the
    /// runtime when it is built and when its machine is replaced).
    pub fn bind_curves(&mut self, machine: Option<&StateMachine<M>>) {
        self.curves = match (self.rig.foot_placement().and_then(|f| f.contact_curves()), machine) {
            (Some((left, right)), Some(m)) => [m.bind_curve(left), m.bind_curve(right)],
            _ => [None, None],
        };
    }
    /// The rig.
    pub fn rig(&self) -> &IkRig<M> {
        &self.rig
    }
    /// The rig, shared.
    pub fn rig_arc(&self) -> &Arc<IkRig<M>> {
        &self.rig
    }
    /// The model-space inputs of the last frame.
    pub fn targets(&self) -> &IkTargets<M> {
        &self.targets
    }
    /// Gives a chain a world-space target (two-bone: where its end joint goes;
    /// aim: the point to look at) and a weight in `0..=1`, kept until changed.
    /// For the look-at chain, [`CharacterIk::set_look_at`] takes precedence.
    /// Foot placement's legs ignore targets. An id of another rig is ignored.
    pub fn set_target(&mut self, id: IkChainId, world: M::Vec3, weight: f32) {
        if let Some(slot) = self.world_targets.get_mut(id.index()) {
            *slot = Some((world, weight));
        }
    }
    /// Turns a chain's target off (weight 0), if it had one (a chain never
    /// given a target, such as foot placement's legs, is left as it is).
    pub fn clear_target(&mut self, id: IkChainId) {
        if let Some(slot) = self.world_targets.get_mut(id.index()) {
            if slot.take().is_some() {
                self.targets.set_weight(id, 0.0);
            }
        }
    }
    /// The world-space point the rig's look-at chain aims at, with a weight
    /// (`None`: the chain's own target, if any, else off).
    pub fn set_look_at(&mut self, look: Option<(M::Vec3, f32)>) {
        self.look = look;
    }
    /// Foot placement amount in `0..=1` (0: off). Default 1.
    pub fn set_foot_weight(&mut self, weight: f32) {
        self.foot_weight = weight;
    }
    /// Both feet (`[left, right]`) in the last frame, with foot placement.
    pub fn feet(&self) -> Option<[FootStatus<M>; 2]> {
        self.rig.foot_placement().map(|_| self.feet)
    }
    /// Heap bytes owned by this stage (the inline part and the shared rig
    /// not counted).
    pub fn heap_bytes(&self) -> usize {
        self.targets.memory_bytes() + self.world_targets.capacity() * core::mem::size_of::<Option<(M::Vec3, f32)>>()
    }
    /// The error of the last frame's stage, if it failed (the pose is then
    /// left as animated for that frame).
    pub fn last_error(&self) -> Option<&IkError> {
        self.last_error.as_ref()
    }

    /// Runs the stage: `model_to_world` places the pose in the space of the
    /// targets and the ground; `pose` and `model` are corrected in place.
    /// `machine` gives the contact curves' values (1, planted, without).
    /// Returns `true` when the stage's error changed (a new failure to report).
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn run(
        &mut self,
        skeleton: &Skeleton<M>,
        model_to_world: &M::Mat4,
        machine: Option<(&StateMachine<M>, &StateMachineInstance<M>)>,
        ground: Option<&dyn GroundQuery<M>>,
        pose: &mut [JointTransform<M>],
        model: &mut [M::Mat4],
    ) -> bool {
        let inverse = M::mat4_inverse(model_to_world);
        let to_model = |p: M::Vec3| M::mat4_transform_point(&inverse, p);
        let finite = |v: M::Vec3| M::vec3_to_array(v).iter().all(|c| c.is_finite());
        let rig = &*self.rig;
        let targets = &mut self.targets;
        for (i, t) in self.world_targets.iter().enumerate() {
            if let Some((p, w)) = *t {
                if finite(p) {
                    targets.set(IkChainId(i as u16), to_model(p), unit_weight(w));
                }
            }
        }
        if let Some(id) = rig.look_at() {
            match self.look {
                Some((p, w)) if finite(p) => targets.set(id, to_model(p), unit_weight(w)),
                _ if self.world_targets[id.index()].is_none() => targets.set_weight(id, 0.0),
                _ => {}
            }
        }
        let ankle_of = |model: &[M::Mat4], joint: usize| {
            let m = M::mat4_to_cols_array(&model[joint]);
            M::vec3(m[12], m[13], m[14])
        };
        if let Some(foot) = rig.foot_placement() {
            targets.set_foot_weight(unit_weight(self.foot_weight));
            if foot.contact_curves().is_some() {
                for (f, side) in [Foot::Left, Foot::Right].into_iter().enumerate() {
                    let contact = machine.zip(self.curves[f].as_ref()).and_then(|((m, i), c)| i.curve_value(m, 0, c)).unwrap_or(1.0);
                    targets.set_contact(side, unit_weight(contact));
                }
            }
            for (f, side) in [Foot::Left, Foot::Right].into_iter().enumerate() {
                let ankle = ankle_of(model, foot.ankles()[f]);
                let at = M::mat4_transform_point(model_to_world, ankle);
                let [x, _, z] = M::vec3_to_array(at);
                let status = &mut self.feet[f];
                status.animated_ankle = at;
                status.wanted_clearance = M::vec3_to_array(ankle)[1].max(foot.foot_height());
                status.ground = None;
                match ground.and_then(|q| q.ground(x, z)) {
                    Some((height, normal)) if height.is_finite() && finite(normal) => {
                        let on_ground = to_model(M::vec3(x, height, z));
                        targets.set_ground(side, M::vec3_to_array(on_ground)[1], M::mat4_transform_vector(&inverse, normal));
                        status.ground = Some(height);
                    }
                    _ => targets.clear_ground(side),
                }
            }
        }
        let result = IkRigJob { rig, skeleton, targets, pose, model: &mut *model }.run();
        if let Some(foot) = rig.foot_placement() {
            for f in 0..2 {
                self.feet[f].ankle = M::mat4_transform_point(model_to_world, ankle_of(model, foot.ankles()[f]));
            }
        }
        let error = result.err();
        let changed = error.is_some() && error != self.last_error;
        self.last_error = error;
        changed
    }
}

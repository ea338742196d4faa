//! Per-character IK inputs ([`IkTargets`]) and the post-process job
//! ([`IkRigJob`]).

use super::{AimChain, Chain, FootPlacement, IkChainId, IkRig, TwoBoneChain, MAX_AIM_JOINTS};
use crate::ik::math::{axis_angle, from_to, invertible, len2, normalize, origin, quat_ok, scale_and_limit, signed_angle_about};
use crate::ik::{apply_correction, check_unit_range, update_model_subtree, AimChainJob, IkError, TwoBoneIkJob};
use crate::math::{generic, GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// One of foot placement's feet.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Foot {
    /// `foot_placement.left`.
    Left = 0,
    /// `foot_placement.right`.
    Right = 1,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct ChainTarget<M: MathBackend> {
    target: M::Vec3,
    weight: f32,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Ground<M: MathBackend> {
    height: f32,
    normal: M::Vec3,
}

/// The per-character, per-frame inputs of an [`IkRigJob`]: a target and a
/// weight per chain, and for foot placement the ground under each foot, each
/// foot's contact (0..1) and an overall foot placement weight. Everything is
/// in the character's model space. Allocated once per character
/// ([`IkTargets::new`]); the setters take [`IkChainId`]s (an id of another
/// rig addresses whatever chain has that index, or nothing).
///
/// Initial values: every chain's weight 0 (off until the game gives it a
/// target) except foot placement's legs (1, their targets are computed);
/// foot placement weight 1, contacts 1, no ground (a foot without ground is
/// left as animated).
#[derive(Clone, Debug, PartialEq)]
pub struct IkTargets<M: MathBackend = GlamBackend> {
    chains: Vec<ChainTarget<M>>,
    ground: [Option<Ground<M>>; 2],
    contact: [f32; 2],
    foot_weight: f32,
}

impl<M: MathBackend> IkTargets<M> {
    /// Inputs for a character using `rig`.
    pub fn new(rig: &IkRig<M>) -> Self {
        let zero = M::vec3(0.0, 0.0, 0.0);
        let chains = (0..rig.chain_count()).map(|i| ChainTarget { target: zero, weight: if rig.is_leg(i) { 1.0 } else { 0.0 } }).collect();
        Self { chains, ground: [None; 2], contact: [1.0; 2], foot_weight: 1.0 }
    }
    /// Heap bytes (the per-chain targets).
    pub fn memory_bytes(&self) -> usize {
        self.chains.capacity() * core::mem::size_of::<ChainTarget<M>>()
    }
    /// Number of chains.
    pub fn chain_count(&self) -> usize {
        self.chains.len()
    }
    /// Sets a chain's model-space target (two-bone: where the end joint goes;
    /// aim: the point to look at). Ignored for foot placement's legs.
    pub fn set_target(&mut self, id: IkChainId, target: M::Vec3) {
        if let Some(c) = self.chains.get_mut(id.index()) {
            c.target = target;
        }
    }
    /// Sets a chain's weight in `0..=1` (0: off, the chain is skipped). It
    /// multiplies the chain's own settings weight.
    pub fn set_weight(&mut self, id: IkChainId, weight: f32) {
        if let Some(c) = self.chains.get_mut(id.index()) {
            c.weight = weight;
        }
    }
    /// Sets a chain's target and weight.
    pub fn set(&mut self, id: IkChainId, target: M::Vec3, weight: f32) {
        self.set_target(id, target);
        self.set_weight(id, weight);
    }
    /// A chain's target.
    pub fn target(&self, id: IkChainId) -> Option<M::Vec3> {
        self.chains.get(id.index()).map(|c| c.target)
    }
    /// A chain's weight.
    pub fn weight(&self, id: IkChainId) -> Option<f32> {
        self.chains.get(id.index()).map(|c| c.weight)
    }
    /// The ground under `foot`: its model-space height (y) and normal (need
    /// not be normalised). Set it every frame from a ground query at the
    /// animated ankle's position ([`FootPlacement::ankles`]).
    pub fn set_ground(&mut self, foot: Foot, height: f32, normal: M::Vec3) {
        self.ground[foot as usize] = Some(Ground { height, normal });
    }
    /// No ground under `foot` (it stays as animated).
    pub fn clear_ground(&mut self, foot: Foot) {
        self.ground[foot as usize] = None;
    }
    /// The ground under `foot`, `(height, normal)`.
    pub fn ground(&self, foot: Foot) -> Option<(f32, M::Vec3)> {
        self.ground[foot as usize].map(|g| (g.height, g.normal))
    }
    /// A foot's contact in `0..=1` (a contact curve's value; 1 without
    /// curves), multiplying its weight.
    pub fn set_contact(&mut self, foot: Foot, contact: f32) {
        self.contact[foot as usize] = contact;
    }
    /// A foot's contact.
    pub fn contact(&self, foot: Foot) -> f32 {
        self.contact[foot as usize]
    }
    /// The overall foot placement weight in `0..=1` (0: off).
    pub fn set_foot_weight(&mut self, weight: f32) {
        self.foot_weight = weight;
    }
    /// The overall foot placement weight.
    pub fn foot_weight(&self) -> f32 {
        self.foot_weight
    }
}

/// Runs a character's [`IkRig`] on its pose: foot placement first (the
/// pelvis lowered by the larger drop the two feet need, clamped to
/// `max_step_down`; each leg's two-bone IK onto its ground; each foot tilted
/// to the ground's slope), then every other chain in rig order with weight
/// `> 0` (two-bone onto its target, aim chain at its target). Each chain
/// multiplies its corrections into `pose` and recomputes `model` for its
/// subtree ([`update_model_subtree`]), so chains see the previous ones'
/// results and `model` is ready for skinning afterwards.
///
/// `model` must hold the model matrices of `pose` on entry: run
/// [`LocalToModelJob`](crate::LocalToModelJob) first. Chains with weight 0
/// (per-frame weight × settings weight; for feet × foot weight × contact, or
/// no ground) are skipped and leave `pose` and `model` bit for bit as they
/// were. No allocation.
///
/// Foot placement: the animation is taken as authored on flat ground at
/// model height 0. A foot's target height is `ground + max(animated ankle
/// height, foot_height)`: a planted foot (ankle at `foot_height`) lands on the
/// ground, a lifted one keeps its lift above the ground, one sunk below
/// `foot_height` is raised out of it; the change is clamped to
/// `-max_step_down..=max_step_up` and scaled by the foot's weight. The ankle
/// keeps its animated horizontal position, and the foot its animated
/// model-space orientation (undoing the turn the knee bend gave it), tilted
/// by the ground's slope (`align_to_ground`, up to `max_foot_angle`).
pub struct IkRigJob<'a, M: MathBackend = GlamBackend> {
    /// The rig, built for `skeleton`.
    pub rig: &'a IkRig<M>,
    /// The skeleton.
    pub skeleton: &'a Skeleton<M>,
    /// This character's inputs, created for `rig`.
    pub targets: &'a IkTargets<M>,
    /// The local pose, corrected in place.
    pub pose: &'a mut [JointTransform<M>],
    /// The model matrices of `pose` on entry; updated in place.
    pub model: &'a mut [M::Mat4],
}

impl<M: MathBackend> IkRigJob<'_, M> {
    /// Checks the inputs: buffer sizes match the skeleton, the rig was built
    /// for a skeleton of this size, the targets for this rig; weights and
    /// contacts in `0..=1`; targets and ground finite.
    pub fn validate(&self) -> Result<(), IkError> {
        let n = self.skeleton.joint_count();
        for (what, actual) in [("rig skeleton", self.rig.joint_count), ("local pose", self.pose.len()), ("model matrices", self.model.len())] {
            if actual != n {
                return Err(IkError::LengthMismatch { what, actual, expected: n });
            }
        }
        if self.targets.chains.len() != self.rig.chain_count() {
            return Err(IkError::LengthMismatch { what: "IK targets", actual: self.targets.chains.len(), expected: self.rig.chain_count() });
        }
        for c in &self.targets.chains {
            check_unit_range("IK chain weight", c.weight)?;
            if !generic::vec3_is_finite::<M>(c.target) {
                return Err(IkError::NonFinite { what: "IK chain target" });
            }
        }
        check_unit_range("foot placement weight", self.targets.foot_weight)?;
        for c in self.targets.contact {
            check_unit_range("foot contact", c)?;
        }
        for g in self.targets.ground.iter().flatten() {
            if !g.height.is_finite() || !generic::vec3_is_finite::<M>(g.normal) {
                return Err(IkError::NonFinite { what: "ground" });
            }
        }
        Ok(())
    }

    /// Validates, then runs foot placement and the chains.
    pub fn run(self) -> Result<(), IkError> {
        self.validate()?;
        let IkRigJob { rig, skeleton, targets, pose, model } = self;
        if let Some(foot) = &rig.foot {
            place_feet(rig, foot, skeleton, targets, pose, model)?;
        }
        for (i, chain) in rig.chains.iter().enumerate() {
            if rig.is_leg(i) {
                continue;
            }
            let t = targets.chains[i];
            match chain {
                Chain::TwoBone(c) => {
                    let weight = t.weight * c.settings.weight;
                    if weight > 0.0 {
                        two_bone(c, skeleton, pose, model, t.target, weight)?;
                    }
                }
                Chain::Aim(c) => {
                    let weight = t.weight * c.settings.aim.weight;
                    if weight > 0.0 {
                        aim(c, skeleton, pose, model, t.target, weight)?;
                    }
                }
            }
        }
        Ok(())
    }
}

fn y<M: MathBackend>(v: M::Vec3) -> f32 {
    M::vec3_to_array(v)[1]
}

/// Solves a two-bone chain onto `target` and applies it.
fn two_bone<M: MathBackend>(c: &TwoBoneChain<M>, skeleton: &Skeleton<M>, pose: &mut [JointTransform<M>], model: &mut [M::Mat4], target: M::Vec3, weight: f32) -> Result<(), IkError> {
    let [s, m, e] = c.joints;
    let (mut start, mut mid, mut reached) = (M::quat_identity(), M::quat_identity(), false);
    TwoBoneIkJob::<M> {
        start_joint: &model[s],
        mid_joint: &model[m],
        end_joint: &model[e],
        target,
        pole_vector: c.pole,
        mid_axis: c.mid_axis,
        twist_angle: c.settings.twist_angle,
        soften: c.settings.soften,
        weight,
        start_correction: &mut start,
        mid_correction: &mut mid,
        reached: &mut reached,
    }
    .run()?;
    apply_correction(pose, s, start);
    apply_correction(pose, m, mid);
    update_model_subtree(skeleton, pose, model, s)
}

/// Solves an aim chain at `target` and applies it.
fn aim<M: MathBackend>(c: &AimChain<M>, skeleton: &Skeleton<M>, pose: &mut [JointTransform<M>], model: &mut [M::Mat4], target: M::Vec3, weight: f32) -> Result<(), IkError> {
    let n = c.joints.len();
    let mut joints = [M::mat4_identity(); MAX_AIM_JOINTS];
    let mut corrections = [M::quat_identity(); MAX_AIM_JOINTS];
    for (k, &j) in c.joints.iter().enumerate() {
        joints[k] = model[j];
    }
    let a = &c.settings.aim;
    let mut reached = false;
    AimChainJob::<M> {
        joints: &joints[..n],
        joint_weights: &c.settings.joint_weights,
        max_angles: &c.settings.max_angles,
        target,
        forward: a.forward,
        up: a.up,
        pole_vector: c.pole,
        offset: a.offset,
        twist_angle: a.twist_angle,
        weight,
        corrections: &mut corrections[..n],
        reached: &mut reached,
    }
    .run()?;
    for (k, &j) in c.joints.iter().enumerate() {
        apply_correction(pose, j, corrections[k]);
    }
    update_model_subtree(skeleton, pose, model, c.joints[0])
}

/// The local correction `c` of a joint at model matrix `now` such that
/// `now * c` has the orientation `tilt * wanted` (rotation parts; uniform
/// scale): built from two axes, up then forward.
fn orient<M: MathBackend>(now: &M::Mat4, wanted: &M::Mat4, tilt: M::Quat) -> M::Quat {
    if !invertible::<M>(now) || !invertible::<M>(wanted) {
        return M::quat_identity();
    }
    let (inv_now, inv_wanted) = (M::mat4_inverse(now), M::mat4_inverse(wanted));
    let axis = |v: M::Vec3| {
        let from = normalize::<M>(M::mat4_transform_vector(&inv_wanted, v));
        let to = normalize::<M>(M::mat4_transform_vector(&inv_now, M::quat_rotate_vec3(tilt, v)));
        (from, to)
    };
    let (up_from, up_to) = axis(M::vec3(0.0, 1.0, 0.0));
    let (fwd_from, fwd_to) = axis(M::vec3(0.0, 0.0, 1.0));
    let swing = from_to::<M>(up_from, up_to);
    let twist = signed_angle_about::<M>(M::quat_rotate_vec3(swing, fwd_from), fwd_to, up_to);
    M::quat_normalize(M::quat_mul(axis_angle::<M>(up_to, twist), swing))
}

/// Foot placement: pelvis drop, leg IK, foot orientation.
fn place_feet<M: MathBackend>(rig: &IkRig<M>, foot: &FootPlacement, skeleton: &Skeleton<M>, targets: &IkTargets<M>, pose: &mut [JointTransform<M>], model: &mut [M::Mat4]) -> Result<(), IkError> {
    if !(targets.foot_weight > 0.0) {
        return Ok(());
    }
    let legs = foot.legs.map(|l| match &rig.chains[l.index()] {
        Chain::TwoBone(c) => Some(c),
        Chain::Aim(_) => None,
    });
    // Each foot's weighted height change.
    let mut offsets = [0.0f32; 2];
    let mut weights = [0.0f32; 2];
    for f in 0..2 {
        let (Some(leg), Some(ground)) = (legs[f], targets.ground[f]) else { continue };
        let w = targets.foot_weight * targets.chains[foot.legs[f].index()].weight * leg.settings.weight * targets.contact[f];
        if !(w > 0.0) {
            continue;
        }
        let animated = y::<M>(origin::<M>(&model[leg.joints[2]]));
        let wanted = ground.height + animated.max(foot.foot_height);
        offsets[f] = (wanted - animated).clamp(-foot.max_step_down, foot.max_step_up) * w;
        weights[f] = w;
    }
    if weights == [0.0; 2] {
        return Ok(());
    }
    // The pelvis goes down for the lower foot (never up: bent legs reach up).
    let drop = (-offsets[0].min(offsets[1])).clamp(0.0, foot.max_step_down);
    // The animated ankles (the pelvis drop below only translates them).
    let mut animated = [M::mat4_identity(); 2];
    for f in 0..2 {
        if let Some(leg) = legs[f] {
            animated[f] = model[leg.joints[2]];
        }
    }
    if drop > 0.0 {
        let down = M::vec3(0.0, -drop, 0.0);
        let local = match skeleton.parent(foot.pelvis) {
            Some(p) => M::mat4_transform_vector(&M::mat4_inverse(&model[p]), down),
            None => down,
        };
        let t = &mut pose[foot.pelvis];
        t.translation = M::vec3_add(t.translation, local);
        update_model_subtree(skeleton, pose, model, foot.pelvis)?;
    }
    for f in 0..2 {
        let Some(leg) = legs[f] else { continue };
        if weights[f] == 0.0 {
            continue;
        }
        let [x, height, z] = M::vec3_to_array(origin::<M>(&animated[f]));
        let target = M::vec3(x, height + offsets[f], z);
        let ankle = leg.joints[2];
        if len2::<M>(M::vec3_sub(origin::<M>(&model[ankle]), target)) > 1e-12 {
            two_bone(leg, skeleton, pose, model, target, 1.0)?;
        }
        // The foot: its animated model-space orientation (the knee bend turned
        // it), tilted by the ground's slope.
        let tilt = match targets.ground[f] {
            Some(g) if foot.align_to_ground > 0.0 && y::<M>(normalize::<M>(g.normal)) > 0.0 => {
                let (q, _) = scale_and_limit::<M>(from_to::<M>(M::vec3(0.0, 1.0, 0.0), g.normal), weights[f] * foot.align_to_ground, foot.max_foot_angle);
                if quat_ok::<M>(q) { q } else { M::quat_identity() }
            }
            _ => M::quat_identity(),
        };
        let correction = orient::<M>(&model[ankle], &animated[f], tilt);
        let (q, _) = scale_and_limit::<M>(correction, weights[f], f32::INFINITY);
        if quat_ok::<M>(q) && M::quat_to_array(q)[3] < 1.0 {
            apply_correction(pose, ankle, q);
            update_model_subtree(skeleton, pose, model, ankle)?;
        }
    }
    Ok(())
}

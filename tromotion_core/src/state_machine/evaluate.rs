//! Evaluating an instance into a local pose by accumulation: every layer's
//! states (both sides of a cross-fade, every weighted blend-space sample)
//! are sampled straight into the caller's output pose with their weights
//! folded in ([`crate::accumulate`]); no pose buffer exists per layer, state
//! or sample. Per joint, as [`crate::BlendingJob`] combines layers:
//!
//! - base layer: its poses written / summed with weights normalised to 1;
//! - override layers, in order: the pose so far (rotation normalised) scaled
//!   by `1 - a`, then the layer's poses added with `a` (`a = min(1, weight ×
//!   mask)`): a lerp over the base;
//! - the sums normalised (the rest pose fills a total below the threshold);
//! - additive layers, in order, applied on top with weight × mask.
//!
//! Rotations are summed on the accumulator's hemisphere and normalised at the
//! end, as ozz-animation does, rather than after every nested blend. Where
//! the old nested blends normalised in between, the result differs by more
//! than rounding only where the blended rotations disagree: a base-layer
//! cross-fade normalises its blend-space side first (exact), but an override
//! layer's own cross-fade is lerped unnormalised, and an additive layer
//! blending two clips applies both deltas in turn (the demo machine stays
//! within 3e-4 rad of the nested result; additive Walk ↔ Run cross-fades at
//! weight 0.5 within 1.2e-2 rad).
//!
//! An interrupted cross-fade blends from the pose the layer showed at its
//! last evaluation: a small record of what it sampled (states, clip times,
//! blend-space parameters, weights) is kept per layer, and the next evaluate
//! rebuilds that pose into a compact held buffer (see [`super::held`]).

use super::compile::{MotionRt, StateMachine};
use super::definition::{LayerBlend, MAX_LAYERS};
use super::inertial::Inertial;
use super::matching::MatchedState;
use super::blend_tree::{cycle_duration, leaf_weights};
use super::instance::{float, ActiveState, Source, StateMachineInstance, Value};
use crate::accumulate::{accumulate_clip, accumulate_compressed, add_weighted, BitsOf, normalize_accumulated, reset_accumulator, with_joint_weight, zero, Acc, AllJoints, JointWeight, JointWeights, Masked, ADDITIVE, BLEND, LERP, WRITE};
use crate::blend::DEFAULT_BLEND_THRESHOLD;
use crate::blend_space::MAX_BLEND_SPACE_SAMPLES;
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::RootMotionMode;
use crate::sampling::{JobError, LoopMode};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;


/// One pose a layer blends, as evaluated: what a held pose is rebuilt from.
#[derive(Clone, Copy, Debug)]
enum Leaf {
    /// The rest pose (an `Empty` state).
    Rest,
    /// A clip state: its montage section at a clip time.
    Clip { state: u16, section: u16, time: f32 },
    /// A blend-space state at a phase (`0..1`) and parameter.
    Space { state: u16, ratio: f32, parameter: [f32; 2] },
    /// The layer's held pose (the source of an interrupted cross-fade).
    Held,
    /// A motion-matching state: the pose its matcher played (instance slot `slot`).
    Matched { state: u16, slot: u16 },
}

/// A layer as evaluated: up to three poses with weights summing to 1 (a
/// cross-fade's source and destination, and the rest pose when their total
/// is below the blend threshold) and the layer's share of its weight.
#[derive(Clone, Copy, Debug)]
struct LayerEval {
    leaves: [(Leaf, f32); 3],
    count: u8,
    /// How much of the layer weight applies (0 in an `Empty` state, blended
    /// through cross-fades).
    factor: f32,
}

impl LayerEval {
    /// A new context's layer: the rest pose, full weight.
    const REST: Self = Self { leaves: [(Leaf::Rest, 1.0), (Leaf::Rest, 0.0), (Leaf::Rest, 0.0)], count: 1, factor: 1.0 };
    /// An idle upper layer (`Empty`, no fade): nothing sampled, weight 0.
    const IDLE: Self = Self { leaves: [(Leaf::Rest, 0.0); 3], count: 0, factor: 0.0 };
    fn single(leaf: Leaf, factor: f32) -> Self {
        Self { leaves: [(leaf, 1.0), (Leaf::Rest, 0.0), (Leaf::Rest, 0.0)], count: 1, factor }
    }
    fn leaves(&self) -> &[(Leaf, f32)] {
        &self.leaves[..(self.count as usize).min(3)]
    }
}

/// Per layer: its last evaluation and its held pose's share of the weight.
#[derive(Clone, Copy, Debug)]
struct LayerScratch {
    last: LayerEval,
    held_factor: f32,
    captured_generation: u32,
}

/// The base layer's recent past, kept for inertialisations (machines that
/// have inertialised transitions only).
#[derive(Clone, Copy, Debug)]
struct BaseHistory {
    /// The base layer's evaluation before `last` (the source's velocity).
    before_last: LayerEval,
    /// Seconds into the inertialisation whose offsets the last / the one
    /// before showed (NaN: none).
    last_t: f32,
    before_last_t: f32,
}

/// What layers read besides their clips: the held poses (translations and
/// scales, rotations) and the variables (blend trees read their inner
/// nodes' parameters).
type Inputs<'a, M> = (&'a [<M as MathBackend>::Vec3], &'a [<M as MathBackend>::Quat], &'a [Value], &'a [Option<MatchedState<M>>]);

/// Caller-owned scratch for evaluating one instance: key cursors for every
/// clip the machine's states sample, one weight per joint, and the held
/// poses of interrupted cross-fades (only the values the layers' clips
/// animate). No pose buffers: the output pose is the accumulator. Allocate
/// once per character.
pub struct StateMachineContext<M: MathBackend = GlamBackend> {
    /// Compact key cursors (a cursor is a hint: any value samples correctly).
    cursors: Vec<u16>,
    /// Per-joint weight sums of the accumulation.
    weights: Vec<f32>,
    /// The joint weights of the layer being put, computed once per layer
    /// (its mask × weight, 0 where a later override replaces the joint).
    joint_weights: Vec<f32>,
    /// Held poses: translations and scales, then rotations, per layer.
    held_vec3: Vec<M::Vec3>,
    held_quat: Vec<M::Quat>,
    layers: Vec<LayerScratch>,
    /// The base layer's inertialisation offsets and recent past (machines
    /// with inertialised transitions only).
    inertial: Option<Box<(Inertial<M>, BaseHistory)>>,
}

impl<M: MathBackend> StateMachineContext<M> {
    /// Scratch for `machine` on `skeleton`.
    pub fn new(machine: &StateMachine<M>, skeleton: &Skeleton<M>) -> Self {
        let rest = skeleton.rest_pose();
        let mut held_vec3 = vec![M::vec3(0.0, 0.0, 0.0); machine.held_vec3];
        let mut held_quat = vec![M::quat_identity(); machine.held_quat];
        for l in &machine.layers {
            l.held.gather(rest, &mut held_vec3, &mut held_quat);
        }
        Self {
            cursors: vec![0; machine.cursor_count],
            weights: vec![0.0; skeleton.joint_count()],
            joint_weights: vec![0.0; skeleton.joint_count()],
            held_vec3,
            held_quat,
            layers: machine
                .layers
                .iter()
                .map(|_| LayerScratch { last: LayerEval::REST, held_factor: 1.0, captured_generation: 0 })
                .collect(),
            inertial: machine
                .layers
                .first()
                .filter(|l| l.transitions.iter().any(|t| t.inertialize))
                .map(|l| Box::new((Inertial::new(&l.held), BaseHistory { before_last: LayerEval::REST, last_t: f32::NAN, before_last_t: f32::NAN }))),
        }
    }
    /// Bytes this value occupies, counting `Vec` capacities: the inline
    /// struct, a 2-byte key cursor per track of every clip the states
    /// sample, a weight per joint, the held-pose values and a small record
    /// per layer.
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        size_of::<Self>()
            + self.cursors.capacity() * size_of::<u16>()
            + self.weights.capacity() * size_of::<f32>()
            + self.joint_weights.capacity() * size_of::<f32>()
            + self.held_vec3.capacity() * size_of::<M::Vec3>()
            + self.held_quat.capacity() * size_of::<M::Quat>()
            + self.layers.capacity() * size_of::<LayerScratch>()
            + self.inertial.as_deref().map_or(0, |(i, _)| size_of::<(Inertial<M>, BaseHistory)>() + i.memory_bytes())
    }
    /// Layers are accumulated straight into the output pose, so no per-layer
    /// pose is kept: always `None` (kept for compatibility; the combined
    /// pose is `evaluate`'s output).
    pub fn layer_pose(&self, layer: usize) -> Option<&[JointTransform<M>]> {
        let _ = layer;
        None
    }

    fn check(&self, machine: &StateMachine<M>) -> Result<(), JobError> {
        let mismatch = |actual: usize, expected: usize| Err(JobError::LengthMismatch { what: "state machine context", actual, expected });
        if self.layers.len() != machine.layers.len() {
            return mismatch(self.layers.len(), machine.layers.len());
        }
        if self.cursors.len() != machine.cursor_count {
            return mismatch(self.cursors.len(), machine.cursor_count);
        }
        if self.weights.len() != machine.joint_count || self.joint_weights.len() != machine.joint_count {
            return mismatch(self.weights.len().min(self.joint_weights.len()), machine.joint_count);
        }
        if self.held_vec3.len() != machine.held_vec3 || self.held_quat.len() != machine.held_quat {
            return mismatch(self.held_vec3.len() + self.held_quat.len(), machine.held_vec3 + machine.held_quat);
        }
        Ok(())
    }

    /// `layer`'s last evaluated pose and its share of the layer weight,
    /// rebuilt into a new pose (snapshots).
    fn rebuild_last(&self, machine: &StateMachine<M>, variables: &[Value], layer: usize) -> Option<(Vec<JointTransform<M>>, f32)> {
        let scratch = self.layers.get(layer)?;
        self.check(machine).ok()?;
        let rest = &machine.rest_pose;
        if scratch.last.count == 0 {
            // An idle layer weighs 0: its pose does not matter.
            return Some((rest.clone(), 0.0));
        }
        let mut pose = vec![zero(); rest.len()];
        let mut weights = vec![0.0; rest.len()];
        let mut cursors = self.cursors.clone();
        // (Motion-matching poses are not in snapshots: such a leaf rebuilds as the rest pose.)
        let held = (&*self.held_vec3, &*self.held_quat, variables, &[][..]);
        let mut target = Acc::<M, BLEND> { pose: &mut pose, sums: &mut weights, lerp: 0.0 };
        put_layer::<M, _, WRITE, BLEND>(machine, rest, layer, &scratch.last, 1.0, AllJoints, &mut cursors, held, &mut target).ok()?;
        normalize_accumulated(rest, &weights, DEFAULT_BLEND_THRESHOLD, &mut pose);
        Some((pose, scratch.last.factor))
    }
    /// Snapshots: the pose an interrupted fade of `layer` blends from and its
    /// share of the layer weight, for an instance at freeze `generation` (not
    /// captured yet: the last pose, which the next evaluate captures).
    pub(crate) fn frozen_source(&self, machine: &StateMachine<M>, variables: &[Value], layer: usize, generation: u32) -> Option<(Vec<JointTransform<M>>, f32)> {
        let scratch = self.layers.get(layer)?;
        if scratch.captured_generation != generation {
            return self.rebuild_last(machine, variables, layer);
        }
        self.check(machine).ok()?;
        let held = &machine.layers.get(layer)?.held;
        Some((held.expand(&machine.rest_pose, &self.held_vec3, &self.held_quat), scratch.held_factor))
    }
    /// Snapshots: the last evaluated pose of `layer` and its share of the layer weight.
    pub(crate) fn last_output(&self, machine: &StateMachine<M>, variables: &[Value], layer: usize) -> Option<(Vec<JointTransform<M>>, f32)> {
        self.rebuild_last(machine, variables, layer)
    }
    /// Snapshots: restores `layer`'s held pose (an interrupted fade's
    /// source); `false` (and no change) when it does not fit the skeleton.
    pub(crate) fn restore_held(&mut self, machine: &StateMachine<M>, layer: usize, pose: &[JointTransform<M>], factor: f32) -> bool {
        if pose.len() != machine.joint_count || self.check(machine).is_err() {
            return false;
        }
        let (Some(scratch), Some(l)) = (self.layers.get_mut(layer), machine.layers.get(layer)) else { return false };
        l.held.gather(pose, &mut self.held_vec3, &mut self.held_quat);
        scratch.held_factor = factor;
        true
    }
    /// Snapshots: restores `layer`'s last evaluated pose (which an
    /// interruption on the next update holds) into the held-pose buffer;
    /// `false` when it does not fit the skeleton.
    pub(crate) fn restore_last(&mut self, machine: &StateMachine<M>, layer: usize, pose: &[JointTransform<M>], factor: f32) -> bool {
        if !self.restore_held(machine, layer, pose, factor) {
            return false;
        }
        if let Some(scratch) = self.layers.get_mut(layer) {
            scratch.last = LayerEval::single(Leaf::Held, factor);
        }
        true
    }
    /// Snapshots: sets `layer`'s last evaluation to what `instance` shows now
    /// (when the held buffer already holds the layer's frozen source).
    pub(crate) fn restore_last_from(&mut self, machine: &StateMachine<M>, instance: &StateMachineInstance<M>, layer: usize) {
        if let Some(scratch) = self.layers.get_mut(layer) {
            scratch.last = describe(machine, instance, layer, scratch.held_factor);
        }
    }
    pub(crate) fn layer_generation(&self, layer: usize) -> u32 {
        self.layers.get(layer).map_or(0, |l| l.captured_generation)
    }
}

/// A layer's joint weights, 0 where a later override layer replaces the
/// joint entirely (its weight × mask reaches 1): nothing of it would show.
#[derive(Clone, Copy, Debug)]
struct Visible<'a, W> {
    inner: W,
    /// Later override layers: `(layer, weight × factor, mask)`.
    above: &'a [(usize, f32, Option<&'a [f32]>)],
}

impl<W: JointWeight> JointWeight for Visible<'_, W> {
    #[inline(always)]
    fn at(self, joint: usize) -> f32 {
        let replaced = self.above.iter().any(|&(_, a, mask)| a * mask.map_or(1.0, |m| m.get(joint).copied().unwrap_or(0.0)) >= 1.0);
        if replaced { 0.0 } else { self.inner.at(joint) }
    }
}

/// Tables `Visible { inner, above }` into `out` (one weight per joint).
fn visible_weights<W: JointWeight>(inner: W, above: &[(usize, f32, Option<&[f32]>)], out: &mut [f32]) {
    for (j, w) in out.iter_mut().enumerate() {
        *w = Visible { inner, above }.at(j);
    }
}

/// A state index the machine's layer does not have (an instance or record of
/// another machine).
fn bad_state<M: MathBackend>(machine: &StateMachine<M>, layer: usize, state: u16) -> JobError {
    JobError::LengthMismatch { what: "state machine layer states", actual: machine.layers.get(layer).map_or(0, |l| l.states.len()), expected: state as usize + 1 }
}

/// What `active` shows: its pose and whether it has one (0 for `Empty`).
fn leaf_of<M: MathBackend>(machine: &StateMachine<M>, instance: &StateMachineInstance<M>, layer: usize, active: &ActiveState<M>) -> (Leaf, f32) {
    let Some(state) = machine.layers.get(layer).and_then(|l| l.states.get(active.state as usize)) else { return (Leaf::Rest, 0.0) };
    match &state.motion {
        MotionRt::Empty => (Leaf::Rest, 0.0),
        MotionRt::Clip { montage, .. } => {
            let (section, time) = montage.section_at(montage.local_time(active.player.playhead_seconds()));
            (Leaf::Clip { state: active.state, section: section as u16, time }, 1.0)
        }
        MotionRt::BlendSpace { x, y, .. } => {
            let parameter = [float(&instance.variables, *x), y.map_or(0.0, |y| float(&instance.variables, y))];
            (Leaf::Space { state: active.state, ratio: (active.ratio - active.ratio.floor()) as f32, parameter }, 1.0)
        }
        MotionRt::Matching(m) => (Leaf::Matched { state: active.state, slot: m.slot }, 1.0),
    }
}

/// `layer` of `instance` as this evaluate blends it (`held_factor`: the
/// share of its held pose, if it blends from one).
fn describe<M: MathBackend>(machine: &StateMachine<M>, instance: &StateMachineInstance<M>, layer: usize, held_factor: f32) -> LayerEval {
    let Some(state) = instance.layers.get(layer) else { return LayerEval::IDLE };
    let (target, target_factor) = leaf_of(machine, instance, layer, &state.current);
    if layer > 0 && target_factor == 0.0 && state.fade.is_none() {
        // An idle upper layer (Empty, no fade) weighs 0: nothing to sample.
        return LayerEval::IDLE;
    }
    let (source, fade) = match (&state.source, state.fade) {
        (Source::Live(s), Some(fade)) => (leaf_of(machine, instance, layer, s), fade),
        (Source::Frozen, Some(fade)) => ((Leaf::Held, held_factor), fade),
        _ => return LayerEval::single(target, target_factor),
    };
    let w = fade.weight();
    let (ws, wt) = (source.1 * (1.0 - w), target_factor * w);
    let factor = ws + wt;
    if ws == 0.0 && wt == 0.0 {
        // An empty side contributes no pose: show the other side alone.
        return LayerEval::single(target, factor);
    }
    // As BlendingJob normalises two layers (the rest pose fills a total
    // below the threshold).
    let total = ws + wt;
    let (norm, rest) = if total >= DEFAULT_BLEND_THRESHOLD { (1.0 / total, 0.0) } else { (1.0 / DEFAULT_BLEND_THRESHOLD, (DEFAULT_BLEND_THRESHOLD - total) / DEFAULT_BLEND_THRESHOLD) };
    let mut eval = LayerEval { leaves: [(Leaf::Rest, 0.0); 3], count: 0, factor };
    // A blend space first: its rotations can be normalised on their own
    // before the other side is added (see `put_layer`).
    let (first, second) = if matches!(target, Leaf::Space { .. }) && !matches!(source.0, Leaf::Space { .. }) { ((target, wt), (source.0, ws)) } else { ((source.0, ws), (target, wt)) };
    for (leaf, weight) in [(first.0, first.1 * norm), (second.0, second.1 * norm), (Leaf::Rest, rest)] {
        if weight > 0.0 {
            eval.leaves[eval.count as usize] = (leaf, weight);
            eval.count += 1;
        }
    }
    eval
}

/// Puts every pose of a layer evaluation into `target`, each with its
/// weight × `scale` × `joints`: the first in mode `FIRST` (`WRITE`: every
/// joint written, so the accumulator need not be cleared; `LERP`: an
/// override layer's), the others in `MODE`.
#[allow(clippy::too_many_arguments)]
fn put_layer<M: MathBackend, W: JointWeight, const FIRST: u8, const MODE: u8>(
    machine: &StateMachine<M>,
    rest: &[JointTransform<M>],
    layer: usize,
    eval: &LayerEval,
    scale: f32,
    joints: W,
    cursors: &mut [u16],
    held: Inputs<'_, M>,
    target: &mut Acc<'_, M, MODE>,
) -> Result<(), JobError> {
    if FIRST == WRITE && eval.count == 0 {
        reset_accumulator(target.pose, target.sums);
    }
    for (i, &(leaf, weight)) in eval.leaves().iter().enumerate() {
        if i == 0 {
            put_leaf(machine, rest, layer, leaf, weight * scale, joints, cursors, held, &mut target.with_mode::<FIRST>())?;
            if FIRST == WRITE && eval.count > 1 && matches!(leaf, Leaf::Space { .. }) {
                // A cross-fade from (or to) a blend space: its samples'
                // rotations normalised first, as a blend of the two poses.
                for (out, &sum) in target.pose.iter_mut().zip(target.sums.iter()) {
                    out.rotation = M::quat_scale(M::quat_normalize(out.rotation), sum);
                }
            }
        } else {
            put_leaf(machine, rest, layer, leaf, weight * scale, joints, cursors, held, target)?;
        }
    }
    Ok(())
}

/// Whether a source in `MODE` is followed by `BLEND` puts (its first
/// source wrote or lerped every joint it reaches).
const fn then_blend(mode: u8) -> bool {
    mode == WRITE || mode == LERP
}

/// The key cursors of a clip slot.
fn slot<'c>(cursors: &'c mut [u16], start: Option<&usize>) -> Result<&'c mut [u16], JobError> {
    let available = cursors.len();
    start.and_then(|&s| cursors.get_mut(s..)).ok_or(JobError::LengthMismatch { what: "state machine context cursors", actual: available, expected: start.map_or(0, |&s| s + 1) })
}

/// Puts one more transform at `joint` after a source's joints: added in
/// `WRITE` / `LERP` mode (the source cleared or lerped it), else put in `MODE`.
#[inline]
fn put_after<M: MathBackend, const MODE: u8>(target: &mut Acc<'_, M, MODE>, joint: usize, w: f32, x: &JointTransform<M>) {
    if w > 0.0 {
        if then_blend(MODE) {
            target.with_mode::<BLEND>().put(joint, w, x);
        } else {
            target.put(joint, w, x);
        }
    }
}

/// Puts machine clip `c` at clip time `time` into `target`
/// ([`accumulate_clip`]'s rules), from its compressed form when the machine
/// has one ([`StateMachine::compress_clips`]; the cursors are then unused).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn put_clip<M: MathBackend, W: JointWeight, const MODE: u8>(
    machine: &StateMachine<M>,
    rest: &[JointTransform<M>],
    c: usize,
    time: f32,
    cursors: &mut [u16],
    weight: f32,
    joints: W,
    capture: Option<usize>,
    target: &mut Acc<'_, M, MODE>,
) -> Result<Option<JointTransform<M>>, JobError> {
    if let Some(Some(compressed)) = machine.compressed.get(c) {
        let bits = BitsOf(machine.compressed_bits.get(c).map_or(&[], |b| b));
        return Ok(accumulate_compressed(rest, compressed, bits, time, weight, joints, capture, target));
    }
    let clip = machine.clips.get(c).ok_or(JobError::LengthMismatch { what: "state machine clip list", actual: machine.clips.len(), expected: c + 1 })?;
    let bits = BitsOf(machine.clip_bits.get(c).map_or(&[], |b| b));
    accumulate_clip(rest, clip, bits, time, cursors, weight, joints, capture, target)
}

/// Puts a whole pose (the rest pose, a motion-matching state's) into
/// `target` with `weight` × `joints`, every joint written.
fn put_pose<M: MathBackend, W: JointWeight, const MODE: u8>(pose: &[JointTransform<M>], weight: f32, joints: W, target: &mut Acc<'_, M, MODE>) {
    for (j, x) in pose.iter().enumerate() {
        let jw = joints.at(j);
        target.begin_joint(j, jw);
        let w = weight * jw;
        if w > 0.0 {
            target.put(j, w, x);
        } else {
            target.clear(j);
        }
    }
}

/// Puts one pose of `layer` into `target` with `weight` × `joints` (in
/// `WRITE` mode every joint is written).
#[allow(clippy::too_many_arguments)]
fn put_leaf<M: MathBackend, W: JointWeight, const MODE: u8>(
    machine: &StateMachine<M>,
    rest: &[JointTransform<M>],
    layer: usize,
    leaf: Leaf,
    weight: f32,
    joints: W,
    cursors: &mut [u16],
    held: Inputs<'_, M>,
    target: &mut Acc<'_, M, MODE>,
) -> Result<(), JobError> {
    let state = |s: u16| machine.layers.get(layer).and_then(|l| l.states.get(s as usize)).ok_or_else(|| bad_state(machine, layer, s));
    let clip = |c: usize| machine.clips.get(c).ok_or(JobError::LengthMismatch { what: "state machine clip list", actual: machine.clips.len(), expected: c + 1 });
    match leaf {
        Leaf::Rest => put_pose(rest, weight, joints, target),
        Leaf::Matched { slot, .. } => {
            // Before its first update (or for another instance), the rest pose.
            let pose = held.3.get(slot as usize).and_then(Option::as_ref).map_or(rest, |m| m.pose.as_slice());
            put_pose(if pose.len() == rest.len() { pose } else { rest }, weight, joints, target);
        }
        Leaf::Held => match machine.layers.get(layer) {
            Some(l) => l.held.accumulate(rest, held.0, held.1, weight, joints, target),
            None => return Err(bad_state(machine, layer, 0)),
        },
        Leaf::Clip { state: s, section, time } => {
            let st = state(s)?;
            let MotionRt::Clip { montage, .. } = &st.motion else { return Err(bad_state(machine, layer, s)) };
            let sec = montage.sections.get(section as usize).ok_or(JobError::LengthMismatch { what: "montage sections", actual: montage.sections.len(), expected: section as usize + 1 })?;
            let time = LoopMode::Once.clip_time(time, clip(sec.clip)?.duration_seconds());
            // Root motion Off / Extract: the root's horizontal motion is removed from the pose.
            let root = if montage.definition.root_motion != RootMotionMode::KeepInPose { montage.root_joint } else { None };
            let captured = put_clip(machine, rest, sec.clip, time, slot(cursors, st.slots.get(section as usize))?, weight, joints, root, target)?;
            if let (Some(j), Some(mut x)) = (root, captured) {
                montage.root_frame.strip(&montage.anchor, &mut x);
                put_after(target, j, weight * joints.at(j), &x);
            }
        }
        Leaf::Space { state: s, ratio, parameter } => {
            let st = state(s)?;
            let MotionRt::BlendSpace { space, root_motion, motions, tree, .. } = &st.motion else { return Err(bad_state(machine, layer, s)) };
            if !ratio.is_finite() {
                return Err(JobError::NonFinite { what: "blend space ratio", value: ratio });
            }
            let samples = space.samples();
            let mut weights = [0.0f32; MAX_BLEND_SPACE_SAMPLES];
            let weights = &mut weights[..samples.len()];
            leaf_weights(space, tree.as_deref(), parameter, held.2, weights);
            let ratio = ratio - ratio.floor();
            let weighted = weights.iter().filter(|&&w| w > 0.0).count();
            let total: f32 = weights.iter().filter(|&&w| w > 0.0).sum();
            if weighted != 1 && total < DEFAULT_BLEND_THRESHOLD {
                return put_leaf(machine, rest, layer, Leaf::Rest, weight, joints, cursors, held, target);
            }
            // One sample: its pose exactly; several: normalised weights.
            let inv = (weighted > 1).then(|| 1.0 / total);
            let root = if *root_motion != RootMotionMode::KeepInPose { motions.first() } else { None };
            // The root joint is blended on its own, stripped, then put.
            let (mut side, mut side_sum) = (zero::<M>(), 0.0f32);
            let mut first = true;
            for ((s, &w), start) in samples.iter().zip(weights.iter()).zip(&st.slots) {
                if w <= 0.0 {
                    continue;
                }
                let k = inv.map_or(1.0, |inv| w * inv);
                let duration = clip(s.clip)?.duration_seconds();
                let time = LoopMode::Once.clip_time(ratio * duration, duration);
                let cursors = slot(cursors, Some(start))?;
                let captured = if first || !then_blend(MODE) {
                    put_clip(machine, rest, s.clip, time, cursors, weight * k, joints, root.map(|m| m.joint), target)?
                } else {
                    put_clip(machine, rest, s.clip, time, cursors, weight * k, joints, root.map(|m| m.joint), &mut target.with_mode::<BLEND>())?
                };
                first = false;
                if let Some(x) = captured {
                    if inv.is_some() {
                        add_weighted(&mut side, &mut side_sum, &x, k);
                    } else {
                        side = x;
                    }
                }
            }
            if let Some(m) = root {
                if inv.is_some() {
                    side.rotation = M::quat_normalize(side.rotation);
                }
                m.strip(&mut side);
                put_after(target, m.joint, weight * joints.at(m.joint), &side);
            }
        }
    }
    Ok(())
}

/// Holds `layer`'s last evaluated pose (`last`) in its held-pose buffer,
/// built in `scratch` / `weights`.
#[allow(clippy::too_many_arguments)]
fn hold<M: MathBackend>(
    machine: &StateMachine<M>,
    rest: &[JointTransform<M>],
    layer: usize,
    last: &LayerEval,
    cursors: &mut [u16],
    held_vec3: &mut [M::Vec3],
    held_quat: &mut [M::Quat],
    variables: (&[Value], &[Option<MatchedState<M>>]),
    scratch: &mut [JointTransform<M>],
    weights: &mut [f32],
    offset: Option<(&Inertial<M>, f32)>,
) -> Result<(), JobError> {
    let Some(l) = machine.layers.get(layer) else { return Ok(()) };
    if last.count == 0 {
        // Idle: the held pose weighs 0, its values do not matter.
        return Ok(());
    }
    build_layer(machine, rest, layer, last, cursors, (held_vec3, held_quat, variables.0, variables.1), scratch, weights)?;
    if let Some((inertial, t)) = offset {
        // The layer showed its inertialisation offsets too.
        inertial.apply(&l.held, t, scratch, None);
    }
    l.held.gather(scratch, held_vec3, held_quat);
    Ok(())
}

/// Builds `layer`'s pose as `eval` describes it, alone and normalised, into
/// `scratch` (`weights`: scratch sums).
#[allow(clippy::too_many_arguments)]
fn build_layer<M: MathBackend>(
    machine: &StateMachine<M>,
    rest: &[JointTransform<M>],
    layer: usize,
    eval: &LayerEval,
    cursors: &mut [u16],
    held: Inputs<'_, M>,
    scratch: &mut [JointTransform<M>],
    weights: &mut [f32],
) -> Result<(), JobError> {
    let mut target = Acc::<M, BLEND> { pose: &mut *scratch, sums: &mut *weights, lerp: 0.0 };
    put_layer::<M, _, WRITE, BLEND>(machine, rest, layer, eval, 1.0, AllJoints, cursors, held, &mut target)?;
    normalize_accumulated(rest, weights, DEFAULT_BLEND_THRESHOLD, scratch);
    Ok(())
}

/// `leaf` as it was `dt` seconds of playback earlier (the destination's
/// previous frame, for an inertialisation's velocity).
fn rewound<M: MathBackend>(machine: &StateMachine<M>, instance: &StateMachineInstance<M>, layer: usize, leaf: Leaf, dt: f32) -> Leaf {
    let motion = |s: u16| machine.layers.get(layer).and_then(|l| l.states.get(s as usize)).map(|s| &s.motion);
    match (leaf, motion(leaf_state(leaf))) {
        (Leaf::Clip { state, section, time }, Some(MotionRt::Clip { montage, speed, speed_variable })) => {
            let s = speed * speed_variable.map_or(1.0, |v| float(&instance.variables, v));
            let duration = montage.sections.get(section as usize).and_then(|sec| machine.clips.get(sec.clip)).map_or(0.0, |c| c.duration_seconds());
            let mut t = time - dt * s;
            if t < 0.0 || t > duration {
                // Across a loop's wrap: the other end; play-once: the start.
                t = if montage.loop_mode() == crate::sampling::LoopMode::Once { t.clamp(0.0, duration) } else { t.rem_euclid(duration.max(f32::MIN_POSITIVE)) };
            }
            Leaf::Clip { state, section, time: t }
        }
        (Leaf::Space { state, ratio, parameter }, Some(MotionRt::BlendSpace { space, speed, tree, .. })) => {
            let mut weights = [0.0f32; MAX_BLEND_SPACE_SAMPLES];
            let weights = &mut weights[..space.samples().len()];
            leaf_weights(space, tree.as_deref(), parameter, &instance.variables, weights);
            let duration = cycle_duration(space, tree.as_deref(), &machine.clips, weights);
            let step = if duration > 0.0 { dt * speed / duration } else { 0.0 };
            Leaf::Space { state, ratio: ratio - step, parameter }
        }
        (other, _) => other,
    }
}

fn leaf_state(leaf: Leaf) -> u16 {
    match leaf {
        Leaf::Clip { state, .. } | Leaf::Space { state, .. } | Leaf::Matched { state, .. } => state,
        _ => u16::MAX,
    }
}

impl<M: MathBackend> StateMachineInstance<M> {
    /// Computes the local pose: every layer's states (both sides of a
    /// cross-fade, every weighted blend-space sample) sampled straight into
    /// `output` with their weights folded in, combined per joint as
    /// [`crate::BlendingJob`] combines layers (base, overrides lerped over it
    /// by weight × mask, additives on top) with rotations normalised once at
    /// the end, as ozz-animation does. `context` holds the key cursors and
    /// the held poses of interrupted cross-fades. Allocation-free.
    pub fn evaluate(&self, machine: &StateMachine<M>, skeleton: &Skeleton<M>, context: &mut StateMachineContext<M>, output: &mut [JointTransform<M>]) -> Result<(), JobError> {
        if skeleton.joint_count() != machine.joint_count || output.len() != machine.joint_count {
            return Err(JobError::LengthMismatch { what: "state machine output", actual: output.len().min(skeleton.joint_count()), expected: machine.joint_count });
        }
        if context.layers.len() != self.layers.len() || self.layers.len() != machine.layers.len() {
            return Err(JobError::LengthMismatch { what: "state machine context layers", actual: context.layers.len(), expected: machine.layers.len() });
        }
        context.check(machine)?;
        let rest = skeleton.rest_pose();
        let StateMachineContext { cursors, weights, joint_weights, held_vec3, held_quat, layers, inertial } = context;
        // An interrupted fade holds the layer's last evaluated pose (built in
        // the output, before this frame's pose).
        for (l, state) in self.layers.iter().enumerate() {
            if layers[l].captured_generation != state.freeze_generation {
                let offset = inertial.as_deref().filter(|(_, h)| l == 0 && h.last_t.is_finite()).map(|(i, h)| (i, h.last_t));
                hold(machine, rest, l, &layers[l].last, cursors, held_vec3, held_quat, (&self.variables, &self.matched), output, weights, offset)?;
                layers[l].held_factor = layers[l].last.factor;
                layers[l].captured_generation = state.freeze_generation;
            }
        }
        // An inertialised transition just fired on the base layer: the
        // offsets from the pose it showed (the last two frames) to the
        // destination (this frame and, for its velocity, the one before),
        // each built alone in the output first.
        let base = &self.layers[0];
        let inertial_dt = base.fade.and_then(|f| f.inertial);
        if let (Some((inert, history)), Some(dt)) = (inertial.as_deref_mut(), inertial_dt) {
            if inert.generation != base.inertial_generation {
                let layout = &machine.layers[0].held;
                let previous = (history.before_last_t.is_finite() && history.last_t.is_finite()).then_some((history.before_last_t, history.last_t));
                build_layer(machine, rest, 0, &history.before_last, cursors, (held_vec3, held_quat, &self.variables, &self.matched), output, weights)?;
                inert.capture_older(layout, output, previous);
                build_layer(machine, rest, 0, &layers[0].last, cursors, (held_vec3, held_quat, &self.variables, &self.matched), output, weights)?;
                inert.capture_last(layout, output);
                let now = describe(machine, self, 0, 1.0);
                let mut before = now;
                before.leaves[0].0 = rewound(machine, self, 0, now.leaves[0].0, dt);
                build_layer(machine, rest, 0, &before, cursors, (held_vec3, held_quat, &self.variables, &self.matched), output, weights)?;
                // (The base layer's held buffer is free: it blends from no held pose now.)
                layout.gather(output, held_vec3, held_quat);
                build_layer(machine, rest, 0, &now, cursors, (held_vec3, held_quat, &self.variables, &self.matched), output, weights)?;
                let duration = base.fade.map_or(0.0, |f| f.duration - dt);
                inert.finish(layout, held_vec3, held_quat, output, dt, duration);
                inert.generation = base.inertial_generation;
            }
        }
        if let Some((_, history)) = inertial.as_deref_mut() {
            (history.before_last, history.before_last_t, history.last_t) = (layers[0].last, history.last_t, f32::NAN);
        }
        for (l, scratch) in layers.iter_mut().enumerate() {
            scratch.last = describe(machine, self, l, scratch.held_factor);
        }
        let held = (&**held_vec3, &**held_quat, &*self.variables, &*self.matched);
        // The override layers that weigh something: `(layer, weight × factor, mask)`.
        let mut overrides: [(usize, f32, Option<&[f32]>); MAX_LAYERS] = [(0, 0.0, None); MAX_LAYERS];
        let mut count = 0;
        for (l, lrt) in machine.layers.iter().enumerate().skip(1).filter(|(_, lrt)| lrt.blend == LayerBlend::Override) {
            let a = lrt.weight * layers[l].last.factor;
            if a > 0.0 && layers[l].last.count > 0 && count < MAX_LAYERS {
                overrides[count] = (l, a, lrt.mask.as_ref().map(|m| m.weights()));
                count += 1;
            }
        }
        let overrides = &overrides[..count];
        // The base layer (written, not added: no clearing pass; joints an
        // override replaces entirely are not sampled), then overrides lerped
        // over it by weight × mask.
        let mut target = Acc::<M, BLEND> { pose: &mut *output, sums: &mut *weights, lerp: 0.0 };
        // Each layer's joint weights are tabled once (the kernels read them
        // several times per joint).
        if overrides.is_empty() {
            put_layer::<M, _, WRITE, BLEND>(machine, rest, 0, &layers[0].last, 1.0, AllJoints, cursors, held, &mut target)?;
        } else {
            visible_weights(AllJoints, overrides, joint_weights);
            put_layer::<M, _, WRITE, BLEND>(machine, rest, 0, &layers[0].last, 1.0, Masked(joint_weights), cursors, held, &mut target)?;
        }
        // The base layer's inertialisation offsets, decaying.
        if let (Some((inert, history)), Some(f)) = (inertial.as_deref_mut(), self.layers[0].fade) {
            if let (Some(dt), true) = (f.inertial, inert.generation == self.layers[0].inertial_generation) {
                let t = f.elapsed - dt;
                inert.apply(&machine.layers[0].held, t, target.pose, Some(target.sums));
                history.last_t = t;
            }
        }
        for (k, &(l, a, mask)) in overrides.iter().enumerate() {
            let (joints, scale) = match mask {
                Some(mask) => (JointWeights::Clamped(mask, a), 1.0),
                None => (JointWeights::All, a.min(1.0)),
            };
            // The first pose lerps each joint's sums by `1 - a` as it goes.
            target.lerp = scale;
            with_joint_weight!(joints, |w| visible_weights(w, &overrides[k + 1..], joint_weights));
            put_layer::<M, _, LERP, BLEND>(machine, rest, l, &layers[l].last, scale, Masked(joint_weights), cursors, held, &mut target)?;
        }
        normalize_accumulated(rest, weights, DEFAULT_BLEND_THRESHOLD, output);
        // Additive layers on top, weight × mask.
        let mut target = Acc::<M, ADDITIVE> { pose: &mut *output, sums: &mut [], lerp: 0.0 };
        for (l, lrt) in machine.layers.iter().enumerate().skip(1).filter(|(_, lrt)| lrt.blend == LayerBlend::Additive) {
            let eval = &layers[l].last;
            let a = lrt.weight * eval.factor;
            if a <= 0.0 || eval.count == 0 {
                continue;
            }
            let joints = lrt.mask.as_ref().map_or(JointWeights::All, |m| JointWeights::Mask(m.weights()));
            with_joint_weight!(joints, |w| put_layer::<M, _, ADDITIVE, ADDITIVE>(machine, rest, l, eval, a, w, cursors, held, &mut target))?;
        }
        Ok(())
    }
}

//! Evaluating an instance into a local pose: each layer's state (and its
//! cross-fade source), then the layers combined with their weights and masks.

use super::compile::{MotionRt, StateMachine};
use super::definition::LayerBlend;
use super::instance::{ActiveState, Source, StateMachineInstance};
use crate::blend::{BlendLayer, BlendingJob, DEFAULT_BLEND_THRESHOLD};
use crate::blend_space::{BlendSpaceContext, BlendSpaceJob};
use crate::math::{GlamBackend, MathBackend};
use crate::root_motion::RootMotionMode;
use crate::sampling::{JobError, SamplingContext};
use crate::skeleton::Skeleton;
use crate::transform::Transform;

/// Most layers a state machine may have.
pub const MAX_LAYERS: usize = 8;

struct LayerScratch<M: MathBackend> {
    target: Vec<Transform<M>>,
    source: Vec<Transform<M>>,
    frozen: Vec<Transform<M>>,
    out: Vec<Transform<M>>,
    /// How much of the layer weight applies (0 in an `Empty` state, blended
    /// through cross-fades).
    factor: f32,
    frozen_factor: f32,
    captured_generation: u32,
    target_sampling: SamplingContext,
    source_sampling: SamplingContext,
    /// Per state: scratch for blend-space states.
    spaces: Vec<Option<BlendSpaceContext<M>>>,
}

/// Caller-owned scratch for evaluating one instance: pose buffers per layer
/// and blend-space scratch per blend-space state. Allocate once per character.
pub struct StateMachineContext<M: MathBackend = GlamBackend> {
    layers: Vec<LayerScratch<M>>,
}

impl<M: MathBackend> StateMachineContext<M> {
    /// Scratch for `machine` on `skeleton`.
    pub fn new(machine: &StateMachine<M>, skeleton: &Skeleton<M>) -> Self {
        let rest = skeleton.rest_pose().to_vec();
        Self {
            layers: machine
                .layers
                .iter()
                .map(|l| LayerScratch {
                    target: rest.clone(),
                    source: rest.clone(),
                    frozen: rest.clone(),
                    out: rest.clone(),
                    factor: 1.0,
                    frozen_factor: 1.0,
                    captured_generation: 0,
                    target_sampling: SamplingContext::new(machine.max_tracks),
                    source_sampling: SamplingContext::new(machine.max_tracks),
                    spaces: l
                        .states
                        .iter()
                        .map(|s| match &s.motion {
                            MotionRt::BlendSpace { space, .. } => Some(BlendSpaceContext::new(space, skeleton, machine.max_tracks)),
                            MotionRt::Clip { .. } | MotionRt::Empty => None,
                        })
                        .collect(),
                })
                .collect(),
        }
    }
    /// Bytes this value occupies, counting `Vec` capacities: per layer the
    /// four pose buffers (target, source, frozen, output), two
    /// [`SamplingContext`]s and the [`BlendSpaceContext`] of each blend-space
    /// state.
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        size_of::<Self>()
            + self.layers.capacity() * size_of::<LayerScratch<M>>()
            + self
                .layers
                .iter()
                .map(|l| {
                    (l.target.capacity() + l.source.capacity() + l.frozen.capacity() + l.out.capacity()) * size_of::<Transform<M>>()
                        + l.target_sampling.heap_bytes()
                        + l.source_sampling.heap_bytes()
                        + l.spaces.capacity() * size_of::<Option<BlendSpaceContext<M>>>()
                        + l.spaces.iter().flatten().map(BlendSpaceContext::heap_bytes).sum::<usize>()
                })
                .sum::<usize>()
    }
    /// The last evaluated pose of `layer` (before layers are combined).
    pub fn layer_pose(&self, layer: usize) -> Option<&[Transform<M>]> {
        self.layers.get(layer).map(|l| &*l.out)
    }
    /// Snapshots: the pose an interrupted fade of `layer` blends from and its
    /// share of the layer weight, for an instance at freeze `generation` (not
    /// captured yet: the last pose, which the next evaluate captures).
    pub(crate) fn frozen_source(&self, layer: usize, generation: u32) -> Option<(&[Transform<M>], f32)> {
        let l = self.layers.get(layer)?;
        Some(if l.captured_generation == generation { (&*l.frozen, l.frozen_factor) } else { (&*l.out, l.factor) })
    }
    /// Snapshots: the last evaluated pose of `layer` and its share of the layer weight.
    pub(crate) fn last_output(&self, layer: usize) -> Option<(&[Transform<M>], f32)> {
        self.layers.get(layer).map(|l| (&*l.out, l.factor))
    }
    /// Snapshots: restores `layer`'s held and last poses; `false` (and no
    /// change) when a pose does not fit the skeleton.
    pub(crate) fn restore_layer(&mut self, layer: usize, frozen: Option<(&[Transform<M>], f32)>, last: Option<(&[Transform<M>], f32)>) -> bool {
        let Some(l) = self.layers.get_mut(layer) else { return false };
        if frozen.is_some_and(|(p, _)| p.len() != l.frozen.len()) || last.is_some_and(|(p, _)| p.len() != l.out.len()) {
            return false;
        }
        if let Some((pose, factor)) = frozen {
            l.frozen.copy_from_slice(pose);
            l.frozen_factor = factor;
        }
        if let Some((pose, factor)) = last {
            l.out.copy_from_slice(pose);
            l.factor = factor;
        }
        true
    }
    pub(crate) fn layer_generation(&self, layer: usize) -> u32 {
        self.layers.get(layer).map_or(0, |l| l.captured_generation)
    }
}

fn evaluate_state<M: MathBackend>(
    machine: &StateMachine<M>,
    instance: &StateMachineInstance<M>,
    skeleton: &Skeleton<M>,
    layer: usize,
    active: &ActiveState<M>,
    sampling: &mut SamplingContext,
    spaces: &mut [Option<BlendSpaceContext<M>>],
    output: &mut [Transform<M>],
) -> Result<(), JobError> {
    match &machine.layers[layer].states[active.state as usize].motion {
        // Empty: nothing to show; in the base layer that is the rest pose (other
        // layers weigh it by 0).
        MotionRt::Empty => {
            output.copy_from_slice(skeleton.rest_pose());
            Ok(())
        }
        MotionRt::Clip { montage, .. } => active.player.evaluate(montage, skeleton, &machine.clips, sampling, output),
        MotionRt::BlendSpace { space, x, y, root_motion, motions, .. } => {
            let Some(Some(context)) = spaces.get_mut(active.state as usize) else {
                return Err(JobError::LengthMismatch { what: "state machine context", actual: spaces.len(), expected: active.state as usize + 1 });
            };
            let parameter = [instance.float(*x), y.map_or(0.0, |y| instance.float(y))];
            let ratio = (active.ratio - active.ratio.floor()) as f32;
            BlendSpaceJob { skeleton, clips: &machine.clips, space, parameter, ratio, context, output: &mut *output }.run()?;
            if *root_motion != RootMotionMode::KeepInPose {
                if let Some(m) = motions.first() {
                    m.strip(&mut output[m.joint]);
                }
            }
            Ok(())
        }
    }
}

impl<M: MathBackend> StateMachineInstance<M> {
    /// Computes the local pose of every layer and combines them into `output`.
    /// Allocation-free.
    pub fn evaluate(&self, machine: &StateMachine<M>, skeleton: &Skeleton<M>, context: &mut StateMachineContext<M>, output: &mut [Transform<M>]) -> Result<(), JobError> {
        if skeleton.joint_count() != machine.joint_count || output.len() != machine.joint_count {
            return Err(JobError::LengthMismatch { what: "state machine output", actual: output.len().min(skeleton.joint_count()), expected: machine.joint_count });
        }
        if context.layers.len() != self.layers.len() || self.layers.len() != machine.layers.len() {
            return Err(JobError::LengthMismatch { what: "state machine context layers", actual: context.layers.len(), expected: machine.layers.len() });
        }
        for (layer, state) in self.layers.iter().enumerate() {
            let scratch = &mut context.layers[layer];
            // An interrupted fade holds the layer's last pose still.
            if scratch.captured_generation != state.freeze_generation {
                scratch.frozen.copy_from_slice(&scratch.out);
                scratch.frozen_factor = scratch.factor;
                scratch.captured_generation = state.freeze_generation;
            }
            let states = &machine.layers[layer].states;
            let is_empty = |s: &ActiveState<M>| matches!(states[s.state as usize].motion, MotionRt::Empty);
            let target_factor = if is_empty(&state.current) { 0.0 } else { 1.0 };
            if layer > 0 && target_factor == 0.0 && state.fade.is_none() {
                // An idle upper layer (Empty, no fade) weighs 0: nothing to
                // sample or copy (its last pose stays for a later fade-in).
                scratch.factor = 0.0;
                continue;
            }
            evaluate_state(machine, self, skeleton, layer, &state.current, &mut scratch.target_sampling, &mut scratch.spaces, &mut scratch.target)?;
            let (source_factor, source_pose) = match (&state.source, state.fade) {
                (Source::Live(source), Some(_)) => {
                    evaluate_state(machine, self, skeleton, layer, source, &mut scratch.source_sampling, &mut scratch.spaces, &mut scratch.source)?;
                    (if is_empty(source) { 0.0 } else { 1.0 }, Some(&scratch.source))
                }
                (Source::Frozen, Some(_)) => (scratch.frozen_factor, Some(&scratch.frozen)),
                _ => (0.0, None),
            };
            match (source_pose, state.fade) {
                (Some(source), Some(fade)) => {
                    let w = fade.weight();
                    scratch.factor = source_factor * (1.0 - w) + target_factor * w;
                    // An empty side contributes no pose: show the other side alone.
                    let (ws, wt) = (source_factor * (1.0 - w), target_factor * w);
                    if ws == 0.0 && wt == 0.0 {
                        scratch.out.copy_from_slice(&scratch.target);
                    } else {
                        let layers = [BlendLayer::new(source, ws), BlendLayer::new(&scratch.target, wt)];
                        BlendingJob { skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut scratch.out }.run()?;
                    }
                }
                _ => {
                    scratch.factor = target_factor;
                    scratch.out.copy_from_slice(&scratch.target);
                }
            }
        }
        // Combine: the base layer, then overrides and additives with weight × mask.
        let mut overrides: [BlendLayer<'_, M>; MAX_LAYERS] = core::array::from_fn(|_| BlendLayer { pose: &[], weight: 0.0, mask: None });
        let mut additives: [BlendLayer<'_, M>; MAX_LAYERS] = core::array::from_fn(|_| BlendLayer { pose: &[], weight: 0.0, mask: None });
        let (mut no, mut na) = (0, 0);
        for (l, lrt) in machine.layers.iter().enumerate().skip(1) {
            let layer = BlendLayer { pose: &context.layers[l].out, weight: lrt.weight * context.layers[l].factor, mask: lrt.mask.as_ref().map(|m| m.weights()) };
            match lrt.blend {
                LayerBlend::Override => {
                    overrides[no] = layer;
                    no += 1;
                }
                LayerBlend::Additive => {
                    additives[na] = layer;
                    na += 1;
                }
            }
        }
        let base = [BlendLayer { pose: &context.layers[0].out, weight: 1.0, mask: None }];
        BlendingJob { skeleton, layers: &base, overrides: &overrides[..no], additives: &additives[..na], threshold: DEFAULT_BLEND_THRESHOLD, output }.run()
    }
}

//! Float curves of the playing clips, read through a state machine: e.g. a
//! foot-contact curve for foot IK, blended exactly like the pose.
//!
//! Resolve the curve once with [`StateMachine::bind_curve`] (a per-clip index
//! table, allocated at bind time), then read it every frame with
//! [`StateMachineInstance::curve_value`] (allocation-free, no name lookups).

use super::compile::{MotionRt, StateMachine};
use super::instance::{ActiveState, Source, StateMachineInstance};
use crate::blend_space::MAX_BLEND_SPACE_SAMPLES;
use crate::math::MathBackend;

/// A float curve resolved against a machine's clips (see
/// [`StateMachine::bind_curve`]).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct CurveBinding {
    /// Per machine clip: the index of the curve in that clip, if it has it.
    per_clip: Vec<Option<u16>>,
}

impl CurveBinding {
    /// Number of the machine's clips that have the curve.
    pub fn clip_count(&self) -> usize {
        self.per_clip.iter().flatten().count()
    }
}

impl<M: MathBackend> StateMachine<M> {
    /// Resolves the float curve `name` in every clip the machine plays;
    /// `None` when no clip has a curve by that name.
    pub fn bind_curve(&self, name: &str) -> Option<CurveBinding> {
        let per_clip: Vec<Option<u16>> = self.clips.iter().map(|c| c.curve_index(name).map(|i| i as u16)).collect();
        per_clip.iter().any(Option::is_some).then_some(CurveBinding { per_clip })
    }
}

impl<M: MathBackend> StateMachineInstance<M> {
    /// The value of `curve` in `layer` this frame: the playing clip's curve
    /// at its clip time; in a blend space the samples' values weighted like
    /// their poses; during a cross-fade both states weighted by the fade.
    /// Clips without the curve do not take part; `None` when no playing clip
    /// has it (the caller picks a default, e.g. contact = 1).
    pub fn curve_value(&self, machine: &StateMachine<M>, layer: usize, curve: &CurveBinding) -> Option<f32> {
        let l = self.layers.get(layer)?;
        let current = self.state_curve(machine, layer, &l.current, curve);
        let source = match (&l.source, l.fade) {
            (Source::Live(s), Some(f)) => self.state_curve(machine, layer, s, curve).map(|v| (v, 1.0 - f.weight())),
            _ => None,
        };
        let current = current.map(|v| (v, l.fade.map_or(1.0, |f| f.weight())));
        match (current, source) {
            (Some((a, wa)), Some((b, wb))) if wa + wb > 0.0 => Some((a * wa + b * wb) / (wa + wb)),
            (Some((a, _)), _) => Some(a),
            (None, Some((b, _))) => Some(b),
            (None, None) => None,
        }
    }

    fn state_curve(&self, machine: &StateMachine<M>, layer: usize, active: &ActiveState<M>, curve: &CurveBinding) -> Option<f32> {
        let value = |clip: usize, t: f32| curve.per_clip.get(clip).copied().flatten().and_then(|i| machine.clips[clip].curves().get(i as usize)).map(|c| c.sample(t));
        match &machine.layers.get(layer)?.states.get(active.state as usize)?.motion {
            MotionRt::Empty => None,
            // The matched clip's curves are not read (its playhead is the matcher's).
            MotionRt::Matching(_) => None,
            MotionRt::Clip { montage, .. } => {
                let (clip, t) = active.player.clip_at_playhead(montage);
                value(clip, t)
            }
            MotionRt::BlendSpace { space, x, y, tree, .. } => {
                let mut weights = [0.0f32; MAX_BLEND_SPACE_SAMPLES];
                let weights = &mut weights[..space.samples().len()];
                super::blend_tree::leaf_weights(space, tree.as_deref(), [self.float(*x), y.map_or(0.0, |y| self.float(y))], &self.variables, weights);
                let ratio = (active.ratio - active.ratio.floor()) as f32;
                let (mut sum, mut total) = (0.0f32, 0.0f32);
                for (s, &w) in space.samples().iter().zip(weights.iter()) {
                    if w > 0.0 {
                        if let Some(v) = value(s.clip, ratio * machine.clips[s.clip].duration_seconds()) {
                            sum += w * v;
                            total += w;
                        }
                    }
                }
                (total > 0.0).then(|| sum / total)
            }
        }
    }
}

impl<M: MathBackend> StateMachineInstance<M> {
    /// The value of `curve` over all layers, as a pose blends (how morph
    /// target weights layer): from `default`, each layer whose playing clips
    /// have the curve, bottom to top, weighted by its `weight` × its mask at
    /// `joint` (the joint the curve's mesh hangs from; masks are ignored
    /// when `None`): an override layer lerps towards its value, an additive
    /// layer adds it (its clips' curves are deltas). The base layer replaces
    /// `default` entirely.
    pub fn layered_curve_value(&self, machine: &StateMachine<M>, curve: &CurveBinding, default: f32, joint: Option<usize>) -> f32 {
        let mut value = default;
        for (index, layer) in machine.layers.iter().enumerate() {
            let Some(v) = self.curve_value(machine, index, curve) else { continue };
            if index == 0 {
                value = v;
                continue;
            }
            let mask = match (&layer.mask, joint) {
                (Some(mask), Some(j)) => mask.weights().get(j).copied().unwrap_or(0.0),
                _ => 1.0,
            };
            let w = layer.weight * mask;
            value = match layer.blend {
                super::definition::LayerBlend::Override => value + (v - value) * w,
                super::definition::LayerBlend::Additive => value + v * w,
            };
        }
        value
    }
}

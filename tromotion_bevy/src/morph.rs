//! Morph target weights: each bound character's morph curves (the glTF
//! import's `morph:<node>/<target>` curves, played by the state machine) are
//! written to the Bevy [`MorphWeights`] of the character's mesh nodes, only
//! when a value changed.
//!
//! Across layers the weights blend as poses do
//! ([`StateMachineInstance::layered_curve_value`](tromotion_core::state_machine::StateMachineInstance::layered_curve_value)):
//! override layers lerp by their weight × their mask at the joint the mesh
//! hangs from (so an upper-body layer leaves a body mesh's weights alone),
//! additive layers add.

use crate::runtime::TroMotionRuntime;
use bevy::ecs::prelude::*;
use bevy::mesh::morph::MorphWeights;
use tromotion_core::state_machine::CurveBinding;

/// One mesh node's weights, bound to the character's machine.
#[derive(Clone, Debug)]
pub(crate) struct MorphBinding {
    /// The node entity carrying Bevy's [`MorphWeights`].
    pub entity: Entity,
    /// Per target (weight order): its curve in the machine, if any clip has it.
    pub curves: Vec<Option<CurveBinding>>,
    /// Per target: the weight without animation.
    pub defaults: Vec<f32>,
    /// The skeleton joint the mesh hangs from (for layer masks).
    pub joint: Option<usize>,
    /// Per target: this frame's weight where it has a curve
    /// ([`evaluate_morph_weights`], in the parallel update; NaN before the first).
    pub values: Vec<f32>,
    /// True when `values` changed in the last update (so the mesh node is
    /// not even looked up when nothing moved: most clips hold their weights).
    pub changed: bool,
}

/// This frame's morph weights of `runtime`'s meshes, from its machine's
/// curves: called by the parallel update for every character that updated,
/// so [`write_morph_weights`] only copies what changed.
pub(crate) fn evaluate_morph_weights(runtime: &mut TroMotionRuntime) {
    let TroMotionRuntime { character, morphs, .. } = runtime;
    let Some((machine, instance)) = character.state_machine() else { return };
    for binding in morphs.iter_mut() {
        let mut changed = false;
        for (k, curve) in binding.curves.iter().enumerate() {
            let (Some(curve), Some(value)) = (curve, binding.values.get_mut(k)) else { continue };
            let v = instance.layered_curve_value(machine, curve, binding.defaults.get(k).copied().unwrap_or(0.0), binding.joint);
            // (NaN before the first frame: always a change.)
            changed |= v.to_bits() != value.to_bits();
            *value = v;
        }
        binding.changed = changed;
    }
}

/// Marks a bound character with morph weights to write.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct WriteMorphWeights;

/// Writes every marked character's morph weights (evaluated during the
/// parallel update) into its meshes' [`MorphWeights`], marking only those
/// whose values changed (targets without a curve keep their weight).
pub fn write_morph_weights(characters: Query<&TroMotionRuntime, With<WriteMorphWeights>>, mut weights: Query<&mut MorphWeights>) {
    for runtime in &characters {
        if !runtime.updated {
            continue;
        }
        for binding in runtime.morphs.iter().filter(|b| b.changed) {
            let Ok(mut w) = weights.get_mut(binding.entity) else { continue };
            let mut changed = false;
            for (k, curve) in binding.curves.iter().enumerate() {
                let (Some(_), Some(&v)) = (curve, binding.values.get(k)) else { continue };
                if let Some(slot) = w.bypass_change_detection().weights_mut().get_mut(k) {
                    if *slot != v {
                        *slot = v;
                        changed = true;
                    }
                }
            }
            if changed {
                w.set_changed();
            }
        }
    }
}

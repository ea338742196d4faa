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
}

/// Marks a bound character with morph weights to write.
#[derive(Component, Clone, Copy, Debug, Default)]
pub struct WriteMorphWeights;

/// Writes every marked character's morph curves into its meshes'
/// [`MorphWeights`] (targets without a curve keep their weight).
pub fn write_morph_weights(characters: Query<&TroMotionRuntime, With<WriteMorphWeights>>, mut weights: Query<&mut MorphWeights>) {
    for runtime in &characters {
        if !runtime.updated {
            continue;
        }
        let Some((machine, instance)) = runtime.character.state_machine() else { continue };
        for binding in &runtime.morphs {
            let Ok(mut w) = weights.get_mut(binding.entity) else { continue };
            let mut changed = false;
            for (k, curve) in binding.curves.iter().enumerate() {
                let Some(curve) = curve else { continue };
                let v = instance.layered_curve_value(machine, curve, binding.defaults.get(k).copied().unwrap_or(0.0), binding.joint);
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

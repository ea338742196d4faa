//! Saving and restoring instances by name (the thesis's "able to be
//! recreated"): a game save brings a character back mid-animation, and a
//! hot-reloaded, edited machine keeps every instance's state where the names
//! still exist.

use super::compile::StateMachine;
use super::definition::FadeCurve;
use super::evaluate::StateMachineContext;
use super::instance::{ActiveState, Fade, LayerState, Source, StateMachineInstance, Value};
use crate::math::{GlamBackend, MathBackend};
use crate::montage::MontagePlayer;
use crate::transform::Transform;
use serde::{Deserialize, Serialize};

/// A playing state, by name.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct StateSnapshot<M: MathBackend = GlamBackend> {
    /// The state's name.
    pub state: String,
    /// Clip playback (clip states).
    pub player: MontagePlayer<M>,
    /// Blend-space phase (blend-space states).
    pub ratio: f64,
    /// Played length as a ratio of the state's length.
    pub normalized: f64,
}

/// One layer, by name.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct LayerSnapshot<M: MathBackend = GlamBackend> {
    /// The layer's name.
    pub layer: String,
    /// The current (destination) state.
    pub current: StateSnapshot<M>,
    /// The live cross-fade source, if any.
    pub source: Option<StateSnapshot<M>>,
    /// The held pose of an interrupted cross-fade, if any.
    pub frozen_pose: Option<Vec<Transform<M>>>,
    /// The cross-fade: transition label (`"from->to"`), elapsed and total seconds, curve, interruptible.
    pub fade: Option<(String, f32, f32, FadeCurve, bool)>,
}

/// A whole instance, by name.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Snapshot<M: MathBackend = GlamBackend> {
    /// Variable values.
    pub variables: Vec<(String, Value)>,
    /// Layers.
    pub layers: Vec<LayerSnapshot<M>>,
}

macro_rules! manual_clone_debug {
    ($t:ident { $($f:ident),* }) => {
        impl<M: MathBackend> Clone for $t<M> {
            fn clone(&self) -> Self {
                Self { $($f: self.$f.clone()),* }
            }
        }
        impl<M: MathBackend> core::fmt::Debug for $t<M> {
            fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
                f.debug_struct(stringify!($t))$(.field(stringify!($f), &self.$f))*.finish()
            }
        }
    };
}
manual_clone_debug!(StateSnapshot { state, player, ratio, normalized });
manual_clone_debug!(LayerSnapshot { layer, current, source, frozen_pose, fade });
manual_clone_debug!(Snapshot { variables, layers });

impl<M: MathBackend> StateMachineInstance<M> {
    /// Saves the instance by name. Pass the evaluation context to also save
    /// the held pose of an interrupted cross-fade.
    pub fn snapshot(&self, machine: &StateMachine<M>, context: Option<&StateMachineContext<M>>) -> Snapshot<M> {
        let state = |l: usize, s: &ActiveState<M>| StateSnapshot {
            state: machine.layers[l].states[s.state as usize].name.to_string(),
            player: s.player,
            ratio: s.ratio,
            normalized: s.normalized,
        };
        Snapshot {
            variables: machine.variables.iter().zip(&self.variables).map(|(v, x)| (v.name.to_string(), *x)).collect(),
            layers: self
                .layers
                .iter()
                .enumerate()
                .map(|(l, ls)| LayerSnapshot {
                    layer: machine.layers[l].name.to_string(),
                    current: state(l, &ls.current),
                    source: match &ls.source {
                        Source::Live(s) => Some(state(l, s)),
                        _ => None,
                    },
                    frozen_pose: match (&ls.source, context) {
                        (Source::Frozen, Some(c)) => c.layer_frozen(l).map(|p| p.to_vec()),
                        _ => None,
                    },
                    fade: ls.fade.map(|f| (machine.layers[l].transitions[f.transition as usize].label.to_string(), f.elapsed, f.duration, f.curve, f.interruptible)),
                })
                .collect(),
        }
    }

    /// Rebuilds an instance from a snapshot. Variables, layers, states and
    /// transitions are matched by name; anything that no longer exists (or
    /// changed type) falls back to its default / the layer's initial state.
    /// Pass the context to restore the held pose of an interrupted cross-fade.
    pub fn restore(machine: &StateMachine<M>, snapshot: &Snapshot<M>, mut context: Option<&mut StateMachineContext<M>>) -> Self {
        let mut instance = Self::new(machine);
        for (name, value) in &snapshot.variables {
            if let Some(&i) = machine.variable_index.get(name) {
                let slot = &mut instance.variables[i as usize];
                if core::mem::discriminant(slot) == core::mem::discriminant(value) {
                    *slot = *value;
                }
            }
        }
        for (l, layer) in machine.layers.iter().enumerate() {
            let Some(saved) = snapshot.layers.iter().find(|s| *s.layer == *layer.name) else { continue };
            let find = |s: &StateSnapshot<M>| {
                layer.states.iter().position(|st| *st.name == *s.state).map(|i| ActiveState { state: i as u16, player: s.player, ratio: s.ratio, normalized: s.normalized })
            };
            let Some(current) = find(&saved.current) else { continue };
            let fade = saved.fade.as_ref().and_then(|(label, elapsed, duration, curve, interruptible)| {
                let t = layer.transitions.iter().position(|t| *t.label == **label && t.to == current.state)?;
                Some(Fade { transition: t as u16, elapsed: *elapsed, duration: *duration, curve: *curve, interruptible: *interruptible })
            });
            let mut source = Source::None;
            if fade.is_some() {
                if let Some(s) = saved.source.as_ref().and_then(find) {
                    source = Source::Live(s);
                } else if let (Some(pose), Some(ctx)) = (&saved.frozen_pose, context.as_deref_mut()) {
                    if let Some(frozen) = ctx.frozen_mut(l) {
                        if frozen.len() == pose.len() {
                            frozen.copy_from_slice(pose);
                            source = Source::Frozen;
                        }
                    }
                }
            }
            let fade = if matches!(source, Source::None) { None } else { fade };
            // The context already holds the frozen pose: keep generations equal.
            let generation = context.as_deref().map_or(0, |c| c.layer_generation(l));
            instance.layers[l] = LayerState { current, source, fade, freeze_generation: generation, entered_pending: false };
        }
        instance
    }
}

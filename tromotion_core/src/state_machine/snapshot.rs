//! Saving and restoring instances by name (the thesis's "able to be
//! recreated"): a game save brings a character back mid-animation, and a
//! hot-reloaded, edited machine keeps every instance's state where the names
//! still exist.

use super::compile::StateMachine;
use super::definition::FadeCurve;
use super::evaluate::StateMachineContext;
use super::instance::{ActiveState, Fade, HeldStates, LayerState, Source, StateMachineInstance, Value};
use crate::math::{GlamBackend, MathBackend};
use crate::montage::MontagePlayer;
use crate::transform::JointTransform;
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

/// A cross-fade in progress, by name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct FadeSnapshot {
    /// The transition's label, `"from->to"`.
    pub transition: String,
    /// The transition's index when saved: picks among transitions with the
    /// same label when it still fits.
    pub index: usize,
    /// Seconds blended so far.
    pub elapsed: f32,
    /// Total blend seconds.
    pub duration: f32,
    /// The blend curve.
    pub curve: FadeCurve,
    /// Whether another transition may interrupt it.
    pub interruptible: bool,
    /// The state the transition left (a `"*"` transition's actual source;
    /// absent in older snapshots: the transition's own `from`).
    #[serde(default)]
    pub from: Option<String>,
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
    /// The held pose of an interrupted cross-fade and the share of the layer
    /// weight it carries (below 1 when it was fading to or from an `Empty`
    /// state), if any.
    pub frozen_pose: Option<(Vec<JointTransform<M>>, f32)>,
    /// While an interruptible cross-fade runs: the layer's last evaluated pose
    /// and its share of the layer weight, which an interruption on the first
    /// update after restoring holds.
    #[serde(default)]
    pub last_pose: Option<(Vec<JointTransform<M>>, f32)>,
    /// The cross-fade, if any.
    pub fade: Option<FadeSnapshot>,
    /// The initial state's `entered` event is still to be sent (saved before
    /// the first update).
    #[serde(default)]
    pub entered_pending: bool,
    /// The states an interrupted fade's held pose shows, whose
    /// `state_exited` is still to come (oldest first).
    #[serde(default)]
    pub held_states: Vec<String>,
}

/// A whole instance, by name.
#[derive(Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Snapshot<M: MathBackend = GlamBackend> {
    /// Damped float variables: the values they approach.
    #[serde(default)]
    pub targets: Vec<(String, f32)>,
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
manual_clone_debug!(LayerSnapshot { layer, current, source, frozen_pose, last_pose, fade, entered_pending, held_states });
manual_clone_debug!(Snapshot { variables, targets, layers });

/// A snapshot [`StateMachineInstance::restore`] refuses: it holds a number no
/// running instance can have (NaN or infinite times, ratios, weights or pose
/// values, a fade of duration <= 0), so the character could not play on. The
/// snapshot was edited or corrupted: take a new one with
/// [`StateMachineInstance::snapshot`], or fix the named value.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SnapshotError {
    /// A number is NaN, infinite or out of range.
    #[error("snapshot {place}: {what} is {value}, which no running instance has ({rule}); take a new snapshot or fix the value")]
    Invalid {
        /// Where: `variable 'speed'`, `layer 'base' state 'Walk'`, …
        place: String,
        /// Which value (`playhead`, `fade elapsed`, …).
        what: &'static str,
        /// The value found.
        value: f64,
        /// What it must be.
        rule: &'static str,
    },
}

impl<M: MathBackend> Snapshot<M> {
    /// Checks every number of the snapshot (the rules of [`SnapshotError`]):
    /// variables, playheads, speeds, ratios, normalized times, fades and
    /// held poses. Names that no longer exist are not errors (restore skips
    /// them).
    pub fn validate(&self) -> Result<(), SnapshotError> {
        let bad = |place: String, what: &'static str, value: f64, rule: &'static str| Err(SnapshotError::Invalid { place, what, value, rule });
        for (name, value) in &self.variables {
            if let Value::Float(x) = value {
                if !x.is_finite() {
                    return bad(format!("variable '{name}'"), "value", *x as f64, "finite");
                }
            }
        }
        if let Some((name, t)) = self.targets.iter().find(|(_, t)| !t.is_finite()) {
            return bad(format!("variable '{name}'"), "damping target", *t as f64, "finite");
        }
        for layer in &self.layers {
            for state in core::iter::once(&layer.current).chain(&layer.source) {
                let place = || format!("layer '{}' state '{}'", layer.layer, state.state);
                let checks = [("playhead", state.player.playhead_seconds()), ("speed", state.player.speed() as f64), ("blend-space ratio", state.ratio), ("normalized time", state.normalized)];
                if let Some((what, v)) = checks.into_iter().find(|(_, v)| !v.is_finite()) {
                    return bad(place(), what, v, "finite");
                }
            }
            if let Some(f) = &layer.fade {
                let place = || format!("layer '{}' transition '{}'", layer.layer, f.transition);
                if !(f.elapsed.is_finite() && f.elapsed >= 0.0) {
                    return bad(place(), "fade elapsed", f.elapsed as f64, "finite, >= 0");
                }
                if !(f.duration.is_finite() && f.duration > 0.0) {
                    return bad(place(), "fade duration", f.duration as f64, "finite, > 0");
                }
            }
            for (what, pose) in [("held pose", &layer.frozen_pose), ("last pose", &layer.last_pose)] {
                let Some((pose, share)) = pose else { continue };
                let place = || format!("layer '{}'", layer.layer);
                if !share.is_finite() {
                    return bad(place(), what, *share as f64, "a finite weight share");
                }
                let values = pose.iter().flat_map(|t| M::vec3_to_array(t.translation).into_iter().chain(M::quat_to_array(t.rotation)).chain(M::vec3_to_array(t.scale)));
                if let Some(v) = values.into_iter().find(|v| !v.is_finite()) {
                    return bad(place(), what, v as f64, "finite transforms");
                }
            }
        }
        Ok(())
    }
}

/// A saved share of a layer's weight, from possibly hand-edited data.
fn factor(f: f32) -> f32 {
    if f.is_finite() { f.clamp(0.0, 1.0) } else { 1.0 }
}

impl<M: MathBackend> StateMachineInstance<M> {
    /// Saves the instance by name. Pass the evaluation context to also save
    /// the poses cross-fades blend from (an interrupted fade's held pose, and
    /// the pose a fade interrupted right after restoring would hold). Save
    /// after `evaluate` to continue exactly; saved between `update` and
    /// `evaluate`, a fade interrupted on the first update after restoring
    /// holds the pose of the frame before the save.
    pub fn snapshot(&self, machine: &StateMachine<M>, context: Option<&StateMachineContext<M>>) -> Snapshot<M> {
        let state = |l: usize, s: &ActiveState<M>| StateSnapshot {
            state: machine.layers[l].states[s.state as usize].name.to_string(),
            player: s.player,
            ratio: s.ratio,
            normalized: s.normalized,
        };
        Snapshot {
            variables: machine.variables.iter().zip(&self.variables).map(|(v, x)| (v.name.to_string(), *x)).collect(),
            targets: self.damped.iter().map(|&(i, _, target)| (machine.variables[i as usize].name.to_string(), target)).collect(),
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
                        (Source::Frozen, Some(c)) => c.frozen_source(machine, &self.variables, l, ls.freeze_generation),
                        _ => None,
                    },
                    last_pose: match (ls.fade, context) {
                        (Some(f), Some(c)) if f.interruptible => c.last_output(machine, &self.variables, l),
                        _ => None,
                    },
                    fade: ls.fade.map(|f| FadeSnapshot {
                        transition: machine.layers[l].transitions[f.transition as usize].label.to_string(),
                        index: f.transition as usize,
                        elapsed: f.elapsed,
                        duration: f.duration,
                        curve: f.curve,
                        interruptible: f.interruptible,
                        from: Some(machine.layers[l].states[f.from as usize].name.to_string()),
                    }),
                    entered_pending: ls.entered_pending,
                    held_states: ls.held_states.as_slice().iter().map(|&s| machine.layers[l].states[s as usize].name.to_string()).collect(),
                })
                .collect(),
        }
    }

    /// Rebuilds an instance from a snapshot. Variables, layers, states and
    /// transitions are matched by name; anything that no longer exists (or
    /// changed type) falls back to its default / the layer's initial state.
    /// Pass the context to restore the poses cross-fades blend from (without
    /// it an interrupted fade is dropped: the layer plays its current state).
    /// A snapshot with an invalid number ([`Snapshot::validate`]) is refused
    /// with a [`SnapshotError`] and nothing is restored.
    pub fn restore(machine: &StateMachine<M>, snapshot: &Snapshot<M>, mut context: Option<&mut StateMachineContext<M>>) -> Result<Self, SnapshotError> {
        snapshot.validate()?;
        let mut instance = Self::new(machine);
        for (name, value) in &snapshot.variables {
            if let Some(&i) = machine.variable_index.get(name) {
                let slot = &mut instance.variables[i as usize];
                if core::mem::discriminant(slot) == core::mem::discriminant(value) && !matches!(value, Value::Float(x) if !x.is_finite()) {
                    *slot = *value;
                    // A damped variable goes on towards its saved target (or
                    // stays where it is, from a snapshot without one).
                    if let (Value::Float(x), Some(d)) = (*value, instance.damped.iter_mut().find(|d| d.0 == i)) {
                        d.2 = snapshot.targets.iter().find(|(n, _)| n == name).map_or(x, |t| t.1);
                    }
                }
            }
        }
        for (l, layer) in machine.layers.iter().enumerate() {
            let Some(saved) = snapshot.layers.iter().find(|s| *s.layer == *layer.name) else { continue };
            let find = |s: &StateSnapshot<M>| {
                layer.states.iter().position(|st| *st.name == *s.state).map(|i| ActiveState { state: i as u16, player: s.player, ratio: s.ratio, normalized: s.normalized })
            };
            let Some(current) = find(&saved.current) else { continue };
            let fade = saved.fade.as_ref().and_then(|f| {
                let fits = |t: &&super::compile::TransitionRt| *t.label == *f.transition && t.to == current.state;
                let t = layer.transitions.get(f.index).filter(fits).map(|_| f.index).or_else(|| layer.transitions.iter().position(|t| fits(&t)))?;
                let by_name = f.from.as_deref().and_then(|n| layer.states.iter().position(|st| *st.name == *n));
                let from = by_name.map(|i| i as u16).or(layer.transitions[t].from).unwrap_or(current.state);
                let interruption = if f.interruptible { layer.transitions[t].interruption } else { super::definition::Interruption::None };
                // An inertialisation's offsets live in the context and are not
                // saved: restoring ends it (the destination shows at once).
                if layer.transitions[t].inertialize {
                    return None;
                }
                Some(Fade { transition: t as u16, from, elapsed: f.elapsed, duration: f.duration, curve: f.curve, interruptible: f.interruptible, interruption, inertial: None })
            });
            let mut source = Source::None;
            if fade.is_some() {
                if let Some(s) = saved.source.as_ref().and_then(find) {
                    source = Source::Live(s);
                } else if let (Some((pose, f)), Some(ctx)) = (&saved.frozen_pose, context.as_deref_mut()) {
                    if ctx.restore_held(machine, l, pose, factor(*f)) {
                        source = Source::Frozen;
                    }
                }
            }
            let fade = if matches!(source, Source::None) { None } else { fade };
            let frozen = matches!(source, Source::Frozen);
            // The context already holds the frozen pose: keep generations equal.
            let generation = context.as_deref().map_or(0, |c| c.layer_generation(l));
            let mut held_states = HeldStates::default();
            if frozen {
                for s in saved.held_states.iter().filter_map(|n| layer.states.iter().position(|st| *st.name == **n)) {
                    held_states.push(s as u16);
                }
            }
            instance.layers[l] = LayerState { current, source, fade, freeze_generation: generation, entered_pending: saved.entered_pending, held_states, inertial_generation: 0 };
            if let (Some(f), Some((pose, f_last)), Some(ctx)) = (fade, &saved.last_pose, context.as_deref_mut()) {
                if f.interruptible {
                    if frozen {
                        // The held-pose buffer holds the frozen source: the
                        // last pose is rebuilt from the restored state (the
                        // same pose when saved after an evaluate).
                        ctx.restore_last_from(machine, &instance, l);
                    } else {
                        ctx.restore_last(machine, l, pose, factor(*f_last));
                    }
                }
            }
        }
        Ok(instance)
    }
}

//! The per-character state machine instance: variables and, per layer, the
//! active state, the cross-fade in progress and its source.

use super::compile::{MotionRt, StateMachine, VariableId};
use super::definition::{FadeCurve, Interruption, VariableValue};
use super::matching::MatchedState;
use crate::blend_space::RootMotionCache;
use crate::math::{GlamBackend, MathBackend};
use crate::montage::MontagePlayer;
use serde::{Deserialize, Serialize};

/// A variable's current value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum Value {
    /// A float.
    Float(f32),
    /// A bool.
    Bool(bool),
    /// An int.
    Int(i32),
    /// A trigger: `true` while set, until a transition consumes it.
    Trigger(bool),
}

impl Value {
    pub(crate) fn from_default(v: VariableValue) -> Self {
        match v {
            VariableValue::Float(x) => Value::Float(x),
            VariableValue::Bool(b) => Value::Bool(b),
            VariableValue::Int(i) => Value::Int(i),
            VariableValue::Trigger => Value::Trigger(false),
        }
    }
    pub(crate) fn type_name(&self) -> &'static str {
        match self {
            Value::Float(_) => "Float",
            Value::Bool(_) => "Bool",
            Value::Int(_) => "Int",
            Value::Trigger(_) => "Trigger",
        }
    }
}

/// Why a variable could not be set.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum VariableError {
    /// No variable has that name.
    #[error("unknown variable '{name}'; valid variables: {}", valid.join(", "))]
    Unknown {
        /// The name given.
        name: String,
        /// The machine's variables.
        valid: Vec<String>,
    },
    /// The variable has another type.
    #[error("variable '{name}' is {actual}, not {expected}")]
    WrongType {
        /// The variable.
        name: String,
        /// Its type.
        actual: &'static str,
        /// The type used.
        expected: &'static str,
    },
    /// A float value that is NaN or infinite.
    #[error("variable '{name}' cannot be set to {value}; use a finite number")]
    NotFinite {
        /// The variable.
        name: String,
        /// The value.
        value: f32,
    },
    /// The id belongs to another machine.
    #[error("variable id {0} is out of range for this state machine")]
    BadId(u16),
}

/// A state playing in a layer.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub(crate) struct ActiveState<M: MathBackend> {
    pub state: u16,
    /// Clip states: the montage player.
    pub player: MontagePlayer<M>,
    /// Blend-space states: the unbounded phase (ratio of the blended cycle).
    pub ratio: f64,
    /// Played length as a ratio of the state's length (unbounded).
    pub normalized: f64,
}


impl<M: MathBackend> ActiveState<M> {
    /// Enters `state` at `offset` (ratio of its length).
    pub fn enter(machine: &StateMachine<M>, layer: usize, state: u16, offset: f32) -> Self {
        let mut player = MontagePlayer::new();
        let mut ratio = 0.0;
        match &machine.layers[layer].states[state as usize].motion {
            MotionRt::Clip { montage, speed, .. } => {
                player.set_speed(if *speed < 0.0 { -1.0 } else { 1.0 });
                player.play(montage);
                if offset > 0.0 {
                    let t = offset as f64 * montage.duration_seconds();
                    player.seek(montage, if *speed < 0.0 { montage.duration_seconds() - t } else { t });
                }
            }
            MotionRt::Matching(_) => {
                // The player carries the pending `started`: the first
                // update restarts the state's matcher.
                player.set_started_pending();
            }
            MotionRt::BlendSpace { .. } => {
                // No montage: the player only carries the pending `started`.
                ratio = offset as f64;
                player.set_started_pending();
            }
            MotionRt::Empty => {}
        }
        Self { state, player, ratio, normalized: offset as f64 }
    }
}

/// Where a cross-fade blends from.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub(crate) enum Source<M: MathBackend> {
    /// No cross-fade.
    None,
    /// The previous state, still playing.
    Live(ActiveState<M>),
    /// The pose at the moment a cross-fade was interrupted, held still.
    Frozen,
}


/// A cross-fade in progress.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(crate) struct Fade {
    pub transition: u16,
    /// The state the transition left (a `"*"` transition's actual source).
    #[serde(default)]
    pub from: u16,
    pub elapsed: f32,
    pub duration: f32,
    pub curve: FadeCurve,
    pub interruptible: bool,
    /// Which transitions may interrupt (older snapshots: from `interruptible`).
    #[serde(default)]
    pub interruption: Interruption,
    /// An inertialisation (no source is evaluated; the context's offsets
    /// decay): the `dt` of the update that switched.
    #[serde(default)]
    pub inertial: Option<f32>,
}

impl Fade {
    /// Weight of the destination state.
    pub fn weight(&self) -> f32 {
        if self.duration <= 0.0 { 1.0 } else { self.curve.apply(self.elapsed / self.duration) }
    }
}

/// One layer's state.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub(crate) struct LayerState<M: MathBackend> {
    pub current: ActiveState<M>,
    pub source: Source<M>,
    pub fade: Option<Fade>,
    /// Bumped when a cross-fade is interrupted: the evaluation context then
    /// captures the layer's last pose as the frozen source.
    pub freeze_generation: u32,
    /// The initial state's `entered` event is still to be sent.
    pub entered_pending: bool,
    /// The states shown in an interrupted fade's held pose, in the order
    /// they were entered: their `state_exited` fires when the held pose has
    /// faded out.
    #[serde(default)]
    pub held_states: HeldStates,
    /// Bumped when an inertialised transition fires: the evaluation context
    /// then computes the new offsets.
    #[serde(default)]
    pub inertial_generation: u32,
}

/// Most states whose `state_exited` waits for a held pose to fade out;
/// interrupting more often than this within one fade exits the oldest at
/// once.
pub const MAX_HELD_STATES: usize = 4;

/// The states of a held pose (see [`LayerState::held_states`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub(crate) struct HeldStates {
    states: [u16; MAX_HELD_STATES],
    count: u8,
}

impl HeldStates {
    /// Adds `state`; when full, the oldest is returned (it exits now).
    pub fn push(&mut self, state: u16) -> Option<u16> {
        let n = (self.count as usize).min(MAX_HELD_STATES);
        if n == MAX_HELD_STATES {
            let oldest = self.states[0];
            self.states.copy_within(1.., 0);
            self.states[MAX_HELD_STATES - 1] = state;
            return Some(oldest);
        }
        self.states[n] = state;
        self.count += 1;
        None
    }
    /// The held states, oldest first.
    pub fn as_slice(&self) -> &[u16] {
        &self.states[..(self.count as usize).min(MAX_HELD_STATES)]
    }
    /// Forgets them all.
    pub fn clear(&mut self) {
        self.count = 0;
    }
}


/// What a layer is doing, for UI and debugging.
#[derive(Clone, Debug, PartialEq)]
pub struct LayerStatus {
    /// The current (destination) state's index.
    pub state: usize,
    /// Played length of the current state as a ratio of its length (unbounded).
    pub normalized_time: f64,
    /// The transition blending in, if any: `(transition index, progress 0..1)`.
    pub transition: Option<(usize, f32)>,
    /// The state being faded out (`None` when frozen or not fading).
    pub source_state: Option<usize>,
    /// True while the layer fades out the held pose of an interrupted
    /// transition (then `source_state` is `None`).
    pub from_held_pose: bool,
    /// The current state's share of the layer's pose: the transition's
    /// curve at its progress (1 when no transition runs; an inertialised
    /// transition shows its progress).
    pub destination_weight: f32,
}

/// Per-character instance of a [`StateMachine`]: variables and per-layer
/// playback. Allocated once (`new`); `update` and `evaluate` allocate nothing.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct StateMachineInstance<M: MathBackend = GlamBackend> {
    pub(crate) variables: Vec<Value>,
    /// The damped float variables: `(variable, time constant, target)`.
    #[serde(default)]
    pub(crate) damped: Vec<(u16, f32, f32)>,
    pub(crate) layers: Vec<LayerState<M>>,
    /// Root samples of the base layer's current blend-space state at its last
    /// ratio (a pure cache, reset when the base layer changes state; only the
    /// base layer's root motion is returned).
    #[serde(skip)]
    pub(crate) root_cache: RootMotionCache<M>,
    /// Per motion-matching state of the machine: its matcher, simulation
    /// and pose (made again on the first update after deserialising).
    #[serde(skip)]
    pub(crate) matched: Vec<Option<MatchedState<M>>>,
}


/// One playback per motion-matching state of `machine`, in slot order.
pub(crate) fn matched_states<M: MathBackend>(machine: &StateMachine<M>) -> Vec<Option<MatchedState<M>>> {
    let mut out: Vec<Option<MatchedState<M>>> = (0..machine.matched_count).map(|_| None).collect();
    for state in machine.layers.iter().flat_map(|l| l.states.iter()) {
        if let MotionRt::Matching(m) = &state.motion {
            if let Some(slot) = out.get_mut(m.slot as usize) {
                *slot = Some(MatchedState::new(m, &machine.rest_pose));
            }
        }
    }
    out
}

impl<M: MathBackend> StateMachineInstance<M> {
    /// A new instance: default variables, every layer in its initial state.
    pub fn new(machine: &StateMachine<M>) -> Self {
        Self {
            variables: machine.variables.iter().map(|v| Value::from_default(v.default)).collect(),
            damped: machine
                .variables
                .iter()
                .enumerate()
                .filter(|(_, v)| v.damping > 0.0)
                .map(|(i, v)| (i as u16, v.damping, if let VariableValue::Float(x) = v.default { x } else { 0.0 }))
                .collect(),
            layers: (0..machine.layers.len())
                .map(|l| LayerState {
                    current: ActiveState::enter(machine, l, machine.layers[l].initial, 0.0),
                    source: Source::None,
                    fade: None,
                    freeze_generation: 0,
                    entered_pending: true,
                    held_states: HeldStates::default(),
                    inertial_generation: 0,
                })
                .collect(),
            root_cache: RootMotionCache::default(),
            matched: matched_states(machine),
        }
    }

    fn slot(&mut self, machine: &StateMachine<M>, name: &str) -> Result<(usize, &mut Value), VariableError> {
        let i = *machine.variable_index.get(name).ok_or_else(|| VariableError::Unknown { name: name.into(), valid: machine.variable_names().map(str::to_owned).collect() })?;
        Ok((i as usize, &mut self.variables[i as usize]))
    }

    fn set(&mut self, machine: &StateMachine<M>, name: &str, value: Value) -> Result<(), VariableError> {
        if let Value::Float(x) = value {
            if !x.is_finite() {
                return Err(VariableError::NotFinite { name: name.into(), value: x });
            }
        }
        let (i, slot) = self.slot(machine, name)?;
        if core::mem::discriminant(slot) != core::mem::discriminant(&value) {
            return Err(VariableError::WrongType { name: name.into(), actual: slot.type_name(), expected: value.type_name() });
        }
        self.store(i, value);
        Ok(())
    }

    /// Stores a checked value: a damped float's target, else the value.
    fn store(&mut self, i: usize, value: Value) {
        if let (Value::Float(x), Some(d)) = (value, self.damped.iter_mut().find(|d| d.0 as usize == i)) {
            d.2 = x;
        } else {
            self.variables[i] = value;
        }
    }

    /// Moves the damped float variables towards their targets by `dt`
    /// seconds (called first by `update`).
    pub(crate) fn damp(&mut self, dt: f32) {
        for &(i, tau, target) in &self.damped {
            if let Some(Value::Float(x)) = self.variables.get_mut(i as usize) {
                let k = 1.0 - (-dt / tau).exp();
                *x += (target - *x) * k;
                if (target - *x).abs() <= f32::EPSILON * target.abs().max(1.0) {
                    *x = target;
                }
            }
        }
    }

    /// The value a damped float variable approaches (its last set value);
    /// for any other variable its value.
    pub fn target(&self, machine: &StateMachine<M>, name: &str) -> Option<Value> {
        let &i = machine.variable_index.get(name)?;
        match self.damped.iter().find(|d| d.0 == i) {
            Some(d) => Some(Value::Float(d.2)),
            None => self.variables.get(i as usize).copied(),
        }
    }

    /// Sets a float variable by name.
    pub fn set_float(&mut self, machine: &StateMachine<M>, name: &str, value: f32) -> Result<(), VariableError> {
        self.set(machine, name, Value::Float(value))
    }
    /// Sets a bool variable by name.
    pub fn set_bool(&mut self, machine: &StateMachine<M>, name: &str, value: bool) -> Result<(), VariableError> {
        self.set(machine, name, Value::Bool(value))
    }
    /// Sets an int variable by name.
    pub fn set_int(&mut self, machine: &StateMachine<M>, name: &str, value: i32) -> Result<(), VariableError> {
        self.set(machine, name, Value::Int(value))
    }
    /// Sets a trigger by name (a transition using it consumes it).
    pub fn set_trigger(&mut self, machine: &StateMachine<M>, name: &str) -> Result<(), VariableError> {
        self.set(machine, name, Value::Trigger(true))
    }
    /// Clears a trigger by name.
    pub fn reset_trigger(&mut self, machine: &StateMachine<M>, name: &str) -> Result<(), VariableError> {
        self.set(machine, name, Value::Trigger(false))
    }
    /// Sets a variable by id (no name lookup: the per-frame way). The value's
    /// type must match the variable's.
    pub fn set_by_id(&mut self, id: VariableId, value: Value) -> Result<(), VariableError> {
        let slot = self.variables.get_mut(id.0 as usize).ok_or(VariableError::BadId(id.0))?;
        if core::mem::discriminant(slot) != core::mem::discriminant(&value) {
            return Err(VariableError::WrongType { name: format!("#{}", id.0), actual: slot.type_name(), expected: value.type_name() });
        }
        if let Value::Float(x) = value {
            if !x.is_finite() {
                return Err(VariableError::NotFinite { name: format!("#{}", id.0), value: x });
            }
        }
        self.store(id.0 as usize, value);
        Ok(())
    }
    /// A variable's value by name.
    pub fn get(&self, machine: &StateMachine<M>, name: &str) -> Option<Value> {
        machine.variable_index.get(name).map(|&i| self.variables[i as usize])
    }
    /// A variable's value by id.
    pub fn get_by_id(&self, id: VariableId) -> Option<Value> {
        self.variables.get(id.0 as usize).copied()
    }
    /// Every variable's value, by id.
    pub fn values(&self) -> &[Value] {
        &self.variables
    }

    /// What layer `layer` is doing.
    pub fn layer_status(&self, layer: usize) -> Option<LayerStatus> {
        let l = self.layers.get(layer)?;
        Some(LayerStatus {
            state: l.current.state as usize,
            normalized_time: l.current.normalized,
            transition: l.fade.map(|f| (f.transition as usize, if f.duration > 0.0 { (f.elapsed / f.duration).min(1.0) } else { 1.0 })),
            source_state: match &l.source {
                Source::Live(s) => Some(s.state as usize),
                _ => None,
            },
            from_held_pose: matches!(l.source, Source::Frozen),
            destination_weight: l.fade.map_or(1.0, |f| if f.inertial.is_some() { if f.duration > 0.0 { (f.elapsed / f.duration).min(1.0) } else { 1.0 } } else { f.weight() }),
        })
    }

    /// The sample weights of layer `layer`'s current state when it is a
    /// blend space, `(clip name, position, weight)` per sample (empty
    /// otherwise; a blend tree: per clip at its ends, with its position in
    /// its own blend space and its weight through the tree). For tools: it
    /// allocates.
    pub fn blend_space_weights<'m>(&self, machine: &'m StateMachine<M>, layer: usize) -> Vec<(&'m str, [f32; 2], f32)> {
        let Some(l) = self.layers.get(layer) else { return Vec::new() };
        let Some(state) = machine.layers.get(layer).and_then(|lr| lr.states.get(l.current.state as usize)) else { return Vec::new() };
        let super::compile::MotionRt::BlendSpace { space, x, y, tree, .. } = &state.motion else { return Vec::new() };
        let mut weights = vec![0.0f32; space.samples().len()];
        super::blend_tree::leaf_weights(space, tree.as_deref(), [self.float(*x), y.map_or(0.0, |y| self.float(y))], &self.variables, &mut weights);
        let position = |i: usize, s: &crate::blend_space::BlendSample| tree.as_ref().and_then(|t| t.positions.get(i).copied()).unwrap_or(s.position);
        space.samples().iter().enumerate().zip(weights).map(|((i, s), w)| (machine.clip_names.get(s.clip).map_or("", |n| &**n), position(i, s), w)).collect()
    }

    /// Bytes this value occupies, counting `Vec` capacities: the inline
    /// struct (with the base layer's root-motion cache), the variable values
    /// and the per-layer states (each with its current and cross-fade source
    /// [`MontagePlayer`]s, which are heap-free).
    pub fn memory_bytes(&self) -> usize {
        use core::mem::size_of;
        size_of::<Self>()
            + self.variables.capacity() * size_of::<Value>()
            + self.damped.capacity() * size_of::<(u16, f32, f32)>()
            + self.layers.capacity() * size_of::<LayerState<M>>()
            + self.matched.capacity() * size_of::<Option<MatchedState<M>>>()
            + self.matched.iter().flatten().map(|m| m.memory_bytes() - size_of::<MatchedState<M>>()).sum::<usize>()
    }

    pub(crate) fn float(&self, var: u16) -> f32 {
        float(&self.variables, var)
    }
}

/// Variable `var` of `variables` as a float (0 when it is not a float).
#[inline]
pub(crate) fn float(variables: &[Value], var: u16) -> f32 {
    match variables.get(var as usize) {
        Some(Value::Float(x)) => *x,
        _ => 0.0,
    }
}

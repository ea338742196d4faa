//! Resolving a [`StateMachineDefinition`] against a skeleton and its clips:
//! every name becomes an index, every rule is checked, once.

use super::definition::*;
use super::held::HeldLayout;
use super::matching::MatchingRt;
use super::nested;
use super::blend_tree::{BlendTreeRt, Child, TreeNode, MAX_TREE_DEPTH};
use crate::blend_space::{BlendSample, BlendSpace, BlendSpaceError, MAX_BLEND_SPACE_SAMPLES};
use crate::additive::AdditiveReference;
use crate::clip::Clip;
use crate::compress::CompressedClip;
use crate::mask::{JointMask, MaskError};
use crate::motion_matching::{MotionDatabase, MotionMatcher};
use crate::math::{GlamBackend, MathBackend};
use crate::montage::{Montage, MontageDefinition, MontageError, MontageSection};
use crate::root_motion::{ClipRootMotion, RootMotionMode};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;
use std::collections::HashMap;
use std::sync::Arc;

/// Why a state machine definition cannot be used. Each names the place in the
/// definition and, for unknown names, lists the valid choices.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateMachineError {
    /// A motion-matching state cannot play (its database does not fit the
    /// skeleton or clips, or its settings are out of range).
    #[error("{context}: motion matching: {reason}")]
    MotionMatching {
        /// Where.
        context: String,
        /// Why, and how to fix it.
        reason: String,
    },
    /// The definition has no layers.
    #[error("the state machine has no layers; add at least one layer with states")]
    NoLayers,
    /// Two things of one kind share a name.
    #[error("{what} '{name}' is defined twice{context}; names must be unique")]
    Duplicate {
        /// "variable", "layer", "state", "mask".
        what: &'static str,
        /// The repeated name.
        name: String,
        /// Where (e.g. " in layer 'base'").
        context: String,
    },
    /// A name that does not exist.
    #[error("{context}: unknown {what} '{name}'; valid {what}s: {}", if valid.is_empty() { "(none)".to_owned() } else { valid.join(", ") })]
    Unknown {
        /// "state", "variable", "clip", "mask", "joint".
        what: &'static str,
        /// The unknown name.
        name: String,
        /// The valid names.
        valid: Vec<String>,
        /// Where the name was used.
        context: String,
    },
    /// A variable of the wrong type, e.g. a bool compared with a float.
    #[error("{context}: variable '{name}' is {actual} but is used as {expected}")]
    TypeMismatch {
        /// The variable.
        name: String,
        /// Its declared type.
        actual: &'static str,
        /// The type the use requires.
        expected: &'static str,
        /// Where.
        context: String,
    },
    /// A number outside its valid range (negative duration, NaN weight, …).
    #[error("{context}: {what} is {value}; {rule}")]
    BadValue {
        /// Which value.
        what: &'static str,
        /// The value.
        value: f32,
        /// The rule it breaks.
        rule: &'static str,
        /// Where.
        context: String,
    },
    /// A layer has no states.
    #[error("layer '{layer}' has no states")]
    EmptyLayer {
        /// The layer.
        layer: String,
    },
    /// A mask could not be built.
    #[error("mask '{mask}': {source}")]
    Mask {
        /// The mask.
        mask: String,
        /// Why.
        source: MaskError,
    },
    /// A blend space is invalid.
    #[error("{context}: {source}")]
    BlendSpace {
        /// Where.
        context: String,
        /// Why.
        source: BlendSpaceError,
    },
    /// A clip state's montage is invalid.
    #[error("{context}: {source}")]
    Montage {
        /// Where.
        context: String,
        /// Why.
        source: MontageError,
    },
    /// A sub-state machine is malformed (see the message; e.g. `AtExit`
    /// on a transition that does not leave a sub-machine, a `/` in a state
    /// name of a layer with sub-machines, nesting deeper than 8).
    #[error("{context}: {problem}")]
    Nesting {
        /// Where.
        context: String,
        /// What is wrong and how to fix it.
        problem: &'static str,
    },
    /// An additive layer's clip could not be made additive.
    #[error("{context}: {source}")]
    Clip {
        /// Where.
        context: String,
        /// Why.
        source: crate::clip::ClipError,
    },
}

/// Something legal but probably a mistake.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum StateMachineWarning {
    /// No transition path leads from the layer's initial state to this state.
    UnreachableState {
        /// The layer.
        layer: String,
        /// The state.
        state: String,
    },
    /// A transition can never fire because a state has no way out and no
    /// condition ever changes (reported for `AtEnd` on looping clips).
    AtEndOnLoopingState {
        /// The layer.
        layer: String,
        /// The state.
        state: String,
    },
    /// `AtEnd` on a blend-space state: a blend space has no end, so the
    /// condition holds once it has completed a cycle (and from then on).
    AtEndOnBlendSpace {
        /// The layer.
        layer: String,
        /// The state.
        state: String,
    },
    /// A clip state without `loop_mode` whose clip plays once (glTF clips
    /// import as play-once): it holds its last frame after one pass.
    ClipPlaysOnce {
        /// The layer.
        layer: String,
        /// The state.
        state: String,
        /// The clip.
        clip: String,
    },
    /// A condition that can never hold (`ExitTime` or `AtEnd` on an `Empty`
    /// state, `ExitTime` above 1 on a play-once clip).
    NeverHolds {
        /// The layer.
        layer: String,
        /// The transition (`from -> to`).
        transition: String,
        /// The condition.
        condition: String,
    },
    /// Transitions of duration 0 without conditions form a cycle: the layer
    /// switches state on every update and never settles.
    InstantCycle {
        /// The layer.
        layer: String,
        /// The states of the cycle, the first repeated at the end.
        states: Vec<String>,
    },
    /// A mask that selects no joint (every weight 0): its layer shows nothing.
    EmptyMask {
        /// The mask.
        mask: String,
    },
    /// A state in a sync group that cannot be synchronised: an `Empty`
    /// state, a ping-pong clip, or clips without sync markers.
    UnsyncedState {
        /// The layer.
        layer: String,
        /// The state.
        state: String,
        /// Why.
        reason: &'static str,
    },
}

impl core::fmt::Display for StateMachineWarning {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        match self {
            StateMachineWarning::UnreachableState { layer, state } => write!(f, "layer '{layer}': state '{state}' is unreachable from the initial state"),
            StateMachineWarning::AtEndOnLoopingState { layer, state } => {
                write!(f, "layer '{layer}': a transition from '{state}' waits for AtEnd, which a looping clip reaches only at the end of each loop")
            }
            StateMachineWarning::AtEndOnBlendSpace { layer, state } => {
                write!(f, "layer '{layer}': a transition from blend space '{state}' waits for AtEnd; a blend space has no end, so AtEnd holds once it completed a cycle (use ExitTime(1.0) to say so)")
            }
            StateMachineWarning::ClipPlaysOnce { layer, state, clip } => write!(
                f,
                "layer '{layer}' state '{state}': clip '{clip}' plays once and then holds its last frame (glTF clips import as play-once); add `loop_mode: Repeat` to loop it, or `loop_mode: Once` to keep this and silence the warning"
            ),
            StateMachineWarning::NeverHolds { layer, transition, condition } => {
                write!(f, "layer '{layer}' transition {transition}: {condition} can never hold there (an Empty state has no length; a play-once clip stops at normalized time 1)")
            }
            StateMachineWarning::InstantCycle { layer, states } => {
                write!(f, "layer '{layer}': transitions of duration 0 without conditions form a cycle ({}): the layer switches state on every update and never settles", states.join(" -> "))
            }
            StateMachineWarning::EmptyMask { mask } => write!(f, "mask '{mask}' selects no joint (every weight is 0): a layer using it shows nothing"),
            StateMachineWarning::UnsyncedState { layer, state, reason } => {
                write!(f, "layer '{layer}' state '{state}' is in a sync group but {reason}: it plays unsynchronised (add sync_markers for its clips, or remove sync_group)")
            }
        }
    }
}

/// A resolved variable.
#[derive(Clone, Debug)]
pub(crate) struct VariableRt {
    pub name: Arc<str>,
    pub default: VariableValue,
    /// Time constant (s) of a damped float variable, 0 if not damped.
    pub damping: f32,
}

/// What a runtime state plays.
#[derive(Clone, Debug)]
pub(crate) enum MotionRt<M: MathBackend> {
    Empty,
    Clip { montage: Montage<M>, speed: f32, speed_variable: Option<u16> },
    BlendSpace { space: BlendSpace, x: u16, y: Option<u16>, speed: f32, root_motion: RootMotionMode, motions: Vec<ClipRootMotion<M>>, tree: Option<Box<BlendTreeRt>> },
    Matching(Box<MatchingRt<M>>),
}

#[derive(Clone, Debug)]
pub(crate) struct StateRt<M: MathBackend> {
    pub name: Arc<str>,
    pub motion: MotionRt<M>,
    /// Where the key cursors of each clip the state samples (montage section
    /// or blend-space sample) start in a context's cursor array.
    pub slots: Vec<usize>,
    /// The state's sync group in its layer.
    pub sync_group: Option<u16>,
}

#[derive(Clone, Debug)]
pub(crate) enum ConditionRt {
    Float { var: u16, op: Compare, value: f32, tolerance: f32 },
    Int { var: u16, op: Compare, value: i32 },
    Bool { var: u16, value: bool },
    Trigger(u16),
    ExitTime(f32),
    AtEnd,
}

#[derive(Clone, Debug)]
pub(crate) struct TransitionRt {
    /// `None`: any state.
    pub from: Option<u16>,
    pub to: u16,
    pub conditions: Vec<ConditionRt>,
    pub duration: f32,
    pub curve: FadeCurve,
    pub offset: f32,
    pub interruptible: bool,
    /// Which transitions may interrupt the fade (`None` when not interruptible).
    pub interruption: Interruption,
    /// `"*"` transitions: the states it does not leave.
    pub except: Vec<u16>,
    /// Inertialised (base layer): no cross-fade, the offset decays.
    pub inertialize: bool,
    /// `"from->to"`, for transition events.
    pub label: Arc<str>,
}

impl TransitionRt {
    /// Whether the transition leaves state `s` (its own `from`, or any state
    /// but its destination and its `except` list for `"*"`).
    #[inline]
    pub(crate) fn applies_to(&self, s: u16) -> bool {
        match self.from {
            Some(f) => f == s,
            None => self.to != s && !self.except.contains(&s),
        }
    }
}

#[derive(Clone, Debug)]
pub(crate) struct LayerRt<M: MathBackend> {
    pub name: Arc<str>,
    pub weight: f32,
    pub mask: Option<JointMask>,
    pub blend: LayerBlend,
    pub initial: u16,
    pub states: Vec<StateRt<M>>,
    pub transitions: Vec<TransitionRt>,
    /// The values a held (interrupted-fade) pose of this layer stores.
    pub held: HeldLayout,
}

/// A clip's sync markers: `(marker id, clip time in seconds)`, sorted by time.
pub(crate) type Markers = Vec<(u16, f32)>;

/// A validated state machine bound to a skeleton and clip list: immutable,
/// shared by every character that uses it (wrap it in an `Arc`).
#[derive(Clone, Debug)]
pub struct StateMachine<M: MathBackend = GlamBackend> {
    pub(crate) definition: StateMachineDefinition,
    pub(crate) variables: Vec<VariableRt>,
    pub(crate) variable_index: HashMap<String, u16>,
    pub(crate) layers: Vec<LayerRt<M>>,
    /// The clips states play (additive layers get additive copies).
    pub(crate) clips: Vec<Clip<M>>,
    pub(crate) joint_count: usize,
    /// The skeleton's rest pose (rebuilding held poses for snapshots).
    pub(crate) rest_pose: Vec<JointTransform<M>>,
    /// Per clip: which properties of each joint it animates (see
    /// [`crate::accumulate::track_bits`]).
    pub(crate) clip_bits: Vec<Vec<u8>>,
    /// The clips' names, shared by the events that name them.
    pub(crate) clip_names: Vec<Arc<str>>,
    /// Key cursors of every clip every state samples (see [`StateRt::slots`]).
    pub(crate) cursor_count: usize,
    /// Vector and quaternion slots of every layer's held pose.
    pub(crate) held_vec3: usize,
    pub(crate) held_quat: usize,
    /// Per clip of `clips`: its sync markers, sorted by time.
    pub(crate) markers: Vec<Markers>,
    /// Per clip of `clips`: the compressed form poses are sampled from, if
    /// [`StateMachine::compress_clips`] made one (events, curves, durations,
    /// sync markers and root motion still come from `clips`).
    pub(crate) compressed: Vec<Option<CompressedClip>>,
    /// Per compressed clip: which properties of each joint it stores.
    pub(crate) compressed_bits: Vec<Vec<u8>>,
    /// [`StateMachine::drop_exact_tracks`] cut the compressed clips' exact tracks.
    pub(crate) exact_tracks_dropped: bool,
    /// Sync marker names, by id.
    pub(crate) marker_names: Vec<Arc<str>>,
    /// Motion-matching states (each instance plays each in its own slot).
    pub(crate) matched_count: usize,
    warnings: Vec<StateMachineWarning>,
}

fn unknown(what: &'static str, name: &str, valid: impl Iterator<Item = String>, context: String) -> StateMachineError {
    StateMachineError::Unknown { what, name: name.to_owned(), valid: valid.collect(), context }
}

fn check(what: &'static str, value: f32, ok: bool, rule: &'static str, context: &str) -> Result<(), StateMachineError> {
    if ok && value.is_finite() {
        Ok(())
    } else {
        Err(StateMachineError::BadValue { what, value, rule, context: context.to_owned() })
    }
}

/// Every problem of a definition: all its errors (none when it can be
/// used) and its warnings, from [`StateMachine::validate`].
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ValidationReport {
    /// Everything that makes the definition unusable, in definition order.
    pub errors: Vec<StateMachineError>,
    /// Legal but suspicious things (the machine still runs).
    pub warnings: Vec<StateMachineWarning>,
}

/// Unwraps a result, or records its error and evaluates `$on_err` (to skip
/// the item or use a placeholder), so compiling goes on and finds every error.
macro_rules! or_record {
    ($errors:expr, $result:expr, $on_err:expr) => {
        match $result {
            Ok(v) => v,
            Err(e) => {
                $errors.push(e);
                $on_err
            }
        }
    };
}

impl<M: MathBackend> StateMachine<M> {
    /// Validates `definition` and resolves its names against `skeleton` (masks)
    /// and `clips` (by [`Clip::name`]: the glTF animation names). Returns the
    /// first error; [`StateMachine::validate`] lists them all.
    pub fn new(definition: StateMachineDefinition, skeleton: &Skeleton<M>, clips: &[Clip<M>]) -> Result<Self, StateMachineError> {
        Self::with_databases(definition, skeleton, clips, &[])
    }

    /// [`StateMachine::new`] with motion databases for the
    /// `MotionMatching(database: "name", ...)` states, by name. Each
    /// database's clips must be among `clips` (by name); a clip the
    /// database was built looping loops there.
    pub fn with_databases(
        definition: StateMachineDefinition,
        skeleton: &Skeleton<M>,
        clips: &[Clip<M>],
        databases: &[(&str, Arc<MotionDatabase>)],
    ) -> Result<Self, StateMachineError> {
        let (machine, mut errors, _) = Self::compile(definition, skeleton, clips, databases);
        match machine {
            Some(m) if errors.is_empty() => Ok(m),
            _ => Err(if errors.is_empty() { StateMachineError::NoLayers } else { errors.swap_remove(0) }),
        }
    }

    /// Every error and warning of `definition` on `skeleton` and `clips`, in
    /// one pass (a broken state or transition is reported and skipped, so
    /// the rest is still checked).
    pub fn validate(definition: &StateMachineDefinition, skeleton: &Skeleton<M>, clips: &[Clip<M>]) -> ValidationReport {
        Self::validate_with_databases(definition, skeleton, clips, &[])
    }

    /// [`StateMachine::validate`] with the motion databases of
    /// [`StateMachine::with_databases`].
    pub fn validate_with_databases(
        definition: &StateMachineDefinition,
        skeleton: &Skeleton<M>,
        clips: &[Clip<M>],
        databases: &[(&str, Arc<MotionDatabase>)],
    ) -> ValidationReport {
        let (_, errors, warnings) = Self::compile(definition.clone(), skeleton, clips, databases);
        ValidationReport { errors, warnings }
    }

    fn compile(
        definition: StateMachineDefinition,
        skeleton: &Skeleton<M>,
        clips: &[Clip<M>],
        databases: &[(&str, Arc<MotionDatabase>)],
    ) -> (Option<Self>, Vec<StateMachineError>, Vec<StateMachineWarning>) {
        let mut errors: Vec<StateMachineError> = Vec::new();
        if definition.layers.is_empty() {
            return (None, vec![StateMachineError::NoLayers], Vec::new());
        }
        if definition.layers.len() > MAX_LAYERS {
            let e = StateMachineError::BadValue { what: "layer count", value: definition.layers.len() as f32, rule: "at most 8 layers are supported", context: "state machine".into() };
            return (None, vec![e], Vec::new());
        }
        // Indices are stored as u16: refuse what would not fit.
        let too_many = definition.variables.len() > u16::MAX as usize
            || definition.layers.iter().any(|l| l.states.len() > u16::MAX as usize || l.transitions.len() > u16::MAX as usize);
        if too_many {
            let e = StateMachineError::BadValue {
                what: "variable, state or transition count",
                value: u16::MAX as f32,
                rule: "at most 65535 variables, states per layer and transitions per layer are supported",
                context: "state machine".into(),
            };
            return (None, vec![e], Vec::new());
        }
        // Variables.
        let mut variable_index = HashMap::new();
        let mut variables = Vec::new();
        for v in &definition.variables {
            if variable_index.contains_key(&v.name) {
                errors.push(StateMachineError::Duplicate { what: "variable", name: v.name.clone(), context: String::new() });
                continue;
            }
            variable_index.insert(v.name.clone(), variables.len() as u16);
            let vctx = format!("variable '{}'", v.name);
            if let VariableValue::Float(x) = v.value {
                or_record!(errors, check("default value", x, true, "use a finite number", &vctx), ());
            }
            or_record!(errors, check("damping", v.damping, v.damping >= 0.0, "use a time constant in seconds >= 0", &vctx), ());
            if v.damping != 0.0 && !matches!(v.value, VariableValue::Float(_)) {
                errors.push(StateMachineError::BadValue { what: "damping", value: v.damping, rule: "only Float variables can be damped", context: vctx.clone() });
            }
            variables.push(VariableRt { name: Arc::from(v.name.as_str()), default: v.value, damping: v.damping });
        }
        let var_names = || variables.iter().map(|v| v.name.to_string());
        let lookup_var = |name: &str, expected: &'static str, context: &str| -> Result<u16, StateMachineError> {
            let &i = variable_index.get(name).ok_or_else(|| unknown("variable", name, var_names(), context.to_owned()))?;
            let actual = variables[i as usize].default.type_name();
            if actual != expected {
                return Err(StateMachineError::TypeMismatch { name: name.to_owned(), actual, expected, context: context.to_owned() });
            }
            Ok(i)
        };
        let mut warnings = Vec::new();
        // Masks (one that fails is reported once, not again where it is used).
        let mut masks = HashMap::new();
        let mut broken_masks = Vec::new();
        for (name, raw) in &definition.masks {
            match raw.build(skeleton) {
                Ok(mask) => {
                    if mask.weights().iter().all(|&w| w == 0.0) {
                        warnings.push(StateMachineWarning::EmptyMask { mask: name.clone() });
                    }
                    masks.insert(name.clone(), mask);
                }
                Err(source) => {
                    errors.push(StateMachineError::Mask { mask: name.clone(), source });
                    broken_masks.push(name.as_str());
                }
            }
        }
        let mut own_clips: Vec<Clip<M>> = Vec::new();
        let mut clip_slot: HashMap<(String, bool), usize> = HashMap::new();
        let mut matched_count: u16 = 0;
        let mut layers = Vec::new();
        let mut layer_names: Vec<&str> = Vec::new();
        // Sub-machines become plain states of their layer.
        let flat: Vec<nested::FlatLayer> = definition.layers.iter().map(|l| nested::flatten(l, &mut errors)).collect();
        if flat.iter().any(|f| f.layer.states.len() > u16::MAX as usize || f.layer.transitions.len() > u16::MAX as usize) {
            let e = StateMachineError::BadValue {
                what: "state or transition count",
                value: u16::MAX as f32,
                rule: "at most 65535 states and transitions per layer are supported, sub-machines flattened",
                context: "state machine".into(),
            };
            errors.push(e);
            return (None, errors, Vec::new());
        }
        for (li, fl) in flat.iter().enumerate() {
            let layer = &fl.layer;
            let lctx = format!("layer '{}'", layer.name);
            if layer_names.contains(&layer.name.as_str()) {
                errors.push(StateMachineError::Duplicate { what: "layer", name: layer.name.clone(), context: String::new() });
                continue;
            }
            layer_names.push(&layer.name);
            if layer.states.is_empty() {
                errors.push(StateMachineError::EmptyLayer { layer: layer.name.clone() });
                continue;
            }
            or_record!(errors, check("weight", layer.weight, (0.0..=1.0).contains(&layer.weight), "use a value in 0..=1", &lctx), ());
            let additive = li > 0 && layer.blend == LayerBlend::Additive;
            let mask = match &layer.mask {
                Some(m) if broken_masks.contains(&m.as_str()) => None,
                Some(m) => or_record!(errors, masks.get(m).cloned().map(Some).ok_or_else(|| unknown("mask", m, definition.masks.keys().cloned(), lctx.clone())), None),
                None => None,
            };
            let mut state_index: HashMap<&str, u16> = HashMap::new();
            for s in &layer.states {
                if state_index.contains_key(s.name.as_str()) {
                    errors.push(StateMachineError::Duplicate { what: "state", name: s.name.clone(), context: format!(" in {lctx}") });
                } else {
                    state_index.insert(&s.name, state_index.len() as u16);
                }
            }
            let state_names = || layer.states.iter().map(|s| s.name.clone());
            let mut resolve_clip = |name: &str, context: &str, own_clips: &mut Vec<Clip<M>>| resolve_clip(name, context, additive, skeleton, clips, own_clips, &mut clip_slot);
            let mut states = Vec::new();
            let mut sync_groups: Vec<&str> = Vec::new();
            for s in layer.states.iter() {
                if state_index.get(s.name.as_str()).is_some_and(|&i| i as usize != states.len()) {
                    // A duplicate (reported above): its index belongs to the first.
                    continue;
                }
                let sctx = format!("{lctx} state '{}'", s.name);
                // A broken motion is reported and the state kept as `Empty`,
                // so transitions to it resolve and are checked too.
                let motion = (|| -> Result<MotionRt<M>, StateMachineError> {
                    Ok(match &s.motion {
                        Motion::Empty => MotionRt::Empty,
                        Motion::StateMachine(_) => return Err(StateMachineError::Nesting { context: sctx.clone(), problem: "a sub-machine that could not be flattened (see the errors above)" }),
                        Motion::Clip(c) => {
                            check("speed", c.speed, true, "use a finite number", &sctx)?;
                            let clip = resolve_clip(&c.clip, &sctx, &mut own_clips)?;
                            let speed_variable = match &c.speed_variable {
                                Some(v) => Some(lookup_var(v, "Float", &sctx)?),
                                None => None,
                            };
                            if c.loop_mode.is_none() && own_clips[clip].loop_mode() == crate::sampling::LoopMode::Once {
                                warnings.push(StateMachineWarning::ClipPlaysOnce { layer: layer.name.clone(), state: s.name.clone(), clip: c.clip.clone() });
                            }
                            let def = MontageDefinition { sections: vec![MontageSection::clip(clip)], loop_mode: c.loop_mode, root_motion: c.root_motion, root_joint: c.root_joint.clone() };
                            let montage = Montage::new(def, skeleton, &own_clips).map_err(|source| StateMachineError::Montage { context: sctx.clone(), source })?;
                            MotionRt::Clip { montage, speed: c.speed, speed_variable }
                        }
                        Motion::BlendSpace1D { speed, root_motion, root_joint, .. } | Motion::BlendSpace2D { speed, root_motion, root_joint, .. } => {
                            check("speed", *speed, true, "use a finite number", &sctx)?;
                            let mut nodes = Vec::new();
                            let mut leaves = Vec::new();
                            let mut resolve = |name: &str| resolve_clip(name, &sctx, &mut own_clips);
                            let var = |name: &str| lookup_var(name, "Float", &sctx);
                            compile_tree(&s.motion, 1, &sctx, &mut resolve, &var, &mut nodes, &mut leaves)?;
                            let root = &nodes[0];
                            let (x, y) = (root.x, root.y);
                            let plain = nodes.len() == 1 && leaves.iter().all(|l| l.2 == 1.0);
                            let (space, tree) = if plain {
                                // One blend space: its samples are the clips.
                                let node = nodes.swap_remove(0);
                                let samples = node.space.samples().iter().map(|sample| match node.children[sample.clip] {
                                    Child::Leaf(i) => BlendSample { clip: leaves[i as usize].0, position: sample.position },
                                    Child::Node(_) => BlendSample { clip: 0, position: sample.position },
                                });
                                (BlendSpace::new(node.space.kind(), samples.collect()).map_err(|source| StateMachineError::BlendSpace { context: sctx.clone(), source })?, None)
                            } else {
                                // A tree: one flat space over its leaves (positions are
                                // unused: the tree gives the weights).
                                let flat: Vec<(usize, f32)> = leaves.iter().enumerate().map(|(i, l)| (l.0, i as f32)).collect();
                                let space = BlendSpace::one_d(&flat).map_err(|source| StateMachineError::BlendSpace { context: sctx.clone(), source })?;
                                let tree = BlendTreeRt { nodes, speeds: leaves.iter().map(|l| l.2).collect(), positions: leaves.iter().map(|l| l.1).collect() };
                                (space, Some(Box::new(tree)))
                            };
                            let joint = match root_joint {
                                Some(name) => Some(skeleton.joint_index(name).ok_or_else(|| unknown("root joint", name, skeleton.joint_names().iter().cloned(), sctx.clone()))?),
                                None => None,
                            };
                            let motions = root_motions(skeleton, &own_clips, &space, joint);
                            MotionRt::BlendSpace { space, x, y, speed: *speed, root_motion: *root_motion, motions, tree }
                        }
                        Motion::MotionMatching(m) => {
                            let fail = |reason: String| StateMachineError::MotionMatching { context: sctx.clone(), reason };
                            if additive {
                                return Err(fail("a motion-matching state plays whole poses: put it on a base or override layer, not an additive one".into()));
                            }
                            let database = databases.iter().find(|(n, _)| *n == m.database).map(|(_, d)| d.clone()).ok_or_else(|| {
                                unknown("motion database", &m.database, databases.iter().map(|(n, _)| n.to_string()), format!("{sctx} (give databases to StateMachine::with_databases)"))
                            })?;
                            let (mut machine_clips, mut db_clips) = (Vec::new(), Vec::new());
                            for c in database.clips() {
                                let i = resolve_clip(&c.name, &sctx, &mut own_clips)?;
                                machine_clips.push(i);
                                // A clip the database searched all through was built looping.
                                let looping = c.excluded_end == 0;
                                let clip = &own_clips[i];
                                db_clips.push(if looping && clip.loop_mode() == crate::sampling::LoopMode::Once {
                                    clip.with_loop_mode(crate::sampling::LoopMode::Repeat)
                                } else {
                                    clip.clone()
                                });
                            }
                            let velocity_x = lookup_var(&m.velocity_x, "Float", &sctx)?;
                            let velocity_z = lookup_var(&m.velocity_z, "Float", &sctx)?;
                            let turn = match &m.turn {
                                Some(v) => Some(lookup_var(v, "Float", &sctx)?),
                                None => None,
                            };
                            if !m.trajectory.is_valid() {
                                return Err(fail("trajectory: halflives must be finite and > 0, simulation_follows_animation in [0, 1], max_gap_m > 0".into()));
                            }
                            let matcher = MotionMatcher::new(skeleton, &database, &db_clips, m.matcher.clone()).map_err(|e| fail(e.to_string()))?;
                            let slot = matched_count;
                            matched_count = matched_count.saturating_add(1);
                            MotionRt::Matching(Box::new(MatchingRt {
                                slot,
                                database,
                                clips: db_clips.into(),
                                machine_clips,
                                velocity_x,
                                velocity_z,
                                turn,
                                trajectory: m.trajectory,
                                matcher,
                            }))
                        }
                    })
                })();
                let motion = or_record!(errors, motion, MotionRt::Empty);
                let sync_group = s.sync_group.as_deref().map(|g| match sync_groups.iter().position(|&n| n == g) {
                    Some(i) => i as u16,
                    None => {
                        sync_groups.push(g);
                        (sync_groups.len() - 1) as u16
                    }
                });
                states.push(StateRt { name: Arc::from(s.name.as_str()), motion, slots: Vec::new(), sync_group });
            }
            let initial = or_record!(errors, state_index.get(layer.initial.as_str()).copied().ok_or_else(|| unknown("state", &layer.initial, state_names(), format!("{lctx} initial"))), 0);
            let mut transitions = Vec::new();
            for (ti, t) in layer.transitions.iter().enumerate() {
                let tctx = format!("{lctx} transition {ti} ({} -> {})", t.from, t.to);
                let before = errors.len();
                let from = if t.from == "*" {
                    None
                } else {
                    or_record!(errors, state_index.get(t.from.as_str()).copied().map(Some).ok_or_else(|| unknown("state", &t.from, state_names().chain(["*".to_owned()]), tctx.clone())), None)
                };
                let to = or_record!(errors, state_index.get(t.to.as_str()).copied().ok_or_else(|| unknown("state", &t.to, state_names(), tctx.clone())), 0);
                or_record!(errors, check("duration", t.duration, t.duration >= 0.0, "use seconds >= 0", &tctx), ());
                or_record!(errors, check("offset", t.offset, (0.0..=1.0).contains(&t.offset), "use a ratio in 0..=1", &tctx), ());
                if let FadeCurve::Bezier(x1, y1, x2, y2) = t.curve {
                    for (what, v, ok) in [("Bezier x1", x1, (0.0..=1.0).contains(&x1)), ("Bezier x2", x2, (0.0..=1.0).contains(&x2)), ("Bezier y1", y1, true), ("Bezier y2", y2, true)] {
                        or_record!(errors, check(what, v, ok, "x control points must be in 0..=1 (y may overshoot), all finite", &tctx), ());
                    }
                }
                if t.inertialize && li > 0 {
                    errors.push(StateMachineError::BadValue { what: "inertialize", value: 1.0, rule: "inertialised transitions are supported on the base layer (the first) only; cross-fade here", context: tctx.clone() });
                }
                let mut except = Vec::new();
                for name in &t.except {
                    if t.from != "*" {
                        errors.push(StateMachineError::BadValue { what: "except list", value: t.except.len() as f32, rule: "`except` only applies to transitions from \"*\"", context: tctx.clone() });
                        break;
                    }
                    match state_index.get(name.as_str()) {
                        Some(&i) => except.push(i),
                        None => errors.push(unknown("state", name, state_names(), format!("{tctx} except"))),
                    }
                }
                let from_motion = from.and_then(|f| states.get(f as usize)).map(|s: &StateRt<M>| &s.motion);
                let mut conditions = Vec::new();
                for c in &t.conditions {
                    let condition = (|| -> Result<ConditionRt, StateMachineError> {
                        Ok(match c {
                            Condition::Float { var, op, value, tolerance } => {
                                check("value", *value, true, "use a finite number", &tctx)?;
                                check("tolerance", *tolerance, *tolerance >= 0.0, "use a value >= 0", &tctx)?;
                                ConditionRt::Float { var: lookup_var(var, "Float", &tctx)?, op: *op, value: *value, tolerance: *tolerance }
                            }
                            Condition::Int { var, op, value } => ConditionRt::Int { var: lookup_var(var, "Int", &tctx)?, op: *op, value: *value },
                            Condition::Bool { var, value } => ConditionRt::Bool { var: lookup_var(var, "Bool", &tctx)?, value: *value },
                            Condition::Trigger(var) => ConditionRt::Trigger(lookup_var(var, "Trigger", &tctx)?),
                            Condition::ExitTime(r) => {
                                check("exit time", *r, *r >= 0.0, "use a ratio >= 0", &tctx)?;
                                let once = matches!(from_motion, Some(MotionRt::Clip { montage, .. }) if montage.loop_mode() == crate::sampling::LoopMode::Once);
                                if matches!(from_motion, Some(MotionRt::Empty)) || (once && *r > 1.0) {
                                    warnings.push(StateMachineWarning::NeverHolds { layer: layer.name.clone(), transition: format!("{} -> {}", t.from, t.to), condition: format!("ExitTime({r})") });
                                }
                                ConditionRt::ExitTime(*r)
                            }
                            Condition::AtExit => {
                                return Err(StateMachineError::Nesting { context: tctx.clone(), problem: "AtExit needs a transition from a sub-machine state" });
                            }
                            Condition::AtEnd => {
                                match from_motion {
                                    Some(MotionRt::Clip { montage, .. }) if montage.loop_mode() != crate::sampling::LoopMode::Once => {
                                        warnings.push(StateMachineWarning::AtEndOnLoopingState { layer: layer.name.clone(), state: t.from.clone() });
                                    }
                                    Some(MotionRt::BlendSpace { .. }) => warnings.push(StateMachineWarning::AtEndOnBlendSpace { layer: layer.name.clone(), state: t.from.clone() }),
                                    Some(MotionRt::Empty) => {
                                        warnings.push(StateMachineWarning::NeverHolds { layer: layer.name.clone(), transition: format!("{} -> {}", t.from, t.to), condition: "AtEnd".into() })
                                    }
                                    _ => {}
                                }
                                ConditionRt::AtEnd
                            }
                        })
                    })();
                    if let Some(c) = or_record!(errors, condition.map(Some), None) {
                        conditions.push(c);
                    }
                }
                if errors.len() > before {
                    // Reported: the transition is left out, the rest still checked.
                    continue;
                }
                let interruption = if t.interruptible { t.interruption } else { Interruption::None };
                transitions.push(TransitionRt {
                    from,
                    to,
                    conditions,
                    duration: t.duration,
                    curve: t.curve,
                    offset: t.offset,
                    interruptible: interruption != Interruption::None,
                    interruption,
                    except,
                    inertialize: t.inertialize,
                    label: Arc::from(fl.labels.get(ti).map_or("", String::as_str)),
                });
            }
            // Reachability from the initial state.
            let mut reached = vec![false; states.len()];
            if let Some(r) = reached.get_mut(initial as usize) {
                *r = true;
            }
            let mut changed = true;
            while changed {
                changed = false;
                for t in &transitions {
                    let from_reached = t.from.map_or_else(|| reached.iter().enumerate().any(|(s, &r)| r && !t.except.contains(&(s as u16))), |f| reached[f as usize]);
                    if from_reached && !reached[t.to as usize] {
                        reached[t.to as usize] = true;
                        changed = true;
                    }
                }
            }
            for (i, r) in reached.iter().enumerate() {
                if !r {
                    warnings.push(StateMachineWarning::UnreachableState { layer: layer.name.clone(), state: states[i].name.to_string() });
                }
            }
            if let Some(cycle) = instant_cycle(&transitions, states.len()) {
                warnings.push(StateMachineWarning::InstantCycle { layer: layer.name.clone(), states: cycle.iter().map(|&s| states[s as usize].name.to_string()).collect() });
            }
            layers.push(LayerRt { name: Arc::from(layer.name.as_str()), weight: layer.weight, mask, blend: layer.blend, initial, states, transitions, held: HeldLayout::default() });
        }
        let (markers, marker_names) = sync_markers(&definition.sync_markers, clips, &own_clips, &mut errors);
        for layer in &layers {
            for s in layer.states.iter().filter(|s| s.sync_group.is_some()) {
                let defined_empty = || {
                    let l = flat.iter().map(|f| &f.layer).find(|l| *l.name == *layer.name);
                    l.and_then(|l| l.states.iter().find(|d| *d.name == *s.name)).is_some_and(|d| matches!(d.motion, Motion::Empty))
                };
                let reason = match &s.motion {
                    // (A broken motion, reported above, is kept as Empty.)
                    MotionRt::Empty => defined_empty().then_some("is Empty"),
                    MotionRt::Clip { montage, .. } if montage.loop_mode() == crate::sampling::LoopMode::PingPong => Some("plays ping-pong"),
                    MotionRt::Clip { montage, .. } => montage.sections.iter().all(|c| markers.get(c.clip).is_none_or(|m| m.is_empty())).then_some("its clip has no sync markers"),
                    MotionRt::BlendSpace { space, .. } => space.samples().iter().all(|c| markers.get(c.clip).is_none_or(|m| m.is_empty())).then_some("none of its clips has sync markers"),
                    MotionRt::Matching(_) => Some("motion matching chooses its own frames"),
                };
                if let Some(reason) = reason {
                    warnings.push(StateMachineWarning::UnsyncedState { layer: layer.name.to_string(), state: s.name.to_string(), reason });
                }
            }
        }
        if !errors.is_empty() {
            return (None, errors, warnings);
        }
        let (cursor_count, held_vec3, held_quat) = lay_out_scratch(&mut layers, skeleton.joint_count(), &own_clips);
        let machine = Self {
            definition,
            variables,
            variable_index,
            layers,
            joint_count: skeleton.joint_count(),
            rest_pose: skeleton.rest_pose().to_vec(),
            clip_bits: own_clips.iter().map(|c| crate::accumulate::track_bits(c, skeleton.joint_count())).collect(),
            clip_names: own_clips.iter().map(|c| Arc::from(c.name())).collect(),
            cursor_count,
            held_vec3,
            held_quat,
            markers,
            marker_names,
            clips: own_clips,
            compressed: Vec::new(),
            compressed_bits: Vec::new(),
            exact_tracks_dropped: false,
            matched_count: matched_count as usize,
            warnings: warnings.clone(),
        };
        (Some(machine), errors, warnings)
    }

    /// Legal but suspicious things found while validating.
    pub fn warnings(&self) -> &[StateMachineWarning] {
        &self.warnings
    }
    /// The definition this machine was built from.
    pub fn definition(&self) -> &StateMachineDefinition {
        &self.definition
    }
    /// The id of variable `name`: resolve once, then set variables by id every frame.
    pub fn variable_id(&self, name: &str) -> Option<VariableId> {
        self.variable_index.get(name).map(|&i| VariableId(i))
    }
    /// Variable names, by id.
    pub fn variable_names(&self) -> impl Iterator<Item = &str> {
        self.variables.iter().map(|v| &*v.name)
    }
    /// Number of layers.
    pub fn layer_count(&self) -> usize {
        self.layers.len()
    }
    /// A layer's name.
    pub fn layer_name(&self, layer: usize) -> Option<&str> {
        self.layers.get(layer).map(|l| &*l.name)
    }
    /// A state's name.
    pub fn state_name(&self, layer: usize, state: usize) -> Option<&str> {
        self.layers.get(layer).and_then(|l| l.states.get(state)).map(|s| &*s.name)
    }
    /// Transition `transition` of `layer` (the index
    /// [`crate::state_machine::LayerStatus::transition`] reports): its source
    /// state (`None` for a transition from any state), its destination
    /// state, and whether it is inertialised (it then fades no source pose).
    pub fn transition_states(&self, layer: usize, transition: usize) -> Option<(Option<usize>, usize, bool)> {
        let t = self.layers.get(layer)?.transitions.get(transition)?;
        Some((t.from.map(usize::from), t.to as usize, t.inertialize))
    }
    /// The name of clip `clip` of the machine's clip list (as in
    /// [`crate::EventOrigin::clip`]).
    pub fn clip_name(&self, clip: usize) -> Option<&str> {
        self.clips.get(clip).map(|c| c.name())
    }
    /// The names of an event's origin (layer, state, the state a transition
    /// left, clip), `None` where it has none or it is not of this machine.
    pub fn event_names(&self, event: &crate::FiredEvent) -> EventNames<'_> {
        let o = event.origin;
        let layer = o.layer().and_then(|l| self.layers.get(l as usize));
        let state = |s: Option<u16>| layer.zip(s).and_then(|(l, s)| l.states.get(s as usize)).map(|s| &s.name);
        EventNames { layer: layer.map(|l| &l.name), state: state(o.state()), from: state(o.from()), clip: o.clip().and_then(|c| self.clip_names.get(c as usize)) }
    }
    /// Joint count of the skeleton the machine is bound to.
    pub fn joint_count(&self) -> usize {
        self.joint_count
    }
    /// The clips the machine plays.
    pub fn clips(&self) -> &[Clip<M>] {
        &self.clips
    }
}

/// The sync markers of each of the machine's clips (`own`), from clip
/// events named in `def.from_events` and the markers `def.clips` authors
/// (validated against the given `clips`: names, finite times within each
/// clip), with the marker names by id.
fn sync_markers<M: MathBackend>(def: &SyncMarkersDef, clips: &[Clip<M>], own: &[Clip<M>], errors: &mut Vec<StateMachineError>) -> (Vec<Markers>, Vec<Arc<str>>) {
    let mut names: Vec<Arc<str>> = Vec::new();
    let mut id = |name: &str| match names.iter().position(|n| &**n == name) {
        Some(i) => i as u16,
        None => {
            names.push(Arc::from(name));
            (names.len() - 1) as u16
        }
    };
    for (clip, list) in &def.clips {
        let ctx = format!("sync_markers of clip '{clip}'");
        let Some(c) = clips.iter().find(|c| c.name() == clip) else {
            errors.push(unknown("clip", clip, clips.iter().map(|c| c.name().to_owned()), "sync_markers".to_owned()));
            continue;
        };
        for (name, t) in list {
            if let Err(e) = check("marker time", *t, (0.0..=c.duration_seconds()).contains(t), "use a clip time in seconds within the clip (0..=its duration)", &format!("{ctx} marker '{name}'")) {
                errors.push(e);
            }
        }
    }
    let markers = own
        .iter()
        .map(|c| {
            let mut m: Markers = c.events().iter().filter(|e| def.from_events.iter().any(|n| **n == *e.name)).map(|e| (id(&e.name), e.time_seconds)).collect();
            if let Some(list) = def.clips.get(c.name()) {
                m.extend(list.iter().filter(|(_, t)| t.is_finite()).map(|(n, t)| (id(n), t.clamp(0.0, c.duration_seconds()))));
            }
            m.sort_by(|a, b| a.1.total_cmp(&b.1));
            m.dedup();
            m
        })
        .collect();
    (markers, names)
}

/// Resolves a clip name to the machine's own clip list (additive copies, made
/// relative to their first frame, for additive layers).
/// A cycle of transitions that fire on every update (duration 0, no
/// conditions), as its states in order, if the layer has one: such a layer
/// switches state every update and never settles.
fn instant_cycle(transitions: &[TransitionRt], state_count: usize) -> Option<Vec<u16>> {
    let always = |t: &&TransitionRt| t.duration <= 0.0 && t.conditions.is_empty();
    // The first transition that applies to a state fires when its
    // conditions hold: if that one always holds, it always decides.
    let first_fires = |s: u16| transitions.iter().find(|t| t.applies_to(s)).filter(always).map(|t| t.to);
    for start in 0..state_count as u16 {
        let mut path = vec![start];
        let mut s = start;
        while let Some(n) = first_fires(s) {
            if let Some(i) = path.iter().position(|&p| p == n) {
                let mut cycle = path[i..].to_vec();
                cycle.push(n);
                return Some(cycle);
            }
            path.push(n);
            s = n;
        }
    }
    None
}

fn resolve_clip<M: MathBackend>(
    name: &str,
    context: &str,
    additive: bool,
    skeleton: &Skeleton<M>,
    clips: &[Clip<M>],
    own_clips: &mut Vec<Clip<M>>,
    clip_slot: &mut HashMap<(String, bool), usize>,
) -> Result<usize, StateMachineError> {
    if let Some(&slot) = clip_slot.get(&(name.to_owned(), additive)) {
        return Ok(slot);
    }
    let clip = clips.iter().find(|c| c.name() == name).ok_or_else(|| unknown("clip", name, clips.iter().map(|c| c.name().to_owned()), context.to_owned()))?;
    let clip = if additive {
        let raw = clip.to_raw();
        raw.make_additive(skeleton, AdditiveReference::ClipFrame { clip: &raw, time_seconds: 0.0 })
            .and_then(|r| r.build(skeleton.joint_count()))
            .map_err(|source| StateMachineError::Clip { context: context.to_owned(), source })?
    } else {
        clip.clone()
    };
    own_clips.push(clip);
    clip_slot.insert((name.to_owned(), additive), own_clips.len() - 1);
    Ok(own_clips.len() - 1)
}

/// Places every state's key cursors and every layer's held pose in a
/// context's arrays; returns the cursor, vector and quaternion counts.
fn lay_out_scratch<M: MathBackend>(layers: &mut [LayerRt<M>], joint_count: usize, clips: &[Clip<M>]) -> (usize, usize, usize) {
    let cursors = assign_cursor_slots(layers, |c| clips.get(c).map_or(0, Clip::track_count));
    let (mut vec3, mut quat) = (0, 0);
    for (li, layer) in layers.iter_mut().enumerate() {
        let (mut layer_clips, mut roots) = (Vec::new(), Vec::new());
        for state in &layer.states {
            match &state.motion {
                MotionRt::Clip { montage, .. } if montage.definition.root_motion != RootMotionMode::KeepInPose => roots.extend(montage.root_joint),
                MotionRt::BlendSpace { root_motion, motions, .. } if *root_motion != RootMotionMode::KeepInPose => roots.extend(motions.first().map(|m| m.joint)),
                _ => {}
            }
            layer_clips.extend(state_clips(&state.motion));
            if let MotionRt::Matching(m) = &state.motion {
                layer_clips.extend(m.machine_clips.iter().copied());
            }
        }
        // The base layer's mask is not applied (it is the whole pose).
        let mask = if li > 0 { layer.mask.as_ref().map(|m| m.weights()) } else { None };
        let additive = li > 0 && layer.blend == LayerBlend::Additive;
        let mut held = HeldLayout::new(joint_count, layer_clips.iter().filter_map(|&c| clips.get(c)), &roots, mask, additive);
        held.vec3_start = vec3;
        held.quat_start = quat;
        vec3 += held.vec3_len();
        quat += held.quat_len();
        layer.held = held;
    }
    (cursors, vec3, quat)
}

/// The clips a state's motion samples, in slot order (montage sections, blend-space samples).
fn state_clips<M: MathBackend>(motion: &MotionRt<M>) -> Vec<usize> {
    match motion {
        MotionRt::Empty => Vec::new(),
        MotionRt::Clip { montage, .. } => montage.sections.iter().map(|s| s.clip).collect(),
        MotionRt::BlendSpace { space, .. } => space.samples().iter().map(|s| s.clip).collect(),
        // The matcher samples with its own cursors.
        MotionRt::Matching(_) => Vec::new(),
    }
}

/// Gives every state's clips their key-cursor slots in the context
/// (`cursors(clip)` each: a clip's track count, 0 for a compressed clip,
/// which needs none); returns the cursor count.
pub(crate) fn assign_cursor_slots<M: MathBackend>(layers: &mut [LayerRt<M>], cursors: impl Fn(usize) -> usize) -> usize {
    let mut total = 0;
    for state in layers.iter_mut().flat_map(|l| l.states.iter_mut()) {
        state.slots = state_clips(&state.motion)
            .into_iter()
            .map(|c| {
                let start = total;
                total += cursors(c);
                start
            })
            .collect();
    }
    total
}

/// A resolved variable handle.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub struct VariableId(pub(crate) u16);

/// Compiles blend-space `motion` (depth `depth`, the root 1) into tree
/// nodes, appending its leaves as `(clip, position, speed)`; returns its
/// node index. Nested samples must be blend spaces; `speeds` and `nested`
/// must name the node's samples.
fn compile_tree(
    motion: &Motion,
    depth: usize,
    context: &str,
    resolve: &mut dyn FnMut(&str) -> Result<usize, StateMachineError>,
    var: &dyn Fn(&str) -> Result<u16, StateMachineError>,
    nodes: &mut Vec<TreeNode>,
    leaves: &mut Vec<(usize, [f32; 2], f32)>,
) -> Result<usize, StateMachineError> {
    if depth > MAX_TREE_DEPTH {
        return Err(StateMachineError::Nesting { context: context.to_owned(), problem: "blend trees nest at most 4 deep" });
    }
    let (kind, x, y, samples, nested, speeds): (_, _, _, Vec<(&String, [f32; 2])>, _, _) = match motion {
        Motion::BlendSpace1D { variable, samples, nested, speeds, .. } => {
            (crate::blend_space::BlendSpaceKind::OneD, var(variable)?, None, samples.iter().map(|(n, p)| (n, [*p, 0.0])).collect(), nested, speeds)
        }
        Motion::BlendSpace2D { x, y, samples, nested, speeds, .. } => (crate::blend_space::BlendSpaceKind::TwoD, var(x)?, Some(var(y)?), samples.iter().map(|(n, p)| (n, *p)).collect(), nested, speeds),
        _ => return Err(StateMachineError::Nesting { context: context.to_owned(), problem: "a nested sample must be a BlendSpace1D or BlendSpace2D (clips are named directly in samples)" }),
    };
    if depth > 1 {
        if let Motion::BlendSpace1D { speed, root_joint, .. } | Motion::BlendSpace2D { speed, root_joint, .. } = motion {
            if *speed != 1.0 || root_joint.is_some() {
                return Err(StateMachineError::Nesting {
                    context: context.to_owned(),
                    problem: "a nested blend space has no speed or root_joint of its own: set them on the outermost one (per-sample speeds go in `speeds`)",
                });
            }
        }
    }
    let names = || samples.iter().map(|(n, _)| (*n).clone()).collect::<Vec<_>>();
    for (name, v) in speeds {
        if !samples.iter().any(|(n, _)| *n == name) {
            return Err(StateMachineError::Unknown { what: "sample", name: name.clone(), valid: names(), context: format!("{context} speeds") });
        }
        check("sample speed", *v, (1e-3..=1e3).contains(v), "use a playback speed > 0, in 0.001..=1000", &format!("{context} sample '{name}'"))?;
    }
    for name in nested.keys() {
        if !samples.iter().any(|(n, _)| *n == name) {
            return Err(StateMachineError::Unknown { what: "sample", name: name.clone(), valid: names(), context: format!("{context} nested") });
        }
    }
    let index = nodes.len();
    nodes.push(TreeNode { space: BlendSpace::one_d(&[(0, 0.0)]).map_err(|source| StateMachineError::BlendSpace { context: context.to_owned(), source })?, x, y, children: Vec::new() });
    let mut children = Vec::new();
    let mut own = Vec::new();
    for (k, (name, position)) in samples.iter().enumerate() {
        let child = match nested.get(*name) {
            Some(m) => Child::Node(compile_tree(m, depth + 1, &format!("{context} nested '{name}'"), resolve, var, nodes, leaves)? as u16),
            None => {
                let clip = resolve(name)?;
                leaves.push((clip, *position, speeds.get(*name).copied().unwrap_or(1.0)));
                if leaves.len() > MAX_BLEND_SPACE_SAMPLES {
                    return Err(StateMachineError::BadValue { what: "blend tree clip count", value: leaves.len() as f32, rule: "a blend tree has at most 64 clips", context: context.to_owned() });
                }
                Child::Leaf((leaves.len() - 1) as u16)
            }
        };
        children.push(child);
        own.push(BlendSample { clip: k, position: *position });
    }
    nodes[index].space = BlendSpace::new(kind, own).map_err(|source| StateMachineError::BlendSpace { context: context.to_owned(), source })?;
    nodes[index].children = children;
    Ok(index)
}

fn root_motions<M: MathBackend>(skeleton: &Skeleton<M>, clips: &[Clip<M>], space: &BlendSpace, joint: Option<usize>) -> Vec<ClipRootMotion<M>> {
    // One root-motion joint for the whole space: the highest joint any sample
    // translates (as for montages), so every sample measures the same joint.
    let depth = |mut k: usize| {
        let mut d = 0;
        while let Some(p) = skeleton.parent(k) {
            k = p;
            d += 1;
        }
        d
    };
    let joint = joint.unwrap_or_else(|| {
        space
        .samples()
        .iter()
        .flat_map(|s| clips[s.clip].translation_tracks().iter().map(|h| h.joint as usize))
        .min_by_key(|&j| (depth(j), j))
        .unwrap_or(0)
    });
    space.samples().iter().map(|s| ClipRootMotion::new(skeleton, &clips[s.clip], joint)).collect()
}

/// The names of an event's [`crate::EventOrigin`] ([`StateMachine::event_names`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct EventNames<'a> {
    /// The layer.
    pub layer: Option<&'a Arc<str>>,
    /// The state entered, exited or playing (a transition's destination).
    pub state: Option<&'a Arc<str>>,
    /// The state a transition actually left.
    pub from: Option<&'a Arc<str>>,
    /// The clip.
    pub clip: Option<&'a Arc<str>>,
}

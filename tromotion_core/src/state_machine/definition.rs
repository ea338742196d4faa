//! The serialisable state machine definition: what a RON file holds.
//! Everything refers to states, variables, masks, clips and joints by name;
//! [`super::StateMachine::new`] resolves the names once.

use crate::mask::RawMask;
use crate::root_motion::RootMotionMode;
use crate::loop_mode::LoopMode;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// A whole animation state machine: variables, named masks and layers.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateMachineDefinition {
    /// Variables game code sets (`speed`, `jump`, …).
    #[serde(default)]
    pub variables: Vec<VariableDef>,
    /// Joint masks by name, used by layers.
    #[serde(default, deserialize_with = "unique_masks")]
    pub masks: BTreeMap<String, RawMask>,
    /// Layers, bottom first. The first layer is the base; the others are
    /// blended on top with their weight, mask and blend mode.
    pub layers: Vec<LayerDef>,
    /// Sync markers of the clips (`left_foot_down`, …), for the states of
    /// sync groups.
    #[serde(default, skip_serializing_if = "SyncMarkersDef::is_empty")]
    pub sync_markers: SyncMarkersDef,
}

/// Where clips' sync markers come from: clip events of the listed names,
/// and markers authored here per clip (clip time in seconds).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SyncMarkersDef {
    /// Clip events with these names are sync markers of their clips.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub from_events: Vec<String>,
    /// Per clip (by name): `(marker name, clip time in seconds)`.
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub clips: BTreeMap<String, Vec<(String, f32)>>,
}

impl SyncMarkersDef {
    /// True when no marker is defined.
    pub fn is_empty(&self) -> bool {
        self.from_events.is_empty() && self.clips.is_empty()
    }
}

/// Reads the mask map, rejecting a name given twice (a map would silently
/// keep the last one).
fn unique_masks<'de, D: serde::Deserializer<'de>>(deserializer: D) -> Result<BTreeMap<String, RawMask>, D::Error> {
    struct Masks;
    impl<'de> serde::de::Visitor<'de> for Masks {
        type Value = BTreeMap<String, RawMask>;
        fn expecting(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
            f.write_str("a map of mask names to masks")
        }
        fn visit_map<A: serde::de::MapAccess<'de>>(self, mut map: A) -> Result<Self::Value, A::Error> {
            let mut masks = BTreeMap::new();
            while let Some((name, mask)) = map.next_entry::<String, RawMask>()? {
                if masks.contains_key(&name) {
                    return Err(serde::de::Error::custom(format_args!("mask '{name}' is defined twice; names must be unique")));
                }
                masks.insert(name, mask);
            }
            Ok(masks)
        }
    }
    deserializer.deserialize_map(Masks)
}

/// A typed variable with its default value.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VariableDef {
    /// Unique name.
    pub name: String,
    /// Type and default value.
    pub value: VariableValue,
    /// Float variables: a time constant in seconds with which the variable
    /// approaches the value it is set to (`value += (target − value) ×
    /// (1 − e^(−dt / damping))` each update), e.g. a blend-space input
    /// that should glide; 0 (the default): set at once.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub damping: f32,
}

/// A variable's type and value.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub enum VariableValue {
    /// A float (speed, direction, …).
    Float(f32),
    /// A boolean (is_grounded, …).
    Bool(bool),
    /// An integer (weapon kind, stance, …).
    Int(i32),
    /// A one-shot flag: set by game code, consumed by the transition that uses it.
    Trigger,
}

impl VariableValue {
    /// The type's name as written in RON (`Float`, `Bool`, `Int`, `Trigger`).
    pub fn type_name(&self) -> &'static str {
        match self {
            VariableValue::Float(_) => "Float",
            VariableValue::Bool(_) => "Bool",
            VariableValue::Int(_) => "Int",
            VariableValue::Trigger => "Trigger",
        }
    }
}

/// How a layer combines with the layers below it.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum LayerBlend {
    /// Replaces the pose below, by `weight × mask`.
    #[default]
    Override,
    /// Adds its clips' motion (relative to each clip's first frame) on top.
    Additive,
}

fn one() -> f32 {
    1.0
}
fn is_one(x: &f32) -> bool {
    *x == 1.0
}

/// One layer: a state machine over the joints of its mask.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LayerDef {
    /// Unique layer name.
    pub name: String,
    /// Layer weight in `0..=1` (ignored for the base layer).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub weight: f32,
    /// Name of a mask in `masks` (default: every joint).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub mask: Option<String>,
    /// Override or additive (ignored for the base layer).
    #[serde(default)]
    pub blend: LayerBlend,
    /// The state the layer starts in.
    pub initial: String,
    /// The layer's states.
    pub states: Vec<StateDef>,
    /// Transitions in priority order: when several can fire, the first listed wins.
    #[serde(default)]
    pub transitions: Vec<TransitionDef>,
}

/// A state: what plays while the layer is in it.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StateDef {
    /// Unique name within the layer.
    pub name: String,
    /// The motion.
    pub motion: Motion,
    /// The sync group (per layer): cross-fades between states of one group
    /// align their clips by sync-marker phase (see the guide).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub sync_group: Option<String>,
}

/// What a state plays.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Motion {
    /// Nothing: the layer contributes no pose while in this state (its weight
    /// fades to 0), e.g. the "not waving" state of an upper-body layer.
    Empty,
    /// One clip.
    Clip(ClipMotion),
    /// A 1D blend space driven by one float variable.
    BlendSpace1D {
        /// The float variable.
        variable: String,
        /// `(sample name, position)` pairs: a clip name, or a name in `nested`.
        samples: Vec<(String, f32)>,
        /// Samples that are blend spaces themselves (a blend tree): sample
        /// name → `BlendSpace1D(...)` / `BlendSpace2D(...)`.
        #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
        nested: BTreeMap<String, Motion>,
        /// Per-sample playback speed, by sample name (= 1).
        #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
        speeds: BTreeMap<String, f32>,
        /// Playback speed multiplier.
        #[serde(default = "one", skip_serializing_if = "is_one")]
        speed: f32,
        /// Root-motion handling.
        #[serde(default)]
        root_motion: RootMotionMode,
        /// The joint whose motion is the root motion (default: the highest
        /// joint any sample translates).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        root_joint: Option<String>,
    },
    /// A nested state machine (a sub-state machine): its own states and
    /// transitions, entered at its initial state; the parent's transitions
    /// from this state leave it from any of its states (or, with
    /// `AtExit`, from its exit states).
    StateMachine(SubMachineDef),
    /// A 2D blend space driven by two float variables.
    BlendSpace2D {
        /// The float variable for x.
        x: String,
        /// The float variable for y.
        y: String,
        /// `(sample name, [x, y])` pairs: a clip name, or a name in `nested`.
        samples: Vec<(String, [f32; 2])>,
        /// Samples that are blend spaces themselves (a blend tree).
        #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
        nested: BTreeMap<String, Motion>,
        /// Per-sample playback speed, by sample name (= 1).
        #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
        speeds: BTreeMap<String, f32>,
        /// Playback speed multiplier.
        #[serde(default = "one", skip_serializing_if = "is_one")]
        speed: f32,
        /// Root-motion handling.
        #[serde(default)]
        root_motion: RootMotionMode,
        /// The joint whose motion is the root motion (default: the highest
        /// joint any sample translates).
        #[serde(default, skip_serializing_if = "Option::is_none")]
        root_joint: Option<String>,
    },
    /// Motion matching: the frame of a motion database that best continues
    /// the pose towards the trajectory the variables ask for (see
    /// [`crate::motion_matching`]); its root motion is always extracted.
    MotionMatching(MotionMatchingDef),
}

/// A motion-matching state: the database, the variables that steer it and
/// how it searches and follows.
///
/// The desired velocity and facing are in the character's own frame (`+Z`
/// forward, `+X` to its left, metres per second and radians), so the game
/// converts its world input each frame; the simulated root lives in the
/// same frame and the correction between it and the animation is part of
/// the root motion the machine returns.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MotionMatchingDef {
    /// The database's name, as given to [`crate::state_machine::StateMachine::with_databases`].
    pub database: String,
    /// Float variable: desired velocity along the character's `+X`, m/s.
    pub velocity_x: String,
    /// Float variable: desired velocity along the character's `+Z`, m/s.
    pub velocity_z: String,
    /// Float variable: desired facing relative to the character's, radians
    /// about `+Y` (default: towards the desired velocity; standing: unchanged).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub turn: Option<String>,
    /// Search and switch settings.
    #[serde(default)]
    pub matcher: crate::motion_matching::MatcherSettings,
    /// Trajectory spring and correction settings.
    #[serde(default)]
    pub trajectory: crate::motion_matching::TrajectorySettings,
}

/// A sub-state machine: states, transitions among them (or out of the
/// sub-machine, to `"../State"`) and the exit states that parent
/// transitions with `AtExit` leave from.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SubMachineDef {
    /// The state entered when a transition goes to the sub-machine.
    pub initial: String,
    /// Its states (each may be a sub-machine again).
    pub states: Vec<StateDef>,
    /// Transitions between its states; `to: "../X"` leaves to state `X` of
    /// the enclosing machine; `from: "*"` means any of its states.
    #[serde(default)]
    pub transitions: Vec<TransitionDef>,
    /// Exit states: parent transitions from this sub-machine with the
    /// condition `AtExit` fire only while one of these plays.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub exits: Vec<String>,
}

/// A clip state's settings.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ClipMotion {
    /// The clip, by its glTF animation name.
    pub clip: String,
    /// Playback speed (negative: reverse).
    #[serde(default = "one", skip_serializing_if = "is_one")]
    pub speed: f32,
    /// A float variable multiplying the speed.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub speed_variable: Option<String>,
    /// Loop mode (default: the clip's own, once for glTF clips).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub loop_mode: Option<LoopMode>,
    /// Root-motion handling.
    #[serde(default)]
    pub root_motion: RootMotionMode,
    /// The joint whose motion is the root motion (default: the highest
    /// joint the clip translates).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub root_joint: Option<String>,
}

/// Cross-fade weight curve.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub enum FadeCurve {
    /// Weight grows linearly.
    #[default]
    Linear,
    /// Smoothstep: eases in and out.
    Smooth,
    /// A cubic Bézier from (0, 0) to (1, 1) with control points `(x1, y1)`
    /// and `(x2, y2)`, x the fade's progress and y the weight, as CSS's
    /// `cubic-bezier(x1, y1, x2, y2)`: `Bezier(0.42, 0.0, 0.58, 1.0)` eases
    /// in and out. `x1` and `x2` must be in `0..=1` (so the curve is a
    /// function of progress); `y1`, `y2` may overshoot.
    Bezier(f32, f32, f32, f32),
}

impl FadeCurve {
    /// The curve at progress `t` in `0..=1`.
    #[inline]
    pub fn apply(self, t: f32) -> f32 {
        let t = t.clamp(0.0, 1.0);
        match self {
            FadeCurve::Linear => t,
            FadeCurve::Smooth => t * t * (3.0 - 2.0 * t),
            FadeCurve::Bezier(x1, y1, x2, y2) => {
                // B(s) = 3(1-s)²s·p1 + 3(1-s)s²·p2 + s³: find s with x(s) = t
                // (x is monotonic for x1, x2 in 0..=1), then return y(s).
                let bez = |s: f32, p1: f32, p2: f32| ((1.0 - 3.0 * p2 + 3.0 * p1) * s + (3.0 * p2 - 6.0 * p1)) * s * s + 3.0 * p1 * s;
                let slope = |s: f32, p1: f32, p2: f32| 3.0 * (1.0 - 3.0 * p2 + 3.0 * p1) * s * s + 2.0 * (3.0 * p2 - 6.0 * p1) * s + 3.0 * p1;
                let mut s = t;
                for _ in 0..8 {
                    let d = slope(s, x1, x2);
                    if d.abs() < 1e-6 {
                        break;
                    }
                    s = (s - (bez(s, x1, x2) - t) / d).clamp(0.0, 1.0);
                }
                if (bez(s, x1, x2) - t).abs() > 1e-5 {
                    // Newton stalled (a flat stretch): bisection, x is monotonic.
                    let (mut lo, mut hi) = (0.0f32, 1.0f32);
                    for _ in 0..32 {
                        s = 0.5 * (lo + hi);
                        if bez(s, x1, x2) < t { lo = s } else { hi = s }
                    }
                }
                bez(s, y1, y2)
            }
        }
    }
}

/// Which transitions may interrupt a cross-fade while it blends (Unity's
/// interruption source). `"*"` transitions take part in every mode but
/// `None`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Interruption {
    /// Nothing interrupts the fade (the same as `interruptible: false`).
    None,
    /// Transitions out of the destination state (the default).
    #[default]
    Destination,
    /// Transitions out of the source state, while it still plays (a fade
    /// from an interrupted fade's held pose has no source state).
    Source,
    /// The source's transitions first, then the destination's.
    SourceThenDestination,
    /// The destination's transitions first, then the source's.
    DestinationThenSource,
}

fn is_default<T: Default + PartialEq>(x: &T) -> bool {
    *x == T::default()
}

fn default_duration() -> f32 {
    0.2
}
fn yes() -> bool {
    true
}
fn is_true(b: &bool) -> bool {
    *b
}
fn is_zero(x: &f32) -> bool {
    *x == 0.0
}

/// A transition between states.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TransitionDef {
    /// Source state name, or `"*"` for any state.
    pub from: String,
    /// Destination state name.
    pub to: String,
    /// All must hold (AND); empty means "always".
    #[serde(default)]
    pub conditions: Vec<Condition>,
    /// Blend duration in seconds (0: instant).
    #[serde(default = "default_duration")]
    pub duration: f32,
    /// Cross-fade curve.
    #[serde(default)]
    pub curve: FadeCurve,
    /// Where the destination starts, as a ratio of its length.
    #[serde(default, skip_serializing_if = "is_zero")]
    pub offset: f32,
    /// Whether another transition may interrupt this one while it blends
    /// (`false` is `interruption: None`).
    #[serde(default = "yes", skip_serializing_if = "is_true")]
    pub interruptible: bool,
    /// Which transitions may interrupt it, in which priority order.
    #[serde(default, skip_serializing_if = "is_default")]
    pub interruption: Interruption,
    /// For `"*"` transitions: the states it does not leave (`*->Stagger`
    /// with `except: ["Death"]` cannot leave `Death`).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub except: Vec<String>,
    /// Inertialise instead of cross-fading (base layer only): switch to the
    /// destination at once and let the difference from the source decay
    /// over `duration`, evaluating only the destination.
    #[serde(default, skip_serializing_if = "is_false")]
    pub inertialize: bool,
}

fn is_false(b: &bool) -> bool {
    !*b
}

/// Comparison operators.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Compare {
    /// `>`
    Gt,
    /// `<`
    Lt,
    /// `>=`
    Ge,
    /// `<=`
    Le,
    /// `==` (floats: within the tolerance)
    Eq,
    /// `!=` (floats: outside the tolerance)
    Ne,
}

fn default_tolerance() -> f32 {
    1e-4
}
fn is_default_tolerance(x: &f32) -> bool {
    *x == 1e-4
}

/// One condition of a transition.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub enum Condition {
    /// Compare a float variable with a value.
    Float {
        /// The variable.
        var: String,
        /// The operator.
        op: Compare,
        /// The value.
        value: f32,
        /// Equality tolerance for `Eq` / `Ne`.
        #[serde(default = "default_tolerance", skip_serializing_if = "is_default_tolerance")]
        tolerance: f32,
    },
    /// Compare an int variable with a value.
    Int {
        /// The variable.
        var: String,
        /// The operator.
        op: Compare,
        /// The value.
        value: i32,
    },
    /// A bool variable has this value.
    Bool {
        /// The variable.
        var: String,
        /// The required value.
        value: bool,
    },
    /// A trigger is set (it is consumed when the transition fires).
    Trigger(String),
    /// The source state has played at least this ratio of its length
    /// (unbounded: 2.5 means two and a half loops).
    ExitTime(f32),
    /// The source state's clip reached its end (play-once) or completed a loop.
    AtEnd,
    /// On a transition from a sub-machine state: the sub-machine plays one
    /// of its `exits` (the transition leaves from those states only).
    AtExit,
}

/// Most layers a state machine may have.
pub const MAX_LAYERS: usize = 8;

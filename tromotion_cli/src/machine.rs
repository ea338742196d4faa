//! `tromotion validate` and `tromotion simulate`: check a RON state machine
//! against a model, and run it headless from a script of variable changes,
//! printing a JSON trace per frame.

use serde::Deserialize;
use serde_json::{json, Value as Json};
use std::fmt::Write;
use tromotion_core::gltf::{import_file, GltfImport, ImportOptions};
use std::sync::Arc;
use tromotion_core::character::{CharacterRuntime, FrameInput};
use tromotion_core::state_machine::{StateMachine, StateMachineInstance, Value};
use tromotion_core::{Clip, EventKind, Skeleton};

/// A model's skeleton and clips, ready to bind a machine to.
pub struct Model {
    /// The imported file.
    pub import: GltfImport,
    /// Index of the skeleton used.
    pub skeleton: usize,
    /// That skeleton's clips.
    pub clips: Vec<Clip>,
}

impl Model {
    /// Imports `path` and takes the clips of its first skeleton that has any.
    pub fn load(path: &str) -> Result<Self, String> {
        let import = import_file(path, &ImportOptions::default()).map_err(|e| format!("{path}: {e}"))?;
        if import.skeletons.is_empty() {
            return Err(format!("{path}: the model has no skins, so there is no skeleton to animate"));
        }
        let skeleton = import.clips.first().map_or(0, |c| c.skeleton);
        let clips = import.clips.iter().filter(|c| c.skeleton == skeleton).map(|c| c.clip.clone()).collect();
        Ok(Self { import, skeleton, clips })
    }
    /// The skeleton.
    pub fn skeleton(&self) -> &Skeleton {
        &self.import.skeletons[self.skeleton].skeleton
    }
}

/// Reads and validates a machine file; `Err` holds the message to print.
pub fn load_machine(path: &str, model: &Model) -> Result<StateMachine, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("cannot read '{path}': {e}"))?;
    StateMachine::from_ron(&text, path, model.skeleton(), &model.clips).map_err(|e| e.to_string())
}

/// `validate`: `Ok(report)` when the machine is valid (warnings included),
/// `Err(report)` when it has errors.
pub fn validate(machine_path: &str, model_path: &str) -> Result<String, String> {
    let model = Model::load(model_path)?;
    let machine = load_machine(machine_path, &model).map_err(|e| format!("{e}\n{machine_path}: invalid"))?;
    let mut out = String::new();
    for w in machine.warnings() {
        let _ = writeln!(out, "warning: {machine_path}: {w}");
    }
    let states: usize = (0..machine.layer_count()).map(|l| (0..).take_while(|&s| machine.state_name(l, s).is_some()).count()).sum();
    let _ = writeln!(
        out,
        "{machine_path}: valid ({} layers, {states} states, {} variables, {} warnings) for {model_path}",
        machine.layer_count(),
        machine.variable_names().count(),
        machine.warnings().len()
    );
    Ok(out)
}

/// A value in a script: `3.0`, `2`, `true`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(untagged)]
pub enum ScriptValue {
    /// `true` / `false`.
    Bool(bool),
    /// An integer.
    Int(i64),
    /// A float.
    Float(f64),
}

/// One scripted change: `(time: 1.5, set: "speed", to: 3.0)`; without `to`,
/// `set` names a trigger to fire: `(time: 2.0, set: "jump")`.
#[derive(Clone, Debug, Deserialize, PartialEq)]
pub struct ScriptEntry {
    /// Seconds from the start.
    pub time: f32,
    /// The variable.
    pub set: String,
    /// The new value (absent for triggers).
    #[serde(default)]
    pub to: Option<ScriptValue>,
}

/// Parses a script file.
pub fn parse_script(text: &str, file: &str) -> Result<Vec<ScriptEntry>, String> {
    let options = ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME);
    let mut entries: Vec<ScriptEntry> = options
        .from_str(text)
        .map_err(|e| format!("{file}:{}:{}: {}", e.span.start.line, e.span.start.col, e.code))?;
    if let Some(bad) = entries.iter().find(|e| !e.time.is_finite() || e.time < 0.0) {
        return Err(format!("{file}: entry setting '{}' has time {}; use seconds >= 0", bad.set, bad.time));
    }
    entries.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(entries)
}

fn apply(machine: &StateMachine, instance: &mut StateMachineInstance, entry: &ScriptEntry) -> Result<(), String> {
    let current = instance.get(machine, &entry.set).ok_or_else(|| {
        format!("script sets unknown variable '{}'; valid variables: {}", entry.set, machine.variable_names().collect::<Vec<_>>().join(", "))
    })?;
    let r = match (current, &entry.to) {
        (Value::Trigger(_), None) => instance.set_trigger(machine, &entry.set),
        (Value::Float(_), Some(ScriptValue::Float(x))) => instance.set_float(machine, &entry.set, *x as f32),
        (Value::Float(_), Some(ScriptValue::Int(x))) => instance.set_float(machine, &entry.set, *x as f32),
        (Value::Int(_), Some(ScriptValue::Int(x))) => instance.set_int(machine, &entry.set, (*x).clamp(i32::MIN as i64, i32::MAX as i64) as i32),
        (Value::Bool(_), Some(ScriptValue::Bool(b))) => instance.set_bool(machine, &entry.set, *b),
        (v, to) => return Err(format!("script sets '{}' ({v:?}) to {to:?}: wrong type (triggers take no `to`)", entry.set)),
    };
    r.map_err(|e| e.to_string())
}

fn event_kind(kind: &EventKind) -> &'static str {
    match kind {
        EventKind::Clip(_) => "clip",
        EventKind::Started => "started",
        EventKind::Ended => "ended",
        EventKind::Looped => "looped",
        EventKind::StateEntered(_) => "state_entered",
        EventKind::StateExited(_) => "state_exited",
        EventKind::TransitionStarted(_) => "transition_started",
        EventKind::TransitionFinished(_) => "transition_finished",
    }
}

/// `simulate`: runs the machine at `fps` for `seconds`, applying `script`,
/// and returns one JSON object per frame (JSON lines).
pub fn simulate(machine_path: &str, model_path: &str, script: &[ScriptEntry], fps: f32, seconds: f32) -> Result<String, String> {
    if !(fps.is_finite() && fps > 0.0 && fps <= 10_000.0) {
        return Err(format!("--fps {fps} is invalid; use a rate in (0, 10000]"));
    }
    if !(seconds.is_finite() && (0.0..=3600.0).contains(&seconds)) {
        return Err(format!("--seconds {seconds} is invalid; use 0..=3600"));
    }
    let model = Model::load(model_path)?;
    let machine = load_machine(machine_path, &model)?;
    let mut character = CharacterRuntime::with_state_machine(Arc::new(model.skeleton().clone()), Arc::new(machine));
    let dt = 1.0 / fps;
    let frames = (seconds * fps).round() as usize;
    let mut next = 0;
    let mut out = String::new();
    for frame in 1..=frames {
        let time = frame as f32 * dt;
        // Changes scheduled up to this frame's start apply before its update.
        while next < script.len() && script[next].time <= time - dt + 1e-6 {
            if let Some((machine, instance)) = character.state_machine_mut() {
                apply(machine, instance, &script[next])?;
            }
            next += 1;
        }
        let root = character.run_frame(&FrameInput::new(dt)).map_err(|e| e.to_string())?.root_motion;
        let Some((machine, instance)) = character.state_machine() else { break };
        let events = character.events();
        let layers: Vec<Json> = (0..machine.layer_count())
            .filter_map(|l| {
                let s = instance.layer_status(l)?;
                Some(json!({
                    "layer": machine.layer_name(l),
                    "state": machine.state_name(l, s.state),
                    "normalized_time": s.normalized_time,
                    "transition": s.transition.map(|(t, progress)| json!({
                        "index": t,
                        "from": s.source_state.and_then(|f| machine.state_name(l, f)),
                        "to": machine.state_name(l, s.state),
                        "progress": progress,
                    })),
                }))
            })
            .collect();
        let fired: Vec<Json> = events.events().iter().map(|e| json!({ "kind": event_kind(&e.kind), "name": e.kind.name(), "clip_time": e.clip_time_seconds })).collect();
        let line = json!({
            "frame": frame,
            "time": time,
            "layers": layers,
            "events": fired,
            "root_motion": { "translation": root.translation.to_array(), "yaw": root.yaw_radians() },
        });
        let _ = writeln!(out, "{line}");
    }
    Ok(out)
}

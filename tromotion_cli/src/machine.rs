//! `tromotion validate` and `tromotion simulate`: check a RON state machine
//! against a model, and run it headless from a script of variable changes,
//! printing a JSON trace per frame.

use serde::Deserialize;
use serde_json::{json, Value as Json};
use std::fmt::Write;
use std::sync::Arc;
use tromotion_core::character::{CharacterRuntime, FrameInput};
use tromotion_core::gltf::{import_file, GltfImport, ImportOptions};
use tromotion_core::motion_matching::MotionDatabase;
use tromotion_core::state_machine::{StateMachine, StateMachineDefinition, StateMachineInstance, Value};
use tromotion_core::{Clip, Skeleton};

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

/// Puts `machine` on compressed clips as the Bevy plugin does by default:
/// [`tromotion_core::compress::CompressionSettings::default`] with shells at
/// each joint's farthest skinned vertex, then the exact pose keys dropped
/// (clips that miss the bound stay exact). Returns one report per clip.
pub fn compress_machine(machine: &mut StateMachine, model: &Model) -> Result<Vec<tromotion_core::compress::CompressionReport>, String> {
    let settings = tromotion_core::compress::CompressionSettings::default();
    let shells = tromotion_core::gltf::shell_distances(&model.import, model.skeleton, settings.shell_distance_m).map_err(|e| e.to_string())?;
    let reports = machine.compress_clips_with_shells(model.skeleton(), &settings, &shells).map_err(|e| e.to_string())?;
    machine.drop_exact_tracks();
    Ok(reports)
}

/// Reads and validates a machine file; `Err` holds the message to print.
pub fn load_machine(path: &str, model: &Model) -> Result<StateMachine, String> {
    let text = tromotion_core::ron_file::read_text(path).map_err(|e| e.to_string())?;
    let definition = StateMachineDefinition::from_ron(&text, path).map_err(|e| e.to_string())?;
    let databases = load_databases(path, &definition)?;
    let named: Vec<(&str, Arc<MotionDatabase>)> = databases.iter().map(|(n, d)| (n.as_str(), d.clone())).collect();
    StateMachine::with_databases(definition, model.skeleton(), &model.clips, &named).map_err(|e| format!("{path}: {e}"))
}

/// The motion databases a machine's `MotionMatching(...)` states name, read
/// from next to the machine file.
pub fn load_databases(machine_path: &str, definition: &StateMachineDefinition) -> Result<Vec<(String, Arc<MotionDatabase>)>, String> {
    definition
        .motion_databases()
        .into_iter()
        .map(|name| {
            let file = MotionDatabase::path_for_machine(std::path::Path::new(machine_path), &name).map_err(|e| format!("{machine_path}: {e}"))?;
            let db = MotionDatabase::from_file(&file).map_err(|e| format!("{machine_path}: {e}"))?;
            Ok((name, Arc::new(db)))
        })
        .collect()
}

/// `validate`: every error and warning of the file in one run. `Ok(report)`
/// when the machine is valid (warnings included), `Err(report)` when it has
/// errors (all of them, then the warnings).
pub fn validate(machine_path: &str, model_path: &str) -> Result<String, String> {
    let model = Model::load(model_path)?;
    let text = tromotion_core::ron_file::read_text(machine_path).map_err(|e| format!("{e}\n{machine_path}: invalid"))?;
    // A syntax error stops the parse: it is the one error there is to report.
    let definition = StateMachineDefinition::from_ron(&text, machine_path).map_err(|e| format!("{e}\n{machine_path}: invalid"))?;
    let databases = load_databases(machine_path, &definition)?;
    let named: Vec<(&str, Arc<MotionDatabase>)> = databases.iter().map(|(n, d)| (n.as_str(), d.clone())).collect();
    let report = StateMachine::validate_with_databases(&definition, model.skeleton(), &model.clips, &named);
    let mut out = String::new();
    for (i, e) in report.errors.iter().enumerate() {
        // `main` prefixes the first line with "error: ".
        let _ = writeln!(out, "{}{machine_path}: {e}", if i == 0 { "" } else { "error: " });
    }
    for w in &report.warnings {
        let _ = writeln!(out, "warning: {machine_path}: {w}");
    }
    if !report.errors.is_empty() {
        let _ = write!(out, "{machine_path}: invalid ({} errors, {} warnings)", report.errors.len(), report.warnings.len());
        return Err(out);
    }
    let machine = StateMachine::with_databases(definition, model.skeleton(), &model.clips, &named).map_err(|e| format!("{machine_path}: {e}"))?;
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

impl std::fmt::Display for ScriptValue {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            ScriptValue::Bool(b) => write!(f, "{b}"),
            ScriptValue::Int(i) => write!(f, "{i}"),
            ScriptValue::Float(x) => write!(f, "{x:?}"),
        }
    }
}

/// One scripted change: `(time: 1.5, set: "speed", to: 3.0)`; without `to`,
/// `set` names a trigger to fire: `(time: 2.0, set: "jump")`. Unknown
/// fields are errors (a misspelt `to` must not do nothing silently).
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct ScriptEntry {
    /// Seconds from the start.
    pub time: f32,
    /// The variable.
    pub set: String,
    /// The new value (absent for triggers).
    #[serde(default)]
    pub to: Option<ScriptValue>,
    /// Where the entry starts in its file: `file:line:column` (filled by
    /// [`parse_script`], for errors).
    #[serde(skip)]
    pub at: String,
}

/// The `line:column` (1-based) of each entry of a script: the `(` of every
/// tuple directly inside the top-level list (strings and comments skipped).
fn entry_positions(text: &str) -> Vec<(usize, usize)> {
    let (mut out, mut depth, mut line, mut col) = (Vec::new(), 0i32, 1, 0);
    let mut chars = text.chars().peekable();
    while let Some(c) = chars.next() {
        col += 1;
        match c {
            '\n' => {
                line += 1;
                col = 0;
            }
            '"' => {
                while let Some(c) = chars.next() {
                    col += 1;
                    match c {
                        '\\' => {
                            chars.next();
                            col += 1;
                        }
                        '"' => break,
                        '\n' => {
                            line += 1;
                            col = 0;
                        }
                        _ => {}
                    }
                }
            }
            '/' if chars.peek() == Some(&'/') => {
                for c in chars.by_ref() {
                    if c == '\n' {
                        line += 1;
                        col = 0;
                        break;
                    }
                }
            }
            '/' if chars.peek() == Some(&'*') => {
                chars.next();
                col += 1;
                let mut last = ' ';
                for c in chars.by_ref() {
                    col += 1;
                    if c == '\n' {
                        line += 1;
                        col = 0;
                    }
                    if last == '*' && c == '/' {
                        break;
                    }
                    last = c;
                }
            }
            '[' | '(' | '{' => {
                if c == '(' && depth == 1 {
                    out.push((line, col));
                }
                depth += 1;
            }
            ']' | ')' | '}' => depth -= 1,
            _ => {}
        }
    }
    out
}

/// Parses a script file's text: RON errors and every semantic error name
/// `file:line:column`.
pub fn parse_script(text: &str, file: &str) -> Result<Vec<ScriptEntry>, String> {
    let mut entries: Vec<ScriptEntry> = tromotion_core::ron_file::parse(text, file).map_err(|e| e.to_string())?;
    let positions = entry_positions(text.strip_prefix('\u{feff}').unwrap_or(text));
    for (i, e) in entries.iter_mut().enumerate() {
        e.at = match positions.get(i) {
            Some((line, column)) => format!("{file}:{line}:{column}"),
            None => format!("{file}: entry {}", i + 1),
        };
    }
    if let Some(bad) = entries.iter().find(|e| !e.time.is_finite() || e.time < 0.0) {
        return Err(format!("{}: entry setting '{}' has time {}; use seconds >= 0", bad.at, bad.set, bad.time));
    }
    entries.sort_by(|a, b| a.time.total_cmp(&b.time));
    Ok(entries)
}

/// Reads and parses a script file (size limit checked before reading).
pub fn read_script(path: &str) -> Result<Vec<ScriptEntry>, String> {
    let text = tromotion_core::ron_file::read_text(path).map_err(|e| e.to_string())?;
    parse_script(&text, path)
}

fn apply(machine: &StateMachine, instance: &mut StateMachineInstance, entry: &ScriptEntry) -> Result<(), String> {
    let at = &entry.at;
    let current = instance.get(machine, &entry.set).ok_or_else(|| {
        format!("{at}: script sets unknown variable '{}'; valid variables: {}", entry.set, machine.variable_names().collect::<Vec<_>>().join(", "))
    })?;
    let name = &entry.set;
    let r = match (current, &entry.to) {
        (Value::Trigger(_), None) => instance.set_trigger(machine, name),
        (Value::Trigger(_), Some(to)) => {
            return Err(format!("{at}: '{name}' is a trigger: fire it with `(time: {}, set: \"{name}\")`, without `to: {to}`", entry.time))
        }
        (Value::Float(_), Some(ScriptValue::Float(x))) => instance.set_float(machine, name, *x as f32),
        (Value::Float(_), Some(ScriptValue::Int(x))) => instance.set_float(machine, name, *x as f32),
        (Value::Int(_), Some(ScriptValue::Int(x))) => instance.set_int(machine, name, (*x).clamp(i32::MIN as i64, i32::MAX as i64) as i32),
        (Value::Bool(_), Some(ScriptValue::Bool(b))) => instance.set_bool(machine, name, *b),
        (v, to) => {
            let (kind, example) = match v {
                Value::Float(_) => ("a float", "3.0"),
                Value::Int(_) => ("an integer", "2"),
                Value::Bool(_) => ("a bool", "true"),
                Value::Trigger(_) => ("a trigger", ""),
            };
            let got = to.as_ref().map_or("nothing".to_owned(), |t| t.to_string());
            return Err(format!("{at}: '{name}' is {kind} variable: `to:` needs a value like {example}, got {got}"));
        }
    };
    r.map_err(|e| format!("{at}: {e}"))
}

/// Why `simulate` stopped early.
#[derive(Debug)]
pub enum SimulateError {
    /// Bad arguments, model, machine or script (the message to print).
    Input(String),
    /// Writing the trace failed (a closed pipe is [`std::io::ErrorKind::BrokenPipe`]).
    Write(std::io::Error),
}

impl From<String> for SimulateError {
    fn from(message: String) -> Self {
        SimulateError::Input(message)
    }
}

/// `simulate`: runs the machine at `fps` for `seconds`, applying `script`,
/// and writes one JSON object per frame (JSON lines) to `out` as it goes:
/// nothing is kept in memory, so a trace of any length streams.
/// With `compressed`, the machine samples compressed clips ([`compress_machine`]).
pub fn simulate(
    machine_path: &str,
    model_path: &str,
    script: &[ScriptEntry],
    fps: f32,
    seconds: f32,
    compressed: bool,
    out: &mut dyn std::io::Write,
) -> Result<(), SimulateError> {
    simulate_recording(machine_path, model_path, script, fps, seconds, compressed, out, None)
}

/// [`simulate`], also recording every frame into `plot` when given.
#[allow(clippy::too_many_arguments)]
pub fn simulate_recording(
    machine_path: &str,
    model_path: &str,
    script: &[ScriptEntry],
    fps: f32,
    seconds: f32,
    compressed: bool,
    out: &mut dyn std::io::Write,
    mut plot: Option<&mut crate::plot::PlotRecorder>,
) -> Result<(), SimulateError> {
    if !(fps.is_finite() && fps > 0.0 && fps <= 10_000.0) {
        return Err(format!("--fps {fps} is invalid; use a rate in (0, 10000]").into());
    }
    // The trace streams, so a long run costs time, not memory.
    if !(seconds.is_finite() && (0.0..=86_400.0).contains(&seconds)) {
        return Err(format!("--seconds {seconds} is invalid; use 0..=86400").into());
    }
    let model = Model::load(model_path)?;
    let mut machine = load_machine(machine_path, &model)?;
    if compressed {
        let reports = compress_machine(&mut machine, &model)?;
        let kept: Vec<&str> = reports.iter().enumerate().filter(|&(i, _)| machine.compressed_clip(i).is_none()).map(|(_, r)| r.clip.as_str()).collect();
        // On stderr: stdout is the trace.
        eprintln!(
            "{} of {} clips compressed{}",
            reports.len() - kept.len(),
            reports.len(),
            if kept.is_empty() { String::new() } else { format!(" (kept exact, the bound was missed or the clip grew: {})", kept.join(", ")) }
        );
    }
    let mut character = CharacterRuntime::with_state_machine(Arc::new(model.skeleton().clone()), Arc::new(machine));
    let dt = 1.0 / fps;
    let frames = (seconds * fps).round() as usize;
    let mut next = 0;
    for frame in 1..=frames {
        let time = frame as f32 * dt;
        // Changes scheduled up to this frame's start apply before its update.
        while next < script.len() && script[next].time <= time - dt + 1e-6 {
            if let Some((machine, instance)) = character.state_machine_mut() {
                apply(machine, instance, &script[next])?;
            }
            next += 1;
        }
        let root = character.run_frame(&FrameInput::new(dt)).map_err(|e| SimulateError::Input(e.to_string()))?.root_motion;
        let Some((machine, instance)) = character.state_machine() else { break };
        let events = character.events();
        if let Some(plot) = plot.as_deref_mut() {
            plot.record(time, machine, instance, events);
        }
        let layers: Vec<Json> = (0..machine.layer_count())
            .filter_map(|l| {
                let s = instance.layer_status(l)?;
                Some(json!({
                    "layer": machine.layer_name(l),
                    "state": machine.state_name(l, s.state),
                    "normalized_time": s.normalized_time,
                    "transition": s.transition.map(|(t, progress)| json!({
                        "index": t,
                        // null while fading out an interrupted fade's held pose
                        // (`from_held_pose` is then true).
                        "from": s.source_state.and_then(|f| machine.state_name(l, f)),
                        "from_held_pose": s.from_held_pose,
                        "to": machine.state_name(l, s.state),
                        "progress": progress,
                    })),
                }))
            })
            .collect();
        let fired: Vec<Json> = events
            .events()
            .iter()
            .map(|e| {
                let n = machine.event_names(e);
                json!({ "kind": e.kind.kind_name(), "name": e.kind.name(), "clip_time": e.clip_time_seconds, "layer": n.layer, "state": n.state, "clip": n.clip, "from": n.from })
            })
            .collect();
        let line = json!({
            "frame": frame,
            "time": time,
            "layers": layers,
            "events": fired,
            "root_motion": { "translation": root.translation.to_array(), "yaw": root.yaw_radians() },
        });
        writeln!(out, "{line}").map_err(SimulateError::Write)?;
    }
    out.flush().map_err(SimulateError::Write)
}

//! The driver of the `state_machine_ron` fuzz target (see docs/fuzzing.md),
//! shared by the target (`fuzz/fuzz_targets/state_machine_ron.rs`, through
//! `#[path]`) and by the regression test `tests/fuzz_regressions.rs`, so a
//! saved input replays exactly as the fuzzer ran it.
//!
//! [`run`] reads the input as UTF-8 (lossy) RON, checks that the definition
//! survives `to_ron` → `from_ron`, loads it with `StateMachine::from_ron`
//! against the given skeleton and clips and, when it loads, plays ~30 frames
//! at varying `dt` (0 and huge included), setting the variables from the
//! input's bytes and evaluating every frame. Errors are fine; a panic is a bug.
#![allow(dead_code)]

use tromotion_core::state_machine::{StateMachine, StateMachineContext, StateMachineDefinition, StateMachineInstance, Value, VariableId};
use tromotion_core::{Clip, EventBuffer, Skeleton};

/// What [`run`] got to.
#[derive(Debug)]
pub enum Outcome {
    /// The text is not a definition.
    NotParsed(String),
    /// The definition does not fit the skeleton and clips.
    NotLoaded(String),
    /// Loaded and played.
    Played,
}

/// Runs one fuzz input against `skeleton` and `clips`.
pub fn run(data: &[u8], skeleton: &Skeleton, clips: &[Clip]) -> Outcome {
    let text = String::from_utf8_lossy(data);
    let definition = match StateMachineDefinition::from_ron(&text, "fuzz.ron") {
        Ok(d) => d,
        Err(e) => return Outcome::NotParsed(e.to_string()),
    };
    check_round_trip(&definition);
    let machine = match StateMachine::from_ron(&text, "fuzz.ron", skeleton, clips) {
        Ok(m) => m,
        Err(e) => return Outcome::NotLoaded(e.to_string()),
    };
    play(&machine, skeleton, data);
    Outcome::Played
}

/// `dt` of each frame, cycled: 0, ordinary frames, a negative, a non-finite
/// and large steps (the update must clamp or handle them).
const DTS: [f32; 12] = [1.0 / 60.0, 0.0, 1.0 / 30.0, 0.25, 0.0, 1.0 / 60.0, 1.0e3, -0.1, f32::NAN, 1.0 / 144.0, 1.0e7, f32::INFINITY];
const FRAMES: usize = 30;

/// Float values the variables get (besides raw input bits).
const FLOATS: [f32; 12] = [0.0, 1.4, 3.5, -1.0, 0.5, 1.0e-30, 1.0e30, -1.0e30, f32::MAX, f32::MIN, f32::NAN, f32::INFINITY];

/// Bytes that drive the variables: the input read backwards (a trailing RON
/// comment is the fuzzer's easiest place for them), wrapping around.
struct Bytes<'a> {
    data: &'a [u8],
    pos: usize,
}

impl Bytes<'_> {
    fn byte(&mut self) -> u8 {
        if self.data.is_empty() {
            return 0;
        }
        self.pos += 1;
        self.data[self.data.len() - 1 - (self.pos - 1) % self.data.len()]
    }
    fn u32(&mut self) -> u32 {
        u32::from_le_bytes([self.byte(), self.byte(), self.byte(), self.byte()])
    }
}

/// `to_ron` then `from_ron` must give back the same definition. NaN is the
/// only accepted difference (`NaN != NaN`): then the re-serialised text must
/// match instead.
pub fn check_round_trip(definition: &StateMachineDefinition) {
    let written = definition.to_ron();
    let reread = match StateMachineDefinition::from_ron(&written, "round-trip.ron") {
        Ok(d) => d,
        Err(e) => panic!("to_ron output does not parse: {e}\n--- definition\n{definition:?}\n--- to_ron\n{written}"),
    };
    if reread != *definition {
        let rewritten = reread.to_ron();
        assert!(
            rewritten == written && written.contains("NaN"),
            "round trip changed the definition\n--- before\n{definition:?}\n--- after\n{reread:?}\n--- to_ron\n{written}"
        );
    }
}

pub fn play(machine: &StateMachine, skeleton: &Skeleton, data: &[u8]) {
    let mut bytes = Bytes { data, pos: 0 };
    let ids: Vec<VariableId> = machine.variable_names().filter_map(|n| machine.variable_id(n)).collect();
    let names: Vec<String> = machine.variable_names().map(str::to_owned).collect();
    let mut instance = StateMachineInstance::new(machine);
    let mut context = StateMachineContext::new(machine, skeleton);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(64);
    for frame in 0..FRAMES {
        for (&id, name) in ids.iter().zip(&names) {
            set_variable(machine, &mut instance, id, name, &mut bytes);
        }
        events.clear();
        let _root_motion = instance.update(machine, skeleton, DTS[frame % DTS.len()], &mut events);
        let _ = instance.evaluate(machine, skeleton, &mut context, &mut pose);
        for layer in 0..machine.layer_count() {
            let _ = instance.layer_status(layer);
        }
    }
}

/// Sets (or leaves) one variable from the input: by id or by name, with the
/// right or a wrong type, floats from a table or raw bits.
fn set_variable(machine: &StateMachine, instance: &mut StateMachineInstance, id: VariableId, name: &str, bytes: &mut Bytes<'_>) {
    let b = bytes.byte();
    if b & 3 == 0 {
        return; // unchanged this frame
    }
    let current = instance.get_by_id(id);
    let value = match (b >> 2) & 7 {
        // A value of the variable's own type.
        0..=5 => match current {
            Some(Value::Float(_)) => {
                let c = bytes.byte();
                Value::Float(if c & 1 == 0 { FLOATS[(c >> 1) as usize % FLOATS.len()] } else { f32::from_bits(bytes.u32()) })
            }
            Some(Value::Bool(_)) => Value::Bool(bytes.byte() & 1 == 1),
            Some(Value::Int(_)) => Value::Int(bytes.u32() as i32),
            Some(Value::Trigger(_)) => Value::Trigger(bytes.byte() & 1 == 1),
            None => return,
        },
        // Any type (mostly the wrong one: an error).
        _ => match bytes.byte() & 3 {
            0 => Value::Float(1.0),
            1 => Value::Bool(true),
            2 => Value::Int(-1),
            _ => Value::Trigger(true),
        },
    };
    if b & 0x80 == 0 {
        let _ = instance.set_by_id(id, value);
    } else {
        let _ = match value {
            Value::Float(x) => instance.set_float(machine, name, x),
            Value::Bool(v) => instance.set_bool(machine, name, v),
            Value::Int(i) => instance.set_int(machine, name, i),
            Value::Trigger(true) => instance.set_trigger(machine, name),
            Value::Trigger(false) => instance.reset_trigger(machine, name),
        };
    }
}

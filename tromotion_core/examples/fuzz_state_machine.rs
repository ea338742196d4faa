//! A self-contained mutation fuzzer for the RON state machine loader (no
//! nightly toolchain needed). Mutates the demo machine and a machine using
//! every feature: byte flips, insertions, deletions, splices, and RON-aware
//! swaps (names for other names, numbers for NaN / inf / huge / negative
//! values, enum variants for others). Every input goes through
//! `StateMachine::validate` and `StateMachine::from_ron`; every machine that
//! loads plays 40 frames with random variable changes (update, evaluate,
//! snapshot and restore). A panic is a bug: the input is written to
//! `target/fuzz-state-machine-crash.ron` and the run fails.
//!
//! `cargo run --release -p tromotion_core --example fuzz_state_machine -- SECONDS`
#[path = "support/rng.rs"]
mod rng;
use rng::Rng;
use std::time::{Duration, Instant};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

const WORDS: &[&str] = &[
    "\"Idle\"",
    "\"Walk\"",
    "\"Run\"",
    "\"Jump\"",
    "\"Wave\"",
    "\"*\"",
    "\"speed\"",
    "\"jump\"",
    "\"waving\"",
    "\"spine\"",
    "\"UpperBody\"",
    "\"Locomotion\"",
    "\"Rest\"",
    "\"\"",
    "Float(0.0)",
    "Bool(true)",
    "Int(3)",
    "Trigger",
    "Once",
    "Repeat",
    "PingPong",
    "Extract",
    "Off",
    "KeepInPose",
    "Override",
    "Additive",
    "Empty",
    "AtEnd",
    "ExitTime(1.5)",
    "Linear",
    "Smooth",
    "Gt",
    "Eq",
    "Some(",
    "None",
    "[]",
    "()",
    "{}",
    ",",
    "(",
    ")",
    "[",
    "]",
    ":",
];
const NUMBERS: &[&str] = &["0", "0.0", "-1.0", "1e30", "-1e30", "NaN", "inf", "-inf", "1e-40", "65535", "65536", "4294967296", "0.5", "2.0"];

fn mutate(rng: &mut Rng, text: &str) -> Vec<u8> {
    let mut b = text.as_bytes().to_vec();
    for _ in 0..1 + rng.below(6) {
        if b.is_empty() {
            b.push(b'(');
        }
        let at = rng.below(b.len());
        match rng.below(9) {
            0 => b[at] ^= 1 << rng.below(8),
            1 => b[at] = rng.next() as u8,
            2 => b.insert(at, rng.next() as u8),
            3 => drop(b.remove(at)),
            4 => b.truncate(at),
            5 => {
                let (from, len) = (rng.below(b.len()), rng.below(200));
                let chunk: Vec<u8> = b[from..(from + len).min(b.len())].to_vec();
                let at = rng.below(b.len() + 1);
                b.splice(at..at, chunk);
            }
            6 | 7 => {
                // Replace the token at `at` (a run of word characters or a
                // quoted string) with a dictionary word or number.
                let is_word = |c: u8| c.is_ascii_alphanumeric() || c == b'_' || c == b'.' || c == b'-';
                let (mut s, mut e) = (at, at);
                if b[at] == b'"' {
                    e = at + 1 + b[at + 1..].iter().position(|&c| c == b'"').map_or(0, |p| p + 1);
                } else {
                    while s > 0 && is_word(b[s - 1]) {
                        s -= 1;
                    }
                    while e < b.len() && is_word(b[e]) {
                        e += 1;
                    }
                }
                let pick = if rng.below(2) == 0 { WORDS[rng.below(WORDS.len())] } else { NUMBERS[rng.below(NUMBERS.len())] };
                b.splice(s..e.min(b.len()), pick.bytes());
            }
            _ => {
                // Duplicate a line (repeated names, extra layers, states…).
                let lines: Vec<&[u8]> = b.split(|&c| c == b'\n').collect();
                let line = lines[rng.below(lines.len())].to_vec();
                let at = rng.below(b.len() + 1);
                b.splice(at..at, line.into_iter().chain([b'\n']));
            }
        }
    }
    b
}

/// A seed with the structures the demo machine lacks: a sub-state machine
/// (exits, `../`, `*` inside, `AtExit`), a blend tree with sample speeds,
/// sync markers from events and RON.
const NESTED: &str = r#"(
    variables: [(name: "speed", value: Float(1.0), damping: 0.1), (name: "turn", value: Float(0.0)), (name: "act", value: Trigger), (name: "busy", value: Bool(false))],
    sync_markers: (from_events: ["step"], clips: { "Walk": [("l", 0.25), ("r", 0.75)], "Run": [("l", 0.175), ("r", 0.525)] }),
    layers: [(name: "base", initial: "Move", states: [
        (name: "Move", sync_group: "feet", motion: BlendSpace2D(x: "turn", y: "speed", samples: [("Idle", (0.0, 0.0)), ("Fwd", (0.0, 1.0)), ("Wave", (1.0, 0.5))],
            nested: { "Fwd": BlendSpace1D(variable: "speed", samples: [("Walk", 1.4), ("Run", 3.5)]) }, speeds: { "Wave": 1.5 })),
        (name: "Act", motion: StateMachine((initial: "Start", states: [
            (name: "Start", motion: Clip((clip: "Jump", loop_mode: Once))),
            (name: "Loop", sync_group: "feet", motion: Clip((clip: "Walk", loop_mode: Repeat))),
            (name: "End", motion: Clip((clip: "Jump", loop_mode: Once, speed: 2.0))),
        ], transitions: [
            (from: "Start", to: "Loop", conditions: [AtEnd], duration: 0.1, inertialize: true),
            (from: "Loop", to: "End", conditions: [Bool(var: "busy", value: false)], interruption: SourceThenDestination),
            (from: "*", to: "../Move", conditions: [Trigger("act")], except: ["End"], curve: Bezier(0.3, 0.0, 0.7, 1.0)),
        ], exits: ["End"]))),
    ], transitions: [
        (from: "Move", to: "Act", conditions: [Trigger("act")], duration: 0.2, inertialize: true),
        (from: "Act", to: "Move", conditions: [AtExit, ExitTime(0.9)], duration: 0.3),
    ])],
)"#;

fn main() {
    let seconds: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo");
    let import = import_file::<GlamBackend>(format!("{dir}/character.glb"), &ImportOptions::default()).expect("demo character");
    let skeleton = import.skeletons[0].skeleton.clone();
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let mut seeds = vec![std::fs::read_to_string(format!("{dir}/character.sm.ron")).expect("demo machine")];
    let everything = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/state_machine_ron.rs");
    if let Ok(text) = std::fs::read_to_string(everything) {
        // The test suite's BASE machine (between its raw-string quotes).
        if let Some(start) = text.find("pub const BASE: &str = r#\"") {
            let body = &text[start + 26..];
            if let Some(end) = body.find("\"#;") {
                seeds.push(body[..end].to_owned());
            }
        }
    }
    seeds.push(NESTED.to_owned());
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let (mut runs, mut parsed, mut loaded, mut frames) = (0u64, 0u64, 0u64, 0u64);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(64);
    while Instant::now() < deadline {
        for _ in 0..64 {
            let which = rng.below(seeds.len());
            let input = mutate(&mut rng, &seeds[which]);
            runs += 1;
            let seed = rng.next();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let mut rng = Rng(seed | 1);
                let Ok(text) = ron_file::text_from_bytes(input.clone(), "fuzz.ron") else { return (false, false, 0) };
                let Ok(definition) = StateMachineDefinition::from_ron(&text, "fuzz.ron") else { return (false, false, 0) };
                let report = StateMachine::validate(&definition, &skeleton, &clips);
                let Ok(machine) = StateMachine::new(definition, &skeleton, &clips) else {
                    assert!(!report.errors.is_empty(), "new failed but validate found no error");
                    return (true, false, 0);
                };
                assert!(report.errors.is_empty(), "new succeeded but validate found errors");
                let mut instance = StateMachineInstance::new(&machine);
                let mut context = StateMachineContext::new(&machine, &skeleton);
                let names: Vec<String> = machine.variable_names().map(str::to_owned).collect();
                let mut n = 0;
                for frame in 0..40 {
                    if let Some(name) = names.get(rng.below(names.len() + 2)) {
                        let v = [0.0f32, 1.4, 3.5, -2.0, 100.0][rng.below(5)];
                        let _ = instance.set_float(&machine, name, v);
                        let _ = instance.set_bool(&machine, name, rng.below(2) == 0);
                        let _ = instance.set_int(&machine, name, rng.below(10) as i32);
                        let _ = instance.set_trigger(&machine, name);
                    }
                    events.clear();
                    let dt = [1.0 / 60.0, 0.0, 0.5, 1e-7][rng.below(4)];
                    instance.update(&machine, &skeleton, dt, &mut events);
                    if instance.evaluate(&machine, &skeleton, &mut context, &mut pose).is_ok() {
                        assert!(pose.iter().all(JointTransform::is_finite), "non-finite pose at frame {frame}");
                    }
                    if frame == 20 {
                        let snapshot = instance.snapshot(&machine, Some(&context));
                        let mut fresh = StateMachineContext::new(&machine, &skeleton);
                        if let Ok(restored) = StateMachineInstance::restore(&machine, &snapshot, Some(&mut fresh)) {
                            instance = restored;
                            context = fresh;
                        }
                    }
                    n += 1;
                }
                (true, true, n)
            }));
            match result {
                Ok((p, l, n)) => {
                    parsed += p as u64;
                    loaded += l as u64;
                    frames += n;
                }
                Err(_) => {
                    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../target/fuzz-state-machine-crash.ron");
                    let _ = std::fs::write(path, &input);
                    eprintln!("PANIC after {runs} inputs; input written to {path}");
                    std::process::exit(1);
                }
            }
        }
    }
    println!("{runs} inputs in {seconds} s: {parsed} parsed, {loaded} loaded and played ({frames} frames), no panic");
}

//! What a transition costs per character: the demo machine's Locomotion →
//! Jump (0.2 s) inertialised, as the demo ships it, against the same
//! transition cross-faded (same clips, same duration, same frames), and the
//! same characters outside any transition for scale. Each round prepares
//! `COUNT` characters at different phases of their walk/run, fires `jump`
//! and times update + evaluate over the transition's 12 frames (60 Hz);
//! rounds alternate between the modes and the best round of each counts.
//!
//! `cargo run --release -p tromotion_core --example transition_cost -- [COUNT] [ROUNDS]`
use std::time::Instant;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

const DT: f32 = 1.0 / 60.0;
const FRAMES: usize = 12;

struct Setup {
    machine: StateMachine,
    /// Characters walking/running, each a few frames further on.
    warm: Vec<StateMachineInstance>,
}

fn setup(text: &str, skeleton: &Skeleton, clips: &[Clip], count: usize) -> Setup {
    let machine = StateMachine::from_ron(text, "character.sm.ron", skeleton, clips).unwrap();
    let speed = machine.variable_id("speed").unwrap();
    let mut events = EventBuffer::with_capacity(64);
    let warm = (0..count)
        .map(|i| {
            let mut inst = StateMachineInstance::new(&machine);
            inst.set_by_id(speed, Value::Float(1.0 + (i % 5) as f32 * 0.5)).unwrap();
            for _ in 0..20 + i % 37 {
                events.clear();
                inst.update(&machine, skeleton, DT, &mut events);
            }
            inst
        })
        .collect();
    Setup { machine, warm }
}

/// Nanoseconds per character and frame over `FRAMES` frames, after firing
/// `jump` when `jump` is true.
fn round(s: &Setup, skeleton: &Skeleton, jump: bool, contexts: &mut [StateMachineContext], poses: &mut [Vec<JointTransform>]) -> f64 {
    let mut instances = s.warm.clone();
    let mut events = EventBuffer::with_capacity(64);
    for (inst, (ctx, pose)) in instances.iter_mut().zip(contexts.iter_mut().zip(poses.iter_mut())) {
        if jump {
            inst.set_trigger(&s.machine, "jump").unwrap();
        }
        // The frame before: what the transition starts from.
        inst.evaluate(&s.machine, skeleton, ctx, pose).unwrap();
    }
    let start = Instant::now();
    for _ in 0..FRAMES {
        for (inst, (ctx, pose)) in instances.iter_mut().zip(contexts.iter_mut().zip(poses.iter_mut())) {
            events.clear();
            inst.update(&s.machine, skeleton, DT, &mut events);
            inst.evaluate(&s.machine, skeleton, ctx, pose).unwrap();
            std::hint::black_box(&pose);
        }
    }
    let ns = start.elapsed().as_nanos() as f64 / (FRAMES * instances.len()) as f64;
    if jump {
        // Every character was in the transition for all the timed frames.
        assert!(instances.iter().all(|i| i.layer_status(0).and_then(|st| s.machine.state_name(0, st.state)) == Some("Jump")));
    }
    ns
}

fn main() {
    let mut args = std::env::args().skip(1);
    let count: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(200);
    let rounds: usize = args.next().and_then(|s| s.parse().ok()).unwrap_or(40);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo");
    let import = import_file::<GlamBackend>(format!("{dir}/character.glb"), &ImportOptions::default()).expect("import");
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<_> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let text = std::fs::read_to_string(format!("{dir}/character.sm.ron")).unwrap();
    assert!(text.contains("inertialize: true"), "the demo machine inertialises Locomotion -> Jump");
    let inertial = setup(&text, skeleton, &clips, count);
    let crossfade = setup(&text.replace("inertialize: true", "inertialize: false"), skeleton, &clips, count);
    let mut contexts_i: Vec<_> = (0..count).map(|_| StateMachineContext::new(&inertial.machine, skeleton)).collect();
    let mut contexts_c: Vec<_> = (0..count).map(|_| StateMachineContext::new(&crossfade.machine, skeleton)).collect();
    let mut poses: Vec<_> = (0..count).map(|_| skeleton.rest_pose().to_vec()).collect();
    let (mut best_i, mut best_c, mut best_steady) = (f64::MAX, f64::MAX, f64::MAX);
    for _ in 0..rounds {
        best_i = best_i.min(round(&inertial, skeleton, true, &mut contexts_i, &mut poses));
        best_c = best_c.min(round(&crossfade, skeleton, true, &mut contexts_c, &mut poses));
        best_steady = best_steady.min(round(&crossfade, skeleton, false, &mut contexts_c, &mut poses));
    }
    println!("{} joints, {count} characters, {FRAMES} frames (0.2 s) per round, best of {rounds} alternating rounds", skeleton.joint_count());
    println!();
    println!("| Locomotion (walk/run blend space) -> Jump | ns per character and frame | vs cross-fade |");
    println!("|---|---:|---:|");
    println!("| cross-fade (source and destination evaluated) | {best_c:.0} | 1.00 |");
    println!("| inertialised (destination + decaying offset; the switch frame included) | {best_i:.0} | {:.2} |", best_i / best_c);
    println!("| no transition (locomotion only, for scale) | {best_steady:.0} | {:.2} |", best_steady / best_c);
}

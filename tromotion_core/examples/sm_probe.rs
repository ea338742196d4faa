//! Quick timing probe (not a benchmark): the demo state machine's update +
//! evaluate for the same instances as `benches/jobs.rs`'s `state_machine`
//! group. `cargo run --release -p tromotion_core --example sm_probe -- [COUNT]`
use std::time::Instant;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

fn main() {
    let count: usize = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(1);
    let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo");
    let import = import_file::<GlamBackend>(format!("{dir}/character.glb"), &ImportOptions::default()).expect("import");
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<_> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let text = std::fs::read_to_string(format!("{dir}/bench.sm.ron")).unwrap();
    let mut machine = StateMachine::from_ron(&text, "bench.sm.ron", skeleton, &clips).unwrap();
    // PROBE_COMPRESSED=1: poses from compressed clips (StateMachine::compress_clips).
    if std::env::var_os("PROBE_COMPRESSED").is_some() {
        machine.compress_clips(skeleton, &CompressionSettings::default()).unwrap();
        let kept: Vec<&str> = (0..machine.clips().len()).filter(|&i| machine.compressed_clip(i).is_none()).map(|i| machine.clips()[i].name()).collect();
        println!("compressed clips (kept exact: {kept:?})");
    }
    let speed = machine.variable_id("speed").unwrap();
    let waving = machine.variable_id("waving").unwrap();
    let mut instances: Vec<_> = (0..count)
        .map(|i| {
            let mut inst = StateMachineInstance::new(&machine);
            // PROBE_SPEED / PROBE_WAVING (0 or 1) pin every instance's variables.
            let pinned = |name: &str| std::env::var(name).ok().and_then(|s| s.parse::<f32>().ok());
            inst.set_by_id(speed, Value::Float(pinned("PROBE_SPEED").unwrap_or((i % 7) as f32 * 0.5))).unwrap();
            inst.set_by_id(waving, Value::Bool(pinned("PROBE_WAVING").map_or(i % 3 == 0, |w| w != 0.0))).unwrap();
            (inst, StateMachineContext::new(&machine, skeleton), skeleton.rest_pose().to_vec())
        })
        .collect();
    let mut events = EventBuffer::with_capacity(64);
    let frames: usize = std::env::var("PROBE_N").ok().and_then(|s| s.parse().ok()).unwrap_or(50_000 / count.max(1));
    println!("{} joints, {} instances, {frames} frames", skeleton.joint_count(), count);
    let mut best = f64::MAX;
    for _ in 0..10 {
        let start = Instant::now();
        for _ in 0..frames {
            for (inst, ctx, pose) in instances.iter_mut() {
                events.clear();
                inst.update(&machine, skeleton, 1.0 / 60.0, &mut events);
                inst.evaluate(&machine, skeleton, ctx, pose).unwrap();
                std::hint::black_box(&pose);
            }
        }
        best = best.min(start.elapsed().as_nanos() as f64 / (frames * count) as f64);
    }
    println!("update+evaluate: best of 10 rounds {best:.0} ns per character");
}

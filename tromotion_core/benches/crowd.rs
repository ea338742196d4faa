//! Crowd frames: N characters, each running the demo state machine (update +
//! evaluate: sample, blend, layers), local-to-model and skinning matrices;
//! single thread and all cores (rayon, chunks of 32 characters).
//! Throughput is joints (characters × joints), so criterion's elements/s
//! give ns per joint; ms per frame = time per iteration.
//!
//! `cargo bench -p tromotion_core --bench crowd`

mod support;

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use rayon::prelude::*;
use tromotion_core::state_machine::*;
use tromotion_core::*;

/// One character's frame: the library's per-frame path.
fn frame(c: &mut CharacterRuntime) {
    c.run_frame(&FrameInput::new(1.0 / 60.0)).unwrap();
}

fn crowd(c: &mut Criterion) {
    let rig = support::demo();
    let (skeleton, clips) = (&rig.skeleton, &rig.clips);
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/bench.sm.ron")).unwrap(); // the demo machine, cross-fades only (comparable across rounds and with Bevy)
    let machine = std::sync::Arc::new(StateMachine::from_ron(&text, "bench.sm.ron", skeleton, clips).unwrap());
    let skeleton = &std::sync::Arc::new(skeleton.clone());
    let speed = machine.variable_id("speed").unwrap();
    let waving = machine.variable_id("waving").unwrap();
    let n = skeleton.joint_count();
    for (group_name, parallel) in [("crowd_single_thread", false), ("crowd_all_cores", true)] {
        let mut group = c.benchmark_group(group_name);
        for count in [1usize, 100, 1_000, 10_000] {
            let mut crowd: Vec<CharacterRuntime> = (0..count)
                .map(|i| {
                    let mut c = CharacterRuntime::with_state_machine(skeleton.clone(), machine.clone()).with_skinning(SkinningOutput::ModelSpace);
                    let (_, instance) = c.state_machine_mut().unwrap();
                    instance.set_by_id(speed, Value::Float((i % 7) as f32 * 0.5)).unwrap();
                    instance.set_by_id(waving, Value::Bool(i % 3 == 0)).unwrap();
                    c
                })
                .collect();
            group.throughput(Throughput::Elements((count * n) as u64));
            if count >= 1_000 {
                group.sample_size(15);
            }
            group.bench_function(BenchmarkId::from_parameter(count), |b| {
                b.iter(|| {
                    if parallel {
                        crowd.par_chunks_mut(32).for_each(|chunk| chunk.iter_mut().for_each(frame));
                    } else {
                        crowd.iter_mut().for_each(frame);
                    }
                    black_box(&crowd);
                })
            });
        }
        group.finish();
    }
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(500)).measurement_time(std::time::Duration::from_secs(2));
    targets = crowd
}
criterion_main!(benches);

//! Retargeting benchmarks, reported per target joint (criterion's throughput
//! is in joints/s: ns/joint = 1e9 / throughput).
//!
//! `cargo bench -p tromotion_core --bench retarget`. Cases: the demo
//! character onto a copy scaled ×1.7 (same rest frames: rotations copied,
//! the root-to-hips chain scaled), and, when `../shared/assets` is present,
//! RobotExpressive onto the girl and onto the demo character (humanoid
//! matching, bone-aligned: every rule, including folded source paths).

mod support;

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use support::{demo, shared, Rig};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::retarget::RetargetJob;
use tromotion_core::*;

/// A retargeting case: source rig, target skeleton, map, and a sampled source pose.
struct Case {
    name: String,
    target: Skeleton,
    map: RetargetMap,
    pose: Vec<JointTransform>,
}

fn sampled(rig: &Rig) -> Vec<JointTransform> {
    let clip = rig.frame_clips().0;
    let mut pose = rig.skeleton.rest_pose().to_vec();
    SamplingJob { skeleton: &rig.skeleton, clip, time_seconds: 0.3, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::new(0), output: &mut pose }.run().unwrap();
    pose
}

fn cases() -> Vec<Case> {
    let demo = demo();
    let mut raw = demo.skeleton.to_raw();
    for joint in &mut raw.joints {
        joint.rest.translation *= 1.7;
    }
    let scaled = raw.build().unwrap();
    let map = RawRetargetMap::by_name().build(&demo.skeleton, &scaled).unwrap();
    let mut out = vec![Case { name: "demo_to_scaled_demo".into(), pose: sampled(&demo), target: scaled, map }];
    let Some(robot) = shared().into_iter().find(|r| r.name == "RobotExpressive") else { return out };
    let girl = concat!(env!("CARGO_MANIFEST_DIR"), "/../../shared/assets/girl.glb");
    let mut targets = vec![("demo", demo.skeleton.clone())];
    match import_file::<GlamBackend>(girl, &ImportOptions::default()) {
        Ok(import) => targets.insert(0, ("girl", import.skeletons[0].skeleton.clone())),
        Err(e) => eprintln!("SKIPPED target girl: {girl}: {e}"),
    }
    for (name, target) in targets {
        let map = RawRetargetMap::humanoid(&robot.skeleton, &target).0.with_bone_alignment().build(&robot.skeleton, &target).unwrap();
        out.push(Case { name: format!("RobotExpressive_to_{name}"), pose: sampled(&robot), target, map });
    }
    out
}

fn retarget(c: &mut Criterion) {
    let mut group = c.benchmark_group("retarget");
    for case in cases() {
        group.throughput(Throughput::Elements(case.target.joint_count() as u64));
        let mut output = case.target.rest_pose().to_vec();
        group.bench_function(BenchmarkId::from_parameter(&case.name), |b| {
            b.iter(|| {
                RetargetJob { map: &case.map, source_pose: black_box(&case.pose), output: &mut output }.run().unwrap();
                black_box(&output);
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = retarget
}
criterion_main!(benches);

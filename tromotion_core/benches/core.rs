//! Core job benchmarks, reported per joint (criterion's throughput is in
//! joints/s: ns/joint = 1e9 / throughput).
//!
//! `cargo bench -p tromotion_core` (add `-- blend` to filter).

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

/// A branching skeleton of `n` joints (each joint's parent is `(i - 1) / 3`)
/// and a 1 s clip with 31 LINEAR keys on every joint's T, R and S.
fn generated(n: usize) -> (Skeleton, Vec<Clip>) {
    let mut raw = RawSkeleton::new();
    for i in 0..n {
        raw.add_joint(format!("j{i}"), (i > 0).then(|| (i - 1) / 3), Transform::from_arrays([0.0, 0.1, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
    }
    let skeleton = raw.build().unwrap();
    let clips = (0..4)
        .map(|c| {
            let mut clip = RawClip::new(format!("c{c}"), 1.0);
            let times: Vec<f32> = (0..31).map(|k| k as f32 / 30.0).collect();
            for j in 0..n {
                let phase = j as f32 * 0.1 + c as f32;
                clip.translations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Vec3::new(0.0, 0.1, (t * 6.0 + phase).sin() * 0.01)).collect() });
                clip.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Quat::from_rotation_z((t * 6.0 + phase).sin() * 0.3)).collect() });
                clip.scales.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Vec3::splat(1.0 + 0.01 * (t + phase).sin())).collect() });
            }
            clip.build(n).unwrap()
        })
        .collect();
    (skeleton, clips)
}

fn demo() -> (Skeleton, Vec<Clip>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb");
    let import = import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap();
    let clips = import.clips.iter().map(|c| c.clip.clone()).collect();
    (import.skeletons[0].skeleton.clone(), clips)
}

fn rigs() -> Vec<(String, Skeleton, Vec<Clip>)> {
    let mut out = vec![{
        let (s, c) = demo();
        ("demo".to_owned(), s, c)
    }];
    for n in [64, 256, 1024] {
        let (s, c) = generated(n);
        out.push((format!("gen{n}"), s, c));
    }
    out
}

fn sampling(c: &mut Criterion) {
    let mut group = c.benchmark_group("sample_forward");
    for (name, skeleton, clips) in rigs() {
        group.throughput(Throughput::Elements(skeleton.joint_count() as u64));
        let clip = &clips[1.min(clips.len() - 1)];
        let mut ctx = SamplingContext::for_clip(clip);
        let mut out = skeleton.rest_pose().to_vec();
        let mut t = 0.0f32;
        group.bench_function(BenchmarkId::from_parameter(&name), |b| {
            b.iter(|| {
                t += 1.0 / 60.0;
                SamplingJob { skeleton: &skeleton, clip, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut ctx, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn blending(c: &mut Criterion) {
    for layers_n in [2usize, 4] {
        let mut group = c.benchmark_group(format!("blend_{layers_n}"));
        for (name, skeleton, clips) in rigs() {
            group.throughput(Throughput::Elements(skeleton.joint_count() as u64));
            let poses: Vec<Vec<Transform>> = (0..layers_n)
                .map(|i| {
                    let clip = &clips[i % clips.len()];
                    let mut p = skeleton.rest_pose().to_vec();
                    SamplingJob { skeleton: &skeleton, clip, time_seconds: 0.3, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::new(0), output: &mut p }.run().unwrap();
                    p
                })
                .collect();
            let mut out = skeleton.rest_pose().to_vec();
            group.bench_function(BenchmarkId::from_parameter(&name), |b| {
                b.iter(|| {
                    let layers: [BlendLayer; 4] = core::array::from_fn(|i| BlendLayer::new(&poses[i % layers_n], 0.25 + i as f32 * 0.1));
                    BlendingJob { skeleton: &skeleton, layers: &layers[..layers_n], overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
                    black_box(&out);
                })
            });
        }
        group.finish();
    }
}

fn blend_space_2d(c: &mut Criterion) {
    let mut group = c.benchmark_group("blend_space_2d_update");
    for (name, skeleton, clips) in rigs() {
        group.throughput(Throughput::Elements(skeleton.joint_count() as u64));
        let n = clips.len().min(4);
        let positions = [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [-1.0, 0.0]];
        let space = BlendSpace::two_d(&(0..n).map(|i| (i, positions[i])).collect::<Vec<_>>()).unwrap();
        let mut ctx = BlendSpaceContext::new(&space, &skeleton, clips.iter().map(|c| c.track_count()).max().unwrap());
        let mut out = skeleton.rest_pose().to_vec();
        let mut frame = 0u32;
        group.bench_function(BenchmarkId::from_parameter(&name), |b| {
            b.iter(|| {
                frame += 1;
                let a = frame as f32 * 0.01;
                let parameter = [0.4 * a.cos(), 0.4 + 0.3 * a.sin()];
                BlendSpaceJob { skeleton: &skeleton, clips: &clips, space: &space, parameter, ratio: frame as f32 / 60.0, context: &mut ctx, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn matrices(c: &mut Criterion) {
    let mut group = c.benchmark_group("local_to_model");
    for (name, skeleton, _) in rigs() {
        group.throughput(Throughput::Elements(skeleton.joint_count() as u64));
        let pose = skeleton.rest_pose().to_vec();
        let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
        group.bench_function(BenchmarkId::from_parameter(&name), |b| {
            b.iter(|| {
                LocalToModelJob { skeleton: &skeleton, input: &pose, output: &mut model }.run().unwrap();
                black_box(&model);
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("skinning_matrices");
    for (name, skeleton, _) in rigs() {
        group.throughput(Throughput::Elements(skeleton.joint_count() as u64));
        let model = vec![Mat4::from_rotation_x(0.3); skeleton.joint_count()];
        let mut out = vec![Mat4::IDENTITY; skeleton.joint_count()];
        group.bench_function(BenchmarkId::from_parameter(&name), |b| {
            b.iter(|| {
                SkinningMatricesJob { skeleton: &skeleton, local_to_model: &model, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
}

/// One state-machine frame (update: transitions + playback; evaluate: poses,
/// cross-fades, layers) on the demo character, for 1 and 1,000 instances;
/// throughput is per character.
fn state_machine(c: &mut Criterion) {
    use tromotion_core::state_machine::*;
    let (skeleton, clips) = demo();
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.sm.ron")).unwrap();
    let machine = StateMachine::from_ron(&text, "character.sm.ron", &skeleton, &clips).unwrap();
    let speed = machine.variable_id("speed").unwrap();
    let waving = machine.variable_id("waving").unwrap();
    let mut group = c.benchmark_group("state_machine");
    for count in [1usize, 1000] {
        let mut instances: Vec<_> = (0..count)
            .map(|i| {
                let mut inst = StateMachineInstance::new(&machine);
                inst.set_by_id(speed, Value::Float((i % 7) as f32 * 0.5)).unwrap();
                inst.set_by_id(waving, Value::Bool(i % 3 == 0)).unwrap();
                (inst, StateMachineContext::new(&machine, &skeleton), skeleton.rest_pose().to_vec())
            })
            .collect();
        let mut events = EventBuffer::with_capacity(64);
        group.throughput(Throughput::Elements(count as u64));
        group.bench_function(BenchmarkId::new("update", count), |b| {
            b.iter(|| {
                for (inst, _, _) in instances.iter_mut() {
                    events.clear();
                    black_box(inst.update(&machine, &skeleton, 1.0 / 60.0, &mut events));
                }
            })
        });
        group.bench_function(BenchmarkId::new("update_evaluate", count), |b| {
            b.iter(|| {
                for (inst, ctx, pose) in instances.iter_mut() {
                    events.clear();
                    inst.update(&machine, &skeleton, 1.0 / 60.0, &mut events);
                    inst.evaluate(&machine, &skeleton, ctx, pose).unwrap();
                    black_box(&pose);
                }
            })
        });
    }
    group.finish();
}

criterion_group! {
    name = benches;
    config = Criterion::default().sample_size(30).warm_up_time(std::time::Duration::from_millis(300)).measurement_time(std::time::Duration::from_secs(1));
    targets = sampling, blending, blend_space_2d, matrices, state_machine
}
criterion_main!(benches);

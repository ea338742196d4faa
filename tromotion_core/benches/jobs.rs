//! Core job benchmarks, reported per joint (criterion's throughput is in
//! joints/s: ns/joint = 1e9 / throughput; `tools/bench_report` converts).
//!
//! `cargo bench -p tromotion_core --bench jobs` (add `-- blend` to filter).
//! Rigs: the demo character, the `../shared/assets` characters when present
//! (skipped with a notice otherwise), generated 64 / 256 / 1024-joint skeletons.

mod support;

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use support::{demo, rigs, Rig};
use tromotion_core::glam::Mat4;
use tromotion_core::*;

/// A tiny deterministic generator for seek times.
struct Lcg(u64);
impl Lcg {
    fn next_unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn sample_pose(rig: &Rig, clip: &Clip, time_seconds: f32) -> Vec<JointTransform> {
    let mut pose = rig.skeleton.rest_pose().to_vec();
    SamplingJob { skeleton: &rig.skeleton, clip, time_seconds, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::new(0), output: &mut pose }.run().unwrap();
    pose
}

/// Each rig's two frame clips in compressed form (default settings: 0.01 cm
/// at 3 cm shells), built once for every group that uses them.
fn compressed_frame_clips(rigs: &[Rig]) -> Vec<[CompressedClip; 2]> {
    let settings = CompressionSettings::default();
    rigs.iter()
        .map(|r| {
            let (a, b) = r.frame_clips();
            [compress_clip(a, &r.skeleton, &settings).unwrap().0, compress_clip(b, &r.skeleton, &settings).unwrap().0]
        })
        .collect()
}

/// Forward playback, reverse playback and random seeks (60 Hz steps) of each
/// rig's first frame clip: exact (`sample_*`) and through its compressed
/// form (`compressed_*`), same clip, same times, same run.
fn sampling(c: &mut Criterion) {
    let rigs = rigs();
    let compressed = compressed_frame_clips(&rigs);
    for (kind, step) in [("forward", 1.0f32 / 60.0), ("reverse", -1.0 / 60.0), ("seek", f32::NAN)] {
        for packed in [false, true] {
            let mut group = c.benchmark_group(format!("{}_{kind}", if packed { "compressed" } else { "sample" }));
            for (rig, [packed_clip, _]) in rigs.iter().zip(&compressed) {
                group.throughput(Throughput::Elements(rig.skeleton.joint_count() as u64));
                let clip = rig.frame_clips().0;
                let mut ctx = SamplingContext::for_clip(clip);
                let mut out = rig.skeleton.rest_pose().to_vec();
                let mut t = 0.0f32;
                let mut rng = Lcg(7);
                let duration = clip.duration_seconds();
                let s = &rig.skeleton;
                group.bench_function(BenchmarkId::from_parameter(&rig.name), |b| {
                    b.iter(|| {
                        t = if step.is_nan() { rng.next_unit() * duration } else { t + step };
                        if packed {
                            CompressedSamplingJob { skeleton: s, clip: packed_clip, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut out }.run().unwrap();
                        } else {
                            SamplingJob { skeleton: s, clip, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut ctx, output: &mut out }.run().unwrap();
                        }
                        black_box(&out);
                    })
                });
            }
            group.finish();
        }
    }
}

/// ozz's character frame written out with the jobs (sample the two frame
/// clips, blend 50/50, local-to-model, skinning matrices), once with exact
/// clips (`frame_exact`) and once with their compressed forms
/// (`frame_compressed`): the same work, measured in the same run.
fn frame_jobs(c: &mut Criterion) {
    let rigs = rigs();
    let compressed = compressed_frame_clips(&rigs);
    for packed in [false, true] {
        let mut group = c.benchmark_group(if packed { "frame_compressed" } else { "frame_exact" });
        for (rig, [ca, cb]) in rigs.iter().zip(&compressed) {
            let n = rig.skeleton.joint_count();
            group.throughput(Throughput::Elements(n as u64));
            let (a, b) = rig.frame_clips();
            let (mut xa, mut xb) = (SamplingContext::for_clip(a), SamplingContext::for_clip(b));
            let (mut pa, mut pb, mut blended) = (rig.skeleton.rest_pose().to_vec(), rig.skeleton.rest_pose().to_vec(), rig.skeleton.rest_pose().to_vec());
            let (mut model, mut skin) = (vec![Mat4::IDENTITY; n], vec![Mat4::IDENTITY; n]);
            let mut t = 0.0f32;
            let s = &rig.skeleton;
            group.bench_function(BenchmarkId::from_parameter(&rig.name), |bench| {
                bench.iter(|| {
                    t += 1.0 / 60.0;
                    if packed {
                        CompressedSamplingJob { skeleton: s, clip: ca, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut pa }.run().unwrap();
                        CompressedSamplingJob { skeleton: s, clip: cb, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut pb }.run().unwrap();
                    } else {
                        SamplingJob { skeleton: s, clip: a, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut xa, output: &mut pa }.run().unwrap();
                        SamplingJob { skeleton: s, clip: b, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut xb, output: &mut pb }.run().unwrap();
                    }
                    let layers = [BlendLayer::new(&pa, 0.5), BlendLayer::new(&pb, 0.5)];
                    BlendingJob { skeleton: s, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut blended }.run().unwrap();
                    LocalToModelJob { skeleton: s, input: &blended, output: &mut model }.run().unwrap();
                    SkinningMatricesJob { skeleton: s, local_to_model: &model, output: &mut skin }.run().unwrap();
                    black_box(&skin);
                })
            });
        }
        group.finish();
    }
}

fn blending(c: &mut Criterion) {
    for layers_n in [2usize, 4] {
        let mut group = c.benchmark_group(format!("blend_{layers_n}"));
        for rig in rigs() {
            group.throughput(Throughput::Elements(rig.skeleton.joint_count() as u64));
            let poses: Vec<Vec<JointTransform>> = (0..layers_n).map(|i| sample_pose(&rig, &rig.clips[i % rig.clips.len()], 0.3 + 0.1 * i as f32)).collect();
            let mut out = rig.skeleton.rest_pose().to_vec();
            group.bench_function(BenchmarkId::from_parameter(&rig.name), |b| {
                b.iter(|| {
                    let layers: [BlendLayer; 4] = core::array::from_fn(|i| BlendLayer::new(&poses[i % layers_n], 0.25 + i as f32 * 0.1));
                    BlendingJob { skeleton: &rig.skeleton, layers: &layers[..layers_n], overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
                    black_box(&out);
                })
            });
        }
        group.finish();
    }
}

/// One base pose plus an additive layer (weight 0.7), and one base pose with
/// an override layer masked to every other joint.
fn layers(c: &mut Criterion) {
    let mut group = c.benchmark_group("additive");
    for rig in rigs() {
        group.throughput(Throughput::Elements(rig.skeleton.joint_count() as u64));
        let (a, b) = rig.frame_clips();
        let base = sample_pose(&rig, a, 0.3);
        let additive_clip = b.to_raw().make_additive(&rig.skeleton, AdditiveReference::RestPose).unwrap().build(rig.skeleton.joint_count()).unwrap();
        let delta = sample_pose(&rig, &additive_clip, 0.2);
        let mut out = rig.skeleton.rest_pose().to_vec();
        group.bench_function(BenchmarkId::from_parameter(&rig.name), |bench| {
            bench.iter(|| {
                let layers = [BlendLayer::new(&base, 1.0)];
                let additives = [BlendLayer::new(&delta, 0.7)];
                BlendingJob { skeleton: &rig.skeleton, layers: &layers, overrides: &[], additives: &additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("masked_layer");
    for rig in rigs() {
        group.throughput(Throughput::Elements(rig.skeleton.joint_count() as u64));
        let (a, b) = rig.frame_clips();
        let base = sample_pose(&rig, a, 0.3);
        let upper = sample_pose(&rig, b, 0.2);
        let mask = JointMask::from_weights(&rig.skeleton, (0..rig.skeleton.joint_count()).map(|i| (i % 2) as f32).collect()).unwrap();
        let mut out = rig.skeleton.rest_pose().to_vec();
        group.bench_function(BenchmarkId::from_parameter(&rig.name), |bench| {
            bench.iter(|| {
                let layers = [BlendLayer::new(&base, 1.0)];
                let overrides = [BlendLayer::masked(&upper, 0.8, mask.weights())];
                BlendingJob { skeleton: &rig.skeleton, layers: &layers, overrides: &overrides, additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn blend_space_2d(c: &mut Criterion) {
    let mut group = c.benchmark_group("blend_space_2d_update");
    for rig in rigs() {
        let (name, skeleton, clips) = (&rig.name, &rig.skeleton, &rig.clips);
        group.throughput(Throughput::Elements(skeleton.joint_count() as u64));
        let n = clips.len().min(4);
        let positions = [[0.0, 0.0], [0.0, 1.0], [1.0, 0.0], [-1.0, 0.0]];
        let space = BlendSpace::two_d(&(0..n).map(|i| (i, positions[i])).collect::<Vec<_>>()).unwrap();
        let mut ctx = BlendSpaceContext::new(&space, skeleton, clips.iter().map(|c| c.track_count()).max().unwrap());
        let mut out = skeleton.rest_pose().to_vec();
        let mut frame = 0u32;
        group.bench_function(BenchmarkId::from_parameter(name), |b| {
            b.iter(|| {
                frame += 1;
                let a = frame as f32 * 0.01;
                let parameter = [0.4 * a.cos(), 0.4 + 0.3 * a.sin()];
                BlendSpaceJob { skeleton: skeleton, clips, space: &space, parameter, ratio: frame as f32 / 60.0, context: &mut ctx, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
}

fn matrices(c: &mut Criterion) {
    let mut group = c.benchmark_group("local_to_model");
    for rig in rigs() {
        group.throughput(Throughput::Elements(rig.skeleton.joint_count() as u64));
        let pose = sample_pose(&rig, rig.frame_clips().0, 0.3);
        let mut model = vec![Mat4::IDENTITY; rig.skeleton.joint_count()];
        group.bench_function(BenchmarkId::from_parameter(&rig.name), |b| {
            b.iter(|| {
                LocalToModelJob { skeleton: &rig.skeleton, input: &pose, output: &mut model }.run().unwrap();
                black_box(&model);
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("skinning_matrices");
    for rig in rigs() {
        group.throughput(Throughput::Elements(rig.skeleton.joint_count() as u64));
        let model = vec![Mat4::from_rotation_x(0.3); rig.skeleton.joint_count()];
        let mut out = vec![Mat4::IDENTITY; rig.skeleton.joint_count()];
        group.bench_function(BenchmarkId::from_parameter(&rig.name), |b| {
            b.iter(|| {
                SkinningMatricesJob { skeleton: &rig.skeleton, local_to_model: &model, output: &mut out }.run().unwrap();
                black_box(&out);
            })
        });
    }
    group.finish();
    let mut group = c.benchmark_group("cpu_skinning");
    for rig in rigs() {
        let Some(mesh) = &rig.mesh else { continue };
        group.throughput(Throughput::Elements(mesh.vertex_count() as u64));
        let mut model = vec![Mat4::IDENTITY; rig.skeleton.joint_count()];
        LocalToModelJob { skeleton: &rig.skeleton, input: &sample_pose(&rig, rig.frame_clips().0, 0.3), output: &mut model }.run().unwrap();
        let mut skin = model.clone();
        SkinningMatricesJob { skeleton: &rig.skeleton, local_to_model: &model, output: &mut skin }.run().unwrap();
        let mut positions = mesh.positions().to_vec();
        let mut normals = mesh.normals().map(|n| n.to_vec());
        group.bench_function(BenchmarkId::from_parameter(&rig.name), |b| {
            b.iter(|| {
                CpuSkinningJob { skinning_matrices: &skin, mesh, out_positions: &mut positions, out_normals: normals.as_deref_mut() }.run().unwrap();
                black_box(&positions);
            })
        });
    }
    group.finish();
}

/// A whole character frame, as ozz's benchmarks count it: sample two clips,
/// blend them, local-to-model, skinning matrices (through
/// `CharacterRuntime::run_frame`, see `support::Character`).
fn character_frame(c: &mut Criterion) {
    let mut group = c.benchmark_group("character_frame");
    for rig in rigs() {
        let n = rig.skeleton.joint_count();
        group.throughput(Throughput::Elements(n as u64));
        let mut character = support::Character::new(&rig);
        group.bench_function(BenchmarkId::from_parameter(&rig.name), |b| {
            b.iter(|| {
                character.frame(1.0 / 60.0);
                black_box(character.skinning());
            })
        });
    }
    group.finish();
}

/// One state-machine frame (update: transitions + playback; evaluate: poses,
/// cross-fades, layers) on the demo character, for 1 and 1,000 instances,
/// from exact clips and (`*_compressed`) from their compressed forms;
/// throughput is per character.
fn state_machine(c: &mut Criterion) {
    use tromotion_core::state_machine::*;
    let rig = demo();
    let (skeleton, clips) = (&rig.skeleton, &rig.clips);
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/bench.sm.ron")).unwrap(); // the demo machine, cross-fades only (comparable across rounds and with Bevy)
    let exact = StateMachine::from_ron(&text, "bench.sm.ron", skeleton, clips).unwrap();
    // The same machine on compressed clips (the plugin's default), same instances, same run.
    let mut compressed = exact.clone();
    compressed.compress_clips(skeleton, &CompressionSettings::default()).unwrap();
    let speed = exact.variable_id("speed").unwrap();
    let waving = exact.variable_id("waving").unwrap();
    let mut group = c.benchmark_group("state_machine");
    for (count, machine, suffix) in [(1usize, &exact, ""), (1000, &exact, ""), (1, &compressed, "_compressed"), (1000, &compressed, "_compressed")] {
        let mut instances: Vec<_> = (0..count)
            .map(|i| {
                let mut inst = StateMachineInstance::new(&machine);
                inst.set_by_id(speed, Value::Float((i % 7) as f32 * 0.5)).unwrap();
                inst.set_by_id(waving, Value::Bool(i % 3 == 0)).unwrap();
                (inst, StateMachineContext::new(&machine, skeleton), skeleton.rest_pose().to_vec())
            })
            .collect();
        let mut events = EventBuffer::with_capacity(64);
        group.throughput(Throughput::Elements(count as u64));
        group.bench_function(BenchmarkId::new(format!("update{suffix}"), count), |b| {
            b.iter(|| {
                for (inst, _, _) in instances.iter_mut() {
                    events.clear();
                    black_box(inst.update(&machine, skeleton, 1.0 / 60.0, &mut events));
                }
            })
        });
        group.bench_function(BenchmarkId::new(format!("update_evaluate{suffix}"), count), |b| {
            b.iter(|| {
                for (inst, ctx, pose) in instances.iter_mut() {
                    events.clear();
                    inst.update(&machine, skeleton, 1.0 / 60.0, &mut events);
                    inst.evaluate(&machine, skeleton, ctx, pose).unwrap();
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
    targets = sampling, frame_jobs, blending, layers, blend_space_2d, matrices, character_frame, state_machine
}
criterion_main!(benches);

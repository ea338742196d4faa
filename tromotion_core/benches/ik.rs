//! IK job benchmarks, reported per chain (criterion's throughput is in
//! chains/s: ns/chain = 1e9 / throughput, or simply the time per iteration).
//!
//! `cargo bench -p tromotion_core --bench ik`. On the demo character:
//! - `ik_two_bone/job`: `TwoBoneIkJob` on the left leg (thigh, shin, foot);
//!   `ik_two_bone/job_apply`: the job plus `apply_two_bone` (corrections
//!   multiplied in, the thigh's subtree of model matrices recomputed).
//! - `ik_aim/job`: `AimIkJob` on the head, with an eye offset and a limit.
//! - `ik_aim_chain3/job`: `AimChainJob` over spine, neck and head.
//!
//! Targets cycle through 64 precomputed positions so every iteration solves
//! a different problem.

mod support;

use criterion::{black_box, criterion_group, criterion_main, Criterion, Throughput};
use support::{demo, Rig};
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::*;

/// A tiny deterministic generator.
struct Lcg(u64);
impl Lcg {
    fn next_signed(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 23) as f32 - 1.0
    }
    fn around(&mut self, centre: Vec3, radius: f32) -> Vec3 {
        centre + Vec3::new(self.next_signed(), self.next_signed(), self.next_signed()) * radius
    }
}

fn joint(rig: &Rig, name: &str) -> usize {
    rig.skeleton.joint_index(name).unwrap_or_else(|| panic!("the demo character has no joint '{name}'"))
}

fn rest_model(rig: &Rig) -> Vec<Mat4> {
    let mut model = vec![Mat4::IDENTITY; rig.skeleton.joint_count()];
    LocalToModelJob { skeleton: &rig.skeleton, input: rig.skeleton.rest_pose(), output: &mut model }.run().unwrap();
    model
}

fn two_bone(c: &mut Criterion) {
    let rig = demo();
    let j = [joint(&rig, "thigh.L"), joint(&rig, "shin.L"), joint(&rig, "foot.L")];
    let mut pose = rig.skeleton.rest_pose().to_vec();
    let mut model = rest_model(&rig);
    let pole = Vec3::Z;
    let mid_axis = hinge_axis_from_pose::<GlamBackend>(&model[j[0]], &model[j[1]], &model[j[2]], pole);
    let mut rng = Lcg(1);
    let foot = model[j[2]].w_axis.truncate();
    let targets: Vec<Vec3> = (0..64).map(|_| rng.around(foot + Vec3::Y * 0.15, 0.3)).collect();
    let (mut start, mut mid, mut reached) = (Quat::IDENTITY, Quat::IDENTITY, false);

    let mut group = c.benchmark_group("ik_two_bone");
    group.throughput(Throughput::Elements(1));
    let mut i = 0usize;
    group.bench_function("job", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            TwoBoneIkJob::<GlamBackend> {
                start_joint: &model[j[0]], mid_joint: &model[j[1]], end_joint: &model[j[2]],
                target: black_box(targets[i % 64]), pole_vector: pole, mid_axis, twist_angle: 0.0, soften: 0.97, weight: 1.0,
                start_correction: &mut start, mid_correction: &mut mid, reached: &mut reached,
            }
            .run()
            .unwrap();
            black_box((start, mid, reached));
        })
    });
    group.bench_function("job_apply", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            TwoBoneIkJob::<GlamBackend> {
                start_joint: &model[j[0]], mid_joint: &model[j[1]], end_joint: &model[j[2]],
                target: black_box(targets[i % 64]), pole_vector: pole, mid_axis, twist_angle: 0.0, soften: 0.97, weight: 1.0,
                start_correction: &mut start, mid_correction: &mut mid, reached: &mut reached,
            }
            .run()
            .unwrap();
            apply_two_bone(&rig.skeleton, &mut pose, &mut model, j, start, mid).unwrap();
            black_box(&model);
        })
    });
    group.finish();
}

fn aim(c: &mut Criterion) {
    let rig = demo();
    let model = rest_model(&rig);
    let head = joint(&rig, "head");
    let mut rng = Lcg(2);
    let eyes = model[head].w_axis.truncate();
    let targets: Vec<Vec3> = (0..64).map(|_| rng.around(eyes + Vec3::Z * 2.0, 1.5)).collect();
    let (mut correction, mut reached) = (Quat::IDENTITY, false);
    let mut group = c.benchmark_group("ik_aim");
    group.throughput(Throughput::Elements(1));
    let mut i = 0usize;
    group.bench_function("job", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            AimIkJob::<GlamBackend> {
                joint: &model[head], target: black_box(targets[i % 64]), forward: Vec3::Z, up: Vec3::Y, pole_vector: Vec3::Y,
                offset: Vec3::new(0.0, 0.08, 0.1), twist_angle: 0.0, weight: 1.0, max_angle: 1.2,
                correction: &mut correction, reached: &mut reached,
            }
            .run()
            .unwrap();
            black_box((correction, reached));
        })
    });
    group.finish();
}

fn aim_chain3(c: &mut Criterion) {
    let rig = demo();
    let model = rest_model(&rig);
    let chain = [joint(&rig, "spine"), joint(&rig, "neck"), joint(&rig, "head")];
    let joints = chain.map(|j| model[j]);
    let mut rng = Lcg(3);
    let eyes = model[chain[2]].w_axis.truncate();
    let targets: Vec<Vec3> = (0..64).map(|_| rng.around(eyes + Vec3::Z * 2.0, 1.5)).collect();
    let (mut corrections, mut reached) = ([Quat::IDENTITY; 3], false);
    let mut group = c.benchmark_group("ik_aim_chain3");
    group.throughput(Throughput::Elements(1));
    let mut i = 0usize;
    group.bench_function("job", |b| {
        b.iter(|| {
            i = i.wrapping_add(1);
            AimChainJob::<GlamBackend> {
                joints: &joints, joint_weights: &[0.2, 0.3, 0.5], max_angles: &[0.5, 0.6, 0.8],
                target: black_box(targets[i % 64]), forward: Vec3::Z, up: Vec3::Y, pole_vector: Vec3::Y,
                offset: Vec3::new(0.0, 0.08, 0.1), twist_angle: 0.0, weight: 1.0,
                corrections: &mut corrections, reached: &mut reached,
            }
            .run()
            .unwrap();
            black_box((corrections, reached));
        })
    });
    group.finish();
}

criterion_group!(benches, two_bone, aim, aim_chain3);
criterion_main!(benches);

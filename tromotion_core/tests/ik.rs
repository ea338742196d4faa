//! Inverse kinematics: two-bone reach, bone lengths and bend side over random
//! targets and poles, full extension towards unreachable targets, continuity
//! across the reach limit, a 100,000-case degenerate sweep without NaN,
//! weights, aim (forward, limits, up, offset), the aim chain, validation and
//! no allocation. `cargo test -p tromotion_core --release --test ik -- --nocapture`
//! prints the measured worst errors.

use std::alloc::{GlobalAlloc, Layout, System};
use std::f32::consts::PI;
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::*;

// ------------------------------------------------------------------ helpers

/// Deterministic xorshift generator (no rand crate).
struct Rng(u64);
impl Rng {
    fn f(&mut self) -> f32 {
        self.0 ^= self.0 << 13;
        self.0 ^= self.0 >> 7;
        self.0 ^= self.0 << 17;
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn range(&mut self, a: f32, b: f32) -> f32 {
        a + (b - a) * self.f()
    }
    fn unit(&mut self) -> Vec3 {
        let v = Vec3::new(self.range(-1.0, 1.0), self.range(-1.0, 1.0), self.range(-1.0, 1.0));
        if v.length_squared() > 0.01 && v.length_squared() <= 1.0 { v.normalize() } else { self.unit() }
    }
    fn quat(&mut self) -> Quat {
        Quat::from_axis_angle(self.unit(), self.range(-PI, PI))
    }
}

fn t(p: [f32; 3]) -> JointTransform {
    JointTransform::from_arrays(p, [0.0, 0.0, 0.0, 1.0], [1.0; 3])
}

/// The test leg under an optional parent: hip at the origin (of the parent),
/// knee at (0, -0.45, 0.02), ankle at (0, -0.9, 0), toe in front of the ankle.
/// Returns the skeleton and the [hip, knee, ankle] indices.
fn leg(parent: Option<JointTransform>) -> (Skeleton, [usize; 3]) {
    let mut raw = RawSkeleton::new();
    let root = parent.map(|p| raw.add_joint("root", None, p));
    let hip = raw.add_joint("hip", root, t([0.0; 3]));
    raw.add_joint("other", root, t([0.3, 0.0, 0.0])); // a sibling, interleaved
    let knee = raw.add_joint("knee", Some(hip), t([0.0, -0.45, 0.02]));
    let ankle = raw.add_joint("ankle", Some(knee), t([0.0, -0.45, -0.02]));
    raw.add_joint("toe", Some(ankle), t([0.0, -0.05, 0.12]));
    (raw.build().unwrap(), [hip, knee, ankle])
}

fn model_of(skeleton: &Skeleton, pose: &[JointTransform]) -> Vec<Mat4> {
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: pose, output: &mut model }.run().unwrap();
    model
}

fn pos(m: &Mat4) -> Vec3 {
    m.w_axis.truncate()
}
/// Angle between two vectors, accurate near 0.
fn angle_between(a: Vec3, b: Vec3) -> f32 {
    a.cross(b).length().atan2(a.dot(b))
}
/// Angle between two rotations.
fn rotation_change(a: Quat, b: Quat) -> f32 {
    2.0 * (a.conjugate() * b).xyz().length().atan2((a.conjugate() * b).w.abs())
}
fn unit_quat(q: Quat) -> bool {
    q.is_finite() && (q.length() - 1.0).abs() < 1e-5
}

struct TwoBone { start: Quat, mid: Quat, reached: bool }

#[allow(clippy::too_many_arguments)]
fn two_bone(model: &[Mat4], j: [usize; 3], target: Vec3, pole: Vec3, mid_axis: Vec3, soften: f32, weight: f32, twist_angle: f32) -> Result<TwoBone, IkError> {
    let mut out = TwoBone { start: Quat::NAN, mid: Quat::NAN, reached: false };
    let (start_joint, mid_joint, end_joint) = (&model[j[0]], &model[j[1]], &model[j[2]]);
    TwoBoneIkJob::<GlamBackend> { start_joint, mid_joint, end_joint, target, pole_vector: pole, mid_axis, twist_angle, soften, weight, start_correction: &mut out.start, mid_correction: &mut out.mid, reached: &mut out.reached }
    .run()?;
    Ok(out)
}

/// The leg without a parent, its rest model matrices and knee hinge axis.
fn rest_leg() -> (Skeleton, [usize; 3], Vec<Mat4>, Vec3) {
    let (skeleton, j) = leg(None);
    let rest = model_of(&skeleton, skeleton.rest_pose());
    let axis = hinge_axis_from_pose::<GlamBackend>(&rest[j[0]], &rest[j[1]], &rest[j[2]], Vec3::Z);
    (skeleton, j, rest, axis)
}

/// A leg pose: random hip rotation, knee bent about its hinge by `bend`.
fn leg_pose(skeleton: &Skeleton, j: [usize; 3], hip: Quat, bend: f32) -> Vec<JointTransform> {
    let mut pose = skeleton.rest_pose().to_vec();
    pose[j[0]].rotation = hip;
    pose[j[1]].rotation = Quat::from_rotation_x(bend);
    pose
}

// ----------------------------------------------------------------- two-bone

#[test]
fn two_bone_reaches_keeps_lengths_and_bends_towards_the_pole() {
    let mut rng = Rng(0x1234_5678);
    let mut worst = (0.0f32, 0.0f32, 0usize);
    let parents = [None, Some(JointTransform::from_arrays([0.2, 1.0, -0.1], Quat::from_rotation_y(0.7).to_array(), [1.7; 3]))];
    for parent in parents {
        let (skeleton, j) = leg(parent);
        let rest_model = model_of(&skeleton, skeleton.rest_pose());
        let mid_axis = hinge_axis_from_pose::<GlamBackend>(&rest_model[j[0]], &rest_model[j[1]], &rest_model[j[2]], Vec3::Z);
        let hip = pos(&rest_model[j[0]]);
        let (l1, l2) = (pos(&rest_model[j[1]]).distance(hip), pos(&rest_model[j[2]]).distance(pos(&rest_model[j[1]])));
        for case in 0..4000 {
            // Start from the rest pose or from a random animated pose.
            let pose0 = if case % 2 == 0 { skeleton.rest_pose().to_vec() } else { leg_pose(&skeleton, j, rng.quat(), rng.range(-0.3, 2.0)) };
            let model0 = model_of(&skeleton, &pose0);
            let eps = 1e-3 * (l1 + l2);
            let target = hip + rng.unit() * rng.range((l1 - l2).abs() + eps, l1 + l2 - eps);
            let pole = if case % 3 == 0 { Vec3::Z } else { rng.unit() };
            let pole_across = pole - (target - hip).normalize() * pole.dot((target - hip).normalize());
            let ik = two_bone(&model0, j, target, pole, mid_axis, 1.0, 1.0, 0.0).unwrap();
            assert!(ik.reached, "case {case}: reachable target not reached");
            let (mut pose, mut model) = (pose0.clone(), model0.clone());
            apply_two_bone(&skeleton, &mut pose, &mut model, j, ik.start, ik.mid).unwrap();
            assert_eq!(model, model_of(&skeleton, &pose), "subtree update differs from LocalToModelJob");
            let (h, k, a) = (pos(&model[j[0]]), pos(&model[j[1]]), pos(&model[j[2]]));
            let reach = a.distance(target);
            let length = (k.distance(h) - l1).abs().max((a.distance(k) - l2).abs());
            assert!(reach < 1e-4, "case {case}: end effector {reach} from the target");
            assert!(length < 1e-5, "case {case}: bone length changed by {length}");
            // The knee is in the plane of hip, target and pole, on the pole's side.
            if pole_across.length() > 0.05 {
                let line = (target - h).normalize();
                let knee_across = (k - h) - line * (k - h).dot(line);
                assert!(knee_across.dot(pole_across) > 0.0, "case {case}: knee on the wrong side of the pole plane");
                let normal = line.cross(pole_across).normalize();
                assert!(knee_across.dot(normal).abs() < 1e-4, "case {case}: knee {} off the pole plane", knee_across.dot(normal));
            }
            worst = (worst.0.max(reach), worst.1.max(length), worst.2 + 1);
        }
    }
    println!("two-bone: {} reachable targets, worst reach error {:.2e}, worst bone-length error {:.2e}", worst.2, worst.0, worst.1);
}

#[test]
fn two_bone_unreachable_targets_fully_extend_towards_them() {
    let mut rng = Rng(99);
    let (skeleton, j, rest, mid_axis) = rest_leg();
    let chain = pos(&rest[j[1]]).length() + pos(&rest[j[2]]).distance(pos(&rest[j[1]]));
    let mut worst = 0.0f32;
    for case in 0..2000 {
        let pose0 = leg_pose(&skeleton, j, rng.quat(), rng.range(0.0, 2.0));
        let model0 = model_of(&skeleton, &pose0);
        let target = rng.unit() * rng.range(chain * 1.01, chain * 20.0);
        let ik = two_bone(&model0, j, target, rng.unit(), mid_axis, 1.0, 1.0, 0.0).unwrap();
        assert!(!ik.reached);
        let (mut pose, mut model) = (pose0, model0);
        apply_two_bone(&skeleton, &mut pose, &mut model, j, ik.start, ik.mid).unwrap();
        let end = pos(&model[j[2]]);
        let angle = angle_between(end, target);
        assert!(angle < 1e-3, "case {case}: chain points {angle} rad away from the target");
        assert!(end.length() > chain * (1.0 - 1e-6), "case {case}: chain not fully extended ({} of {chain})", end.length());
        worst = worst.max(angle);
    }
    println!("two-bone unreachable: worst direction error {worst:.2e} rad");
}

/// Max per-step changes along a target line crossing the reach limit:
/// (end effector, knee position, start rotation, mid rotation).
fn sweep_across_limit(soften: f32, steps: usize) -> (f32, [f32; 4]) {
    let (skeleton, j, rest, mid_axis) = rest_leg();
    let (from, to) = (Vec3::new(0.1, -0.45, 0.25), Vec3::new(0.3, -1.3, 0.35));
    let h = from.distance(to) / steps as f32;
    let mut previous: Option<(Vec3, Vec3, Quat, Quat)> = None;
    let mut max = [0.0f32; 4];
    for i in 0..=steps {
        let target = from.lerp(to, i as f32 / steps as f32);
        let ik = two_bone(&rest, j, target, Vec3::new(0.0, 0.0, 1.0), mid_axis, soften, 1.0, 0.0).unwrap();
        let (mut pose, mut model) = (skeleton.rest_pose().to_vec(), rest.clone());
        apply_two_bone(&skeleton, &mut pose, &mut model, j, ik.start, ik.mid).unwrap();
        let now = (pos(&model[j[2]]), pos(&model[j[1]]), pose[j[0]].rotation, pose[j[1]].rotation);
        if let Some(p) = previous {
            let d = [p.0.distance(now.0), p.1.distance(now.1), rotation_change(p.2, now.2), rotation_change(p.3, now.3)];
            max = std::array::from_fn(|k| max[k].max(d[k]));
        }
        previous = Some(now);
    }
    (h, max)
}

#[test]
fn two_bone_is_continuous_across_the_reach_limit() {
    // Softened: every output changes by at most a small multiple of the target step.
    let (h, [end, knee, start_rot, mid_rot]) = sweep_across_limit(0.8, 1000);
    println!("soften 0.8, step {h:.2e}: max step end {:.2}h, knee {:.2}h, start rotation {:.2}h rad/m, mid rotation {:.2}h rad/m", end / h, knee / h, start_rot / h, mid_rot / h);
    assert!(end <= 1.01 * h, "end effector jumped {end} for a target step {h}");
    assert!(knee <= 3.0 * h, "knee jumped {knee}");
    assert!(start_rot <= 6.0 * h && mid_rot <= 6.0 * h, "rotations jumped {start_rot} / {mid_rot} rad");

    // Not softened: the end effector still moves at most as fast as the target.
    // The knee angle follows acos, whose slope is infinite at full extension,
    // so rotations change by O(sqrt(step)) there: continuous (halving the step
    // halves... the square root of it) but not Lipschitz. Check both.
    let (h1, [end1, knee1, start1, mid1]) = sweep_across_limit(1.0, 1000);
    let (h4, [end4, knee4, start4, mid4]) = sweep_across_limit(1.0, 4000);
    println!("soften 1, step {h1:.2e}: max step end {:.2}h, knee {:.2}h, start rotation {start1:.2e} rad, mid rotation {mid1:.2e} rad; 4x finer: knee {:.2e}, mid {mid4:.2e}", end1 / h1, knee1 / h1, knee4);
    assert!(end1 <= 1.01 * h1 && end4 <= 1.01 * h4, "end effector jumped {end1} / {end4}");
    for (coarse, fine, step) in [(knee1, knee4, h1), (start1, start4, h1), (mid1, mid4, h1)] {
        assert!(fine < 0.6 * coarse, "no convergence under refinement ({coarse} -> {fine}): a jump");
        assert!(coarse <= 4.0 * step.sqrt(), "step change {coarse} above 4 sqrt(step)");
    }
}

#[test]
fn two_bone_never_produces_nan() {
    let mut rng = Rng(0xdead_beef);
    let (_, _, _, derived) = rest_leg();
    let mut counts = [0usize; 2];
    for case in 0..100_000 {
        // The chain: animated, straight, zero-length bones, collapsed, scaled or singular.
        let hip_m = Mat4::from_scale_rotation_translation(Vec3::splat(1.0), rng.quat(), rng.unit() * rng.range(0.0, 2.0));
        let (upper, lower) = match case % 8 {
            0 => (Vec3::new(0.0, -0.45, 0.0), Vec3::new(0.0, -0.45, 0.0)), // straight
            1 => (Vec3::ZERO, Vec3::new(0.0, -0.45, 0.0)),                   // zero upper bone
            2 => (Vec3::new(0.0, -0.45, 0.0), Vec3::ZERO),                   // zero lower bone
            3 => (Vec3::ZERO, Vec3::ZERO),                                   // collapsed
            _ => (rng.unit() * rng.range(0.0, 0.6), rng.unit() * rng.range(0.0, 0.6)),
        };
        let scale = [0.0, 1e-3, 1e3, 1.0, 1.0, 1.0, 1.0][case % 7]; // 0: singular (a hidden, zero-scaled limb)
        let hip_m = hip_m * Mat4::from_scale(Vec3::splat(scale));
        let knee_m = hip_m * Mat4::from_rotation_translation(rng.quat(), upper);
        let ankle_m = knee_m * Mat4::from_translation(lower);
        let model = [hip_m, knee_m, ankle_m];
        let (h, k, a) = (pos(&hip_m), pos(&knee_m), pos(&ankle_m));
        let target = match case % 9 {
            0 => h,
            1 => k,
            2 => h + (k - h) * rng.range(-2.0, 3.0), // on the upper bone's line
            3 => a + (a - k) * rng.range(-2.0, 3.0), // on the lower bone's line
            4 => h + rng.unit() * 1e6,
            5 => h + rng.unit() * 1e-6,
            6 => a,
            _ => h + rng.unit() * rng.range(0.0, 2.0),
        };
        // Poles: zero, along the target line (both ways), tiny, random.
        let pole = [Vec3::ZERO, target - h, h - target, rng.unit() * 1e-20, rng.unit(), rng.unit()][case % 6];
        // Hinge axes: from the rest pose, along a bone (the hinge cannot bend it), unnormalised, random.
        let mid_axis = [derived, upper.normalize_or(Vec3::X), rng.unit() * rng.range(1e-3, 1e3), rng.unit(), rng.unit()][case % 5];
        let weight = [0.0, 1.0, rng.f()][case % 3];
        let soften = [0.0, 1.0, rng.f()][(case / 3) % 3];
        let twist = if case % 4 == 0 { 0.0 } else { rng.range(-PI, PI) };
        let ik = two_bone(&model, [0, 1, 2], target, pole, mid_axis, soften, weight, twist).unwrap();
        assert!(unit_quat(ik.start) && unit_quat(ik.mid), "case {case}: {:?} {:?} (target {target}, pole {pole}, axis {mid_axis})", ik.start, ik.mid);
        assert!(ik.start.w >= 0.0 && ik.mid.w >= 0.0);
        counts[ik.reached as usize] += 1;
    }
    println!("two-bone sweep: 100000 cases, {} reached, {} not", counts[1], counts[0]);
}

#[test]
fn two_bone_weight_scales_the_correction() {
    let (_, j, rest, axis) = rest_leg();
    let target = Vec3::new(0.2, -0.6, 0.3);
    let zero = two_bone(&rest, j, target, Vec3::Z, axis, 1.0, 0.0, 0.0).unwrap();
    assert_eq!((zero.start, zero.mid, zero.reached), (Quat::IDENTITY, Quat::IDENTITY, false));
    let full = two_bone(&rest, j, target, Vec3::Z, axis, 1.0, 1.0, 0.0).unwrap();
    let half = two_bone(&rest, j, target, Vec3::Z, axis, 1.0, 0.5, 0.0).unwrap();
    for (h, f) in [(half.start, full.start), (half.mid, full.mid)] {
        let (ah, af) = (rotation_change(Quat::IDENTITY, h), rotation_change(Quat::IDENTITY, f));
        assert!(af > 0.1 && (ah - 0.5 * af).abs() < 1e-4, "half weight angle {ah}, full {af}");
        assert!(h.xyz().normalize().dot(f.xyz().normalize()) > 0.9999, "same axis");
    }
}

#[test]
fn two_bone_twist_turns_the_bend_plane_about_the_target_line() {
    let (skeleton, j, rest, axis) = rest_leg();
    let target = Vec3::new(0.0, -0.7, 0.0);
    let knee = |twist: f32| {
        let ik = two_bone(&rest, j, target, Vec3::Z, axis, 1.0, 1.0, twist).unwrap();
        let (mut pose, mut model) = (skeleton.rest_pose().to_vec(), rest.clone());
        apply_two_bone(&skeleton, &mut pose, &mut model, j, ik.start, ik.mid).unwrap();
        assert!(pos(&model[j[2]]).distance(target) < 1e-4);
        pos(&model[j[1]]) - target.normalize() * pos(&model[j[1]]).dot(target.normalize())
    };
    let (k0, k1) = (knee(0.0), knee(0.5));
    assert!(k0.normalize().dot(Vec3::Z) > 0.9999);
    assert!((angle_between(k0, k1) - 0.5).abs() < 1e-4, "twist moved the knee by {}", angle_between(k0, k1));
}

#[test]
fn two_bone_matches_on_the_nalgebra_backend() {
    use tromotion_core::NalgebraBackend as N;
    type V = <N as MathBackend>::Vec3;
    let mut rng = Rng(5);
    for _ in 0..200 {
        let m: [Mat4; 3] = [Mat4::from_rotation_translation(rng.quat(), rng.unit()), Mat4::IDENTITY, Mat4::IDENTITY];
        let m = [m[0], m[0] * Mat4::from_rotation_translation(rng.quat(), rng.unit() * 0.4), Mat4::IDENTITY];
        let m = [m[0], m[1], m[1] * Mat4::from_translation(rng.unit() * 0.5)];
        let (target, pole, axis) = (rng.unit(), rng.unit(), rng.unit());
        let g = two_bone(&m, [0, 1, 2], target, pole, axis, 0.9, 0.8, 0.3).unwrap();
        let nm = m.map(|x| <N as MathBackend>::mat4_from_cols_array(&x.to_cols_array()));
        let v = |x: Vec3| V::new(x.x, x.y, x.z);
        let (mut s, mut md, mut r) = (N::quat_identity(), N::quat_identity(), false);
        TwoBoneIkJob::<N> { start_joint: &nm[0], mid_joint: &nm[1], end_joint: &nm[2], target: v(target), pole_vector: v(pole), mid_axis: v(axis), twist_angle: 0.3, soften: 0.9, weight: 0.8, start_correction: &mut s, mid_correction: &mut md, reached: &mut r }.run().unwrap();
        for (a, b) in [(g.start, N::quat_to_array(s)), (g.mid, N::quat_to_array(md))] {
            assert!(rotation_change(a, Quat::from_array(b)) < 1e-4, "{a:?} vs {b:?}");
        }
        assert_eq!(g.reached, r);
    }
}

// ---------------------------------------------------------------------- aim

#[allow(clippy::too_many_arguments)]
fn aim(joint: &Mat4, target: Vec3, forward: Vec3, up: Vec3, pole: Vec3, offset: Vec3, twist_angle: f32, weight: f32, max_angle: f32) -> Result<(Quat, bool), IkError> {
    let (mut correction, mut reached) = (Quat::NAN, false);
    AimIkJob::<GlamBackend> { joint, target, forward, up, pole_vector: pole, offset, twist_angle, weight, max_angle, correction: &mut correction, reached: &mut reached }.run()?;
    Ok((correction, reached))
}

/// A random joint matrix, forward axis and an up axis perpendicular to it.
fn random_aim_setup(rng: &mut Rng) -> (Mat4, Vec3, Vec3) {
    let joint = Mat4::from_scale_rotation_translation(Vec3::splat(rng.range(0.5, 2.0)), rng.quat(), rng.unit() * rng.range(0.0, 3.0));
    let forward = rng.unit();
    (joint, forward, forward.cross(rng.unit()).normalize())
}

#[test]
fn aim_points_forward_at_the_target_with_up_towards_the_pole() {
    let mut rng = Rng(42);
    let (mut worst_aim, mut worst_line) = (0.0f32, 0.0f32);
    for case in 0..5000 {
        let (joint, forward, up) = random_aim_setup(&mut rng);
        let pole = rng.unit();
        let target = pos(&joint) + rng.unit() * rng.range(0.1, 10.0);
        let (q, reached) = aim(&joint, target, forward, up, pole, Vec3::ZERO, 0.0, 1.0, PI).unwrap();
        assert!(reached && unit_quat(q));
        let corrected = joint * Mat4::from_quat(q);
        let (f, u) = (corrected.transform_vector3(forward), corrected.transform_vector3(up).normalize());
        let to_target = (target - pos(&joint)).normalize();
        let error = angle_between(f, to_target);
        assert!(error < 1e-4, "case {case}: forward {error} rad off the target");
        worst_aim = worst_aim.max(error);
        let pole_across = pole - to_target * pole.dot(to_target);
        if pole_across.length() > 0.05 {
            assert!(u.dot(pole_across) > 0.0, "case {case}: up turned away from the pole");
            assert!(u.dot(to_target.cross(pole_across).normalize()).abs() < 1e-4, "case {case}: up off the pole plane");
        }
        // With an offset (eyes), the line from the offset point along forward hits the target.
        let offset = rng.unit() * rng.range(0.0, 0.3);
        let (q, reached) = aim(&joint, target, forward, up, pole, offset, 0.0, 1.0, PI).unwrap();
        let far_enough = (target - pos(&joint)).length() > joint.transform_vector3(offset).length();
        assert_eq!(reached, far_enough);
        if far_enough {
            let corrected = joint * Mat4::from_quat(q);
            let (eye, f) = (corrected.transform_point3(offset), corrected.transform_vector3(forward).normalize());
            let miss = (target - eye).cross(f).length();
            assert!(miss < 1e-4 * (1.0 + (target - eye).length()) && (target - eye).dot(f) > 0.0, "case {case}: aim line misses by {miss}");
            worst_line = worst_line.max(miss);
        }
    }
    println!("aim: worst forward error {worst_aim:.2e} rad, worst offset line miss {worst_line:.2e}");
}

#[test]
fn aim_angle_limit_weight_and_twist() {
    let mut rng = Rng(7);
    for case in 0..3000 {
        let (joint, forward, up) = random_aim_setup(&mut rng);
        let (pole, target) = (rng.unit(), pos(&joint) + rng.unit() * rng.range(0.5, 5.0));
        let max_angle = rng.range(0.05, PI);
        let (full, _) = aim(&joint, target, forward, up, pole, Vec3::ZERO, 0.0, 1.0, PI).unwrap();
        let (limited, reached) = aim(&joint, target, forward, up, pole, Vec3::ZERO, 0.0, 1.0, max_angle).unwrap();
        let (a_full, a_lim) = (rotation_change(Quat::IDENTITY, full), rotation_change(Quat::IDENTITY, limited));
        assert!(a_lim <= max_angle + 1e-5, "case {case}: {a_lim} > limit {max_angle}");
        if a_full > max_angle + 1e-5 {
            assert!(!reached && (a_lim - max_angle).abs() < 1e-4);
            assert!(limited.xyz().normalize().dot(full.xyz().normalize()) > 0.9999, "limit changed the axis");
        } else if a_full < max_angle - 1e-5 {
            assert!(reached && rotation_change(full, limited) < 1e-5);
        }
        let (zero, reached) = aim(&joint, target, forward, up, pole, Vec3::ZERO, 0.0, 0.0, PI).unwrap();
        assert_eq!((zero, reached), (Quat::IDENTITY, false));
        let (half, _) = aim(&joint, target, forward, up, pole, Vec3::ZERO, 0.0, 0.5, PI).unwrap();
        assert!((rotation_change(Quat::IDENTITY, half) - 0.5 * a_full).abs() < 1e-4);
    }
    // Twist turns up about the aim direction by the twist angle.
    let joint = Mat4::IDENTITY;
    let target = Vec3::new(1.0, 0.5, 2.0);
    let up_of = |twist: f32| Mat4::from_quat(aim(&joint, target, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, twist, 1.0, PI).unwrap().0).transform_vector3(Vec3::Y);
    assert!((angle_between(up_of(0.0), up_of(0.4)) - 0.4).abs() < 1e-4);
}

#[test]
fn aim_degenerate_cases_are_finite() {
    let mut rng = Rng(3);
    let joint = Mat4::from_rotation_translation(Quat::from_rotation_y(0.3), Vec3::new(0.0, 1.6, 0.0));
    let p = pos(&joint);
    // Target on the joint, or closer than the aiming point: identity.
    assert_eq!(aim(&joint, p, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 1.0, PI).unwrap(), (Quat::IDENTITY, false));
    assert_eq!(aim(&joint, p + Vec3::X * 0.05, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::new(0.0, 0.1, 0.1), 0.0, 1.0, PI).unwrap(), (Quat::IDENTITY, false));
    for case in 0..20_000 {
        let forward = rng.unit();
        let target = match case % 5 {
            0 => p + rng.unit() * 1e6,
            1 => p + rng.unit() * 1e-6,
            2 => p + joint.transform_vector3(forward) * rng.range(0.1, 5.0), // already aimed
            3 => p - joint.transform_vector3(forward) * rng.range(0.1, 5.0), // behind: half a turn
            _ => p + rng.unit() * rng.range(0.0, 3.0),
        };
        let pole = [Vec3::ZERO, target - p, rng.unit(), rng.unit()][case % 4]; // 1: forward ends along the pole
        let up = if case % 3 == 0 { forward } else { rng.unit() };
        let offset = if case % 2 == 0 { Vec3::ZERO } else { rng.unit() * rng.range(0.0, 0.5) };
        let (q, reached) = aim(&joint, target, forward, up, pole, offset, rng.range(-1.0, 1.0), rng.f(), rng.range(0.0, 4.0)).unwrap();
        assert!(unit_quat(q), "case {case}: {q:?}");
        if reached && offset == Vec3::ZERO && case % 5 != 1 {
            let (q, _) = aim(&joint, target, forward, up, pole, offset, 0.0, 1.0, PI).unwrap();
            let f = (joint * Mat4::from_quat(q)).transform_vector3(forward);
            assert!(angle_between(f, target - p) < 1e-3, "case {case}: degenerate pole/up broke the aim");
        }
    }
}

// ---------------------------------------------------------------- aim chain

/// spine -> chest -> neck -> head, all facing +Z with +Y up; the chain is
/// [spine, neck, head] (chest is skipped, so the chain is not adjacent).
fn spine() -> (Skeleton, [usize; 3]) {
    let mut raw = RawSkeleton::new();
    let s = raw.add_joint("spine", None, t([0.0, 1.0, 0.0]));
    let c = raw.add_joint("chest", Some(s), t([0.0, 0.3, 0.0]));
    let n = raw.add_joint("neck", Some(c), t([0.0, 0.25, 0.0]));
    let h = raw.add_joint("head", Some(n), t([0.0, 0.1, 0.0]));
    (raw.build().unwrap(), [s, n, h])
}

fn aim_chain(model: &[Mat4], chain: [usize; 3], weights: &[f32], limits: &[f32], target: Vec3, offset: Vec3, weight: f32) -> Result<([Quat; 3], bool), IkError> {
    let joints = chain.map(|j| model[j]);
    let (mut corrections, mut reached) = ([Quat::NAN; 3], false);
    AimChainJob::<GlamBackend> { joints: &joints, joint_weights: weights, max_angles: limits, target, forward: Vec3::Z, up: Vec3::Y, pole_vector: Vec3::Y, offset, twist_angle: 0.0, weight, corrections: &mut corrections, reached: &mut reached }.run()?;
    Ok((corrections, reached))
}

#[test]
fn aim_chain_points_the_last_joint_at_the_target() {
    let mut rng = Rng(11);
    let (skeleton, chain) = spine();
    let mut worst = 0.0f32;
    for case in 0..2000 {
        let mut pose = skeleton.rest_pose().to_vec();
        for joint in &mut pose {
            joint.rotation = Quat::from_axis_angle(rng.unit(), rng.range(0.0, 0.3));
        }
        let model = model_of(&skeleton, &pose);
        let target = Vec3::new(rng.range(-3.0, 3.0), rng.range(0.0, 3.0), rng.range(0.5, 5.0));
        let offset = if case % 2 == 0 { Vec3::ZERO } else { Vec3::new(0.0, 0.08, 0.1) };
        let (corrections, reached) = aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[], target, offset, 1.0).unwrap();
        assert!(reached);
        for (i, &j) in chain.iter().enumerate() {
            assert!(unit_quat(corrections[i]));
            apply_correction(&mut pose, j, corrections[i]);
        }
        let head = model_of(&skeleton, &pose)[chain[2]];
        let (eye, f) = (head.transform_point3(offset), head.transform_vector3(Vec3::Z));
        let error = angle_between(f, target - eye);
        assert!(error < 1e-4, "case {case}: head forward {error} rad off the target");
        worst = worst.max(error);
    }
    println!("aim chain: worst final forward error {worst:.2e} rad");
}

#[test]
fn aim_chain_spreads_the_turn_by_weight_within_limits() {
    let (skeleton, chain) = spine();
    let model = model_of(&skeleton, skeleton.rest_pose());
    let head = pos(&model[chain[2]]);
    let target = head + Vec3::new(1.0f32.sin(), 0.0, 1.0f32.cos()) * 1000.0; // 1 rad of yaw
    let angles = |c: [Quat; 3]| c.map(|q| rotation_change(Quat::IDENTITY, q));
    let near = |a: [f32; 3], b: [f32; 3]| a.iter().zip(b).all(|(x, y)| (x - y).abs() < 2e-3);

    let (c, reached) = aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[], target, Vec3::ZERO, 1.0).unwrap();
    assert!(reached && near(angles(c), [0.2, 0.3, 0.5]), "{:?}", angles(c));
    // Limits that do not bind change nothing: the first joints stay below theirs.
    let (c, reached) = aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[1.0, 1.0, 1.0], target, Vec3::ZERO, 1.0).unwrap();
    assert!(reached && near(angles(c), [0.2, 0.3, 0.5]), "{:?}", angles(c));
    // Relative weights: only ratios matter.
    let (c, _) = aim_chain(&model, chain, &[2.0, 3.0, 5.0], &[], target, Vec3::ZERO, 1.0).unwrap();
    assert!(near(angles(c), [0.2, 0.3, 0.5]));
    // Half the chain weight: half the turn, in the same proportions.
    let (c, reached) = aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[], target, Vec3::ZERO, 0.5).unwrap();
    assert!(reached && near(angles(c), [0.1, 0.15, 0.25]), "{:?}", angles(c));
    // A binding limit on the head: the others keep their shares, the aim falls short.
    let (c, reached) = aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[1.0, 1.0, 0.3], target, Vec3::ZERO, 1.0).unwrap();
    assert!(!reached && near(angles(c), [0.2, 0.3, 0.3]), "{:?}", angles(c));
    // Tight limits everywhere: every joint at its limit.
    let (c, reached) = aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[0.15; 3], target, Vec3::ZERO, 1.0).unwrap();
    assert!(!reached && angles(c).iter().all(|a| (a - 0.15).abs() < 1e-5), "{:?}", angles(c));
    // Weight 0: identity.
    assert_eq!(aim_chain(&model, chain, &[0.2, 0.3, 0.5], &[], target, Vec3::ZERO, 0.0).unwrap(), ([Quat::IDENTITY; 3], false));

    // A one-joint chain is the single-joint aim.
    let (mut q, mut reached) = ([Quat::NAN], false);
    let joints = [model[chain[2]]];
    AimChainJob::<GlamBackend> { joints: &joints, joint_weights: &[1.0], max_angles: &[0.7], target, forward: Vec3::Z, up: Vec3::Y, pole_vector: Vec3::Y, offset: Vec3::ZERO, twist_angle: 0.2, weight: 0.9, corrections: &mut q, reached: &mut reached }.run().unwrap();
    let single = aim(&model[chain[2]], target, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.2, 0.9, 0.7).unwrap();
    assert!(rotation_change(q[0], single.0) < 1e-6 && reached == single.1);
}

// ----------------------------------------------------- validation, settings

#[test]
fn invalid_input_is_refused_with_typed_errors() {
    let (skeleton, j, m, _) = rest_leg();
    let nan = Vec3::new(f32::NAN, 0.0, 0.0);
    let ok = |r: Result<TwoBone, IkError>| r.map(|_| ());
    assert_eq!(ok(two_bone(&m, j, nan, Vec3::Z, Vec3::X, 1.0, 1.0, 0.0)), Err(IkError::NonFinite { what: "target" }));
    assert_eq!(ok(two_bone(&m, j, Vec3::ONE, Vec3::Z, Vec3::X, 1.0, 2.0, 0.0)), Err(IkError::OutOfRange { what: "weight", value: 2.0, min: 0.0, max: 1.0 }));
    assert_eq!(ok(two_bone(&m, j, Vec3::ONE, Vec3::Z, Vec3::X, -1.0, 1.0, 0.0)), Err(IkError::OutOfRange { what: "soften", value: -1.0, min: 0.0, max: 1.0 }));
    assert_eq!(ok(two_bone(&m, j, Vec3::ONE, Vec3::Z, Vec3::X, f32::NAN, 1.0, 0.0)), Err(IkError::NonFinite { what: "soften" }));
    assert_eq!(ok(two_bone(&m, j, Vec3::ONE, Vec3::Z, Vec3::ZERO, 1.0, 1.0, 0.0)), Err(IkError::ZeroAxis { what: "mid_axis" }));
    assert_eq!(ok(two_bone(&m, j, Vec3::ONE, nan, Vec3::X, 1.0, 1.0, 0.0)), Err(IkError::NonFinite { what: "pole_vector" }));
    let mut bad = m.clone();
    bad[j[1]].x_axis.y = f32::INFINITY; // a broken mid joint matrix
    assert_eq!(ok(two_bone(&bad, j, Vec3::ONE, Vec3::Z, Vec3::X, 1.0, 1.0, 0.0)), Err(IkError::NonFinite { what: "mid_joint" }));
    // Errors say how to fix the problem.
    assert!(IkError::OutOfRange { what: "weight", value: 2.0, min: 0.0, max: 1.0 }.to_string().contains("clamp"));

    let e = |r: Result<(Quat, bool), IkError>| r.unwrap_err();
    assert_eq!(e(aim(&m[0], nan, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 1.0, PI)), IkError::NonFinite { what: "target" });
    assert_eq!(e(aim(&m[0], Vec3::ONE, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 2.0, PI)), IkError::OutOfRange { what: "weight", value: 2.0, min: 0.0, max: 1.0 });
    assert!(matches!(e(aim(&m[0], Vec3::ONE, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 1.0, -1.0)), IkError::OutOfRange { what: "max_angle", .. }));
    assert_eq!(e(aim(&m[0], Vec3::ONE, Vec3::ZERO, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 1.0, PI)), IkError::ZeroAxis { what: "forward" });
    assert!(aim(&m[0], Vec3::ONE, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 1.0, f32::INFINITY).is_ok());

    let (spine_skeleton, chain) = spine();
    let sm = model_of(&spine_skeleton, spine_skeleton.rest_pose());
    assert!(matches!(aim_chain(&sm, chain, &[1.0, 1.0], &[], Vec3::Z, Vec3::ZERO, 1.0), Err(IkError::LengthMismatch { what: "aim chain joint_weights", actual: 2, expected: 3 })));
    assert!(matches!(aim_chain(&sm, chain, &[1.0; 3], &[1.0], Vec3::Z, Vec3::ZERO, 1.0), Err(IkError::LengthMismatch { what: "aim chain max_angles", .. })));
    assert!(matches!(aim_chain(&sm, chain, &[1.0, -1.0, 1.0], &[], Vec3::Z, Vec3::ZERO, 1.0), Err(IkError::OutOfRange { .. })));
    assert!(matches!(aim_chain(&sm, chain, &[1.0; 3], &[], nan, Vec3::ZERO, 1.0), Err(IkError::NonFinite { what: "target" })));
    let mut none: [Quat; 0] = [];
    let empty = AimChainJob::<GlamBackend> { joints: &[], joint_weights: &[], max_angles: &[], target: Vec3::Z, forward: Vec3::Z, up: Vec3::Y, pole_vector: Vec3::Y, offset: Vec3::ZERO, twist_angle: 0.0, weight: 1.0, corrections: &mut none, reached: &mut false };
    assert_eq!(empty.run(), Err(IkError::EmptyChain));

    let (mut pose, mut model) = (skeleton.rest_pose().to_vec(), m.clone());
    let id = Quat::IDENTITY;
    assert_eq!(apply_two_bone(&skeleton, &mut pose, &mut model, [j[1], j[0], j[2]], id, id), Err(IkError::NotDescendant { joint: j[0], ancestor: j[1] }));
    assert_eq!(apply_two_bone(&skeleton, &mut pose, &mut model, [j[0], j[1], 99], id, id), Err(IkError::JointOutOfRange { joint: 99, joint_count: 5 }));
    assert!(matches!(apply_two_bone(&skeleton, &mut pose[..2], &mut model, j, id, id), Err(IkError::LengthMismatch { .. })));
    assert!(matches!(update_model_subtree(&skeleton, &pose, &mut model, 7), Err(IkError::JointOutOfRange { .. })));
}

#[test]
fn settings_round_trip_through_ron_with_defaults() {
    let s: TwoBoneIkSettings = ron::from_str("(soften: 0.97)").unwrap();
    assert_eq!(s, TwoBoneIkSettings { soften: 0.97, ..Default::default() });
    let s = TwoBoneIkSettings::<GlamBackend> { soften: 0.9, weight: 0.5, twist_angle: 0.1, mid_axis: Some(Vec3::X) };
    assert_eq!(ron::from_str::<TwoBoneIkSettings>(&ron::to_string(&s).unwrap()).unwrap(), s);
    assert!(s.validate().is_ok() && TwoBoneIkSettings::<GlamBackend> { weight: 2.0, ..s }.validate().is_err());
    let a: AimChainSettings = ron::from_str("(aim: (forward: (0.0, 0.0, 1.0), max_angle: 1.0), joint_weights: [0.2, 0.3, 0.5])").unwrap();
    assert_eq!((a.aim.up, a.aim.weight, a.joint_weights.len()), (Vec3::Y, 1.0, 3));
    assert!(a.validate().is_ok() && AimChainSettings::<GlamBackend>::default().validate() == Err(IkError::EmptyChain));
    assert_eq!(ron::from_str::<AimSettings>(&ron::to_string(&a.aim).unwrap()).unwrap(), a.aim);
}

// ----------------------------------------------------------- no allocation

/// Counts this thread's allocations (tests run on parallel threads).
struct Counting;
thread_local! { static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) }; }
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) { unsafe { System.dealloc(ptr, layout) } }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn ik_jobs_do_not_allocate() {
    let ((skeleton, j, mut model, axis), (spine_skeleton, chain)) = (rest_leg(), spine());
    let (mut pose, spine_model) = (skeleton.rest_pose().to_vec(), model_of(&spine_skeleton, spine_skeleton.rest_pose()));
    let before = ALLOCATIONS.with(|c| c.get());
    for i in 0..100 {
        let target = Vec3::new(0.1, -0.5 - i as f32 * 0.005, 0.2);
        let ik = two_bone(&model, j, target, Vec3::Z, axis, 0.97, 1.0, 0.0).unwrap();
        apply_two_bone(&skeleton, &mut pose, &mut model, j, ik.start, ik.mid).unwrap();
        update_model_subtree(&skeleton, &pose, &mut model, j[1]).unwrap();
        aim(&model[0], target, Vec3::Z, Vec3::Y, Vec3::Y, Vec3::ZERO, 0.0, 1.0, 1.0).unwrap();
        aim_chain(&spine_model, chain, &[0.2, 0.3, 0.5], &[1.0; 3], Vec3::new(1.0, 1.5, 2.0), Vec3::ZERO, 1.0).unwrap();
    }
    assert_eq!(ALLOCATIONS.with(|c| c.get()) - before, 0, "IK allocated");
}

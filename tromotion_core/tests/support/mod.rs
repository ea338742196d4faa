//! Shared helpers for the core's integration tests.
#![allow(dead_code)]

use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::retarget::RetargetMap;
use tromotion_core::*;

/// A chain `root -> j1 -> ... ` of `n` joints, each 1 unit above its parent.
pub fn chain(n: usize) -> Skeleton {
    let mut raw = RawSkeleton::new();
    for i in 0..n {
        let t = if i == 0 { [0.0; 3] } else { [0.0, 1.0, 0.0] };
        raw.add_joint(format!("j{i}"), i.checked_sub(1), JointTransform::from_arrays(t, [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
    }
    raw.build().unwrap()
}

/// A clip rotating every joint of a chain about Z, linear, with `keys` keys over `duration`.
pub fn bend_clip(joints: usize, keys: usize, duration: f32) -> Clip {
    let mut raw = RawClip::new("bend", duration);
    for j in 0..joints {
        let times: Vec<f32> = (0..keys).map(|k| duration * k as f32 / (keys - 1) as f32).collect();
        let values = times.iter().map(|t| Quat::from_rotation_z((t * 3.0 + j as f32).sin() * 0.5)).collect();
        raw.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values });
        let values = times.iter().map(|t| Vec3::new(0.1 * t, 1.0, 0.0)).collect();
        raw.translations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times, values });
    }
    raw.build(joints).unwrap()
}

/// Samples with a fresh context (the ground truth for cursor-cache tests).
pub fn sample_fresh(skeleton: &Skeleton, clip: &Clip, time: f32, loop_mode: LoopMode) -> Vec<JointTransform> {
    let mut out = skeleton.rest_pose().to_vec();
    SamplingJob { skeleton, clip, time_seconds: time, loop_mode, context: &mut SamplingContext::new(0), output: &mut out }.run().unwrap();
    out
}

/// Path of the project's generated demo character.
pub fn demo_character() -> std::path::PathBuf {
    std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.glb")
}

/// Without `../shared`: a printed notice, or under `CI=true` (CI always has
/// `../shared` beside the checkout) a failure, so a broken reference check
/// cannot pass silently.
pub fn missing_shared(what: &str) {
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but {what} is missing: CI must run with ../shared beside the checkout");
    }
    println!("SKIPPED: {what} not found (../shared is optional outside CI)");
}

/// `../shared/assets` when present (prints a notice and returns `None` otherwise).
pub fn shared_assets() -> Option<std::path::PathBuf> {
    let dir = std::env::var_os("TROMOTION_SHARED")
        .map(std::path::PathBuf::from)
        .unwrap_or_else(|| std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared"))
        .join("assets");
    if dir.is_dir() {
        Some(dir)
    } else {
        missing_shared(&dir.display().to_string());
        None
    }
}

/// The demo character's skeleton and clips (Idle, Walk, Run, Jump, Wave).
pub fn demo_rig() -> (Skeleton, Vec<Clip>) {
    let import = gltf::import_file::<GlamBackend>(demo_character(), &gltf::ImportOptions::default()).unwrap();
    (import.skeletons[0].skeleton.clone(), import.clips.into_iter().map(|c| c.clip).collect())
}

/// Angle in radians between two rotations; accurate for tiny angles too
/// (unlike `2·acos(|dot|)`, which cannot resolve below ~1e-3 in f32).
pub fn rotation_angle(a: Quat, b: Quat) -> f32 {
    let b = if a.dot(b) < 0.0 { -b } else { b };
    4.0 * (a - b).length().atan2((a + b).length())
}

/// Asserts two local poses match: translations and scales within `tolerance`,
/// rotations within `tolerance` radians.
pub fn assert_poses_near(actual: &[JointTransform], expected: &[JointTransform], tolerance: f32, what: &str) {
    assert_eq!(actual.len(), expected.len(), "{what}: joint counts differ");
    for (j, (a, e)) in actual.iter().zip(expected).enumerate() {
        let ok = (a.translation - e.translation).abs().max_element() <= tolerance
            && (a.scale - e.scale).abs().max_element() <= tolerance
            && rotation_angle(a.rotation, e.rotation) <= tolerance;
        assert!(ok, "{what}: joint {j}: got {a:?}, expected {e:?}");
    }
}

/// Retargets one pose.
pub fn retarget(map: &RetargetMap, target: &Skeleton, source_pose: &[JointTransform]) -> Vec<JointTransform> {
    let mut out = target.rest_pose().to_vec();
    RetargetJob { map, source_pose, output: &mut out }.run().unwrap();
    out
}

/// Model-space matrices of a pose.
pub fn model(skeleton: &Skeleton, pose: &[JointTransform]) -> Vec<Mat4> {
    let mut out = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: pose, output: &mut out }.run().unwrap();
    out
}

/// Foot contact and rotation metrics of a retargeted walk.
pub struct WalkMetrics {
    pub contacts: usize,
    pub phases: usize,
    pub slide_max: f32,
    pub slide_mean: f32,
    pub ground_speed_mean: f32,
    pub drift_max: f32,
    pub worst_rotation: f32,
    pub target_leg: f32,
}

/// Retargets `clip` of `a` onto `b` at the clip's key times and measures foot
/// sliding and rotations relative to the reference (rest or aligned) pose.
pub fn walk_metrics(a: &Skeleton, clip: &Clip, b: &Skeleton, map: &RetargetMap, feet: [(&str, &str); 2]) -> WalkMetrics {
    let rest_a = model(a, a.rest_pose());
    let rotation = |m: &Mat4| m.to_scale_rotation_translation().1;
    let feet = feet.map(|(s, t)| (a.joint_index(s).unwrap(), b.joint_index(t).unwrap()));
    let hips = a.joint_index("Hips").unwrap();
    let leg_a = rest_a[hips].w_axis.y - rest_a[feet[0].0].w_axis.y;
    // The source's keys (30 per second for RobotExpressive): sampling between
    // them would measure the source's piecewise-linear interpolation instead.
    let raw = clip.to_raw();
    let mut times: Vec<f32> = raw.rotations.iter().flat_map(|t| t.times.iter().copied()).collect();
    times.sort_by(f32::total_cmp);
    times.dedup();
    let mut positions = Vec::new();
    let mut worst_rotation = 0.0f32;
    for &t in &times {
        let source = sample_fresh(a, clip, t, LoopMode::Once);
        let out = retarget(map, b, &source);
        let (ma, mb) = (model(a, &source), model(b, &out));
        for (j, mb_j) in mb.iter().enumerate() {
            if let Some(s) = map.source_joint(j) {
                let delta_a = rotation(&ma[s]) * rotation(&rest_a[s]).inverse();
                let delta_b = rotation(mb_j) * map.reference_rotation(j).unwrap().inverse();
                worst_rotation = worst_rotation.max(rotation_angle(delta_a, delta_b));
            }
        }
        positions.push(feet.map(|(s, t)| (ma[s].w_axis.truncate(), mb[t].w_axis.truncate())));
    }
    // Contact: the source foot within 3 % of the source leg height of its
    // lowest point. The slide is measured against the ground the source walks
    // on, scaled by the hip scale k (an in-place walk carries its planted foot
    // backwards; a root-motion walk keeps it still: then it is the speed).
    let k = map.hip_scale();
    let horizontal = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
    let mut m =
        WalkMetrics { contacts: 0, phases: 0, slide_max: 0.0, slide_mean: 0.0, ground_speed_mean: 0.0, drift_max: 0.0, worst_rotation, target_leg: k * leg_a };
    for foot in 0..2 {
        let lowest = positions.iter().map(|p| p[foot].0.y).fold(f32::INFINITY, f32::min);
        let mut drift: Option<Vec3> = None;
        for (i, w) in positions.windows(2).enumerate() {
            let ((a0, b0), (a1, b1)) = (w[0][foot], w[1][foot]);
            let dt = times[i + 1] - times[i];
            if a0.y.max(a1.y) <= lowest + 0.03 * leg_a {
                let slide = horizontal((b1 - b0) - k * (a1 - a0));
                m.slide_max = m.slide_max.max(slide.length() / dt);
                m.slide_mean += slide.length() / dt;
                m.ground_speed_mean += horizontal(k * (a1 - a0)).length() / dt;
                m.contacts += 1;
                *drift.get_or_insert(Vec3::ZERO) += slide;
            } else if let Some(d) = drift.take() {
                m.drift_max = m.drift_max.max(d.length());
                m.phases += 1;
            }
        }
        if let Some(d) = drift {
            m.drift_max = m.drift_max.max(d.length());
            m.phases += 1;
        }
    }
    m.slide_mean /= m.contacts.max(1) as f32;
    m.ground_speed_mean /= m.contacts.max(1) as f32;
    m
}

/// The demo character's Idle, Walk and Run, made looping.
pub fn demo_cycles(clips: &[Clip]) -> Vec<Clip> {
    ["Idle", "Walk", "Run"].iter().map(|name| clips.iter().find(|c| c.name() == *name).unwrap().with_loop_mode(LoopMode::Repeat)).collect()
}

/// The demo character's Idle, Walk and Run made looping, and a motion
/// database of them (default settings, no tags).
pub fn demo_locomotion(skeleton: &Skeleton, clips: &[Clip]) -> (Vec<Clip>, tromotion_core::motion_matching::MotionDatabase) {
    use tromotion_core::motion_matching::{DatabaseSettings, MotionDatabase};
    let looped = demo_cycles(clips);
    let set: Vec<(&Clip, &[&str])> = looped.iter().map(|c| (c, &[][..])).collect();
    let database = MotionDatabase::build(skeleton, &set, &DatabaseSettings::default()).unwrap();
    (looped, database)
}

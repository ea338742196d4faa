//! Shared helpers for the core's integration tests.
#![allow(dead_code)]

use tromotion_core::glam::{Quat, Vec3};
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

//! Unit tests of the runtime data and jobs, invalid inputs first.

mod support;

use support::*;
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::*;

fn t(x: f32, y: f32, z: f32) -> JointTransform {
    JointTransform::from_arrays([x, y, z], [0.0, 0.0, 0.0, 1.0], [1.0; 3])
}

// ---------------------------------------------------------------- skeleton

#[test]
fn skeleton_rejects_invalid_input() {
    assert_eq!(RawSkeleton::<GlamBackend>::new().build().unwrap_err(), SkeletonError::Empty);

    let mut raw = RawSkeleton::new();
    raw.add_joint("a", None, t(0.0, 0.0, 0.0));
    raw.add_joint("b", Some(2), t(0.0, 1.0, 0.0)); // child before parent
    raw.add_joint("c", Some(0), t(0.0, 1.0, 0.0));
    assert!(matches!(raw.build(), Err(SkeletonError::ParentNotBefore { joint: 1, parent: 2, .. })));

    let mut raw = RawSkeleton::new();
    raw.add_joint("a", Some(0), t(0.0, 0.0, 0.0)); // its own parent: a cycle
    assert!(matches!(raw.build(), Err(SkeletonError::ParentNotBefore { joint: 0, parent: 0, .. })));

    let mut raw = RawSkeleton::new();
    raw.add_joint("a", None, t(0.0, 0.0, 0.0));
    raw.add_joint("a", Some(0), t(0.0, 1.0, 0.0));
    assert!(matches!(raw.build(), Err(SkeletonError::DuplicateName { first: 0, second: 1, .. })));

    let mut raw = RawSkeleton::new();
    raw.add_joint("", None, t(0.0, 0.0, 0.0));
    assert_eq!(raw.build().unwrap_err(), SkeletonError::EmptyName { joint: 0 });

    let mut raw = RawSkeleton::new();
    raw.add_joint("a", None, t(f32::NAN, 0.0, 0.0));
    assert!(matches!(raw.build(), Err(SkeletonError::NonFinite { joint: 0, what: "rest transform", .. })));

    let mut raw = RawSkeleton::new();
    raw.add_joint("a", None, t(0.0, 0.0, 0.0));
    raw.joints[0].inverse_bind = Some(Mat4::from_cols_array(&[f32::INFINITY; 16]));
    assert!(matches!(raw.build(), Err(SkeletonError::NonFinite { what: "inverse bind matrix", .. })));
}

#[test]
fn skeleton_lookup_several_roots_and_serde() {
    let mut raw = RawSkeleton::new();
    let a = raw.add_joint("a", None, t(0.0, 0.0, 0.0));
    raw.add_joint("b", None, t(5.0, 0.0, 0.0)); // a second root
    raw.add_joint("a_child", Some(a), t(0.0, 1.0, 0.0));
    let s = raw.build().unwrap();
    assert_eq!(s.joint_index("a_child"), Some(2));
    assert_eq!(s.joint_index("nope"), None);
    assert_eq!(s.parent(1), None);
    assert_eq!(s.parent(2), Some(0));
    assert!(s.is_descendant_of(2, 0) && !s.is_descendant_of(2, 1));
    assert_eq!(s.inverse_bind_matrices()[0], Mat4::IDENTITY);
    let json = serde_json::to_string(&s).unwrap();
    let back: Skeleton = serde_json::from_str(&json).unwrap();
    assert_eq!(back, s);
    assert_eq!(back.joint_index("a_child"), Some(2));
    // Deserialising validates again.
    let bad = json.replace("\"parent\":0", "\"parent\":7");
    assert!(serde_json::from_str::<Skeleton>(&bad).is_err());
}

// ---------------------------------------------------------------- clips

fn one_track(interpolation: Interpolation, times: Vec<f32>, values: Vec<Vec3>) -> RawClip {
    let mut c = RawClip::new("c", 2.0);
    c.translations.push(RawTrack { joint: 0, interpolation, times, values });
    c
}

#[test]
fn clip_rejects_invalid_input() {
    let err = |c: RawClip| c.build(2).unwrap_err();
    assert!(matches!(err(RawClip::new("e", 0.0)), ClipError::Empty { .. }));
    assert!(matches!(err(RawClip::new("e", -1.0)), ClipError::InvalidDuration { .. }));
    assert!(matches!(err(RawClip::new("e", f32::NAN)), ClipError::InvalidDuration { .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![], vec![])), ClipError::NoKeys { .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![0.0, 1.0], vec![Vec3::ZERO])), ClipError::ValueCount { expected: 2, .. }));
    assert!(matches!(err(one_track(Interpolation::CubicSpline, vec![0.0, 1.0], vec![Vec3::ZERO; 2])), ClipError::ValueCount { expected: 6, .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![0.0, 0.0], vec![Vec3::ZERO; 2])), ClipError::BadKeyTime { key: 1, .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![1.0, 0.5], vec![Vec3::ZERO; 2])), ClipError::BadKeyTime { key: 1, .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![-1.0], vec![Vec3::ZERO])), ClipError::BadKeyTime { key: 0, .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![f32::NAN], vec![Vec3::ZERO])), ClipError::BadKeyTime { .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![0.0], vec![Vec3::NAN])), ClipError::NonFiniteValue { index: 0, .. }));
    assert!(matches!(err(one_track(Interpolation::Linear, vec![0.0, 3.0], vec![Vec3::ZERO; 2])), ClipError::DurationTooShort { .. }));
    let mut c = one_track(Interpolation::Linear, vec![0.0], vec![Vec3::ZERO]);
    c.translations[0].joint = 9;
    assert!(matches!(err(c), ClipError::JointOutOfRange { joint: 9, joint_count: 2, .. }));
    let mut c = one_track(Interpolation::Linear, vec![0.0], vec![Vec3::ZERO]);
    c.translations.push(c.translations[0].clone());
    assert!(matches!(err(c), ClipError::DuplicateTrack { joint: 0, .. }));
    // Messages say what to do.
    assert!(err(RawClip::new("walk", -1.0)).to_string().contains("walk"));
}

#[test]
fn clip_serde_round_trip_and_raw_round_trip() {
    let clip = bend_clip(3, 5, 1.0);
    assert_eq!(clip.to_raw().build(3).unwrap(), clip);
    let json = serde_json::to_string(&clip).unwrap();
    let back: Clip = serde_json::from_str(&json).unwrap();
    assert_eq!(back, clip);
    assert!(clip.memory_bytes() > 0);
}

// ---------------------------------------------------------------- sampling

#[test]
fn sampling_rejects_invalid_input() {
    let skeleton = chain(3);
    let clip = bend_clip(3, 4, 1.0);
    let mut ctx = SamplingContext::new(0);
    let mut short = vec![JointTransform::identity(); 2];
    let job = SamplingJob { skeleton: &skeleton, clip: &clip, time_seconds: 0.0, loop_mode: LoopMode::Once, context: &mut ctx, output: &mut short };
    assert!(matches!(job.run(), Err(JobError::LengthMismatch { actual: 2, expected: 3, .. })));
    let mut out = vec![JointTransform::identity(); 3];
    let job = SamplingJob { skeleton: &skeleton, clip: &clip, time_seconds: f32::NAN, loop_mode: LoopMode::Once, context: &mut ctx, output: &mut out };
    assert!(matches!(job.run(), Err(JobError::NonFinite { .. })));
    let other = chain(4);
    let mut out4 = vec![JointTransform::identity(); 4];
    let job = SamplingJob { skeleton: &other, clip: &clip, time_seconds: 0.0, loop_mode: LoopMode::Once, context: &mut ctx, output: &mut out4 };
    assert!(matches!(job.run(), Err(JobError::SkeletonMismatch { clip_joints: 3, skeleton_joints: 4, .. })));
}

fn sample_one(clip: &RawClip, time: f32) -> JointTransform {
    let mut raw = RawSkeleton::new();
    raw.add_joint("a", None, t(7.0, 7.0, 7.0));
    raw.add_joint("b", Some(0), t(0.0, 0.0, 0.0));
    let skeleton = raw.build().unwrap();
    let clip = clip.build(2).unwrap();
    sample_fresh(&skeleton, &clip, time, LoopMode::Once)[0]
}

#[test]
fn step_linear_and_first_key_hold() {
    let keys = vec![0.5, 1.0, 1.5];
    let values = vec![Vec3::X, Vec3::Y, Vec3::Z];
    let step = one_track(Interpolation::Step, keys.clone(), values.clone());
    assert_eq!(sample_one(&step, 0.0).translation, Vec3::X, "before the first key the first value holds");
    assert_eq!(sample_one(&step, 0.99).translation, Vec3::X);
    assert_eq!(sample_one(&step, 1.0).translation, Vec3::Y);
    assert_eq!(sample_one(&step, 2.0).translation, Vec3::Z);
    let linear = one_track(Interpolation::Linear, keys, values);
    assert!((sample_one(&linear, 0.75).translation - Vec3::new(0.5, 0.5, 0.0)).length() < 1e-6);
    assert_eq!(sample_one(&linear, 1.6).translation, Vec3::Z, "after the last key the last value holds");
    // Untracked properties keep the rest pose.
    assert_eq!(sample_one(&linear, 0.75).scale, Vec3::ONE);
}

#[test]
fn linear_rotation_takes_the_shortest_arc() {
    let mut clip = RawClip::new("r", 1.0);
    let a = Quat::from_rotation_y(0.2);
    let b = -Quat::from_rotation_y(0.6); // same rotation as +, stored on the far hemisphere
    clip.rotations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![a, b] });
    let q = sample_one(&clip, 0.5).rotation;
    assert!((q.dot(Quat::from_rotation_y(0.4)) - 1.0).abs() < 1e-6, "{q:?}");
}

#[test]
fn cubic_spline_follows_gltf_hermite() {
    // p(t) on one segment with v0=0, v1=1, out-tangent b0=2/s, in-tangent a1=0/s, span 2 s.
    let mut clip = RawClip::new("c", 2.0);
    let values = vec![Vec3::ZERO, Vec3::ZERO, Vec3::splat(2.0), Vec3::ZERO, Vec3::ONE, Vec3::ZERO];
    clip.translations.push(RawTrack { joint: 0, interpolation: Interpolation::CubicSpline, times: vec![0.0, 2.0], values });
    for &time in &[0.0f32, 0.3, 1.0, 1.7, 2.0] {
        let s = time / 2.0;
        let expected = (2.0 * s.powi(3) - 3.0 * s * s + 1.0) * 0.0 + (s.powi(3) - 2.0 * s * s + s) * 2.0 * 2.0 + (-2.0 * s.powi(3) + 3.0 * s * s) * 1.0;
        let got = sample_one(&clip, time).translation.x;
        assert!((got - expected).abs() < 1e-5, "t={time}: {got} vs {expected}");
    }
    // Cubic rotations come out unit length.
    let mut clip = RawClip::new("c", 1.0);
    let (q0, q1) = (Quat::IDENTITY, Quat::from_rotation_x(1.0));
    clip.rotations.push(RawTrack { joint: 0, interpolation: Interpolation::CubicSpline, times: vec![0.0, 1.0], values: vec![Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), q0, Quat::from_xyzw(0.5, 0.0, 0.0, 0.0), Quat::from_xyzw(0.5, 0.0, 0.0, 0.0), q1, Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)] });
    let q = sample_one(&clip, 0.4).rotation;
    assert!((q.length() - 1.0).abs() < 1e-5);
}

#[test]
fn loop_modes() {
    assert_eq!(LoopMode::Once.clip_time(-1.0, 2.0), 0.0);
    assert_eq!(LoopMode::Once.clip_time(5.0, 2.0), 2.0);
    assert_eq!(LoopMode::Repeat.clip_time(2.0, 2.0), 0.0, "time == duration wraps to the first pose");
    assert!((LoopMode::Repeat.clip_time(5.5, 2.0) - 1.5).abs() < 1e-6);
    assert!((LoopMode::Repeat.clip_time(-0.5, 2.0) - 1.5).abs() < 1e-6);
    assert_eq!(LoopMode::Repeat.clip_time(3.0, 0.0), 0.0);
}

#[test]
fn cursor_cache_matches_fresh_sampling_forward_reverse_and_seeking() {
    let skeleton = chain(4);
    let clip = bend_clip(4, 97, 3.0);
    let mut ctx = SamplingContext::for_clip(&clip);
    let mut out = skeleton.rest_pose().to_vec();
    let mut check = |time: f32, ctx: &mut SamplingContext| {
        SamplingJob { skeleton: &skeleton, clip: &clip, time_seconds: time, loop_mode: LoopMode::Repeat, context: ctx, output: &mut out }.run().unwrap();
        assert_eq!(out, sample_fresh(&skeleton, &clip, time, LoopMode::Repeat), "t = {time}");
    };
    for i in 0..400 {
        check(i as f32 / 60.0, &mut ctx); // forward, wrapping past 3 s
    }
    for i in (0..400).rev() {
        check(i as f32 / 60.0, &mut ctx); // reverse
    }
    let mut x = 12345u32;
    for _ in 0..400 {
        x = x.wrapping_mul(1664525).wrapping_add(1013904223);
        check((x >> 8) as f32 / (1u32 << 24) as f32 * 7.0 - 2.0, &mut ctx); // random seeks
    }
    // Rebinding to another clip resets the cursors.
    let other = bend_clip(4, 5, 1.0);
    SamplingJob { skeleton: &skeleton, clip: &other, time_seconds: 0.5, loop_mode: LoopMode::Once, context: &mut ctx, output: &mut out }.run().unwrap();
    assert_eq!(out, sample_fresh(&skeleton, &other, 0.5, LoopMode::Once));
}

// ---------------------------------------------------------------- local-to-model and skinning

#[test]
fn local_to_model_rejects_invalid_input() {
    let s = chain(3);
    let pose = s.rest_pose().to_vec();
    let mut out = vec![Mat4::IDENTITY; 2];
    assert!(matches!(LocalToModelJob { skeleton: &s, input: &pose, output: &mut out }.run(), Err(JobError::LengthMismatch { .. })));
    let mut out = vec![Mat4::IDENTITY; 3];
    assert!(matches!(LocalToModelJob { skeleton: &s, input: &pose[..1], output: &mut out }.run(), Err(JobError::LengthMismatch { .. })));
}

#[test]
fn local_to_model_respects_non_uniform_scale() {
    let mut raw = RawSkeleton::<GlamBackend>::new();
    let root = raw.add_joint("root", None, JointTransform::from_arrays([1.0, 0.0, 0.0], Quat::from_rotation_z(0.3).to_array(), [2.0, 1.0, 1.0]));
    raw.add_joint("child", Some(root), JointTransform::from_arrays([0.0, 1.0, 0.0], Quat::from_rotation_z(0.5).to_array(), [1.0, 3.0, 1.0]));
    let s = raw.build().unwrap();
    let mut out = vec![Mat4::IDENTITY; 2];
    LocalToModelJob { skeleton: &s, input: s.rest_pose(), output: &mut out }.run().unwrap();
    let expected = s.rest_pose()[0].to_matrix() * s.rest_pose()[1].to_matrix();
    assert!(out[1].abs_diff_eq(expected, 1e-6));
    // Non-uniform parent scale shears the child: columns are no longer orthogonal.
    assert!(out[1].x_axis.truncate().dot(out[1].y_axis.truncate()).abs() > 1e-2);
}

#[test]
fn skinning_matrices_and_cpu_skinning() {
    let s = chain(2);
    let model = vec![Mat4::from_translation(Vec3::X), Mat4::from_rotation_z(std::f32::consts::FRAC_PI_2)];
    let mut skin = vec![Mat4::IDENTITY; 2];
    assert!(matches!(SkinningMatricesJob { skeleton: &s, local_to_model: &model[..1], output: &mut skin }.run(), Err(JobError::LengthMismatch { .. })));
    SkinningMatricesJob { skeleton: &s, local_to_model: &model, output: &mut skin }.run().unwrap();
    assert_eq!(skin, model, "identity inverse bind matrices");

    // Invalid meshes.
    assert!(matches!(SkinnedVertices::<GlamBackend>::new(vec![Vec3::ZERO], None, vec![], vec![]), Err(SkinnedVerticesError::LengthMismatch { .. })));
    assert!(matches!(SkinnedVertices::<GlamBackend>::new(vec![Vec3::ZERO], None, vec![[0; 4]], vec![[-1.0, 2.0, 0.0, 0.0]]), Err(SkinnedVerticesError::BadWeights { vertex: 0, .. })));
    assert!(matches!(SkinnedVertices::<GlamBackend>::new(vec![Vec3::ZERO], None, vec![[0; 4]], vec![[f32::NAN, 0.0, 0.0, 0.0]]), Err(SkinnedVerticesError::BadWeights { .. })));
    assert!(matches!(SkinnedVertices::<GlamBackend>::new(vec![Vec3::ZERO], None, vec![[0; 4]], vec![[0.0; 4]]), Err(SkinnedVerticesError::BadWeights { .. })));
    assert!(matches!(SkinnedVertices::<GlamBackend>::new(vec![Vec3::NAN], None, vec![[0; 4]], vec![[1.0, 0.0, 0.0, 0.0]]), Err(SkinnedVerticesError::NonFinite { what: "position", .. })));

    // Weights are renormalised: (2, 2) -> (0.5, 0.5).
    let mesh = SkinnedVertices::<GlamBackend>::new(vec![Vec3::Y], Some(vec![Vec3::Y]), vec![[0, 1, 0, 0]], vec![[2.0, 2.0, 0.0, 0.0]]).unwrap();
    assert_eq!(mesh.weights()[0], [0.5, 0.5, 0.0, 0.0]);
    let mut pos = vec![Vec3::ZERO; 1];
    let mut nrm = vec![Vec3::ZERO; 1];
    assert!(matches!(
        CpuSkinningJob { skinning_matrices: &skin[..1], mesh: &mesh, out_positions: &mut pos, out_normals: None }.run(),
        Err(JobError::JointOutOfRange { joint: 1, joint_count: 1, .. })
    ));
    assert!(matches!(
        CpuSkinningJob { skinning_matrices: &skin, mesh: &mesh, out_positions: &mut [], out_normals: None }.run(),
        Err(JobError::LengthMismatch { .. })
    ));
    CpuSkinningJob { skinning_matrices: &skin, mesh: &mesh, out_positions: &mut pos, out_normals: Some(&mut nrm) }.run().unwrap();
    // 0.5 * (Y + X) + 0.5 * rot90(Y) = 0.5 * (1, 1, 0) + 0.5 * (-1, 0, 0)
    assert!((pos[0] - Vec3::new(0.0, 0.5, 0.0)).length() < 1e-6, "{:?}", pos[0]);
    let n = (Vec3::Y + Vec3::new(-1.0, 0.0, 0.0)).normalize();
    assert!((nrm[0] - n).length() < 1e-6, "normals are blended and renormalised: {:?}", nrm[0]);
}

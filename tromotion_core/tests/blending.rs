//! Blending (N-way, override, additive), masks and blend spaces, invalid
//! inputs first.

mod support;

use support::*;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::*;

fn close(a: &[JointTransform], b: &[JointTransform], eps: f32) -> bool {
    a.iter().zip(b).all(|(a, b)| {
        (a.translation - b.translation).length() <= eps && a.rotation.dot(b.rotation).abs() >= 1.0 - eps && (a.scale - b.scale).length() <= eps
    })
}

fn blend(skeleton: &Skeleton, layers: &[BlendLayer], overrides: &[BlendLayer], additives: &[BlendLayer]) -> Result<Vec<JointTransform>, JobError> {
    let mut out = vec![JointTransform::identity(); skeleton.joint_count()];
    BlendingJob { skeleton, layers, overrides, additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run()?;
    Ok(out)
}

#[test]
fn blending_rejects_invalid_input() {
    let s = chain(3);
    let p = s.rest_pose().to_vec();
    for w in [-0.5, f32::NAN, f32::INFINITY] {
        assert!(matches!(blend(&s, &[BlendLayer::new(&p, w)], &[], &[]), Err(JobError::BadWeight { .. })), "{w}");
        assert!(matches!(blend(&s, &[], &[BlendLayer::new(&p, w)], &[]), Err(JobError::BadWeight { what: "override layer", .. })));
        assert!(matches!(blend(&s, &[], &[], &[BlendLayer::new(&p, w)]), Err(JobError::BadWeight { what: "additive layer", .. })));
    }
    assert!(matches!(blend(&s, &[BlendLayer::new(&p[..2], 1.0)], &[], &[]), Err(JobError::LengthMismatch { .. })), "mismatched skeletons");
    let bad_mask = [1.0, f32::NAN, 0.0];
    assert!(matches!(blend(&s, &[BlendLayer::masked(&p, 1.0, &bad_mask)], &[], &[]), Err(JobError::BadWeight { what: "blend layer mask", .. })));
    let short_mask = [1.0];
    assert!(matches!(blend(&s, &[BlendLayer::masked(&p, 1.0, &short_mask)], &[], &[]), Err(JobError::LengthMismatch { .. })));
    let mut out = vec![JointTransform::identity(); 3];
    let job = BlendingJob { skeleton: &s, layers: &[], overrides: &[], additives: &[], threshold: -1.0, output: &mut out };
    assert!(matches!(job.run(), Err(JobError::BadWeight { what: "blend threshold", .. })));
}

#[test]
fn zero_weights_and_no_layers_give_the_rest_pose() {
    let s = chain(3);
    let clip = bend_clip(3, 5, 1.0);
    let a = sample_fresh(&s, &clip, 0.3, LoopMode::Once);
    assert_eq!(blend(&s, &[], &[], &[]).unwrap(), s.rest_pose());
    assert!(close(&blend(&s, &[BlendLayer::new(&a, 0.0), BlendLayer::new(&a, 0.0)], &[], &[]).unwrap(), s.rest_pose(), 1e-6));
}

#[test]
fn a_clip_blended_with_itself_at_any_weights_is_the_clip() {
    let s = chain(4);
    let clip = bend_clip(4, 9, 1.0);
    for t in [0.0, 0.37, 0.9] {
        let a = sample_fresh(&s, &clip, t, LoopMode::Once);
        for (w1, w2, w3) in [(1.0, 0.0, 0.0), (0.3, 0.7, 0.0), (5.0, 2.0, 0.5), (0.01, 0.02, 0.03)] {
            let out = blend(&s, &[BlendLayer::new(&a, w1), BlendLayer::new(&a, w2), BlendLayer::new(&a, w3)], &[], &[]).unwrap();
            assert!(close(&out, &a, 1e-6), "weights {w1} {w2} {w3}");
        }
    }
}

#[test]
fn two_way_blend_is_weighted_and_takes_the_shortest_arc() {
    let mut raw = RawSkeleton::new();
    raw.add_joint("j", None, JointTransform::identity());
    let s = raw.build().unwrap();
    let a = vec![JointTransform { translation: Vec3::ZERO, rotation: Quat::from_rotation_y(0.0), scale: Vec3::ONE }];
    // -q: the same rotation on the far hemisphere must still blend the short way.
    let b = vec![JointTransform { translation: Vec3::new(4.0, 0.0, 0.0), rotation: -Quat::from_rotation_y(1.0), scale: Vec3::splat(3.0) }];
    let out = blend(&s, &[BlendLayer::new(&a, 3.0), BlendLayer::new(&b, 1.0)], &[], &[]).unwrap();
    assert!((out[0].translation - Vec3::new(1.0, 0.0, 0.0)).length() < 1e-6);
    assert!((out[0].scale - Vec3::splat(1.5)).length() < 1e-6);
    let angle = out[0].rotation.to_axis_angle().1;
    assert!(angle > 0.2 && angle < 0.3, "nlerp towards 1 rad with weight 1/4: {angle}");
    // Four-way blend of translations: the weighted mean.
    let poses: Vec<Vec<JointTransform>> = (0..4).map(|i| vec![JointTransform::from_arrays([i as f32, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3])]).collect();
    let layers: Vec<BlendLayer> = poses.iter().map(|p| BlendLayer::new(p, 1.0)).collect();
    assert!((blend(&s, &layers, &[], &[]).unwrap()[0].translation.x - 1.5).abs() < 1e-6);
}

#[test]
fn masks_resolve_names_and_reject_unknown_joints() {
    let import = import_file::<GlamBackend>(demo_character(), &ImportOptions::default()).unwrap();
    let s = &import.skeletons[0].skeleton;
    let upper = JointMask::from_subtree(s, "spine").unwrap();
    let w = upper.weights();
    let j = |n: &str| s.joint_index(n).unwrap();
    assert_eq!((w[j("spine")], w[j("head")], w[j("hand.L")]), (1.0, 1.0, 1.0));
    assert_eq!((w[j("hips")], w[j("thigh.L")], w[j("root")]), (0.0, 0.0, 0.0));
    assert_eq!(upper.inverted().weights()[j("thigh.L")], 1.0);
    let err = JointMask::from_subtree(s, "spine_01").unwrap_err();
    assert!(matches!(&err, MaskError::UnknownJoint { name, valid } if name == "spine_01" && valid.contains(&"spine".to_string())));
    assert!(err.to_string().contains("valid joints"));
    // Explicit lists and per-joint weights, later entries override earlier ones.
    let raw = RawMask { entries: vec![MaskEntry { joint: "spine".into(), subtree: true, weight: 1.0 }, MaskEntry { joint: "neck".into(), subtree: true, weight: 0.25 }] };
    let m = raw.build(s).unwrap();
    assert_eq!((m.weights()[j("chest")], m.weights()[j("head")]), (1.0, 0.25));
    assert!(matches!(RawMask { entries: vec![MaskEntry { joint: "neck".into(), subtree: false, weight: 1.5 }] }.build(s), Err(MaskError::BadWeight { .. })));
    assert!(matches!(JointMask::from_weights(s, vec![0.5; 3]), Err(MaskError::LengthMismatch { .. })));
    let only = JointMask::from_joints(s, &["head", "hand.R"]).unwrap();
    assert_eq!(only.weights().iter().filter(|&&w| w == 1.0).count(), 2);
    // Serde of the named form (what RON files hold).
    let json = serde_json::to_string(&raw).unwrap();
    assert_eq!(serde_json::from_str::<RawMask>(&json).unwrap(), raw);
}

#[test]
fn layer_stack_base_override_and_additive() {
    let import = import_file::<GlamBackend>(demo_character(), &ImportOptions::default()).unwrap();
    let s = &import.skeletons[0].skeleton;
    let walk = &import.clip(0, "Walk").unwrap().clip;
    let wave = &import.clip(0, "Wave").unwrap().clip;
    let idle_raw = import.clip(0, "Idle").unwrap().clip.to_raw();
    let base = sample_fresh(s, walk, 0.4, LoopMode::Repeat);
    let upper_pose = sample_fresh(s, wave, 0.6, LoopMode::Repeat);
    let upper = JointMask::from_subtree(s, "spine").unwrap();
    // Legs run while the upper body waves: override with the upper-body mask.
    let out = blend(s, &[BlendLayer::new(&base, 1.0)], &[BlendLayer::masked(&upper_pose, 1.0, upper.weights())], &[]).unwrap();
    for j in 0..s.joint_count() {
        let expected = if upper.weights()[j] == 1.0 { &upper_pose[j] } else { &base[j] };
        assert!(close(&out[j..=j], std::slice::from_ref(expected), 1e-6), "joint {}", s.joint_names()[j]);
    }
    // Half-weight override lies between.
    let half = blend(s, &[BlendLayer::new(&base, 1.0)], &[BlendLayer::masked(&upper_pose, 0.5, upper.weights())], &[]).unwrap();
    let hand = s.joint_index("hand.R").unwrap();
    assert!(!close(&half[hand..=hand], &base[hand..=hand], 1e-4) && !close(&half[hand..=hand], &upper_pose[hand..=hand], 1e-4));

    // Additive: Idle minus its first frame, applied at weight 1 on top of that
    // frame, gives back Idle; at weight 0 changes nothing.
    let additive = idle_raw.make_additive(s, AdditiveReference::ClipFrame { clip: &idle_raw, time_seconds: 0.0 }).unwrap().build(s.joint_count()).unwrap();
    assert!(additive.is_additive());
    let idle = idle_raw.build(s.joint_count()).unwrap();
    let reference = sample_fresh(s, &idle, 0.0, LoopMode::Once);
    for t in [0.3, 1.1, 1.9] {
        let delta = sample_fresh(s, &additive, t, LoopMode::Once);
        let out = blend(s, &[BlendLayer::new(&reference, 1.0)], &[], &[BlendLayer::new(&delta, 1.0)]).unwrap();
        assert!(close(&out, &sample_fresh(s, &idle, t, LoopMode::Once), 1e-5), "t = {t}");
        let none = blend(s, &[BlendLayer::new(&base, 1.0)], &[], &[BlendLayer::new(&delta, 0.0)]).unwrap();
        assert!(close(&none, &base, 1e-6));
    }
    // Relative to the rest pose, untracked joints are identity deltas.
    let from_rest = idle_raw.make_additive(s, AdditiveReference::RestPose).unwrap().build(s.joint_count()).unwrap();
    let delta = sample_fresh(s, &from_rest, 0.5, LoopMode::Once);
    let toe = s.joint_index("toe.L").unwrap();
    assert_eq!(delta[toe], JointTransform::identity());
    let on_rest = blend(s, &[], &[], &[BlendLayer::new(&delta, 1.0)]).unwrap();
    assert!(close(&on_rest, &sample_fresh(s, &idle, 0.5, LoopMode::Once), 1e-5));
}

#[test]
fn blend_space_validation() {
    assert!(matches!(BlendSpace::one_d(&[]), Err(BlendSpaceError::Empty)));
    assert!(matches!(BlendSpace::one_d(&[(0, 1.0), (1, 1.0)]), Err(BlendSpaceError::DuplicatePosition { .. })));
    assert!(matches!(BlendSpace::one_d(&[(0, f32::NAN)]), Err(BlendSpaceError::NonFinitePosition { sample: 0 })));
    assert!(matches!(BlendSpace::two_d(&[(0, [0.0, 0.0]), (1, [0.0, 0.0])]), Err(BlendSpaceError::DuplicatePosition { .. })));
    let space = BlendSpace::one_d(&[(0, 0.0), (5, 1.0)]).unwrap();
    assert!(matches!(space.check_clips(3), Err(BlendSpaceError::ClipOutOfRange { clip: 5, .. })));
    let json = serde_json::to_string(&space).unwrap();
    assert_eq!(serde_json::from_str::<BlendSpace>(&json).unwrap(), space);
    assert!(serde_json::from_str::<BlendSpace>(&json.replace("1.0", "0.0")).is_err(), "deserialising validates");
}

#[test]
fn one_d_weights_and_sample_points_equal_their_clip() {
    let import = import_file::<GlamBackend>(demo_character(), &ImportOptions::default()).unwrap();
    let s = &import.skeletons[0].skeleton;
    let clips: Vec<Clip> = ["Idle", "Walk", "Run"].iter().map(|n| import.clip(0, n).unwrap().clip.clone()).collect();
    // Positions deliberately unsorted: speed 0 idle, 3.5 run, 1.4 walk.
    let space = BlendSpace::one_d(&[(0, 0.0), (2, 3.5), (1, 1.4)]).unwrap();
    let mut w = [0.0; 3];
    space.weights([0.7, 0.0], &mut w);
    assert_eq!(w, [0.5, 0.5, 0.0], "sorted: idle, walk, run");
    space.weights([-1.0, 0.0], &mut w);
    assert_eq!(w, [1.0, 0.0, 0.0], "clamped below");
    space.weights([9.0, 0.0], &mut w);
    assert_eq!(w, [0.0, 0.0, 1.0], "clamped above");
    let mut ctx = BlendSpaceContext::new(&space, s, 64);
    let mut out = s.rest_pose().to_vec();
    for (speed, clip) in [(0.0, 0), (1.4, 1), (3.5, 2)] {
        for ratio in [0.0, 0.3, 0.75] {
            let duration = BlendSpaceJob { skeleton: s, clips: &clips, space: &space, parameter: [speed, 0.0], ratio, context: &mut ctx, output: &mut out }.run().unwrap();
            let c = &clips[clip];
            assert!((duration - c.duration_seconds()).abs() < 1e-6);
            assert!(close(&out, &sample_fresh(s, c, ratio * c.duration_seconds(), LoopMode::Once), 1e-6), "speed {speed} ratio {ratio}");
        }
    }
    // Between walk and run: phase-synchronised, duration blended.
    let duration = BlendSpaceJob { skeleton: s, clips: &clips, space: &space, parameter: [2.45, 0.0], ratio: 0.5, context: &mut ctx, output: &mut out }.run().unwrap();
    assert!((duration - (0.5 * 1.0 + 0.5 * 0.7)).abs() < 1e-6);
    let walk = sample_fresh(s, &clips[1], 0.5, LoopMode::Once);
    let run = sample_fresh(s, &clips[2], 0.35, LoopMode::Once);
    let expected = blend(s, &[BlendLayer::new(&walk, 0.5), BlendLayer::new(&run, 0.5)], &[], &[]).unwrap();
    assert!(close(&out, &expected, 1e-6));
    // Bad ratio is a typed error.
    let job = BlendSpaceJob { skeleton: s, clips: &clips, space: &space, parameter: [1.0, 0.0], ratio: f32::NAN, context: &mut ctx, output: &mut out };
    assert!(matches!(job.run(), Err(JobError::NonFinite { .. })));
}

#[test]
fn two_d_gradient_band_weights() {
    // Direction x speed: idle at the centre, walks in four directions.
    let space = BlendSpace::two_d(&[(0, [0.0, 0.0]), (1, [0.0, 1.0]), (2, [1.0, 0.0]), (3, [0.0, -1.0]), (4, [-1.0, 0.0])]).unwrap();
    let mut w = [0.0; 5];
    for (i, s) in space.samples().iter().enumerate() {
        space.weights(s.position, &mut w);
        for (k, &x) in w.iter().enumerate() {
            assert!((x - if k == i { 1.0 } else { 0.0 }).abs() < 1e-6, "exact at sample {i}: {w:?}");
        }
    }
    let mut previous = [0.0; 5];
    space.weights([0.5, 0.0], &mut previous);
    // Smooth and normalised along a path; symmetric between symmetric samples.
    for i in 1..=100 {
        let a = i as f32 / 100.0 * std::f32::consts::TAU;
        let p = [0.5 * a.cos(), 0.5 * a.sin()];
        space.weights(p, &mut w);
        assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5 && w.iter().all(|&x| x >= 0.0));
        assert!(w.iter().zip(&previous).all(|(a, b)| (a - b).abs() < 0.2), "smooth: {w:?} after {previous:?}");
        previous = w;
    }
    space.weights([0.5, 0.5], &mut w);
    assert!((w[1] - w[2]).abs() < 1e-6 && w[1] > 0.0);
    space.weights([f32::NAN, 0.0], &mut w);
    assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-5, "NaN parameter treated as 0");
}

//! `SamplingAccumulateJob` + `NormalizeAccumulatorJob`: clips sampled
//! straight into one accumulator equal sampling each clip with `SamplingJob`
//! and blending the poses with `BlendingJob` (weighted, masked, additive),
//! the rest pose fills weights below the threshold, the cursor cache works
//! as `SamplingJob`'s, and bad input is a typed error.

mod support;

use support::{assert_poses_near, demo_rig, sample_fresh};
use tromotion_core::*;

fn clip<'c>(clips: &'c [Clip], name: &str) -> &'c Clip {
    clips.iter().find(|c| c.name() == name).unwrap()
}

/// Accumulates `(clip, time, weight, mask)` in Blend mode and normalises.
fn accumulated(skeleton: &Skeleton, sources: &[(&Clip, f32, f32, Option<&[f32]>)]) -> Vec<JointTransform> {
    let n = skeleton.joint_count();
    let mut pose = vec![JointTransform::identity(); n];
    let mut sums = vec![7.0; n];
    reset_accumulator(&mut pose, &mut sums);
    for &(clip, time, weight, mask) in sources {
        let mut context = SamplingContext::for_clip(clip);
        let job = SamplingAccumulateJob { skeleton, clip, time_seconds: time, loop_mode: LoopMode::Repeat, weight, joint_weights: mask, mode: AccumulateMode::Blend, context: &mut context, accumulator: &mut pose, weight_sums: &mut sums };
        job.run().unwrap();
    }
    NormalizeAccumulatorJob { skeleton, weight_sums: &sums, threshold: DEFAULT_BLEND_THRESHOLD, accumulator: &mut pose }.run().unwrap();
    pose
}

/// The same blend through per-clip poses and `BlendingJob`.
fn blended(skeleton: &Skeleton, sources: &[(&Clip, f32, f32, Option<&[f32]>)]) -> Vec<JointTransform> {
    let poses: Vec<Vec<JointTransform>> = sources.iter().map(|&(c, t, _, _)| sample_fresh(skeleton, c, t, LoopMode::Repeat)).collect();
    let layers: Vec<BlendLayer> = sources.iter().zip(&poses).map(|(&(_, _, weight, mask), pose)| BlendLayer { pose, weight, mask }).collect();
    let mut out = skeleton.rest_pose().to_vec();
    BlendingJob { skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
    out
}

#[test]
fn accumulating_clips_equals_sampling_and_blending_them() {
    let (sk, clips) = demo_rig();
    let (idle, walk, run, wave) = (clip(&clips, "Idle"), clip(&clips, "Walk"), clip(&clips, "Run"), clip(&clips, "Wave"));
    let upper = JointMask::from_subtree(&sk, "spine").unwrap();
    for t in [0.0, 0.31, 0.77, 1.6] {
        // One clip at weight 1 is the sampled pose.
        assert_poses_near(&accumulated(&sk, &[(walk, t, 1.0, None)]), &sample_fresh(&sk, walk, t, LoopMode::Repeat), 1e-6, &format!("walk alone at {t}"));
        let two = [(walk, t, 0.3, None), (run, t, 0.7, None)];
        assert_poses_near(&accumulated(&sk, &two), &blended(&sk, &two), 1e-6, &format!("walk + run at {t}"));
        // Unnormalised weights, a mask (per-joint weights) and joints only some clips animate.
        let masked = [(idle, t, 2.0, None), (wave, t, 1.5, Some(upper.weights())), (run, t, 0.25, None)];
        assert_poses_near(&accumulated(&sk, &masked), &blended(&sk, &masked), 1e-6, &format!("masked at {t}"));
    }
}

#[test]
fn too_little_weight_is_made_up_by_the_rest_pose() {
    let (sk, clips) = demo_rig();
    let walk = clip(&clips, "Walk");
    // No weight at all: exactly the rest pose.
    assert_eq!(accumulated(&sk, &[(walk, 0.4, 0.0, None)]), sk.rest_pose());
    assert_eq!(accumulated(&sk, &[]), sk.rest_pose());
    // Below the threshold the rest pose fills up to it, as BlendingJob does.
    let tiny = [(walk, 0.4, DEFAULT_BLEND_THRESHOLD * 0.25, None)];
    assert_poses_near(&accumulated(&sk, &tiny), &blended(&sk, &tiny), 1e-6, "tiny weight");
    // A mask of zeros leaves those joints to the rest pose.
    let none = vec![0.0; sk.joint_count()];
    assert_eq!(accumulated(&sk, &[(walk, 0.4, 1.0, Some(&none))]), sk.rest_pose());
}

#[test]
fn additive_mode_applies_a_delta_like_an_additive_layer() {
    let (sk, clips) = demo_rig();
    let walk = clip(&clips, "Walk");
    let raw = clip(&clips, "Wave").to_raw();
    let delta = raw.make_additive(&sk, AdditiveReference::ClipFrame { clip: &raw, time_seconds: 0.0 }).unwrap().build(sk.joint_count()).unwrap();
    let upper = JointMask::from_subtree(&sk, "spine").unwrap();
    let n = sk.joint_count();
    for (weight, mask) in [(1.0, None), (0.6, Some(upper.weights()))] {
        let t = 0.9;
        let mut pose = accumulated(&sk, &[(walk, t, 1.0, None)]);
        let mut sums = vec![0.0; n];
        let mut context = SamplingContext::for_clip(&delta);
        let job = SamplingAccumulateJob { skeleton: &sk, clip: &delta, time_seconds: t, loop_mode: LoopMode::Repeat, weight, joint_weights: mask, mode: AccumulateMode::Additive, context: &mut context, accumulator: &mut pose, weight_sums: &mut sums };
        job.run().unwrap();
        assert!(sums.iter().all(|&s| s == 0.0), "additive mode leaves the weight sums alone");
        let base = sample_fresh(&sk, walk, t, LoopMode::Repeat);
        let d = sample_fresh(&sk, &delta, t, LoopMode::Repeat);
        let additives = [BlendLayer { pose: &d, weight, mask }];
        let mut expected = sk.rest_pose().to_vec();
        BlendingJob { skeleton: &sk, layers: &[BlendLayer::new(&base, 1.0)], overrides: &[], additives: &additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut expected }.run().unwrap();
        assert_poses_near(&pose, &expected, 1e-6, &format!("additive, weight {weight}"));
    }
}

#[test]
fn the_context_caches_cursors_like_sampling_does() {
    let (sk, clips) = demo_rig();
    let (walk, run) = (clip(&clips, "Walk"), clip(&clips, "Run"));
    let n = sk.joint_count();
    // One context for the whole run: forward, backward, seeking, and a
    // switch to another clip (which rebinds it).
    let mut context = SamplingContext::new(0);
    let (mut pose, mut sums) = (vec![JointTransform::identity(); n], vec![0.0; n]);
    for (c, frame) in (0..90).map(|f| (walk, f)).chain((0..90).rev().map(|f| (walk, f))).chain([7, 80, 3].map(|f| (run, f))) {
        let t = frame as f32 / 60.0;
        reset_accumulator(&mut pose, &mut sums);
        let job = SamplingAccumulateJob { skeleton: &sk, clip: c, time_seconds: t, loop_mode: LoopMode::Once, weight: 1.0, joint_weights: None, mode: AccumulateMode::Blend, context: &mut context, accumulator: &mut pose, weight_sums: &mut sums };
        job.run().unwrap();
        NormalizeAccumulatorJob { skeleton: &sk, weight_sums: &sums, threshold: DEFAULT_BLEND_THRESHOLD, accumulator: &mut pose }.run().unwrap();
        assert_poses_near(&pose, &sample_fresh(&sk, c, t, LoopMode::Once), 1e-6, &format!("{} at frame {frame}", c.name()));
    }
}

#[test]
fn invalid_input_is_refused_with_typed_errors() {
    let (sk, clips) = demo_rig();
    let walk = clip(&clips, "Walk");
    let n = sk.joint_count();
    let other = support::chain(3);
    let (mut pose, mut sums, mut short) = (vec![JointTransform::identity(); n], vec![0.0; n], vec![0.0; n - 1]);
    let mut context = SamplingContext::for_clip(walk);
    let mut run = |skeleton: &Skeleton, time: f32, weight: f32, mask: Option<&[f32]>, pose: &mut [JointTransform], sums: &mut [f32]| {
        SamplingAccumulateJob { skeleton, clip: walk, time_seconds: time, loop_mode: LoopMode::Once, weight, joint_weights: mask, mode: AccumulateMode::Blend, context: &mut context, accumulator: pose, weight_sums: sums }.run()
    };
    assert!(matches!(run(&other, 0.0, 1.0, None, &mut pose[..3], &mut sums[..3]), Err(JobError::SkeletonMismatch { .. })));
    assert!(matches!(run(&sk, 0.0, 1.0, None, &mut pose[..n - 1], &mut sums), Err(JobError::LengthMismatch { what: "accumulator", .. })));
    assert!(matches!(run(&sk, 0.0, 1.0, None, &mut pose, &mut short), Err(JobError::LengthMismatch { what: "accumulator weight sums", .. })));
    assert!(matches!(run(&sk, f32::NAN, 1.0, None, &mut pose, &mut sums), Err(JobError::NonFinite { .. })));
    assert!(matches!(run(&sk, 0.0, -1.0, None, &mut pose, &mut sums), Err(JobError::BadWeight { .. })));
    assert!(matches!(run(&sk, 0.0, f32::INFINITY, None, &mut pose, &mut sums), Err(JobError::BadWeight { .. })));
    assert!(matches!(run(&sk, 0.0, 1.0, Some(&short), &mut pose, &mut sums), Err(JobError::LengthMismatch { what: "accumulate joint weights", .. })));
    let mut bad = vec![1.0; n];
    bad[4] = -0.5;
    assert!(matches!(run(&sk, 0.0, 1.0, Some(&bad), &mut pose, &mut sums), Err(JobError::BadWeight { value, .. }) if value == -0.5));
    // Refused input leaves the accumulator untouched.
    assert!(pose.iter().all(|p| *p == JointTransform::identity()) && sums.iter().all(|&s| s == 0.0));
    let normalize = |sums: &[f32], threshold: f32, pose: &mut [JointTransform]| NormalizeAccumulatorJob { skeleton: &sk, weight_sums: sums, threshold, accumulator: pose }.run();
    assert!(matches!(normalize(&short, 1e-4, &mut pose), Err(JobError::LengthMismatch { .. })));
    assert!(matches!(normalize(&sums, f32::NAN, &mut pose), Err(JobError::BadWeight { .. })));
    sums[2] = f32::NAN;
    assert!(matches!(normalize(&sums, 1e-4, &mut pose), Err(JobError::BadWeight { .. })));
}

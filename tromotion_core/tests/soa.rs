//! The structure-of-arrays jobs ([`tromotion_core::soa`]) do what their
//! array-of-structures siblings do, on the demo character's clips: sampling
//! a compressed clip bit for bit, blending (normalised, masked, rest-filled,
//! override and additive layers) and local-to-model up to float rounding.

mod support;

use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::soa::soa_weights;
use tromotion_core::*;

struct Demo {
    skeleton: Skeleton,
    clips: Vec<Clip>,
}

fn demo() -> Demo {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    Demo { skeleton: import.skeletons[0].skeleton.clone(), clips: import.clips.iter().map(|c| c.clip.clone()).collect() }
}

fn clip<'a>(d: &'a Demo, name: &str) -> &'a Clip {
    d.clips.iter().find(|c| c.name() == name).unwrap()
}

fn sample(d: &Demo, c: &Clip, t: f32) -> Vec<JointTransform> {
    let mut pose = d.skeleton.rest_pose().to_vec();
    SamplingJob { skeleton: &d.skeleton, clip: c, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::for_clip(c), output: &mut pose }.run().unwrap();
    pose
}

fn to_soa(pose: &[JointTransform]) -> Vec<SoaTransform> {
    let mut soa = vec![SoaTransform::IDENTITY; soa_block_count(pose.len())];
    pose_to_soa(pose, &mut soa).unwrap();
    soa
}

fn to_aos(soa: &[SoaTransform], joints: usize) -> Vec<JointTransform> {
    let mut pose = vec![JointTransform::identity(); joints];
    soa_to_pose(soa, &mut pose).unwrap();
    pose
}

/// Largest component difference of two poses (rotations up to sign).
fn pose_diff(a: &[JointTransform], b: &[JointTransform]) -> f32 {
    a.iter()
        .zip(b)
        .map(|(x, y)| {
            let q = if x.rotation.dot(y.rotation) < 0.0 { -y.rotation } else { y.rotation };
            (x.translation - y.translation).abs().max_element().max((x.scale - y.scale).abs().max_element()).max((x.rotation - q).length())
        })
        .fold(0.0, f32::max)
}

#[test]
fn compressed_soa_sampling_writes_the_same_pose_bit_for_bit() {
    let d = demo();
    let n = d.skeleton.joint_count();
    for c in &d.clips {
        let (packed, _) = compress_clip(c, &d.skeleton, &CompressionSettings::default()).unwrap();
        // One context through forward play at 60 Hz, reverse play, seeks and
        // a loop wrap: the decoded frames it keeps give the same bits as
        // decoding afresh.
        let mut context = CompressedSamplingContext::for_clip(&packed);
        let forward = (0..150).map(|i| i as f32 / 60.0);
        let reverse = (0..150).rev().map(|i| i as f32 / 60.0 + 0.004);
        let seeks = (0..60).map(|i| (i * 7919 % 101) as f32 / 100.0 * c.duration_seconds() - 0.1);
        for t in forward.chain(reverse).chain(seeks) {
            let mut aos = d.skeleton.rest_pose().to_vec();
            CompressedSamplingJob { skeleton: &d.skeleton, clip: &packed, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut aos }.run().unwrap();
            let mut soa = vec![SoaTransform::IDENTITY; soa_block_count(n)];
            CompressedSoaSamplingJob { skeleton: &d.skeleton, clip: &packed, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut context, output: &mut soa }.run().unwrap();
            assert_eq!(to_aos(&soa, n), aos, "{} at {t}", c.name());
            // Lanes past the last joint stay the identity.
            let last = soa.last().unwrap();
            for l in n % 4..4 {
                if n % 4 != 0 {
                    assert_eq!(last.lane::<GlamBackend>(l), JointTransform::identity());
                }
            }
        }
    }
    // Refusals: wrong block count, a non-finite time.
    let (packed, _) = compress_clip(&d.clips[0], &d.skeleton, &CompressionSettings::default()).unwrap();
    let mut short = vec![SoaTransform::IDENTITY; soa_block_count(n) - 1];
    let mut context = CompressedSamplingContext::new();
    let err = CompressedSoaSamplingJob { skeleton: &d.skeleton, clip: &packed, time_seconds: 0.0, loop_mode: LoopMode::Once, context: &mut context, output: &mut short }.run().unwrap_err();
    assert!(matches!(err, JobError::LengthMismatch { .. }), "{err:?}");
    let mut soa = vec![SoaTransform::IDENTITY; soa_block_count(n)];
    let err = CompressedSoaSamplingJob { skeleton: &d.skeleton, clip: &packed, time_seconds: f32::NAN, loop_mode: LoopMode::Once, context: &mut context, output: &mut soa }.run().unwrap_err();
    assert!(matches!(err, JobError::NonFinite { .. }), "{err:?}");
    // A context used with another clip starts over (no stale frames).
    let (other, _) = compress_clip(&d.clips[1], &d.skeleton, &CompressionSettings::default()).unwrap();
    for (clip, name) in [(&packed, d.clips[0].name()), (&other, d.clips[1].name()), (&packed, d.clips[0].name())] {
        let mut aos = d.skeleton.rest_pose().to_vec();
        CompressedSamplingJob { skeleton: &d.skeleton, clip, time_seconds: 0.25, loop_mode: LoopMode::Once, output: &mut aos }.run().unwrap();
        CompressedSoaSamplingJob { skeleton: &d.skeleton, clip, time_seconds: 0.25, loop_mode: LoopMode::Once, context: &mut context, output: &mut soa }.run().unwrap();
        assert_eq!(to_aos(&soa, n), aos, "{name} after switching clips");
    }
}

#[test]
fn soa_blending_matches_the_blending_job() {
    let d = demo();
    let n = d.skeleton.joint_count();
    let (walk, run, wave) = (sample(&d, clip(&d, "Walk"), 0.3), sample(&d, clip(&d, "Run"), 0.55), sample(&d, clip(&d, "Wave"), 0.7));
    let (sw, sr, sv) = (to_soa(&walk), to_soa(&run), to_soa(&wave));
    // An additive pose: a twist on every joint, a small offset and scale.
    let delta: Vec<JointTransform> = (0..n)
        .map(|j| JointTransform { translation: Vec3::new(0.01 * j as f32, 0.0, -0.02), rotation: Quat::from_rotation_x(0.05 * j as f32), scale: Vec3::splat(1.0 + 0.01 * j as f32) })
        .collect();
    let sd = to_soa(&delta);
    // Degenerate rotations: joint 5 a zero quaternion in both layers (the
    // identity comes out), joint 9 the same rotation with opposite signs.
    let (mut walk_bad, mut run_bad) = (walk.clone(), run.clone());
    walk_bad[5].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    run_bad[5].rotation = Quat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    run_bad[9].rotation = -walk_bad[9].rotation;
    let (swb, srb) = (to_soa(&walk_bad), to_soa(&run_bad));
    let mask: Vec<f32> = (0..n).map(|j| [0.0, 0.25, 1.0, 0.6][j % 4]).collect();
    let smask = soa_weights(&mask);
    let cases: Vec<(&str, Vec<BlendLayer>, Vec<SoaBlendLayer>, Vec<BlendLayer>, Vec<SoaBlendLayer>, Vec<BlendLayer>, Vec<SoaBlendLayer>)> = vec![
        ("two layers", vec![BlendLayer::new(&walk, 0.3), BlendLayer::new(&run, 0.7)], vec![SoaBlendLayer::new(&sw, 0.3), SoaBlendLayer::new(&sr, 0.7)], vec![], vec![], vec![], vec![]),
        (
            "two layers, degenerate rotations",
            vec![BlendLayer::new(&walk_bad, 0.4), BlendLayer::new(&run_bad, 0.6)],
            vec![SoaBlendLayer::new(&swb, 0.4), SoaBlendLayer::new(&srb, 0.6)],
            vec![],
            vec![],
            vec![],
            vec![],
        ),
        (
            "masked",
            vec![BlendLayer::new(&walk, 0.5), BlendLayer::masked(&wave, 1.0, &mask)],
            vec![SoaBlendLayer::new(&sw, 0.5), SoaBlendLayer::masked(&sv, 1.0, &smask)],
            vec![],
            vec![],
            vec![],
            vec![],
        ),
        ("rest fill", vec![BlendLayer::masked(&wave, 0.5, &mask)], vec![SoaBlendLayer::masked(&sv, 0.5, &smask)], vec![], vec![], vec![], vec![]),
        ("no weight", vec![BlendLayer::new(&walk, 0.0)], vec![SoaBlendLayer::new(&sw, 0.0)], vec![], vec![], vec![], vec![]),
        (
            "override and additive",
            vec![BlendLayer::new(&walk, 1.0)],
            vec![SoaBlendLayer::new(&sw, 1.0)],
            vec![BlendLayer::masked(&wave, 0.8, &mask)],
            vec![SoaBlendLayer::masked(&sv, 0.8, &smask)],
            vec![BlendLayer::new(&delta, 0.5), BlendLayer::masked(&delta, 1.0, &mask)],
            vec![SoaBlendLayer::new(&sd, 0.5), SoaBlendLayer::masked(&sd, 1.0, &smask)],
        ),
    ];
    for (name, layers, soa_layers, overrides, soa_overrides, additives, soa_additives) in &cases {
        let mut want = d.skeleton.rest_pose().to_vec();
        BlendingJob { skeleton: &d.skeleton, layers, overrides, additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut want }.run().unwrap();
        let mut got = vec![SoaTransform::IDENTITY; soa_block_count(n)];
        SoaBlendingJob { skeleton: &d.skeleton, layers: soa_layers, overrides: soa_overrides, additives: soa_additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut got }.run().unwrap();
        let diff = pose_diff(&to_aos(&got, n), &want);
        println!("{name}: largest difference {diff:.2e}");
        assert!(diff < 2e-6, "{name}: SoA blend differs from BlendingJob by {diff}");
        if *name == "two layers, degenerate rotations" {
            let got = to_aos(&got, n);
            assert_eq!(got[5].rotation, Quat::IDENTITY, "a zero sum becomes the identity");
            assert!(got[9].rotation.dot(walk[9].rotation).abs() > 1.0 - 1e-6, "opposite signs are one rotation");
        }
        if *name == "no weight" {
            assert_eq!(to_aos(&got, n), d.skeleton.rest_pose(), "no weight gives the rest pose");
        }
    }
    // Refusals: a negative weight, a short pose, NaN per-joint weights.
    let mut out = vec![SoaTransform::IDENTITY; soa_block_count(n)];
    let bad = [SoaBlendLayer::new(&sw, -1.0)];
    assert!(matches!(SoaBlendingJob { skeleton: &d.skeleton, layers: &bad, overrides: &[], additives: &[], threshold: 1e-4, output: &mut out }.run(), Err(JobError::BadWeight { .. })));
    let short = [SoaBlendLayer::new(&sw[1..], 1.0)];
    assert!(matches!(SoaBlendingJob { skeleton: &d.skeleton, layers: &short, overrides: &[], additives: &[], threshold: 1e-4, output: &mut out }.run(), Err(JobError::LengthMismatch { .. })));
    let nan = vec![tromotion_core::glam::Vec4::NAN; smask.len()];
    let masked = [SoaBlendLayer::masked(&sw, 1.0, &nan)];
    assert!(matches!(SoaBlendingJob { skeleton: &d.skeleton, layers: &masked, overrides: &[], additives: &[], threshold: 1e-4, output: &mut out }.run(), Err(JobError::BadWeight { .. })));
}

#[test]
fn soa_local_to_model_matches_the_job() {
    let d = demo();
    let n = d.skeleton.joint_count();
    for (name, t) in [("Walk", 0.3), ("Jump", 0.4), ("Wave", 1.1)] {
        let mut pose = sample(&d, clip(&d, name), t);
        // A non-uniform scale, so products must shear as the 4x4 job does.
        pose[1].scale = Vec3::new(1.0, 1.3, 0.8);
        let mut want = vec![Mat4::IDENTITY; n];
        LocalToModelJob { skeleton: &d.skeleton, input: &pose, output: &mut want }.run().unwrap();
        let mut got = vec![Mat4::IDENTITY; n];
        SoaLocalToModelJob { skeleton: &d.skeleton, input: &to_soa(&pose), output: &mut got }.run().unwrap();
        let diff = got.iter().zip(&want).map(|(a, b)| (*a - *b).to_cols_array().iter().fold(0.0f32, |m, v| m.max(v.abs()))).fold(0.0, f32::max);
        println!("{name}: largest matrix difference {diff:.2e}");
        assert!(diff < 1e-5, "{name}: SoA local-to-model differs by {diff}");
    }
    let mut got = vec![Mat4::IDENTITY; n - 1];
    let soa = to_soa(d.skeleton.rest_pose());
    assert!(matches!(SoaLocalToModelJob { skeleton: &d.skeleton, input: &soa, output: &mut got }.run(), Err(JobError::LengthMismatch { .. })));
}

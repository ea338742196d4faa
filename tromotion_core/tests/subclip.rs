//! Sub-clips by time and frame range play exactly like the original over the range.

mod support;

use support::*;
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::*;

fn mixed_clip() -> RawClip {
    let mut raw = RawClip::new("take", 3.0);
    let times = vec![0.0, 0.7, 1.3, 2.2, 3.0];
    raw.rotations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: times.clone(), values: times.iter().map(|t| Quat::from_rotation_z(*t)).collect() });
    raw.translations.push(RawTrack { joint: 1, interpolation: Interpolation::Step, times: times.clone(), values: times.iter().map(|t| Vec3::splat(*t)).collect() });
    // Cubic: [in, value, out] per key.
    let values = times.iter().flat_map(|t| [Vec3::new(1.0, -*t, 0.5), Vec3::new(t * t, *t, 1.0), Vec3::new(2.0, *t, -0.5)]).collect();
    raw.translations.push(RawTrack { joint: 2, interpolation: Interpolation::CubicSpline, times: times.clone(), values });
    raw.scales.push(RawTrack { joint: 2, interpolation: Interpolation::Linear, times: vec![1.0], values: vec![Vec3::splat(2.0)] });
    raw
}

fn close(a: &[JointTransform], b: &[JointTransform]) -> bool {
    a.iter().zip(b).all(|(a, b)| {
        (a.translation - b.translation).length() < 1e-4 && a.rotation.dot(b.rotation).abs() > 1.0 - 1e-6 && (a.scale - b.scale).length() < 1e-5
    })
}

#[test]
fn rejects_bad_ranges() {
    let raw = mixed_clip();
    for (s, e) in [(-0.1, 1.0), (1.0, 1.0), (2.0, 1.0), (0.0, 3.5), (f32::NAN, 1.0)] {
        assert!(matches!(raw.subclip_by_time("x", s, e), Err(ClipError::BadRange { .. })), "{s}..{e}");
    }
    assert!(matches!(raw.subclip_by_frames("x", 0, 10, 0.0), Err(ClipError::BadFrameRate { .. })));
    assert!(matches!(raw.subclip_by_frames("x", 0, 10, f32::NAN), Err(ClipError::BadFrameRate { .. })));
}

#[test]
fn subclip_by_time_matches_the_original() {
    let skeleton = chain(3);
    let raw = mixed_clip();
    let original = raw.build(3).unwrap();
    for (start, end) in [(0.0, 3.0), (0.5, 2.5), (0.7, 1.3), (1.0, 2.9), (0.1, 0.2)] {
        let sub = raw.subclip_by_time("part", start, end).unwrap();
        assert_eq!(sub.name, "part");
        assert!((sub.duration_seconds - (end - start)).abs() < 1e-6);
        let sub = sub.build(3).unwrap();
        for local in (0..40).map(|i| (end - start) * (i as f32 + 0.37) / 40.0).chain([0.0, end - start]) {
            let a = sample_fresh(&skeleton, &sub, local, LoopMode::Once);
            let b = sample_fresh(&skeleton, &original, start + local, LoopMode::Once);
            // STEP keys exactly at a cut: both sides agree by construction.
            assert!(close(&a, &b), "range {start}..{end}, t = {local}:\n{a:?}\n{b:?}");
        }
    }
}

#[test]
fn subclip_by_frames_splits_a_take_into_clips() {
    let skeleton = chain(3);
    let raw = mixed_clip();
    let original = raw.build(3).unwrap();
    // 30 fps: frames 0..=45 (0-1.5 s) and 45..=90 (1.5-3 s).
    let first = raw.subclip_by_frames("first", 0, 45, 30.0).unwrap().build(3).unwrap();
    let second = raw.subclip_by_frames("second", 45, 90, 30.0).unwrap().build(3).unwrap();
    assert!((first.duration_seconds() - 1.5).abs() < 1e-6);
    assert_eq!(second.duration_seconds(), 1.5);
    // Off-key times plus both cut points (exactly on a STEP key, rebased times
    // round differently from the original's, which is not what is tested here).
    for t in (0..30).map(|i| 1.5 * (i as f32 + 0.37) / 30.0).chain([0.0, 1.5]) {
        assert!(close(&sample_fresh(&skeleton, &first, t, LoopMode::Once), &sample_fresh(&skeleton, &original, t, LoopMode::Once)));
        let (a, b) = (sample_fresh(&skeleton, &second, t, LoopMode::Once), sample_fresh(&skeleton, &original, 1.5 + t, LoopMode::Once));
        assert!(close(&a, &b), "t = {t}:\n{a:?}\n{b:?}");
    }
}

//! Compressed clips: the error bound holds (measured independently of the
//! compressor's own bookkeeping), playback semantics match the exact clip,
//! constant tracks cost nothing, the file format round-trips and refuses
//! every truncation and corruption without panicking, and the shared
//! characters compress within the bound.

use std::path::PathBuf;
use tromotion_core::compress::{measure_error, CompressedClipFileError};
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::*;

fn chain(n: usize) -> Skeleton {
    let mut raw = RawSkeleton::<GlamBackend>::new();
    let mut parent = None;
    for i in 0..n {
        let t = if i == 0 { [0.0; 3] } else { [0.0, 0.25, 0.0] };
        parent = Some(raw.add_joint(format!("j{i}"), parent, JointTransform::from_arrays(t, [0.0, 0.0, 0.0, 1.0], [1.0; 3])));
    }
    raw.build().unwrap()
}

/// A 2-second clip at 30 Hz: every joint bends, the root moves and breathes.
fn wavy_clip(skeleton: &Skeleton, interpolation: Interpolation) -> Clip {
    let n = skeleton.joint_count();
    let mut raw = RawClip::<GlamBackend>::new("wavy", 2.0);
    let times: Vec<f32> = (0..=60).map(|i| i as f32 / 30.0).collect();
    let cubic = interpolation == Interpolation::CubicSpline;
    // Cubic keys get tangents from central differences (a smooth spline).
    let expand = |values: Vec<Quat>| -> Vec<Quat> {
        if !cubic {
            return values;
        }
        let dt = 1.0 / 30.0;
        (0..values.len())
            .flat_map(|k| {
                let (a, b) = (values[k.saturating_sub(1)], values[(k + 1).min(values.len() - 1)]);
                let b = if a.dot(b) < 0.0 { -b } else { b };
                let span = ((k + 1).min(values.len() - 1) - k.saturating_sub(1)) as f32 * dt;
                let tangent = Quat::from_vec4((glam::Vec4::from(b) - glam::Vec4::from(a)) / span);
                [tangent, values[k], tangent]
            })
            .collect()
    };
    for j in 0..n {
        let values = times.iter().map(|&t| Quat::from_rotation_z(0.6 * (3.0 * t + j as f32).sin()) * Quat::from_rotation_x(0.2 * t)).collect();
        raw.rotations.push(RawTrack { joint: j, interpolation, times: times.clone(), values: expand(values) });
    }
    let moves: Vec<Vec3> = times.iter().map(|&t| Vec3::new(t, 0.05 * (5.0 * t).sin(), 0.0)).collect();
    let moves = if !cubic {
        moves
    } else {
        (0..moves.len())
            .flat_map(|k| {
                let (a, b) = (moves[k.saturating_sub(1)], moves[(k + 1).min(moves.len() - 1)]);
                let tangent = (b - a) / (((k + 1).min(moves.len() - 1) - k.saturating_sub(1)) as f32 / 30.0);
                [tangent, moves[k], tangent]
            })
            .collect()
    };
    raw.translations.push(RawTrack { joint: 0, interpolation, times: times.clone(), values: moves });
    // A constant track equal to the rest pose and one that is not.
    raw.translations.push(RawTrack { joint: 1, interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![Vec3::new(0.0, 0.25, 0.0); 2] });
    raw.scales.push(RawTrack { joint: 2, interpolation: Interpolation::Linear, times: vec![0.0, 2.0], values: vec![Vec3::splat(1.5); 2] });
    raw.events.push(ClipEvent::new("step", 0.5));
    raw.curves.push(RawFloatCurve { name: "plant".into(), interpolation: Interpolation::Linear, times: vec![0.0, 2.0], values: vec![0.0, 1.0] });
    raw.loop_mode = LoopMode::Repeat;
    raw.build(n).unwrap()
}

fn sample_exact(skeleton: &Skeleton, clip: &Clip, t: f32, mode: LoopMode) -> Vec<JointTransform> {
    let mut pose = skeleton.rest_pose().to_vec();
    SamplingJob { skeleton, clip, time_seconds: t, loop_mode: mode, context: &mut SamplingContext::for_clip(clip), output: &mut pose }.run().unwrap();
    pose
}

fn sample_compressed(skeleton: &Skeleton, clip: &CompressedClip, t: f32, mode: LoopMode) -> Vec<JointTransform> {
    let mut pose = skeleton.rest_pose().to_vec();
    CompressedSamplingJob { skeleton, clip, time_seconds: t, loop_mode: mode, output: &mut pose }.run().unwrap();
    pose
}

/// `clip` at `t` (looping) through the structure-of-arrays sampler and its
/// frame cache, back in array-of-structures form.
fn sample_soa(skeleton: &Skeleton, clip: &CompressedClip, t: f32, context: &mut CompressedSamplingContext, soa: &mut [SoaTransform]) -> Vec<JointTransform> {
    CompressedSoaSamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Repeat, context, output: soa }.run().unwrap();
    let mut pose = skeleton.rest_pose().to_vec();
    soa_to_pose(soa, &mut pose).unwrap();
    pose
}

/// The reason a file was refused as corrupted (panics on any other outcome).
fn invalid_reason(read: Result<CompressedClip, CompressedClipFileError>) -> String {
    match read {
        Err(CompressedClipFileError::Invalid { reason }) => reason,
        other => panic!("expected a corrupted-file error, got {other:?}"),
    }
}

/// The worst model-space joint position difference between two poses.
fn position_error(skeleton: &Skeleton, a: &[JointTransform], b: &[JointTransform]) -> f32 {
    let n = skeleton.joint_count();
    let (mut ma, mut mb) = (vec![glam::Mat4::IDENTITY; n], vec![glam::Mat4::IDENTITY; n]);
    LocalToModelJob { skeleton, input: a, output: &mut ma }.run().unwrap();
    LocalToModelJob { skeleton, input: b, output: &mut mb }.run().unwrap();
    ma.iter().zip(&mb).map(|(x, y)| (x.w_axis - y.w_axis).length()).fold(0.0, f32::max)
}

#[test]
fn error_bound_holds_between_frames_and_keys() {
    let skeleton = chain(6);
    for interpolation in [Interpolation::Linear, Interpolation::CubicSpline] {
        let clip = wavy_clip(&skeleton, interpolation);
        let settings = CompressionSettings::default();
        let (compressed, report) = compress_clip(&clip, &skeleton, &settings).unwrap();
        assert!(report.precision_met, "{interpolation:?}: {report:?}");
        // The compressor's own report agrees with an independent measurement...
        let measured = measure_error(&clip, &compressed, &skeleton, settings.shell_distance_m).unwrap();
        assert!(measured.max_error_m <= settings.precision_m, "{measured:?}");
        // ...and with joint positions sampled at times no check used.
        for i in 0..997 {
            let t = i as f32 * 2.0 / 997.0 + 1e-3;
            let e =
                position_error(&skeleton, &sample_exact(&skeleton, &clip, t, LoopMode::Once), &sample_compressed(&skeleton, &compressed, t, LoopMode::Once));
            assert!(e <= settings.precision_m, "{interpolation:?} t={t}: {e}");
        }
        // Cubic keys store three values each; linear ones one.
        let factor = if interpolation == Interpolation::Linear { 2 } else { 1 };
        assert!(compressed.memory_bytes() * factor < clip.memory_bytes(), "{} vs {}", compressed.memory_bytes(), clip.memory_bytes());
        if interpolation == Interpolation::Linear {
            assert_eq!(compressed.sample_rate_hz(), 30.0, "the key grid is kept");
        }
    }
}

#[test]
fn a_looser_bound_gives_a_smaller_clip() {
    let skeleton = chain(6);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let mut sizes = Vec::new();
    for precision_m in [1e-5, 1e-4, 1e-3, 1e-2] {
        let settings = CompressionSettings { precision_m, ..Default::default() };
        let (compressed, report) = compress_clip(&clip, &skeleton, &settings).unwrap();
        assert!(report.error.max_error_m <= precision_m, "{precision_m}: {report:?}");
        sizes.push(compressed.memory_bytes());
    }
    assert!(sizes.windows(2).all(|w| w[1] < w[0]), "{sizes:?}");
}

#[test]
fn constant_tracks_are_stored_once_or_not_at_all() {
    let skeleton = chain(6);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let (compressed, report) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    assert_eq!(report.dropped_tracks, 1, "the rest-pose translation is dropped");
    assert_eq!(report.constant_tracks, 1, "the constant scale is kept once");
    assert_eq!(compressed.animated_track_count(), 7);
    let pose = sample_compressed(&skeleton, &compressed, 1.3, LoopMode::Once);
    assert_eq!(pose[2].scale, Vec3::splat(1.5));
    assert_eq!(pose[1].translation, Vec3::new(0.0, 0.25, 0.0));
}

#[test]
fn loop_modes_reverse_play_and_seeks_match_the_exact_clip() {
    let skeleton = chain(4);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let (compressed, _) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    for mode in [LoopMode::Once, LoopMode::Repeat, LoopMode::PingPong] {
        // Forward, backward and scattered times, past both ends.
        let times =
            (0..300).map(|i| i as f32 / 60.0 - 0.5).chain((0..300).rev().map(|i| i as f32 / 60.0)).chain((0..100).map(|i| (i * 37 % 100) as f32 * 0.07));
        for t in times {
            let e = position_error(&skeleton, &sample_exact(&skeleton, &clip, t, mode), &sample_compressed(&skeleton, &compressed, t, mode));
            assert!(e <= 1e-4, "{mode:?} t={t}: {e}");
        }
    }
    // Same time, same pose, whatever was sampled before (no hidden state).
    let a = sample_compressed(&skeleton, &compressed, 0.77, LoopMode::Once);
    let _ = sample_compressed(&skeleton, &compressed, 1.9, LoopMode::Once);
    assert_eq!(a, sample_compressed(&skeleton, &compressed, 0.77, LoopMode::Once));
    assert_eq!(compressed.events(), clip.events());
    assert_eq!(compressed.curves()[0].sample(1.0), 0.5);
    assert_eq!(compressed.loop_mode(), LoopMode::Repeat);
}

#[test]
fn step_tracks_hold_their_keys() {
    let skeleton = chain(2);
    let mut raw = RawClip::<GlamBackend>::new("steps", 1.0);
    let times: Vec<f32> = (0..=10).map(|i| i as f32 / 10.0).collect();
    let values = times.iter().map(|&t| Vec3::new((t * 10.0).round() * 0.1, 0.0, 0.0)).collect();
    raw.translations.push(RawTrack { joint: 1, interpolation: Interpolation::Step, times, values });
    let clip = raw.build(2).unwrap();
    let (compressed, report) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    assert!(report.precision_met, "{report:?}");
    for (t, x) in [(0.0, 0.0), (0.05, 0.0), (0.0999, 0.0), (0.1, 0.1), (0.55, 0.5), (0.99, 0.9), (1.0, 1.0), (3.0, 1.0)] {
        let pose = sample_compressed(&skeleton, &compressed, t, LoopMode::Once);
        assert!((pose[1].translation.x - x).abs() < 1e-4, "t={t}: {}", pose[1].translation.x);
    }
}

#[test]
fn a_dense_resample_goes_back_to_its_source_rate() {
    let skeleton = chain(5);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    // The 30 Hz clip resampled at 120 Hz (linear keys of linear motion).
    let dense: Vec<f32> = (0..=240).map(|i| i as f32 / 120.0).collect();
    let dense_clip = rekeyed(&skeleton, &clip, &dense);
    let (compressed, report) = compress_clip(&dense_clip, &skeleton, &CompressionSettings::default()).unwrap();
    assert!(report.precision_met, "{report:?}");
    assert!(compressed.sample_rate_hz() <= 30.0, "{report:?}");
    // (The exact clip stores its tracks' shared key times once.)
    assert!(compressed.memory_bytes() * 8 < dense_clip.memory_bytes(), "{} vs {}", compressed.memory_bytes(), dense_clip.memory_bytes());
}

/// The 30 Hz clip resampled at 72 Hz: no lower uniform rate holds its
/// corners (30 Hz keys fall between 72 Hz samples), so the compressor
/// keeps only the frames where some track bends, at their times.
#[test]
fn frames_where_every_track_moves_straight_are_left_out() {
    let skeleton = chain(5);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let dense: Vec<f32> = (0..=144).map(|i| i as f32 / 72.0).collect();
    let dense_clip = rekeyed(&skeleton, &clip, &dense);
    let settings = CompressionSettings::default();
    let (compressed, report) = compress_clip(&dense_clip, &skeleton, &settings).unwrap();
    assert!(report.precision_met, "{report:?}");
    assert!(compressed.has_frame_times(), "{report:?}");
    // Each 30 Hz corner keeps at most the two 72 Hz samples around it.
    assert!(compressed.frame_count() <= 2 * 61 && compressed.frame_count() < dense.len() * 85 / 100, "{report:?}");
    let measured = measure_error(&dense_clip, &compressed, &skeleton, settings.shell_distance_m).unwrap();
    assert!(measured.max_error_m <= settings.precision_m, "{measured:?}");
    for t in (0..500).map(|i| i as f32 / 250.0) {
        let e = position_error(&skeleton, &sample_exact(&skeleton, &dense_clip, t, LoopMode::Once), &sample_compressed(&skeleton, &compressed, t, LoopMode::Once));
        assert!(e <= settings.precision_m, "t={t}: {e}");
    }
    // A held pose still gets a frame every 64 at most.
    let mut still = dense_clip.to_raw();
    for track in &mut still.rotations {
        let first = track.values[0];
        track.values.iter_mut().for_each(|v| *v = first * Quat::from_rotation_y(1e-9));
        track.values[72] = first * Quat::from_rotation_y(0.3);
    }
    for track in &mut still.translations {
        let first = track.values[0];
        track.values.iter_mut().for_each(|v| *v = first);
    }
    let still = still.build(skeleton.joint_count()).unwrap();
    let (compressed, report) = compress_clip(&still, &skeleton, &settings).unwrap();
    assert!(report.precision_met, "{report:?}");
    assert!(compressed.frame_count() < 12, "{report:?}");
}

/// `clip` resampled at `times` (every track keyed there, linearly).
fn rekeyed(skeleton: &Skeleton, clip: &Clip, times: &[f32]) -> Clip {
    let mut raw = clip.to_raw();
    let mut context = SamplingContext::for_clip(clip);
    let poses: Vec<Vec<JointTransform>> = times
        .iter()
        .map(|&t| {
            let mut pose = skeleton.rest_pose().to_vec();
            SamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run().unwrap();
            pose
        })
        .collect();
    for track in &mut raw.rotations {
        track.times = times.to_vec();
        track.values = poses.iter().map(|p| p[track.joint].rotation).collect();
    }
    for track in raw.translations.iter_mut().filter(|t| t.joint == 0) {
        track.times = times.to_vec();
        track.values = poses.iter().map(|p| p[track.joint].translation).collect();
    }
    raw.build(skeleton.joint_count()).unwrap()
}

/// A 30 Hz clip with one 0.137 s gap: the keys after it lie on no grid of
/// at most 240 Hz, so uniform frames would need the highest rate; the
/// frames sit at the key times instead, and every way of playing them
/// (forward, reverse, seeks, structure-of-arrays with its frame cache, a
/// file round trip) agrees with the exact clip within the bound.
#[test]
fn off_grid_keys_become_frames_at_the_key_times() {
    let skeleton = chain(5);
    let mut times: Vec<f32> = (0..=24).map(|i| i as f32 / 30.0).collect();
    times.extend((0..=30).map(|i| 0.8 + 0.137 + i as f32 / 30.0));
    let duration = *times.last().unwrap();
    let source = wavy_clip(&skeleton, Interpolation::Linear);
    let clip = rekeyed(&skeleton, &source, &times);
    assert_eq!(clip.duration_seconds(), 2.0, "the source's duration is kept");
    let settings = CompressionSettings::default();
    let (compressed, report) = compress_clip(&clip, &skeleton, &settings).unwrap();
    assert!(report.precision_met && report.key_times && compressed.has_frame_times(), "{report:?}");
    // The key times, the constant track's key at 1 s and the clip's end
    // (2 s, after the last key).
    assert_eq!(compressed.frame_count(), times.len() + 2, "{report:?}");
    assert!(duration < 2.0);
    let measured = measure_error(&clip, &compressed, &skeleton, settings.shell_distance_m).unwrap();
    assert!(measured.max_error_m <= settings.precision_m, "{measured:?}");
    let mut context = CompressedSamplingContext::for_clip(&compressed);
    let mut soa = skeleton.rest_pose_soa().to_vec();
    // Forward, then backward, then scattered seeks, looping past the end.
    let forward = (0..700).map(|i| i as f32 / 300.0);
    let backward = (0..700).rev().map(|i| i as f32 / 300.0);
    let seeks = (0..300).map(|i| ((i * 7919) % 1000) as f32 * 0.0043);
    for t in forward.chain(backward).chain(seeks) {
        let (exact, packed) = (sample_exact(&skeleton, &clip, t, LoopMode::Repeat), sample_compressed(&skeleton, &compressed, t, LoopMode::Repeat));
        let e = position_error(&skeleton, &exact, &packed);
        assert!(e <= settings.precision_m, "t={t}: {e}");
        assert_eq!(sample_soa(&skeleton, &compressed, t, &mut context, &mut soa), packed, "t={t}: SoA with its frame cache");
    }
    let back = CompressedClip::from_bytes(&compressed.to_bytes()).unwrap();
    assert_eq!(back, compressed);
    assert!(back.has_frame_times());
    // Uniform frames would have needed 240 Hz (481 frames) and still miss
    // the keys after the gap; these take half the exact clip's bytes.
    assert!(compressed.memory_bytes() * 2 < clip.memory_bytes(), "{} vs {}", compressed.memory_bytes(), clip.memory_bytes());
}

/// Files of format version 1 (uniform frames only, no frame time list) are
/// still read; a frame time list that is not strictly increasing from 0 to
/// the clip's end is refused.
/// Every joint of `skeleton` turns `base` radians about z, wobbling 0.3 rad
/// about z and 0.2 rad about x (30 Hz keys, 2 s).
fn wobble_clip(skeleton: &Skeleton, base: f32) -> Clip {
    let mut raw = RawClip::<GlamBackend>::new("wobble", 2.0);
    let times: Vec<f32> = (0..=60).map(|i| i as f32 / 30.0).collect();
    for j in 0..skeleton.joint_count() {
        let values = times
            .iter()
            .map(|&t| Quat::from_rotation_z(base + 0.3 * (3.0 * t + j as f32).sin()) * Quat::from_rotation_x(0.2 * (2.0 * t).cos()))
            .collect();
        raw.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values });
    }
    raw.build(skeleton.joint_count()).unwrap()
}

#[test]
fn joints_turned_half_way_round_drop_another_component_than_w() {
    // Legs pointing down from the hips: rotations near 180°, where `w`
    // crosses 0. Rebuilding such a `w` from quantised x, y, z needs raw
    // bits; dropping z instead (near 1 throughout) costs what the same
    // wobble around the identity costs.
    let skeleton = chain(5);
    let settings = CompressionSettings::default();
    let (half_turn, near_identity) = (wobble_clip(&skeleton, std::f32::consts::PI), wobble_clip(&skeleton, 0.0));
    let (compressed, report) = compress_clip(&half_turn, &skeleton, &settings).unwrap();
    let (reference, _) = compress_clip(&near_identity, &skeleton, &settings).unwrap();
    assert!(report.precision_met, "{report:?}");
    let measured = measure_error(&half_turn, &compressed, &skeleton, settings.shell_distance_m).unwrap();
    assert!(measured.max_error_m <= settings.precision_m, "{measured:?}");
    let highest = compressed.bit_rates().max().unwrap();
    assert!(highest <= 16, "highest bit rate {highest}: {report:?}");
    assert!(
        compressed.memory_bytes() * 4 <= reference.memory_bytes() * 5,
        "half turns {} B, the same wobble near the identity {} B",
        compressed.memory_bytes(),
        reference.memory_bytes()
    );
    // Both samplers put the components back in place.
    let mut context = CompressedSamplingContext::for_clip(&compressed);
    let mut soa = skeleton.rest_pose_soa().to_vec();
    for t in (0..400).map(|i| i as f32 / 190.0) {
        let (exact, packed) = (sample_exact(&skeleton, &half_turn, t, LoopMode::Repeat), sample_compressed(&skeleton, &compressed, t, LoopMode::Repeat));
        assert!(position_error(&skeleton, &exact, &packed) <= settings.precision_m, "t={t}");
        for (e, p) in exact.iter().zip(&packed) {
            assert!(e.rotation.dot(p.rotation).abs() > 1.0 - 1e-6, "t={t}: {:?} vs {:?}", e.rotation, p.rotation);
        }
        assert_eq!(sample_soa(&skeleton, &compressed, t, &mut context, &mut soa), packed, "t={t}: SoA");
    }
    // The file keeps the choice; a version-2 file cannot hold it.
    let bytes = compressed.to_bytes();
    assert_eq!(CompressedClip::from_bytes(&bytes).unwrap(), compressed);
    let mut v2 = bytes.clone();
    v2[8..12].copy_from_slice(&2u32.to_le_bytes());
    let reason = invalid_reason(CompressedClip::from_bytes(&reseal(v2)));
    assert!(reason.contains("track flags"), "{reason}");
}

/// A hand-keyed jump on a chain: the root's height a `CUBICSPLINE` with
/// real velocities as tangents (5 m/s at take-off), joint 2 a cubic
/// rotation through five key poses, joint 1 bending `LINEAR` at 20 Hz.
fn hand_keyed_jump(skeleton: &Skeleton) -> Clip {
    let keys = [0.0f32, 0.35, 0.45, 0.65, 0.9, 1.2];
    let (height, velocity) = ([0.0f32, -0.25, 0.0, 0.5, 0.0, 0.0], [0.0f32, 0.0, 5.0, 0.0, -4.0, 0.0]);
    let mut raw = RawClip::<GlamBackend>::new("jump", 1.2);
    let hips = (0..keys.len()).flat_map(|k| [Vec3::new(0.0, velocity[k], 0.0), Vec3::new(0.0, height[k], 0.0), Vec3::new(0.0, velocity[k], 0.0)]).collect();
    raw.translations.push(RawTrack { joint: 0, interpolation: Interpolation::CubicSpline, times: keys.to_vec(), values: hips });
    let arm = |k: usize| Quat::from_rotation_x([0.5f32, -0.8, 1.2, 0.3, 0.1, 0.5][k]) * Quat::from_rotation_z(0.3 * k as f32);
    let arms = (0..keys.len()).flat_map(|k| [Quat::from_xyzw(0.0, 0.0, 0.0, 0.0), arm(k), Quat::from_xyzw(0.0, 0.0, 0.0, 0.0)]).collect();
    raw.rotations.push(RawTrack { joint: 2, interpolation: Interpolation::CubicSpline, times: keys.to_vec(), values: arms });
    let times: Vec<f32> = (0..=24).map(|i| i as f32 / 20.0).collect();
    let bend = times.iter().map(|&t| Quat::from_rotation_x(0.4 * (4.0 * t).sin())).collect();
    raw.rotations.push(RawTrack { joint: 1, interpolation: Interpolation::Linear, times, values: bend });
    raw.build(skeleton.joint_count()).unwrap()
}

#[test]
fn hand_keyed_cubic_splines_keep_their_keys() {
    // Linear frames follow the take-off's 50 m/s² only at hundreds of
    // frames per second; the spline's own keys cost a few hundred bytes
    // and sample exactly.
    let skeleton = chain(4);
    let settings = CompressionSettings::default();
    let clip = hand_keyed_jump(&skeleton);
    let (compressed, report) = compress_clip(&clip, &skeleton, &settings).unwrap();
    assert!(report.precision_met, "{report:?}");
    assert_eq!((compressed.spline_track_count(), report.spline_tracks, report.animated_tracks), (2, 2, 1), "{report:?}");
    assert!(compressed.sample_rate_hz() <= 20.0, "the linear track's own rate: {report:?}");
    assert!(compressed.memory_bytes() < clip.memory_bytes(), "{} B compressed, {} B exact", compressed.memory_bytes(), clip.memory_bytes());
    let parts = compressed.memory_breakdown();
    assert!(parts.splines > 0 && parts.total() == compressed.memory_bytes(), "{parts:?}");
    let measured = measure_error(&clip, &compressed, &skeleton, settings.shell_distance_m).unwrap();
    assert!(measured.max_error_m <= settings.precision_m, "{measured:?}");
    // The spline joints are the exact sampler's, bit for bit, through all
    // three samplers (before the first key and after the last too).
    let mut context = CompressedSamplingContext::for_clip(&compressed);
    let mut soa = skeleton.rest_pose_soa().to_vec();
    for t in (0..300).map(|i| i as f32 / 240.0 - 0.05) {
        let (exact, packed) = (sample_exact(&skeleton, &clip, t, LoopMode::Once), sample_compressed(&skeleton, &compressed, t, LoopMode::Once));
        assert_eq!((exact[0].translation, exact[2].rotation), (packed[0].translation, packed[2].rotation), "t={t}");
        assert!(position_error(&skeleton, &exact, &packed) <= settings.precision_m, "t={t}");
        let t_loop = t.rem_euclid(compressed.duration_seconds());
        assert_eq!(sample_soa(&skeleton, &compressed, t_loop, &mut context, &mut soa), sample_compressed(&skeleton, &compressed, t_loop, LoopMode::Repeat), "t={t}: SoA");
    }
    // The same splines keyed densely (smooth tangents at 30 Hz) are
    // cheaper as frames: the compressor keeps frames there.
    let dense = wavy_clip(&chain(4), Interpolation::CubicSpline);
    let (dense_compressed, dense_report) = compress_clip(&dense, &chain(4), &settings).unwrap();
    assert!(dense_report.precision_met && dense_compressed.spline_track_count() == 0, "{dense_report:?}");

    // The file keeps the keys; a version-4 file has no room for them; a
    // forged key table is refused by name.
    let bytes = compressed.to_bytes();
    assert_eq!(CompressedClip::from_bytes(&bytes).unwrap(), compressed);
    let mut v4 = bytes.clone();
    v4[8..12].copy_from_slice(&4u32.to_le_bytes());
    assert!(CompressedClip::from_bytes(&reseal(v4)).is_err(), "a version-4 reader stops before the spline table");
    // The shared key times: their list (length 6) sits right after the last spline track.
    let times: Vec<u8> = 6u32.to_le_bytes().into_iter().chain([0.0f32, 0.35, 0.45, 0.65, 0.9, 1.2].iter().flat_map(|t| t.to_le_bytes())).collect();
    let at = bytes.windows(times.len()).rposition(|w| w == times.as_slice()).expect("the key time list") + 4;
    let forge = |edit: &dyn Fn(&mut Vec<u8>)| {
        let mut b = bytes.clone();
        edit(&mut b);
        invalid_reason(CompressedClip::from_bytes(&reseal(b)))
    };
    let backwards = forge(&|b: &mut Vec<u8>| b[at + 4..at + 8].copy_from_slice(&0.9f32.to_le_bytes()));
    assert!(backwards.contains("spline track") && backwards.contains("does not follow"), "{backwards}");
    let late = forge(&|b: &mut Vec<u8>| b[at + 20..at + 24].copy_from_slice(&9.0f32.to_le_bytes()));
    assert!(late.contains("outside"), "{late}");
    // The last track's key count (joint u16, property u8, first time u32, then the count).
    let many = forge(&|b: &mut Vec<u8>| b[at - 4 - 15 + 7..at - 4 - 15 + 11].copy_from_slice(&1000u32.to_le_bytes()));
    assert!(many.contains("pass the"), "{many}");
}

#[test]
fn version_one_files_are_read_and_bad_frame_times_refused() {
    let skeleton = chain(4);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let (compressed, _) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    assert!(!compressed.has_frame_times());
    let bytes = compressed.to_bytes();
    // The frame time list follows name, duration, joint count, rate, frames.
    let at = 28 + 4 + compressed.name().len() + 4 + 2 + 4 + 4;
    assert_eq!(bytes[at..at + 4], [0, 0, 0, 0], "an empty list for uniform frames");
    let mut v1 = bytes.clone();
    v1.drain(at..at + 4);
    // Nor the spline table of version 7 (three empty lists at the end).
    assert_eq!(v1[v1.len() - 12..], [0; 12]);
    v1.truncate(v1.len() - 12);
    v1[8..12].copy_from_slice(&1u32.to_le_bytes());
    assert_eq!(CompressedClip::from_bytes(&reseal(v1)).unwrap(), compressed);
    // A version-4 file is this one without the spline table.
    let mut v4 = bytes[..bytes.len() - 12].to_vec();
    v4[8..12].copy_from_slice(&4u32.to_le_bytes());
    assert_eq!(CompressedClip::from_bytes(&reseal(v4)).unwrap(), compressed);
    // A forged list: the right length, but times that go backwards, miss
    // the end, are NaN or do not start at 0.
    let frames = compressed.frame_count();
    let good: Vec<f32> = (0..frames).map(|i| if i + 1 == frames { compressed.duration_seconds() } else { i as f32 / compressed.sample_rate_hz() }).collect();
    let forge = |times: &[f32]| {
        let mut b = bytes.clone();
        let list: Vec<u8> = (times.len() as u32).to_le_bytes().into_iter().chain(times.iter().flat_map(|t| t.to_le_bytes())).collect();
        b.splice(at..at + 4, list);
        CompressedClip::from_bytes(&reseal(b))
    };
    let read = forge(&good).unwrap();
    assert!(read.has_frame_times());
    let mut pose = skeleton.rest_pose().to_vec();
    CompressedSamplingJob { skeleton: &skeleton, clip: &read, time_seconds: 0.71, loop_mode: LoopMode::Once, output: &mut pose }.run().unwrap();
    assert_eq!(pose, sample_compressed(&skeleton, &compressed, 0.71, LoopMode::Once), "a table of the grid's own times plays the same");
    let mut backwards = good.clone();
    backwards.swap(3, 4);
    let mut late_start = good.clone();
    late_start[0] = 0.01;
    let mut short_end = good.clone();
    *short_end.last_mut().unwrap() -= 0.01;
    let mut nan = good.clone();
    nan[5] = f32::NAN;
    for (what, times) in [("backwards", backwards), ("late start", late_start), ("short end", short_end), ("NaN", nan), ("too short", good[1..].to_vec())] {
        let reason = invalid_reason(forge(&times));
        assert!(reason.contains("frame time"), "{what}: {reason}");
    }
}

#[test]
fn additive_clips_stay_additive() {
    let skeleton = chain(4);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let additive = clip.to_raw().make_additive(&skeleton, AdditiveReference::RestPose);
    let additive = additive.unwrap().build(skeleton.joint_count()).unwrap();
    let (compressed, report) = compress_clip(&additive, &skeleton, &CompressionSettings::default()).unwrap();
    assert!(compressed.is_additive() && report.precision_met, "{report:?}");
    for i in 0..50 {
        let t = i as f32 * 0.04;
        let (a, b) = (sample_exact(&skeleton, &additive, t, LoopMode::Once), sample_compressed(&skeleton, &compressed, t, LoopMode::Once));
        for (x, y) in a.iter().zip(&b) {
            assert!(x.translation.distance(y.translation) < 1e-4 && x.rotation.dot(y.rotation).abs() > 1.0 - 1e-6, "t={t}");
        }
    }
}

#[test]
fn bad_inputs_are_typed_errors() {
    let skeleton = chain(3);
    let clip = wavy_clip(&chain(6), Interpolation::Linear);
    assert!(matches!(compress_clip(&clip, &skeleton, &CompressionSettings::default()), Err(compress::CompressError::SkeletonMismatch { .. })));
    let skeleton = chain(6);
    for bad in [f32::NAN, 0.0, -1.0, f32::INFINITY] {
        let settings = CompressionSettings { precision_m: bad, ..Default::default() };
        assert!(matches!(compress_clip(&clip, &skeleton, &settings), Err(compress::CompressError::BadSettings { what: "precision_m", .. })));
    }
    // A clip whose frames could pass 2^32 bits is refused before any work.
    let mut long = RawClip::<GlamBackend>::new("eleven days", 1e6);
    long.rotations.push(RawTrack { joint: 1, interpolation: Interpolation::Linear, times: vec![0.0, 1e6], values: vec![Quat::IDENTITY, Quat::from_rotation_x(1.0)] });
    let long = long.build(6).unwrap();
    match compress_clip(&long, &skeleton, &CompressionSettings::default()) {
        Err(e @ compress::CompressError::TooLarge { .. }) => assert!(e.to_string().contains("sub_clip"), "{e}"),
        other => panic!("{other:?}"),
    }
    let (compressed, _) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    let mut pose = chain(3).rest_pose().to_vec();
    let job = CompressedSamplingJob { skeleton: &chain(3), clip: &compressed, time_seconds: 0.0, loop_mode: LoopMode::Once, output: &mut pose };
    assert!(matches!(job.run(), Err(JobError::SkeletonMismatch { .. })));
    let mut pose = skeleton.rest_pose().to_vec();
    let job = CompressedSamplingJob { skeleton: &skeleton, clip: &compressed, time_seconds: f32::NAN, loop_mode: LoopMode::Once, output: &mut pose };
    assert!(matches!(job.run(), Err(JobError::NonFinite { .. })));
}

#[test]
fn files_round_trip_and_refuse_truncation_and_corruption() {
    let skeleton = chain(6);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let (compressed, _) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    let bytes = compressed.to_bytes();
    let back = CompressedClip::from_bytes(&bytes).unwrap();
    assert_eq!(back, compressed);
    assert!(bytes.len() < clip.memory_bytes() / 2, "{} bytes on disk", bytes.len());
    for len in 0..bytes.len() {
        assert!(CompressedClip::from_bytes(&bytes[..len]).is_err(), "truncated at {len}");
    }
    // Every single-bit flip is caught (the checksum covers the payload, the
    // header fields are checked one by one).
    for i in 0..bytes.len() {
        let mut b = bytes.clone();
        b[i] ^= 1 << (i % 8);
        assert!(CompressedClip::from_bytes(&b).is_err(), "flip at byte {i}");
    }
    assert!(matches!(CompressedClip::from_bytes(b"hello"), Err(CompressedClipFileError::BadMagic)));
    let mut future = bytes.clone();
    future[8] = 9;
    assert!(matches!(CompressedClip::from_bytes(&future), Err(CompressedClipFileError::UnsupportedVersion { found: 9, .. })));
    let dir = std::env::temp_dir().join(format!("tromotion-compress-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("wavy.troclip");
    compressed.write_file(&path).unwrap();
    assert_eq!(CompressedClip::read_file(&path).unwrap(), compressed);
    match CompressedClip::read_file(dir.join("missing.troclip")) {
        Err(CompressedClipFileError::Io { path, .. }) => assert!(path.ends_with("missing.troclip")),
        other => panic!("{other:?}"),
    }
    std::fs::remove_dir_all(&dir).unwrap();
}

/// `bytes` (a compressed clip file) with its payload length and checksum
/// recomputed, so that a forged payload reaches the reader's own checks.
fn reseal(mut b: Vec<u8>) -> Vec<u8> {
    let payload_len = (b.len() - 28) as u64;
    b[12..20].copy_from_slice(&payload_len.to_le_bytes());
    let h = b[28..].iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| (h ^ x as u64).wrapping_mul(0x0000_0100_0000_01b3));
    b[20..28].copy_from_slice(&h.to_le_bytes());
    b
}

/// Structurally valid payloads with wrong contents (checksums recomputed):
/// every rule the sampler relies on is checked by the reader.
#[test]
fn forged_payloads_are_refused() {
    let skeleton = chain(6);
    let clip = wavy_clip(&skeleton, Interpolation::Linear);
    let (compressed, _) = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap();
    let bytes = compressed.to_bytes();
    let mut rng = 0x1234_5678u64;
    let mut refused = 0;
    for i in 0..4000 {
        rng = rng.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let mut b = bytes.clone();
        let at = 28 + (rng >> 33) as usize % (b.len() - 28);
        b[at] = (rng >> 20) as u8;
        if i % 3 == 0 {
            b.truncate(at + 1);
        }
        match CompressedClip::from_bytes(&reseal(b)) {
            Err(_) => refused += 1,
            // Accepted: it must sample without panicking.
            Ok(c) => {
                let mut pose = skeleton.rest_pose().to_vec();
                let _ = CompressedSamplingJob { skeleton: &skeleton, clip: &c, time_seconds: 0.3, loop_mode: LoopMode::Repeat, output: &mut pose }.run();
            }
        }
    }
    assert!(refused > 1000, "{refused}");
}

fn shared_assets() -> Option<PathBuf> {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../shared/assets");
    if dir.join("Fox.glb").exists() {
        return Some(dir);
    }
    if std::env::var("CI").is_ok_and(|v| v == "true") {
        panic!("CI=true but ../shared/assets is missing: CI must run with ../shared beside the checkout");
    }
    println!("SKIPPED: ../shared/assets not found (optional outside CI)");
    None
}

#[test]
#[cfg(feature = "gltf")]
fn shared_characters_compress_within_the_bound() {
    let Some(dir) = shared_assets() else { return };
    let settings = CompressionSettings::default();
    let (mut gltf_total, mut compressed_total) = (0usize, 0usize);
    for asset in ["RobotExpressive.glb", "Fox.glb", "Alien_Scolitex.glb", "RiggedFigure.glb", "girl.glb", "SimpleSkin.glb"] {
        let import = gltf::import_file::<GlamBackend>(dir.join(asset), &gltf::ImportOptions::default()).unwrap();
        for c in import.clips.iter().filter(|c| c.skeleton == 0) {
            let skeleton = &import.skeletons[c.skeleton].skeleton;
            let (compressed, report) = compress_clip(&c.clip, skeleton, &settings).unwrap();
            let measured = measure_error(&c.clip, &compressed, skeleton, settings.shell_distance_m).unwrap();
            println!(
                "{asset:<20} {:<12} {:>4} Hz {:>4} frames {:>6} glTF B {:>6} B {:>5.2}:1  error {:.2e} m",
                c.name,
                report.sample_rate_hz,
                report.frame_count,
                c.source_accessor_bytes,
                compressed.memory_bytes(),
                c.source_accessor_bytes as f32 / compressed.memory_bytes() as f32,
                measured.max_error_m
            );
            assert!(measured.max_error_m <= settings.precision_m, "{asset} {}: {report:?}", c.name);
            gltf_total += c.source_accessor_bytes;
            compressed_total += compressed.memory_bytes();
        }
    }
    println!("total: {gltf_total} glTF accessor bytes, {compressed_total} compressed, {:.2}:1", gltf_total as f32 / compressed_total as f32);
    assert!(compressed_total < gltf_total, "compressed clips must be smaller than the glTF");
}

/// Densely keyed clips (shared clips resampled at 60 Hz, one key per frame
/// on every track, as motion capture or baked exports store them): the
/// compressor goes back to the motion's own rate. The glTF size of such a
/// clip is counted as a glTF file would store it: one shared time
/// accessor plus each track's values.
#[test]
#[cfg(feature = "gltf")]
fn dense_resamples_of_shared_clips() {
    let Some(dir) = shared_assets() else { return };
    let settings = CompressionSettings::default();
    for (asset, name) in [("RobotExpressive.glb", "Walking"), ("RobotExpressive.glb", "Dance"), ("girl.glb", "RunTrack"), ("Alien_Scolitex.glb", "Alien_Idle")]
    {
        let import = gltf::import_file::<GlamBackend>(dir.join(asset), &gltf::ImportOptions::default()).unwrap();
        let c = import.clips.iter().find(|c| c.name == name && c.skeleton == 0).unwrap();
        let skeleton = &import.skeletons[c.skeleton].skeleton;
        let d = c.clip.duration_seconds();
        let frames = (d * 60.0).round() as usize + 1;
        let times: Vec<f32> = (0..frames).map(|i| (i as f32 / 60.0).min(d)).collect();
        let mut raw = c.clip.to_raw();
        let mut context = SamplingContext::for_clip(&c.clip);
        let poses: Vec<Vec<JointTransform>> = times
            .iter()
            .map(|&t| {
                let mut pose = skeleton.rest_pose().to_vec();
                SamplingJob { skeleton, clip: &c.clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run().unwrap();
                pose
            })
            .collect();
        let mut value_bytes = 0;
        for t in &mut raw.translations {
            (t.times, t.values, t.interpolation) = (times.clone(), poses.iter().map(|p| p[t.joint].translation).collect(), Interpolation::Linear);
            value_bytes += frames * 12;
        }
        for t in &mut raw.scales {
            (t.times, t.values, t.interpolation) = (times.clone(), poses.iter().map(|p| p[t.joint].scale).collect(), Interpolation::Linear);
            value_bytes += frames * 12;
        }
        for t in &mut raw.rotations {
            (t.times, t.values, t.interpolation) = (times.clone(), poses.iter().map(|p| p[t.joint].rotation).collect(), Interpolation::Linear);
            value_bytes += frames * 16;
        }
        let dense = raw.build(skeleton.joint_count()).unwrap();
        let gltf_bytes = frames * 4 + value_bytes;
        let (compressed, report) = compress_clip(&dense, skeleton, &settings).unwrap();
        assert!(report.precision_met, "{asset} {name}: {report:?}");
        println!(
            "dense {asset} {name}: 60 Hz, {gltf_bytes} glTF bytes -> {} B at {} Hz ({:.2}:1), error {:.2e} m",
            compressed.memory_bytes(),
            report.sample_rate_hz,
            gltf_bytes as f32 / compressed.memory_bytes() as f32,
            report.error.max_error_m
        );
        // Measured 4.2–21.7:1 (BENCHMARKS.md); the 10:1 is reached on two of four.
        assert!(compressed.memory_bytes() * 4 < gltf_bytes, "{asset} {name}");
    }
}

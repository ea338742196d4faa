//! A self-contained mutation fuzzer for the compressed clip reader (no
//! nightly toolchain needed; `fuzz/fuzz_targets/compressed_clip.rs` is the
//! libFuzzer form). Mutates valid `.troclip` files (bit flips, byte writes,
//! insertions, deletions, truncations, splices), half of the time re-sealing
//! the header (length and checksum) so the mutation reaches the payload
//! checks; every accepted clip is sampled. A panic is a bug: the input is
//! written to `target/fuzz-troclip-crash.bin` and the run fails.
//!
//! `cargo run --release -p tromotion_core --example fuzz_troclip -- SECONDS`
#[path = "support/rng.rs"]
mod rng;
use rng::Rng;
use std::time::{Duration, Instant};
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::*;

fn seeds() -> (Skeleton, Vec<Vec<u8>>) {
    let mut raw = RawSkeleton::<GlamBackend>::new();
    let mut parent = None;
    for i in 0..5 {
        parent = Some(raw.add_joint(format!("j{i}"), parent, JointTransform::from_arrays([0.0, 0.2, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3])));
    }
    let skeleton = raw.build().unwrap();
    let mut out = Vec::new();
    for (k, interpolation) in [Interpolation::Linear, Interpolation::Step, Interpolation::CubicSpline].into_iter().enumerate() {
        let mut clip = RawClip::<GlamBackend>::new(format!("seed{k}"), 1.0);
        let times: Vec<f32> = (0..=30).map(|i| i as f32 / 30.0).collect();
        let per = interpolation.values_per_key();
        for j in 0..5 {
            let values: Vec<Quat> = times.iter().flat_map(|&t| std::iter::repeat_n(Quat::from_rotation_z((t * 4.0 + j as f32).sin()), per)).collect();
            clip.rotations.push(RawTrack { joint: j, interpolation, times: times.clone(), values });
        }
        let moves: Vec<Vec3> = times.iter().flat_map(|&t| std::iter::repeat_n(Vec3::new(t, 0.0, 0.0), per)).collect();
        clip.translations.push(RawTrack { joint: 0, interpolation, times: times.clone(), values: moves });
        clip.scales.push(RawTrack { joint: 2, interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![Vec3::splat(1.2); 2] });
        clip.events.push(ClipEvent::new("hit", 0.5));
        clip.curves.push(RawFloatCurve { name: "w".into(), interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![0.0, 1.0] });
        let clip = clip.build(5).unwrap();
        out.push(compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap().0.to_bytes());
    }
    // Keys off any grid (a 0.137 s gap): frames at the key times, with their
    // frame time list in the file.
    let mut clip = RawClip::<GlamBackend>::new("seed-key-times", 1.0);
    let mut times: Vec<f32> = (0..=12).map(|i| i as f32 / 30.0).collect();
    times.extend((0..=10).map(|i| 0.4 + 0.137 + i as f32 / 30.0));
    for j in 0..5 {
        let values = times.iter().map(|&t| Quat::from_rotation_z((t * 4.0 + j as f32).sin())).collect();
        clip.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values });
    }
    let clip = clip.build(5).unwrap();
    let compressed = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap().0;
    assert!(compressed.has_frame_times(), "the key-times seed must store frame times");
    out.push(compressed.to_bytes());
    // Joints turned half way round: rotations that drop z, not w (the
    // dropped-component bits of the track flags, format version 4).
    let mut clip = RawClip::<GlamBackend>::new("seed-half-turns", 1.0);
    let times: Vec<f32> = (0..=30).map(|i| i as f32 / 30.0).collect();
    for j in 0..5 {
        let values = times.iter().map(|&t| Quat::from_rotation_z(std::f32::consts::PI + 0.3 * (t * 4.0 + j as f32).sin())).collect();
        clip.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: times.clone(), values });
    }
    let clip = clip.build(5).unwrap();
    let mut bytes = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap().0.to_bytes();
    let mut as_version_2 = bytes.clone();
    as_version_2[8..12].copy_from_slice(&2u32.to_le_bytes());
    reseal(&mut as_version_2);
    assert!(CompressedClip::from_bytes(&as_version_2).is_err(), "the half-turn seed must drop a component other than w");
    reseal(&mut bytes);
    out.push(bytes);
    // Hand-keyed cubic splines kept as Hermite keys (the spline table of
    // format version 7), two tracks sharing their key times.
    let mut clip = RawClip::<GlamBackend>::new("seed-splines", 1.0);
    let keys = vec![0.0f32, 0.3, 0.45, 0.7, 1.0];
    let height = keys.iter().enumerate().flat_map(|(k, _)| [Vec3::Y * 5.0, Vec3::Y * [0.0, -0.3, 0.0, 0.5, 0.0][k], Vec3::Y * 5.0]).collect();
    clip.translations.push(RawTrack { joint: 0, interpolation: Interpolation::CubicSpline, times: keys.clone(), values: height });
    let swing = keys.iter().enumerate().flat_map(|(k, _)| [Quat::IDENTITY, Quat::from_rotation_x(k as f32 - 2.0), Quat::IDENTITY]).collect();
    clip.rotations.push(RawTrack { joint: 3, interpolation: Interpolation::CubicSpline, times: keys, values: swing });
    let clip = clip.build(5).unwrap();
    let compressed = compress_clip(&clip, &skeleton, &CompressionSettings::default()).unwrap().0;
    assert_eq!(compressed.spline_track_count(), 2, "the spline seed must keep its keys");
    out.push(compressed.to_bytes());
    (skeleton, out)
}

fn reseal(b: &mut [u8]) {
    if b.len() < 28 {
        return;
    }
    let payload_len = (b.len() - 28) as u64;
    b[12..20].copy_from_slice(&payload_len.to_le_bytes());
    let h = b[28..].iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &x| (h ^ x as u64).wrapping_mul(0x0000_0100_0000_01b3));
    b[20..28].copy_from_slice(&h.to_le_bytes());
}

fn main() {
    let seconds: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let (skeleton, seeds) = seeds();
    let mut rng = Rng(0x9e37_79b9_7f4a_7c15);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let (mut runs, mut accepted) = (0u64, 0u64);
    let mut pose = skeleton.rest_pose().to_vec();
    while Instant::now() < deadline {
        for _ in 0..256 {
            let mut b = seeds[rng.below(seeds.len())].clone();
            for _ in 0..1 + rng.below(8) {
                let at = rng.below(b.len());
                let last = b.len() - 1;
                match rng.below(7) {
                    0 => b[at.min(last)] ^= 1 << rng.below(8),
                    1 => b[at.min(last)] = rng.next() as u8,
                    2 => b.insert(at, rng.next() as u8),
                    3 if b.len() > 1 => drop(b.remove(at.min(b.len() - 1))),
                    4 => b.truncate(at),
                    5 => {
                        let (from, len) = (rng.below(b.len()), rng.below(64));
                        let chunk: Vec<u8> = b[from..(from + len).min(b.len())].to_vec();
                        let at = rng.below(b.len() + 1);
                        b.splice(at..at, chunk);
                    }
                    _ => {
                        // A plausible "interesting" value in a length or count field.
                        let v = [0u32, 1, 2, 255, 256, 65535, 65536, u32::MAX][rng.below(8)].to_le_bytes();
                        let at = at.min(b.len().saturating_sub(4));
                        if b.len() >= 4 {
                            b[at..at + 4].copy_from_slice(&v);
                        }
                    }
                }
                if b.is_empty() {
                    break;
                }
            }
            if rng.below(2) == 0 {
                reseal(&mut b);
            }
            runs += 1;
            let input = b.clone();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                if let Ok(clip) = CompressedClip::from_bytes(&input) {
                    for t in [0.0, 0.37, 1.0, 5.5, -2.0] {
                        let _ =
                            CompressedSamplingJob { skeleton: &skeleton, clip: &clip, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut pose }.run();
                    }
                    let mut context = CompressedSamplingContext::new();
                    let mut soa = skeleton.rest_pose_soa().to_vec();
                    for t in [0.0, 0.37, 0.99] {
                        let _ = CompressedSoaSamplingJob {
                            skeleton: &skeleton,
                            clip: &clip,
                            time_seconds: t,
                            loop_mode: LoopMode::Repeat,
                            context: &mut context,
                            output: &mut soa,
                        }
                        .run();
                    }
                    let _ = clip.memory_bytes();
                    return true;
                }
                false
            }));
            match result {
                Ok(true) => accepted += 1,
                Ok(false) => {}
                Err(_) => {
                    std::fs::write("target/fuzz-troclip-crash.bin", &b).ok();
                    eprintln!("PANIC after {runs} runs; input written to target/fuzz-troclip-crash.bin");
                    std::process::exit(1);
                }
            }
        }
    }
    println!("fuzz_troclip: {runs} inputs in {seconds} s, {accepted} accepted and sampled, no panic");
}

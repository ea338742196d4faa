//! A self-contained mutation fuzzer for the BVH reader (no nightly toolchain
//! needed; `fuzz/fuzz_targets/bvh.rs` is the libFuzzer form). Mutates valid
//! BVH text (byte flips, token insertions from a BVH dictionary, line
//! duplications and deletions, truncations, splices); every accepted file is
//! sampled and taken to model space. A panic is a bug: the input is written
//! to `target/fuzz-bvh-crash.bvh` and the run fails.
//!
//! `cargo run --release -p tromotion_core --example fuzz_bvh -- SECONDS`
#[path = "support/rng.rs"]
mod rng;
use rng::Rng;
use std::time::{Duration, Instant};
use tromotion_core::bvh::{import_bvh_slice, BvhOptions};
use tromotion_core::*;

const CHAIN: &str = "HIERARCHY\nROOT Hips\n{\n\tOFFSET 0 0 0\n\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation\n\tJOINT Left Leg\n\t{\n\t\tOFFSET 0 -2 0\n\t\tCHANNELS 3 Zrotation Xrotation Yrotation\n\t\tEnd Site\n\t\t{\n\t\t\tOFFSET 0 -3 0\n\t\t}\n\t}\n\tJOINT Spine\n\t{\n\t\tOFFSET 0 1 0\n\t\tCHANNELS 2 Yrotation Xposition\n\t}\n}\nMOTION\nFrames: 3\nFrame Time: 0.0333333\n1 2 3 30 45 60 0 0 0 5 0.1\n4 5 6 0 0 0 90 0 0 -5 0.2\n7 8 9 10 20 30 40 50 60 70 0.3\n";

const TOKENS: &[&str] = &[
    "{",
    "}",
    "ROOT",
    "JOINT",
    "End Site",
    "OFFSET",
    "CHANNELS",
    "CHANNELS 0",
    "CHANNELS 3",
    "CHANNELS 6",
    "Xposition",
    "Zrotation",
    "Wrotation",
    "MOTION",
    "Frames:",
    "Frames: 0",
    "Frames: 99999999999999999999",
    "Frame Time:",
    "Frame Time: 0",
    "NaN",
    "inf",
    "-0",
    "1e39",
    "1e-45",
    "\n",
    "\r\n",
    "\t",
    " ",
    "0",
    "-1",
    "\u{feff}",
    "é",
];

fn seeds() -> Vec<Vec<u8>> {
    let mut out = vec![CHAIN.as_bytes().to_vec()];
    // The head of a real file (its hierarchy and a few frames), when present.
    let cmu = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/assets/mocap/131_01.bvh");
    if let Ok(text) = std::fs::read_to_string(cmu) {
        let lines: Vec<&str> = text.lines().collect();
        if let Some(motion) = lines.iter().position(|l| l.starts_with("MOTION")) {
            let mut head: Vec<String> = lines[..motion + 1].iter().map(|s| s.to_string()).collect();
            head.push("Frames: 4".into());
            head.extend(lines[motion + 2..motion + 7].iter().map(|s| s.to_string()));
            out.push((head.join("\n") + "\n").into_bytes());
        }
    }
    out
}

fn main() {
    let seconds: u64 = std::env::args().nth(1).and_then(|s| s.parse().ok()).unwrap_or(10);
    let seeds = seeds();
    let mut rng = Rng(0x2545_f491_4f6c_dd1d);
    let deadline = Instant::now() + Duration::from_secs(seconds);
    let (mut runs, mut accepted) = (0u64, 0u64);
    let options = BvhOptions { max_joints: 256, ..Default::default() };
    while Instant::now() < deadline {
        for _ in 0..64 {
            let mut b = seeds[rng.below(seeds.len())].clone();
            for _ in 0..1 + rng.below(6) {
                let at = rng.below(b.len() + 1).min(b.len());
                match rng.below(7) {
                    0 if !b.is_empty() => {
                        let i = at.min(b.len() - 1);
                        b[i] ^= 1 << rng.below(8);
                    }
                    1 => {
                        let t = TOKENS[rng.below(TOKENS.len())].as_bytes();
                        b.splice(at..at, t.iter().copied());
                    }
                    2 => {
                        // Delete a run.
                        let end = (at + rng.below(16)).min(b.len());
                        b.drain(at..end);
                    }
                    3 => b.truncate(at),
                    4 => {
                        // Duplicate a line.
                        let start = b[..at].iter().rposition(|&c| c == b'\n').map_or(0, |i| i + 1);
                        let end = b[at..].iter().position(|&c| c == b'\n').map_or(b.len(), |i| at + i + 1);
                        let line = b[start..end].to_vec();
                        b.splice(end..end, line);
                    }
                    5 => {
                        let (from, len) = (rng.below(b.len()), rng.below(64));
                        let chunk: Vec<u8> = b[from..(from + len).min(b.len())].to_vec();
                        b.splice(at..at, chunk);
                    }
                    _ => {
                        // A number replaced by an extreme one.
                        let v = ["0", "-0", "1e38", "-1e38", "3.4028235e38", "0.0000001", "360", "-720", "99999999"][rng.below(9)];
                        b.splice(at..at, v.bytes());
                    }
                }
            }
            runs += 1;
            let input = b.clone();
            let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
                let Ok(import) = import_bvh_slice::<GlamBackend>(&input, "fuzz.bvh", &options) else { return false };
                let skeleton = &import.skeleton;
                let mut pose = skeleton.rest_pose().to_vec();
                let mut model = vec![glam::Mat4::IDENTITY; skeleton.joint_count()];
                let mut context = SamplingContext::for_clip(&import.clip);
                for t in [0.0, 0.05, 1e6, -1.0] {
                    SamplingJob { skeleton, clip: &import.clip, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut context, output: &mut pose }
                        .run()
                        .unwrap();
                    LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
                }
                true
            }));
            match result {
                Ok(true) => accepted += 1,
                Ok(false) => {}
                Err(_) => {
                    std::fs::write("target/fuzz-bvh-crash.bvh", &b).ok();
                    eprintln!("PANIC after {runs} runs; input written to target/fuzz-bvh-crash.bvh");
                    std::process::exit(1);
                }
            }
        }
    }
    println!("fuzz_bvh: {runs} inputs in {seconds} s, {accepted} accepted, sampled and taken to model space, no panic");
}

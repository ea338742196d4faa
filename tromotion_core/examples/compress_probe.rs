//! Quick timing probe (not a benchmark): exact vs compressed sampling of
//! one shared clip. `cargo run --release -p tromotion_core --example compress_probe -- MODEL CLIP`
use std::time::Instant;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (model, clip_name) = (args.first().map_or("../shared/assets/RobotExpressive.glb", |s| s.as_str()), args.get(1).map_or("Walking", |s| s.as_str()));
    let import = import_file::<GlamBackend>(model, &ImportOptions::default()).expect("import");
    let c = import.clips.iter().find(|c| c.name == clip_name).expect("clip");
    let skeleton = &import.skeletons[c.skeleton].skeleton;
    // PROBE_CLIP=FILE: the compressed clip from FILE, written there first if
    // it does not exist (instruction counts of sampler changes on one clip).
    let compressed = match std::env::var("PROBE_CLIP").ok() {
        Some(path) if std::path::Path::new(&path).exists() => CompressedClip::read_file(&path).expect("read compressed clip"),
        saved => {
            let (compressed, report) = compress_clip(&c.clip, skeleton, &CompressionSettings::default()).expect("compress");
            println!("{report:?}");
            if let Some(path) = saved {
                compressed.write_file(&path).expect("write compressed clip");
            }
            compressed
        }
    };
    let mut pose = skeleton.rest_pose().to_vec();
    let mut context = SamplingContext::for_clip(&c.clip);
    let n: usize = std::env::var("PROBE_N").ok().and_then(|s| s.parse().ok()).unwrap_or(200_000);
    // PROBE_ONLY=compressed|exact runs one side only (for instruction counts).
    let only = std::env::var("PROBE_ONLY").unwrap_or_default();
    let (only_compressed, only_exact) = (only == "compressed", only == "exact");
    for round in 0..3 {
        let start = Instant::now();
        let mut t = 0.0f32;
        for _ in 0..if only_compressed { 0 } else { n } {
            t += 1.0 / 60.0;
            SamplingJob { skeleton, clip: &c.clip, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut context, output: &mut pose }.run().unwrap();
            std::hint::black_box(&pose);
        }
        let exact = start.elapsed().as_nanos() as f64 / n as f64;
        let start = Instant::now();
        let mut t = 0.0f32;
        for _ in 0..if only_exact { 0 } else { n } {
            t += 1.0 / 60.0;
            CompressedSamplingJob { skeleton, clip: &compressed, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut pose }.run().unwrap();
            std::hint::black_box(&pose);
        }
        let packed = start.elapsed().as_nanos() as f64 / n as f64;
        let j = skeleton.joint_count() as f64;
        println!("round {round}: exact {exact:.0} ns ({:.2}/joint), compressed {packed:.0} ns ({:.2}/joint)", exact / j, packed / j);
    }
}

//! Instruction-count probe (not a benchmark): `PROBE_JOB=blend|soa_blend|l2m|soa_l2m|sample|soa_sample PROBE_N=100000
//! cargo run --release -p tromotion_core --example soa_probe -- MODEL` runs one job PROBE_N times on the
//! model's first two clips (for callgrind: subtract a PROBE_N=0 run).
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

fn main() {
    let model = std::env::args().nth(1).unwrap_or_else(|| concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb").to_owned());
    let job = std::env::var("PROBE_JOB").unwrap_or_else(|_| "soa_blend".into());
    let n: usize = std::env::var("PROBE_N").ok().and_then(|s| s.parse().ok()).unwrap_or(100_000);
    let import = import_file::<GlamBackend>(&model, &ImportOptions::default()).expect("import");
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<&Clip> = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| &c.clip).collect();
    let (a, b) = (clips[0], clips[1 % clips.len()]);
    let sample = |c: &Clip, t: f32| {
        let mut p = skeleton.rest_pose().to_vec();
        SamplingJob { skeleton, clip: c, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::for_clip(c), output: &mut p }.run().unwrap();
        p
    };
    let (pa, pb) = (sample(a, 0.3), sample(b, 0.4));
    let soa = |p: &[JointTransform]| {
        let mut s = skeleton.rest_pose_soa().to_vec();
        pose_to_soa(p, &mut s).unwrap();
        s
    };
    let (sa, sb) = (soa(&pa), soa(&pb));
    let mut out = skeleton.rest_pose().to_vec();
    let mut sout = skeleton.rest_pose_soa().to_vec();
    let mut model_m = vec![glam::Mat4::IDENTITY; skeleton.joint_count()];
    let packed = compress_clip(a, skeleton, &CompressionSettings::default()).unwrap().0;
    let mut context = CompressedSamplingContext::for_clip(&packed);
    let mut sum = 0.0f32;
    for i in 0..n {
        let t = (i % 600) as f32 / 60.0;
        match job.as_str() {
            "blend" => {
                let layers = [BlendLayer::new(&pa, 0.5), BlendLayer::new(&pb, 0.5)];
                BlendingJob { skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
            }
            "soa_blend" => {
                let layers = [SoaBlendLayer::new(&sa, 0.5), SoaBlendLayer::new(&sb, 0.5)];
                SoaBlendingJob { skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut sout }.run().unwrap();
            }
            "l2m" => LocalToModelJob { skeleton, input: &pa, output: &mut model_m }.run().unwrap(),
            "soa_l2m" => SoaLocalToModelJob { skeleton, input: &sa, output: &mut model_m }.run().unwrap(),
            "sample" => CompressedSamplingJob { skeleton, clip: &packed, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut out }.run().unwrap(),
            "soa_sample" => CompressedSoaSamplingJob { skeleton, clip: &packed, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut context, output: &mut sout }.run().unwrap(),
            other => panic!("unknown PROBE_JOB {other}"),
        }
        sum += out[1].translation.x + sout[0].translation[0][1] + model_m[1].w_axis.x;
        std::hint::black_box(&mut out);
        std::hint::black_box(&mut sout);
    }
    println!("{job} x{n} on {} joints: {sum}", skeleton.joint_count());
}

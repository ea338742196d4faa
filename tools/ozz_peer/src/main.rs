//! ozz-animation 0.16 and TroMotion in one process, on the same work, in
//! alternating rounds (see README.md).
//!
//! `cargo run --release -- [--rounds 7] [--target-ms 50] [--crowd 100,1000] [--model PATH] [--clips A,B]`

mod ozz;

use std::sync::Arc;
use tromotion_core::glam::Mat4;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::StateMachine;
use tromotion_core::*;

const DEFAULT_MODEL: &str = "/work/shared/assets/RobotExpressive.glb";
/// Character i of a crowd starts at frame i * CROWD_STRIDE (both sides).
const CROWD_STRIDE: i64 = 7;

/// Thread CPU time in nanoseconds.
fn thread_cpu_ns() -> u64 {
    let mut ts = libc::timespec { tv_sec: 0, tv_nsec: 0 };
    // SAFETY: clock_gettime writes the timespec it is given.
    let rc = unsafe { libc::clock_gettime(libc::CLOCK_THREAD_CPUTIME_ID, &mut ts) };
    assert_eq!(rc, 0, "clock_gettime(CLOCK_THREAD_CPUTIME_ID)");
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// The generator of `tromotion_core/benches/jobs.rs` (and of ozz_peer.cc).
struct Lcg(u64);
impl Lcg {
    fn next_unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Time of 60 Hz frame `k` wrapped into `[0, duration)`: the formula of
/// ozz_peer.cc, so both sides sample the same times.
fn frame_time(k: i64, duration: f32) -> f32 {
    let mut t = (k as f64 / 60.0) % duration as f64;
    if t < 0.0 {
        t += duration as f64;
    }
    let f = t as f32;
    if f >= duration {
        0.0
    } else {
        f
    }
}

/// One character's buffers on the TroMotion side (the jobs of
/// `benches/jobs.rs`'s `frame_jobs`).
struct TmChar {
    ctx_a: SamplingContext,
    ctx_b: SamplingContext,
    pa: Vec<JointTransform>,
    pb: Vec<JointTransform>,
    blended: Vec<JointTransform>,
    model: Vec<Mat4>,
    skin: Vec<Mat4>,
    /// Structure-of-arrays buffers (the `soa` side).
    sa: Vec<SoaTransform>,
    sb: Vec<SoaTransform>,
    sblended: Vec<SoaTransform>,
    cctx_a: CompressedSamplingContext,
    cctx_b: CompressedSamplingContext,
    frame: i64,
    lcg: Lcg,
}

struct Clips<'a> {
    skeleton: &'a Skeleton,
    a: &'a Clip,
    b: &'a Clip,
    ca: &'a CompressedClip,
    cb: &'a CompressedClip,
}

impl TmChar {
    fn new(c: &Clips, start_frame: i64) -> Self {
        let n = c.skeleton.joint_count();
        let rest = c.skeleton.rest_pose().to_vec();
        Self {
            ctx_a: SamplingContext::for_clip(c.a),
            ctx_b: SamplingContext::for_clip(c.b),
            pa: rest.clone(),
            pb: rest.clone(),
            blended: rest,
            model: vec![Mat4::IDENTITY; n],
            skin: vec![Mat4::IDENTITY; n],
            sa: c.skeleton.rest_pose_soa().to_vec(),
            sb: c.skeleton.rest_pose_soa().to_vec(),
            sblended: c.skeleton.rest_pose_soa().to_vec(),
            cctx_a: CompressedSamplingContext::for_clip(c.ca),
            cctx_b: CompressedSamplingContext::for_clip(c.cb),
            frame: start_frame,
            lcg: Lcg(7),
        }
    }

    /// A at 0.3 s, B at 0.4 s, model = local-to-model(A) (as ozzp_rig_prepare).
    fn prepare(&mut self, c: &Clips) {
        let s = c.skeleton;
        SamplingJob { skeleton: s, clip: c.a, time_seconds: 0.3, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::for_clip(c.a), output: &mut self.pa }.run().unwrap();
        SamplingJob { skeleton: s, clip: c.b, time_seconds: 0.4, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::for_clip(c.b), output: &mut self.pb }.run().unwrap();
        LocalToModelJob { skeleton: s, input: &self.pa, output: &mut self.model }.run().unwrap();
        pose_to_soa(&self.pa, &mut self.sa).unwrap();
        pose_to_soa(&self.pb, &mut self.sb).unwrap();
    }

    /// The frame on structure-of-arrays poses: compressed clips sampled into
    /// blocks, blended and turned into model matrices four joints at a time.
    fn frame_soa(&mut self, c: &Clips) {
        let s = c.skeleton;
        self.frame += 1;
        let (ta, tb) = (frame_time(self.frame, c.a.duration_seconds()), frame_time(self.frame, c.b.duration_seconds()));
        CompressedSoaSamplingJob { skeleton: s, clip: c.ca, time_seconds: ta, loop_mode: LoopMode::Repeat, context: &mut self.cctx_a, output: &mut self.sa }.run().unwrap();
        CompressedSoaSamplingJob { skeleton: s, clip: c.cb, time_seconds: tb, loop_mode: LoopMode::Repeat, context: &mut self.cctx_b, output: &mut self.sb }.run().unwrap();
        let layers = [SoaBlendLayer::new(&self.sa, 0.5), SoaBlendLayer::new(&self.sb, 0.5)];
        SoaBlendingJob { skeleton: s, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut self.sblended }.run().unwrap();
        SoaLocalToModelJob { skeleton: s, input: &self.sblended, output: &mut self.model }.run().unwrap();
        SkinningMatricesJob { skeleton: s, local_to_model: &self.model, output: &mut self.skin }.run().unwrap();
    }

    /// The next sampling time of a sampling row in `mode` (clip of `dur` seconds).
    fn next_time(&mut self, mode: Mode, dur: f32) -> f32 {
        match mode {
            Mode::Seek => self.lcg.next_unit() * dur,
            Mode::Forward => {
                self.frame += 1;
                frame_time(self.frame, dur)
            }
            Mode::Reverse => {
                self.frame -= 1;
                frame_time(self.frame, dur)
            }
        }
    }

    /// One frame of `side`.
    fn step(&mut self, c: &Clips, side: Side) {
        match side {
            Side::Exact => self.frame(c, false),
            Side::Compressed => self.frame(c, true),
            Side::Soa => self.frame_soa(c),
        }
    }

    fn frame(&mut self, c: &Clips, packed: bool) {
        let s = c.skeleton;
        self.frame += 1;
        let (ta, tb) = (frame_time(self.frame, c.a.duration_seconds()), frame_time(self.frame, c.b.duration_seconds()));
        if packed {
            CompressedSamplingJob { skeleton: s, clip: c.ca, time_seconds: ta, loop_mode: LoopMode::Repeat, output: &mut self.pa }.run().unwrap();
            CompressedSamplingJob { skeleton: s, clip: c.cb, time_seconds: tb, loop_mode: LoopMode::Repeat, output: &mut self.pb }.run().unwrap();
        } else {
            SamplingJob { skeleton: s, clip: c.a, time_seconds: ta, loop_mode: LoopMode::Repeat, context: &mut self.ctx_a, output: &mut self.pa }.run().unwrap();
            SamplingJob { skeleton: s, clip: c.b, time_seconds: tb, loop_mode: LoopMode::Repeat, context: &mut self.ctx_b, output: &mut self.pb }.run().unwrap();
        }
        let layers = [BlendLayer::new(&self.pa, 0.5), BlendLayer::new(&self.pb, 0.5)];
        BlendingJob { skeleton: s, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut self.blended }.run().unwrap();
        LocalToModelJob { skeleton: s, input: &self.blended, output: &mut self.model }.run().unwrap();
        SkinningMatricesJob { skeleton: s, local_to_model: &self.model, output: &mut self.skin }.run().unwrap();
    }
}

/// The TroMotion sides of the frame and crowd rows.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Side {
    Exact,
    Compressed,
    Soa,
}

impl Side {
    const ALL: [Side; 3] = [Side::Exact, Side::Compressed, Side::Soa];
    fn name(self) -> &'static str {
        match self {
            Side::Exact => "exact",
            Side::Compressed => "compressed",
            Side::Soa => "soa",
        }
    }
}

#[derive(Clone, Copy, PartialEq, Eq)]
enum Mode {
    Forward,
    Reverse,
    Seek,
}

/// Sampling of clip A on the TroMotion side: exact (with a context) or compressed.
fn tm_sample(c: &Clips, ch: &mut TmChar, scratch: &mut [JointTransform], mode: Mode, packed: bool, cj: usize, iters: u64) -> f64 {
    let dur = c.a.duration_seconds();
    let mut sum = 0.0f64;
    for _ in 0..iters {
        let t = ch.next_time(mode, dur);
        if packed {
            CompressedSamplingJob { skeleton: c.skeleton, clip: c.ca, time_seconds: t, loop_mode: LoopMode::Repeat, output: scratch }.run().unwrap();
        } else {
            SamplingJob { skeleton: c.skeleton, clip: c.a, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut ch.ctx_a, output: scratch }.run().unwrap();
        }
        sum += (scratch[cj].rotation.x + scratch[cj].translation.y) as f64;
    }
    sum
}

/// Compressed sampling of clip A into blocks of four joints (the `soa` side).
fn tm_sample_soa(c: &Clips, ch: &mut TmChar, scratch: &mut [SoaTransform], mode: Mode, cj: usize, iters: u64) -> f64 {
    let dur = c.a.duration_seconds();
    let mut sum = 0.0f64;
    let (b, l) = (cj / 4, cj % 4);
    for _ in 0..iters {
        let t = ch.next_time(mode, dur);
        CompressedSoaSamplingJob { skeleton: c.skeleton, clip: c.ca, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut ch.cctx_a, output: scratch }.run().unwrap();
        sum += (scratch[b].rotation[0][l] + scratch[b].translation[1][l]) as f64;
    }
    sum
}

/// The library's own per-frame path (as `benches/support::Character`, blend
/// weight 0.5 here): a CharacterRuntime whose machine is a 1D blend space
/// over the two clips.
fn character_runtime(skeleton: &Skeleton, clips: &[Clip], a: &Clip, b: &Clip) -> CharacterRuntime {
    let text = format!(
        r#"(variables: [(name: "weight", value: Float(0.5))], layers: [(name: "base", initial: "Blend", states: [(name: "Blend", motion: BlendSpace1D(variable: "weight", samples: [("{}", 0.0), ("{}", 1.0)], root_motion: KeepInPose))])])"#,
        a.name(),
        b.name()
    );
    let machine = StateMachine::from_ron(&text, "frame.sm.ron", skeleton, clips).unwrap();
    CharacterRuntime::with_state_machine(Arc::new(skeleton.clone()), Arc::new(machine)).with_skinning(SkinningOutput::ModelSpace)
}

fn model_positions_tm(skeleton: &Skeleton, clip: &Clip, t: f32) -> Vec<[f32; 3]> {
    let mut pose = skeleton.rest_pose().to_vec();
    SamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut SamplingContext::for_clip(clip), output: &mut pose }.run().unwrap();
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
    model.iter().map(|m| m.w_axis.truncate().to_array()).collect()
}

fn model_positions_tm_compressed(skeleton: &Skeleton, clip: &CompressedClip, t: f32) -> Vec<[f32; 3]> {
    let mut pose = skeleton.rest_pose().to_vec();
    CompressedSamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Repeat, output: &mut pose }.run().unwrap();
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
    model.iter().map(|m| m.w_axis.truncate().to_array()).collect()
}

fn max_diff(a: &[[f32; 3]], b: &[[f32; 3]]) -> f32 {
    a.iter().zip(b).map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt()).fold(0.0, f32::max)
}

/// A measured case: one side of one job.
struct Case<'a> {
    side: &'static str,
    run: Box<dyn FnMut(u64) -> f64 + 'a>,
    iters: u64,
    ns_per_iter: Vec<f64>,
    short: u32,
    checksum: f64,
}

struct JobRow<'a> {
    name: String,
    /// Divides ns/iteration into ns/joint.
    joints: f64,
    /// Print µs/frame (frames) or ms/frame (crowds).
    unit: Unit,
    cases: Vec<Case<'a>>,
}

#[derive(Clone, Copy, PartialEq)]
enum Unit {
    Joint,
    Frame,
    Crowd,
}

fn median(v: &[f64]) -> f64 {
    let mut s = v.to_vec();
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    let n = s.len();
    if n % 2 == 1 {
        s[n / 2]
    } else {
        0.5 * (s[n / 2 - 1] + s[n / 2])
    }
}

fn ozz_case<'a>(side: &'static str, rig: &'a ozz::Rig, job: ozz::Job) -> Case<'a> {
    Case { side, run: Box::new(move |it| rig.run(job, it)), iters: 0, ns_per_iter: vec![], short: 0, checksum: 0.0 }
}

fn tm_case<'a>(side: &'static str, run: Box<dyn FnMut(u64) -> f64 + 'a>) -> Case<'a> {
    Case { side, run, iters: 0, ns_per_iter: vec![], short: 0, checksum: 0.0 }
}

/// Finds an iteration count whose run lasts about `target_ns` (after a
/// warm-up run: first-touch page faults, cold caches).
fn calibrate(case: &mut Case, target_ns: u64) {
    assert!((case.run)(1).is_finite(), "{}: job failed during warm-up", case.side);
    let mut iters = 1u64;
    loop {
        let t0 = thread_cpu_ns();
        let sum = (case.run)(iters);
        let dt = (thread_cpu_ns() - t0).max(1);
        assert!(sum.is_finite(), "{}: job failed during calibration", case.side);
        if dt as f64 >= 0.9 * target_ns as f64 {
            case.iters = iters;
            return;
        }
        iters = if dt >= target_ns / 8 { ((iters as f64) * 1.05 * target_ns as f64 / dt as f64).ceil() as u64 } else { iters * 4 };
    }
}

struct Args {
    rounds: usize,
    target_ms: u64,
    crowd: Vec<usize>,
    model: String,
    /// The two clips blended (clip A also sampled alone), by name.
    clips: [String; 2],
    iframe_interval: f32,
    pin: bool,
}

fn parse_args() -> Args {
    let mut a = Args { rounds: 7, target_ms: 50, crowd: vec![100, 1000], model: DEFAULT_MODEL.to_string(), clips: ["Walking".into(), "Running".into()], iframe_interval: 0.0, pin: true };
    let mut it = std::env::args().skip(1);
    while let Some(k) = it.next() {
        let mut v = || it.next().unwrap_or_else(|| panic!("{k} needs a value"));
        match k.as_str() {
            "--rounds" => a.rounds = v().parse().unwrap(),
            "--target-ms" => a.target_ms = v().parse().unwrap(),
            "--crowd" => a.crowd = v().split(',').map(|s| s.parse().unwrap()).collect(),
            "--model" => a.model = v(),
            "--clips" => {
                let names: Vec<String> = v().split(',').map(str::to_string).collect();
                assert!(names.len() == 2, "--clips needs two names, A,B (the same name twice is fine)");
                a.clips = [names[0].clone(), names[1].clone()];
            }
            "--iframe-interval" => a.iframe_interval = v().parse().unwrap(),
            "--no-pin" => a.pin = false,
            "-h" | "--help" => {
                println!("ozz_peer [--rounds 7] [--target-ms 50] [--crowd 100,1000] [--model {DEFAULT_MODEL}] [--clips Walking,Running] [--iframe-interval 0] [--no-pin]");
                std::process::exit(0);
            }
            _ => panic!("unknown argument {k} (try --help)"),
        }
    }
    assert!(a.rounds >= 1 && a.target_ms >= 20, "--rounds >= 1 and --target-ms >= 20");
    a
}

/// Pins the calling thread to the CPU it runs on (fewer migrations, warm
/// caches for both sides alike). Returns the CPU.
fn pin_to_current_cpu() -> Option<i32> {
    // SAFETY: plain libc calls on the calling thread with a zeroed cpu_set_t.
    unsafe {
        let cpu = libc::sched_getcpu();
        if cpu < 0 {
            return None;
        }
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        libc::CPU_SET(cpu as usize, &mut set);
        (libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set) == 0).then_some(cpu)
    }
}

fn main() {
    let args = parse_args();
    let pinned = if args.pin { pin_to_current_cpu() } else { None };
    let wall = std::time::Instant::now();

    // --- Import -----------------------------------------------------------
    let import = import_file::<GlamBackend>(&args.model, &ImportOptions::default()).unwrap_or_else(|e| panic!("{}: {e}", args.model));
    let imported = &import.skeletons[0];
    let skeleton = &imported.skeleton;
    let n = skeleton.joint_count();
    let clips: Vec<Clip> = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| c.clip.clone()).collect();
    let find = |name: &str| clips.iter().find(|c| c.name() == name).unwrap_or_else(|| panic!("no clip {name} on skeleton 0"));
    let (a, b) = (find(&args.clips[0]), find(&args.clips[1]));
    let settings = CompressionSettings::default();
    let (ca, _) = compress_clip(a, skeleton, &settings).unwrap();
    let (cb, _) = compress_clip(b, skeleton, &settings).unwrap();
    let interpolations: Vec<String> = import.clips.iter().filter(|c| c.skeleton == 0 && args.clips.iter().any(|n| n == c.clip.name())).map(|c| format!("{}: {:?}", c.name, c.interpolations)).collect();
    println!("# ozz-animation 0.16 vs TroMotion, one process\n");
    println!(
        "model {} — skeleton 0 ({:?}) of {}: {n} joints; clips on it: {}; clip A {} {:.3} s, clip B {} {:.3} s; {}",
        args.model,
        imported.name,
        import.skeletons.len(),
        clips.len(),
        a.name(),
        a.duration_seconds(),
        b.name(),
        b.duration_seconds(),
        interpolations.join("; ")
    );

    // --- ozz side -----------------------------------------------------------
    let oz_skel = ozz::Skeleton::new(skeleton);
    let same_order = oz_skel.ozz_to_ours.iter().enumerate().all(|(j, &o)| j == o);
    println!(
        "ozz joint order (depth-first from SkeletonBuilder) {} ours{}; parents agree through the mapping: {}",
        if same_order { "equals" } else { "differs from" },
        if same_order { String::new() } else { format!(" (ozz→ours {:?})", oz_skel.ozz_to_ours) },
        oz_skel.parents_agree(skeleton)
    );
    let anims = |optimize: bool| {
        let (oa, sa) = ozz::Animation::new(&oz_skel, a, skeleton, optimize, args.iframe_interval);
        let (ob, sb) = ozz::Animation::new(&oz_skel, b, skeleton, optimize, args.iframe_interval);
        (oa, ob, sa, sb)
    };
    let (oa_opt, ob_opt, sa_opt, sb_opt) = anims(true);
    let (oa_raw, ob_raw, sa_raw, sb_raw) = anims(false);
    println!(
        "sizes (bytes): ozz Animation::size() clip A {} raw / {} optimized (keys t/r/s {:?} → {:?}), clip B {} / {} ({:?} → {:?}); TroMotion Clip::memory_bytes() clip A {} / clip B {}, CompressedClip clip A {} / clip B {}",
        sa_raw.bytes, sa_opt.bytes, sa_raw.keys, sa_opt.keys, sb_raw.bytes, sb_opt.bytes, sb_raw.keys, sb_opt.keys,
        a.memory_bytes(), b.memory_bytes(), ca.memory_bytes(), cb.memory_bytes()
    );
    println!("ozz AnimationBuilder iframe_interval {} s (0 = none, the builder's default); thread pinned to CPU {}", args.iframe_interval, pinned.map_or("none".to_string(), |c| c.to_string()));
    println!("ozz built with {} SIMD; flags {}; sources {}; optimizer-ctor shim {}", ozz::simd(), env!("OZZ_PEER_CXXFLAGS"), env!("OZZ_PEER_SRC"), env!("OZZ_PEER_OPTIMIZER_CTOR_SHIM"));

    // --- Correctness cross-check --------------------------------------------
    let times: Vec<f32> = (0..=20).map(|i| a.duration_seconds() * i as f32 / 20.0 * 0.999).collect();
    let (mut d_raw, mut d_opt, mut d_cmp, mut extent) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    for &t in &times {
        let tm = model_positions_tm(skeleton, a, t);
        d_raw = d_raw.max(max_diff(&tm, &oz_skel.model_positions(&oa_raw, t)));
        d_opt = d_opt.max(max_diff(&tm, &oz_skel.model_positions(&oa_opt, t)));
        d_cmp = d_cmp.max(max_diff(&tm, &model_positions_tm_compressed(skeleton, &ca, t)));
        for p in &tm {
            extent = extent.max(p.iter().fold(0.0f32, |m, v| m.max(v.abs())));
        }
    }
    println!(
        "cross-check (clip A, {} times, model-space joint positions vs TroMotion exact; model units, max |coord| {extent:.3}): ozz without optimizer {d_raw:.3e}, ozz optimized {d_opt:.3e}, TroMotion compressed {d_cmp:.3e}",
        times.len()
    );

    // --- Cases --------------------------------------------------------------
    let c = Clips { skeleton, a, b, ca: &ca, cb: &cb };
    let inv_ozz = oz_skel.inverse_binds_in_ozz_order(skeleton);
    // Checksum joint: the first joint clip A rotates (both sides read it).
    let cj = a.to_raw().rotations.iter().map(|t| t.joint).min().unwrap_or(0);
    let rig_opt = ozz::Rig::new(&oz_skel, &oa_opt, &ob_opt, &inv_ozz, 1, 0, cj);
    let rig_raw = ozz::Rig::new(&oz_skel, &oa_raw, &ob_raw, &inv_ozz, 1, 0, cj);
    rig_opt.prepare();
    rig_raw.prepare();
    let crowd_rigs: Vec<(ozz::Rig, ozz::Rig)> = args
        .crowd
        .iter()
        .map(|&count| (ozz::Rig::new(&oz_skel, &oa_opt, &ob_opt, &inv_ozz, count, CROWD_STRIDE as i32, cj), ozz::Rig::new(&oz_skel, &oa_raw, &ob_raw, &inv_ozz, count, CROWD_STRIDE as i32, cj)))
        .collect();
    // Frame cross-check: 30 frames of the frame job on both sides (from the
    // same frame index), then the skinning matrices compared.
    let frame_diff = {
        let probe = ozz::Rig::new(&oz_skel, &oa_raw, &ob_raw, &inv_ozz, 1, 0, cj);
        probe.run(ozz::Job::Frame, 30);
        let mut ch = TmChar::new(&c, 0);
        for _ in 0..30 {
            ch.frame(&c, false);
        }
        let oz = probe.skinning_matrices(&oz_skel);
        let diff = |range: std::ops::Range<usize>| ch.skin.iter().zip(&oz).map(|(m, o)| m.to_cols_array()[range.clone()].iter().zip(&o[range.clone()]).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max)).fold(0.0f32, f32::max);
        let mag = |range: std::ops::Range<usize>| ch.skin.iter().map(|m| m.to_cols_array()[range.clone()].iter().fold(0.0f32, |a, v| a.max(v.abs()))).fold(0.0f32, f32::max);
        (diff(0..12), diff(12..16), mag(0..12), mag(12..16))
    };
    let (frame_diff_linear, frame_diff_translation, frame_mag_linear, frame_mag_translation) = frame_diff;
    // The SoA frame against the compressed array-of-structures frame: the
    // same clips, so the same matrices up to float rounding.
    let soa_diff = {
        let (mut aos, mut soa) = (TmChar::new(&c, 0), TmChar::new(&c, 0));
        for _ in 0..30 {
            aos.frame(&c, true);
            soa.frame_soa(&c);
        }
        aos.skin.iter().zip(&soa.skin).map(|(a, b)| (*a - *b).to_cols_array().iter().fold(0.0f32, |m, v| m.max(v.abs()))).fold(0.0f32, f32::max)
    };
    println!("SoA frame cross-check (30 frames, SoA jobs vs array-of-structures jobs on the same compressed clips): max |difference| of the skinning matrices {soa_diff:.3e}");
    println!("frame cross-check (30 frames of sample 2 + blend + local-to-model + skinning, ozz without optimizer vs TroMotion exact): max |difference| of the skinning matrices' 3x3 part {frame_diff_linear:.3e} (elements up to {frame_mag_linear:.3}), of their translation {frame_diff_translation:.3e} (up to {frame_mag_translation:.3})\n");
    let nj = n as f64;
    let mut rows: Vec<JobRow> = Vec::new();

    for (name, mode, job) in [("sample_forward", Mode::Forward, ozz::Job::SampleForward), ("sample_reverse", Mode::Reverse, ozz::Job::SampleReverse), ("sample_seek", Mode::Seek, ozz::Job::SampleSeek)] {
        let mut cases = vec![ozz_case("ozz", &rig_opt, job), ozz_case("ozz_raw", &rig_raw, job)];
        for packed in [false, true] {
            let c = &c;
            let mut ch = TmChar::new(c, 0);
            let mut scratch = skeleton.rest_pose().to_vec();
            cases.push(tm_case(if packed { "compressed" } else { "exact" }, Box::new(move |it| tm_sample(c, &mut ch, &mut scratch, mode, packed, cj, it))));
        }
        {
            let c = &c;
            let mut ch = TmChar::new(c, 0);
            let mut scratch = skeleton.rest_pose_soa().to_vec();
            cases.push(tm_case("soa", Box::new(move |it| tm_sample_soa(c, &mut ch, &mut scratch, mode, cj, it))));
        }
        rows.push(JobRow { name: name.into(), joints: nj, unit: Unit::Joint, cases });
    }
    {
        let mut ch = TmChar::new(&c, 0);
        ch.prepare(&c);
        let cr = &c;
        rows.push(JobRow {
            name: "blend_2".into(),
            joints: nj,
            unit: Unit::Joint,
            cases: vec![
                ozz_case("ozz", &rig_opt, ozz::Job::Blend),
                tm_case(
                    "exact",
                    Box::new(move |it| {
                        let mut sum = 0.0;
                        for _ in 0..it {
                            let layers = [BlendLayer::new(&ch.pa, 0.5), BlendLayer::new(&ch.pb, 0.5)];
                            BlendingJob { skeleton: cr.skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut ch.blended }.run().unwrap();
                            sum += (ch.blended[cj].rotation.x + ch.blended[cj].translation.y) as f64;
                        }
                        sum
                    }),
                ),
                tm_case("soa", {
                    let mut ch = TmChar::new(&c, 0);
                    ch.prepare(&c);
                    Box::new(move |it| {
                        let mut sum = 0.0;
                        for _ in 0..it {
                            let layers = [SoaBlendLayer::new(&ch.sa, 0.5), SoaBlendLayer::new(&ch.sb, 0.5)];
                            SoaBlendingJob { skeleton: cr.skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut ch.sblended }.run().unwrap();
                            sum += (ch.sblended[cj / 4].rotation[0][cj % 4] + ch.sblended[cj / 4].translation[1][cj % 4]) as f64;
                        }
                        sum
                    })
                }),
            ],
        });
        let mut ch = TmChar::new(&c, 0);
        ch.prepare(&c);
        rows.push(JobRow {
            name: "local_to_model".into(),
            joints: nj,
            unit: Unit::Joint,
            cases: vec![
                ozz_case("ozz", &rig_opt, ozz::Job::LocalToModel),
                tm_case(
                    "exact",
                    Box::new(move |it| {
                        let mut sum = 0.0;
                        for _ in 0..it {
                            LocalToModelJob { skeleton: cr.skeleton, input: &ch.pa, output: &mut ch.model }.run().unwrap();
                            sum += ch.model[n - 1].w_axis.x as f64;
                        }
                        sum
                    }),
                ),
                tm_case("soa", {
                    let mut ch = TmChar::new(&c, 0);
                    ch.prepare(&c);
                    Box::new(move |it| {
                        let mut sum = 0.0;
                        for _ in 0..it {
                            SoaLocalToModelJob { skeleton: cr.skeleton, input: &ch.sa, output: &mut ch.model }.run().unwrap();
                            sum += ch.model[n - 1].w_axis.x as f64;
                        }
                        sum
                    })
                }),
            ],
        });
        let mut ch = TmChar::new(&c, 0);
        ch.prepare(&c);
        rows.push(JobRow {
            name: "skinning_matrices".into(),
            joints: nj,
            unit: Unit::Joint,
            cases: vec![
                ozz_case("ozz", &rig_opt, ozz::Job::Skinning),
                tm_case(
                    "exact",
                    Box::new(move |it| {
                        let mut sum = 0.0;
                        for _ in 0..it {
                            SkinningMatricesJob { skeleton: cr.skeleton, local_to_model: &ch.model, output: &mut ch.skin }.run().unwrap();
                            sum += ch.skin[n - 1].w_axis.x as f64;
                        }
                        sum
                    }),
                ),
            ],
        });
    }
    {
        let mut cases = vec![ozz_case("ozz", &rig_opt, ozz::Job::Frame), ozz_case("ozz_raw", &rig_raw, ozz::Job::Frame)];
        for side in Side::ALL {
            let cr = &c;
            let mut ch = TmChar::new(cr, 0);
            cases.push(tm_case(
                side.name(),
                Box::new(move |it| {
                    let mut sum = 0.0;
                    for _ in 0..it {
                        ch.step(cr, side);
                        sum += ch.skin[n - 1].w_axis.x as f64;
                    }
                    sum
                }),
            ));
        }
        let mut runtime = character_runtime(skeleton, &clips, a, b);
        cases.push(tm_case(
            "runtime",
            Box::new(move |it| {
                let mut sum = 0.0;
                for _ in 0..it {
                    runtime.run_frame(&FrameInput::new(1.0 / 60.0)).unwrap();
                    sum += runtime.skinning_matrices().unwrap()[n - 1].w_axis.x as f64;
                }
                sum
            }),
        ));
        rows.push(JobRow { name: "frame".into(), joints: nj, unit: Unit::Frame, cases });
    }
    for (k, &count) in args.crowd.iter().enumerate() {
        let (ro, rr) = &crowd_rigs[k];
        let mut cases = vec![ozz_case("ozz", ro, ozz::Job::CrowdFrame), ozz_case("ozz_raw", rr, ozz::Job::CrowdFrame)];
        for side in Side::ALL {
            let cr = &c;
            let mut crowd: Vec<TmChar> = (0..count).map(|i| TmChar::new(cr, i as i64 * CROWD_STRIDE)).collect();
            cases.push(tm_case(
                side.name(),
                Box::new(move |it| {
                    let mut sum = 0.0;
                    for _ in 0..it {
                        for ch in crowd.iter_mut() {
                            ch.step(cr, side);
                            sum += ch.skin[n - 1].w_axis.x as f64;
                        }
                    }
                    sum
                }),
            ));
        }
        rows.push(JobRow { name: format!("crowd_{count}"), joints: nj * count as f64, unit: Unit::Crowd, cases });
    }

    // --- Calibrate, then alternate ----------------------------------------
    let target_ns = args.target_ms * 1_000_000;
    for row in rows.iter_mut() {
        for case in row.cases.iter_mut() {
            calibrate(case, target_ns);
        }
    }
    for round in 0..args.rounds {
        for row in rows.iter_mut() {
            let k = row.cases.len();
            // Rotate the side order every round so no side always goes first.
            for s in 0..k {
                let case = &mut row.cases[(s + round) % k];
                let t0 = thread_cpu_ns();
                let sum = (case.run)(case.iters);
                let dt = thread_cpu_ns() - t0;
                assert!(sum.is_finite(), "{} {}: job failed", row.name, case.side);
                case.checksum += sum;
                if dt < 20_000_000 {
                    case.short += 1;
                }
                case.ns_per_iter.push(dt as f64 / case.iters as f64);
            }
        }
    }

    // --- Report -----------------------------------------------------------------
    let med = |row: &JobRow, side: &str| row.cases.iter().find(|c| c.side == side).map(|c| median(&c.ns_per_iter));
    let side = |row: &'_ JobRow, name: &str| row.cases.iter().position(|c| c.side == name);
    // Median over rounds of the per-round ratio (sides measured back to back).
    let paired = |row: &JobRow, num: &str, den: &str| match (side(row, num), side(row, den)) {
        (Some(i), Some(j)) => Some(median(&row.cases[i].ns_per_iter.iter().zip(&row.cases[j].ns_per_iter).map(|(x, y)| x / y).collect::<Vec<_>>())),
        _ => None,
    };
    let fastest = |row: &JobRow, name: &str| side(row, name).map(|i| row.cases[i].ns_per_iter.iter().cloned().fold(f64::MAX, f64::min));
    let fmt_unit = |row: &JobRow, ns: f64| {
        let per_joint = ns / row.joints;
        match row.unit {
            Unit::Joint => format!("{per_joint:.2}"),
            Unit::Frame => format!("{per_joint:.2} ({:.2} µs)", ns / 1e3),
            Unit::Crowd => format!("{per_joint:.2} ({:.3} ms)", ns / 1e6),
        }
    };
    println!("Median of {} rounds, thread CPU time; ns/joint (frame: µs/frame, crowd: ms/frame). ozz = optimized animation (AnimationOptimizer defaults), ozz raw = no optimizer; ratios are TroMotion / ozz (optimized) from the medians, [in brackets: median of the per-round ratios], < 1 means TroMotion is faster; spread = largest (max - min) / median over the row's sides.\n", args.rounds);
    println!("| job | ozz | ozz raw | TroMotion exact | TroMotion compressed | TroMotion SoA | TroMotion runtime | exact / ozz | compressed / ozz | SoA / ozz | exact / ozz raw | spread |");
    println!("|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|---:|");
    let mut json_jobs = Vec::new();
    for row in &rows {
        let cell = |side: &str| med(row, side).map(|ns| fmt_unit(row, ns)).unwrap_or_else(|| "—".into());
        let ratio = |num: &str, den: &str| match (med(row, num), med(row, den), paired(row, num, den)) {
            (Some(x), Some(y), Some(p)) => format!("{:.2} [{:.2}]", x / y, p),
            _ => "—".into(),
        };
        // Largest (max - min) / median over the row's sides.
        let spread = row.cases.iter().map(|c| (c.ns_per_iter.iter().cloned().fold(f64::MIN, f64::max) - c.ns_per_iter.iter().cloned().fold(f64::MAX, f64::min)) / median(&c.ns_per_iter)).fold(0.0, f64::max);
        println!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {:.0} % |",
            row.name,
            cell("ozz"),
            cell("ozz_raw"),
            cell("exact"),
            cell("compressed"),
            cell("soa"),
            cell("runtime"),
            ratio("exact", "ozz"),
            ratio("compressed", "ozz"),
            ratio("soa", "ozz"),
            ratio("exact", "ozz_raw"),
            spread * 100.0
        );
        let mut fields = vec![format!("\"joints\":{}", row.joints)];
        for case in &row.cases {
            let m = median(&case.ns_per_iter);
            fields.push(format!("\"{}_ns_per_joint\":{:.4}", case.side, m / row.joints));
            fields.push(format!("\"{}_ns_per_iter\":{:.1}", case.side, m));
            let (lo, hi) = case.ns_per_iter.iter().fold((f64::MAX, f64::MIN), |(lo, hi), &v| (lo.min(v), hi.max(v)));
            fields.push(format!("\"{}_min_max_ns_per_iter\":[{:.1},{:.1}]", case.side, lo, hi));
        }
        for (num, den) in [("exact", "ozz"), ("compressed", "ozz"), ("soa", "ozz"), ("runtime", "ozz"), ("exact", "ozz_raw")] {
            if let (Some(x), Some(y), Some(p), Some(fx), Some(fy)) = (med(row, num), med(row, den), paired(row, num, den), fastest(row, num), fastest(row, den)) {
                fields.push(format!("\"ratio_{num}_{den}\":{:.4},\"paired_ratio_{num}_{den}\":{p:.4},\"min_ratio_{num}_{den}\":{:.4}", x / y, fx / fy));
            }
        }
        json_jobs.push(format!("\"{}\":{{{}}}", row.name, fields.join(",")));
    }
    let short: Vec<String> = rows.iter().flat_map(|r| r.cases.iter().filter(|c| c.short > 0).map(move |c| format!("{} {} ({}x)", r.name, c.side, c.short))).collect();
    println!();
    println!("measurements under 20 ms: {}", if short.is_empty() { "none".to_string() } else { short.join(", ") });
    let checks: Vec<String> = rows.iter().flat_map(|r| r.cases.iter().map(move |c| format!("{}/{}={:.6e}", r.name, c.side, c.checksum))).collect();
    println!("checksums: {}", checks.join(" "));
    println!("wall time {:.1} s\n", wall.elapsed().as_secs_f64());
    println!(
        "{{\"bench\":\"ozz_peer\",\"model\":\"{}\",\"joints\":{n},\"rounds\":{},\"target_ms\":{},\"ozz\":{{\"version\":\"0.16.0\",\"iframe_interval\":{},\"simd\":\"{}\",\"cxxflags\":\"{}\",\"walking_bytes_raw\":{},\"walking_bytes_optimized\":{},\"running_bytes_raw\":{},\"running_bytes_optimized\":{}}},\"tromotion\":{{\"walking_bytes\":{},\"running_bytes\":{},\"walking_compressed_bytes\":{},\"running_compressed_bytes\":{}}},\"same_joint_order\":{same_order},\"crosscheck_max_position_diff\":{{\"ozz_raw\":{d_raw:.4e},\"ozz_optimized\":{d_opt:.4e},\"tromotion_compressed\":{d_cmp:.4e},\"max_abs_coord\":{extent:.4},\"frame_skinning_linear_max_abs_ozz_raw\":{frame_diff_linear:.4e},\"frame_skinning_translation_max_abs_ozz_raw\":{frame_diff_translation:.4e}}},\"jobs\":{{{}}}}}",
        args.model.replace('\\', "/"),
        args.rounds,
        args.target_ms,
        args.iframe_interval,
        ozz::simd(),
        env!("OZZ_PEER_CXXFLAGS"),
        sa_raw.bytes,
        sa_opt.bytes,
        sb_raw.bytes,
        sb_opt.bytes,
        a.memory_bytes(),
        b.memory_bytes(),
        ca.memory_bytes(),
        cb.memory_bytes(),
        json_jobs.join(",")
    );
}

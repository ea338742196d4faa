//! Motion matching, headless: the demo character, on a database of its own
//! locomotion clips and (when `../shared/assets/mocap/` is there) the CMU and
//! ozz motion capture retargeted onto it, steered along a scripted path
//! (stand, walk, turn, run, stop, turn back). Prints the database, then the
//! quality metrics: trajectory error, foot sliding, pose discontinuity at
//! switches against the largest jump inside the source clips, switches per
//! second, and the time per frame.
//!
//! `cargo run --release -p tromotion_core --example motion_matching_metrics [-- --own-clips-only] [--follow 0..1] [--json]`
use std::path::Path;
use std::time::Instant;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::motion_matching::{DatabaseSettings, LocomotionInput, MatcherSettings, MotionDatabase, MotionMatchingController, TrajectorySettings};
use tromotion_core::retarget::retarget_motion_capture_file;
use tromotion_core::{Clip, JointTransform, LocalToModelJob, LoopMode, SamplingContext, SamplingJob, Skeleton};

/// One leg of the scripted path: from `start_seconds`, walk at `speed` towards `yaw_degrees`.
struct Leg {
    start_seconds: f32,
    speed: f32,
    yaw_degrees: f32,
}

const SCRIPT: &[Leg] = &[
    Leg { start_seconds: 0.0, speed: 0.0, yaw_degrees: 0.0 },
    Leg { start_seconds: 1.5, speed: 1.3, yaw_degrees: 0.0 },
    Leg { start_seconds: 5.0, speed: 1.3, yaw_degrees: 90.0 },
    Leg { start_seconds: 8.0, speed: 3.0, yaw_degrees: 90.0 },
    Leg { start_seconds: 11.0, speed: 0.0, yaw_degrees: 90.0 },
    Leg { start_seconds: 13.0, speed: 1.3, yaw_degrees: 270.0 },
    Leg { start_seconds: 17.0, speed: 0.0, yaw_degrees: 270.0 },
];
const SECONDS: f32 = 19.0;
const RATE_HZ: f32 = 60.0;

fn main() {
    if let Err(e) = run() {
        eprintln!("motion_matching: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let own_only = args.iter().any(|a| a == "--own-clips-only");
    let json = args.iter().any(|a| a == "--json");
    // `--follow F`: TrajectorySettings::simulation_follows_animation (0: the character follows the simulation).
    let mut trajectory = TrajectorySettings::default();
    if let Some(i) = args.iter().position(|a| a == "--follow") {
        trajectory.simulation_follows_animation = args.get(i + 1).and_then(|v| v.parse().ok()).filter(|f: &f32| (0.0..=1.0).contains(f)).ok_or("--follow needs a number in 0..=1")?;
    }
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let model = root.join("assets/demo/character.glb");
    let import = import_file(&model, &ImportOptions::default()).map_err(|e| format!("{}: {e}", model.display()))?;
    let skeleton = &import.skeletons.first().ok_or("the demo has no skeleton")?.skeleton;
    let joints = skeleton.joint_count();

    // The database's clips: the demo's cycles (looping) and the mocap (play once).
    let mut clips: Vec<Clip> = Vec::new();
    let mut tags: Vec<&str> = Vec::new();
    for name in ["Idle", "Walk", "Run"] {
        let clip = import.clips.iter().find(|c| c.clip.name() == name).ok_or_else(|| format!("the demo has no clip '{name}'"))?;
        clips.push(clip.clip.with_loop_mode(LoopMode::Repeat));
        tags.push("demo");
    }
    let mocap = root.join("../shared/assets/mocap");
    if !own_only && mocap.is_dir() {
        for file in ["131_01.bvh", "131_02.bvh", "131_03.bvh", "pab_walk.fbx"] {
            for clip in retarget_motion_capture_file(mocap.join(file), skeleton).map_err(|e| e.to_string())? {
                clips.push(clip);
                tags.push("mocap");
            }
        }
    } else if !own_only {
        println!("(../shared/assets/mocap not found: the database holds the demo's own clips only)");
    }
    let tag_lists: Vec<[&str; 1]> = tags.iter().map(|t| [*t]).collect();
    let set: Vec<(&Clip, &[&str])> = clips.iter().zip(&tag_lists).map(|(c, t)| (c, &t[..])).collect();
    let settings = DatabaseSettings::default();
    let built = Instant::now();
    let database = MotionDatabase::build(skeleton, &set, &settings).map_err(|e| e.to_string())?;
    let build_ms = built.elapsed().as_secs_f64() * 1e3;
    let file_bytes = database.to_bytes().len();

    // The source clips' own largest per-frame joint jump and foot sliding, for comparison.
    let (hips, feet) = (joint(skeleton, "hips")?, [joint(skeleton, "foot.L")?, joint(skeleton, "foot.R")?]);
    let floor = lowest_foot(skeleton, &clips, feet);
    let contact_height = floor + 0.03;
    let mut source_jump = 0.0f32;
    let mut source_slide = Slide::default();
    for clip in &clips {
        let (jump, slide) = source_motion(skeleton, clip, feet, contact_height);
        source_jump = source_jump.max(jump);
        source_slide.add(&slide);
    }

    // The scripted run.
    let mut controller = MotionMatchingController::new(skeleton, &database, &clips, MatcherSettings::default(), trajectory, [0.0, 0.0], 0.0)
        .map_err(|e| e.to_string())?;
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![glam::Mat4::IDENTITY; joints];
    let dt = 1.0 / RATE_HZ;
    let frames = (SECONDS * RATE_HZ) as usize;
    let mut previous_world: Vec<[f32; 3]> = Vec::new();
    let (mut gap_sum, mut gap_max, mut yaw_sum, mut yaw_max) = (0.0f64, 0.0f32, 0.0f64, 0.0f32);
    let (mut switch_jump, mut other_jump) = (0.0f32, 0.0f32);
    let mut slide = Slide::default();
    let (mut search_ns, mut searches, mut plain_ns, mut plain) = (0u128, 0u64, 0u128, 0u64);
    let mut clip_seconds = vec![0.0f32; clips.len()];
    for f in 0..frames {
        let t = f as f32 * dt;
        let leg = SCRIPT.iter().rev().find(|l| l.start_seconds <= t).unwrap_or(&SCRIPT[0]);
        let yaw = leg.yaw_degrees.to_radians();
        let input = LocomotionInput { velocity_xz: [leg.speed * yaw.sin(), leg.speed * yaw.cos()], yaw_radians: yaw };
        let start = Instant::now();
        let outcome = controller.update(skeleton, &database, &clips, input, dt, &mut pose).map_err(|e| e.to_string())?;
        let ns = start.elapsed().as_nanos();
        if outcome.searched {
            search_ns += ns;
            searches += 1;
        } else {
            plain_ns += ns;
            plain += 1;
        }
        clip_seconds[controller.matcher.playing().0] += dt;
        LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().map_err(|e| e.to_string())?;
        let place = controller.character_transform().to_matrix();
        let world: Vec<[f32; 3]> = model.iter().map(|m| (place * *m).w_axis.truncate().to_array()).collect();
        if !previous_world.is_empty() {
            let jump = world.iter().zip(&previous_world).map(|(a, b)| dist3(*a, *b)).fold(0.0f32, f32::max);
            if outcome.switched {
                switch_jump = switch_jump.max(jump);
            } else {
                other_jump = other_jump.max(jump);
            }
            for &foot in &feet {
                slide.sample(previous_world[foot], world[foot], contact_height, dt);
            }
        }
        previous_world = world;
        let sim = controller.trajectory;
        let gap = ((controller.character_xz[0] - sim.position_xz[0]).powi(2) + (controller.character_xz[1] - sim.position_xz[1]).powi(2)).sqrt();
        let yaw_gap = wrap(controller.character_yaw - sim.yaw_radians).abs();
        gap_sum += gap as f64;
        gap_max = gap_max.max(gap);
        yaw_sum += yaw_gap as f64;
        yaw_max = yaw_max.max(yaw_gap);
    }
    let stats = controller.matcher.stats();
    let n = frames as f64;
    let report = Report {
        database_frames: database.frame_count(),
        features: database.feature_count(),
        file_bytes_per_frame: file_bytes as f64 / database.frame_count() as f64,
        memory_bytes_per_frame: database.memory_bytes() as f64 / database.frame_count() as f64,
        build_ms,
        trajectory_error_mean_m: gap_sum / n,
        trajectory_error_max_m: gap_max,
        facing_error_mean_rad: yaw_sum / n,
        facing_error_max_rad: yaw_max,
        foot_sliding_m_per_s: slide.mean(),
        source_foot_sliding_m_per_s: source_slide.mean(),
        switch_jump_m: switch_jump,
        other_jump_m: other_jump,
        source_jump_m: source_jump,
        switches_per_second: stats.switches as f64 / SECONDS as f64,
        searches_per_second: stats.searches as f64 / SECONDS as f64,
        frame_with_search_us: search_ns as f64 / 1e3 / searches.max(1) as f64,
        frame_without_search_us: plain_ns as f64 / 1e3 / plain.max(1) as f64,
        matcher_bytes: controller.matcher.memory_bytes(),
    };
    if json {
        println!("{}", report.json());
        return Ok(());
    }
    println!(
        "database: {} clips, {} frames at {} Hz, {} features per frame, built in {:.0} ms",
        clips.len(),
        report.database_frames,
        database.sample_rate_hz(),
        report.features,
        build_ms
    );
    println!(
        "  {:.1} bytes per frame in the file, {:.1} in memory (features, search boxes, tables)",
        report.file_bytes_per_frame, report.memory_bytes_per_frame
    );
    println!("scripted path: {SECONDS} s at {RATE_HZ} Hz (stand, walk 1.3 m/s, turn 90°, run 3 m/s, stop, walk back, stop)");
    println!("| metric | value |\n|---|---:|");
    println!("| trajectory error, character vs simulated root, mean / max | {:.3} / {:.3} m |", report.trajectory_error_mean_m, report.trajectory_error_max_m);
    println!("| facing error, mean / max | {:.3} / {:.3} rad |", report.facing_error_mean_rad, report.facing_error_max_rad);
    println!(
        "| foot sliding (mean horizontal foot speed in contact: height < {:.3} m, speed < 1 m/s) | {:.3} m/s (source clips: {:.3}) |",
        contact_height, report.foot_sliding_m_per_s, report.source_foot_sliding_m_per_s
    );
    println!("| largest joint jump in a frame, at a switch / elsewhere | {:.3} / {:.3} m (source clips: {:.3}) |", switch_jump, other_jump, source_jump);
    println!("| switches / searches per second | {:.2} / {:.2} |", report.switches_per_second, report.searches_per_second);
    println!("| time per frame, with / without a search | {:.1} / {:.1} µs |", report.frame_with_search_us, report.frame_without_search_us);
    println!("| matcher memory per character | {} bytes |", report.matcher_bytes);
    println!("clips: mean hips speed on the ground as authored, and time played on the path");
    for (clip, s) in clips.iter().zip(&clip_seconds) {
        let p = positions(skeleton, clip);
        let (a, b) = (p[0][hips], p[p.len() - 1][hips]);
        let speed = ((b[0] - a[0]).powi(2) + (b[2] - a[2]).powi(2)).sqrt() / clip.duration_seconds().max(1e-6);
        println!("  {:<10} {:5.2} m/s  {:5.2} s played", clip.name(), speed, s);
    }
    Ok(())
}

struct Report {
    database_frames: usize,
    features: usize,
    file_bytes_per_frame: f64,
    memory_bytes_per_frame: f64,
    build_ms: f64,
    trajectory_error_mean_m: f64,
    trajectory_error_max_m: f32,
    facing_error_mean_rad: f64,
    facing_error_max_rad: f32,
    foot_sliding_m_per_s: f64,
    source_foot_sliding_m_per_s: f64,
    switch_jump_m: f32,
    other_jump_m: f32,
    source_jump_m: f32,
    switches_per_second: f64,
    searches_per_second: f64,
    frame_with_search_us: f64,
    frame_without_search_us: f64,
    matcher_bytes: usize,
}

impl Report {
    fn json(&self) -> String {
        format!(
            "{{\"database_frames\": {}, \"features\": {}, \"file_bytes_per_frame\": {:.2}, \"memory_bytes_per_frame\": {:.2}, \"build_ms\": {:.1}, \
\"trajectory_error_mean_m\": {:.5}, \"trajectory_error_max_m\": {:.5}, \"facing_error_mean_rad\": {:.5}, \"facing_error_max_rad\": {:.5}, \
\"foot_sliding_m_per_s\": {:.5}, \"source_foot_sliding_m_per_s\": {:.5}, \"switch_jump_m\": {:.5}, \"other_jump_m\": {:.5}, \"source_jump_m\": {:.5}, \
\"switches_per_second\": {:.3}, \"searches_per_second\": {:.3}, \"frame_with_search_us\": {:.2}, \"frame_without_search_us\": {:.2}, \"matcher_bytes\": {}}}",
            self.database_frames,
            self.features,
            self.file_bytes_per_frame,
            self.memory_bytes_per_frame,
            self.build_ms,
            self.trajectory_error_mean_m,
            self.trajectory_error_max_m,
            self.facing_error_mean_rad,
            self.facing_error_max_rad,
            self.foot_sliding_m_per_s,
            self.source_foot_sliding_m_per_s,
            self.switch_jump_m,
            self.other_jump_m,
            self.source_jump_m,
            self.switches_per_second,
            self.searches_per_second,
            self.frame_with_search_us,
            self.frame_without_search_us,
            self.matcher_bytes
        )
    }
}

/// Horizontal foot speed while in contact (height below a threshold, speed under 1 m/s).
#[derive(Default)]
struct Slide {
    speed_sum: f64,
    samples: u64,
}

impl Slide {
    fn sample(&mut self, before: [f32; 3], now: [f32; 3], contact_height: f32, dt: f32) {
        // In contact: low (both positions under the threshold) and slow (under 1 m/s: not a swing skimming the ground).
        let (dx, dz) = (now[0] - before[0], now[2] - before[2]);
        let speed = (dx * dx + dz * dz).sqrt() / dt;
        if before[1] < contact_height && now[1] < contact_height && speed < 1.0 {
            self.speed_sum += speed as f64;
            self.samples += 1;
        }
    }
    fn add(&mut self, other: &Slide) {
        self.speed_sum += other.speed_sum;
        self.samples += other.samples;
    }
    fn mean(&self) -> f64 {
        self.speed_sum / self.samples.max(1) as f64
    }
}

fn joint(skeleton: &Skeleton, name: &str) -> Result<usize, String> {
    skeleton.joint_index(name).ok_or_else(|| format!("the demo skeleton has no joint '{name}'"))
}

fn dist3(a: [f32; 3], b: [f32; 3]) -> f32 {
    ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
}

fn wrap(a: f32) -> f32 {
    use std::f32::consts::{PI, TAU};
    (a + PI).rem_euclid(TAU) - PI
}

/// Model-space joint positions of `clip` at 60 Hz (root motion left in the pose).
fn positions(skeleton: &Skeleton, clip: &Clip) -> Vec<Vec<[f32; 3]>> {
    let mut context = SamplingContext::for_clip(clip);
    let mut pose: Vec<JointTransform> = skeleton.rest_pose().to_vec();
    let mut model = vec![glam::Mat4::IDENTITY; skeleton.joint_count()];
    let frames = (clip.duration_seconds() * RATE_HZ) as usize + 1;
    (0..frames)
        .map(|k| {
            let t = (k as f32 / RATE_HZ).min(clip.duration_seconds());
            let _ = SamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run();
            let _ = LocalToModelJob { skeleton, input: &pose, output: &mut model }.run();
            model.iter().map(|m| m.w_axis.truncate().to_array()).collect()
        })
        .collect()
}

fn lowest_foot(skeleton: &Skeleton, clips: &[Clip], feet: [usize; 2]) -> f32 {
    clips.iter().flat_map(|c| positions(skeleton, c)).flat_map(|p| feet.map(|f| p[f][1])).fold(f32::INFINITY, f32::min)
}

/// The largest per-frame joint jump and the foot sliding of a clip played as authored.
fn source_motion(skeleton: &Skeleton, clip: &Clip, feet: [usize; 2], contact_height: f32) -> (f32, Slide) {
    let frames = positions(skeleton, clip);
    let mut slide = Slide::default();
    let mut jump = 0.0f32;
    for w in frames.windows(2) {
        jump = jump.max(w[0].iter().zip(&w[1]).map(|(a, b)| dist3(*a, *b)).fold(0.0, f32::max));
        for &f in &feet {
            slide.sample(w[0][f], w[1][f], contact_height, 1.0 / RATE_HZ);
        }
    }
    (jump, slide)
}

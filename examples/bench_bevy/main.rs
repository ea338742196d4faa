//! Side-by-side benchmark: N demo characters animated headless by Bevy's own
//! animation (bevy_animation) and by TroMotion (each writeback mode: direct
//! skin matrices, joint GlobalTransforms, joint Transforms), plus a baseline
//! with the same scene and nothing animated. `--csv FILE` also writes the rows
//! for `tools/bench_report`.
//!
//! ```text
//! cargo run --release --example bench_bevy --features bevy_animation -- --count 1000 --frames 300
//! ```
//!
//! Without `--mode` the example runs every mode for every count (`--count` may
//! be repeated or comma separated, default 100,1000), each in a child process
//! of itself (a fresh app, thread pool and allocator each time), and prints a
//! Markdown table. `--mode baseline|bevy|tromotion-direct|tromotion-direct-exact|tromotion-direct-solo|tromotion-globals|tromotion-transforms`
//! runs one mode in this process. TroMotion rows are measured after the
//! plugin's background clip compression has finished; the row "exact clips"
//! runs the SkinMatrices mode with `TroMotionPlugin::with_exact_clips()`.
//!
//! Measured: the wall time of `app.update()` (mean, median, p95 after warm-up),
//! and the "anim span": wall time from a marker system before `AnimationSystems`
//! to one after transform propagation and TroMotion's `WriteGlobals`, both in
//! `PostUpdate` (animation + TroMotion binding/update/writeback + propagation;
//! other PostUpdate systems may overlap on the multi-threaded executor).
//!
//! The variable schedule is the same in every mode (SplitMix64 seeds per
//! character): speed = base + 1.2 sin(0.4 t + phase) in 0..3.5, a jump every
//! 3–9 s, waving toggled every 1.5–6 s, and a steady turn of the character root.
//! Bevy's side blends Idle/Walk/Run with the 1D blend-space weights of
//! `bench.sm.ron` (the demo machine with cross-fades only; samples 0, 1.4, 3.5) as active-animation weights of one
//! shared `AnimationGraph`, and cross-fades to Jump (0.15 s in, 0.25 s out at its
//! end, smoothstep) by scaling the weights (see `drive_bevy` for why not
//! `AnimationTransitions`), and plays Wave masked to the upper body (mask
//! group 0 = the lower body, faded as the machine's `upper` layer).
//!
//! Both sides get Bevy's compute task pool with every core
//! ([`all_cores_task_pools`]; Bevy's default leaves one compute thread on a
//! 2-core machine). The `bevy_animation` feature that this example needs
//! puts bevy_animation's (idle) systems into every app; the row
//! "TroMotion SkinMatrices, no bevy_animation systems" switches them off
//! (`AnimationSystems` under a never-true run condition) to show TroMotion's
//! cost alone.

#[path = "../common/mod.rs"]
mod common;
mod bevy_side;

use bevy_side::*;

use bevy::animation::graph::AnimationGraphHandle;
use bevy::animation::{AnimationPlayer, AnimationPlugin};
use bevy::app::AnimationSystems;
use bevy::gltf::Gltf;
use bevy::prelude::*;
use bevy::transform::TransformSystems;
use common::*;
use std::time::{Duration, Instant};
use tromotion::bevy::{TroMotionAnimator, TroMotionPlugin, TroMotionSystems, WritebackMode};
use tromotion::state_machine::{Value, VariableId};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum Mode {
    Baseline,
    Bevy,
    TroDirect,
    TroDirectExact,
    TroDirectSolo,
    TroGlobals,
    TroTransforms,
}

impl Mode {
    const ALL: [Mode; 7] = [Mode::Baseline, Mode::Bevy, Mode::TroDirect, Mode::TroDirectExact, Mode::TroDirectSolo, Mode::TroGlobals, Mode::TroTransforms];
    fn tromotion(self) -> Option<WritebackMode> {
        match self {
            Mode::TroDirect | Mode::TroDirectExact | Mode::TroDirectSolo => Some(WritebackMode::SkinMatrices),
            Mode::TroGlobals => Some(WritebackMode::GlobalTransforms),
            Mode::TroTransforms => Some(WritebackMode::Transforms),
            Mode::Baseline | Mode::Bevy => None,
        }
    }
    fn name(self) -> &'static str {
        match self {
            Mode::Baseline => "baseline",
            Mode::Bevy => "bevy",
            Mode::TroDirect => "tromotion-direct",
            Mode::TroDirectExact => "tromotion-direct-exact",
            Mode::TroDirectSolo => "tromotion-direct-solo",
            Mode::TroGlobals => "tromotion-globals",
            Mode::TroTransforms => "tromotion-transforms",
        }
    }
    fn label(self) -> &'static str {
        match self {
            Mode::Baseline => "baseline (nothing animated)",
            Mode::Bevy => "bevy_animation",
            Mode::TroDirect => "TroMotion SkinMatrices (direct, default)",
            Mode::TroDirectExact => "TroMotion SkinMatrices, exact clips",
            Mode::TroDirectSolo => "TroMotion SkinMatrices, no bevy_animation systems",
            Mode::TroGlobals => "TroMotion GlobalTransforms",
            Mode::TroTransforms => "TroMotion Transforms",
        }
    }
    fn parse(s: &str) -> Result<Mode, String> {
        Mode::ALL.into_iter().find(|m| m.name() == s).ok_or_else(|| format!("unknown mode '{s}' (baseline, bevy, tromotion-direct, tromotion-direct-exact, tromotion-direct-solo, tromotion-globals, tromotion-transforms)"))
    }
}

#[derive(Resource, Clone, Debug)]
struct Options {
    counts: Vec<usize>,
    frames: usize,
    warmup: usize,
    mode: Option<Mode>,
    csv: Option<String>,
    repeat: usize,
}

impl Options {
    fn parse() -> Result<Options, String> {
        let mut o = Options { counts: Vec::new(), frames: 300, warmup: 60, mode: None, csv: None, repeat: 1 };
        let mut args = std::env::args().skip(1);
        while let Some(arg) = args.next() {
            let mut value = |name: &str| args.next().ok_or_else(|| format!("{name} needs a value"));
            match arg.as_str() {
                "--count" => {
                    for c in value("--count")?.split(',') {
                        o.counts.push(c.trim().parse().map_err(|e| format!("--count: {e}"))?);
                    }
                }
                "--frames" => o.frames = value("--frames")?.parse().map_err(|e| format!("--frames: {e}"))?,
                "--warmup" => o.warmup = value("--warmup")?.parse().map_err(|e| format!("--warmup: {e}"))?,
                "--mode" => o.mode = Some(Mode::parse(&value("--mode")?)?),
                "--csv" => o.csv = Some(value("--csv")?),
                "--repeat" => o.repeat = value("--repeat")?.parse().map_err(|e| format!("--repeat: {e}"))?,
                "-h" | "--help" => return Err(String::new()),
                other => return Err(format!("unknown argument '{other}'")),
            }
        }
        if o.counts.is_empty() {
            o.counts = vec![100, 1000];
        }
        if o.repeat == 0 {
        return Err("--repeat must be at least 1".to_owned());
    }
    if o.frames == 0 {
            return Err("--frames must be at least 1".to_owned());
        }
        Ok(o)
    }
}

const USAGE: &str = "usage: bench_bevy [--count N[,N…]]… [--frames F] [--warmup W] [--mode baseline|bevy|tromotion-direct|tromotion-direct-solo|tromotion-globals|tromotion-transforms] [--csv FILE] [--repeat R]";

/// Blend-space samples of the machine's Locomotion state (Idle, Walk, Run).
pub(crate) const LOCO_SPEEDS: [f32; 3] = [0.0, 1.4, 3.5];
/// The machine both sides play: the demo's, cross-fades only (Bevy's graph
/// has no inertialisation or sync groups).
const BENCH_MACHINE: &str = "demo/bench.sm.ron";

/// Jump cross-fade durations (as in bench.sm.ron).
pub(crate) const JUMP_IN: f32 = 0.15;
pub(crate) const JUMP_OUT: f32 = 0.25;

/// The per-character variable schedule, identical in every mode.
#[derive(Component)]
pub(crate) struct Agent {
    rng: SplitMix,
    base_speed: f32,
    phase: f32,
    turn_rate: f32,
    next_jump: f32,
    next_wave_toggle: f32,
    // This frame's variables (set by `schedule_agents`).
    speed: f32,
    jump: bool,
    waving: bool,
    waving_changed: bool,
}

/// TroMotion variable ids, once bound.
#[derive(Component, Default)]
struct TroIds(Option<[VariableId; 3]>);

/// The demo glTF as Bevy loads it (bevy_animation's clips).
#[derive(Resource)]
pub(crate) struct DemoGltf(pub(crate) Handle<Gltf>);

/// Anim-span timing (PostUpdate markers).
#[derive(Resource, Default)]
struct Span {
    start: Option<Instant>,
    mid: Option<Instant>,
    /// Start → after animation (Bevy's, TroMotion's up to `WriteTransforms`).
    anim: Duration,
    /// That → after propagation and `WriteGlobals`.
    propagate: Duration,
}

fn main() -> std::process::ExitCode {
    let options = match Options::parse() {
        Ok(o) => o,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("bench_bevy: {e}");
            }
            eprintln!("{USAGE}");
            return if e.is_empty() { std::process::ExitCode::SUCCESS } else { std::process::ExitCode::FAILURE };
        }
    };
    match options.mode {
        Some(mode) => {
            let mut ok = true;
            for &count in &options.counts {
                ok &= run_one(&options, mode, count).is_ok();
            }
            if ok { std::process::ExitCode::SUCCESS } else { std::process::ExitCode::FAILURE }
        }
        None => run_all(&options),
    }
}

/// One measurement, parsed back from a child's `RESULT` line.
#[derive(Clone, Debug)]
struct Row {
    mode: Mode,
    count: usize,
    stats: [f64; 3],
    /// Animation mean, median; propagation(+globals) mean, median.
    span: [f64; 4],
}

/// One row per (mode, count): the per-column median over the rounds.
fn median_rows(rows: &[Row]) -> Vec<Row> {
    let mut out: Vec<Row> = Vec::new();
    for r in rows {
        if out.iter().any(|o| o.mode == r.mode && o.count == r.count) {
            continue;
        }
        let same: Vec<&Row> = rows.iter().filter(|o| o.mode == r.mode && o.count == r.count).collect();
        let median = |f: &dyn Fn(&Row) -> f64| {
            let mut v: Vec<f64> = same.iter().map(|r| f(r)).collect();
            v.sort_by(f64::total_cmp);
            let n = v.len();
            if n % 2 == 1 { v[n / 2] } else { 0.5 * (v[n / 2 - 1] + v[n / 2]) }
        };
        out.push(Row {
            mode: r.mode,
            count: r.count,
            stats: [median(&|r| r.stats[0]), median(&|r| r.stats[1]), median(&|r| r.stats[2])],
            span: [median(&|r| r.span[0]), median(&|r| r.span[1]), median(&|r| r.span[2]), median(&|r| r.span[3])],
        });
    }
    out
}

fn run_all(options: &Options) -> std::process::ExitCode {
    let exe = std::env::current_exe().expect("current exe");
    let mut rows = Vec::new();
    // Rounds interleave every mode and count, so slow phases of a noisy
    // machine hit all of them; each cell is then the median over rounds.
    for round in 0..options.repeat {
    for &count in &options.counts {
        for mode in Mode::ALL {
            eprintln!("== {} × {count} (round {} of {}) ==", mode.label(), round + 1, options.repeat);
            let out = std::process::Command::new(&exe)
                .args(["--mode", mode.name(), "--count", &count.to_string(), "--frames", &options.frames.to_string(), "--warmup", &options.warmup.to_string()])
                .stderr(std::process::Stdio::inherit())
                .output();
            let out = match out {
                Ok(o) => o,
                Err(e) => {
                    eprintln!("bench_bevy: could not run {}: {e}", exe.display());
                    return std::process::ExitCode::FAILURE;
                }
            };
            let stdout = String::from_utf8_lossy(&out.stdout);
            for line in stdout.lines() {
                eprintln!("  {line}");
                if let Some(rest) = line.strip_prefix("RESULT ") {
                    let f: Vec<f64> = rest.split_whitespace().skip(2).filter_map(|x| x.parse().ok()).collect();
                    if f.len() == 7 {
                        rows.push(Row { mode, count, stats: [f[0], f[1], f[2]], span: [f[3], f[4], f[5], f[6]] });
                    }
                }
            }
            if !out.status.success() {
                eprintln!("bench_bevy: {} × {count} failed ({})", mode.name(), out.status);
            }
        }
    }
    }
    let rows = median_rows(&rows);
    println!();
    println!("Wall time per `app.update()` in ms, {} measured frames after {} warm-up frames. Animation = PostUpdate marker before `AnimationSystems` → marker after `AnimationSystems` and TroMotion's `WriteTransforms`; propagation = that → after `TransformSystems::Propagate` and TroMotion's `WriteGlobals` (mean / median). Ratios = mean / bevy_animation's mean. Each cell is the median over {} interleaved rounds.", options.frames, options.warmup, options.repeat);
    println!();
    println!("| N | mode | update mean | median | p95 | ratio vs bevy | animation | propagation (+globals) | anim+prop | anim+prop ratio vs bevy |");
    println!("|---:|---|---:|---:|---:|---:|---:|---:|---:|---:|");
    for &count in &options.counts {
        let bevy = rows.iter().find(|r| r.count == count && r.mode == Mode::Bevy).cloned();
        for r in rows.iter().filter(|r| r.count == count) {
            let ratio = |a: f64, b: Option<f64>| b.map_or("–".to_owned(), |b| format!("{:.2}×", a / b));
            println!(
                "| {} | {} | {:.3} | {:.3} | {:.3} | {} | {:.3} / {:.3} | {:.3} / {:.3} | {:.3} | {} |",
                count,
                r.mode.label(),
                r.stats[0],
                r.stats[1],
                r.stats[2],
                ratio(r.stats[0], bevy.as_ref().map(|b| b.stats[0])),
                r.span[0],
                r.span[1],
                r.span[2],
                r.span[3],
                r.span[0] + r.span[2],
                ratio(r.span[0] + r.span[2], bevy.as_ref().map(|b| b.span[0] + b.span[2])),
            );
        }
    }
    if let Some(path) = &options.csv {
        let mut text = String::from("mode,count,frames,mean_ms,median_ms,p95_ms,segment_ms\n");
        for r in &rows {
            text += &format!("{},{},{},{:.4},{:.4},{:.4},{:.4}\n", r.mode.name(), r.count, options.frames, r.stats[0], r.stats[1], r.stats[2], r.span[0] + r.span[2]);
        }
        if let Some(dir) = std::path::Path::new(path).parent() {
            let _ = std::fs::create_dir_all(dir);
        }
        if let Err(e) = std::fs::write(path, text) {
            eprintln!("bench_bevy: cannot write {path}: {e}");
            return std::process::ExitCode::FAILURE;
        }
        eprintln!("wrote {path}");
    }
    std::process::ExitCode::SUCCESS
}

#[derive(Resource, Clone, Copy)]
struct Run {
    mode: Mode,
    count: usize,
}

fn spawn_crowd(mut commands: Commands, asset_server: Res<AssetServer>, run: Res<Run>) {
    let mut seeds = SplitMix(0x7E04_0710);
    for i in 0..run.count {
        let mut rng = SplitMix(seeds.next_u64());
        let home = grid_position(i, run.count);
        let yaw = rng.range(0.0, std::f32::consts::TAU);
        let agent = Agent {
            base_speed: rng.range(0.0, 3.5),
            phase: rng.range(0.0, std::f32::consts::TAU),
            turn_rate: rng.range(-0.8, 0.8),
            next_jump: rng.range(1.0, 8.0),
            next_wave_toggle: rng.range(0.5, 5.0),
            speed: 0.0,
            jump: false,
            waving: false,
            waving_changed: false,
            rng,
        };
        let transform = Transform::from_translation(home).with_rotation(Quat::from_rotation_y(yaw));
        match run.mode {
            Mode::TroDirect | Mode::TroDirectExact | Mode::TroDirectSolo | Mode::TroGlobals | Mode::TroTransforms => {
                let writeback = run.mode.tromotion().expect("a TroMotion mode");
                let (scene, animator) = character_bundle(&asset_server, DEMO_MODEL, BENCH_MACHINE);
                commands.spawn((scene, animator.with_writeback(writeback), transform, agent, TroIds::default()));
            }
            Mode::Bevy | Mode::Baseline => {
                let scene = WorldAssetRoot(asset_server.load(GltfAssetLabel::Scene(0).from_asset(DEMO_MODEL)));
                commands.spawn((scene, transform, agent));
            }
        }
    }
}

/// The variable schedule and the steering (every mode, in parallel).
fn schedule_agents(time: Res<Time>, mut agents: Query<(&mut Agent, &mut Transform)>) {
    let t = time.elapsed_secs();
    let dt = time.delta_secs();
    agents.par_iter_mut().for_each(|(mut agent, mut transform)| {
        let agent = &mut *agent;
        agent.speed = (agent.base_speed + 1.2 * (0.4 * t + agent.phase).sin()).clamp(0.0, 3.5);
        agent.jump = t >= agent.next_jump;
        if agent.jump {
            agent.next_jump = t + agent.rng.range(3.0, 9.0);
        }
        agent.waving_changed = t >= agent.next_wave_toggle;
        if agent.waving_changed {
            agent.waving = !agent.waving;
            agent.next_wave_toggle = t + agent.rng.range(1.5, 6.0);
        }
        transform.rotate_y(agent.turn_rate * dt);
    });
}

fn drive_tromotion(mut agents: Query<(&Agent, &mut TroIds, &mut TroMotionAnimator)>) {
    agents.par_iter_mut().for_each(|(agent, mut ids, mut animator)| {
        if ids.0.is_none() {
            ids.0 = (|| Some([animator.variable_id("speed")?, animator.variable_id("jump")?, animator.variable_id("waving")?]))();
        }
        let Some([speed, jump, waving]) = ids.0 else { return };
        let _ = animator.set_by_id(speed, Value::Float(agent.speed));
        if agent.jump {
            let _ = animator.set_by_id(jump, Value::Trigger(true));
        }
        if agent.waving_changed {
            let _ = animator.set_by_id(waving, Value::Bool(agent.waving));
        }
    });
}

/// TroMotion stage marks (Bind, Update, Events, WriteTransforms ends), for
/// the per-stage breakdown the TroMotion modes print.
#[derive(Resource, Default)]
struct Stages {
    marks: [Option<Instant>; 5],
    sums: [Duration; 4],
    frames: u32,
}

fn mark<const I: usize>(mut stages: ResMut<Stages>) {
    stages.marks[I] = Some(Instant::now());
    if I == 4 {
        let marks = stages.marks;
        if let [Some(a), Some(b), Some(c), Some(d), Some(e)] = marks {
            for (i, (x, y)) in [(a, b), (b, c), (c, d), (d, e)].into_iter().enumerate() {
                stages.sums[i] += y.saturating_duration_since(x);
            }
            stages.frames += 1;
        }
        stages.marks = [None; 5];
    }
}

fn span_start(mut span: ResMut<Span>) {
    span.start = Some(Instant::now());
}

fn span_mid(mut span: ResMut<Span>) {
    let now = Instant::now();
    if let Some(start) = span.start.take() {
        span.anim = now - start;
        span.mid = Some(now);
    }
}

fn span_end(mut span: ResMut<Span>) {
    if let Some(mid) = span.mid.take() {
        span.propagate = mid.elapsed();
    }
}

fn ready_count(world: &mut World, mode: Mode) -> usize {
    match mode {
        Mode::TroDirect | Mode::TroDirectExact | Mode::TroDirectSolo | Mode::TroGlobals | Mode::TroTransforms => world.query::<&TroMotionAnimator>().iter(world).filter(|a| a.is_bound()).count(),
        Mode::Bevy => world.query_filtered::<(), (With<AnimationPlayer>, With<AnimationGraphHandle>)>().iter(world).count(),
        Mode::Baseline => world.query_filtered::<(), With<AnimationPlayer>>().iter(world).count(),
    }
}

/// Sanity check that something is animated: how many of the first character's
/// descendants change their root-relative pose over one more update.
fn moving_descendants(app: &mut App) -> (usize, usize) {
    fn relative(world: &mut World) -> Vec<(Entity, Mat4)> {
        // The character nearest the origin (far ones lose f32 precision).
        let Some((root, _)) = world.query_filtered::<(Entity, &Transform), With<Agent>>().iter(world).map(|(e, t)| (e, t.translation.length())).min_by(|a, b| a.1.total_cmp(&b.1)) else { return Vec::new() };
        let mut children = world.query::<&Children>();
        let mut stack = vec![root];
        let mut all = Vec::new();
        while let Some(e) = stack.pop() {
            if let Ok(c) = children.get(world, e) {
                stack.extend(c.iter());
            }
            all.push(e);
        }
        let mut globals = world.query::<&GlobalTransform>();
        let Ok(root_global) = globals.get(world, root) else { return Vec::new() };
        let inverse = root_global.to_matrix().inverse();
        all.into_iter().skip(1).filter_map(|e| globals.get(world, e).ok().map(|g| (e, inverse * g.to_matrix()))).collect()
    }
    let before = relative(app.world_mut());
    app.update();
    let after = relative(app.world_mut());
    let moved = before.iter().zip(&after).filter(|((a, m), (b, n))| a == b && !m.abs_diff_eq(*n, 1e-4)).count();
    (moved, before.len())
}

fn stats(samples: &[Duration]) -> [f64; 3] {
    let [mean, median, p95, _] = frame_stats(samples).unwrap_or([0.0; 4]);
    [mean, median, p95]
}

fn run_one(options: &Options, mode: Mode, count: usize) -> Result<(), ()> {
    let mut app = App::new();
    add_headless_plugins(&mut app, false);
    // Required: with `gltf_animation` Bevy's glTF loader produces AnimationClips.
    app.add_plugins(AnimationPlugin);
    if mode == Mode::TroDirectSolo {
        app.configure_sets(PostUpdate, AnimationSystems.run_if(|| false));
    }
    if mode.tromotion().is_some() {
        let plugin = if mode == Mode::TroDirectExact { TroMotionPlugin::default().with_exact_clips() } else { TroMotionPlugin::default() };
        app.add_plugins(plugin).add_systems(Update, drive_tromotion.after(schedule_agents)).init_resource::<Stages>().add_systems(
            PostUpdate,
            (
                mark::<0>.after(AnimationSystems).before(TroMotionSystems::Bind),
                mark::<1>.after(TroMotionSystems::Bind).before(TroMotionSystems::Update),
                mark::<2>.after(TroMotionSystems::Update).before(TroMotionSystems::Events),
                mark::<3>.after(TroMotionSystems::Events).before(TroMotionSystems::WriteTransforms),
                mark::<4>.after(TroMotionSystems::WriteTransforms).before(TransformSystems::Propagate),
            ),
        );
    }
    if mode == Mode::Bevy {
        let gltf = app.world().resource::<AssetServer>().load::<Gltf>(DEMO_MODEL);
        app.insert_resource(DemoGltf(gltf)).add_systems(Update, (build_bevy_graph, attach_bevy_players, drive_bevy).chain().after(schedule_agents));
    }
    app.insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)))
        .insert_resource(Run { mode, count })
        .init_resource::<Span>()
        .add_systems(Startup, spawn_crowd)
        .add_systems(Update, schedule_agents)
        .add_systems(PostUpdate, span_start.before(AnimationSystems))
        .add_systems(PostUpdate, span_mid.after(AnimationSystems).after(TroMotionSystems::WriteTransforms).before(TransformSystems::Propagate))
        .add_systems(PostUpdate, span_end.after(TransformSystems::Propagate).after(TroMotionSystems::WriteGlobals));
    if std::env::var_os("BENCH_SINGLE_THREADED_POST_UPDATE").is_some() {
        // Diagnosis: PostUpdate's systems one after another, so the stage
        // marks time only what runs between them in the schedule's order.
        app.edit_schedule(PostUpdate, |s| {
            s.set_executor(bevy::ecs::schedule::SingleThreadedExecutor::new());
        });
    }
    app.finish();
    app.cleanup();

    let start = Instant::now();
    let mut frames = 0usize;
    loop {
        app.update();
        frames += 1;
        let ready = ready_count(app.world_mut(), mode);
        if ready >= count {
            println!("{} × {count}: {ready} ready after {frames} frames ({:.2} s)", mode.name(), start.elapsed().as_secs_f64());
            break;
        }
        if start.elapsed() > Duration::from_secs(300) {
            eprintln!("{} × {count}: gave up, {ready} of {count} ready after {frames} frames", mode.name());
            return Err(());
        }
        std::thread::sleep(Duration::from_millis(1));
    }
    // The plugin compresses clips in the background: measure after it.
    while app.world().get_resource::<tromotion::bevy::MachineCache>().is_some_and(|c| c.compression_pending()) {
        app.update();
        std::thread::sleep(Duration::from_millis(1));
    }
    if std::env::var_os("BENCH_SKIP_BIND").is_some() {
        // Diagnosis: every character is bound; what do the marks see without the Bind stage?
        app.configure_sets(PostUpdate, TroMotionSystems::Bind.run_if(|| false));
    }
    for _ in 0..options.warmup {
        app.update();
    }
    let mut samples = Vec::with_capacity(options.frames);
    let mut anims = Vec::with_capacity(options.frames);
    let mut props = Vec::with_capacity(options.frames);
    for _ in 0..options.frames {
        let t = Instant::now();
        app.update();
        samples.push(t.elapsed());
        let span = app.world().resource::<Span>();
        anims.push(span.anim);
        props.push(span.propagate);
    }
    if mode.tromotion() == Some(WritebackMode::SkinMatrices) {
        // Joints are parked in this mode; check the skin matrices instead.
        let skins = |app: &mut App| {
            let w = app.world_mut();
            w.query::<&tromotion::bevy::TroMotionSkin>().iter(w).next().map(|s| s.world_skinning_matrices().to_vec()).unwrap_or_default()
        };
        let before = skins(&mut app);
        app.update();
        let after = skins(&mut app);
        let moved = before.iter().zip(&after).filter(|(a, b)| !a.abs_diff_eq(**b, 1e-5)).count();
        println!("{}: {moved} of {} skin matrices of one character changed in one frame", mode.name(), after.len());
    }
    if let Some(stages) = app.world().get_resource::<Stages>() {
        let ms = |d: Duration| d.as_secs_f64() * 1e3 / stages.frames.max(1) as f64;
        println!("{}: TroMotion stages, mean ms per frame: Bind {:.3}, Update {:.3}, Events {:.3}, WriteTransforms {:.3}", mode.name(), ms(stages.sums[0]), ms(stages.sums[1]), ms(stages.sums[2]), ms(stages.sums[3]));
    }
    if std::env::var_os("BENCH_LIST_POST_UPDATE").is_some() {
        // Diagnosis: PostUpdate's systems in the executor's (topological) order.
        let schedules = app.world().resource::<Schedules>();
        if let Some(Ok(systems)) = schedules.get(PostUpdate).map(|s| s.systems()) {
            for (i, (_, system)) in systems.enumerate() {
                println!("  PostUpdate system {i}: {}", system.name());
            }
        }
    }
    let moving = moving_descendants(&mut app);
    let ready = ready_count(app.world_mut(), mode);
    let [mean, median, p95] = stats(&samples);
    let [amean, amedian, ap95] = stats(&anims);
    let [pmean, pmedian, pp95] = stats(&props);
    println!("{} × {count} ({ready} ready): update ms mean {mean:.3} median {median:.3} p95 {p95:.3}; animation ms mean {amean:.3} median {amedian:.3} p95 {ap95:.3}; propagation+globals ms mean {pmean:.3} median {pmedian:.3} p95 {pp95:.3}", mode.name());
    if mode == Mode::Bevy {
        let w = app.world_mut();
        let playing: usize = w.query::<&AnimationPlayer>().iter(w).map(|p| p.playing_animations().count()).sum();
        println!("bevy: {playing} active animations over {count} players");
    }
    println!("{}: {} of {} scene entities of the first character moved relative to its root in one frame", mode.name(), moving.0, moving.1);
    println!("RESULT {} {count} {mean} {median} {p95} {amean} {amedian} {pmean} {pmedian}", mode.name());
    Ok(())
}

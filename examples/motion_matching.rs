//! Motion matching in Bevy: the demo character steered on a plane, its
//! locomotion chosen every few frames from a motion database
//! (`assets/demo/locomotion.sm.ron`, whose base layer is a
//! `MotionMatching(...)` state over `assets/demo/locomotion.mmdb`, with a
//! jump and an upper-body wave layered on top).
//!
//! ```text
//! cargo run --release --example motion_matching --features render [-- --mocap]
//! cargo run --release --example motion_matching -- --headless [--count N] [--frames F] [--mocap] [--compare]
//! ```
//!
//! Windowed: WASD / arrow keys give the direction on the ground (camera
//! independent: W is +Z), Shift runs, Space jumps, E waves; a gamepad's left
//! stick steers too when the app has Bevy's `bevy_gilrs` (not enabled here:
//! it needs libudev). Gizmos show the desired trajectory (the game's simulated
//! root and its prediction, green), the trajectory of the database frame
//! playing (where the animation is heading, orange) and the path walked
//! (white).
//!
//! `--headless` (no window, no GPU, no `render` feature) steers every
//! character along a scripted path (stand, walk, turn 90°, run, stop, walk
//! back; each character starts the script at another time) and prints the
//! trajectory error (character root against the game's simulated root),
//! the foot sliding (mean horizontal speed of a foot while it is within 3 cm
//! of its lowest height), and the frame time. `--compare` then runs the same
//! characters on the demo state machine (`character.sm.ron`: a speed blend
//! space, turned by the game) in the same process, alternating, and prints
//! both frame times. `--mocap` builds the database at start-up from the
//! demo's clips and the CMU / ozz motion capture in `../shared/assets/mocap/`
//! retargeted onto the demo character.

#[path = "common/mod.rs"]
mod common;

use bevy::prelude::*;
use common::*;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tromotion::bevy::{StateMachineAsset, TroMotionAnimator, TroMotionGltf, TroMotionPlugin, TroMotionRuntime, TroMotionSystems};
use tromotion::motion_matching::{DatabaseSettings, MotionDatabase, Trajectory, TrajectorySettings};
use tromotion::state_machine::{StateMachineDefinition, Value, VariableId};
use tromotion::{Clip, LoopMode};

const MODEL: &str = "demo/character.glb";
const MACHINE: &str = "demo/locomotion.sm.ron";
const DEMO_MACHINE: &str = "demo/character.sm.ron";
#[cfg_attr(not(feature = "render"), allow(dead_code))]
const WALK_SPEED: f32 = 1.4;
const RUN_SPEED: f32 = 3.5;

/// One leg of the scripted path: from `start` seconds, `speed` m/s towards `yaw_degrees`.
const SCRIPT: &[(f32, f32, f32)] =
    &[(0.0, 0.0, 0.0), (1.5, 1.3, 0.0), (5.0, 1.3, 90.0), (8.0, 3.0, 90.0), (11.0, 0.0, 90.0), (13.0, 1.3, 270.0), (17.0, 0.0, 270.0)];
const SCRIPT_SECONDS: f32 = 19.0;

#[derive(Clone, Resource)]
struct Options {
    headless: bool,
    count: usize,
    frames: usize,
    compare: bool,
    mocap: bool,
}

/// Which machine a run uses.
#[derive(Clone, Copy, PartialEq, Resource)]
enum Driver {
    /// `locomotion.sm.ron` (motion matching): `vx`, `vz` in the character's frame.
    Matching,
    /// `character.sm.ron` (speed blend space): `speed`, the game turns the character.
    BlendSpace,
}

/// A steered character: its input, the game's simulated root, and what is measured.
#[derive(Component)]
struct Steered {
    /// Where in the script it starts (seconds).
    offset: f32,
    simulation: Trajectory,
    ids: Option<[VariableId; 2]>,
    feet: Option<[usize; 2]>,
    previous_feet: Option<[Vec3; 2]>,
    lowest_foot: f32,
    trail: Vec<Vec3>,
    desired: Vec3,
    waving: bool,
    /// World joint positions of the last frame, and the switch count then.
    previous_joints: Vec<Vec3>,
    previous_switches: u64,
}

#[derive(Resource, Default)]
struct Metrics {
    /// Facing error (character vs simulated root, radians): sum and max.
    facing_sum: f64,
    facing_max: f32,
    /// The largest world-space joint step in a frame where the character switched.
    switch_jump_max: f32,
    /// The first character's queries: the frame playing and the desired trajectory.
    queries: Vec<(usize, [tromotion::motion_matching::TrajectoryPoint; 3])>,
    /// The database and clips searched (for the search timing and the clips' own jumps).
    database: Option<(Arc<MotionDatabase>, Arc<tromotion::state_machine::StateMachine>)>,
    /// Per character: switches of its motion-matching state so far.
    switches: std::collections::HashMap<Entity, u64>,
    gap_sum: f64,
    gap_max: f32,
    samples: u64,
    slide_sum: f64,
    slide_samples: u64,
}

/// The trajectory settings of `locomotion.sm.ron` (the game's simulation uses the same).
fn trajectory_settings() -> TrajectorySettings {
    TrajectorySettings::default()
}

fn main() -> AppExit {
    let mut options = Options { headless: false, count: 1, frames: (SCRIPT_SECONDS * 60.0) as usize, compare: false, mocap: false };
    let mut args = std::env::args().skip(1);
    while let Some(arg) = args.next() {
        let mut number = |what: &str| match args.next().and_then(|v| v.parse::<usize>().ok()) {
            Some(n) if n > 0 => Ok(n),
            _ => Err(format!("motion_matching: {what} needs a positive number")),
        };
        let result = match arg.as_str() {
            "--headless" => Ok(options.headless = true),
            "--compare" => Ok(options.compare = true),
            "--mocap" => Ok(options.mocap = true),
            "--count" => number("--count").map(|n| options.count = n),
            "--frames" => number("--frames").map(|n| options.frames = n),
            other => {
                Err(format!("motion_matching: unknown argument '{other}'\nusage: motion_matching [--headless] [--count N] [--frames F] [--compare] [--mocap]"))
            }
        };
        if let Err(e) = result {
            eprintln!("{e}");
            return AppExit::error();
        }
    }
    if options.headless {
        run_headless(options)
    } else {
        run_windowed(options)
    }
}

/// The database and machine built from the demo's clips and the shared motion
/// capture, retargeted (`--mocap`); the machine text is `locomotion.sm.ron`'s.
fn mocap_machine() -> Result<StateMachineAsset, String> {
    use tromotion::gltf::{import_file, ImportOptions};
    use tromotion::retarget::retarget_motion_capture_file;
    let assets = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets");
    let import = import_file(assets.join(MODEL), &ImportOptions::default()).map_err(|e| e.to_string())?;
    let skeleton = &import.skeletons.first().ok_or("the demo has no skeleton")?.skeleton;
    let mut clips: Vec<Clip> = Vec::new();
    for name in ["Idle", "Walk", "Run"] {
        let clip = import.clips.iter().find(|c| c.clip.name() == name).ok_or_else(|| format!("no clip {name}"))?;
        clips.push(clip.clip.with_loop_mode(LoopMode::Repeat));
    }
    let mocap = Path::new(env!("CARGO_MANIFEST_DIR")).join("../shared/assets/mocap");
    if !mocap.is_dir() {
        return Err(format!("--mocap needs the shared motion capture in {}", mocap.display()));
    }
    for file in ["131_01.bvh", "131_02.bvh", "131_03.bvh", "pab_walk.fbx"] {
        clips.extend(retarget_motion_capture_file(mocap.join(file), skeleton).map_err(|e| e.to_string())?);
    }
    let tags: Vec<(&Clip, &[&str])> = clips.iter().map(|c| (c, &["locomotion"][..])).collect();
    let database = MotionDatabase::build(skeleton, &tags, &DatabaseSettings::default()).map_err(|e| e.to_string())?;
    println!("--mocap: {} clips, {} frames in the database", clips.len(), database.frame_count());
    let text = std::fs::read_to_string(assets.join(MACHINE)).map_err(|e| e.to_string())?;
    let definition = StateMachineDefinition::from_ron(&text, MACHINE).map_err(|e| e.to_string())?;
    // The mocap clips are not in the glTF: the machine brings them.
    let extra: Vec<Clip> = clips.into_iter().filter(|c| import.clips.iter().all(|g| g.clip.name() != c.name())).collect();
    Ok(StateMachineAsset::new(Arc::new(definition), MACHINE).with_databases(vec![("locomotion.mmdb".into(), Arc::new(database))]).with_extra_clips(extra))
}

/// Spawns `count` characters on a grid, each starting the script at another time.
fn spawn_characters(mut commands: Commands, asset_server: Res<AssetServer>, options: Res<Options>, driver: Res<Driver>, mocap: Option<Res<MocapMachine>>) {
    for i in 0..options.count {
        let home = grid_position(i, options.count);
        let machine_path = if *driver == Driver::Matching { MACHINE } else { DEMO_MACHINE };
        let (scene, mut animator) = character_bundle(&asset_server, MODEL, machine_path);
        if let (Some(m), Driver::Matching) = (&mocap, *driver) {
            animator = TroMotionAnimator::new(asset_server.load(MODEL), m.0.clone());
        }
        let steered = Steered {
            offset: (i as f32 * 0.618_034).fract() * SCRIPT_SECONDS,
            simulation: Trajectory::at([home.x, home.z], 0.0),
            ids: None,
            feet: None,
            previous_feet: None,
            lowest_foot: f32::MAX,
            trail: Vec::new(),
            desired: Vec3::ZERO,
            waving: false,
            previous_joints: Vec::new(),
            previous_switches: 0,
        };
        let mut entity = commands.spawn((scene, animator, Transform::from_translation(home), steered));
        #[cfg(feature = "render")]
        if !options.headless && i == 0 {
            entity.insert(Player::default());
        }
        let _ = &mut entity;
    }
}

#[derive(Resource)]
struct MocapMachine(Handle<StateMachineAsset>);

/// The scripted input at `t` seconds: world velocity on the ground and facing.
fn scripted(t: f32) -> (Vec3, f32) {
    let t = t % SCRIPT_SECONDS;
    let leg = SCRIPT.iter().rev().find(|l| l.0 <= t).unwrap_or(&SCRIPT[0]);
    let yaw = leg.2.to_radians();
    (Vec3::new(leg.1 * yaw.sin(), 0.0, leg.1 * yaw.cos()), yaw)
}

/// The input of every character this frame (script, or keyboard and gamepad
/// for the first one when windowed), turned into its machine's variables:
/// for motion matching, the desired velocity in the character's frame; for
/// the blend space, the speed, the game turning the character itself.
fn steer(
    time: Res<Time>,
    driver: Res<Driver>,
    options: Res<Options>,
    manual: Option<Res<ManualInput>>,
    mut characters: Query<(&mut Steered, &mut TroMotionAnimator, &mut Transform)>,
) {
    let (t, dt) = (time.elapsed_secs(), time.delta_secs());
    let settings = trajectory_settings();
    for (index, (mut steered, mut animator, mut transform)) in characters.iter_mut().enumerate() {
        let (velocity, mut yaw) = match (&manual, options.headless || index > 0) {
            (Some(input), false) => {
                if input.jump {
                    let _ = animator.set_trigger("jump");
                }
                if input.waving != steered.waving {
                    steered.waving = input.waving;
                    let _ = animator.set_bool("waving", input.waving);
                }
                (input.velocity, steered.simulation.yaw_radians)
            }
            _ => scripted(t + steered.offset),
        };
        if velocity.length() > 0.05 {
            yaw = velocity.x.atan2(velocity.z);
        }
        steered.desired = velocity;
        steered.simulation.update([velocity.x, velocity.z], yaw, dt, &settings);
        if steered.ids.is_none() {
            steered.ids = match *driver {
                Driver::Matching => animator.variable_id("vx").zip(animator.variable_id("vz")).map(|(a, b)| [a, b]),
                Driver::BlendSpace => animator.variable_id("speed").map(|s| [s, s]),
            };
        }
        let Some([a, b]) = steered.ids else { continue };
        match *driver {
            Driver::Matching => {
                let local = transform.rotation.inverse() * velocity;
                let _ = animator.set_by_id(a, Value::Float(local.x));
                let _ = animator.set_by_id(b, Value::Float(local.z));
            }
            Driver::BlendSpace => {
                // The game turns the character towards the simulation's facing.
                let _ = animator.set_by_id(a, Value::Float(velocity.length().min(RUN_SPEED)));
                transform.rotation = Quat::from_rotation_y(steered.simulation.yaw_radians);
            }
        }
    }
}

/// The player's input this frame (windowed: keyboard and gamepad).
#[derive(Resource, Default)]
struct ManualInput {
    /// World velocity on the ground, m/s.
    velocity: Vec3,
    jump: bool,
    waving: bool,
}

/// Keyboard (WASD / arrows, Shift: run, Space: jump, E: wave) and gamepad
/// (left stick, South: jump; gamepads connect when the game enables Bevy's
/// `bevy_gilrs`) input.
#[cfg(feature = "render")]
fn read_input(keys: Res<ButtonInput<KeyCode>>, pads: Query<&bevy::input::gamepad::Gamepad>, mut input: ResMut<ManualInput>) {
    let axis = |plus: [KeyCode; 2], minus: [KeyCode; 2]| keys.any_pressed(plus) as i32 as f32 - keys.any_pressed(minus) as i32 as f32;
    // +X is the character's left seen from behind it when it faces +Z.
    let mut wish = Vec2::new(
        axis([KeyCode::KeyA, KeyCode::ArrowLeft], [KeyCode::KeyD, KeyCode::ArrowRight]),
        axis([KeyCode::KeyW, KeyCode::ArrowUp], [KeyCode::KeyS, KeyCode::ArrowDown]),
    );
    let mut run = keys.any_pressed([KeyCode::ShiftLeft, KeyCode::ShiftRight]);
    input.jump = keys.just_pressed(KeyCode::Space);
    if keys.just_pressed(KeyCode::KeyE) {
        input.waving = !input.waving;
    }
    for pad in &pads {
        let stick = pad.left_stick();
        if stick.length() > 0.15 {
            wish = Vec2::new(-stick.x, stick.y);
            run = stick.length() > 0.9;
        }
        input.jump |= pad.just_pressed(bevy::input::gamepad::GamepadButton::South);
    }
    let speed = if run { RUN_SPEED } else { WALK_SPEED };
    let direction = wish.normalize_or_zero();
    input.velocity = Vec3::new(direction.x, 0.0, direction.y) * speed;
}

/// The motion-matching state of the base layer, through the public runtime.
fn matching_status(runtime: &TroMotionRuntime) -> Option<tromotion::state_machine::MotionMatchingStatus<'_>> {
    match runtime.character().driver() {
        tromotion::character::CharacterDriver::StateMachine { machine, instance, .. } => instance.motion_matching(machine, 0),
        _ => None,
    }
}

/// The database of the base layer's motion-matching state.
fn machine_database(runtime: &TroMotionRuntime) -> Option<Arc<MotionDatabase>> {
    Some(matching_status(runtime)?.database.clone())
}

/// The searches the first character made, timed again on one core: accelerated
/// (from the frame playing, as the runtime does) and brute force (µs per query).
fn time_searches(database: &MotionDatabase, queries: &[(usize, [tromotion::motion_matching::TrajectoryPoint; 3])]) -> (f64, f64) {
    let built: Vec<(usize, Vec<f32>)> = queries
        .iter()
        .filter_map(|(f, d)| {
            let mut query = vec![0.0f32; database.feature_count()];
            database.fill_query(*f, d, &mut query).then_some((*f, query))
        })
        .collect();
    let all = vec![true; database.clips().len()];
    let mut scratch = Vec::new();
    let n = built.len().max(1) as f64;
    let start = Instant::now();
    for (f, q) in &built {
        std::hint::black_box(database.search_masked(q, &all, Some(*f), &mut scratch));
    }
    let accelerated = start.elapsed().as_secs_f64() * 1e6 / n;
    let start = Instant::now();
    for (_, q) in &built {
        std::hint::black_box(database.search_brute_force(q, &[]));
    }
    (accelerated, start.elapsed().as_secs_f64() * 1e6 / n)
}

/// The largest world-space joint step in a frame inside the machine's clips
/// as authored (60 Hz, root motion in the pose).
fn clips_own_jump(machine: &tromotion::state_machine::StateMachine, skeleton: &tromotion::Skeleton) -> f32 {
    use tromotion::{LocalToModelJob, SamplingContext, SamplingJob};
    let mut worst = 0.0f32;
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    for clip in machine.clips() {
        let mut context = SamplingContext::for_clip(clip);
        let mut previous: Vec<Vec3> = Vec::new();
        for k in 0..=(clip.duration_seconds() * 60.0) as usize {
            let t = (k as f32 / 60.0).min(clip.duration_seconds());
            let sampled = SamplingJob { skeleton, clip, time_seconds: t, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run();
            if sampled.and_then(|_| LocalToModelJob { skeleton, input: &pose, output: &mut model }.run()).is_err() {
                break;
            }
            let joints: Vec<Vec3> = model.iter().map(|m| m.w_axis.truncate()).collect();
            if previous.len() == joints.len() {
                worst = worst.max(joints.iter().zip(&previous).map(|(a, b)| a.distance(*b)).fold(0.0, f32::max));
            }
            previous = joints;
        }
    }
    worst
}

/// Trajectory error (character root against the game's simulation) and foot sliding.
fn measure(
    mut metrics: ResMut<Metrics>,
    gltfs: Res<Assets<TroMotionGltf>>,
    mut characters: Query<(Entity, &mut Steered, &TroMotionAnimator, Option<&TroMotionRuntime>, &GlobalTransform)>,
) {
    let dt = 1.0 / 60.0;
    for (entity, mut steered, animator, runtime, global) in &mut characters {
        let Some(runtime) = runtime else { continue };
        let mut switched = false;
        if let Some(status) = matching_status(runtime) {
            metrics.switches.insert(entity, status.stats.switches);
            switched = status.stats.switches > steered.previous_switches;
            steered.previous_switches = status.stats.switches;
            if metrics.queries.len() < 4096 && status.desired.len() == 3 {
                metrics.queries.push((status.frame, [status.desired[0], status.desired[1], status.desired[2]]));
            }
            if metrics.database.is_none() {
                if let (Some(machine), Some(db)) = (runtime.state_machine(), machine_database(runtime)) {
                    metrics.database = Some((db, machine.clone()));
                }
            }
        }
        // World joint positions: the largest step at a switch.
        // (Into the character's own buffer: the measuring allocates nothing per frame.)
        let model = runtime.model_matrices();
        if steered.previous_joints.len() != model.len() {
            steered.previous_joints = model.iter().map(|m| global.affine().transform_point3(m.w_axis.truncate())).collect();
        }
        let mut step = 0.0f32;
        for (previous, m) in steered.previous_joints.iter_mut().zip(model) {
            let now = global.affine().transform_point3(m.w_axis.truncate());
            step = step.max(now.distance(*previous));
            *previous = now;
        }
        if switched {
            metrics.switch_jump_max = metrics.switch_jump_max.max(step);
        }
        let forward = global.rotation() * Vec3::Z;
        let turn = forward.x.atan2(forward.z) - steered.simulation.yaw_radians;
        let facing_error = (turn + std::f32::consts::PI).rem_euclid(std::f32::consts::TAU) - std::f32::consts::PI;
        let facing_error = facing_error.abs();
        metrics.facing_sum += facing_error as f64;
        metrics.facing_max = metrics.facing_max.max(facing_error);
        if steered.feet.is_none() {
            let skeleton = gltfs.get(&animator.gltf).and_then(|g| g.skeletons.first());
            steered.feet = skeleton.and_then(|s| Some([s.joint_index("foot.L")?, s.joint_index("foot.R")?]));
        }
        let Some(feet) = steered.feet else { continue };
        let p = global.translation();
        let sim = steered.simulation.position_xz;
        let gap = Vec2::new(p.x - sim[0], p.z - sim[1]).length();
        metrics.gap_sum += gap as f64;
        metrics.gap_max = metrics.gap_max.max(gap);
        metrics.samples += 1;
        let model = runtime.model_matrices();
        let world = feet.map(|f| global.affine().transform_point3(model[f].w_axis.truncate()));
        for foot in world {
            steered.lowest_foot = steered.lowest_foot.min(foot.y);
        }
        if let Some(before) = steered.previous_feet {
            for (a, b) in before.iter().zip(&world) {
                // In contact: low (within 3 cm of its lowest) and slow (under 1 m/s: not a swing skimming the ground).
                let speed = Vec2::new(b.x - a.x, b.z - a.z).length() / dt;
                if a.y < steered.lowest_foot + 0.03 && b.y < steered.lowest_foot + 0.03 && speed < 1.0 {
                    metrics.slide_sum += speed as f64;
                    metrics.slide_samples += 1;
                }
            }
        }
        steered.previous_feet = Some(world);
        if steered.trail.len() < 4096 {
            steered.trail.push(p);
        }
    }
}

fn build_app(options: &Options, driver: Driver) -> App {
    let mut app = App::new();
    add_headless_plugins(&mut app, false);
    app.add_plugins(TroMotionPlugin::default())
        .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)))
        .insert_resource(options.clone())
        .insert_resource(driver)
        .init_resource::<Metrics>()
        .add_systems(Startup, spawn_characters)
        .add_systems(Update, steer.before(TroMotionSystems::Update))
        .add_systems(PostUpdate, measure.after(TransformSystems::Propagate));
    if options.mocap && driver == Driver::Matching {
        app.add_systems(PreStartup, add_mocap_machine);
    }
    app.finish();
    app.cleanup();
    app
}

fn add_mocap_machine(mut commands: Commands, mut machines: ResMut<Assets<StateMachineAsset>>) {
    match mocap_machine() {
        Ok(machine) => commands.insert_resource(MocapMachine(machines.add(machine))),
        Err(e) => eprintln!("motion_matching: {e}; using locomotion.mmdb"),
    }
}

/// Updates until every character is bound (at most 300 s).
fn wait_bound(app: &mut App, count: usize) -> Result<(), String> {
    let start = Instant::now();
    loop {
        app.update();
        let world = app.world_mut();
        let mut q = world.query::<&TroMotionAnimator>();
        let (bound, error) = q.iter(world).fold((0, None), |(n, e), a| (n + a.is_bound() as usize, e.or(a.error().map(str::to_owned))));
        if let Some(e) = error {
            return Err(e);
        }
        if bound == count {
            return Ok(());
        }
        if start.elapsed() > Duration::from_secs(300) {
            return Err(format!("{bound} of {count} characters bound after 300 s"));
        }
        std::thread::sleep(Duration::from_millis(1));
    }
}

fn run_headless(options: Options) -> AppExit {
    let drivers: &[Driver] = if options.compare { &[Driver::Matching, Driver::BlendSpace, Driver::Matching, Driver::BlendSpace] } else { &[Driver::Matching] };
    let mut results: Vec<(Driver, Vec<Duration>)> = Vec::new();
    for &driver in drivers {
        let mut app = build_app(&options, driver);
        if let Err(e) = wait_bound(&mut app, options.count) {
            eprintln!("motion_matching: {e}");
            return AppExit::error();
        }
        let (keep, database) = {
            let mut m = app.world_mut().resource_mut::<Metrics>();
            (std::mem::take(&mut m.switches), m.database.take())
        };
        let switches_before: u64 = keep.values().sum();
        *app.world_mut().resource_mut::<Metrics>() = Metrics { switches: keep, database, ..Metrics::default() };
        let mut samples = Vec::with_capacity(options.frames);
        for _ in 0..options.frames {
            let t = Instant::now();
            app.update();
            samples.push(t.elapsed());
        }
        let metrics = app.world().resource::<Metrics>();
        let name = if driver == Driver::Matching { "motion matching (locomotion.sm.ron)" } else { "blend space (character.sm.ron)" };
        let Some([mean, median, p95, _]) = frame_stats(&samples) else { continue };
        println!("{name}, {} characters, {} frames: frame mean {mean:.3} ms, median {median:.3} ms, p95 {p95:.3} ms", options.count, options.frames);
        println!(
            "  trajectory error (character vs simulated root): mean {:.3} m, max {:.3} m, facing mean {:.3} rad, max {:.3} rad; foot sliding {:.3} m/s",
            metrics.gap_sum / metrics.samples.max(1) as f64,
            metrics.gap_max,
            metrics.facing_sum / metrics.samples.max(1) as f64,
            metrics.facing_max,
            metrics.slide_sum / metrics.slide_samples.max(1) as f64
        );
        if driver == Driver::Matching {
            let switches = metrics.switches.values().sum::<u64>() - switches_before;
            let switches_per_s = switches as f64 / options.count as f64 / (options.frames as f64 / 60.0);
            println!("  switches per character per second: {switches_per_s:.2}");
            if let Some((database, machine)) = &metrics.database {
                let (search_us, brute_us) = time_searches(database, &metrics.queries);
                let skeleton = {
                    let world = app.world();
                    let gltfs = world.resource::<Assets<TroMotionGltf>>();
                    gltfs.iter().next().and_then(|(_, g)| g.skeletons.first().cloned())
                };
                let in_clips = skeleton.map_or(0.0, |s| clips_own_jump(machine, &s));
                println!(
                    "{{\"database_frames\": {}, \"search_us\": {search_us:.2}, \"search_us_brute_force\": {brute_us:.2}, \"trajectory_error_m\": {:.4}, \"trajectory_error_rad\": {:.4}, \"foot_slide_mps\": {:.4}, \"max_pose_jump_m\": {:.4}, \"max_pose_jump_in_clips_m\": {in_clips:.4}, \"switches_per_s\": {switches_per_s:.3}}}",
                    database.frame_count(),
                    metrics.gap_sum / metrics.samples.max(1) as f64,
                    metrics.facing_sum / metrics.samples.max(1) as f64,
                    metrics.slide_sum / metrics.slide_samples.max(1) as f64,
                    metrics.switch_jump_max,
                );
            }
        }
        results.push((driver, samples));
    }
    if options.compare {
        let median = |d: Driver| {
            let mut all: Vec<Duration> = results.iter().filter(|r| r.0 == d).flat_map(|r| r.1.iter().copied()).collect();
            all.sort();
            all.get(all.len() / 2).map_or(0.0, |x| x.as_secs_f64() * 1e3)
        };
        let (mm, bs) = (median(Driver::Matching), median(Driver::BlendSpace));
        println!(
            "| {} characters | motion matching | blend space | ratio |\n|---|---:|---:|---:|\n| median frame, both rounds | {mm:.3} ms | {bs:.3} ms | {:.2}× |",
            options.count,
            mm / bs.max(1e-9)
        );
    }
    AppExit::Success
}

#[cfg(not(feature = "render"))]
fn run_windowed(_: Options) -> AppExit {
    eprintln!("motion_matching: the windowed mode needs the `render` feature:");
    eprintln!("    cargo run --release --example motion_matching --features render");
    eprintln!("or run without a window or GPU:");
    eprintln!("    cargo run --release --example motion_matching -- --headless");
    AppExit::error()
}

#[cfg(feature = "render")]
fn run_windowed(options: Options) -> AppExit {
    if let Err(e) = display_available("motion_matching") {
        eprintln!("{e}");
        return AppExit::error();
    }
    fn setup(mut commands: Commands, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>, mut gizmos: ResMut<GizmoConfigStore>) {
        spawn_stage(&mut commands, &mut meshes, &mut materials, &mut gizmos);
    }
    /// The desired trajectory (green: the simulation and its prediction) and the path walked (white).
    fn draw(mut gizmos: Gizmos, characters: Query<(&Steered, Option<&TroMotionRuntime>, &GlobalTransform), With<Player>>) {
        use tromotion::motion_matching::{MotionDatabase, TrajectoryPoint};
        let settings = trajectory_settings();
        for (s, runtime, global) in &characters {
            // Orange: where the frame playing goes (its trajectory features, in the character's frame).
            if let Some(status) = runtime.and_then(matching_status) {
                let raw = status.database.raw_frame_features(status.frame);
                let base = MotionDatabase::TRAJECTORY_FEATURE_OFFSET;
                let place = |x: f32, z: f32| global.transform_point(Vec3::new(x, 0.0, z)).with_y(0.03);
                let mut last = place(0.0, 0.0);
                for i in 0..status.database.trajectory_frames().len() {
                    let at = place(raw[base + 2 * i], raw[base + 2 * i + 1]);
                    gizmos.line(last, at, Color::srgb(1.0, 0.55, 0.1));
                    gizmos.sphere(Isometry3d::from_translation(at), 0.04, Color::srgb(1.0, 0.55, 0.1));
                    last = at;
                }
            }
            let yaw = if s.desired.length() > 0.05 { s.desired.x.atan2(s.desired.z) } else { s.simulation.yaw_radians };
            let mut points = [TrajectoryPoint::default(); 12];
            s.simulation.predict([s.desired.x, s.desired.z], yaw, (1..=12).map(|k| k as f32 * 0.1), &settings, &mut points);
            let origin = Vec3::new(s.simulation.position_xz[0], 0.02, s.simulation.position_xz[1]);
            let turn = Quat::from_rotation_y(s.simulation.yaw_radians);
            let mut last = origin;
            for p in points {
                let at = origin + turn * Vec3::new(p.position_xz[0], 0.0, p.position_xz[1]);
                gizmos.line(last, at, Color::srgb(0.2, 0.9, 0.3));
                gizmos.arrow(at, at + turn * Vec3::new(p.direction_xz[0], 0.0, p.direction_xz[1]) * 0.15, Color::srgb(0.2, 0.9, 0.3));
                last = at;
            }
            for w in s.trail.windows(2).rev().take(600) {
                gizmos.line(w[0] + Vec3::Y * 0.01, w[1] + Vec3::Y * 0.01, Color::WHITE);
            }
        }
    }
    let mut app = App::new();
    app.add_plugins(DefaultPlugins.set(window_plugin("TroMotion — motion matching")).set(AssetPlugin { file_path: ASSET_ROOT.to_owned(), ..default() }))
        .add_plugins(TroMotionPlugin::default())
        .insert_resource(options.clone())
        .insert_resource(Driver::Matching)
        .init_resource::<Metrics>()
        .init_resource::<ManualInput>()
        .insert_resource(HudExtra(vec!["WASD / arrows: direction · Shift: run · Space: jump · E: wave · gamepad left stick".into()]))
        .add_systems(Startup, (setup, spawn_characters))
        .add_systems(Update, (read_input.before(steer), steer.before(TroMotionSystems::Update), draw, orbit_camera, follow_camera, update_hud))
        .add_systems(PostUpdate, measure.after(TransformSystems::Propagate));
    if options.mocap {
        app.add_systems(PreStartup, add_mocap_machine);
    }
    app.run()
}

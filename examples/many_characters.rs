//! A crowd benchmark: N demo characters on a grid, each with its own state
//! machine instance and its own behaviour (speed, waving, jumps at random
//! times from a deterministic PRNG, wandering around its grid cell by root
//! motion). Prints frame-time statistics of the measured frames (mean, median,
//! p95, max of the `app.update()` wall time after warm-up) and how many
//! characters are bound.
//!
//! ```text
//! cargo run --release --example many_characters -- --headless [--count N] [--frames F] [MODEL.glb MACHINE.sm.ron]
//! cargo run --release --example many_characters --features render [-- --count N] [MODEL.glb MACHINE.sm.ron]
//! ```
//!
//! Options: `--count N` (1000), `--frames F` measured frames (600), `--warmup W`
//! frames after every character is bound (60), `--writeback globals|transforms`
//! ([`WritebackMode`], default `globals`), `--lod` (distance level of detail
//! from the camera / viewer), `--headless` (no window, no GPU: runs without the
//! `render` feature, at a fixed 1/60 s time step).

#[path = "common/mod.rs"]
mod common;

use bevy::prelude::*;
use common::*;
use std::time::{Duration, Instant};
use tromotion::bevy::{AnimationLod, LodViewer, TroMotionAnimator, TroMotionPlugin, TroMotionRuntime, WritebackMode};
use tromotion::state_machine::{Value, VariableId};

/// Command-line options.
#[derive(Resource, Clone, Debug)]
struct Options {
    count: usize,
    frames: usize,
    warmup: usize,
    writeback: WritebackMode,
    lod: bool,
    headless: bool,
    /// The glTF and state machine (default: the demo character's); a user's
    /// machine is driven when it has the demo's variables `speed`, `jump`, `waving`.
    model: AssetArg,
    machine: AssetArg,
}

impl Options {
    fn parse() -> Result<Self, String> {
        let (model, machine) = model_and_machine(&[])?;
        let mut o = Options { count: 1000, frames: 600, warmup: 60, writeback: WritebackMode::GlobalTransforms, lod: false, headless: false, model, machine };
        let mut positional = Vec::new();
        let mut args = std::env::args().skip(1);
        while let Some(arg) = args.next() {
            let mut value = |name: &str| args.next().ok_or_else(|| format!("{name} needs a value"));
            match arg.as_str() {
                "--count" => o.count = value("--count")?.parse().map_err(|e| format!("--count: {e}"))?,
                "--frames" => o.frames = value("--frames")?.parse().map_err(|e| format!("--frames: {e}"))?,
                "--warmup" => o.warmup = value("--warmup")?.parse().map_err(|e| format!("--warmup: {e}"))?,
                "--writeback" => {
                    o.writeback = match value("--writeback")?.as_str() {
                        "globals" | "global" | "global-transforms" => WritebackMode::GlobalTransforms,
                        "transforms" | "transform" => WritebackMode::Transforms,
                        other => return Err(format!("--writeback: '{other}' is neither 'globals' nor 'transforms'")),
                    }
                }
                "--lod" => o.lod = true,
                "--headless" => o.headless = true,
                "-h" | "--help" => return Err(String::new()),
                other if other.starts_with("--") => return Err(format!("unknown argument '{other}'")),
                other => positional.push(other.to_owned()),
            }
        }
        if o.frames == 0 {
            return Err("--frames must be at least 1".to_owned());
        }
        (o.model, o.machine) = model_and_machine(&positional)?;
        Ok(o)
    }
}

const USAGE: &str = "usage: many_characters [--headless] [--count N] [--frames F] [--warmup W] [--writeback globals|transforms] [--lod] [MODEL.glb MACHINE.sm.ron]";

/// How far a character may wander from its grid cell before it turns back.
const LEASH: f32 = 1.2;

/// One crowd member's behaviour.
#[derive(Component)]
struct Agent {
    rng: SplitMix,
    home: Vec3,
    base_speed: f32,
    phase: f32,
    turn_rate: f32,
    next_jump: f32,
    next_wave_toggle: f32,
    waving: bool,
    /// Variable ids, resolved once the character is bound.
    ids: Option<[VariableId; 3]>,
}

fn main() -> AppExit {
    let options = match Options::parse() {
        Ok(o) => o,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("many_characters: {e}");
            }
            eprintln!("{USAGE}");
            return if e.is_empty() { AppExit::Success } else { AppExit::error() };
        }
    };
    if options.headless {
        run_headless(options)
    } else {
        run_windowed(options)
    }
}

fn spawn_crowd(mut commands: Commands, asset_server: Res<AssetServer>, options: Res<Options>) {
    let mut seeds = SplitMix(0x7E04_0710);
    for i in 0..options.count {
        let mut rng = SplitMix(seeds.next_u64());
        let home = grid_position(i, options.count);
        let yaw = rng.range(0.0, std::f32::consts::TAU);
        let agent = Agent {
            home,
            base_speed: rng.range(0.0, 3.5),
            phase: rng.range(0.0, std::f32::consts::TAU),
            turn_rate: rng.range(-0.8, 0.8),
            next_jump: rng.range(1.0, 8.0),
            next_wave_toggle: rng.range(0.5, 5.0),
            waving: false,
            ids: None,
            rng,
        };
        let (scene, animator) = character_bundle(&asset_server, &options.model.asset_path, &options.machine.asset_path);
        let mut entity = commands.spawn((scene, animator.with_writeback(options.writeback), Transform::from_translation(home).with_rotation(Quat::from_rotation_y(yaw)), agent));
        if options.lod {
            entity.insert(AnimationLod::default());
        }
    }
}

/// Sets every character's variables for this frame and steers it (in parallel).
fn drive_crowd(time: Res<Time>, mut agents: Query<(&mut Agent, &mut TroMotionAnimator, &mut Transform)>) {
    let t = time.elapsed_secs();
    let dt = time.delta_secs();
    agents.par_iter_mut().for_each(|(mut agent, mut animator, mut transform)| {
        let agent = &mut *agent;
        if agent.ids.is_none() {
            // None until bound; then resolved once, no name lookups per frame.
            agent.ids = (|| Some([animator.variable_id("speed")?, animator.variable_id("jump")?, animator.variable_id("waving")?]))();
        }
        let Some([speed, jump, waving]) = agent.ids else { return };
        let v = (agent.base_speed + 1.2 * (0.4 * t + agent.phase).sin()).clamp(0.0, 3.5);
        let _ = animator.set_by_id(speed, Value::Float(v));
        if t >= agent.next_jump {
            let _ = animator.set_by_id(jump, Value::Trigger(true));
            agent.next_jump = t + agent.rng.range(3.0, 9.0);
        }
        if t >= agent.next_wave_toggle {
            agent.waving = !agent.waving;
            let _ = animator.set_by_id(waving, Value::Bool(agent.waving));
            agent.next_wave_toggle = t + agent.rng.range(1.5, 6.0);
        }
        // Wander: a steady turn, and back towards home when too far from it.
        let offset = agent.home - transform.translation;
        let mut turn = agent.turn_rate;
        if offset.length_squared() > LEASH * LEASH {
            let forward = transform.rotation * Vec3::Z;
            let side = forward.cross(offset.normalize()).y;
            turn = 2.5 * side.signum();
        }
        transform.rotate_y(turn * dt);
    });
}

fn bound_count(world: &mut World) -> (usize, usize, Option<String>) {
    let mut query = world.query::<&TroMotionAnimator>();
    let (mut bound, mut total, mut error) = (0, 0, None);
    for animator in query.iter(world) {
        total += 1;
        if animator.is_bound() {
            bound += 1;
        } else if error.is_none() {
            error = animator.error().map(str::to_owned);
        }
    }
    (bound, total, error)
}

/// What the crowd is doing: characters per state of each layer, and how far
/// root motion took them from their grid cells.
fn crowd_summary(world: &mut World) -> String {
    let mut query = world.query::<(&TroMotionRuntime, &Agent, &Transform)>();
    let mut states: Vec<(String, std::collections::BTreeMap<String, usize>)> = Vec::new();
    let (mut moved, mut n) = (0.0f32, 0usize);
    for (animator, agent, transform) in query.iter(world) {
        for layer in 0..animator.layer_count() {
            if states.len() <= layer {
                states.push((animator.layer_name(layer).unwrap_or("?").to_owned(), Default::default()));
            }
            *states[layer].1.entry(animator.current_state(layer).unwrap_or("?").to_owned()).or_default() += 1;
        }
        moved += transform.translation.distance(agent.home);
        n += 1;
    }
    let layers: Vec<String> = states.iter().map(|(name, counts)| format!("{name}: {}", counts.iter().map(|(s, c)| format!("{s} {c}")).collect::<Vec<_>>().join(", "))).collect();
    format!("states now: {}; mean distance from home {:.2} m", layers.join("; "), moved / n.max(1) as f32)
}

/// Frame-time statistics in milliseconds.
fn report(options: &Options, label: &str, bound: usize, samples: &mut [Duration]) {
    let Some([mean, median, p95, max]) = frame_stats(samples) else {
        println!("no frames measured");
        return;
    };
    let n = samples.len();
    println!(
        "{label}: {} characters ({bound} bound), writeback {:?}{}, {n} frames after {} warm-up frames",
        options.count,
        options.writeback,
        if options.lod { ", LOD on" } else { "" },
        options.warmup
    );
    println!("frame time (ms): mean {mean:.3}  median {median:.3}  p95 {p95:.3}  max {max:.3}");
}

fn run_headless(options: Options) -> AppExit {
    let mut app = App::new();
    register_sources(&mut app, &[&options.model, &options.machine]);
    add_headless_plugins(&mut app, false);
    app.add_plugins(TroMotionPlugin::default())
        .insert_resource(bevy::time::TimeUpdateStrategy::ManualDuration(Duration::from_secs_f64(1.0 / 60.0)))
        .insert_resource(options.clone())
        .add_systems(Startup, spawn_crowd)
        .add_systems(Update, drive_crowd);
    if options.lod {
        // The viewer at a camera-like spot, as in the windowed mode.
        let far = grid_position(0, options.count).length();
        app.world_mut().spawn((Transform::from_xyz(0.0, 0.6 * far + 10.0, far + 12.0), LodViewer));
    }
    app.finish();
    app.cleanup();

    // Load and bind (the glTF loads asynchronously; scenes spawn, then bind).
    let start = Instant::now();
    let mut frames = 0usize;
    loop {
        app.update();
        frames += 1;
        let (bound, total, error) = bound_count(app.world_mut());
        if bound == total && total == options.count {
            println!("{bound} characters bound after {frames} frames ({:.2} s)", start.elapsed().as_secs_f64());
            break;
        }
        if start.elapsed() > Duration::from_secs(300) {
            eprintln!("gave up waiting: {bound} of {total} characters bound after {frames} frames; {}", error.unwrap_or_else(|| "no error reported".to_owned()));
            return AppExit::error();
        }
        // Let the loader threads work.
        std::thread::sleep(Duration::from_millis(1));
    }
    for _ in 0..options.warmup {
        app.update();
    }
    let mut samples = Vec::with_capacity(options.frames);
    for _ in 0..options.frames {
        let t = Instant::now();
        app.update();
        samples.push(t.elapsed());
    }
    let (bound, _, _) = bound_count(app.world_mut());
    report(&options, "headless", bound, &mut samples);
    println!("{}", crowd_summary(app.world_mut()));
    AppExit::Success
}

#[cfg(not(feature = "render"))]
fn run_windowed(_options: Options) -> AppExit {
    eprintln!("many_characters: the windowed mode needs the `render` feature:");
    eprintln!("    cargo run --release --example many_characters --features render");
    eprintln!("or run without a window or GPU:");
    eprintln!("    cargo run --release --example many_characters -- --headless");
    AppExit::error()
}

#[cfg(feature = "render")]
fn run_windowed(options: Options) -> AppExit {
    use bevy::core_pipeline::tonemapping::Tonemapping;
    use bevy::window::PresentMode;

    /// Frame times measured between frames, once everything is bound.
    #[derive(Resource, Default)]
    struct Measure {
        last: Option<Instant>,
        warmup_left: Option<usize>,
        samples: Vec<Duration>,
        announced: bool,
    }

    #[derive(Component)]
    struct CrowdText;

    fn setup(mut commands: Commands, options: Res<Options>, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>) {
        let far = grid_position(0, options.count).length();
        commands.spawn((
            Camera3d::default(),
            Tonemapping::Reinhard,
            Transform::from_xyz(0.0, 0.6 * far + 10.0, far + 12.0).looking_at(Vec3::ZERO, Vec3::Y),
            LodViewer,
        ));
        commands.spawn((
            DirectionalLight { illuminance: 9_000.0, shadow_maps_enabled: false, ..default() },
            Transform::from_rotation(Quat::from_euler(EulerRot::YXZ, 0.6, -0.9, 0.0)),
        ));
        commands.insert_resource(GlobalAmbientLight { brightness: 500.0, ..default() });
        let size = 2.0 * far + 4.0 * CROWD_SPACING;
        commands.spawn((
            Mesh3d(meshes.add(Plane3d::default().mesh().size(size, size))),
            MeshMaterial3d(materials.add(StandardMaterial { base_color: Color::srgb(0.45, 0.48, 0.45), perceptual_roughness: 0.9, ..default() })),
        ));
        commands.spawn((
            Text::new("loading…"),
            TextFont { font_size: bevy::text::FontSize::Px(15.0), ..default() },
            Node { position_type: PositionType::Absolute, top: px(8), left: px(8), padding: UiRect::all(px(8)), ..default() },
            BackgroundColor(Color::srgba(0.0, 0.0, 0.0, 0.55)),
            CrowdText,
        ));
    }

    fn measure(world: &mut World) {
        let now = Instant::now();
        let (bound, total, _) = bound_count(world);
        let options = world.resource::<Options>().clone();
        let mut m = world.resource_mut::<Measure>();
        let last = m.last.replace(now);
        if bound < options.count || total < options.count {
            return;
        }
        if !m.announced {
            m.announced = true;
            m.warmup_left = Some(options.warmup);
            println!("{bound} characters bound");
        }
        match m.warmup_left {
            Some(0) => {
                if let Some(last) = last {
                    m.samples.push(now - last);
                }
            }
            Some(ref mut n) => *n -= 1,
            None => {}
        }
        if m.samples.len() >= options.frames {
            let mut samples = std::mem::take(&mut m.samples);
            report(&options, "windowed (time between frames)", bound, &mut samples);
            println!("{}", crowd_summary(world));
            world.write_message(AppExit::Success);
        }
    }

    fn crowd_text(time: Res<Time<Real>>, options: Res<Options>, m: Res<Measure>, animators: Query<&TroMotionAnimator>, mut texts: Query<&mut Text, With<CrowdText>>) {
        let bound = animators.iter().filter(|a| a.is_bound()).count();
        let phase = match m.warmup_left {
            None => "loading".to_owned(),
            Some(n) if n > 0 => format!("warm-up ({n} frames left)"),
            Some(_) => format!("measuring {}/{}", m.samples.len(), options.frames),
        };
        for mut text in &mut texts {
            text.0 = format!(
                "{} characters, {bound} bound, writeback {:?}{}\n{phase}\n{:.1} ms/frame",
                options.count,
                options.writeback,
                if options.lod { ", LOD" } else { "" },
                time.delta_secs() * 1e3
            );
        }
    }

    let window = WindowPlugin {
        primary_window: Some(Window { title: "TroMotion — many characters".to_owned(), resolution: (1280u32, 720u32).into(), present_mode: PresentMode::AutoNoVsync, ..default() }),
        ..default()
    };
    let mut app = App::new();
    register_sources(&mut app, &[&options.model, &options.machine]);
    app.add_plugins(DefaultPlugins.set(AssetPlugin { file_path: ASSET_ROOT.to_owned(), watch_for_changes_override: Some(false), ..default() }).set(window))
        .add_plugins(TroMotionPlugin::default())
        .insert_resource(options)
        .init_resource::<Measure>()
        .add_systems(Startup, (setup, spawn_crowd))
        .add_systems(First, measure)
        .add_systems(Update, (drive_crowd, crowd_text))
        .run()
}

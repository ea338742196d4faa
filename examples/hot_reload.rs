//! Hot reload of state machines: edit `assets/demo/character.sm.ron` while this
//! runs and the character switches to the new version when the file is saved,
//! keeping its states, times and variables where their names still exist. A
//! broken edit (a syntax error, an unknown clip or state) is reported with its
//! message and the last good version keeps running. The window shows the
//! character (same keys as the `character` example), the instructions and the
//! last reload result.
//!
//! ```text
//! cargo run --example hot_reload --features render [-- MODEL.glb MACHINE.sm.ron]
//! cargo run --example hot_reload -- --headless [--seconds S] [MODEL.glb MACHINE.sm.ron]
//! ```
//!
//! `--headless` (no window, no GPU, no `render` feature needed) drives the
//! variables on its own (speed sweeping 0..3.5, a jump every 4 s, waving
//! toggled every 3 s) and prints every state change and reload result for
//! `--seconds` (10). `--seconds` also closes the window after that long.
//! Paths are relative to `assets/` or the working directory, or absolute; a
//! machine outside `assets/` is watched too.

#[path = "common/mod.rs"]
mod common;

use bevy::prelude::*;
use common::*;
use std::time::{Duration, Instant};
use tromotion::bevy::{StateMachineAsset, StateMachineErrorMessage, TroMotionAnimator, TroMotionPlugin, TroMotionRuntime};
use tromotion::state_machine::Value;

#[derive(Clone, Debug)]
struct Options {
    headless: bool,
    seconds: Option<f32>,
    model: AssetArg,
    machine: AssetArg,
}

impl Options {
    fn parse() -> Result<Self, String> {
        let (mut headless, mut seconds, mut positional) = (false, None, Vec::new());
        let mut args = std::env::args().skip(1);
        while let Some(arg) = args.next() {
            match arg.as_str() {
                "--headless" => headless = true,
                "--seconds" => {
                    let v = args.next().ok_or("--seconds needs a value")?;
                    seconds = Some(v.parse::<f32>().map_err(|e| format!("--seconds: {e}"))?);
                }
                "-h" | "--help" => return Err(String::new()),
                a if a.starts_with("--") => return Err(format!("unknown option '{a}'")),
                _ => positional.push(arg),
            }
        }
        let (model, machine) = model_and_machine(&positional)?;
        Ok(Options { headless, seconds, model, machine })
    }
}

const USAGE: &str = "usage: hot_reload [--headless] [--seconds S] [MODEL.glb MACHINE.sm.ron]";

/// The character whose machine is watched.
#[derive(Component)]
struct Watched;

/// What the last reload did.
#[derive(Resource, Default)]
struct ReloadStatus {
    /// The file to edit, for the instructions.
    #[cfg_attr(not(feature = "render"), allow(dead_code))]
    file: String,
    /// Its asset path (as error messages name it).
    asset_path: String,
    /// Reloads seen (good or bad).
    count: u32,
    /// `(time, Ok(summary) | Err(message))` of the last one.
    last: Option<(f32, Result<String, String>)>,
    /// Frames left before a modified machine counts as accepted: a rejected
    /// one is reported by the plugin as a `StateMachineError` within a frame.
    pending: Option<u32>,
    /// Print results (headless).
    print: bool,
}

fn main() -> AppExit {
    let options = match Options::parse() {
        Ok(o) => o,
        Err(e) => {
            if !e.is_empty() {
                eprintln!("hot_reload: {e}");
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

/// Spawns the watched character.
fn spawn_character(commands: &mut Commands, asset_server: &AssetServer, options: &Options) -> Entity {
    commands.spawn((character_bundle(asset_server, &options.model.asset_path, &options.machine.asset_path), Transform::default(), Watched)).id()
}

/// Turns asset events and the plugin's error messages into a reload verdict.
fn watch_reloads(
    time: Res<Time>,
    mut status: ResMut<ReloadStatus>,
    mut modified: MessageReader<AssetEvent<StateMachineAsset>>,
    mut errors: MessageReader<StateMachineErrorMessage>,
    characters: Query<(&TroMotionAnimator, Option<&TroMotionRuntime>), With<Watched>>,
) {
    let t = time.elapsed_secs();
    let Ok((animator, runtime)) = characters.single() else { return };
    let id = animator.machine.id();
    for event in modified.read() {
        if event.is_modified(id) {
            status.count += 1;
            status.pending = Some(3);
        }
    }
    for error in errors.read() {
        // Failed loads (syntax) come without an entity; rejected compiles with one.
        if error.entity.is_none() && error.path != status.asset_path {
            continue;
        }
        let message = without_backtrace(&error.message);
        status.pending = None;
        // One save can reach the watcher as two writes: report the same error once.
        if matches!(&status.last, Some((at, Err(m))) if *m == message && t - at < 1.0) {
            continue;
        }
        if error.entity.is_none() {
            status.count += 1;
        }
        if status.print {
            println!("{t:>7.2} s  reload #{} FAILED: {message}", status.count);
        }
        status.last = Some((t, Err(message)));
    }
    if let Some(frames) = status.pending {
        if frames > 0 {
            status.pending = Some(frames - 1);
            return;
        }
        status.pending = None;
        let verdict = match (animator.error(), runtime) {
            (Some(e), _) => Err(e.to_owned()),
            (None, None) => Err("not bound".to_owned()),
            (None, Some(animator)) => {
                let layers: Vec<String> = (0..animator.layer_count()).map(|l| format!("{} ({})", animator.layer_name(l).unwrap_or("?"), animator.current_state(l).unwrap_or("?"))).collect();
                let variables: Vec<String> = animator.variables().into_iter().map(|(n, _)| n).collect();
                Ok(format!("layers {}; variables {}", layers.join(", "), variables.join(", ")))
            }
        };
        if status.print {
            match &verdict {
                Ok(summary) => println!("{t:>7.2} s  reload #{} OK: {summary}", status.count),
                Err(e) => println!("{t:>7.2} s  reload #{} FAILED: {e}", status.count),
            }
        }
        status.last = Some((t, verdict));
    }
}

/// The message without the backtrace Bevy appends to asset load errors (in
/// debug builds).
fn without_backtrace(message: &str) -> String {
    let lines: Vec<&str> = message.lines().take_while(|l| !l.trim_start().starts_with("0: ")).collect();
    lines.join("\n").trim_end().to_owned()
}

fn run_headless(options: Options) -> AppExit {
    /// Drives the variables without a keyboard.
    fn autopilot(time: Res<Time>, mut characters: Query<(&mut TroMotionAnimator, Option<&TroMotionRuntime>), With<Watched>>, mut next: Local<(f32, f32)>) {
        let t = time.elapsed_secs();
        let (next_jump, next_wave) = &mut *next;
        for (mut animator, runtime) in &mut characters {
            // Variables a user's machine lacks are simply not driven.
            let _ = animator.set_float("speed", 1.75 - 1.75 * (0.5 * t).cos());
            if t >= *next_jump + 4.0 {
                *next_jump = t;
                let _ = animator.set_trigger("jump");
            }
            if t >= *next_wave + 3.0 {
                *next_wave = t;
                let waving = matches!(runtime.and_then(|r| r.get("waving")), Some(Value::Bool(true)));
                let _ = animator.set_bool("waving", !waving);
            }
        }
    }

    /// Prints every state change of every layer.
    fn print_states(time: Res<Time>, characters: Query<(&TroMotionAnimator, Option<&TroMotionRuntime>), With<Watched>>, mut last: Local<Vec<String>>, mut reported_error: Local<Option<String>>) {
        for (animator, runtime) in &characters {
            let Some(runtime) = runtime else {
                if animator.error() != reported_error.as_deref() {
                    *reported_error = animator.error().map(str::to_owned);
                    if let Some(e) = &*reported_error {
                        println!("{:>7.2} s  not bound yet: {e}", time.elapsed_secs());
                    }
                }
                continue;
            };
            let now = layer_states(runtime);
            if now != *last {
                let changes: Vec<String> = now
                    .iter()
                    .enumerate()
                    .filter(|(l, s)| last.get(*l) != Some(s))
                    .map(|(l, s)| format!("{}: {} -> {s}", runtime.layer_name(l).unwrap_or("?"), last.get(l).map_or("(start)", String::as_str)))
                    .collect();
                println!("{:>7.2} s  {}", time.elapsed_secs(), changes.join("   "));
                *last = now;
            }
        }
    }

    let seconds = options.seconds.unwrap_or(10.0);
    println!("watching {} for {seconds} s (edit it now; Ctrl-C stops)", options.machine.file.display());
    let mut app = App::new();
    register_sources(&mut app, &[&options.model, &options.machine]);
    add_headless_plugins(&mut app, true);
    app.add_plugins(TroMotionPlugin::default())
        .insert_resource(ReloadStatus { file: options.machine.file.display().to_string(), asset_path: options.machine.asset_path.clone(), print: true, ..default() })
        .add_systems(Update, (autopilot, watch_reloads, print_states).chain());
    app.finish();
    app.cleanup();
    {
        let world = app.world_mut();
        let asset_server = world.resource::<AssetServer>().clone();
        let mut commands = world.commands();
        spawn_character(&mut commands, &asset_server, &options);
        world.flush();
    }
    let start = Instant::now();
    let frame = Duration::from_secs_f64(1.0 / 60.0);
    while start.elapsed().as_secs_f32() < seconds {
        let t = Instant::now();
        app.update();
        if let Some(rest) = frame.checked_sub(t.elapsed()) {
            std::thread::sleep(rest);
        }
    }
    let status = app.world().resource::<ReloadStatus>();
    println!("done: {} reload(s)", status.count);
    AppExit::Success
}

#[cfg(not(feature = "render"))]
fn run_windowed(_options: Options) -> AppExit {
    eprintln!("hot_reload: the windowed mode needs the `render` feature:");
    eprintln!("    cargo run --example hot_reload --features render");
    eprintln!("or run without a window or GPU:");
    eprintln!("    cargo run --example hot_reload -- --headless --seconds 30");
    AppExit::error()
}

#[cfg(feature = "render")]
fn run_windowed(options: Options) -> AppExit {
    #[derive(Resource)]
    struct Args(Options);

    fn setup(mut commands: Commands, asset_server: Res<AssetServer>, args: Res<Args>, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>, mut gizmos: ResMut<GizmoConfigStore>) {
        spawn_stage(&mut commands, &mut meshes, &mut materials, &mut gizmos);
        let character = spawn_character(&mut commands, &asset_server, &args.0);
        commands.entity(character).insert(Player::default());
    }

    /// The instructions and the last reload result, below the character's status.
    fn reload_text(time: Res<Time>, status: Res<ReloadStatus>, mut extra: ResMut<HudExtra>) {
        let mut lines = vec![format!("edit {} while this runs:", status.file), "each save reloads the state machine (a broken edit is reported, the last good one keeps running)".to_owned()];
        lines.push(match &status.last {
            None => "no reload yet".to_owned(),
            Some((t, Ok(summary))) => format!("reload #{} OK {:.0} s ago: {summary}", status.count, time.elapsed_secs() - t),
            Some((t, Err(e))) => format!("reload #{} FAILED {:.0} s ago:\n{e}", status.count, time.elapsed_secs() - t),
        });
        extra.0 = lines;
    }

    fn quit_after(time: Res<Time<Real>>, args: Res<Args>, mut exit: MessageWriter<AppExit>) {
        if args.0.seconds.is_some_and(|s| time.elapsed_secs() >= s) {
            exit.write(AppExit::Success);
        }
    }

    if let Err(e) = display_available("hot_reload") {
        eprintln!("{e}");
        return AppExit::error();
    }
    let mut app = App::new();
    register_sources(&mut app, &[&options.model, &options.machine]);
    app.add_plugins(
        DefaultPlugins
            .set(AssetPlugin { file_path: ASSET_ROOT.to_owned(), watch_for_changes_override: Some(true), ..default() })
            .set(window_plugin("TroMotion — hot reload")),
    )
    .add_plugins(TroMotionPlugin::default())
    .insert_resource(ReloadStatus { file: options.machine.file.display().to_string(), asset_path: options.machine.asset_path.clone(), ..default() })
    .init_resource::<HudExtra>()
    .insert_resource(Args(options))
    .add_systems(Startup, setup)
    .add_systems(Update, (keyboard_control, wrap_around, follow_camera, watch_reloads, reload_text, update_hud, quit_after).chain())
    .run()
}

//! The main demo: the bundled character on a lit ground, driven by its RON
//! state machine through the TroMotion Bevy plugin.
//!
//! - Up/Down (or W/S) change `speed` smoothly in 0..3.5 (the blend space goes
//!   idle → walk → run; 0–3 are presets), Left/Right (or A/D) turn;
//! - Space fires the `jump` trigger, E toggles `waving` (the upper-body layer);
//! - F1 toggles the skeleton debug draw.
//!
//! The text shows each layer's state and transition progress, the variables
//! and the last animation events. Root motion moves the character; the camera
//! follows, and past 10 m from the centre the character wraps to the other side.
//!
//! `cargo run --example character --features render [-- MODEL.glb MACHINE.sm.ron]`
//!
//! Any glTF (a Blender or Mixamo export, say) with its own state machine works:
//! paths are relative to `assets/` or to the working directory, or absolute.
//! The keys set the variables `speed`, `jump` and `waving`; a machine without
//! them reports which variables it has.

#[path = "common/mod.rs"]
mod common;

use bevy::prelude::*;
use common::*;
use std::collections::VecDeque;
use tromotion::bevy::{AnimationEventMessage, TroMotionPlugin, TroMotionSystems};

/// The model and machine to load.
#[derive(Resource)]
struct Paths {
    model: String,
    machine: String,
}

/// The last animation events, newest last.
#[derive(Resource, Default)]
struct RecentEvents(VecDeque<String>);

fn main() -> AppExit {
    let positional: Vec<String> = std::env::args().skip(1).collect();
    let (model, machine) = match model_and_machine(&positional) {
        Ok(paths) => paths,
        Err(e) => {
            eprintln!("character: {e}");
            eprintln!("usage: cargo run --example character --features render [-- MODEL.glb MACHINE.sm.ron]");
            return AppExit::error();
        }
    };
    if let Err(e) = display_available("character") {
        eprintln!("{e}");
        return AppExit::error();
    }
    println!("model {}  machine {}", model.file.display(), machine.file.display());
    let mut app = App::new();
    register_sources(&mut app, &[&model, &machine]);
    app.add_plugins(DefaultPlugins.set(AssetPlugin { file_path: ASSET_ROOT.to_owned(), ..default() }).set(window_plugin("TroMotion — character")))
        .add_plugins(TroMotionPlugin::default())
        .insert_resource(Paths { model: model.asset_path, machine: machine.asset_path })
        .init_resource::<HudExtra>()
        .init_resource::<RecentEvents>()
        .add_systems(Startup, setup)
        .add_systems(Update, (keyboard_control, wrap_around, follow_camera).chain())
        // The text shows this frame's state: after the plugin's update (in
        // PostUpdate), before Bevy lays the text out.
        .add_systems(PostUpdate, (collect_events, update_hud).chain().after(TroMotionSystems::Events).before(bevy::ui::UiSystems::Prepare))
        .run()
}

fn setup(mut commands: Commands, asset_server: Res<AssetServer>, paths: Res<Paths>, mut meshes: ResMut<Assets<Mesh>>, mut materials: ResMut<Assets<StandardMaterial>>, mut gizmos: ResMut<GizmoConfigStore>) {
    spawn_stage(&mut commands, &mut meshes, &mut materials, &mut gizmos);
    commands.spawn((character_bundle(&asset_server, &paths.model, &paths.machine), Transform::default(), Player::default()));
}

/// Keeps the last few events (states entered, transitions, clip events) for the text.
fn collect_events(mut events: MessageReader<AnimationEventMessage>, time: Res<Time>, mut recent: ResMut<RecentEvents>, mut extra: ResMut<HudExtra>) {
    for event in events.read() {
        recent.0.push_back(format!("{:>7.2} s  {}", time.elapsed_secs(), describe_event(&event.kind)));
        if recent.0.len() > 6 {
            recent.0.pop_front();
        }
    }
    extra.0 = std::iter::once("recent events:".to_owned()).chain(recent.0.iter().cloned()).collect();
}

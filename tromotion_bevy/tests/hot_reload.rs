//! Hot reload of state machines: through the file watcher on a temporary copy
//! of `assets/demo`, and deterministically by replacing the asset in
//! `Assets<StateMachineAsset>`.
//!
//! Each test runs a "twin": a character bound on the same frame to an
//! unedited copy of the machine. As long as both are in Locomotion their poses
//! must stay identical, which shows a reload kept the state, its playback time
//! and the variables.

mod common;

use bevy::prelude::*;
use common::*;
use std::path::Path;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tromotion_bevy::core::state_machine::{StateMachineDefinition, Value};
use tromotion_bevy::{StateMachineAsset, StateMachineErrorMessage};

const DEMO_MACHINE: &str = include_str!("../../assets/demo/character.sm.ron");

/// The valid edit: a new variable, `Jump` renamed `Leap` (not the current
/// state) and a slower (inertialised) transition into it (0.2 s -> 0.4 s).
fn edited_machine() -> String {
    let s = DEMO_MACHINE
        .replace("(name: \"jump\", value: Trigger),", "(name: \"jump\", value: Trigger),\n        (name: \"crouch\", value: Bool(false)),")
        .replace("name: \"Jump\"", "name: \"Leap\"")
        .replace("to: \"Jump\"", "to: \"Leap\"")
        .replace("from: \"Jump\"", "from: \"Leap\"")
        .replace("duration: 0.2, inertialize: true", "duration: 0.4, inertialize: true");
    assert!(s.contains("crouch") && s.contains("\"Leap\"") && s.contains("duration: 0.4"), "the edit applies");
    s
}

/// A syntax error (an unclosed tuple).
fn broken_machine() -> String {
    edited_machine().replace("(name: \"speed\", value: Float(0.0)),", "(name: \"speed\", value: Float(0.0),")
}

/// Parses, but names a clip the glTF does not have.
fn unknown_clip_machine() -> String {
    edited_machine().replace("(\"Walk\", 1.4)", "(\"Wlak\", 1.4)")
}

fn definition(text: &str) -> Arc<StateMachineDefinition> {
    Arc::new(StateMachineDefinition::from_ron(text, "test.sm.ron").unwrap_or_else(|e| panic!("{e}")))
}

fn assert_same_pose(app: &App, a: Entity, b: Entity, what: &str) {
    let (pa, pb) = (runtime(app, a).model_matrices(), runtime(app, b).model_matrices());
    for (j, (x, y)) in pa.iter().zip(pb).enumerate() {
        assert_mat_eq(*x, *y, &format!("{what}: joint {j}"));
    }
}

/// Joint positions of two characters within `tolerance` metres.
fn assert_pose_within(app: &App, a: Entity, b: Entity, tolerance: f32, what: &str) {
    let (pa, pb) = (runtime(app, a).model_matrices(), runtime(app, b).model_matrices());
    for (j, (x, y)) in pa.iter().zip(pb).enumerate() {
        let d = x.w_axis.truncate().distance(y.w_axis.truncate());
        assert!(d <= tolerance, "{what}: joint {j} is {d} m away");
    }
}

/// Updates (sleeping a little, for the file watcher) until `done` holds.
fn wait_until(app: &mut App, what: &str, mut done: impl FnMut(&mut App) -> bool) -> usize {
    let start = Instant::now();
    let mut frames = 0;
    while start.elapsed() < Duration::from_secs(15) {
        app.update();
        frames += 1;
        if done(app) {
            return frames;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    panic!("timed out after {frames} frames waiting for {what}");
}

/// Triggers the jump on both characters and checks the reloaded one plays the
/// edited definition (state `Leap`, 0.4 s transition) and the twin the original.
fn jump_both(app: &mut App, reloaded: Entity, twin: Entity) {
    for c in [reloaded, twin] {
        animator_mut(app, c).set_trigger("jump").unwrap();
    }
    run(app, 6);
    let (r, t) = (runtime(app, reloaded), runtime(app, twin));
    assert_eq!(r.current_state(0), Some("Leap"));
    assert_eq!(t.current_state(0), Some("Jump"));
    let (pr, pt) = (r.transition(0).unwrap().1, t.transition(0).unwrap().1);
    assert!((pr - pt / 2.0).abs() < 0.02, "a 0.4 s transition is half as far as a 0.2 s one: {pr} vs {pt}");
}

fn copy_demo(dir: &Path) {
    let demo = dir.join("demo");
    std::fs::create_dir_all(&demo).unwrap();
    for f in ["character.glb", "character.sm.ron"] {
        std::fs::copy(assets_dir().join("demo").join(f), demo.join(f)).unwrap();
    }
    std::fs::copy(assets_dir().join("demo/character.sm.ron"), demo.join("twin.sm.ron")).unwrap();
}

#[test]
fn file_edits_reload_or_are_rejected() {
    let dir = temp_dir("hot_reload");
    copy_demo(&dir);
    let machine_file = dir.join("demo/character.sm.ron");
    let mut app = app_with(&dir, true);
    collect::<StateMachineErrorMessage>(&mut app);
    // Load both machines first so both characters bind on the same frame.
    let server = app.world().resource::<AssetServer>().clone();
    let machine: Handle<StateMachineAsset> = server.load("demo/character.sm.ron");
    let twin_machine: Handle<StateMachineAsset> = server.load("demo/twin.sm.ron");
    wait_until(&mut app, "the machines to load", |app| {
        let s = app.world().resource::<AssetServer>();
        s.is_loaded(&machine) && s.is_loaded(&twin_machine)
    });
    let c = spawn_with_machine(&mut app, "demo/character.glb", machine.clone(), Transform::default(), |a| a.set_float("speed", 1.4).unwrap());
    let twin = spawn_with_machine(&mut app, "demo/character.glb", twin_machine, Transform::from_xyz(2.0, 0.0, 0.0), |a| a.set_float("speed", 1.4).unwrap());
    bind(&mut app, &[c, twin]);
    assert_eq!(recorded(&app, c).len(), recorded(&app, twin).len(), "bound on the same frame");
    run(&mut app, 20);

    // (a) A valid edit swaps the definition; state, time and variables survive.
    std::fs::write(&machine_file, edited_machine()).unwrap();
    let frames = wait_until(&mut app, "the edited machine", |app| runtime(app, c).get("crouch").is_some());
    println!("valid edit seen after {frames} frames");
    let a = runtime(&app, c);
    assert_eq!(a.current_state(0), Some("Locomotion"));
    assert_eq!(a.get("speed"), Some(Value::Float(1.4)));
    assert_eq!(a.get("crouch"), Some(Value::Bool(false)));
    assert!(animator(&app, c).error().is_none(), "{:?}", animator(&app, c).error());
    // The edited machine plays exact clips until its own are compressed
    // (the twin's are already): within the bound, then the same bits.
    assert_pose_within(&app, c, twin, 2e-4, "right after the reload, before its clips are compressed");
    wait_for_compression(&mut app);
    run(&mut app, 1);
    assert_same_pose(&app, c, twin, "right after the reload");
    run(&mut app, 10);
    assert_same_pose(&app, c, twin, "10 frames after the reload");
    assert!(runtime(&app, twin).get("crouch").is_none(), "the twin's machine is another asset");

    // (b) A syntax error: reported, the last good machine keeps running.
    let errors_before = collected::<StateMachineErrorMessage>(&app).len();
    std::fs::write(&machine_file, broken_machine()).unwrap();
    let before = runtime(&app, c).model_matrices().to_vec();
    wait_until(&mut app, "the syntax error report", |app| collected::<StateMachineErrorMessage>(app).len() > errors_before);
    let errors = collected::<StateMachineErrorMessage>(&app);
    let report = &errors[errors_before];
    println!("syntax error report: {report:?}");
    assert!(report.path.contains("character.sm.ron"), "{report:?}");
    assert!(report.message.contains("keeps running"), "{report:?}");
    assert!(report.message.contains("character.sm.ron:7:9"), "line and column of the error: {report:?}");
    assert!(!report.message.contains('\n'), "one line, no backtrace: {report:?}");
    run(&mut app, 5);
    assert!(animator(&app, c).is_bound());
    let a = runtime(&app, c);
    assert!(a.get("crouch").is_some(), "still the edited (last good) machine");
    assert_ne!(a.model_matrices(), &before[..], "the pose advances");
    assert_same_pose(&app, c, twin, "after the syntax error");

    // (c) Parses but names an unknown clip: rejected, the clip is named.
    let errors_before = collected::<StateMachineErrorMessage>(&app).len();
    std::fs::write(&machine_file, unknown_clip_machine()).unwrap();
    wait_until(&mut app, "the unknown clip report", |app| collected::<StateMachineErrorMessage>(app).len() > errors_before);
    let errors = collected::<StateMachineErrorMessage>(&app);
    let report = &errors[errors_before];
    println!("unknown clip report: {report:?}");
    assert_eq!(report.entity, Some(c));
    assert!(report.message.contains("Wlak"), "{report:?}");
    assert!(animator(&app, c).error().is_some_and(|e| e.contains("Wlak")));
    assert!(animator(&app, twin).error().is_none());
    run(&mut app, 5);
    assert_same_pose(&app, c, twin, "after the rejected edit");
    assert_eq!(collected::<StateMachineErrorMessage>(&app).len(), errors_before + 1, "reported once");

    // The reloaded character still runs the last good (edited) definition.
    jump_both(&mut app, c, twin);
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn replaced_assets_reload_or_are_rejected() {
    let mut app = app();
    collect::<StateMachineErrorMessage>(&mut app);
    let add = |app: &mut App, text: &str, path: &str| {
        app.world_mut().resource_mut::<Assets<StateMachineAsset>>().add(StateMachineAsset::new(definition(text), path))
    };
    let machine = add(&mut app, DEMO_MACHINE, "character.sm.ron");
    let twin_machine = add(&mut app, DEMO_MACHINE, "twin.sm.ron");
    let c = spawn_with_machine(&mut app, "demo/character.glb", machine.clone(), Transform::default(), |a| a.set_float("speed", 1.4).unwrap());
    let twin = spawn_with_machine(&mut app, "demo/character.glb", twin_machine, Transform::from_xyz(2.0, 0.0, 0.0), |a| a.set_float("speed", 1.4).unwrap());
    bind(&mut app, &[c, twin]);
    run(&mut app, 17);
    let replace = |app: &mut App, text: &str| {
        app.world_mut()
            .resource_mut::<Assets<StateMachineAsset>>()
            .insert(machine.id(), StateMachineAsset::new(definition(text), "character.sm.ron"))
            .unwrap();
    };

    // Rejected first: an unknown clip. Reported once, nothing changes.
    replace(&mut app, &unknown_clip_machine());
    run(&mut app, 3);
    let errors = collected::<StateMachineErrorMessage>(&app);
    assert_eq!(errors.len(), 1, "{errors:?}");
    assert_eq!(errors[0].entity, Some(c));
    assert!(errors[0].message.contains("Wlak") && errors[0].message.contains("Walk"), "{errors:?}");
    assert!(runtime(&app, c).get("crouch").is_none(), "the old machine still runs");
    assert_same_pose(&app, c, twin, "after the rejected replacement");

    // A valid replacement swaps within a frame or two and keeps everything.
    replace(&mut app, &edited_machine());
    let frames = wait_until(&mut app, "the replaced machine", |app| runtime(app, c).get("crouch").is_some());
    assert!(frames <= 2, "{frames} frames");
    let e = animator(&app, c).error();
    assert!(e.is_none(), "a good reload clears the error: {e:?}");
    let a = runtime(&app, c);
    assert_eq!(a.current_state(0), Some("Locomotion"));
    assert_eq!(a.get("speed"), Some(Value::Float(1.4)));
    wait_for_compression(&mut app);
    for _ in 0..10 {
        app.update();
        assert_same_pose(&app, c, twin, "after the replacement");
    }
    assert_eq!(collected::<StateMachineErrorMessage>(&app).len(), 1);
    jump_both(&mut app, c, twin);
}

#[test]
fn fixing_a_machine_binds_characters_that_failed() {
    let mut app = app();
    collect::<StateMachineErrorMessage>(&mut app);
    let machine = app.world_mut().resource_mut::<Assets<StateMachineAsset>>().add(StateMachineAsset::new(definition(&unknown_clip_machine()), "broken.sm.ron"));
    let c = spawn_with_machine(&mut app, "demo/character.glb", machine.clone(), Transform::default(), |_| {});
    run(&mut app, 60);
    assert!(!animator(&app, c).is_bound());
    assert!(animator(&app, c).error().is_some_and(|e| e.contains("Wlak")));
    assert_eq!(collected::<StateMachineErrorMessage>(&app).len(), 1);
    app.world_mut()
        .resource_mut::<Assets<StateMachineAsset>>()
        .insert(machine.id(), StateMachineAsset::new(definition(&edited_machine()), "broken.sm.ron"))
        .unwrap();
    bind(&mut app, &[c]);
    assert!(animator(&app, c).error().is_none());
    assert_eq!(runtime(&app, c).get("crouch"), Some(Value::Bool(false)));
}

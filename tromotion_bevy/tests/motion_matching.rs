//! A state machine with a `MotionMatching(...)` state in the plugin: the
//! database file next to the machine is loaded with it, the character walks
//! and then runs by motion matching (root motion moves its `Transform`), and
//! turning the desired velocity turns the character.

mod common;

use bevy::prelude::*;
use common::*;
use tromotion_bevy::core::gltf::{import_file, ImportOptions};
use tromotion_bevy::core::motion_matching::{DatabaseSettings, MotionDatabase};
use tromotion_bevy::core::{Clip, LoopMode};

const MACHINE: &str = r#"(
    variables: [(name: "vx", value: Float(0.0)), (name: "vz", value: Float(0.0))],
    layers: [(name: "base", initial: "Move", states: [
        (name: "Move", motion: MotionMatching((database: "locomotion.mmdb", velocity_x: "vx", velocity_z: "vz"))),
    ])],
)"#;

/// A database of the model's clips `names`, each made looping.
fn cycles_database(model: &std::path::Path, names: &[&str]) -> MotionDatabase {
    let import = import_file(model, &ImportOptions::default()).unwrap();
    let clips: Vec<Clip> =
        names.iter().map(|name| import.clips.iter().find(|c| c.clip.name() == *name).unwrap().clip.with_loop_mode(LoopMode::Repeat)).collect();
    let set: Vec<(&Clip, &[&str])> = clips.iter().map(|c| (c, &[][..])).collect();
    MotionDatabase::build(&import.skeletons[0].skeleton, &set, &DatabaseSettings::default()).unwrap()
}

/// The demo character, its locomotion database and the machine in a temporary assets folder.
fn assets() -> std::path::PathBuf {
    let dir = temp_dir("motion_matching");
    let demo = dir.join("demo");
    std::fs::create_dir_all(&demo).unwrap();
    std::fs::copy(assets_dir().join("demo/character.glb"), demo.join("character.glb")).unwrap();
    std::fs::write(demo.join("locomotion.mmdb"), cycles_database(&demo.join("character.glb"), &["Idle", "Walk", "Run"]).to_bytes()).unwrap();
    std::fs::write(demo.join("mm.sm.ron"), MACHINE).unwrap();
    dir
}

#[test]
fn a_motion_matched_character_walks_runs_and_turns_in_bevy() {
    let dir = assets();
    let mut app = app_with(&dir, false);
    let c = spawn_character(&mut app, "demo/character.glb", "demo/mm.sm.ron", Transform::default(), |a| {
        a.set_float("vz", 1.4).unwrap();
    });
    bind(&mut app, &[c]);
    run(&mut app, 120);
    let walked = local(&app, c).translation;
    assert!(walked.z > 1.5 && walked.x.abs() < 0.3, "2 s of walking forward: {walked:?}");
    animator_mut(&mut app, c).set_float("vz", 3.5).unwrap();
    run(&mut app, 120);
    let ran = local(&app, c).translation;
    assert!(ran.z - walked.z > 4.5, "2 s of running covers more ground: {walked:?} -> {ran:?}");
    // Walk towards world +X for 3 s: the game turns the wish into the
    // character's frame every frame; the character turns that way.
    for _ in 0..180 {
        let wish = local(&app, c).rotation.inverse() * Vec3::new(1.4, 0.0, 0.0);
        animator_mut(&mut app, c).set_float("vx", wish.x).unwrap();
        animator_mut(&mut app, c).set_float("vz", wish.z).unwrap();
        run(&mut app, 1);
    }
    let turned = local(&app, c);
    let forward = turned.rotation * Vec3::Z;
    assert!(forward.x > 0.8, "facing turned towards +X: {forward:?}");
    assert!(turned.translation.x > ran.x + 0.5, "moved towards +X: {:?} -> {:?}", ran, turned.translation);
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_machine_naming_a_bad_database_fails_to_load_with_the_reason() {
    let dir = assets();
    let demo = dir.join("demo");
    std::fs::write(demo.join("escape.sm.ron"), MACHINE.replace("locomotion.mmdb", "../locomotion.mmdb")).unwrap();
    let mut bytes = std::fs::read(demo.join("locomotion.mmdb")).unwrap();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x5a;
    std::fs::write(demo.join("broken.mmdb"), &bytes).unwrap();
    std::fs::write(demo.join("broken.sm.ron"), MACHINE.replace("locomotion.mmdb", "broken.mmdb")).unwrap();
    let mut app = app_with(&dir, false);
    let server = app.world().resource::<AssetServer>().clone();
    let escape: Handle<tromotion_bevy::StateMachineAsset> = server.load("demo/escape.sm.ron");
    let broken: Handle<tromotion_bevy::StateMachineAsset> = server.load("demo/broken.sm.ron");
    let failure = |app: &App, h: &Handle<tromotion_bevy::StateMachineAsset>| match app.world().resource::<AssetServer>().load_state(h) {
        bevy::asset::LoadState::Failed(e) => Some(e.to_string()),
        _ => None,
    };
    for _ in 0..500 {
        app.update();
        if failure(&app, &escape).is_some() && failure(&app, &broken).is_some() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(2));
    }
    let (e, b) = (failure(&app, &escape).expect("the escaping machine fails"), failure(&app, &broken).expect("the broken database fails"));
    assert!(e.contains("must be a relative path inside"), "{e}");
    assert!(b.contains("checksum"), "{b}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The database the base layer of `c` searches: its frame count.
fn database_frames(app: &App, c: Entity) -> Option<usize> {
    match runtime(app, c).character().driver() {
        tromotion_bevy::core::character::CharacterDriver::StateMachine { machine, instance, .. } => {
            instance.motion_matching(machine, 0).map(|s| s.database.frame_count())
        }
        _ => None,
    }
}

#[test]
fn editing_the_database_file_reloads_the_machine_and_a_broken_one_keeps_the_last_good() {
    let dir = assets();
    let file = dir.join("demo/locomotion.mmdb");
    let mut app = app_with(&dir, true);
    collect::<tromotion_bevy::StateMachineErrorMessage>(&mut app);
    let c = spawn_character(&mut app, "demo/character.glb", "demo/mm.sm.ron", Transform::default(), |a| a.set_float("vz", 1.4).unwrap());
    bind(&mut app, &[c]);
    run(&mut app, 10);
    assert_eq!(database_frames(&app, c), Some(225));
    // A rebuilt database (Idle and Walk only): the machine reloads onto it.
    let smaller = cycles_database(&dir.join("demo/character.glb"), &["Idle", "Walk"]);
    std::fs::write(&file, smaller.to_bytes()).unwrap();
    let start = std::time::Instant::now();
    while database_frames(&app, c) != Some(smaller.frame_count()) {
        assert!(start.elapsed().as_secs() < 15, "the machine did not reload onto the rebuilt database");
        run(&mut app, 1);
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    // A corrupted database: reported, the last good machine keeps playing.
    let errors = collected::<tromotion_bevy::StateMachineErrorMessage>(&app).len();
    let mut bytes = smaller.to_bytes();
    let last = bytes.len() - 1;
    bytes[last] ^= 0x33;
    std::fs::write(&file, bytes).unwrap();
    let start = std::time::Instant::now();
    while collected::<tromotion_bevy::StateMachineErrorMessage>(&app).len() == errors {
        assert!(start.elapsed().as_secs() < 15, "no report of the corrupted database");
        run(&mut app, 1);
        std::thread::sleep(std::time::Duration::from_millis(10));
    }
    let report = collected::<tromotion_bevy::StateMachineErrorMessage>(&app)[errors].clone();
    assert!(report.message.contains("checksum"), "{report:?}");
    let before = local(&app, c).translation;
    run(&mut app, 30);
    assert_eq!(database_frames(&app, c), Some(smaller.frame_count()));
    assert!(local(&app, c).translation.z > before.z + 0.3, "still walking on the last good database");
    let _ = std::fs::remove_dir_all(&dir);
}

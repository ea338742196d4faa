//! Animated nodes that are no skin joint, in Bevy: the demo character given a
//! `prop` below `hand.R` (a translation channel) and a `beacon` at the scene
//! root (a rotation channel) in its Idle clip. In every writeback mode they
//! are joints of the character: the prop's local motion follows the
//! channel's keys, their `GlobalTransform`s are the character's times the
//! core's model matrices, and in `Transforms` mode their `Transform`s are
//! the animated locals.

mod common;

use bevy::prelude::*;
use common::*;
use serde_json::json;
use std::sync::Arc;
use tromotion_bevy::core::state_machine::StateMachineDefinition;
use tromotion_bevy::{StateMachineAsset, WritebackMode};

fn demo_with_props() -> Vec<u8> {
    edit_glb(&assets_dir().join("demo/character.glb"), |json, bin| {
        let hand = json["nodes"].as_array().unwrap().iter().position(|n| n["name"] == "hand.R").unwrap();
        let nodes = json["nodes"].as_array_mut().unwrap();
        nodes.push(json!({ "name": "prop", "translation": [0.0, 0.1, 0.0] }));
        let prop = nodes.len() - 1;
        nodes.push(json!({ "name": "beacon", "translation": [2.0, 0.0, 0.0] }));
        let beacon = nodes.len() - 1;
        let children = json["nodes"][hand].as_object_mut().unwrap().entry("children").or_insert(json!([]));
        children.as_array_mut().unwrap().push(json!(prop));
        let scene = json["scene"].as_u64().unwrap_or(0) as usize;
        json["scenes"][scene]["nodes"].as_array_mut().unwrap().push(json!(beacon));
        add_channel(json, bin, "Idle", prop, "translation", &[0.0, 1.0, 2.0], "VEC3", &[0.0, 0.1, 0.0, 0.0, 0.4, 0.0, 0.0, 0.1, 0.0]);
        let (s, c) = (0.5f32.sin(), 0.5f32.cos());
        add_channel(json, bin, "Idle", beacon, "rotation", &[0.0, 2.0], "VEC4", &[0.0, 0.0, 0.0, 1.0, 0.0, s, 0.0, c]);
    })
}

#[test]
fn animated_props_and_root_nodes_are_written_in_every_mode() {
    let dir = temp_dir("animated_nodes");
    std::fs::write(dir.join("props.glb"), demo_with_props()).unwrap();
    let mut app = app_with(&dir, false);
    let text = r#"(layers: [(name: "base", initial: "Idle", states: [(name: "Idle", motion: Clip((clip: "Idle", loop_mode: Repeat)))])])"#;
    let definition = StateMachineDefinition::from_ron(text, "props.sm.ron").unwrap();
    let machine =
        app.world_mut().resource_mut::<Assets<StateMachineAsset>>().add(StateMachineAsset::new(Arc::new(definition), "props.sm.ron"));
    let start = Transform::from_xyz(1.0, 0.0, -2.0);
    let modes = [WritebackMode::SkinMatrices, WritebackMode::GlobalTransforms, WritebackMode::Transforms];
    let characters: Vec<Entity> = modes.iter().map(|&m| spawn_with_machine(&mut app, "props.glb", machine.clone(), start, |a| a.writeback = m)).collect();
    bind(&mut app, &characters);
    for (&c, mode) in characters.iter().zip(modes) {
        let rt = runtime(&app, c);
        let names = rt.skeleton().joint_names();
        assert!(names.iter().any(|n| n == "prop") && names.iter().any(|n| n == "beacon"), "{mode:?}: {names:?}");
    }
    let mut moved = 0.0f32;
    for _ in 0..30 {
        run(&mut app, 4);
        for (&c, mode) in characters.iter().zip(modes) {
            let rt = runtime(&app, c);
            let prop_joint = rt.skeleton().joint_index("prop").unwrap();
            let beacon_joint = rt.skeleton().joint_index("beacon").unwrap();
            let (prop, beacon) = (joint_entity(&app, c, "prop"), joint_entity(&app, c, "beacon"));
            // The channel: y 0.1 → 0.4 → 0.1 over 2 s, looping with the clip.
            let (m, instance) = rt.character().state_machine().unwrap();
            let t = instance.layer_status(0).unwrap().normalized_time.fract() as f32 * m.clips()[0].duration_seconds();
            let expected_y = if t <= 1.0 {
                0.1 + 0.3 * t
            } else if t <= 2.0 {
                0.4 - 0.3 * (t - 1.0)
            } else {
                0.1
            };
            // The prop's animated local, below the (animated) hand, in the core...
            let hand = rt.skeleton().joint_index("hand.R").unwrap();
            let y = (rt.model_matrices()[hand].inverse() * rt.model_matrices()[prop_joint]).w_axis.y;
            assert!((y - expected_y).abs() < 1e-3, "{mode:?} t={t}: prop y {y}, expected {expected_y}");
            moved = moved.max((y - 0.1).abs());
            // ... and as the entity's Transform where the mode writes locals.
            if mode == WritebackMode::Transforms {
                assert!((local(&app, prop).translation.y - expected_y).abs() < 1e-3, "{mode:?} t={t}: prop Transform");
            }
            // World matrices: the character's times the core's model matrices.
            let root = global(&app, c).to_matrix();
            assert_mat_eq(global(&app, prop).to_matrix(), root * rt.model_matrices()[prop_joint], &format!("{mode:?} prop"));
            assert_mat_eq(global(&app, beacon).to_matrix(), root * rt.model_matrices()[beacon_joint], &format!("{mode:?} beacon"));
        }
    }
    assert!(moved > 0.2, "the prop moved: {moved}");
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
}

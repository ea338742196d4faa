//! Morph targets in Bevy: the demo character given a morph target `grow` and
//! a `weights` channel in its Idle clip; the plugin writes the state
//! machine's morph curve into the mesh node's `MorphWeights` every frame,
//! equal to the core's value and to the channel's own keys.

mod common;

use bevy::mesh::morph::MorphWeights;
use bevy::prelude::*;
use common::*;
use serde_json::json;
use std::sync::Arc;
use tromotion_bevy::core::state_machine::StateMachineDefinition;
use tromotion_bevy::StateMachineAsset;

/// The demo GLB with one morph target on every primitive of its mesh and a
/// weights channel in `Idle` going 0 → 1 → 0 over 0, 1, 2 s.
fn demo_with_morph() -> Vec<u8> {
    edit_glb(&assets_dir().join("demo/character.glb"), |json, bin| {
        let primitives = json["meshes"][0]["primitives"].as_array().unwrap().len();
        for p in 0..primitives {
            let position = json["meshes"][0]["primitives"][p]["attributes"]["POSITION"].as_u64().unwrap() as usize;
            let count = json["accessors"][position]["count"].as_u64().unwrap() as usize;
            let offsets: Vec<f32> = (0..count).flat_map(|_| [0.0, 0.05, 0.0]).collect();
            let target = push_f32_accessor(json, bin, &offsets, json!({ "componentType": 5126, "count": count, "type": "VEC3", "min": [0, 0.05, 0], "max": [0, 0.05, 0] }));
            json["meshes"][0]["primitives"][p]["targets"] = json!([{ "POSITION": target }]);
        }
        json["meshes"][0]["weights"] = json!([0.0]);
        json["meshes"][0]["extras"] = json!({ "targetNames": ["grow"] });
        let mesh_node = json["nodes"].as_array().unwrap().iter().position(|n| n.get("mesh").is_some()).unwrap();
        add_channel(json, bin, "Idle", mesh_node, "weights", &[0.0, 1.0, 2.0], "SCALAR", &[0.0, 1.0, 0.0]);
    })
}

#[test]
fn morph_curves_drive_bevy_morph_weights() {
    let dir = temp_dir("morph");
    std::fs::write(dir.join("morph.glb"), demo_with_morph()).unwrap();
    let mut app = app_with(&dir, false);
    let text = r#"(layers: [(name: "base", initial: "Idle", states: [(name: "Idle", motion: Clip((clip: "Idle", loop_mode: Repeat)))])])"#;
    let definition = StateMachineDefinition::from_ron(text, "morph.sm.ron").unwrap();
    let machine = app.world_mut().resource_mut::<Assets<StateMachineAsset>>().add(StateMachineAsset { definition: Arc::new(definition), path: "morph.sm.ron".into() });
    let character = spawn_with_machine(&mut app, "morph.glb", machine, Transform::default(), |_| {});
    bind(&mut app, &[character]);
    let mesh_node = {
        let mut q = app.world_mut().query_filtered::<(Entity, &Name), With<MorphWeights>>();
        let found: Vec<(Entity, String)> = q.iter(app.world()).map(|(e, n)| (e, n.to_string())).collect();
        assert_eq!(found.len(), 1, "{found:?}");
        assert_eq!(found[0].1, "CharacterMesh");
        found[0].0
    };
    let mut seen = Vec::new();
    for _ in 0..40 {
        run(&mut app, 3);
        let weight = app.world().get::<MorphWeights>(mesh_node).unwrap().weights()[0];
        // The core's value of the same curve, this frame.
        let rt = runtime(&app, character);
        let (machine, instance) = rt.character().state_machine().unwrap();
        let binding = machine.bind_curve(&tromotion_bevy::core::morph_curve_name("CharacterMesh", "grow")).unwrap();
        let core = instance.curve_value(machine, 0, &binding).unwrap();
        assert_eq!(weight, core);
        // The channel: a triangle 0 → 1 → 0 over 2 s, looping with the clip.
        let t = instance.layer_status(0).unwrap().normalized_time.fract() as f32 * rt.character().state_machine().unwrap().0.clips()[0].duration_seconds();
        let expected = if t <= 1.0 { t } else if t <= 2.0 { 2.0 - t } else { 0.0 };
        assert!((weight - expected).abs() < 2e-3, "t={t}: weight {weight}, expected {expected}");
        seen.push(weight);
    }
    assert!(seen.iter().cloned().fold(0.0, f32::max) > 0.9, "the weight rises to 1: {seen:?}");
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
}

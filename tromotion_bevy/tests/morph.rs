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
    let glb = std::fs::read(assets_dir().join("demo/character.glb")).unwrap();
    let u32_at = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = u32_at(12);
    let mut json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let mut bin = glb[20 + json_len + 8..20 + json_len + 8 + u32_at(20 + json_len)].to_vec();
    let push = |json: &mut serde_json::Value, bin: &mut Vec<u8>, data: Vec<u8>, mut accessor: serde_json::Value| {
        while bin.len() % 4 != 0 {
            bin.push(0);
        }
        let views = json["bufferViews"].as_array_mut().unwrap();
        views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": data.len() }));
        bin.extend_from_slice(&data);
        accessor["bufferView"] = json!(views.len() - 1);
        let list = json["accessors"].as_array_mut().unwrap();
        list.push(accessor);
        list.len() - 1
    };
    let f32s = |v: &[f32]| v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<u8>>();
    let primitives = json["meshes"][0]["primitives"].as_array().unwrap().len();
    for p in 0..primitives {
        let position = json["meshes"][0]["primitives"][p]["attributes"]["POSITION"].as_u64().unwrap() as usize;
        let count = json["accessors"][position]["count"].as_u64().unwrap() as usize;
        let offsets: Vec<f32> = (0..count).flat_map(|_| [0.0, 0.05, 0.0]).collect();
        let target = push(&mut json, &mut bin, f32s(&offsets), json!({ "componentType": 5126, "count": count, "type": "VEC3", "min": [0, 0.05, 0], "max": [0, 0.05, 0] }));
        json["meshes"][0]["primitives"][p]["targets"] = json!([{ "POSITION": target }]);
    }
    json["meshes"][0]["weights"] = json!([0.0]);
    json["meshes"][0]["extras"] = json!({ "targetNames": ["grow"] });
    let times = push(&mut json, &mut bin, f32s(&[0.0, 1.0, 2.0]), json!({ "componentType": 5126, "count": 3, "type": "SCALAR", "min": [0.0], "max": [2.0] }));
    let values = push(&mut json, &mut bin, f32s(&[0.0, 1.0, 0.0]), json!({ "componentType": 5126, "count": 3, "type": "SCALAR" }));
    let mesh_node = json["nodes"].as_array().unwrap().iter().position(|n| n.get("mesh").is_some()).unwrap();
    let idle = json["animations"].as_array_mut().unwrap().iter_mut().find(|a| a["name"] == "Idle").unwrap();
    let samplers = idle["samplers"].as_array_mut().unwrap();
    samplers.push(json!({ "input": times, "output": values }));
    let s = samplers.len() - 1;
    idle["channels"].as_array_mut().unwrap().push(json!({ "sampler": s, "target": { "node": mesh_node, "path": "weights" } }));
    json["buffers"][0]["byteLength"] = json!(bin.len());
    let mut text = serde_json::to_vec(&json).unwrap();
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&((12 + 8 + text.len() + 8 + bin.len()) as u32).to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(&bin);
    out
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

//! Morph targets in Bevy: the demo character's `breathe` target, whose
//! `weights` channel in Idle goes 0 → 1 → 0 over the clip; the plugin writes
//! the state machine's morph curve into the mesh node's `MorphWeights` every
//! frame, equal to the core's value and to the channel's own keys.

mod common;

use bevy::mesh::morph::MorphWeights;
use bevy::prelude::*;
use common::*;
use std::sync::Arc;
use tromotion_bevy::core::state_machine::StateMachineDefinition;
use tromotion_bevy::StateMachineAsset;

#[test]
fn morph_curves_drive_bevy_morph_weights() {
    let mut app = app();
    let text = r#"(layers: [(name: "base", initial: "Idle", states: [(name: "Idle", motion: Clip((clip: "Idle", loop_mode: Repeat)))])])"#;
    let definition = StateMachineDefinition::from_ron(text, "morph.sm.ron").unwrap();
    let machine =
        app.world_mut().resource_mut::<Assets<StateMachineAsset>>().add(StateMachineAsset::new(Arc::new(definition), "morph.sm.ron"));
    let character = spawn_with_machine(&mut app, "demo/character.glb", machine, Transform::default(), |_| {});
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
        let binding = machine.bind_curve(&tromotion_bevy::core::morph_curve_name("CharacterMesh", "breathe")).unwrap();
        let core = instance.curve_value(machine, 0, &binding).unwrap();
        assert_eq!(weight, core);
        // The channel: a triangle 0 → 1 → 0 over the clip, looping with it.
        let d = machine.clips()[0].duration_seconds();
        let t = instance.layer_status(0).unwrap().normalized_time.fract() as f32 * d;
        let expected = if t <= d / 2.0 { 2.0 * t / d } else { 2.0 - 2.0 * t / d };
        assert!((weight - expected).abs() < 2e-3, "t={t}: weight {weight}, expected {expected}");
        seen.push(weight);
    }
    assert!(seen.iter().cloned().fold(0.0, f32::max) > 0.9, "the weight rises to 1: {seen:?}");
}

//! Float curves read through a state machine (`StateMachine::bind_curve`,
//! `StateMachineInstance::curve_value`): the playing clip's value, blend-space
//! samples weighted like their poses, clips without the curve left out.

use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::*;
use tromotion_core::*;

fn demo_with_curves() -> (Skeleton, Vec<Clip>) {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb");
    let import = import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap();
    let skeleton = import.skeletons[0].skeleton.clone();
    let clips = import
        .clips
        .iter()
        .map(|c| {
            let mut raw = c.clip.to_raw();
            let d = raw.duration_seconds;
            match raw.name.as_str() {
                // Idle: a constant 0.25; Walk: 0 → 1 over the cycle; Run: none.
                "Idle" => raw.curves.push(RawFloatCurve { name: "contact".into(), interpolation: Interpolation::Linear, times: vec![0.0, d], values: vec![0.25, 0.25] }),
                "Walk" => raw.curves.push(RawFloatCurve { name: "contact".into(), interpolation: Interpolation::Linear, times: vec![0.0, d], values: vec![0.0, 1.0] }),
                _ => {}
            }
            raw.build(skeleton.joint_count()).unwrap()
        })
        .collect();
    (skeleton, clips)
}

#[test]
fn curve_values_follow_the_playing_clips() {
    let (skeleton, clips) = demo_with_curves();
    let text = std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.sm.ron")).unwrap();
    let machine = StateMachine::from_ron(&text, "character.sm.ron", &skeleton, &clips).unwrap();
    assert!(machine.bind_curve("no such curve").is_none());
    let contact = machine.bind_curve("contact").expect("two clips have it");
    assert_eq!(contact.clip_count(), 2);
    let speed = machine.variable_id("speed").unwrap();
    let mut instance = StateMachineInstance::new(&machine);
    let mut events = EventBuffer::with_capacity(64);
    // Idle only (speed 0): the constant.
    instance.set_by_id(speed, Value::Float(0.0)).unwrap();
    instance.update(&machine, &skeleton, 0.3, &mut events);
    assert_eq!(instance.curve_value(&machine, 0, &contact), Some(0.25));
    // Halfway between Idle (0) and Walk (1.4): equal weights, both have the curve.
    instance.set_by_id(speed, Value::Float(0.7)).unwrap();
    let mut values = Vec::new();
    for _ in 0..90 {
        events.clear();
        instance.update(&machine, &skeleton, 1.0 / 60.0, &mut events);
        let phase = instance.layer_status(0).unwrap().normalized_time.fract() as f32;
        let v = instance.curve_value(&machine, 0, &contact).unwrap();
        values.push((phase, v));
    }
    // The blended cycle is phase-synchronised: Walk's curve is at the shared ratio.
    let ratios_move = values.windows(2).any(|w| (w[0].1 - w[1].1).abs() > 1e-3);
    assert!(ratios_move, "the walk half of the value moves with the cycle: {values:?}");
    for &(phase, v) in &values {
        // 0.5 · Idle's 0.25 + 0.5 · Walk's value at the shared phase.
        assert!((v - (0.125 + 0.5 * phase)).abs() < 1e-4, "phase {phase}: {v}");
    }
    // Walk and Run (speed 2.45): only Walk has the curve, so its value alone.
    instance.set_by_id(speed, Value::Float(2.45)).unwrap();
    events.clear();
    instance.update(&machine, &skeleton, 1.0 / 60.0, &mut events);
    let v = instance.curve_value(&machine, 0, &contact).unwrap();
    assert!((0.0..=1.0).contains(&v));
    // Run only: no playing clip has the curve.
    instance.set_by_id(speed, Value::Float(3.5)).unwrap();
    events.clear();
    instance.update(&machine, &skeleton, 1.0 / 60.0, &mut events);
    assert_eq!(instance.curve_value(&machine, 0, &contact), None);
    // Another layer or a missing one.
    assert_eq!(instance.curve_value(&machine, 7, &contact), None);
}

/// Curves layer as poses do (morph target weights): the base layer's value,
/// an override layer lerping by weight × its mask at the mesh's joint, an
/// additive layer adding.
#[test]
fn layered_curve_values_blend_like_poses() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb");
    let import = import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap();
    let skeleton = import.skeletons[0].skeleton.clone();
    let constant = |name: &str, v: f32| {
        let mut raw = RawClip::<GlamBackend>::new(name, 1.0);
        raw.curves.push(RawFloatCurve { name: "smile".into(), interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![v, v] });
        raw.build(skeleton.joint_count()).unwrap()
    };
    let clips = vec![constant("Base", 0.2), constant("Face", 1.0), constant("Extra", 0.1)];
    let text = r#"(
        masks: { "Upper": (entries: [(joint: "spine")]) },
        layers: [
            (name: "base", initial: "A", states: [(name: "A", motion: Clip((clip: "Base", loop_mode: Repeat)))]),
            (name: "face", weight: 0.5, mask: "Upper", initial: "B", states: [(name: "B", motion: Clip((clip: "Face", loop_mode: Repeat)))]),
            (name: "add", blend: Additive, initial: "C", states: [(name: "C", motion: Clip((clip: "Extra", loop_mode: Repeat)))]),
        ],
    )"#;
    let machine = StateMachine::from_ron(text, "layers.sm.ron", &skeleton, &clips).unwrap();
    let smile = machine.bind_curve("smile").unwrap();
    let mut instance = StateMachineInstance::new(&machine);
    let mut events = EventBuffer::with_capacity(16);
    instance.update(&machine, &skeleton, 0.1, &mut events);
    let (head, thigh) = (skeleton.joint_index("head").unwrap(), skeleton.joint_index("thigh.L").unwrap());
    let at = |joint| instance.layered_curve_value(&machine, &smile, 0.0, joint);
    // Under the mask: 0.2 + (1 - 0.2) × 0.5 = 0.6, then + 0.1.
    assert!((at(Some(head)) - 0.7).abs() < 1e-6, "{}", at(Some(head)));
    // Outside it the face layer does not count: 0.2 + 0.1.
    assert!((at(Some(thigh)) - 0.3).abs() < 1e-6, "{}", at(Some(thigh)));
    // No joint: masks ignored.
    assert!((at(None) - 0.7).abs() < 1e-6);
}

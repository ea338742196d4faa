//! Definitions survive `to_ron` -> `from_ron` unchanged.

use super::rig;
use tromotion_core::state_machine::*;
use tromotion_core::*;

fn clip_motion(clip: &str, speed: f32, loop_mode: Option<LoopMode>, root_motion: RootMotionMode) -> ClipMotion {
    ClipMotion { clip: clip.into(), speed, speed_variable: None, loop_mode, root_motion, root_joint: None }
}

fn clip(clip: &str, speed: f32, speed_variable: Option<&str>, loop_mode: Option<LoopMode>, root_motion: RootMotionMode) -> Motion {
    Motion::Clip(ClipMotion { clip: clip.into(), speed, speed_variable: speed_variable.map(Into::into), loop_mode, root_motion, root_joint: None })
}

fn state(name: &str, motion: Motion) -> StateDef {
    // The base layer's locomotion and jump share a sync group.
    let sync_group = matches!(name, "Locomotion" | "Jump").then(|| "feet".to_owned());
    StateDef { name: name.into(), motion, sync_group }
}

fn go(from: &str, to: &str, conditions: Vec<Condition>, duration: f32, curve: FadeCurve, offset: f32, interruptible: bool) -> TransitionDef {
    TransitionDef { from: from.into(), to: to.into(), conditions, duration, curve, offset, interruptible, interruption: Interruption::default(), except: Vec::new(), inertialize: false }
}

fn float(var: &str, op: Compare, value: f32, tolerance: f32) -> Condition {
    Condition::Float { var: var.into(), op, value, tolerance }
}
fn int(var: &str, op: Compare, value: i32) -> Condition {
    Condition::Int { var: var.into(), op, value }
}
fn boolean(var: &str, value: bool) -> Condition {
    Condition::Bool { var: var.into(), value }
}
fn mask_entry(joint: &str, subtree: bool, weight: f32) -> MaskEntry {
    MaskEntry { joint: joint.into(), subtree, weight }
}

/// A definition using every feature of the format.
pub fn everything() -> StateMachineDefinition {
    use Compare::*;
    use FadeCurve::*;
    use RootMotionMode::*;
    let variables = [
        ("speed", VariableValue::Float(0.0)),
        ("dir_x", VariableValue::Float(0.0)),
        ("dir_y", VariableValue::Float(-0.5)),
        ("anim_speed", VariableValue::Float(1.0)),
        ("grounded", VariableValue::Bool(true)),
        ("waving", VariableValue::Bool(false)),
        ("stance", VariableValue::Int(-2)),
        ("weapon", VariableValue::Int(3)),
        ("jump", VariableValue::Trigger),
        ("dance", VariableValue::Trigger),
    ];
    let masks = [
        ("UpperBody", vec![mask_entry("spine", true, 1.0), mask_entry("neck", false, 0.5)]),
        ("LeftArm", vec![mask_entry("shoulder.L", true, 0.75), mask_entry("hand.L", false, 0.25), mask_entry("forearm.L", true, 0.0)]),
    ];
    let base = LayerDef {
        name: "base".into(),
        weight: 1.0,
        mask: None,
        blend: LayerBlend::Override,
        initial: "Locomotion".into(),
        states: vec![
            state(
                "Locomotion",
                Motion::BlendSpace1D {
                    variable: "speed".into(),
                    samples: vec![("Idle".into(), 0.0), ("Walk".into(), 1.4), ("Run".into(), 3.5)],
                    speed: 1.25,
                    root_motion: Extract,
                    root_joint: Some("root".into()),
                    nested: Default::default(),
                    speeds: [("Run".to_owned(), 1.1)].into_iter().collect(),
                },
            ),
            state(
                "Strafe",
                Motion::BlendSpace2D {
                    x: "dir_x".into(),
                    y: "dir_y".into(),
                    samples: vec![("Idle".into(), [0.0, 0.0]), ("Walk".into(), [1.0, 0.0]), ("Forward".into(), [0.0, 1.0]), ("Walk".into(), [-1.0, -0.5])],
                    speed: 0.8,
                    root_motion: Off,
                    root_joint: None,
                    // A blend tree: the forward sample blends walk and run by speed.
                    nested: [(
                        "Forward".to_owned(),
                        Motion::BlendSpace1D {
                            variable: "speed".into(),
                            samples: vec![("Walk".into(), 1.4), ("Run".into(), 3.5)],
                            speed: 1.0,
                            root_motion: KeepInPose,
                            root_joint: None,
                            nested: Default::default(),
                            speeds: Default::default(),
                        },
                    )]
                    .into_iter()
                    .collect(),
                    speeds: Default::default(),
                },
            ),
            state("Jump", Motion::Clip(ClipMotion { root_joint: Some("hips".into()), ..clip_motion("Jump", 1.5, Some(LoopMode::Once), Extract) })),
            state("Land", clip("Idle", -1.0, None, None, Off)),
            state("Dance", clip("Wave", 1.0, Some("anim_speed"), Some(LoopMode::PingPong), KeepInPose)),
            state("Pose", Motion::Empty),
        ],
        transitions: vec![
            go("Locomotion", "Strafe", vec![float("dir_x", Gt, 0.1, 1e-4), float("dir_y", Lt, 0.5, 1e-4), boolean("grounded", true)], 0.3, Linear, 0.0, true),
            go("Strafe", "Locomotion", vec![float("dir_x", Le, 0.1, 1e-4), float("speed", Ge, 0.0, 1e-4)], 0.2, Smooth, 0.0, true),
            go("*", "Jump", vec![Condition::Trigger("jump".into()), boolean("grounded", true)], 0.1, Smooth, 0.0, false),
            go("Jump", "Land", vec![Condition::AtEnd], 0.0, Linear, 0.0, true),
            go("Land", "Locomotion", vec![Condition::ExitTime(0.9)], 0.25, Linear, 0.5, true),
            go("Locomotion", "Dance", vec![Condition::Trigger("dance".into()), float("speed", Eq, 0.0, 0.05), int("stance", Eq, 0)], 0.5, Smooth, 0.25, true),
            go("Locomotion", "Dance", vec![int("stance", Gt, 0), int("stance", Lt, 5), int("weapon", Ge, 1), int("weapon", Le, 4)], 0.4, Linear, 1.0, true),
            go("Dance", "Locomotion", vec![float("speed", Ne, 0.0, 1e-4), int("weapon", Ne, 3)], 0.3, Linear, 0.0, true),
            go("Dance", "Pose", vec![Condition::ExitTime(2.5), float("anim_speed", Ne, 1.0, 0.125)], 0.2, Smooth, 0.0, false),
            go("Pose", "Locomotion", vec![], 0.2, Linear, 0.0, true),
        ],
    };
    let upper = LayerDef {
        name: "upper".into(),
        weight: 0.75,
        mask: Some("UpperBody".into()),
        blend: LayerBlend::Override,
        initial: "Rest".into(),
        states: vec![state("Rest", Motion::Empty), state("Wave", clip("Wave", 1.0, None, Some(LoopMode::Repeat), KeepInPose))],
        transitions: vec![
            go("Rest", "Wave", vec![boolean("waving", true)], 0.3, Linear, 0.0, true),
            go("Wave", "Rest", vec![boolean("waving", false)], 0.4, Smooth, 0.0, true),
        ],
    };
    let additive = LayerDef {
        name: "shake".into(),
        weight: 0.5,
        mask: Some("LeftArm".into()),
        blend: LayerBlend::Additive,
        initial: "Still".into(),
        states: vec![state("Still", Motion::Empty), state("Shake", clip("Wave", 2.0, Some("speed"), Some(LoopMode::Repeat), Off))],
        transitions: vec![go("*", "Shake", vec![int("weapon", Eq, 7)], 0.1, Linear, 0.0, true), go("Shake", "Still", vec![int("weapon", Ne, 7)], 0.1, Linear, 0.0, true)],
    };
    let full = LayerDef {
        name: "full".into(),
        weight: 1.0,
        mask: None,
        blend: LayerBlend::Override,
        initial: "Off".into(),
        states: vec![state("Off", Motion::Empty), state("Idle", clip("Idle", 1.0, None, Some(LoopMode::Repeat), KeepInPose))],
        transitions: vec![go("Off", "Idle", vec![boolean("grounded", false)], 0.5, Smooth, 0.0, true), go("Idle", "Off", vec![boolean("grounded", true)], 0.5, Smooth, 0.0, true)],
    };
    StateMachineDefinition {
        variables: variables.into_iter().map(|(name, value)| VariableDef { name: name.into(), value, damping: 0.0 }).collect(),
        masks: masks.into_iter().map(|(name, entries)| (name.to_owned(), RawMask { entries })).collect(),
        layers: vec![base, upper, additive, full],
        sync_markers: SyncMarkersDef { from_events: vec!["footstep".into()], clips: [("Walk".to_owned(), vec![("left_foot_down".to_owned(), 0.25)]), ("Jump".to_owned(), vec![("left_foot_down".to_owned(), 0.0)])].into_iter().collect() },
    }
}

#[test]
fn a_definition_using_every_feature_round_trips_and_compiles() {
    let definition = everything();
    // Every loop mode, root-motion mode, curve, operator and condition kind is there.
    let text = definition.to_ron();
    for needle in [
        "Once", "Repeat", "PingPong", "Off", "KeepInPose", "Extract", "Linear", "Smooth", "Gt", "Lt", "Ge", "Le", "Eq", "Ne", "Float(", "Int(", "Bool(", "Trigger(", "ExitTime(",
        "AtEnd", "Additive", "Override", "BlendSpace1D", "BlendSpace2D", "Empty", "speed_variable", "tolerance", "offset", "interruptible: false", "from: \"*\"",
    ] {
        assert!(text.contains(needle), "'{needle}' not in\n{text}");
    }
    // Options are written bare and defaults are left out, as people write them.
    assert!(!text.contains("Some(") && !text.contains("None"), "{text}");
    assert!(!text.contains("interruptible: true"), "{text}");
    let back = StateMachineDefinition::from_ron(&text, "everything.ron").unwrap_or_else(|e| panic!("{e}\n{text}"));
    assert_eq!(back, definition);
    assert_eq!(back.to_ron(), text, "writing is stable");

    let rig = rig();
    let machine = StateMachine::new(back, &rig.skeleton, &rig.clips).unwrap_or_else(|e| panic!("{e}"));
    // "Land" leaves `loop_mode` out on a play-once clip, on purpose: the one warning.
    assert_eq!(machine.warnings(), [StateMachineWarning::ClipPlaysOnce { layer: "base".into(), state: "Land".into(), clip: "Idle".into() }]);
    assert_eq!(machine.definition(), &definition);
    assert_eq!(machine.layer_count(), 4);
    // Drive it through most of its states; every pose stays finite.
    let (mut instance, mut context) = (StateMachineInstance::new(&machine), StateMachineContext::new(&machine, &rig.skeleton));
    let mut pose = rig.skeleton.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(64);
    let mut visited = std::collections::BTreeSet::new();
    for frame in 0..600 {
        match frame {
            10 => instance.set_float(&machine, "speed", 2.0).unwrap(),
            40 => instance.set_float(&machine, "dir_x", 0.5).unwrap(),
            80 => instance.set_float(&machine, "dir_x", 0.0).unwrap(),
            120 => instance.set_trigger(&machine, "jump").unwrap(),
            130 => instance.set_int(&machine, "weapon", 7).unwrap(),
            200 => instance.set_int(&machine, "weapon", 2).unwrap(),
            260 => instance.set_float(&machine, "speed", 0.0).unwrap(),
            270 => instance.set_int(&machine, "stance", 1).unwrap(),
            300 => instance.set_bool(&machine, "waving", true).unwrap(),
            320 => instance.set_bool(&machine, "grounded", false).unwrap(),
            400 => instance.set_float(&machine, "anim_speed", 2.0).unwrap(),
            _ => {}
        }
        events.clear();
        instance.update(&machine, &rig.skeleton, 1.0 / 60.0, &mut events);
        instance.evaluate(&machine, &rig.skeleton, &mut context, &mut pose).unwrap();
        assert!(pose.iter().all(JointTransform::is_finite), "frame {frame}");
        for layer in 0..machine.layer_count() {
            let status = instance.layer_status(layer).unwrap();
            visited.insert(format!("{}/{}", machine.layer_name(layer).unwrap(), machine.state_name(layer, status.state).unwrap()));
        }
    }
    for s in ["base/Strafe", "base/Jump", "base/Land", "base/Dance", "base/Pose", "upper/Wave", "shake/Shake", "full/Idle"] {
        assert!(visited.contains(s), "{s} never played: {visited:?}");
    }
}

#[test]
fn the_shipped_demo_machine_round_trips() {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let definition = StateMachineDefinition::from_ron(&text, "character.sm.ron").unwrap_or_else(|e| panic!("{e}"));
    let written = definition.to_ron();
    let back = StateMachineDefinition::from_ron(&written, "written.ron").unwrap_or_else(|e| panic!("{e}\n{written}"));
    assert_eq!(back, definition);
    assert_eq!(back.to_ron(), written);
    let rig = rig();
    let machine = StateMachine::new(back, &rig.skeleton, &rig.clips).unwrap_or_else(|e| panic!("{e}"));
    assert!(machine.warnings().is_empty(), "{:?}", machine.warnings());
}

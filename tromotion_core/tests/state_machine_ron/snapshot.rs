//! Saved state: an instance saved mid-cross-fade, serialised, restored and run
//! on plays exactly like the original; restoring into an edited machine keeps
//! what still exists.

use super::{edit, load, rig, BASE};
use tromotion_core::state_machine::*;
use tromotion_core::*;

const DT: f32 = 1.0 / 60.0;

/// Variable changes by frame: `(frame, variable, value)`; `Trigger(_)` fires it.
type Script = [(usize, &'static str, Value)];

/// What one update + evaluate produced.
#[derive(Debug)]
struct Frame {
    events: Vec<FiredEvent>,
    root: RootMotion,
    pose: Vec<JointTransform>,
    status: Vec<LayerStatus>,
}

/// An instance with its context and buffers.
struct Run {
    instance: StateMachineInstance,
    context: StateMachineContext,
    pose: Vec<JointTransform>,
    events: EventBuffer,
}

impl Run {
    fn new(instance: StateMachineInstance, context: StateMachineContext) -> Self {
        Self { instance, context, pose: rig().skeleton.rest_pose().to_vec(), events: EventBuffer::with_capacity(64) }
    }
    fn fresh(machine: &StateMachine) -> Self {
        Self::new(StateMachineInstance::new(machine), StateMachineContext::new(machine, &rig().skeleton))
    }
    fn apply(&mut self, machine: &StateMachine, frame: usize, script: &Script) {
        for &(_, name, value) in script.iter().filter(|s| s.0 == frame) {
            // Variables an edited machine no longer has are skipped.
            let _ = match value {
                Value::Float(x) => self.instance.set_float(machine, name, x),
                Value::Bool(b) => self.instance.set_bool(machine, name, b),
                Value::Int(i) => self.instance.set_int(machine, name, i),
                Value::Trigger(_) => self.instance.set_trigger(machine, name),
            };
        }
    }
    fn update(&mut self, machine: &StateMachine, frame: usize, script: &Script) -> RootMotion {
        self.apply(machine, frame, script);
        self.events.clear();
        self.instance.update(machine, &rig().skeleton, DT, &mut self.events)
    }
    fn evaluate(&mut self, machine: &StateMachine, root: RootMotion) -> Frame {
        self.instance.evaluate(machine, &rig().skeleton, &mut self.context, &mut self.pose).unwrap();
        assert_eq!(self.events.dropped(), 0);
        Frame {
            events: self.events.events().to_vec(),
            root,
            pose: self.pose.clone(),
            status: (0..machine.layer_count()).map(|l| self.instance.layer_status(l).unwrap()).collect(),
        }
    }
    fn step(&mut self, machine: &StateMachine, frame: usize, script: &Script) -> Frame {
        let root = self.update(machine, frame, script);
        self.evaluate(machine, root)
    }
    fn snapshot(&self, machine: &StateMachine) -> Snapshot {
        self.instance.snapshot(machine, Some(&self.context))
    }
}

fn assert_same(expected: &Frame, actual: &Frame, what: &str, frame: usize) {
    let at = format!("{what}, frame {frame}");
    assert_eq!(actual.events, expected.events, "{at}: events");
    assert_eq!(actual.status, expected.status, "{at}: layer status");
    let (a, e) = (actual.root, expected.root);
    assert!(a.translation.abs_diff_eq(e.translation, 1e-6) && a.rotation.abs_diff_eq(e.rotation, 1e-6), "{at}: root motion {a:?} != {e:?}");
    for (j, (a, e)) in actual.pose.iter().zip(&expected.pose).enumerate() {
        let same = a.translation.abs_diff_eq(e.translation, 1e-6) && a.rotation.abs_diff_eq(e.rotation, 1e-6) && a.scale.abs_diff_eq(e.scale, 1e-6);
        assert!(same, "{at}: joint {j} ({}) {a:?} != {e:?}", rig().skeleton.joint_names()[j]);
    }
}

use Value::{Bool, Float, Int, Trigger};

/// After the save (frame 40 onwards): speed changes, waving toggles (some
/// of them interrupting fades) and a second jump once the first has landed.
const LATER: &Script = &[
    (45, "speed", Float(3.0)),
    (50, "waving", Bool(false)),
    (56, "waving", Bool(true)),
    (60, "waving", Bool(false)),
    (110, "jump", Trigger(true)),
    (112, "speed", Float(0.5)),
    (115, "waving", Bool(true)),
    (125, "speed", Float(0.0)),
    (130, "waving", Bool(false)),
];

fn script(before: &Script) -> Vec<(usize, &'static str, Value)> {
    before.iter().chain(LATER).copied().collect()
}

/// Plays `script` on the base machine up to frame `save` and saves — after
/// that frame's evaluate, or between its update and evaluate; then restores
/// the snapshot (in memory, through JSON and through RON) into fresh
/// instances and checks the next 100 frames match the original's.
fn save_restore_and_compare(machine: &StateMachine, script: &Script, save: usize, before_evaluate: bool, check: impl Fn(&[LayerStatus])) -> Snapshot {
    let mut original = Run::fresh(machine);
    let mut snapshot = None;
    for frame in 0..=save {
        let root = original.update(machine, frame, script);
        if frame == save && before_evaluate {
            snapshot = Some(original.snapshot(machine));
        }
        let f = original.evaluate(machine, root);
        if frame == save && !before_evaluate {
            snapshot = Some(original.snapshot(machine));
        }
        if frame == save {
            check(&f.status);
        }
    }
    let snapshot = snapshot.unwrap();
    let json = serde_json::to_string(&snapshot).unwrap();
    let ron_text = ron::to_string(&snapshot).unwrap();
    let copies: [(&str, Snapshot); 3] =
        [("in memory", snapshot.clone()), ("json", serde_json::from_str(&json).unwrap()), ("ron", ron::from_str(&ron_text).unwrap_or_else(|e| panic!("{e}\n{ron_text}")))];
    let mut restored: Vec<(&str, Run)> = copies
        .iter()
        .map(|(what, s)| {
            let mut context = StateMachineContext::new(machine, &rig().skeleton);
            let instance = StateMachineInstance::restore(machine, s, Some(&mut context)).unwrap();
            assert_eq!(instance.values(), original.instance.values(), "{what}: variables");
            (*what, Run::new(instance, context))
        })
        .collect();
    for frame in save + 1..=save + 100 {
        let expected = original.step(machine, frame, script);
        for (what, run) in &mut restored {
            assert_same(&expected, &run.step(machine, frame, script), what, frame);
        }
    }
    snapshot
}

fn fading(status: &LayerStatus) -> bool {
    matches!(status.transition, Some((_, p)) if p > 0.0 && p < 1.0)
}

#[test]
fn a_live_cross_fade_is_saved_and_restored() {
    let machine = load(BASE).unwrap();
    // Waving from frame 20 (a 0.3 s fade) and a jump at 30 (0.15 s): at 34
    // both layers are mid-fade with their source states still playing.
    let before: &Script = &[(0, "speed", Float(1.4)), (5, "stance", Int(2)), (5, "tired", Float(0.7)), (20, "waving", Bool(true)), (30, "jump", Trigger(true))];
    let snapshot = save_restore_and_compare(&machine, &script(before), 34, false, |status| {
        for s in status {
            assert!(fading(s) && s.source_state.is_some(), "{s:?}");
        }
    });
    assert!(snapshot.layers.iter().all(|l| l.source.is_some() && l.fade.is_some() && l.frozen_pose.is_none()));
}

#[test]
fn an_interrupted_cross_fade_is_saved_with_its_held_pose() {
    let machine = load(BASE).unwrap();
    // Waving starts at 20 and stops at 26: Wave->Rest interrupts Rest->Wave,
    // blending from the held pose until frame 50.
    let before: &Script = &[(0, "speed", Float(1.4)), (20, "waving", Bool(true)), (26, "waving", Bool(false)), (30, "jump", Trigger(true))];
    let snapshot = save_restore_and_compare(&machine, &script(before), 34, false, |status| {
        assert!(fading(&status[0]) && status[0].source_state.is_some(), "{:?}", status[0]);
        assert!(fading(&status[1]) && status[1].source_state.is_none(), "{:?}", status[1]);
    });
    assert!(snapshot.layers[1].frozen_pose.is_some() && snapshot.layers[1].source.is_none());
    // Saved in the frame of the interruption, before the pose it holds was captured.
    save_restore_and_compare(&machine, &script(before), 26, true, |status| assert!(status[1].transition.is_some() && status[1].source_state.is_none()));
    // Without a context there is no held pose: the layer plays its current state.
    let restored = StateMachineInstance::restore(&machine, &snapshot, None).unwrap();
    let status = restored.layer_status(1).unwrap();
    assert_eq!((machine.state_name(1, status.state), status.transition), (Some("Rest"), None));
    assert!(restored.layer_status(0).unwrap().source_state.is_some(), "the base layer's live fade is kept");
}

#[test]
fn a_fade_interrupted_right_after_restoring_blends_from_the_saved_pose() {
    let machine = load(BASE).unwrap();
    // Saved at 24 mid Rest->Wave; the first update after restoring interrupts it.
    let before: &Script = &[(0, "speed", Float(1.4)), (20, "waving", Bool(true)), (25, "waving", Bool(false))];
    save_restore_and_compare(&machine, &script(before), 24, false, |status| assert!(fading(&status[1]) && status[1].source_state.is_some()));
}

#[test]
fn every_kind_of_layer_is_saved_mid_fade() {
    let machine = StateMachine::new(super::roundtrip::everything(), &rig().skeleton, &rig().clips).unwrap();
    // At 15: base fading to Dance by its second Locomotion->Dance transition,
    // the override, additive and unmasked layers fading in.
    let before: &Script = &[(5, "grounded", Bool(false)), (8, "waving", Bool(true)), (10, "stance", Int(1)), (12, "weapon", Int(7))];
    save_restore_and_compare(&machine, &script(before), 15, false, |status| {
        assert!(status.iter().all(|s| fading(s) && s.source_state.is_some()), "{status:?}");
        assert_eq!(status[0].transition.unwrap().0, 6, "the second of two transitions with one label");
    });
}

#[test]
fn an_instance_saved_before_its_first_update_still_enters_its_initial_states() {
    let machine = load(BASE).unwrap();
    let fresh = Run::fresh(&machine);
    let snapshot: Snapshot = serde_json::from_str(&serde_json::to_string(&fresh.snapshot(&machine)).unwrap()).unwrap();
    let mut context = StateMachineContext::new(&machine, &rig().skeleton);
    let mut restored = Run::new(StateMachineInstance::restore(&machine, &snapshot, Some(&mut context)).unwrap(), context);
    let mut original = fresh;
    let script = script(&[(0, "speed", Float(1.4)), (20, "waving", Bool(true))]);
    for frame in 0..100 {
        let expected = original.step(&machine, frame, &script);
        if frame == 0 {
            assert!(expected.events.iter().any(|e| matches!(&e.kind, EventKind::StateEntered(s) if &**s == "Rest")), "{:?}", expected.events);
        }
        assert_same(&expected, &restored.step(&machine, frame, &script), "saved before the first update", frame);
    }
}

fn saved_mid_fade(machine: &StateMachine) -> (Snapshot, Run) {
    let before: &Script = &[(0, "speed", Float(1.4)), (5, "stance", Int(2)), (5, "tired", Float(0.7)), (20, "waving", Bool(true)), (30, "jump", Trigger(true))];
    let mut run = Run::fresh(machine);
    for frame in 0..=34 {
        run.step(machine, frame, before);
    }
    (run.snapshot(machine), run)
}

#[test]
fn restoring_into_an_edited_machine_keeps_what_still_exists() {
    let machine = load(BASE).unwrap();
    let (snapshot, original) = saved_mid_fade(&machine);
    // "Wave" renamed, "tired" removed, "stance" now a Bool, "lean" new.
    let mut text = BASE.replace(r#""Wave", motion"#, r#""Waving", motion"#).replace(r#"to: "Wave""#, r#"to: "Waving""#).replace(r#"from: "Wave""#, r#"from: "Waving""#);
    text = edit(&text, "        (name: \"tired\", value: Float(0.0)),\n", "");
    text = edit(&text, r#"(name: "stance", value: Int(0)),"#, r#"(name: "stance", value: Bool(true)), (name: "lean", value: Float(0.25)),"#);
    let edited = load(&text).unwrap_or_else(|e| panic!("{e}"));
    let mut context = StateMachineContext::new(&edited, &rig().skeleton);
    let restored = StateMachineInstance::restore(&edited, &snapshot, Some(&mut context)).unwrap();
    assert_eq!(restored.get(&edited, "speed"), Some(Float(1.4)));
    assert_eq!(restored.get(&edited, "waving"), Some(Bool(true)));
    assert_eq!(restored.get(&edited, "jump"), Some(Trigger(false)), "consumed by the jump");
    assert_eq!(restored.get(&edited, "stance"), Some(Bool(true)), "changed type: the default");
    assert_eq!(restored.get(&edited, "lean"), Some(Float(0.25)), "new: the default");
    assert_eq!(restored.get(&edited, "tired"), None);
    // The base layer is unchanged: it carries on mid-fade.
    assert_eq!(restored.layer_status(0), original.instance.layer_status(0));
    // The upper layer's state is gone: it starts over in its initial state.
    let status = restored.layer_status(1).unwrap();
    assert_eq!((edited.state_name(1, status.state), status.transition, status.source_state, status.normalized_time), (Some("Rest"), None, None, 0.0));
    let mut run = Run::new(restored, context);
    let first = run.step(&edited, 35, &[]);
    assert_eq!(edited.state_name(1, first.status[1].state), Some("Waving"), "waving is still true");
    let later = script(&[]);
    for frame in 36..136 {
        let f = run.step(&edited, frame, &later);
        assert!(f.pose.iter().all(JointTransform::is_finite), "frame {frame}");
    }
}

#[test]
fn restoring_when_states_layers_or_transitions_changed_falls_back_without_panicking() {
    let machine = load(BASE).unwrap();
    let (snapshot, original) = saved_mid_fade(&machine);
    let saved_base = original.instance.layer_status(0).unwrap();
    // The fade's source state renamed: the fade is dropped, the current state kept.
    let text = BASE.replace(r#""Locomotion""#, r#""Move""#);
    let edited = load(&text).unwrap_or_else(|e| panic!("{e}"));
    let restored = StateMachineInstance::restore(&edited, &snapshot, Some(&mut StateMachineContext::new(&edited, &rig().skeleton))).unwrap();
    let status = restored.layer_status(0).unwrap();
    assert_eq!((edited.state_name(0, status.state), status.transition, status.normalized_time), (Some("Jump"), None, saved_base.normalized_time));
    // The current state renamed, a layer renamed, layers reordered, one added.
    let renamed_state = BASE.replace(r#"(name: "Jump""#, r#"(name: "Leap""#).replace(r#"to: "Jump""#, r#"to: "Leap""#).replace(r#"from: "Jump""#, r#"from: "Leap""#);
    for (layer, text) in [(0, renamed_state), (1, BASE.replace(r#"name: "upper""#, r#"name: "arms""#))] {
        let edited = load(&text).unwrap_or_else(|e| panic!("{e}"));
        let restored = StateMachineInstance::restore(&edited, &snapshot, None).unwrap();
        let status = restored.layer_status(layer).unwrap();
        assert_eq!((status.state, status.transition, status.normalized_time), (0, None, 0.0), "layer {layer}");
    }
    let mut definition = machine.definition().clone();
    definition.layers.swap(0, 1);
    definition.layers.push(StateMachineDefinition::from_ron(BASE, "base").unwrap().layers.remove(0));
    definition.layers[2].name = "extra".into();
    let reordered = StateMachine::new(definition, &rig().skeleton, &rig().clips).unwrap();
    let mut context = StateMachineContext::new(&reordered, &rig().skeleton);
    let restored = StateMachineInstance::restore(&reordered, &snapshot, Some(&mut context)).unwrap();
    assert_eq!(restored.layer_status(1), original.instance.layer_status(0), "matched by name");
    assert_eq!(restored.layer_status(2).unwrap().state, 0);
    // A snapshot of another machine entirely: everything falls back.
    let other = StateMachine::new(super::roundtrip::everything(), &rig().skeleton, &rig().clips).unwrap();
    let mut context = StateMachineContext::new(&other, &rig().skeleton);
    let mut run = Run::new(StateMachineInstance::restore(&other, &snapshot, Some(&mut context)).unwrap(), context);
    assert_eq!(run.instance.get(&other, "speed"), Some(Float(1.4)), "a variable both have");
    for frame in 0..100 {
        assert!(run.step(&other, frame, &script(&[])).pose.iter().all(JointTransform::is_finite));
    }
}

#[test]
fn snapshots_with_invalid_numbers_are_refused_with_the_value_named() {
    let machine = load(BASE).unwrap();
    let (snapshot, _) = saved_mid_fade(&machine);
    assert!(snapshot.layers[0].fade.is_some(), "saved mid-fade");
    let refused = |edit: &dyn Fn(&mut Snapshot), expect: &str| {
        let mut bad = snapshot.clone();
        edit(&mut bad);
        let mut context = StateMachineContext::new(&machine, &rig().skeleton);
        let err = StateMachineInstance::restore(&machine, &bad, Some(&mut context)).err().unwrap_or_else(|| panic!("{expect}: accepted"));
        let message = err.to_string();
        assert!(message.contains(expect), "{message}");
        assert!(message.contains("take a new snapshot"), "{message}");
    };
    refused(&|s| s.layers[0].current.ratio = f64::NAN, "blend-space ratio is NaN");
    refused(&|s| s.layers[0].current.normalized = f64::INFINITY, "normalized time is inf");
    refused(&|s| s.layers[0].fade.as_mut().unwrap().elapsed = f32::NAN, "fade elapsed is NaN");
    refused(&|s| s.layers[0].fade.as_mut().unwrap().duration = 0.0, "fade duration is 0");
    refused(&|s| s.variables.iter_mut().find(|(n, _)| n == "speed").unwrap().1 = Float(f32::NAN), "variable 'speed'");
    refused(
        &|s| {
            let mut pose = rig().skeleton.rest_pose().to_vec();
            pose[3].translation.x = f32::NAN;
            s.layers[0].last_pose = Some((pose, 1.0));
        },
        "last pose is NaN",
    );
    // The valid snapshot still restores.
    assert!(StateMachineInstance::restore(&machine, &snapshot, None).is_ok());
}

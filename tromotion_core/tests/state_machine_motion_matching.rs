//! `MotionMatching(...)` as a state-machine motion: the demo character's
//! locomotion by motion matching in a machine that also has a clip state
//! (a jump on a trigger) and an upper-body wave layer. The base layer plays
//! what the engine-free controller plays on the same input; the wave moves
//! the arms on top; the jump cross-fades in and back; bad definitions are
//! typed errors naming what is valid.

mod support;

use std::sync::Arc;
use tromotion_core::events::EventBuffer;
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::motion_matching::*;
use tromotion_core::state_machine::*;
use tromotion_core::*;

const MACHINE: &str = r#"(
    variables: [
        (name: "vx", value: Float(0.0)),
        (name: "vz", value: Float(0.0)),
        (name: "jump", value: Trigger),
        (name: "waving", value: Bool(false)),
    ],
    masks: { "UpperBody": (entries: [(joint: "spine")]) },
    layers: [
        (
            name: "base",
            initial: "Locomotion",
            states: [
                (name: "Locomotion", motion: MotionMatching((database: "locomotion", velocity_x: "vx", velocity_z: "vz"))),
                (name: "Jump", motion: Clip((clip: "Jump", loop_mode: Once))),
            ],
            transitions: [
                (from: "Locomotion", to: "Jump", conditions: [Trigger("jump")], duration: 0.2),
                (from: "Jump", to: "Locomotion", conditions: [AtEnd], duration: 0.25),
            ],
        ),
        (
            name: "upper",
            mask: "UpperBody",
            blend: Override,
            initial: "Rest",
            states: [
                (name: "Rest", motion: Empty),
                (name: "Wave", motion: Clip((clip: "Wave", loop_mode: Repeat))),
            ],
            transitions: [
                (from: "Rest", to: "Wave", conditions: [Bool(var: "waving", value: true)], duration: 0.3),
                (from: "Wave", to: "Rest", conditions: [Bool(var: "waving", value: false)], duration: 0.3),
            ],
        ),
    ],
)"#;

struct Demo {
    skeleton: Skeleton,
    clips: Vec<Clip>,
    looped: Vec<Clip>,
    database: Arc<MotionDatabase>,
}

fn demo() -> Demo {
    let import = import_file::<GlamBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let skeleton = import.skeletons[0].skeleton.clone();
    let clips: Vec<Clip> = import.clips.iter().map(|c| c.clip.clone()).collect();
    let (looped, database) = support::demo_locomotion(&skeleton, &clips);
    let database = Arc::new(database);
    Demo { skeleton, clips, looped, database }
}

fn machine(demo: &Demo) -> StateMachine {
    StateMachine::from_ron_with_databases(MACHINE, "mm.sm.ron", &demo.skeleton, &demo.clips, &[("locomotion", demo.database.clone())]).unwrap()
}

/// The demo machine playing on one character: instance, scratch, the pose.
struct Played {
    machine: StateMachine,
    instance: StateMachineInstance,
    context: StateMachineContext,
    events: EventBuffer,
    pose: Vec<JointTransform>,
}

impl Played {
    fn new(demo: &Demo) -> Self {
        let machine = machine(demo);
        let (instance, context) = (StateMachineInstance::new(&machine), StateMachineContext::new(&machine, &demo.skeleton));
        Self { machine, instance, context, events: EventBuffer::default(), pose: demo.skeleton.rest_pose().to_vec() }
    }
    /// One update and evaluate; the root motion.
    fn step(&mut self, skeleton: &Skeleton, dt: f32) -> tromotion_core::root_motion::RootMotion {
        self.events.clear();
        let motion = self.instance.update(&self.machine, skeleton, dt, &mut self.events);
        self.instance.evaluate(&self.machine, skeleton, &mut self.context, &mut self.pose).unwrap();
        motion
    }
}

#[test]
fn the_base_layer_plays_what_the_controller_plays_and_the_wave_goes_on_top() {
    let demo = demo();
    let mut played = Played::new(&demo);
    // The controller, in the world, with the same settings: its character
    // frame is the machine's (the input rotated by the character's yaw).
    let mut controller =
        MotionMatchingController::new(&demo.skeleton, &demo.database, &demo.looped, MatcherSettings::default(), TrajectorySettings::default(), [0.0, 0.0], 0.0)
            .unwrap();
    let mut expected = demo.skeleton.rest_pose().to_vec();
    let (mut position, mut yaw) = ([0.0f32; 2], 0.0f32);
    let dt = 1.0 / 60.0;
    let mut worst = 0.0f32;
    let mut waved = 0.0f32;
    for frame in 0..480 {
        let speed = if frame < 60 {
            0.0
        } else if frame < 240 {
            1.4
        } else {
            3.5
        };
        // The same world input, in the character's frame for the machine.
        let world = [0.0f32, speed];
        let (s, c) = yaw.sin_cos();
        let local = [world[0] * c - world[1] * s, world[0] * s + world[1] * c];
        let Played { machine, instance, .. } = &mut played;
        instance.set_float(machine, "vx", local[0]).unwrap();
        instance.set_float(machine, "vz", local[1]).unwrap();
        instance.set_bool(machine, "waving", (300..420).contains(&frame)).unwrap();
        let motion = played.step(&demo.skeleton, dt);
        let pose = &played.pose;
        let [dx, _, dz] = motion.translation.to_array();
        position = [position[0] + dx * c + dz * s, position[1] - dx * s + dz * c];
        yaw += motion.yaw_radians();
        let input = LocomotionInput { velocity_xz: world, yaw_radians: 0.0 };
        controller.update(&demo.skeleton, &demo.database, &demo.looped, input, dt, &mut expected).unwrap();
        if (300..420).contains(&frame) {
            for (a, b) in pose.iter().zip(&expected) {
                waved = waved.max(a.rotation.dot(b.rotation).abs().min(1.0).acos() * 2.0);
            }
        } else if frame < 300 {
            // Only the base layer weighs: the machine's pose is the controller's.
            for (a, b) in pose.iter().zip(&expected) {
                worst = worst.max((a.translation - b.translation).length()).max((1.0 - a.rotation.dot(b.rotation).abs()).max(0.0));
            }
        }
    }
    assert!(worst < 1e-3, "machine vs controller pose differ by {worst}");
    // What tools read: the state's database, frame and counters.
    let Played { machine, instance, .. } = &played;
    let status = instance.motion_matching(machine, 0).expect("the base layer plays motion matching");
    assert_eq!(status.database.frame_count(), demo.database.frame_count());
    assert_eq!(status.stats.frames, 480);
    assert!(status.stats.switches >= 2 && status.stats.searches > 40, "{:?}", status.stats);
    assert_eq!(status.desired.len(), 3);
    assert!(instance.motion_matching(machine, 1).is_none());
    let gap = ((position[0] - controller.character_xz[0]).powi(2) + (position[1] - controller.character_xz[1]).powi(2)).sqrt();
    assert!(gap < 0.02, "machine root {position:?} vs controller {:?}", controller.character_xz);
    assert!(position[1] > 6.0, "the machine's root motion walked and ran forward: {position:?}");
    assert!(waved > 0.05, "the wave layer turned the arms on top of motion matching ({waved} rad)");
}

#[test]
fn a_clip_state_fades_in_and_back_to_motion_matching() {
    let demo = demo();
    let mut played = Played::new(&demo);
    played.instance.set_float(&played.machine, "vz", 1.4).unwrap();
    let mut states = Vec::new();
    let mut previous: Option<Vec<JointTransform>> = None;
    let mut largest = 0.0f32;
    for frame in 0..240 {
        if frame == 60 {
            played.instance.set_trigger(&played.machine, "jump").unwrap();
        }
        played.step(&demo.skeleton, 1.0 / 60.0);
        let pose = &played.pose;
        assert!(pose.iter().all(|p| p.is_finite()));
        if let Some(p) = &previous {
            for (a, b) in pose.iter().zip(p).skip(2) {
                largest = largest.max((a.translation - b.translation).length());
            }
        }
        previous = Some(pose.clone());
        states.push(played.machine.state_name(0, played.instance.layer_status(0).unwrap().state).unwrap().to_owned());
    }
    assert_eq!(states[30], "Locomotion");
    assert_eq!(states[90], "Jump");
    assert_eq!(states[230], "Locomotion", "{states:?}");
    // No faster than the jump itself moves (its take-off lifts the hips ~8 cm a frame).
    let jump = demo.clips.iter().find(|c| c.name() == "Jump").unwrap();
    let mut context = SamplingContext::for_clip(jump);
    let mut own = 0.0f32;
    let mut last: Option<Vec<JointTransform>> = None;
    for k in 0..=72 {
        let mut p = demo.skeleton.rest_pose().to_vec();
        SamplingJob { skeleton: &demo.skeleton, clip: jump, time_seconds: k as f32 / 60.0, loop_mode: LoopMode::Once, context: &mut context, output: &mut p }
            .run()
            .unwrap();
        if let Some(l) = &last {
            own = own.max(p.iter().zip(l).skip(2).map(|(a, b)| (a.translation - b.translation).length()).fold(0.0, f32::max));
        }
        last = Some(p);
    }
    assert!(largest <= own + 0.01, "a joint's local translation jumped {largest} in a frame; the jump clip's own largest step is {own}");
}

#[test]
fn bad_definitions_are_typed_errors() {
    let demo = demo();
    // No database given: the valid names (none) and where.
    let e = StateMachine::from_ron(MACHINE, "mm.sm.ron", &demo.skeleton, &demo.clips).unwrap_err().to_string();
    assert!(e.contains("motion database 'locomotion'") && e.contains("Locomotion"), "{e}");
    let other = [("other", demo.database.clone())];
    let e = StateMachine::from_ron_with_databases(MACHINE, "mm.sm.ron", &demo.skeleton, &demo.clips, &other).unwrap_err().to_string();
    assert!(e.contains("other"), "{e}");
    // A velocity variable of the wrong type.
    let text = MACHINE.replace(r#"(name: "vx", value: Float(0.0))"#, r#"(name: "vx", value: Bool(false))"#);
    let e = StateMachine::from_ron_with_databases(&text, "mm.sm.ron", &demo.skeleton, &demo.clips, &[("locomotion", demo.database.clone())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("'vx'") && e.contains("Bool"), "{e}");
    // A database clip the machine's clips do not have.
    let few: Vec<Clip> = demo.clips.iter().filter(|c| c.name() != "Run").cloned().collect();
    let e =
        StateMachine::from_ron_with_databases(MACHINE, "mm.sm.ron", &demo.skeleton, &few, &[("locomotion", demo.database.clone())]).unwrap_err().to_string();
    assert!(e.contains("'Run'"), "{e}");
    // On an additive layer.
    let text = MACHINE.replace("blend: Override", "blend: Additive").replace(
        r#"(name: "Wave", motion: Clip((clip: "Wave", loop_mode: Repeat)))"#,
        r#"(name: "Wave", motion: MotionMatching((database: "locomotion", velocity_x: "vx", velocity_z: "vz")))"#,
    );
    let e = StateMachine::from_ron_with_databases(&text, "mm.sm.ron", &demo.skeleton, &demo.clips, &[("locomotion", demo.database.clone())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("additive"), "{e}");
    // Bad settings, with the rule.
    let text = MACHINE.replace(r#"velocity_z: "vz")"#, r#"velocity_z: "vz", matcher: (search_interval_seconds: -1.0))"#);
    let e = StateMachine::from_ron_with_databases(&text, "mm.sm.ron", &demo.skeleton, &demo.clips, &[("locomotion", demo.database.clone())])
        .unwrap_err()
        .to_string();
    assert!(e.contains("search_interval_seconds"), "{e}");
}

#[test]
fn the_definition_round_trips_through_ron() {
    let definition = StateMachineDefinition::from_ron(MACHINE, "mm.sm.ron").unwrap();
    let again = StateMachineDefinition::from_ron(&definition.to_ron(), "again.sm.ron").unwrap();
    assert_eq!(definition, again);
    let Motion::MotionMatching(m) = &definition.layers[0].states[0].motion else { panic!("not a motion-matching state") };
    assert_eq!((m.database.as_str(), m.velocity_x.as_str(), m.velocity_z.as_str()), ("locomotion", "vx", "vz"));
    assert_eq!(m.matcher, MatcherSettings::default());
}

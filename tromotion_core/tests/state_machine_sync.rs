//! Sync groups and sync markers: cross-fades between states of one group
//! keep their clips at the same marker phase although the clips have
//! different lengths, timing and numbers of steps; play-once leaders; clip
//! events as markers; blend spaces; validation.
//!
//! The rig's joint 0 moves to `(0, t, 0)` at clip time `t` in every clip, so
//! the evaluated pose shows the blended clip times too.

mod support;

use tromotion_core::glam::Vec3;
use tromotion_core::state_machine::*;
use tromotion_core::*;

const DT: f32 = 1.0 / 60.0;

fn clip(name: &str, duration: f32, events: &[(&str, f32)]) -> Clip {
    let mut raw = RawClip::new(name, duration);
    raw.translations.push(RawTrack {
        joint: 0,
        interpolation: Interpolation::Linear,
        times: vec![0.0, duration],
        values: vec![Vec3::ZERO, Vec3::new(0.0, duration, 0.0)],
    });
    raw.events = events.iter().map(|&(n, t)| ClipEvent::new(n, t)).collect();
    raw.build(2).unwrap()
}

fn rig() -> (Skeleton, Vec<Clip>) {
    // Walk: two steps in 1 s, unevenly timed. Run: four steps in 0.8 s.
    // Jump: lands on the left foot at 0.5 s of 0.7. Trot carries its
    // markers as clip events.
    let clips = vec![
        clip("Walk", 1.0, &[]),
        clip("Run", 0.8, &[]),
        clip("Jump", 0.7, &[]),
        clip("Trot", 0.6, &[("left_foot_down", 0.05), ("right_foot_down", 0.35), ("unrelated", 0.2)]),
        clip("Idle", 2.0, &[]),
    ];
    (support::chain(2), clips)
}

const MARKERS: &str = r#"sync_markers: (
    from_events: ["left_foot_down", "right_foot_down"],
    clips: {
        "Walk": [("left_foot_down", 0.1), ("right_foot_down", 0.6)],
        "Run": [("left_foot_down", 0.0), ("right_foot_down", 0.2), ("left_foot_down", 0.4), ("right_foot_down", 0.6)],
        "Jump": [("left_foot_down", 0.5)],
    },
)"#;

fn machine(group: &str, transitions: &str, extra_states: &str) -> StateMachine {
    let (skeleton, clips) = rig();
    let text = format!(
        r#"(
        variables: [(name: "run", value: Bool(false)), (name: "jump", value: Trigger), (name: "speed", value: Float(0.0))],
        {MARKERS},
        layers: [(name: "base", initial: "Walk", states: [
            (name: "Walk", motion: Clip((clip: "Walk", loop_mode: Repeat)){group}),
            (name: "Run", motion: Clip((clip: "Run", loop_mode: Repeat)){group}),
            (name: "Jump", motion: Clip((clip: "Jump", loop_mode: Once)){group}),
            (name: "Trot", motion: Clip((clip: "Trot", loop_mode: Repeat)){group}),
            {extra_states}
        ], transitions: [{transitions}])],
    )"#
    );
    StateMachine::from_ron(&text, "sync.sm.ron", &skeleton, &clips).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

struct Run {
    skeleton: Skeleton,
    m: StateMachine,
    i: StateMachineInstance,
    ev: EventBuffer,
}

impl Run {
    fn new(m: StateMachine) -> Self {
        Self { skeleton: rig().0, i: StateMachineInstance::new(&m), m, ev: EventBuffer::with_capacity(64) }
    }
    fn step(&mut self) {
        self.ev.clear();
        self.i.update(&self.m, &self.skeleton, DT, &mut self.ev);
    }
    fn steps(&mut self, n: usize) {
        for _ in 0..n {
            self.step();
        }
    }
    fn state(&self) -> &str {
        self.m.state_name(0, self.i.layer_status(0).unwrap().state).unwrap()
    }
    fn phases(&self) -> (Option<SyncPhase<'_>>, Option<SyncPhase<'_>>) {
        self.i.sync_phases(&self.m, 0)
    }
}

/// Same marker phase: the same markers around, the same fraction between.
fn assert_in_step(a: &SyncPhase, b: &SyncPhase, what: &str) {
    assert_eq!((a.previous, a.next), (b.previous, b.next), "{what}: {a:?} vs {b:?}");
    assert!((a.fraction - b.fraction).abs() < 1e-4, "{what}: {a:?} vs {b:?}");
}

const WALK_TO_RUN: &str = r#"(from: "Walk", to: "Run", conditions: [Bool(var: "run", value: true)], duration: 0.4)"#;

#[test]
fn a_cross_fade_in_a_sync_group_keeps_the_feet_in_step() {
    let mut r = Run::new(machine(r#", sync_group: "feet""#, WALK_TO_RUN, ""));
    // Walk to 0.35 s: halfway from the left foot (0.1) to the right (0.6).
    r.steps(21);
    let walk = r.phases().0.unwrap();
    assert_eq!((walk.previous, walk.next), ("left_foot_down", Some("right_foot_down")));
    r.i.set_bool(&r.m, "run", true).unwrap();
    r.step();
    assert_eq!(r.state(), "Run");
    let (run, walk) = r.phases();
    let (run, walk) = (run.unwrap(), walk.unwrap());
    assert_in_step(&run, &walk, "at the switch");
    // Every frame of the fade, although Walk plays 1.25× slower per step.
    let mut frames = 0;
    while r.i.layer_status(0).unwrap().source_state.is_some() {
        let (run, walk) = r.phases();
        assert_in_step(&run.unwrap(), &walk.unwrap(), &format!("frame {frames} of the fade"));
        r.step();
        frames += 1;
    }
    assert_eq!(frames, 23, "the 0.4 s fade");
    // The same machine without the group: Run starts at its start, out of step.
    let mut r = Run::new(machine("", WALK_TO_RUN, ""));
    r.steps(21);
    r.i.set_bool(&r.m, "run", true).unwrap();
    r.step();
    let (run, walk) = r.phases();
    let (run, walk) = (run.unwrap(), walk.unwrap());
    assert!((run.previous, run.fraction) != (walk.previous, walk.fraction) || (run.fraction - walk.fraction).abs() > 0.1, "{run:?} {walk:?}");
}

#[test]
fn the_follower_takes_the_nearest_matching_step_and_clip_events_are_markers() {
    // Walk → Trot (markers from its clip events, the unrelated one ignored).
    let t = r#"(from: "Walk", to: "Trot", conditions: [Bool(var: "run", value: true)], duration: 0.3)"#;
    let mut r = Run::new(machine(r#", sync_group: "feet""#, t, ""));
    let trot = r.m.clips().iter().position(|c| c.name() == "Trot").unwrap();
    assert_eq!(r.m.sync_markers(trot).collect::<Vec<_>>(), [("left_foot_down", 0.05), ("right_foot_down", 0.35)]);
    r.steps(45); // Walk at 0.75 s: after the right foot (0.6), towards the left (1.1).
    r.i.set_bool(&r.m, "run", true).unwrap();
    r.step();
    let (trot, walk) = r.phases();
    let (trot, walk) = (trot.unwrap(), walk.unwrap());
    assert_eq!((walk.previous, walk.next), ("right_foot_down", Some("left_foot_down")));
    assert_in_step(&trot, &walk, "Walk -> Trot");
    for _ in 0..17 {
        r.step();
        if let (Some(a), Some(b)) = r.phases() {
            assert_in_step(&a, &b, "during the fade");
        }
    }
}

#[test]
fn a_play_once_leader_places_the_destination_by_seconds_since_its_last_marker() {
    // Walk → Jump: the jump is never moved (it plays from its start).
    let t = r#"(from: "Walk", to: "Jump", conditions: [Trigger("jump")], duration: 0.1),
               (from: "Jump", to: "Walk", conditions: [AtEnd], duration: 0.2)"#;
    let mut r = Run::new(machine(r#", sync_group: "feet""#, t, ""));
    r.steps(21);
    r.i.set_trigger(&r.m, "jump").unwrap();
    r.step();
    assert_eq!(r.state(), "Jump");
    assert_eq!(r.phases().0, None, "the jump is before its first marker: it started at its start");
    // To the jump's end (0.7 s): 0.2 s after landing on the left foot.
    while r.state() == "Jump" {
        r.step();
    }
    let walk = r.phases().0.unwrap();
    assert_eq!((walk.previous, walk.next), ("left_foot_down", Some("right_foot_down")));
    // Walk's left foot is at 0.1 s: Walk starts 0.2 s after it, at 0.3 s
    // (within a frame), and plays on freely while the finished jump fades.
    assert!((walk.since_seconds - 0.2).abs() < 1.5 * DT, "{walk:?}");
    let before = walk.since_seconds;
    r.step();
    let after = r.phases().0.unwrap().since_seconds;
    assert!((after - before - DT).abs() < 1e-5, "{before} -> {after}");
}

#[test]
fn a_blend_space_syncs_through_its_dominant_sample() {
    let space = r#"(name: "Move", motion: BlendSpace1D(variable: "speed", samples: [("Walk", 1.0), ("Run", 3.0)]), sync_group: "feet"),"#;
    let t = r#"(from: "Walk", to: "Move", conditions: [Bool(var: "run", value: true)], duration: 0.25)"#;
    let mut r = Run::new(machine(r#", sync_group: "feet""#, t, space));
    r.i.set_float(&r.m, "speed", 2.8).unwrap(); // Run dominates.
    r.steps(30);
    r.i.set_bool(&r.m, "run", true).unwrap();
    r.step();
    assert_eq!(r.state(), "Move");
    let (space, walk) = r.phases();
    assert_in_step(&space.unwrap(), &walk.unwrap(), "Walk -> blend space");
}

#[test]
fn sync_markers_are_validated_and_unsyncable_states_warned() {
    let (skeleton, clips) = rig();
    let base = |markers: &str, state: &str| {
        format!(
            r#"(sync_markers: ({markers}), layers: [(name: "base", initial: "W", states: [(name: "W", motion: Clip((clip: "Walk", loop_mode: Repeat)), sync_group: "g"), {state}])])"#
        )
    };
    let err = StateMachine::from_ron(&base(r#"clips: {"Wlak": [("l", 0.1)]}"#, ""), "x.ron", &skeleton, &clips).err().unwrap().to_string();
    assert!(err.contains("Wlak") && err.contains("Walk") && err.contains("Run"), "{err}");
    let err = StateMachine::from_ron(&base(r#"clips: {"Walk": [("l", 1.5)]}"#, ""), "x.ron", &skeleton, &clips).err().unwrap().to_string();
    assert!(err.contains("marker time") && err.contains("1.5"), "{err}");
    let err = StateMachine::from_ron(&base(r#"clips: {"Walk": [("l", NaN)]}"#, ""), "x.ron", &skeleton, &clips).err().unwrap().to_string();
    assert!(err.contains("marker time"), "{err}");
    // States that cannot sync are named, with the reason.
    let m = StateMachine::from_ron(&base("", r#"(name: "E", motion: Empty, sync_group: "g")"#), "x.ron", &skeleton, &clips).unwrap();
    let warnings: Vec<String> = m.warnings().iter().map(|w| w.to_string()).collect();
    assert!(warnings.iter().any(|w| w.contains("'W'") && w.contains("no sync markers")), "{warnings:?}");
    assert!(warnings.iter().any(|w| w.contains("'E'") && w.contains("Empty")), "{warnings:?}");
    let m = StateMachine::from_ron(&base(r#"clips: {"Walk": [("l", 0.1)]}"#, ""), "x.ron", &skeleton, &clips).unwrap();
    assert!(m.warnings().iter().all(|w| !w.to_string().contains("sync group")), "{:?}", m.warnings());
}

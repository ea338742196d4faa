//! Sub-state machines: entering at the initial state, transitions inside,
//! leaving with `../`, parent transitions that apply in every inner state
//! (before the inner ones) or, with `AtExit`, in the exit states only,
//! `"*"` inside a sub-machine, two levels of nesting, events and the errors.

mod support;

use tromotion_core::glam::Vec3;
use tromotion_core::state_machine::*;
use tromotion_core::*;

const DT: f32 = 1.0 / 16.0;

fn clip(name: &str, duration: f32) -> Clip {
    let mut raw = RawClip::new(name, duration);
    raw.translations.push(RawTrack {
        joint: 0,
        interpolation: Interpolation::Linear,
        times: vec![0.0, duration],
        values: vec![Vec3::ZERO, Vec3::new(1.0, 0.0, 0.0)],
    });
    raw.build(2).unwrap()
}

fn rig() -> (Skeleton, Vec<Clip>) {
    (support::chain(2), vec![clip("A", 1.0), clip("B", 0.5), clip("C", 2.0)])
}

/// Idle; Combat = { Draw → Swing → Sheathe (exit) }; Hit; Dead.
const COMBAT: &str = r#"(
    variables: [(name: "fight", value: Bool(false)), (name: "swing", value: Trigger), (name: "hit", value: Trigger), (name: "dead", value: Bool(false)), (name: "flee", value: Trigger)],
    layers: [(name: "base", initial: "Idle", states: [
        (name: "Idle", motion: Clip((clip: "A", loop_mode: Repeat))),
        (name: "Combat", motion: StateMachine((
            initial: "Draw",
            states: [
                (name: "Draw", motion: Clip((clip: "B", loop_mode: Once))),
                (name: "Ready", motion: Clip((clip: "A", loop_mode: Repeat))),
                (name: "Swing", motion: Clip((clip: "B", loop_mode: Once))),
                (name: "Sheathe", motion: Clip((clip: "B", loop_mode: Once))),
            ],
            transitions: [
                (from: "Draw", to: "Ready", conditions: [AtEnd], duration: 0.0),
                (from: "Ready", to: "Swing", conditions: [Trigger("swing")], duration: 0.0),
                (from: "Swing", to: "Ready", conditions: [AtEnd], duration: 0.0),
                (from: "Ready", to: "Sheathe", conditions: [Bool(var: "fight", value: false)], duration: 0.0),
                (from: "*", to: "../Idle", conditions: [Trigger("flee")], duration: 0.0),
                // Never wins: the parent's Combat -> Hit comes first.
                (from: "Ready", to: "Swing", conditions: [Trigger("hit")], duration: 0.0),
            ],
            exits: ["Sheathe"],
        ))),
        (name: "Hit", motion: Clip((clip: "B", loop_mode: Once))),
        (name: "Dead", motion: Clip((clip: "C", loop_mode: Once))),
    ], transitions: [
        (from: "Idle", to: "Combat", conditions: [Bool(var: "fight", value: true)], duration: 0.0),
        (from: "Combat", to: "Idle", conditions: [AtExit, AtEnd], duration: 0.0),
        (from: "Combat", to: "Hit", conditions: [Trigger("hit")], duration: 0.0),
        (from: "Hit", to: "Combat", conditions: [AtEnd], duration: 0.0),
        (from: "*", to: "Dead", conditions: [Bool(var: "dead", value: true)], duration: 0.0, except: ["Combat"]),
    ])],
)"#;

struct Run {
    skeleton: Skeleton,
    m: StateMachine,
    i: StateMachineInstance,
    ev: EventBuffer,
    log: Vec<String>,
}

impl Run {
    fn new(text: &str) -> Self {
        let (skeleton, clips) = rig();
        let m = StateMachine::from_ron(text, "nested.sm.ron", &skeleton, &clips).unwrap_or_else(|e| panic!("{e}"));
        Self { skeleton, i: StateMachineInstance::new(&m), m, ev: EventBuffer::with_capacity(64), log: Vec::new() }
    }
    fn step(&mut self) {
        self.ev.clear();
        self.i.update(&self.m, &self.skeleton, DT, &mut self.ev);
        for e in self.ev.events() {
            match &e.kind {
                EventKind::TransitionStarted(t) => self.log.push(format!("started:{t}")),
                EventKind::StateEntered(s) => self.log.push(format!("entered:{s}")),
                _ => {}
            }
        }
    }
    fn steps(&mut self, n: usize) {
        for _ in 0..n {
            self.step();
        }
    }
    fn state(&self) -> &str {
        self.m.state_name(0, self.i.layer_status(0).unwrap().state).unwrap()
    }
    fn set(&mut self, name: &str, value: bool) {
        self.i.set_bool(&self.m, name, value).unwrap();
    }
    fn trigger(&mut self, name: &str) {
        self.i.set_trigger(&self.m, name).unwrap();
    }
}

#[test]
fn a_sub_machine_is_entered_at_its_initial_state_and_plays_its_own_transitions() {
    let mut r = Run::new(COMBAT);
    r.step();
    r.set("fight", true);
    r.step();
    assert_eq!(r.state(), "Combat/Draw");
    r.steps(8); // Draw (0.5 s) ends.
    assert_eq!(r.state(), "Combat/Ready");
    r.trigger("swing");
    r.step();
    assert_eq!(r.state(), "Combat/Swing");
    r.steps(9);
    assert_eq!(r.state(), "Combat/Ready");
    // Events name the flattened states and the transitions as written.
    let log = r.log.join(" ");
    assert!(log.contains("started:Idle->Combat entered:Combat/Draw"), "{log}");
    assert!(log.contains("started:Combat/Draw->Ready entered:Combat/Ready"), "{log}");
    assert!(log.contains("started:Combat/Ready->Swing entered:Combat/Swing"), "{log}");
}

#[test]
fn parent_transitions_apply_in_every_inner_state_first_and_at_exit_only_in_exits() {
    let mut r = Run::new(COMBAT);
    r.set("fight", true);
    r.steps(10);
    assert_eq!(r.state(), "Combat/Ready");
    // `hit` is tested by both the parent (Combat -> Hit) and the inner
    // Ready -> Swing: the parent's comes first.
    r.trigger("hit");
    r.step();
    assert_eq!(r.state(), "Hit");
    r.steps(9);
    assert_eq!(r.state(), "Combat/Draw", "back into the sub-machine at its initial state");
    // Combat -> Idle needs AtExit: Draw's end is not an exit.
    r.set("fight", false);
    r.steps(8);
    assert_eq!(r.state(), "Combat/Sheathe", "Draw -> Ready -> Sheathe");
    r.steps(9);
    assert_eq!(r.state(), "Idle", "left from the exit state when it ended");
}

#[test]
fn inner_any_state_transitions_leave_with_dot_dot_and_outer_except_covers_the_sub_machine() {
    let mut r = Run::new(COMBAT);
    r.set("fight", true);
    r.steps(3);
    assert_eq!(r.state(), "Combat/Draw");
    // `*` outside excludes Combat (all its states).
    r.set("dead", true);
    r.step();
    assert!(r.state().starts_with("Combat/"), "{}", r.state());
    // The inner `*` leaves through ../Idle from any inner state.
    r.set("fight", false);
    r.set("dead", false);
    r.trigger("flee");
    r.step();
    assert_eq!(r.state(), "Idle");
    r.set("dead", true);
    r.step();
    assert_eq!(r.state(), "Dead");
}

#[test]
fn sub_machines_nest_and_can_be_the_layers_initial_state() {
    let text = r#"(variables: [(name: "go", value: Bool(false))], layers: [(name: "base", initial: "Outer", states: [
        (name: "Outer", motion: StateMachine((initial: "Inner", states: [
            (name: "Inner", motion: StateMachine((initial: "X", states: [
                (name: "X", motion: Clip((clip: "A", loop_mode: Repeat))),
                (name: "Y", motion: Clip((clip: "C", loop_mode: Repeat))),
            ], transitions: [(from: "X", to: "Y", conditions: [Bool(var: "go", value: true)]), (from: "Y", to: "../../Out", conditions: [ExitTime(0.5)])]))),
        ], transitions: []))),
        (name: "Out", motion: Clip((clip: "B", loop_mode: Repeat))),
    ])])"#;
    let mut r = Run::new(text);
    r.step();
    assert_eq!(r.state(), "Outer/Inner/X");
    r.set("go", true);
    r.step();
    assert_eq!(r.state(), "Outer/Inner/Y");
    r.steps(20);
    assert_eq!(r.state(), "Out");
    // The definition stays nested; RON round-trips it.
    let ron = r.m.definition().to_ron();
    assert!(ron.contains("StateMachine("), "{ron}");
    assert_eq!(&StateMachineDefinition::from_ron(&ron, "again.ron").unwrap(), r.m.definition());
}

#[test]
fn malformed_sub_machines_are_typed_errors_that_say_what_to_do() {
    let (skeleton, clips) = rig();
    let machine = |sub: &str, parent_transitions: &str| {
        format!(
            r#"(variables: [(name: "b", value: Bool(false))], layers: [(name: "base", initial: "I", states: [
            (name: "I", motion: Clip((clip: "A", loop_mode: Repeat))),
            (name: "S", motion: StateMachine(({sub}))),
        ], transitions: [{parent_transitions}])])"#
        )
    };
    let err = |text: String| StateMachine::from_ron(&text, "bad.sm.ron", &skeleton, &clips).err().map(|e| e.to_string()).unwrap_or_default();
    let one = r#"states: [(name: "P", motion: Clip((clip: "A")))]"#;
    let e = err(machine(&format!(r#"initial: "Q", {one}"#), ""));
    assert!(e.contains("unknown state 'Q'") && e.contains("valid states: P"), "{e}");
    let e = err(machine(&format!(r#"initial: "P", {one}, exits: ["Z"]"#), ""));
    assert!(e.contains("exits") && e.contains("unknown state 'Z'"), "{e}");
    let e = err(machine(r#"initial: "P", states: []"#, ""));
    assert!(e.contains("at least one state"), "{e}");
    let e = err(machine(&format!(r#"initial: "P", {one}"#), r#"(from: "S", to: "I", conditions: [AtExit])"#));
    assert!(e.contains("without exits"), "{e}");
    let e = err(machine(&format!(r#"initial: "P", {one}"#), r#"(from: "I", to: "S", conditions: [AtExit])"#));
    assert!(e.contains("AtExit needs a transition from a sub-machine state"), "{e}");
    let e = err(machine(&format!(r#"initial: "P", {one}"#), r#"(from: "*", to: "S", conditions: [AtExit])"#));
    assert!(e.contains("not from \"*\""), "{e}");
    let e = err(machine(&format!(r#"initial: "P", {one}"#), r#"(from: "I", to: "../S")"#));
    assert!(e.contains("not inside one"), "{e}");
    let e = err(machine(&format!(r#"initial: "P", {one}, transitions: [(from: "P", to: "Nowhere")]"#), ""));
    assert!(e.contains("sub-machine 'S'") && e.contains("unknown state 'Nowhere'") && e.contains("../State"), "{e}");
    let e = err(machine(r#"initial: "a/b", states: [(name: "a/b", motion: Empty)]"#, ""));
    assert!(e.contains("cannot contain '/'"), "{e}");
    // Nine levels deep.
    let mut sub = r#"(name: "L", motion: Empty)"#.to_owned();
    for _ in 0..9 {
        sub = format!(r#"(name: "N", motion: StateMachine((initial: "{}", states: [{sub}])))"#, if sub.contains("\"N\"") { "N" } else { "L" });
    }
    let text = format!(r#"(layers: [(name: "base", initial: "N", states: [{sub}])])"#);
    let e = err(text);
    assert!(e.contains("at most 8 deep"), "{e}");
    // AtExit outside a sub-machine, in a flat layer.
    let flat = r#"(layers: [(name: "base", initial: "I", states: [(name: "I", motion: Empty)], transitions: [(from: "I", to: "I", conditions: [AtExit])])])"#;
    assert!(err(flat.to_owned()).contains("AtExit needs"));
}

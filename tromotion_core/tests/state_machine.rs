//! Behaviour of the animation state machine on a synthetic rig: the variable
//! API, conditions, transition timing, cross-fades and their curves,
//! any-state transitions, triggers, priority, interruption, exit time,
//! offsets, events and root motion. Layers, masks, rapid toggling and a
//! random stress run are in `state_machine_layers.rs`.
//!
//! The rig has two joints. Every clip moves joint 0 to `(x, t, 0)` with its
//! own `x` (A 0, B 10, C 20), so the evaluated `x` shows a cross-fade's weight
//! and `y` the blended clip times, and rotates joint 1 about Z. The time step
//! is 1/16 s (exact in binary), so updates land exactly on clip ends.

mod support;

use support::assert_poses_near;
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::state_machine::*;
use tromotion_core::*;

const DT: f32 = 1.0 / 16.0;
const TOL: f32 = 1e-5;

struct Rig {
    skeleton: Skeleton,
    clips: Vec<Clip>,
}

fn ramp(name: &str, duration: f32, x: f32, angle: f32, rate: f32, events: &[(&str, f32)]) -> Clip {
    let mut raw = RawClip::new(name, duration);
    let times = vec![0.0, duration];
    let (t0, t1) = (Vec3::new(x, 0.0, 0.0), Vec3::new(x, duration, 0.0));
    raw.translations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: times.clone(), values: vec![t0, t1] });
    let (q0, q1) = (Quat::from_rotation_z(angle), Quat::from_rotation_z(angle + rate * duration));
    raw.rotations.push(RawTrack { joint: 1, interpolation: Interpolation::Linear, times, values: vec![q0, q1] });
    raw.events = events.iter().map(|&(n, t)| ClipEvent::new(n, t)).collect();
    raw.build(2).unwrap()
}

fn rig() -> Rig {
    // "Move": the root walks 2 units along +X per second (for root motion).
    let mut walk = RawClip::new("Move", 1.0);
    walk.translations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![Vec3::ZERO, Vec3::new(2.0, 0.0, 0.0)] });
    let clips = vec![
        ramp("A", 1.0, 0.0, 0.0, 0.5, &[("a_mid", 0.5)]),
        ramp("B", 2.0, 10.0, 1.0, 0.25, &[("b_mid", 1.0)]),
        ramp("C", 1.0, 20.0, -1.0, -0.5, &[]),
        walk.build(2).unwrap(),
    ];
    Rig { skeleton: support::chain(2), clips }
}

/// The states every test machine has (unused ones only cause warnings).
const STATES: &str = r#"
    (name: "A", motion: Clip((clip: "A", loop_mode: Once))),
    (name: "B", motion: Clip((clip: "B", loop_mode: Repeat))),
    (name: "C", motion: Clip((clip: "C", loop_mode: Repeat))),
    (name: "LA", motion: Clip((clip: "A", loop_mode: Repeat))),
    (name: "Hit", motion: Clip((clip: "C", loop_mode: Once))),
    (name: "M", motion: Clip((clip: "Move", loop_mode: Repeat, root_motion: Extract))),
"#;
const LA: usize = 3;

fn machine(rig: &Rig, variables: &str, initial: &str, transitions: &str) -> StateMachine {
    let text = format!(r#"(variables: [{variables}], layers: [(name: "base", initial: "{initial}", states: [{STATES}], transitions: [{transitions}])])"#);
    StateMachine::from_ron(&text, "test.ron", &rig.skeleton, &rig.clips).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// One machine instance driven in 1/16 s updates, evaluated after each.
struct Run<'r> {
    rig: &'r Rig,
    m: StateMachine,
    i: StateMachineInstance,
    ctx: StateMachineContext,
    pose: Vec<JointTransform>,
    ev: EventBuffer,
}

fn run<'r>(rig: &'r Rig, variables: &str, initial: &str, transitions: &str) -> Run<'r> {
    let m = machine(rig, variables, initial, transitions);
    Run { rig, i: StateMachineInstance::new(&m), ctx: StateMachineContext::new(&m, &rig.skeleton), pose: rig.skeleton.rest_pose().to_vec(), ev: EventBuffer::with_capacity(64), m }
}

impl Run<'_> {
    fn step_by(&mut self, dt: f32) -> RootMotion {
        self.ev.clear();
        let motion = self.i.update(&self.m, &self.rig.skeleton, dt, &mut self.ev);
        self.i.evaluate(&self.m, &self.rig.skeleton, &mut self.ctx, &mut self.pose).unwrap();
        motion
    }
    fn step(&mut self) -> RootMotion {
        self.step_by(DT)
    }
    fn steps(&mut self, n: usize) {
        for _ in 0..n {
            self.step();
        }
    }
    fn status(&self) -> LayerStatus {
        self.i.layer_status(0).unwrap()
    }
    fn state(&self) -> &str {
        self.m.state_name(0, self.status().state).unwrap()
    }
    fn get(&self, name: &str) -> Value {
        self.i.get(&self.m, name).unwrap()
    }
    fn set_bool(&mut self, name: &str, value: bool) {
        self.i.set_bool(&self.m, name, value).unwrap();
    }
    fn trigger(&mut self, name: &str) {
        self.i.set_trigger(&self.m, name).unwrap();
    }
    /// The last update's events: `entered:S`, `exited:S`, `started:A->B`,
    /// `finished:A->B`, `clip:name`, or the built-in's name (`started`, …).
    fn events(&self) -> Vec<String> {
        self.ev
            .events()
            .iter()
            .map(|e| match &e.kind {
                EventKind::StateEntered(s) => format!("entered:{s}"),
                EventKind::StateExited(s) => format!("exited:{s}"),
                EventKind::TransitionStarted(s) => format!("started:{s}"),
                EventKind::TransitionFinished(s) => format!("finished:{s}"),
                EventKind::TransitionInterrupted(s) => format!("interrupted:{s}"),
                EventKind::Clip(s) => format!("clip:{s}"),
                other => other.name().to_owned(),
            })
            .collect()
    }
    /// Only the state and transition events.
    fn sm_events(&self) -> Vec<String> {
        self.events().into_iter().filter(|e| e.contains(':') && !e.starts_with("clip:")).collect()
    }
    fn transitions_started(&self) -> usize {
        self.sm_events().iter().filter(|e| e.starts_with("started:")).count()
    }
}

fn sample(rig: &Rig, clip: &str, t: f32) -> Vec<JointTransform> {
    let clip = rig.clips.iter().find(|c| c.name() == clip).unwrap();
    support::sample_fresh(&rig.skeleton, clip, t, LoopMode::Repeat)
}

/// The reference cross-fade: `a` at weight `1 - w` blended with `b` at `w`.
fn fade(rig: &Rig, a: &[JointTransform], b: &[JointTransform], w: f32) -> Vec<JointTransform> {
    let mut out = rig.skeleton.rest_pose().to_vec();
    let layers = [BlendLayer::new(a, 1.0 - w), BlendLayer::new(b, w)];
    BlendingJob { skeleton: &rig.skeleton, layers: &layers, overrides: &[], additives: &[], threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
    out
}

// ---- invalid inputs ----------------------------------------------------------

#[test]
fn variable_api_rejects_unknown_names_wrong_types_non_finite_values_and_bad_ids() {
    let rig = rig();
    let vars = r#"(name: "speed", value: Float(0.0)), (name: "grounded", value: Bool(true)), (name: "weapon", value: Int(2)), (name: "hit", value: Trigger)"#;
    let m = machine(&rig, vars, "A", "");
    let mut i = StateMachineInstance::new(&m);
    let names = ["speed", "grounded", "weapon", "hit"];

    let err = i.set_float(&m, "sped", 1.0).unwrap_err();
    assert_eq!(err, VariableError::Unknown { name: "sped".into(), valid: names.map(String::from).to_vec() });
    let message = err.to_string();
    assert!(message.contains("'sped'") && names.iter().all(|n| message.contains(n)), "{message}");
    assert!(matches!(i.set_trigger(&m, "jump"), Err(VariableError::Unknown { .. })));
    assert_eq!(i.get(&m, "sped"), None);
    assert_eq!(m.variable_id("sped"), None);

    assert_eq!(i.set_float(&m, "grounded", 1.0), Err(VariableError::WrongType { name: "grounded".into(), actual: "Bool", expected: "Float" }));
    assert!(matches!(i.set_bool(&m, "speed", true), Err(VariableError::WrongType { actual: "Float", expected: "Bool", .. })));
    assert!(matches!(i.set_int(&m, "hit", 1), Err(VariableError::WrongType { actual: "Trigger", expected: "Int", .. })));
    assert!(matches!(i.set_trigger(&m, "weapon"), Err(VariableError::WrongType { actual: "Int", expected: "Trigger", .. })));

    for bad in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert!(matches!(i.set_float(&m, "speed", bad), Err(VariableError::NotFinite { .. })), "{bad}");
    }
    let speed = m.variable_id("speed").unwrap();
    assert!(matches!(i.set_by_id(speed, Value::Float(f32::NAN)), Err(VariableError::NotFinite { .. })));
    assert!(matches!(i.set_by_id(speed, Value::Bool(true)), Err(VariableError::WrongType { actual: "Float", expected: "Bool", .. })));
    // An id from another machine with more variables.
    let bigger = machine(&rig, &format!(r#"{vars}, (name: "extra", value: Int(0))"#), "A", "");
    let extra = bigger.variable_id("extra").unwrap();
    assert_eq!(i.set_by_id(extra, Value::Int(1)), Err(VariableError::BadId(4)));
    assert_eq!(i.get_by_id(extra), None);
    // Failed calls changed nothing; valid ones work.
    assert_eq!(i.values(), &[Value::Float(0.0), Value::Bool(true), Value::Int(2), Value::Trigger(false)]);
    i.set_by_id(speed, Value::Float(2.5)).unwrap();
    i.set_trigger(&m, "hit").unwrap();
    assert_eq!(i.get(&m, "speed"), Some(Value::Float(2.5)));
    assert_eq!(i.get(&m, "hit"), Some(Value::Trigger(true)));
    i.reset_trigger(&m, "hit").unwrap();
    assert_eq!(i.get(&m, "hit"), Some(Value::Trigger(false)));
}

#[test]
fn update_ignores_bad_time_steps_and_evaluate_rejects_mismatched_buffers() {
    let rig = rig();
    let mut r = run(&rig, "", "LA", "");
    for dt in [f32::NAN, f32::INFINITY, -1.0] {
        r.step_by(dt);
        assert_eq!(r.status().normalized_time, 0.0, "dt {dt} must not advance");
    }
    assert!(r.pose.iter().all(JointTransform::is_finite));
    let mut short = vec![JointTransform::identity(); 1];
    assert!(r.i.evaluate(&r.m, &rig.skeleton, &mut r.ctx, &mut short).is_err());
    let other = support::chain(3);
    let mut long = other.rest_pose().to_vec();
    assert!(r.i.evaluate(&r.m, &other, &mut r.ctx, &mut long).is_err());
    let two_layers = r#"(layers: [(name: "a", initial: "S", states: [(name: "S", motion: Empty)]), (name: "b", initial: "S", states: [(name: "S", motion: Empty)])])"#;
    let two = StateMachine::from_ron(two_layers, "test.ron", &rig.skeleton, &rig.clips).unwrap();
    let mut wrong_context = StateMachineContext::new(&two, &rig.skeleton);
    assert!(r.i.evaluate(&r.m, &rig.skeleton, &mut wrong_context, &mut r.pose).is_err());
}

// ---- conditions ----------------------------------------------------------------

#[test]
fn at_end_fires_exactly_when_a_play_once_clip_ends() {
    let rig = rig();
    let mut r = run(&rig, "", "A", r#"(from: "A", to: "B", conditions: [AtEnd], duration: 0.25)"#);
    for n in 1..=16 {
        r.step();
        assert_eq!(r.state(), "A", "update {n}: the 1 s clip is at {} s", n as f32 * DT);
    }
    assert!(r.events().contains(&"ended".to_owned()), "the 16th update reaches 1.0 s");
    r.step(); // starts at 1.0 s: AtEnd holds now
    assert_eq!(r.sm_events()[..2], ["started:A->B", "entered:B"]);
    assert_eq!(r.status().transition, Some((0, 0.25)));

    // On a looping clip AtEnd means "completed a loop", and the compiler warns.
    let mut r = run(&rig, "", "LA", r#"(from: "LA", to: "B", conditions: [AtEnd], duration: 0)"#);
    assert!(r.m.warnings().contains(&StateMachineWarning::AtEndOnLoopingState { layer: "base".into(), state: "LA".into() }));
    r.steps(16);
    assert_eq!(r.state(), "LA");
    r.step();
    assert_eq!(r.state(), "B");
}

fn fires(r: &mut Run, set: impl Fn(&mut Run)) -> bool {
    r.i = StateMachineInstance::new(&r.m);
    set(r);
    r.step();
    r.state() == "B"
}

#[test]
fn float_conditions_below_at_and_above_the_threshold() {
    use Compare::*;
    let rig = rig();
    let values = [0.5, 1.0, 1.5, 1.00005, 0.99995, 1.001];
    let table = [
        (Gt, [false, false, true, true, false, true]),
        (Lt, [true, false, false, false, true, false]),
        (Ge, [false, true, true, true, false, true]),
        (Le, [true, true, false, false, true, false]),
        // Eq / Ne within the default tolerance 1e-4: 1.00005 == 1, 1.001 != 1.
        (Eq, [false, true, false, true, true, false]),
        (Ne, [true, false, true, false, false, true]),
    ];
    for (op, expected) in table {
        let t = format!(r#"(from: "LA", to: "B", conditions: [Float(var: "x", op: {op:?}, value: 1.0)], duration: 0)"#);
        let mut r = run(&rig, r#"(name: "x", value: Float(0.0))"#, "LA", &t);
        for (x, want) in values.into_iter().zip(expected) {
            assert_eq!(fires(&mut r, |r| r.i.set_float(&r.m, "x", x).unwrap()), want, "x = {x} {op:?} 1.0");
        }
    }
    let t = r#"(from: "LA", to: "B", conditions: [Float(var: "x", op: Eq, value: 1.0, tolerance: 0.01)], duration: 0)"#;
    let mut r = run(&rig, r#"(name: "x", value: Float(0.0))"#, "LA", t);
    assert!(fires(&mut r, |r| r.i.set_float(&r.m, "x", 1.001).unwrap()), "custom tolerance");
    assert!(!fires(&mut r, |r| r.i.set_float(&r.m, "x", 1.02).unwrap()));
}

#[test]
fn int_and_bool_conditions() {
    use Compare::*;
    let rig = rig();
    let table = [
        (Gt, [false, false, true]),
        (Lt, [true, false, false]),
        (Ge, [false, true, true]),
        (Le, [true, true, false]),
        (Eq, [false, true, false]),
        (Ne, [true, false, true]),
    ];
    for (op, expected) in table {
        let t = format!(r#"(from: "LA", to: "B", conditions: [Int(var: "n", op: {op:?}, value: 2)], duration: 0)"#);
        let mut r = run(&rig, r#"(name: "n", value: Int(-7))"#, "LA", &t);
        for (n, want) in [1, 2, 3].into_iter().zip(expected) {
            assert_eq!(fires(&mut r, |r| r.i.set_int(&r.m, "n", n).unwrap()), want, "{n} {op:?} 2");
        }
    }
    // Bool, and conditions AND-ed.
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true), Int(var: "n", op: Eq, value: 3)], duration: 0)"#;
    let mut r = run(&rig, r#"(name: "b", value: Bool(false)), (name: "n", value: Int(0))"#, "LA", t);
    assert!(!fires(&mut r, |_| ()));
    assert!(!fires(&mut r, |r| r.set_bool("b", true)));
    assert!(!fires(&mut r, |r| r.i.set_int(&r.m, "n", 3).unwrap()));
    assert!(fires(&mut r, |r| {
        r.set_bool("b", true);
        r.i.set_int(&r.m, "n", 3).unwrap();
    }));
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: false)], duration: 0)"#;
    let mut r = run(&rig, r#"(name: "b", value: Bool(false))"#, "LA", t);
    assert!(fires(&mut r, |_| ()), "Bool(false) holds for the default false");
    assert!(!fires(&mut r, |r| r.set_bool("b", true)));
}

// ---- cross-fades ---------------------------------------------------------------

#[test]
fn both_states_advance_during_a_cross_fade_and_the_pose_is_their_weighted_blend() {
    let rig = rig();
    let mut r = run(&rig, r#"(name: "go", value: Trigger)"#, "LA", r#"(from: "LA", to: "B", conditions: [Trigger("go")], duration: 0.5)"#);
    r.steps(4); // A at 0.25 s
    r.trigger("go");
    r.steps(4); // half-way: A at 0.5 s, B at 0.25 s
    let s = r.status();
    assert_eq!((r.state(), s.source_state, s.transition, s.normalized_time), ("B", Some(LA), Some((0, 0.5)), 0.125));
    assert_poses_near(&r.pose, &fade(&rig, &sample(&rig, "A", 0.5), &sample(&rig, "B", 0.25), 0.5), TOL, "mid-fade");
    assert!((r.pose[0].translation.x - 5.0).abs() < TOL);
    // y blends the clip times: 0.5·0.5 + 0.5·0.25; a source frozen at 0.25 s would give 0.25.
    assert!((r.pose[0].translation.y - 0.375).abs() < TOL, "{:?}", r.pose[0]);
    r.steps(4);
    let s = r.status();
    assert_eq!((s.transition, s.source_state), (None, None));
    assert_poses_near(&r.pose, &sample(&rig, "B", 0.5), TOL, "after the fade");
}

#[test]
fn linear_and_smooth_fade_weights_at_a_quarter_half_and_three_quarters() {
    let rig = rig();
    for (curve, weights) in [("Linear", [0.25, 0.5, 0.75]), ("Smooth", [0.15625, 0.5, 0.84375])] {
        let t = format!(r#"(from: "LA", to: "B", conditions: [Trigger("go")], duration: 1.0, curve: {curve})"#);
        let mut r = run(&rig, r#"(name: "go", value: Trigger)"#, "LA", &t);
        r.trigger("go");
        for (quarter, w) in weights.into_iter().enumerate() {
            r.steps(4);
            let k = 4 * (quarter + 1);
            let t = k as f32 * DT;
            assert_eq!(r.status().transition, Some((0, t)), "{curve}: progress is linear in time");
            assert!((r.pose[0].translation.x / 10.0 - w).abs() < TOL, "{curve} at {t}: weight {}", r.pose[0].translation.x / 10.0);
            assert_poses_near(&r.pose, &fade(&rig, &sample(&rig, "A", t), &sample(&rig, "B", t), w), TOL, curve);
        }
    }
}

// ---- any state, triggers, priority -------------------------------------------

#[test]
fn a_triggered_any_state_transition_fires_from_every_state_but_its_destination() {
    let rig = rig();
    let t = r#"(from: "*", to: "Hit", conditions: [Trigger("hit")], duration: 0.25), (from: "Hit", to: "LA", conditions: [AtEnd], duration: 0)"#;
    for from in ["A", "B", "C", "LA", "M"] {
        let mut r = run(&rig, r#"(name: "hit", value: Trigger)"#, from, t);
        r.steps(3);
        r.trigger("hit");
        r.step();
        assert_eq!(r.sm_events()[..], ["started:*->Hit", "entered:Hit"], "from {from}");
        assert_eq!((r.state(), r.m.state_name(0, r.status().source_state.unwrap()).unwrap()), ("Hit", from));
        assert_eq!(r.get("hit"), Value::Trigger(false));
        // In Hit (fading in, then playing) another hit cannot restart it: the trigger waits.
        r.trigger("hit");
        for _ in 0..10 {
            r.step();
            assert_eq!(r.transitions_started(), 0, "from {from}");
        }
        assert_eq!(r.status().normalized_time, 11.0 * DT as f64, "Hit kept playing");
        assert_eq!(r.get("hit"), Value::Trigger(true));
        // Hit ends and returns to LA, where the waiting trigger fires at once.
        r.steps(6);
        assert_eq!((r.state(), r.sm_events()[0].as_str()), ("LA", "started:Hit->LA"));
        r.step();
        assert_eq!((r.state(), r.sm_events()[0].as_str()), ("Hit", "started:*->Hit"));
    }
    // A condition that stays true does not restart the destination every update.
    let t = r#"(from: "*", to: "C", conditions: [Bool(var: "c", value: true)], duration: 0.25)"#;
    let mut r = run(&rig, r#"(name: "c", value: Bool(true))"#, "LA", t);
    let started: usize = (0..32).map(|_| (r.step(), r.transitions_started()).1).sum();
    assert_eq!((started, r.state(), r.status().normalized_time), (1, "C", 32.0 * DT as f64));
}

#[test]
fn a_trigger_fires_one_transition_and_waits_while_none_uses_it() {
    let rig = rig();
    // Both transitions use "go": an unconsumed trigger would chain LA -> B -> C.
    let t = r#"(from: "LA", to: "B", conditions: [Trigger("go")], duration: 0), (from: "B", to: "C", conditions: [Trigger("go")], duration: 0)"#;
    let mut r = run(&rig, r#"(name: "go", value: Trigger)"#, "LA", t);
    r.trigger("go");
    r.trigger("go"); // setting twice is still one trigger
    let started: usize = (0..20).map(|_| (r.step(), r.transitions_started()).1).sum();
    assert_eq!((started, r.state(), r.get("go")), (1, "B", Value::Trigger(false)));
    r.trigger("go");
    r.step();
    assert_eq!((r.state(), r.get("go")), ("C", Value::Trigger(false)));

    // Only B -> C uses "go": set in LA, it stays set until B is reached.
    let vars = r#"(name: "go", value: Trigger), (name: "ready", value: Bool(false))"#;
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "ready", value: true)], duration: 0), (from: "B", to: "C", conditions: [Trigger("go")], duration: 0)"#;
    let mut r = run(&rig, vars, "LA", t);
    r.trigger("go");
    r.steps(10);
    assert_eq!((r.state(), r.get("go")), ("LA", Value::Trigger(true)));
    r.set_bool("ready", true);
    r.step();
    assert_eq!((r.state(), r.get("go")), ("B", Value::Trigger(true)));
    r.step();
    assert_eq!((r.state(), r.get("go")), ("C", Value::Trigger(false)));
}

#[test]
fn when_several_transitions_hold_the_first_listed_wins() {
    let rig = rig();
    let to = |from: &str, to: &str| format!(r#"(from: "{from}", to: "{to}", conditions: [Bool(var: "p", value: true)], duration: 0)"#);
    let (ab, ac, any_c) = (to("LA", "B"), to("LA", "C"), to("*", "C"));
    for (list, winner) in [([&ab, &ac], "B"), ([&ac, &ab], "C"), ([&any_c, &ab], "C"), ([&ab, &any_c], "B")] {
        let mut r = run(&rig, r#"(name: "p", value: Bool(true))"#, "LA", &format!("{}, {}", list[0], list[1]));
        r.step();
        assert_eq!(r.state(), winner, "{list:?}");
    }
}

// ---- interruption ----------------------------------------------------------------

const BC: &str = r#"(name: "b", value: Bool(false)), (name: "c", value: Bool(false))"#;

#[test]
fn an_interruptible_fade_is_interrupted_and_continues_from_the_frozen_pose() {
    let rig = rig();
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.5), (from: "B", to: "C", conditions: [Bool(var: "c", value: true)], duration: 0.5)"#;
    let mut r = run(&rig, BC, "LA", t);
    r.set_bool("b", true);
    r.steps(4);
    assert!((r.pose[0].translation.x - 5.0).abs() < TOL, "LA -> B at 50 %");
    // One layer at weight 1: the evaluated pose is the layer's pose.
    let held = r.pose.clone();
    r.set_bool("c", true);
    for k in 1..=8 {
        r.step();
        if k == 1 {
            // LA and B go on showing in the held pose: they exit when it has faded out.
            assert_eq!(r.sm_events(), ["interrupted:LA->B", "started:B->C", "entered:C"]);
        }
        let w = k as f32 / 8.0;
        if k < 8 {
            let s = r.status();
            assert_eq!((r.state(), s.source_state, s.transition), ("C", None, Some((1, w))));
        }
        // The held pose stays still (x 5, y of the moment) while C blends in.
        assert_poses_near(&r.pose, &fade(&rig, &held, &sample(&rig, "C", k as f32 * DT), w), TOL, &format!("interrupted, {k}/8"));
    }
    assert_eq!(r.sm_events(), ["exited:LA", "exited:B", "finished:B->C"]);
    assert_eq!(r.status().transition, None);
}

#[test]
fn a_non_interruptible_fade_blocks_other_transitions_until_it_finishes() {
    let rig = rig();
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.5, interruptible: false), (from: "B", to: "C", conditions: [Bool(var: "c", value: true)], duration: 0.25)"#;
    let mut r = run(&rig, BC, "LA", t);
    r.set_bool("b", true);
    r.step();
    r.set_bool("c", true);
    for n in 2..=8 {
        r.step();
        assert_eq!((r.state(), r.transitions_started()), ("B", 0), "update {n}");
    }
    assert!(r.sm_events().contains(&"finished:LA->B".to_owned()), "8 × 1/16 s = 0.5 s");
    r.step();
    assert_eq!((r.state(), r.sm_events()[0].as_str()), ("C", "started:B->C"));
}

// ---- exit time, offset, instant transitions ----------------------------------

#[test]
fn exit_time_fires_at_its_ratio_also_across_loops() {
    let rig = rig();
    // (state, ratio, update that fires): A once 1 s, LA looping 1 s, B looping 2 s.
    for (from, ratio, fire_at) in [("A", 0.5, 9), ("LA", 2.5, 41), ("B", 0.75, 25), ("B", 1.25, 41)] {
        let mut r = run(&rig, "", from, &format!(r#"(from: "{from}", to: "C", conditions: [ExitTime({ratio:?})], duration: 0)"#));
        for n in 1..fire_at {
            r.step();
            assert_eq!(r.state(), from, "ExitTime({ratio}) from {from}, update {n}");
        }
        assert_eq!(r.status().normalized_time, ratio);
        r.step();
        assert_eq!(r.state(), "C", "ExitTime({ratio}) from {from}");
    }
}

#[test]
fn the_destination_starts_at_offset_times_its_length() {
    let rig = rig();
    for duration in [0.0, 0.25] {
        let t = format!(r#"(from: "LA", to: "B", conditions: [Trigger("go")], duration: {duration:?}, offset: 0.25)"#);
        let mut r = run(&rig, r#"(name: "go", value: Trigger)"#, "LA", &t);
        r.steps(3);
        r.trigger("go");
        r.step();
        // B (2 s) enters at 0.5 s and plays one step; A is at 4 steps.
        let b = sample(&rig, "B", 0.5 + DT);
        let expected = if duration == 0.0 { b } else { fade(&rig, &sample(&rig, "A", 4.0 * DT), &b, 0.25) };
        assert_poses_near(&r.pose, &expected, TOL, &format!("offset, duration {duration}"));
        assert_eq!(r.status().normalized_time, 0.25 + DT as f64 / 2.0);
    }
}

#[test]
fn a_zero_duration_transition_switches_within_one_update() {
    let rig = rig();
    let mut r = run(&rig, r#"(name: "go", value: Trigger)"#, "LA", r#"(from: "LA", to: "B", conditions: [Trigger("go")], duration: 0)"#);
    r.steps(2);
    r.trigger("go");
    r.step();
    assert_eq!(r.sm_events(), ["started:LA->B", "entered:B", "exited:LA", "finished:LA->B"]);
    let s = r.status();
    assert_eq!((s.transition, s.source_state), (None, None));
    assert_poses_near(&r.pose, &sample(&rig, "B", DT), TOL, "instant switch");
}

// ---- events and root motion ----------------------------------------------------

#[test]
fn state_transition_and_clip_events_fire_once_with_their_names() {
    let rig = rig();
    let mut r = run(&rig, r#"(name: "b", value: Bool(false))"#, "LA", r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.25)"#);
    let mut log = Vec::new();
    for n in 1..=40 {
        if n == 12 {
            r.set_bool("b", true);
        }
        r.step();
        log.extend(r.events().into_iter().map(|e| (n, e)));
    }
    let at = |name: &str| log.iter().filter(|(_, e)| e == name).map(|(n, _)| *n).collect::<Vec<_>>();
    assert_eq!(at("entered:LA"), [1]);
    assert_eq!(at("started:LA->B"), [12]);
    assert_eq!(at("entered:B"), [12]);
    assert_eq!(at("exited:LA"), [15], "the 0.25 s fade spans updates 12..=15");
    assert_eq!(at("finished:LA->B"), [15]);
    assert_eq!(log.iter().filter(|(_, e)| e.contains("->") || e.starts_with("entered:") || e.starts_with("exited:")).count(), 5, "{log:?}");
    // Clip events: A's at 0.5 s (update 8), B's at 1.0 s of B (update 12 + 15).
    assert_eq!(at("clip:a_mid"), [8]);
    assert_eq!(at("clip:b_mid"), [27]);
    assert_eq!(at("started"), [1, 12], "each state's clip starts once");
}

#[test]
fn update_returns_the_root_motion_of_an_extracting_state() {
    let rig = rig();
    let mut r = run(&rig, r#"(name: "go", value: Trigger)"#, "M", r#"(from: "M", to: "LA", conditions: [Trigger("go")], duration: 0.25)"#);
    for n in 1..=24 {
        // 1.5 loops of "Move" (2 units/s), across the loop wrap.
        let m = r.step();
        assert!((m.translation - Vec3::new(2.0 * DT, 0.0, 0.0)).length() < TOL, "update {n}: {m:?}");
        assert!(support::rotation_angle(m.rotation, Quat::IDENTITY) < TOL);
        assert!(r.pose[0].translation.x.abs() < TOL, "extracted motion is removed from the pose");
    }
    // Fading out to a state without root motion scales it by the source weight.
    r.trigger("go");
    for k in 1..=4 {
        let m = r.step();
        let expected = 2.0 * DT * (1.0 - k as f32 / 4.0);
        assert!((m.translation.x - expected).abs() < TOL, "fade {k}/4: {m:?}");
    }
    assert_eq!(r.step(), RootMotion::identity());
}

// ---- the event model: origins, order, balance -------------------------------------

/// The last update's events with their origin's names: `kind name @layer/state[/clip][<from]`.
fn described(r: &Run) -> Vec<String> {
    r.ev.events()
        .iter()
        .map(|e| {
            let n = r.m.event_names(e);
            let mut s = format!("{} {} @{}/{}", e.kind.kind_name(), e.kind.name(), n.layer.map_or("-", |s| s), n.state.map_or("-", |s| s));
            if let Some(c) = n.clip {
                s += &format!("/{c}");
            }
            if let Some(f) = n.from {
                s += &format!("<{f}");
            }
            s
        })
        .collect()
}

#[test]
fn any_state_transitions_name_the_state_they_actually_left() {
    let rig = rig();
    let t = r#"(from: "*", to: "Hit", conditions: [Trigger("hit")], duration: 0.25)"#;
    let mut r = run(&rig, r#"(name: "hit", value: Trigger)"#, "B", t);
    r.steps(3);
    r.trigger("hit");
    r.step();
    let e = described(&r);
    assert_eq!(e[0], "transition_started *->Hit @base/Hit<B", "{e:?}");
    assert_eq!(e[1], "state_entered Hit @base/Hit", "{e:?}");
    let mut later = Vec::new();
    for _ in 0..4 {
        r.step();
        later.extend(described(&r));
    }
    let at = |e: &str| later.iter().position(|x| x == e).unwrap_or_else(|| panic!("no {e} in {later:?}"));
    assert!(at("state_exited B @base/B") < at("transition_finished *->Hit @base/Hit<B"), "{later:?}");
}

#[test]
fn clip_events_name_their_clip_state_and_layer_and_loops_report_where_they_turn() {
    let rig = rig();
    let mut r = run(&rig, "", "LA", "");
    r.step();
    assert_eq!(described(&r), ["state_entered LA @base/LA", "started started @base/LA/A"]);
    let mut all = Vec::new();
    for _ in 0..16 {
        r.step();
        all.extend(described(&r));
        if r.ev.events().iter().any(|e| e.kind == EventKind::Looped) {
            assert_eq!(r.ev.events().iter().find(|e| e.kind == EventKind::Looped).unwrap().clip_time_seconds, 0.0, "a repeat wraps to the start");
        }
    }
    assert!(all.contains(&"clip a_mid @base/LA/A".to_owned()), "{all:?}");
    assert!(all.contains(&"looped looped @base/LA/A".to_owned()), "{all:?}");
    // A play-once clip ends naming its clip, and its normalized time stops at 1.
    let mut r = run(&rig, "", "A", "");
    let mut ended = Vec::new();
    for _ in 0..40 {
        r.step();
        ended.extend(described(&r).into_iter().filter(|e| e.starts_with("ended")));
    }
    assert_eq!(ended, ["ended ended @base/A/A"]);
    assert_eq!(r.status().normalized_time, 1.0, "a finished play-once clip has played all of itself");
}

#[test]
fn a_ping_pong_turn_at_the_end_reports_the_clip_end() {
    let rig = rig();
    let text = r#"(variables: [], layers: [(name: "base", initial: "P", states: [(name: "P", motion: Clip((clip: "A", loop_mode: PingPong)))], transitions: [])])"#;
    let m = StateMachine::from_ron(text, "pp.ron", &rig.skeleton, &rig.clips).unwrap();
    let mut r = Run { rig: &rig, i: StateMachineInstance::new(&m), ctx: StateMachineContext::new(&m, &rig.skeleton), pose: rig.skeleton.rest_pose().to_vec(), ev: EventBuffer::with_capacity(64), m };
    let mut turns = Vec::new();
    for _ in 0..40 {
        r.step();
        turns.extend(r.ev.events().iter().filter(|e| e.kind == EventKind::Looped).map(|e| e.clip_time_seconds));
    }
    // A is 1 s long: turns at the end (1.0) after 1 s, at the start (0.0) after 2 s.
    assert_eq!(turns, [1.0, 0.0], "ping-pong turn clip times");
}

#[test]
fn same_named_states_in_two_layers_are_told_apart_and_blend_spaces_start_and_loop() {
    let rig = rig();
    let state = r#"(name: "Move", motion: BlendSpace1D(variable: "s", samples: [("A", 0.0), ("B", 1.0)]))"#;
    let layer = |name: &str| format!(r#"(name: "{name}", initial: "Move", states: [{state}, (name: "Idle", motion: Empty)], transitions: [(from: "Move", to: "Idle", conditions: [Bool(var: "stop", value: true)], duration: 0)])"#);
    let text = format!(r#"(variables: [(name: "s", value: Float(0.0)), (name: "stop", value: Bool(false))], layers: [{}, {}])"#, layer("legs"), layer("arms"));
    let m = StateMachine::from_ron(&text, "two.ron", &rig.skeleton, &rig.clips).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Run { rig: &rig, i: StateMachineInstance::new(&m), ctx: StateMachineContext::new(&m, &rig.skeleton), pose: rig.skeleton.rest_pose().to_vec(), ev: EventBuffer::with_capacity(64), m };
    r.step();
    assert_eq!(described(&r), ["state_entered Move @legs/Move", "started started @legs/Move", "state_entered Move @arms/Move", "started started @arms/Move"]);
    // At s = 0 the cycle is A's (1 s): one loop per 16 updates, per layer.
    let mut loops = Vec::new();
    for _ in 0..32 {
        r.step();
        loops.extend(described(&r).into_iter().filter(|e| e.starts_with("looped")));
    }
    assert_eq!(loops, ["looped looped @legs/Move", "looped looped @arms/Move", "looped looped @legs/Move", "looped looped @arms/Move"]);
    // An Empty state's normalized time does not count seconds.
    r.i.set_bool(&r.m, "stop", true).unwrap();
    r.steps(20);
    assert_eq!((r.state(), r.status().normalized_time), ("Idle", 0.0));
}

#[test]
fn every_entered_state_exits_exactly_once_and_only_when_no_longer_shown() {
    // Random toggling of transitions that interrupt each other, including
    // self-transitions and instant ones: per state, entries and exits
    // alternate, and at the end (after settling) they balance.
    let rig = rig();
    let t = r#"
        (from: "*", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.3),
        (from: "*", to: "C", conditions: [Bool(var: "c", value: true)], duration: 0.2),
        (from: "B", to: "B", conditions: [Trigger("again")], duration: 0.25),
        (from: "*", to: "LA", conditions: [Trigger("now")], duration: 0),
    "#;
    let vars = r#"(name: "b", value: Bool(false)), (name: "c", value: Bool(false)), (name: "again", value: Trigger), (name: "now", value: Trigger)"#;
    let mut r = run(&rig, vars, "LA", t);
    let mut seed = 0x2545_f491_u32;
    let mut next = || {
        seed ^= seed << 13;
        seed ^= seed >> 17;
        seed ^= seed << 5;
        seed
    };
    let mut inside: std::collections::BTreeMap<String, i32> = Default::default();
    for frame in 0..2000 {
        if frame < 1900 {
            match next() % 12 {
                0 => r.set_bool("b", next() % 2 == 0),
                1 => r.set_bool("c", next() % 3 == 0),
                2 => r.trigger("again"),
                3 if next() % 4 == 0 => r.trigger("now"),
                _ => {}
            }
        } else {
            r.set_bool("b", false);
            r.set_bool("c", false);
        }
        r.step();
        for e in r.ev.events() {
            let n = r.m.event_names(e);
            assert_eq!(n.layer.map(|s| &**s), Some("base"), "{e:?}");
            match &e.kind {
                EventKind::StateEntered(s) => *inside.entry(s.to_string()).or_default() += 1,
                EventKind::StateExited(s) => {
                    let c = inside.entry(s.to_string()).or_default();
                    *c -= 1;
                    assert!(*c >= 0, "frame {frame}: {s} exited more often than entered");
                }
                _ => {}
            }
        }
        // What is still shown has not exited: the current state, the fading source, the held states.
        assert!(inside.get(r.state()).copied().unwrap_or(0) >= 1, "frame {frame}: current state {} already exited", r.state());
    }
    r.steps(20);
    let shown = r.state().to_owned();
    for (s, c) in &inside {
        assert_eq!(*c, i32::from(*s == shown), "state {s}: entered − exited after settling");
    }
}

// ---- interruption control, except lists, Bézier curves ---------------------------

#[test]
fn any_state_transitions_do_not_leave_their_except_states() {
    let rig = rig();
    let t = r#"(from: "*", to: "Hit", conditions: [Trigger("hit")], duration: 0, except: ["C"]), (from: "LA", to: "C", conditions: [Bool(var: "c", value: true)], duration: 0)"#;
    let mut r = run(&rig, r#"(name: "hit", value: Trigger), (name: "c", value: Bool(false))"#, "LA", t);
    r.set_bool("c", true);
    r.step();
    assert_eq!(r.state(), "C");
    r.trigger("hit");
    r.steps(3);
    assert_eq!((r.state(), r.get("hit")), ("C", Value::Trigger(true)), "C is excepted: the trigger waits");
    // From any other state it fires.
    let mut r = run(&rig, r#"(name: "hit", value: Trigger), (name: "c", value: Bool(false))"#, "LA", t);
    r.trigger("hit");
    r.step();
    assert_eq!(r.state(), "Hit");
}

#[test]
fn interruption_modes_choose_which_transitions_interrupt_a_fade_and_in_which_order() {
    let rig = rig();
    // LA -> B fades over 0.5 s; during it, "x" offers a way out of the source (LA -> C)
    // and one out of the destination (B -> Hit).
    let fade = |mode: &str| {
        format!(
            r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.5, interruption: {mode}),
               (from: "LA", to: "C", conditions: [Bool(var: "x", value: true)], duration: 0.25),
               (from: "B", to: "Hit", conditions: [Bool(var: "x", value: true)], duration: 0.25)"#
        )
    };
    let vars = r#"(name: "b", value: Bool(false)), (name: "x", value: Bool(false))"#;
    for (mode, after) in [("None", "B"), ("Destination", "Hit"), ("Source", "C"), ("SourceThenDestination", "C"), ("DestinationThenSource", "Hit")] {
        let mut r = run(&rig, vars, "LA", &fade(mode));
        r.set_bool("b", true);
        r.steps(2);
        r.set_bool("b", false);
        r.set_bool("x", true);
        r.step();
        assert_eq!(r.state(), after, "{mode}");
        if after == "C" {
            // Left from the source: the event names the state actually left.
            let started = r.ev.events().iter().find(|e| matches!(e.kind, EventKind::TransitionStarted(_))).unwrap();
            assert_eq!(r.m.event_names(started).from.map(|s| &**s), Some("LA"), "{mode}");
            assert!(r.status().from_held_pose, "{mode}: blends from the held pose");
        }
    }
    // `interruptible: false` is `None`, whatever `interruption` says.
    let t = fade("Source").replacen("interruption: Source", "interruption: Source, interruptible: false", 1);
    let mut r = run(&rig, vars, "LA", &t);
    r.set_bool("b", true);
    r.steps(2);
    r.set_bool("x", true);
    r.step();
    assert_eq!(r.state(), "B");
}

#[test]
fn bezier_fade_curves_shape_the_weight_and_are_validated() {
    let ease = FadeCurve::Bezier(0.42, 0.0, 0.58, 1.0);
    assert!((ease.apply(0.5) - 0.5).abs() < 1e-4, "symmetric ease: {}", ease.apply(0.5));
    assert!(ease.apply(0.1) < 0.1 && ease.apply(0.9) > 0.9, "eases in and out");
    let mut last = 0.0;
    for i in 0..=100 {
        let w = ease.apply(i as f32 / 100.0);
        assert!(w >= last - 1e-6, "monotonic at {i}");
        last = w;
    }
    assert_eq!((ease.apply(0.0), ease.apply(1.0)), (0.0, 1.0));
    // The linear control points give the linear curve.
    let linear = FadeCurve::Bezier(1.0 / 3.0, 1.0 / 3.0, 2.0 / 3.0, 2.0 / 3.0);
    for t in [0.1f32, 0.37, 0.8] {
        assert!((linear.apply(t) - t).abs() < 1e-4, "{t}");
    }
    // In a machine: the cross-fade weight follows the curve.
    let rig = rig();
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.5, curve: Bezier(0.42, 0.0, 0.58, 1.0))"#;
    let mut r = run(&rig, r#"(name: "b", value: Bool(false))"#, "LA", t);
    r.set_bool("b", true);
    r.steps(2);
    let w = ease.apply(2.0 / 8.0);
    assert!((r.pose[0].translation.x - 10.0 * w).abs() < TOL, "x {} vs {}", r.pose[0].translation.x, 10.0 * w);
    // Control points outside 0..=1 in x are errors.
    let bad = format!(r#"(variables: [(name: "b", value: Bool(false))], layers: [(name: "base", initial: "LA", states: [{STATES}], transitions: [(from: "LA", to: "B", curve: Bezier(1.5, 0.0, 0.5, 1.0))])])"#);
    let err = StateMachine::from_ron(&bad, "bad.ron", &rig.skeleton, &rig.clips).err().unwrap().to_string();
    assert!(err.contains("Bezier x1 is 1.5"), "{err}");
    // `except` only on "*", with known states.
    let bad = format!(r#"(variables: [], layers: [(name: "base", initial: "LA", states: [{STATES}], transitions: [(from: "LA", to: "B", except: ["C"]), (from: "*", to: "C", except: ["Nope"])])])"#);
    let definition = StateMachineDefinition::from_ron(&bad, "bad.ron").unwrap();
    let errors: Vec<String> = StateMachine::validate(&definition, &rig.skeleton, &rig.clips).errors.iter().map(ToString::to_string).collect();
    assert!(errors.iter().any(|e| e.contains("only applies to transitions from \"*\"")), "{errors:?}");
    assert!(errors.iter().any(|e| e.contains("unknown state 'Nope'")), "{errors:?}");
}

#[test]
fn damped_float_variables_glide_towards_the_value_they_are_set_to() {
    let rig = rig();
    let text = format!(r#"(variables: [(name: "s", value: Float(0.0), damping: 0.25)], layers: [(name: "base", initial: "LA", states: [{STATES}], transitions: [(from: "LA", to: "B", conditions: [Float(var: "s", op: Gt, value: 0.9)], duration: 0)])])"#);
    let m = StateMachine::from_ron(&text, "damped.ron", &rig.skeleton, &rig.clips).unwrap_or_else(|e| panic!("{e}"));
    let mut r = Run { rig: &rig, i: StateMachineInstance::new(&m), ctx: StateMachineContext::new(&m, &rig.skeleton), pose: rig.skeleton.rest_pose().to_vec(), ev: EventBuffer::with_capacity(64), m };
    r.i.set_float(&r.m, "s", 1.0).unwrap();
    assert_eq!((r.get("s"), r.i.target(&r.m, "s")), (Value::Float(0.0), Some(Value::Float(1.0))), "set moves the target, not the value");
    // After one time constant (4 × 1/16 s): 1 − 1/e of the way.
    r.steps(4);
    let Value::Float(x) = r.get("s") else { unreachable!() };
    assert!((x - (1.0 - (-1.0f32).exp())).abs() < 1e-5, "{x}");
    assert_eq!(r.state(), "LA", "the condition sees the damped value");
    // It crosses 0.9 after ln(10) time constants ≈ 0.576 s, i.e. on update 10.
    let mut crossed = None;
    for n in 5..=20 {
        r.step();
        if crossed.is_none() && r.state() == "B" {
            crossed = Some(n);
        }
    }
    assert_eq!(crossed, Some(10));
    // By id too; a snapshot keeps the target.
    let id = r.m.variable_id("s").unwrap();
    r.i.set_by_id(id, Value::Float(-2.0)).unwrap();
    r.step();
    let snapshot = r.i.snapshot(&r.m, None);
    let restored = StateMachineInstance::restore(&r.m, &snapshot, None).unwrap();
    assert_eq!((restored.get(&r.m, "s"), restored.target(&r.m, "s")), (r.i.get(&r.m, "s"), Some(Value::Float(-2.0))));
    // Only floats, with a time constant >= 0.
    for (def, needle) in [(r#"(name: "b", value: Bool(false), damping: 0.5)"#, "only Float variables can be damped"), (r#"(name: "f", value: Float(0.0), damping: -1.0)"#, "damping is -1")] {
        let text = format!(r#"(variables: [{def}], layers: [(name: "base", initial: "LA", states: [{STATES}], transitions: [])])"#);
        let err = StateMachine::from_ron(&text, "bad.ron", &rig.skeleton, &rig.clips).err().unwrap().to_string();
        assert!(err.contains(needle), "{err}");
    }
}

#[test]
fn the_root_motion_joint_is_selectable_in_ron() {
    let rig = rig();
    let machine = |motion: &str| {
        let text = format!(r#"(variables: [(name: "s", value: Float(0.0))], layers: [(name: "base", initial: "X", states: [(name: "X", motion: {motion})], transitions: [])])"#);
        StateMachine::from_ron(&text, "root.ron", &rig.skeleton, &rig.clips)
    };
    let travel = |m: &StateMachine| {
        let mut r = Run { rig: &rig, i: StateMachineInstance::new(m), ctx: StateMachineContext::new(m, &rig.skeleton), pose: rig.skeleton.rest_pose().to_vec(), ev: EventBuffer::with_capacity(64), m: m.clone() };
        (0..8).map(|_| r.step().translation.x).sum::<f32>()
    };
    // "Move" walks joint 0 two units a second: half a second of it by default.
    let default = machine(r#"Clip((clip: "Move", loop_mode: Repeat, root_motion: Extract))"#).unwrap();
    assert!((travel(&default) - 1.0).abs() < 1e-4, "{}", travel(&default));
    // The extracted joint is the one held in place: by default j0 stays at x 0 in
    // the pose; with `root_joint: "j1"` it is j1's transform that is stripped,
    // and j0 keeps its animated x.
    let pose_x = |m: &StateMachine| {
        let mut r = Run { rig: &rig, i: StateMachineInstance::new(m), ctx: StateMachineContext::new(m, &rig.skeleton), pose: rig.skeleton.rest_pose().to_vec(), ev: EventBuffer::with_capacity(64), m: m.clone() };
        r.steps(4);
        r.pose[0].translation.x
    };
    let on_j1 = machine(r#"Clip((clip: "Move", loop_mode: Repeat, root_motion: Extract, root_joint: "j1"))"#).unwrap();
    assert!(pose_x(&default).abs() < 1e-5, "{}", pose_x(&default));
    assert!((pose_x(&on_j1) - 0.5).abs() < 1e-4, "{}", pose_x(&on_j1));
    let space = machine(r#"BlendSpace1D(variable: "s", samples: [("Move", 0.0), ("A", 1.0)], root_motion: Extract, root_joint: "j0")"#).unwrap();
    assert!((travel(&space) - 1.0).abs() < 1e-4, "{}", travel(&space));
    // An unknown joint lists the skeleton's joints.
    for motion in [r#"Clip((clip: "Move", root_motion: Extract, root_joint: "pelvis"))"#, r#"BlendSpace1D(variable: "s", samples: [("Move", 0.0)], root_joint: "pelvis")"#] {
        let err = machine(motion).err().unwrap().to_string();
        assert!(err.contains("pelvis") && err.contains("j0") && err.contains("j1"), "{err}");
    }
}

// ---- inertialised transitions ------------------------------------------------------

/// Joint 0's x and joint 1's angle about Z, per update at `dt`, through a
/// transition LA -> B of 0.5 s fired after 0.25 s.
fn through_transition(rig: &Rig, kind: &str, dt: f32) -> (Vec<(f32, f32)>, usize) {
    let t = format!(r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.5, {kind})"#);
    let mut r = run(rig, r#"(name: "b", value: Bool(false))"#, "LA", &t);
    let before = (0.25 / dt).round() as usize;
    let mut out = Vec::new();
    for k in 0..before + (1.0 / dt) as usize {
        if k == before {
            r.set_bool("b", true);
        }
        r.step_by(dt);
        let (axis, angle) = r.pose[1].rotation.to_axis_angle();
        out.push((r.pose[0].translation.x, angle * axis.z.signum()));
    }
    (out, before)
}

#[test]
fn an_inertialised_transition_neither_jumps_nor_changes_velocity_and_ends_on_the_destination() {
    let rig = rig();
    let dt = 1.0 / 240.0;
    let velocity = |xs: &[(f32, f32)], k: usize, c: usize| {
        let pick = |i: usize| if c == 0 { xs[i].0 } else { xs[i].1 };
        (pick(k) - pick(k - 1)) / dt
    };
    let (inertial, at) = through_transition(&rig, "inertialize: true", dt);
    let (fade, _) = through_transition(&rig, "curve: Linear", dt);
    for c in [0, 1] {
        // LA holds x = 0 and turns at 0.5 rad/s; B sits at x = 10 and angle 1.0 + 0.25 t.
        let (v_before, v_at, v_after) = (velocity(&inertial, at - 1, c), velocity(&inertial, at, c), velocity(&inertial, at + 1, c));
        assert!((v_at - v_before).abs() < 2.0 && (v_after - v_at).abs() < 4.0, "component {c}: velocity {v_before} -> {v_at} -> {v_after}");
        // The cross-fade's weight ramp changes the velocity at once (x: 10 / 0.5 s = 20 units/s).
        if c == 0 {
            assert!((velocity(&fade, at, c) - v_before).abs() > 15.0, "{}", velocity(&fade, at, c));
        }
    }
    // No jump: the first frame continues the source (x 0), the destination is 10 away.
    assert!(inertial[at].0.abs() < 0.05, "x at the switch {}", inertial[at].0);
    // After the duration: exactly the destination (B at clip time t), offsets gone.
    let end = at + (0.5 / dt) as usize + 2;
    let b = sample(&rig, "B", (end - at + 1) as f32 * dt);
    assert!((inertial[end].0 - b[0].translation.x).abs() < 1e-4, "{} vs {}", inertial[end].0, b[0].translation.x);
    let (axis, angle) = b[1].rotation.to_axis_angle();
    assert!((inertial[end].1 - angle * axis.z.signum()).abs() < 1e-4, "{} vs {}", inertial[end].1, angle);
}

#[test]
fn an_inertialised_transition_reports_its_events_and_is_base_layer_only() {
    let rig = rig();
    let t = r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: 0.25, inertialize: true)"#;
    let mut r = run(&rig, r#"(name: "b", value: Bool(false))"#, "LA", t);
    r.step();
    r.set_bool("b", true);
    r.step();
    assert_eq!(r.sm_events(), ["started:LA->B", "entered:B"]);
    let s = r.status();
    assert_eq!((r.state(), s.source_state, s.transition.map(|t| t.0)), ("B", None, Some(0)), "only the destination plays");
    let mut later = Vec::new();
    for _ in 0..4 {
        r.step();
        later.extend(r.sm_events());
    }
    assert_eq!(later, ["exited:LA", "finished:LA->B"]);
    // A second layer cannot inertialise.
    let text = format!(
        r#"(variables: [(name: "b", value: Bool(false))], layers: [(name: "base", initial: "LA", states: [{STATES}], transitions: []), (name: "top", initial: "LA", states: [{STATES}], transitions: [{t}])])"#
    );
    let err = StateMachine::from_ron(&text, "x.ron", &rig.skeleton, &rig.clips).err().unwrap().to_string();
    assert!(err.contains("base layer"), "{err}");
}

#[test]
fn tools_read_the_fade_weight_and_a_blend_spaces_sample_weights() {
    let rig = rig();
    let text = r#"(variables: [(name: "x", value: Float(0.25)), (name: "go", value: Bool(false))], layers: [(name: "base", initial: "S", states: [
        (name: "S", motion: BlendSpace1D(variable: "x", samples: [("A", 0.0), ("B", 1.0)])),
        (name: "C", motion: Clip((clip: "C", loop_mode: Repeat))),
    ], transitions: [(from: "S", to: "C", conditions: [Bool(var: "go", value: true)], duration: 0.5, curve: Smooth)])])"#;
    let m = StateMachine::from_ron(text, "t.ron", &rig.skeleton, &rig.clips).unwrap();
    let mut i = StateMachineInstance::new(&m);
    let mut ev = EventBuffer::with_capacity(16);
    i.update(&m, &rig.skeleton, DT, &mut ev);
    let w = i.blend_space_weights(&m, 0);
    assert_eq!(w.len(), 2);
    assert_eq!((w[0].0, w[0].1[0], w[1].0, w[1].1[0]), ("A", 0.0, "B", 1.0));
    assert!((w[0].2 - 0.75).abs() < 1e-6 && (w[1].2 - 0.25).abs() < 1e-6, "{w:?}");
    assert_eq!(i.layer_status(0).unwrap().destination_weight, 1.0);
    i.set_bool(&m, "go", true).unwrap();
    for _ in 0..2 {
        i.update(&m, &rig.skeleton, DT, &mut ev);
    }
    // 2/16 s into 0.5 s, on the smoothstep curve.
    let s = i.layer_status(0).unwrap();
    let p = 0.125f32 / 0.5;
    assert!((s.destination_weight - p * p * (3.0 - 2.0 * p)).abs() < 1e-5, "{s:?}");
    assert!(i.blend_space_weights(&m, 0).is_empty(), "the current state is a clip");
    assert!(i.blend_space_weights(&m, 7).is_empty());
}

#[test]
fn an_inertialisation_too_short_or_long_to_decay_or_switched_at_a_zero_step_stays_finite() {
    // Found by the fuzzer: a duration of 1e-40 switched by an update of dt 0
    // divided by its square (0) in the decay's coefficients.
    let rig = rig();
    // And 1e30 s, whose fifth power overflowed f32.
    for (duration, switch_dt) in [(1e-40, 0.0), (1e-40, DT), (0.25, 0.0), (0.25, 1e-7), (1e-7, 1e-7), (1e30, DT), (3e38, 0.5)] {
        let t = format!(r#"(from: "LA", to: "B", conditions: [Bool(var: "b", value: true)], duration: {duration:e}, inertialize: true)"#);
        let mut r = run(&rig, r#"(name: "b", value: Bool(false))"#, "LA", &t);
        r.steps(3);
        r.set_bool("b", true);
        r.step_by(switch_dt);
        for frame in 0..6 {
            assert!(r.pose.iter().all(JointTransform::is_finite), "duration {duration}, dt {switch_dt}, frame {frame}: {:?}", r.pose);
            r.step();
        }
        assert_eq!(r.state(), "B");
    }
}

#[test]
fn a_generated_clip_player_plays_every_clip_and_cross_fades_on_its_index() {
    let rig = rig();
    let names: Vec<&str> = rig.clips.iter().map(|c| c.name()).chain(["A"]).collect();
    let definition = StateMachineDefinition::clip_player(names.iter().copied());
    let m = StateMachine::new(definition, &rig.skeleton, &rig.clips).unwrap();
    assert!(m.warnings().is_empty(), "{:?}", m.warnings());
    let states: Vec<&str> = (0..).map_while(|s| m.state_name(0, s)).collect();
    assert_eq!(states, ["A", "B", "C", "Move", "A (2)"], "a repeated clip name gets a suffix");
    let mut i = StateMachineInstance::new(&m);
    let mut ev = EventBuffer::with_capacity(16);
    i.update(&m, &rig.skeleton, DT, &mut ev);
    assert_eq!(m.state_name(0, i.layer_status(0).unwrap().state), Some("A"));
    i.set_int(&m, CLIP_VARIABLE, 2).unwrap();
    i.update(&m, &rig.skeleton, DT, &mut ev);
    let s = i.layer_status(0).unwrap();
    assert_eq!((m.state_name(0, s.state), s.source_state.and_then(|x| m.state_name(0, x))), (Some("C"), Some("A")), "cross-fading");
    for _ in 0..((CLIP_PLAYER_FADE_SECONDS / DT) as usize + 1) {
        i.update(&m, &rig.skeleton, DT, &mut ev);
    }
    assert!(i.layer_status(0).unwrap().transition.is_none());
    // Still playing it (looping), not re-entering it every update.
    ev.clear();
    i.update(&m, &rig.skeleton, DT, &mut ev);
    assert!(ev.events().iter().all(|e| !matches!(e.kind, EventKind::StateEntered(_))));
    // No clips: the rest pose.
    let empty = StateMachine::new(StateMachineDefinition::clip_player([]), &rig.skeleton, &rig.clips).unwrap();
    assert_eq!(empty.state_name(0, 0), Some("Rest"));
}

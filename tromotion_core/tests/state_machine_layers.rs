//! State machine layers on the demo character (masks, override weights, empty
//! states, additive layers), rapid back-and-forth transitions in the middle of
//! cross-fades (the A→B→A bug class), and random-variable stress runs.
//! Transition timing and the variable API are in `state_machine.rs`.

mod support;

use support::{assert_poses_near, rotation_angle};
use tromotion_core::state_machine::*;
use tromotion_core::*;

const DT: f32 = 1.0 / 16.0;

fn load(text: &str, skeleton: &Skeleton, clips: &[Clip]) -> StateMachine {
    StateMachine::from_ron(text, "test.ron", skeleton, clips).unwrap_or_else(|e| panic!("{e}\n{text}"))
}

/// Updates `frames` times by `dt` with variables set by `set` before each,
/// then returns the evaluated pose.
fn play(m: &StateMachine, skeleton: &Skeleton, frames: usize, dt: f32, set: impl Fn(&mut StateMachineInstance)) -> Vec<JointTransform> {
    let mut i = StateMachineInstance::new(m);
    let mut ctx = StateMachineContext::new(m, skeleton);
    let mut pose = skeleton.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(64);
    for _ in 0..frames {
        set(&mut i);
        events.clear();
        i.update(m, skeleton, dt, &mut events);
        i.evaluate(m, skeleton, &mut ctx, &mut pose).unwrap();
    }
    pose
}

fn clip<'c>(clips: &'c [Clip], name: &str) -> &'c Clip {
    clips.iter().find(|c| c.name() == name).unwrap()
}

/// Base layer: Walk. Layer "upper": Rest (Empty) and Wave, over the spine subtree.
fn layered(weight: f32, blend: &str, initial: &str, transitions: &str) -> String {
    format!(
        r#"(
        variables: [(name: "waving", value: Bool(false))],
        masks: {{ "Upper": (entries: [(joint: "spine")]) }},
        layers: [
            (name: "base", initial: "Walk", states: [(name: "Walk", motion: Clip((clip: "Walk", loop_mode: Repeat)))]),
            (name: "upper", weight: {weight:?}, mask: "Upper", blend: {blend}, initial: "{initial}",
             states: [(name: "Rest", motion: Empty), (name: "Wave", motion: Clip((clip: "Wave", loop_mode: Repeat)))],
             transitions: [{transitions}]),
        ],
    )"#
    )
}

/// `base` with `layer` applied on top the way the machine should: `(pose, weight)`
/// through the spine mask, as an override or an additive layer.
fn reference(skeleton: &Skeleton, base: &[JointTransform], layer: &[JointTransform], weight: f32, additive: bool) -> Vec<JointTransform> {
    let mask = RawMask::subtrees(&["spine"]).build(skeleton).unwrap();
    let top = [BlendLayer::masked(layer, weight, mask.weights())];
    let (overrides, additives): (&[_], &[_]) = if additive { (&[], &top) } else { (&top, &[]) };
    let mut out = skeleton.rest_pose().to_vec();
    let layers = [BlendLayer::new(base, 1.0)];
    BlendingJob { skeleton, layers: &layers, overrides, additives, threshold: DEFAULT_BLEND_THRESHOLD, output: &mut out }.run().unwrap();
    out
}

#[test]
fn an_override_layer_replaces_exactly_the_joints_in_its_mask() {
    let (sk, clips) = support::demo_rig();
    let mask = RawMask::subtrees(&["spine"]).build(&sk).unwrap();
    let t = 10.0 * DT;
    let walk = support::sample_fresh(&sk, clip(&clips, "Walk"), t, LoopMode::Repeat);
    let wave = support::sample_fresh(&sk, clip(&clips, "Wave"), t, LoopMode::Repeat);
    let j = |name| sk.joint_index(name).unwrap();
    // The test means something only if the clips differ where it looks.
    for name in ["spine", "hand.R", "thigh.L"] {
        assert!(rotation_angle(walk[j(name)].rotation, wave[j(name)].rotation) > 0.01, "{name}: Walk and Wave agree");
    }
    assert_eq!((mask.weights()[j("spine")], mask.weights()[j("hand.R")], mask.weights()[j("hips")], mask.weights()[j("thigh.L")]), (1.0, 1.0, 0.0, 0.0));

    let pose = play(&load(&layered(1.0, "Override", "Wave", ""), &sk, &clips), &sk, 10, DT, |_| ());
    for (joint, (p, &w)) in pose.iter().zip(mask.weights()).enumerate() {
        let expected = if w == 1.0 { &wave[joint] } else { &walk[joint] };
        assert_poses_near(&[*p], &[*expected], 1e-5, &format!("weight 1, joint {}", sk.joint_names()[joint]));
    }
    // Weight 0.5: half-way between Walk and Wave inside the mask, Walk outside.
    let pose = play(&load(&layered(0.5, "Override", "Wave", ""), &sk, &clips), &sk, 10, DT, |_| ());
    assert_poses_near(&pose, &reference(&sk, &walk, &wave, 0.5, false), 1e-5, "weight 0.5");
    assert!(rotation_angle(pose[j("hand.R")].rotation, walk[j("hand.R")].rotation) > 0.005);
}

#[test]
fn an_empty_state_leaves_the_base_pose_untouched_and_fades_in_like_a_layer_weight() {
    let (sk, clips) = support::demo_rig();
    let walk = |t| support::sample_fresh(&sk, clip(&clips, "Walk"), t, LoopMode::Repeat);
    let wave = |t| support::sample_fresh(&sk, clip(&clips, "Wave"), t, LoopMode::Repeat);
    let pose = play(&load(&layered(1.0, "Override", "Rest", ""), &sk, &clips), &sk, 10, DT, |_| ());
    assert_poses_near(&pose, &walk(10.0 * DT), 1e-6, "upper layer in its Empty state");

    // Rest -> Wave over 0.5 s: after 4 updates Wave is at 0.25 s with weight 0.5,
    // the same as a static half-weight layer (an Empty side contributes no pose).
    let t = r#"(from: "Rest", to: "Wave", conditions: [Bool(var: "waving", value: true)], duration: 0.5)"#;
    let m = load(&layered(1.0, "Override", "Rest", t), &sk, &clips);
    let pose = play(&m, &sk, 4, DT, |i| i.set_bool(&m, "waving", true).unwrap());
    assert_poses_near(&pose, &reference(&sk, &walk(0.25), &wave(0.25), 0.5, false), 1e-5, "fading in from Empty");
}

#[test]
fn an_additive_layer_adds_its_clips_motion_relative_to_the_first_frame() {
    let (sk, clips) = support::demo_rig();
    let t = 10.0 * DT;
    let walk = support::sample_fresh(&sk, clip(&clips, "Walk"), t, LoopMode::Repeat);
    let raw = clip(&clips, "Wave").to_raw();
    let delta_clip = raw.make_additive(&sk, AdditiveReference::ClipFrame { clip: &raw, time_seconds: 0.0 }).unwrap().build(sk.joint_count()).unwrap();
    let delta = support::sample_fresh(&sk, &delta_clip, t, LoopMode::Repeat);
    for weight in [1.0, 0.5] {
        let pose = play(&load(&layered(weight, "Additive", "Wave", ""), &sk, &clips), &sk, 10, DT, |_| ());
        assert_poses_near(&pose, &reference(&sk, &walk, &delta, weight, true), 1e-5, &format!("additive, weight {weight}"));
        let changed = pose.iter().zip(&walk).map(|(p, w)| rotation_angle(p.rotation, w.rotation)).fold(0.0, f32::max);
        assert!(changed > 0.01, "the additive layer changes the pose ({changed} rad)");
    }
    // At the clip's first frame the delta is the identity: the base pose shows.
    let m = load(&layered(1.0, "Additive", "Wave", ""), &sk, &clips);
    let pose = play(&m, &sk, 1, 0.0, |_| ());
    assert_poses_near(&pose, &support::sample_fresh(&sk, clip(&clips, "Walk"), 0.0, LoopMode::Repeat), 1e-5, "additive at frame 0");
}

// ---- quick A -> B -> A changes mid-fade -----------------------------------------

/// Per joint: the clips' fastest rotation (rad/s, sampled every 1/240 s,
/// including the loop wrap) and the widest angle between any two of their poses.
fn rotation_limits(sk: &Skeleton, clips: &[&Clip]) -> (Vec<f32>, Vec<f32>) {
    let h = 1.0 / 240.0;
    let (mut speed, mut spread) = (vec![0.0f32; sk.joint_count()], vec![0.0f32; sk.joint_count()]);
    let mut all = Vec::new();
    for c in clips {
        let n = (c.duration_seconds() / h).ceil() as usize;
        let poses: Vec<_> = (0..=n).map(|k| support::sample_fresh(sk, c, (k as f32 * h).min(c.duration_seconds()), LoopMode::Repeat)).collect();
        for (a, b) in poses.iter().zip(&poses[1..]) {
            for j in 0..sk.joint_count() {
                speed[j] = speed[j].max(rotation_angle(a[j].rotation, b[j].rotation) / h);
            }
        }
        all.extend(poses.into_iter().step_by(2));
    }
    for a in &all {
        for b in &all {
            for j in 0..sk.joint_count() {
                spread[j] = spread[j].max(rotation_angle(a[j].rotation, b[j].rotation));
            }
        }
    }
    (speed, spread)
}

/// Walk <-> Run on a bool toggled every `period` frames for 2 s at 60 fps.
fn toggle(curve: &str, period: usize) {
    let (sk, clips) = support::demo_rig();
    let (dt, duration) = (1.0 / 60.0, 0.25);
    let text = format!(
        r#"(variables: [(name: "fast", value: Bool(false))], layers: [(name: "base", initial: "Walk",
            states: [(name: "Walk", motion: Clip((clip: "Walk", loop_mode: Repeat))), (name: "Run", motion: Clip((clip: "Run", loop_mode: Repeat)))],
            transitions: [
                (from: "Walk", to: "Run", conditions: [Bool(var: "fast", value: true)], duration: {duration:?}, curve: {curve}),
                (from: "Run", to: "Walk", conditions: [Bool(var: "fast", value: false)], duration: {duration:?}, curve: {curve}),
            ])])"#
    );
    let m = load(&text, &sk, &clips);
    // Per frame a joint turns at most by what the playing clips turn in dt
    // (speed × dt) plus what the fade weight moves in dt times the widest
    // angle between any two of their poses (the frozen pose after an
    // interruption is a blend of such poses). The weight moves at most
    // dt / duration per frame, × 1.5 for Smooth (smoothstep's steepest slope).
    // 10 % + 1e-4 rad cover nlerp versus slerp and rounding.
    let (speed, spread) = rotation_limits(&sk, &[clip(&clips, "Walk"), clip(&clips, "Run")]);
    let slope = if curve == "Smooth" { 1.5 } else { 1.0 };
    let bound: Vec<f32> = (0..sk.joint_count()).map(|j| 1.1 * (speed[j] * dt + slope * dt / duration * spread[j]) + 1e-4).collect();

    let mut i = StateMachineInstance::new(&m);
    let mut ctx = StateMachineContext::new(&m, &sk);
    let mut events = EventBuffer::with_capacity(64);
    let mut pose = sk.rest_pose().to_vec();
    i.evaluate(&m, &sk, &mut ctx, &mut pose).unwrap();
    let (mut fast, mut still) = (false, 0);
    let mut step = |i: &mut StateMachineInstance, ctx: &mut StateMachineContext, pose: &mut Vec<JointTransform>, frame: usize| {
        let before = pose.clone();
        events.clear();
        i.update(&m, &sk, dt, &mut events);
        i.evaluate(&m, &sk, ctx, pose).unwrap();
        let mut largest = 0.0f32;
        for (j, (a, b)) in before.iter().zip(pose.iter()).enumerate() {
            assert!(b.is_finite(), "{curve}/{period}: frame {frame}: joint {j} not finite");
            let turn = rotation_angle(a.rotation, b.rotation);
            assert!(turn <= bound[j], "{curve}/{period}: frame {frame}: joint {} jumped {turn} rad (bound {})", sk.joint_names()[j], bound[j]);
            largest = largest.max(turn);
        }
        largest
    };
    for frame in 0..120 {
        if frame % period == 0 {
            fast = !fast;
            i.set_bool(&m, "fast", fast).unwrap();
        }
        // Time advances every frame, so the pose must keep moving.
        still = if step(&mut i, &mut ctx, &mut pose, frame) < 1e-6 { still + 1 } else { 0 };
        assert!(still <= 1, "{curve}/{period}: the pose froze at frame {frame}");
    }
    // Toggling stops: the machine settles in the last requested state within the fade.
    let target = if fast { "Run" } else { "Walk" };
    let mut frames = 0;
    while i.layer_status(0).unwrap().transition.is_some() {
        frames += 1;
        assert!(frames <= (duration / dt).ceil() as usize, "{curve}/{period}: still fading after {frames} frames");
        step(&mut i, &mut ctx, &mut pose, 120 + frames);
    }
    let s = i.layer_status(0).unwrap();
    assert_eq!(m.state_name(0, s.state), Some(target), "{curve}/{period}");
    let c = clip(&clips, target);
    let expected = support::sample_fresh(&sk, c, (s.normalized_time * c.duration_seconds() as f64) as f32, LoopMode::Repeat);
    assert_poses_near(&pose, &expected, 1e-4, &format!("{curve}/{period}: settled in {target}"));
}

#[test]
fn toggling_every_three_frames_never_jumps_or_freezes() {
    toggle("Smooth", 3);
    toggle("Linear", 3);
}

#[test]
fn toggling_every_frame_never_jumps_or_freezes() {
    toggle("Smooth", 1);
    toggle("Linear", 1);
}

// ---- random stress -------------------------------------------------------------

/// xorshift64*: deterministic, no dependency.
struct Rng(u64);
impl Rng {
    fn next(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in `0..1`.
    fn f(&mut self) -> f32 {
        (self.next() >> 40) as f32 / (1u64 << 24) as f32
    }
}

/// Every feature at once on the demo clips: blend space with root motion,
/// play-once, reverse speed from a variable, any-state, non-interruptible,
/// exit time, offset, zero duration, Empty states, an override and an
/// additive layer.
const DENSE: &str = r#"(
    variables: [(name: "speed", value: Float(0.0)), (name: "jump", value: Trigger), (name: "hit", value: Trigger),
                (name: "waving", value: Bool(false)), (name: "stance", value: Int(0))],
    masks: { "Upper": (entries: [(joint: "spine")]), "Legs": (entries: [(joint: "thigh.L"), (joint: "thigh.R", weight: 0.5)]) },
    layers: [
        (name: "base", initial: "Loco", states: [
            (name: "Loco", motion: BlendSpace1D(variable: "speed", samples: [("Idle", 0.0), ("Walk", 1.4), ("Run", 3.5)], root_motion: Extract)),
            (name: "Jump", motion: Clip((clip: "Jump", loop_mode: Once))),
            (name: "Hit", motion: Clip((clip: "Wave", speed: -1.5, loop_mode: Once))),
            (name: "Idle", motion: Clip((clip: "Idle", speed_variable: "speed", loop_mode: PingPong))),
            (name: "Nothing", motion: Empty),
        ], transitions: [
            (from: "*", to: "Hit", conditions: [Trigger("hit")], duration: 0.1, interruptible: false),
            (from: "Loco", to: "Jump", conditions: [Trigger("jump")], duration: 0.15, curve: Smooth),
            (from: "Jump", to: "Loco", conditions: [AtEnd], duration: 0.25),
            (from: "Hit", to: "Idle", conditions: [ExitTime(0.8)], duration: 0.2, offset: 0.5),
            (from: "Idle", to: "Loco", conditions: [Float(var: "speed", op: Gt, value: 0.5)], duration: 0.3),
            (from: "Loco", to: "Idle", conditions: [Float(var: "speed", op: Le, value: 0.1)], duration: 0),
            (from: "*", to: "Nothing", conditions: [Int(var: "stance", op: Eq, value: 3)], duration: 0.2),
            (from: "Nothing", to: "Loco", conditions: [Int(var: "stance", op: Ne, value: 3)], duration: 0.2),
        ]),
        (name: "upper", weight: 0.8, mask: "Upper", initial: "Rest", states: [(name: "Rest", motion: Empty), (name: "Wave", motion: Clip((clip: "Wave", loop_mode: Repeat)))],
         transitions: [
            (from: "Rest", to: "Wave", conditions: [Bool(var: "waving", value: true)], duration: 0.3),
            (from: "Wave", to: "Rest", conditions: [Bool(var: "waving", value: false)], duration: 0.4),
            (from: "Wave", to: "Rest", conditions: [ExitTime(3.0)], duration: 0),
        ]),
        (name: "add", weight: 0.5, mask: "Legs", blend: Additive, initial: "Off", states: [(name: "Off", motion: Empty), (name: "Nod", motion: Clip((clip: "Walk", loop_mode: Repeat)))],
         transitions: [
            (from: "Off", to: "Nod", conditions: [Int(var: "stance", op: Eq, value: 1)], duration: 0.2, curve: Smooth),
            (from: "Nod", to: "Off", conditions: [Int(var: "stance", op: Ne, value: 1)], duration: 0.2),
        ]),
    ],
)"#;

#[test]
fn a_thousand_random_frames_never_produce_nan_or_panic() {
    let (sk, clips) = support::demo_rig();
    let shipped = std::fs::read_to_string(std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron")).unwrap();
    for (name, text, seed) in [("character.sm.ron", shipped.as_str(), 0x9e37_79b9_7f4a_7c15u64), ("dense", DENSE, 42)] {
        let m = load(text, &sk, &clips);
        let mut rng = Rng(seed);
        let mut i = StateMachineInstance::new(&m);
        let mut ctx = StateMachineContext::new(&m, &sk);
        let mut pose = sk.rest_pose().to_vec();
        let mut events = EventBuffer::with_capacity(64);
        let (mut speed, mut transitions) = (0.0f32, 0);
        let has = |v: &str| m.variable_id(v).is_some();
        for frame in 0..1000 {
            speed = (speed + (rng.f() - 0.5) * 0.8).clamp(-1.0, 5.0);
            i.set_float(&m, "speed", speed).unwrap();
            if rng.f() < 0.05 {
                i.set_trigger(&m, "jump").unwrap();
            }
            if rng.f() < 0.08 {
                i.set_bool(&m, "waving", rng.f() < 0.5).unwrap();
            }
            if has("hit") && rng.f() < 0.03 {
                i.set_trigger(&m, "hit").unwrap();
            }
            if has("stance") && rng.f() < 0.05 {
                i.set_int(&m, "stance", (rng.next() % 5) as i32).unwrap();
            }
            let r = rng.f();
            let dt = if r < 0.05 { 0.0 } else if r < 0.08 { 0.5 } else if r < 0.12 { rng.f() * 0.2 } else { 1.0 / 60.0 };
            events.clear();
            let motion = i.update(&m, &sk, dt, &mut events);
            i.evaluate(&m, &sk, &mut ctx, &mut pose).unwrap();
            transitions += events.events().iter().filter(|e| matches!(e.kind, EventKind::TransitionStarted(_))).count();
            assert!(motion.translation.is_finite() && motion.rotation.is_finite(), "{name}: frame {frame}: root motion {motion:?}");
            for (j, t) in pose.iter().enumerate() {
                assert!(t.is_finite(), "{name}: frame {frame}: joint {} is {t:?}", sk.joint_names()[j]);
                assert!((t.rotation.length() - 1.0).abs() < 1e-3, "{name}: frame {frame}: joint {j} rotation not unit");
            }
            for layer in 0..m.layer_count() {
                let s = i.layer_status(layer).unwrap();
                assert!(m.state_name(layer, s.state).is_some() && s.normalized_time.is_finite());
                assert!(s.transition.map_or(true, |(_, p)| (0.0..=1.0).contains(&p)), "{name}: {s:?}");
            }
        }
        assert!(transitions > 20, "{name}: the run exercised only {transitions} transitions");
    }
}

//! Montage playback and events. The spec: each event fires exactly once each
//! time playback crosses it — forward, reverse, across loop wraps, with a time
//! step longer than the whole clip (once per lap), never while paused — and
//! reports the clip time it sits at. Crossings are half-open, `(p0, p1]`
//! forward and `[p1, p0)` in reverse, plus the start itself after play/seek.

mod support;

use support::*;
use tromotion_core::glam::Quat;
use tromotion_core::*;

const J: usize = 3;

/// Events at 0, 1/4, 1/2 and the end of a clip of `d` seconds.
fn quarters(d: f32) -> [(&'static str, f32); 4] {
    [("e0", 0.0), ("e25", 0.25 * d), ("e50", 0.5 * d), ("e100", d)]
}

fn clip_with(duration: f32, events: &[(&str, f32)], loop_mode: LoopMode) -> Clip {
    let mut raw = bend_clip(J, 5, duration).to_raw();
    raw.events = events.iter().map(|&(n, t)| ClipEvent::new(n, t)).collect();
    raw.loop_mode = loop_mode;
    raw.build(J).unwrap()
}

/// A clip whose pose differs from `bend_clip` at every time (rotation about X).
fn spin_clip(duration: f32, events: &[(&str, f32)]) -> Clip {
    let mut raw = RawClip::new("spin", duration);
    for joint in 0..J {
        let values = vec![Quat::from_rotation_x(1.0), Quat::from_rotation_x(2.0)];
        raw.rotations.push(RawTrack { joint, interpolation: Interpolation::Linear, times: vec![0.0, duration], values });
    }
    raw.events = events.iter().map(|&(n, t)| ClipEvent::new(n, t)).collect();
    raw.build(J).unwrap()
}

fn def(sections: Vec<MontageSection>, loop_mode: Option<LoopMode>) -> MontageDefinition {
    MontageDefinition { sections, loop_mode, root_motion: RootMotionMode::KeepInPose, root_joint: None }
}

fn section(clip: usize, start_seconds: f32, end_seconds: Option<f32>) -> MontageSection {
    MontageSection { clip, start_seconds, end_seconds }
}

struct Rig {
    skeleton: Skeleton,
    clips: Vec<Clip>,
    montage: Montage,
    player: MontagePlayer,
    buf: EventBuffer,
    log: Vec<FiredEvent>,
}

impl Rig {
    fn new(clips: Vec<Clip>, definition: MontageDefinition) -> Self {
        let skeleton = chain(J);
        let montage = Montage::new(definition, &skeleton, &clips).unwrap();
        Self { skeleton, clips, montage, player: MontagePlayer::new(), buf: EventBuffer::with_capacity(1024), log: Vec::new() }
    }
    fn single(clip: Clip, loop_mode: Option<LoopMode>) -> Self {
        Self::new(vec![clip], def(vec![MontageSection::clip(0)], loop_mode))
    }
    fn play(&mut self) {
        self.player.play(&self.montage);
    }
    /// One update; returns its events (also appended to `log`).
    fn step(&mut self, dt: f32) -> Vec<FiredEvent> {
        self.buf.clear();
        self.player.update(&self.montage, &self.skeleton, &self.clips, dt, &mut self.buf);
        assert_eq!(self.buf.dropped(), 0);
        self.log.extend_from_slice(self.buf.events());
        self.buf.events().to_vec()
    }
    /// Steps until the playhead has moved more than `distance` seconds (or a
    /// play-once montage has finished).
    fn run(&mut self, distance: f64, mut dt: impl FnMut() -> f32) {
        let start = self.player.playhead_seconds();
        while (self.player.playhead_seconds() - start).abs() <= distance && !self.player.is_finished() {
            self.step(dt());
        }
    }
    fn time(&self) -> f64 {
        self.player.time_seconds(&self.montage)
    }
    fn pose(&self) -> Vec<JointTransform> {
        let mut out = self.skeleton.rest_pose().to_vec();
        let mut ctx = SamplingContext::new(16);
        self.player.evaluate(&self.montage, &self.skeleton, &self.clips, &mut ctx, &mut out).unwrap();
        out
    }
}

fn names(events: &[FiredEvent]) -> Vec<&str> {
    events.iter().map(|e| e.kind.name()).collect()
}

fn count(events: &[FiredEvent], name: &str) -> usize {
    events.iter().filter(|e| e.kind.name() == name).count()
}

/// Every clip event reports its own clip time and section.
fn check_clip_times(events: &[FiredEvent], table: &[(&str, f32, u16)]) {
    for e in events {
        if let EventKind::Clip(name) = &e.kind {
            let &(_, t, s) = table.iter().find(|(n, ..)| n == &&**name).unwrap();
            assert_eq!((e.clip_time_seconds, e.section), (t, s), "{name}");
        }
    }
}

fn quarter_table(d: f32) -> Vec<(&'static str, f32, u16)> {
    quarters(d).map(|(n, t)| (n, t, 0)).to_vec()
}

fn close(a: &[JointTransform], b: &[JointTransform]) -> bool {
    a.iter().zip(b).all(|(a, b)| (a.translation - b.translation).length() < 1e-4 && a.rotation.dot(b.rotation).abs() > 1.0 - 1e-5)
}

/// Pseudo-random steps between 1 ms and 50 ms.
fn jitter(seed: u64) -> impl FnMut() -> f32 {
    let mut s = seed;
    move || {
        s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        0.001 + 0.049 * ((s >> 40) as f32 / (1u64 << 24) as f32)
    }
}

/// `started`, then per lap the events in time order with `looped` at each
/// wrap, ending with the first event of the lap just entered.
fn lap_sequence(laps: usize, lap: &[&'static str], entered: &[&'static str]) -> Vec<&'static str> {
    let mut v = vec!["started"];
    for _ in 0..laps {
        v.extend_from_slice(lap);
        v.push("looped");
    }
    v.extend_from_slice(entered);
    v
}

const FORWARD: [&str; 4] = ["e0", "e25", "e50", "e100"];
const BACKWARD: [&str; 4] = ["e100", "e50", "e25", "e0"];

#[test]
fn montage_new_rejects_invalid_definitions() {
    let sk = chain(J);
    let clips = vec![clip_with(1.0, &[], LoopMode::Once)];
    let err = |d: MontageDefinition| Montage::new(d, &sk, &clips).unwrap_err();
    assert_eq!(err(def(vec![], None)), MontageError::NoSections);
    assert_eq!(err(def(vec![MontageSection::clip(0), MontageSection::clip(3)], None)), MontageError::ClipOutOfRange { section: 1, clip: 3, clip_count: 1 });
    let bad = [(0.5, Some(0.5)), (0.6, Some(0.4)), (0.0, Some(1.5)), (-0.1, None), (f32::NAN, None), (0.0, Some(f32::NAN)), (1.0, None), (0.0, Some(f32::INFINITY)), (0.0, Some(-0.5))];
    for (start, end) in bad {
        let e = err(def(vec![MontageSection::clip(0), section(0, start, end)], None));
        assert!(matches!(e, MontageError::BadRange { section: 1, .. }), "{start}..{end:?}: {e:?}");
    }
    // Clips built for another joint count.
    let other = vec![clips[0].clone(), bend_clip(2, 3, 1.0)];
    let e = Montage::new(def(vec![MontageSection::clip(0), MontageSection::clip(1)], None), &sk, &other).unwrap_err();
    assert_eq!(e, MontageError::SkeletonMismatch { clip: "bend".into(), clip_joints: 2, skeleton_joints: 3 });
    // Unknown root joint: the error lists the valid names.
    let mut d = MontageDefinition::single(0);
    d.root_joint = Some("hips".into());
    let e = err(d.clone());
    assert_eq!(e, MontageError::UnknownRootJoint { name: "hips".into(), valid: vec!["j0".into(), "j1".into(), "j2".into()] });
    let msg = e.to_string();
    assert!(msg.contains("'hips'") && msg.contains("j0, j1, j2"), "{msg}");
    d.root_joint = Some("j1".into());
    assert_eq!(Montage::new(d, &sk, &clips).unwrap().root_joint(), Some(1));
}

fn curve(name: &str, interpolation: Interpolation, times: &[f32], values: &[f32]) -> RawFloatCurve {
    RawFloatCurve { name: name.into(), interpolation, times: times.to_vec(), values: values.to_vec() }
}

#[test]
fn clip_rejects_bad_events_and_curves() {
    let base = bend_clip(J, 3, 1.0).to_raw();
    let with_events = |events: &[(&str, f32)]| {
        let mut raw = base.clone();
        raw.events = events.iter().map(|&(n, t)| ClipEvent::new(n, t)).collect();
        raw.build(J)
    };
    assert!(with_events(&[("start", 0.0), ("end", 1.0)]).is_ok());
    for (events, index) in [(&[("late", 1.01)][..], 0), (&[("neg", -0.1)], 0), (&[("nan", f32::NAN)], 0), (&[("", 0.5)], 0), (&[("ok", 0.1), ("inf", f32::INFINITY)], 1)] {
        let e = with_events(events).unwrap_err();
        assert!(matches!(&e, ClipError::BadEvent { index: i, .. } if *i == index), "{events:?}: {e:?}");
    }
    let with_curves = |curves: Vec<RawFloatCurve>| {
        let mut raw = base.clone();
        raw.curves = curves;
        raw.build(J)
    };
    let good = curve("foot_plant", Interpolation::Linear, &[0.0, 1.0], &[0.0, 1.0]);
    assert!(with_curves(vec![good.clone()]).is_ok());
    let bad = [
        // Key times: repeated, decreasing, negative, NaN, none.
        vec![curve("c", Interpolation::Linear, &[0.0, 0.5, 0.5], &[0.0; 3])],
        vec![curve("c", Interpolation::Linear, &[0.5, 0.2], &[0.0; 2])],
        vec![curve("c", Interpolation::Linear, &[-0.1, 0.5], &[0.0; 2])],
        vec![curve("c", Interpolation::Step, &[f32::NAN], &[0.0])],
        vec![curve("c", Interpolation::Step, &[], &[])],
        // Values: wrong count (linear, cubic), NaN. Then an empty and a duplicate name.
        vec![curve("c", Interpolation::Linear, &[0.0, 1.0], &[0.0; 3])],
        vec![curve("c", Interpolation::CubicSpline, &[0.0, 1.0], &[0.0; 2])],
        vec![curve("c", Interpolation::Linear, &[0.0, 1.0], &[0.0, f32::NAN])],
        vec![curve("", Interpolation::Linear, &[0.0], &[0.0])],
    ];
    for curves in bad {
        let e = with_curves(curves.clone()).unwrap_err();
        assert!(matches!(e, ClipError::BadCurve { .. }), "{curves:?}: {e:?}");
    }
    let e = with_curves(vec![good.clone(), good]).unwrap_err();
    assert!(matches!(&e, ClipError::BadCurve { curve, .. } if curve == "foot_plant"), "duplicate: {e:?}");
}

#[test]
fn once_forward_fires_each_event_once_then_holds() {
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Once), None);
    rig.play();
    let first = rig.step(1.0 / 60.0);
    assert_eq!(names(&first), ["started", "e0"]);
    assert_eq!(first[0].clip_time_seconds, 0.0);
    let mut steps = 1;
    while !rig.player.is_finished() {
        let p0 = rig.player.playhead_seconds();
        let events = rig.step(1.0 / 60.0);
        let p1 = rig.player.playhead_seconds();
        // Each event fires in the update whose step crosses it.
        for e in events.iter().filter(|e| matches!(e.kind, EventKind::Clip(_))) {
            let u = e.clip_time_seconds as f64;
            assert!(p0 < u && u <= p1, "{e:?} fired in ({p0}, {p1}]");
        }
        steps += 1;
        assert!(steps <= 61, "never finished");
    }
    assert_eq!(names(&rig.log), ["started", "e0", "e25", "e50", "e100", "ended"]);
    check_clip_times(&rig.log, &quarter_table(1.0));
    let ended = rig.log.last().unwrap();
    assert_eq!((ended.clip_time_seconds, ended.section), (1.0, 0));
    // After the end: nothing fires, the time and pose hold the last frame.
    let last = sample_fresh(&rig.skeleton, &rig.clips[0], 1.0, LoopMode::Once);
    for _ in 0..60 {
        assert!(rig.step(1.0 / 60.0).is_empty());
        assert!(rig.player.is_finished());
        assert_eq!((rig.time(), rig.player.playhead_seconds()), (1.0, 1.0));
        assert!(close(&rig.pose(), &last));
    }
    assert!(rig.step(10.0).is_empty());
}

#[test]
fn repeat_fires_each_event_once_per_lap_at_any_frame_rate() {
    for d in [1.0f32, 0.7] {
        let steps: [Box<dyn FnMut() -> f32>; 4] = [Box::new(|| 1.0 / 30.0), Box::new(|| 1.0 / 60.0), Box::new(|| 1.0 / 144.0), Box::new(jitter(7))];
        for (label, dt) in ["30 fps", "60 fps", "144 fps", "jitter"].into_iter().zip(steps) {
            let mut rig = Rig::single(clip_with(d, &quarters(d), LoopMode::Repeat), None);
            rig.play();
            // Stop just past the 5th wrap (a step is shorter than 0.25 d).
            rig.run(5.0 * d as f64, dt);
            // e0 fires at the start and at each of the 5 wraps; the rest once per lap.
            let expected = lap_sequence(5, &FORWARD, &["e0"]);
            assert_eq!(names(&rig.log), expected, "{d} s, {label}");
            assert_eq!((count(&rig.log, "e0"), count(&rig.log, "e25"), count(&rig.log, "e100"), count(&rig.log, "looped")), (6, 5, 5, 5));
            check_clip_times(&rig.log, &quarter_table(d));
            assert!(rig.time() < 0.25 * d as f64);
        }
    }
}

#[test]
fn steps_of_exactly_one_lap_never_skip_or_double_an_event() {
    // The playhead lands within rounding of every wrap.
    for d in [0.1f32, 0.3, 0.7, 1.0 / 3.0, 1.1, 2.9] {
        for speed in [1.0f32, -1.0] {
            let mut rig = Rig::single(clip_with(d, &quarters(d), LoopMode::Repeat), None);
            rig.player.set_speed(speed);
            rig.play();
            for _ in 0..200 {
                rig.step(d);
            }
            rig.step(0.1 * d);
            let (start, end) = if speed > 0.0 { ("e0", "e100") } else { ("e100", "e0") };
            let got = [start, "e25", "e50", end, "looped"].map(|n| count(&rig.log, n));
            assert_eq!(got, [201, 200, 200, 200, 200], "{d} s, speed {speed}");
        }
    }
}

#[test]
fn reverse_fires_in_reverse_order_once_per_lap() {
    // Repeat: from the end, 5 laps down (e100 fires at the start and each wrap).
    let steps: [Box<dyn FnMut() -> f32>; 2] = [Box::new(|| 1.0 / 60.0), Box::new(jitter(3))];
    for dt in steps {
        let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Repeat), None);
        rig.player.set_speed(-1.0);
        rig.play();
        rig.run(5.0, dt);
        assert_eq!(names(&rig.log), lap_sequence(5, &BACKWARD, &["e100"]));
        check_clip_times(&rig.log, &quarter_table(1.0));
    }

    // Once: from the end to 0, then Ended.
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Once), None);
    rig.player.set_speed(-1.0);
    rig.play();
    assert_eq!(rig.time(), 1.0);
    rig.run(2.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "e100", "e50", "e25", "e0", "ended"]);
    check_clip_times(&rig.log, &quarter_table(1.0));
    let ended = rig.log.last().unwrap();
    assert_eq!((ended.clip_time_seconds, ended.section), (0.0, 0));
    assert!(rig.player.is_finished());
    assert_eq!(rig.time(), 0.0);
}

#[test]
fn a_step_longer_than_the_clip_fires_once_per_lap_crossed() {
    let d = 1.0f32;
    let table = quarters(d);
    let mut rig = Rig::single(clip_with(d, &table, LoopMode::Repeat), None);
    rig.play();
    let events = rig.step(3.5 * d);
    // From [0, 3.5 d]: an event at t fires at t, t + d, ... up to 3.5 d.
    for (name, t) in table {
        let laps = ((3.5 * d - t) / d).floor() as usize + 1;
        assert_eq!(count(&events, name), laps, "{name}");
    }
    assert_eq!(names(&events), lap_sequence(3, &FORWARD, &["e0", "e25", "e50"]));
    assert_eq!(count(&events, "looped"), 3);
    check_clip_times(&events, &quarter_table(d));
    assert_eq!(rig.time(), 0.5);
    // (3.5 d, 7 d]: the event at 3.5 d does not fire again.
    let events = rig.step(3.5 * d);
    let got = ["e0", "e25", "e50", "e100", "looped"].map(|n| count(&events, n));
    assert_eq!(got, [4, 3, 3, 4, 4]);

    // Reverse: from the end down to -2.5 d, in reverse time order.
    let mut rig = Rig::single(clip_with(d, &table, LoopMode::Repeat), None);
    rig.player.set_speed(-1.0);
    rig.play();
    let events = rig.step(3.5 * d);
    assert_eq!(names(&events), lap_sequence(3, &BACKWARD, &["e100", "e50"]));
    assert_eq!(rig.time(), 0.5);
}

#[test]
fn ping_pong_fires_each_event_once_per_leg() {
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::PingPong), None);
    rig.play();
    // Two full periods (4 legs), stopping just past the last turn.
    rig.run(4.0, || 1.0 / 60.0);
    let out = ["e25", "e50", "e100"];
    let back = ["e50", "e25"];
    // A turn touches an end event once: it fires once, not once per leg.
    let mut expected = vec!["started", "e0"];
    for _ in 0..2 {
        expected.extend(out);
        expected.push("looped");
        expected.extend(back);
        expected.extend(["looped", "e0"]);
    }
    assert_eq!(names(&rig.log), expected);
    let got = ["e0", "e25", "e50", "e100", "looped"].map(|n| count(&rig.log, n));
    assert_eq!(got, [3, 4, 4, 2, 4]);
    check_clip_times(&rig.log, &quarter_table(1.0));
    assert!(rig.time() < 0.05);

    // Steps of exactly one leg, both ways: every turn lands within rounding.
    for d in [0.3f32, 0.7, 1.0] {
        for speed in [1.0f32, -1.0] {
            let mut rig = Rig::single(clip_with(d, &quarters(d), LoopMode::PingPong), None);
            rig.player.set_speed(speed);
            rig.play();
            for _ in 0..200 {
                rig.step(d);
            }
            rig.step(0.1 * d);
            let (start, end) = if speed > 0.0 { ("e0", "e100") } else { ("e100", "e0") };
            let got = [start, "e25", "e50", end, "looped"].map(|n| count(&rig.log, n));
            assert_eq!(got, [101, 200, 200, 100, 200], "{d} s, speed {speed}");
        }
    }
    // Half-way through the return leg the time runs backwards.
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::PingPong), None);
    rig.play();
    rig.step(1.5);
    assert_eq!(rig.time(), 0.5);
}

#[test]
fn pause_speed_zero_and_stop() {
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Once), None);
    rig.play();
    rig.run(0.3, || 1.0 / 60.0);
    let t = rig.time();
    rig.player.pause();
    assert_eq!(rig.player.state(), PlaybackState::Paused);
    for _ in 0..100 {
        assert!(rig.step(1.0 / 60.0).is_empty());
    }
    assert_eq!(rig.time(), t);
    rig.play();
    assert_eq!((rig.player.state(), rig.time()), (PlaybackState::Playing, t));
    rig.run(1.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "e0", "e25", "e50", "e100", "ended"]);

    // Speed 0 freezes time and events; speed 1 continues.
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Repeat), None);
    rig.play();
    rig.run(0.2, || 1.0 / 60.0);
    let t = rig.time();
    rig.player.set_speed(0.0);
    for _ in 0..100 {
        assert!(rig.step(0.05).is_empty());
    }
    assert_eq!(rig.time(), t);
    rig.player.set_speed(1.0);
    rig.run(1.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "e0", "e25", "e50", "e100", "looped", "e0"]);

    // Stop rewinds; playing again starts over with `started`.
    rig.player.stop();
    assert_eq!((rig.player.state(), rig.time(), rig.player.is_finished()), (PlaybackState::Stopped, 0.0, false));
    assert!(rig.step(0.1).is_empty());
    rig.play();
    assert_eq!(names(&rig.step(0.1)), ["started", "e0"]);
}

#[test]
fn seek_skips_events_and_fires_at_the_target() {
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Once), None);
    rig.play();
    assert_eq!(names(&rig.step(0.1)), ["started", "e0"]);
    rig.player.seek(&rig.montage, 0.5);
    assert_eq!(rig.time(), 0.5);
    assert_eq!(names(&rig.step(0.01)), ["e50"]);
    // Back to before e25: nothing between, and the target holds no event.
    rig.player.seek(&rig.montage, 0.2);
    assert!(rig.step(0.01).is_empty());
    assert_eq!(names(&rig.step(0.05)), ["e25"]);
    // A seek while paused fires on the first update after resuming.
    rig.player.pause();
    rig.player.seek(&rig.montage, 0.25);
    assert!(rig.step(0.01).is_empty());
    rig.play();
    assert_eq!(names(&rig.step(0.01)), ["e25"]);
    // Seeking onto the end event: it fires, then the montage ends.
    rig.player.seek(&rig.montage, 1.0);
    assert_eq!(names(&rig.step(0.01)), ["e100", "ended"]);
    assert!(rig.player.is_finished());

    // Repeat: a seek resets the lap, events resume from the target.
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Repeat), None);
    rig.play();
    rig.run(2.3, || 1.0 / 60.0);
    rig.player.seek(&rig.montage, 0.5);
    assert_eq!(names(&rig.step(0.01)), ["e50"]);
    assert!((rig.time() - 0.51).abs() < 1e-6);
}

#[test]
fn two_section_montage_fires_both_and_loops_as_a_whole() {
    let a = [("a0", 0.0), ("a50", 0.5), ("a100", 1.0)];
    let b = [("b0", 0.0), ("b25", 0.25), ("b50", 0.5)];
    let clips = || vec![clip_with(1.0, &a, LoopMode::Once), spin_clip(0.5, &b)];
    let sections = vec![MontageSection::clip(0), MontageSection::clip(1)];
    let table = [("a0", 0.0, 0), ("a50", 0.5, 0), ("a100", 1.0, 0), ("b0", 0.0, 1), ("b25", 0.25, 1), ("b50", 0.5, 1)];
    let mut rig = Rig::new(clips(), def(sections.clone(), Some(LoopMode::Repeat)));
    assert_eq!(rig.montage.duration_seconds(), 1.5);
    rig.play();
    let mut wrapped = false;
    while rig.player.playhead_seconds() <= 3.0 {
        rig.step(1.0 / 60.0);
        // The pose comes from the section under the playhead.
        let (t, p) = (rig.time(), rig.player.playhead_seconds());
        assert!((t - (p - 1.5 * (p / 1.5).floor())).abs() < 1e-9, "time {t} at playhead {p}");
        let (clip, ct, other) = if t < 1.0 { (0, t, 1) } else { (1, t - 1.0, 0) };
        let expected = sample_fresh(&rig.skeleton, &rig.clips[clip], ct as f32, LoopMode::Once);
        assert!(close(&rig.pose(), &expected), "time {t}");
        assert!(!close(&rig.pose(), &sample_fresh(&rig.skeleton, &rig.clips[other], ct as f32, LoopMode::Once)));
        wrapped |= p > 1.5 && t < 0.02 && clip == 0;
    }
    assert!(wrapped, "clip A right after the wrap");
    let lap = ["a0", "a50", "a100", "b0", "b25", "b50"];
    assert_eq!(names(&rig.log), lap_sequence(2, &lap, &["a0"]));
    check_clip_times(&rig.log, &table);

    // Play once: Ended at the end of the second section.
    let mut rig = Rig::new(clips(), def(sections, Some(LoopMode::Once)));
    rig.play();
    rig.run(2.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "a0", "a50", "a100", "b0", "b25", "b50", "ended"]);
    let ended = rig.log.last().unwrap();
    assert_eq!((ended.clip_time_seconds, ended.section), (0.5, 1));
}

#[test]
fn compressed_montage_follows_the_exact_one_across_sections() {
    let a = [("a0", 0.0)];
    let clips = vec![clip_with(1.0, &a, LoopMode::Once), spin_clip(0.5, &[])];
    let settings = CompressionSettings::default();
    let compressed: Vec<CompressedClip> = clips.iter().map(|c| compress_clip(c, &chain(J), &settings).unwrap().0).collect();
    let mut rig = Rig::new(clips, def(vec![MontageSection::clip(0), MontageSection::clip(1)], Some(LoopMode::Repeat)));
    rig.play();
    let mut models = (vec![glam::Mat4::IDENTITY; J], vec![glam::Mat4::IDENTITY; J]);
    let (mut worst, mut frames) = (0.0f32, 0);
    while rig.player.playhead_seconds() <= 3.0 {
        rig.step(1.0 / 60.0);
        let exact = rig.pose();
        let mut packed = rig.skeleton.rest_pose().to_vec();
        rig.player.evaluate_compressed(&rig.montage, &rig.skeleton, &compressed, &mut packed).unwrap();
        LocalToModelJob { skeleton: &rig.skeleton, input: &exact, output: &mut models.0 }.run().unwrap();
        LocalToModelJob { skeleton: &rig.skeleton, input: &packed, output: &mut models.1 }.run().unwrap();
        for (x, y) in models.0.iter().zip(&models.1) {
            worst = worst.max(x.w_axis.truncate().distance(y.w_axis.truncate()));
        }
        frames += 1;
    }
    assert!(frames > 150);
    assert!(worst <= settings.precision_m, "compressed montage {worst} m from the exact one");
    // Too few compressed clips: a typed error, not a panic.
    let err = rig.player.evaluate_compressed(&rig.montage, &rig.skeleton, &compressed[..0], &mut rig.skeleton.rest_pose().to_vec()).unwrap_err();
    assert!(matches!(err, JobError::LengthMismatch { what: "montage clip list", .. }), "{err:?}");
}

#[test]
fn sub_range_section_fires_only_its_events_with_clip_times() {
    let c = [("c20", 0.2), ("c60", 0.6), ("c140", 1.4), ("c190", 1.9)];
    let clips = vec![clip_with(2.0, &c, LoopMode::Once), clip_with(1.0, &quarters(1.0), LoopMode::Once)];
    let mut rig = Rig::new(clips, def(vec![section(0, 0.5, Some(1.5)), MontageSection::clip(1)], None));
    assert_eq!(rig.montage.duration_seconds(), 2.0);
    rig.play();
    let first = rig.step(0.1);
    assert_eq!(first[0].clip_time_seconds, 0.5, "started at the section start");
    assert!(close(&rig.pose(), &sample_fresh(&rig.skeleton, &rig.clips[0], 0.6, LoopMode::Once)));
    rig.run(3.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "c60", "c140", "e0", "e25", "e50", "e100", "ended"]);
    let mut table = vec![("c60", 0.6, 0), ("c140", 1.4, 0)];
    table.extend(quarters(1.0).iter().map(|&(n, t)| (n, t, 1)));
    check_clip_times(&rig.log, &table);
}

#[test]
fn montage_loop_mode_overrides_the_clip() {
    let sk = chain(J);
    let repeat = vec![clip_with(1.0, &quarters(1.0), LoopMode::Repeat)];
    let once = vec![clip_with(1.0, &quarters(1.0), LoopMode::Once)];
    assert_eq!(Montage::new(MontageDefinition::single(0), &sk, &repeat).unwrap().loop_mode(), LoopMode::Repeat);
    let mixed = vec![repeat[0].clone(), once[0].clone()];
    let m = Montage::new(def(vec![MontageSection::clip(0), MontageSection::clip(1)], None), &sk, &mixed).unwrap();
    assert_eq!(m.loop_mode(), LoopMode::Repeat, "the first clip's setting");

    let mut rig = Rig::single(repeat[0].clone(), Some(LoopMode::Once));
    assert_eq!(rig.montage.loop_mode(), LoopMode::Once);
    rig.play();
    rig.run(3.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "e0", "e25", "e50", "e100", "ended"]);
    assert!(rig.player.is_finished());

    let mut rig = Rig::single(once[0].clone(), Some(LoopMode::Repeat));
    rig.play();
    rig.run(3.0, || 1.0 / 60.0);
    assert_eq!((count(&rig.log, "looped"), count(&rig.log, "ended"), count(&rig.log, "e50")), (3, 0, 3));
    assert!(!rig.player.is_finished());
}

#[test]
fn event_buffer_never_grows_past_its_capacity() {
    let mut rig = Rig::single(clip_with(1.0, &quarters(1.0), LoopMode::Repeat), None);
    rig.play();
    let mut twin = rig.player;
    let mut all = EventBuffer::with_capacity(64);
    twin.update(&rig.montage, &rig.skeleton, &rig.clips, 3.5, &mut all);
    assert_eq!((all.len(), all.dropped()), (19, 0));
    let mut small = EventBuffer::with_capacity(3);
    rig.player.update(&rig.montage, &rig.skeleton, &rig.clips, 3.5, &mut small);
    assert_eq!((small.len(), small.dropped()), (3, 16));
    assert_eq!(small.events(), &all.events()[..3], "the first events are kept");
    // Without a clear it stays full and keeps counting.
    rig.player.update(&rig.montage, &rig.skeleton, &rig.clips, 3.5, &mut small);
    assert_eq!((small.len(), small.dropped()), (3, 16 + 18));
    small.clear();
    assert_eq!((small.len(), small.dropped(), small.is_empty()), (0, 0, true));
    rig.player.update(&rig.montage, &rig.skeleton, &rig.clips, 0.3, &mut small);
    assert_eq!(names(small.events()), ["e25"], "(7.0, 7.3]");
}

fn curve_clip() -> RawClip {
    let mut raw = bend_clip(J, 3, 1.0).to_raw();
    raw.events = quarters(1.0).iter().map(|&(n, t)| ClipEvent::new(n, t)).collect();
    raw.curves = vec![
        curve("foot_plant", Interpolation::Linear, &[0.0, 0.5, 1.0], &[0.0, 1.0, 0.0]),
        curve("phase", Interpolation::Step, &[0.0, 0.3, 0.8], &[1.0, 2.0, 3.0]),
    ];
    raw.loop_mode = LoopMode::Repeat;
    raw
}

#[test]
fn float_curves_sample_and_survive_subclips() {
    let raw = curve_clip();
    let clip = raw.build(J).unwrap();
    let foot = clip.curve_index("foot_plant").unwrap();
    let phase = clip.curve_index("phase").unwrap();
    assert_eq!((foot, phase, clip.curve_index("nope")), (0, 1, None));
    let (foot, phase) = (&clip.curves()[foot], &clip.curves()[phase]);
    assert_eq!((foot.name(), phase.name()), ("foot_plant", "phase"));
    for (t, v) in [(-1.0, 0.0), (0.0, 0.0), (0.25, 0.5), (0.5, 1.0), (0.6, 0.8), (0.75, 0.5), (1.0, 0.0), (2.0, 0.0)] {
        assert!((foot.sample(t) - v).abs() < 1e-6, "foot_plant({t}) = {}, want {v}", foot.sample(t));
    }
    for (t, v) in [(-0.5, 1.0), (0.0, 1.0), (0.29, 1.0), (0.3, 2.0), (0.5, 2.0), (0.79, 2.0), (0.8, 3.0), (1.0, 3.0), (5.0, 3.0)] {
        assert_eq!(phase.sample(t), v, "phase({t})");
    }
    // A sub-clip keeps its curves and in-range events, rebased to its start.
    let sub_raw = raw.subclip_by_time("middle", 0.25, 0.75).unwrap();
    assert_eq!(sub_raw.events, vec![ClipEvent::new("e25", 0.0), ClipEvent::new("e50", 0.25)]);
    assert_eq!(sub_raw.loop_mode, LoopMode::Repeat);
    let sub = sub_raw.build(J).unwrap();
    assert_eq!(sub.curves().len(), 2);
    for k in 0..50 {
        let t = 0.003 + 0.01 * k as f32;
        for name in ["foot_plant", "phase"] {
            let (a, b) = (&sub.curves()[sub.curve_index(name).unwrap()], &clip.curves()[clip.curve_index(name).unwrap()]);
            assert!((a.sample(t) - b.sample(t + 0.25)).abs() < 1e-5, "{name} at {t}");
        }
    }
    assert!((sub.curves()[0].sample(0.0) - 0.5).abs() < 1e-6 && (sub.curves()[0].sample(0.5) - 0.5).abs() < 1e-6);
    // Its events fire on a montage at their rebased times.
    let mut rig = Rig::single(sub, Some(LoopMode::Once));
    rig.play();
    rig.run(1.0, || 1.0 / 60.0);
    assert_eq!(names(&rig.log), ["started", "e25", "e50", "ended"]);
    check_clip_times(&rig.log, &[("e25", 0.0, 0), ("e50", 0.25, 0)]);
}

#[test]
fn definitions_and_clips_round_trip_through_serde() {
    let definition = MontageDefinition {
        sections: vec![section(0, 0.25, Some(0.75)), MontageSection::clip(1)],
        loop_mode: Some(LoopMode::PingPong),
        root_motion: RootMotionMode::Extract,
        root_joint: Some("j0".into()),
    };
    let json = serde_json::to_string(&definition).unwrap();
    assert_eq!(serde_json::from_str::<MontageDefinition>(&json).unwrap(), definition);
    // Omitted fields take their defaults.
    let minimal: MontageDefinition = serde_json::from_str(r#"{"sections":[{"clip":1}]}"#).unwrap();
    assert_eq!(minimal, def(vec![MontageSection::clip(1)], None));

    let raw = curve_clip();
    let json = serde_json::to_string(&raw).unwrap();
    assert!(json.contains("foot_plant") && json.contains("e25"));
    assert_eq!(serde_json::from_str::<RawClip>(&json).unwrap(), raw);
    let clip = raw.build(J).unwrap();
    let back: Clip = serde_json::from_str(&serde_json::to_string(&clip).unwrap()).unwrap();
    assert_eq!(back, clip);
    assert_eq!((back.events(), back.curves()), (clip.events(), clip.curves()));
}

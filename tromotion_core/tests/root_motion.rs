//! Root-motion extraction and frame-rate independence of montage playback.
//!
//! Fixtures: the demo character's "Walk" (1.0 s, root +1.4 m Z per cycle),
//! "Run" (0.7 s, +2.45 m) and "Jump" (CUBICSPLINE), and a synthetic clip whose
//! root walks a curve (90° of yaw per lap), bobs vertically and rolls.

mod support;

use std::f64::consts::TAU;
use std::sync::OnceLock;
use support::*;
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

type Motion = RootMotion<GlamBackend>;

// ------------------------------------------------------------- reference math

/// A horizontal motion in f64 (x, z, yaw about +Y): the ground truth.
#[derive(Clone, Copy, Debug)]
struct M64 {
    x: f64,
    z: f64,
    yaw: f64,
}

impl M64 {
    const ID: M64 = M64 { x: 0.0, z: 0.0, yaw: 0.0 };
    fn new(x: f64, z: f64, yaw: f64) -> Self {
        M64 { x, z, yaw }
    }
    /// The f32 motion, read exactly.
    fn of(m: &Motion) -> Self {
        let q = m.rotation;
        M64::new(m.translation.x as f64, m.translation.z as f64, 2.0 * (q.y as f64).atan2(q.w as f64))
    }
    fn then(self, n: M64) -> M64 {
        let (s, c) = self.yaw.sin_cos();
        M64::new(self.x + c * n.x + s * n.z, self.z - s * n.x + c * n.z, self.yaw + n.yaw)
    }
    fn inverse(self) -> M64 {
        let (s, c) = self.yaw.sin_cos();
        M64::new(-(c * self.x - s * self.z), -(s * self.x + c * self.z), -self.yaw)
    }
    fn pow(self, n: i64) -> M64 {
        let step = if n < 0 { self.inverse() } else { self };
        (0..n.unsigned_abs()).fold(M64::ID, |a, _| a.then(step))
    }
}

fn wrap(a: f64) -> f64 {
    a - TAU * (a / TAU).round()
}

/// Max of the x / z / yaw errors (yaw modulo a turn).
fn err(got: &Motion, want: M64) -> f64 {
    assert_eq!(got.translation.y, 0.0, "root motion must be horizontal: {got:?}");
    err_of(M64::of(got), want)
}

fn err_of(g: M64, want: M64) -> f64 {
    (g.x - want.x).abs().max((g.z - want.z).abs()).max(wrap(g.yaw - want.yaw).abs())
}

fn assert_near(got: &Motion, want: M64, tol: f64, what: &str) -> f64 {
    let e = err(got, want);
    assert!(e <= tol, "{what}: got {got:?}, want {want:?}, error {e:e} > {tol:e}");
    e
}

fn motion(x: f32, z: f32, yaw: f32) -> Motion {
    RootMotion { translation: Vec3::new(x, 0.0, z), rotation: Quat::from_rotation_y(yaw) }
}

/// Angle between two rotations (sign-agnostic, accurate for small angles).
fn angle(a: Quat, b: Quat) -> f32 {
    let r = a.conjugate() * b;
    2.0 * r.xyz().length().atan2(r.w.abs())
}

fn transform_diff(a: &JointTransform, b: &JointTransform) -> f32 {
    let t = (a.translation - b.translation).abs().max_element();
    let s = (a.scale - b.scale).abs().max_element();
    t.max(s).max(angle(a.rotation, b.rotation))
}

/// Worst error seen per measurement, printed at the end of a test.
#[derive(Default)]
struct Worst(Vec<(String, f64)>);
impl Worst {
    fn add(&mut self, what: &str, e: f64) {
        match self.0.iter_mut().find(|(w, _)| w == what) {
            Some((_, v)) => *v = v.max(e),
            None => self.0.push((what.into(), e)),
        }
    }
}
impl Drop for Worst {
    fn drop(&mut self) {
        for (w, e) in &self.0 {
            println!("worst {w}: {e:.3e}");
        }
    }
}

// ------------------------------------------------------------------- fixtures

struct Rig {
    skeleton: Skeleton,
    clips: Vec<Clip>,
}

fn demo() -> &'static Rig {
    static DEMO: OnceLock<Rig> = OnceLock::new();
    DEMO.get_or_init(|| {
        let import = import_file::<GlamBackend>(demo_character(), &ImportOptions::default()).expect("demo character");
        let skeleton = import.skeletons.into_iter().next().unwrap().skeleton;
        Rig { skeleton, clips: import.clips.into_iter().map(|c| c.clip).collect() }
    })
}

/// Synthetic turning walk: duration, yaw per lap, arc radius, start pose.
const TURN_D: f32 = 0.8;
const TURN_YAW: f64 = std::f64::consts::FRAC_PI_2;
const TURN_R: f64 = 0.75;
const START: [f32; 3] = [0.3, 0.1, -0.2];
const START_YAW: f32 = 0.35;

/// The turn clip's root motion from its start to `t` (start frame), analytic.
fn turn_motion(t: f64) -> M64 {
    let phi = TURN_YAW * t / TURN_D as f64;
    M64::new(TURN_R * (1.0 - phi.cos()), TURN_R * phi.sin(), phi)
}

fn turning() -> &'static Rig {
    static TURN: OnceLock<Rig> = OnceLock::new();
    TURN.get_or_init(|| {
        let mut raw = RawSkeleton::new();
        let root = raw.add_joint("root", None, JointTransform::identity());
        raw.add_joint("hips", Some(root), JointTransform::from_arrays([0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
        let skeleton = raw.build().unwrap();
        let times: Vec<f32> = (0..=32).map(|k| TURN_D * k as f32 / 32.0).collect();
        let phase = |t: f32| std::f32::consts::TAU * t / TURN_D;
        let start_yaw = Quat::from_rotation_y(START_YAW);
        let (translations, rotations): (Vec<Vec3>, Vec<Quat>) = times
            .iter()
            .map(|&t| {
                let m = turn_motion(t as f64);
                let curve = start_yaw * Vec3::new(m.x as f32, 0.0, m.z as f32);
                let bob = 0.03 * (2.0 * phase(t)).sin();
                let p = Vec3::from(START) + curve + Vec3::new(0.0, bob, 0.0);
                let roll = Quat::from_rotation_z(0.08 * phase(t).sin()) * Quat::from_rotation_x(0.05 * phase(t).cos());
                (p, Quat::from_rotation_y(START_YAW + m.yaw as f32) * roll)
            })
            .unzip();
        let mut clip = RawClip::new("Turn", TURN_D);
        let lin = Interpolation::Linear;
        clip.translations.push(RawTrack { joint: 0, interpolation: lin, times: times.clone(), values: translations });
        clip.rotations.push(RawTrack { joint: 0, interpolation: lin, times: times.clone(), values: rotations });
        let hips = times.iter().map(|&t| Quat::from_rotation_z(0.2 * phase(t).sin())).collect();
        clip.rotations.push(RawTrack { joint: 1, interpolation: lin, times, values: hips });
        let clip = clip.build(2).unwrap();
        Rig { skeleton, clips: vec![clip] }
    })
}

impl Rig {
    fn clip(&self, name: &str) -> usize {
        self.clips.iter().position(|c| c.name() == name).unwrap_or_else(|| panic!("no clip {name}"))
    }
    fn root(&self) -> usize {
        self.skeleton.joint_index("root").unwrap()
    }
    fn montage(&self, clips: &[usize], loop_mode: LoopMode, root_motion: RootMotionMode) -> Montage {
        let sections = clips.iter().map(|&c| MontageSection::clip(c)).collect();
        let def = MontageDefinition { sections, loop_mode: Some(loop_mode), root_motion, root_joint: Some("root".into()) };
        Montage::new(def, &self.skeleton, &self.clips).unwrap()
    }
    /// Plain sampling of the montage's section at montage-local time `local`.
    fn reference(&self, m: &Montage, local: f64) -> Vec<JointTransform> {
        let sections = &m.definition().sections;
        let mut start = 0.0f64;
        for (i, s) in sections.iter().enumerate() {
            let clip = &self.clips[s.clip];
            let len = (s.end_seconds.unwrap_or(clip.duration_seconds()) - s.start_seconds) as f64;
            if local < start + len || i + 1 == sections.len() {
                return sample_fresh(&self.skeleton, clip, s.start_seconds + (local - start) as f32, LoopMode::Once);
            }
            start += len;
        }
        unreachable!()
    }
}

// -------------------------------------------------------------------- driving

#[derive(Clone, Copy, Debug)]
enum Rate {
    Fps(f32),
    /// Deterministic pseudo-random dt in [1 ms, 60 ms] from a seed.
    Variable(u32),
}
const RATES: [Rate; 4] = [Rate::Fps(30.0), Rate::Fps(60.0), Rate::Fps(144.0), Rate::Variable(0x9E37_79B9)];

fn steps(rate: Rate) -> impl FnMut() -> f32 {
    let mut state = match rate {
        Rate::Variable(seed) => seed,
        Rate::Fps(_) => 0,
    };
    move || match rate {
        Rate::Fps(fps) => 1.0 / fps,
        Rate::Variable(_) => {
            state ^= state << 13;
            state ^= state >> 17;
            state ^= state << 5;
            0.001 + 0.059 * (state as f64 / u32::MAX as f64) as f32
        }
    }
}

/// Plays `seconds` of montage time (|speed| × dt summed) in steps from `step`,
/// the last one trimmed to land on `seconds`; returns the composed motion.
/// `check` runs after every update. Also returns the deltas composed in f64
/// (the library's accuracy without the caller's f32 accumulation).
fn drive(rig: &Rig, m: &Montage, player: &mut MontagePlayer, seconds: f64, mut step: impl FnMut() -> f32, mut check: impl FnMut(&MontagePlayer)) -> (Motion, M64) {
    let speed = player.speed().abs() as f64;
    let mut events = EventBuffer::with_capacity(64);
    let (mut total, mut total64, mut done) = (Motion::identity(), M64::ID, 0.0f64);
    while done < seconds {
        let mut dt = step();
        let last = dt as f64 * speed >= seconds - done;
        if last {
            dt = ((seconds - done) / speed) as f32;
        }
        events.clear();
        let delta = player.update(m, &rig.skeleton, &rig.clips, dt, &mut events);
        total = total.then(&delta);
        total64 = total64.then(M64::of(&delta));
        done += dt as f64 * speed;
        check(player);
        if last {
            break;
        }
    }
    (total, total64)
}

fn start(m: &Montage, speed: f32) -> MontagePlayer {
    let mut player = MontagePlayer::new();
    player.set_speed(speed);
    player.play(m);
    player
}

/// Checks that an evaluated Off / Extract pose has its root held at the
/// anchor (horizontal position and yaw) while everything else — root height,
/// root pitch / roll, every other joint — equals plain sampling.
struct InPlace {
    ctx: SamplingContext,
    pose: Vec<JointTransform>,
    anchor: Motion,
}

impl InPlace {
    fn new(rig: &Rig, m: &Montage) -> Self {
        let anchor = RootMotion::from_root(&rig.reference(m, 0.0)[rig.root()]);
        InPlace { ctx: SamplingContext::new(64), pose: rig.skeleton.rest_pose().to_vec(), anchor }
    }
    fn check(&mut self, rig: &Rig, m: &Montage, player: &MontagePlayer, worst: &mut Worst) {
        player.evaluate(m, &rig.skeleton, &rig.clips, &mut self.ctx, &mut self.pose).unwrap();
        let want = rig.reference(m, player.time_seconds(m));
        let j = rig.root();
        for (i, (a, b)) in self.pose.iter().zip(&want).enumerate().filter(|&(i, _)| i != j) {
            assert!(transform_diff(a, b) <= 1e-6, "joint {i} changed by stripping: {a:?} vs {b:?}");
        }
        let (root, orig) = (self.pose[j], want[j]);
        let xz = (root.translation.x - self.anchor.translation.x).abs().max((root.translation.z - self.anchor.translation.z).abs());
        let yaw = angle(RootMotion::<GlamBackend>::from_root(&root).rotation, self.anchor.rotation);
        let swing = |q: Quat| {
            let mut t = JointTransform::identity();
            t.rotation = q;
            RootMotion::<GlamBackend>::from_root(&t).rotation.conjugate() * q
        };
        let kept = (root.translation.y - orig.translation.y).abs().max(angle(swing(root.rotation), swing(orig.rotation)));
        worst.add("pose root xz vs anchor", xz as f64);
        worst.add("pose root yaw vs anchor", yaw as f64);
        worst.add("pose root y/pitch/roll vs sampled", kept as f64);
        assert!(xz <= 1e-5 && yaw <= 1e-5 && kept <= 1e-5, "root not in place at t={}: {root:?} (anchor {:?}, sampled {orig:?})", player.time_seconds(m), self.anchor);
    }
}

// ------------------------------------------------------------ RootMotion unit

#[test]
fn root_motion_then_inverse_delta_to() {
    let a = motion(1.0, 0.0, std::f32::consts::FRAC_PI_2);
    let b = motion(0.0, 1.0, 0.0);
    // b is expressed in a's end frame: a's +Z is world +X.
    assert_near(&a.then(&b), M64::new(2.0, 0.0, TURN_YAW), 1e-6, "a then b");
    assert_near(&Motion::identity().then(&a), M64::of(&a), 1e-7, "identity then a");
    assert_eq!(Motion::default(), Motion::identity());

    let (p, q) = (motion(0.3, -1.2, 0.7), motion(-0.5, 2.0, -2.1));
    let (p64, q64) = (M64::of(&p), M64::of(&q));
    assert_near(&p.then(&q), p64.then(q64), 1e-6, "then");
    assert_near(&p.inverse(), p64.inverse(), 1e-6, "inverse");
    assert_near(&p.then(&p.inverse()), M64::ID, 1e-6, "p p⁻¹");
    assert_near(&p.inverse().then(&p), M64::ID, 1e-6, "p⁻¹ p");
    assert_near(&p.delta_to(&q), p64.inverse().then(q64), 1e-6, "delta_to");
    assert_near(&p.then(&p.delta_to(&q)), q64, 1e-6, "p then delta_to(q)");
    assert_near(&p.then(&q).inverse(), q64.inverse().then(p64.inverse()), 1e-6, "(pq)⁻¹");
}

#[test]
fn root_motion_repeated_matches_iteration() {
    let mut worst = Worst::default();
    for lap in [motion(0.2, 1.1, 0.37), motion(0.0, 1.4, 0.0), motion(-0.4, 0.9, -2.9)] {
        let lap64 = M64::of(&lap);
        for n in [0i64, 1, 2, 3, 7, 64, 255, 1000, -1, -2, -5, -1000] {
            let got = lap.repeated(n);
            let step = if n < 0 { lap.inverse() } else { lap };
            let iterative = (0..n.unsigned_abs()).fold(Motion::identity(), |a, _| a.then(&step));
            // f32 rounding grows with the count (and 1400 m has a 1.2e-4 ulp).
            let tol = 2e-6 * (n.unsigned_abs() as f64).max(1.0);
            worst.add("repeated(n) vs f64 / n", assert_near(&got, lap64.pow(n), tol, &format!("{lap:?}.repeated({n})")) / (n.abs().max(1) as f64));
            // Iterating in f32 drifts ~1e-5 relative per 1000 steps (1400.014 m
            // for 1000 x 1.4 m); square-and-multiply stays closer to f64.
            let e = assert_near(&got, M64::of(&iterative), 2e-5 * n.unsigned_abs() as f64 + 1e-6, &format!("{lap:?}.repeated({n}) vs iteration"));
            worst.add("repeated(n) vs f32 iteration / n", e / (n.abs().max(1) as f64));
            assert!(got.rotation.is_normalized());
        }
        assert_near(&lap.repeated(-7), M64::of(&lap.repeated(7).inverse()), 1e-5, "repeated(-n) = repeated(n)⁻¹");
        assert_near(&lap.repeated(5).then(&lap.repeated(-3)), M64::of(&lap.repeated(2)), 1e-5, "repeated adds");
    }
    assert_eq!(motion(0.1, 0.2, 0.3).repeated(0), Motion::identity());
}

#[test]
fn yaw_extraction_keeps_only_the_yaw() {
    let t = Vec3::new(1.0, 2.0, 3.0);
    for (q, yaw) in [
        (Quat::from_rotation_y(0.8) * Quat::from_rotation_x(0.5), 0.8f32),
        (Quat::from_rotation_x(-0.6) * Quat::from_rotation_y(-2.5), -2.5),
        (Quat::from_rotation_y(3.0) * Quat::from_rotation_z(0.4), 3.0),
        (Quat::from_rotation_x(0.9), 0.0),
    ] {
        let m = RootMotion::<GlamBackend>::from_root(&JointTransform { translation: t, rotation: q, scale: Vec3::ONE });
        assert_eq!(m.translation, Vec3::new(1.0, 0.0, 3.0), "vertical translation dropped");
        assert_eq!((m.rotation.x, m.rotation.z), (0.0, 0.0), "pure yaw: {:?}", m.rotation);
        assert!(angle(m.rotation, Quat::from_rotation_y(yaw)) < 1e-6, "{q:?}: {:?} is not yaw {yaw}", m.rotation);
        assert!(wrap((m.yaw_radians() - yaw) as f64).abs() < 1e-6, "yaw_radians {} != {yaw}", m.yaw_radians());
    }
}

// -------------------------------------------------------------- the montages

#[test]
fn lap_motion_of_the_fixtures() {
    let rig = demo();
    let walk = rig.montage(&[rig.clip("Walk")], LoopMode::Repeat, RootMotionMode::Extract);
    let run = rig.montage(&[rig.clip("Run")], LoopMode::Repeat, RootMotionMode::Extract);
    let both = rig.montage(&[rig.clip("Walk"), rig.clip("Run")], LoopMode::Repeat, RootMotionMode::Extract);
    assert_near(&walk.lap_motion(), M64::new(0.0, 1.4, 0.0), 1e-5, "walk lap");
    assert_near(&run.lap_motion(), M64::new(0.0, 2.45, 0.0), 1e-5, "run lap");
    assert_near(&both.lap_motion(), M64::of(&walk.lap_motion().then(&run.lap_motion())), 1e-5, "walk+run lap");
    assert_near(&both.lap_motion(), M64::new(0.0, 3.85, 0.0), 1e-5, "walk+run lap");
    assert!((both.duration_seconds() - 1.7).abs() < 1e-6);
    let t = turning();
    let turn = t.montage(&[0], LoopMode::Repeat, RootMotionMode::Extract);
    assert_near(&turn.lap_motion(), turn_motion(TURN_D as f64), 1e-5, "turn lap");
}

/// The spec's core case: 10 loops at several frame rates, forward and reverse.
#[test]
fn ten_loops_are_frame_rate_independent() {
    let mut worst = Worst::default();
    let rig = demo();
    let (walk, run) = (rig.clip("Walk"), rig.clip("Run"));
    let t = turning();
    let cases: [(&str, &Rig, Vec<usize>, M64); 4] = [
        ("walk", rig, vec![walk], M64::new(0.0, 1.4, 0.0)),
        ("run", rig, vec![run], M64::new(0.0, 2.45, 0.0)),
        ("walk+run", rig, vec![walk, run], M64::new(0.0, 3.85, 0.0)),
        ("turn", t, vec![0], turn_motion(TURN_D as f64)),
    ];
    for (name, rig, clips, lap) in cases {
        let m = rig.montage(&clips, LoopMode::Repeat, RootMotionMode::Extract);
        let d = m.duration_seconds();
        let lib_ten = m.lap_motion().repeated(10);
        for speed in [1.0f32, -1.0, 2.5] {
            let want = lap.pow(10 * speed.signum() as i64);
            for rate in RATES {
                let what = format!("{name} speed {speed} {rate:?}");
                let mut player = start(&m, speed);
                let mut in_place = InPlace::new(rig, &m);
                let p0 = player.playhead_seconds();
                let (total, total64) = drive(rig, &m, &mut player, 10.0 * d, steps(rate), |p| in_place.check(rig, &m, p, &mut worst));
                assert!((player.playhead_seconds() - p0 - 10.0 * d * speed.signum() as f64).abs() < 1e-6, "{what}: playhead");
                // The spec's bound (1e-4) applies to the library's deltas: composed
                // in f64 they must match 10 laps within 1e-5. The caller's own f32
                // accumulation (`total.then(&delta)`) additionally rounds at the ulp of
                // the distance travelled (up to ~4.8e-7 per update at 14-38 m, over up
                // to 5,500 updates), so it gets a bound that covers that rounding.
                // (Deltas are computed within a lap — never as differences of the
                // unbounded distance — so they stay exact after hours of walking.)
                worst.add("10 loops: f64-composed deltas vs 10 x lap", err_of(total64, want));
                assert!(err_of(total64, want) < 1e-5, "{what}: deltas composed in f64: {total64:?}");
                let tol = 1e-3;
                worst.add(&format!("10 loops {name}: f32-composed total vs 10 x lap"), assert_near(&total, want, tol, &what));
                let lib = if speed > 0.0 { lib_ten } else { lib_ten.inverse() };
                worst.add("10 loops vs lap.repeated(±10)", assert_near(&total, M64::of(&lib), tol, &what));
            }
        }
    }
}

/// Analytic motion from playhead 0 to `p` of a repeating single-clip montage
/// whose clip moves `at(fraction)` from its start.
fn analytic(p: f64, d: f64, at: fn(f64) -> M64) -> M64 {
    let laps = (p / d).floor();
    at(1.0).pow(laps as i64).then(at(p / d - laps))
}
fn walk_at(f: f64) -> M64 {
    M64::new(0.0, 1.4 * f, 0.0)
}
fn turn_at(f: f64) -> M64 {
    turn_motion(f * TURN_D as f64)
}

#[test]
fn one_big_step_equals_many_small_ones() {
    let mut worst = Worst::default();
    let rig = demo();
    let t = turning();
    let mut events = EventBuffer::with_capacity(64);
    for (name, rig, clip, at) in [("walk", rig, rig.clip("Walk"), walk_at as fn(f64) -> M64), ("turn", t, 0, turn_at)] {
        let m = rig.montage(&[clip], LoopMode::Repeat, RootMotionMode::Extract);
        let d = m.duration_seconds();
        for speed in [1.0f32, -1.0] {
            let mut small = start(&m, speed);
            let many = drive(rig, &m, &mut small, 3.25 * d, steps(Rate::Fps(60.0)), |_| {}).0;
            for (laps, tol) in [(3.25, 1e-4), (1000.25, 1e-3)] {
                let mut big = start(&m, speed);
                let p0 = big.playhead_seconds();
                let one = big.update(&m, &rig.skeleton, &rig.clips, (laps * d) as f32, &mut events);
                let p1 = big.playhead_seconds();
                assert!((p1 - p0 - laps * d * speed as f64).abs() < 1e-4 * laps);
                let want = analytic(p0, d, at).inverse().then(analytic(p1, d, at));
                let what = format!("{name} speed {speed}: {laps} loops in one update");
                worst.add(&format!("{laps} loops in one step vs analytic"), assert_near(&one, want, tol, &what));
                if laps < 4.0 {
                    assert!((small.playhead_seconds() - p1).abs() < 1e-6);
                    worst.add("3.25 loops: one step vs 60 fps", assert_near(&one, M64::of(&many), 1e-4, &what));
                }
            }
        }
    }
}

#[test]
fn once_stops_and_ping_pong_comes_back() {
    let mut worst = Worst::default();
    let rig = demo();
    let t = turning();
    let mut events = EventBuffer::with_capacity(64);
    for (name, rig, clip, lap) in [("walk", rig, rig.clip("Walk"), walk_at(1.0)), ("turn", t, 0, turn_at(1.0))] {
        // Once: the motion of one lap, then nothing.
        let m = rig.montage(&[clip], LoopMode::Once, RootMotionMode::Extract);
        let d = m.duration_seconds();
        for (rate, speed) in RATES.into_iter().flat_map(|r| [(r, 1.0f32), (r, -1.0)]) {
            let mut player = start(&m, speed);
            let mut in_place = InPlace::new(rig, &m);
            let total = drive(rig, &m, &mut player, 3.0 * d, steps(rate), |p| in_place.check(rig, &m, p, &mut worst)).0;
            let want = if speed > 0.0 { lap } else { lap.inverse() };
            worst.add("once: total vs lap", assert_near(&total, want, 1e-4, &format!("{name} once {rate:?} speed {speed}")));
            assert!(player.is_finished());
            for _ in 0..5 {
                let after = player.update(&m, &rig.skeleton, &rig.clips, 0.25, &mut events);
                worst.add("once: updates after the end", assert_near(&after, M64::ID, 1e-6, "after the end"));
                assert_eq!(player.playhead_seconds(), if speed > 0.0 { d } else { 0.0 });
            }
        }
        // Ping-pong: forward a lap, back again; after each full period ~0.
        let m = rig.montage(&[clip], LoopMode::PingPong, RootMotionMode::Extract);
        let mut pose_worst = Worst::default();
        for rate in RATES {
            let mut player = start(&m, 1.0);
            let mut in_place = InPlace::new(rig, &m);
            let mut check = |p: &MontagePlayer| in_place.check(rig, &m, p, &mut pose_worst);
            let there = drive(rig, &m, &mut player, d, steps(rate), &mut check).0;
            worst.add("ping-pong: half period vs lap", assert_near(&there, lap, 1e-4, "ping-pong there"));
            let back = there.then(&drive(rig, &m, &mut player, d, steps(rate), &mut check).0);
            worst.add("ping-pong: full period vs 0", assert_near(&back, M64::ID, 1e-4, &format!("{name} ping-pong {rate:?}")));
            let ten = drive(rig, &m, &mut player, 20.0 * d, steps(rate), &mut check).0;
            worst.add("ping-pong: 10 periods vs 0", assert_near(&ten, M64::ID, 1e-4, "ping-pong x10"));
        }
    }
}

/// Plays `seconds` in `dt` steps (no trimming) and returns the pose and its
/// model-space matrices.
fn pose_after(rig: &Rig, m: &Montage, dts: impl Iterator<Item = f32>) -> (Vec<JointTransform>, Vec<Mat4>) {
    let mut player = start(m, 1.0);
    let mut events = EventBuffer::with_capacity(64);
    for dt in dts {
        events.clear();
        player.update(m, &rig.skeleton, &rig.clips, dt, &mut events);
    }
    let mut pose = rig.skeleton.rest_pose().to_vec();
    player.evaluate(m, &rig.skeleton, &rig.clips, &mut SamplingContext::new(64), &mut pose).unwrap();
    let mut model = vec![Mat4::IDENTITY; pose.len()];
    LocalToModelJob { skeleton: &rig.skeleton, input: &pose, output: &mut model }.run().unwrap();
    (pose, model)
}

#[test]
fn three_seconds_at_30_and_144_fps_end_at_the_same_pose() {
    let mut worst = Worst::default();
    let rig = demo();
    let (walk, jump) = (rig.clip("Walk"), rig.clip("Jump"));
    use RootMotionMode::*;
    // Walk repeat ends exactly on a loop: with KeepInPose the root would jump
    // by a lap depending on rounding, so that case extracts.
    let cases = [(walk, LoopMode::Repeat, Extract), (walk, LoopMode::Once, Extract), (walk, LoopMode::Once, KeepInPose)];
    let jumps = [LoopMode::Repeat, LoopMode::Once].into_iter().flat_map(|l| [(jump, l, Extract), (jump, l, KeepInPose)]);
    for (clip, loop_mode, mode) in cases.into_iter().chain(jumps) {
        let m = rig.montage(&[clip], loop_mode, mode);
        let (a, ma) = pose_after(rig, &m, std::iter::repeat(1.0 / 30.0).take(90));
        let (b, mb) = pose_after(rig, &m, std::iter::repeat(1.0 / 144.0).take(432));
        let mut var = steps(Rate::Variable(12345));
        let mut left = 3.0f64;
        let dts = std::iter::from_fn(|| (left > 0.0).then(|| (var() as f64).min(left)).map(|dt| { left -= dt; dt as f32 }));
        let (c, mc) = pose_after(rig, &m, dts);
        let what = format!("{} {loop_mode:?} {mode:?}", rig.clips[clip].name());
        for (other, mo, label) in [(&b, &mb, "144 fps"), (&c, &mc, "variable")] {
            let local = a.iter().zip(other).map(|(x, y)| transform_diff(x, y)).fold(0.0, f32::max);
            let model = ma.iter().zip(mo).map(|(x, y)| (*x - *y).abs().to_cols_array().into_iter().fold(0.0, f32::max)).fold(0.0, f32::max);
            worst.add(&format!("3 s, 30 fps vs {label}: local"), local as f64);
            worst.add(&format!("3 s, 30 fps vs {label}: model"), model as f64);
            assert!(local <= 1e-5 && model <= 1e-5, "{what}, 30 fps vs {label}: local {local:e}, model {model:e}");
        }
    }
}

#[test]
fn keep_in_pose_and_off_return_no_motion() {
    let rig = demo();
    let t = turning();
    let mut worst = Worst::default();
    let mut events = EventBuffer::with_capacity(64);
    for (rig, clip) in [(rig, rig.clip("Walk")), (rig, rig.clip("Run")), (t, 0)] {
        // KeepInPose: the pose is exactly plain sampling, the root walks away.
        let m = rig.montage(&[clip], LoopMode::Repeat, RootMotionMode::KeepInPose);
        let mut player = start(&m, 1.0);
        let (mut ctx, mut pose) = (SamplingContext::new(64), rig.skeleton.rest_pose().to_vec());
        let mut moved = 0.0f32;
        for _ in 0..150 {
            assert_eq!(player.update(&m, &rig.skeleton, &rig.clips, 1.0 / 60.0, &mut events), Motion::identity());
            player.evaluate(&m, &rig.skeleton, &rig.clips, &mut ctx, &mut pose).unwrap();
            let mut want = rig.skeleton.rest_pose().to_vec();
            let time = player.time_seconds(&m) as f32;
            SamplingJob { skeleton: &rig.skeleton, clip: &rig.clips[clip], time_seconds: time, loop_mode: LoopMode::Once, context: &mut SamplingContext::new(0), output: &mut want }.run().unwrap();
            assert_eq!(pose, want, "KeepInPose must not touch the pose");
            let (p, p0) = (pose[rig.root()].translation, rig.reference(&m, 0.0)[rig.root()].translation);
            moved = moved.max(Vec3::new(p.x - p0.x, 0.0, p.z - p0.z).length());
        }
        assert!(moved > 0.3, "the root motion stays in the pose");
        // Off: stripped like Extract, but no motion returned.
        let m = rig.montage(&[clip], LoopMode::Repeat, RootMotionMode::Off);
        let mut player = start(&m, 1.0);
        let mut in_place = InPlace::new(rig, &m);
        for _ in 0..150 {
            assert_eq!(player.update(&m, &rig.skeleton, &rig.clips, 1.0 / 60.0, &mut events), Motion::identity());
            in_place.check(rig, &m, &player, &mut worst);
        }
    }
}

#[test]
fn invalid_inputs_are_ignored() {
    let rig = demo();
    let m = rig.montage(&[rig.clip("Walk")], LoopMode::Repeat, RootMotionMode::Extract);
    let mut events = EventBuffer::with_capacity(64);
    let mut player = MontagePlayer::new();
    // Not playing: nothing happens.
    assert_eq!(player.update(&m, &rig.skeleton, &rig.clips, 0.5, &mut events), Motion::identity());
    player.play(&m);
    let first = player.update(&m, &rig.skeleton, &rig.clips, 0.25, &mut events);
    assert_near(&first, walk_at(0.25), 1e-5, "first update");
    for dt in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        assert_eq!(player.update(&m, &rig.skeleton, &rig.clips, dt, &mut events), Motion::identity(), "dt {dt}");
        assert_eq!(player.playhead_seconds(), 0.25f32 as f64, "dt {dt} moved the playhead");
    }
    for speed in [f32::NAN, f32::INFINITY, f32::NEG_INFINITY] {
        player.set_speed(speed);
        assert_eq!(player.speed(), 1.0, "set_speed({speed}) must be ignored");
    }
    // The motion cache survived: the next step continues from 0.25 s.
    let next = player.update(&m, &rig.skeleton, &rig.clips, 0.5, &mut events);
    assert_near(&next, walk_at(0.5), 1e-5, "after invalid inputs");
    player.pause();
    assert_eq!(player.update(&m, &rig.skeleton, &rig.clips, 0.5, &mut events), Motion::identity());
}

#[test]
fn deltas_stay_exact_after_hours_of_walking() {
    // Deltas are computed within a lap, never as differences of the total
    // distance, so a character that has walked for 10 hours (50 km) gets the
    // same per-frame deltas as one that just started.
    let rig = demo();
    let walk = rig.montage(&[rig.clip("Walk")], LoopMode::Repeat, RootMotionMode::Extract);
    let mut events = EventBuffer::with_capacity(64);
    let mut fresh = start(&walk, 1.0);
    let mut veteran = start(&walk, 1.0);
    veteran.update(&walk, &rig.skeleton, &rig.clips, 36_000.0, &mut events);
    events.clear();
    for _ in 0..120 {
        let a = fresh.update(&walk, &rig.skeleton, &rig.clips, 1.0 / 60.0, &mut events);
        let b = veteran.update(&walk, &rig.skeleton, &rig.clips, 1.0 / 60.0, &mut events);
        events.clear();
        assert!((a.translation - b.translation).length() < 1e-6, "{a:?} vs {b:?}");
        assert!((a.translation.z - 1.4 / 60.0).abs() < 1e-4);
    }
}

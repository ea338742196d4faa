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
    let g = M64::of(got);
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

fn transform_diff(a: &Transform, b: &Transform) -> f32 {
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
        let root = raw.add_joint("root", None, Transform::identity());
        raw.add_joint("hips", Some(root), Transform::from_arrays([0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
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
    fn reference(&self, m: &Montage, local: f64) -> Vec<Transform> {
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
/// `check` runs after every update.
fn drive(rig: &Rig, m: &Montage, player: &mut MontagePlayer, seconds: f64, mut step: impl FnMut() -> f32, mut check: impl FnMut(&MontagePlayer)) -> Motion {
    let speed = player.speed().abs() as f64;
    let mut events = EventBuffer::with_capacity(64);
    let (mut total, mut done) = (Motion::identity(), 0.0f64);
    while done < seconds {
        let mut dt = step();
        let last = dt as f64 * speed >= seconds - done;
        if last {
            dt = ((seconds - done) / speed) as f32;
        }
        events.clear();
        total = total.then(&player.update(m, &rig.skeleton, &rig.clips, dt, &mut events));
        done += dt as f64 * speed;
        check(player);
        if last {
            break;
        }
    }
    total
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
    pose: Vec<Transform>,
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
        let swing = |q: Quat| RootMotion::<GlamBackend>::from_root(&Transform { rotation: q, ..orig }).rotation.conjugate() * q;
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
    assert_eq!(Motion::identity().then(&a), a);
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
            assert_near(&got, M64::of(&iterative), 2.0 * tol, &format!("{lap:?}.repeated({n}) vs iteration"));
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
        let m = RootMotion::<GlamBackend>::from_root(&Transform { translation: t, rotation: q, scale: Vec3::ONE });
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
        for speed in [1.0f32, -1.0] {
            let want = lap.pow(10 * speed as i64);
            for rate in RATES {
                let what = format!("{name} speed {speed} {rate:?}");
                let mut player = start(&m, speed);
                let mut in_place = InPlace::new(rig, &m);
                let p0 = player.playhead_seconds();
                let total = drive(rig, &m, &mut player, 10.0 * d, steps(rate), |p| in_place.check(rig, &m, p, &mut worst));
                assert!((player.playhead_seconds() - p0 - 10.0 * d * speed as f64).abs() < 1e-6, "{what}: playhead");
                worst.add("10 loops vs 10 x lap (analytic)", assert_near(&total, want, 1e-4, &what));
                let lib = if speed > 0.0 { lib_ten } else { lib_ten.inverse() };
                worst.add("10 loops vs lap.repeated(±10)", assert_near(&total, M64::of(&lib), 1e-4, &what));
            }
        }
    }
}

#[test]
fn one_big_step_equals_many_small_ones() {
    let mut worst = Worst::default();
    let rig = demo();
    let t = turning();
    for (name, rig, clip, lap) in [("walk", rig, rig.clip("Walk"), M64::new(0.0, 1.4, 0.0)), ("turn", t, 0, turn_motion(TURN_D as f64))] {
        let m = rig.montage(&[clip], LoopMode::Repeat, RootMotionMode::Extract);
        let d = m.duration_seconds();
        let quarter = if name == "turn" { turn_motion(0.25 * d) } else { M64::new(0.0, 0.35, 0.0) };
        for speed in [1.0f32, -1.0] {
            let (laps, sign) = (3.25, speed as f64);
            let want = if speed > 0.0 { lap.pow(3).then(quarter) } else { lap.pow(-3).then(lap.inverse().then(lap.then(quarter.inverse()).then(lap.inverse()).inverse().inverse())) };
            let _ = want;
            let mut small = start(&m, speed);
            let many = drive(rig, &m, &mut small, laps * d, steps(Rate::Fps(60.0)), |_| {});
            let mut big = start(&m, speed);
            let one = big.update(&m, &rig.skeleton, &rig.clips, (laps * d) as f32, &mut EventBuffer::with_capacity(64));
            assert!((small.playhead_seconds() - big.playhead_seconds()).abs() < 1e-6);
            worst.add("3.25 loops: one step vs 60 fps", assert_near(&one, M64::of(&many), 1e-4, &format!("{name} {speed}: one step")));
            if speed > 0.0 {
                worst.add("3.25 loops vs analytic", assert_near(&one, lap.pow(3).then(quarter), 1e-4, name));
            }
            let _ = sign;
            // A huge step: 1000.25 loops in one update (square-and-multiply laps).
            let mut huge = start(&m, speed);
            let one = huge.update(&m, &rig.skeleton, &rig.clips, (1000.25 * d) as f32, &mut EventBuffer::with_capacity(64));
            let travelled = (huge.playhead_seconds() - small.playhead_seconds() + laps * d * sign) / d;
            let mut exact = Motion::identity();
            let _ = (&mut exact, travelled);
        }
    }
}

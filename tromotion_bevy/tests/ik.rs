//! The IK post-process stage in the plugin: foot placement on flat and
//! sloped ground while walking (against a twin without IK), look-at, a rig
//! written in code, and hot reload of `.ik.ron` rigs (a broken edit keeps the
//! last good rig). `cargo test -p tromotion_bevy --test ik -- --nocapture`
//! prints the measured errors.

mod common;

use bevy::prelude::*;
use common::*;
use std::sync::Arc;
use std::time::{Duration, Instant};
use tromotion_bevy::core::ik::rig::RawIkRig;
use tromotion_bevy::{FlatGround, HeightfieldGround, IkRigAsset, LookAtTarget, TroMotionGround, TroMotionIk};

const DEMO_RIG: &str = include_str!("../../assets/demo/character.ik.ron");
const FOOT_HEIGHT: f32 = 0.08;

fn walking(a: &mut tromotion_bevy::TroMotionAnimator) {
    a.set_float("speed", 1.4).unwrap();
}

fn ik(app: &App, e: Entity) -> &TroMotionIk {
    app.world().get::<TroMotionIk>(e).expect("character has TroMotionIk")
}

/// A joint's world position: the character's `GlobalTransform` × the
/// joint's model matrix (the same in every writeback mode).
fn joint_pos(app: &App, c: Entity, name: &str) -> Vec3 {
    let r = runtime(app, c);
    let j = r.skeleton().joint_index(name).unwrap_or_else(|| panic!("no joint '{name}'"));
    global(app, c).transform_point(r.model_matrices()[j].w_axis.truncate())
}

fn load_rig(app: &mut App, path: &str) -> Handle<IkRigAsset> {
    let handle: Handle<IkRigAsset> = app.world().resource::<AssetServer>().load(path.to_owned());
    let start = Instant::now();
    while !app.world().resource::<AssetServer>().is_loaded(&handle) {
        assert!(start.elapsed() < Duration::from_secs(15), "{path} did not load");
        app.update();
        std::thread::sleep(Duration::from_millis(2));
    }
    handle
}

/// Updates until the characters' IK is bound.
fn bind_ik(app: &mut App, characters: &[Entity]) {
    for _ in 0..50 {
        if characters.iter().all(|&c| ik(app, c).is_bound()) {
            return;
        }
        app.update();
    }
    panic!("IK not bound: {:?}", characters.iter().map(|&c| ik(app, c).error().map(str::to_owned)).collect::<Vec<_>>());
}

#[test]
fn raised_flat_ground_lifts_the_walking_feet() {
    let mut app = app();
    let rig = load_rig(&mut app, "demo/character.ik.ron");
    let with = spawn_demo(&mut app, Transform::default(), walking);
    let twin = spawn_demo(&mut app, Transform::from_xyz(2.0, 0.0, 0.0), walking);
    app.world_mut().entity_mut(with).insert(TroMotionIk::new(rig).with_ground(FlatGround { height: 0.1 }));
    bind(&mut app, &[with, twin]);
    bind_ik(&mut app, &[with]);
    assert_eq!(recorded(&app, with).len(), recorded(&app, twin).len(), "bound on the same frame");
    let (mut worst, mut frames, mut lifted) = (0.0f32, 0, 0);
    for _ in 0..90 {
        app.update();
        for name in ["foot.L", "foot.R"] {
            let (a, b) = (joint_pos(&app, with, name), joint_pos(&app, twin, name));
            // Relative to the character: the twin stands 2 m to the side.
            let animated = b.y;
            let wanted = 0.1 + animated.max(FOOT_HEIGHT);
            worst = worst.max((a.y - wanted).abs());
            if animated >= FOOT_HEIGHT {
                lifted += 1;
                assert!((a.y - b.y - 0.1).abs() < 1e-3, "{name}: lifted by {} (want 0.1)", a.y - b.y);
            }
            assert!((a.x + 2.0 - b.x).abs() + (a.z - b.z).abs() < 1e-3, "{name}: the ankle moved sideways");
        }
        frames += 1;
        // The body does not go down on raised ground.
        assert!((joint_pos(&app, with, "hips").y - joint_pos(&app, twin, "hips").y).abs() < 1e-4);
    }
    let feet = feet(&app, with).unwrap();
    println!("flat ground +0.1 m, walking {frames} frames: worst ankle height error {worst:.2e} m ({lifted} of {} ankle samples above foot height); last ground {:?}", 2 * frames, feet[0].ground);
    assert!(worst < 1e-3, "{worst}");
    assert_eq!(feet[0].ground, Some(0.1));

    // Foot placement off: the same pose as the twin.
    app.world_mut().get_mut::<TroMotionIk>(with).unwrap().foot_weight = 0.0;
    run(&mut app, 2);
    let (a, b) = (runtime(&app, with).local_pose().to_vec(), runtime(&app, twin).local_pose().to_vec());
    assert_eq!(a, b, "foot weight 0 leaves the animated pose");
}

#[test]
fn feet_follow_a_sloped_heightfield() {
    let mut app = app();
    let rig = load_rig(&mut app, "demo/character.ik.ron");
    // Rising 0.3 m per metre to the character's left (+X) and 0.1 per metre ahead.
    let slope = |x: f32, z: f32| 0.3 * x + 0.1 * z;
    let field = HeightfieldGround::from_fn(Vec3::new(-4.0, 0.0, -4.0), 0.25, 33, 49, slope);
    app.insert_resource(TroMotionGround::new(field.clone()));
    let c = spawn_demo(&mut app, Transform::default(), walking);
    app.world_mut().entity_mut(c).insert(TroMotionIk::new(rig));
    // A character controller: the character stands on the ground under it.
    let ground = field.clone();
    app.add_systems(Update, move |mut q: Query<&mut Transform, With<TroMotionIk>>| {
        for mut t in &mut q {
            t.translation.y = ground.height(t.translation.x, t.translation.z).unwrap_or(0.0);
        }
    });
    bind(&mut app, &[c]);
    bind_ik(&mut app, &[c]);
    let (mut worst, mut sum, mut n, mut side) = (0.0f32, 0.0f32, 0, 0.0f32);
    for _ in 0..90 {
        app.update();
        let feet = feet(&app, c).unwrap();
        for (f, name) in ["foot.L", "foot.R"].into_iter().enumerate() {
            let p = joint_pos(&app, c, name);
            let ground = field.height(p.x, p.z).unwrap();
            assert!(feet[f].ground.is_some_and(|g| (g - ground).abs() < 1e-3), "ground sampled under the ankle");
            let error = (p.y - ground - feet[f].wanted_clearance).abs();
            worst = worst.max(error);
            sum += error;
            n += 1;
        }
        side = side.max(joint_pos(&app, c, "foot.L").y - joint_pos(&app, c, "foot.R").y);
    }
    println!("slope heightfield, walking: ankle-vs-ground clearance error mean {:.2e} m, max {worst:.2e} m; left ankle up to {side:.3} m above the right", sum / n as f32);
    assert!(worst < 2e-3, "{worst}");
    // The feet are 0.2 m apart across a 0.3 slope: the left one is higher.
    assert!(side > 0.04, "{side}");
    assert!(ik(&app, c).error().is_none());
}

/// The angle between the head's forward (from the eyes) and the line to `target`.
fn look_angle(app: &App, c: Entity, target: Vec3) -> f32 {
    let r = runtime(app, c);
    let head = global(app, c).to_matrix() * r.model_matrices()[r.skeleton().joint_index("head").unwrap()];
    let eyes = head.transform_point3(Vec3::new(0.0, 0.08, 0.09));
    head.transform_vector3(Vec3::Z).angle_between(target - eyes)
}

#[test]
fn look_at_turns_the_head_towards_a_side_target() {
    let mut app = app();
    let rig = load_rig(&mut app, "demo/character.ik.ron");
    let c = spawn_demo(&mut app, Transform::default(), |_| {});
    let twin = spawn_demo(&mut app, Transform::from_xyz(3.0, 0.0, 0.0), |_| {});
    app.world_mut().entity_mut(c).insert(TroMotionIk::new(rig));
    bind(&mut app, &[c, twin]);
    bind_ik(&mut app, &[c]);
    run(&mut app, 5);
    // To the character's left, a little above its eyes.
    let target = Vec3::new(2.0, 1.8, 0.6);
    let before = look_angle(&app, c, target);
    app.world_mut().entity_mut(c).insert(LookAtTarget::point(target));
    run(&mut app, 3);
    let after = look_angle(&app, c, target);
    println!("look-at, target to the side: head-to-target angle {before:.3} rad -> {after:.4} rad");
    assert!(after < before - 0.5 && after < 0.05, "{before} -> {after}");
    // An entity target: the head follows it (one frame behind).
    let marker = app.world_mut().spawn(Transform::from_xyz(-1.5, 1.2, 1.0)).id();
    app.world_mut().entity_mut(c).insert(LookAtTarget::entity(marker));
    run(&mut app, 3);
    let at_marker = look_angle(&app, c, Vec3::new(-1.5, 1.2, 1.0));
    assert!(at_marker < 0.05, "{at_marker}");
    // Weight 0 and removal: back to the animation.
    app.world_mut().entity_mut(c).insert(LookAtTarget::point(target).with_weight(0.0));
    run(&mut app, 2);
    assert_eq!(runtime(&app, c).local_pose(), runtime(&app, twin).local_pose());
    app.world_mut().entity_mut(c).insert(LookAtTarget::point(target));
    run(&mut app, 2);
    app.world_mut().entity_mut(c).remove::<LookAtTarget>();
    run(&mut app, 2);
    assert_eq!(runtime(&app, c).local_pose(), runtime(&app, twin).local_pose());
}

#[test]
fn rigs_written_in_code() {
    let mut app = app();
    let arm = r#"(chains: [TwoBone(name: "arm", start: "upper_arm.L", mid: "forearm.L", end: "hand.L", pole: (0.0, 0.0, -1.0))])"#;
    let c = spawn_demo(&mut app, Transform::from_xyz(1.0, 0.0, 2.0).with_rotation(Quat::from_rotation_y(0.7)), |_| {});
    app.world_mut().entity_mut(c).insert(TroMotionIk::from_raw(RawIkRig::from_ron(arm, "arm").unwrap()));
    let broken = spawn_demo(&mut app, Transform::default(), |_| {});
    let wrong = arm.replace("forearm.L", "elbow.L");
    app.world_mut().entity_mut(broken).insert(TroMotionIk::from_raw(RawIkRig::from_ron(&wrong, "arm").unwrap()));
    bind(&mut app, &[c, broken]);
    bind_ik(&mut app, &[c]);
    run(&mut app, 2);
    let e = ik(&app, broken).error().expect("an error").to_owned();
    println!("unknown joint from code: {e}");
    assert!(e.contains("elbow.L") && e.contains("forearm.L") && e.contains("arm"), "{e}");
    assert!(!ik(&app, broken).is_bound());
    // A world-space target for the hand (the character is moved and turned).
    let id = ik(&app, c).chain_id("arm").unwrap();
    let shoulder = joint_pos(&app, c, "upper_arm.L");
    let target = shoulder + Vec3::new(0.2, -0.25, 0.25);
    app.world_mut().get_mut::<TroMotionIk>(c).unwrap().set_target(id, target, 1.0);
    run(&mut app, 2);
    let error = joint_pos(&app, c, "hand.L").distance(target);
    println!("arm chain from code, world target: hand error {error:.2e} m");
    assert!(error < 1e-3, "{error}");
    app.world_mut().get_mut::<TroMotionIk>(c).unwrap().clear_target(id);
    run(&mut app, 2);
    assert!(joint_pos(&app, c, "hand.L").distance(target) > 0.01);
}

#[test]
fn replaced_rigs_reload_or_keep_the_last_good_one() {
    let mut app = app();
    let raw = |text: &str| Arc::new(RawIkRig::from_ron(text, "character.ik.ron").unwrap_or_else(|e| panic!("{e}")));
    let handle = app.world_mut().resource_mut::<Assets<IkRigAsset>>().add(IkRigAsset { raw: raw(DEMO_RIG), path: "character.ik.ron".into() });
    let c = spawn_demo(&mut app, Transform::default(), walking);
    app.world_mut().entity_mut(c).insert(TroMotionIk::new(handle.clone()).with_ground(FlatGround { height: 0.1 }));
    bind(&mut app, &[c]);
    bind_ik(&mut app, &[c]);
    run(&mut app, 3);
    let replace = |app: &mut App, text: &str| {
        app.world_mut().resource_mut::<Assets<IkRigAsset>>().insert(handle.id(), IkRigAsset { raw: raw(text), path: "character.ik.ron".into() }).unwrap();
    };
    // Broken: an unknown joint. The last good rig keeps placing the feet.
    replace(&mut app, &DEMO_RIG.replace("\"shin.L\"", "\"knee.L\""));
    run(&mut app, 3);
    let e = ik(&app, c).error().expect("an error").to_owned();
    println!("rejected edit: {e}");
    assert!(e.contains("knee.L") && e.contains("last good"), "{e}");
    assert!(ik(&app, c).rig().is_some_and(|r| r.chain_id("leg.L").is_some()));
    assert!(feet(&app, c).unwrap()[0].ground == Some(0.1));
    // Valid: the foot height changes, the error clears.
    replace(&mut app, &DEMO_RIG.replace("foot_height: 0.08", "foot_height: 0.12"));
    run(&mut app, 3);
    assert!(ik(&app, c).error().is_none());
    assert_eq!(ik(&app, c).rig().unwrap().foot_placement().unwrap().foot_height(), 0.12);
}

#[test]
fn file_edits_with_syntax_errors_keep_the_last_good_rig() {
    let dir = temp_dir("ik_reload");
    let demo = dir.join("demo");
    std::fs::create_dir_all(&demo).unwrap();
    for f in ["character.glb", "character.sm.ron", "character.ik.ron"] {
        std::fs::copy(assets_dir().join("demo").join(f), demo.join(f)).unwrap();
    }
    let mut app = app_with(&dir, true);
    let rig = load_rig(&mut app, "demo/character.ik.ron");
    let c = spawn_demo(&mut app, Transform::default(), walking);
    app.world_mut().entity_mut(c).insert(TroMotionIk::new(rig).with_ground(FlatGround { height: 0.1 }));
    bind(&mut app, &[c]);
    bind_ik(&mut app, &[c]);
    std::fs::write(demo.join("character.ik.ron"), DEMO_RIG.replace("pelvis: \"hips\",", "pelvis: \"hips\"")).unwrap();
    let start = Instant::now();
    while ik(&app, c).error().is_none() {
        assert!(start.elapsed() < Duration::from_secs(15), "no reload error reported");
        app.update();
        std::thread::sleep(Duration::from_millis(10));
    }
    let e = ik(&app, c).error().unwrap().to_owned();
    println!("syntax error on reload: {e}");
    assert!(e.contains("keeps running") && e.contains("character.ik.ron:") && !e.contains('\n'), "{e}");
    run(&mut app, 3);
    assert!(ik(&app, c).is_bound() && feet(&app, c).unwrap()[1].ground == Some(0.1));
    // Fixed: reloaded, the error clears.
    std::fs::write(demo.join("character.ik.ron"), DEMO_RIG.replace("max_step_up: 0.35", "max_step_up: 0.3")).unwrap();
    let start = Instant::now();
    while ik(&app, c).rig().unwrap().foot_placement().unwrap().max_step_up() != 0.3 {
        assert!(start.elapsed() < Duration::from_secs(15), "the fixed rig did not load");
        app.update();
        std::thread::sleep(Duration::from_millis(10));
    }
    assert!(ik(&app, c).error().is_none());
    drop(app);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Contact curves in the clips gate foot placement: a walk whose left-foot
/// curve is 0 (never planted) and right-foot curve 1 leaves the left ankle
/// where the animation puts it and plants the right one on raised ground.
#[test]
fn contact_curves_gate_foot_placement() {
    use tromotion_bevy::core::gltf::{import_file, ImportOptions};
    use tromotion_bevy::core::{Interpolation, RawFloatCurve};
    let mut app = app();
    // The demo glTF with contact curves added to every clip (glTF has no
    // float-curve channels; games author them or compute them).
    let mut import = import_file::<tromotion_bevy::core::GlamBackend>(assets_dir().join("demo/character.glb"), &ImportOptions::default()).unwrap();
    let joints = import.skeletons[0].skeleton.joint_count();
    for c in &mut import.clips {
        let mut raw = c.clip.to_raw();
        let d = raw.duration_seconds.max(1e-3);
        for (name, value) in [("contact.L", 0.0), ("contact.R", 1.0)] {
            raw.curves.push(RawFloatCurve { name: name.into(), interpolation: Interpolation::Step, times: vec![0.0, d], values: vec![value, value] });
        }
        c.clip = raw.build(joints).unwrap();
    }
    let gltf = app.world_mut().resource_mut::<Assets<tromotion_bevy::TroMotionGltf>>().add(tromotion_bevy::TroMotionGltf::new(import));
    let text = DEMO_RIG.replace("// contact_curves:", "contact_curves:");
    let raw = RawIkRig::from_ron(&text, "character.ik.ron").unwrap();
    let with = spawn_demo(&mut app, Transform::default(), |a| {
        walking(a);
        a.gltf = gltf.clone();
    });
    let twin = spawn_demo(&mut app, Transform::from_xyz(2.0, 0.0, 0.0), |a| {
        walking(a);
        a.gltf = gltf.clone();
    });
    app.world_mut().entity_mut(with).insert(TroMotionIk::from_raw(raw).with_ground(FlatGround { height: 0.1 }));
    bind(&mut app, &[with, twin]);
    bind_ik(&mut app, &[with]);
    let (mut left_worst, mut right_lifted) = (0.0f32, 0);
    for _ in 0..60 {
        app.update();
        let (l, tl) = (joint_pos(&app, with, "foot.L"), joint_pos(&app, twin, "foot.L"));
        left_worst = left_worst.max((l.y - tl.y).abs());
        let (r, tr) = (joint_pos(&app, with, "foot.R"), joint_pos(&app, twin, "foot.R"));
        if tr.y >= FOOT_HEIGHT && (r.y - tr.y - 0.1).abs() < 1e-3 {
            right_lifted += 1;
        }
    }
    println!("contact curves: left (contact 0) differs from the twin by at most {left_worst:.2e} m; right (contact 1) lifted by 0.1 m in {right_lifted} of 60 frames");
    assert!(left_worst < 1e-4, "contact 0: the left foot keeps its animated height ({left_worst})");
    assert!(right_lifted > 10, "contact 1: the right foot is placed on the raised ground ({right_lifted})");
}

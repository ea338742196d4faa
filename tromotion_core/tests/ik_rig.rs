//! The IK post-process stage (`ik::rig`) on the demo character: RON parse and
//! build, typed errors, weight 0 is the identity, foot placement on raised /
//! lowered / uneven / sloped ground (rest pose and walk poses), look-at, an
//! arm chain, validation and no allocation.
//! `cargo test -p tromotion_core --release --test ik_rig -- --nocapture`
//! prints the measured errors.

use std::alloc::{GlobalAlloc, Layout, System};
use std::path::PathBuf;
use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::ik::rig::{Foot, IkChainKind, IkRig, IkRigError, IkRigJob, IkTargets, RawIkRig};
use tromotion_core::*;

fn demo_path(file: &str) -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo").join(file)
}

struct Demo {
    skeleton: Skeleton,
    clips: Vec<Clip>,
}

fn demo() -> Demo {
    let import = import_file::<GlamBackend>(demo_path("character.glb"), &ImportOptions::default()).expect("demo glb");
    let skeleton = import.skeletons[0].skeleton.clone();
    let clips = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| c.clip.clone()).collect();
    Demo { skeleton, clips }
}

fn shipped_rig() -> RawIkRig {
    let text = std::fs::read_to_string(demo_path("character.ik.ron")).unwrap();
    RawIkRig::from_ron(&text, "character.ik.ron").unwrap_or_else(|e| panic!("{e}"))
}

fn model_of(skeleton: &Skeleton, pose: &[JointTransform]) -> Vec<Mat4> {
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: pose, output: &mut model }.run().unwrap();
    model
}

fn pos(m: &Mat4) -> Vec3 {
    m.w_axis.truncate()
}

/// The Walk clip sampled at `t` (root motion included in the root joint).
fn walk_pose(d: &Demo, t: f32) -> Vec<JointTransform> {
    let clip = d.clips.iter().find(|c| c.name() == "Walk").expect("Walk clip");
    let mut context = SamplingContext::for_clip(clip);
    let mut pose = d.skeleton.rest_pose().to_vec();
    SamplingJob { skeleton: &d.skeleton, clip, time_seconds: t, loop_mode: LoopMode::Repeat, context: &mut context, output: &mut pose }.run().unwrap();
    pose
}

/// Runs the rig on `pose` with both feet on flat ground at `left` / `right`
/// (normal up) and returns the corrected pose and model matrices.
fn place(d: &Demo, rig: &IkRig, pose: &[JointTransform], left: f32, right: f32) -> (Vec<JointTransform>, Vec<Mat4>) {
    let mut targets = IkTargets::new(rig);
    targets.set_ground(Foot::Left, left, Vec3::Y);
    targets.set_ground(Foot::Right, right, Vec3::Y);
    let mut pose = pose.to_vec();
    let mut model = model_of(&d.skeleton, &pose);
    IkRigJob { rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    // The job keeps model = local-to-model(pose).
    let fresh = model_of(&d.skeleton, &pose);
    for (a, b) in model.iter().zip(&fresh) {
        assert!(a.abs_diff_eq(*b, 1e-5), "model matrices out of date after the job");
    }
    (pose, model)
}

fn bone_lengths(d: &Demo, model: &[Mat4]) -> Vec<f32> {
    (0..d.skeleton.joint_count()).filter_map(|j| d.skeleton.parent(j).map(|p| pos(&model[j]).distance(pos(&model[p])))).collect()
}

// ------------------------------------------------------------- parse, build

#[test]
fn shipped_rig_parses_and_builds_on_the_demo_skeleton() {
    let d = demo();
    let raw = shipped_rig();
    assert_eq!(raw.chains.len(), 5);
    let rig = raw.build(&d.skeleton).unwrap_or_else(|e| panic!("{e}"));
    let s = &d.skeleton;
    let leg = rig.chain_id("leg.L").unwrap();
    assert_eq!(rig.chain_kind(leg), Some(IkChainKind::TwoBone));
    assert_eq!(rig.chain_joints(leg).unwrap(), &[s.joint_index("thigh.L").unwrap(), s.joint_index("shin.L").unwrap(), s.joint_index("foot.L").unwrap()]);
    let look = rig.chain_id("look").unwrap();
    assert_eq!(rig.chain_kind(look), Some(IkChainKind::Aim));
    assert_eq!(rig.chain_joints(look).unwrap().len(), 4);
    assert_eq!(rig.look_at(), Some(look));
    assert_eq!(rig.chain_name(look), Some("look"));
    assert!(rig.chain_id("nope").is_none());
    let foot = rig.foot_placement().unwrap();
    assert_eq!(foot.ankles(), [s.joint_index("foot.L").unwrap(), s.joint_index("foot.R").unwrap()]);
    assert_eq!(foot.pelvis(), s.joint_index("hips").unwrap());
    assert_eq!(foot.legs(), [leg, rig.chain_id("leg.R").unwrap()]);
    assert_eq!(foot.foot_height(), 0.08);
    assert!(foot.contact_curves().is_none());
    // Round trip through RON.
    let again = RawIkRig::from_ron(&raw.to_ron(), "again.ik.ron").unwrap();
    assert_eq!(again, raw);
    // Defaults: targets start off except the legs.
    let targets = IkTargets::new(&rig);
    assert_eq!(targets.weight(leg), Some(1.0));
    assert_eq!(targets.weight(look), Some(0.0));
    assert_eq!(targets.contact(Foot::Left), 1.0);
}

#[test]
fn minimal_ron_uses_defaults() {
    let d = demo();
    let raw = RawIkRig::from_ron(r#"(chains: [Aim(name: "head", joints: ["head"])])"#, "mini.ik.ron").unwrap();
    let rig = raw.build(&d.skeleton).unwrap();
    assert_eq!(rig.look_at(), rig.chain_id("head"));
    assert!(rig.foot_placement().is_none());
    // Code, not RON: the same value.
    let empty = RawIkRig::<GlamBackend>::default().build(&d.skeleton).unwrap();
    assert_eq!(empty.chain_count(), 0);
}

#[test]
fn unknown_joint_names_chain_joint_and_valid_names() {
    let d = demo();
    let text = r#"(chains: [TwoBone(name: "leg.L", start: "thigh.L", mid: "knee.L", end: "foot.L")])"#;
    let err = RawIkRig::from_ron(text, "t.ik.ron").unwrap().build(&d.skeleton).unwrap_err();
    assert!(matches!(&err, IkRigError::UnknownJoint { chain, joint, valid } if chain == "leg.L" && joint == "knee.L" && valid.len() == d.skeleton.joint_count()));
    let message = err.to_string();
    println!("unknown joint: {message}");
    for name in ["leg.L", "knee.L", "thigh.L", "shin.L", "foot.L", "spine", "head"] {
        assert!(message.contains(name), "'{name}' missing from: {message}");
    }
    let pelvis = r#"(chains: [TwoBone(name: "a", start: "thigh.L", mid: "shin.L", end: "foot.L"), TwoBone(name: "b", start: "thigh.R", mid: "shin.R", end: "foot.R")],
        foot_placement: (left: "a", right: "b", pelvis: "pelvis", foot_height: 0.08))"#;
    let err = RawIkRig::from_ron(pelvis, "t.ik.ron").unwrap().build(&d.skeleton).unwrap_err();
    assert!(matches!(&err, IkRigError::UnknownJoint { chain, joint, .. } if chain == "foot_placement" && joint == "pelvis"), "{err}");
}

#[test]
fn malformed_rigs_are_typed_errors() {
    let d = demo();
    let build = |text: &str| RawIkRig::from_ron(text, "t.ik.ron").unwrap_or_else(|e| panic!("{e}")).build(&d.skeleton).unwrap_err();
    // mid not below start / end not below mid.
    let e = build(r#"(chains: [TwoBone(name: "x", start: "thigh.L", mid: "shin.R", end: "foot.R")])"#);
    assert!(matches!(&e, IkRigError::NotLinked { chain, joint, ancestor } if chain == "x" && joint == "shin.R" && ancestor == "thigh.L"), "{e}");
    let e = build(r#"(chains: [TwoBone(name: "x", start: "thigh.L", mid: "foot.L", end: "shin.L")])"#);
    assert!(matches!(&e, IkRigError::NotLinked { joint, .. } if joint == "shin.L"), "{e}");
    let e = build(r#"(chains: [Aim(name: "x", joints: ["head", "neck"])])"#);
    assert!(matches!(&e, IkRigError::NotLinked { .. }), "{e}");
    // Duplicate names.
    let e = build(r#"(chains: [Aim(name: "x", joints: ["head"]), Aim(name: "x", joints: ["neck"])])"#);
    assert_eq!(e, IkRigError::DuplicateChain { chain: "x".into() });
    // References to missing or wrong-kind chains.
    let e = build(r#"(chains: [Aim(name: "look", joints: ["head"])], foot_placement: (left: "look", right: "r", pelvis: "hips", foot_height: 0.08))"#);
    assert!(matches!(&e, IkRigError::UnknownChain { what: "foot_placement.left", expected: "TwoBone", .. }), "{e}");
    let e = build(r#"(chains: [TwoBone(name: "leg", start: "thigh.L", mid: "shin.L", end: "foot.L")], look_at: "leg")"#);
    assert!(matches!(&e, IkRigError::UnknownChain { what: "look_at", expected: "Aim", .. }), "{e}");
    // Settings out of range, weights of the wrong length, an empty aim chain.
    let e = build(r#"(chains: [TwoBone(name: "leg", start: "thigh.L", mid: "shin.L", end: "foot.L", settings: (soften: 1.5))])"#);
    assert!(matches!(&e, IkRigError::Settings { chain, .. } if chain == "leg"), "{e}");
    let e = build(r#"(chains: [Aim(name: "x", joints: ["neck", "head"], weights: [1.0])])"#);
    assert!(matches!(&e, IkRigError::Settings { .. }), "{e}");
    let e = build(r#"(chains: [Aim(name: "x", joints: [])])"#);
    assert!(matches!(&e, IkRigError::AimLength { count: 0, .. }), "{e}");
    // Foot placement: the same leg twice, a pelvis below the legs.
    let legs = r#"TwoBone(name: "a", start: "thigh.L", mid: "shin.L", end: "foot.L"), TwoBone(name: "b", start: "thigh.R", mid: "shin.R", end: "foot.R")"#;
    let e = build(&format!(r#"(chains: [{legs}], foot_placement: (left: "a", right: "a", pelvis: "hips", foot_height: 0.08))"#));
    assert!(matches!(e, IkRigError::FootPlacement(_)), "{e}");
    let e = build(&format!(r#"(chains: [{legs}], foot_placement: (left: "a", right: "b", pelvis: "spine", foot_height: 0.08))"#));
    assert!(matches!(e, IkRigError::FootPlacement(_)), "{e}");
    println!("foot placement error: {e}");
}

#[test]
fn ron_errors_have_file_line_and_column() {
    let text = "(\n    chains: [\n        TwoBone(name: \"leg\", start: \"thigh.L\", mid: \"shin.L\", end: 3),\n    ],\n)";
    let e = RawIkRig::<GlamBackend>::from_ron(text, "broken.ik.ron").unwrap_err();
    let message = e.to_string();
    println!("syntax error: {message}");
    assert!(message.starts_with("broken.ik.ron:3:"), "{message}");
    let e = RawIkRig::<GlamBackend>::from_ron("(chains: [], extra: 1)", "x.ik.ron").unwrap_err();
    assert!(e.to_string().starts_with("x.ik.ron:1:"), "{e}");
}

// ------------------------------------------------------------------ weights

#[test]
fn weight_zero_leaves_pose_and_model_exactly() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let pose0 = walk_pose(&d, 0.3);
    let model0 = model_of(&d.skeleton, &pose0);
    let check = |targets: &IkTargets, what: &str| {
        let (mut pose, mut model) = (pose0.clone(), model0.clone());
        IkRigJob { rig: &rig, skeleton: &d.skeleton, targets, pose: &mut pose, model: &mut model }.run().unwrap();
        assert!(pose == pose0 && model == model0, "{what}: the pose changed");
    };
    let mut targets = IkTargets::new(&rig);
    // Targets set but weights 0 (the defaults), no ground: nothing runs.
    targets.set_target(rig.chain_id("look").unwrap(), Vec3::new(2.0, 1.0, 1.0));
    targets.set_target(rig.chain_id("arm.L").unwrap(), Vec3::new(0.3, 1.0, 0.3));
    check(&targets, "defaults");
    // Ground raised, but foot placement off in three ways.
    targets.set_ground(Foot::Left, 0.1, Vec3::Y);
    targets.set_ground(Foot::Right, 0.1, Vec3::Y);
    targets.set_foot_weight(0.0);
    check(&targets, "foot weight 0");
    targets.set_foot_weight(1.0);
    targets.set_contact(Foot::Left, 0.0);
    targets.set_contact(Foot::Right, 0.0);
    check(&targets, "contact 0");
    targets.set_contact(Foot::Left, 1.0);
    targets.set_contact(Foot::Right, 1.0);
    targets.set_weight(rig.chain_id("leg.L").unwrap(), 0.0);
    targets.set_weight(rig.chain_id("leg.R").unwrap(), 0.0);
    check(&targets, "leg weights 0");
}

// ---------------------------------------------------------- foot placement

#[test]
fn raised_ground_lifts_the_feet() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let foot = rig.foot_placement().unwrap().clone();
    let (mut worst, mut worst_len, mut worst_xz, mut worst_turn) = (0.0f32, 0.0f32, 0.0f32, 0.0f32);
    let mut poses = vec![("rest", d.skeleton.rest_pose().to_vec())];
    for i in 0..8 {
        poses.push(("walk", walk_pose(&d, i as f32 / 8.0)));
    }
    for (what, pose) in &poses {
        let before = model_of(&d.skeleton, pose);
        let (_, after) = place(&d, &rig, pose, 0.1, 0.1);
        for a in foot.ankles() {
            let (b, n) = (pos(&before[a]), pos(&after[a]));
            let wanted = 0.1 + b.y.max(foot.foot_height());
            worst = worst.max((n.y - wanted).abs());
            worst_xz = worst_xz.max(Vec3::new(n.x - b.x, 0.0, n.z - b.z).length());
            // The foot keeps its animated orientation (the knee bend does not tilt it).
            let (rb, rn) = (before[a].to_scale_rotation_translation().1, after[a].to_scale_rotation_translation().1);
            worst_turn = worst_turn.max(rb.angle_between(rn));
            if *what == "rest" {
                assert!((n.y - b.y - 0.1).abs() < 1e-4, "rest: ankle lifted by {}", n.y - b.y);
            }
        }
        // The pelvis stays (the legs bend), bone lengths are kept.
        assert!(pos(&after[foot.pelvis()]).distance(pos(&before[foot.pelvis()])) < 1e-6, "{what}: pelvis moved");
        for (x, y) in bone_lengths(&d, &before).iter().zip(bone_lengths(&d, &after)) {
            worst_len = worst_len.max((x - y).abs());
        }
    }
    println!("raised ground +0.1 m: ankle height error {worst:.2e} m, horizontal drift {worst_xz:.2e} m, bone length change {worst_len:.2e} m, foot orientation change {worst_turn:.2e} rad ({} poses)", poses.len());
    assert!(worst < 1e-4 && worst_xz < 1e-4 && worst_len < 1e-5 && worst_turn < 1e-3);
}

#[test]
fn lowered_ground_lowers_the_pelvis() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let foot = rig.foot_placement().unwrap().clone();
    let (mut worst, mut worst_pelvis) = (0.0f32, 0.0f32);
    for i in 0..9 {
        let pose = if i == 8 { d.skeleton.rest_pose().to_vec() } else { walk_pose(&d, i as f32 / 8.0) };
        let before = model_of(&d.skeleton, &pose);
        let (_, after) = place(&d, &rig, &pose, -0.1, -0.1);
        let drop = pos(&before[foot.pelvis()]).y - pos(&after[foot.pelvis()]).y;
        // The lower foot decides: both need ground + max(ankle, foot height) - ankle.
        let need = foot.ankles().map(|a| -(-0.1 + pos(&before[a]).y.max(foot.foot_height()) - pos(&before[a]).y));
        worst_pelvis = worst_pelvis.max((drop - need[0].max(need[1])).abs());
        for a in foot.ankles() {
            let wanted = -0.1 + pos(&before[a]).y.max(foot.foot_height());
            worst = worst.max((pos(&after[a]).y - wanted).abs());
        }
    }
    println!("lowered ground -0.1 m: pelvis drop error {worst_pelvis:.2e} m, ankle height error {worst:.2e} m");
    assert!(worst_pelvis < 1e-5 && worst < 1e-4);
}

#[test]
fn uneven_ground_and_step_limits() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let foot = rig.foot_placement().unwrap().clone();
    let [l, r] = foot.ankles();
    let rest = d.skeleton.rest_pose().to_vec();
    let before = model_of(&d.skeleton, &rest);
    // Left on a 5 cm step, right 8 cm down: pelvis down 8 cm, left knee bends 13 cm.
    let (_, after) = place(&d, &rig, &rest, 0.05, -0.08);
    let drop = pos(&before[foot.pelvis()]).y - pos(&after[foot.pelvis()]).y;
    println!("uneven ground: pelvis drop {drop:.5} m (want 0.08), left ankle {:.5} (want 0.13), right ankle {:.5} (want 0.0)", pos(&after[l]).y, pos(&after[r]).y);
    assert!((drop - 0.08).abs() < 1e-5);
    assert!((pos(&after[l]).y - 0.13).abs() < 1e-4 && (pos(&after[r]).y - 0.0).abs() < 1e-4);
    // Beyond the limits (0.35 m): clamped.
    let (_, after) = place(&d, &rig, &rest, 0.0, -1.0);
    let drop = pos(&before[foot.pelvis()]).y - pos(&after[foot.pelvis()]).y;
    assert!((drop - foot.max_step_down()).abs() < 1e-5, "drop {drop}");
    assert!((pos(&after[r]).y - (0.08 - 0.35)).abs() < 1e-4);
    let (_, after) = place(&d, &rig, &rest, 1.0, 0.0);
    assert!((pos(&after[l]).y - (0.08 + foot.max_step_up())).abs() < 1e-4, "{}", pos(&after[l]).y);
    // Half a foot weight: half the change.
    let mut targets = IkTargets::new(&rig);
    targets.set_ground(Foot::Left, 0.1, Vec3::Y);
    targets.set_ground(Foot::Right, 0.1, Vec3::Y);
    targets.set_foot_weight(0.5);
    let (mut pose, mut model) = (rest.clone(), before.clone());
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    assert!((pos(&model[l]).y - 0.13).abs() < 1e-4, "{}", pos(&model[l]).y);
}

#[test]
fn sloped_ground_tilts_the_feet() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let [l, _] = rig.foot_placement().unwrap().ankles();
    let rest = d.skeleton.rest_pose().to_vec();
    let before = model_of(&d.skeleton, &rest);
    // A 0.3 rad slope rising along +Z (within max_foot_angle 0.5).
    let normal = Vec3::new(0.0, 0.3f32.cos(), -0.3f32.sin());
    let mut targets = IkTargets::new(&rig);
    targets.set_ground(Foot::Left, 0.05, normal);
    targets.set_ground(Foot::Right, 0.05, normal);
    let (mut pose, mut model) = (rest.clone(), before.clone());
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    // The foot's rest "up" (model +Y at rest, in the ankle's space) now along the normal.
    let up_local = before[l].inverse().transform_vector3(Vec3::Y);
    let up_now = model[l].transform_vector3(up_local).normalize();
    let angle = up_now.angle_between(normal);
    println!("slope 0.3 rad: foot up vs ground normal {angle:.2e} rad; ankle height {:.5} (want 0.13)", pos(&model[l]).y);
    assert!(angle < 1e-3 && (pos(&model[l]).y - 0.13).abs() < 1e-4);
    // Steeper than max_foot_angle: tilted by the limit.
    let steep = Vec3::new(0.0, 0.9f32.cos(), -0.9f32.sin());
    targets.set_ground(Foot::Left, 0.05, steep);
    let (mut pose, mut model) = (rest, before.clone());
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    let tilt = model[l].transform_vector3(up_local).normalize().angle_between(Vec3::Y);
    assert!((tilt - 0.5).abs() < 1e-3, "tilt {tilt}");
}

// ------------------------------------------------------------ other chains

/// Angle between the head's forward (from the eyes) and the eyes-to-target line.
fn look_error(model: &[Mat4], head: usize, target: Vec3) -> f32 {
    let eyes = model[head].transform_point3(Vec3::new(0.0, 0.08, 0.09));
    model[head].transform_vector3(Vec3::Z).angle_between(target - eyes)
}

#[test]
fn look_at_points_the_head_at_the_target() {
    let d = demo();
    let head = d.skeleton.joint_index("head").unwrap();
    // Unlimited chain: exact.
    let raw = RawIkRig::from_ron(r#"(chains: [Aim(name: "look", joints: ["spine", "chest", "neck", "head"], weights: [0.1, 0.2, 0.3, 0.4], offset: (0.0, 0.08, 0.09))])"#, "l.ik.ron").unwrap();
    let rig = raw.build(&d.skeleton).unwrap();
    let look = rig.look_at().unwrap();
    let pose0 = walk_pose(&d, 0.4);
    let model0 = model_of(&d.skeleton, &pose0);
    let target = Vec3::new(1.5, 1.2, 0.8);
    let mut targets = IkTargets::new(&rig);
    targets.set(look, target, 1.0);
    let (mut pose, mut model) = (pose0.clone(), model0.clone());
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    let (before, after) = (look_error(&model0, head, target), look_error(&model, head, target));
    println!("look-at (no limits): head-to-target angle {before:.3} rad -> {after:.2e} rad");
    assert!(after < 1e-3, "{after}");
    // Every chain joint took part of the turn.
    for name in ["spine", "chest", "neck", "head"] {
        let j = d.skeleton.joint_index(name).unwrap();
        assert!(pose[j].rotation.angle_between(pose0[j].rotation) > 1e-3, "{name} did not turn");
    }
    // The shipped (limited) chain turns towards a side target, partly.
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let mut targets = IkTargets::new(&rig);
    let side = Vec3::new(3.0, 1.6, 0.5);
    targets.set(rig.look_at().unwrap(), side, 1.0);
    let (mut pose, mut model) = (pose0.clone(), model0.clone());
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    let (b, a) = (look_error(&model0, head, side), look_error(&model, head, side));
    println!("look-at (shipped limits), target to the side: {b:.3} rad -> {a:.3} rad");
    assert!(a < 0.05 && a < b);
    // Half weight: about half the turn.
    targets.set_weight(rig.look_at().unwrap(), 0.5);
    let (mut pose, mut model) = (pose0, model0);
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    let h = look_error(&model, head, side);
    assert!(h > a + 0.2 && h < b - 0.2, "half weight {h} between {a} and {b}");
}

#[test]
fn arm_chain_reaches_its_target() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let arm = rig.chain_id("arm.L").unwrap();
    let hand = d.skeleton.joint_index("hand.L").unwrap();
    let elbow = d.skeleton.joint_index("forearm.L").unwrap();
    let rest = d.skeleton.rest_pose().to_vec();
    let before = model_of(&d.skeleton, &rest);
    let target = Vec3::new(0.3, 1.25, 0.3);
    let mut targets = IkTargets::new(&rig);
    targets.set(arm, target, 1.0);
    let (mut pose, mut model) = (rest, before.clone());
    IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
    let error = pos(&model[hand]).distance(target);
    println!("arm chain: hand to target {error:.2e} m");
    assert!(error < 1e-4);
    // The elbow points backwards (the pole), away from the shoulder-hand line.
    let shoulder = pos(&model[d.skeleton.joint_index("upper_arm.L").unwrap()]);
    let line = (target - shoulder).normalize();
    let e = pos(&model[elbow]) - shoulder;
    let across = e - line * e.dot(line);
    assert!(across.dot(Vec3::NEG_Z) > 0.0, "elbow bends {across}");
    // The other arm and the legs did not move.
    let other = d.skeleton.joint_index("hand.R").unwrap();
    assert_eq!(model[other], before[other]);
}

#[test]
fn validation_rejects_bad_inputs() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let mut pose = d.skeleton.rest_pose().to_vec();
    let mut model = model_of(&d.skeleton, &pose);
    let mut targets = IkTargets::new(&rig);
    targets.set_weight(rig.look_at().unwrap(), 1.5);
    assert!(matches!(IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.validate(), Err(IkError::OutOfRange { .. })));
    let mut targets = IkTargets::new(&rig);
    targets.set_target(rig.look_at().unwrap(), Vec3::NAN);
    assert!(matches!(IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.validate(), Err(IkError::NonFinite { .. })));
    let other = RawIkRig::from_ron(r#"(chains: [Aim(name: "x", joints: ["head"])])"#, "x").unwrap().build(&d.skeleton).unwrap();
    let targets = IkTargets::new(&other);
    assert!(matches!(IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.validate(), Err(IkError::LengthMismatch { .. })));
    let targets = IkTargets::new(&rig);
    let mut short = vec![Mat4::IDENTITY; 3];
    assert!(matches!(IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut short }.validate(), Err(IkError::LengthMismatch { .. })));
}

// ----------------------------------------------------------- no allocation

thread_local!(static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) });
struct Counting;
unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

#[test]
fn the_stage_does_not_allocate() {
    let d = demo();
    let rig = shipped_rig().build(&d.skeleton).unwrap();
    let mut targets = IkTargets::new(&rig);
    targets.set_ground(Foot::Left, 0.07, Vec3::new(0.1, 1.0, 0.0));
    targets.set_ground(Foot::Right, -0.05, Vec3::Y);
    targets.set(rig.look_at().unwrap(), Vec3::new(1.0, 1.5, 1.0), 1.0);
    targets.set(rig.chain_id("arm.R").unwrap(), Vec3::new(-0.3, 1.2, 0.3), 1.0);
    let mut pose = walk_pose(&d, 0.2);
    let mut model = model_of(&d.skeleton, &pose);
    let before = ALLOCATIONS.with(|c| c.get());
    for _ in 0..10 {
        IkRigJob { rig: &rig, skeleton: &d.skeleton, targets: &targets, pose: &mut pose, model: &mut model }.run().unwrap();
        LocalToModelJob { skeleton: &d.skeleton, input: &pose, output: &mut model }.run().unwrap();
    }
    assert_eq!(ALLOCATIONS.with(|c| c.get()) - before, 0, "the IK stage allocated");
}

//! Retargeting between the project's two generated characters (no
//! `../shared` needed): the demo character (`assets/demo/character.glb`,
//! Blender-style names, bones along +Y) onto the robot
//! (`assets/demo/robot.glb`, Unreal-style names, three spine bones, bones
//! along ±X, legs 29 % longer, torso 27 % shorter, shoulders 42 % wider).

mod support;

use support::{demo_rig, rotation_angle, sample_fresh};
use tromotion_core::glam::{Mat4, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::retarget::*;
use tromotion_core::*;

fn robot() -> Skeleton {
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/robot.glb");
    let import = import_file::<GlamBackend>(path, &ImportOptions::default()).unwrap();
    assert!(import.clips.is_empty(), "the robot has no animations of its own");
    import.skeletons[0].skeleton.clone()
}

fn model(skeleton: &Skeleton, pose: &[JointTransform]) -> Vec<Mat4> {
    let mut out = vec![Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: pose, output: &mut out }.run().unwrap();
    out
}

/// The map the Bevy plugin builds for `with_retarget_from`: humanoid bones,
/// everything else by identical name (here `root`).
fn plugin_map(demo: &Skeleton, robot: &Skeleton) -> RetargetMap {
    let (mut raw, _) = RawRetargetMap::humanoid(demo, robot);
    raw.match_names = true;
    raw.build(demo, robot).unwrap()
}

#[test]
fn humanoid_map_pairs_every_bone_both_characters_have() {
    let ((demo, _), robot) = (demo_rig(), robot());
    let (a, b) = (classify_humanoid(&demo), classify_humanoid(&robot));
    let both: Vec<HumanoidBone> = HumanoidBone::ALL.into_iter().filter(|&x| a.get(x).is_some() && b.get(x).is_some()).collect();
    let (_, report) = humanoid(&demo, &robot);
    println!("demo -> robot:\n{report}");
    assert_eq!(report.matched.iter().map(|m| m.bone).collect::<Vec<_>>(), both);
    assert_eq!(both.len(), 21, "every canonical bone but Spine1");
    assert_eq!(b.missing(), vec![], "the robot has all 22");
    assert_eq!(report.missing_in_source, vec![HumanoidBone::Spine1]);
    #[rustfmt::skip]
    let expected = [
        ("hips", "pelvis"), ("spine", "spine_01"), ("chest", "spine_03"), ("neck", "neck_01"), ("head", "head"),
        ("shoulder.L", "clavicle_l"), ("upper_arm.L", "upperarm_l"), ("forearm.L", "lowerarm_l"), ("hand.L", "hand_l"),
        ("shoulder.R", "clavicle_r"), ("upper_arm.R", "upperarm_r"), ("forearm.R", "lowerarm_r"), ("hand.R", "hand_r"),
        ("thigh.L", "thigh_l"), ("shin.L", "calf_l"), ("foot.L", "foot_l"), ("toe.L", "ball_l"),
        ("thigh.R", "thigh_r"), ("shin.R", "calf_r"), ("foot.R", "foot_r"), ("toe.R", "ball_r"),
    ];
    let pairs: Vec<(&str, &str)> = report.matched.iter().map(|m| (m.source.as_str(), m.target.as_str())).collect();
    assert_eq!(pairs, expected);
    // `spine_02` (the robot's extra spine bone) keeps its rest pose.
    assert_eq!(report.unmatched_target, ["Robot", "root", "spine_02"]);
    assert_eq!(report.unmatched_source, ["Character", "root"]);
    // The plugin's map adds root -> root by name, so root motion has its joint.
    let map = plugin_map(&demo, &robot);
    assert_eq!(map.mapped_count(), 22);
    assert_eq!((robot.joint_names()[map.root_joint()].as_str(), robot.joint_names()[map.hips_joint()].as_str()), ("root", "pelvis"));
}

/// The robot's ankles against the demo's ground, scaled by the hip scale
/// `k`, while the demo character's feet are on the ground.
#[derive(Debug, Default)]
struct Contact {
    steps: usize,
    phases: usize,
    /// Largest horizontal slide speed of the robot's ankle against the
    /// scaled ground (`|Δrobot − k·Δdemo|`), m/s.
    slide_max: f32,
    /// Its mean, m/s.
    slide_mean: f32,
    /// The demo's own ankle speed during contact, scaled by `k` (mean, m/s).
    ground_speed_mean: f32,
    /// Largest net horizontal drift against the scaled ground over one contact phase, m.
    drift_max: f32,
    /// Largest `|(robot ankle height − its rest height) − k·(demo's − its rest height)|`, m.
    height_max: f32,
}

#[test]
fn walk_onto_the_robot_keeps_the_feet_planted() {
    let ((demo, clips), robot) = (demo_rig(), robot());
    let walk = clips.iter().find(|c| c.name() == "Walk").unwrap();
    let map = plugin_map(&demo, &robot);
    let (rest_a, rest_b) = (model(&demo, demo.rest_pose()), model(&robot, robot.rest_pose()));
    let feet = [("foot.L", "foot_l"), ("foot.R", "foot_r")].map(|(a, b)| (demo.joint_index(a).unwrap(), robot.joint_index(b).unwrap()));
    // Leg heights (the hip scale's definition): the upper legs above the
    // lowest foot joint (the ball of the foot) at rest.
    let leg = |s: &Skeleton, m: &[Mat4], thigh: &str, toe: &str| m[s.joint_index(thigh).unwrap()].w_axis.y - m[s.joint_index(toe).unwrap()].w_axis.y;
    let leg_a = leg(&demo, &rest_a, "thigh.L", "toe.L");
    let leg_b = leg(&robot, &rest_b, "thigh_l", "ball_l");
    let k = map.hip_scale();
    assert!((k - leg_b / leg_a).abs() < 1e-5, "hip scale {k} vs {}", leg_b / leg_a);

    let frames = 240; // 240 samples over the 1 s clip
    let mut samples = Vec::with_capacity(frames + 1);
    let mut worst_rotation = 0.0f32;
    let rotation = |m: &Mat4| m.to_scale_rotation_translation().1;
    for i in 0..=frames {
        let t = walk.duration_seconds() * i as f32 / frames as f32;
        let source = sample_fresh(&demo, walk, t, LoopMode::Once);
        let mut out = robot.rest_pose().to_vec();
        RetargetJob { map: &map, source_pose: &source, output: &mut out }.run().unwrap();
        assert!(out.iter().all(JointTransform::is_finite), "t={t}: non-finite pose");
        let (ma, mb) = (model(&demo, &source), model(&robot, &out));
        assert!(mb.iter().all(|m| m.is_finite()), "t={t}: non-finite model matrix");
        for (j, m) in mb.iter().enumerate() {
            if let Some(s) = map.source_joint(j) {
                let (delta_a, delta_b) = (rotation(&ma[s]) * rotation(&rest_a[s]).inverse(), rotation(m) * rotation(&rest_b[j]).inverse());
                worst_rotation = worst_rotation.max(rotation_angle(delta_a, delta_b));
            }
        }
        samples.push((t, feet.map(|(a, b)| (ma[a].w_axis.truncate(), mb[b].w_axis.truncate())), mb[robot.joint_index("root").unwrap()].w_axis.truncate()));
    }
    // Root motion: the demo's 1.4 m per loop, scaled by k, along +Z.
    let travelled = samples.last().unwrap().2 - samples[0].2;
    assert!((travelled - Vec3::new(0.0, 0.0, 1.4 * k)).length() < 1e-4, "root travelled {travelled}");

    // Contact: the demo's ankle within 3 % of its leg height of its lowest
    // point. The generated Walk carries root motion but is a parametric gait,
    // so even the demo's own planted foot moves in model space; as in
    // tests/retarget.rs the robot's slide is measured against the ground the
    // demo walks on, scaled by k: the robot's ankle moves (horizontally and
    // vertically, from its rest height) k times as far as the demo's.
    let horizontal = |v: Vec3| Vec3::new(v.x, 0.0, v.z);
    let mut c = Contact::default();
    for (f, &(_, robot_ankle)) in feet.iter().enumerate() {
        let rest_height = rest_b[robot_ankle].w_axis.y;
        let rest_height_a = rest_a[feet[f].0].w_axis.y;
        let lowest = samples.iter().map(|s| s.1[f].0.y).fold(f32::INFINITY, f32::min);
        let lowest_b = samples.iter().map(|s| s.1[f].1.y).fold(f32::INFINITY, f32::min);
        assert!(lowest_b >= rest_height - 0.01, "{}: the robot's ankle sinks to {lowest_b} (rest {rest_height})", robot.joint_names()[robot_ankle]);
        let mut drift: Option<Vec3> = None;
        for w in samples.windows(2) {
            let ((t0, p0, _), (t1, p1, _)) = (&w[0], &w[1]);
            let ((a0, b0), (a1, b1)) = (p0[f], p1[f]);
            if a0.y.max(a1.y) <= lowest + 0.03 * leg_a {
                let slide = horizontal((b1 - b0) - k * (a1 - a0));
                c.slide_max = c.slide_max.max(slide.length() / (t1 - t0));
                c.slide_mean += slide.length() / (t1 - t0);
                c.ground_speed_mean += horizontal(k * (a1 - a0)).length() / (t1 - t0);
                for (a, b) in [(a0, b0), (a1, b1)] {
                    c.height_max = c.height_max.max(((b.y - rest_height) - k * (a.y - rest_height_a)).abs());
                }
                c.steps += 1;
                *drift.get_or_insert(Vec3::ZERO) += slide;
            } else if let Some(d) = drift.take() {
                c.drift_max = c.drift_max.max(d.length());
                c.phases += 1;
            }
        }
        if let Some(d) = drift {
            c.drift_max = c.drift_max.max(d.length());
            c.phases += 1;
        }
    }
    c.slide_mean /= c.steps.max(1) as f32;
    c.ground_speed_mean /= c.steps.max(1) as f32;
    let speed = 1.4 * k;
    println!(
        "demo Walk -> robot: hip scale {k:.4} (legs {leg_a:.3} m -> {leg_b:.3} m), root {:.4} m per loop; {} contact steps in {} phases: ankle slide against the scaled ground max {:.4} m/s, mean {:.4} m/s (the demo's own ankle in those steps, scaled: mean {:.3} m/s; walking speed {speed:.3} m/s), net drift per phase max {:.2} mm, ankle height error max {:.2} mm; rotations vs rest: worst {worst_rotation:.2e} rad",
        travelled.z, c.steps, c.phases, c.slide_max, c.slide_mean, c.ground_speed_mean, 1e3 * c.drift_max, 1e3 * c.height_max
    );
    // Tolerances: over a contact phase the robot's ankle drifts by at most 1 %
    // of its leg height (1.1 cm) against the scaled ground, its mean slide
    // speed stays below 2 % of its walking speed, and its height above its
    // rest height is k times the demo's within 5 mm (the robot's thigh:shin
    // ratio, 1.04, and hip width differ from the demo's, 1.0, so the scaled
    // ankle arc is close but not exact).
    assert!(c.steps >= 60 && c.phases >= 2, "{c:?}");
    assert!(c.drift_max <= 0.01 * leg_b, "{c:?}");
    assert!(c.slide_mean <= 0.02 * speed, "{c:?}");
    assert!(c.height_max <= 0.005, "{c:?}");
    assert!(worst_rotation <= 1e-4, "rotations relative to rest: {worst_rotation}");
}

/// The robot's IK rig (used by `examples/foot_ik.rs`) fits its skeleton.
#[test]
fn the_robot_ik_rig_fits_the_robot() {
    let robot = robot();
    let rig = tromotion_core::ik::rig::RawIkRig::from_ron(include_str!("../../assets/demo/robot.ik.ron"), "robot.ik.ron").unwrap_or_else(|e| panic!("{e}"));
    let rig = rig.build(&robot).unwrap_or_else(|e| panic!("{e}"));
    let placement = rig.foot_placement().expect("foot placement");
    let names = |joints: &[usize]| joints.iter().map(|&j| robot.joint_names()[j].clone()).collect::<Vec<_>>();
    assert_eq!(names(&placement.ankles()), ["foot_l", "foot_r"]);
    assert_eq!(names(&[placement.pelvis()]), ["pelvis"]);
}

//! BVH motion capture: the CMU files in `../shared/assets/mocap` import with
//! the frame counts and durations their licence file states, move plausibly
//! (the rotation convention keeps both feet on one ground), classify as
//! humanoids, and retarget onto glTF characters (rotations transferred, hips
//! travelling the scaled path).

mod support;

use support::{demo_rig, model, shared_assets, walk_metrics};
use tromotion_core::bvh::{import_bvh_file, BvhImport, BvhOptions};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::retarget::*;
use tromotion_core::*;

fn cmu(dir: &std::path::Path, name: &str) -> BvhImport {
    import_bvh_file(dir.join("mocap").join(name), &BvhOptions::default()).unwrap()
}

#[test]
fn cmu_files_import_with_their_stated_frames_and_travel() {
    let Some(dir) = shared_assets() else { return };
    // Frames, durations and net travel as ../shared/assets/mocap/LICENSES.md states them.
    for (name, frames, seconds, net) in [("131_01.bvh", 994, 8.28, 46.0), ("131_02.bvh", 1247, 10.39, 30.0), ("131_03.bvh", 1102, 9.18, 58.0)] {
        let bvh = cmu(&dir, name);
        assert_eq!(bvh.frame_count, frames, "{name}");
        // 31 joints and 7 end sites; 96 channels (6 on the root, 3 on every other joint).
        assert_eq!(bvh.skeleton.joint_count(), 38, "{name}");
        assert_eq!(bvh.channels.iter().map(Vec::len).sum::<usize>(), 96, "{name}");
        assert!((bvh.clip.duration_seconds() - seconds).abs() < 0.01, "{name}: {} s", bvh.clip.duration_seconds());
        let skeleton = &bvh.skeleton;
        let hips = skeleton.joint_index("Hips").unwrap();
        let at = |t: f32| model(skeleton, &support::sample_fresh(skeleton, &bvh.clip, t, LoopMode::Once));
        let (first, last) = (at(0.0)[hips].w_axis, at(bvh.clip.duration_seconds())[hips].w_axis);
        let travel = ((last.x - first.x).powi(2) + (last.z - first.z).powi(2)).sqrt();
        assert!((travel - net).abs() < 0.1 * net, "{name}: root travels {travel} units net, about {net} stated");
        // The feet: over the whole take both ankles come down to one ground
        // (within 3 % of the leg), and the hips stay at standing height.
        let (left, right) = (skeleton.joint_index("LeftAnkle").unwrap(), skeleton.joint_index("RightAnkle").unwrap());
        let (mut low, mut hip_range) = ([f32::INFINITY; 2], (f32::INFINITY, f32::NEG_INFINITY));
        for k in 0..bvh.frame_count {
            let m = at(k as f32 * bvh.frame_time_seconds);
            low[0] = low[0].min(m[left].w_axis.y);
            low[1] = low[1].min(m[right].w_axis.y);
            hip_range = (hip_range.0.min(m[hips].w_axis.y), hip_range.1.max(m[hips].w_axis.y));
        }
        let leg = first.y - low[0];
        assert!((low[0] - low[1]).abs() < 0.03 * leg, "{name}: ankles' lowest {low:?}");
        // Standing at the start, a leg of human proportions (CMU units are
        // 5.6 cm: 12-20 units is 0.7-1.1 m); 131_01 crouches to 8.8 units
        // later, as its root channel says.
        assert!(leg > 12.0 && leg < 20.0 && hip_range.1 < low[0] + 1.2 * leg, "{name}: hips {hip_range:?} (first {}), leg {leg}", first.y);
    }
}

#[test]
fn cmu_names_classify_as_a_humanoid() {
    let Some(dir) = shared_assets() else { return };
    let bvh = cmu(&dir, "131_01.bvh");
    let rig = classify_humanoid(&bvh.skeleton);
    let name = |b: HumanoidBone| rig.get(b).map(|j| bvh.skeleton.joint_names()[j].as_str());
    use HumanoidBone::*;
    for (bone, expected) in [
        (Hips, "Hips"),
        (Spine, "lowerback"),
        (Spine1, "Chest"),
        (Chest, "Chest2"),
        (Neck, "lowerneck"),
        (Head, "Head"),
        (LeftShoulder, "LeftCollar"),
        (LeftUpperArm, "LeftShoulder"),
        (LeftLowerArm, "LeftElbow"),
        (LeftHand, "LeftWrist"),
        (RightShoulder, "RightCollar"),
        (RightUpperArm, "RightShoulder"),
        (RightLowerArm, "RightElbow"),
        (RightHand, "RightWrist"),
        (LeftUpperLeg, "LeftHip"),
        (LeftLowerLeg, "LeftKnee"),
        (LeftFoot, "LeftAnkle"),
        (LeftToes, "LeftToe"),
        (RightUpperLeg, "RightHip"),
        (RightLowerLeg, "RightKnee"),
        (RightFoot, "RightAnkle"),
        (RightToes, "RightToe"),
    ] {
        assert_eq!(name(bone), Some(expected), "{bone:?}");
    }
}

#[test]
fn cmu_walk_retargets_onto_gltf_characters() {
    let Some(dir) = shared_assets() else { return };
    let bvh = cmu(&dir, "131_01.bvh");
    let a = &bvh.skeleton;
    // (RobotExpressive's feet hang from its root, placed by IK, not from its
    // legs: a rotation-only retarget cannot plant them, so it is not used here.)
    let girl = import_file::<GlamBackend>(dir.join("girl.glb"), &ImportOptions::default()).unwrap();
    let (demo, _) = demo_rig();
    for (name, b, foot) in [("girl", &girl.skeletons[0].skeleton, ["Foot.L", "Foot.R"]), ("demo", &demo, ["foot.L", "foot.R"])] {
        let (raw, report) = humanoid(a, b);
        println!("131_01 -> {name}:\n{report}");
        assert!(report.matched.len() >= 15, "{name}: {report}");
        let map = raw.with_bone_alignment().build(a, b).unwrap();
        // The baked clip plays on the target and stays finite.
        let baked = retarget_clip(&map, a, b, &bvh.clip).unwrap().build(b.joint_count()).unwrap();
        for k in 0..50 {
            let pose = support::sample_fresh(b, &baked, k as f32 * 0.16, LoopMode::Once);
            assert!(model(b, &pose).iter().all(|m| m.is_finite()), "{name} t={}", k as f32 * 0.16);
        }
        let m = walk_metrics(a, &bvh.clip, b, &map, [("LeftAnkle", foot[0]), ("RightAnkle", foot[1])]);
        println!(
            "{name}: hip scale {:.4}, {} contact steps in {} phases, slide mean {:.3}/s (ground speed {:.3}/s), drift per phase max {:.4} (target leg {:.3})",
            map.hip_scale(),
            m.contacts,
            m.phases,
            m.slide_mean,
            m.ground_speed_mean,
            m.drift_max,
            m.target_leg
        );
        // Every mapped bone turns as its source turns (relative to the
        // reference poses), and the hips travel the source's path × the hip
        // scale. (Feet are not asserted planted: the mocap's ankles roll and
        // glide near the ground, and limb proportions differ; foot IK
        // plants them.)
        assert!(m.worst_rotation <= 1e-3, "{name}: rotations vs reference {}", m.worst_rotation);
        let (ha, hb) = (a.joint_index("Hips").unwrap(), map.hips_joint());
        let d = bvh.clip.duration_seconds();
        let hips_a = |t: f32| model(a, &support::sample_fresh(a, &bvh.clip, t, LoopMode::Once))[ha].w_axis;
        let hips_b = |t: f32| model(b, &support::sample_fresh(b, &baked, t, LoopMode::Once))[hb].w_axis;
        let (travel_a, travel_b) = ((hips_a(d) - hips_a(0.0)).truncate(), (hips_b(d) - hips_b(0.0)).truncate());
        assert!(
            (travel_b - map.hip_scale() * travel_a).length() <= 0.01 * travel_b.length(),
            "{name}: hips travel {travel_b} vs {}",
            map.hip_scale() * travel_a
        );
    }
}

//! Retargeting: identity (exact), a uniformly scaled copy, different rest
//! orientations, the general local formula against the model-space one,
//! humanoid name matching, two real characters (foot sliding, rotations
//! relative to rest), errors, and a state machine driving a retargeted rig.

mod support;

use support::{demo_rig, model, retarget, rotation_angle, sample_fresh, shared_assets, walk_metrics};
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::retarget::*;
use tromotion_core::state_machine::*;
use tromotion_core::*;

/// Counts this thread's allocations (tests run on parallel threads).
struct Counting;
thread_local! {
    static ALLOCATIONS: std::cell::Cell<usize> = const { std::cell::Cell::new(0) };
}
unsafe impl std::alloc::GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: std::alloc::Layout) -> *mut u8 {
        let _ = ALLOCATIONS.try_with(|c| c.set(c.get() + 1));
        unsafe { std::alloc::System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: std::alloc::Layout) {
        unsafe { std::alloc::System.dealloc(ptr, layout) }
    }
}
#[global_allocator]
static GLOBAL: Counting = Counting;

/// Model rotations as products of local rotations (the retargeting convention).
fn model_rotations(skeleton: &Skeleton, pose: &[JointTransform]) -> Vec<Quat> {
    let mut out: Vec<Quat> = Vec::with_capacity(pose.len());
    for (j, t) in pose.iter().enumerate() {
        out.push(skeleton.parent(j).map_or(t.rotation, |p| out[p] * t.rotation).normalize());
    }
    out
}

fn bits(t: &JointTransform) -> Vec<u32> {
    t.translation.to_array().iter().chain(&t.rotation.to_array()).chain(&t.scale.to_array()).map(|c| c.to_bits()).collect()
}

fn times(clip: &Clip, n: usize) -> impl Iterator<Item = f32> + '_ {
    (0..n).map(move |i| clip.duration_seconds() * i as f32 / (n - 1) as f32)
}

/// The demo skeleton with joints renamed by `rename` (unlisted names kept),
/// rest translations scaled by `scale`, and optionally an extra leaf joint.
fn variant(skeleton: &Skeleton, rename: &dyn Fn(&str) -> Option<String>, scale: f32, extra: Option<&str>) -> Skeleton {
    let mut raw = skeleton.to_raw();
    for j in &mut raw.joints {
        j.name = rename(&j.name).unwrap_or_else(|| j.name.clone());
        j.rest.translation *= scale;
        j.inverse_bind = None;
    }
    if let Some(name) = extra {
        raw.add_joint(name, Some(raw.joints.len() - 1), JointTransform::from_arrays([0.0, 0.1, 0.0], [0.0, 0.0, 0.0, 1.0], [1.0; 3]));
    }
    raw.build().unwrap()
}

#[test]
fn identity_retarget_is_exact() {
    let (skeleton, clips) = demo_rig();
    let map = RawRetargetMap::by_name().build(&skeleton, &skeleton).unwrap();
    assert_eq!(map.mapped_count(), skeleton.joint_count());
    assert_eq!(map.hip_scale(), 1.0);
    assert_eq!(skeleton.joint_names()[map.hips_joint()], "hips");
    // Aligning bones that already point the same way changes nothing.
    let aligned = RawRetargetMap::by_name().with_bone_alignment().build(&skeleton, &skeleton).unwrap();
    for clip in &clips {
        let raw = retarget_clip(&map, &skeleton, &skeleton, clip).unwrap();
        assert_eq!((raw.name.as_str(), raw.duration_seconds, raw.loop_mode), (clip.name(), clip.duration_seconds(), clip.loop_mode()));
        assert_eq!(raw.events, clip.events().to_vec());
        let baked = raw.build(skeleton.joint_count()).unwrap();
        for t in times(clip, 50) {
            let source = sample_fresh(&skeleton, clip, t, LoopMode::Once);
            let via_job = retarget(&map, &skeleton, &source);
            let via_clip = sample_fresh(&skeleton, &baked, t, LoopMode::Once);
            let via_aligned = retarget(&aligned, &skeleton, &source);
            for j in 0..skeleton.joint_count() {
                assert_eq!(bits(&via_aligned[j]), bits(&source[j]), "{} t={t} joint {j}: aligned", clip.name());
                assert_eq!(bits(&via_job[j]), bits(&source[j]), "{} t={t} joint {j}: RetargetJob", clip.name());
                assert_eq!(bits(&via_clip[j]), bits(&source[j]), "{} t={t} joint {j}: retarget_clip", clip.name());
            }
        }
    }
}

#[test]
fn scaled_copy_gives_the_scaled_motion() {
    let (skeleton, clips) = demo_rig();
    let big = variant(&skeleton, &|_| None, 1.7, None);
    let map = RawRetargetMap::by_name().build(&skeleton, &big).unwrap();
    assert!((map.hip_scale() - 1.7).abs() < 1e-5, "hip scale {}", map.hip_scale());
    let hips = skeleton.joint_index("hips").unwrap();
    let walk = clips.iter().find(|c| c.name() == "Walk").unwrap();
    let length = model(&skeleton, skeleton.rest_pose()).iter().map(|m| m.w_axis.truncate().length()).fold(0.0f32, f32::max);
    let (mut worst_rotation, mut worst_position) = (0.0f32, 0.0f32);
    for t in times(walk, 50) {
        let source = sample_fresh(&skeleton, walk, t, LoopMode::Once);
        let out = retarget(&map, &big, &source);
        for j in 0..skeleton.joint_count() {
            worst_rotation = worst_rotation.max(rotation_angle(out[j].rotation, source[j].rotation));
        }
        let displacement = out[hips].translation - big.rest_pose()[hips].translation;
        let expected = 1.7 * (source[hips].translation - skeleton.rest_pose()[hips].translation);
        assert!((displacement - expected).length() < 1e-5, "t={t}: hips displacement {displacement} vs {expected}");
        let (a, b) = (model(&skeleton, &source), model(&big, &out));
        for j in 0..skeleton.joint_count() {
            worst_position = worst_position.max((b[j].w_axis.truncate() - 1.7 * a[j].w_axis.truncate()).length());
        }
    }
    println!("scaled copy: worst rotation {worst_rotation:.2e} rad, worst position {worst_position:.2e} (L = {length:.2})");
    assert!(worst_rotation <= 1e-6);
    assert!(worst_position <= 1e-4 * length * 1.7);
    // Baked clips (LINEAR and CUBICSPLINE tracks mapped key by key) equal the job.
    for clip in &clips {
        let baked = retarget_clip(&map, &skeleton, &big, clip).unwrap().build(big.joint_count()).unwrap();
        for t in times(clip, 37) {
            let expected = retarget(&map, &big, &sample_fresh(&skeleton, clip, t, LoopMode::Once));
            support::assert_poses_near(&sample_fresh(&big, &baked, t, LoopMode::Once), &expected, 2e-5, clip.name());
        }
    }
}

/// Builds a skeleton from model-space frames and positions (unit scale).
fn from_model(names: &[&str], parents: &[Option<usize>], frames: &[Quat], positions: &[Vec3]) -> Skeleton {
    let mut raw = RawSkeleton::new();
    for (j, name) in names.iter().enumerate() {
        let (t, r) = match parents[j] {
            None => (positions[j], frames[j]),
            Some(p) => (frames[p].inverse() * (positions[j] - positions[p]), frames[p].inverse() * frames[j]),
        };
        raw.add_joint(*name, parents[j], JointTransform { translation: t, rotation: r.normalize(), scale: Vec3::ONE });
    }
    raw.build().unwrap()
}

struct Lcg(u64);
impl Lcg {
    fn unit(&mut self) -> f32 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
    fn quat(&mut self, max_angle: f32) -> Quat {
        let axis = Vec3::new(self.unit() - 0.5, self.unit() - 0.5, self.unit() - 0.5).normalize_or(Vec3::Y);
        Quat::from_axis_angle(axis, (self.unit() * 2.0 - 1.0) * max_angle)
    }
    fn vec(&mut self, size: f32) -> Vec3 {
        Vec3::new(self.unit() - 0.5, self.unit() - 0.5, self.unit() - 0.5) * 2.0 * size
    }
}

#[test]
fn retarget_job_allocates_nothing_and_is_backend_generic() {
    let (skeleton, clips) = demo_rig();
    let other = variant(&skeleton, &renamer("ue"), 1.3, None);
    let map = humanoid(&skeleton, &other).0.with_bone_alignment().build(&skeleton, &other).unwrap();
    let source = sample_fresh(&skeleton, &clips[1], 0.3, LoopMode::Once);
    let mut out = other.rest_pose().to_vec();
    let before = ALLOCATIONS.with(|c| c.get());
    for _ in 0..100 {
        RetargetJob { map: &map, source_pose: &source, output: &mut out }.run().unwrap();
    }
    assert_eq!(ALLOCATIONS.with(|c| c.get()), before, "RetargetJob allocated");
    // The same identity retarget through the nalgebra backend is exact too.
    let import = import_file::<NalgebraBackend>(support::demo_character(), &ImportOptions::default()).unwrap();
    let (skeleton, walk) = (&import.skeletons[0].skeleton, &import.clips[1].clip);
    let map = RawRetargetMap::by_name().build(skeleton, skeleton).unwrap();
    let mut pose = skeleton.rest_pose().to_vec();
    SamplingJob { skeleton, clip: walk, time_seconds: 0.37, loop_mode: LoopMode::Once, context: &mut SamplingContext::new(0), output: &mut pose }.run().unwrap();
    let mut out = pose.clone();
    RetargetJob { map: &map, source_pose: &pose, output: &mut out }.run().unwrap();
    assert_eq!(out, pose);
}

#[test]
fn different_rest_orientations_transfer_the_motion() {
    let positions = [Vec3::ZERO, Vec3::new(0.0, 1.0, 0.0), Vec3::new(0.3, 1.8, 0.0)];
    let a = from_model(&["a0", "a1", "a2"], &[None, Some(0), Some(1)], &[Quat::IDENTITY; 3], &positions);
    // B: a Z-up parent frame, each bone rolled 90° about its own axis.
    let up = Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2);
    let roll = |j: usize| Quat::from_axis_angle((positions[(j + 1).min(2)] - positions[j.min(1)]).normalize(), std::f32::consts::FRAC_PI_2);
    let frames_b = [up * roll(0), roll(1) * up, roll(2) * Quat::from_rotation_z(0.4)];
    let b = from_model(&["b0", "b1", "b2"], &[None, Some(0), Some(1)], &frames_b, &positions.map(|p| p * 1.3));
    let map = RawRetargetMap::new().with_pair("a0", "b0").with_pair("a1", "b1").with_pair("a2", "b2").with_hip_scale(1.3).build(&a, &b).unwrap();
    let mut rng = Lcg(3);
    let mut worst = 0.0f32;
    for _ in 0..200 {
        let mut pose = a.rest_pose().to_vec();
        for t in &mut pose {
            t.rotation = rng.quat(2.5) * t.rotation;
        }
        let out = retarget(&map, &b, &pose);
        let (ma, mb) = (model(&a, &pose), model(&b, &out));
        for (parent, child) in [(0, 1), (1, 2)] {
            let da = (ma[child].w_axis - ma[parent].w_axis).truncate().normalize();
            let db = (mb[child].w_axis - mb[parent].w_axis).truncate().normalize();
            worst = worst.max((da - db).length());
        }
        // The raw local quaternions differ: the motion, not the numbers, transfers.
        assert!(rotation_angle(out[1].rotation, pose[1].rotation) > 1e-3);
    }
    println!("different rest orientations: worst bone direction error {worst:.2e}");
    assert!(worst <= 1e-5);
}

#[test]
fn local_formula_matches_the_model_space_formula() {
    let mut rng = Lcg(11);
    // Source: an unmapped animated parent, a joint the target skips, an
    // IK-style foot parented to the root.
    let src_parents = [None, Some(0), Some(1), Some(2), Some(3), Some(1), Some(4)];
    let src_names = ["a_rig", "a0", "a1", "a2", "a3", "a4", "a5"];
    let tgt_parents = [None, Some(0), Some(1), Some(2), Some(3), Some(4), Some(5), Some(6)];
    let tgt_names = ["b_armature", "b1", "b2", "b3", "b4", "b5", "b6", "b7"];
    let random_skeleton = |rng: &mut Lcg, names: &[&str], parents: &[Option<usize>]| {
        let frames: Vec<Quat> = names.iter().map(|_| rng.quat(3.0)).collect();
        let positions: Vec<Vec3> = names.iter().map(|_| rng.vec(1.0)).collect();
        from_model(names, parents, &frames, &positions)
    };
    let a = random_skeleton(&mut rng, &src_names, &src_parents);
    let b = random_skeleton(&mut rng, &tgt_names, &tgt_parents);
    // b3 folds a2; b5's source a4 is no descendant of a3 (b3's source); b7's
    // source a1 is an ancestor of b6's source; b_armature and b4 are unmapped.
    let pairs = [("a0", "b1"), ("a1", "b2"), ("a3", "b3"), ("a4", "b5"), ("a5", "b6"), ("a1", "b7")];
    let map = pairs.iter().fold(RawRetargetMap::new(), |m, (s, t)| m.with_pair(*s, *t)).with_hip_scale(1.5).build(&a, &b).unwrap();
    assert_eq!(b.joint_names()[map.root_joint()], "b1");
    let rest_a = model_rotations(&a, a.rest_pose());
    let rest_b = model_rotations(&b, b.rest_pose());
    let rest_pos_a = model(&a, a.rest_pose());
    let rest_pos_b = model(&b, b.rest_pose());
    let (mut worst_rotation, mut worst_position) = (0.0f32, 0.0f32);
    for _ in 0..500 {
        let mut pose = a.rest_pose().to_vec();
        for t in &mut pose {
            t.rotation = rng.quat(3.0) * t.rotation;
            t.translation += rng.vec(0.2);
        }
        let out = retarget(&map, &b, &pose);
        let (qa, qb) = (model_rotations(&a, &pose), model_rotations(&b, &out));
        for j in 0..b.joint_count() {
            match map.source_joint(j) {
                Some(s) => worst_rotation = worst_rotation.max(rotation_angle(qb[j], qa[s] * rest_a[s].inverse() * rest_b[j])),
                None => assert_eq!(out[j].rotation, b.rest_pose()[j].rotation),
            }
        }
        // The root's model position: rest + hip_scale × the source displacement.
        let (ma, mb) = (model(&a, &pose), model(&b, &out));
        let expected = rest_pos_b[1].w_axis.truncate() + 1.5 * (ma[1].w_axis - rest_pos_a[1].w_axis).truncate();
        worst_position = worst_position.max((mb[1].w_axis.truncate() - expected).length());
    }
    println!("local vs model-space formula: worst rotation {worst_rotation:.2e} rad, root position {worst_position:.2e}");
    assert!(worst_rotation <= 2e-5 && worst_position <= 1e-5);

    // Baked clips agree with the job at their keys (folded tracks are resampled there).
    let mut clip = RawClip::new("random", 1.0);
    let key_times: Vec<f32> = (0..11).map(|k| k as f32 * 0.1).collect();
    for j in 0..a.joint_count() {
        let values = key_times.iter().map(|_| rng.quat(1.0) * a.rest_pose()[j].rotation).collect();
        clip.rotations.push(RawTrack { joint: j, interpolation: Interpolation::Linear, times: key_times.clone(), values });
    }
    clip.translations.push(RawTrack { joint: 0, interpolation: Interpolation::Linear, times: key_times.clone(), values: key_times.iter().map(|_| rng.vec(0.5)).collect() });
    let clip = clip.build(a.joint_count()).unwrap();
    let baked = retarget_clip(&map, &a, &b, &clip).unwrap().build(b.joint_count()).unwrap();
    for &t in &key_times {
        let expected = retarget(&map, &b, &sample_fresh(&a, &clip, t, LoopMode::Once));
        support::assert_poses_near(&sample_fresh(&b, &baked, t, LoopMode::Once), &expected, 1e-5, "baked random clip");
    }
}

fn renamer(style: &str) -> impl Fn(&str) -> Option<String> + '_ {
    move |name: &str| {
        let (base, side) = match name.split_once('.') {
            Some((b, s)) => (b, Some(s)),
            None => (name, None),
        };
        let (l, left, lower) = match side {
            Some("L") => ("L", "Left", "l"),
            Some(_) => ("R", "Right", "r"),
            None => ("", "", ""),
        };
        let part = |mixamo: &str, ue: &str, robot: &str| match style {
            "mixamo" => format!("mixamorig:{left}{mixamo}"),
            "ue" if side.is_some() => format!("{ue}_{lower}"),
            "ue" => ue.to_owned(),
            "blender" if side.is_some() => format!("DEF-{base}.{l}"),
            "blender" => format!("DEF-{base}"),
            _ => format!("{robot}{l}"),
        };
        Some(match base {
            "hips" => part("Hips", "pelvis", "Hips"),
            "spine" => part("Spine", "spine_01", "Abdomen"),
            "chest" => part("Spine1", "spine_02", "Torso"),
            "neck" => part("Neck", "neck_01", "Neck"),
            "head" => part("Head", "head", "Head"),
            "shoulder" => part("Shoulder", "clavicle", "Shoulder"),
            "upper_arm" => part("Arm", "upperarm", "UpperArm"),
            "forearm" => part("ForeArm", "lowerarm", "LowerArm"),
            "hand" => part("Hand", "hand", "Hand"),
            "thigh" => part("UpLeg", "thigh", "UpperLeg"),
            "shin" => part("Leg", "calf", "LowerLeg"),
            "foot" => part("Foot", "foot", "Foot"),
            "toe" => part("ToeBase", "ball", "Toe"),
            "root" => "Root".to_owned(),
            _ => return None,
        })
    }
}

#[test]
fn humanoid_matching_finds_every_bone() {
    let (skeleton, clips) = demo_rig();
    let demo = classify_humanoid(&skeleton);
    assert_eq!(demo.found().len(), 21, "missing {:?}", demo.missing());
    assert_eq!(demo.missing(), vec![HumanoidBone::Spine1]);
    let walk = clips.iter().find(|c| c.name() == "Walk").unwrap();
    for style in ["mixamo", "ue", "blender", "robot"] {
        let rename = renamer(style);
        let other = variant(&skeleton, &rename, 1.0, Some("prop_sword"));
        let (raw, report) = humanoid(&skeleton, &other);
        assert_eq!(report.matched.len(), 21, "{style}: {report}");
        for m in &report.matched {
            assert_eq!(Some(m.target.clone()), rename(&m.source), "{style}: {:?}", m.bone);
        }
        assert_eq!(report.missing_in_source, vec![HumanoidBone::Spine1], "{style}");
        assert_eq!(report.unmatched_target, vec!["Character", "Root", "prop_sword"], "{style}");
        assert_eq!(report.unmatched_source, vec!["Character", "root"], "{style}");
        // The unmapped root's motion folds into the hips: same model positions.
        let map = raw.build(&skeleton, &other).unwrap();
        assert_eq!(other.joint_names()[map.root_joint()], other.joint_names()[map.hips_joint()]);
        for t in times(walk, 20) {
            let source = sample_fresh(&skeleton, walk, t, LoopMode::Once);
            let (a, b) = (model(&skeleton, &source), model(&other, &retarget(&map, &other, &source)));
            for j in (0..skeleton.joint_count()).filter(|&j| map.source_joint(j).is_some()) {
                assert!((a[j].w_axis - b[j].w_axis).length() < 1e-5, "{style} t={t} joint {j}");
            }
        }
    }
}

#[test]
fn two_real_characters_walk_without_sliding() {
    let Some(dir) = shared_assets() else { return };
    let robot = import_file::<GlamBackend>(dir.join("RobotExpressive.glb"), &ImportOptions::default()).unwrap();
    let walk = robot.clips.iter().find(|c| c.name == "Walking").expect("RobotExpressive has Walking");
    let a = &robot.skeletons[walk.skeleton].skeleton;
    let girl = import_file::<GlamBackend>(dir.join("girl.glb"), &ImportOptions::default()).unwrap();
    let (demo, _) = demo_rig();
    // The girl (asserted) and, for information, the demo character.
    for (name, b, feet) in [("girl", &girl.skeletons[0].skeleton, [("Foot.L", "Foot.L"), ("Foot.R", "Foot.R")]), ("demo", &demo, [("Foot.L", "foot.L"), ("Foot.R", "foot.R")])] {
        let (raw, report) = humanoid(a, b);
        println!("RobotExpressive -> {name}:\n{report}");
        if name == "girl" {
            assert_eq!(report.matched.len(), 17, "{report}");
        }
        for (mode, raw) in [("rest-relative", raw.clone()), ("bone-aligned", raw.with_bone_alignment())] {
            let map = raw.build(a, b).unwrap();
            let m = walk_metrics(a, &walk.clip, b, &map, feet);
            // Rotations relative to the reference pose match in both modes.
            assert!(m.worst_rotation <= 1e-4, "{name} {mode}: {}", m.worst_rotation);
            if name == "girl" && mode == "bone-aligned" {
                // The girl's rest knees bend forward, the robot's backward: only
                // with aligned bones do her feet plant. Tolerances: over a
                // contact phase the foot drifts by at most 5 % of her leg
                // height (2.4 cm) against the scaled ground, and its mean slide
                // speed stays within 15 % of the scaled ground speed (her
                // thigh:shin ratio, 0.47, differs from the robot's, 0.65, so
                // the foot's arc wobbles within a step but does not skate).
                assert!(m.contacts >= 10 && m.phases >= 2, "{} contact steps", m.contacts);
                assert!(m.drift_max <= 0.05 * m.target_leg, "drift {} m", m.drift_max);
                assert!(m.slide_mean <= 0.15 * m.ground_speed_mean, "slide {} m/s", m.slide_mean);
            }
            println!(
                "{name} {mode}: root {}, hips {}, hip scale {:.4}, target leg {:.3} m; {} contact steps in {} phases: slide speed max {:.3} m/s, mean {:.3} m/s (scaled ground speed mean {:.3} m/s), net drift per phase max {:.3} m; rotations vs reference: worst {:.2e} rad",
                b.joint_names()[map.root_joint()], b.joint_names()[map.hips_joint()], map.hip_scale(), m.target_leg, m.contacts, m.phases, m.slide_max, m.slide_mean, m.ground_speed_mean, m.drift_max, m.worst_rotation
            );
        }
    }
}

#[test]
fn errors_name_the_joint_and_the_choices() {
    let (skeleton, clips) = demo_rig();
    let err = RawRetargetMap::new().with_pair("hipz", "hips").build(&skeleton, &skeleton).unwrap_err();
    match &err {
        RetargetError::UnknownSourceJoint { name, closest, valid, .. } => {
            assert_eq!(name, "hipz");
            assert_eq!(closest[0], "hips");
            assert_eq!(valid, skeleton.joint_names());
        }
        other => panic!("{other:?}"),
    }
    assert!(err.to_string().contains("'hipz'") && err.to_string().contains("thigh.L"), "{err}");
    let err = RawRetargetMap::new().with_pair("hips", "pelvis").build(&skeleton, &skeleton).unwrap_err();
    assert!(matches!(&err, RetargetError::UnknownTargetJoint { name, .. } if name == "pelvis"), "{err:?}");
    let err = RawRetargetMap::new().with_pair("hips", "hips").with_pair("spine", "hips").build(&skeleton, &skeleton).unwrap_err();
    assert_eq!(err, RetargetError::DuplicateTarget { target: "hips".into(), first_source: "hips".into(), second_source: "spine".into() });
    let empty = RawRetargetMap::new().build(&skeleton, &skeleton).unwrap_err();
    assert!(matches!(empty, RetargetError::EmptyMap { .. }), "{empty:?}");
    let renamed = variant(&skeleton, &|n| Some(format!("x_{n}")), 1.0, None);
    assert!(matches!(RawRetargetMap::by_name().build(&skeleton, &renamed), Err(RetargetError::EmptyMap { .. })));
    assert!(matches!(RawRetargetMap::by_name().with_hip_scale(-1.0).build(&skeleton, &skeleton), Err(RetargetError::BadHipScale { .. })));
    let err = RawRetargetMap::new().with_pair("hips", "hips").with_root("spine").build(&skeleton, &skeleton).unwrap_err();
    assert!(matches!(&err, RetargetError::NotMapped { what: "root", mapped, .. } if mapped == &["hips"]), "{err:?}");
    let err = RawRetargetMap::by_name().with_root("spine").with_hips("hips").build(&skeleton, &skeleton).unwrap_err();
    assert!(matches!(err, RetargetError::HipsNotBelowRoot { .. }), "{err:?}");
    // Aliases, RON, and the jobs' own checks.
    let aliases = vec![("hips".into(), vec!["x_hips".into()])];
    let aliased = RawRetargetMap::new().with_aliases(aliases).with_hip_scale(1.0).build(&skeleton, &renamed).unwrap();
    assert_eq!(aliased.pairs(), vec![("hips", "x_hips")]);
    let ron = "(pairs: [(\"hips\", \"hips\")], match_names: true, hips: \"hips\", hip_scale: 1.0)";
    let parsed = RawRetargetMap::from_ron(ron, "map.ron").unwrap();
    assert_eq!(parsed, RawRetargetMap::by_name().with_pair("hips", "hips").with_hips("hips").with_hip_scale(1.0));
    let map = parsed.build(&skeleton, &skeleton).unwrap();
    let mut short = vec![JointTransform::identity(); 3];
    assert!(RetargetJob { map: &map, source_pose: skeleton.rest_pose(), output: &mut short }.run().is_err());
    let other_clip = support::bend_clip(3, 4, 1.0);
    assert!(matches!(retarget_clip(&map, &skeleton, &skeleton, &other_clip), Err(RetargetError::ClipMismatch { .. })));
    let additive = clips[0].to_raw().make_additive(&skeleton, AdditiveReference::RestPose).unwrap().build(skeleton.joint_count()).unwrap();
    assert!(matches!(retarget_clip(&map, &skeleton, &skeleton, &additive), Err(RetargetError::AdditiveClip { .. })));
    let bad_fps = retarget_clip_with(&map, &skeleton, &skeleton, &clips[0], &BakeOptions { fps: Some(0.0) });
    assert!(matches!(bad_fps, Err(RetargetError::BadFrameRate { .. })));
}

#[test]
fn state_machine_drives_a_retargeted_rig() {
    let (skeleton, clips) = demo_rig();
    let rename = renamer("mixamo");
    let other = variant(&skeleton, &rename, 1.3, None);
    let (raw, _) = humanoid(&skeleton, &other);
    let map = raw.with_pair("root", "Root").build(&skeleton, &other).unwrap();
    assert_eq!(other.joint_names()[map.root_joint()], "Root");
    let baked: Vec<Clip> = clips.iter().map(|c| retarget_clip(&map, &skeleton, &other, c).unwrap().build(other.joint_count()).unwrap()).collect();
    // Resampling at a frame rate works too.
    let resampled = retarget_clip_with(&map, &skeleton, &other, &clips[1], &BakeOptions { fps: Some(30.0) }).unwrap();
    assert!(resampled.rotations.iter().all(|t| t.interpolation == Interpolation::Linear && t.times.len() >= 30));
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron");
    let definition = StateMachineDefinition::from_ron(&std::fs::read_to_string(path).unwrap(), "character.sm.ron").unwrap();
    let definition = translate_masks(&definition, &map).unwrap();
    assert_eq!(definition.masks["UpperBody"].entries[0].joint, "mixamorig:Spine");
    let machine = StateMachine::new(definition, &other, &baked).unwrap_or_else(|e| panic!("{e}"));
    let mut instance = StateMachineInstance::new(&machine);
    let mut context = StateMachineContext::new(&machine, &other);
    let mut pose = other.rest_pose().to_vec();
    let mut events = EventBuffer::with_capacity(32);
    let mut travelled = Vec3::ZERO;
    for frame in 0..100 {
        events.clear();
        match frame {
            10 => instance.set_float(&machine, "speed", 1.4).unwrap(),
            40 => instance.set_trigger(&machine, "jump").unwrap(),
            60 => instance.set_bool(&machine, "waving", true).unwrap(),
            _ => {}
        }
        travelled += instance.update(&machine, &other, 1.0 / 60.0, &mut events).translation;
        instance.evaluate(&machine, &other, &mut context, &mut pose).unwrap();
        assert!(pose.iter().all(JointTransform::is_finite), "frame {frame}");
    }
    println!("retargeted state machine: root motion over 100 frames {travelled}");
    assert!(travelled.length() > 0.3, "the walk's root motion reaches the retargeted rig: {travelled}");
}

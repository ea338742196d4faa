//! Root motion, continued: the blend-space root-motion cache is bit-identical
//! to the uncached computation, and root motion is measured in model space
//! (a root joint under a rotated, scaled armature).

use std::sync::OnceLock;
use tromotion_core::glam::{Quat, Vec3};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::*;

struct Rig {
    skeleton: Skeleton,
    clips: Vec<Clip>,
}

fn demo() -> &'static Rig {
    static DEMO: OnceLock<Rig> = OnceLock::new();
    DEMO.get_or_init(|| {
        let import = import_file::<GlamBackend>(concat!(env!("CARGO_MANIFEST_DIR"), "/../assets/demo/character.glb"), &ImportOptions::default()).expect("demo character");
        let skeleton = import.skeletons.into_iter().next().unwrap().skeleton;
        Rig { skeleton, clips: import.clips.into_iter().map(|c| c.clip).collect() }
    })
}

fn angle(a: Quat, b: Quat) -> f32 {
    let r = a.conjugate() * b;
    2.0 * r.xyz().length().atan2(r.w.abs())
}

fn start(m: &Montage, speed: f32) -> MontagePlayer {
    let mut player = MontagePlayer::new();
    player.set_speed(speed);
    player.play(m);
    player
}

/// The per-instance root-motion cache of blend spaces is a pure cache: with
/// it, every frame's delta is bit-identical to the uncached computation, over
/// steady playback, weight changes (samples entering and leaving) and jumps.
#[test]
fn blend_space_root_motion_cache_is_bit_identical() {
    use tromotion_core::blend_space::{blend_space_root_motion, blend_space_root_motion_cached, RootMotionCache};
    let rig = demo();
    let names = ["Idle", "Walk", "Run"];
    let clip_index = |n: &str| rig.clips.iter().position(|c| c.name() == n).unwrap();
    let space = BlendSpace::one_d(&[(clip_index(names[0]), 0.0), (clip_index(names[1]), 1.4), (clip_index(names[2]), 3.5)]).unwrap();
    let root = (0..rig.skeleton.joint_count()).find(|&j| rig.skeleton.parent(j).is_none()).unwrap();
    let motions: Vec<ClipRootMotion> = space.samples().iter().map(|s| ClipRootMotion::new(&rig.skeleton, &rig.clips[s.clip], rig.skeleton.joint_index("hips").unwrap_or(root + 1))).collect();
    let mut cache = RootMotionCache::default();
    let (mut ratio, mut weights, mut hits) = (0.0f64, [0.0f32; 3], 0);
    for frame in 0..2000 {
        let speed = 1.75 + 1.75 * (frame as f32 * 0.01).sin();
        space.weights([speed, 0.0], &mut weights);
        let step = if frame % 500 == 499 { 3.7 } else { 0.013 };
        let next = if frame % 700 == 699 { ratio + 0.5 } else { ratio + step };
        let from = if frame % 700 == 699 { ratio - 0.25 } else { ratio };
        let plain = blend_space_root_motion(&space, &rig.skeleton, &rig.clips, &motions, &weights, from, next);
        let cached = blend_space_root_motion_cached(&space, &rig.skeleton, &rig.clips, &motions, &weights, from, next, &mut cache);
        assert_eq!(plain.translation.to_array().map(f32::to_bits), cached.translation.to_array().map(f32::to_bits), "frame {frame}");
        assert_eq!(plain.rotation.to_array().map(f32::to_bits), cached.rotation.to_array().map(f32::to_bits), "frame {frame}");
        hits += usize::from(from == ratio);
        ratio = next;
    }
    assert!(hits > 1900);
}

/// Root motion is measured in model space: a root joint below a Z-up armature
/// scaled ×100 (as RobotExpressive exports) yields the same deltas as the
/// same motion on a plain Y-up rig, and extraction keeps it in place in
/// model space.
#[test]
fn root_motion_is_measured_in_model_space() {
    let armature = JointTransform::<GlamBackend> { translation: Vec3::ZERO, rotation: Quat::from_rotation_x(-std::f32::consts::FRAC_PI_2), scale: Vec3::splat(100.0) };
    // Model (0, 0.9, z) = armature × local (0, -z / 100, 0.009).
    let build = |parent: Option<JointTransform>| {
        let mut raw = RawSkeleton::<GlamBackend>::new();
        let hips_parent = parent.map(|p| raw.add_joint("Armature", None, p));
        raw.add_joint("hips", hips_parent, JointTransform::identity());
        let skeleton = raw.build().unwrap();
        let hips = skeleton.joint_index("hips").unwrap();
        let times: Vec<f32> = (0..=10).map(|k| k as f32 / 10.0).collect();
        let values = times
            .iter()
            .map(|&t| {
                let z = 1.2 * t;
                match parent {
                    Some(_) => Vec3::new(0.0, -z / 100.0, 0.009),
                    None => Vec3::new(0.0, 0.9, z),
                }
            })
            .collect();
        let rotations = times
            .iter()
            .map(|&t| match parent {
                // Yaw about model +Y = about armature-local +Z.
                Some(_) => Quat::from_rotation_z(0.3 * t),
                None => Quat::from_rotation_y(0.3 * t),
            })
            .collect();
        let mut clip = RawClip::<GlamBackend>::new("walk", 1.0);
        clip.translations.push(RawTrack { joint: hips, interpolation: Interpolation::Linear, times: times.clone(), values });
        clip.rotations.push(RawTrack { joint: hips, interpolation: Interpolation::Linear, times, values: rotations });
        let clip = clip.build(skeleton.joint_count()).unwrap();
        let montage = Montage::new(MontageDefinition { sections: vec![MontageSection::clip(0)], loop_mode: Some(LoopMode::Repeat), root_motion: RootMotionMode::Extract, root_joint: Some("hips".into()) }, &skeleton, std::slice::from_ref(&clip)).unwrap();
        (skeleton, clip, montage, hips)
    };
    let (plain_skel, plain_clip, plain, plain_hips) = build(None);
    let (z_up_skel, z_up_clip, z_up, z_up_hips) = build(Some(armature));
    assert!(!RootFrame::of(&z_up_skel, z_up_hips).is_identity());
    assert!(RootFrame::of(&plain_skel, plain_hips).is_identity());
    let (mut a, mut b) = (start(&plain, 1.0), start(&z_up, 1.0));
    let mut events = EventBuffer::with_capacity(16);
    let (mut pose_a, mut pose_b) = (plain_skel.rest_pose().to_vec(), z_up_skel.rest_pose().to_vec());
    for frame in 0..150 {
        events.clear();
        let da = a.update(&plain, &plain_skel, std::slice::from_ref(&plain_clip), 1.0 / 60.0, &mut events);
        events.clear();
        let db = b.update(&z_up, &z_up_skel, std::slice::from_ref(&z_up_clip), 1.0 / 60.0, &mut events);
        assert!(da.translation.distance(db.translation) < 1e-5, "frame {frame}: {:?} vs {:?}", da.translation, db.translation);
        assert!(angle(da.rotation, db.rotation) < 1e-5, "frame {frame}: yaw");
        assert!(da.translation.length() > 0.01, "frame {frame}: the root moves forward");
        a.evaluate(&plain, &plain_skel, std::slice::from_ref(&plain_clip), &mut SamplingContext::new(2), &mut pose_a).unwrap();
        b.evaluate(&z_up, &z_up_skel, std::slice::from_ref(&z_up_clip), &mut SamplingContext::new(2), &mut pose_b).unwrap();
        // In place in model space, both rigs, with the height kept.
        let model_b = RootFrame::of(&z_up_skel, z_up_hips).to_model(&pose_b[z_up_hips]);
        for (what, t) in [("plain", pose_a[plain_hips].translation), ("z-up", model_b.translation)] {
            assert!(t.x.abs() < 1e-4 && t.z.abs() < 1e-4 && (t.y - 0.9).abs() < 1e-4, "frame {frame}: {what} hips at {t:?}");
        }
    }
}

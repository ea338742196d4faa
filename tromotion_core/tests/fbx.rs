//! FBX through ufbx: the ozz-animation "pab" files in `../shared/assets/mocap`
//! import with the structure their licence file states, in metres, Y up; the
//! walk retargets onto glTF characters; broken files are typed errors.
#![cfg(feature = "fbx")]

mod support;

use support::{demo_rig, model, shared_assets, walk_metrics};
use tromotion_core::fbx::{import_fbx_file, import_fbx_slice, FbxError, FbxImport, FbxOptions};
use tromotion_core::retarget::*;
use tromotion_core::*;

fn pab(dir: &std::path::Path, name: &str) -> FbxImport {
    import_fbx_file(dir.join("mocap").join(name), &FbxOptions::default()).unwrap()
}

#[test]
fn pab_walk_imports_as_stated_in_metres_with_y_up() {
    let Some(dir) = shared_assets() else { return };
    let walk = pab(&dir, "pab_walk.fbx");
    // One stack `walk`, 30 fps, 0 to 1.333 s (40 frames): 41 keys.
    assert_eq!(walk.clips.len(), 1);
    let clip = &walk.clips[0];
    assert_eq!(clip.name(), "walk");
    assert!((clip.duration_seconds() - 4.0 / 3.0).abs() < 1e-4, "{}", clip.duration_seconds());
    assert_eq!(walk.sample_rate_hz, 30.0);
    assert!((walk.original_unit_meters - 0.01).abs() < 1e-9, "centimetres: {}", walk.original_unit_meters);
    let s = &walk.skeleton;
    // 1 Root + 66 LimbNodes (and the scene root above them).
    assert!(s.joint_count() >= 67 && s.joint_count() <= 70, "{} joints: {:?}", s.joint_count(), s.joint_names());
    for name in ["Hips", "Spine", "Neck", "Head", "LeftUpLeg", "LeftLeg", "LeftFoot", "RightArm", "RightForeArm", "RightHand"] {
        assert!(s.joint_index(name).is_some(), "{name} in {:?}", s.joint_names());
    }
    // Standing: the hips about a metre above the feet (metres, Y up).
    let m = model(s, &support::sample_fresh(s, clip, 0.5, LoopMode::Once));
    let (hips, foot) = (m[s.joint_index("Hips").unwrap()].w_axis, m[s.joint_index("LeftFoot").unwrap()].w_axis);
    assert!(hips.y - foot.y > 0.7 && hips.y - foot.y < 1.2, "hips {hips}, foot {foot}");
    // The skinned character of the same rig has the same joint names.
    let arnaud = pab(&dir, "pab_arnaud.fbx");
    let shared = arnaud.skeleton.joint_names().iter().filter(|n| s.joint_index(n).is_some()).count();
    assert!(shared >= 53, "{shared} joint names shared with pab_arnaud.fbx");
}

#[test]
fn pab_walk_retargets_onto_gltf_characters() {
    let Some(dir) = shared_assets() else { return };
    let walk = pab(&dir, "pab_walk.fbx");
    let (a, clip) = (&walk.skeleton, &walk.clips[0]);
    let girl = gltf::import_file::<GlamBackend>(dir.join("girl.glb"), &gltf::ImportOptions::default()).unwrap();
    let (demo, _) = demo_rig();
    for (name, b, foot) in [("girl", &girl.skeletons[0].skeleton, ["Foot.L", "Foot.R"]), ("demo", &demo, ["foot.L", "foot.R"])] {
        let (raw, report) = humanoid(a, b);
        println!("pab_walk -> {name}:\n{report}");
        assert!(report.matched.len() >= 15, "{name}: {report}");
        let map = raw.with_bone_alignment().build(a, b).unwrap();
        let baked = retarget_clip(&map, a, b, clip).unwrap().build(b.joint_count()).unwrap();
        let m = walk_metrics(a, clip, b, &map, [("LeftFoot", foot[0]), ("RightFoot", foot[1])]);
        println!(
            "{name}: {} contact steps in {} phases, drift per phase max {:.4} (target leg {:.3}), rotations {:.1e}",
            m.contacts, m.phases, m.drift_max, m.target_leg, m.worst_rotation
        );
        assert!(m.worst_rotation <= 1e-3, "{name}: {}", m.worst_rotation);
        for k in 0..20 {
            let pose = support::sample_fresh(b, &baked, k as f32 * 0.07, LoopMode::Once);
            assert!(model(b, &pose).iter().all(|x| x.is_finite()), "{name}");
        }
    }
}

#[test]
fn broken_fbx_files_are_typed_errors() {
    let e = import_fbx_slice::<GlamBackend>(b"not an fbx file at all", "x.fbx", &FbxOptions::default()).unwrap_err();
    assert!(matches!(e, FbxError::Parse { .. }) && e.to_string().starts_with("x.fbx: not a readable FBX file"), "{e}");
    let small = FbxOptions { max_file_bytes: 4, ..Default::default() };
    let e = import_fbx_slice::<GlamBackend>(b"Kaydara FBX Binary", "y.fbx", &small).unwrap_err();
    assert!(e.to_string().contains("larger than the 4-byte limit"), "{e}");
    #[cfg(unix)]
    {
        let e = import_fbx_file::<GlamBackend>("/dev/zero", &FbxOptions { max_file_bytes: 1 << 16, ..Default::default() }).unwrap_err();
        assert!(e.to_string().contains("'/dev/zero' is 65537 bytes"), "{e}");
    }
    let Some(dir) = shared_assets() else { return };
    let bytes = std::fs::read(dir.join("mocap/pab_walk.fbx")).unwrap();
    // Truncations and corruptions: an error or an import, never a panic.
    for cut in [0, 10, 27, 100, 1000, bytes.len() / 3, bytes.len() / 2, bytes.len() - 1] {
        let r = import_fbx_slice::<GlamBackend>(&bytes[..cut], "cut.fbx", &FbxOptions::default());
        if let Err(e) = &r {
            assert!(!e.to_string().is_empty());
        }
    }
    let mut flipped = bytes.clone();
    for i in (0..flipped.len()).step_by(997) {
        flipped[i] ^= 0x5a;
    }
    let _ = import_fbx_slice::<GlamBackend>(&flipped, "flipped.fbx", &FbxOptions::default());
    // An absurd resampling rate is refused, not allocated.
    let fast = FbxOptions { sample_rate_hz: Some(1e9), ..Default::default() };
    let e = import_fbx_slice::<GlamBackend>(&bytes, "walk.fbx", &fast).unwrap_err();
    assert!(matches!(e, FbxError::TooManyFrames { .. }), "{e}");
    let _: Option<FbxError> = None;
}

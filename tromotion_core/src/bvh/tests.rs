use super::*;
use crate::{LocalToModelJob, SamplingContext, SamplingJob};
use glam::{Mat3, Vec3};

const CHAIN: &str = "HIERARCHY
ROOT Hips
{
\tOFFSET 0 0 0
\tCHANNELS 6 Xposition Yposition Zposition Zrotation Xrotation Yrotation
\tJOINT Left Leg
\t{
\t\tOFFSET 0 -2 0
\t\tCHANNELS 3 Zrotation Xrotation Yrotation
\t\tEnd Site
\t\t{
\t\t\tOFFSET 0 -3 0
\t\t}
\t}
}
MOTION
Frames: 2
Frame Time: 0.5
1 2 3 30 45 60 0 0 0
4 5 6 0 0 0 90 0 0
";

fn import(text: &str) -> Result<BvhImport, BvhError> {
    import_bvh_slice(text.as_bytes(), "test.bvh", &BvhOptions::default())
}

/// Model-space joint positions at `time`.
fn positions(import: &BvhImport, time: f32) -> Vec<Vec3> {
    let skeleton = &import.skeleton;
    let mut pose = skeleton.rest_pose().to_vec();
    let mut context = SamplingContext::for_clip(&import.clip);
    SamplingJob { skeleton, clip: &import.clip, time_seconds: time, loop_mode: crate::LoopMode::Once, context: &mut context, output: &mut pose }.run().unwrap();
    let mut model = vec![glam::Mat4::IDENTITY; skeleton.joint_count()];
    LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().unwrap();
    model.iter().map(|m| m.w_axis.truncate()).collect()
}

#[test]
fn rotation_channels_compose_in_file_order_and_positions_add_to_the_offset() {
    let import = import(CHAIN).unwrap();
    assert_eq!(import.skeleton.joint_names(), ["Hips", "Left Leg", "Left Leg_end"]);
    assert_eq!(import.frame_count, 2);
    assert_eq!(import.clip.duration_seconds(), 0.5);
    let p = positions(&import, 0.0);
    // Independently: rotation matrices multiplied in channel order.
    let r = Mat3::from_rotation_z(30f32.to_radians()) * Mat3::from_rotation_x(45f32.to_radians()) * Mat3::from_rotation_y(60f32.to_radians());
    let root = Vec3::new(1.0, 2.0, 3.0);
    assert!((p[0] - root).length() < 1e-5);
    assert!((p[1] - (root + r * Vec3::new(0.0, -2.0, 0.0))).length() < 1e-5, "{:?}", p[1]);
    assert!((p[2] - (root + r * Vec3::new(0.0, -5.0, 0.0))).length() < 1e-5, "{:?}", p[2]);
    // Second frame: the leg (at its offset below the root) turned 90° about
    // Z, so its end site points along +X.
    let p = positions(&import, 0.5);
    assert!((p[1] - Vec3::new(4.0, 3.0, 6.0)).length() < 1e-5, "{:?}", p[1]);
    assert!((p[2] - Vec3::new(7.0, 3.0, 6.0)).length() < 1e-5, "{:?}", p[2]);
}

#[test]
fn options_scale_units_drop_end_sites_and_name_the_clip() {
    let options = BvhOptions { scale: 0.5, end_sites: false, clip_name: Some("walk".into()), ..Default::default() };
    let scaled: BvhImport = import_bvh_slice(CHAIN.as_bytes(), "x.bvh", &options).unwrap();
    assert_eq!(scaled.skeleton.joint_count(), 2);
    assert_eq!(scaled.clip.name, "walk");
    let p = positions(&scaled, 0.0);
    assert!((p[0] - Vec3::new(0.5, 1.0, 1.5)).length() < 1e-6);
    assert_eq!(import(CHAIN).unwrap().clip.name, "test");
}

#[test]
fn any_channel_order_and_subset_and_a_position_after_a_rotation() {
    // Rotation first: the position moves along the rotated axis.
    let text = "HIERARCHY\nROOT a\n{\nOFFSET 1 0 0\nCHANNELS 2 Yrotation Xposition\n}\nMOTION\nFrames: 1\nFrame Time: 0.1\n90 2\n";
    let import = import(text).unwrap();
    let p = positions(&import, 0.0);
    // T(offset) · Ry(90°) · T(2, 0, 0): x axis turned onto -z.
    assert!((p[0] - Vec3::new(1.0, 0.0, -2.0)).length() < 1e-5, "{:?}", p[0]);
}

fn err(text: &str) -> String {
    import(text).unwrap_err().to_string()
}

#[test]
fn malformed_files_are_typed_errors_with_line_and_column() {
    // Unknown channel.
    let e = err(&CHAIN.replace("Xrotation Yrotation\n\t\tEnd", "Xrotation Wrotation\n\t\tEnd"));
    assert!(e.contains("test.bvh:9:34:") && e.contains("unknown channel 'Wrotation'") && e.contains("valid: Xposition"), "{e}");
    // A frame one value short.
    let e = err(&CHAIN.replace("4 5 6 0 0 0 90 0 0", "4 5 6 0 0 0 90 0"));
    assert!(e.contains("test.bvh:20: frame 1 has 8 values") && e.contains("declares 9 channels"), "{e}");
    // Truncated: fewer frames than declared.
    let e = err(&CHAIN.replace("Frames: 2", "Frames: 3"));
    assert!(e.contains("'Frames: 3' but the file holds 2 frames"), "{e}");
    // A huge declared count allocates nothing up front.
    let e = err(&CHAIN.replace("Frames: 2", "Frames: 18446744073709551615"));
    assert!(e.contains("holds 2 frames"), "{e}");
    // Not a number, NaN, infinity.
    let e = err(&CHAIN.replace("OFFSET 0 -2 0", "OFFSET 0 x 0"));
    assert!(e.contains("test.bvh:8:12: expected an OFFSET number, found 'x'"), "{e}");
    for bad in ["NaN", "inf", "1e39"] {
        let e = err(&CHAIN.replace("1 2 3 30", &format!("1 {bad} 3 30")));
        assert!(e.contains("test.bvh:19:3: a channel value") && e.contains("finite f32"), "{bad}: {e}");
    }
    // Frame time.
    for bad in ["0", "-1", "1e9"] {
        let e = err(&CHAIN.replace("Frame Time: 0.5", &format!("Frame Time: {bad}")));
        assert!(e.contains("frame time") && e.contains("0 < seconds"), "{bad}: {e}");
    }
    // Structure: a missing brace, a duplicate name, trailing garbage, nothing at all.
    let e = err(&CHAIN.replace("MOTION", "JOINT"));
    assert!(e.contains("test.bvh:16:1: expected 'ROOT' or 'MOTION', found 'JOINT'"), "{e}");
    let e = err(&CHAIN.replace("JOINT Left Leg", "JOINT Hips"));
    assert!(e.contains("test.bvh:6: joint 'Hips' is defined twice"), "{e}");
    let e = err(&format!("{CHAIN}7 8 9\n"));
    assert!(e.contains("test.bvh:21:1: expected the end of the file after 2 frames, found '7'"), "{e}");
    let e = err("");
    assert!(e.contains("test.bvh:1:1: expected 'HIERARCHY', found end of file"), "{e}");
    let e = err(&CHAIN[..CHAIN.find("MOTION").unwrap() + 7]);
    assert!(e.contains("expected 'Frames:', found end of file"), "{e}");
    let e = err(&CHAIN.replace("CHANNELS 3", "CHANNELS 7"));
    assert!(e.contains("a channel count 7 is out of range"), "{e}");
    // Not text.
    let e = import_bvh_slice::<GlamBackend>(b"HIERARCHY\xff", "bin.bvh", &BvhOptions::default()).unwrap_err().to_string();
    assert!(e.contains("'bin.bvh' is not text: invalid UTF-8 at byte 9"), "{e}");
    // Limits.
    let small = BvhOptions { max_file_bytes: 10, ..Default::default() };
    let e = import_bvh_slice::<GlamBackend>(CHAIN.as_bytes(), "big.bvh", &small).unwrap_err().to_string();
    assert!(e.contains("larger than the 10-byte limit"), "{e}");
    let few = BvhOptions { max_joints: 2, ..Default::default() };
    let e = import_bvh_slice::<GlamBackend>(CHAIN.as_bytes(), "j.bvh", &few).unwrap_err().to_string();
    assert!(e.contains("j.bvh:10:3: joint count 3 is out of range (BvhOptions::max_joints)"), "{e}");
}

#[test]
fn every_prefix_of_a_file_is_an_error_or_a_valid_import_never_a_panic() {
    for end in 0..CHAIN.len() {
        if let Ok(import) = import(&CHAIN[..end]) {
            assert!(import.clip.duration_seconds().is_finite());
        }
    }
}

#[cfg(unix)]
#[test]
fn an_endless_stream_is_read_only_up_to_the_limit() {
    let options = BvhOptions { max_file_bytes: 1 << 20, ..Default::default() };
    let e = import_bvh_file::<GlamBackend>("/dev/zero", &options).unwrap_err().to_string();
    assert!(e.contains("'/dev/zero' is 1048577 bytes, larger than the 1048576-byte limit"), "{e}");
    let e = import_bvh_file::<GlamBackend>("/nonexistent/walk.bvh", &options).unwrap_err().to_string();
    assert!(e.contains("cannot read '/nonexistent/walk.bvh'"), "{e}");
}

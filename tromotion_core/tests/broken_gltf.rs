//! Broken glTF files must give a typed [`ImportError`], never a panic.
//!
//! Every input is built here: [`TestGltf::valid`] is a small skinned, animated
//! file that imports cleanly, and each test breaks it in exactly one way.
//! Sub-kinds of `ImportError::Gltf` (the `gltf` crate's own error) are checked
//! through its `Debug` text, as the `gltf` crate is not a dependency of the tests.

mod common;

use common::gltf_builder::{acc, pack_glb, TestGltf, JOINT_NAMES};
use serde_json::json;
use std::path::Path;
use tromotion_core::gltf::{import_file, import_slice, GltfImport, ImportError, ImportOptions, ImportWarning};
use tromotion_core::{ClipError, GlamBackend, SkinnedVerticesError, TrackProperty};

fn import(bytes: &[u8]) -> Result<GltfImport, ImportError> {
    import_slice::<GlamBackend>(bytes, None, &ImportOptions::default())
}

/// Imports `bytes`, which must fail; checks the message is non-empty and
/// contains every `needle` (the offending indices).
fn expect_err(bytes: &[u8], needles: &[&str]) -> ImportError {
    let err = match import(bytes) {
        Ok(_) => panic!("broken file imported without error"),
        Err(err) => err,
    };
    let message = err.to_string();
    assert!(!message.trim().is_empty(), "empty message for {err:?}");
    for needle in needles {
        assert!(message.contains(needle), "message {message:?} does not mention {needle:?}");
    }
    err
}

/// The valid file with one edit, as GLB, expected to fail.
fn broken(edit: impl FnOnce(&mut TestGltf), needles: &[&str]) -> ImportError {
    let mut gltf = TestGltf::valid();
    edit(&mut gltf);
    expect_err(&gltf.glb(), needles)
}

/// The valid file with one edit, as GLB, expected to import.
fn imports(edit: impl FnOnce(&mut TestGltf)) -> GltfImport {
    let mut gltf = TestGltf::valid();
    edit(&mut gltf);
    import(&gltf.glb()).unwrap_or_else(|e| panic!("import failed: {e}"))
}

/// Asserts `err` is `ImportError::Gltf` whose `Debug` text contains `kind`.
fn assert_gltf(err: &ImportError, kind: &str) {
    assert!(matches!(err, ImportError::Gltf(_)), "expected ImportError::Gltf, got {err:?}");
    assert!(format!("{err:?}").contains(kind), "expected a gltf {kind} error, got {err:?}");
}

fn set_u32(bytes: &mut [u8], at: usize, value: u32) {
    bytes[at..at + 4].copy_from_slice(&value.to_le_bytes());
}

fn u32_at(bytes: &[u8], at: usize) -> usize {
    u32::from_le_bytes(bytes[at..at + 4].try_into().unwrap()) as usize
}

#[test]
fn valid_file_imports() {
    let out = imports(|_| {});
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    assert_eq!(out.skeletons.len(), 1);
    assert_eq!(out.skeletons[0].skeleton.joint_names(), JOINT_NAMES);
    assert_eq!(out.skeletons[0].joint_nodes, [0, 1, 2]);
    assert_eq!(out.clips.len(), 1);
    assert_eq!(out.clips[0].name, "wave");
    assert_eq!(out.clips[0].channel_count, 2);
    assert_eq!(out.clips[0].clip.duration_seconds(), 1.0);
    assert_eq!(out.meshes.len(), 1);
    assert_eq!(out.meshes[0].mesh.vertex_count(), 3);
    assert_eq!(out.meshes[0].mesh.joints()[2], [2, 1, 0, 0]);
}

// ---- container and document -------------------------------------------------

#[test]
fn truncated_glb() {
    let glb = TestGltf::valid().glb();
    let json_end = 20 + u32_at(&glb, 12);
    let bin_len = u32_at(&glb, json_end);
    // Inside the 12-byte header: the reader runs out of bytes.
    for cut in [4, 6, 11] {
        assert_gltf(&expect_err(&glb[..cut], &[]), "Binary(Io");
    }
    // Past the header, the declared total length is longer than the data.
    for cut in [12, 16, 20 + (json_end - 20) / 2, json_end, json_end + 4, json_end + 8 + bin_len / 2, glb.len() - 1] {
        assert_gltf(&expect_err(&glb[..cut], &["could not completely read"]), "Binary(Length");
    }
}

#[test]
fn truncated_glb_with_consistent_header() {
    // A truncation that also rewrote the header's total length: the chunk
    // lengths no longer fit.
    let glb = TestGltf::valid().glb();
    let json_end = 20 + u32_at(&glb, 12);
    let cut = |len: usize| {
        let mut bytes = glb[..len].to_vec();
        set_u32(&mut bytes, 8, len as u32);
        bytes
    };
    assert_gltf(&expect_err(&cut(json_end - 8), &["JSON chunk length"]), "ChunkLength { ty: Json");
    assert_gltf(&expect_err(&cut(glb.len() - 8), &["BIN"]), "ChunkLength { ty: Bin");
    // Cut exactly after the JSON chunk: buffer 0 refers to a BIN chunk that is gone.
    assert_gltf(&expect_err(&cut(json_end), &["missing binary portion"]), "MissingBlob");
}

#[test]
fn glb_header_length_smaller_than_header() {
    for declared in [0, 8, 11] {
        let mut glb = TestGltf::valid().glb();
        set_u32(&mut glb, 8, declared);
        assert_gltf(&expect_err(&glb, &[]), "Binary(Length");
    }
}

#[test]
fn bad_glb_version() {
    let mut glb = TestGltf::valid().glb();
    set_u32(&mut glb, 4, 1);
    assert_gltf(&expect_err(&glb, &["unsupported version"]), "Version(1)");
}

#[test]
fn random_bytes_are_not_gltf() {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let bytes: Vec<u8> = (0..4096)
        .map(|_| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            state as u8
        })
        .collect();
    assert_gltf(&expect_err(&bytes, &[]), "Deserialize");
    // Random bytes after a GLB magic.
    let mut glb = b"glTF".to_vec();
    glb.extend_from_slice(&bytes);
    assert_gltf(&expect_err(&glb, &[]), "Binary");
}

#[test]
fn empty_input_is_not_gltf() {
    assert_gltf(&expect_err(&[], &[]), "Deserialize");
}

#[test]
fn json_that_is_not_gltf() {
    for text in [r#"{"hello": "world"}"#, "[1, 2, 3]", "null", r#"{"asset": {"version": "2.0"}"#] {
        assert_gltf(&expect_err(text.as_bytes(), &[]), "Deserialize");
    }
    // The same inside a GLB container.
    assert_gltf(&expect_err(&pack_glb(br#"{"hello": "world"}"#, &[]), &[]), "Deserialize");
}

#[test]
fn required_unsupported_extension() {
    let err = broken(
        |g| {
            g.json["extensionsUsed"] = json!(["KHR_draco_mesh_compression"]);
            g.json["extensionsRequired"] = json!(["KHR_draco_mesh_compression"]);
        },
        &["extensionsRequired[0]", "KHR_draco_mesh_compression"],
    );
    assert_gltf(&err, "Unsupported");
}

#[test]
fn buffer_longer_than_bin_chunk() {
    let err = broken(|g| g.json["buffers"][0]["byteLength"] = json!(g.bin.len() + 64), &["buffer 0"]);
    assert_gltf(&err, "BufferLength { buffer: 0");
}

#[test]
fn too_large_and_missing_files() {
    let glb = TestGltf::valid().glb();
    let small = ImportOptions { max_file_bytes: 100, ..Default::default() };
    let err = import_slice::<GlamBackend>(&glb, None, &small).unwrap_err();
    assert!(matches!(err, ImportError::TooLarge { size, limit: 100, .. } if size == glb.len() as u64), "{err:?}");
    assert!(err.to_string().contains(&glb.len().to_string()), "{err}");

    let path = Path::new(env!("CARGO_TARGET_TMPDIR")).join("broken_gltf_too_large.glb");
    std::fs::write(&path, &glb).unwrap();
    let err = import_file::<GlamBackend>(&path, &small).unwrap_err();
    assert!(matches!(&err, ImportError::TooLarge { path: p, limit: 100, .. } if *p == path), "{err:?}");
    assert!(err.to_string().contains("broken_gltf_too_large.glb"), "{err}");
    // The same file within the limit is fine.
    assert_eq!(import_file::<GlamBackend>(&path, &ImportOptions::default()).unwrap().skeletons.len(), 1);

    let missing = Path::new(env!("CARGO_TARGET_TMPDIR")).join("does_not_exist.glb");
    let err = import_file::<GlamBackend>(&missing, &ImportOptions::default()).unwrap_err();
    assert!(matches!(&err, ImportError::Io { path: p, source } if *p == missing && source.kind() == std::io::ErrorKind::NotFound), "{err:?}");
    assert!(err.to_string().contains("does_not_exist.glb"), "{err}");
}

// ---- accessors ----------------------------------------------------------------

#[test]
fn accessor_offset_past_its_buffer_view() {
    // 3 VEC3 f32 positions fill their 36-byte view; an offset of 36 leaves nothing.
    let err = broken(|g| g.json["accessors"][acc::POSITION]["byteOffset"] = json!(36), &["accessor 0"]);
    assert!(matches!(err, ImportError::Accessor { accessor: acc::POSITION, .. }), "{err:?}");
}

#[test]
fn buffer_view_past_the_end_of_its_buffer() {
    let err = broken(|g| g.json["bufferViews"][acc::IBM]["byteOffset"] = json!(g.bin.len() - 64), &["accessor 3", "buffer view 3"]);
    assert!(matches!(err, ImportError::Accessor { accessor: acc::IBM, .. }), "{err:?}");
}

#[test]
fn byte_stride_smaller_than_element() {
    // 8 is a legal glTF stride, but a VEC3 f32 element is 12 bytes.
    let err = broken(|g| g.json["bufferViews"][acc::POSITION]["byteStride"] = json!(8), &["accessor 0", "stride 8"]);
    assert!(matches!(err, ImportError::Accessor { accessor: acc::POSITION, .. }), "{err:?}");
    // Below glTF's minimum stride of 4, the gltf crate's validation rejects it first.
    let err = broken(|g| g.json["bufferViews"][acc::POSITION]["byteStride"] = json!(2), &["bufferViews[0].byteStride"]);
    assert_gltf(&err, "Validation");
}

#[test]
fn rotation_output_with_vec3_type() {
    let err = broken(|g| g.json["accessors"][acc::ROT_VALUES]["type"] = json!("VEC3"), &["accessor 5", "rotation"]);
    assert!(matches!(err, ImportError::Accessor { accessor: acc::ROT_VALUES, .. }), "{err:?}");
}

// ---- node tree and skin --------------------------------------------------------

#[test]
fn two_node_cycle() {
    // spine (1) -> head (2) -> spine (1), detached from root.
    let err = broken(
        |g| {
            g.json["nodes"][0]["children"] = json!([]);
            g.json["nodes"][2]["children"] = json!([1]);
        },
        &["node 1", "cycle"],
    );
    assert!(matches!(err, ImportError::CyclicHierarchy { node: 1 }), "{err:?}");
}

#[test]
fn node_that_is_its_own_child() {
    let err = broken(|g| g.json["nodes"][2]["children"] = json!([2]), &["node 2", "cycle"]);
    assert!(matches!(err, ImportError::CyclicHierarchy { node: 2 }), "{err:?}");
}

#[test]
fn node_with_two_parents() {
    let err = broken(|g| g.json["nodes"][3]["children"] = json!([2]), &["node 2", "node 1", "node 3"]);
    assert!(matches!(err, ImportError::NodeHasTwoParents { node: 2, first_parent: 1, second_parent: 3 }), "{err:?}");
    // A cycle closing back onto a node that already has a parent is reported the same way.
    let err = broken(|g| g.json["nodes"][2]["children"] = json!([1]), &["node 1"]);
    assert!(matches!(err, ImportError::NodeHasTwoParents { node: 1, first_parent: 0, second_parent: 2 }), "{err:?}");
}

#[test]
fn inverse_bind_matrix_count_differs_from_joint_count() {
    let err = broken(|g| g.json["accessors"][acc::IBM]["count"] = json!(2), &["skin 0", "2 inverse bind matrices", "3 joints"]);
    assert!(matches!(err, ImportError::InverseBindCount { skin: 0, matrices: 2, joints: 3 }), "{err:?}");
}

#[test]
fn empty_skin() {
    // The gltf crate accepts `"joints": []`; the importer rejects it.
    let err = broken(|g| g.json["skins"][0]["joints"] = json!([]), &["skin 0"]);
    assert!(matches!(err, ImportError::EmptySkin { skin: 0 }), "{err:?}");
}

// ---- skinned mesh ----------------------------------------------------------------

#[test]
fn joint_index_past_the_skin() {
    // Vertex 1, influence 0 (weight 1) uses joint 3 of a 3-joint skin.
    let err = broken(|g| g.set_u8(acc::JOINTS, 4, 3), &["vertex 1", "joint 3", "skin 0", "mesh 0 primitive 0"]);
    assert!(
        matches!(err, ImportError::JointIndexOutOfRange { mesh: 0, primitive: 0, vertex: 1, joint: 3, skin: 0, joint_count: 3 }),
        "{err:?}"
    );
    // With a zero weight the same index is an unused slot and is accepted.
    let out = imports(|g| g.set_u8(acc::JOINTS, 5, 200));
    assert_eq!(out.meshes[0].mesh.joints()[1][1], 0);
}

#[test]
fn negative_weight() {
    // Vertex 2 weights [0.5, -0.5, 0, 0].
    let err = broken(|g| g.set_f32(acc::WEIGHTS, 9, -0.5), &["mesh 0 primitive 0", "vertex 2"]);
    assert!(
        matches!(err, ImportError::Mesh { mesh: 0, primitive: 0, source: SkinnedVerticesError::BadWeights { vertex: 2, .. } }),
        "{err:?}"
    );
}

// ---- animation -----------------------------------------------------------------

#[test]
fn nan_key_time() {
    // The importer checks times before building the clip: a channel error.
    let err = broken(|g| g.set_f32(acc::ROT_TIMES, 1, f32::NAN), &["animation 0", "channel 0", "key time 1"]);
    assert!(matches!(err, ImportError::Channel { animation: 0, channel: 0, ref name, .. } if name == "wave"), "{err:?}");
    let err = broken(|g| g.set_f32(acc::TRANS_TIMES, 0, f32::INFINITY), &["channel 1", "key time 0"]);
    assert!(matches!(err, ImportError::Channel { animation: 0, channel: 1, .. }), "{err:?}");
}

#[test]
fn nan_key_value() {
    // Rotation key 1's z component; skeleton joint 1 is `spine`.
    let err = broken(|g| g.set_f32(acc::ROT_VALUES, 6, f32::NAN), &["animation 0", "joint 1", "index 1"]);
    assert!(
        matches!(err, ImportError::Animation { animation: 0, source: ClipError::NonFiniteValue { joint: 1, property: TrackProperty::Rotation, index: 1, .. }, .. }),
        "{err:?}"
    );
    let err = broken(|g| g.set_f32(acc::TRANS_VALUES, 1, f32::NAN), &["joint 2", "index 0"]);
    assert!(
        matches!(err, ImportError::Animation { source: ClipError::NonFiniteValue { joint: 2, property: TrackProperty::Translation, index: 0, .. }, .. }),
        "{err:?}"
    );
}

#[test]
fn key_times_not_increasing() {
    let bad_time = |edit: fn(&mut TestGltf), key: usize, time: f32| {
        let err = broken(edit, &["animation 0", "joint 1", &format!("key {key}")]);
        assert!(
            matches!(err, ImportError::Animation { animation: 0, source: ClipError::BadKeyTime { joint: 1, property: TrackProperty::Rotation, key: k, time: t, .. }, .. } if k == key && t == time),
            "{err:?}"
        );
    };
    // Equal: [0, 0].
    bad_time(|g| g.set_f32(acc::ROT_TIMES, 1, 0.0), 1, 0.0);
    // Decreasing: [1, 0.5].
    bad_time(|g| { g.set_f32(acc::ROT_TIMES, 0, 1.0); g.set_f32(acc::ROT_TIMES, 1, 0.5) }, 1, 0.5);
    // Negative: [-1, 1].
    bad_time(|g| g.set_f32(acc::ROT_TIMES, 0, -1.0), 0, -1.0);
}

#[test]
fn cubic_spline_output_count() {
    // 2 keys need 6 outputs (in-tangent, value, out-tangent); there are 2.
    let err = broken(|g| g.json["animations"][0]["samplers"][0]["interpolation"] = json!("CUBICSPLINE"), &["animation 0", "channel 0", "6"]);
    assert!(matches!(err, ImportError::Channel { animation: 0, channel: 0, .. }), "{err:?}");
}

#[test]
fn morph_weights_channel_warns() {
    let out = imports(|g| {
        let anim = &mut g.json["animations"][0];
        anim["samplers"].as_array_mut().unwrap().push(json!({ "input": acc::ROT_TIMES, "output": acc::ROT_TIMES }));
        anim["channels"].as_array_mut().unwrap().push(json!({ "sampler": 2, "target": { "node": 3, "path": "weights" } }));
    });
    // The skinned mesh on node 3 has no morph targets to weigh.
    assert_eq!(out.warnings, [ImportWarning::MorphWeightsChannel { animation: 0, channel: 2, node: 3, reason: "its mesh has no morph targets" }]);
    assert!(out.warnings[0].to_string().contains("channel 2") && out.warnings[0].to_string().contains("no morph targets"));
    assert_eq!((out.clips.len(), out.clips[0].channel_count), (1, 2));
}

#[test]
fn channel_on_non_joint_node_makes_it_a_joint_and_without_skins_warns() {
    // The skinned mesh node `body` (node 3, no joint) gets a translation channel:
    // it joins skeleton 0 as a joint of its own, and its track is imported.
    let out = imports(|g| {
        g.json["animations"][0]["channels"].as_array_mut().unwrap().push(json!({ "sampler": 1, "target": { "node": 3, "path": "translation" } }));
    });
    assert!(out.warnings.is_empty(), "{:?}", out.warnings);
    assert_eq!(out.skeletons[0].joint_nodes, [0, 1, 2, 3]);
    assert_eq!(out.skeletons[0].skin_joints, [0, 1, 2], "skin order unchanged");
    assert_eq!((out.clips.len(), out.clips[0].channel_count, out.clips[0].clip.track_count()), (1, 3, 3));
    // Without any skin there is no skeleton to carry it.
    let out = imports(|g| {
        let root = g.json.as_object_mut().unwrap();
        root.remove("skins");
        g.json["nodes"][3].as_object_mut().unwrap().remove("skin");
        g.json["animations"][0]["channels"].as_array_mut().unwrap().push(json!({ "sampler": 1, "target": { "node": 3, "path": "translation" } }));
    });
    assert!(out.warnings.iter().any(|w| matches!(w, ImportWarning::ChannelOnNonJointNode { node: 3, .. })), "{:?}", out.warnings);
}

#[test]
fn huge_accessor_without_buffer_view_is_refused_not_allocated() {
    // A few bytes of JSON must not make the importer zero-fill gigabytes.
    let err = broken(
        |g| {
            let a = &mut g.json["accessors"][acc::POSITION];
            a.as_object_mut().unwrap().remove("bufferView");
            a["count"] = json!(60_000_000);
            // glTF allows a view-less accessor only with sparse values.
            a["sparse"] = json!({
                "count": 1,
                "indices": { "bufferView": acc::JOINTS, "componentType": 5121 },
                "values": { "bufferView": acc::POSITION },
            });
        },
        &["accessor 0", "zero-filled"],
    );
    assert!(matches!(err, ImportError::Accessor { accessor: acc::POSITION, .. }), "{err:?}");
}

/// A model path that is an endless stream (a device reports size 0) is read
/// only up to the limit, then refused; the bytes are read once.
#[cfg(unix)]
#[test]
fn a_model_that_is_an_endless_stream_stops_at_the_limit() {
    let options = ImportOptions { max_file_bytes: 1 << 20, ..Default::default() };
    let e = import_file::<GlamBackend>("/dev/zero", &options).unwrap_err();
    assert!(matches!(e, ImportError::TooLarge { size: 1_048_577, limit: 1_048_576, .. }), "{e}");
    let e = tromotion_core::gltf::read_model(Path::new("/dev/zero"), &options).unwrap_err();
    assert!(e.to_string().contains("'/dev/zero' is 1048577 bytes, larger than the 1048576-byte limit"), "{e}");
}

//! Animated nodes that are no skin joint (a prop under a joint, a node at the
//! scene root): they become joints of the skeletons, their channels tracks,
//! and their world matrices follow the animation — computed here
//! independently from the joint's world matrix and the channel's keys.

mod common;

use common::gltf_builder::TestGltf;
use serde_json::json;
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::gltf::{import_slice, ImportOptions, SceneEvaluator};
use tromotion_core::GlamBackend;

/// The test model plus `sword` (child of joint `head`, translated by the
/// translation sampler) and `lamp` (a root node, rotated by the rotation sampler).
fn with_props() -> TestGltf {
    let mut g = TestGltf::valid();
    let nodes = g.json["nodes"].as_array_mut().unwrap();
    nodes.push(json!({ "name": "sword", "translation": [0.5, 0.0, 0.0] }));
    nodes.push(json!({ "name": "lamp", "translation": [3.0, 0.0, 0.0] }));
    g.json["nodes"][2]["children"] = json!([4]);
    g.json["scenes"][0]["nodes"].as_array_mut().unwrap().push(json!(5));
    let channels = g.json["animations"][0]["channels"].as_array_mut().unwrap();
    channels.push(json!({ "sampler": 1, "target": { "node": 4, "path": "translation" } }));
    channels.push(json!({ "sampler": 0, "target": { "node": 5, "path": "rotation" } }));
    g
}

#[test]
fn animated_props_and_root_nodes_follow_their_channels() {
    let import = import_slice::<GlamBackend>(&with_props().glb(), None, &ImportOptions::default()).unwrap();
    assert!(import.warnings.is_empty(), "{:?}", import.warnings);
    let sk = &import.skeletons[0];
    // The sword hangs from the head joint; the lamp is a root of its own.
    let sword = sk.joint_nodes.iter().position(|&n| n == 4).unwrap();
    let lamp = sk.joint_nodes.iter().position(|&n| n == 5).unwrap();
    assert_eq!(sk.skeleton.parent(sword), Some(2));
    assert_eq!(sk.skeleton.parent(lamp), None);
    assert_eq!(sk.skin_joints, [0, 1, 2]);
    let mut evaluator = SceneEvaluator::new(&import);
    let (s, c) = (0.25f32.sin(), 0.25f32.cos());
    for t in [0.0f32, 0.2, 0.5, 1.0] {
        let e = evaluator.evaluate(Some("wave"), t).unwrap();
        // Independently: the translation sampler (keys 0 → 0.5 s: y 1 → 1.5).
        let y = 1.0 + (t / 0.5).min(1.0) * 0.5;
        let head_world = e.skins[0].joint_world[2];
        let expected_sword = head_world * Mat4::from_translation(Vec3::new(0.0, y, 0.0));
        assert!(e.node_world[4].abs_diff_eq(expected_sword, 1e-5), "t={t}: sword {} vs {}", e.node_world[4], expected_sword);
        // The rotation sampler (0 → 1 s: identity → (0, 0, s, c)), slerped.
        let q = Quat::IDENTITY.slerp(Quat::from_xyzw(0.0, 0.0, s, c), t.min(1.0));
        let expected_lamp = Mat4::from_rotation_translation(q, Vec3::new(3.0, 0.0, 0.0));
        assert!(e.node_world[5].abs_diff_eq(expected_lamp, 1e-5), "t={t}: lamp {} vs {}", e.node_world[5], expected_lamp);
    }
}

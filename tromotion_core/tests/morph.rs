//! Morph targets: imported offsets and `weights` channels (as curves named
//! `morph:<node>/<target>`), applied before skinning; the result equals
//! skinning a mesh whose base positions were morphed by hand; RobotExpressive's
//! face weights match its accessor data; the weights play through a state machine.

mod common;
mod support;

use common::gltf_builder::{acc, TestGltf};
use common::quantize::split_glb;
use serde_json::json;
use tromotion_core::gltf::{import_slice, GltfImport, ImportOptions, SceneEvaluator};
use tromotion_core::state_machine::{StateMachine, StateMachineDefinition, StateMachineInstance};
use tromotion_core::*;

fn import(bytes: &[u8]) -> GltfImport {
    import_slice::<GlamBackend>(bytes, None, &ImportOptions::default()).unwrap()
}

/// The test triangle with one morph target `smile` (offsets below) and a
/// `weights` channel taking it from 0 to 1 over 0.5 s.
fn with_morph(offsets: [f32; 9]) -> TestGltf {
    let mut g = TestGltf::valid();
    let bytes: Vec<u8> = offsets.iter().flat_map(|v| v.to_le_bytes()).collect();
    let weights: Vec<u8> = [0.0f32, 1.0].iter().flat_map(|v| v.to_le_bytes()).collect();
    let push = |g: &mut TestGltf, data: &[u8], accessor: serde_json::Value| {
        let at = g.bin.len();
        g.bin.extend_from_slice(data);
        let views = g.json["bufferViews"].as_array_mut().unwrap();
        views.push(json!({ "buffer": 0, "byteOffset": at, "byteLength": data.len() }));
        let mut accessor = accessor;
        accessor["bufferView"] = json!(views.len() - 1);
        let list = g.json["accessors"].as_array_mut().unwrap();
        list.push(accessor);
        list.len() - 1
    };
    let target = push(&mut g, &bytes, json!({ "componentType": 5126, "count": 3, "type": "VEC3", "min": [-1, -1, -1], "max": [1, 1, 1] }));
    let w = push(&mut g, &weights, json!({ "componentType": 5126, "count": 2, "type": "SCALAR" }));
    g.json["buffers"][0]["byteLength"] = json!(g.bin.len());
    g.json["meshes"][0]["primitives"][0]["targets"] = json!([{ "POSITION": target }]);
    g.json["meshes"][0]["weights"] = json!([0.0]);
    g.json["meshes"][0]["extras"] = json!({ "targetNames": ["smile"] });
    let anim = &mut g.json["animations"][0];
    anim["samplers"].as_array_mut().unwrap().push(json!({ "input": acc::TRANS_TIMES, "output": w }));
    anim["channels"].as_array_mut().unwrap().push(json!({ "sampler": 2, "target": { "node": 3, "path": "weights" } }));
    g
}

#[test]
fn morph_targets_apply_before_skinning_like_a_hand_morphed_mesh() {
    let offsets = [0.1, 0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0, -0.3];
    let g = with_morph(offsets);
    common::write_fuzz_seed("morph_triangle.glb", &g.glb());
    let morphed = import(&g.glb());
    assert!(morphed.warnings.is_empty(), "{:?}", morphed.warnings);
    let mesh = &morphed.meshes[0];
    let targets = mesh.morph_targets.as_ref().expect("targets imported");
    assert_eq!((targets.names(), targets.default_weights()), (&["smile".to_owned()][..], &[0.0][..]));
    assert!(morphed.clips[0].clip.curve_index(&morph_curve_name(&mesh.node_name, "smile")).is_some());
    for t in [0.0f32, 0.25, 0.5] {
        let weight = (t / 0.5).min(1.0);
        // Independently: the base positions moved by weight × offsets, skinned plainly.
        let mut by_hand = g.clone();
        for c in 0..9 {
            let at = acc::POSITION;
            let base = [-0.5f32, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 2.0, 0.0][c];
            by_hand.set_f32(at, c, base + weight * offsets[c]);
        }
        by_hand.json["meshes"][0]["primitives"][0].as_object_mut().unwrap().remove("targets");
        by_hand.json["accessors"][acc::POSITION]["min"] = json!([-1, -1, -1]);
        by_hand.json["accessors"][acc::POSITION]["max"] = json!([1, 3, 1]);
        let plain = import(&by_hand.glb());
        let a = SceneEvaluator::new(&morphed).applying_morph_targets().evaluate(Some("wave"), t).unwrap();
        let b = SceneEvaluator::new(&plain).evaluate(Some("wave"), t).unwrap();
        assert_eq!(a.morph_weights[0], [weight]);
        for (x, y) in a.positions[0].iter().zip(&b.positions[0]) {
            assert!((*x - *y).length() < 1e-6, "t={t}: {x} vs {y}");
        }
        // Without applying them (as the reference files do) the base mesh skins.
        let c = SceneEvaluator::new(&morphed).evaluate(Some("wave"), t).unwrap();
        let d = SceneEvaluator::new(&import(&TestGltf::valid().glb())).evaluate(Some("wave"), t).unwrap();
        assert_eq!(c.positions, d.positions);
    }
}

#[test]
fn morphed_skinning_validates_its_inputs() {
    let morphed = import(&with_morph([0.0; 9]).glb());
    let mesh = &morphed.meshes[0];
    let targets = mesh.morph_targets.as_ref().unwrap();
    let matrices = vec![glam::Mat4::IDENTITY; 3];
    let mut out = vec![glam::Vec3::ZERO; 3];
    let run = |weights: &[f32], out: &mut [glam::Vec3]| {
        MorphedSkinningJob { skinning_matrices: &matrices, mesh: &mesh.mesh, targets, weights, out_positions: out, out_normals: None }.run()
    };
    assert!(matches!(run(&[], &mut out), Err(JobError::LengthMismatch { what: "morph weights", .. })));
    assert!(matches!(run(&[f32::NAN], &mut out), Err(JobError::NonFinite { what: "morph weight", .. })));
    assert!(matches!(run(&[1.0], &mut out[..2]), Err(JobError::LengthMismatch { .. })));
    assert!(run(&[1.0], &mut out).is_ok());
    // A target of the wrong length is refused when built.
    let e = MorphTargets::<GlamBackend>::new(3, vec!["x".into()], vec![0.0], vec![vec![glam::Vec3::ZERO; 2]], None).unwrap_err();
    assert!(e.to_string().contains("morph target 0 'x' has 2 position offsets, the mesh has 3 vertices"), "{e}");
}

#[test]
fn robot_face_weights_match_the_accessor_and_play_through_a_state_machine() {
    let Some(dir) = support::shared_assets() else { return };
    let bytes = std::fs::read(dir.join("RobotExpressive.glb")).unwrap();
    let robot = import(&bytes);
    // Independently: animation 0's weights accessor, read from the file.
    let (json, bin) = split_glb(&bytes);
    let anim = &json["animations"][0];
    let channel = anim["channels"].as_array().unwrap().iter().find(|c| c["target"]["path"] == "weights").unwrap();
    let sampler = &anim["samplers"][channel["sampler"].as_u64().unwrap() as usize];
    let read = |accessor: u64| -> Vec<f32> {
        let a = &json["accessors"][accessor as usize];
        let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        let start = view["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
        let n = a["count"].as_u64().unwrap() as usize * if a["type"] == "SCALAR" { 1 } else { 3 };
        (0..n).map(|i| f32::from_le_bytes(bin[start + 4 * i..start + 4 * i + 4].try_into().unwrap())).collect()
    };
    let (times, values) = (read(sampler["input"].as_u64().unwrap()), read(sampler["output"].as_u64().unwrap()));
    let name = anim["name"].as_str().unwrap();
    let clip = &robot.clip(0, name).unwrap().clip;
    let head = &robot.nodes[channel["target"]["node"].as_u64().unwrap() as usize].name;
    for (t, target) in ["Angry", "Surprised", "Sad"].iter().enumerate() {
        let curve = &clip.curves()[clip.curve_index(&morph_curve_name(head, target)).unwrap()];
        for k in (0..times.len()).step_by(7) {
            assert!((curve.sample(times[k]) - values[k * 3 + t]).abs() < 1e-6, "{target} key {k}");
        }
    }
    // Through a state machine (a generated clip player): the curve's value follows the clip.
    let skeleton = &robot.skeletons[0].skeleton;
    let clips: Vec<Clip> = robot.clips.iter().filter(|c| c.skeleton == 0).map(|c| c.clip.clone()).collect();
    let machine = StateMachine::new(StateMachineDefinition::clip_player(clips.iter().map(|c| c.name())), skeleton, &clips).unwrap();
    let binding = machine.bind_curve(&morph_curve_name(head, "Surprised")).unwrap();
    let mut instance = StateMachineInstance::new(&machine);
    let mut events = EventBuffer::with_capacity(16);
    let first = &clips[0];
    let curve = &first.curves()[first.curve_index(&morph_curve_name(head, "Surprised")).unwrap()];
    let mut t = 0.0f32;
    for _ in 0..30 {
        events.clear();
        instance.update(&machine, skeleton, 1.0 / 30.0, &mut events);
        t += 1.0 / 30.0;
        let v = instance.curve_value(&machine, 0, &binding).unwrap();
        assert!((v - curve.sample(t.min(first.duration_seconds()))).abs() < 1e-4, "t={t}: {v}");
    }
}

#[test]
fn retargeting_renames_morph_curves_by_mesh() {
    let (skeleton, clips) = support::demo_rig();
    let idle = clips.iter().find(|c| c.name() == "Idle").unwrap();
    let breathe = morph_curve_name("CharacterMesh", "breathe");
    assert!(idle.curve_index(&breathe).is_some(), "the demo's Idle animates its breathe target");
    // Onto a copy of the same rig whose mesh node is called `Body`.
    let raw = retarget::RawRetargetMap::by_name().with_morph_mesh("CharacterMesh", "Body");
    let map = raw.build(&skeleton, &skeleton).unwrap();
    let baked = retarget::retarget_clip(&map, &skeleton, &skeleton, idle).unwrap().build(skeleton.joint_count()).unwrap();
    let renamed = morph_curve_name("Body", "breathe");
    assert!(
        baked.curve_index(&breathe).is_none() && baked.curve_index(&renamed).is_some(),
        "{:?}",
        baked.curves().iter().map(|c| c.name()).collect::<Vec<_>>()
    );
    let (a, b) = (&idle.curves()[idle.curve_index(&breathe).unwrap()], &baked.curves()[baked.curve_index(&renamed).unwrap()]);
    for t in [0.0, 0.5, 1.0] {
        assert_eq!(a.sample(t), b.sample(t));
    }
}

//! Memory accounting: `memory_bytes` of the runtime types grows with their
//! data, and glTF clips record the size of their source accessors.

mod support;

use std::collections::BTreeSet;
use std::mem::size_of;
use support::{bend_clip, chain, demo_character, demo_rig};
use tromotion_core::gltf::{import_file, ImportOptions};
use tromotion_core::state_machine::{StateMachine, StateMachineContext, StateMachineInstance};
use tromotion_core::clip::TrackHeader;
use tromotion_core::glam::{Mat4, Quat, Vec3};
use tromotion_core::*;

#[test]
fn clip_memory_grows_with_keys_tracks_and_name() {
    let small = bend_clip(3, 5, 1.0);
    let more_keys = bend_clip(3, 50, 1.0);
    let more_tracks = bend_clip(30, 5, 1.0);
    assert!(small.memory_bytes() < more_keys.memory_bytes());
    assert!(small.memory_bytes() < more_tracks.memory_bytes());
    // At least the inline struct plus the packed key data.
    let keys: usize = [small.translation_tracks(), small.rotation_tracks()].iter().flat_map(|t| t.iter()).map(|h| h.key_count as usize).sum();
    assert_eq!(keys, 6 * 5);
    // Tracks with equal key times share one time range: the 6 tracks of
    // 5 keys store 5 times, not 30.
    let ranges: BTreeSet<u32> = [small.translation_tracks(), small.rotation_tracks()].iter().flat_map(|t| t.iter()).map(|h| h.first_time).collect();
    assert_eq!(ranges.len(), 1);
    let key_data = 5 * size_of::<f32>() + 15 * size_of::<Vec3>() + 15 * size_of::<Quat>() + 6 * size_of::<TrackHeader>();
    assert!(small.memory_bytes() >= size_of::<Clip>() + key_data, "{} < {}", small.memory_bytes(), size_of::<Clip>() + key_data);
    // Events and curves count too.
    let mut raw = small.to_raw();
    raw.name = "a much longer clip name than before".into();
    raw.events.push(ClipEvent::new("footstep_left", 0.5));
    raw.curves.push(RawFloatCurve { name: "foot_plant".into(), interpolation: Interpolation::Linear, times: vec![0.0, 1.0], values: vec![0.0, 1.0] });
    assert!(raw.build(3).unwrap().memory_bytes() > small.memory_bytes() + 2 * 8 + 2 * 4);
}

#[test]
fn skeleton_and_context_memory_grows_with_joints_and_tracks() {
    let (a, b) = (chain(3), chain(30));
    assert!(a.memory_bytes() < b.memory_bytes());
    // Joint arrays alone: rest pose + inverse binds + parents.
    let arrays = 30 * (size_of::<JointTransform>() + size_of::<Mat4>() + size_of::<u16>());
    assert!(b.memory_bytes() > size_of::<Skeleton>() + arrays);
    assert_eq!(SamplingContext::new(0).memory_bytes(), size_of::<SamplingContext>());
    assert!(SamplingContext::new(100).memory_bytes() >= size_of::<SamplingContext>() + 400);
    assert!(SamplingContext::new(10).memory_bytes() < SamplingContext::new(100).memory_bytes());
    assert_eq!(MontagePlayer::<GlamBackend>::new().memory_bytes(), size_of::<MontagePlayer>());
    // Blend-space scratch: a pose per sample.
    let space = BlendSpace::new(BlendSpaceKind::OneD, vec![BlendSample { clip: 0, position: [0.0, 0.0] }, BlendSample { clip: 0, position: [1.0, 0.0] }]).unwrap();
    let small = BlendSpaceContext::new(&space, &a, 4);
    let large = BlendSpaceContext::new(&space, &b, 4);
    assert!(small.memory_bytes() < large.memory_bytes());
    assert!(large.memory_bytes() >= 2 * 30 * size_of::<JointTransform>());
}

#[test]
fn state_machine_instance_and_context_memory() {
    let (skeleton, clips) = demo_rig();
    let path = std::path::PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.sm.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let machine = StateMachine::from_ron(&text, "character.sm.ron", &skeleton, &clips).unwrap();
    let instance = StateMachineInstance::new(&machine);
    let context = StateMachineContext::new(&machine, &skeleton);
    // Two layers, each with at least one montage player.
    assert!(instance.memory_bytes() > size_of::<StateMachineInstance>() + 2 * size_of::<MontagePlayer>());
    // No pose buffers (layers accumulate straight into the output): a 2-byte
    // key cursor per track of each clip the states sample, a weight per
    // joint and the few values held poses store.
    let pose = skeleton.joint_count() * size_of::<JointTransform>();
    let tracks: usize = ["Idle", "Walk", "Run", "Jump", "Wave"].iter().map(|n| clips.iter().find(|c| c.name() == *n).unwrap().track_count()).sum();
    let floor = tracks * size_of::<u16>() + skeleton.joint_count() * size_of::<f32>();
    assert!(context.memory_bytes() >= floor, "{} < {floor}", context.memory_bytes());
    // Without inertialised transitions, and besides the two per-joint weight
    // tables (accumulated sums and the layer being put), less than one pose:
    // no pose buffer hides in it.
    assert!(text.contains("inertialize: true"), "the demo machine shows an inertialised transition");
    let crossfading = StateMachine::from_ron(&text.replace("inertialize: true", "inertialize: false"), "crossfading.sm.ron", &skeleton, &clips).unwrap();
    let plain = StateMachineContext::new(&crossfading, &skeleton).memory_bytes();
    let weight_tables = 2 * skeleton.joint_count() * size_of::<f32>();
    assert!(plain - weight_tables < pose, "{plain} - {weight_tables} >= one pose ({pose})");
    // Inertialisation adds an offset and its velocity (2 × 12 B) per value
    // the base layer animates (at most translation, rotation and scale per
    // joint) and a small record.
    let inertial = context.memory_bytes() - plain;
    assert!(inertial > 0 && inertial <= 3 * skeleton.joint_count() * 24 + 256, "{inertial}");
    // The state machine's share of a character stays within 2.75 KB (of the
    // 6 KB budget for the whole character, checked by the CLI tests).
    assert!(context.memory_bytes() + instance.memory_bytes() <= 2816, "{} + {}", context.memory_bytes(), instance.memory_bytes());
    // A machine with a third layer needs more.
    let crossfade_text = text.replace("inertialize: true", "inertialize: false");
    let three = crossfade_text.replacen("layers: [", "layers: [\n(name: \"extra\", initial: \"E\", states: [(name: \"E\", motion: Empty)]),", 1);
    let bigger = StateMachine::from_ron(&three, "three.sm.ron", &skeleton, &clips).unwrap();
    assert!(StateMachineContext::new(&bigger, &skeleton).memory_bytes() > plain);
    assert!(StateMachineInstance::new(&bigger).memory_bytes() > instance.memory_bytes());
}

/// Bytes of one glTF component type / accessor type, from the spec's tables.
fn component_bytes(component_type: u32) -> usize {
    match component_type {
        5120 | 5121 => 1,
        5122 | 5123 => 2,
        5125 | 5126 => 4,
        other => panic!("component type {other}"),
    }
}
fn components(type_name: &str) -> usize {
    match type_name {
        "SCALAR" => 1,
        "VEC2" => 2,
        "VEC3" => 3,
        "VEC4" => 4,
        other => panic!("accessor type {other}"),
    }
}

#[test]
fn source_accessor_bytes_match_the_gltf_json() {
    let import = import_file::<GlamBackend>(demo_character(), &ImportOptions::default()).unwrap();
    // The raw JSON, read independently of the importer.
    let document = ::gltf::Gltf::open(demo_character()).unwrap().document;
    let json: serde_json::Value = serde_json::to_value(document.as_json()).unwrap();
    let accessor_bytes = |i: usize| {
        let a = &json["accessors"][i];
        a["count"].as_u64().unwrap() as usize * component_bytes(a["componentType"].as_u64().unwrap() as u32) * components(a["type"].as_str().unwrap())
    };
    assert_eq!(import.clips.len(), 5);
    for clip in &import.clips {
        assert!(clip.source_accessor_bytes > 0, "{}", clip.name);
        let animation = &json["animations"][clip.animation_index];
        assert_eq!(animation["name"], clip.name.as_str());
        // Every channel of the demo animates a joint, so all are imported.
        let samplers = animation["samplers"].as_array().unwrap();
        let used: Vec<usize> = animation["channels"].as_array().unwrap().iter().map(|c| c["sampler"].as_u64().unwrap() as usize).collect();
        let distinct: BTreeSet<usize> = used.iter().flat_map(|&s| ["input", "output"].map(|k| samplers[s][k].as_u64().unwrap() as usize)).collect();
        let expected: usize = distinct.iter().map(|&i| accessor_bytes(i)).sum();
        assert_eq!(clip.source_accessor_bytes, expected, "{}", clip.name);
        // Shared key-time accessors count once: less than a per-channel sum.
        let per_channel: usize = used.iter().map(|&s| accessor_bytes(samplers[s]["input"].as_u64().unwrap() as usize) + accessor_bytes(samplers[s]["output"].as_u64().unwrap() as usize)).sum();
        assert!(clip.source_accessor_bytes < per_channel, "{}: the demo's samplers share input accessors", clip.name);
    }
    // Walk by hand: one shared key-time accessor of N keys (f32) plus one
    // float output per channel (VEC3 translation/scale, VEC4 rotation).
    let walk = import.clip(0, "Walk").unwrap();
    let c = &walk.clip;
    let n = c.rotation_tracks()[0].key_count as usize;
    assert!([c.translation_tracks(), c.rotation_tracks(), c.scale_tracks()].iter().flat_map(|t| t.iter()).all(|h| h.key_count as usize == n && h.interpolation == Interpolation::Linear));
    let by_hand = n * 4 + (c.translation_tracks().len() + c.scale_tracks().len()) * n * 3 * 4 + c.rotation_tracks().len() * n * 4 * 4;
    assert_eq!(walk.source_accessor_bytes, by_hand);
}

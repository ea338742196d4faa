//! KHR_mesh_quantization: a character rewritten with integer positions and
//! normals (every 8/16-bit type, normalised or not, the dequantisation in the
//! inverse bind matrices as gltfpack writes it) skins to the same vertices as
//! its float original, within the quantisation step; rotation outputs in
//! every normalised integer type sample as their float values.

mod common;

use common::gltf_builder::{acc, TestGltf};
use common::quantize::{quantize_glb, QType};
use serde_json::json;
use tromotion_core::gltf::{import_slice, GltfImport, ImportOptions, SceneEvaluator};
use tromotion_core::GlamBackend;

fn demo_glb() -> Vec<u8> {
    std::fs::read(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.glb")).unwrap()
}

fn import(bytes: &[u8]) -> GltfImport {
    import_slice::<GlamBackend>(bytes, None, &ImportOptions::default()).unwrap()
}

#[test]
fn quantized_positions_and_normals_skin_like_the_original_within_the_step() {
    let original_bytes = demo_glb();
    let original = import(&original_bytes);
    let clip = original.clips.iter().find(|c| c.name == "Walk").map(|c| c.name.clone()).unwrap();
    for (component, normalized) in [(5121, false), (5121, true), (5120, false), (5120, true), (5123, false), (5123, true), (5122, false), (5122, true)] {
        let normals = if component == 5120 || component == 5122 { QType { component, normalized: true } } else { QType { component: 5122, normalized: true } };
        let (bytes, step) = quantize_glb(&original_bytes, QType { component, normalized }, Some(normals));
        common::write_fuzz_seed(&format!("quantized_{component}_{normalized}.glb"), &bytes);
        let quantized = import(&bytes);
        assert_eq!(quantized.meshes.len(), original.meshes.len());
        let normal_levels = if normals.component == 5120 { 127.0 } else { 32767.0 };
        let (mut worst_p, mut worst_n) = (0.0f32, 0.0f32);
        let (mut a, mut b) = (SceneEvaluator::new(&original), SceneEvaluator::new(&quantized));
        for t in [0.0, 0.3, 0.77] {
            let (ea, eb) = (a.evaluate(Some(&clip), t).unwrap(), b.evaluate(Some(&clip), t).unwrap());
            for (pa, pb) in ea.positions.iter().zip(&eb.positions) {
                for (x, y) in pa.iter().zip(pb) {
                    worst_p = worst_p.max((*x - *y).length());
                }
            }
            for (na, nb) in ea.normals.iter().zip(&eb.normals) {
                for (x, y) in na.iter().zip(nb) {
                    worst_n = worst_n.max((*x - *y).length());
                }
            }
        }
        // Half a step per axis (√3/2 step in length), plus f32 rounding.
        assert!(worst_p <= 0.87 * step + 1e-5, "type {component} normalized {normalized}: worst vertex {worst_p}, step {step}");
        assert!(worst_n <= 2.0 / normal_levels + 1e-4, "normals {:?}: worst {worst_n}", normals);
        println!(
            "POSITION {component} normalized {normalized}: step {step:.2e}, worst skinned vertex {worst_p:.2e}; NORMAL {}: worst {worst_n:.2e}",
            normals.component
        );
    }
}

#[test]
fn integer_normals_must_be_normalized() {
    let (bytes, _) = quantize_glb(&demo_glb(), QType { component: 5123, normalized: false }, Some(QType { component: 5122, normalized: true }));
    // The normals' accessor marked not normalised.
    let (mut json, bin) = common::quantize::split_glb(&bytes);
    for a in json["accessors"].as_array_mut().unwrap() {
        if a["componentType"] == 5122 {
            a["normalized"] = json!(false);
        }
    }
    let glb = common::gltf_builder::pack_glb(&serde_json::to_vec(&json).unwrap(), &bin);
    let e = import_slice::<GlamBackend>(&glb, None, &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("NORMAL of component type I16 must be normalized (KHR_mesh_quantization)"), "{e}");
}

#[test]
fn rotation_outputs_in_every_normalized_integer_type_sample_as_floats() {
    let float = import(&TestGltf::valid().glb());
    let (s, c) = (0.25f32.sin(), 0.25f32.cos());
    for (component, levels, size) in [(5120u32, 127.0f32, 1usize), (5121, 255.0, 1), (5122, 32767.0, 2), (5123, 65535.0, 2)] {
        // (Unsigned types cannot hold negative components; these keys have none.)
        let mut g = TestGltf::valid();
        let mut bytes = Vec::new();
        for v in [0.0, 0.0, 0.0, 1.0, 0.0, 0.0, s, c] {
            let q = (v * levels).round() as i64;
            if size == 1 {
                bytes.push(q as i8 as u8)
            } else {
                bytes.extend_from_slice(&(q as i16 as u16).to_le_bytes())
            }
        }
        let at = g.bin.len();
        g.bin.extend_from_slice(&bytes);
        while g.bin.len() % 4 != 0 {
            g.bin.push(0);
        }
        g.json["bufferViews"].as_array_mut().unwrap().push(json!({ "buffer": 0, "byteOffset": at, "byteLength": bytes.len() }));
        let view = g.json["bufferViews"].as_array().unwrap().len() - 1;
        g.json["accessors"][acc::ROT_VALUES] = json!({ "bufferView": view, "componentType": component, "normalized": true, "count": 2, "type": "VEC4" });
        g.json["buffers"][0]["byteLength"] = json!(g.bin.len());
        let quantized = import(&g.glb());
        let (mut a, mut b) = (SceneEvaluator::new(&float), SceneEvaluator::new(&quantized));
        for t in [0.0, 0.4, 1.0] {
            let (ea, eb) = (a.evaluate(Some("wave"), t).unwrap(), b.evaluate(Some("wave"), t).unwrap());
            for (x, y) in ea.skins[0].joint_world.iter().zip(&eb.skins[0].joint_world) {
                assert!(x.abs_diff_eq(*y, 2.0 / levels), "type {component} t={t}: {x} vs {y}");
            }
        }
    }
}

#[test]
fn dequantized_files_are_float_and_skin_like_their_quantized_source() {
    use tromotion_core::gltf::dequantize_glb;
    let original = demo_glb();
    assert!(dequantize_glb(&original, &ImportOptions::default()).unwrap().is_none(), "a float file is left alone");
    for (component, normalized) in [(5121, true), (5123, false), (5122, true)] {
        let (quantized, _) = quantize_glb(&original, QType { component, normalized }, Some(QType { component: 5120, normalized: true }));
        let floats = dequantize_glb(&quantized, &ImportOptions::default()).unwrap().expect("rewritten");
        let (json, _) = common::quantize::split_glb(&floats);
        assert!(json.get("extensionsRequired").is_none() && json.get("extensionsUsed").is_none(), "extension removed");
        for mesh in json["meshes"].as_array().unwrap() {
            for p in mesh["primitives"].as_array().unwrap() {
                for (name, a) in p["attributes"].as_object().unwrap() {
                    let ty = json["accessors"][a.as_u64().unwrap() as usize]["componentType"].as_u64().unwrap();
                    assert!(name.starts_with("JOINTS") || ty == 5126, "{name}: component type {ty}");
                }
            }
        }
        let (q, f) = (import(&quantized), import(&floats));
        let (mut a, mut b) = (SceneEvaluator::new(&q), SceneEvaluator::new(&f));
        for t in [0.0, 0.4] {
            let (ea, eb) = (a.evaluate(Some("Walk"), t).unwrap(), b.evaluate(Some("Walk"), t).unwrap());
            assert_eq!(ea.positions, eb.positions, "type {component}: same vertices");
            for (x, y) in ea.normals.iter().flatten().zip(eb.normals.iter().flatten()) {
                assert!((*x - *y).length() < 1e-6, "type {component}: normal {x} vs {y}");
            }
        }
    }
    let e = dequantize_glb(b"not a glb", &ImportOptions::default()).unwrap_err().to_string();
    assert!(e.contains("not a GLB file"), "{e}");
}

//! Builds a small, valid, skinned and animated glTF in memory, for tests that
//! break it in one way at a time.
//!
//! The model: joints `root` (node 0) -> `spine` (node 1, y = 1) -> `head`
//! (node 2, y = 2), one skinned triangle on node `body` (node 3, mesh 0, skin 0)
//! and one animation `wave` with a rotation channel on `spine` (channel 0) and a
//! translation channel on `head` (channel 1). Every accessor has its own
//! tightly packed buffer view of the same index, so a test can edit either.
#![allow(dead_code)]

use serde_json::{json, Value};

/// Accessor (and buffer view) indices of [`TestGltf::valid`].
pub mod acc {
    /// POSITION, VEC3 f32, 3 vertices.
    pub const POSITION: usize = 0;
    /// JOINTS_0, VEC4 u8.
    pub const JOINTS: usize = 1;
    /// WEIGHTS_0, VEC4 f32.
    pub const WEIGHTS: usize = 2;
    /// Inverse bind matrices, MAT4 f32, 3.
    pub const IBM: usize = 3;
    /// Rotation sampler input (times), SCALAR f32, 2 keys.
    pub const ROT_TIMES: usize = 4;
    /// Rotation sampler output, VEC4 f32, 2.
    pub const ROT_VALUES: usize = 5;
    /// Translation sampler input (times), SCALAR f32, 2 keys.
    pub const TRANS_TIMES: usize = 6;
    /// Translation sampler output, VEC3 f32, 2.
    pub const TRANS_VALUES: usize = 7;
}

/// Joint names of the valid file, in skin order.
pub const JOINT_NAMES: [&str; 3] = ["root", "spine", "head"];

/// glTF JSON plus the bytes of its single (GLB-embedded) buffer.
#[derive(Clone, Debug)]
pub struct TestGltf {
    /// The glTF JSON document.
    pub json: Value,
    /// The BIN chunk / buffer 0.
    pub bin: Vec<u8>,
}

fn f32_bytes(values: &[f32]) -> Vec<u8> {
    values.iter().flat_map(|v| v.to_le_bytes()).collect()
}

fn translation_matrix(x: f32, y: f32, z: f32) -> [f32; 16] {
    [1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, x, y, z, 1.0]
}

impl TestGltf {
    /// The valid file.
    pub fn valid() -> Self {
        let (s, c) = (0.25f32.sin(), 0.25f32.cos());
        // (type, component type, count, bytes)
        let data: Vec<(&str, u32, usize, Vec<u8>)> = vec![
            ("VEC3", 5126, 3, f32_bytes(&[-0.5, 0.0, 0.0, 0.5, 0.0, 0.0, 0.0, 2.0, 0.0])),
            ("VEC4", 5121, 3, vec![0, 0, 0, 0, 1, 0, 0, 0, 2, 1, 0, 0]),
            ("VEC4", 5126, 3, f32_bytes(&[1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.5, 0.5, 0.0, 0.0])),
            ("MAT4", 5126, 3, f32_bytes(&[translation_matrix(0.0, 0.0, 0.0), translation_matrix(0.0, -1.0, 0.0), translation_matrix(0.0, -2.0, 0.0)].concat())),
            ("SCALAR", 5126, 2, f32_bytes(&[0.0, 1.0])),
            ("VEC4", 5126, 2, f32_bytes(&[0.0, 0.0, 0.0, 1.0, 0.0, 0.0, s, c])),
            ("SCALAR", 5126, 2, f32_bytes(&[0.0, 0.5])),
            ("VEC3", 5126, 2, f32_bytes(&[0.0, 1.0, 0.0, 0.0, 1.5, 0.0])),
        ];
        let mut bin = Vec::new();
        let mut views = Vec::new();
        let mut accessors = Vec::new();
        for (i, (ty, component, count, bytes)) in data.into_iter().enumerate() {
            views.push(json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() }));
            let mut accessor = json!({ "bufferView": i, "componentType": component, "count": count, "type": ty });
            if i == acc::POSITION {
                accessor["min"] = json!([-0.5, 0.0, 0.0]);
                accessor["max"] = json!([0.5, 2.0, 0.0]);
            }
            if i == acc::ROT_TIMES || i == acc::TRANS_TIMES {
                let f = |k: usize| f32::from_le_bytes(bytes[4 * k..4 * k + 4].try_into().unwrap());
                accessor["min"] = json!([f(0)]);
                accessor["max"] = json!([f(count - 1)]);
            }
            accessors.push(accessor);
            bin.extend_from_slice(&bytes);
            while bin.len() % 4 != 0 {
                bin.push(0);
            }
        }
        let json = json!({
            "asset": { "version": "2.0", "generator": "tromotion broken_gltf test" },
            "scene": 0,
            "scenes": [{ "nodes": [0, 3] }],
            "nodes": [
                { "name": "root", "children": [1] },
                { "name": "spine", "translation": [0.0, 1.0, 0.0], "children": [2] },
                { "name": "head", "translation": [0.0, 1.0, 0.0] },
                { "name": "body", "mesh": 0, "skin": 0 }
            ],
            "meshes": [{ "name": "body", "primitives": [{
                "attributes": { "POSITION": acc::POSITION, "JOINTS_0": acc::JOINTS, "WEIGHTS_0": acc::WEIGHTS }
            }] }],
            "skins": [{ "name": "rig", "joints": [0, 1, 2], "inverseBindMatrices": acc::IBM }],
            "animations": [{
                "name": "wave",
                "samplers": [
                    { "input": acc::ROT_TIMES, "output": acc::ROT_VALUES, "interpolation": "LINEAR" },
                    { "input": acc::TRANS_TIMES, "output": acc::TRANS_VALUES, "interpolation": "LINEAR" }
                ],
                "channels": [
                    { "sampler": 0, "target": { "node": 1, "path": "rotation" } },
                    { "sampler": 1, "target": { "node": 2, "path": "translation" } }
                ]
            }],
            "buffers": [{ "byteLength": bin.len() }],
            "bufferViews": views,
            "accessors": accessors
        });
        Self { json, bin }
    }

    /// Byte offset in [`Self::bin`] of component `component` of accessor
    /// `accessor` (counting components over the whole accessor), assuming the
    /// accessor's tight packing.
    fn component_offset(&self, accessor: usize, component: usize, size: usize) -> usize {
        let a = &self.json["accessors"][accessor];
        let view = &self.json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
        view["byteOffset"].as_u64().unwrap() as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize + component * size
    }

    /// Overwrites one `f32` component of a float accessor.
    pub fn set_f32(&mut self, accessor: usize, component: usize, value: f32) {
        let at = self.component_offset(accessor, component, 4);
        self.bin[at..at + 4].copy_from_slice(&value.to_le_bytes());
    }

    /// Overwrites one `u8` component of an unsigned-byte accessor.
    pub fn set_u8(&mut self, accessor: usize, component: usize, value: u8) {
        let at = self.component_offset(accessor, component, 1);
        self.bin[at] = value;
    }

    /// The file as GLB.
    pub fn glb(&self) -> Vec<u8> {
        pack_glb(&serde_json::to_vec(&self.json).unwrap(), &self.bin)
    }
}

/// Packs JSON and BIN into a GLB container (glTF 2.0 "Binary glTF Layout"):
/// 12-byte header (`glTF`, version 2, total length), a JSON chunk padded with
/// spaces to 4 bytes, then (when `bin` is not empty) a BIN chunk padded with zeros.
pub fn pack_glb(json: &[u8], bin: &[u8]) -> Vec<u8> {
    fn chunk(out: &mut Vec<u8>, kind: &[u8; 4], data: &[u8], pad: u8) {
        let len = data.len().next_multiple_of(4);
        out.extend_from_slice(&(len as u32).to_le_bytes());
        out.extend_from_slice(kind);
        out.extend_from_slice(data);
        out.resize(out.len() + len - data.len(), pad);
    }
    let mut out = Vec::new();
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&0u32.to_le_bytes()); // total length, patched below
    chunk(&mut out, b"JSON", json, b' ');
    if !bin.is_empty() {
        chunk(&mut out, b"BIN\0", bin, 0);
    }
    let total = out.len() as u32;
    out[8..12].copy_from_slice(&total.to_le_bytes());
    out
}

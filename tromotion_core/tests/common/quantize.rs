//! A small gltfpack-style quantiser for tests: rewrites the skinned meshes of
//! a GLB with KHR_mesh_quantization (integer POSITION and NORMAL), folding
//! the position dequantisation into the skins' inverse bind matrices, as
//! gltfpack does for skinned meshes.

use serde_json::{json, Value};

/// An integer attribute type: glTF component type, normalised or not.
#[derive(Clone, Copy, Debug)]
pub struct QType {
    /// 5120 i8, 5121 u8, 5122 i16, 5123 u16.
    pub component: u32,
    /// glTF `normalized`.
    pub normalized: bool,
}

impl QType {
    fn size(self) -> usize {
        if self.component <= 5121 { 1 } else { 2 }
    }
    fn signed(self) -> bool {
        self.component == 5120 || self.component == 5122
    }
    /// Largest integer magnitude: 255 / 127 / 65535 / 32767.
    fn levels(self) -> f64 {
        match self.component {
            5120 => 127.0,
            5121 => 255.0,
            5122 => 32767.0,
            _ => 65535.0,
        }
    }
    fn write(self, out: &mut Vec<u8>, q: i64) {
        match self.size() {
            1 => out.push(q as i8 as u8),
            _ => out.extend_from_slice(&(q as i16 as u16).to_le_bytes()),
        }
    }
}

/// Splits a GLB into its JSON and BIN chunks.
pub fn split_glb(glb: &[u8]) -> (Value, Vec<u8>) {
    let len = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = len(12);
    let json: Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin = if glb.len() > bin_at + 8 { glb[bin_at + 8..bin_at + 8 + len(bin_at)].to_vec() } else { Vec::new() };
    (json, bin)
}

fn floats(json: &Value, bin: &[u8], accessor: usize, dims: usize) -> Vec<f32> {
    let a = &json["accessors"][accessor];
    assert_eq!(a["componentType"], 5126, "accessor {accessor} is not float");
    let view = &json["bufferViews"][a["bufferView"].as_u64().unwrap() as usize];
    let start = view["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let stride = view["byteStride"].as_u64().map_or(4 * dims, |s| s as usize);
    let count = a["count"].as_u64().unwrap() as usize;
    (0..count).flat_map(|i| (0..dims).map(move |c| start + i * stride + 4 * c)).map(|at| f32::from_le_bytes(bin[at..at + 4].try_into().unwrap())).collect()
}

/// Appends `bytes` as a new buffer view (4-byte aligned) and returns its index.
fn push_view(json: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], stride: Option<usize>) -> usize {
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut view = json!({ "buffer": 0, "byteOffset": bin.len(), "byteLength": bytes.len() });
    if let Some(s) = stride {
        view["byteStride"] = json!(s);
    }
    bin.extend_from_slice(bytes);
    let views = json["bufferViews"].as_array_mut().unwrap();
    views.push(view);
    views.len() - 1
}

fn push_accessor(json: &mut Value, accessor: Value) -> usize {
    let list = json["accessors"].as_array_mut().unwrap();
    list.push(accessor);
    list.len() - 1
}

/// Quantises every skinned primitive's POSITION to `positions` and NORMAL to
/// `normals` (signed normalised types only). Returns the new GLB and the
/// position step (the largest bind-space rounding is half of it per axis).
pub fn quantize_glb(glb: &[u8], positions: QType, normals: Option<QType>) -> (Vec<u8>, f32) {
    let (mut json, mut bin) = split_glb(glb);
    let skinned: Vec<(usize, usize)> = json["nodes"].as_array().unwrap().iter().filter_map(|n| Some((n["mesh"].as_u64()? as usize, n["skin"].as_u64()? as usize))).collect();
    // One dequantisation for all skinned positions (the inverse bind matrices
    // are per skin): a cube around their bounds.
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut prims = Vec::new();
    for &(m, _) in &skinned {
        for (p, prim) in json["meshes"][m]["primitives"].as_array().unwrap().iter().enumerate() {
            let a = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
            for v in floats(&json, &bin, a, 3).chunks(3) {
                for c in 0..3 {
                    lo[c] = lo[c].min(v[c] as f64);
                    hi[c] = hi[c].max(v[c] as f64);
                }
            }
            prims.push((m, p));
        }
    }
    let extent = (0..3).map(|c| hi[c] - lo[c]).fold(0.0, f64::max).max(1e-9);
    let (l, d) = (positions.levels(), if positions.normalized { 1.0 } else { positions.levels() });
    // p = offset + step × q; the stored value is q (or q / levels when normalised).
    let (step, offset) = if positions.signed() {
        (extent / (2.0 * l), [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0])
    } else {
        (extent / l, lo)
    };
    let s = step * l / d;
    let dequantize = [s, 0.0, 0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, 0.0, s, 0.0, offset[0], offset[1], offset[2], 1.0];
    let mut done = std::collections::BTreeSet::new();
    for (m, p) in prims {
        let prim = json["meshes"][m]["primitives"][p].clone();
        let a = prim["attributes"]["POSITION"].as_u64().unwrap() as usize;
        if done.insert(("POSITION", a)) {
            let values = floats(&json, &bin, a, 3);
            let stride = (3 * positions.size()).next_multiple_of(4);
            let (mut bytes, mut qmin, mut qmax) = (Vec::new(), [i64::MAX; 3], [i64::MIN; 3]);
            for v in values.chunks(3) {
                for c in 0..3 {
                    let q = ((v[c] as f64 - offset[c]) / step).round() as i64;
                    positions.write(&mut bytes, q);
                    (qmin[c], qmax[c]) = (qmin[c].min(q), qmax[c].max(q));
                }
                bytes.resize(bytes.len() + stride - 3 * positions.size(), 0);
            }
            let view = push_view(&mut json, &mut bin, &bytes, Some(stride));
            let k = |q: i64| if positions.normalized { q as f64 / l } else { q as f64 };
            let acc = json!({ "bufferView": view, "componentType": positions.component, "normalized": positions.normalized, "count": values.len() / 3, "type": "VEC3",
                "min": qmin.map(k), "max": qmax.map(k) });
            let new = push_accessor(&mut json, acc);
            done.insert(("POSITION", new));
            json["meshes"][m]["primitives"][p]["attributes"]["POSITION"] = json!(new);
        }
        if let (Some(nt), Some(n)) = (normals, prim["attributes"]["NORMAL"].as_u64()) {
            let n = n as usize;
            let values = floats(&json, &bin, n, 3);
            let stride = (3 * nt.size()).next_multiple_of(4);
            let mut bytes = Vec::new();
            for v in values.chunks(3) {
                for c in v {
                    nt.write(&mut bytes, (*c as f64 * nt.levels()).round() as i64);
                }
                bytes.resize(bytes.len() + stride - 3 * nt.size(), 0);
            }
            let view = push_view(&mut json, &mut bin, &bytes, Some(stride));
            let new = push_accessor(&mut json, json!({ "bufferView": view, "componentType": nt.component, "normalized": true, "count": values.len() / 3, "type": "VEC3" }));
            json["meshes"][m]["primitives"][p]["attributes"]["NORMAL"] = json!(new);
        }
    }
    // Inverse bind matrices absorb the dequantisation: IBM' = IBM × D.
    let skins: std::collections::BTreeSet<usize> = skinned.iter().map(|&(_, s)| s).collect();
    for s in skins {
        let a = json["skins"][s]["inverseBindMatrices"].as_u64().unwrap() as usize;
        let old = floats(&json, &bin, a, 16);
        let mut bytes = Vec::new();
        for m in old.chunks(16) {
            for col in 0..4 {
                for row in 0..4 {
                    let v: f64 = (0..4).map(|k| m[k * 4 + row] as f64 * dequantize[col * 4 + k]).sum();
                    bytes.extend_from_slice(&(v as f32).to_le_bytes());
                }
            }
        }
        let view = push_view(&mut json, &mut bin, &bytes, None);
        let new = push_accessor(&mut json, json!({ "bufferView": view, "componentType": 5126, "count": old.len() / 16, "type": "MAT4" }));
        json["skins"][s]["inverseBindMatrices"] = json!(new);
    }
    json["buffers"][0]["byteLength"] = json!(bin.len());
    json["extensionsUsed"] = json!(["KHR_mesh_quantization"]);
    json["extensionsRequired"] = json!(["KHR_mesh_quantization"]);
    (super::gltf_builder::pack_glb(&serde_json::to_vec(&json).unwrap(), &bin), step as f32)
}

//! A small gltfpack-style quantiser: rewrites the skinned meshes of a GLB
//! with `KHR_mesh_quantization` (integer POSITION and NORMAL), folding the
//! position dequantisation into the skins' inverse bind matrices, as
//! gltfpack does for skinned meshes. For testing quantised pipelines (this
//! project's, an engine's loader) and for smaller files;
//! [`super::dequantize_glb`] goes back to floats.

use super::ImportError;
use ::gltf::json::Value;

/// An integer attribute type: glTF component type, normalised or not.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct QuantizedType {
    /// 5120 `i8`, 5121 `u8`, 5122 `i16`, 5123 `u16`.
    pub component: u32,
    /// glTF `normalized`.
    pub normalized: bool,
}

impl QuantizedType {
    fn size(self) -> usize {
        if self.component <= 5121 {
            1
        } else {
            2
        }
    }
    fn signed(self) -> bool {
        self.component == 5120 || self.component == 5122
    }
    /// Largest integer magnitude: 127 / 255 / 32767 / 65535.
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

fn refuse(reason: impl Into<String>) -> ImportError {
    ImportError::Dequantize { reason: reason.into() }
}

fn obj(fields: &[(&str, Value)]) -> Value {
    let mut v = Value::Object(Default::default());
    for (k, x) in fields {
        v[*k] = x.clone();
    }
    v
}

fn floats(json: &Value, bin: &[u8], accessor: usize, dims: usize) -> Result<Vec<f32>, ImportError> {
    let a = &json["accessors"][accessor];
    if a["componentType"] != 5126 {
        return Err(refuse(format!("accessor {accessor} is not float")));
    }
    let view = &json["bufferViews"][a["bufferView"].as_u64().ok_or_else(|| refuse("accessor without a buffer view"))? as usize];
    let start = view["byteOffset"].as_u64().unwrap_or(0) as usize + a["byteOffset"].as_u64().unwrap_or(0) as usize;
    let stride = view["byteStride"].as_u64().map_or(4 * dims, |s| s as usize);
    let count = a["count"].as_u64().unwrap_or(0) as usize;
    let mut out = Vec::with_capacity(count * dims);
    for i in 0..count {
        for c in 0..dims {
            let at = start + i * stride + 4 * c;
            let b = bin.get(at..at + 4).ok_or_else(|| refuse(format!("accessor {accessor} runs past the binary chunk")))?;
            out.push(f32::from_le_bytes([b[0], b[1], b[2], b[3]]));
        }
    }
    Ok(out)
}

/// Appends `bytes` as a new buffer view (4-byte aligned); returns its index.
fn push_view(json: &mut Value, bin: &mut Vec<u8>, bytes: &[u8], stride: Option<usize>) -> usize {
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    let mut view = obj(&[("buffer", 0.into()), ("byteOffset", bin.len().into()), ("byteLength", bytes.len().into())]);
    if let Some(s) = stride {
        view["byteStride"] = s.into();
    }
    bin.extend_from_slice(bytes);
    let views = json["bufferViews"].as_array_mut().map(|v| {
        v.push(view);
        v.len() - 1
    });
    views.unwrap_or(0)
}

fn push_accessor(json: &mut Value, accessor: Value) -> usize {
    json["accessors"].as_array_mut().map_or(0, |list| {
        list.push(accessor);
        list.len() - 1
    })
}

/// The GLB `glb` with every skinned primitive's POSITION quantised to
/// `positions` and NORMAL to `normals` (a signed normalised type), and the
/// position step (the largest rounding is half of it per axis). One cube
/// around all skinned positions dequantises them (the inverse bind matrices
/// are per skin).
pub fn quantize_glb(glb: &[u8], positions: QuantizedType, normals: Option<QuantizedType>) -> Result<(Vec<u8>, f32), ImportError> {
    let parsed = ::gltf::binary::Glb::from_slice(glb).map_err(|_| refuse("not a GLB file"))?;
    let mut json: Value = ::gltf::json::deserialize::from_slice(&parsed.json).map_err(|e| refuse(format!("invalid JSON: {e}")))?;
    let mut bin = parsed.bin.as_deref().ok_or_else(|| refuse("no binary chunk"))?.to_vec();
    let skinned: Vec<(usize, usize)> =
        json["nodes"].as_array().map_or(Vec::new(), |n| n.iter().filter_map(|n| Some((n["mesh"].as_u64()? as usize, n["skin"].as_u64()? as usize))).collect());
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    let mut prims = Vec::new();
    for &(m, _) in &skinned {
        let count = json["meshes"][m]["primitives"].as_array().map_or(0, Vec::len);
        for p in 0..count {
            let a = json["meshes"][m]["primitives"][p]["attributes"]["POSITION"].as_u64().ok_or_else(|| refuse("a primitive without POSITION"))? as usize;
            for v in floats(&json, &bin, a, 3)?.chunks(3) {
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
    let (step, offset) =
        if positions.signed() { (extent / (2.0 * l), [(lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0, (lo[2] + hi[2]) / 2.0]) } else { (extent / l, lo) };
    let s = step * l / d;
    let dequantize = [s, 0.0, 0.0, 0.0, 0.0, s, 0.0, 0.0, 0.0, 0.0, s, 0.0, offset[0], offset[1], offset[2], 1.0];
    let mut done: Vec<(bool, usize, usize)> = Vec::new(); // (is position, old accessor, new accessor)
    for (m, p) in prims {
        let attributes = json["meshes"][m]["primitives"][p]["attributes"].clone();
        let a = attributes["POSITION"].as_u64().unwrap_or(0) as usize;
        let new = match done.iter().find(|d| d.0 && d.1 == a) {
            Some(d) => d.2,
            None => {
                let values = floats(&json, &bin, a, 3)?;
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
                let acc = obj(&[
                    ("bufferView", view.into()),
                    ("componentType", positions.component.into()),
                    ("normalized", positions.normalized.into()),
                    ("count", (values.len() / 3).into()),
                    ("type", "VEC3".into()),
                    ("min", qmin.map(k).to_vec().into()),
                    ("max", qmax.map(k).to_vec().into()),
                ]);
                let new = push_accessor(&mut json, acc);
                done.push((true, a, new));
                new
            }
        };
        json["meshes"][m]["primitives"][p]["attributes"]["POSITION"] = new.into();
        if let (Some(nt), Some(n)) = (normals, attributes["NORMAL"].as_u64()) {
            let values = floats(&json, &bin, n as usize, 3)?;
            let stride = (3 * nt.size()).next_multiple_of(4);
            let mut bytes = Vec::new();
            for v in values.chunks(3) {
                for c in v {
                    nt.write(&mut bytes, (*c as f64 * nt.levels()).round() as i64);
                }
                bytes.resize(bytes.len() + stride - 3 * nt.size(), 0);
            }
            let view = push_view(&mut json, &mut bin, &bytes, Some(stride));
            let acc = obj(&[
                ("bufferView", view.into()),
                ("componentType", nt.component.into()),
                ("normalized", true.into()),
                ("count", (values.len() / 3).into()),
                ("type", "VEC3".into()),
            ]);
            let new = push_accessor(&mut json, acc);
            json["meshes"][m]["primitives"][p]["attributes"]["NORMAL"] = new.into();
        }
    }
    // Inverse bind matrices absorb the dequantisation: IBM' = IBM × D.
    let mut skins: Vec<usize> = skinned.iter().map(|&(_, s)| s).collect();
    skins.sort_unstable();
    skins.dedup();
    for s in skins {
        let a = json["skins"][s]["inverseBindMatrices"].as_u64().ok_or_else(|| refuse("a skin without inverse bind matrices"))? as usize;
        let old = floats(&json, &bin, a, 16)?;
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
        let new = push_accessor(
            &mut json,
            obj(&[("bufferView", view.into()), ("componentType", 5126.into()), ("count", (old.len() / 16).into()), ("type", "MAT4".into())]),
        );
        json["skins"][s]["inverseBindMatrices"] = new.into();
    }
    while bin.len() % 4 != 0 {
        bin.push(0);
    }
    json["buffers"][0]["byteLength"] = bin.len().into();
    json["extensionsUsed"] = vec![Value::from("KHR_mesh_quantization")].into();
    json["extensionsRequired"] = vec![Value::from("KHR_mesh_quantization")].into();
    Ok((super::dequantize::pack_glb(&json, &bin)?, step as f32))
}

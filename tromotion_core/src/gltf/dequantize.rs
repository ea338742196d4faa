//! Rewriting a `KHR_mesh_quantization` GLB with float attributes, for
//! engines whose glTF loader lacks the extension (Bevy 0.19's refuses it):
//! every integer mesh attribute (POSITION, NORMAL, TANGENT, TEXCOORD_n,
//! COLOR_n and morph-target offsets) becomes a float accessor of the same
//! values (normalised integers divided out), appended to the binary chunk;
//! the extension is removed. Node transforms and inverse bind matrices (where
//! quantising tools put the dequantisation) are unchanged, so the file shows
//! the same mesh.

use super::accessor::read_f32;
use super::{GltfSource, ImportError, ImportOptions};
use ::gltf::json::Value;

const EXTENSION: &str = "KHR_mesh_quantization";

/// The GLB `bytes` with float attributes if it uses `KHR_mesh_quantization`
/// (`None` when it does not: use the bytes as they are). Only GLB files
/// whose first buffer is the binary chunk are rewritten; others are refused
/// with [`ImportError::Dequantize`].
pub fn dequantize_glb(bytes: &[u8], options: &ImportOptions) -> Result<Option<Vec<u8>>, ImportError> {
    let refuse = |reason: &str| ImportError::Dequantize { reason: reason.to_owned() };
    let glb = ::gltf::binary::Glb::from_slice(bytes).map_err(|_| refuse("not a GLB file"))?;
    let mut json: Value = ::gltf::json::deserialize::from_slice(&glb.json).map_err(|e| refuse(&format!("invalid JSON: {e}")))?;
    let uses = |key: &str, json: &Value| json.get(key).and_then(Value::as_array).is_some_and(|a| a.iter().any(|e| e == EXTENSION));
    if !uses("extensionsUsed", &json) && !uses("extensionsRequired", &json) {
        return Ok(None);
    }
    let Some(bin) = glb.bin.as_deref() else { return Err(refuse("the file has no binary chunk to append float attributes to")) };
    let buffer0_is_bin = json.get("buffers").and_then(|b| b.get(0)).is_some_and(|b| b.get("uri").is_none());
    if !buffer0_is_bin {
        return Err(refuse("buffer 0 is not the binary chunk"));
    }
    // The parsed document reads the integer accessors (bounds-checked).
    let source = GltfSource::parse(bytes, options)?;
    let document = source.document();
    let mut out_bin = bin.to_vec();
    let mut new_views: Vec<Value> = Vec::new();
    let view_count = json.get("bufferViews").and_then(Value::as_array).map_or(0, Vec::len);
    let mut converted: Vec<(usize, usize)> = Vec::new(); // (accessor, new view)
    for mesh in document.meshes() {
        for primitive in mesh.primitives() {
            let mut accessors: Vec<::gltf::Accessor> = primitive.attributes().map(|(_, a)| a).collect();
            for target in primitive.morph_targets() {
                accessors.extend([target.positions(), target.normals(), target.tangents()].into_iter().flatten());
            }
            for accessor in accessors {
                let is_index_like = matches!(accessor.data_type(), ::gltf::accessor::DataType::U32);
                if accessor.data_type() == ::gltf::accessor::DataType::F32 || is_index_like || converted.iter().any(|&(a, _)| a == accessor.index()) {
                    continue;
                }
                // JOINTS_n stay integers (they are indices, not quantised values).
                if primitive.attributes().any(|(s, a)| a.index() == accessor.index() && matches!(s, ::gltf::Semantic::Joints(_))) {
                    continue;
                }
                let mut floats = read_f32(&accessor, &[bin])?;
                // Float normals and tangents are unit length in glTF (integer ones need not be).
                let semantic = primitive.attributes().find(|(_, a)| a.index() == accessor.index()).map(|(s, _)| s);
                let unit = match semantic {
                    Some(::gltf::Semantic::Normals) => Some(3),
                    Some(::gltf::Semantic::Tangents) => Some(4),
                    _ => None,
                };
                if let Some(stride) = unit {
                    for v in floats.chunks_exact_mut(stride) {
                        let len = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
                        if len > 0.0 {
                            v[..3].iter_mut().for_each(|c| *c /= len);
                        }
                    }
                }
                while out_bin.len() % 4 != 0 {
                    out_bin.push(0);
                }
                new_views.push(buffer_view(out_bin.len(), floats.len() * 4));
                out_bin.extend(floats.iter().flat_map(|f| f.to_le_bytes()));
                converted.push((accessor.index(), view_count + new_views.len() - 1));
                let dims = accessor.dimensions().multiplicity();
                let (mut lo, mut hi) = (vec![f32::INFINITY; dims], vec![f32::NEG_INFINITY; dims]);
                for v in floats.chunks_exact(dims) {
                    for c in 0..dims {
                        lo[c] = lo[c].min(v[c]);
                        hi[c] = hi[c].max(v[c]);
                    }
                }
                let entry = &mut json["accessors"][accessor.index()];
                if let Some(map) = entry.as_object_mut() {
                    map.remove("sparse");
                    map.remove("normalized");
                    map.remove("byteOffset");
                    map.insert("componentType".into(), Value::from(5126));
                    map.insert("bufferView".into(), Value::from(view_count + new_views.len() - 1));
                    if floats.is_empty() {
                        map.remove("min");
                        map.remove("max");
                    } else {
                        map.insert("min".into(), Value::from(lo));
                        map.insert("max".into(), Value::from(hi));
                    }
                }
            }
        }
    }
    if let Some(views) = json.get_mut("bufferViews").and_then(Value::as_array_mut) {
        views.extend(new_views);
    } else if !new_views.is_empty() {
        json["bufferViews"] = Value::from(new_views);
    }
    for key in ["extensionsUsed", "extensionsRequired"] {
        if let Some(list) = json.get_mut(key).and_then(Value::as_array_mut) {
            list.retain(|e| e != EXTENSION);
            if list.is_empty() {
                json.as_object_mut().map(|m| m.remove(key));
            }
        }
    }
    while out_bin.len() % 4 != 0 {
        out_bin.push(0);
    }
    json["buffers"][0]["byteLength"] = Value::from(out_bin.len());
    pack_glb(&json, &out_bin).map(Some)
}

/// JSON and a binary chunk as a GLB container.
pub(crate) fn pack_glb(json: &Value, bin: &[u8]) -> Result<Vec<u8>, ImportError> {
    let refuse = |reason: &str| ImportError::Dequantize { reason: reason.to_owned() };
    let mut text = ::gltf::json::serialize::to_vec(json).map_err(|e| refuse(&e.to_string()))?;
    while text.len() % 4 != 0 {
        text.push(b' ');
    }
    let total = 12 + 8 + text.len() + 8 + bin.len();
    let total = u32::try_from(total).map_err(|_| refuse("the rewritten file would exceed 4 GiB"))?;
    let mut out = Vec::with_capacity(total as usize);
    out.extend_from_slice(b"glTF");
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&total.to_le_bytes());
    out.extend_from_slice(&(text.len() as u32).to_le_bytes());
    out.extend_from_slice(b"JSON");
    out.extend_from_slice(&text);
    out.extend_from_slice(&(bin.len() as u32).to_le_bytes());
    out.extend_from_slice(b"BIN\0");
    out.extend_from_slice(bin);
    Ok(out)
}

/// A tightly packed buffer view of buffer 0.
fn buffer_view(offset: usize, length: usize) -> Value {
    let mut view = Value::Object(Default::default());
    view["buffer"] = Value::from(0);
    view["byteOffset"] = Value::from(offset);
    view["byteLength"] = Value::from(length);
    view
}

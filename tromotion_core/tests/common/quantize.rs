//! The core's gltfpack-style quantiser, as the tests use it.

pub use tromotion_core::gltf::QuantizedType as QType;

/// Splits a GLB into its JSON and BIN chunks.
pub fn split_glb(glb: &[u8]) -> (serde_json::Value, Vec<u8>) {
    let len = |at: usize| u32::from_le_bytes(glb[at..at + 4].try_into().unwrap()) as usize;
    let json_len = len(12);
    let json: serde_json::Value = serde_json::from_slice(&glb[20..20 + json_len]).unwrap();
    let bin_at = 20 + json_len;
    let bin = if glb.len() > bin_at + 8 { glb[bin_at + 8..bin_at + 8 + len(bin_at)].to_vec() } else { Vec::new() };
    (json, bin)
}

/// [`tromotion_core::gltf::quantize_glb`], unwrapped.
pub fn quantize_glb(glb: &[u8], positions: QType, normals: Option<QType>) -> (Vec<u8>, f32) {
    tromotion_core::gltf::quantize_glb(glb, positions, normals).unwrap()
}

//! Binary glTF (GLB) container writer.
//!
//! Layout (glTF 2.0 spec, "Binary glTF Layout"): a 12-byte header
//! (`glTF`, version 2, total length), a JSON chunk padded with spaces to a
//! multiple of 4 bytes, then a BIN chunk padded with zeros to 4 bytes.

/// `glTF` magic.
const MAGIC: u32 = 0x4654_6C67;
/// JSON chunk type.
const CHUNK_JSON: u32 = 0x4E4F_534A;
/// BIN chunk type.
const CHUNK_BIN: u32 = 0x004E_4942;

fn padded(mut data: Vec<u8>, pad: u8) -> Vec<u8> {
    while data.len() % 4 != 0 {
        data.push(pad);
    }
    data
}

/// Packs `json` and `bin` into a GLB file.
pub fn write(json: Vec<u8>, bin: Vec<u8>) -> Vec<u8> {
    let json = padded(json, b' ');
    let bin = padded(bin, 0);
    let total = 12 + 8 + json.len() + if bin.is_empty() { 0 } else { 8 + bin.len() };
    let u32_of = |n: usize| u32::try_from(n).expect("GLB larger than 4 GiB");
    let mut out = Vec::with_capacity(total);
    out.extend_from_slice(&MAGIC.to_le_bytes());
    out.extend_from_slice(&2u32.to_le_bytes());
    out.extend_from_slice(&u32_of(total).to_le_bytes());
    out.extend_from_slice(&u32_of(json.len()).to_le_bytes());
    out.extend_from_slice(&CHUNK_JSON.to_le_bytes());
    out.extend_from_slice(&json);
    if !bin.is_empty() {
        out.extend_from_slice(&u32_of(bin.len()).to_le_bytes());
        out.extend_from_slice(&CHUNK_BIN.to_le_bytes());
        out.extend_from_slice(&bin);
    }
    debug_assert_eq!(out.len(), total);
    out
}

#[cfg(test)]
mod tests {
    #[test]
    fn header_and_padding() {
        let glb = super::write(b"{}".to_vec(), vec![1, 2, 3, 4, 5]);
        assert_eq!(&glb[0..4], b"glTF");
        assert_eq!(glb.len() % 4, 0);
        assert_eq!(
            u32::from_le_bytes(glb[8..12].try_into().unwrap()) as usize,
            glb.len()
        );
        assert_eq!(&glb[16..20], b"JSON");
        assert_eq!(&glb[20..24], b"{}  ");
        assert_eq!(&glb[28..32], b"BIN\0");
    }
}

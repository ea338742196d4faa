//! Shared helpers for glTF integration tests.
#![allow(dead_code)]

pub mod gltf_builder;
pub mod quantize;

/// Writes `bytes` as fuzz seed `name` into `$TROMOTION_FUZZ_SEEDS` when that
/// is set (`fuzz/seed_corpus.sh` sets it: generated files seed the glTF target).
pub fn write_fuzz_seed(name: &str, bytes: &[u8]) {
    if let Some(dir) = std::env::var_os("TROMOTION_FUZZ_SEEDS") {
        let dir = std::path::PathBuf::from(dir);
        if std::fs::create_dir_all(&dir).is_ok() {
            let _ = std::fs::write(dir.join(format!("seed_{name}")), bytes);
        }
    }
}

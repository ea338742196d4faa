//! Inputs found by the `gltf_import` fuzz target (see docs/fuzzing.md) that
//! once made the importer panic. Each must now import to `Ok` or `Err`.
#![cfg(feature = "gltf")]

use std::path::Path;
use tromotion_core::gltf::{import_slice, ImportOptions};
use tromotion_core::GlamBackend;

#[test]
fn fuzz_regressions_import_without_panicking() {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/fuzz_regressions");
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|path| path.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no regression inputs in {}", dir.display());
    let options = ImportOptions { max_file_bytes: 16 << 20 };
    for path in &files {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let result = std::panic::catch_unwind(|| import_slice::<GlamBackend>(&bytes, None, &options).map(|_| ()));
        match result {
            Ok(outcome) => eprintln!("{}: {:?}", path.display(), outcome.err().map(|e| e.to_string())),
            Err(_) => panic!("importing {} panicked", path.display()),
        }
    }
}

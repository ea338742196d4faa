//! Inputs found by the fuzz targets (see docs/fuzzing.md) that once panicked:
//! - `gltf_import`: `tests/data/fuzz_regressions/`, each must now import to
//!   `Ok` or `Err`;
//! - `state_machine_ron`: `tests/data/fuzz_regressions_ron/`, each replayed by
//!   the target's own driver (`fuzz_regressions/state_machine_ron.rs`: load
//!   with `StateMachine::from_ron` against the demo character, then play it).
#![cfg(feature = "gltf")]

use std::path::Path;
use tromotion_core::gltf::{import_slice, ImportOptions};
use tromotion_core::GlamBackend;

#[cfg(feature = "ron")]
#[path = "fuzz_regressions/state_machine_ron.rs"]
mod state_machine_ron;

/// The regular files of `tests/data/<name>`, sorted; fails when there are none.
fn inputs(name: &str) -> Vec<std::path::PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name);
    let mut files: Vec<_> = std::fs::read_dir(&dir)
        .unwrap_or_else(|e| panic!("cannot read {}: {e}", dir.display()))
        .map(|entry| entry.expect("directory entry").path())
        .filter(|path| path.is_file())
        .collect();
    files.sort();
    assert!(!files.is_empty(), "no regression inputs in {}", dir.display());
    files
}

#[test]
fn fuzz_regressions_import_without_panicking() {
    let files = inputs("fuzz_regressions");
    let options = ImportOptions { max_file_bytes: 16 << 20, ..Default::default() };
    for path in &files {
        let bytes = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        let result = std::panic::catch_unwind(|| import_slice::<GlamBackend>(&bytes, None, &options).map(|_| ()));
        match result {
            Ok(outcome) => eprintln!("{}: {:?}", path.display(), outcome.err().map(|e| e.to_string())),
            Err(_) => panic!("importing {} panicked", path.display()),
        }
    }
}

#[cfg(feature = "ron")]
#[test]
fn fuzz_regressions_state_machine_ron_without_panicking() {
    let glb = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/demo/character.glb");
    let bytes = std::fs::read(&glb).unwrap_or_else(|e| panic!("cannot read {}: {e}", glb.display()));
    let import = import_slice::<GlamBackend>(&bytes, None, &ImportOptions::default()).expect("demo character imports");
    let skeleton = &import.skeletons[0].skeleton;
    let clips: Vec<_> = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| c.clip.clone()).collect();
    for path in &inputs("fuzz_regressions_ron") {
        let data = std::fs::read(path).unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        match std::panic::catch_unwind(|| state_machine_ron::run(&data, skeleton, &clips)) {
            Ok(outcome) => eprintln!("{}: {outcome:?}", path.display()),
            Err(_) => panic!("replaying {} panicked", path.display()),
        }
    }
}

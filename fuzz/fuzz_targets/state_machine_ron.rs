//! Fuzzes the RON state machine loader of `tromotion_core` against the demo
//! character, then plays every machine that loads the way a game would:
//! variables set from the input, ~30 updates at varying `dt` (0 and huge
//! included), `evaluate` each frame. Also checks that every definition that
//! parses survives `to_ron` → `from_ron` unchanged. Loader, variable and
//! evaluation errors are expected; a panic, a hang or an absurd allocation is
//! a bug.
//!
//! The driver lives in `tromotion_core/tests/fuzz_regressions/state_machine_ron.rs`
//! so that `tromotion_core/tests/fuzz_regressions.rs` replays saved inputs
//! exactly as the fuzzer ran them.
#![no_main]

use libfuzzer_sys::fuzz_target;
use std::sync::OnceLock;
use tromotion_core::gltf::{import_slice, ImportOptions};
use tromotion_core::{Clip, GlamBackend, Skeleton};

#[path = "../../tromotion_core/tests/fuzz_regressions/state_machine_ron.rs"]
mod driver;

/// The demo character's skeleton and clips, imported once.
struct Demo {
    skeleton: Skeleton,
    clips: Vec<Clip>,
}

fn demo() -> &'static Demo {
    static DEMO: OnceLock<Demo> = OnceLock::new();
    DEMO.get_or_init(|| {
        let bytes = include_bytes!("../../assets/demo/character.glb");
        let import = import_slice::<GlamBackend>(bytes, None, &ImportOptions::default()).expect("demo character imports");
        let skeleton = import.skeletons[0].skeleton.clone();
        let clips = import.clips.iter().filter(|c| c.skeleton == 0).map(|c| c.clip.clone()).collect();
        Demo { skeleton, clips }
    })
}

fuzz_target!(|data: &[u8]| {
    let demo = demo();
    let _ = driver::run(data, &demo.skeleton, &demo.clips);
});

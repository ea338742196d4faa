//! Fuzzes the BVH reader (`bvh::import_bvh_slice`), then samples every file
//! it accepts. Reader errors are expected; a panic, a hang or an absurd
//! allocation is a bug. (Seed with `../shared/assets/mocap/*.bvh`.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use tromotion_core::bvh::{import_bvh_slice, BvhOptions};
use tromotion_core::{GlamBackend, LoopMode, SamplingContext, SamplingJob};

fuzz_target!(|data: &[u8]| {
    let options = BvhOptions { max_joints: 1024, max_file_bytes: 1 << 20, ..Default::default() };
    let Ok(import) = import_bvh_slice::<GlamBackend>(data, "fuzz.bvh", &options) else { return };
    let skeleton = &import.skeleton;
    let mut pose = skeleton.rest_pose().to_vec();
    let mut context = SamplingContext::for_clip(&import.clip);
    for t in [0.0, 0.5, 1e6, -3.0] {
        let _ = SamplingJob { skeleton, clip: &import.clip, time_seconds: t, loop_mode: LoopMode::PingPong, context: &mut context, output: &mut pose }.run();
    }
});

//! Fuzzes the compressed clip reader (`CompressedClip::from_bytes`), then
//! samples every clip it accepts. Reader errors are expected; a panic, a
//! hang or an absurd allocation is a bug. (Seed with files written by
//! `tromotion compress --out DIR`.)
#![no_main]

use libfuzzer_sys::fuzz_target;
use tromotion_core::{CompressedClip, CompressedSamplingJob, GlamBackend, JointTransform, LoopMode, RawSkeleton};

fuzz_target!(|data: &[u8]| {
    let Ok(clip) = CompressedClip::from_bytes(data) else { return };
    let mut raw = RawSkeleton::<GlamBackend>::new();
    let mut parent = None;
    for i in 0..clip.joint_count().min(1024) {
        parent = Some(raw.add_joint(format!("j{i}"), parent.filter(|_| i % 7 != 0), JointTransform::identity()));
    }
    let Ok(skeleton) = raw.build() else { return };
    let mut pose = skeleton.rest_pose().to_vec();
    for t in [0.0, 0.5, 1e6, -3.0] {
        let _ = CompressedSamplingJob { skeleton: &skeleton, clip: &clip, time_seconds: t, loop_mode: LoopMode::PingPong, output: &mut pose }.run();
    }
});

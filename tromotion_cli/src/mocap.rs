//! `tromotion info|sample` on BVH motion capture: the hierarchy with its
//! channels, and world matrices per sampled time as JSON.

use crate::times::{SampleLoop, TimeToken};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::fmt::Write;
use tromotion_core::bvh::{BvhChannel, BvhImport};
use tromotion_core::glam::Mat4;
use tromotion_core::{LocalToModelJob, LoopMode, SamplingContext, SamplingJob};

/// True when `path` names a BVH file (by extension, any case).
pub fn is_bvh(path: &str) -> bool {
    std::path::Path::new(path).extension().is_some_and(|e| e.eq_ignore_ascii_case("bvh"))
}

fn channel_name(c: &BvhChannel) -> String {
    let (axis, kind) = match *c {
        BvhChannel::Position(a) => (a, "position"),
        BvhChannel::Rotation(a) => (a, "rotation"),
    };
    format!("{}{kind}", ["X", "Y", "Z"][axis as usize & 3])
}

/// The hierarchy (joints, rest offsets, channels) and the clip.
pub fn info_text(file: &str, bvh: &BvhImport) -> String {
    let skeleton = &bvh.skeleton;
    let mut s = String::new();
    let channels: usize = bvh.channels.iter().map(Vec::len).sum();
    let _ = writeln!(s, "{file}: BVH, {} joints, {channels} channels, {} frames at {:.6} s ({:.2} Hz)", skeleton.joint_count(), bvh.frame_count, bvh.frame_time_seconds, 1.0 / bvh.frame_time_seconds);
    for j in 0..skeleton.joint_count() {
        let mut depth = 0;
        let mut p = skeleton.parent(j);
        while let Some(q) = p {
            depth += 1;
            p = skeleton.parent(q);
        }
        let o = skeleton.rest_pose()[j].translation;
        let list: Vec<String> = bvh.channels[j].iter().map(channel_name).collect();
        let _ = writeln!(s, "  {:>3} {}{}  offset ({:.4}, {:.4}, {:.4})  {}", j, "  ".repeat(depth), skeleton.joint_names()[j], o.x, o.y, o.z, if list.is_empty() { "no channels".to_owned() } else { list.join(" ") });
    }
    let c = &bvh.clip;
    let _ = writeln!(s, "\nclip '{}': {:.4} s, {} tracks, LINEAR, {} bytes", c.name(), c.duration_seconds(), c.track_count(), c.memory_bytes());
    s
}

fn mat(m: &Mat4) -> Value {
    Value::Array(m.to_cols_array().iter().map(|&x| json!((x as f64 * 1e7).round() / 1e7)).collect())
}

/// Samples the clip at `times` (seconds, `mid`, `end`, …): per time, every
/// joint's world matrix (column-major), as `tromotion-bvh-sample/1` JSON.
pub fn sample_report(file: &str, bytes: &[u8], bvh: &BvhImport, times: &[TimeToken], loop_mode: SampleLoop) -> Result<Value, String> {
    let skeleton = &bvh.skeleton;
    let clip = &bvh.clip;
    let duration = clip.duration_seconds() as f64;
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    let mut context = SamplingContext::for_clip(clip);
    let mut samples = Vec::new();
    for token in times {
        let t = loop_mode.clip_time(token.seconds(duration), duration);
        SamplingJob { skeleton, clip, time_seconds: t as f32, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }.run().map_err(|e| e.to_string())?;
        LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().map_err(|e| e.to_string())?;
        samples.push(json!({ "time": token.seconds(duration), "clip_time": t, "world_matrices": model.iter().map(mat).collect::<Vec<_>>() }));
    }
    Ok(json!({
        "format": "tromotion-bvh-sample/1",
        "file": file,
        "sha256": format!("{:x}", Sha256::digest(bytes)),
        "joints": (0..skeleton.joint_count()).map(|j| json!({ "name": skeleton.joint_names()[j], "parent": skeleton.parent(j), "channels": bvh.channels[j].iter().map(channel_name).collect::<Vec<_>>() })).collect::<Vec<_>>(),
        "clip": { "name": clip.name(), "duration": duration, "frame_time": bvh.frame_time_seconds, "frames": bvh.frame_count, "loop": loop_mode.name() },
        "samples": samples,
    }))
}

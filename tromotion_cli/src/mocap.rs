//! `tromotion info|sample` on motion capture and animation files (BVH, FBX):
//! the hierarchy (with BVH channels), the clips, and world matrices per
//! sampled time as JSON.

use crate::times::{SampleLoop, TimeToken};
use serde_json::{json, Value};
use sha2::{Digest, Sha256};
use std::fmt::Write;
use tromotion_core::bvh::{BvhChannel, BvhImport};
use tromotion_core::glam::Mat4;
use tromotion_core::{Clip, LocalToModelJob, LoopMode, SamplingContext, SamplingJob, Skeleton};

/// True when `path` names a BVH file (by extension, any case).
pub fn is_bvh(path: &str) -> bool {
    has_extension(path, "bvh")
}

/// True when `path` names an FBX file (by extension, any case).
pub fn is_fbx(path: &str) -> bool {
    has_extension(path, "fbx")
}

fn has_extension(path: &str, ext: &str) -> bool {
    std::path::Path::new(path).extension().is_some_and(|e| e.eq_ignore_ascii_case(ext))
}

/// A motion file as the reports see it.
pub struct MocapFile<'a> {
    /// `BVH` or `FBX`.
    pub kind: &'static str,
    /// The hierarchy.
    pub skeleton: &'a Skeleton,
    /// Its clips.
    pub clips: &'a [Clip],
    /// BVH channels per joint (`None` for FBX).
    pub channels: Option<&'a [Vec<BvhChannel>]>,
    /// Keys per second.
    pub sample_rate_hz: f64,
}

impl<'a> MocapFile<'a> {
    /// A BVH import.
    pub fn bvh(bvh: &'a BvhImport) -> Self {
        Self {
            kind: "BVH",
            skeleton: &bvh.skeleton,
            clips: std::slice::from_ref(&bvh.clip),
            channels: Some(&bvh.channels),
            sample_rate_hz: 1.0 / bvh.frame_time_seconds as f64,
        }
    }
}

fn channel_name(c: &BvhChannel) -> String {
    let (axis, kind) = match *c {
        BvhChannel::Position(a) => (a, "position"),
        BvhChannel::Rotation(a) => (a, "rotation"),
    };
    format!("{}{kind}", ["X", "Y", "Z"][axis as usize & 3])
}

/// The hierarchy (joints, rest offsets, channels) and the clips.
pub fn info_text(file: &str, motion: &MocapFile) -> String {
    let skeleton = motion.skeleton;
    let mut s = String::new();
    match motion.channels {
        Some(channels) => {
            let n: usize = channels.iter().map(Vec::len).sum();
            let frames = motion.clips.first().map_or(0, |c| (c.duration_seconds() as f64 * motion.sample_rate_hz).round() as usize + 1);
            let _ = writeln!(
                s,
                "{file}: {}, {} joints, {n} channels, {frames} frames at {:.6} s ({:.2} Hz)",
                motion.kind,
                skeleton.joint_count(),
                1.0 / motion.sample_rate_hz,
                motion.sample_rate_hz
            );
        }
        None => {
            let _ = writeln!(
                s,
                "{file}: {}, {} joints, {} clips sampled at {:.2} Hz",
                motion.kind,
                skeleton.joint_count(),
                motion.clips.len(),
                motion.sample_rate_hz
            );
        }
    }
    for j in 0..skeleton.joint_count() {
        let depth = skeleton.depth(j);
        let o = skeleton.rest_pose()[j].translation;
        let channels = match motion.channels {
            Some(c) => {
                let list: Vec<String> = c[j].iter().map(channel_name).collect();
                if list.is_empty() {
                    "  no channels".to_owned()
                } else {
                    format!("  {}", list.join(" "))
                }
            }
            None => String::new(),
        };
        let _ = writeln!(s, "  {:>3} {}{}  offset ({:.4}, {:.4}, {:.4}){channels}", j, "  ".repeat(depth), skeleton.joint_names()[j], o.x, o.y, o.z);
    }
    let _ = writeln!(s, "\nclips:");
    for c in motion.clips {
        let _ = writeln!(s, "  '{}': {:.4} s, {} tracks, LINEAR, {} bytes", c.name(), c.duration_seconds(), c.track_count(), c.memory_bytes());
    }
    s
}

fn mat(m: &Mat4) -> Value {
    Value::Array(m.to_cols_array().iter().map(|&x| json!((x as f64 * 1e7).round() / 1e7)).collect())
}

/// Samples clip `clip` (default: the first) at `times` (seconds, `mid`,
/// `end`, …): per time, every joint's world matrix (column-major), as
/// `tromotion-mocap-sample/1` JSON.
pub fn sample_report(file: &str, bytes: &[u8], motion: &MocapFile, clip: Option<&str>, times: &[TimeToken], loop_mode: SampleLoop) -> Result<Value, String> {
    let skeleton = motion.skeleton;
    let names = || motion.clips.iter().map(|c| c.name()).collect::<Vec<_>>().join(", ");
    let clip = match clip {
        Some(name) => motion.clips.iter().find(|c| c.name() == name).ok_or_else(|| format!("no clip named '{name}'; valid clips: {}", names()))?,
        None => motion.clips.first().ok_or("the file has no animation")?,
    };
    let duration = clip.duration_seconds() as f64;
    let mut pose = skeleton.rest_pose().to_vec();
    let mut model = vec![Mat4::IDENTITY; skeleton.joint_count()];
    let mut context = SamplingContext::for_clip(clip);
    let mut samples = Vec::new();
    for token in times {
        let t = loop_mode.clip_time(token.seconds(duration), duration);
        SamplingJob { skeleton, clip, time_seconds: t as f32, loop_mode: LoopMode::Once, context: &mut context, output: &mut pose }
            .run()
            .map_err(|e| e.to_string())?;
        LocalToModelJob { skeleton, input: &pose, output: &mut model }.run().map_err(|e| e.to_string())?;
        samples.push(json!({ "time": token.seconds(duration), "clip_time": t, "world_matrices": model.iter().map(mat).collect::<Vec<_>>() }));
    }
    let joint = |j: usize| match motion.channels {
        Some(c) => json!({ "name": skeleton.joint_names()[j], "parent": skeleton.parent(j), "channels": c[j].iter().map(channel_name).collect::<Vec<_>>() }),
        None => json!({ "name": skeleton.joint_names()[j], "parent": skeleton.parent(j) }),
    };
    Ok(json!({
        "format": "tromotion-mocap-sample/1",
        "kind": motion.kind,
        "file": file,
        "sha256": format!("{:x}", Sha256::digest(bytes)),
        "joints": (0..skeleton.joint_count()).map(joint).collect::<Vec<_>>(),
        "clip": { "name": clip.name(), "duration": duration, "sample_rate_hz": motion.sample_rate_hz, "loop": loop_mode.name() },
        "samples": samples,
    }))
}

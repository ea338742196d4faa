//! BVH (Biovision Hierarchy) motion capture: a skeleton and a clip from a
//! `.bvh` file, ready to play or to retarget onto a glTF character.
//!
//! # What is read
//! - `HIERARCHY`: one `ROOT` with nested `JOINT`s and `End Site`s; each joint
//!   has an `OFFSET` (its rest translation from the parent) and a `CHANNELS`
//!   list of up to six channels in any order and any subset (`Xposition`,
//!   `Yposition`, `Zposition`, `Xrotation`, `Yrotation`, `Zrotation`; case
//!   does not matter). Joint names may contain spaces.
//! - `MOTION`: `Frames: N`, `Frame Time: seconds`, then one line per frame
//!   with one value per channel, in hierarchy order.
//!
//! # Conventions (stated once)
//! - A joint's local transform in a frame is `T(offset)` followed by its
//!   channels in file order: a position channel moves along its axis as
//!   rotated by the rotation channels before it, a rotation channel turns
//!   about its axis by the value in degrees. For the usual order
//!   (`Zrotation Xrotation Yrotation`) the rotation is `Rz · Rx · Ry` (column
//!   vectors), and position channels (listed first) give the translation
//!   `offset + position`, as bvh11 and three.js compose them.
//! - The rest pose is every joint at its offset with no rotation.
//! - Units: file units times [`BvhOptions::scale`] (default 1; CMU's files
//!   are in units of 1/0.45 inch: `scale: 0.056444` gives metres).
//! - Axes are used as written (BVH files are usually Y-up, like glTF).
//! - The clip has one key per frame (LINEAR), key `k` at `k × frame time`;
//!   its duration is `(N - 1) × frame time`. Joints with rotation channels get
//!   a rotation track, joints with position channels a translation track.
//! - End sites become joints named `<parent>_end` (unless
//!   [`BvhOptions::end_sites`] is off): they carry no motion but give the
//!   last bone of each chain its length.
//!
//! # Limits and errors
//! The file is read up to [`BvhOptions::max_file_bytes`] (never past it, so a
//! device or an endless stream cannot exhaust memory); the hierarchy up to
//! [`BvhOptions::max_joints`] joints; the frames need no more memory than the
//! text that holds them. Malformed input gives a [`BvhError`] naming the file,
//! line and column, never a panic.

mod build;
mod error;
mod parse;

pub use error::BvhError;
pub use parse::BvhChannel;

use crate::math::{GlamBackend, MathBackend};
use crate::{Clip, Skeleton};
use std::path::Path;

/// How a BVH file is imported.
#[derive(Clone, Debug, PartialEq)]
pub struct BvhOptions {
    /// Multiplies every offset and position (file units to the units you
    /// want; default 1).
    pub scale: f32,
    /// Keep `End Site`s as joints named `<parent>_end` (default true).
    pub end_sites: bool,
    /// Largest file accepted, in bytes (default 256 MiB).
    pub max_file_bytes: u64,
    /// Most joints accepted, end sites included (default 4096).
    pub max_joints: usize,
    /// The clip's name (default: the file name without extension).
    pub clip_name: Option<String>,
}

impl Default for BvhOptions {
    fn default() -> Self {
        Self { scale: 1.0, end_sites: true, max_file_bytes: 256 << 20, max_joints: 4096, clip_name: None }
    }
}

/// A BVH file as a skeleton and its motion.
#[derive(Clone, Debug)]
pub struct BvhImport<M: MathBackend = GlamBackend> {
    /// The hierarchy, rest pose at the offsets.
    pub skeleton: Skeleton<M>,
    /// The motion, one LINEAR key per frame.
    pub clip: Clip<M>,
    /// Seconds between frames (`Frame Time`).
    pub frame_time_seconds: f32,
    /// Frames in the file (`Frames`).
    pub frame_count: usize,
    /// Per skeleton joint: its channels in file order.
    pub channels: Vec<Vec<BvhChannel>>,
}

/// Imports a `.bvh` file (see the [module docs](self)).
pub fn import_bvh_file<M: MathBackend>(path: impl AsRef<Path>, options: &BvhOptions) -> Result<BvhImport<M>, BvhError> {
    let path = path.as_ref();
    use crate::bounded_read::{read_bounded, BoundedReadError};
    let bytes = read_bounded(path, options.max_file_bytes).map_err(|e| match e {
        BoundedReadError::Io(source) => BvhError::Io { path: path.to_owned(), source },
        BoundedReadError::TooLarge { read } => BvhError::TooLarge { path: path.to_owned(), size: read, limit: options.max_file_bytes },
    })?;
    import_bvh_slice(&bytes, &path.display().to_string(), options)
}

/// Imports BVH text held in memory; `file` names it in errors.
pub fn import_bvh_slice<M: MathBackend>(bytes: &[u8], file: &str, options: &BvhOptions) -> Result<BvhImport<M>, BvhError> {
    if bytes.len() as u64 > options.max_file_bytes {
        return Err(BvhError::TooLarge { path: file.into(), size: bytes.len() as u64, limit: options.max_file_bytes });
    }
    let text = std::str::from_utf8(bytes).map_err(|e| BvhError::NotText { file: file.to_owned(), byte: e.valid_up_to() })?;
    if !(options.scale.is_finite() && options.scale > 0.0) {
        return Err(BvhError::OutOfRange {
            file: file.to_owned(),
            line: 0,
            column: 0,
            what: "BvhOptions::scale",
            value: options.scale.to_string(),
            rule: "finite and > 0",
        });
    }
    let doc = parse::parse(text, file, options.max_joints)?;
    let (skeleton, clip, file_joints) = build::build::<M>(&doc, file, options)?;
    let channels = file_joints.iter().map(|&i| doc.joints[i].channels.clone()).collect();
    Ok(BvhImport { skeleton, clip, frame_time_seconds: doc.frame_time_seconds as f32, frame_count: doc.frame_count, channels })
}

#[cfg(test)]
mod tests;

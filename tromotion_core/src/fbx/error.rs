//! Why an FBX file could not be imported.

use crate::{ClipError, SkeletonError};
use std::path::PathBuf;

/// Why an FBX file could not be imported.
#[derive(Debug, thiserror::Error)]
pub enum FbxError {
    /// The file could not be read.
    #[error("cannot read '{path}': {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is larger than [`super::FbxOptions::max_file_bytes`]. Raise the
    /// limit if the file is genuine.
    #[error("'{path}' is {size} bytes, larger than the {limit}-byte limit (raise FbxOptions::max_file_bytes if the file is genuine)")]
    TooLarge {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// Its size (or the bytes read before stopping).
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// ufbx could not parse the file (truncated, corrupted, not FBX, or over
    /// the parser's memory limit).
    #[error("{file}: not a readable FBX file: {reason}")]
    Parse {
        /// The file name.
        file: String,
        /// ufbx's description.
        reason: String,
    },
    /// The file has no skeleton (no bone / limb nodes).
    #[error("{file}: no skeleton: the file has no bone (LimbNode) nodes; export the armature with the animation")]
    NoSkeleton {
        /// The file name.
        file: String,
    },
    /// An animation stack is too long to resample.
    #[error(
        "{file}: animation '{clip}' would need {frames} frames at {fps} fps, more than FbxOptions::max_frames ({limit}); lower the rate or raise the limit"
    )]
    TooManyFrames {
        /// The file name.
        file: String,
        /// The stack's name.
        clip: String,
        /// Frames needed.
        frames: u64,
        /// The sampling rate.
        fps: f64,
        /// The limit.
        limit: usize,
    },
    /// A node's transform evaluates to NaN or infinity.
    #[error("{file}: node '{node}' has a non-finite transform at {time_seconds} s in '{clip}'")]
    NonFinite {
        /// The file name.
        file: String,
        /// The node.
        node: String,
        /// The animation (`rest pose` for the rest transform).
        clip: String,
        /// When.
        time_seconds: f64,
    },
    /// The node tree is not a valid skeleton (e.g. too many joints).
    #[error("{file}: {source}")]
    Skeleton {
        /// The file name.
        file: String,
        /// Why.
        source: SkeletonError,
    },
    /// An animation is not a valid clip.
    #[error("{file}: {source}")]
    Clip {
        /// The file name.
        file: String,
        /// Why.
        source: ClipError,
    },
}

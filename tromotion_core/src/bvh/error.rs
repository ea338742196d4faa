//! Why a BVH file could not be imported.

use crate::{ClipError, SkeletonError};
use std::path::PathBuf;

/// Why a BVH file could not be imported. Errors in the text name the file and
/// the 1-based line and column of the offending token.
#[derive(Debug, thiserror::Error)]
pub enum BvhError {
    /// The file could not be read.
    #[error("cannot read '{path}': {source}")]
    Io {
        /// The file.
        path: PathBuf,
        /// The OS error.
        source: std::io::Error,
    },
    /// The file is larger than [`super::BvhOptions::max_file_bytes`]. Raise the
    /// limit if the file is genuine.
    #[error("'{path}' is {size} bytes, larger than the {limit}-byte limit (raise BvhOptions::max_file_bytes if the file is genuine)")]
    TooLarge {
        /// The file (or `<memory>`).
        path: PathBuf,
        /// Its size.
        size: u64,
        /// The limit.
        limit: u64,
    },
    /// The file is not UTF-8 (BVH is ASCII text). Re-export it as text.
    #[error("'{file}' is not text: invalid UTF-8 at byte {byte}")]
    NotText {
        /// The file name.
        file: String,
        /// Offset of the first invalid byte.
        byte: usize,
    },
    /// A token is not what the BVH grammar allows here.
    #[error("{file}:{line}:{column}: expected {expected}, found {found}")]
    Syntax {
        /// The file name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the grammar allows here.
        expected: String,
        /// What the file has (`end of file` at the end).
        found: String,
    },
    /// A `CHANNELS` entry names a channel this reader does not know.
    #[error("{file}:{line}:{column}: unknown channel '{name}' (valid: Xposition, Yposition, Zposition, Xrotation, Yrotation, Zrotation)")]
    UnknownChannel {
        /// The file name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The channel as written.
        name: String,
    },
    /// A number is NaN or infinite, or a count or frame time is out of range.
    #[error("{file}:{line}:{column}: {what} {value} is out of range ({rule})")]
    OutOfRange {
        /// The file name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// Which value (`frame time`, `offset`, `channel value`, …).
        what: &'static str,
        /// The value as written.
        value: String,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// Two joints have the same name. Rename one in the file.
    #[error("{file}:{line}: joint '{name}' is defined twice; joint names must be unique")]
    DuplicateJoint {
        /// The file name.
        file: String,
        /// 1-based line of the second definition.
        line: usize,
        /// The name.
        name: String,
    },
    /// A motion line does not hold one value per channel.
    #[error("{file}:{line}: frame {frame} has {found} values, but the hierarchy declares {expected} channels")]
    FrameLength {
        /// The file name.
        file: String,
        /// 1-based line.
        line: usize,
        /// 0-based frame.
        frame: usize,
        /// Values on the line.
        found: usize,
        /// Channels in the hierarchy.
        expected: usize,
    },
    /// The motion section ends before the declared frame count.
    #[error("{file}: 'Frames: {declared}' but the file holds {found} frames (truncated file?)")]
    MissingFrames {
        /// The file name.
        file: String,
        /// The declared count.
        declared: usize,
        /// Frames present.
        found: usize,
    },
    /// The hierarchy is not a valid skeleton (e.g. too many joints).
    #[error("{file}: {source}")]
    Skeleton {
        /// The file name.
        file: String,
        /// Why.
        source: SkeletonError,
    },
    /// The motion is not a valid clip.
    #[error("{file}: {source}")]
    Clip {
        /// The file name.
        file: String,
        /// Why.
        source: ClipError,
    },
}

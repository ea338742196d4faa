//! Reading RON files (state machines, IK rigs, retarget maps): one size
//! limit, one set of extensions (`Some` may be omitted), errors with
//! `file:line:column`.

use serde::de::DeserializeOwned;

/// Largest RON file accepted (1 MiB): a hand-written machine is a few KiB.
pub const MAX_RON_BYTES: usize = 1 << 20;

/// A RON file that could not be read (state machine, IK rig, retarget map).
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum RonError {
    /// Not valid RON, or not the schema (unknown field, wrong type, …).
    #[error("{file}:{line}:{column}: {message}")]
    Syntax {
        /// The file (or `<memory>`).
        file: String,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// What the parser expected.
        message: String,
    },
    /// The file exceeds [`MAX_RON_BYTES`].
    #[error("{file}: {size} bytes is larger than the {MAX_RON_BYTES}-byte limit for RON files (state machines, IK rigs, retarget maps)")]
    TooLarge {
        /// The file.
        file: String,
        /// Its size.
        size: usize,
    },
}

/// The options every TroMotion RON file is read and written with: `Some(…)`
/// may be left out around optional values.
pub fn options() -> ron::Options {
    ron::Options::default().with_default_extension(ron::extensions::Extensions::IMPLICIT_SOME)
}

/// Parses `text` (at most [`MAX_RON_BYTES`]); `file` names the source in errors.
pub fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, RonError> {
    if text.len() > MAX_RON_BYTES {
        return Err(RonError::TooLarge { file: file.into(), size: text.len() });
    }
    options().from_str(text).map_err(|e| RonError::Syntax { file: file.into(), line: e.span.start.line, column: e.span.start.col, message: e.code.to_string() })
}

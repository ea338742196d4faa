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
    /// The file could not be read (missing, a directory, no permission…).
    #[error("cannot read '{file}': {message}")]
    Io {
        /// The file.
        file: String,
        /// The system's reason.
        message: String,
    },
    /// The file holds bytes that are not UTF-8 (RON files are UTF-8 text;
    /// re-save it as UTF-8).
    #[error("{file}:{line}:{column}: not UTF-8 text (byte 0x{byte:02x}); RON files are UTF-8: re-save the file as UTF-8")]
    NotUtf8 {
        /// The file.
        file: String,
        /// 1-based line of the first bad byte.
        line: usize,
        /// 1-based column (in characters) of the first bad byte.
        column: usize,
        /// The bad byte.
        byte: u8,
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

/// Reads the RON file at `path` as text: a file over [`MAX_RON_BYTES`] is
/// refused before it is read (and at most one byte more than the limit is
/// ever read, so a growing file or a device cannot exhaust memory), and
/// non-UTF-8 bytes are reported with their position ([`text_from_bytes`]).
pub fn read_text(path: impl AsRef<std::path::Path>) -> Result<String, RonError> {
    use std::io::Read;
    let path = path.as_ref();
    let file = path.display().to_string();
    let io = |e: std::io::Error| RonError::Io { file: file.clone(), message: e.to_string() };
    let handle = std::fs::File::open(path).map_err(io)?;
    let meta = handle.metadata().map_err(io)?;
    if meta.is_dir() {
        return Err(RonError::Io { file, message: "is a directory".into() });
    }
    if meta.len() > MAX_RON_BYTES as u64 {
        return Err(RonError::TooLarge { file, size: usize::try_from(meta.len()).unwrap_or(usize::MAX) });
    }
    let mut bytes = Vec::new();
    handle.take(MAX_RON_BYTES as u64 + 1).read_to_end(&mut bytes).map_err(io)?;
    text_from_bytes(bytes, &file)
}

/// Turns a RON file's bytes into text: over [`MAX_RON_BYTES`] is
/// [`RonError::TooLarge`], bytes that are not UTF-8 are
/// [`RonError::NotUtf8`] with the line and column of the first one. (A
/// UTF-8 byte-order mark is kept here and skipped by [`parse`].)
pub fn text_from_bytes(bytes: Vec<u8>, file: &str) -> Result<String, RonError> {
    if bytes.len() > MAX_RON_BYTES {
        return Err(RonError::TooLarge { file: file.into(), size: bytes.len() });
    }
    String::from_utf8(bytes).map_err(|e| {
        let at = e.utf8_error().valid_up_to();
        let bytes = e.as_bytes();
        let good = core::str::from_utf8(&bytes[..at]).unwrap_or_default();
        let line = good.matches('\n').count() + 1;
        let column = good.rsplit('\n').next().map_or(0, |l| l.chars().count()) + 1;
        RonError::NotUtf8 { file: file.into(), line, column, byte: bytes[at] }
    })
}

/// Parses `text` (at most [`MAX_RON_BYTES`]; a leading UTF-8 byte-order
/// mark, which some Windows editors write, is skipped); `file` names the
/// source in errors.
pub fn parse<T: DeserializeOwned>(text: &str, file: &str) -> Result<T, RonError> {
    if text.len() > MAX_RON_BYTES {
        return Err(RonError::TooLarge { file: file.into(), size: text.len() });
    }
    let text = text.strip_prefix('\u{feff}').unwrap_or(text);
    options().from_str(text).map_err(|e| RonError::Syntax { file: file.into(), line: e.span.start.line, column: e.span.start.col, message: e.code.to_string() })
}

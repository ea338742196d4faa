//! Reading a whole file, never past a limit: a device, a FIFO or a file that
//! grows while it is read cannot exhaust memory (their reported size is not
//! trusted).

use std::io::Read;
use std::path::Path;

/// Why [`read_bounded`] returned no bytes.
#[derive(Debug, thiserror::Error)]
pub enum BoundedReadError {
    /// The OS error opening or reading the file.
    #[error("{0}")]
    Io(std::io::Error),
    /// The file holds more than the limit: `read` bytes were read (the limit + 1) before stopping.
    #[error("more than the limit: stopped after {read} bytes")]
    TooLarge {
        /// Bytes read before stopping.
        read: u64,
    },
}

/// The whole file at `path`, if it holds at most `limit` bytes. Reads at
/// most `limit + 1` bytes whatever the file claims to be.
pub fn read_bounded(path: &Path, limit: u64) -> Result<Vec<u8>, BoundedReadError> {
    let file = std::fs::File::open(path).map_err(BoundedReadError::Io)?;
    // A regular file's size sizes the buffer; anything else grows as read.
    let hint = file.metadata().ok().filter(|m| m.is_file()).map_or(0, |m| m.len().min(limit));
    let mut bytes = Vec::with_capacity(hint as usize);
    file.take(limit.saturating_add(1)).read_to_end(&mut bytes).map_err(BoundedReadError::Io)?;
    if bytes.len() as u64 > limit {
        return Err(BoundedReadError::TooLarge { read: bytes.len() as u64 });
    }
    Ok(bytes)
}

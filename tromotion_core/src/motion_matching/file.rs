//! The motion database file: versioned, checksummed, read without trust.
//!
//! Layout (little-endian): the 8-byte magic `TRODBMM\0`, the format version
//! (`u32`), the payload length (`u64`) and its FNV-1a 64-bit checksum
//! (`u64`), then the payload: feature count, sample rate, the clip table
//! (name, tags, first frame, frame count, excluded end), the mean and
//! scale per feature, the frame count and the features, then (version 2)
//! the trajectory samples (count, frames ahead), the foot and hips joint
//! names, the root's facing offset per frame (count, values), and the
//! frames marked unusable (count of 64-bit words, one bit per frame). Every length is
//! checked against the bytes left before anything is allocated; the boxes
//! of the search are rebuilt on reading.

use super::{DatabaseClip, MotionDatabase};

const MAGIC: [u8; 8] = *b"TRODBMM\0";
/// The format version this build writes and reads.
pub const DATABASE_FORMAT_VERSION: u32 = 2;
const HEADER_BYTES: usize = 8 + 4 + 8 + 8;

/// The largest database file [`MotionDatabase::from_file`] reads (256 MiB:
/// about two million frames of the default 27 features).
pub const MAX_DATABASE_FILE_BYTES: u64 = 256 << 20;

/// Why a motion database file could not be read.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum DatabaseFileError {
    /// Not a database file.
    #[error("not a TroMotion motion database (the file must start with \"TRODBMM\\0\"); build one with `tromotion mm-build`")]
    BadMagic,
    /// Another format version.
    #[error("motion database format version {found} is not supported (this build reads version {supported}); rebuild the database")]
    UnsupportedVersion {
        /// The file's version.
        found: u32,
        /// This build's.
        supported: u32,
    },
    /// The file ends early, or a length points past its end.
    #[error("motion database is truncated: {needed} bytes needed at offset {offset}, {available} available")]
    Truncated {
        /// Where.
        offset: usize,
        /// Bytes needed.
        needed: usize,
        /// Bytes there.
        available: usize,
    },
    /// The checksum does not match (a corrupted file).
    #[error("motion database checksum mismatch: the file is corrupted")]
    Checksum,
    /// The file could not be opened or read.
    #[error("cannot read the motion database '{path}': {message}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        message: String,
    },
    /// A database named by a state machine is not a relative path inside
    /// the machine's folder (absolute, or climbing out with `..`).
    #[error("motion database '{name}' must be a relative path inside the state machine's folder (no absolute path, no '..')")]
    EscapesFolder {
        /// The name as written.
        name: String,
    },
    /// The file is larger than [`MAX_DATABASE_FILE_BYTES`].
    #[error("the motion database '{path}' is larger than {limit} bytes; build a smaller one or split it")]
    TooLarge {
        /// The file.
        path: String,
        /// The limit.
        limit: u64,
    },
    /// A value breaks a rule (non-finite feature, clip past the frames, …).
    #[error("motion database is inconsistent: {0}")]
    Invalid(String),
}

fn fnv(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8], DatabaseFileError> {
        let end = self.at.checked_add(n).filter(|&e| e <= self.bytes.len()).ok_or(DatabaseFileError::Truncated {
            offset: self.at,
            needed: n,
            available: self.bytes.len() - self.at,
        })?;
        let out = &self.bytes[self.at..end];
        self.at = end;
        Ok(out)
    }
    fn u32(&mut self) -> Result<u32, DatabaseFileError> {
        let b = self.take(4)?;
        Ok(u32::from_le_bytes([b[0], b[1], b[2], b[3]]))
    }
    fn f32(&mut self) -> Result<f32, DatabaseFileError> {
        Ok(f32::from_bits(self.u32()?))
    }
    fn string(&mut self) -> Result<String, DatabaseFileError> {
        let n = self.u32()? as usize;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| DatabaseFileError::Invalid("a name is not UTF-8".into()))
    }
    /// `count` values of `size` bytes must fit in what is left.
    fn check(&self, count: usize, size: usize) -> Result<(), DatabaseFileError> {
        let needed = count.checked_mul(size).unwrap_or(usize::MAX);
        if needed > self.bytes.len() - self.at {
            return Err(DatabaseFileError::Truncated { offset: self.at, needed, available: self.bytes.len() - self.at });
        }
        Ok(())
    }
    fn f32s(&mut self, count: usize) -> Result<Vec<f32>, DatabaseFileError> {
        self.check(count, 4)?;
        (0..count).map(|_| self.f32()).collect()
    }
}

impl MotionDatabase {
    /// The database as a file (little-endian): the magic `TRODBMM\0`, the
    /// format version ([`DATABASE_FORMAT_VERSION`]), the payload length and
    /// its FNV-1a 64-bit checksum, then the feature count, sample rate, clip
    /// table, per-feature mean and scale, the features, the trajectory
    /// samples and the joint names.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut p = Vec::with_capacity(self.features.len() * 4 + 256);
        let u32 = |p: &mut Vec<u8>, v: u32| p.extend_from_slice(&v.to_le_bytes());
        let string = |p: &mut Vec<u8>, s: &str| {
            p.extend_from_slice(&(s.len() as u32).to_le_bytes());
            p.extend_from_slice(s.as_bytes());
        };
        u32(&mut p, self.dims as u32);
        p.extend_from_slice(&self.sample_rate_hz.to_le_bytes());
        u32(&mut p, self.clips.len() as u32);
        for c in &self.clips {
            string(&mut p, &c.name);
            u32(&mut p, c.tags.len() as u32);
            for t in &c.tags {
                string(&mut p, t);
            }
            for v in [c.first_frame, c.frame_count, c.excluded_end] {
                u32(&mut p, v);
            }
        }
        for v in self.mean.iter().chain(&self.scale) {
            p.extend_from_slice(&v.to_le_bytes());
        }
        u32(&mut p, self.frame_count() as u32);
        for v in &self.features {
            p.extend_from_slice(&v.to_le_bytes());
        }
        u32(&mut p, self.trajectory_frames.len() as u32);
        for &f in &self.trajectory_frames {
            u32(&mut p, f);
        }
        for j in &self.joints {
            string(&mut p, j);
        }
        u32(&mut p, self.root_yaw_offsets.len() as u32);
        for v in &self.root_yaw_offsets {
            p.extend_from_slice(&v.to_le_bytes());
        }
        u32(&mut p, self.excluded.len() as u32);
        for w in &self.excluded {
            p.extend_from_slice(&w.to_le_bytes());
        }
        let mut out = Vec::with_capacity(HEADER_BYTES + p.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&DATABASE_FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(p.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv(&p).to_le_bytes());
        out.extend_from_slice(&p);
        out
    }

    /// Reads a database file (at most [`MAX_DATABASE_FILE_BYTES`]).
    pub fn from_file(path: impl AsRef<std::path::Path>) -> Result<Self, DatabaseFileError> {
        use crate::bounded_read::{read_bounded, BoundedReadError};
        let path = path.as_ref();
        let bytes = read_bounded(path, MAX_DATABASE_FILE_BYTES).map_err(|e| match e {
            BoundedReadError::Io(e) => DatabaseFileError::Io { path: path.display().to_string(), message: e.to_string() },
            BoundedReadError::TooLarge { .. } => DatabaseFileError::TooLarge { path: path.display().to_string(), limit: MAX_DATABASE_FILE_BYTES },
        })?;
        Self::from_bytes(&bytes)
    }

    /// The file a state machine at `machine_file` means by database `name`:
    /// `name` relative to the machine's folder, which it may not leave.
    pub fn path_for_machine(machine_file: &std::path::Path, name: &str) -> Result<std::path::PathBuf, DatabaseFileError> {
        use std::path::Component;
        let relative = std::path::Path::new(name);
        let inside = !name.is_empty() && relative.components().all(|c| matches!(c, Component::Normal(_) | Component::CurDir));
        if !inside {
            return Err(DatabaseFileError::EscapesFolder { name: name.to_owned() });
        }
        Ok(machine_file.parent().unwrap_or(std::path::Path::new("")).join(relative))
    }

    /// Reads a database written by [`MotionDatabase::to_bytes`]; a truncated,
    /// corrupted or inconsistent file is a [`DatabaseFileError`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self, DatabaseFileError> {
        if bytes.len() < 8 || bytes[..8] != MAGIC {
            return Err(DatabaseFileError::BadMagic);
        }
        let mut r = Reader { bytes, at: 8 };
        let version = r.u32()?;
        if version != DATABASE_FORMAT_VERSION {
            return Err(DatabaseFileError::UnsupportedVersion { found: version, supported: DATABASE_FORMAT_VERSION });
        }
        let len_bytes = r.take(8)?;
        let len = u64::from_le_bytes(len_bytes.try_into().map_err(|_| DatabaseFileError::Checksum)?);
        let sum_bytes = r.take(8)?;
        let sum = u64::from_le_bytes(sum_bytes.try_into().map_err(|_| DatabaseFileError::Checksum)?);
        let payload = &bytes[HEADER_BYTES..];
        if payload.len() as u64 != len {
            return Err(DatabaseFileError::Truncated { offset: HEADER_BYTES, needed: usize::try_from(len).unwrap_or(usize::MAX), available: payload.len() });
        }
        if fnv(payload) != sum {
            return Err(DatabaseFileError::Checksum);
        }
        let mut r = Reader { bytes: payload, at: 0 };
        let dims = r.u32()? as usize;
        if dims == 0 || dims > 4096 {
            return Err(DatabaseFileError::Invalid(format!("{dims} features per frame")));
        }
        let rate = r.f32()?;
        if !(rate.is_finite() && rate > 0.0) {
            return Err(DatabaseFileError::Invalid(format!("sample rate {rate}")));
        }
        let clip_count = r.u32()? as usize;
        r.check(clip_count, 20)?;
        let mut clips = Vec::with_capacity(clip_count);
        for _ in 0..clip_count {
            let name = r.string()?;
            let tag_count = r.u32()? as usize;
            r.check(tag_count, 4)?;
            let tags = (0..tag_count).map(|_| r.string()).collect::<Result<Vec<_>, _>>()?;
            let (first_frame, frame_count, excluded_end) = (r.u32()?, r.u32()?, r.u32()?);
            clips.push(DatabaseClip { name, tags, first_frame, frame_count, excluded_end });
        }
        let mean = r.f32s(dims)?;
        let scale = r.f32s(dims)?;
        let frames = r.u32()? as usize;
        let features = r.f32s(frames.checked_mul(dims).ok_or_else(|| DatabaseFileError::Invalid("frame count overflows".into()))?)?;
        let trajectory_count = r.u32()? as usize;
        if trajectory_count > 8 {
            return Err(DatabaseFileError::Invalid(format!("{trajectory_count} trajectory samples (at most 8)")));
        }
        let trajectory = (0..trajectory_count).map(|_| r.u32()).collect::<Result<Vec<_>, _>>()?;
        let joints = [r.string()?, r.string()?, r.string()?];
        let offset_count = r.u32()? as usize;
        if offset_count != 0 && offset_count != frames {
            return Err(DatabaseFileError::Invalid(format!("{offset_count} root facing offsets for {frames} frames")));
        }
        let offsets = r.f32s(offset_count)?;
        let word_count = r.u32()? as usize;
        if word_count != 0 && word_count != frames.div_ceil(64) {
            return Err(DatabaseFileError::Invalid(format!("{word_count} excluded-frame words for {frames} frames")));
        }
        r.check(word_count, 8)?;
        let excluded = (0..word_count).map(|_| r.take(8).map(|b| u64::from_le_bytes([b[0], b[1], b[2], b[3], b[4], b[5], b[6], b[7]]))).collect::<Result<Vec<_>, _>>()?;
        if offsets.iter().any(|v| !v.is_finite()) {
            return Err(DatabaseFileError::Invalid("a root facing offset is not finite".into()));
        }
        if r.at != payload.len() {
            return Err(DatabaseFileError::Invalid(format!("{} bytes after the features", payload.len() - r.at)));
        }
        if features.iter().chain(&mean).chain(&scale).any(|v| !v.is_finite()) {
            return Err(DatabaseFileError::Invalid("a feature, mean or scale is not finite".into()));
        }
        let mut next = 0u64;
        for c in &clips {
            if c.first_frame as u64 != next || c.excluded_end > c.frame_count {
                return Err(DatabaseFileError::Invalid(format!("clip '{}' does not follow the previous one or excludes more frames than it has", c.name)));
            }
            next += c.frame_count as u64;
        }
        if next != frames as u64 {
            return Err(DatabaseFileError::Invalid(format!("the clips hold {next} frames, the file {frames}")));
        }
        let mut db = Self::from_parts(dims, rate, clips, features, mean, scale).with_trajectory(trajectory, joints);
        db.root_yaw_offsets = offsets;
        db.excluded = excluded;
        if !db.trajectory_frames.is_empty() && !db.has_trajectory() {
            return Err(DatabaseFileError::Invalid(format!("{dims} features do not fit {trajectory_count} trajectory samples")));
        }
        Ok(db)
    }
}

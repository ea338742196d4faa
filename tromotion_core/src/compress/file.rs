//! The compressed clip file: versioned, checksummed, and read without trust.
//!
//! Layout (little-endian): the 8-byte magic `TROCLIP\0`, the format version
//! (`u32`), the payload length (`u64`) and its FNV-1a 64-bit checksum
//! (`u64`), then the payload: the clip's fields in declaration order, every
//! list prefixed by its `u32` length, every string by its byte length.
//! The reader checks the magic, version, length and checksum first, every
//! list length against the bytes left before allocating, and finally every
//! rule the sampler relies on; a truncated or corrupted file is a
//! [`CompressedClipFileError`], never a panic or an out-of-bounds read.

use super::lanes::lay_out;
use super::spline::{SplineTrack, Splines};
use super::{AnimatedTrack, CompressedClip, ConstantTrack, Segment, SegmentTrack};
use crate::clip::{extras, ClipEvent, FloatCurve, Interpolation, RawFloatCurve, TrackProperty};
use crate::loop_mode::LoopMode;
use std::path::Path;

const MAGIC: [u8; 8] = *b"TROCLIP\0";
/// The format version this build writes. It also reads version 1 (written
/// before frames could sit at the source's key times: uniform frames only)
/// and version 2 (before a rotation track could drop a component other
/// than `w`: every track then drops `w`) and version 4 (before cubic-spline
/// tracks could be kept as Hermite keys: no spline table). Version numbers
/// differ from every version still read in at least two bits (1, 2, 4, 7),
/// so a single flipped bit in the version field is never read as another
/// version.
pub const FORMAT_VERSION: u32 = 7;
/// Every version [`CompressedClip::from_bytes`] reads.
const READ_VERSIONS: [u32; 4] = [1, 2, 4, FORMAT_VERSION];
const HEADER_BYTES: usize = 8 + 4 + 8 + 8;

/// The largest compressed clip file [`CompressedClip::read_file`] accepts (256 MiB).
pub const MAX_COMPRESSED_FILE_BYTES: u64 = 256 << 20;

/// Why a compressed clip file could not be read.
#[derive(Debug, thiserror::Error)]
pub enum CompressedClipFileError {
    /// The file could not be opened or read.
    #[error("cannot read compressed clip '{path}': {source}")]
    Io {
        /// The file.
        path: String,
        /// The system error.
        source: std::io::Error,
    },
    /// The file is larger than [`MAX_COMPRESSED_FILE_BYTES`].
    #[error("compressed clip '{path}' has {bytes} bytes, more than the {max} accepted; is this the right file?")]
    TooLarge {
        /// The file.
        path: String,
        /// Its size.
        bytes: u64,
        /// The limit.
        max: u64,
    },
    /// The bytes do not start with the compressed clip magic.
    #[error("not a TroMotion compressed clip (the file must start with \"TROCLIP\\0\"); write it with CompressedClip::to_bytes or `tromotion compress`")]
    BadMagic,
    /// The file was written by another format version.
    #[error(
        "compressed clip format version {found} is not supported (this build reads versions 1, 2, 4 and {supported}); recompress the clip with this version"
    )]
    UnsupportedVersion {
        /// The file's version.
        found: u32,
        /// The version this build reads.
        supported: u32,
    },
    /// The file ends before its data does.
    #[error("compressed clip is truncated: {needed} bytes needed at offset {offset}, {available} available")]
    Truncated {
        /// Where the read started.
        offset: usize,
        /// Bytes the read needed.
        needed: usize,
        /// Bytes left.
        available: usize,
    },
    /// The payload does not match its checksum.
    #[error("compressed clip is corrupted: checksum {found:016x} does not match the recorded {expected:016x}")]
    Checksum {
        /// The checksum recorded in the header.
        expected: u64,
        /// The checksum of the bytes read.
        found: u64,
    },
    /// The payload is well-formed bytes but breaks a rule of compressed clips.
    #[error("compressed clip is invalid: {reason}")]
    Invalid {
        /// What is wrong.
        reason: String,
    },
}

fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, &b| (h ^ b as u64).wrapping_mul(0x0000_0100_0000_01b3))
}

struct Writer(Vec<u8>);
impl Writer {
    fn u8(&mut self, v: u8) {
        self.0.push(v);
    }
    fn u16(&mut self, v: u16) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f32(&mut self, v: f32) {
        self.u32(v.to_bits());
    }
    fn len(&mut self, n: usize) {
        self.u32(n as u32);
    }
    fn str(&mut self, s: &str) {
        self.len(s.len());
        self.0.extend_from_slice(s.as_bytes());
    }
    fn f32s(&mut self, v: &[f32]) {
        self.len(v.len());
        v.iter().for_each(|&x| self.f32(x));
    }
}

struct Reader<'a> {
    bytes: &'a [u8],
    at: usize,
}

type Result<T> = std::result::Result<T, CompressedClipFileError>;

fn invalid(reason: impl Into<String>) -> CompressedClipFileError {
    CompressedClipFileError::Invalid { reason: reason.into() }
}

impl<'a> Reader<'a> {
    fn take(&mut self, n: usize) -> Result<&'a [u8]> {
        let available = self.bytes.len() - self.at;
        if n > available {
            return Err(CompressedClipFileError::Truncated { offset: self.at, needed: n, available });
        }
        let out = &self.bytes[self.at..self.at + n];
        self.at += n;
        Ok(out)
    }
    fn array<const N: usize>(&mut self) -> Result<[u8; N]> {
        let mut a = [0u8; N];
        a.copy_from_slice(self.take(N)?);
        Ok(a)
    }
    fn u8(&mut self) -> Result<u8> {
        Ok(self.array::<1>()?[0])
    }
    fn u16(&mut self) -> Result<u16> {
        Ok(u16::from_le_bytes(self.array()?))
    }
    fn u32(&mut self) -> Result<u32> {
        Ok(u32::from_le_bytes(self.array()?))
    }
    fn u64(&mut self) -> Result<u64> {
        Ok(u64::from_le_bytes(self.array()?))
    }
    fn f32(&mut self) -> Result<f32> {
        Ok(f32::from_bits(self.u32()?))
    }
    /// A list length, checked against the bytes left (`min_item_bytes` each).
    fn len(&mut self, min_item_bytes: usize) -> Result<usize> {
        let n = self.u32()? as usize;
        let available = self.bytes.len() - self.at;
        let needed = n.saturating_mul(min_item_bytes.max(1));
        if needed > available {
            return Err(CompressedClipFileError::Truncated { offset: self.at, needed, available });
        }
        Ok(n)
    }
    fn str(&mut self) -> Result<String> {
        let n = self.len(1)?;
        String::from_utf8(self.take(n)?.to_vec()).map_err(|_| invalid("a name is not UTF-8"))
    }
    fn f32s(&mut self) -> Result<Vec<f32>> {
        let n = self.len(4)?;
        (0..n).map(|_| self.f32()).collect()
    }
    fn property(&mut self) -> Result<TrackProperty> {
        match self.u8()? {
            0 => Ok(TrackProperty::Translation),
            1 => Ok(TrackProperty::Rotation),
            2 => Ok(TrackProperty::Scale),
            p => Err(invalid(format!("track property {p} (valid: 0 translation, 1 rotation, 2 scale)"))),
        }
    }
}

fn property_code(p: TrackProperty) -> u8 {
    match p {
        TrackProperty::Translation => 0,
        TrackProperty::Rotation => 1,
        TrackProperty::Scale => 2,
    }
}

fn interpolation_code(i: Interpolation) -> u8 {
    match i {
        Interpolation::Step => 0,
        Interpolation::Linear => 1,
        Interpolation::CubicSpline => 2,
    }
}

fn loop_code(l: LoopMode) -> u8 {
    match l {
        LoopMode::Once => 0,
        LoopMode::Repeat => 1,
        LoopMode::PingPong => 2,
    }
}

impl CompressedClip {
    /// The clip as a compressed clip file (little-endian): the magic
    /// `TROCLIP\0`, the format version ([`FORMAT_VERSION`]), the payload
    /// length and its FNV-1a 64-bit checksum, then the clip's fields, every
    /// list prefixed by its length.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut w = Writer(Vec::with_capacity(self.data.len() + 256));
        w.str(&self.name);
        w.f32(self.duration_seconds);
        w.u16(self.joint_count);
        w.f32(self.sample_rate_hz);
        w.u32(self.frame_count);
        w.f32s(&self.frame_times);
        w.u8(self.additive as u8);
        w.u8(loop_code(self.loop_mode));
        w.len(self.constants.len());
        for c in &self.constants {
            w.u16(c.joint);
            w.u8(property_code(c.property));
            c.value.iter().for_each(|&v| w.f32(v));
        }
        let tracks: Vec<AnimatedTrack> = (0..self.animated_track_count()).map(|k| self.track(k)).collect();
        w.len(tracks.len());
        w.u16(self.rotation_count);
        w.u16(self.translation_count);
        for t in &tracks {
            w.u16(t.joint);
            w.u8(property_code(t.property));
            w.u8(t.step as u8 | (t.keep_norm as u8) << 1 | ((t.dropped + 1) & 3) << 2);
            t.min.iter().chain(&t.extent).for_each(|&v| w.f32(v));
        }
        w.len(self.segments.len());
        for s in &self.segments {
            w.u64(s.bit_offset as u64);
            w.u32(s.frame_bits);
        }
        let segment_tracks = (0..self.segments.len()).flat_map(|s| (0..tracks.len()).map(move |k| (s, k))).map(|(s, k)| self.segment_track(s, k));
        w.len(self.segments.len() * tracks.len());
        for st in segment_tracks {
            w.u8(st.bits);
            w.0.extend_from_slice(&st.range_min);
            w.0.extend_from_slice(&st.range_extent);
        }
        w.len(self.data.len());
        w.0.extend_from_slice(&self.data);
        w.len(self.events.len());
        for e in &self.events {
            w.f32(e.time_seconds);
            w.str(&e.name);
        }
        w.len(self.curves.len());
        for c in &self.curves {
            let raw = c.to_raw();
            w.str(&raw.name);
            w.u8(interpolation_code(raw.interpolation));
            w.f32s(&raw.times);
            w.f32s(&raw.values);
        }
        // No spline table: three empty lists.
        let (tracks, times, values) = self.splines.as_deref().map_or((&[][..], &[][..], &[][..]), |s| (&s.tracks[..], &s.times[..], &s.values[..]));
        w.len(tracks.len());
        for t in tracks {
            w.u16(t.joint);
            w.u8(property_code(t.property));
            w.u32(t.first_time);
            w.u32(t.key_count);
            w.u32(t.first_value);
        }
        w.f32s(times);
        w.f32s(values);
        let payload = w.0;
        let mut out = Vec::with_capacity(HEADER_BYTES + payload.len());
        out.extend_from_slice(&MAGIC);
        out.extend_from_slice(&FORMAT_VERSION.to_le_bytes());
        out.extend_from_slice(&(payload.len() as u64).to_le_bytes());
        out.extend_from_slice(&fnv1a(&payload).to_le_bytes());
        out.extend_from_slice(&payload);
        out
    }

    /// Reads a clip written by [`CompressedClip::to_bytes`], checking the
    /// magic, version, length and checksum first, every list length against
    /// the bytes left before allocating, and every rule the sampler relies
    /// on: a truncated or corrupted file is a [`CompressedClipFileError`].
    pub fn from_bytes(bytes: &[u8]) -> Result<Self> {
        if bytes.len() < 8 || bytes[..8] != MAGIC {
            return Err(CompressedClipFileError::BadMagic);
        }
        let mut r = Reader { bytes, at: 8 };
        let version = r.u32()?;
        if !READ_VERSIONS.contains(&version) {
            return Err(CompressedClipFileError::UnsupportedVersion { found: version, supported: FORMAT_VERSION });
        }
        let length = r.u64()?;
        let checksum = r.u64()?;
        let available = bytes.len() - r.at;
        if length != available as u64 {
            if length > available as u64 {
                return Err(CompressedClipFileError::Truncated { offset: r.at, needed: length.min(usize::MAX as u64) as usize, available });
            }
            return Err(invalid(format!("{} bytes follow a payload of {length}", available as u64 - length)));
        }
        let found = fnv1a(&bytes[r.at..]);
        if found != checksum {
            return Err(CompressedClipFileError::Checksum { expected: checksum, found });
        }
        let name = r.str()?;
        let duration_seconds = r.f32()?;
        let joint_count = r.u16()?;
        let sample_rate_hz = r.f32()?;
        let frame_count = r.u32()?;
        let frame_times = if version >= 2 { r.f32s()? } else { Vec::new() };
        let additive = match r.u8()? {
            0 => false,
            1 => true,
            b => return Err(invalid(format!("additive flag {b} (valid: 0, 1)"))),
        };
        let loop_mode = match r.u8()? {
            0 => LoopMode::Once,
            1 => LoopMode::Repeat,
            2 => LoopMode::PingPong,
            b => return Err(invalid(format!("loop mode {b} (valid: 0 once, 1 repeat, 2 ping-pong)"))),
        };
        let n = r.len(19)?;
        let mut constants = Vec::with_capacity(n);
        for _ in 0..n {
            let joint = r.u16()?;
            let property = r.property()?;
            let value = [r.f32()?, r.f32()?, r.f32()?, r.f32()?];
            constants.push(ConstantTrack { joint, property, value });
        }
        let n = r.len(28)?;
        let rotation_count = r.u16()?;
        let translation_count = r.u16()?;
        let mut tracks = Vec::with_capacity(n);
        for _ in 0..n {
            let joint = r.u16()?;
            let property = r.property()?;
            let flags = r.u8()?;
            let valid = if version >= 4 { 15 } else { 3 };
            if flags > valid {
                let valid = if version >= 4 { "bit 0 step, bit 1 keep norm, bits 2-3 the dropped rotation component" } else { "bit 0 step, bit 1 keep norm" };
                return Err(invalid(format!("track flags {flags} (valid: {valid})")));
            }
            let (step, keep_norm, dropped) = (flags & 1 != 0, flags & 2 != 0, (((flags >> 2) & 3) + 3) & 3);
            let mut v = [0.0f32; 6];
            for x in &mut v {
                *x = r.f32()?;
            }
            tracks.push(AnimatedTrack { joint, property, step, keep_norm, dropped, min: [v[0], v[1], v[2]], extent: [v[3], v[4], v[5]] });
        }
        let n = r.len(12)?;
        let mut segments = Vec::with_capacity(n);
        for _ in 0..n {
            let offset = r.u64()?;
            // (The packed data of a file within MAX_COMPRESSED_FILE_BYTES holds fewer than 2^32 bits.)
            let bit_offset = u32::try_from(offset).map_err(|_| invalid(format!("segment bit offset {offset} exceeds the largest clip's data")))?;
            segments.push(Segment { bit_offset, frame_bits: r.u32()? });
        }
        let n = r.len(7)?;
        let mut segment_tracks = Vec::with_capacity(n);
        for _ in 0..n {
            let bits = r.u8()?;
            let range_min = r.array::<3>()?;
            let range_extent = r.array::<3>()?;
            segment_tracks.push(SegmentTrack { bits, range_min, range_extent });
        }
        let n = r.len(1)?;
        let data = r.take(n)?.to_vec();
        let (groups, lane_segments) = lay_out(&tracks, rotation_count as usize, translation_count as usize, &segment_tracks).map_err(invalid)?;
        let n = r.len(8)?;
        let mut events = Vec::with_capacity(n);
        for _ in 0..n {
            let time = r.f32()?;
            let name = r.str()?;
            events.push(ClipEvent::new(&name, time));
        }
        let n = r.len(13)?;
        let mut raw_curves = Vec::with_capacity(n);
        for _ in 0..n {
            let name = r.str()?;
            let interpolation = match r.u8()? {
                0 => Interpolation::Step,
                1 => Interpolation::Linear,
                2 => Interpolation::CubicSpline,
                b => return Err(invalid(format!("curve interpolation {b} (valid: 0 step, 1 linear, 2 cubic spline)"))),
            };
            let times = r.f32s()?;
            let values = r.f32s()?;
            raw_curves.push(RawFloatCurve { name, interpolation, times, values });
        }
        let mut splines = None;
        if version >= 7 {
            let n = r.len(15)?;
            let mut tracks = Vec::with_capacity(n);
            for _ in 0..n {
                let joint = r.u16()?;
                let property = r.property()?;
                tracks.push(SplineTrack { joint, property, first_time: r.u32()?, key_count: r.u32()?, first_value: r.u32()? });
            }
            let (times, values) = (r.f32s()?, r.f32s()?);
            if !(tracks.is_empty() && times.is_empty() && values.is_empty()) {
                splines = Some(Box::new(Splines { tracks: tracks.into(), times: times.into(), values: values.into() }));
            }
        }
        if r.at != bytes.len() {
            return Err(invalid("bytes follow the last table"));
        }
        let last_curve_key = extras::validate_curves(&name, &raw_curves).map_err(|e| invalid(e.to_string()))?;
        if last_curve_key > duration_seconds {
            return Err(invalid(format!("a curve key at {last_curve_key} s is after the clip's end")));
        }
        extras::validate_events(&name, duration_seconds, &events).map_err(|e| invalid(e.to_string()))?;
        let clip = CompressedClip {
            id: super::ClipIdentity::next(),
            name: name.into(),
            duration_seconds,
            joint_count,
            sample_rate_hz,
            frame_count,
            frame_times: frame_times.into(),
            additive,
            loop_mode,
            constants: constants.into(),
            groups: groups.into(),
            track_count: tracks.len() as u32,
            rotation_count,
            translation_count,
            segments: segments.into(),
            lane_segments: lane_segments.into(),
            data: data.into(),
            events: extras::sorted_events(&events).into(),
            curves: FloatCurve::from_raws(&raw_curves).into(),
            splines,
        };
        clip.check_structure().map_err(invalid)?;
        Ok(clip)
    }

    /// Writes the clip to `path` as a compressed clip file.
    pub fn write_file(&self, path: impl AsRef<Path>) -> std::io::Result<()> {
        std::fs::write(path, self.to_bytes())
    }

    /// Reads a compressed clip file (at most [`MAX_COMPRESSED_FILE_BYTES`]).
    pub fn read_file(path: impl AsRef<Path>) -> Result<Self> {
        use std::io::Read;
        let path = path.as_ref();
        let shown = path.display().to_string();
        let io = |source| CompressedClipFileError::Io { path: shown.clone(), source };
        let file = std::fs::File::open(path).map_err(io)?;
        let mut bytes = Vec::new();
        file.take(MAX_COMPRESSED_FILE_BYTES + 1).read_to_end(&mut bytes).map_err(io)?;
        if bytes.len() as u64 > MAX_COMPRESSED_FILE_BYTES {
            return Err(CompressedClipFileError::TooLarge { path: shown, bytes: bytes.len() as u64, max: MAX_COMPRESSED_FILE_BYTES });
        }
        Self::from_bytes(&bytes)
    }
}

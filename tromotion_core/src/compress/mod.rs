//! Compressed clips: a [`Clip`] stored in a fraction of its bytes with a
//! measured error bound in object space, sampled four tracks at a time.
//!
//! # Representation (how a clip is stored)
//! - **Frames shared by every track.** Every animated track has a frame at
//!   the same times. Usually these are uniform at one rate for the whole clip
//!   ([`CompressedClip::sample_rate_hz`]): the clip's own key grid when every
//!   key lies on one (glTF exports usually do: 24, 30, 60 Hz), a lower rate
//!   when that still meets the error bound (a 60 Hz resample of 24 Hz motion
//!   goes back to 24 Hz), a higher one when linear frames cannot follow the
//!   source (cubic splines). A time then maps to its two frames by one
//!   multiplication, so forward play, reverse play and seeks all cost O(1)
//!   with no cursor cache at all. When the source's keys lie off any grid
//!   (a 24 Hz clip with one 0.2 s gap, hand-keyed poses) and there are fewer
//!   of them than uniform frames would need, the frames sit at the source's
//!   key times instead ([`CompressedClip::has_frame_times`]), 4 bytes each,
//!   and a time finds its frames by binary search (O(log frames), once per
//!   clip and sample, not per track). The same table also holds a subset of
//!   the frames when every track moves in a straight line across the others
//!   (ACL's frame stripping, decided by error): a 60 Hz resample of 24 Hz
//!   keys keeps only the frames at and around the source's keys, a held
//!   pose a frame every 64.
//! - **Interpolation.** `LINEAR` tracks interpolate frames linearly
//!   (rotations by normalised lerp on the shortest arc); `STEP` tracks hold
//!   the frame at or before the time. `CUBICSPLINE` tracks take one of two
//!   forms, whichever is smaller within the bound (both are tried): linear
//!   frames of the spline evaluated exactly at each frame time, at a rate
//!   the bound accepts (densely keyed splines), or the source's own Hermite
//!   keys, `f32` in-tangent, value and out-tangent per key, key times
//!   shared between tracks keyed alike, evaluated as
//!   [`crate::SamplingJob`] does (bit-identical, so they add no error; a
//!   binary search over the track's keys per sample). Hand-keyed splines
//!   take the second form: the demo's Jump (hips accelerating at 50 m/s²)
//!   needed 320 Hz frames, six times the source's bytes, for 0.01 cm.
//! - **Tracks that cost nothing.** A track whose value never moves a shell
//!   point by more than a twentieth of the precision is constant: stored once
//!   at full precision, or not at all when it equals the rest pose (the
//!   identity for an additive clip).
//! - **Range reduction and variable bit rates.** Each animated track keeps its
//!   clip-wide range per component; each segment of
//!   [`FRAMES_PER_SEGMENT`] frames narrows it to 8-bit bounds inside that
//!   range and stores every component at a bit rate chosen for this track in
//!   this segment, from [`BIT_RATES`] (0 = the segment's midpoint, 32 = raw
//!   `f32`). Rotations store three components and rebuild the fourth as
//!   `sqrt(1 - a² - b² - c²)`, on the hemisphere where it is `>= 0` (the
//!   sign convention: `q` and `-q` are one rotation). The dropped component
//!   is chosen per track: the one whose smallest magnitude over the clip is
//!   largest (usually `w`; not for joints turned near 180°, such as legs
//!   pointing down from the hips, where rebuilding a `w` near 0 from `x, y,
//!   z` multiplies their quantisation error by up to `1 / |w|` and needed 19
//!   to 32 bits). At 32 bits all four components are stored.
//! - **Non-unit quaternions** (invalid glTF, but played by viewers as a
//!   scale of `|q|²`) are kept raw and interpolated as the exact sampler
//!   does, so such files look the same compressed.
//! - **Layout.** Within a segment the frames follow one another, and each
//!   frame holds its tracks in sampling order (rotations, translations,
//!   scales, each by joint): a sample reads two short runs of bits.
//!
//! # Error bound
//! The error is measured as ACL does, in object space: for each joint, six
//! virtual points `origin ± shell × axis / |axis|` (the joint's model-space
//! axes, scaled so that the exact pose's points sit at the shell distance;
//! the compressed pose carries the same points with its own matrix, so a
//! scale error moves them too), taken through the hierarchy (an error near
//! the root counts with everything it moves), compared between the exact
//! clip ([`crate::SamplingJob`]) and the compressed one
//! ([`CompressedSamplingJob`]) at every frame, every midpoint between frames
//! and at and just before every source key. Per segment, the compressor
//! tries several estimate budgets, raises bit rates on the chains of joints
//! whose points miss `precision_m`, keeps the cheapest result that holds,
//! then (on clips of at most 64 tracks) lowers each track's rate while the
//! bound holds; a last pass checks the intervals that cross segments. The
//! report gives the measured maximum. Defaults: 0.01 cm at a 3 cm shell (ACL's defaults). Distances
//! are in the model's units, taken as metres. A shell may be given per
//! joint ([`compress_clip_with_shells`]): for a skinned character,
//! [`crate::gltf::shell_distances`] gives each joint the distance of its
//! farthest skinned vertex (at least the default), so the bound holds on the
//! mesh itself, not only 3 cm around the joints (the CLI and the reference
//! test do this).
//!
//! # What converts where
//! Sub-clips ([`crate::RawClip`] / `Clip::sub_clip`), additive clips, root
//! motion extraction and retarget baking work on [`Clip`]: build them first,
//! then compress the result. Events and float curves are carried over
//! exactly (they are small and sampled by time), except that a constant
//! `STEP` or `LINEAR` curve keeps only its first key (it samples the same at
//! every time: glTF exporters write morph target weights that never move
//! as a key per frame) and curves keyed at the same times share one time
//! array; the additive flag and the clip's loop mode are kept too.
//!
//! # Who samples compressed clips
//! [`CompressedSamplingJob`] (no context) and
//! [`crate::soa::CompressedSoaSamplingJob`] (structure-of-arrays poses, with a
//! [`CompressedSamplingContext`] that keeps the two decoded frames); state
//! machines after [`crate::state_machine::StateMachine::compress_clips`]
//! (then [`crate::state_machine::StateMachine::drop_exact_tracks`] frees the
//! exact pose keys); montage characters through
//! [`crate::CharacterDriver::compressed_montage`]. The Bevy plugin does the
//! state-machine part by default.

mod build;
mod file;
mod lanes;
mod metric;
mod sampling;
mod spline;

pub use build::{compress_clip, compress_clip_with_shells, CompressError, CompressionReport, CompressionSettings};
pub use file::{CompressedClipFileError, FORMAT_VERSION, MAX_COMPRESSED_FILE_BYTES};
pub use metric::{measure_error, measure_error_with_shells, ErrorMeasurement};
pub(crate) use sampling::FramePair;
pub use sampling::{CompressedSamplingContext, CompressedSamplingJob};

use crate::clip::{ClipEvent, FloatCurve, TrackProperty};
use crate::loop_mode::LoopMode;
use lanes::{LaneSegment, TrackGroup};
pub(crate) use spline::Splines;

#[cfg(doc)]
use crate::clip::Clip;

/// Frames per segment (ACL's default: a segment's bits fit a few cache lines).
pub const FRAMES_PER_SEGMENT: usize = 16;

/// The bit rates a component may be stored at, lowest first: 0 (the
/// segment's midpoint), 3 to 16, 19, 23, and 32 (raw `f32`, no range).
pub const BIT_RATES: [u8; 18] = [0, 3, 4, 5, 6, 7, 8, 9, 10, 11, 12, 13, 14, 15, 16, 19, 23, 32];

/// The raw rate: components stored as `f32` bits, no range.
pub(crate) const RAW_BITS: u8 = 32;

/// Bytes read past the last packed bit by the sampler's 8-byte loads.
pub(crate) const DATA_PADDING: usize = 8;

/// A track stored once: its value holds for the whole clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct ConstantTrack {
    pub joint: u16,
    pub property: TrackProperty,
    /// `x, y, z` (and `w` for rotations).
    pub value: [f32; 4],
}

/// An animated track: which joint property, and its clip-wide range.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct AnimatedTrack {
    pub joint: u16,
    pub property: TrackProperty,
    /// Holds the frame at or before the time (glTF `STEP`).
    pub step: bool,
    /// A rotation track whose source quaternions are not unit length (invalid
    /// glTF that viewers still play, scaling by `|q|²`): stored raw and
    /// interpolated exactly as [`crate::SamplingJob`] does, unnormalised.
    pub keep_norm: bool,
    /// Rotations: the component not stored (0 `x`, 1 `y`, 2 `z`, 3 `w`),
    /// rebuilt as `sqrt(1 - a² - b² - c²)`; every frame is stored on the
    /// hemisphere where it is `>= 0`, and the other three follow in `x, y,
    /// z, w` order. 3 (`w`) for translations, scales and raw-norm rotations.
    pub dropped: u8,
    /// Per component: the smallest value over the clip.
    pub min: [f32; 3],
    /// Per component: largest minus smallest (0 for a component that does not move).
    pub extent: [f32; 3],
}

/// One segment of [`FRAMES_PER_SEGMENT`] frames.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(crate) struct Segment {
    /// Bit offset of the segment's first frame in the packed data.
    pub bit_offset: u32,
    /// Bits per frame (every track's components × bit rate).
    pub frame_bits: u32,
}

/// One track in one segment: its bit rate and its 8-bit range within the
/// track's clip range.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Default)]
pub(crate) struct SegmentTrack {
    pub bits: u8,
    /// Per component: the range start, in 1/255ths of the clip range.
    pub range_min: [u8; 3],
    /// Per component: the range length, in 1/255ths of the clip range.
    pub range_extent: [u8; 3],
}

impl SegmentTrack {
    /// Components stored per frame for a track of `property`.
    #[inline(always)]
    pub(crate) fn components(self, property: TrackProperty) -> u32 {
        if self.bits == RAW_BITS && property == TrackProperty::Rotation {
            4
        } else {
            3
        }
    }
}

/// An immutable compressed clip for a skeleton of
/// [`CompressedClip::joint_count`] joints, built by [`compress_clip`] or read
/// by [`CompressedClip::from_bytes`]. Sample it with
/// [`CompressedSamplingJob`]; it writes the same pose [`crate::SamplingJob`]
/// does, so blending, local-to-model and skinning take it unchanged.
#[derive(Clone, Debug, PartialEq)]
pub struct CompressedClip {
    /// Identity for sampling caches ([`CompressedSamplingContext`]); equal
    /// for every clip in comparisons.
    pub(crate) id: ClipIdentity,
    pub(crate) name: Box<str>,
    pub(crate) duration_seconds: f32,
    pub(crate) joint_count: u16,
    pub(crate) sample_rate_hz: f32,
    pub(crate) frame_count: u32,
    /// Frame times in seconds when the frames are not uniform (strictly
    /// increasing, from 0 to the duration, one per frame); empty for uniform
    /// frames at [`CompressedClip::sample_rate_hz`].
    pub(crate) frame_times: Box<[f32]>,
    pub(crate) additive: bool,
    pub(crate) loop_mode: LoopMode,
    pub(crate) constants: Box<[ConstantTrack]>,
    /// The animated tracks in sampling order (rotations, then translations,
    /// then scales, each by joint), four to a group ([`lanes`]).
    pub(crate) groups: Box<[TrackGroup]>,
    pub(crate) track_count: u32,
    pub(crate) rotation_count: u16,
    pub(crate) translation_count: u16,
    pub(crate) segments: Box<[Segment]>,
    /// `segments.len() × groups.len()`, segment-major.
    pub(crate) lane_segments: Box<[LaneSegment]>,
    /// Packed frames plus [`DATA_PADDING`] zero bytes.
    pub(crate) data: Box<[u8]>,
    pub(crate) events: Box<[ClipEvent]>,
    pub(crate) curves: Box<[FloatCurve]>,
    /// Cubic-spline tracks kept as the source's Hermite keys (when
    /// that is smaller than frames for them; usually none).
    pub(crate) splines: Option<Box<Splines>>,
}

/// Where a [`CompressedClip`]'s bytes go ([`CompressedClip::memory_breakdown`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CompressedClipMemory {
    /// The inline struct, the name and the frame time table.
    pub header: usize,
    /// Constant tracks and the animated tracks' clip-wide ranges (groups of four).
    pub tracks: usize,
    /// Cubic-spline tracks kept as Hermite keys: their table, key times and values.
    pub splines: usize,
    /// Per segment: bit offsets, and per track its bit rate and 8-bit range.
    pub segments: usize,
    /// The packed frames (with the sampler's padding).
    pub frames: usize,
    /// Events and float curves.
    pub events_and_curves: usize,
}

impl CompressedClipMemory {
    /// All parts together ([`CompressedClip::memory_bytes`]).
    pub fn total(&self) -> usize {
        self.header + self.tracks + self.splines + self.segments + self.frames + self.events_and_curves
    }
}

/// A per-instance identity that compares equal to every other, so clips
/// compare by content.
#[derive(Clone, Copy, Debug)]
pub(crate) struct ClipIdentity(pub(crate) u64);

impl ClipIdentity {
    /// A fresh identity (never 0).
    pub(crate) fn next() -> Self {
        static NEXT: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(1);
        Self(NEXT.fetch_add(1, std::sync::atomic::Ordering::Relaxed))
    }
}

impl PartialEq for ClipIdentity {
    fn eq(&self, _: &Self) -> bool {
        true
    }
}

impl CompressedClip {
    /// The clip's name.
    pub fn name(&self) -> &str {
        &self.name
    }
    /// Length in seconds.
    pub fn duration_seconds(&self) -> f32 {
        self.duration_seconds
    }
    /// Joint count of the skeleton this clip was built for.
    pub fn joint_count(&self) -> usize {
        self.joint_count as usize
    }
    /// Frames per second of the stored frames (their mean rate when they sit
    /// at the source's key times, [`CompressedClip::has_frame_times`]).
    pub fn sample_rate_hz(&self) -> f32 {
        self.sample_rate_hz
    }
    /// True when the frames sit at the source's key times (a table of
    /// times) rather than on a uniform grid.
    pub fn has_frame_times(&self) -> bool {
        !self.frame_times.is_empty()
    }
    /// Number of stored frames (the last one at the clip's end).
    pub fn frame_count(&self) -> usize {
        self.frame_count as usize
    }
    /// Tracks stored with keys.
    pub fn animated_track_count(&self) -> usize {
        self.track_count as usize
    }
    /// Tracks stored as one value.
    pub fn constant_track_count(&self) -> usize {
        self.constants.len()
    }
    /// Cubic-spline tracks kept as the source's Hermite keys (sampled
    /// exactly, see the module docs).
    pub fn spline_track_count(&self) -> usize {
        self.splines.as_ref().map_or(0, |s| s.tracks.len())
    }
    /// Events, sorted by time.
    pub fn events(&self) -> &[ClipEvent] {
        &self.events
    }
    /// Float curves, in definition order.
    pub fn curves(&self) -> &[FloatCurve] {
        &self.curves
    }
    /// Index of the curve called `name` (resolve once, sample by index).
    pub fn curve_index(&self, name: &str) -> Option<usize> {
        self.curves.iter().position(|c| c.name() == name)
    }
    /// True for an additive clip.
    pub fn is_additive(&self) -> bool {
        self.additive
    }
    /// The clip's own loop setting.
    pub fn loop_mode(&self) -> LoopMode {
        self.loop_mode
    }
    /// The bit rate of every animated track in every segment, segment-major
    /// (for reports and plots).
    pub fn bit_rates(&self) -> impl Iterator<Item = u8> + '_ {
        (0..self.segments.len()).flat_map(move |s| (0..self.animated_track_count()).map(move |k| self.segment_track(s, k).bits))
    }

    /// Bytes this value occupies (its tables are boxed slices, no spare capacity): the inline
    /// struct, the track tables, the segment tables, the packed frames,
    /// events and curves (names counted whole, as [`Clip::memory_bytes`]).
    /// [`CompressedClip::memory_breakdown`] splits the same total.
    pub fn memory_bytes(&self) -> usize {
        self.memory_breakdown().total()
    }

    /// [`CompressedClip::memory_bytes`] by part.
    pub fn memory_breakdown(&self) -> CompressedClipMemory {
        use core::mem::size_of;
        let arc_str = |s: &str| 2 * size_of::<usize>() + s.len();
        CompressedClipMemory {
            header: size_of::<Self>() + self.name.len() + self.frame_times.len() * size_of::<f32>(),
            tracks: self.constants.len() * size_of::<ConstantTrack>() + self.groups.len() * size_of::<TrackGroup>(),
            splines: self.splines.as_ref().map_or(0, |s| core::mem::size_of::<Splines>() + s.heap_bytes()),
            segments: self.segments.len() * size_of::<Segment>() + self.lane_segments.len() * size_of::<LaneSegment>(),
            frames: self.data.len(),
            events_and_curves: self.events.len() * size_of::<ClipEvent>()
                + self.events.iter().map(|e| arc_str(&e.name)).sum::<usize>()
                + self.curves.len() * size_of::<FloatCurve>()
                + FloatCurve::heap_bytes_of(&self.curves),
        }
    }

    /// Calls `put(joint, property, value)` for every value the clip stores
    /// outside its frames, at clip time `t`: each constant track, then each
    /// spline track whose joint is `wanted` (evaluated only then). Values
    /// are `x, y, z, w` (`w` unused for vectors). Every sampler starts so.
    #[inline]
    pub(crate) fn put_stored_values<M: crate::math::MathBackend>(
        &self,
        t: f32,
        wanted: impl Fn(usize) -> bool,
        mut put: impl FnMut(u16, TrackProperty, [f32; 4]),
    ) {
        for c in self.constants.iter() {
            put(c.joint, c.property, c.value);
        }
        if let Some(splines) = self.splines.as_deref() {
            for s in splines.tracks.iter().filter(|s| wanted(s.joint as usize)) {
                put(s.joint, s.property, splines.value::<M>(s, t));
            }
        }
    }

    /// Time in seconds of frame `i` (the last frame sits at the clip's end).
    #[inline]
    pub(crate) fn frame_time(&self, i: usize) -> f32 {
        if let Some(&t) = self.frame_times.get(i) {
            return t;
        }
        if i + 1 >= self.frame_count as usize {
            self.duration_seconds
        } else {
            i as f32 / self.sample_rate_hz
        }
    }

    /// The two frames around clip time `t` and the position between them.
    #[inline]
    pub(crate) fn frames_at(&self, t: f32) -> (usize, usize, f32) {
        let n = self.frame_count as usize;
        if n < 2 {
            return (0, 0, 0.0);
        }
        let i = if self.frame_times.is_empty() {
            ((t * self.sample_rate_hz).max(0.0) as usize).min(n - 2)
        } else {
            self.frame_times.partition_point(|&x| x <= t).saturating_sub(1).min(n - 2)
        };
        let (t0, t1) = (self.frame_time(i), self.frame_time(i + 1));
        let span = t1 - t0;
        let alpha = if span > 0.0 { ((t - t0) / span).clamp(0.0, 1.0) } else { 0.0 };
        (i, i + 1, alpha)
    }

    /// Checks every rule the sampler relies on (used after building and
    /// after reading a file): indices in range, bit rates valid, the packed
    /// data long enough for every segment's frames.
    pub(crate) fn check_structure(&self) -> Result<(), String> {
        let joints = self.joint_count as usize;
        if !(self.duration_seconds.is_finite() && self.duration_seconds >= 0.0) {
            return Err(format!("duration {} s is not finite and >= 0", self.duration_seconds));
        }
        if !(self.sample_rate_hz.is_finite() && self.sample_rate_hz > 0.0 && self.sample_rate_hz <= 10_000.0) {
            return Err(format!("sample rate {} Hz is outside 0..=10000", self.sample_rate_hz));
        }
        if self.frame_count == 0 {
            return Err("no frames".into());
        }
        if !self.frame_times.is_empty() {
            let times = &self.frame_times;
            if times.len() != self.frame_count as usize {
                return Err(format!("{} frame times for {} frames", times.len(), self.frame_count));
            }
            if times[0] != 0.0 || times[times.len() - 1] != self.duration_seconds {
                return Err(format!(
                    "frame times run from {} to {} s, not from 0 to the duration {} s",
                    times[0],
                    times[times.len() - 1],
                    self.duration_seconds
                ));
            }
            if let Some(i) = times.windows(2).position(|w| w[1].partial_cmp(&w[0]) != Some(std::cmp::Ordering::Greater)) {
                return Err(format!("frame time {} ({} s) does not follow {} s", i + 1, times[i + 1], times[i]));
            }
        }
        let expected_frames = (self.duration_seconds as f64 * self.sample_rate_hz as f64).ceil() + 2.0;
        if self.frame_times.is_empty() && self.frame_count as f64 > expected_frames {
            return Err(format!("{} frames for {} s at {} Hz", self.frame_count, self.duration_seconds, self.sample_rate_hz));
        }
        for c in &self.constants {
            if c.joint as usize >= joints {
                return Err(format!("constant track on joint {} of {joints}", c.joint));
            }
            if c.value.iter().any(|v| !v.is_finite()) {
                return Err(format!("constant {} of joint {} is not finite", c.property, c.joint));
            }
        }
        let tracks = self.animated_track_count();
        let [gr, gt, gs] = self.group_counts();
        if self.rotation_count as usize + self.translation_count as usize > tracks || self.groups.len() != gr + gt + gs {
            return Err("track counts do not match the track table".into());
        }
        for k in 0..tracks {
            let t = self.track(k);
            if t.joint as usize >= joints {
                return Err(format!("track {k} on joint {} of {joints}", t.joint));
            }
            if t.min.iter().chain(&t.extent).any(|v| !v.is_finite()) || t.extent.iter().any(|&e| e < 0.0) {
                return Err(format!("track {k} has a non-finite or negative range"));
            }
            if t.dropped != 3 && (t.property != TrackProperty::Rotation || t.keep_norm) {
                return Err(format!("track {k} ({}) drops component {} (only unit rotations drop one other than w)", t.property, t.dropped));
            }
        }
        let segment_count = self.frame_count.div_ceil(FRAMES_PER_SEGMENT as u32) as usize;
        if self.segments.len() != segment_count {
            return Err(format!("{} segments for {} frames", self.segments.len(), self.frame_count));
        }
        if self.lane_segments.len() != segment_count * self.groups.len() {
            return Err("segment track table has the wrong length".into());
        }
        let data_bits = (self.data.len().saturating_sub(DATA_PADDING) as u64) * 8;
        for (s, segment) in self.segments.iter().enumerate() {
            let mut frame_bits = 0u64;
            for k in 0..tracks {
                let (t, property) = (self.segment_track(s, k), self.track(k).property);
                if !BIT_RATES.contains(&t.bits) {
                    return Err(format!("segment {s}: bit rate {} is not one of {BIT_RATES:?}", t.bits));
                }
                if t.range_min.iter().zip(&t.range_extent).any(|(&m, &e)| m as u32 + e as u32 > 255) {
                    return Err(format!("segment {s}: a range leaves the clip range"));
                }
                frame_bits += t.components(property) as u64 * t.bits as u64;
            }
            if frame_bits != segment.frame_bits as u64 {
                return Err(format!("segment {s}: {} bits per frame recorded, {frame_bits} by its tracks", segment.frame_bits));
            }
            let frames = (self.frame_count as usize - s * FRAMES_PER_SEGMENT).min(FRAMES_PER_SEGMENT) as u64;
            let end = (segment.bit_offset as u64).checked_add(frames * frame_bits).ok_or("segment offset overflows")?;
            if end > data_bits {
                return Err(format!("segment {s} needs bits up to {end} but the data holds {data_bits}"));
            }
        }
        if self.data.len() < DATA_PADDING {
            return Err("the packed data lacks its padding".into());
        }
        self.splines.as_ref().map_or(Ok(()), |s| s.check(joints, self.duration_seconds))
    }
}

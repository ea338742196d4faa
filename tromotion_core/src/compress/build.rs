//! [`compress_clip`]: builds a [`CompressedClip`] from a [`Clip`] within an
//! object-space error bound (see the [module docs](super)).

use super::lanes;
use super::metric::{exact_frames, test_times, ErrorMeasurement, Measurer, ShellFrame};
use super::sampling::dequantize;
use super::spline::Splines;
use super::{AnimatedTrack, CompressedClip, ConstantTrack, Segment, SegmentTrack, BIT_RATES, DATA_PADDING, FRAMES_PER_SEGMENT, RAW_BITS};
use crate::clip::{sample_quat, sample_vec3, Clip, FloatCurve, Interpolation, TrackProperty};
use crate::job_error::JobError;
use crate::local_to_model::LocalToModelJob;
use crate::math::MathBackend;
use crate::skeleton::Skeleton;

/// How precisely [`compress_clip`] keeps a clip.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CompressionSettings {
    /// The largest displacement allowed for any virtual point, in model
    /// units taken as metres. Default `1e-4` (0.01 cm, ACL's default).
    pub precision_m: f32,
    /// Distance of each joint's virtual points from the joint. Default
    /// `0.03` (3 cm, ACL's default).
    pub shell_distance_m: f32,
    /// Frame rate for clips whose keys lie on no grid of at most
    /// `max_rate_hz`. Default 30.
    pub fallback_rate_hz: f32,
    /// The highest frame rate the compressor may choose (it doubles the rate
    /// while linear frames miss the bound, up to this). Default 240.
    pub max_rate_hz: f32,
}

impl Default for CompressionSettings {
    fn default() -> Self {
        Self { precision_m: 1e-4, shell_distance_m: 0.03, fallback_rate_hz: 30.0, max_rate_hz: 240.0 }
    }
}

/// Why [`compress_clip`] refused its inputs.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum CompressError {
    /// The clip was built for a skeleton with another joint count.
    #[error("clip '{clip}' was built for {clip_joints} joints but the skeleton has {skeleton_joints}; compress it with the skeleton it was imported for")]
    SkeletonMismatch {
        /// The clip's name.
        clip: String,
        /// Joints the clip expects.
        clip_joints: usize,
        /// Joints the skeleton has.
        skeleton_joints: usize,
    },
    /// A setting is not finite or not positive (or the fallback rate exceeds
    /// the maximum rate).
    #[error("compression setting {what} = {value} is invalid: it must be finite and > 0 (and fallback_rate_hz <= max_rate_hz <= 10000)")]
    BadSettings {
        /// Which setting.
        what: &'static str,
        /// Its value.
        value: f32,
    },
    /// Sampling the source failed (a non-finite pose value).
    #[error("sampling the source clip failed: {0}")]
    Job(#[from] JobError),
    /// A state machine whose exact pose tracks were dropped
    /// ([`crate::state_machine::StateMachine::drop_exact_tracks`]) has
    /// nothing left to compress: compile it again from its clips first.
    #[error("the state machine's exact pose tracks were dropped (drop_exact_tracks); compile it again from its clips to compress them")]
    ExactTracksDropped,
    /// The clip's frames could take more than 2^32 bits (512 MiB), the most
    /// a compressed clip addresses.
    #[error("clip '{clip}' is too long to compress in one piece ({frames} frames of {tracks} tracks could take more than 2^32 bits); split it with Clip::sub_clip and compress each part")]
    TooLarge {
        /// The clip's name.
        clip: String,
        /// Frames at the highest rate the compressor may choose.
        frames: u64,
        /// Tracks with keys.
        tracks: usize,
    },
}

/// What [`compress_clip`] did and what it measured.
#[derive(Clone, Debug, PartialEq)]
pub struct CompressionReport {
    /// The clip's name.
    pub clip: String,
    /// Frame rate chosen (the mean rate when the frames sit at the source's
    /// key times, `key_times`).
    pub sample_rate_hz: f32,
    /// True when the frames sit at the source's key times instead of a
    /// uniform grid ([`CompressedClip::has_frame_times`]).
    pub key_times: bool,
    /// Frames stored.
    pub frame_count: usize,
    /// Tracks stored with frames.
    pub animated_tracks: usize,
    /// Tracks stored as one value.
    pub constant_tracks: usize,
    /// Cubic-spline tracks kept as the source's Hermite keys (see the
    /// module docs: chosen when smaller than frames for them).
    pub spline_tracks: usize,
    /// Tracks equal to the rest pose (identity for additive clips), not stored.
    pub dropped_tracks: usize,
    /// `Clip::memory_bytes` of the source.
    pub source_bytes: usize,
    /// `CompressedClip::memory_bytes` of the result.
    pub compressed_bytes: usize,
    /// The measured worst virtual-point displacement.
    pub error: ErrorMeasurement,
    /// True when `error.max_error_m <= precision_m`.
    pub precision_met: bool,
    /// Mean bits per stored component over all segments.
    pub mean_bits: f32,
}

/// One animated track while compressing: its table entry and exact frames.
struct Track {
    entry: AnimatedTrack,
    /// Components per frame (`x, y, z`, and `w >= 0` for rotations).
    frames: Vec<[f32; 4]>,
}

/// The frame times of a plan: uniform at `rate`, or the source's key times
/// (`table`, stored in the clip).
#[derive(Clone, Debug)]
struct Grid {
    rate: f32,
    times: Vec<f32>,
    table: bool,
}

impl Grid {
    fn uniform(duration: f32, rate: f32) -> Self {
        let frames = frame_count_for(duration, rate);
        Self { rate, times: (0..frames).map(|i| frame_time(i, frames, rate, duration)).collect(), table: false }
    }

    /// A frame at every key time of the source's frame tracks (`key_times`,
    /// [`frame_key_times`]), at 0 and at the end `d` (keys closer than 10 µs
    /// merged); `None` for a clip without duration.
    fn keys(key_times: &[f32], d: f32) -> Option<Self> {
        if !(d > 0.0 && d.is_finite()) {
            return None;
        }
        let mut times: Vec<f32> = key_times.iter().copied().filter(|&t| t > 0.0 && t < d).collect();
        times.extend([0.0, d]);
        times.sort_by(f32::total_cmp);
        times.dedup_by(|later, kept| *later - *kept <= 1e-5);
        if let Some(last) = times.last_mut() {
            *last = d;
        }
        if times.len() < 2 {
            return None;
        }
        Some(Self { rate: (times.len() - 1) as f32 / d, times, table: true })
    }

    fn frames(&self) -> usize {
        self.times.len()
    }

    /// A subset of `base`'s frames (its first and last kept) from which
    /// every track, interpolated linearly (held for `STEP`), comes
    /// within `tolerance` of its exact value at every dropped frame, in
    /// shell displacement ([`Lever`]): frames where every track moves in a
    /// straight line are left out (ACL's frame stripping, decided by error
    /// instead of by a budget). A dense resample of sparse keys keeps the
    /// frames at and around the source's keys. Spans are at most
    /// [`MAX_FRAME_SPAN`] frames. `tracks` are the clip's exact tracks at
    /// `base`'s frames ([`exact_tracks`]). `None` when it would keep more
    /// than 85 % of the frames. Not for a clip with a cubic-spline track
    /// (linear frames at its keys do not follow it).
    fn reduced(base: &Grid, tracks: &[Track], lever: &Lever, tolerance: f32) -> Option<Self> {
        let n = base.frames();
        if n < 3 {
            return None;
        }
        // The value of `t` at frame `r` from frames `a` and `b` alone.
        let between = |t: &Track, a: usize, b: usize, r: usize| -> [f32; 4] {
            let (va, vb) = (t.frames[a], t.frames[b]);
            if t.entry.step {
                return va;
            }
            let alpha = (base.times[r] - base.times[a]) / (base.times[b] - base.times[a]);
            let s = if t.entry.property == TrackProperty::Rotation && (0..4).map(|c| va[c] * vb[c]).sum::<f32>() < 0.0 { -1.0 } else { 1.0 };
            let mut v = [0.0; 4];
            for c in 0..4 {
                v[c] = va[c] + (s * vb[c] - va[c]) * alpha;
            }
            if t.entry.property == TrackProperty::Rotation {
                let len = v.iter().map(|x| x * x).sum::<f32>().sqrt();
                if len > 0.0 {
                    v.iter_mut().for_each(|x| *x /= len);
                }
            }
            v
        };
        let spans = |a: usize, b: usize| tracks.iter().all(|t| (a + 1..b).all(|r| lever.deviation(&t.entry, between(t, a, b, r), t.frames[r]) <= tolerance));
        let mut kept = vec![0];
        let mut anchor = 0;
        for i in 1..n - 1 {
            // Frame i stays out while the span from the anchor to the next frame holds.
            if i + 1 - anchor > MAX_FRAME_SPAN || !spans(anchor, i + 1) {
                kept.push(i);
                anchor = i;
            }
        }
        kept.push(n - 1);
        if kept.len() * 100 > n * 85 {
            return None;
        }
        let times: Vec<f32> = kept.iter().map(|&i| base.times[i]).collect();
        // The last frame sits at the clip's end.
        let duration = times[times.len() - 1];
        Some(Self { rate: (times.len() - 1) as f32 / duration, times, table: true })
    }
}

/// The most frames [`Grid::reduced`] lets one span (so a held pose still
/// gets a frame now and then, and the search stays linear in the frames).
const MAX_FRAME_SPAN: usize = 64;

/// Everything [`assemble`] packs into a clip.
struct Plan {
    grid: Grid,
    frame_count: usize,
    constants: Vec<ConstantTrack>,
    tracks: Vec<Track>,
    rotation_count: usize,
    translation_count: usize,
    /// Segment-major, one per segment × track.
    segment_tracks: Vec<SegmentTrack>,
    /// The cubic-spline tracks kept as Hermite keys (none unless asked for).
    splines: Option<Box<Splines>>,
}

fn segment_count(frames: usize) -> usize {
    frames.div_ceil(FRAMES_PER_SEGMENT)
}

fn frame_count_for(duration: f32, rate: f32) -> usize {
    if duration <= 0.0 {
        1
    } else {
        ((duration * rate - 1e-3).ceil() as usize).max(1) + 1
    }
}

fn frame_time(i: usize, frames: usize, rate: f32, duration: f32) -> f32 {
    if i + 1 >= frames {
        duration
    } else {
        i as f32 / rate
    }
}

/// The smallest integer rate (1..=max) whose grid holds every key time.
fn key_grid_rate(key_times: &[f32], max_rate: f32) -> Option<f32> {
    (1..=max_rate as u32).map(|r| r as f32).find(|&r| {
        key_times.iter().all(|&t| {
            let x = t as f64 * r as f64;
            (x - x.round()).abs() <= 2e-3
        })
    })
}

/// Whether a track of `clip` is stored as frames: every track, or with
/// `splines` every track but the cubic-spline ones (kept as Hermite keys).
fn has_frames(interpolation: Interpolation, splines: bool) -> bool {
    !(splines && interpolation == Interpolation::CubicSpline)
}

/// The headers of the tracks `clip` stores as frames ([`has_frames`]).
fn frame_headers<M: MathBackend>(clip: &Clip<M>, splines: bool) -> impl Iterator<Item = &crate::clip::TrackHeader> {
    clip.rotations.iter().chain(&clip.translations).chain(&clip.scales).filter(move |h| has_frames(h.interpolation, splines))
}

/// Whether `clip` has a cubic-spline track.
fn has_cubic_track<M: MathBackend>(clip: &Clip<M>) -> bool {
    frame_headers(clip, false).any(|h| h.interpolation == Interpolation::CubicSpline)
}

/// The key times of the tracks `clip` stores as frames ([`has_frames`]).
fn frame_key_times<M: MathBackend>(clip: &Clip<M>, splines: bool) -> Vec<f32> {
    if !splines {
        return clip.times.clone();
    }
    frame_headers(clip, splines).flat_map(|h| h.times(&clip.times).iter().copied()).collect()
}

/// The exact frames at `times` of every track of `clip` stored as frames
/// ([`has_frames`]), w-positive rotations.
fn exact_tracks<M: MathBackend>(clip: &Clip<M>, times: &[f32], splines: bool) -> Vec<Track> {
    let mut out = Vec::new();
    let entry = |joint: u16, property, step| AnimatedTrack { joint, property, step, keep_norm: false, dropped: 3, min: [0.0; 3], extent: [0.0; 3] };
    for h in clip.rotations.iter().filter(|h| has_frames(h.interpolation, splines)) {
        let mut cursor = 0;
        // Only key values count (cubic tangents are not rotations).
        let per_key = h.interpolation.values_per_key();
        let keep_norm = h.values(&clip.quat_values).iter().skip(per_key / 2).step_by(per_key).any(|&q| {
            let q = M::quat_to_array(q);
            ((q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt() - 1.0).abs() > 1e-4
        });
        let f = times
            .iter()
            .map(|&t| {
                let q = M::quat_to_array(sample_quat::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.quat_values), t, &mut cursor));
                let n = if keep_norm { 1.0 } else { (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt() };
                let s = if q[3] < 0.0 { -1.0 / n } else { 1.0 / n };
                [q[0] * s, q[1] * s, q[2] * s, q[3] * s]
            })
            .collect();
        let mut e = entry(h.joint, TrackProperty::Rotation, h.interpolation == crate::Interpolation::Step);
        e.keep_norm = keep_norm;
        out.push(Track { entry: e, frames: f });
    }
    for (headers, property) in [(&clip.translations, TrackProperty::Translation), (&clip.scales, TrackProperty::Scale)] {
        for h in headers.iter().filter(|h| has_frames(h.interpolation, splines)) {
            let mut cursor = 0;
            let f = times
                .iter()
                .map(|&t| {
                    let v = M::vec3_to_array(sample_vec3::<M>(h.interpolation, h.times(&clip.times), h.values(&clip.vec3_values), t, &mut cursor));
                    [v[0], v[1], v[2], 0.0]
                })
                .collect();
            out.push(Track { entry: entry(h.joint, property, h.interpolation == crate::Interpolation::Step), frames: f });
        }
    }
    out
}

/// Chooses the component rotation track `t` does not store: the one whose
/// smallest magnitude over its frames is largest (see
/// [`AnimatedTrack::dropped`]; `w` unless another is larger by a margin),
/// then puts every frame on the hemisphere where it is `>= 0` and stores
/// the other three first, in order (`t.frames` arrive as `x, y, z, w`).
fn drop_largest_component(t: &mut Track) {
    let smallest = |c: usize| t.frames.iter().map(|f| f[c].abs()).fold(f32::INFINITY, f32::min);
    let mut dropped = 3;
    let mut best = smallest(3);
    for c in 0..3 {
        // Rebuilding a component of magnitude m scales the error by about
        // 1 / m: only worth a change when it is clearly larger.
        let m = smallest(c);
        if m > 1.25 * best && m > best + 0.05 {
            (dropped, best) = (c, m);
        }
    }
    if dropped == 3 {
        return;
    }
    t.entry.dropped = dropped as u8;
    for f in &mut t.frames {
        let s = if f[dropped] < 0.0 { -1.0 } else { 1.0 };
        let mut out = [0.0; 4];
        let mut i = 0;
        for (c, &v) in f.iter().enumerate() {
            if c != dropped {
                out[i] = s * v;
                i += 1;
            }
        }
        out[3] = s * f[dropped];
        *f = out;
    }
}

/// Per-joint distances used by the bit-rate estimates: `reach` (shell plus
/// the farthest descendant, model space) and the parent's largest scale.
struct Lever {
    reach: Vec<f32>,
    parent_scale: Vec<f32>,
}

impl Lever {
    fn of<M: MathBackend>(skeleton: &Skeleton<M>, shells: &[f32]) -> Result<Self, JobError> {
        let n = skeleton.joint_count();
        let mut model = vec![M::mat4_identity(); n];
        LocalToModelJob { skeleton, input: skeleton.rest_pose(), output: &mut model }.run()?;
        let m: Vec<[f32; 16]> = model.iter().map(M::mat4_to_cols_array).collect();
        let mut reach = shells.to_vec();
        let mut parent_scale = vec![1.0; n];
        for j in (0..n).rev() {
            if let Some(p) = skeleton.parent(j) {
                let d = ((m[j][12] - m[p][12]).powi(2) + (m[j][13] - m[p][13]).powi(2) + (m[j][14] - m[p][14]).powi(2)).sqrt();
                reach[p] = reach[p].max(reach[j] + d);
                let col = |c: usize| (m[p][4 * c].powi(2) + m[p][4 * c + 1].powi(2) + m[p][4 * c + 2].powi(2)).sqrt();
                parent_scale[j] = col(0).max(col(1)).max(col(2));
            }
        }
        Ok(Self { reach, parent_scale })
    }

    /// Shell displacement between two values `a` and `b` of `track`
    /// (rotations as `x, y, z, w` on either hemisphere).
    fn deviation(&self, track: &AnimatedTrack, a: [f32; 4], b: [f32; 4]) -> f32 {
        let j = track.joint as usize;
        if track.property == TrackProperty::Rotation {
            let dot: f32 = (0..4).map(|c| a[c] * b[c]).sum();
            let s = if dot < 0.0 { -1.0 } else { 1.0 };
            let d = (0..4).map(|c| (a[c] - s * b[c]).powi(2)).sum::<f32>().sqrt();
            2.0 * d * self.reach[j]
        } else {
            let d = (0..3).map(|c| (a[c] - b[c]).powi(2)).sum::<f32>().sqrt();
            d * if track.property == TrackProperty::Translation { self.parent_scale[j] } else { self.reach[j] }
        }
    }

    /// Shell displacement caused by a component error of `error` on `track`.
    fn displacement(&self, track: &AnimatedTrack, error: f32) -> f32 {
        let j = track.joint as usize;
        let e = error * 3f32.sqrt();
        match track.property {
            TrackProperty::Rotation => 2.0 * e * self.reach[j],
            TrackProperty::Translation => e * self.parent_scale[j],
            TrackProperty::Scale => e * self.reach[j],
        }
    }

    /// The estimated shell displacement of `track` stored as `st`.
    fn estimate(&self, track: &AnimatedTrack, st: SegmentTrack) -> f32 {
        if st.bits == RAW_BITS {
            return 0.0;
        }
        let levels = if st.bits == 0 { 1.0 } else { ((1u32 << st.bits) - 1) as f32 };
        let step = (0..3).map(|c| track.extent[c] * st.range_extent[c] as f32 / 255.0 / levels).fold(0.0, f32::max);
        self.displacement(track, 0.5 * step)
    }
}

fn quantize(track: &AnimatedTrack, st: SegmentTrack, c: usize, v: f32) -> u32 {
    if st.bits == 0 || track.extent[c] == 0.0 || st.range_extent[c] == 0 {
        return 0;
    }
    let max_q = (1u32 << st.bits) - 1;
    let u = (v - track.min[c]) / track.extent[c] * 255.0;
    let x = (u - st.range_min[c] as f32) / st.range_extent[c] as f32 * max_q as f32;
    let q = x.round().clamp(0.0, max_q as f32) as u32;
    // Keep whichever neighbour decodes closest (float rounding).
    [q.saturating_sub(1), q, (q + 1).min(max_q)]
        .into_iter()
        .min_by(|&a, &b| (dequantize(track, st, c, a) - v).abs().total_cmp(&(dequantize(track, st, c, b) - v).abs()))
        .unwrap_or(q)
}

/// Little-endian bit packer.
struct BitWriter {
    bytes: Vec<u8>,
    bit: u64,
}

impl BitWriter {
    fn push(&mut self, value: u32, bits: u32) {
        for b in 0..bits {
            let byte = (self.bit >> 3) as usize;
            if byte >= self.bytes.len() {
                self.bytes.push(0);
            }
            if (value >> b) & 1 != 0 {
                self.bytes[byte] |= 1 << (self.bit & 7);
            }
            self.bit += 1;
        }
    }
}

/// Packs a plan into a clip (without events and curves: what the error
/// measurement samples).
fn assemble<M: MathBackend>(source: &Clip<M>, plan: &Plan) -> CompressedClip {
    let n = plan.tracks.len();
    let mut writer = BitWriter { bytes: Vec::new(), bit: 0 };
    let mut segments = Vec::with_capacity(segment_count(plan.frame_count));
    for s in 0..segment_count(plan.frame_count) {
        let sts = &plan.segment_tracks[s * n..(s + 1) * n];
        let frame_bits: u32 = sts.iter().zip(&plan.tracks).map(|(st, t)| st.components(t.entry.property) * st.bits as u32).sum();
        // At most 2^32 bits: `compress_clip_with_shells` refuses longer clips.
        segments.push(Segment { bit_offset: u32::try_from(writer.bit).unwrap_or(u32::MAX), frame_bits });
        for f in s * FRAMES_PER_SEGMENT..((s + 1) * FRAMES_PER_SEGMENT).min(plan.frame_count) {
            for (st, t) in sts.iter().zip(&plan.tracks) {
                let v = t.frames[f];
                if st.bits == RAW_BITS {
                    for &x in v.iter().take(st.components(t.entry.property) as usize) {
                        writer.push(x.to_bits(), 32);
                    }
                } else if st.bits > 0 {
                    for (c, &x) in v.iter().take(3).enumerate() {
                        writer.push(quantize(&t.entry, *st, c, x), st.bits as u32);
                    }
                }
            }
        }
    }
    let mut data = writer.bytes;
    data.resize(data.len() + DATA_PADDING, 0);
    data.shrink_to_fit();
    let tracks: Vec<AnimatedTrack> = plan.tracks.iter().map(|t| t.entry).collect();
    // The plan keeps sampling order by construction.
    let (groups, lane_segments) = lanes::lay_out(&tracks, plan.rotation_count, plan.translation_count, &plan.segment_tracks).unwrap_or_default();
    CompressedClip {
        id: super::ClipIdentity::next(),
        name: source.name.as_str().into(),
        duration_seconds: source.duration_seconds,
        joint_count: source.joint_count,
        sample_rate_hz: plan.grid.rate,
        frame_count: plan.frame_count as u32,
        frame_times: if plan.grid.table { plan.grid.times.as_slice().into() } else { Box::default() },
        additive: source.additive,
        loop_mode: source.loop_mode,
        constants: plan.constants.as_slice().into(),
        groups: groups.into(),
        track_count: n as u32,
        rotation_count: plan.rotation_count as u16,
        translation_count: plan.translation_count as u16,
        segments: segments.into(),
        lane_segments: lane_segments.into(),
        data: data.into(),
        // Events and curves do not change what is measured: the final clip
        // gets them once ([`with_events_and_curves`]).
        events: Box::default(),
        curves: Box::default(),
        splines: plan.splines.clone(),
    }
}

/// `compressed` with `source`'s events, and its curves with constant ones
/// cut to one key (lossless; see the module docs).
fn with_events_and_curves<M: MathBackend>(mut compressed: CompressedClip, source: &Clip<M>) -> CompressedClip {
    compressed.events = source.events.as_slice().into();
    compressed.curves = FloatCurve::without_constant_keys(&source.curves).into();
    compressed
}

/// Sets each track's clip range and each segment's 8-bit ranges.
fn set_ranges(plan: &mut Plan) {
    let n = plan.tracks.len();
    let segments = segment_count(plan.frame_count);
    plan.segment_tracks = vec![SegmentTrack::default(); segments * n];
    for (k, t) in plan.tracks.iter_mut().enumerate() {
        for c in 0..3 {
            let (lo, hi) = t.frames.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(v[c]), hi.max(v[c])));
            t.entry.min[c] = lo;
            t.entry.extent[c] = (hi - lo).max(0.0);
        }
        for s in 0..segments {
            let st = &mut plan.segment_tracks[s * n + k];
            for c in 0..3 {
                if t.entry.extent[c] == 0.0 {
                    continue;
                }
                let frames = &t.frames[s * FRAMES_PER_SEGMENT..((s + 1) * FRAMES_PER_SEGMENT).min(plan.frame_count)];
                let u = |v: f32| (v - t.entry.min[c]) / t.entry.extent[c] * 255.0;
                let (lo, hi) = frames.iter().fold((f32::INFINITY, f32::NEG_INFINITY), |(lo, hi), v| (lo.min(u(v[c])), hi.max(u(v[c]))));
                let lo = lo.floor().clamp(0.0, 255.0);
                let hi = hi.ceil().clamp(lo, 255.0);
                st.range_min[c] = lo as u8;
                st.range_extent[c] = (hi - lo) as u8;
            }
        }
    }
}

fn next_rate(bits: u8) -> u8 {
    BIT_RATES.iter().copied().find(|&b| b > bits).unwrap_or(RAW_BITS)
}

fn previous_rate(bits: u8) -> Option<u8> {
    BIT_RATES.iter().rev().copied().find(|&b| b < bits)
}

/// The exact frames and test times of one candidate rate.
struct Checks {
    times: Vec<f32>,
    exact: Vec<Vec<ShellFrame>>,
    /// Test-time indices per segment (by the segment of the earlier frame).
    by_segment: Vec<Vec<usize>>,
    /// Per test time: the segment of the later frame when it differs.
    later_segment: Vec<Option<usize>>,
}

impl Checks {
    fn new<M: MathBackend>(source: &Clip<M>, skeleton: &Skeleton<M>, grid: &Grid) -> Result<Self, JobError> {
        let d = source.duration_seconds;
        let times = test_times(source, grid.times.iter().copied());
        let exact = exact_frames(source, skeleton, &times)?;
        let frame_times = if grid.table { grid.times.as_slice().into() } else { Box::default() };
        let probe = CompressedClip { sample_rate_hz: grid.rate, frame_count: grid.frames() as u32, frame_times, duration_seconds: d, ..empty_clip() };
        let mut by_segment = vec![Vec::new(); segment_count(grid.frames())];
        let mut later_segment = Vec::with_capacity(times.len());
        for (i, &t) in times.iter().enumerate() {
            let (f0, f1, _) = probe.frames_at(t);
            let (s0, s1) = (f0 / FRAMES_PER_SEGMENT, f1 / FRAMES_PER_SEGMENT);
            by_segment[s0].push(i);
            later_segment.push((s1 != s0).then_some(s1));
        }
        Ok(Self { times, exact, by_segment, later_segment })
    }
}

fn empty_clip() -> CompressedClip {
    CompressedClip {
        id: super::ClipIdentity::next(),
        name: Box::default(),
        duration_seconds: 0.0,
        joint_count: 0,
        sample_rate_hz: 1.0,
        frame_count: 1,
        frame_times: Box::default(),
        additive: false,
        loop_mode: crate::LoopMode::Once,
        constants: Box::default(),
        groups: Box::default(),
        track_count: 0,
        rotation_count: 0,
        translation_count: 0,
        segments: Box::default(),
        lane_segments: Box::default(),
        data: Box::default(),
        events: Box::default(),
        curves: Box::default(),
        splines: None,
    }
}

fn order(p: TrackProperty) -> u8 {
    match p {
        TrackProperty::Rotation => 0,
        TrackProperty::Translation => 1,
        TrackProperty::Scale => 2,
    }
}

/// Every track of `clip` at `grid`'s frames, stored raw (with `splines`,
/// the cubic-spline ones as Hermite keys instead).
fn raw_plan<M: MathBackend>(clip: &Clip<M>, grid: &Grid, splines: bool) -> Plan {
    let tracks = exact_tracks(clip, &grid.times, splines);
    let rotation_count = tracks.iter().filter(|t| t.entry.property == TrackProperty::Rotation).count();
    let translation_count = tracks.iter().filter(|t| t.entry.property == TrackProperty::Translation).count();
    let (grid, frame_count) = (grid.clone(), grid.frames());
    let splines = if splines { Some(Box::new(Splines::from_clip(clip))).filter(|s| !s.tracks.is_empty()) } else { None };
    let mut plan = Plan { grid, frame_count, constants: Vec::new(), tracks, rotation_count, translation_count, segment_tracks: Vec::new(), splines };
    set_ranges(&mut plan);
    for st in &mut plan.segment_tracks {
        st.bits = RAW_BITS;
    }
    plan
}

/// The measured error of `clip` at `grid`'s frames stored raw.
fn raw_error<M: MathBackend>(
    clip: &Clip<M>,
    skeleton: &Skeleton<M>,
    shell: &[f32],
    measurer: &mut Measurer<M>,
    grid: &Grid,
    splines: bool,
) -> Result<f32, JobError> {
    let plan = raw_plan(clip, grid, splines);
    let checks = Checks::new(clip, skeleton, grid)?;
    let compressed = assemble(clip, &plan);
    let mut per_joint = vec![0.0; skeleton.joint_count()];
    Ok(measurer.measure(skeleton, &compressed, &checks.times, &checks.exact, 0..checks.times.len(), shell, &mut per_joint)?.max_error_m)
}

/// Compresses `clip` (built for `skeleton`) within `settings`' error bound.
///
/// Steps: choose the frame rate (the key grid, a lower rate if it meets half
/// the bound with raw frames, a doubled one while it does not); store
/// constant tracks once and drop those equal to the rest pose; give every
/// track in every segment the lowest bit rate its estimated error allows;
/// raise rates on the joints (and their ancestors) whose measured shell
/// error exceeds the bound; then lower each track's rate while the bound
/// holds. Returns the clip and a report with the measured worst error
/// (`precision_met` is false only if even raw frames miss the bound, e.g. a
/// clip faster than `max_rate_hz` can follow: its frames are then kept raw).
/// Frames sit at the source's key times instead of a uniform grid when
/// there are fewer of them and they meet half the bound raw; when the key
/// grid's raw frames meet the bound but not half of it, the clip is
/// compressed on both that grid and the doubled rate, and the smaller kept.
pub fn compress_clip<M: MathBackend>(
    clip: &Clip<M>,
    skeleton: &Skeleton<M>,
    settings: &CompressionSettings,
) -> Result<(CompressedClip, CompressionReport), CompressError> {
    compress_clip_with_shells(clip, skeleton, settings, &vec![settings.shell_distance_m; skeleton.joint_count()])
}

/// [`compress_clip`] with a shell distance per joint (`shells[j]`, model
/// units), e.g. the farthest skinned vertex of each joint
/// ([`crate::gltf::shell_distances`]), so that vertices far from their
/// joint stay within the bound too; `settings.shell_distance_m` is unused.
///
/// Validation: as [`compress_clip`], and `shells` has one finite, positive
/// distance per joint.
pub fn compress_clip_with_shells<M: MathBackend>(
    clip: &Clip<M>,
    skeleton: &Skeleton<M>,
    settings: &CompressionSettings,
    shells: &[f32],
) -> Result<(CompressedClip, CompressionReport), CompressError> {
    if shells.len() != skeleton.joint_count() {
        return Err(CompressError::Job(JobError::LengthMismatch { what: "shell distances", actual: shells.len(), expected: skeleton.joint_count() }));
    }
    if let Some(&bad) = shells.iter().find(|d| !d.is_finite() || **d <= 0.0) {
        return Err(CompressError::BadSettings { what: "shell distances", value: bad });
    }
    if clip.joint_count() != skeleton.joint_count() {
        return Err(CompressError::SkeletonMismatch { clip: clip.name.clone(), clip_joints: clip.joint_count(), skeleton_joints: skeleton.joint_count() });
    }
    let s = settings;
    for (what, value) in
        [("precision_m", s.precision_m), ("shell_distance_m", s.shell_distance_m), ("fallback_rate_hz", s.fallback_rate_hz), ("max_rate_hz", s.max_rate_hz)]
    {
        if !value.is_finite() || value <= 0.0 {
            return Err(CompressError::BadSettings { what, value });
        }
    }
    if s.max_rate_hz > 10_000.0 {
        return Err(CompressError::BadSettings { what: "max_rate_hz", value: s.max_rate_hz });
    }
    if s.fallback_rate_hz > s.max_rate_hz {
        return Err(CompressError::BadSettings { what: "fallback_rate_hz", value: s.fallback_rate_hz });
    }
    let duration = clip.duration_seconds;
    // Segment offsets are 32-bit: refuse a clip whose raw frames at the
    // highest rate (or at every key) could pass 2^32 bits.
    let most_frames = ((duration as f64 * s.max_rate_hz as f64).ceil() as u64).max(clip.times.len() as u64) + 2;
    if most_frames.saturating_mul(clip.track_count() as u64).saturating_mul(128) > u32::MAX as u64 {
        return Err(CompressError::TooLarge { clip: clip.name.clone(), frames: most_frames, tracks: clip.track_count() });
    }
    let lever = Lever::of(skeleton, shells)?;
    let mut measurer = Measurer::new(skeleton);
    let frames = compress_in_form(clip, skeleton, s, shells, &lever, &mut measurer, false)?;
    if !has_cubic_track(clip) {
        return Ok(frames);
    }
    // Cubic-spline tracks as Hermite keys instead: kept when they meet the
    // bound and are smaller (or frames miss it).
    let splines = compress_in_form(clip, skeleton, s, shells, &lever, &mut measurer, true)?;
    let better = splines.1.precision_met && (!frames.1.precision_met || splines.0.memory_bytes() < frames.0.memory_bytes());
    Ok(if better { splines } else { frames })
}

/// [`compress_clip_with_shells`] after its checks, with every track stored
/// as frames, or with `splines` the cubic-spline tracks kept as Hermite keys.
#[allow(clippy::too_many_arguments)]
fn compress_in_form<M: MathBackend>(
    clip: &Clip<M>,
    skeleton: &Skeleton<M>,
    s: &CompressionSettings,
    shells: &[f32],
    lever: &Lever,
    measurer: &mut Measurer<M>,
    splines: bool,
) -> Result<(CompressedClip, CompressionReport), CompressError> {
    let precision = s.precision_m;
    let shell = shells;
    let duration = clip.duration_seconds;
    let key_times = frame_key_times(clip, splines);
    let frame_tracks = frame_headers(clip, splines).count();

    // 1. The frame rate: raw frames must meet half the bound.
    let animated = frame_tracks > 0 && duration > 0.0;
    let rate = if !animated {
        s.fallback_rate_hz
    } else {
        let grid = key_grid_rate(&key_times, s.max_rate_hz);
        let start = grid.unwrap_or(s.fallback_rate_hz);
        let mut lower: Vec<f32> = [10.0, 12.0, 15.0, 20.0, 24.0, 25.0, 30.0, 48.0, 50.0, 60.0, 120.0, start / 2.0, start / 3.0, start / 4.0]
            .into_iter()
            .filter(|&r| r >= 5.0 && r < start && r.fract() == 0.0)
            .collect();
        lower.sort_by(f32::total_cmp);
        lower.dedup();
        let mut chosen = None;
        for r in lower {
            if raw_error(clip, skeleton, shell, measurer, &Grid::uniform(duration, r), splines)? <= 0.5 * precision {
                chosen = Some(r);
                break;
            }
        }
        match chosen {
            Some(r) => r,
            None => {
                let mut r = start;
                while r * 2.0 <= s.max_rate_hz && raw_error(clip, skeleton, shell, measurer, &Grid::uniform(duration, r), splines)? > 0.5 * precision {
                    r *= 2.0;
                }
                r
            }
        }
    };

    // Frames at the source's key times instead, when there are fewer of them
    // (keys off any grid the rate allows: a 0.2 s gap in a 24 Hz clip) and
    // they meet half the bound as well.
    let uniform = Grid::uniform(duration, rate);
    let grid = match Grid::keys(&key_times, duration) {
        Some(keys) if animated && keys.frames() < uniform.frames() && raw_error(clip, skeleton, shell, measurer, &keys, splines)? <= 0.5 * precision => keys,
        _ => uniform,
    };
    // Whether raw (32-bit) frames on this grid meet the bound at all: when
    // they do not (a cubic-spline track bending faster than linear frames at
    // the highest rate follow, a bound below what f32 frames hold through
    // the hierarchy), no choice of bit rates can, so the search for them is
    // skipped, the frames stay raw and the clip is reported as missing the
    // bound.
    let reachable = !animated || raw_error(clip, skeleton, shell, measurer, &grid, splines)? <= precision;
    let chosen = compress_on_grid(clip, skeleton, precision, shells, lever, measurer, &grid, reachable, splines)?;
    // The key grid's own frames may cost fewer bytes although their raw
    // error leaves less than half the bound to quantisation (the rate search
    // above doubled the rate): compress on both and keep the smaller.
    let key_grid =
        key_grid_rate(&key_times, s.max_rate_hz).filter(|&r| animated && reachable && !grid.table && r < grid.rate).map(|r| Grid::uniform(duration, r));
    let mut chosen = chosen;
    if let Some(key_grid) = key_grid {
        if raw_error(clip, skeleton, shell, measurer, &key_grid, splines)? <= precision {
            let other = compress_on_grid(clip, skeleton, precision, shells, lever, measurer, &key_grid, true, splines)?;
            if other.1.precision_met && other.0.memory_bytes() < chosen.0.memory_bytes() {
                chosen = other;
            }
        }
    }
    // Fewer frames: those where every track moves in a straight line left
    // out (dense resamples, holds), when raw frames still meet half the
    // bound (tighter per-track tolerances are tried if not).
    // (Linear frames at a cubic spline's keys do not follow it.)
    let cubic_frames = !splines && has_cubic_track(clip);
    if animated && reachable && !cubic_frames {
        let tracks = exact_tracks(clip, &grid.times, splines);
        for tolerance in [0.5 * precision, 0.25 * precision, 0.1 * precision] {
            let Some(reduced) = Grid::reduced(&grid, &tracks, lever, tolerance) else { break };
            if raw_error(clip, skeleton, shell, measurer, &reduced, splines)? <= 0.5 * precision {
                let other = compress_on_grid(clip, skeleton, precision, shells, lever, measurer, &reduced, true, splines)?;
                if other.1.precision_met && other.0.memory_bytes() < chosen.0.memory_bytes() {
                    chosen = other;
                }
                break;
            }
        }
    }
    Ok(chosen)
}

/// Steps 2 to 5 of [`compress_clip_with_shells`] on the frames of `grid`.
#[allow(clippy::too_many_arguments)]
fn compress_on_grid<M: MathBackend>(
    clip: &Clip<M>,
    skeleton: &Skeleton<M>,
    precision: f32,
    shell: &[f32],
    lever: &Lever,
    measurer: &mut Measurer<M>,
    grid: &Grid,
    reachable: bool,
    splines: bool,
) -> Result<(CompressedClip, CompressionReport), CompressError> {
    let joints = skeleton.joint_count();
    // 2. Constant and rest-pose tracks.
    let mut plan = raw_plan(clip, grid, splines);
    let rest = skeleton.rest_pose();
    let tolerance = precision / 20.0;
    let mut kept = Vec::new();
    let mut dropped = 0;
    for t in std::mem::take(&mut plan.tracks) {
        let first = t.frames[0];
        let deviation = |a: [f32; 4], b: [f32; 4]| lever.deviation(&t.entry, a, b);
        if t.frames.iter().all(|&f| deviation(f, first) <= tolerance) {
            let j = t.entry.joint as usize;
            let default = match (t.entry.property, clip.additive) {
                (TrackProperty::Rotation, true) => [0.0, 0.0, 0.0, 1.0],
                (_, true) if t.entry.property == TrackProperty::Translation => [0.0; 4],
                (_, true) => [1.0, 1.0, 1.0, 0.0],
                (TrackProperty::Rotation, false) => M::quat_to_array(rest[j].rotation),
                (TrackProperty::Translation, false) => {
                    let v = M::vec3_to_array(rest[j].translation);
                    [v[0], v[1], v[2], 0.0]
                }
                (TrackProperty::Scale, false) => {
                    let v = M::vec3_to_array(rest[j].scale);
                    [v[0], v[1], v[2], 0.0]
                }
            };
            if deviation(first, default) <= tolerance {
                dropped += 1;
            } else {
                plan.constants.push(ConstantTrack { joint: t.entry.joint, property: t.entry.property, value: first });
            }
        } else {
            kept.push(t);
        }
    }
    for t in kept.iter_mut().filter(|t| t.entry.property == TrackProperty::Rotation && !t.entry.keep_norm) {
        drop_largest_component(t);
    }
    kept.sort_by_key(|t| (order(t.entry.property), t.entry.joint));
    plan.rotation_count = kept.iter().filter(|t| t.entry.property == TrackProperty::Rotation).count();
    plan.translation_count = kept.iter().filter(|t| t.entry.property == TrackProperty::Translation).count();
    plan.tracks = kept;
    set_ranges(&mut plan);
    let n = plan.tracks.len();
    let segments = segment_count(plan.frame_count);

    // 3. Initial bit rates from the estimates (raw everywhere when even raw
    //    frames miss the bound: the closest these frames can come).
    for s in 0..segments {
        for k in 0..n {
            let st = &mut plan.segment_tracks[s * n + k];
            st.bits = 0;
            if plan.tracks[k].entry.keep_norm || !reachable {
                st.bits = RAW_BITS;
            }
            while st.bits != RAW_BITS && lever.estimate(&plan.tracks[k].entry, *st) > 0.5 * precision {
                st.bits = next_rate(st.bits);
            }
        }
    }

    // Tracks on each joint, for raising a violating joint's chain.
    let mut tracks_of_joint: Vec<Vec<usize>> = vec![Vec::new(); joints];
    for (k, t) in plan.tracks.iter().enumerate() {
        tracks_of_joint[t.entry.joint as usize].push(k);
    }
    let chain_tracks = |j: usize| -> Vec<usize> {
        let mut out = Vec::new();
        let mut joint = Some(j);
        while let Some(x) = joint {
            out.extend_from_slice(&tracks_of_joint[x]);
            joint = skeleton.parent(x);
        }
        out
    };
    // Raises, in segment `s`, the chain track of each violating joint with the largest estimate.
    let raise = |plan: &mut Plan, s: usize, per_joint: &[f32]| -> bool {
        let mut raised = vec![false; n];
        let mut any = false;
        for (j, &e) in per_joint.iter().enumerate() {
            if e <= precision {
                continue;
            }
            let best = chain_tracks(j).into_iter().filter(|&k| plan.segment_tracks[s * n + k].bits != RAW_BITS).max_by(|&a, &b| {
                let ea = lever.estimate(&plan.tracks[a].entry, plan.segment_tracks[s * n + a]);
                let eb = lever.estimate(&plan.tracks[b].entry, plan.segment_tracks[s * n + b]);
                ea.total_cmp(&eb)
            });
            if let Some(k) = best {
                if !raised[k] {
                    raised[k] = true;
                    let st = &mut plan.segment_tracks[s * n + k];
                    st.bits = next_rate(st.bits);
                    any = true;
                }
            }
        }
        any
    };

    let checks = Checks::new(clip, skeleton, &plan.grid)?;
    let mut per_joint = vec![0.0f32; joints];
    if n > 0 && reachable {
        // 4. Per segment: for each estimate budget, raise violators until the
        //    bound holds and keep the cheapest result; on small clips, then
        //    lower track by track while the bound holds.
        for s in 0..segments {
            let which = &checks.by_segment[s];
            let mut measure = |plan: &Plan, per_joint: &mut [f32]| -> Result<f32, JobError> {
                per_joint.fill(0.0);
                let compressed = assemble(clip, plan);
                Ok(measurer.measure(skeleton, &compressed, &checks.times, &checks.exact, which.iter().copied(), shell, per_joint)?.max_error_m)
            };
            let cost = |plan: &Plan| -> u64 {
                (0..n)
                    .map(|k| plan.segment_tracks[s * n + k].bits as u64 * plan.segment_tracks[s * n + k].components(plan.tracks[k].entry.property) as u64)
                    .sum()
            };
            let mut best: Option<(u64, Vec<SegmentTrack>)> = None;
            for budget in [8.0f32, 4.0, 2.0, 1.0, 0.5] {
                for k in 0..n {
                    let st = &mut plan.segment_tracks[s * n + k];
                    st.bits = if plan.tracks[k].entry.keep_norm { RAW_BITS } else { 0 };
                    while st.bits != RAW_BITS && lever.estimate(&plan.tracks[k].entry, *st) > budget * precision {
                        st.bits = next_rate(st.bits);
                    }
                }
                for _ in 0..n * BIT_RATES.len() {
                    if measure(&plan, &mut per_joint)? <= precision || !raise(&mut plan, s, &per_joint) {
                        break;
                    }
                }
                if measure(&plan, &mut per_joint)? <= precision {
                    let c = cost(&plan);
                    if best.as_ref().is_none_or(|(b, _)| c < *b) {
                        best = Some((c, plan.segment_tracks[s * n..(s + 1) * n].to_vec()));
                    }
                }
            }
            let Some((_, chosen)) = best else { continue };
            plan.segment_tracks[s * n..(s + 1) * n].copy_from_slice(&chosen);
            if n > 64 {
                continue;
            }
            let mut by_bits: Vec<usize> = (0..n).collect();
            by_bits.sort_by_key(|&k| std::cmp::Reverse(plan.segment_tracks[s * n + k].bits));
            for k in by_bits.into_iter().filter(|&k| !plan.tracks[k].entry.keep_norm) {
                while let Some(lower) = previous_rate(plan.segment_tracks[s * n + k].bits) {
                    let before = plan.segment_tracks[s * n + k].bits;
                    plan.segment_tracks[s * n + k].bits = lower;
                    if measure(&plan, &mut per_joint)? > precision {
                        plan.segment_tracks[s * n + k].bits = before;
                        break;
                    }
                }
            }
        }
        // 5. Whole clip: intervals that cross segments.
        for _ in 0..64 {
            let compressed = assemble(clip, &plan);
            let mut any = false;
            for s in 0..segments {
                per_joint.fill(0.0);
                let worst =
                    measurer.measure(skeleton, &compressed, &checks.times, &checks.exact, checks.by_segment[s].iter().copied(), shell, &mut per_joint)?;
                if worst.max_error_m > precision {
                    any |= raise(&mut plan, s, &per_joint);
                    let later: Vec<usize> = checks.by_segment[s].iter().filter_map(|&i| checks.later_segment[i]).collect();
                    if let Some(&l) = later.first() {
                        any |= raise(&mut plan, l, &per_joint);
                    }
                }
            }
            if !any {
                break;
            }
        }
    }
    let compressed = with_events_and_curves(assemble(clip, &plan), clip);
    debug_assert!(compressed.check_structure().is_ok());
    per_joint.fill(0.0);
    let error = measurer.measure(skeleton, &compressed, &checks.times, &checks.exact, 0..checks.times.len(), shell, &mut per_joint)?;
    let (bits, components) = plan
        .segment_tracks
        .iter()
        .enumerate()
        .map(|(i, st)| {
            (st.bits as u64 * st.components(plan.tracks[i % n.max(1)].entry.property) as u64, st.components(plan.tracks[i % n.max(1)].entry.property) as u64)
        })
        .fold((0u64, 0u64), |(b, c), (x, y)| (b + x, c + y));
    let report = CompressionReport {
        clip: clip.name.clone(),
        sample_rate_hz: plan.grid.rate,
        key_times: plan.grid.table,
        frame_count: plan.frame_count,
        animated_tracks: n,
        constant_tracks: plan.constants.len(),
        spline_tracks: plan.splines.as_ref().map_or(0, |s| s.tracks.len()),
        dropped_tracks: dropped,
        source_bytes: clip.memory_bytes(),
        compressed_bytes: compressed.memory_bytes(),
        error,
        precision_met: error.max_error_m <= precision,
        mean_bits: if components == 0 { 0.0 } else { bits as f32 / components as f32 },
    };
    Ok((compressed, report))
}

//! [`CompressedSamplingJob`]: samples a [`CompressedClip`] into a local pose,
//! four tracks at a time.
// Lane loops index several SoA arrays by lane on purpose.
#![allow(clippy::needless_range_loop)]

use super::lanes::{LaneSegment, TrackGroup, LANES};
use super::{AnimatedTrack, CompressedClip, SegmentTrack, FRAMES_PER_SEGMENT, RAW_BITS};
use crate::clip::TrackProperty;
use crate::job_error::JobError;
use crate::loop_mode::LoopMode;
use crate::math::{GlamBackend, Lanes, MathBackend, F4, SLERP_FOUR_TERMS_MIN_DOT, SLERP_SERIES_MIN_DOT, SLERP_U, SLERP_V};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// `1 / (2^bits - 1)` for every bit rate below 32 (index 0 unused).
const INV_LEVELS: [f32; 32] = {
    let mut t = [0.0f32; 32];
    let mut b = 1;
    while b < 32 {
        t[b] = 1.0 / ((1u64 << b) - 1) as f32;
        b += 1;
    }
    t
};

/// A track's decoding in one segment: `value = offset + scale × q`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Dequant {
    offset: [f32; 3],
    scale: [f32; 3],
}

impl Dequant {
    #[inline(always)]
    pub(crate) fn new(track: &AnimatedTrack, st: SegmentTrack) -> Self {
        // INV_LEVELS[0] is 0: a 0-bit component decodes to its offset, the
        // middle of the segment's range.
        let inv_levels = INV_LEVELS[st.bits as usize & 31];
        let half = if st.bits == 0 { 0.5 } else { 0.0 };
        let (mut offset, mut scale) = ([0.0f32; 3], [0.0f32; 3]);
        for c in 0..3 {
            let (lo, len) = (st.range_min[c] as f32, st.range_extent[c] as f32);
            let k = track.extent[c] * (1.0 / 255.0);
            offset[c] = track.min[c] + k * (lo + half * len);
            scale[c] = k * len * inv_levels;
        }
        Self { offset, scale }
    }
}

/// The value of component `c` stored as `q` at `st`'s bit rate (not raw).
#[inline(always)]
pub(crate) fn dequantize(track: &AnimatedTrack, st: SegmentTrack, c: usize, q: u32) -> f32 {
    let d = Dequant::new(track, st);
    d.offset[c] + d.scale[c] * q as f32
}

/// Eight bytes from `bit`'s byte on, shifted so bit `bit` is bit 0 (zeros
/// past the end; the packed data is padded so a valid clip never gets there).
#[inline(always)]
fn word(data: &[u8], bit: u64) -> u64 {
    let byte = (bit >> 3) as usize;
    let w = data.get(byte..byte.wrapping_add(8)).and_then(|s| <[u8; 8]>::try_from(s).ok()).map_or(0, u64::from_le_bytes);
    w >> (bit & 7)
}

/// A group's decoding in one segment, per component and lane:
/// `value = offset + scale × q` (the lane-wise [`Dequant`]).
#[derive(Clone, Copy)]
struct LaneDequant {
    offset: [F4; 3],
    scale: [F4; 3],
}

impl LaneDequant {
    #[inline(always)]
    fn new(group: &TrackGroup, ls: &LaneSegment) -> Self {
        let b = ls.bits;
        let inv_levels =
            F4::new(INV_LEVELS[b[0] as usize & 31], INV_LEVELS[b[1] as usize & 31], INV_LEVELS[b[2] as usize & 31], INV_LEVELS[b[3] as usize & 31]);
        let half = F4::new((b[0] == 0) as u8 as f32 * 0.5, (b[1] == 0) as u8 as f32 * 0.5, (b[2] == 0) as u8 as f32 * 0.5, (b[3] == 0) as u8 as f32 * 0.5);
        let (mut offset, mut scale) = ([F4::splat(0.0); 3], [F4::splat(0.0); 3]);
        for c in 0..3 {
            let (lo, len) = (F4::from_u8(ls.range_min[c]), F4::from_u8(ls.range_extent[c]));
            let k = F4::from_array(group.extent[c]) * F4::splat(1.0 / 255.0);
            offset[c] = F4::from_array(group.min[c]) + k * (lo + half * len);
            scale[c] = k * len * inv_levels;
        }
        Self { offset, scale }
    }
}

/// Where a frame's bits start, and its segment.
#[derive(Clone, Copy)]
struct FrameAt {
    segment: usize,
    bit: u64,
}

/// The two frames around a clip time, ready to decode any group of tracks
/// (in any order: each group knows where its bits start in a frame).
pub(crate) struct FramePair<'a> {
    clip: &'a CompressedClip,
    f0: FrameAt,
    f1: FrameAt,
    /// The frame indices of `f0` and `f1`.
    indices: [u32; 2],
    alpha: f32,
    step_alpha: f32,
}

impl<'a> FramePair<'a> {
    /// The frames around clip time `t` (already mapped onto the clip).
    #[inline]
    pub(crate) fn new(clip: &'a CompressedClip, t: f32) -> Self {
        let (f0, f1, alpha) = clip.frames_at(t);
        let at = |f: usize| {
            let s = f / FRAMES_PER_SEGMENT;
            let segment = clip.segments.get(s).copied().unwrap_or(super::Segment { bit_offset: 0, frame_bits: 0 });
            FrameAt { segment: s, bit: segment.bit_offset as u64 + (f - s * FRAMES_PER_SEGMENT) as u64 * segment.frame_bits as u64 }
        };
        Self { clip, f0: at(f0), f1: at(f1), indices: [f0 as u32, f1 as u32], alpha, step_alpha: if alpha >= 1.0 { 1.0 } else { 0.0 } }
    }

    /// Frame `which` (0: the one at or before the time, 1: the one after)
    /// of group `g`, decoded: components × lanes, rotations with `w`.
    #[inline(always)]
    pub(crate) fn decode_frame<const ROTATION: bool>(&self, g: usize, which: usize) -> [F4; 4] {
        let clip = self.clip;
        let at = if which == 0 { self.f0 } else { self.f1 };
        let mut out = [F4::ZERO; 4];
        let (Some(group), Some(ls)) = (clip.groups.get(g), clip.lane_segments.get(at.segment * clip.groups.len() + g)) else { return out };
        let has_w = decode::<ROTATION>(&clip.data, ls, &LaneDequant::new(group, ls), at.bit, &mut out);
        if ROTATION {
            out[3] = rebuild_w(&out, has_w);
            restore_order(&mut out, group.dropped_codes);
        }
        out
    }

    /// Per lane of `group`: the interpolation position (the step position
    /// for `STEP` tracks).
    #[inline(always)]
    fn alphas(&self, group: &TrackGroup) -> F4 {
        if group.step_mask == 0 {
            return F4::splat(self.alpha);
        }
        F4::splat(self.alpha).select_bits(group.step_mask, F4::splat(self.step_alpha))
    }

    /// Decodes group `g` at both frames into `a` and `b` (components ×
    /// lanes); returns the lanes of each that stored `w` (raw rotations).
    #[inline(always)]
    fn decode_pair<const ROTATION: bool>(&self, g: usize, a: &mut [F4; 4], b: &mut [F4; 4]) -> (u8, u8) {
        let clip = self.clip;
        let n = clip.groups.len();
        let (Some(group), Some(ls0)) = (clip.groups.get(g), clip.lane_segments.get(self.f0.segment * n + g)) else { return (0, 0) };
        let dq0 = LaneDequant::new(group, ls0);
        if self.f1.segment == self.f0.segment && u32::from_le_bytes(ls0.bits) & 0x2020_2020 == 0 {
            // The common case: both frames in one segment, no raw lane, each
            // frame's group bytes in one bounds-checked window: both frames'
            // bits extracted in one pass (same bit rates, same masks).
            let (first0, first1) = (self.f0.bit + ls0.bit_in_frame as u64, self.f1.bit + ls0.bit_in_frame as u64);
            let window = |first: u64| {
                let start = (first >> 3) as usize;
                clip.data.get(start..start.wrapping_add(GROUP_WINDOW)).and_then(|w| <&[u8; GROUP_WINDOW]>::try_from(w).ok())
            };
            if let (Some(w0), Some(w1)) = (window(first0), window(first1)) {
                let (q0, q1) = extract_pair(ls0.bits, first0 & 7, first1 & 7, w0, w1);
                for c in 0..3 {
                    a[c] = dq0.offset[c] + dq0.scale[c] * F4::from_i32(q0[c]);
                    b[c] = dq0.offset[c] + dq0.scale[c] * F4::from_i32(q1[c]);
                }
                return (0, 0);
            }
        }
        let aw = decode::<ROTATION>(&clip.data, ls0, &dq0, self.f0.bit, a);
        let bw = if self.f1.segment == self.f0.segment {
            decode::<ROTATION>(&clip.data, ls0, &dq0, self.f1.bit, b)
        } else {
            let Some(ls1) = clip.lane_segments.get(self.f1.segment * n + g) else { return (aw, 0) };
            decode::<ROTATION>(&clip.data, ls1, &LaneDequant::new(group, ls1), self.f1.bit, b)
        };
        (aw, bw)
    }

    /// Rotation group `g`, interpolated: `[x, y, z, w]` × lanes, unit length
    /// (lanes kept raw are interpolated as [`crate::SamplingJob`] does).
    #[inline(always)]
    pub(crate) fn rotations<M: MathBackend>(&self, g: usize) -> [F4; 4] {
        let zero = F4::splat(0.0);
        let (mut a, mut b) = ([zero; 4], [zero; 4]);
        let (a_has_w, b_has_w) = self.decode_pair::<true>(g, &mut a, &mut b);
        // Four tracks per instruction from here on.
        a[3] = rebuild_w(&a, a_has_w);
        b[3] = rebuild_w(&b, b_has_w);
        if let Some(group) = self.clip.groups.get(g) {
            restore_order(&mut a, group.dropped_codes);
            restore_order(&mut b, group.dropped_codes);
        }
        self.interpolate_rotations::<M>(g, &a, &b)
    }

    /// Rotation group `g` interpolated between its decoded frames `a` and
    /// `b` ([`FramePair::decode_frame`]): unit length (lanes kept raw are
    /// interpolated as [`crate::SamplingJob`] does).
    #[inline(always)]
    pub(crate) fn interpolate_rotations<M: MathBackend>(&self, g: usize, a: &[F4; 4], b: &[F4; 4]) -> [F4; 4] {
        let one = F4::splat(1.0);
        let Some(group) = self.clip.groups.get(g) else { return *a };
        let alpha = self.alphas(group);
        let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3];
        // Slerp, as glTF asks, by Eberly's series (`crate::math::slerp_weights`).
        let xm1 = dot.abs().min(one) - one;
        let d = one - alpha;
        let (t2, d2) = (alpha * alpha, d * d);
        let (mut ct, mut cd) = (one, one);
        // Frames at most 30° apart (the usual case) need four terms of the
        // series (`crate::math::SLERP_FOUR_TERMS_MIN_DOT`).
        let terms = if xm1.min_element() >= SLERP_FOUR_TERMS_MIN_DOT - 1.0 { 4 } else { 8 };
        for i in (0..terms).rev() {
            let (u, v) = (F4::splat(SLERP_U[i]), F4::splat(SLERP_V[i]));
            ct = one + (u * t2 - v) * xm1 * ct;
            cd = one + (u * d2 - v) * xm1 * cd;
        }
        let mut wt = dot.sign_of() * alpha * ct;
        let mut wd = d * cd;
        let far = dot.abs().lanes_below(SLERP_SERIES_MIN_DOT);
        if far != 0 {
            // Frames more than 120° apart (rare): trigonometric weights.
            for l in 0..LANES {
                if far & (1 << l) != 0 {
                    (wd[l], wt[l]) = crate::math::slerp_weights(dot[l], alpha[l]);
                }
            }
        }
        let mut r = [a[0] * wd + b[0] * wt, a[1] * wd + b[1] * wt, a[2] * wd + b[2] * wt, a[3] * wd + b[3] * wt];
        let inv = one / (r[0] * r[0] + r[1] * r[1] + r[2] * r[2] + r[3] * r[3]).sqrt();
        for component in &mut r {
            *component *= inv;
        }
        if group.keep_norm_mask != 0 {
            for l in 0..LANES {
                if group.keep_norm_mask & (1 << l) != 0 {
                    // Rare (invalid glTF): raw values, the exact sampler's rule.
                    let qa = M::quat(a[0][l], a[1][l], a[2][l], a[3][l]);
                    let qb = M::quat(b[0][l], b[1][l], b[2][l], b[3][l]);
                    let q = match alpha[l] {
                        x if x <= 0.0 => qa,
                        x if x >= 1.0 => qb,
                        x => M::quat_slerp(qa, qb, x),
                    };
                    for (c, v) in M::quat_to_array(q).into_iter().enumerate() {
                        r[c][l] = v;
                    }
                }
            }
        }
        r
    }

    /// Translation or scale group `g`, interpolated: `[x, y, z]` × lanes.
    #[inline(always)]
    pub(crate) fn vectors(&self, g: usize) -> [F4; 3] {
        let zero = F4::splat(0.0);
        let (mut a, mut b) = ([zero; 4], [zero; 4]);
        self.decode_pair::<false>(g, &mut a, &mut b);
        self.interpolate_vectors(g, &a, &b)
    }

    /// Translation or scale group `g` interpolated between its decoded
    /// frames `a` and `b`.
    #[inline(always)]
    pub(crate) fn interpolate_vectors(&self, g: usize, a: &[F4; 4], b: &[F4; 4]) -> [F4; 3] {
        let alpha = self.clip.groups.get(g).map_or(F4::ZERO, |group| self.alphas(group));
        [a[0] + (b[0] - a[0]) * alpha, a[1] + (b[1] - a[1]) * alpha, a[2] + (b[2] - a[2]) * alpha]
    }

    /// The frame indices of the two frames (at or before the time, after it).
    #[inline(always)]
    pub(crate) fn indices(&self) -> [u32; 2] {
        self.indices
    }
}

/// `w = sqrt(1 - x² - y² - z²)` lane-wise, except in the lanes of `has_w`
/// (raw rotations, rare), which stored theirs.
#[inline(always)]
fn rebuild_w(q: &[F4; 4], has_w: u8) -> F4 {
    let w = (F4::ONE - q[0] * q[0] - q[1] * q[1] - q[2] * q[2]).max(F4::ZERO).sqrt();
    if has_w == 0 {
        w
    } else {
        w.select_bits(has_w, q[3])
    }
}

/// Puts each lane's rebuilt component (`q[3]`, after the three stored ones
/// in `q[0..3]`) back at its place in `x, y, z, w`: lane `l` dropped
/// component `(dropped_codes >> 2l) + 3 & 3` ([`TrackGroup::dropped_codes`];
/// 0 everywhere, the usual case, changes nothing).
#[inline(always)]
fn restore_order(q: &mut [F4; 4], dropped_codes: u8) {
    if dropped_codes == 0 {
        return;
    }
    // Lane masks of the lanes that dropped x, y, z and w.
    let mut m = [0u8; 4];
    for l in 0..LANES {
        m[((((dropped_codes >> (2 * l)) & 3) + 3) & 3) as usize] |= 1 << l;
    }
    let [s0, s1, s2, d] = *q;
    q[0] = s0.select_bits(m[0], d);
    q[1] = s1.select_bits(m[1], d).select_bits(m[0], s0);
    q[2] = s2.select_bits(m[2], d).select_bits(m[0] | m[1], s1);
    q[3] = d.select_bits(!m[3] & 0xF, s2);
}

/// What a sampler decoded last for one instance of a compressed clip: two
/// frames of every group of tracks, dequantised (rotations with `w`), so
/// the next sample between the same frames only interpolates, and forward
/// (or reverse) playback decodes one new frame when it crosses into the next
/// one. The cursor cache of [`crate::soa::CompressedSoaSamplingJob`], as
/// [`crate::SamplingContext`] is [`crate::SamplingJob`]'s: one per playing
/// clip instance; bound to a clip on first use and reset automatically when
/// used with another. 2 × 64 bytes per group of four tracks.
#[derive(Clone, Debug, Default)]
pub struct CompressedSamplingContext {
    /// The clip the decoded frames belong to (0: none).
    clip: u64,
    /// The frame held by each slot (`u32::MAX`: none).
    frames: [u32; 2],
    /// Per group, per slot: components × lanes.
    decoded: Vec<[[F4; 4]; 2]>,
}

impl CompressedSamplingContext {
    /// An empty context (it gets room on first use).
    pub fn new() -> Self {
        Self::default()
    }
    /// A context with room for `clip` (no allocation when sampling it).
    pub fn for_clip(clip: &CompressedClip) -> Self {
        Self { clip: 0, frames: [u32::MAX; 2], decoded: vec![[[F4::ZERO; 4]; 2]; clip.groups.len()] }
    }
    /// Bytes of this context, heap included.
    pub fn memory_bytes(&self) -> usize {
        core::mem::size_of::<Self>() + self.decoded.capacity() * core::mem::size_of::<[[F4; 4]; 2]>()
    }
    /// Forgets the decoded frames (the next sample decodes both).
    pub fn invalidate(&mut self) {
        self.clip = 0;
        self.frames = [u32::MAX; 2];
    }

    /// Makes `frames`' two frames decoded for every group; returns the slot
    /// of each (the first may equal the second for a one-frame clip).
    pub(crate) fn decode(&mut self, frames: &FramePair<'_>) -> [usize; 2] {
        let clip = frames.clip;
        if self.clip != clip.id.0 || self.decoded.len() != clip.groups.len() {
            self.clip = clip.id.0;
            self.frames = [u32::MAX; 2];
            self.decoded.resize(clip.groups.len(), [[F4::ZERO; 4]; 2]);
        }
        let [rotation_groups, ..] = clip.group_counts();
        let mut slots = [usize::MAX; 2];
        for (which, frame) in frames.indices().into_iter().enumerate() {
            if let Some(s) = self.frames.iter().position(|&f| f == frame) {
                slots[which] = s;
            }
        }
        for which in 0..2 {
            if slots[which] != usize::MAX {
                continue;
            }
            // The slot the other frame does not use.
            let other = slots[1 - which];
            let slot = if other == 0 { 1 } else { 0 };
            for (g, decoded) in self.decoded.iter_mut().enumerate() {
                decoded[slot] = if g < rotation_groups { frames.decode_frame::<true>(g, which) } else { frames.decode_frame::<false>(g, which) };
            }
            self.frames[slot] = frames.indices()[which];
            slots[which] = slot;
            if frames.indices()[0] == frames.indices()[1] {
                slots[1 - which] = slot;
            }
        }
        slots
    }

    /// Group `g`'s decoded frame in `slot`.
    #[inline(always)]
    pub(crate) fn frame(&self, g: usize, slot: usize) -> &[F4; 4] {
        &self.decoded[g][slot & 1]
    }
}

/// Bytes a group's bits span at most, plus one 8-byte load (four lanes of
/// three 23-bit components, rounded up so a load's offset can be masked to
/// 6 bits and stay inside).
const GROUP_WINDOW: usize = 72;

/// Eight bytes of `window` from `bit`'s byte on, shifted so bit `bit` is bit 0.
#[inline(always)]
fn window_word(window: &[u8; GROUP_WINDOW], bit: u64) -> u64 {
    // `& 63`: a byte offset the compiler sees is in range (a group's bits
    // end before byte 36, so the mask changes nothing).
    let byte = ((bit >> 3) & 63) as usize;
    let mut w = [0u8; 8];
    w.copy_from_slice(&window[byte..byte + 8]);
    u64::from_le_bytes(w) >> (bit & 7)
}

/// The quantised components of a group's four lanes, read from `first` on
/// with `load` (eight bytes from a bit on, shifted to it), and where each
/// lane's bits start. One load for three components of at most 19 bits,
/// two above (bits <= 23: the first two fit in one 64-bit word after its
/// sub-byte shift); unused lanes have
/// 0 bits (q = 0); q < 2^23, so the signed 32-bit conversion is exact and one
/// instruction. Raw lanes' values are garbage here (the caller reads them).
#[inline(always)]
fn extract<const ROTATION: bool>(bits: [u8; LANES], first: u64, load: impl Fn(u64) -> u64) -> ([[i32; LANES]; 3], [u64; LANES]) {
    // One 64-bit load per lane when every rate fits (see `extract_pair`).
    if bits.iter().all(|&b| b <= ONE_LOAD_MAX_BITS) {
        extract_lanes::<ROTATION, true>(bits, first, load)
    } else {
        extract_lanes::<ROTATION, false>(bits, first, load)
    }
}

/// [`extract`]'s lanes; with `ONE_LOAD` the third component comes from the
/// same load as the first two.
#[inline(always)]
fn extract_lanes<const ROTATION: bool, const ONE_LOAD: bool>(bits: [u8; LANES], first: u64, load: impl Fn(u64) -> u64) -> ([[i32; LANES]; 3], [u64; LANES]) {
    let mut bit = first;
    let mut starts = [0u64; LANES];
    let mut q = [[0i32; LANES]; 3];
    for l in 0..LANES {
        let b = bits[l] as u64;
        starts[l] = bit;
        let mask = (1u64 << b) - 1;
        let w = load(bit);
        q[0][l] = (w & mask) as i32;
        q[1][l] = ((w >> b) & mask) as i32;
        q[2][l] = ((if ONE_LOAD { w >> (2 * b) } else { load(bit + 2 * b) }) & mask) as i32;
        bit += if ROTATION && b == RAW_BITS as u64 { 4 * b } else { 3 * b };
    }
    (q, starts)
}

/// [`extract`] for two frames of one segment at once (no raw lanes), each
/// read from its own window from bit `bit0` / `bit1` on.
#[inline(always)]
fn extract_pair(bits: [u8; LANES], bit0: u64, bit1: u64, w0: &[u8; GROUP_WINDOW], w1: &[u8; GROUP_WINDOW]) -> ([[i32; LANES]; 3], [[i32; LANES]; 3]) {
    // Three components of at most 19 bits, plus the sub-byte shift of at
    // most 7, fit in one 64-bit load per lane and frame.
    if bits.iter().all(|&b| b <= ONE_LOAD_MAX_BITS) {
        pair_lanes::<true>(bits, bit0, bit1, w0, w1)
    } else {
        pair_lanes::<false>(bits, bit0, bit1, w0, w1)
    }
}

/// The largest bit rate whose three components and a sub-byte shift fit in
/// one 64-bit load (3 × 19 + 7 = 64).
const ONE_LOAD_MAX_BITS: u8 = 19;

/// [`extract_pair`]'s lanes; with `ONE_LOAD` the third component comes from
/// the same load as the first two.
#[inline(always)]
fn pair_lanes<const ONE_LOAD: bool>(
    bits: [u8; LANES],
    mut bit0: u64,
    mut bit1: u64,
    w0: &[u8; GROUP_WINDOW],
    w1: &[u8; GROUP_WINDOW],
) -> ([[i32; LANES]; 3], [[i32; LANES]; 3]) {
    let (mut q0, mut q1) = ([[0i32; LANES]; 3], [[0i32; LANES]; 3]);
    for l in 0..LANES {
        let b = bits[l] as u64;
        let mask = (1u64 << b) - 1;
        let (x0, x1) = (window_word(w0, bit0), window_word(w1, bit1));
        q0[0][l] = (x0 & mask) as i32;
        q1[0][l] = (x1 & mask) as i32;
        q0[1][l] = ((x0 >> b) & mask) as i32;
        q1[1][l] = ((x1 >> b) & mask) as i32;
        let (z0, z1) = if ONE_LOAD { (x0 >> (2 * b), x1 >> (2 * b)) } else { (window_word(w0, bit0 + 2 * b), window_word(w1, bit1 + 2 * b)) };
        q0[2][l] = (z0 & mask) as i32;
        q1[2][l] = (z1 & mask) as i32;
        bit0 += 3 * b;
        bit1 += 3 * b;
    }
    (q0, q1)
}

/// Decodes one frame (its bits start at `frame_bit`) of a group into `out`
/// (components × lanes); returns the lanes that stored `w` (raw rotations).
#[inline(always)]
fn decode<const ROTATION: bool>(data: &[u8], ls: &LaneSegment, dq: &LaneDequant, frame_bit: u64, out: &mut [F4; 4]) -> u8 {
    let first = frame_bit + ls.bit_in_frame as u64;
    let start = (first >> 3) as usize;
    let window = data.get(start..start.wrapping_add(GROUP_WINDOW)).and_then(|w| <&[u8; GROUP_WINDOW]>::try_from(w).ok());
    match window {
        // The common case: no raw lane, and the group's bytes in one
        // bounds-checked window (not so only at the very end of the data).
        Some(window) if u32::from_le_bytes(ls.bits) & 0x2020_2020 == 0 => {
            let (q, _) = extract::<ROTATION>(ls.bits, first & 7, |bit| window_word(window, bit));
            for c in 0..3 {
                out[c] = dq.offset[c] + dq.scale[c] * F4::from_i32(q[c]);
            }
            0
        }
        _ => decode_checked::<ROTATION>(data, ls, dq, first, out),
    }
}

/// [`decode`] with every load checked, and raw lanes.
#[inline(never)]
fn decode_checked<const ROTATION: bool>(data: &[u8], ls: &LaneSegment, dq: &LaneDequant, first: u64, out: &mut [F4; 4]) -> u8 {
    let (q, starts) = extract::<ROTATION>(ls.bits, first, |bit| word(data, bit));
    for c in 0..3 {
        out[c] = dq.offset[c] + dq.scale[c] * F4::from_i32(q[c]);
    }
    let mut has_w = 0u8;
    let raw_mask = ls.raw_mask();
    for l in 0..LANES {
        if raw_mask & (1 << l) != 0 {
            let n = if ROTATION { 4 } else { 3 };
            for (c, component) in out.iter_mut().enumerate().take(n) {
                component[l] = f32::from_bits(word(data, starts[l] + 32 * c as u64) as u32);
            }
            has_w |= (ROTATION as u8) << l;
        }
    }
    has_w
}

/// Samples a [`CompressedClip`] at a time into a local pose: the compressed
/// sibling of [`crate::SamplingJob`], writing the same pose (rest transforms
/// for joints the clip does not animate, the identity for an additive clip).
///
/// Tracks are decoded four at a time into structure-of-arrays lanes, then
/// `w`-rebuilt, interpolated (rotations by slerp, as glTF asks, through a
/// polynomial with no trigonometry) and normalised lane-wise. No context: a time
/// maps to its frames by one multiplication, so forward play, reverse play
/// and seeks are all O(1).
///
/// Validation ([`CompressedSamplingJob::validate`]): the clip was built for
/// the skeleton's joint count, `output` has the joint count, `time_seconds`
/// is finite. Allocation-free.
pub struct CompressedSamplingJob<'a, M: MathBackend = GlamBackend> {
    /// The skeleton the clip animates.
    pub skeleton: &'a Skeleton<M>,
    /// The clip to sample.
    pub clip: &'a CompressedClip,
    /// Playback time in seconds, mapped onto the clip by `loop_mode`.
    pub time_seconds: f32,
    /// How times outside the clip map onto it.
    pub loop_mode: LoopMode,
    /// Output local pose, one transform per joint.
    pub output: &'a mut [JointTransform<M>],
}

impl<M: MathBackend> CompressedSamplingJob<'_, M> {
    /// Checks the inputs (the rules are listed on the type).
    pub fn validate(&self) -> Result<(), JobError> {
        crate::sampling::check_sampling(&self.clip.name, self.clip.joint_count(), self.skeleton.joint_count(), self.output.len(), self.time_seconds)
    }

    /// Validates, then samples.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        let clip = self.clip;
        let out = self.output;
        if clip.additive {
            out.fill(JointTransform::identity());
        } else {
            out.copy_from_slice(self.skeleton.rest_pose());
        }
        let t = self.loop_mode.clip_time(self.time_seconds, clip.duration_seconds);
        clip.put_stored_values::<M>(
            t,
            |_| true,
            |joint, property, [x, y, z, w]| {
                let Some(joint) = out.get_mut(joint as usize) else { return };
                match property {
                    TrackProperty::Rotation => joint.rotation = M::quat(x, y, z, w),
                    TrackProperty::Translation => joint.translation = M::vec3(x, y, z),
                    TrackProperty::Scale => joint.scale = M::vec3(x, y, z),
                }
            },
        );
        if clip.groups.is_empty() {
            return Ok(());
        }
        let frames = FramePair::new(clip, t);
        let [rotation_groups, translation_groups, _] = clip.group_counts();
        for (g, group) in clip.groups.iter().enumerate() {
            let lanes = group.lanes as usize;
            if g < rotation_groups {
                let [x, y, z, w] = frames.rotations::<M>(g).map(|c| c.to_array());
                for l in 0..lanes {
                    if let Some(joint) = out.get_mut(group.joints[l] as usize) {
                        joint.rotation = M::quat(x[l], y[l], z[l], w[l]);
                    }
                }
            } else {
                let [x, y, z] = frames.vectors(g).map(|c| c.to_array());
                let translation = g < rotation_groups + translation_groups;
                for l in 0..lanes {
                    if let Some(joint) = out.get_mut(group.joints[l] as usize) {
                        let value = M::vec3(x[l], y[l], z[l]);
                        if translation {
                            joint.translation = value;
                        } else {
                            joint.scale = value;
                        }
                    }
                }
            }
        }
        Ok(())
    }
}

//! [`CompressedSamplingJob`]: samples a [`CompressedClip`] into a local pose,
//! four tracks at a time.
// Lane loops index several SoA arrays by lane on purpose.
#![allow(clippy::needless_range_loop)]

use super::{AnimatedTrack, CompressedClip, SegmentTrack, FRAMES_PER_SEGMENT, RAW_BITS};
use crate::clip::TrackProperty;
use crate::job_error::JobError;
use crate::loop_mode::LoopMode;
use crate::math::{GlamBackend, MathBackend, SLERP_SERIES_MIN_DOT, SLERP_U, SLERP_V};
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
fn word(data: &[u8], bit: usize) -> u64 {
    let byte = bit >> 3;
    let w = data.get(byte..byte + 8).and_then(|s| <[u8; 8]>::try_from(s).ok()).map_or(0, u64::from_le_bytes);
    w >> (bit & 7)
}

/// Reads one frame's tracks, in sampling order, from the packed bits.
struct FrameReader<'a> {
    data: &'a [u8],
    bit: usize,
    segment: usize,
    tracks: &'a [SegmentTrack],
}

impl<'a> FrameReader<'a> {
    #[inline(always)]
    fn new(clip: &'a CompressedClip, frame: usize) -> Self {
        let s = frame / FRAMES_PER_SEGMENT;
        let segment = clip.segments[s];
        let bit = segment.bit_offset as usize + (frame - s * FRAMES_PER_SEGMENT) * segment.frame_bits as usize;
        Self { data: &clip.data, bit, segment: s, tracks: clip.segments_tracks(s) }
    }

    /// Decodes the next track (stored as `st`, decoded by `dq`) into lane
    /// `lane` of `out` (components × lanes); returns true when the track
    /// stored `w` (a raw rotation).
    #[inline(always)]
    fn decode(&mut self, property: TrackProperty, st: SegmentTrack, dq: &Dequant, out: &mut [[f32; 4]; 4], lane: usize) -> bool {
        let bits = st.bits as usize;
        if bits == RAW_BITS as usize {
            let n = st.components(property) as usize;
            for component in out.iter_mut().take(n) {
                component[lane] = f32::from_bits(word(self.data, self.bit) as u32);
                self.bit += 32;
            }
            return n == 4;
        }
        let mask = (1u64 << bits) - 1;
        // Two loads for three components (bits <= 23: the first two fit in
        // one 64-bit word after its sub-byte shift), no branch.
        let w = word(self.data, self.bit);
        let q = [w & mask, (w >> bits) & mask, word(self.data, self.bit + 2 * bits) & mask];
        self.bit += 3 * bits;
        for c in 0..3 {
            // q < 2^23: the signed 32-bit conversion is exact and one instruction.
            out[c][lane] = dq.offset[c] + dq.scale[c] * (q[c] as i32) as f32;
        }
        false
    }

    /// The segment track and decoding of track `k` for this frame, reusing
    /// `other`'s (the other frame's) when both frames share a segment.
    #[inline(always)]
    fn params(&self, track: &AnimatedTrack, k: usize, other: Option<(usize, SegmentTrack, Dequant)>) -> (SegmentTrack, Dequant) {
        match other {
            Some((segment, st, dq)) if segment == self.segment => (st, dq),
            _ => {
                let st = self.tracks[k];
                (st, Dequant::new(track, st))
            }
        }
    }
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
        for c in &clip.constants {
            let [x, y, z, w] = c.value;
            let joint = &mut out[c.joint as usize];
            match c.property {
                TrackProperty::Rotation => joint.rotation = M::quat(x, y, z, w),
                TrackProperty::Translation => joint.translation = M::vec3(x, y, z),
                TrackProperty::Scale => joint.scale = M::vec3(x, y, z),
            }
        }
        if clip.tracks.is_empty() {
            return Ok(());
        }
        let t = self.loop_mode.clip_time(self.time_seconds, clip.duration_seconds);
        let (f0, f1, alpha) = clip.frames_at(t);
        let step_alpha = if alpha >= 1.0 { 1.0 } else { 0.0 };
        let mut r0 = FrameReader::new(clip, f0);
        let mut r1 = FrameReader::new(clip, f1);
        let rotations = clip.rotation_count as usize;
        let vectors_end = rotations + clip.translation_count as usize;

        // Rotations, four lanes at a time.
        let mut k = 0;
        while k < rotations {
            let lanes = (rotations - k).min(4);
            let (mut a, mut b) = ([[0.0f32; 4]; 4], [[0.0f32; 4]; 4]);
            let (mut a_has_w, mut b_has_w) = ([false; 4], [false; 4]);
            let mut alphas = [0.0f32; 4];
            for lane in 0..lanes {
                let track = &clip.tracks[k + lane];
                let (st0, dq0) = r0.params(track, k + lane, None);
                let (st1, dq1) = r1.params(track, k + lane, Some((r0.segment, st0, dq0)));
                a_has_w[lane] = r0.decode(track.property, st0, &dq0, &mut a, lane);
                b_has_w[lane] = r1.decode(track.property, st1, &dq1, &mut b, lane);
                alphas[lane] = if track.step { step_alpha } else { alpha };
            }
            // Lane-wise from here on (four joints per instruction).
            let mut dot = [0.0f32; 4];
            for l in 0..4 {
                let wa = (1.0 - a[0][l] * a[0][l] - a[1][l] * a[1][l] - a[2][l] * a[2][l]).max(0.0).sqrt();
                let wb = (1.0 - b[0][l] * b[0][l] - b[1][l] * b[1][l] - b[2][l] * b[2][l]).max(0.0).sqrt();
                a[3][l] = if a_has_w[l] { a[3][l] } else { wa };
                b[3][l] = if b_has_w[l] { b[3][l] } else { wb };
                dot[l] = a[0][l] * b[0][l] + a[1][l] * b[1][l] + a[2][l] * b[2][l] + a[3][l] * b[3][l];
            }
            // Slerp, as glTF asks, by Eberly's series (`crate::math::slerp_weights`),
            // four lanes at a time.
            let (mut xm1, mut t2, mut d2, mut ct, mut cd) = ([0.0f32; 4], [0.0f32; 4], [0.0f32; 4], [1.0f32; 4], [1.0f32; 4]);
            for l in 0..4 {
                xm1[l] = dot[l].abs() - 1.0;
                t2[l] = alphas[l] * alphas[l];
                d2[l] = (1.0 - alphas[l]) * (1.0 - alphas[l]);
            }
            for i in (0..8).rev() {
                for l in 0..4 {
                    ct[l] = 1.0 + (SLERP_U[i] * t2[l] - SLERP_V[i]) * xm1[l] * ct[l];
                    cd[l] = 1.0 + (SLERP_U[i] * d2[l] - SLERP_V[i]) * xm1[l] * cd[l];
                }
            }
            let mut r = [[0.0f32; 4]; 4];
            let mut norm2 = [0.0f32; 4];
            for l in 0..4 {
                let sign = if dot[l] < 0.0 { -1.0 } else { 1.0 };
                let (mut wt, mut wd) = (sign * alphas[l] * ct[l], (1.0 - alphas[l]) * cd[l]);
                if dot[l].abs() < SLERP_SERIES_MIN_DOT {
                    // Frames more than 120° apart (rare): trigonometric weights.
                    (wd, wt) = crate::math::slerp_weights(dot[l], alphas[l]);
                }
                for c in 0..4 {
                    r[c][l] = a[c][l] * wd + b[c][l] * wt;
                }
                norm2[l] = r[0][l] * r[0][l] + r[1][l] * r[1][l] + r[2][l] * r[2][l] + r[3][l] * r[3][l];
            }
            for l in 0..4 {
                let inv = 1.0 / norm2[l].sqrt();
                for component in &mut r {
                    component[l] *= inv;
                }
            }
            for lane in 0..lanes {
                let track = &clip.tracks[k + lane];
                out[track.joint as usize].rotation = if track.keep_norm {
                    // Rare (invalid glTF): raw values, the exact sampler's rule.
                    let qa = M::quat(a[0][lane], a[1][lane], a[2][lane], a[3][lane]);
                    let qb = M::quat(b[0][lane], b[1][lane], b[2][lane], b[3][lane]);
                    match alphas[lane] {
                        x if x <= 0.0 => qa,
                        x if x >= 1.0 => qb,
                        x => M::quat_slerp(qa, qb, x),
                    }
                } else {
                    M::quat(r[0][lane], r[1][lane], r[2][lane], r[3][lane])
                };
            }
            k += lanes;
        }
        // Translations, then scales, four lanes at a time.
        for (start, end) in [(rotations, vectors_end), (vectors_end, clip.tracks.len())] {
            let mut k = start;
            while k < end {
                let lanes = (end - k).min(4);
                let (mut a, mut b) = ([[0.0f32; 4]; 4], [[0.0f32; 4]; 4]);
                let mut alphas = [0.0f32; 4];
                for lane in 0..lanes {
                    let track = &clip.tracks[k + lane];
                    let (st0, dq0) = r0.params(track, k + lane, None);
                    let (st1, dq1) = r1.params(track, k + lane, Some((r0.segment, st0, dq0)));
                    r0.decode(track.property, st0, &dq0, &mut a, lane);
                    r1.decode(track.property, st1, &dq1, &mut b, lane);
                    alphas[lane] = if track.step { step_alpha } else { alpha };
                }
                let mut v = [[0.0f32; 4]; 3];
                for (c, component) in v.iter_mut().enumerate() {
                    for l in 0..4 {
                        component[l] = a[c][l] + (b[c][l] - a[c][l]) * alphas[l];
                    }
                }
                for lane in 0..lanes {
                    let track = &clip.tracks[k + lane];
                    let value = M::vec3(v[0][lane], v[1][lane], v[2][lane]);
                    if track.property == TrackProperty::Scale {
                        out[track.joint as usize].scale = value;
                    } else {
                        out[track.joint as usize].translation = value;
                    }
                }
                k += lanes;
            }
        }
        Ok(())
    }
}

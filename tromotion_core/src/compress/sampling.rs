//! [`CompressedSamplingJob`]: samples a [`CompressedClip`] into a local pose,
//! four tracks at a time.

use super::{AnimatedTrack, CompressedClip, SegmentTrack, FRAMES_PER_SEGMENT, RAW_BITS};
use crate::clip::TrackProperty;
use crate::job_error::JobError;
use crate::loop_mode::LoopMode;
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// The value of component `c` stored as `q` at `st`'s bit rate (not raw).
#[inline(always)]
pub(crate) fn dequantize(track: &AnimatedTrack, st: SegmentTrack, c: usize, q: u32) -> f32 {
    let (lo, len) = (st.range_min[c] as f32, st.range_extent[c] as f32);
    let u = if st.bits == 0 { lo + 0.5 * len } else { lo + len * (q as f32 / ((1u32 << st.bits) - 1) as f32) };
    track.min[c] + track.extent[c] * (u * (1.0 / 255.0))
}

/// Eberly's slerp coefficients: `u[i] = 1 / ((i + 1)(2i + 3))`, `v[i] =
/// (i + 1) / (2i + 3)`, the last pair scaled by `1 + mu` for accuracy.
const SLERP_MU: f32 = 1.901_107_5;
const SLERP_U: [f32; 8] = [1.0 / 3.0, 1.0 / 10.0, 1.0 / 21.0, 1.0 / 36.0, 1.0 / 55.0, 1.0 / 78.0, 1.0 / 105.0, SLERP_MU / 136.0];
const SLERP_V: [f32; 8] = [1.0 / 3.0, 2.0 / 5.0, 3.0 / 7.0, 4.0 / 9.0, 5.0 / 11.0, 6.0 / 13.0, 7.0 / 15.0, SLERP_MU * 8.0 / 17.0];

/// Reads one frame's tracks, in sampling order, from the packed bits.
struct FrameReader<'a> {
    data: &'a [u8],
    bit: usize,
    tracks: &'a [SegmentTrack],
}

impl<'a> FrameReader<'a> {
    #[inline(always)]
    fn new(clip: &'a CompressedClip, frame: usize) -> Self {
        let s = frame / FRAMES_PER_SEGMENT;
        let segment = clip.segments[s];
        let bit = segment.bit_offset as usize + (frame - s * FRAMES_PER_SEGMENT) * segment.frame_bits as usize;
        Self { data: &clip.data, bit, tracks: clip.segments_tracks(s) }
    }

    /// The next `bits` bits (1..=32), little-endian bit order.
    #[inline(always)]
    fn read(&mut self, bits: u32) -> u32 {
        let byte = self.bit >> 3;
        let mut word = [0u8; 8];
        word.copy_from_slice(&self.data[byte..byte + 8]);
        let value = (u64::from_le_bytes(word) >> (self.bit & 7)) & ((1u64 << bits) - 1);
        self.bit += bits as usize;
        value as u32
    }

    /// Decodes track `k` into lane `lane` of `out` (components × lanes);
    /// returns true when the track stored `w` (a raw rotation).
    #[inline(always)]
    fn decode(&mut self, track: &AnimatedTrack, k: usize, out: &mut [[f32; 4]; 4], lane: usize) -> bool {
        let st = self.tracks[k];
        if st.bits == RAW_BITS {
            let n = st.components(track.property) as usize;
            for component in out.iter_mut().take(n) {
                component[lane] = f32::from_bits(self.read(32));
            }
            return n == 4;
        }
        let bits = st.bits as u32;
        for (c, component) in out.iter_mut().take(3).enumerate() {
            let q = if bits == 0 { 0 } else { self.read(bits) };
            component[lane] = dequantize(track, st, c, q);
        }
        false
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
        let joints = self.skeleton.joint_count();
        if self.clip.joint_count() != joints {
            return Err(JobError::SkeletonMismatch { clip: self.clip.name.clone(), clip_joints: self.clip.joint_count(), skeleton_joints: joints });
        }
        if self.output.len() != joints {
            return Err(JobError::LengthMismatch { what: "sampling output", actual: self.output.len(), expected: joints });
        }
        if !self.time_seconds.is_finite() {
            return Err(JobError::NonFinite { what: "sampling time", value: self.time_seconds });
        }
        Ok(())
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
                a_has_w[lane] = r0.decode(track, k + lane, &mut a, lane);
                b_has_w[lane] = r1.decode(track, k + lane, &mut b, lane);
                alphas[lane] = if track.step { step_alpha } else { alpha };
            }
            let mut r = [[0.0f32; 4]; 4];
            for l in 0..4 {
                let wa = (1.0 - a[0][l] * a[0][l] - a[1][l] * a[1][l] - a[2][l] * a[2][l]).max(0.0).sqrt();
                let wb = (1.0 - b[0][l] * b[0][l] - b[1][l] * b[1][l] - b[2][l] * b[2][l]).max(0.0).sqrt();
                a[3][l] = if a_has_w[l] { a[3][l] } else { wa };
                b[3][l] = if b_has_w[l] { b[3][l] } else { wb };
                let dot = a[0][l] * b[0][l] + a[1][l] * b[1][l] + a[2][l] * b[2][l] + a[3][l] * b[3][l];
                // Slerp, as glTF asks, by Eberly's polynomial ("A Fast and
                // Accurate Algorithm for Computing SLERP", 2011): FMAs only,
                // error below 1e-6 over the whole range.
                let sign = if dot < 0.0 { -1.0 } else { 1.0 };
                let xm1 = dot.abs() - 1.0;
                let t = alphas[l];
                let d = 1.0 - t;
                let (t2, d2) = (t * t, d * d);
                let (mut ct, mut cd) = (1.0f32, 1.0f32);
                for i in (0..8).rev() {
                    ct = 1.0 + (SLERP_U[i] * t2 - SLERP_V[i]) * xm1 * ct;
                    cd = 1.0 + (SLERP_U[i] * d2 - SLERP_V[i]) * xm1 * cd;
                }
                let (ct, cd) = (sign * t * ct, d * cd);
                for c in 0..4 {
                    r[c][l] = a[c][l] * cd + b[c][l] * ct;
                }
                let inv = 1.0 / (r[0][l] * r[0][l] + r[1][l] * r[1][l] + r[2][l] * r[2][l] + r[3][l] * r[3][l]).sqrt();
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
                    r0.decode(track, k + lane, &mut a, lane);
                    r1.decode(track, k + lane, &mut b, lane);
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

//! The accumulation kernels shared by [`super::SamplingAccumulateJob`] and
//! the state machine's evaluation: cursor types, per-joint weights, the
//! accumulator modes and the per-clip two-pass accumulation.

use crate::clip::{quat_in_segment, segment, vec3_in_segment, Clip, Segment, TrackHeader};
use crate::math::MathBackend;
use crate::sampling::JobError;
use crate::transform::JointTransform;

/// A key cursor: `u32` in [`crate::SamplingContext`], `u16` in the compact
/// state machine contexts.
pub(crate) trait Cursor: Copy {
    fn get(self) -> u32;
    fn set(&mut self, key: u32);
}

impl Cursor for u32 {
    #[inline]
    fn get(self) -> u32 {
        self
    }
    #[inline]
    fn set(&mut self, key: u32) {
        *self = key;
    }
}

/// Compact cursors: a key index past 65535 is cached as 65535, which only
/// costs a search (a cursor is a hint; any value gives the right key).
impl Cursor for u16 {
    #[inline]
    fn get(self) -> u32 {
        self as u32
    }
    #[inline]
    fn set(&mut self, key: u32) {
        *self = key.min(u16::MAX as u32) as u16;
    }
}

/// Per-joint multipliers of an accumulated source's weight, chosen at run
/// time (see [`JointWeight`] for the compiled forms).
#[derive(Clone, Copy, Debug)]
pub(crate) enum JointWeights<'a> {
    /// 1 for every joint.
    All,
    /// `mask[j]` (0 past its end).
    Mask(&'a [f32]),
    /// `min(1, scale × mask[j])`: an override layer's lerp weight.
    Clamped(&'a [f32], f32),
}

/// A per-joint weight multiplier, resolved at compile time so the per-joint
/// loops carry no branch on its kind.
pub(crate) trait JointWeight: Copy {
    fn at(self, joint: usize) -> f32;
}

/// Every joint 1.
#[derive(Clone, Copy, Debug)]
pub(crate) struct AllJoints;
impl JointWeight for AllJoints {
    #[inline(always)]
    fn at(self, _: usize) -> f32 {
        1.0
    }
}

/// `mask[j]` (0 past its end).
#[derive(Clone, Copy, Debug)]
pub(crate) struct Masked<'a>(pub &'a [f32]);
impl JointWeight for Masked<'_> {
    #[inline(always)]
    fn at(self, joint: usize) -> f32 {
        self.0.get(joint).copied().unwrap_or(0.0)
    }
}

/// `min(1, scale × mask[j])`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Clamped<'a>(pub &'a [f32], pub f32);
impl JointWeight for Clamped<'_> {
    #[inline(always)]
    fn at(self, joint: usize) -> f32 {
        (self.1 * self.0.get(joint).copied().unwrap_or(0.0)).min(1.0)
    }
}

/// Calls `$body` with `$w` bound to the compiled form of a [`JointWeights`].
macro_rules! with_joint_weight {
    ($joints:expr, |$w:ident| $body:expr) => {
        match $joints {
            $crate::accumulate::JointWeights::All => {
                let $w = $crate::accumulate::AllJoints;
                $body
            }
            $crate::accumulate::JointWeights::Mask(m) => {
                let $w = $crate::accumulate::Masked(m);
                $body
            }
            $crate::accumulate::JointWeights::Clamped(m, s) => {
                let $w = $crate::accumulate::Clamped(m, s);
                $body
            }
        }
    };
}
pub(crate) use with_joint_weight;

/// How transforms go into an accumulator: `WRITE` (the first source: every
/// joint written, `x × w`, its weight set), `BLEND` (weighted sum),
/// `ADDITIVE` (applied on a finished pose) or `LERP` (the first source of an
/// override layer: each joint's sums so far scaled by `1 - a` first, `a`
/// being [`Acc::lerp`] × the joint weight, then as `BLEND`).
pub(crate) const WRITE: u8 = 0;
/// See [`WRITE`].
pub(crate) const BLEND: u8 = 1;
/// See [`WRITE`].
pub(crate) const ADDITIVE: u8 = 2;
/// See [`WRITE`].
pub(crate) const LERP: u8 = 3;

/// An accumulator pose and its per-joint weight sums, written in mode `MODE`.
pub(crate) struct Acc<'a, M: MathBackend, const MODE: u8> {
    pub pose: &'a mut [JointTransform<M>],
    /// Per-joint weight sums (unused in `ADDITIVE` mode).
    pub sums: &'a mut [f32],
    /// `LERP` mode: the override weight before the joint weight (else unused).
    pub lerp: f32,
}

impl<M: MathBackend, const MODE: u8> Acc<'_, M, MODE> {
    /// Puts `x` at `joint` with weight `w`.
    #[inline(always)]
    pub(crate) fn put(&mut self, joint: usize, w: f32, x: &JointTransform<M>) {
        match MODE {
            WRITE => {
                if let (Some(out), Some(sum)) = (self.pose.get_mut(joint), self.sums.get_mut(joint)) {
                    *out = JointTransform { translation: M::vec3_scale(x.translation, w), rotation: M::quat_scale(x.rotation, w), scale: M::vec3_scale(x.scale, w) };
                    *sum = w;
                }
            }
            ADDITIVE => {
                if let Some(out) = self.pose.get_mut(joint) {
                    apply_additive(out, x, w);
                }
            }
            _ => {
                if let (Some(out), Some(sum)) = (self.pose.get_mut(joint), self.sums.get_mut(joint)) {
                    add_weighted(out, sum, x, w);
                }
            }
        }
    }
    /// In `LERP` mode, replaces `joint`'s sums by the pose they blend to ×
    /// `1 - a` (`a = lerp × joint_weight`, at most 1; the rotation
    /// normalised, as `BlendingJob` lerps overrides over the finished base),
    /// so that what follows is lerped over it; call once per joint before
    /// putting into it.
    #[inline(always)]
    pub(crate) fn begin_joint(&mut self, joint: usize, joint_weight: f32) {
        if MODE == LERP {
            let a = (self.lerp * joint_weight).min(1.0);
            if let (true, Some(out), Some(sum)) = (a > 0.0, self.pose.get_mut(joint), self.sums.get_mut(joint)) {
                if *sum > 0.0 {
                    let k = (1.0 - a) / *sum;
                    out.translation = M::vec3_scale(out.translation, k);
                    out.scale = M::vec3_scale(out.scale, k);
                    out.rotation = M::quat_scale(M::quat_normalize(out.rotation), 1.0 - a);
                    *sum = 1.0 - a;
                } else {
                    *out = zero();
                }
            }
        }
    }
    /// In `WRITE` mode, clears `joint` (a joint the source does not put).
    #[inline(always)]
    pub(crate) fn clear(&mut self, joint: usize) {
        if MODE == WRITE {
            if let (Some(out), Some(sum)) = (self.pose.get_mut(joint), self.sums.get_mut(joint)) {
                *out = zero();
                *sum = 0.0;
            }
        }
    }
    /// The same buffers in another mode.
    #[inline(always)]
    pub(crate) fn with_mode<const OTHER: u8>(&mut self) -> Acc<'_, M, OTHER> {
        Acc { pose: &mut *self.pose, sums: &mut *self.sums, lerp: self.lerp }
    }
}

/// A transform of zeros: the empty accumulator.
#[inline]
pub(crate) fn zero<M: MathBackend>() -> JointTransform<M> {
    JointTransform { translation: M::vec3(0.0, 0.0, 0.0), rotation: M::quat(0.0, 0.0, 0.0, 0.0), scale: M::vec3(0.0, 0.0, 0.0) }
}

/// `out += x × w` with the rotation flipped onto `out`'s hemisphere; `sum += w`.
#[inline(always)]
pub(crate) fn add_weighted<M: MathBackend>(out: &mut JointTransform<M>, sum: &mut f32, x: &JointTransform<M>, w: f32) {
    out.translation = M::vec3_add(out.translation, M::vec3_scale(x.translation, w));
    out.scale = M::vec3_add(out.scale, M::vec3_scale(x.scale, w));
    let sign = if M::quat_dot(out.rotation, x.rotation) < 0.0 { -w } else { w };
    out.rotation = M::quat_add(out.rotation, M::quat_scale(x.rotation, sign));
    *sum += w;
}

/// `out = out ∘ delta^w` ([`crate::BlendingJob`]'s additive layer, per joint).
#[inline(always)]
pub(crate) fn apply_additive<M: MathBackend>(out: &mut JointTransform<M>, delta: &JointTransform<M>, w: f32) {
    out.translation = M::vec3_add(out.translation, M::vec3_scale(delta.translation, w));
    out.scale = M::vec3_mul(out.scale, M::vec3_lerp(M::vec3(1.0, 1.0, 1.0), delta.scale, w));
    let d = if w == 1.0 { delta.rotation } else { M::quat_nlerp(M::quat_identity(), delta.rotation, w) };
    out.rotation = M::quat_normalize(M::quat_mul(out.rotation, d));
}

/// Divides by the weight sums (the rest pose fills up to `threshold`) and
/// normalises the rotations.
pub(crate) fn normalize_accumulated<M: MathBackend>(rest: &[JointTransform<M>], sums: &[f32], threshold: f32, pose: &mut [JointTransform<M>]) {
    for ((out, &sum), r) in pose.iter_mut().zip(sums).zip(rest) {
        let mut sum = sum;
        if sum == 0.0 {
            // Nothing accumulated: exactly the rest pose.
            *out = *r;
            continue;
        }
        if sum < threshold {
            let fill = threshold - sum;
            add_weighted(out, &mut sum, r, fill);
        }
        // One division for both the sum and the rotation's length.
        let len_sq = M::quat_dot(out.rotation, out.rotation);
        let len = if len_sq > 0.0 && len_sq.is_finite() { len_sq.sqrt() } else { 0.0 };
        if sum == 1.0 {
            out.rotation = if len > 0.0 { M::quat_scale(out.rotation, 1.0 / len) } else { M::quat_identity() };
        } else if len > 0.0 {
            let r = 1.0 / (sum * len);
            out.translation = M::vec3_scale(out.translation, r * len);
            out.scale = M::vec3_scale(out.scale, r * len);
            out.rotation = M::quat_scale(out.rotation, r * sum);
        } else {
            let inv = 1.0 / sum;
            out.translation = M::vec3_scale(out.translation, inv);
            out.scale = M::vec3_scale(out.scale, inv);
            out.rotation = M::quat_identity();
        }
    }
}

/// The key segment of the last track sampled, reused by the following
/// tracks with the same key times (tracks share time ranges when their keys
/// are equal, see [`crate::RawClip::build`]): the key is found once per
/// range, not once per track.
#[derive(Clone, Copy)]
struct SegmentCache {
    first_time: u32,
    key_count: u32,
    segment: Segment,
}

impl SegmentCache {
    const EMPTY: Self = Self { first_time: u32::MAX, key_count: 0, segment: Segment { key: 0, alpha: 0.0, span: 0.0, inside: false } };
    #[inline(always)]
    fn get<M: MathBackend, C: Cursor>(&mut self, h: &TrackHeader, clip: &Clip<M>, t: f32, cursor: &mut C) -> Segment {
        if h.first_time != self.first_time || h.key_count != self.key_count {
            let mut key = cursor.get();
            self.segment = segment(h.times(&clip.times), t, &mut key);
            (self.first_time, self.key_count) = (h.first_time, h.key_count);
        }
        cursor.set(self.segment.key as u32);
        self.segment
    }
}

#[inline(always)]
fn vec3_at<M: MathBackend, C: Cursor>(h: &TrackHeader, clip: &Clip<M>, t: f32, cursor: &mut C, cache: &mut SegmentCache) -> M::Vec3 {
    let s = cache.get(h, clip, t, cursor);
    vec3_in_segment::<M>(h.interpolation, h.values(&clip.vec3_values), s)
}

#[inline(always)]
fn quat_at<M: MathBackend, C: Cursor>(h: &TrackHeader, clip: &Clip<M>, t: f32, cursor: &mut C, cache: &mut SegmentCache) -> M::Quat {
    let s = cache.get(h, clip, t, cursor);
    quat_in_segment::<M>(h.interpolation, h.values(&clip.quat_values), s)
}

/// Which properties of each joint a clip animates (bit 1 translation, 2
/// rotation, 4 scale).
pub(crate) trait TrackBits {
    /// The bits of `joint`; called once per joint, in ascending order.
    fn next(&mut self, joint: usize) -> u8;
}

/// Bits computed once (a state machine's clips, see [`track_bits`]).
pub(crate) struct BitsOf<'a>(pub &'a [u8]);
impl TrackBits for BitsOf<'_> {
    #[inline(always)]
    fn next(&mut self, joint: usize) -> u8 {
        self.0.get(joint).copied().unwrap_or(0)
    }
}

/// Bits merged from the clip's track headers (sorted by joint) on the way.
pub(crate) struct MergedBits<'a, M: MathBackend> {
    clip: &'a Clip<M>,
    next: [usize; 3],
}
impl<'a, M: MathBackend> MergedBits<'a, M> {
    pub(crate) fn new(clip: &'a Clip<M>) -> Self {
        Self { clip, next: [0; 3] }
    }
}
impl<M: MathBackend> TrackBits for MergedBits<'_, M> {
    #[inline(always)]
    fn next(&mut self, joint: usize) -> u8 {
        let mut bits = 0;
        for (i, (headers, bit)) in [(&self.clip.translations, 1u8), (&self.clip.rotations, 2), (&self.clip.scales, 4)].into_iter().enumerate() {
            if headers.get(self.next[i]).is_some_and(|h| h.joint as usize == joint) {
                bits |= bit;
                self.next[i] += 1;
            }
        }
        bits
    }
}

/// `bits[j]` for every joint of a clip built for `joint_count` joints.
pub(crate) fn track_bits<M: MathBackend>(clip: &Clip<M>, joint_count: usize) -> Vec<u8> {
    let mut merged = MergedBits::new(clip);
    (0..joint_count).map(|j| merged.next(j)).collect()
}

impl<M: MathBackend, const MODE: u8> Acc<'_, M, MODE> {
    /// Puts the properties of `x` not in `bits` (those the tracks do not
    /// cover) at `joint` with weight `w` (the weight is counted here).
    #[inline(always)]
    pub(crate) fn put_untracked(&mut self, joint: usize, w: f32, x: &JointTransform<M>, bits: u8) {
        match MODE {
            WRITE => self.put(joint, w, x),
            BLEND | LERP => {
                if let (Some(out), Some(sum)) = (self.pose.get_mut(joint), self.sums.get_mut(joint)) {
                    if bits & 1 == 0 {
                        out.translation = M::vec3_add(out.translation, M::vec3_scale(x.translation, w));
                    }
                    if bits & 4 == 0 {
                        out.scale = M::vec3_add(out.scale, M::vec3_scale(x.scale, w));
                    }
                    if bits & 2 == 0 {
                        add_rotation::<M>(&mut out.rotation, x.rotation, w);
                    }
                    *sum += w;
                }
            }
            _ => {
                if let Some(out) = self.pose.get_mut(joint) {
                    if bits & 1 == 0 {
                        out.translation = M::vec3_add(out.translation, M::vec3_scale(x.translation, w));
                    }
                    if bits & 4 == 0 {
                        out.scale = M::vec3_mul(out.scale, M::vec3_lerp(M::vec3(1.0, 1.0, 1.0), x.scale, w));
                    }
                    if bits & 2 == 0 {
                        apply_rotation::<M>(&mut out.rotation, x.rotation, w);
                    }
                }
            }
        }
    }
    #[inline(always)]
    pub(crate) fn put_translation(&mut self, joint: usize, w: f32, v: M::Vec3) {
        if let Some(out) = self.pose.get_mut(joint) {
            out.translation = if MODE == WRITE { M::vec3_scale(v, w) } else { M::vec3_add(out.translation, M::vec3_scale(v, w)) };
        }
    }
    #[inline(always)]
    pub(crate) fn put_scale(&mut self, joint: usize, w: f32, v: M::Vec3) {
        if let Some(out) = self.pose.get_mut(joint) {
            out.scale = match MODE {
                WRITE => M::vec3_scale(v, w),
                ADDITIVE => M::vec3_mul(out.scale, M::vec3_lerp(M::vec3(1.0, 1.0, 1.0), v, w)),
                _ => M::vec3_add(out.scale, M::vec3_scale(v, w)),
            };
        }
    }
    #[inline(always)]
    pub(crate) fn put_rotation(&mut self, joint: usize, w: f32, q: M::Quat) {
        if let Some(out) = self.pose.get_mut(joint) {
            match MODE {
                WRITE => out.rotation = M::quat_scale(q, w),
                ADDITIVE => apply_rotation::<M>(&mut out.rotation, q, w),
                _ => add_rotation::<M>(&mut out.rotation, q, w),
            }
        }
    }
}

/// Tracks sampled before their values are accumulated (stack buffers).
const CHUNK: usize = 16;

/// `acc += q × w` on `acc`'s hemisphere.
#[inline(always)]
fn add_rotation<M: MathBackend>(acc: &mut M::Quat, q: M::Quat, w: f32) {
    let sign = if M::quat_dot(*acc, q) < 0.0 { -w } else { w };
    *acc = M::quat_add(*acc, M::quat_scale(q, sign));
}

/// `out = normalize(out · q^w)` (an additive rotation).
#[inline(always)]
fn apply_rotation<M: MathBackend>(out: &mut M::Quat, q: M::Quat, w: f32) {
    let d = if w == 1.0 { q } else { M::quat_nlerp(M::quat_identity(), q, w) };
    *out = M::quat_normalize(M::quat_mul(*out, d));
}

/// The first pass of a clip's accumulation: what its tracks do not cover.
/// In `WRITE` mode the whole rest pose (the identity for an additive clip)
/// × weight, joints of weight 0 and `capture` cleared (the tracks overwrite
/// the rest); in `BLEND` / `LERP` mode the properties `bits` lacks, each
/// joint begun ([`Acc::begin_joint`]); nothing for an additive clip in
/// `ADDITIVE` mode.
#[inline(always)]
pub(crate) fn put_untracked_joints<M: MathBackend, W: JointWeight, B: TrackBits, const MODE: u8>(
    rest: &[JointTransform<M>],
    additive: bool,
    mut bits: B,
    weight: f32,
    joints: W,
    capture: Option<usize>,
    target: &mut Acc<'_, M, MODE>,
) {
    let default = |r: &JointTransform<M>| if additive { JointTransform::identity() } else { *r };
    match MODE {
        WRITE => {
            for (j, r) in rest.iter().enumerate() {
                let w = weight * joints.at(j);
                if w > 0.0 && capture != Some(j) {
                    target.put(j, w, &default(r));
                } else {
                    target.clear(j);
                }
            }
        }
        // Additive clips are the identity where they have no track.
        ADDITIVE if additive => {}
        _ => {
            for (j, r) in rest.iter().enumerate() {
                let b = bits.next(j);
                let jw = joints.at(j);
                target.begin_joint(j, jw);
                let w = weight * jw;
                if w > 0.0 && b != 7 && capture != Some(j) {
                    target.put_untracked(j, w, &default(r), b);
                }
            }
        }
    }
}

/// Puts `clip` at clip-local time `time` into `target`, joint `j` with
/// weight `weight × joints.at(j)` (joints of weight 0 are not sampled; in
/// `WRITE` mode they are cleared). Joints without a track use the rest pose
/// (the identity for an additive clip), as [`crate::SamplingJob`] does. The
/// joint `capture`, if any, is sampled and returned instead of put (cleared
/// in `WRITE` mode; the caller adjusts and puts it). `cursors` hold one
/// cursor per track: translations, scales, rotations.
///
/// Two passes: one over the joints for what the tracks do not cover (in
/// `WRITE` mode the whole rest pose × weight, overwritten by the tracks),
/// then one per track kind, so the per-joint loop stays small.
#[allow(clippy::too_many_arguments)]
#[inline]
pub(crate) fn accumulate_clip<M: MathBackend, C: Cursor, W: JointWeight, B: TrackBits, const MODE: u8>(
    rest: &[JointTransform<M>],
    clip: &Clip<M>,
    bits: B,
    time: f32,
    cursors: &mut [C],
    weight: f32,
    joints: W,
    capture: Option<usize>,
    target: &mut Acc<'_, M, MODE>,
) -> Result<Option<JointTransform<M>>, JobError> {
    let (nt, ns) = (clip.translations.len(), clip.scales.len());
    let tracks = clip.track_count();
    let available = cursors.len();
    let cursors = cursors.get_mut(..tracks).ok_or(JobError::LengthMismatch { what: "sampling cursors", actual: available, expected: tracks })?;
    let (cursors_t, others) = cursors.split_at_mut(nt);
    let (cursors_s, cursors_r) = others.split_at_mut(ns);
    let additive = clip.additive;
    let default = |r: &JointTransform<M>| if additive { JointTransform::identity() } else { *r };
    put_untracked_joints(rest, additive, bits, weight, joints, capture, target);
    let mut captured = capture.and_then(|j| rest.get(j)).map(default);
    let mut cache = SegmentCache::EMPTY;
    if MODE == WRITE {
        // The tracks, each value stored as it is sampled.
        for (h, c) in clip.translations.iter().zip(cursors_t) {
            let j = h.joint as usize;
            if capture == Some(j) {
                if let Some(x) = captured.as_mut() {
                    x.translation = vec3_at(h, clip, time, c, &mut cache);
                }
            } else if weight * joints.at(j) > 0.0 {
                target.put_translation(j, weight * joints.at(j), vec3_at(h, clip, time, c, &mut cache));
            }
        }
        for (h, c) in clip.scales.iter().zip(cursors_s) {
            let j = h.joint as usize;
            if capture == Some(j) {
                if let Some(x) = captured.as_mut() {
                    x.scale = vec3_at(h, clip, time, c, &mut cache);
                }
            } else if weight * joints.at(j) > 0.0 {
                target.put_scale(j, weight * joints.at(j), vec3_at(h, clip, time, c, &mut cache));
            }
        }
        for (h, c) in clip.rotations.iter().zip(cursors_r) {
            let j = h.joint as usize;
            if capture == Some(j) {
                if let Some(x) = captured.as_mut() {
                    x.rotation = quat_at(h, clip, time, c, &mut cache);
                }
            } else if weight * joints.at(j) > 0.0 {
                target.put_rotation(j, weight * joints.at(j), quat_at(h, clip, time, c, &mut cache));
            }
        }
        return Ok(captured);
    }
    // The tracks, sampled a chunk at a time before their values are put:
    // the accumulation (a dot product on the accumulator for rotations)
    // then does not wait on each sample in turn.
    let wanted = |joint: usize| capture == Some(joint) || weight * joints.at(joint) > 0.0;
    let mut vec3s = [M::vec3(0.0, 0.0, 0.0); CHUNK];
    for (kind, headers, cursors) in [(1u8, &clip.translations, cursors_t), (4, &clip.scales, cursors_s)] {
        for (hs, cs) in headers.chunks(CHUNK).zip(cursors.chunks_mut(CHUNK)) {
            for ((h, c), v) in hs.iter().zip(cs).zip(vec3s.iter_mut()) {
                if wanted(h.joint as usize) {
                    *v = vec3_at(h, clip, time, c, &mut cache);
                }
            }
            for (h, &v) in hs.iter().zip(vec3s.iter()) {
                let j = h.joint as usize;
                if capture == Some(j) {
                    if let Some(x) = captured.as_mut() {
                        if kind == 1 { x.translation = v } else { x.scale = v }
                    }
                    continue;
                }
                let w = weight * joints.at(j);
                if w > 0.0 {
                    if kind == 1 { target.put_translation(j, w, v) } else { target.put_scale(j, w, v) }
                }
            }
        }
    }
    let mut quats = [M::quat_identity(); CHUNK];
    for (hs, cs) in clip.rotations.chunks(CHUNK).zip(cursors_r.chunks_mut(CHUNK)) {
        for ((h, c), q) in hs.iter().zip(cs).zip(quats.iter_mut()) {
            if wanted(h.joint as usize) {
                *q = quat_at(h, clip, time, c, &mut cache);
            }
        }
        for (h, &q) in hs.iter().zip(quats.iter()) {
            let j = h.joint as usize;
            if capture == Some(j) {
                if let Some(x) = captured.as_mut() {
                    x.rotation = q;
                }
                continue;
            }
            let w = weight * joints.at(j);
            if w > 0.0 {
                target.put_rotation(j, w, q);
            }
        }
    }
    Ok(captured)
}

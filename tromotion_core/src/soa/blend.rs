//! [`SoaBlendingJob`]: [`crate::BlendingJob`] on structure-of-arrays poses,
//! four joints per instruction.
// Lane loops index several component arrays by component on purpose.
#![allow(clippy::needless_range_loop)]

use super::{check_blocks, SoaTransform};
use crate::job_error::JobError;
use crate::math::{GlamBackend, MathBackend};
use crate::skeleton::Skeleton;
use glam::{BVec4A, Vec4};

/// One input of a [`SoaBlendingJob`].
#[derive(Clone, Copy, Debug)]
pub struct SoaBlendLayer<'a> {
    /// The layer's local pose, in blocks.
    pub pose: &'a [SoaTransform],
    /// Layer weight, finite and >= 0.
    pub weight: f32,
    /// Optional per-joint weights in lanes ([`super::soa_weights`]; e.g. a
    /// [`crate::JointMask`]'s), multiplied with `weight`.
    pub joint_weights: Option<&'a [Vec4]>,
}

impl<'a> SoaBlendLayer<'a> {
    /// A layer without per-joint weights.
    #[inline]
    pub fn new(pose: &'a [SoaTransform], weight: f32) -> Self {
        Self { pose, weight, joint_weights: None }
    }
    /// A layer with per-joint weights.
    #[inline]
    pub fn masked(pose: &'a [SoaTransform], weight: f32, joint_weights: &'a [Vec4]) -> Self {
        Self { pose, weight, joint_weights: Some(joint_weights) }
    }
    /// The weights of block `b`'s four joints.
    #[inline(always)]
    fn weights(&self, b: usize) -> Vec4 {
        let w = Vec4::splat(self.weight);
        match self.joint_weights {
            Some(m) => w * m.get(b).copied().unwrap_or(Vec4::ZERO),
            None => w,
        }
    }
}

/// [`crate::BlendingJob`] on blocks of four joints: the same three stages
/// with the same per-joint results up to float rounding:
///
/// 1. **layers**: normalised weighted average (weights × per-joint weights,
///    divided by their sum; rotations summed on the shorter arc against the
///    sum so far, then normalised). Where the total weight is below
///    `threshold` the rest pose makes up the difference, so all-zero weights
///    give exactly the rest pose.
/// 2. **overrides**, in order: `out = lerp(out, layer, min(1, weight))`
///    (rotations by normalised lerp on the shorter arc).
/// 3. **additives**, in order: `out = out ∘ delta^weight` (translation
///    added, scale multiplied by `lerp(1, delta, w)`, rotation
///    post-multiplied by `nlerp(identity, delta, w)` and normalised).
///
/// Joints of weight 0 in an override or additive layer keep their value
/// bit for bit.
///
/// Validation ([`SoaBlendingJob::validate`]): `output` and every layer's
/// pose have the skeleton's block count ([`super::soa_block_count`]); the
/// threshold and every weight are finite and >= 0; per-joint weights have
/// the block count and every lane is finite and >= 0. Allocation-free.
pub struct SoaBlendingJob<'a, M: MathBackend = GlamBackend> {
    /// Supplies the rest pose ([`Skeleton::rest_pose_soa`]) and joint count.
    pub skeleton: &'a Skeleton<M>,
    /// Normalised layers (none: the output is the rest pose).
    pub layers: &'a [SoaBlendLayer<'a>],
    /// Override layers, applied in order after the normalised blend.
    pub overrides: &'a [SoaBlendLayer<'a>],
    /// Additive layers, applied in order last.
    pub additives: &'a [SoaBlendLayer<'a>],
    /// See [`crate::DEFAULT_BLEND_THRESHOLD`].
    pub threshold: f32,
    /// Output local pose, in blocks.
    pub output: &'a mut [SoaTransform],
}

fn check_layers(layers: &[SoaBlendLayer], blocks: usize, what: &'static str) -> Result<(), JobError> {
    for l in layers {
        if l.pose.len() != blocks {
            return Err(JobError::LengthMismatch { what, actual: l.pose.len(), expected: blocks });
        }
        if !l.weight.is_finite() || l.weight < 0.0 {
            return Err(JobError::BadWeight { what, value: l.weight });
        }
        if let Some(w) = l.joint_weights {
            if w.len() != blocks {
                return Err(JobError::LengthMismatch { what: "SoA blend layer joint weights", actual: w.len(), expected: blocks });
            }
            if let Some(bad) = w.iter().flat_map(|v| v.to_array()).find(|x| !x.is_finite() || *x < 0.0) {
                return Err(JobError::BadWeight { what: "SoA blend layer joint weights", value: bad });
            }
        }
    }
    Ok(())
}

impl<M: MathBackend> SoaBlendingJob<'_, M> {
    /// Checks the inputs (the rules are listed on the type).
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.skeleton.joint_count();
        check_blocks("SoA blend output", self.output, n)?;
        if !self.threshold.is_finite() || self.threshold < 0.0 {
            return Err(JobError::BadWeight { what: "blend threshold", value: self.threshold });
        }
        let blocks = self.output.len();
        check_layers(self.layers, blocks, "SoA blend layer")?;
        check_layers(self.overrides, blocks, "SoA override layer")?;
        check_layers(self.additives, blocks, "SoA additive layer")
    }

    /// Validates, then blends.
    pub fn run(mut self) -> Result<(), JobError> {
        self.validate()?;
        let (mut total, mut masked) = (0.0f32, false);
        for l in self.layers {
            total += l.weight;
            masked |= l.joint_weights.is_some();
        }
        if !masked && total >= self.threshold && total > 0.0 {
            blend_unmasked(self.layers, total, self.output);
        } else {
            self.blend_general();
        }
        self.apply_overrides_and_additives();
        Ok(())
    }

    /// Per-joint weights, or too little weight (the rest pose fills up to
    /// the threshold): weights and sums per block.
    fn blend_general(&mut self) {
        let rest = self.skeleton.rest_pose_soa();
        let threshold = Vec4::splat(self.threshold);
        for (b, (out, rest)) in self.output.iter_mut().zip(rest).enumerate() {
            let mut acc = SoaTransform { translation: [Vec4::ZERO; 3], rotation: [Vec4::ZERO; 4], scale: [Vec4::ZERO; 3] };
            let mut sum = Vec4::ZERO;
            for layer in self.layers {
                let w = layer.weights(b);
                if let Some(p) = layer.pose.get(b) {
                    accumulate(&mut acc, p, w);
                    sum += w;
                }
            }
            // The rest pose makes up for too little weight (all of it for none).
            let empty = sum.cmpeq(Vec4::ZERO);
            let short = sum.cmplt(threshold) | empty;
            if short.any() {
                let missing = threshold - sum;
                let fill = Vec4::select(short, Vec4::select(missing.cmpgt(Vec4::ZERO), missing, Vec4::ONE), Vec4::ZERO);
                accumulate(&mut acc, rest, fill);
                sum += fill;
            }
            let inv = sum.recip();
            for c in 0..3 {
                acc.translation[c] *= inv;
                acc.scale[c] *= inv;
            }
            acc.rotation = normalize(acc.rotation);
            if empty.any() {
                // No weight at all: exactly the rest pose.
                for c in 0..3 {
                    acc.translation[c] = Vec4::select(empty, rest.translation[c], acc.translation[c]);
                    acc.scale[c] = Vec4::select(empty, rest.scale[c], acc.scale[c]);
                }
                for c in 0..4 {
                    acc.rotation[c] = Vec4::select(empty, rest.rotation[c], acc.rotation[c]);
                }
            }
            *out = acc;
        }
    }

    /// Stages 2 and 3: override layers, then additive layers, in order.
    fn apply_overrides_and_additives(&mut self) {
        for layer in self.overrides.iter().filter(|l| l.weight > 0.0) {
            for (b, (out, p)) in self.output.iter_mut().zip(layer.pose).enumerate() {
                let w = layer.weights(b).min(Vec4::ONE);
                let on = w.cmpgt(Vec4::ZERO);
                if !on.any() {
                    continue;
                }
                for c in 0..3 {
                    out.translation[c] = Vec4::select(on, out.translation[c] + (p.translation[c] - out.translation[c]) * w, out.translation[c]);
                    out.scale[c] = Vec4::select(on, out.scale[c] + (p.scale[c] - out.scale[c]) * w, out.scale[c]);
                }
                let q = nlerp(out.rotation, p.rotation, w);
                for c in 0..4 {
                    out.rotation[c] = Vec4::select(on, q[c], out.rotation[c]);
                }
            }
        }
        for layer in self.additives.iter().filter(|l| l.weight > 0.0) {
            let identity = [Vec4::ZERO, Vec4::ZERO, Vec4::ZERO, Vec4::ONE];
            for (b, (out, d)) in self.output.iter_mut().zip(layer.pose).enumerate() {
                let w = layer.weights(b);
                let on = w.cmpgt(Vec4::ZERO);
                if !on.any() {
                    continue;
                }
                for c in 0..3 {
                    out.translation[c] = Vec4::select(on, out.translation[c] + d.translation[c] * w, out.translation[c]);
                    out.scale[c] = Vec4::select(on, out.scale[c] * (Vec4::ONE + (d.scale[c] - Vec4::ONE) * w), out.scale[c]);
                }
                let full = w.cmpeq(Vec4::ONE);
                let partial = nlerp(identity, d.rotation, w);
                let delta: [Vec4; 4] = std::array::from_fn(|c| Vec4::select(full, d.rotation[c], partial[c]));
                let q = normalize(multiply(out.rotation, delta));
                for c in 0..4 {
                    out.rotation[c] = Vec4::select(on, q[c], out.rotation[c]);
                }
            }
        }
    }
}

/// The common case: layers without per-joint weights and enough total weight
/// that the rest pose takes no part. The weights are the same for every
/// joint, so they are normalised once and the pose is accumulated layer by
/// layer in tight loops (the first layer written, no hemisphere test); the
/// result equals the general path's up to float rounding.
fn blend_unmasked(layers: &[SoaBlendLayer], total: f32, output: &mut [SoaTransform]) {
    let inv = 1.0 / total;
    let mut active = layers.iter().filter(|l| l.weight > 0.0);
    let Some(first) = active.next() else { return };
    if layers.len() == 2 && layers[1].weight > 0.0 && layers[0].weight > 0.0 {
        // Two layers (a blend space between two samples, a cross-fade): one
        // pass for the weighted sums, then one that normalises the
        // rotations. Two short dependency chains (dot product, weighted sum;
        // length, square root, division) let more blocks overlap than one
        // long one. Translations and scales as `a + (b - a) × wb` (the
        // weights sum to 1), the second rotation's weight given the sign of
        // the dot product (the shorter arc), lengths checked once for the
        // whole pose: a lane of zero or non-finite length (never from
        // sampled poses) is fixed up after.
        let Some(second) = active.next() else { return };
        let (wa, wb) = (Vec4::splat(first.weight * inv), Vec4::splat(second.weight * inv));
        for ((out, a), b) in output.iter_mut().zip(first.pose).zip(second.pose) {
            let signed = wb.copysign(dot(a.rotation, b.rotation));
            *out = SoaTransform {
                translation: std::array::from_fn(|c| a.translation[c] + (b.translation[c] - a.translation[c]) * wb),
                rotation: std::array::from_fn(|c| a.rotation[c] * wa + b.rotation[c] * signed),
                scale: std::array::from_fn(|c| a.scale[c] + (b.scale[c] - a.scale[c]) * wb),
            };
        }
        let mut valid = BVec4A::splat(true);
        for out in output.iter_mut() {
            let (rotation, ok) = normalize_deferred(out.rotation);
            out.rotation = rotation;
            valid &= ok;
        }
        if !valid.all() {
            identity_where_invalid(output);
        }
        return;
    }
    let w = Vec4::splat(first.weight * inv);
    for (out, p) in output.iter_mut().zip(first.pose) {
        *out = SoaTransform {
            translation: [p.translation[0] * w, p.translation[1] * w, p.translation[2] * w],
            rotation: [p.rotation[0] * w, p.rotation[1] * w, p.rotation[2] * w, p.rotation[3] * w],
            scale: [p.scale[0] * w, p.scale[1] * w, p.scale[2] * w],
        };
    }
    for layer in active {
        let w = Vec4::splat(layer.weight * inv);
        for (out, p) in output.iter_mut().zip(layer.pose) {
            accumulate(out, p, w);
        }
    }
    for out in output.iter_mut() {
        out.rotation = normalize(out.rotation);
    }
}

/// `acc += p × w`, rotations flipped onto the accumulator's hemisphere.
#[inline(always)]
fn accumulate(acc: &mut SoaTransform, p: &SoaTransform, w: Vec4) {
    for c in 0..3 {
        acc.translation[c] += p.translation[c] * w;
        acc.scale[c] += p.scale[c] * w;
    }
    let dot = dot(acc.rotation, p.rotation);
    let signed = Vec4::select(dot.cmplt(Vec4::ZERO), -w, w);
    for c in 0..4 {
        acc.rotation[c] += p.rotation[c] * signed;
    }
}

/// Lane-wise quaternion dot product.
#[inline(always)]
pub(crate) fn dot(a: [Vec4; 4], b: [Vec4; 4]) -> Vec4 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

/// Lane-wise normalisation (the identity where the length is 0 or not finite,
/// as [`MathBackend::quat_normalize`]).
#[inline(always)]
pub(crate) fn normalize(q: [Vec4; 4]) -> [Vec4; 4] {
    let len_sq = dot(q, q);
    let ok: BVec4A = len_sq.cmpgt(Vec4::ZERO) & len_sq.cmplt(Vec4::INFINITY);
    let inv = len_sq.sqrt().recip();
    let r = [q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv];
    if ok.all() {
        return r;
    }
    // Rare: lanes whose length is 0 or not finite become 0 0 0 1.
    let identity = [Vec4::ZERO, Vec4::ZERO, Vec4::ZERO, Vec4::ONE];
    std::array::from_fn(|c| Vec4::select(ok, r[c], identity[c]))
}

/// [`normalize`] without the fix-up: the normalised lanes and which of them
/// had a finite, non-zero length (the others hold NaN or zeros; see
/// [`identity_where_invalid`]).
#[inline(always)]
fn normalize_deferred(q: [Vec4; 4]) -> ([Vec4; 4], BVec4A) {
    let len_sq = dot(q, q);
    let ok = len_sq.cmpgt(Vec4::ZERO) & len_sq.cmplt(Vec4::INFINITY);
    let inv = len_sq.sqrt().recip();
    ([q[0] * inv, q[1] * inv, q[2] * inv, q[3] * inv], ok)
}

/// After [`normalize_deferred`]: rotations that are not unit length (NaN or
/// zeros from a zero or non-finite length) become the identity, as
/// [`normalize`] makes them.
#[cold]
fn identity_where_invalid(output: &mut [SoaTransform]) {
    let identity = [Vec4::ZERO, Vec4::ZERO, Vec4::ZERO, Vec4::ONE];
    for out in output {
        let unit = dot(out.rotation, out.rotation).cmpgt(Vec4::splat(0.5));
        out.rotation = std::array::from_fn(|c| Vec4::select(unit, out.rotation[c], identity[c]));
    }
}

/// Lane-wise normalised lerp on the shorter arc ([`MathBackend::quat_nlerp`]).
#[inline(always)]
fn nlerp(a: [Vec4; 4], b: [Vec4; 4], t: Vec4) -> [Vec4; 4] {
    let flip = dot(a, b).cmplt(Vec4::ZERO);
    normalize(std::array::from_fn(|c| {
        let bc = Vec4::select(flip, -b[c], b[c]);
        a[c] + (bc - a[c]) * t
    }))
}

/// Lane-wise Hamilton product `a ⊗ b`.
#[inline(always)]
pub(crate) fn multiply(a: [Vec4; 4], b: [Vec4; 4]) -> [Vec4; 4] {
    let [ax, ay, az, aw] = a;
    let [bx, by, bz, bw] = b;
    [aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx, aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz]
}

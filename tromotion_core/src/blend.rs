//! Blending poses: N-way weighted blends, override layers and additive layers,
//! each with an optional per-joint mask.

use crate::math::{GlamBackend, MathBackend};
use crate::sampling::JobError;
use crate::skeleton::Skeleton;
use crate::transform::JointTransform;

/// One input of a [`BlendingJob`].
pub struct BlendLayer<'a, M: MathBackend = GlamBackend> {
    /// The layer's local pose (one transform per joint).
    pub pose: &'a [JointTransform<M>],
    /// Layer weight, finite and >= 0.
    pub weight: f32,
    /// Optional per-joint weights (e.g. [`crate::JointMask::weights`]),
    /// multiplied with `weight`.
    pub mask: Option<&'a [f32]>,
}

impl<'a, M: MathBackend> BlendLayer<'a, M> {
    /// A layer without a mask.
    #[inline]
    pub fn new(pose: &'a [JointTransform<M>], weight: f32) -> Self {
        Self { pose, weight, mask: None }
    }
    /// A layer with a per-joint mask.
    #[inline]
    pub fn masked(pose: &'a [JointTransform<M>], weight: f32, mask: &'a [f32]) -> Self {
        Self { pose, weight, mask: Some(mask) }
    }
    #[inline]
    fn joint_weight(&self, joint: usize) -> f32 {
        match self.mask {
            Some(m) => self.weight * m[joint],
            None => self.weight,
        }
    }
}

/// Below this total weight a joint is completed with the rest pose (avoids a
/// division by ~0 and gives the rest pose when every weight is zero).
pub const DEFAULT_BLEND_THRESHOLD: f32 = 1e-4;

/// Blends local poses into `output`, per joint:
///
/// 1. **layers**: normalised weighted average (weights × masks, divided by
///    their sum; rotations summed on the shorter arc, then normalised). Where
///    the total weight is below `threshold` the rest pose makes up the
///    difference, so all-zero weights give exactly the rest pose.
/// 2. **overrides**, in order: `out = lerp(out, layer, weight × mask)` — an
///    upper-body layer replacing the base where its mask is 1.
/// 3. **additives**, in order: `out = out ∘ delta^(weight × mask)` — translation
///    added, rotation post-multiplied, scale multiplied; poses from additive
///    clips (see [`crate::RawClip::make_additive`]).
pub struct BlendingJob<'a, M: MathBackend = GlamBackend> {
    /// Supplies the rest pose and joint count.
    pub skeleton: &'a Skeleton<M>,
    /// Normalised layers (at least one, or the output is the rest pose).
    pub layers: &'a [BlendLayer<'a, M>],
    /// Override layers, applied in order after the normalised blend.
    pub overrides: &'a [BlendLayer<'a, M>],
    /// Additive layers, applied in order last.
    pub additives: &'a [BlendLayer<'a, M>],
    /// See [`DEFAULT_BLEND_THRESHOLD`].
    pub threshold: f32,
    /// Output local pose.
    pub output: &'a mut [JointTransform<M>],
}

fn check_layers<M: MathBackend>(layers: &[BlendLayer<M>], n: usize, what: &'static str) -> Result<(), JobError> {
    for l in layers {
        if l.pose.len() != n {
            return Err(JobError::LengthMismatch { what, actual: l.pose.len(), expected: n });
        }
        if !l.weight.is_finite() || l.weight < 0.0 {
            return Err(JobError::BadWeight { what, value: l.weight });
        }
        if let Some(mask) = l.mask {
            if mask.len() != n {
                return Err(JobError::LengthMismatch { what: "blend layer mask", actual: mask.len(), expected: n });
            }
            if let Some(&bad) = mask.iter().find(|w| !w.is_finite() || **w < 0.0) {
                return Err(JobError::BadWeight { what: "blend layer mask", value: bad });
            }
        }
    }
    Ok(())
}

impl<M: MathBackend> BlendingJob<'_, M> {
    /// Checks lengths and that every weight is finite and >= 0.
    pub fn validate(&self) -> Result<(), JobError> {
        let n = self.skeleton.joint_count();
        if self.output.len() != n {
            return Err(JobError::LengthMismatch { what: "blend output", actual: self.output.len(), expected: n });
        }
        if !self.threshold.is_finite() || self.threshold < 0.0 {
            return Err(JobError::BadWeight { what: "blend threshold", value: self.threshold });
        }
        check_layers(self.layers, n, "blend layer")?;
        check_layers(self.overrides, n, "override layer")?;
        check_layers(self.additives, n, "additive layer")
    }

    /// Validates, then blends.
    pub fn run(self) -> Result<(), JobError> {
        self.validate()?;
        // Layer-major: the base blend, then each override and additive layer
        // in its own tight loop over joints (the order per joint is the same
        // as a joint-major loop: base, overrides in order, additives in order).
        let total: f32 = self.layers.iter().map(|l| l.weight).sum();
        let overrides = self.overrides;
        let additives = self.additives;
        let skeleton = self.skeleton;
        let threshold = self.threshold;
        let output = self.output;
        if self.layers.iter().all(|l| l.mask.is_none()) && total >= threshold && total > 0.0 {
            blend_unmasked(self.layers, total, output);
        } else {
            blend_general(skeleton, self.layers, threshold, output);
        }
        for layer in overrides.iter().filter(|l| l.weight > 0.0) {
            for (j, (out, p)) in output.iter_mut().zip(layer.pose).enumerate() {
                let w = layer.joint_weight(j).min(1.0);
                if w > 0.0 {
                    out.translation = M::vec3_lerp(out.translation, p.translation, w);
                    out.scale = M::vec3_lerp(out.scale, p.scale, w);
                    out.rotation = M::quat_nlerp(out.rotation, p.rotation, w);
                }
            }
        }
        for layer in additives.iter().filter(|l| l.weight > 0.0) {
            let one = M::vec3(1.0, 1.0, 1.0);
            for (j, (out, d)) in output.iter_mut().zip(layer.pose).enumerate() {
                let w = layer.joint_weight(j);
                if w > 0.0 {
                    out.translation = M::vec3_add(out.translation, M::vec3_scale(d.translation, w));
                    out.scale = M::vec3_mul(out.scale, M::vec3_lerp(one, d.scale, w));
                    let delta = if w == 1.0 { d.rotation } else { M::quat_nlerp(M::quat_identity(), d.rotation, w) };
                    out.rotation = M::quat_normalize(M::quat_mul(out.rotation, delta));
                }
            }
        }
        Ok(())
    }
}

/// Masked layers, or too little weight (the rest pose fills up to the
/// threshold): per joint.
fn blend_general<M: MathBackend>(skeleton: &Skeleton<M>, layers: &[BlendLayer<'_, M>], threshold: f32, output: &mut [JointTransform<M>]) {
    let rest = skeleton.rest_pose();
    let zero3 = M::vec3(0.0, 0.0, 0.0);
    let zeroq = M::quat(0.0, 0.0, 0.0, 0.0);
    for (j, out) in output.iter_mut().enumerate() {
        let mut sum = 0.0f32;
        let (mut t, mut s, mut q) = (zero3, zero3, zeroq);
        for layer in layers {
            let w = layer.joint_weight(j);
            if w > 0.0 {
                accumulate::<M>(&mut t, &mut s, &mut q, &layer.pose[j], w, sum == 0.0);
                sum += w;
            }
        }
        if sum < threshold || sum == 0.0 {
            let w = threshold - sum;
            let w = if w > 0.0 { w } else { 1.0 };
            accumulate::<M>(&mut t, &mut s, &mut q, &rest[j], w, sum == 0.0);
            sum += w;
        }
        let inv = 1.0 / sum;
        *out = JointTransform { translation: M::vec3_scale(t, inv), rotation: M::quat_normalize(q), scale: M::vec3_scale(s, inv) };
    }
}

/// The common case: unmasked layers only, with enough total weight that the
/// rest pose does not take part. The weights are the same for every joint, so
/// they are normalised once and the pose is accumulated layer by layer in
/// tight loops; the result equals the per-joint path's up to float rounding.
fn blend_unmasked<M: MathBackend>(layers: &[BlendLayer<'_, M>], total: f32, output: &mut [JointTransform<M>]) {
    blend_weighted(layers.iter().map(|l| (l.pose, l.weight)), total, output);
}

/// [`blend_unmasked`] over `(pose, weight)` pairs (weights finite and >= 0,
/// summing to `total` > 0; zero weights are skipped). Used by blend spaces
/// without building a layer array.
pub(crate) fn blend_weighted<'p, M: MathBackend + 'p>(layers: impl Iterator<Item = (&'p [JointTransform<M>], f32)>, total: f32, output: &mut [JointTransform<M>]) {
    let inv = 1.0 / total;
    let mut active = layers.filter(|l| l.1 > 0.0);
    let Some((first_pose, first_weight)) = active.next() else { return };
    let w = first_weight * inv;
    for (out, p) in output.iter_mut().zip(first_pose) {
        *out = JointTransform { translation: M::vec3_scale(p.translation, w), rotation: M::quat_scale(p.rotation, w), scale: M::vec3_scale(p.scale, w) };
    }
    for (pose, weight) in active {
        let w = weight * inv;
        for (out, p) in output.iter_mut().zip(pose) {
            out.translation = M::vec3_add(out.translation, M::vec3_scale(p.translation, w));
            out.scale = M::vec3_add(out.scale, M::vec3_scale(p.scale, w));
            // Shortest arc against the accumulator.
            let sign = if M::quat_dot(out.rotation, p.rotation) < 0.0 { -w } else { w };
            out.rotation = M::quat_add(out.rotation, M::quat_scale(p.rotation, sign));
        }
    }
    for out in output.iter_mut() {
        out.rotation = M::quat_normalize(out.rotation);
    }
}

#[inline]
fn accumulate<M: MathBackend>(t: &mut M::Vec3, s: &mut M::Vec3, q: &mut M::Quat, p: &JointTransform<M>, w: f32, first: bool) {
    *t = M::vec3_add(*t, M::vec3_scale(p.translation, w));
    *s = M::vec3_add(*s, M::vec3_scale(p.scale, w));
    // Shortest arc: flip the incoming rotation onto the accumulator's hemisphere.
    let sign = if !first && M::quat_dot(*q, p.rotation) < 0.0 { -w } else { w };
    *q = M::quat_add(*q, M::quat_scale(p.rotation, sign));
}

//! Blending poses: N-way weighted blends, override layers and additive layers,
//! each with an optional per-joint mask.

use crate::math::{GlamBackend, MathBackend};
use crate::sampling::JobError;
use crate::skeleton::Skeleton;
use crate::transform::Transform;

/// One input of a [`BlendingJob`].
pub struct BlendLayer<'a, M: MathBackend = GlamBackend> {
    /// The layer's local pose (one transform per joint).
    pub pose: &'a [Transform<M>],
    /// Layer weight, finite and >= 0.
    pub weight: f32,
    /// Optional per-joint weights (e.g. [`crate::JointMask::weights`]),
    /// multiplied with `weight`.
    pub mask: Option<&'a [f32]>,
}

impl<'a, M: MathBackend> BlendLayer<'a, M> {
    /// A layer without a mask.
    #[inline]
    pub fn new(pose: &'a [Transform<M>], weight: f32) -> Self {
        Self { pose, weight, mask: None }
    }
    /// A layer with a per-joint mask.
    #[inline]
    pub fn masked(pose: &'a [Transform<M>], weight: f32, mask: &'a [f32]) -> Self {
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
    pub output: &'a mut [Transform<M>],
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
        if self.overrides.is_empty() && self.additives.is_empty() && self.layers.iter().all(|l| l.mask.is_none()) {
            let total: f32 = self.layers.iter().map(|l| l.weight).sum();
            if total >= self.threshold && total > 0.0 {
                self.blend_unmasked(total);
                return Ok(());
            }
        }
        let rest = self.skeleton.rest_pose();
        let zero3 = M::vec3(0.0, 0.0, 0.0);
        let zeroq = M::quat(0.0, 0.0, 0.0, 0.0);
        for j in 0..self.output.len() {
            let mut sum = 0.0f32;
            let (mut t, mut s, mut q) = (zero3, zero3, zeroq);
            for layer in self.layers {
                let w = layer.joint_weight(j);
                if w > 0.0 {
                    let p = &layer.pose[j];
                    accumulate::<M>(&mut t, &mut s, &mut q, p, w, sum == 0.0);
                    sum += w;
                }
            }
            if sum < self.threshold || sum == 0.0 {
                let w = self.threshold - sum;
                accumulate::<M>(&mut t, &mut s, &mut q, &rest[j], if w > 0.0 { w } else { 1.0 }, sum == 0.0);
                sum += if w > 0.0 { w } else { 1.0 };
            }
            let inv = 1.0 / sum;
            let mut out = Transform { translation: M::vec3_scale(t, inv), rotation: M::quat_normalize(q), scale: M::vec3_scale(s, inv) };
            for layer in self.overrides {
                let w = layer.joint_weight(j);
                if w > 0.0 {
                    let p = &layer.pose[j];
                    let w = w.min(1.0);
                    out.translation = M::vec3_lerp(out.translation, p.translation, w);
                    out.scale = M::vec3_lerp(out.scale, p.scale, w);
                    out.rotation = M::quat_nlerp(out.rotation, p.rotation, w);
                }
            }
            for layer in self.additives {
                let w = layer.joint_weight(j);
                if w > 0.0 {
                    let d = &layer.pose[j];
                    out.translation = M::vec3_add(out.translation, M::vec3_scale(d.translation, w));
                    let one = M::vec3(1.0, 1.0, 1.0);
                    out.scale = M::vec3_mul(out.scale, M::vec3_lerp(one, d.scale, w));
                    let delta = if w == 1.0 { d.rotation } else { M::quat_nlerp(M::quat_identity(), d.rotation, w) };
                    out.rotation = M::quat_normalize(M::quat_mul(out.rotation, delta));
                }
            }
            self.output[j] = out;
        }
        Ok(())
    }
}

impl<M: MathBackend> BlendingJob<'_, M> {
    /// The common case: unmasked layers only, with enough total weight that
    /// the rest pose does not take part. The weights are the same for every
    /// joint, so they are normalised once and the pose is accumulated layer by
    /// layer in tight loops; the result equals the general path's.
    fn blend_unmasked(self, total: f32) {
        let inv = 1.0 / total;
        let mut active = self.layers.iter().filter(|l| l.weight > 0.0);
        let first = active.next().expect("total weight > 0");
        let w = first.weight * inv;
        for (out, p) in self.output.iter_mut().zip(first.pose) {
            *out = Transform { translation: M::vec3_scale(p.translation, w), rotation: M::quat_scale(p.rotation, w), scale: M::vec3_scale(p.scale, w) };
        }
        for layer in active {
            let w = layer.weight * inv;
            for (out, p) in self.output.iter_mut().zip(layer.pose) {
                out.translation = M::vec3_add(out.translation, M::vec3_scale(p.translation, w));
                out.scale = M::vec3_add(out.scale, M::vec3_scale(p.scale, w));
                // Shortest arc against the accumulator.
                let sign = if M::quat_dot(out.rotation, p.rotation) < 0.0 { -w } else { w };
                out.rotation = M::quat_add(out.rotation, M::quat_scale(p.rotation, sign));
            }
        }
        for out in self.output.iter_mut() {
            out.rotation = M::quat_normalize(out.rotation);
        }
    }
}

#[inline]
fn accumulate<M: MathBackend>(t: &mut M::Vec3, s: &mut M::Vec3, q: &mut M::Quat, p: &Transform<M>, w: f32, first: bool) {
    *t = M::vec3_add(*t, M::vec3_scale(p.translation, w));
    *s = M::vec3_add(*s, M::vec3_scale(p.scale, w));
    // Shortest arc: flip the incoming rotation onto the accumulator's hemisphere.
    let sign = if !first && M::quat_dot(*q, p.rotation) < 0.0 { -w } else { w };
    *q = M::quat_add(*q, M::quat_scale(p.rotation, sign));
}

//! Two-bone IK (arms, legs): [`TwoBoneIkJob`] and [`hinge_axis_from_pose`].

use super::math::{
    any_perpendicular, axis_angle, from_to, invertible, len, len2, normalize, origin, quat_ok, scale_and_limit,
    signed_angle_about, wrap_angle,
};
use super::{check_finite, check_unit_range, IkError};
use crate::math::{generic, GlamBackend, MathBackend};

/// Rotates a three-joint chain (start, mid, end: hip, knee, ankle or
/// shoulder, elbow, wrist) so that the end joint reaches `target`, the mid
/// joint bending about its hinge axis and the bend plane turned towards
/// `pole_vector`. The solver of ozz-animation's `IKTwoBoneJob`, with an exact
/// hinge solve for hinge axes that are not perpendicular to the bones.
///
/// Inputs are model-space matrices (from [`LocalToModelJob`](crate::LocalToModelJob));
/// outputs are local-space corrections: multiply them onto the joints' local
/// rotations (`local.rotation = local.rotation * correction`, see
/// [`apply_two_bone`](super::apply_two_bone)), then recompute the model
/// matrices of the start joint's subtree. The three joints must belong to one
/// chain (mid below start, end below mid); joints between them are allowed
/// and keep their local transforms. Assumes uniform scale on the start and mid
/// joints (non-uniform scale gives approximate results).
///
/// Bone lengths never change (only rotations are output). Targets too far
/// away fully extend the chain towards them; targets too close fold it as far
/// as the bone lengths allow. Degenerate input (target on the start joint,
/// zero-length bones, a pole along the target direction or zero, a straight
/// chain, singular matrices) gives finite, unit corrections: the solver then
/// keeps the current bend plane (or outputs identity).
///
/// ```
/// use tromotion_core::*;
/// use tromotion_core::glam::{Mat4, Quat, Vec3};
/// // A leg: hip at the origin, knee slightly forward, ankle below.
/// let hip = Mat4::IDENTITY;
/// let knee = Mat4::from_translation(Vec3::new(0.0, -0.45, 0.02));
/// let ankle = Mat4::from_translation(Vec3::new(0.0, -0.9, 0.0));
/// let pole = Vec3::Z; // the knee points forward
/// let mid_axis = hinge_axis_from_pose::<GlamBackend>(&hip, &knee, &ankle, pole);
/// let (mut start_correction, mut mid_correction, mut reached) = (Quat::IDENTITY, Quat::IDENTITY, false);
/// TwoBoneIkJob::<GlamBackend> {
///     start_joint: &hip, mid_joint: &knee, end_joint: &ankle,
///     target: Vec3::new(0.1, -0.7, 0.1), pole_vector: pole, mid_axis,
///     twist_angle: 0.0, soften: 1.0, weight: 1.0,
///     start_correction: &mut start_correction, mid_correction: &mut mid_correction, reached: &mut reached,
/// }.run()?;
/// assert!(reached);
/// # Ok::<(), IkError>(())
/// ```
pub struct TwoBoneIkJob<'a, M: MathBackend = GlamBackend> {
    /// Model-space matrix of the chain's first joint (hip, shoulder).
    pub start_joint: &'a M::Mat4,
    /// Model-space matrix of the middle joint (knee, elbow).
    pub mid_joint: &'a M::Mat4,
    /// Model-space matrix of the end joint (ankle, wrist), the effector.
    pub end_joint: &'a M::Mat4,
    /// Model-space position the end joint should reach.
    pub target: M::Vec3,
    /// Model-space direction the middle joint should point towards (for a
    /// knee: forward of the character; for an elbow: backwards). Its part
    /// perpendicular to the start-to-target line decides the bend plane; a
    /// zero vector, or one along that line, keeps the current bend plane.
    pub pole_vector: M::Vec3,
    /// The middle joint's hinge axis in its local space (normalised
    /// internally; must not be zero). Convention (right-hand rule): a positive
    /// rotation about it flexes the joint, so for a bent rest pose it is
    /// `(mid - start) × (end - mid)` expressed in the mid joint's space, which
    /// is what [`hinge_axis_from_pose`] computes (do it once, from the rest
    /// pose, and keep it). With the opposite sign the knee bends backwards.
    pub mid_axis: M::Vec3,
    /// Extra rotation in radians of the bend plane about the start-to-target
    /// axis, after the pole alignment.
    pub twist_angle: f32,
    /// In `0..=1`: the fraction of the chain length from which the approach
    /// to full extension is softened (1: no softening). Beyond
    /// `soften * chain_length` the reached distance follows
    /// `da + ds * (1 - exp(-(d - da) / ds))` (`da = soften * chain`,
    /// `ds = chain - da`): the chain straightens smoothly (continuous first
    /// derivative) instead of snapping straight, but never quite reaches
    /// targets in that band. 0.97 to 0.99 removes the knee "pop".
    pub soften: f32,
    /// In `0..=1`: how much of the correction to apply (an exact fraction of
    /// each correction's angle). 0 outputs identity.
    pub weight: f32,
    /// Output: local-space correction of the start joint.
    pub start_correction: &'a mut M::Quat,
    /// Output: local-space correction of the middle joint.
    pub mid_correction: &'a mut M::Quat,
    /// Output: true when the full-weight solution puts the end joint on the
    /// target (within `1e-4` of the chain length); false when the target is
    /// out of reach, inside the softened band, or `weight` is 0.
    pub reached: &'a mut bool,
}

impl<M: MathBackend> TwoBoneIkJob<'_, M> {
    /// Checks the inputs: everything finite, `soften` and `weight` in `0..=1`,
    /// `mid_axis` not zero.
    pub fn validate(&self) -> Result<(), IkError> {
        for (what, m) in [("start_joint", self.start_joint), ("mid_joint", self.mid_joint), ("end_joint", self.end_joint)] {
            if !generic::mat4_is_finite::<M>(m) {
                return Err(IkError::NonFinite { what });
            }
        }
        for (what, v) in [("target", self.target), ("pole_vector", self.pole_vector), ("mid_axis", self.mid_axis)] {
            if !generic::vec3_is_finite::<M>(v) {
                return Err(IkError::NonFinite { what });
            }
        }
        check_finite("twist_angle", self.twist_angle)?;
        check_unit_range("soften", self.soften)?;
        check_unit_range("weight", self.weight)?;
        if len2::<M>(normalize::<M>(self.mid_axis)) == 0.0 {
            return Err(IkError::ZeroAxis { what: "mid_axis" });
        }
        Ok(())
    }

    /// Validates, then solves and writes the corrections.
    pub fn run(self) -> Result<(), IkError> {
        self.validate()?;
        let (start, mid, reached) = self.solve();
        *self.start_correction = start;
        *self.mid_correction = mid;
        *self.reached = reached;
        Ok(())
    }

    /// The corrections and the reached flag (inputs already validated).
    fn solve(&self) -> (M::Quat, M::Quat, bool) {
        let identity = (M::quat_identity(), M::quat_identity(), false);
        if self.weight <= 0.0 || !invertible::<M>(self.start_joint) || !invertible::<M>(self.mid_joint) {
            return identity;
        }
        let inv_start = M::mat4_inverse(self.start_joint);
        // Everything in the start joint's space ("ss"): its origin is the
        // start joint, and rotations found there are its local corrections.
        // Differences taken in model space first, so a target exactly on the
        // start joint gives exactly zero.
        let start_pos = origin::<M>(self.start_joint);
        let to_start_space = |p: M::Vec3| M::mat4_transform_vector(&inv_start, M::vec3_sub(p, start_pos));
        let mid_ss = to_start_space(origin::<M>(self.mid_joint));
        let end_ss = to_start_space(origin::<M>(self.end_joint));
        let target_ss = to_start_space(self.target);
        let pole_ss = M::mat4_transform_vector(&inv_start, self.pole_vector);
        let mid_axis = normalize::<M>(self.mid_axis);
        let hinge = normalize::<M>(M::mat4_transform_vector(&inv_start, M::mat4_transform_vector(self.mid_joint, mid_axis)));

        let upper = mid_ss; // start -> mid
        let lower = M::vec3_sub(end_ss, mid_ss); // mid -> end
        let (l1, l2) = (len::<M>(upper), len::<M>(lower));
        let chain = l1 + l2;
        let distance = len::<M>(target_ss);

        // Softened distance to reach.
        let soft_from = chain * self.soften;
        let soft_band = chain - soft_from;
        let (reach, softened) = if distance > soft_from && soft_band > 0.0 {
            (soft_from + soft_band * (1.0 - (-(distance - soft_from) / soft_band).exp()), true)
        } else {
            (distance, false)
        };

        // Mid joint: the hinge angle `theta` that makes |upper + R(theta) lower|
        // equal `reach`. With both bones split along the hinge (h = an + bn)
        // and across it (lengths ua, ub; the lower one at angle phi0 from the
        // upper one about the hinge), the distance squared is
        // h² + ua² + ub² + 2 ua ub cos(theta + phi0'), between
        // min² = h² + (ua - ub)² and max² = h² + (ua + ub)². The half-angle
        // form below stays accurate near both ends (acos of a cosine does not
        // near a folded chain).
        let an = M::vec3_dot(upper, hinge);
        let bn = M::vec3_dot(lower, hinge);
        let upper_across = M::vec3_sub(upper, M::vec3_scale(hinge, an));
        let lower_across = M::vec3_sub(lower, M::vec3_scale(hinge, bn));
        let (ua, ub) = (len::<M>(upper_across), len::<M>(lower_across));
        let theta = if ua * ub > 1e-6 * l1 * l2 && ua * ub > 0.0 {
            let p = M::vec3_dot(upper, lower_across);
            let q = M::vec3_dot(upper, M::vec3_cross(hinge, lower_across));
            let h2 = (an + bn) * (an + bn);
            let to_min = (reach * reach - h2 - (ua - ub) * (ua - ub)).max(0.0);
            let to_max = (h2 + (ua + ub) * (ua + ub) - reach * reach).max(0.0);
            // theta - atan2(q, p) in 0..=PI keeps the bend on the flexing side
            // of the hinge (cross(hinge, upper) · lower >= 0).
            wrap_angle(q.atan2(p) + 2.0 * to_max.sqrt().atan2(to_min.sqrt()))
        } else {
            0.0 // a bone along the hinge (or of zero length): bending does nothing
        };
        let mid_rot_ss = axis_angle::<M>(hinge, theta);
        let effector = M::vec3_add(upper, M::quat_rotate_vec3(mid_rot_ss, lower));
        // A mirroring matrix between the two spaces flips the rotation sense.
        let sign = if M::mat4_determinant(self.start_joint) * M::mat4_determinant(self.mid_joint) < 0.0 { -1.0 } else { 1.0 };
        let mid = axis_angle::<M>(mid_axis, theta * sign);

        // Start joint: swing the effector onto the target line, then turn the
        // bend plane about that line so the hinge faces `pole × target`, which
        // puts the mid joint on the pole's side.
        let start = if distance > 1e-6 * chain && distance > 0.0 {
            let swing = from_to::<M>(effector, target_ss);
            let axis = normalize::<M>(target_ss);
            let hinge_swung = M::quat_rotate_vec3(swing, hinge);
            let wanted = M::vec3_cross(pole_ss, axis);
            let plane = if len2::<M>(wanted) > 1e-10 * len2::<M>(pole_ss) {
                signed_angle_about::<M>(hinge_swung, wanted, axis)
            } else {
                0.0 // no usable pole: keep the current bend plane
            };
            M::quat_mul(axis_angle::<M>(axis, plane + self.twist_angle), swing)
        } else {
            M::quat_identity() // target on the start joint: no direction to aim
        };

        let reached = !softened && (len::<M>(effector) - distance).abs() <= 1e-4 * chain;
        let (start, _) = scale_and_limit::<M>(start, self.weight, f32::INFINITY);
        let (mid, _) = scale_and_limit::<M>(mid, self.weight, f32::INFINITY);
        if quat_ok::<M>(start) && quat_ok::<M>(mid) {
            (start, mid, reached)
        } else {
            identity // overflow on absurd (finite) inputs
        }
    }
}

/// A hinge axis for [`TwoBoneIkJob::mid_axis`], in the mid joint's local
/// space, from model-space matrices of a pose (usually the rest pose):
/// `(mid - start) × (end - mid)`, so the joint keeps bending the way it is
/// bent in that pose. For a straight chain (a T-posed arm) it falls back to
/// `pole_vector × (end - start)`, which bends the joint towards the pole;
/// if that is degenerate too, any axis perpendicular to the chain. Always a
/// unit vector.
pub fn hinge_axis_from_pose<M: MathBackend>(start_joint: &M::Mat4, mid_joint: &M::Mat4, end_joint: &M::Mat4, pole_vector: M::Vec3) -> M::Vec3 {
    let (s, m, e) = (origin::<M>(start_joint), origin::<M>(mid_joint), origin::<M>(end_joint));
    let (upper, lower, whole) = (M::vec3_sub(m, s), M::vec3_sub(e, m), M::vec3_sub(e, s));
    let mut axis = M::vec3_cross(upper, lower);
    if !(len2::<M>(axis) > 1e-8 * len2::<M>(upper) * len2::<M>(lower)) {
        axis = M::vec3_cross(pole_vector, whole);
        if !(len2::<M>(axis) > 1e-8 * len2::<M>(pole_vector) * len2::<M>(whole)) {
            let along = [whole, upper, lower].into_iter().find(|v| len2::<M>(*v) > 0.0).unwrap_or(M::vec3(0.0, 1.0, 0.0));
            axis = any_perpendicular::<M>(normalize::<M>(along));
        }
    }
    let local = if invertible::<M>(mid_joint) { M::mat4_transform_vector(&M::mat4_inverse(mid_joint), axis) } else { axis };
    let local = normalize::<M>(local);
    if len2::<M>(local) > 0.0 {
        local
    } else {
        M::vec3(1.0, 0.0, 0.0)
    }
}

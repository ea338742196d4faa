//! Aim / look-at: [`AimIkJob`] for one joint, [`AimChainJob`] spread over
//! several.

use super::math::{angle, axis_angle, from_to, invertible, len2, normalize, origin, quat_ok, reject, scale_and_limit, signed_angle_about, zero};
use super::{check_angle_limit, check_finite, check_unit_range, IkError};
use crate::math::{generic, GlamBackend, MathBackend};

/// Rotates one joint so that its `forward` axis (from the aiming point at
/// `offset`) points at `target`, with its `up` axis turned towards
/// `pole_vector`. The solver of ozz-animation's `IKAimJob`, plus an angle
/// limit.
///
/// Inputs are model space except `forward`, `up` and `offset`, which are in
/// the joint's local space; the output is a local-space correction
/// (`local.rotation = local.rotation * correction`).
///
/// With an `offset` (eyes in front of a head joint) the joint turns so that
/// the line from the offset point along `forward` passes through the target.
/// A target closer to the joint than the offset point, or on the joint
/// itself, cannot be aimed at: identity correction, `reached` false. When the
/// final forward is along the pole (or `up` is along `forward`) the up axis
/// is left where the shortest rotation puts it.
///
/// ```
/// use tromotion_core::*;
/// use tromotion_core::glam::{Mat4, Quat, Vec3};
/// let head = Mat4::from_translation(Vec3::new(0.0, 1.6, 0.0));
/// let (mut correction, mut reached) = (Quat::IDENTITY, false);
/// AimIkJob::<GlamBackend> {
///     joint: &head, target: Vec3::new(1.0, 1.6, 1.0),
///     forward: Vec3::Z, up: Vec3::Y, pole_vector: Vec3::Y, offset: Vec3::ZERO,
///     twist_angle: 0.0, weight: 1.0, max_angle: std::f32::consts::PI,
///     correction: &mut correction, reached: &mut reached,
/// }.run()?;
/// assert!((correction * Vec3::Z).dot(Vec3::new(1.0, 0.0, 1.0).normalize()) > 0.9999);
/// # Ok::<(), IkError>(())
/// ```
pub struct AimIkJob<'a, M: MathBackend = GlamBackend> {
    /// Model-space matrix of the aiming joint.
    pub joint: &'a M::Mat4,
    /// Model-space point to aim at.
    pub target: M::Vec3,
    /// The joint-local axis that should point at the target (normalised
    /// internally; not zero).
    pub forward: M::Vec3,
    /// The joint-local up axis, turned towards `pole_vector` (normalised
    /// internally; not zero). Best perpendicular to `forward`.
    pub up: M::Vec3,
    /// Model-space up reference (for a head: the character's up). Zero, or
    /// parallel to the aim direction, leaves the twist free.
    pub pole_vector: M::Vec3,
    /// Joint-local position of the aiming point (eyes, a gun muzzle); zero
    /// for the joint itself.
    pub offset: M::Vec3,
    /// Extra rotation in radians about the aim direction, after the pole
    /// alignment.
    pub twist_angle: f32,
    /// In `0..=1`: the fraction of the correction's angle to apply.
    pub weight: f32,
    /// Largest correction angle in radians (`>= 0`; `PI` or `f32::INFINITY`:
    /// no limit). The weighted correction is clamped to it, keeping its axis.
    pub max_angle: f32,
    /// Output: local-space correction of the joint.
    pub correction: &'a mut M::Quat,
    /// Output: true when the target can be aimed at and the full correction
    /// fits within `max_angle` (so at weight 1 the aim is exact); false for
    /// weight 0.
    pub reached: &'a mut bool,
}

impl<M: MathBackend> AimIkJob<'_, M> {
    /// Checks the inputs: everything finite, `weight` in `0..=1`, `max_angle`
    /// `>= 0`, `forward` and `up` not zero.
    pub fn validate(&self) -> Result<(), IkError> {
        if !generic::mat4_is_finite::<M>(self.joint) {
            return Err(IkError::NonFinite { what: "joint" });
        }
        validate_aim::<M>(self.target, self.forward, self.up, self.pole_vector, self.offset, self.twist_angle, self.weight)?;
        check_angle_limit("max_angle", self.max_angle)
    }

    /// Validates, then computes the correction.
    pub fn run(self) -> Result<(), IkError> {
        self.validate()?;
        let mut result = (M::quat_identity(), false);
        if self.weight > 0.0 && invertible::<M>(self.joint) {
            let inv = M::mat4_inverse(self.joint);
            let (forward, up) = (normalize::<M>(self.forward), normalize::<M>(self.up));
            if let Some(full) = aim_local::<M>(self.joint, &inv, self.target, forward, up, self.offset, self.pole_vector, self.twist_angle) {
                let (q, _) = scale_and_limit::<M>(full, self.weight, self.max_angle);
                if quat_ok::<M>(q) {
                    result = (q, angle::<M>(full) <= self.max_angle + 1e-6);
                }
            }
        }
        *self.correction = result.0;
        *self.reached = result.1;
        Ok(())
    }
}

/// Spreads an aim over a chain of joints (spine, neck, head): each joint, from
/// the first (closest to the root) to the last, takes its share of the
/// correction still needed to aim the last joint's `forward` (from `offset`)
/// at the target, within its own angle limit.
///
/// Joint `i` rotates by the fraction `weight * w[i] / (S - weight * (w[0] +
/// ... + w[i-1]))` of the remaining correction (`S` the sum of the
/// `joint_weights`), so at `weight` 1 the joints share the turn roughly in
/// proportion to their weights and the last one completes it (exactly, when
/// no limit cuts it). A joint stopped by its limit does not hand its rest
/// over to the earlier joints (they have already been solved).
///
/// The job moves the later joints' model matrices internally (by each
/// correction, about each joint) without touching the input, so it needs no
/// scratch buffer; the chain's joints need not be adjacent in the skeleton,
/// but each must be a descendant of the previous one. Multiply
/// `corrections[i]` onto joint `i`'s local rotation, then refresh model
/// matrices from the first joint's subtree down.
pub struct AimChainJob<'a, M: MathBackend = GlamBackend> {
    /// Model-space matrices of the chain's joints, first (root side, e.g. the
    /// lower spine) to last (e.g. the head).
    pub joints: &'a [M::Mat4],
    /// Each joint's share of the turn (`>= 0`, e.g. `[0.2, 0.3, 0.5]`; only
    /// ratios matter), one per joint.
    pub joint_weights: &'a [f32],
    /// Each joint's largest correction angle in radians (`>= 0`), one per
    /// joint; empty for no limits.
    pub max_angles: &'a [f32],
    /// Model-space point to aim at.
    pub target: M::Vec3,
    /// The **last** joint's local axis that should point at the target.
    pub forward: M::Vec3,
    /// The last joint's local up axis, turned towards `pole_vector`.
    pub up: M::Vec3,
    /// Model-space up reference.
    pub pole_vector: M::Vec3,
    /// Aiming point in the last joint's local space (the eyes); zero for the
    /// joint itself.
    pub offset: M::Vec3,
    /// Extra rotation in radians about the aim direction.
    pub twist_angle: f32,
    /// In `0..=1`: the overall amount of aim (0: identity everywhere).
    pub weight: f32,
    /// Output: one local-space correction per joint.
    pub corrections: &'a mut [M::Quat],
    /// Output: true when the target can be aimed at and the last joint's
    /// remaining correction fitted within its limit (at `weight` 1 the aim is
    /// then exact); false for weight 0.
    pub reached: &'a mut bool,
}

impl<M: MathBackend> AimChainJob<'_, M> {
    /// Checks the inputs: a non-empty chain, slice lengths, everything finite,
    /// weights in range, limits `>= 0`, `forward` and `up` not zero.
    pub fn validate(&self) -> Result<(), IkError> {
        let n = self.joints.len();
        if n == 0 {
            return Err(IkError::EmptyChain);
        }
        if self.joint_weights.len() != n {
            return Err(IkError::LengthMismatch { what: "aim chain joint_weights", actual: self.joint_weights.len(), expected: n });
        }
        if !self.max_angles.is_empty() && self.max_angles.len() != n {
            return Err(IkError::LengthMismatch { what: "aim chain max_angles", actual: self.max_angles.len(), expected: n });
        }
        if self.corrections.len() != n {
            return Err(IkError::LengthMismatch { what: "aim chain corrections", actual: self.corrections.len(), expected: n });
        }
        if !self.joints.iter().all(|m| generic::mat4_is_finite::<M>(m)) {
            return Err(IkError::NonFinite { what: "aim chain joint matrix" });
        }
        for &w in self.joint_weights {
            check_finite("aim chain joint weight", w)?;
            if w < 0.0 {
                return Err(IkError::OutOfRange { what: "aim chain joint weight", value: w, min: 0.0, max: f32::INFINITY });
            }
        }
        for &a in self.max_angles {
            check_angle_limit("aim chain max angle", a)?;
        }
        validate_aim::<M>(self.target, self.forward, self.up, self.pole_vector, self.offset, self.twist_angle, self.weight)
    }

    /// Validates, then computes the corrections.
    pub fn run(self) -> Result<(), IkError> {
        self.validate()?;
        let n = self.joints.len();
        self.corrections.fill(M::quat_identity());
        *self.reached = false;
        let total: f32 = self.joint_weights.iter().sum();
        if self.weight <= 0.0 || !(total > 0.0) || !total.is_finite() {
            return Ok(());
        }
        let last = &self.joints[n - 1];
        // Model-space rigid motion applied so far to everything below the
        // joints already corrected.
        let mut moved = M::mat4_identity();
        let mut done = 0.0f32;
        let mut reached = false;
        for i in 0..n {
            let w = self.joint_weights[i];
            let limit = self.max_angles.get(i).copied().unwrap_or(f32::INFINITY);
            let joint = M::mat4_mul(&moved, &self.joints[i]);
            let remaining = total - self.weight * done;
            let share = if remaining > 0.0 { (self.weight * w / remaining).clamp(0.0, 1.0) } else { 0.0 };
            done += w;
            if !invertible::<M>(&joint) {
                continue;
            }
            let inv = M::mat4_inverse(&joint);
            // The last joint's axes and aiming point, in this joint's space.
            let to_last = M::mat4_mul(&inv, &M::mat4_mul(&moved, last));
            let forward = normalize::<M>(M::mat4_transform_vector(&to_last, self.forward));
            let up = normalize::<M>(M::mat4_transform_vector(&to_last, self.up));
            let offset = M::mat4_transform_point(&to_last, self.offset);
            let Some(full) = aim_local::<M>(&joint, &inv, self.target, forward, up, offset, self.pole_vector, self.twist_angle) else {
                continue;
            };
            let (q, _) = scale_and_limit::<M>(full, share, limit);
            if !quat_ok::<M>(q) {
                continue;
            }
            self.corrections[i] = q;
            if i + 1 == n {
                reached = angle::<M>(full) <= limit + 1e-6;
            } else {
                // joint' = joint * R(q)  =>  descendants move by joint * R(q) * joint^-1.
                let rotation = M::mat4_from_trs(zero::<M>(), q, M::vec3(1.0, 1.0, 1.0));
                let delta = M::mat4_mul(&joint, &M::mat4_mul(&rotation, &inv));
                moved = M::mat4_mul(&delta, &moved);
            }
        }
        *self.reached = reached;
        Ok(())
    }
}

/// The checks both aim jobs share.
fn validate_aim<M: MathBackend>(target: M::Vec3, forward: M::Vec3, up: M::Vec3, pole: M::Vec3, offset: M::Vec3, twist: f32, weight: f32) -> Result<(), IkError> {
    for (what, v) in [("target", target), ("forward", forward), ("up", up), ("pole_vector", pole), ("offset", offset)] {
        if !generic::vec3_is_finite::<M>(v) {
            return Err(IkError::NonFinite { what });
        }
    }
    check_finite("twist_angle", twist)?;
    check_unit_range("weight", weight)?;
    for (what, v) in [("forward", forward), ("up", up)] {
        if len2::<M>(normalize::<M>(v)) == 0.0 {
            return Err(IkError::ZeroAxis { what });
        }
    }
    Ok(())
}

/// The full (weight 1, unlimited) local correction aiming unit `forward`
/// from `offset` at `target`, with unit `up` turned towards `pole` (`target`
/// and `pole` model space; `joint` the joint's model matrix, `inv_joint` its
/// inverse).
/// `None` when the target is on the joint or inside the offset's sphere.
#[allow(clippy::too_many_arguments)]
pub(super) fn aim_local<M: MathBackend>(joint: &M::Mat4, inv_joint: &M::Mat4, target: M::Vec3, forward: M::Vec3, up: M::Vec3, offset: M::Vec3, pole: M::Vec3, twist: f32) -> Option<M::Quat> {
    // The difference in model space first: a target exactly on the joint
    // gives exactly zero.
    let to_target = M::mat4_transform_vector(inv_joint, M::vec3_sub(target, origin::<M>(joint)));
    let r2 = len2::<M>(to_target);
    let o2 = len2::<M>(offset);
    if !(r2 > 0.0) || !r2.is_finite() || o2 > r2 {
        return None;
    }
    // The point of the aiming line (offset + forward * s, s >= 0) at the
    // target's distance from the joint: rotating it onto the target makes
    // the line pass through the target.
    let along = M::vec3_dot(offset, forward);
    let s = -along + (along * along - o2 + r2).max(0.0).sqrt();
    let aim = M::vec3_add(offset, M::vec3_scale(forward, s));
    let swing = from_to::<M>(aim, to_target);
    let axis = normalize::<M>(to_target);
    let pole_js = M::mat4_transform_vector(inv_joint, pole);
    let up_swung = M::quat_rotate_vec3(swing, up);
    let plane = if len2::<M>(reject::<M>(pole_js, axis)) > 1e-10 * len2::<M>(pole_js) {
        signed_angle_about::<M>(up_swung, pole_js, axis)
    } else {
        0.0
    };
    Some(M::quat_mul(axis_angle::<M>(axis, plane + twist), swing))
}

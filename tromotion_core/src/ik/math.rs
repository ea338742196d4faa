//! Small rotation helpers the IK solvers share, written against
//! [`MathBackend`] so every backend gets them (none is hot enough to need a
//! backend-specific version).

use crate::math::MathBackend;
use core::f32::consts::PI;

/// Squared length.
#[inline]
pub(crate) fn len2<M: MathBackend>(v: M::Vec3) -> f32 {
    M::vec3_dot(v, v)
}

/// Length.
#[inline]
pub(crate) fn len<M: MathBackend>(v: M::Vec3) -> f32 {
    len2::<M>(v).sqrt()
}

/// The zero vector.
#[inline]
pub(crate) fn zero<M: MathBackend>() -> M::Vec3 {
    M::vec3(0.0, 0.0, 0.0)
}

/// Unit vector along `v`, or zero when `v` is zero. Pre-scales by the largest
/// component so that very large (or very small) finite vectors normalise
/// without overflowing (or underflowing) the squared length.
#[inline]
pub(crate) fn normalize<M: MathBackend>(v: M::Vec3) -> M::Vec3 {
    let l2 = len2::<M>(v);
    if l2 > 1e-30 && l2 < 1e30 {
        return M::vec3_scale(v, l2.sqrt().recip());
    }
    let [x, y, z] = M::vec3_to_array(v);
    let m = x.abs().max(y.abs()).max(z.abs());
    if !(m > 0.0) || !m.is_finite() {
        return zero::<M>();
    }
    M::vec3_normalize_or_zero(M::vec3(x / m, y / m, z / m))
}

/// `v` without its component along the unit vector `axis`.
#[inline]
pub(crate) fn reject<M: MathBackend>(v: M::Vec3, axis: M::Vec3) -> M::Vec3 {
    M::vec3_sub(v, M::vec3_scale(axis, M::vec3_dot(v, axis)))
}

/// Some unit vector perpendicular to the unit vector `v`.
#[inline]
pub(crate) fn any_perpendicular<M: MathBackend>(v: M::Vec3) -> M::Vec3 {
    let [x, y, z] = M::vec3_to_array(v);
    // Cross with the axis the vector is least aligned with.
    let other = if x.abs() <= y.abs() && x.abs() <= z.abs() {
        M::vec3(1.0, 0.0, 0.0)
    } else if y.abs() <= z.abs() {
        M::vec3(0.0, 1.0, 0.0)
    } else {
        M::vec3(0.0, 0.0, 1.0)
    };
    normalize::<M>(M::vec3_cross(v, other))
}

/// The translation of an affine matrix (its origin in the parent space).
#[inline]
pub(crate) fn origin<M: MathBackend>(m: &M::Mat4) -> M::Vec3 {
    M::mat4_transform_point(m, zero::<M>())
}

/// Rotation of `angle` radians about the unit vector `axis` (right-hand rule).
#[inline]
pub(crate) fn axis_angle<M: MathBackend>(axis: M::Vec3, angle: f32) -> M::Quat {
    let (s, c) = (0.5 * angle).sin_cos();
    let [x, y, z] = M::vec3_to_array(axis);
    M::quat(x * s, y * s, z * s, c)
}

/// The shortest rotation taking the direction of `from` onto the direction of
/// `to`; identity when either is zero; half a turn about some perpendicular
/// axis when they are opposite.
pub(crate) fn from_to<M: MathBackend>(from: M::Vec3, to: M::Vec3) -> M::Quat {
    let (f, t) = (normalize::<M>(from), normalize::<M>(to));
    if len2::<M>(f) == 0.0 || len2::<M>(t) == 0.0 {
        return M::quat_identity();
    }
    let cross = M::vec3_cross(f, t);
    let dot = M::vec3_dot(f, t);
    if dot >= 0.0 {
        // (cross, 1 + dot) is the doubled half-angle quaternion; no
        // cancellation on this side.
        let [x, y, z] = M::vec3_to_array(cross);
        return M::quat_normalize(M::quat(x, y, z, 1.0 + dot));
    }
    // Beyond a quarter turn `1 + dot` cancels; take the angle from atan2 and
    // the axis from the cross product (or any perpendicular when opposite).
    // Rounding leaves a tiny cross product pointing anywhere: keep only its
    // part perpendicular to `from`, which is what a half turn needs.
    let sin = len::<M>(cross);
    let across = reject::<M>(cross, f);
    let axis = if len2::<M>(across) > 1e-30 { normalize::<M>(across) } else { any_perpendicular::<M>(f) };
    axis_angle::<M>(axis, sin.atan2(dot))
}

/// `q` with `w >= 0` (the same rotation, on the shorter arc from identity).
#[inline]
pub(crate) fn positive_w<M: MathBackend>(q: M::Quat) -> M::Quat {
    let [x, y, z, w] = M::quat_to_array(q);
    if w < 0.0 {
        M::quat(-x, -y, -z, -w)
    } else {
        q
    }
}

/// Rotation angle of a unit quaternion, in `0..=PI`.
#[inline]
pub(crate) fn angle<M: MathBackend>(q: M::Quat) -> f32 {
    let [x, y, z, w] = M::quat_to_array(q);
    2.0 * (x * x + y * y + z * z).sqrt().atan2(w.abs())
}

/// The same rotation axis as `q` (unit), with its angle replaced by
/// `min(angle(q) * fraction, max_angle)`. `fraction` in `0..=1` is an exact
/// fraction of the angle (slerp from identity), not an nlerp. Returns the
/// result and whether the limit cut the angle.
pub(crate) fn scale_and_limit<M: MathBackend>(q: M::Quat, fraction: f32, max_angle: f32) -> (M::Quat, bool) {
    let [x, y, z, w] = M::quat_to_array(positive_w::<M>(q));
    let s = (x * x + y * y + z * z).sqrt();
    if !(s > 0.0) {
        return (M::quat_identity(), false);
    }
    let half = s.atan2(w); // 0..=PI/2
    let full = 2.0 * half;
    let wanted = full * fraction.clamp(0.0, 1.0);
    let limited = wanted > max_angle;
    let target = if limited { max_angle.max(0.0) } else { wanted };
    if target == full {
        return (M::quat_normalize(M::quat(x, y, z, w)), false);
    }
    let (sn, cs) = (0.5 * target).sin_cos();
    let k = sn / s;
    (M::quat(x * k, y * k, z * k, cs), limited)
}

/// `angle` wrapped into `-PI..=PI`.
#[inline]
pub(crate) fn wrap_angle(angle: f32) -> f32 {
    if angle > PI {
        angle - 2.0 * PI
    } else if angle < -PI {
        angle + 2.0 * PI
    } else {
        angle
    }
}

/// Signed angle about the unit vector `axis` that turns `from` onto `to`
/// (both taken perpendicular to `axis`); 0 when either projection vanishes.
#[inline]
pub(crate) fn signed_angle_about<M: MathBackend>(from: M::Vec3, to: M::Vec3, axis: M::Vec3) -> f32 {
    let f = reject::<M>(from, axis);
    let t = reject::<M>(to, axis);
    let (f2, t2) = (len2::<M>(f), len2::<M>(t));
    if !(f2 > 1e-20) || !(t2 > 1e-20) {
        return 0.0;
    }
    let sin = M::vec3_dot(axis, M::vec3_cross(f, t));
    let cos = M::vec3_dot(f, t);
    sin.atan2(cos)
}

/// True when every component is finite and the length is 1 within `1e-3`.
#[inline]
pub(crate) fn quat_ok<M: MathBackend>(q: M::Quat) -> bool {
    let a = M::quat_to_array(q);
    a.iter().all(|c| c.is_finite()) && ((a[0] * a[0] + a[1] * a[1] + a[2] * a[2] + a[3] * a[3]) - 1.0).abs() < 1e-3
}

/// The linear part of `m` is invertible enough to work in its space.
#[inline]
pub(crate) fn invertible<M: MathBackend>(m: &M::Mat4) -> bool {
    let d = M::mat4_determinant(m);
    d.is_finite() && d.abs() > 1e-24
}

//! The math abstraction: every computation of the runtime goes through [`MathBackend`].
//!
//! An engine plugs in its own math library by implementing [`MathBackend`] for a
//! marker type; every runtime type (`Skeleton<M>`, `Clip<M>`, jobs, …) is generic
//! over it and defaults to [`GlamBackend`], whose types are exactly Bevy 0.19's
//! `Vec3`, `Quat` and `Mat4`, so a Bevy app passes them through without conversion.
//!
//! Conventions the implementation must follow (the same as glTF): right-handed,
//! column vectors (`M * v`), matrices stored column-major when converted to arrays,
//! quaternions `(x, y, z, w)` with `w` the scalar part, angles in radians.
//!
//! See `docs/math-backend.md` for a complete example of writing a backend.

mod glam_backend;
#[cfg(feature = "nalgebra")]
mod nalgebra_backend;

mod f4;
mod slerp;
pub(crate) mod rotation_vector;

pub use glam_backend::GlamBackend;
pub(crate) use f4::{Lanes, F4};
pub use slerp::slerp_weights;
pub(crate) use slerp::{SLERP_FOUR_TERMS_MIN_DOT, SLERP_SERIES_MIN_DOT, SLERP_U, SLERP_V};
#[cfg(feature = "nalgebra")]
pub use nalgebra_backend::NalgebraBackend;

use core::fmt::Debug;
use serde::{de::DeserializeOwned, Serialize};

/// Bounds every math value type must meet: plain copyable data, shareable across
/// threads, and serialisable with serde.
pub trait MathValue:
    Copy + Debug + PartialEq + Send + Sync + Serialize + DeserializeOwned + 'static
{
}
impl<T> MathValue for T where
    T: Copy + Debug + PartialEq + Send + Sync + Serialize + DeserializeOwned + 'static
{
}

/// The operations the runtime needs from a math library.
///
/// Implement it for an empty marker type (`struct MyEngineMath;`). Every method is
/// a small pure function; implementations should be `#[inline]`.
pub trait MathBackend: 'static + Sized + Send + Sync + Copy + Debug + Default + PartialEq {
    /// A 3D vector (positions, translations, scales, normals).
    type Vec3: MathValue;
    /// A rotation quaternion `(x, y, z, w)`. Values produced by the runtime are
    /// unit length; keys read from files are used as stored.
    type Quat: MathValue;
    /// A 4x4 matrix acting on column vectors.
    type Mat4: MathValue;

    // ---- Vec3 ----
    /// Builds a vector.
    fn vec3(x: f32, y: f32, z: f32) -> Self::Vec3;
    /// The vector's components.
    fn vec3_to_array(v: Self::Vec3) -> [f32; 3];
    /// `a + b`.
    fn vec3_add(a: Self::Vec3, b: Self::Vec3) -> Self::Vec3;
    /// `a - b`.
    fn vec3_sub(a: Self::Vec3, b: Self::Vec3) -> Self::Vec3;
    /// `v * s`.
    fn vec3_scale(v: Self::Vec3, s: f32) -> Self::Vec3;
    /// Component-wise product `a * b`.
    fn vec3_mul(a: Self::Vec3, b: Self::Vec3) -> Self::Vec3;
    /// Linear interpolation `a + (b - a) * t`.
    fn vec3_lerp(a: Self::Vec3, b: Self::Vec3, t: f32) -> Self::Vec3;
    /// Dot product.
    fn vec3_dot(a: Self::Vec3, b: Self::Vec3) -> f32;
    /// Cross product `a × b`.
    fn vec3_cross(a: Self::Vec3, b: Self::Vec3) -> Self::Vec3;
    /// Unit vector in the direction of `v`; `v` itself when its length is zero.
    fn vec3_normalize_or_zero(v: Self::Vec3) -> Self::Vec3;

    // ---- Quat ----
    /// Builds a quaternion from `(x, y, z, w)` as given (no normalisation).
    fn quat(x: f32, y: f32, z: f32, w: f32) -> Self::Quat;
    /// The quaternion's `(x, y, z, w)`.
    fn quat_to_array(q: Self::Quat) -> [f32; 4];
    /// The identity rotation.
    fn quat_identity() -> Self::Quat {
        Self::quat(0.0, 0.0, 0.0, 1.0)
    }
    /// Hamilton product `a * b` (apply `b`, then `a`).
    fn quat_mul(a: Self::Quat, b: Self::Quat) -> Self::Quat;
    /// Conjugate (the inverse of a unit quaternion).
    fn quat_conjugate(q: Self::Quat) -> Self::Quat;
    /// 4D dot product.
    fn quat_dot(a: Self::Quat, b: Self::Quat) -> f32;
    /// Unit quaternion in the direction of `q`; identity when `q` is zero.
    fn quat_normalize(q: Self::Quat) -> Self::Quat;
    /// Normalised linear interpolation along the shorter arc.
    fn quat_nlerp(a: Self::Quat, b: Self::Quat, t: f32) -> Self::Quat;
    /// Spherical linear interpolation along the shorter arc.
    fn quat_slerp(a: Self::Quat, b: Self::Quat, t: f32) -> Self::Quat;
    /// Component-wise `a + b` (for weighted quaternion sums).
    #[inline]
    fn quat_add(a: Self::Quat, b: Self::Quat) -> Self::Quat {
        let (a, b) = (Self::quat_to_array(a), Self::quat_to_array(b));
        Self::quat(a[0] + b[0], a[1] + b[1], a[2] + b[2], a[3] + b[3])
    }
    /// Component-wise `q * s`.
    #[inline]
    fn quat_scale(q: Self::Quat, s: f32) -> Self::Quat {
        let q = Self::quat_to_array(q);
        Self::quat(q[0] * s, q[1] * s, q[2] * s, q[3] * s)
    }
    /// Rotates a vector by a unit quaternion.
    fn quat_rotate_vec3(q: Self::Quat, v: Self::Vec3) -> Self::Vec3;

    // ---- Mat4 ----
    /// The identity matrix.
    fn mat4_identity() -> Self::Mat4;
    /// Builds a matrix from 16 column-major values.
    fn mat4_from_cols_array(m: &[f32; 16]) -> Self::Mat4;
    /// The matrix as 16 column-major values.
    fn mat4_to_cols_array(m: &Self::Mat4) -> [f32; 16];
    /// `T * R * S`: scale, then rotate, then translate. The rotation is used as
    /// stored (a non-unit quaternion is not renormalised, as in glTF viewers).
    fn mat4_from_trs(translation: Self::Vec3, rotation: Self::Quat, scale: Self::Vec3) -> Self::Mat4;
    /// Matrix product `a * b` (apply `b`, then `a`).
    fn mat4_mul(a: &Self::Mat4, b: &Self::Mat4) -> Self::Mat4;
    /// `parent * T * R * S` (the local-to-model step for one joint). The
    /// default builds the local matrix and multiplies; backends can fuse the
    /// two (glam's does: 13 instead of 16 column multiply-adds, no
    /// intermediate matrix).
    #[inline]
    fn mat4_mul_trs(parent: &Self::Mat4, translation: Self::Vec3, rotation: Self::Quat, scale: Self::Vec3) -> Self::Mat4 {
        Self::mat4_mul(parent, &Self::mat4_from_trs(translation, rotation, scale))
    }
    /// `a * b` for affine matrices (bottom row `0 0 0 1`, such as model-space
    /// joint matrices and inverse bind matrices). The default is
    /// [`MathBackend::mat4_mul`].
    #[inline]
    fn mat4_mul_affine(a: &Self::Mat4, b: &Self::Mat4) -> Self::Mat4 {
        Self::mat4_mul(a, b)
    }
    /// Inverse of an invertible matrix (undefined values for singular input; check
    /// [`MathBackend::mat4_determinant`] first when the input is untrusted).
    fn mat4_inverse(m: &Self::Mat4) -> Self::Mat4;
    /// Determinant.
    fn mat4_determinant(m: &Self::Mat4) -> f32;
    /// Transforms a point (`w = 1`, translation applied).
    fn mat4_transform_point(m: &Self::Mat4, p: Self::Vec3) -> Self::Vec3;
    /// Transforms a direction (`w = 0`, translation ignored).
    fn mat4_transform_vector(m: &Self::Mat4, v: Self::Vec3) -> Self::Vec3;
}

/// Shorthand for the vector type of backend `M`.
pub type Vec3Of<M> = <M as MathBackend>::Vec3;
/// Shorthand for the quaternion type of backend `M`.
pub type QuatOf<M> = <M as MathBackend>::Quat;
/// Shorthand for the matrix type of backend `M`.
pub type Mat4Of<M> = <M as MathBackend>::Mat4;

/// Reference implementations of composite operations in terms of array
/// conversions; used by backend-independent code paths that are not hot
/// (cubic splines, validation).
pub(crate) mod generic {
    use super::MathBackend;

    /// True when every component is finite.
    pub fn vec3_is_finite<M: MathBackend>(v: M::Vec3) -> bool {
        M::vec3_to_array(v).iter().all(|c| c.is_finite())
    }
    /// True when every component is finite.
    pub fn quat_is_finite<M: MathBackend>(q: M::Quat) -> bool {
        M::quat_to_array(q).iter().all(|c| c.is_finite())
    }
    /// True when every element is finite.
    pub fn mat4_is_finite<M: MathBackend>(m: &M::Mat4) -> bool {
        M::mat4_to_cols_array(m).iter().all(|c| c.is_finite())
    }

    /// Components with a magnitude below this are stored as exactly 0 when
    /// skeletons and clips are built. Exporters write values such as 1e-17 for
    /// "zero"; multiplied down a hierarchy they reach the subnormal range,
    /// where x86 float operations take microcode assists (about 100 cycles
    /// each), which made local-to-model on RobotExpressive twice as slow.
    /// 1e-16 is far below f32 precision relative to any unit-scale value.
    pub const FLUSH_TO_ZERO_BELOW: f32 = 1e-16;

    #[inline]
    fn flush(c: f32) -> f32 {
        if c.abs() < FLUSH_TO_ZERO_BELOW {
            0.0
        } else {
            c
        }
    }
    /// `v` with tiny components flushed to 0 (see [`FLUSH_TO_ZERO_BELOW`]).
    pub fn vec3_flush_tiny<M: MathBackend>(v: M::Vec3) -> M::Vec3 {
        let a = M::vec3_to_array(v).map(flush);
        M::vec3(a[0], a[1], a[2])
    }
    /// `q` with tiny components flushed to 0 (see [`FLUSH_TO_ZERO_BELOW`]).
    pub fn quat_flush_tiny<M: MathBackend>(q: M::Quat) -> M::Quat {
        let a = M::quat_to_array(q).map(flush);
        M::quat(a[0], a[1], a[2], a[3])
    }
    /// `m` with tiny elements flushed to 0 (see [`FLUSH_TO_ZERO_BELOW`]).
    pub fn mat4_flush_tiny<M: MathBackend>(m: &M::Mat4) -> M::Mat4 {
        M::mat4_from_cols_array(&M::mat4_to_cols_array(m).map(flush))
    }
}

//! A second backend over [nalgebra](https://nalgebra.org), behind the `nalgebra`
//! feature: it proves the runtime depends on [`MathBackend`] only.

use super::MathBackend;
use nalgebra::{Matrix4, Quaternion, Vector3, Vector4};

/// Math through nalgebra: `Vector3<f32>`, `Quaternion<f32>`, `Matrix4<f32>`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct NalgebraBackend;

impl MathBackend for NalgebraBackend {
    type Vec3 = Vector3<f32>;
    type Quat = Quaternion<f32>;
    type Mat4 = Matrix4<f32>;

    #[inline]
    fn vec3(x: f32, y: f32, z: f32) -> Vector3<f32> {
        Vector3::new(x, y, z)
    }
    #[inline]
    fn vec3_to_array(v: Vector3<f32>) -> [f32; 3] {
        [v.x, v.y, v.z]
    }
    #[inline]
    fn vec3_add(a: Vector3<f32>, b: Vector3<f32>) -> Vector3<f32> {
        a + b
    }
    #[inline]
    fn vec3_sub(a: Vector3<f32>, b: Vector3<f32>) -> Vector3<f32> {
        a - b
    }
    #[inline]
    fn vec3_scale(v: Vector3<f32>, s: f32) -> Vector3<f32> {
        v * s
    }
    #[inline]
    fn vec3_mul(a: Vector3<f32>, b: Vector3<f32>) -> Vector3<f32> {
        a.component_mul(&b)
    }
    #[inline]
    fn vec3_lerp(a: Vector3<f32>, b: Vector3<f32>, t: f32) -> Vector3<f32> {
        a.lerp(&b, t)
    }
    #[inline]
    fn vec3_dot(a: Vector3<f32>, b: Vector3<f32>) -> f32 {
        a.dot(&b)
    }
    #[inline]
    fn vec3_cross(a: Vector3<f32>, b: Vector3<f32>) -> Vector3<f32> {
        a.cross(&b)
    }
    #[inline]
    fn vec3_normalize_or_zero(v: Vector3<f32>) -> Vector3<f32> {
        v.try_normalize(0.0).unwrap_or(Vector3::zeros())
    }

    #[inline]
    fn quat(x: f32, y: f32, z: f32, w: f32) -> Quaternion<f32> {
        Quaternion::new(w, x, y, z)
    }
    #[inline]
    fn quat_to_array(q: Quaternion<f32>) -> [f32; 4] {
        [q.i, q.j, q.k, q.w]
    }
    #[inline]
    fn quat_mul(a: Quaternion<f32>, b: Quaternion<f32>) -> Quaternion<f32> {
        a * b
    }
    #[inline]
    fn quat_conjugate(q: Quaternion<f32>) -> Quaternion<f32> {
        q.conjugate()
    }
    #[inline]
    fn quat_dot(a: Quaternion<f32>, b: Quaternion<f32>) -> f32 {
        a.coords.dot(&b.coords)
    }
    #[inline]
    fn quat_normalize(q: Quaternion<f32>) -> Quaternion<f32> {
        let len_sq = q.coords.norm_squared();
        if len_sq > 0.0 && len_sq.is_finite() {
            Quaternion::from(q.coords / len_sq.sqrt())
        } else {
            Quaternion::identity()
        }
    }
    #[inline]
    fn quat_nlerp(a: Quaternion<f32>, b: Quaternion<f32>, t: f32) -> Quaternion<f32> {
        let va = a.coords;
        let mut vb = b.coords;
        if va.dot(&vb) < 0.0 {
            vb = -vb;
        }
        Self::quat_normalize(Quaternion::from(va + (vb - va) * t))
    }
    #[inline]
    fn quat_slerp(a: Quaternion<f32>, b: Quaternion<f32>, t: f32) -> Quaternion<f32> {
        let va: Vector4<f32> = a.coords;
        let mut vb: Vector4<f32> = b.coords;
        let mut dot = va.dot(&vb);
        if dot < 0.0 {
            vb = -vb;
            dot = -dot;
        }
        if dot > 0.9995 {
            return Self::quat_normalize(Quaternion::from(va + (vb - va) * t));
        }
        let (wa, wb) = super::slerp::key_weights(dot, t);
        Quaternion::from(va * wa + vb * wb)
    }
    #[inline]
    fn quat_add(a: Quaternion<f32>, b: Quaternion<f32>) -> Quaternion<f32> {
        a + b
    }
    #[inline]
    fn quat_scale(q: Quaternion<f32>, s: f32) -> Quaternion<f32> {
        q * s
    }
    #[inline]
    fn quat_rotate_vec3(q: Quaternion<f32>, v: Vector3<f32>) -> Vector3<f32> {
        // v' = v + 2w (u × v) + 2 u × (u × v), u = vector part.
        let u = q.imag();
        let t = u.cross(&v) * 2.0;
        v + t * q.w + u.cross(&t)
    }

    #[inline]
    fn mat4_identity() -> Matrix4<f32> {
        Matrix4::identity()
    }
    #[inline]
    fn mat4_from_cols_array(m: &[f32; 16]) -> Matrix4<f32> {
        Matrix4::from_column_slice(m)
    }
    #[inline]
    fn mat4_to_cols_array(m: &Matrix4<f32>) -> [f32; 16] {
        let mut out = [0.0; 16];
        out.copy_from_slice(m.as_slice());
        out
    }
    #[inline]
    fn mat4_from_trs(t: Vector3<f32>, q: Quaternion<f32>, s: Vector3<f32>) -> Matrix4<f32> {
        // Same expansion as glTF viewers: the quaternion is used as stored.
        let (x, y, z, w) = (q.i, q.j, q.k, q.w);
        let (x2, y2, z2) = (x + x, y + y, z + z);
        let (xx, xy, xz) = (x * x2, x * y2, x * z2);
        let (yy, yz, zz) = (y * y2, y * z2, z * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        Matrix4::new(
            (1.0 - (yy + zz)) * s.x,
            (xy - wz) * s.y,
            (xz + wy) * s.z,
            t.x,
            (xy + wz) * s.x,
            (1.0 - (xx + zz)) * s.y,
            (yz - wx) * s.z,
            t.y,
            (xz - wy) * s.x,
            (yz + wx) * s.y,
            (1.0 - (xx + yy)) * s.z,
            t.z,
            0.0,
            0.0,
            0.0,
            1.0,
        )
    }
    #[inline]
    fn mat4_mul(a: &Matrix4<f32>, b: &Matrix4<f32>) -> Matrix4<f32> {
        a * b
    }
    #[inline]
    fn mat4_inverse(m: &Matrix4<f32>) -> Matrix4<f32> {
        m.try_inverse().unwrap_or(Matrix4::from_element(f32::NAN))
    }
    #[inline]
    fn mat4_determinant(m: &Matrix4<f32>) -> f32 {
        m.determinant()
    }
    #[inline]
    fn mat4_transform_point(m: &Matrix4<f32>, p: Vector3<f32>) -> Vector3<f32> {
        m.fixed_view::<3, 3>(0, 0) * p + m.fixed_view::<3, 1>(0, 3)
    }
    #[inline]
    fn mat4_transform_vector(m: &Matrix4<f32>, v: Vector3<f32>) -> Vector3<f32> {
        m.fixed_view::<3, 3>(0, 0) * v
    }
}

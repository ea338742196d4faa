//! The default backend: glam 0.32, the version Bevy 0.19 uses.

use super::MathBackend;
use glam::{Mat4, Quat, Vec3, Vec4};

/// Math through [glam](https://docs.rs/glam) (`Vec3`, `Quat`, `Mat4`): the types
/// Bevy 0.19 re-exports, so Bevy values pass through unconverted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash)]
pub struct GlamBackend;

impl MathBackend for GlamBackend {
    type Vec3 = Vec3;
    type Quat = Quat;
    type Mat4 = Mat4;

    #[inline]
    fn vec3(x: f32, y: f32, z: f32) -> Vec3 {
        Vec3::new(x, y, z)
    }
    #[inline]
    fn vec3_to_array(v: Vec3) -> [f32; 3] {
        v.to_array()
    }
    #[inline]
    fn vec3_add(a: Vec3, b: Vec3) -> Vec3 {
        a + b
    }
    #[inline]
    fn vec3_sub(a: Vec3, b: Vec3) -> Vec3 {
        a - b
    }
    #[inline]
    fn vec3_scale(v: Vec3, s: f32) -> Vec3 {
        v * s
    }
    #[inline]
    fn vec3_mul(a: Vec3, b: Vec3) -> Vec3 {
        a * b
    }
    #[inline]
    fn vec3_lerp(a: Vec3, b: Vec3, t: f32) -> Vec3 {
        a + (b - a) * t
    }
    #[inline]
    fn vec3_dot(a: Vec3, b: Vec3) -> f32 {
        a.dot(b)
    }
    #[inline]
    fn vec3_cross(a: Vec3, b: Vec3) -> Vec3 {
        a.cross(b)
    }
    #[inline]
    fn vec3_normalize_or_zero(v: Vec3) -> Vec3 {
        v.normalize_or_zero()
    }

    #[inline]
    fn quat(x: f32, y: f32, z: f32, w: f32) -> Quat {
        Quat::from_xyzw(x, y, z, w)
    }
    #[inline]
    fn quat_to_array(q: Quat) -> [f32; 4] {
        q.to_array()
    }
    #[inline]
    fn quat_identity() -> Quat {
        Quat::IDENTITY
    }
    #[inline]
    fn quat_mul(a: Quat, b: Quat) -> Quat {
        a * b
    }
    #[inline]
    fn quat_conjugate(q: Quat) -> Quat {
        q.conjugate()
    }
    #[inline]
    fn quat_dot(a: Quat, b: Quat) -> f32 {
        a.dot(b)
    }
    #[inline]
    fn quat_normalize(q: Quat) -> Quat {
        let v = Vec4::from(q);
        let len_sq = v.length_squared();
        if len_sq > 0.0 && len_sq.is_finite() {
            Quat::from_vec4(v * len_sq.sqrt().recip())
        } else {
            Quat::IDENTITY
        }
    }
    #[inline]
    fn quat_nlerp(a: Quat, b: Quat, t: f32) -> Quat {
        let va = Vec4::from(a);
        let mut vb = Vec4::from(b);
        if va.dot(vb) < 0.0 {
            vb = -vb;
        }
        Self::quat_normalize(Quat::from_vec4(va + (vb - va) * t))
    }
    #[inline]
    fn quat_slerp(a: Quat, b: Quat, t: f32) -> Quat {
        let va = Vec4::from(a);
        let mut vb = Vec4::from(b);
        let mut dot = va.dot(vb);
        if dot < 0.0 {
            vb = -vb;
            dot = -dot;
        }
        if dot > 0.9995 {
            return Self::quat_normalize(Quat::from_vec4(va + (vb - va) * t));
        }
        let (wa, wb) = super::slerp::key_weights(dot, t);
        Quat::from_vec4(va * wa + vb * wb)
    }
    #[inline]
    fn quat_add(a: Quat, b: Quat) -> Quat {
        a + b
    }
    #[inline]
    fn quat_scale(q: Quat, s: f32) -> Quat {
        q * s
    }
    #[inline]
    fn quat_rotate_vec3(q: Quat, v: Vec3) -> Vec3 {
        q * v
    }

    #[inline]
    fn mat4_identity() -> Mat4 {
        Mat4::IDENTITY
    }
    #[inline]
    fn mat4_from_cols_array(m: &[f32; 16]) -> Mat4 {
        Mat4::from_cols_array(m)
    }
    #[inline]
    fn mat4_to_cols_array(m: &Mat4) -> [f32; 16] {
        m.to_cols_array()
    }
    #[inline]
    fn mat4_from_trs(translation: Vec3, rotation: Quat, scale: Vec3) -> Mat4 {
        Mat4::from_scale_rotation_translation(scale, rotation, translation)
    }
    #[inline]
    fn mat4_mul(a: &Mat4, b: &Mat4) -> Mat4 {
        *a * *b
    }
    #[inline]
    fn mat4_mul_trs(p: &Mat4, translation: Vec3, rotation: Quat, scale: Vec3) -> Mat4 {
        // Rotation matrix columns (as in `Mat4::from_quat`), scaled, each
        // multiplied by the parent's upper 3x4 only: the local matrix's last
        // row is 0 0 0 1.
        let (x, y, z, w) = (rotation.x, rotation.y, rotation.z, rotation.w);
        let (x2, y2, z2) = (x + x, y + y, z + z);
        let (xx, xy, xz) = (x * x2, x * y2, x * z2);
        let (yy, yz, zz) = (y * y2, y * z2, z * z2);
        let (wx, wy, wz) = (w * x2, w * y2, w * z2);
        let column = |a: f32, b: f32, c: f32, s: f32| p.x_axis * (a * s) + p.y_axis * (b * s) + p.z_axis * (c * s);
        Mat4::from_cols(
            column(1.0 - (yy + zz), xy + wz, xz - wy, scale.x),
            column(xy - wz, 1.0 - (xx + zz), yz + wx, scale.y),
            column(xz + wy, yz - wx, 1.0 - (xx + yy), scale.z),
            p.x_axis * translation.x + p.y_axis * translation.y + p.z_axis * translation.z + p.w_axis,
        )
    }
    #[inline]
    fn mat4_mul_affine(a: &Mat4, b: &Mat4) -> Mat4 {
        let column = |c: Vec4| a.x_axis * c.x + a.y_axis * c.y + a.z_axis * c.z;
        Mat4::from_cols(column(b.x_axis), column(b.y_axis), column(b.z_axis), column(b.w_axis) + a.w_axis)
    }
    #[inline]
    fn mat4_inverse(m: &Mat4) -> Mat4 {
        m.inverse()
    }
    #[inline]
    fn mat4_determinant(m: &Mat4) -> f32 {
        m.determinant()
    }
    #[inline]
    fn mat4_transform_point(m: &Mat4, p: Vec3) -> Vec3 {
        m.transform_point3(p)
    }
    #[inline]
    fn mat4_transform_vector(m: &Mat4, v: Vec3) -> Vec3 {
        m.transform_vector3(v)
    }
}

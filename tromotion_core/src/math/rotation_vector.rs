//! Rotation vectors (axis × angle, radians): the log and exp of unit
//! quaternions, for offsets that add and decay like vectors.

use super::MathBackend;

/// The log of a unit quaternion: its rotation vector (axis × angle, the
/// shortest of the two arcs).
pub(crate) fn rotation_vector<M: MathBackend>(q: M::Quat) -> [f32; 3] {
    let [x, y, z, w] = M::quat_to_array(q);
    let (x, y, z, w) = if w < 0.0 { (-x, -y, -z, -w) } else { (x, y, z, w) };
    let s = (x * x + y * y + z * z).sqrt();
    if s < 1e-8 {
        // Small angles: angle ≈ 2 sin(angle / 2).
        return [2.0 * x, 2.0 * y, 2.0 * z];
    }
    let angle = 2.0 * s.atan2(w);
    let k = angle / s;
    [x * k, y * k, z * k]
}

/// The unit quaternion of a rotation vector.
pub(crate) fn from_rotation_vector<M: MathBackend>(r: [f32; 3]) -> M::Quat {
    let angle = (r[0] * r[0] + r[1] * r[1] + r[2] * r[2]).sqrt();
    if angle < 1e-8 {
        return M::quat_normalize(M::quat(0.5 * r[0], 0.5 * r[1], 0.5 * r[2], 1.0));
    }
    let k = (0.5 * angle).sin() / angle;
    M::quat(r[0] * k, r[1] * k, r[2] * k, (0.5 * angle).cos())
}

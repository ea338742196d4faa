//! Small, deterministic `f64` vector / quaternion / matrix math.
//!
//! The generated file must be byte-for-byte identical on every platform, so
//! this module never calls the platform `libm` (`sin`, `cos`, `atan2`, ...),
//! whose last-bit results may differ between systems. Only IEEE-754 basic
//! operations (`+ - * /`, `sqrt`, `round`) are used; they are correctly rounded
//! and therefore reproducible. Everything is computed in `f64` and rounded to
//! `f32` only when written to the file.

use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::ops::{Add, Mul, Neg, Sub};

/// Degrees to radians.
pub fn deg(d: f64) -> f64 {
    d * (PI / 180.0)
}

/// Deterministic sine (Taylor series after range reduction to `[-pi/2, pi/2]`).
pub fn sin(x: f64) -> f64 {
    let r = x - (x / TAU).round() * TAU;
    let r = if r > FRAC_PI_2 {
        PI - r
    } else if r < -FRAC_PI_2 {
        -PI - r
    } else {
        r
    };
    let r2 = r * r;
    let mut term = r;
    let mut sum = r;
    for n in 1..=12u32 {
        let k = f64::from(2 * n);
        term *= -r2 / (k * (k + 1.0));
        sum += term;
    }
    sum
}

/// Deterministic cosine.
pub fn cos(x: f64) -> f64 {
    sin(x + FRAC_PI_2)
}

/// Rounds to `f32`, flushing rounding noise (`|x| < 1e-12`, including `-0.0`)
/// to `0.0` so the JSON stays clean (`0.0` rather than `2.7e-17` / `-0.0`).
pub fn to_f32(x: f64) -> f32 {
    if x.abs() < 1e-12 {
        0.0
    } else {
        x as f32
    }
}

/// A 3D vector.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vec3 {
    /// X component (character's left).
    pub x: f64,
    /// Y component (up).
    pub y: f64,
    /// Z component (character's forward).
    pub z: f64,
}

impl Vec3 {
    /// The zero vector.
    pub const ZERO: Vec3 = Vec3::new(0.0, 0.0, 0.0);
    /// Unit X.
    pub const X: Vec3 = Vec3::new(1.0, 0.0, 0.0);
    /// Unit Y.
    pub const Y: Vec3 = Vec3::new(0.0, 1.0, 0.0);
    /// Unit Z.
    pub const Z: Vec3 = Vec3::new(0.0, 0.0, 1.0);

    /// Creates a vector.
    pub const fn new(x: f64, y: f64, z: f64) -> Self {
        Vec3 { x, y, z }
    }

    /// Converts from stored `f32` components.
    pub fn from_f32(v: [f32; 3]) -> Self {
        Vec3::new(f64::from(v[0]), f64::from(v[1]), f64::from(v[2]))
    }

    /// Rounds to `f32` components (see [`to_f32`]).
    pub fn to_f32(self) -> [f32; 3] {
        [to_f32(self.x), to_f32(self.y), to_f32(self.z)]
    }

    /// Dot product.
    pub fn dot(self, o: Vec3) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z
    }

    /// Cross product.
    pub fn cross(self, o: Vec3) -> Vec3 {
        Vec3::new(
            self.y * o.z - self.z * o.y,
            self.z * o.x - self.x * o.z,
            self.x * o.y - self.y * o.x,
        )
    }

    /// Euclidean length.
    pub fn length(self) -> f64 {
        self.dot(self).sqrt()
    }

    /// Unit vector in the same direction.
    pub fn normalize(self) -> Vec3 {
        self * (1.0 / self.length())
    }

    /// Mirrors across the YZ plane (left <-> right).
    pub fn mirror_x(self) -> Vec3 {
        Vec3::new(-self.x, self.y, self.z)
    }
}

impl Add for Vec3 {
    type Output = Vec3;
    fn add(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x + o.x, self.y + o.y, self.z + o.z)
    }
}

impl Sub for Vec3 {
    type Output = Vec3;
    fn sub(self, o: Vec3) -> Vec3 {
        Vec3::new(self.x - o.x, self.y - o.y, self.z - o.z)
    }
}

impl Mul<f64> for Vec3 {
    type Output = Vec3;
    fn mul(self, s: f64) -> Vec3 {
        Vec3::new(self.x * s, self.y * s, self.z * s)
    }
}

impl Neg for Vec3 {
    type Output = Vec3;
    fn neg(self) -> Vec3 {
        Vec3::new(-self.x, -self.y, -self.z)
    }
}

/// A rotation quaternion, glTF component order `(x, y, z, w)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Quat {
    /// X component.
    pub x: f64,
    /// Y component.
    pub y: f64,
    /// Z component.
    pub z: f64,
    /// W (scalar) component.
    pub w: f64,
}

impl Quat {
    /// The identity rotation.
    pub const IDENTITY: Quat = Quat::new(0.0, 0.0, 0.0, 1.0);

    /// Creates a quaternion from raw components.
    pub const fn new(x: f64, y: f64, z: f64, w: f64) -> Self {
        Quat { x, y, z, w }
    }

    /// Converts from stored `f32` components.
    pub fn from_f32(q: [f32; 4]) -> Self {
        let f = f64::from;
        Quat::new(f(q[0]), f(q[1]), f(q[2]), f(q[3]))
    }

    /// Normalises, then rounds to `f32` components.
    pub fn to_f32(self) -> [f32; 4] {
        let q = self.normalize();
        [to_f32(q.x), to_f32(q.y), to_f32(q.z), to_f32(q.w)]
    }

    /// Rotation of `angle` radians about the unit vector `axis`.
    pub fn from_axis_angle(axis: Vec3, angle: f64) -> Self {
        let (s, c) = (sin(angle * 0.5), cos(angle * 0.5));
        Quat::new(axis.x * s, axis.y * s, axis.z * s, c)
    }

    /// Rotation about the unit `axis` by the angle in `[0, pi]` whose cosine is
    /// `cos_angle` (half-angle formulas; avoids an `acos`).
    pub fn from_axis_cos(axis: Vec3, cos_angle: f64) -> Self {
        let c = cos_angle.clamp(-1.0, 1.0);
        let s = ((1.0 - c) * 0.5).sqrt();
        Quat::new(axis.x * s, axis.y * s, axis.z * s, ((1.0 + c) * 0.5).sqrt())
    }

    /// Shortest rotation taking unit vector `from` onto unit vector `to`.
    /// Anti-parallel inputs rotate half a turn about X.
    pub fn from_rotation_arc(from: Vec3, to: Vec3) -> Self {
        let d = from.dot(to);
        if d < -0.999_999 {
            return Quat::new(1.0, 0.0, 0.0, 0.0);
        }
        let c = from.cross(to);
        Quat::new(c.x, c.y, c.z, 1.0 + d).normalize()
    }

    /// 4D dot product.
    pub fn dot(self, o: Quat) -> f64 {
        self.x * o.x + self.y * o.y + self.z * o.z + self.w * o.w
    }

    /// Unit quaternion in the same direction.
    pub fn normalize(self) -> Quat {
        let inv = 1.0 / self.dot(self).sqrt();
        Quat::new(self.x * inv, self.y * inv, self.z * inv, self.w * inv)
    }

    /// Inverse of a unit quaternion.
    pub fn conjugate(self) -> Quat {
        Quat::new(-self.x, -self.y, -self.z, self.w)
    }

    /// Negated components (same rotation, other hemisphere).
    pub fn negate(self) -> Quat {
        Quat::new(-self.x, -self.y, -self.z, -self.w)
    }

    /// Rotates a vector.
    pub fn rotate(self, v: Vec3) -> Vec3 {
        let u = Vec3::new(self.x, self.y, self.z);
        let t = u.cross(v) * 2.0;
        v + t * self.w + u.cross(t)
    }
}

impl Mul for Quat {
    type Output = Quat;
    /// Hamilton product: `(a * b)` applies `b` first, then `a`.
    fn mul(self, b: Quat) -> Quat {
        let a = self;
        Quat::new(
            a.w * b.x + a.x * b.w + a.y * b.z - a.z * b.y,
            a.w * b.y - a.x * b.z + a.y * b.w + a.z * b.x,
            a.w * b.z + a.x * b.y - a.y * b.x + a.z * b.w,
            a.w * b.w - a.x * b.x - a.y * b.y - a.z * b.z,
        )
    }
}

/// A 4x4 matrix, column-major (`m[col * 4 + row]`), like glTF.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Mat4(pub [f64; 16]);

impl Mat4 {
    /// The identity matrix.
    pub const IDENTITY: Mat4 = Mat4([
        1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0, 1.0,
    ]);

    /// `T * R` (unit scale) from a translation and a unit rotation.
    pub fn from_translation_rotation(t: Vec3, q: Quat) -> Self {
        let (x, y, z, w) = (q.x, q.y, q.z, q.w);
        Mat4([
            1.0 - 2.0 * (y * y + z * z),
            2.0 * (x * y + z * w),
            2.0 * (x * z - y * w),
            0.0,
            2.0 * (x * y - z * w),
            1.0 - 2.0 * (x * x + z * z),
            2.0 * (y * z + x * w),
            0.0,
            2.0 * (x * z + y * w),
            2.0 * (y * z - x * w),
            1.0 - 2.0 * (x * x + y * y),
            0.0,
            t.x,
            t.y,
            t.z,
            1.0,
        ])
    }

    /// Matrix product `self * b`.
    pub fn mul(&self, b: &Mat4) -> Mat4 {
        let mut r = [0.0; 16];
        for c in 0..4 {
            for row in 0..4 {
                let mut s = 0.0;
                for k in 0..4 {
                    s += self.0[k * 4 + row] * b.0[c * 4 + k];
                }
                r[c * 4 + row] = s;
            }
        }
        Mat4(r)
    }

    /// General inverse by Gauss-Jordan elimination with partial pivoting
    /// (panics on singular input).
    pub fn inverse(&self) -> Mat4 {
        // Work on rows of the augmented matrix [A | I]; a[r][c] = A(row r, col c).
        let mut a = [[0.0; 8]; 4];
        for (r, row) in a.iter_mut().enumerate() {
            for (c, v) in row[..4].iter_mut().enumerate() {
                *v = self.0[c * 4 + r];
            }
            row[4 + r] = 1.0;
        }
        for col in 0..4 {
            let pivot = (col..4)
                .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
                .expect("non-empty range");
            assert!(a[pivot][col].abs() > 1e-12, "singular matrix");
            a.swap(col, pivot);
            let inv = 1.0 / a[col][col];
            a[col].iter_mut().for_each(|v| *v *= inv);
            for r in 0..4 {
                if r != col {
                    let f = a[r][col];
                    let pivot_row = a[col];
                    a[r].iter_mut().zip(pivot_row).for_each(|(v, p)| *v -= f * p);
                }
            }
        }
        let mut m = [0.0; 16];
        for (r, row) in a.iter().enumerate() {
            for c in 0..4 {
                m[c * 4 + r] = row[4 + c];
            }
        }
        Mat4(m)
    }

    /// Translation column.
    pub fn translation(&self) -> Vec3 {
        Vec3::new(self.0[12], self.0[13], self.0[14])
    }

    /// Rounds to `f32` components (column-major).
    pub fn to_f32(&self) -> [f32; 16] {
        self.0.map(to_f32)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn trig_matches_std_closely() {
        for i in -100..=100 {
            let x = f64::from(i) * 0.173;
            assert!((sin(x) - x.sin()).abs() < 1e-14, "sin({x})");
            assert!((cos(x) - x.cos()).abs() < 1e-14, "cos({x})");
        }
    }

    #[test]
    fn inverse_roundtrip() {
        let q = Quat::from_axis_angle(Vec3::new(1.0, 2.0, 3.0).normalize(), 0.7);
        let m = Mat4::from_translation_rotation(Vec3::new(0.3, -1.0, 2.0), q);
        let p = m.mul(&m.inverse());
        for (a, b) in p.0.iter().zip(Mat4::IDENTITY.0.iter()) {
            assert!((a - b).abs() < 1e-12);
        }
    }
}

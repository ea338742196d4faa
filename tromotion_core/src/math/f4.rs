//! [`F4`]: four `f32` lanes, the structure-of-arrays unit of the compressed
//! sampler (one lane per track, as ozz's `SimdFloat4`): `glam::Vec4`, which
//! is one SSE2 / NEON / WASM SIMD register (scalar elsewhere), with the few
//! lane operations glam does not name, in safe Rust only.

use glam::Vec4;

/// Four lanes of `f32`.
pub(crate) type F4 = Vec4;

/// Lane masks for [`Lanes::select_bits`]: entry `m` has lane `l` set where
/// bit `l` of `m` is.
const SELECT_MASKS: [glam::BVec4A; 16] = {
    let mut table = [glam::BVec4A::FALSE; 16];
    let mut m = 0;
    while m < 16 {
        table[m] = glam::BVec4A::new(m & 1 != 0, m & 2 != 0, m & 4 != 0, m & 8 != 0);
        m += 1;
    }
    table
};

/// Lane operations on [`F4`] beyond glam's.
pub(crate) trait Lanes: Sized {
    /// Lane-wise `i as f32` (exact below 2^24).
    fn from_i32(i: [i32; 4]) -> Self;
    /// Lane-wise `u as f32`.
    fn from_u8(u: [u8; 4]) -> Self;
    /// Lane-wise `-1` where `self < 0`, else `+1`.
    fn sign_of(self) -> Self;
    /// Lane `l` from `on` where bit `l` of `mask` is set, else from `self`.
    fn select_bits(self, mask: u8, on: Self) -> Self;
    /// Bit `l` set where lane `l` of `self` is below `v`.
    fn lanes_below(self, v: f32) -> u8;
}

impl Lanes for Vec4 {
    #[inline(always)]
    fn from_i32(i: [i32; 4]) -> Self {
        glam::IVec4::from_array(i).as_vec4()
    }
    #[inline(always)]
    fn from_u8(u: [u8; 4]) -> Self {
        Self::from_i32([u[0] as i32, u[1] as i32, u[2] as i32, u[3] as i32])
    }
    #[inline(always)]
    fn sign_of(self) -> Self {
        Vec4::select(self.cmplt(Vec4::ZERO), Vec4::NEG_ONE, Vec4::ONE)
    }
    #[inline(always)]
    fn select_bits(self, mask: u8, on: Self) -> Self {
        // One load of a ready mask (`BVec4A::new` at run time looks each
        // lane up in a table and packs them).
        Vec4::select(SELECT_MASKS[(mask & 15) as usize], on, self)
    }
    #[inline(always)]
    fn lanes_below(self, v: f32) -> u8 {
        self.cmplt(Vec4::splat(v)).bitmask() as u8
    }
}

#[cfg(test)]
mod tests {
    use super::{Lanes, F4};

    #[test]
    fn lanes_stay_apart() {
        let a = F4::from_array([1.0, -2.0, 4.0, 9.0]);
        let b = F4::from_array([0.5, 3.0, -1.0, 2.0]);
        assert_eq!((a * b - b).to_array(), [0.0, -9.0, -3.0, 16.0]);
        assert_eq!(a.sign_of().to_array(), [1.0, -1.0, 1.0, 1.0]);
        assert_eq!(F4::from_array([-0.0, 0.0, -1e-30, 1e-30]).sign_of().to_array(), [1.0, 1.0, -1.0, 1.0]);
        assert_eq!(a.select_bits(0b1010, b).to_array(), [1.0, 3.0, 4.0, 2.0]);
        for mask in 0..16u8 {
            let expected: Vec<f32> = (0..4).map(|l| if mask & (1 << l) != 0 { b[l] } else { a[l] }).collect();
            assert_eq!(a.select_bits(mask, b).to_array().to_vec(), expected, "mask {mask:04b}");
        }
        // Bits above the four lanes change nothing.
        assert_eq!(a.select_bits(0b1111_0101, b).to_array(), a.select_bits(0b0101, b).to_array());
        assert_eq!(a.lanes_below(2.0), 0b0011);
        assert_eq!(F4::from_u8([0, 1, 255, 7]).to_array(), [0.0, 1.0, 255.0, 7.0]);
        assert_eq!(F4::from_i32([-3, 0, 8_388_607, 5]).to_array(), [-3.0, 0.0, 8_388_607.0, 5.0]);
    }
}

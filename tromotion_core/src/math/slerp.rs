//! Spherical linear interpolation without trigonometry: Eberly's polynomial
//! ("A Fast and Accurate Algorithm for Computing SLERP", 2011), as the
//! compressed sampler evaluates it four lanes at a time. The backends'
//! `quat_slerp` use it for keys 1.8°–30° apart (four terms,
//! [`slerp_weights_near`]): measured on the demo machine, 13,831 → 12,909
//! instructions for a Walk + Run blend frame. They keep an nlerp shortcut for
//! keys less than 1.8° apart (the series was no faster there) and `acos` /
//! `sin` beyond 30° (the eight-term series cost more than the libm calls).

/// `u[i] = 1 / ((i + 1)(2i + 3))`: the series of `sin(tθ) / sin(θ)` in
/// powers of `cos θ - 1`, cut after eight terms.
pub(crate) const SLERP_U: [f32; 8] = [1.0 / 3.0, 1.0 / 10.0, 1.0 / 21.0, 1.0 / 36.0, 1.0 / 55.0, 1.0 / 78.0, 1.0 / 105.0, 1.0 / 136.0];
/// `v[i] = (i + 1) / (2i + 3)`.
pub(crate) const SLERP_V: [f32; 8] = [1.0 / 3.0, 2.0 / 5.0, 3.0 / 7.0, 4.0 / 9.0, 5.0 / 11.0, 6.0 / 13.0, 7.0 / 15.0, 8.0 / 17.0];

/// Below this `|dot|` (keys more than 120° apart) the series is not accurate
/// to 1e-6 and the weights come from `acos` and `sin`.
pub(crate) const SLERP_SERIES_MIN_DOT: f32 = 0.5;

/// The weights `(wa, wb)` with `slerp(a, b, t) = a × wa + b × wb` along the
/// shorter arc, for unit quaternions whose 4D dot product is `dot` (`wb`
/// carries the sign that flips `b` onto `a`'s hemisphere).
///
/// For keys up to 120° apart (`|dot| >= 0.5`, every clip sampled at a
/// usable rate) eight multiply-adds per weight, no `acos` or `sin`: within
/// 1e-6 of the trigonometric slerp and no special case near `dot = ±1`.
/// Farther apart, the trigonometric weights.
#[inline]
pub fn slerp_weights(dot: f32, t: f32) -> (f32, f32) {
    let x = dot.abs().min(1.0);
    let sign = if dot < 0.0 { -1.0 } else { 1.0 };
    if x < SLERP_SERIES_MIN_DOT {
        let theta = x.acos();
        let inv_sin = 1.0 / theta.sin();
        return (((1.0 - t) * theta).sin() * inv_sin, sign * (t * theta).sin() * inv_sin);
    }
    let (wa, wb) = series::<8>(x - 1.0, t);
    (wa, sign * wb)
}

/// At or above this `|dot|` (keys at most 30° apart, the usual case) four
/// terms of the series are enough: each term is at most 0.47 × |dot - 1| of
/// the one before, so the fifth is below 0.0165^4 < 1e-7.
pub(crate) const SLERP_FOUR_TERMS_MIN_DOT: f32 = 0.965;

/// [`slerp_weights`] for `0.965 <= dot <= 1` ([`SLERP_FOUR_TERMS_MIN_DOT`]):
/// four terms of the series.
#[inline(always)]
pub(crate) fn slerp_weights_near(dot: f32, t: f32) -> (f32, f32) {
    series::<4>(dot.min(1.0) - 1.0, t)
}

/// The weights of the backends' `quat_slerp` for keys whose dot product
/// `dot` is already on one hemisphere (`0 <= dot`) and outside their nlerp
/// shortcut: four terms of the series for keys up to 30° apart and `t` in
/// `0..=1`, else `acos` and `sin`.
#[inline(always)]
pub(crate) fn key_weights(dot: f32, t: f32) -> (f32, f32) {
    if dot >= SLERP_FOUR_TERMS_MIN_DOT && (0.0..=1.0).contains(&t) {
        return slerp_weights_near(dot, t);
    }
    let theta = dot.min(1.0).acos();
    let sin_theta = theta.sin();
    (((1.0 - t) * theta).sin() / sin_theta, (t * theta).sin() / sin_theta)
}

/// The first `TERMS` terms of the series of `sin(tθ) / sin(θ)` and
/// `sin((1 - t)θ) / sin(θ)` in `cos θ - 1` (`x_minus_1`): `(wa, wb)`.
#[inline(always)]
fn series<const TERMS: usize>(x_minus_1: f32, t: f32) -> (f32, f32) {
    let d = 1.0 - t;
    let (t2, d2) = (t * t, d * d);
    let (mut ct, mut cd) = (1.0f32, 1.0f32);
    for i in (0..TERMS).rev() {
        ct = 1.0 + (SLERP_U[i] * t2 - SLERP_V[i]) * x_minus_1 * ct;
        cd = 1.0 + (SLERP_U[i] * d2 - SLERP_V[i]) * x_minus_1 * cd;
    }
    (d * cd, t * ct)
}

#[cfg(test)]
mod tests {
    use super::slerp_weights;

    /// The trigonometric weights, in f64.
    fn exact(dot: f64, t: f64) -> (f64, f64) {
        let sign = if dot < 0.0 { -1.0 } else { 1.0 };
        let theta = dot.abs().min(1.0).acos();
        if theta < 1e-9 {
            return (1.0 - t, sign * t);
        }
        (((1.0 - t) * theta).sin() / theta.sin(), sign * (t * theta).sin() / theta.sin())
    }

    #[test]
    fn polynomial_weights_match_trigonometric_slerp_over_the_whole_range() {
        let mut worst = 0.0f64;
        for i in 0..=400 {
            let dot = -1.0 + 2.0 * i as f64 / 400.0;
            for k in 0..=64 {
                let t = k as f64 / 64.0;
                let (wa, wb) = slerp_weights(dot as f32, t as f32);
                let (ea, eb) = exact(dot, t);
                worst = worst.max((wa as f64 - ea).abs()).max((wb as f64 - eb).abs());
            }
        }
        assert!(worst < 1e-6, "worst weight error {worst}");
    }

    #[test]
    fn four_terms_match_trigonometric_slerp_up_to_30_degrees() {
        let mut worst = 0.0f64;
        for i in 0..=700 {
            let dot = super::SLERP_FOUR_TERMS_MIN_DOT as f64 + (1.0 - super::SLERP_FOUR_TERMS_MIN_DOT as f64) * i as f64 / 700.0;
            for k in 0..=64 {
                let t = k as f64 / 64.0;
                let (wa, wb) = super::slerp_weights_near(dot as f32, t as f32);
                let (ea, eb) = exact(dot, t);
                worst = worst.max((wa as f64 - ea).abs()).max((wb as f64 - eb).abs());
            }
        }
        assert!(worst < 1e-6, "worst weight error {worst}");
    }
}

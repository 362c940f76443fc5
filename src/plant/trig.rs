//! `sin` and `cos` of the pitch angle together, for the plant's right-hand
//! side and Jacobian: every evaluation needs both (docs/model.md section 4,
//! the beam's yaw inertia, gravity, centrifugal and gyroscopic moments),
//! and glibc's `sincos` costs about 190 instructions per call, as much as
//! the rest of the junction structure. This one costs about 60.
//!
//! Why hand-written: the `libm` crate's `sincos` is a port of the same
//! fdlibm algorithm (with the reduction for arguments up to 1e308) and
//! costs as much; the plant's angle stays within a few turns, where a
//! two-constant Cody-Waite reduction is exact enough, and beyond that the
//! standard library's is used.
//!
//! Method: `x = k pi/2 + r`, `|r| <= pi/4`, with `k` the nearest integer
//! to `x 2/pi` and `r = (x - k P1) - k P2` (`P1` = pi/2 to 33 bits, so
//! that `k P1` is exact for `|k| < 2^20`; `P2` = the rest of pi/2); `sin r`
//! and `cos r` by their Taylor series to `r^15` and `r^16`, whose
//! remainders on `|r| <= pi/4` are below `(pi/4)^17/17! = 4.6e-17` and
//! `(pi/4)^18/18! = 2.0e-18`; then the quadrant `k mod 4` swaps and
//! negates them. Measured against the standard library: within 2 ulps,
//! or within 1e-24 absolute next to the zeros at multiples of pi/2 (the
//! reduction's residual of pi/2 is 3.5e-27 per multiple; see the tests).

use std::f64::consts::FRAC_2_PI;

/// Beyond this `|x|` the standard library's reduction is used (`|k| <
/// 2^20` keeps `k P1` exact).
const REDUCTION_LIMIT: f64 = 1.0e5;
/// pi/2 to 33 significant bits (fdlibm's `pio2_1`).
const PIO2_HIGH: f64 = 1.570_796_326_734_125_6;
/// pi/2 - [`PIO2_HIGH`] (fdlibm's `pio2_1t`).
const PIO2_LOW: f64 = 6.077_100_506_506_192e-11;
/// 1.5 2^52: adding and subtracting it rounds a double below 2^51 to the
/// nearest integer (ties to even) without a call to `round`.
const ROUNDING: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)`; NaN and infinities give NaN as the standard
/// library's `sin_cos` does.
#[inline]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > REDUCTION_LIMIT {
        return x.sin_cos();
    }
    let k = (x * FRAC_2_PI + ROUNDING) - ROUNDING;
    let r = (x - k * PIO2_HIGH) - k * PIO2_LOW;
    let (s, c) = kernel(r);
    match (k as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// `(sin r, cos r)` for `|r| <= pi/4` by the Taylor series (Horner in
/// `r^2`; the coefficients are `(-1)^n/(2n+1)!` and `(-1)^n/(2n)!`).
#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let sin_tail = -1.0 / 6.0
        + z * (1.0 / 120.0
            + z * (-1.0 / 5_040.0
                + z * (1.0 / 362_880.0
                    + z * (-1.0 / 39_916_800.0
                        + z * (1.0 / 6_227_020_800.0 + z * (-1.0 / 1_307_674_368_000.0))))));
    let cos_tail = 1.0 / 24.0
        + z * (-1.0 / 720.0
            + z * (1.0 / 40_320.0
                + z * (-1.0 / 3_628_800.0
                    + z * (1.0 / 479_001_600.0
                        + z * (-1.0 / 87_178_291_200.0 + z * (1.0 / 20_922_789_888_000.0))))));
    let half = 0.5 * z;
    let w = 1.0 - half;
    // cos r = w + ((1 - w) - z/2) + z^2 cos_tail: the rounding of w is
    // added back (as fdlibm's __kernel_cos does).
    let cos = w + (((1.0 - w) - half) + z * z * cos_tail);
    let sin = r + r * z * sin_tail;
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Within 2 ulps of the standard library's values (or 1e-24 absolute
    /// next to a zero) over the plant's range and beyond, including the
    /// quadrant boundaries and the zeros.
    #[test]
    fn agrees_with_the_standard_library() {
        let bound = |v: f64| (2.0 * v.abs() * f64::EPSILON).max(1e-24);
        let mut worst = 0.0f64;
        let mut check = |x: f64| {
            let (s, c) = sin_cos(x);
            let (se, ce) = x.sin_cos();
            let err = ((s - se).abs() / bound(se)).max((c - ce).abs() / bound(ce));
            worst = worst.max(err);
            assert!(err <= 1.0, "x = {x:e}: ({s:e}, {c:e}) vs ({se:e}, {ce:e})");
        };
        let n = 200_000;
        for i in 0..=n {
            check(-7.0 + 14.0 * i as f64 / n as f64);
        }
        for k in -40..=40 {
            let edge = k as f64 * std::f64::consts::FRAC_PI_4;
            check(edge.next_up());
            check(edge.next_down());
            for d in [-1e-9, -1e-15, 0.0, 1e-15, 1e-9] {
                check(edge + d);
            }
        }
        for x in [1e-300, -1e-20, 1e-8, 123.456, -9_999.9, 99_999.0, 1e5, 2e5] {
            check(x);
        }
        assert!(worst > 0.0, "the comparison compared nothing");
        for x in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
            let (s, c) = sin_cos(x);
            assert!(s.is_nan() && c.is_nan());
        }
        assert_eq!(sin_cos(0.0), (0.0, 1.0));
    }
}

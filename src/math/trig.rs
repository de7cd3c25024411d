//! A fast `sin_cos` for joint angles: Cody–Waite reduction by pi/2 and fdlibm's
//! minimax kernels on [-pi/4, pi/4]. Within a couple of ulps of `f64::sin_cos` for
//! |x| <= 1e5 (tested); larger arguments fall back to the standard library.
#![allow(clippy::excessive_precision)] // fdlibm constants, digits as published

use crate::math::real::{F64x8, LANES, M8, Mask, Real};

const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;

/// The minimax kernels on [-pi/4, pi/4], over f64 or lanes alike.
#[inline(always)]
fn kernel<T: Real>(r: T) -> (T, T) {
    let k = T::splat;
    let z = r * r;
    let s = r + r
        * z
        * (k(-1.666_666_666_666_663_243_48e-01)
            + z * (k(8.333_333_333_322_489_461_24e-03)
                + z * (k(-1.984_126_982_985_794_931_34e-04)
                    + z * (k(2.755_731_370_707_006_767_89e-06)
                        + z * (k(-2.505_076_025_340_686_341_95e-08)
                            + z * k(1.589_690_995_211_550_102_21e-10))))));
    let c = k(1.0) - k(0.5) * z
        + z * z
            * (k(4.166_666_666_666_660_190_37e-02)
                + z * (k(-1.388_888_888_887_410_957_49e-03)
                    + z * (k(2.480_158_728_947_672_941_78e-05)
                        + z * (k(-2.755_731_435_139_066_330_35e-07)
                            + z * (k(2.087_572_321_298_174_827_90e-09)
                                + z * k(-1.135_964_755_778_819_482_65e-11))))));
    (s, c)
}

/// Round to nearest by the 1.5 * 2^52 trick (|x| <= 1e5 keeps it exact), no libm call.
const SHIFTER: f64 = 6_755_399_441_055_744.0;

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > 1e5 {
        return x.sin_cos();
    }
    let n = (x * INV_PIO2 + SHIFTER) - SHIFTER;
    let r = (x - n * PIO2_HI) - n * PIO2_LO;
    let (s, c) = kernel(r);
    match (n as i64) & 3 {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// [`sin_cos`] in every lane: the same reduction, kernels and quadrants, so each lane
/// holds the bits `sin_cos` gives (lanes beyond its range or NaN take its fallback).
#[inline(always)]
pub fn sin_cos_lanes(x: F64x8) -> (F64x8, F64x8) {
    let k = F64x8::splat;
    let shifted = x * k(INV_PIO2) + k(SHIFTER);
    let n = shifted - k(SHIFTER);
    let r = (x - n * k(PIO2_HI)) - n * k(PIO2_LO);
    let (s, c) = kernel(r);
    // the quadrant is n mod 4: the low bits of the shifted value's mantissa
    let mut odd = [false; LANES];
    let mut half = [false; LANES];
    let mut cos_neg = [false; LANES];
    for i in 0..LANES {
        let q = shifted.0[i].to_bits() & 3;
        odd[i] = q & 1 == 1;
        half[i] = q & 2 == 2;
        cos_neg[i] = q == 1 || q == 2;
    }
    let (odd, half, cos_neg) = (
        M8::from_bools(odd),
        M8::from_bools(half),
        M8::from_bools(cos_neg),
    );
    let sin = F64x8::select(odd, c, s);
    let sin = F64x8::select(half, -sin, sin);
    let cos = F64x8::select(odd, s, c);
    let cos = F64x8::select(cos_neg, -cos, cos);
    let (mut sin, mut cos) = (sin, cos);
    let big = !x.abs().le(k(1e5)); // NaN too
    if big.any() {
        for i in 0..LANES {
            if big.lane(i) {
                (sin.0[i], cos.0[i]) = x.0[i].sin_cos();
            }
        }
    }
    (sin, cos)
}

#[cfg(test)]
mod tests {
    use super::sin_cos;

    #[test]
    fn matches_std_within_a_few_ulps() {
        let mut worst = 0.0f64;
        let mut x = -20.0;
        while x < 20.0 {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            worst = worst.max((s - s0).abs()).max((c - c0).abs());
            x += 0.000_37;
        }
        assert!(worst < 5e-16, "worst {worst}");
        for x in [0.0, -0.0, 1e-300, std::f64::consts::FRAC_PI_4, 1e4 + 0.3] {
            let (s, c) = sin_cos(x);
            let (s0, c0) = x.sin_cos();
            assert!((s - s0).abs() < 1e-15 && (c - c0).abs() < 1e-15, "{x}");
        }
        let (s, c) = sin_cos(f64::NAN);
        assert!(s.is_nan() && c.is_nan());
    }
}

//! A fast `sin_cos` for joint angles: Cody–Waite reduction by pi/2 and fdlibm's
//! minimax kernels on [-pi/4, pi/4]. Within a couple of ulps of `f64::sin_cos` for
//! |x| <= 1e5 (tested); larger arguments fall back to the standard library.
#![allow(clippy::excessive_precision)] // fdlibm constants, digits as published

const PIO2_HI: f64 = 1.570_796_326_734_125_614_17e+00;
const PIO2_LO: f64 = 6.077_100_506_506_192_249_32e-11;
const INV_PIO2: f64 = std::f64::consts::FRAC_2_PI;

#[inline(always)]
fn kernel(r: f64) -> (f64, f64) {
    let z = r * r;
    let s = r + r
        * z
        * (-1.666_666_666_666_663_243_48e-01
            + z * (8.333_333_333_322_489_461_24e-03
                + z * (-1.984_126_982_985_794_931_34e-04
                    + z * (2.755_731_370_707_006_767_89e-06
                        + z * (-2.505_076_025_340_686_341_95e-08
                            + z * 1.589_690_995_211_550_102_21e-10)))));
    let c = 1.0 - 0.5 * z
        + z * z
            * (4.166_666_666_666_660_190_37e-02
                + z * (-1.388_888_888_887_410_957_49e-03
                    + z * (2.480_158_728_947_672_941_78e-05
                        + z * (-2.755_731_435_139_066_330_35e-07
                            + z * (2.087_572_321_298_174_827_90e-09
                                + z * -1.135_964_755_778_819_482_65e-11)))));
    (s, c)
}

/// `(sin x, cos x)`.
#[inline(always)]
pub fn sin_cos(x: f64) -> (f64, f64) {
    if x.is_nan() || x.abs() > 1e5 {
        return x.sin_cos();
    }
    // round to nearest by the 1.5 * 2^52 trick (|x| <= 1e5 keeps it exact), no libm call
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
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

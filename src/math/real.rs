//! f64 lanes: one numeric type for scalar and SIMD code, so that code written once
//! over [`Real`] runs on one value (`f64`) or on [`LANES`] side by side ([`F64x8`]) and
//! computes the same bits in every lane as the scalar code does.
//!
//! Every operation is an IEEE-754 operation rounded once (no fused multiply-add, no
//! approximate reciprocal), and the few that are not plain arithmetic (`max`, `clamp`,
//! `sin_cos`) are defined here once for both types. `F64x8`'s operations are loops
//! over its lanes, which the compiler turns into vector instructions wherever the
//! caller is compiled for them (see [`crate::ik`]'s lane tracker, dispatched at run
//! time to AVX-512 or AVX2 code).

use std::ops::{Add, BitAnd, BitOr, Div, Mul, Neg, Not, Sub};

/// Lanes of [`F64x8`].
pub const LANES: usize = 8;

/// A lane mask: `bool` for one value, [`M8`] for eight.
pub trait Mask: Copy + BitAnd<Output = Self> + BitOr<Output = Self> + Not<Output = Self> {
    /// Every lane `b`.
    fn splat(b: bool) -> Self;
    /// Some lane set.
    fn any(self) -> bool;
    /// Lane `i`.
    fn lane(self, i: usize) -> bool;
}

/// An f64 or [`LANES`] of them, with the operations the IK's LM step needs.
pub trait Real:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// Its mask.
    type Mask: Mask;
    /// Every lane `v`.
    fn splat(v: f64) -> Self;
    /// Lane `i`.
    fn lane(self, i: usize) -> f64;
    /// Set lane `i`.
    fn set_lane(&mut self, i: usize, v: f64);
    /// Lane-wise `m ? a : b`.
    fn select(m: Self::Mask, a: Self, b: Self) -> Self;
    fn lt(self, o: Self) -> Self::Mask;
    fn gt(self, o: Self) -> Self::Mask;
    fn le(self, o: Self) -> Self::Mask;
    fn is_finite(self) -> Self::Mask;
    fn sqrt(self) -> Self;
    fn abs(self) -> Self;
    /// `f64::max` lane-wise (a NaN operand yields the other).
    fn max(self, o: Self) -> Self;
    /// `(sin, cos)` lane-wise, as [`crate::math::trig::sin_cos`].
    fn sin_cos(self) -> (Self, Self);
    /// `f64::clamp` lane-wise (`lo <= hi`).
    #[inline(always)]
    fn clamp(self, lo: f64, hi: f64) -> Self {
        let (lo, hi) = (Self::splat(lo), Self::splat(hi));
        Self::select(self.lt(lo), lo, Self::select(self.gt(hi), hi, self))
    }
}

impl Mask for bool {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        b
    }
    #[inline(always)]
    fn any(self) -> bool {
        self
    }
    #[inline(always)]
    fn lane(self, _: usize) -> bool {
        self
    }
}

impl Real for f64 {
    type Mask = bool;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        v
    }
    #[inline(always)]
    fn lane(self, _: usize) -> f64 {
        self
    }
    #[inline(always)]
    fn set_lane(&mut self, _: usize, v: f64) {
        *self = v;
    }
    #[inline(always)]
    fn select(m: bool, a: Self, b: Self) -> Self {
        if m { a } else { b }
    }
    #[inline(always)]
    fn lt(self, o: Self) -> bool {
        self < o
    }
    #[inline(always)]
    fn gt(self, o: Self) -> bool {
        self > o
    }
    #[inline(always)]
    fn le(self, o: Self) -> bool {
        self <= o
    }
    #[inline(always)]
    fn is_finite(self) -> bool {
        f64::is_finite(self)
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        f64::abs(self)
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        f64::max(self, o)
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        crate::math::trig::sin_cos(self)
    }
}

/// Eight lane flags, each all ones or all zeros (as vector compares give them).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
#[repr(C, align(64))]
pub struct M8(pub [u64; LANES]);

impl M8 {
    /// From one flag per lane.
    #[inline(always)]
    pub fn from_bools(b: [bool; LANES]) -> Self {
        M8(b.map(|v| if v { !0 } else { 0 }))
    }
}

/// Eight f64 lanes.
#[derive(Debug, Clone, Copy, PartialEq)]
#[repr(C, align(64))]
pub struct F64x8(pub [f64; LANES]);

macro_rules! lanewise {
    ($a:expr, $f:expr) => {{
        let a = $a;
        let mut out = [Default::default(); LANES];
        for i in 0..LANES {
            out[i] = $f(a[i], i);
        }
        out
    }};
}

impl BitAnd for M8 {
    type Output = Self;
    #[inline(always)]
    fn bitand(self, o: Self) -> Self {
        M8(lanewise!(self.0, |a: u64, i| a & o.0[i]))
    }
}
impl BitOr for M8 {
    type Output = Self;
    #[inline(always)]
    fn bitor(self, o: Self) -> Self {
        M8(lanewise!(self.0, |a: u64, i| a | o.0[i]))
    }
}
impl Not for M8 {
    type Output = Self;
    #[inline(always)]
    fn not(self) -> Self {
        M8(lanewise!(self.0, |a: u64, _| !a))
    }
}
impl Mask for M8 {
    #[inline(always)]
    fn splat(b: bool) -> Self {
        M8([if b { !0 } else { 0 }; LANES])
    }
    #[inline(always)]
    fn any(self) -> bool {
        self.0.iter().fold(0, |a, b| a | b) != 0
    }
    #[inline(always)]
    fn lane(self, i: usize) -> bool {
        self.0[i] != 0
    }
}

macro_rules! binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for F64x8 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                F64x8(lanewise!(self.0, |a: f64, i| a $op o.0[i]))
            }
        }
    };
}
binop!(Add, add, +);
binop!(Sub, sub, -);
binop!(Mul, mul, *);
binop!(Div, div, /);

impl Neg for F64x8 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        F64x8(lanewise!(self.0, |a: f64, _| -a))
    }
}

impl Real for F64x8 {
    type Mask = M8;
    #[inline(always)]
    fn splat(v: f64) -> Self {
        F64x8([v; LANES])
    }
    #[inline(always)]
    fn lane(self, i: usize) -> f64 {
        self.0[i]
    }
    #[inline(always)]
    fn set_lane(&mut self, i: usize, v: f64) {
        self.0[i] = v;
    }
    #[inline(always)]
    fn select(m: M8, a: Self, b: Self) -> Self {
        let b: [f64; LANES] = b.0;
        F64x8(lanewise!(a.0, |x: f64, i: usize| f64::from_bits(
            (x.to_bits() & m.0[i]) | (b[i].to_bits() & !m.0[i])
        )))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> M8 {
        M8(lanewise!(self.0, |a: f64, i| ((a < o.0[i]) as u64).wrapping_neg()))
    }
    #[inline(always)]
    fn gt(self, o: Self) -> M8 {
        M8(lanewise!(self.0, |a: f64, i| ((a > o.0[i]) as u64).wrapping_neg()))
    }
    #[inline(always)]
    fn le(self, o: Self) -> M8 {
        M8(lanewise!(self.0, |a: f64, i| ((a <= o.0[i]) as u64).wrapping_neg()))
    }
    #[inline(always)]
    fn is_finite(self) -> M8 {
        M8(lanewise!(self.0, |a: f64, _| (a.is_finite() as u64).wrapping_neg()))
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        F64x8(lanewise!(self.0, |a: f64, _| a.sqrt()))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        F64x8(lanewise!(self.0, |a: f64, _| a.abs()))
    }
    #[inline(always)]
    fn max(self, o: Self) -> Self {
        F64x8(lanewise!(self.0, |a: f64, i| a.max(o.0[i])))
    }
    #[inline(always)]
    fn sin_cos(self) -> (Self, Self) {
        crate::math::trig::sin_cos_lanes(self)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_lane_computes_what_the_scalar_does() {
        let mut rng = crate::rng::Rng::new(3);
        for _ in 0..2000 {
            let mut a = F64x8::splat(0.0);
            let mut b = F64x8::splat(0.0);
            for i in 0..LANES {
                a.0[i] = rng.uniform(-40.0, 40.0);
                b.0[i] = rng.uniform(-3.0, 3.0);
            }
            a.0[7] = f64::NAN;
            b.0[6] = 1e6;
            let (s, c) = a.sin_cos();
            let m = a.max(b);
            let k = a.clamp(-2.0, 1.5);
            let q = (a * b + a) / b;
            for i in 0..LANES {
                let (s0, c0) = a.0[i].sin_cos_real();
                assert_eq!(s.0[i].to_bits(), s0.to_bits(), "sin lane {i} of {}", a.0[i]);
                assert_eq!(c.0[i].to_bits(), c0.to_bits(), "cos lane {i} of {}", a.0[i]);
                assert_eq!(m.0[i].to_bits(), Real::max(a.0[i], b.0[i]).to_bits());
                assert_eq!(k.0[i].to_bits(), a.0[i].clamp(-2.0, 1.5).to_bits());
                assert_eq!(
                    q.0[i].to_bits(),
                    ((a.0[i] * b.0[i] + a.0[i]) / b.0[i]).to_bits()
                );
            }
        }
    }

    trait SinCosReal {
        fn sin_cos_real(self) -> (f64, f64);
    }
    impl SinCosReal for f64 {
        fn sin_cos_real(self) -> (f64, f64) {
            Real::sin_cos(self)
        }
    }
}

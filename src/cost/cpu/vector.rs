//! f32 vector lanes for the SIMD kernel: AVX-512 through `std::arch`, and a portable
//! form (plain arrays) that the compiler vectorises for AVX2 or NEON.
//!
//! Every method is `#[inline(always)]`: the kernel is monomorphised per lane type and
//! inlined into a `#[target_feature]` function, so the intrinsics land in a function
//! that has the feature (see `sample_cost.rs`).

/// A vector of `W` f32 lanes and its lane mask.
pub trait Lanes: Copy {
    /// Lanes.
    const W: usize;
    /// One flag per lane.
    type M: Copy;
    fn splat(v: f32) -> Self;
    /// Lane `l` from `a[idx[l]]`.
    ///
    /// # Safety
    /// Every index must lie in `0..a.len()`.
    unsafe fn gather(a: &[f32], idx: &[i32; 16]) -> Self;
    /// Twelve consecutive values per lane: lane `l` of `out[i]` from `a[idx[l] + i]`
    /// (a pose's 12 rows), what twelve [`Lanes::gather`]s give.
    ///
    /// # Safety
    /// Every `idx[l] + 12` must be at most `a.len()`.
    #[inline(always)]
    unsafe fn gather12(a: &[f32], idx: &[i32; 16]) -> [Self; 12] {
        let mut out = [Self::splat(0.0); 12];
        for (i, o) in out.iter_mut().enumerate() {
            // SAFETY: idx[l] + i < idx[l] + 12 <= a.len() (the caller's promise)
            *o = unsafe { Self::gather(&a[i..], idx) };
        }
        out
    }
    /// The first `W` values of `a`.
    fn load(a: &[f32]) -> Self;
    /// Into the first `W` values of `out`.
    fn store(self, out: &mut [f32]);
    fn add(self, b: Self) -> Self;
    fn sub(self, b: Self) -> Self;
    fn mul(self, b: Self) -> Self;
    /// `self * b + c`, fused.
    fn mul_add(self, b: Self, c: Self) -> Self;
    fn max(self, b: Self) -> Self;
    fn min(self, b: Self) -> Self;
    fn sqrt(self) -> Self;
    /// `|self|`.
    fn abs(self) -> Self;
    /// Lane `l` added to `acc[l]` in f64.
    fn accumulate(self, acc: &mut [f64; 16]);
    /// `acc[l] = min(acc[l], lane l * scale + add)` in f64.
    fn min_key(self, scale: f64, add: f64, acc: &mut [f64; 16]);
    /// The largest lane.
    fn reduce_max(self) -> f32;
    /// `1 / self` to within 2 ulp (a reciprocal estimate and one Newton step, or a
    /// division).
    fn recip(self) -> Self;
    /// `self >= b`.
    fn ge(self, b: Self) -> Self::M;
    /// `self <= b`.
    fn le(self, b: Self) -> Self::M;
    /// `self < b`.
    fn lt(self, b: Self) -> Self::M;
    /// `-b < self < b`.
    fn inside(self, b: Self) -> Self::M;
    /// `a` where `m`, else `b`.
    fn select(m: Self::M, a: Self, b: Self) -> Self;
    /// `self + b` where `m`, else `self`.
    fn add_where(self, m: Self::M, b: Self) -> Self;
    /// `max(self, b)` where `m`, else `self`.
    fn max_where(self, m: Self::M, b: Self) -> Self;
    /// `min(self, b)` where `m`, else `self`.
    #[inline(always)]
    fn min_where(self, m: Self::M, b: Self) -> Self {
        Self::select(m, self.min(b), self)
    }
    /// `max(|self| - a, 0)` for lanes `a >= 0`: how far `|self|` passes `a`, 0 within;
    /// worked as `max(|self|, a) - a`, the same bits.
    #[inline(always)]
    fn excess(self, a: Self) -> Self {
        self.abs().max(a).sub(a)
    }
    /// Any lane set.
    fn any(m: Self::M) -> bool;
}

/// Portable lanes: eight f32 in an array; the compiler vectorises the loops.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Portable([f32; 8]);

macro_rules! lanewise {
    ($a:expr, $b:expr, |$x:ident, $y:ident| $e:expr) => {{
        let (a, b) = ($a.0, $b.0);
        let mut o = [0.0f32; 8];
        for l in 0..8 {
            let ($x, $y) = (a[l], b[l]);
            o[l] = $e;
        }
        Portable(o)
    }};
}

impl Lanes for Portable {
    const W: usize = 8;
    type M = [bool; 8];
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Portable([v; 8])
    }
    #[inline(always)]
    unsafe fn gather(a: &[f32], idx: &[i32; 16]) -> Self {
        Portable(std::array::from_fn(|l| a[idx[l] as usize]))
    }
    #[inline(always)]
    fn load(a: &[f32]) -> Self {
        let mut o = [0.0f32; 8];
        o.copy_from_slice(&a[..8]);
        Portable(o)
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        out[..8].copy_from_slice(&self.0);
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        lanewise!(self, b, |x, y| x + y)
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        lanewise!(self, b, |x, y| x - y)
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        lanewise!(self, b, |x, y| x * y)
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        let mut o = [0.0f32; 8];
        for (l, v) in o.iter_mut().enumerate() {
            *v = self.0[l].mul_add(b.0[l], c.0[l]);
        }
        Portable(o)
    }
    #[inline(always)]
    fn max(self, b: Self) -> Self {
        lanewise!(self, b, |x, y| if x > y { x } else { y })
    }
    #[inline(always)]
    fn min(self, b: Self) -> Self {
        lanewise!(self, b, |x, y| if x < y { x } else { y })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Portable(self.0.map(f32::sqrt))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Portable(self.0.map(f32::abs))
    }
    #[inline(always)]
    fn accumulate(self, acc: &mut [f64; 16]) {
        for (a, v) in acc.iter_mut().zip(self.0) {
            *a += v as f64;
        }
    }
    #[inline(always)]
    fn min_key(self, scale: f64, add: f64, acc: &mut [f64; 16]) {
        for (a, v) in acc.iter_mut().zip(self.0) {
            *a = a.min((v as f64).mul_add(scale, add));
        }
    }
    #[inline(always)]
    fn reduce_max(self) -> f32 {
        self.0.iter().fold(f32::NEG_INFINITY, |a, b| a.max(*b))
    }
    #[inline(always)]
    fn recip(self) -> Self {
        let mut o = [0.0f32; 8];
        for (l, v) in o.iter_mut().enumerate() {
            *v = 1.0 / self.0[l];
        }
        Portable(o)
    }
    #[inline(always)]
    fn ge(self, b: Self) -> [bool; 8] {
        std::array::from_fn(|l| self.0[l] >= b.0[l])
    }
    #[inline(always)]
    fn le(self, b: Self) -> [bool; 8] {
        std::array::from_fn(|l| self.0[l] <= b.0[l])
    }
    #[inline(always)]
    fn lt(self, b: Self) -> [bool; 8] {
        std::array::from_fn(|l| self.0[l] < b.0[l])
    }
    #[inline(always)]
    fn inside(self, b: Self) -> [bool; 8] {
        std::array::from_fn(|l| self.0[l] < b.0[l] && self.0[l] > -b.0[l])
    }
    #[inline(always)]
    fn select(m: [bool; 8], a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|l| if m[l] { a.0[l] } else { b.0[l] }))
    }
    #[inline(always)]
    fn add_where(self, m: [bool; 8], b: Self) -> Self {
        Self::select(m, self.add(b), self)
    }
    #[inline(always)]
    fn max_where(self, m: [bool; 8], b: Self) -> Self {
        Self::select(m, self.max(b), self)
    }
    #[inline(always)]
    fn any(m: [bool; 8]) -> bool {
        m.iter().fold(false, |a, b| a | b)
    }
}

#[cfg(target_arch = "x86_64")]
pub use avx512::Avx512;

#[cfg(target_arch = "x86_64")]
mod avx512;

#[cfg(target_arch = "x86_64")]
pub use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2;

/// Ask for the cache line holding `p` to be brought closer: `LEVEL` 1 into L1 (x86's
/// `T0` hint), 2 only into the outer caches (`T2`: L2 on current x86 cores). A hint:
/// nothing is read, nothing faults, any address will do. A no-op where the target has
/// no such hint.
#[inline(always)]
pub fn prefetch<const LEVEL: u8>(p: *const f32) {
    #[cfg(target_arch = "x86_64")]
    // SAFETY: a prefetch reads nothing and cannot fault, whatever the address
    unsafe {
        use std::arch::x86_64::{_MM_HINT_T0, _MM_HINT_T2, _mm_prefetch};
        if LEVEL == 1 {
            _mm_prefetch::<_MM_HINT_T0>(p as *const i8)
        } else {
            _mm_prefetch::<_MM_HINT_T2>(p as *const i8)
        }
    };
    #[cfg(not(target_arch = "x86_64"))]
    let _ = p;
}

#[cfg(test)]
mod tests {
    use super::*;

    /// `gather12` on AVX-512 (loads and a transpose) against twelve gathers, on lanes
    /// at scattered offsets, repeated ones and the last 12 floats of the slice among
    /// them; an index one float off is told apart.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn transposed_poses_equal_twelve_gathers_bit_for_bit() {
        if !std::arch::is_x86_feature_detected!("avx512f") {
            return;
        }
        #[target_feature(enable = "avx512f")]
        fn both(a: &[f32], idx: &[i32; 16]) -> ([[f32; 16]; 12], [[f32; 16]; 12]) {
            let mut t = [[0.0f32; 16]; 12];
            let mut g = [[0.0f32; 16]; 12];
            // SAFETY: every idx[l] + 12 <= a.len() (the indices below)
            let r = unsafe { avx512::Avx512::gather12(a, idx) };
            for (i, v) in r.iter().enumerate() {
                v.store(&mut t[i]);
                // SAFETY: as above
                unsafe { avx512::Avx512::gather(&a[i..], idx) }.store(&mut g[i]);
            }
            (t, g)
        }
        let mut rng = crate::rng::Rng::new(11);
        let a: Vec<f32> = (0..2000).map(|_| rng.uniform(-2.0, 2.0) as f32).collect();
        let last = (a.len() - 12) as i32;
        let idx: [i32; 16] = std::array::from_fn(|l| match l {
            0 => 0,
            5 | 6 => 397,
            15 => last,
            _ => (l as i32 * 113 + 7) % last,
        });
        // SAFETY: avx512f was detected above
        let (t, g) = unsafe { both(&a, &idx) };
        for i in 0..12 {
            for l in 0..16 {
                assert_eq!(t[i][l].to_bits(), g[i][l].to_bits(), "value {i}, lane {l}");
                assert_eq!(t[i][l], a[idx[l] as usize + i]);
            }
        }
        let mut off = idx;
        off[3] += 1;
        // SAFETY: as above, off[3] + 12 <= a.len()
        let (t_off, _) = unsafe { both(&a, &off) };
        assert!((0..12).any(|i| t_off[i][3].to_bits() != g[i][3].to_bits()));
    }

    /// `gather12` on AVX2 (two loads a lane and a transpose) against twelve gathers
    /// and against the slice itself, on scattered, repeated and last-in-slice offsets;
    /// an index one float off is told apart. `select`, `add_where`, `max_where`,
    /// `any` and `reduce_max` against the portable lanes, bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_lanes_equal_the_portable_lanes_bit_for_bit() {
        if !(std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma"))
        {
            return;
        }
        #[target_feature(enable = "avx2,fma")]
        fn both(a: &[f32], idx: &[i32; 16]) -> ([[f32; 8]; 12], [[f32; 8]; 12]) {
            let mut t = [[0.0f32; 8]; 12];
            let mut g = [[0.0f32; 8]; 12];
            // SAFETY: every idx[l] + 12 <= a.len() (the indices below)
            let r = unsafe { avx2::Avx2::gather12(a, idx) };
            for (i, v) in r.iter().enumerate() {
                v.store(&mut t[i]);
                // SAFETY: as above
                unsafe { avx2::Avx2::gather(&a[i..], idx) }.store(&mut g[i]);
            }
            (t, g)
        }
        #[target_feature(enable = "avx2,fma")]
        fn masked(x: &[f32], y: &[f32]) -> ([[f32; 8]; 4], bool, f32) {
            let (a, b) = (avx2::Avx2::load(x), avx2::Avx2::load(y));
            let m = a.lt(b);
            let mut out = [[0.0f32; 8]; 4];
            avx2::Avx2::select(m, a, b).store(&mut out[0]);
            a.add_where(m, b).store(&mut out[1]);
            a.max_where(a.ge(b), b.mul(b)).store(&mut out[2]);
            a.excess(b.abs()).store(&mut out[3]);
            (out, avx2::Avx2::any(a.le(b)), a.reduce_max())
        }
        let mut rng = crate::rng::Rng::new(17);
        let a: Vec<f32> = (0..1500).map(|_| rng.uniform(-2.0, 2.0) as f32).collect();
        let last = (a.len() - 12) as i32;
        let idx: [i32; 16] = std::array::from_fn(|l| match l {
            0 => 0,
            2 | 3 => 211,
            7 => last,
            _ => (l as i32 * 97 + 5) % last,
        });
        // SAFETY: avx2 and fma were detected above
        let (t, g) = unsafe { both(&a, &idx) };
        for i in 0..12 {
            for l in 0..8 {
                assert_eq!(t[i][l].to_bits(), g[i][l].to_bits(), "value {i}, lane {l}");
                assert_eq!(t[i][l], a[idx[l] as usize + i]);
            }
        }
        let mut off = idx;
        off[5] += 1;
        // SAFETY: as above, off[5] + 12 <= a.len()
        let (t_off, _) = unsafe { both(&a, &off) };
        assert!((0..12).any(|i| t_off[i][5].to_bits() != g[i][5].to_bits()));
        for k in 0..6 {
            let x: Vec<f32> = (0..8).map(|_| rng.uniform(-1.0, 1.0) as f32).collect();
            let mut y: Vec<f32> = (0..8).map(|_| rng.uniform(-1.0, 1.0) as f32).collect();
            if k == 0 {
                // every lane above: no lane where x <= y
                y = x.iter().map(|v| v - 1.0).collect();
            }
            // SAFETY: avx2 and fma were detected above
            let (got, any, top) = unsafe { masked(&x, &y) };
            let (p, q) = (Portable::load(&x), Portable::load(&y));
            let m = p.lt(q);
            let mut want = [[0.0f32; 8]; 4];
            Portable::select(m, p, q).store(&mut want[0]);
            p.add_where(m, q).store(&mut want[1]);
            p.max_where(p.ge(q), q.mul(q)).store(&mut want[2]);
            p.excess(q.abs()).store(&mut want[3]);
            for (w, g) in want.iter().zip(&got) {
                for l in 0..8 {
                    assert_eq!(w[l].to_bits(), g[l].to_bits(), "case {k}, lane {l}");
                }
            }
            assert_eq!(any, Portable::any(p.le(q)), "case {k}");
            assert_eq!(any, k != 0);
            assert_eq!(top.to_bits(), p.reduce_max().to_bits());
        }
    }

    /// `excess` (AVX-512DQ's range, then a subtraction) and `min_where` (a masked min)
    /// against the formulas they stand for, bit for bit, on the portable lanes too:
    /// values on both sides of `a`, at `a` exactly, zeros of both signs, tiny and huge
    /// ones; a range that kept the sign, or a min that ignored the mask, is told apart.
    #[test]
    fn the_clamped_excess_and_the_masked_min_equal_their_formulas_bit_for_bit() {
        fn formula(u: f32, a: f32) -> f32 {
            (u.abs() - a).max(0.0)
        }
        let mut rng = crate::rng::Rng::new(3);
        let mut us: Vec<f32> = (0..48).map(|_| rng.uniform(-1.0, 1.0) as f32).collect();
        us.extend([0.0, -0.0, 0.25, -0.25, 1e-30, -1e-30, 3e38, -3e38]);
        let a_of = |k: usize| [0.25f32, 0.0, 0.7, 1e-3][k % 4];
        for (k, chunk) in us.chunks_exact(8).enumerate() {
            let a = a_of(k);
            let mut u8 = [0.0f32; 8];
            u8.copy_from_slice(chunk);
            let mut out = [0.0f32; 8];
            Portable(u8).excess(Portable::splat(a)).store(&mut out);
            for l in 0..8 {
                assert_eq!(
                    out[l].to_bits(),
                    formula(u8[l], a).to_bits(),
                    "{} {a}",
                    u8[l]
                );
            }
        }
        #[cfg(target_arch = "x86_64")]
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            #[target_feature(enable = "avx512f,avx512dq")]
            fn on_avx512(u: &[f32], a: f32, m: u16, first: &[f32]) -> [[f32; 16]; 3] {
                use avx512::Avx512;
                use std::arch::x86_64::*;
                let mut out = [[0.0f32; 16]; 3];
                Avx512::load(u).excess(Avx512::splat(a)).store(&mut out[0]);
                Avx512::load(first)
                    .min_where(m, Avx512::splat(a))
                    .store(&mut out[1]);
                // deliberately wrong: the range keeping the first operand's sign
                // SAFETY: `u` and `out[2]` hold 16 floats
                unsafe {
                    let (uv, av) = (_mm512_loadu_ps(u.as_ptr()), _mm512_set1_ps(a));
                    let wrong = _mm512_sub_ps(_mm512_range_ps::<0b0011>(uv, av), av);
                    _mm512_storeu_ps(out[2].as_mut_ptr(), wrong);
                }
                out
            }
            let first: Vec<f32> = (0..16)
                .map(|l| [f32::INFINITY, 0.5, 0.1, 2.0][l % 4])
                .collect();
            let mut told_apart = false;
            for (k, chunk) in us.chunks_exact(16).enumerate() {
                let (a, m) = (a_of(k), 0b1010_0110_1100_0101u16);
                // SAFETY: avx512f and avx512dq were detected above
                let [e, f, wrong] = unsafe { on_avx512(chunk, a, m, &first) };
                for l in 0..16 {
                    let want = formula(chunk[l], a);
                    assert_eq!(e[l].to_bits(), want.to_bits(), "{} {a}", chunk[l]);
                    let low = if m >> l & 1 == 1 {
                        first[l].min(a)
                    } else {
                        first[l]
                    };
                    assert_eq!(f[l].to_bits(), low.to_bits(), "lane {l}");
                    told_apart |= wrong[l].to_bits() != want.to_bits();
                }
            }
            assert!(told_apart);
        }
    }
}

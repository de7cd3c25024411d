//! Eight f32 lanes in one AVX2 register (`std::arch`), masks as all-ones lanes.

use std::arch::x86_64::*;

use super::Lanes;

/// Eight f32 lanes in one AVX2 register, masks as all-ones lanes. Only built
/// inside functions that enable `avx2` and `fma`, after the CPU was checked for
/// them. No gathers: they are microcoded and slow on some cores, so a gather is
/// eight scalar loads and a pose's twelve values are loads and a transpose.
#[derive(Debug, Clone, Copy)]
pub struct Avx2(__m256);

/// Transpose 8 x 8 floats in place: lane `j` of `r[i]` becomes lane `i` of `r[j]`.
///
/// # Safety
/// The CPU must have AVX.
#[inline(always)]
unsafe fn transpose8(r: &mut [__m256; 8]) {
    // SAFETY: register shuffles only, on a CPU with AVX (the caller's promise)
    unsafe {
        let mut t = [_mm256_setzero_ps(); 8];
        for i in 0..4 {
            t[2 * i] = _mm256_unpacklo_ps(r[2 * i], r[2 * i + 1]);
            t[2 * i + 1] = _mm256_unpackhi_ps(r[2 * i], r[2 * i + 1]);
        }
        // per 128-bit half, column c (of 4) of rows 4 h .. 4 h + 4
        let mut u = [_mm256_setzero_ps(); 8];
        for h in 0..2 {
            let (a, b, c, d) = (t[4 * h], t[4 * h + 1], t[4 * h + 2], t[4 * h + 3]);
            u[4 * h] = _mm256_shuffle_ps::<0x44>(a, c);
            u[4 * h + 1] = _mm256_shuffle_ps::<0xEE>(a, c);
            u[4 * h + 2] = _mm256_shuffle_ps::<0x44>(b, d);
            u[4 * h + 3] = _mm256_shuffle_ps::<0xEE>(b, d);
        }
        for c in 0..4 {
            r[c] = _mm256_permute2f128_ps::<0x20>(u[c], u[4 + c]);
            r[4 + c] = _mm256_permute2f128_ps::<0x31>(u[c], u[4 + c]);
        }
    }
}

// SAFETY (every block below): these methods run only inside the kernel's
// `#[target_feature(enable = "avx2,fma")]` instances, each called only after the
// features were detected; loads and stores take slices of at least 8 values
// (checked by the slice index).
impl Lanes for Avx2 {
    const W: usize = 8;
    type M = __m256;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Avx2(unsafe { _mm256_set1_ps(v) })
    }
    #[inline(always)]
    unsafe fn gather(a: &[f32], idx: &[i32; 16]) -> Self {
        debug_assert!(idx[..8].iter().all(|&i| i >= 0 && (i as usize) < a.len()));
        // SAFETY: the caller keeps every index inside `a`
        unsafe {
            let p = a.as_ptr();
            let at = |l: usize| *p.add(idx[l] as usize);
            Avx2(_mm256_setr_ps(
                at(0),
                at(1),
                at(2),
                at(3),
                at(4),
                at(5),
                at(6),
                at(7),
            ))
        }
    }
    /// Each lane's 12 values by two loads (8 and 4 floats), transposed in
    /// registers. The same values: the same bits.
    #[inline(always)]
    unsafe fn gather12(a: &[f32], idx: &[i32; 16]) -> [Self; 12] {
        debug_assert!(
            idx[..8]
                .iter()
                .all(|&i| i >= 0 && i as usize + 12 <= a.len())
        );
        // SAFETY: a[idx[l]..idx[l] + 12] lies inside `a` (the caller's promise)
        unsafe {
            let p = a.as_ptr();
            let mut lo = [_mm256_setzero_ps(); 8];
            let mut hi = [_mm_setzero_ps(); 8];
            for l in 0..8 {
                let q = p.add(idx[l] as usize);
                lo[l] = _mm256_loadu_ps(q);
                hi[l] = _mm_loadu_ps(q.add(8));
            }
            transpose8(&mut lo);
            // values 8..12: rows l and l + 4 side by side, then 4 x 4 per half
            let m: [__m256; 4] = std::array::from_fn(|l| _mm256_set_m128(hi[l + 4], hi[l]));
            let t0 = _mm256_unpacklo_ps(m[0], m[1]);
            let t1 = _mm256_unpackhi_ps(m[0], m[1]);
            let t2 = _mm256_unpacklo_ps(m[2], m[3]);
            let t3 = _mm256_unpackhi_ps(m[2], m[3]);
            let high = [
                _mm256_shuffle_ps::<0x44>(t0, t2),
                _mm256_shuffle_ps::<0xEE>(t0, t2),
                _mm256_shuffle_ps::<0x44>(t1, t3),
                _mm256_shuffle_ps::<0xEE>(t1, t3),
            ];
            let mut out = [Avx2(_mm256_setzero_ps()); 12];
            for i in 0..8 {
                out[i] = Avx2(lo[i]);
            }
            for i in 0..4 {
                out[8 + i] = Avx2(high[i]);
            }
            out
        }
    }
    #[inline(always)]
    fn load(a: &[f32]) -> Self {
        let a = &a[..8];
        Avx2(unsafe { _mm256_loadu_ps(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        let out = &mut out[..8];
        unsafe { _mm256_storeu_ps(out.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Avx2(unsafe { _mm256_add_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Avx2(unsafe { _mm256_sub_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Avx2(unsafe { _mm256_mul_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        Avx2(unsafe { _mm256_fmadd_ps(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn max(self, b: Self) -> Self {
        // `self > b ? self : b`, as the portable lanes
        Avx2(unsafe { _mm256_max_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn min(self, b: Self) -> Self {
        Avx2(unsafe { _mm256_min_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Avx2(unsafe { _mm256_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Avx2(unsafe { _mm256_and_ps(self.0, _mm256_castsi256_ps(_mm256_set1_epi32(0x7fff_ffff))) })
    }
    #[inline(always)]
    fn accumulate(self, acc: &mut [f64; 16]) {
        unsafe {
            let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(self.0));
            let hi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(self.0));
            let p = acc.as_mut_ptr();
            _mm256_storeu_pd(p, _mm256_add_pd(_mm256_loadu_pd(p), lo));
            _mm256_storeu_pd(p.add(4), _mm256_add_pd(_mm256_loadu_pd(p.add(4)), hi));
        }
    }
    #[inline(always)]
    fn min_key(self, scale: f64, add: f64, acc: &mut [f64; 16]) {
        unsafe {
            let lo = _mm256_cvtps_pd(_mm256_castps256_ps128(self.0));
            let hi = _mm256_cvtps_pd(_mm256_extractf128_ps::<1>(self.0));
            let (s, a) = (_mm256_set1_pd(scale), _mm256_set1_pd(add));
            let p = acc.as_mut_ptr();
            let lo = _mm256_fmadd_pd(lo, s, a);
            let hi = _mm256_fmadd_pd(hi, s, a);
            _mm256_storeu_pd(p, _mm256_min_pd(_mm256_loadu_pd(p), lo));
            _mm256_storeu_pd(p.add(4), _mm256_min_pd(_mm256_loadu_pd(p.add(4)), hi));
        }
    }
    #[inline(always)]
    fn reduce_max(self) -> f32 {
        unsafe {
            let h = _mm_max_ps(
                _mm256_castps256_ps128(self.0),
                _mm256_extractf128_ps::<1>(self.0),
            );
            let h = _mm_max_ps(h, _mm_movehl_ps(h, h));
            let h = _mm_max_ss(h, _mm_shuffle_ps::<0b01>(h, h));
            _mm_cvtss_f32(h)
        }
    }
    #[inline(always)]
    fn recip(self) -> Self {
        // a 12-bit estimate, then one Newton step: r (2 - x r)
        unsafe {
            let r = _mm256_rcp_ps(self.0);
            let two = _mm256_set1_ps(2.0);
            Avx2(_mm256_mul_ps(r, _mm256_fnmadd_ps(self.0, r, two)))
        }
    }
    #[inline(always)]
    fn ge(self, b: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_GE_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn le(self, b: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_LE_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn lt(self, b: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn inside(self, b: Self) -> __m256 {
        unsafe { _mm256_cmp_ps::<_CMP_LT_OQ>(self.abs().0, b.0) }
    }
    #[inline(always)]
    fn select(m: __m256, a: Self, b: Self) -> Self {
        Avx2(unsafe { _mm256_blendv_ps(b.0, a.0, m) })
    }
    #[inline(always)]
    fn add_where(self, m: __m256, b: Self) -> Self {
        Self::select(m, self.add(b), self)
    }
    #[inline(always)]
    fn max_where(self, m: __m256, b: Self) -> Self {
        Self::select(m, self.max(b), self)
    }
    #[inline(always)]
    fn any(m: __m256) -> bool {
        unsafe { _mm256_movemask_ps(m) != 0 }
    }
}

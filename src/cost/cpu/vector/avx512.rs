//! Sixteen f32 lanes in one AVX-512 register (`std::arch`).

use std::arch::x86_64::*;

use super::Lanes;

/// Sixteen f32 lanes in one AVX-512 register. Only built inside functions that
/// enable `avx512f`, after the CPU was checked for it.
#[derive(Debug, Clone, Copy)]
pub struct Avx512(__m512);

impl Avx512 {
    /// Lanes 0-7 and 8-15 widened to f64.
    #[inline(always)]
    fn widen(self) -> (__m512d, __m512d) {
        // SAFETY: as for the methods below
        unsafe {
            let lo = _mm512_cvtps_pd(_mm512_castps512_ps256(self.0));
            let hi = _mm512_cvtps_pd(_mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(
                _mm512_castps_pd(self.0),
            )));
            (lo, hi)
        }
    }

    /// 16 rows of `n <= 16` floats, row `l` at `a[l * stride..]`, as `n` vectors:
    /// lane `l` of `out[j]` is `a[l * stride + j]` (the values gathers of those
    /// indices would give), transposed in registers instead.
    ///
    /// # Safety
    /// The CPU must have AVX-512F; `15 * stride + n <= a.len()` and
    /// `n <= out.len().min(16)`.
    #[inline(always)]
    pub unsafe fn load_columns(a: &[f32], stride: usize, n: usize, out: &mut [Self]) {
        debug_assert!(n <= 16 && n <= out.len() && 15 * stride + n <= a.len());
        let mask: __mmask16 = if n >= 16 { !0 } else { (1u16 << n) - 1 };
        let mut r = [unsafe { _mm512_setzero_ps() }; 16];
        for (l, r) in r.iter_mut().enumerate() {
            // SAFETY: the lanes `mask` keeps are a[l * stride..l * stride + n], inside
            // `a` (the caller's promise); the others are not read
            *r = unsafe { _mm512_maskz_loadu_ps(mask, a.as_ptr().add(l * stride)) };
        }
        unsafe { transpose16(&mut r) };
        for (o, v) in out[..n].iter_mut().zip(r) {
            *o = Avx512(v);
        }
    }
}

/// Transpose 16 x 16 floats in place: lane `j` of `r[i]` becomes lane `i` of `r[j]`.
///
/// # Safety
/// The CPU must have AVX-512F.
#[inline(always)]
unsafe fn transpose16(r: &mut [__m512; 16]) {
    // SAFETY: register shuffles only, on a CPU with AVX-512F (the caller's promise)
    unsafe {
        // pairs of rows interleaved, then pairs of pairs: 128-bit lane q of
        // u[4 h + j] holds column 4 q + j of rows 4 h .. 4 h + 4
        let mut t = [_mm512_setzero_ps(); 16];
        for i in 0..8 {
            t[2 * i] = _mm512_unpacklo_ps(r[2 * i], r[2 * i + 1]);
            t[2 * i + 1] = _mm512_unpackhi_ps(r[2 * i], r[2 * i + 1]);
        }
        let mut u = [_mm512_setzero_ps(); 16];
        for h in 0..4 {
            let (a, b) = (_mm512_castps_pd(t[4 * h]), _mm512_castps_pd(t[4 * h + 2]));
            let (c, d) = (
                _mm512_castps_pd(t[4 * h + 1]),
                _mm512_castps_pd(t[4 * h + 3]),
            );
            u[4 * h] = _mm512_castpd_ps(_mm512_unpacklo_pd(a, b));
            u[4 * h + 1] = _mm512_castpd_ps(_mm512_unpackhi_pd(a, b));
            u[4 * h + 2] = _mm512_castpd_ps(_mm512_unpacklo_pd(c, d));
            u[4 * h + 3] = _mm512_castpd_ps(_mm512_unpackhi_pd(c, d));
        }
        // then the 128-bit lanes: column 4 q + j takes lane q of u[j], u[4 + j],
        // u[8 + j], u[12 + j]
        for j in 0..4 {
            let v = _mm512_shuffle_f32x4::<0x88>(u[j], u[4 + j]);
            let w = _mm512_shuffle_f32x4::<0xDD>(u[j], u[4 + j]);
            let v2 = _mm512_shuffle_f32x4::<0x88>(u[8 + j], u[12 + j]);
            let w2 = _mm512_shuffle_f32x4::<0xDD>(u[8 + j], u[12 + j]);
            r[j] = _mm512_shuffle_f32x4::<0x88>(v, v2);
            r[4 + j] = _mm512_shuffle_f32x4::<0x88>(w, w2);
            r[8 + j] = _mm512_shuffle_f32x4::<0xDD>(v, v2);
            r[12 + j] = _mm512_shuffle_f32x4::<0xDD>(w, w2);
        }
    }
}

// SAFETY (every block below): these methods run only inside the kernel's
// `#[target_feature(enable = "avx512f")]` instances (`excess` only in the one that
// also enables `avx512dq`), each called only after its features were detected;
// loads and stores take slices of at least 16 values (checked by the slice index).
impl Lanes for Avx512 {
    const W: usize = 16;
    type M = __mmask16;
    #[inline(always)]
    fn splat(v: f32) -> Self {
        Avx512(unsafe { _mm512_set1_ps(v) })
    }
    #[inline(always)]
    unsafe fn gather(a: &[f32], idx: &[i32; 16]) -> Self {
        debug_assert!(idx.iter().all(|&i| i >= 0 && (i as usize) < a.len()));
        // SAFETY: the caller keeps every index inside `a`
        unsafe {
            let v = _mm512_loadu_si512(idx.as_ptr() as *const _);
            Avx512(_mm512_i32gather_ps::<4>(v, a.as_ptr()))
        }
    }
    /// Each lane's 12 values by one masked load, then transposed in registers: on
    /// the 2-core dev VM a gather of 16 lanes costs far more than 16 loads and a
    /// transpose (gathers took a seventh of a one-shot score's time). The same
    /// values: the same bits.
    #[inline(always)]
    unsafe fn gather12(a: &[f32], idx: &[i32; 16]) -> [Self; 12] {
        debug_assert!(idx.iter().all(|&i| i >= 0 && i as usize + 12 <= a.len()));
        let mut r = [unsafe { _mm512_setzero_ps() }; 16];
        for (r, &i) in r.iter_mut().zip(idx) {
            // SAFETY: the 12 lanes the mask keeps are a[i..i + 12], inside `a` (the
            // caller's promise); masked-off lanes are not read and cannot fault
            *r = unsafe { _mm512_maskz_loadu_ps(0x0fff, a.as_ptr().add(i as usize)) };
        }
        unsafe { transpose16(&mut r) };
        std::array::from_fn(|i| Avx512(r[i]))
    }
    #[inline(always)]
    fn load(a: &[f32]) -> Self {
        let a = &a[..16];
        Avx512(unsafe { _mm512_loadu_ps(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, out: &mut [f32]) {
        let out = &mut out[..16];
        unsafe { _mm512_storeu_ps(out.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn add(self, b: Self) -> Self {
        Avx512(unsafe { _mm512_add_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn sub(self, b: Self) -> Self {
        Avx512(unsafe { _mm512_sub_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn mul(self, b: Self) -> Self {
        Avx512(unsafe { _mm512_mul_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn mul_add(self, b: Self, c: Self) -> Self {
        Avx512(unsafe { _mm512_fmadd_ps(self.0, b.0, c.0) })
    }
    #[inline(always)]
    fn max(self, b: Self) -> Self {
        Avx512(unsafe { _mm512_max_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn min(self, b: Self) -> Self {
        Avx512(unsafe { _mm512_min_ps(self.0, b.0) })
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Avx512(unsafe { _mm512_sqrt_ps(self.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Avx512(unsafe { _mm512_abs_ps(self.0) })
    }
    #[inline(always)]
    fn reduce_max(self) -> f32 {
        unsafe { _mm512_reduce_max_ps(self.0) }
    }
    #[inline(always)]
    fn accumulate(self, acc: &mut [f64; 16]) {
        unsafe {
            let (lo, hi) = self.widen();
            let p = acc.as_mut_ptr();
            _mm512_storeu_pd(p, _mm512_add_pd(_mm512_loadu_pd(p), lo));
            _mm512_storeu_pd(p.add(8), _mm512_add_pd(_mm512_loadu_pd(p.add(8)), hi));
        }
    }
    #[inline(always)]
    fn min_key(self, scale: f64, add: f64, acc: &mut [f64; 16]) {
        unsafe {
            let (lo, hi) = self.widen();
            let (s, a) = (_mm512_set1_pd(scale), _mm512_set1_pd(add));
            let p = acc.as_mut_ptr();
            let lo = _mm512_fmadd_pd(lo, s, a);
            let hi = _mm512_fmadd_pd(hi, s, a);
            _mm512_storeu_pd(p, _mm512_min_pd(_mm512_loadu_pd(p), lo));
            _mm512_storeu_pd(p.add(8), _mm512_min_pd(_mm512_loadu_pd(p.add(8)), hi));
        }
    }
    #[inline(always)]
    fn recip(self) -> Self {
        // a 14-bit estimate, then one Newton step: r (2 - x r), about 2^-23 relative
        unsafe {
            let r = _mm512_rcp14_ps(self.0);
            let two = _mm512_set1_ps(2.0);
            Avx512(_mm512_mul_ps(r, _mm512_fnmadd_ps(self.0, r, two)))
        }
    }
    #[inline(always)]
    fn ge(self, b: Self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_GE_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn le(self, b: Self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_LE_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn lt(self, b: Self) -> __mmask16 {
        unsafe { _mm512_cmp_ps_mask::<_CMP_LT_OQ>(self.0, b.0) }
    }
    #[inline(always)]
    fn inside(self, b: Self) -> __mmask16 {
        unsafe {
            let abs = _mm512_abs_ps(self.0);
            _mm512_cmp_ps_mask::<_CMP_LT_OQ>(abs, b.0)
        }
    }
    #[inline(always)]
    fn select(m: __mmask16, a: Self, b: Self) -> Self {
        Avx512(unsafe { _mm512_mask_blend_ps(m, b.0, a.0) })
    }
    #[inline(always)]
    fn add_where(self, m: __mmask16, b: Self) -> Self {
        Avx512(unsafe { _mm512_mask_add_ps(self.0, m, self.0, b.0) })
    }
    #[inline(always)]
    fn max_where(self, m: __mmask16, b: Self) -> Self {
        Avx512(unsafe { _mm512_mask_max_ps(self.0, m, self.0, b.0) })
    }
    #[inline(always)]
    fn min_where(self, m: __mmask16, b: Self) -> Self {
        Avx512(unsafe { _mm512_mask_min_ps(self.0, m, self.0, b.0) })
    }
    #[inline(always)]
    fn excess(self, a: Self) -> Self {
        // the larger magnitude with its sign cleared (AVX-512DQ's range: absolute
        // maximum, imm8 bits 1:0 = 11, sign bits 3:2 = 10), then less a
        Avx512(unsafe { _mm512_sub_ps(_mm512_range_ps::<0b1011>(self.0, a.0), a.0) })
    }
    #[inline(always)]
    fn any(m: __mmask16) -> bool {
        m != 0
    }
}

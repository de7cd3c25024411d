//! What this machine can do at most: the f32 fused multiply-add rate of the kernel's
//! instruction set on every thread, and the memory read bandwidth. `postgrasp bench`
//! measures both and reports the kernel against them.

use rayon::prelude::*;
use std::time::Instant;

use super::Isa;
use super::vector::{self as lanes, Lanes};

/// Independent accumulators per thread: enough to cover the FMA latency on two ports.
const CHAINS: usize = 12;

/// `iterations` rounds of [`CHAINS`] dependent-chain FMAs in `V` lanes; returns a value
/// so the work cannot be dropped.
#[inline(always)]
fn fma_loop<V: Lanes>(iterations: u64) -> f32 {
    // opaque to the optimiser: constant operands would fold the whole loop away
    let m = V::splat(std::hint::black_box(0.999_999_9));
    let c = V::splat(std::hint::black_box(1e-7));
    let mut acc = [V::splat(0.0); CHAINS];
    for (i, a) in acc.iter_mut().enumerate() {
        *a = V::splat(std::hint::black_box(1.0 + i as f32));
    }
    for _ in 0..iterations {
        for a in acc.iter_mut() {
            *a = a.mul_add(m, c);
        }
    }
    let mut s = V::splat(0.0);
    for a in acc {
        s = s.add(a);
    }
    s.reduce_max()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn fma_avx512(iterations: u64) -> f32 {
    fma_loop::<lanes::Avx512>(iterations)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn fma_avx2(iterations: u64) -> f32 {
    fma_loop::<lanes::Avx2>(iterations)
}

fn fma_on(isa: Isa, iterations: u64) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512 && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above)
            return unsafe { fma_avx512(iterations) };
        }
        if isa == Isa::Avx2
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA (checked just above)
            return unsafe { fma_avx2(iterations) };
        }
    }
    let _ = isa;
    fma_loop::<lanes::Portable>(iterations)
}

/// Lanes of one vector on `isa`.
fn width(isa: Isa) -> u64 {
    super::lane_width(isa) as u64
}

/// The f32 FMA peak on `isa` with every rayon thread busy (GFLOP/s, an FMA counted as
/// two flops): the best of three runs of about 60 ms each.
pub fn fma_peak_gflops(isa: Isa) -> f64 {
    let threads = rayon::current_num_threads() as u64;
    // calibrate one thread to about 60 ms
    let mut n = 1u64 << 16;
    loop {
        let t = Instant::now();
        std::hint::black_box(fma_on(isa, n));
        if t.elapsed().as_secs_f64() > 0.02 || n > 1 << 34 {
            n = (n as f64 * 0.06 / t.elapsed().as_secs_f64().max(1e-9)) as u64;
            break;
        }
        n *= 4;
    }
    let n = n.max(1 << 16);
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t = Instant::now();
        let s: f32 = (0..threads).into_par_iter().map(|_| fma_on(isa, n)).sum();
        std::hint::black_box(s);
        let flops = (threads * n * CHAINS as u64 * width(isa) * 2) as f64;
        best = best.max(flops / t.elapsed().as_secs_f64() / 1e9);
    }
    best
}

/// Reads `a` (whole blocks of four vectors; a shorter tail is not read) into four
/// independent `V` accumulators of full-width loads, so the loads, not the adds, set
/// the pace; returns the largest lane of their sum, so the reads cannot be dropped.
#[inline(always)]
fn sum_blocks<V: Lanes>(a: &[f32]) -> f32 {
    let w = V::W;
    let mut acc = [V::splat(0.0); 4];
    for block in a.chunks_exact(4 * w) {
        for (k, v) in acc.iter_mut().enumerate() {
            *v = v.add(V::load(&block[k * w..]));
        }
    }
    acc[0].add(acc[1]).add(acc[2].add(acc[3])).reduce_max()
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn sum_avx512(a: &[f32]) -> f32 {
    sum_blocks::<lanes::Avx512>(a)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sum_avx2(a: &[f32]) -> f32 {
    sum_blocks::<lanes::Avx2>(a)
}

fn sum_on(isa: Isa, a: &[f32]) -> f32 {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512 && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU has AVX-512F (checked just above)
            return unsafe { sum_avx512(a) };
        }
        if isa == Isa::Avx2
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU has AVX2 and FMA (checked just above)
            return unsafe { sum_avx2(a) };
        }
    }
    let _ = isa;
    sum_blocks::<lanes::Portable>(a)
}

/// The memory read bandwidth with every rayon thread reading (GB/s): the best of
/// five sums over a `bytes` buffer (rounded down to whole 256-byte blocks; at least
/// 64 MB, so caches do not count), in full-width vector loads on the best
/// instruction set this CPU has, four independent accumulators per thread. (A scalar
/// sum of one accumulator per lane measured a third of this on the dev VM: 7-9
/// against 19-25 GB/s, the figure a C loop of AVX-512 loads gets.)
pub fn read_bandwidth_gbs(bytes: usize) -> f64 {
    let isa = Isa::detect();
    let n = (bytes.max(64 << 20) / 256) * 64;
    // filled in parallel, so its pages land where the readers run
    let mut buf = vec![0.0f32; n];
    buf.par_chunks_mut(1 << 16).enumerate().for_each(|(i, c)| {
        for (j, v) in c.iter_mut().enumerate() {
            *v = ((i + j) % 7) as f32;
        }
    });
    let mut best = 0.0f64;
    for _ in 0..5 {
        let t = Instant::now();
        let s: f32 = buf.par_chunks(1 << 16).map(|c| sum_on(isa, c)).sum();
        std::hint::black_box(s);
        best = best.max((n * 4) as f64 / t.elapsed().as_secs_f64() / 1e9);
    }
    best
}

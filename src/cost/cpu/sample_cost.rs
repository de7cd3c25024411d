//! CPU twin of `shaders/sample_cost.wgsl`: the cost of one step of one row, over all
//! body points and obstacles.
//!
//! The points are kept structure-of-arrays (f32, widened to f64 in registers), so
//! the plane loop runs over points and vectorises; on x86-64 the same code is also compiled
//! for AVX2 and chosen at run time (plain IEEE arithmetic either way: no FMA
//! contraction, so both give the same bits).

use crate::batch::{PackedObstacles, PackedPoint};

/// The cost of one step: what `sample_cost.wgsl` writes per (row, step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCost {
    /// `sum_j sum_i 1 / (d_i + delta)`.
    pub cost: f64,
    /// Samples with `d = 0`.
    pub colliding: u32,
    /// Smallest clearance bound `max(0, max_h dhat_h)` (m) over the samples: never more
    /// than the distance from the sphere to the obstacle; +inf with no obstacles.
    pub min_clearance: f64,
    /// First colliding (point, obstacle) as `point * n_obstacles + obstacle`; `u32::MAX` if none.
    pub first: u32,
}

/// Obstacles widened to f64 from their f32 values, one plane list each, with the body
/// points each one skips (allowed contacts).
#[derive(Debug, Clone, Default)]
pub struct WidePlanes {
    pub planes: Vec<Vec<[f64; 4]>>,
    /// Per obstacle, one flag per body point (`true`: skipped); `None`: none skipped.
    pub skip: Vec<Option<Vec<bool>>>,
}

/// Widen the packed f32 planes once per score call (`points`: body points per step).
pub fn widen(o: &PackedObstacles, points: usize) -> WidePlanes {
    WidePlanes {
        planes: o
            .ranges
            .iter()
            .map(|r| {
                o.planes[r.first as usize..(r.first + r.count) as usize]
                    .iter()
                    .map(|p| [p.nx as f64, p.ny as f64, p.nz as f64, p.o as f64])
                    .collect()
            })
            .collect(),
        skip: (0..o.len())
            .map(|i| {
                (o.ranges[i].mask != crate::batch::NO_MASK)
                    .then(|| (0..points).map(|j| o.skips(i, j)).collect())
            })
            .collect(),
    }
}

/// Body points as structure-of-arrays f32 (the packed values, unchanged), so the
/// plane loop runs over points and vectorises. The CPU backend keeps one for the
/// resident batch.
#[derive(Debug, Default, Clone)]
pub struct Soa {
    pub x: Vec<f32>,
    pub y: Vec<f32>,
    pub z: Vec<f32>,
    pub r: Vec<f32>,
}

impl Soa {
    /// Transpose packed points.
    pub fn from_points(points: &[PackedPoint]) -> Self {
        Self {
            x: points.iter().map(|p| p.x).collect(),
            y: points.iter().map(|p| p.y).collect(),
            z: points.iter().map(|p| p.z).collect(),
            r: points.iter().map(|p| p.r).collect(),
        }
    }

    /// Entries `a..b`.
    pub fn slice(&self, a: usize, b: usize) -> SoaSlice<'_> {
        SoaSlice {
            x: &self.x[a..b],
            y: &self.y[a..b],
            z: &self.z[a..b],
            r: &self.r[a..b],
        }
    }
}

/// A run of [`Soa`] entries (one row).
#[derive(Debug, Clone, Copy)]
pub struct SoaSlice<'a> {
    pub x: &'a [f32],
    pub y: &'a [f32],
    pub z: &'a [f32],
    pub r: &'a [f32],
}

/// Per-thread scratch: `d / 2` and the terms for one obstacle over a row.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    h: Vec<f64>,
    m: Vec<f64>,
    t: Vec<f64>,
    first: Vec<(u32, u32)>,
}

const EMPTY: StepCost = StepCost {
    cost: 0.0,
    colliding: 0,
    min_clearance: f64::INFINITY,
    first: u32::MAX,
};

#[inline(always)]
fn kernel(
    row: SoaSlice<'_>,
    points: usize,
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
    out: &mut Vec<StepCost>,
) {
    let n = row.x.len();
    let steps = n.checked_div(points).unwrap_or(0);
    out.clear();
    out.resize(steps, EMPTY);
    if n == 0 || obstacles.planes.is_empty() {
        return;
    }
    s.h.resize(n, 0.0);
    s.m.resize(n, 0.0);
    s.t.resize(n, 0.0);
    let (x, y, z, r) = (row.x, row.y, row.z, row.r);
    let n_obs = obstacles.planes.len() as u32;
    s.first.clear();
    s.first.resize(steps, (u32::MAX, u32::MAX));
    let first = &mut s.first;
    for (i, planes) in obstacles.planes.iter().enumerate() {
        let skip = obstacles.skip.get(i).and_then(|v| v.as_deref());
        let h = &mut s.h[..n];
        let mx = &mut s.m[..n];
        // blocks of 8 points stay in registers (widened to f64) across the planes
        const B: usize = 8;
        let full = n / B * B;
        for j0 in (0..full).step_by(B) {
            let widen = |v: &[f32]| -> [f64; B] {
                let mut o = [0.0f64; B];
                for (o, v) in o.iter_mut().zip(&v[j0..j0 + B]) {
                    *o = *v as f64;
                }
                o
            };
            let (xb, yb, zb, rb) = (widen(x), widen(y), widen(z), widen(r));
            let mut acc = [0.0f64; B];
            let mut top = [f64::NEG_INFINITY; B];
            for p in planes {
                for l in 0..B {
                    // dhat = n . b - o - r, evaluated in this order on every path
                    let dh = p[0] * xb[l] + p[1] * yb[l] + p[2] * zb[l] - p[3] - rb[l];
                    acc[l] += if dh > 0.0 { dh } else { 0.0 };
                    top[l] = if dh > top[l] { dh } else { top[l] };
                }
            }
            h[j0..j0 + B].copy_from_slice(&acc);
            mx[j0..j0 + B].copy_from_slice(&top);
        }
        for j in full..n {
            let (xj, yj, zj, rj) = (x[j] as f64, y[j] as f64, z[j] as f64, r[j] as f64);
            let mut a = 0.0;
            let mut m = f64::NEG_INFINITY;
            for p in planes {
                let dh = p[0] * xj + p[1] * yj + p[2] * zj - p[3] - rj;
                a += if dh > 0.0 { dh } else { 0.0 };
                m = if dh > m { dh } else { m };
            }
            h[j] = a;
            mx[j] = m;
        }
        let t = &mut s.t[..n];
        for j in 0..n {
            t[j] = 1.0 / (2.0 * h[j] + delta);
        }
        if let Some(sk) = skip {
            // allowed contacts add nothing (+0.0 leaves every sum's bits alone)
            for (j, tj) in t.iter_mut().enumerate() {
                if sk[j % points] {
                    *tj = 0.0;
                }
            }
        }
        for (k, o) in out.iter_mut().enumerate() {
            let (hs, ts) = (
                &h[k * points..(k + 1) * points],
                &t[k * points..(k + 1) * points],
            );
            // four partial sums (fixed order), so the adds do not wait on each other
            let mut acc = [0.0f64; 4];
            for chunk in ts.chunks(4) {
                for (a, v) in acc.iter_mut().zip(chunk) {
                    *a += v;
                }
            }
            o.cost += (acc[0] + acc[1]) + (acc[2] + acc[3]);
            let ms = &mx[k * points..(k + 1) * points];
            let mut m = o.min_clearance;
            for (j, (&hj, &mj)) in hs.iter().zip(ms).enumerate() {
                if skip.is_some_and(|sk| sk[j]) {
                    continue;
                }
                if hj <= 0.0 {
                    o.colliding += 1;
                    if (j as u32, i as u32) < first[k] {
                        first[k] = (j as u32, i as u32);
                    }
                }
                let c = if mj > 0.0 { mj } else { 0.0 };
                m = if c < m { c } else { m };
            }
            o.min_clearance = m;
        }
    }
    for (o, f) in out.iter_mut().zip(first.iter()) {
        if f.0 != u32::MAX {
            o.first = f.0 * n_obs + f.1;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn kernel_avx2(
    row: SoaSlice<'_>,
    points: usize,
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
    out: &mut Vec<StepCost>,
) {
    kernel(row, points, obstacles, delta, s, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn kernel_avx512(
    row: SoaSlice<'_>,
    points: usize,
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
    out: &mut Vec<StepCost>,
) {
    kernel(row, points, obstacles, delta, s, out)
}

/// The cost of every step of one row (`row` = its `steps x points` body points, SoA), into
/// `out`, one [`StepCost`] per step: what the shader writes per (row, step). Within a
/// step the terms are summed obstacle by obstacle, each over the points in a fixed
/// order of four partial sums, all in f64.
pub fn sample_cost_row(
    row: SoaSlice<'_>,
    points: usize,
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
    out: &mut Vec<StepCost>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { kernel_avx512(row, points, obstacles, delta, s, out) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { kernel_avx2(row, points, obstacles, delta, s, out) };
        }
    }
    kernel(row, points, obstacles, delta, s, out)
}

/// The cost of one step (`points` = that step's body points).
pub fn sample_cost(
    points: &[PackedPoint],
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
) -> StepCost {
    let mut out = Vec::with_capacity(1);
    let soa = Soa::from_points(points);
    sample_cost_row(
        soa.slice(0, points.len()),
        points.len().max(1),
        obstacles,
        delta,
        s,
        &mut out,
    );
    out.first().copied().unwrap_or(EMPTY)
}

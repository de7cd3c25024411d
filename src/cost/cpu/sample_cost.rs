//! CPU twin of `shaders/sample_cost.wgsl`: the cost of one step of one row, over all
//! body points and obstacles.
//!
//! The points of a step are widened to f64 once, structure-of-arrays, so the plane
//! loop runs over points and vectorises; on x86-64 the same code is also compiled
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
    /// Smallest `d / 2` (m); +inf with no obstacles.
    pub min_half_d: f64,
    /// First colliding (point, obstacle) as `point * n_obstacles + obstacle`; `u32::MAX` if none.
    pub first: u32,
}

/// Obstacles widened to f64 from their f32 values, one plane list each.
pub type WidePlanes = Vec<Vec<[f64; 4]>>;

/// Widen the packed f32 planes once per score call.
pub fn widen(o: &PackedObstacles) -> WidePlanes {
    o.ranges
        .iter()
        .map(|r| {
            o.planes[r.first as usize..(r.first + r.count) as usize]
                .iter()
                .map(|p| [p.nx as f64, p.ny as f64, p.nz as f64, p.o as f64])
                .collect()
        })
        .collect()
}

/// Per-thread scratch: one step's points (SoA, f64) and their `d / 2` for one obstacle.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    x: Vec<f64>,
    y: Vec<f64>,
    z: Vec<f64>,
    r: Vec<f64>,
    h: Vec<f64>,
}

#[inline(always)]
fn kernel(points: &[PackedPoint], obstacles: &WidePlanes, delta: f64, s: &mut Scratch) -> StepCost {
    let n = points.len();
    for v in [&mut s.x, &mut s.y, &mut s.z, &mut s.r, &mut s.h] {
        v.resize(n, 0.0);
    }
    for (j, b) in points.iter().enumerate() {
        s.x[j] = b.x as f64;
        s.y[j] = b.y as f64;
        s.z[j] = b.z as f64;
        s.r[j] = b.r as f64;
    }
    let n_obs = obstacles.len() as u32;
    let mut out = StepCost {
        cost: 0.0,
        colliding: 0,
        min_half_d: f64::INFINITY,
        first: u32::MAX,
    };
    let mut first_pair = (u32::MAX, u32::MAX);
    for (i, planes) in obstacles.iter().enumerate() {
        s.h.iter_mut().for_each(|h| *h = 0.0);
        for p in planes {
            let (x, y, z, r, h) = (&s.x[..n], &s.y[..n], &s.z[..n], &s.r[..n], &mut s.h[..n]);
            for j in 0..n {
                // dhat = n . b - o - r, evaluated in this order on every path
                let dh = p[0] * x[j] + p[1] * y[j] + p[2] * z[j] - p[3] - r[j];
                h[j] += if dh > 0.0 { dh } else { 0.0 };
            }
        }
        for (j, &h) in s.h[..n].iter().enumerate() {
            out.cost += 1.0 / (2.0 * h + delta);
            if h <= 0.0 {
                out.colliding += 1;
                if (j as u32, i as u32) < first_pair {
                    first_pair = (j as u32, i as u32);
                }
            }
            if h < out.min_half_d {
                out.min_half_d = h;
            }
        }
    }
    if first_pair.0 != u32::MAX {
        out.first = first_pair.0 * n_obs + first_pair.1;
    }
    out
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn kernel_avx2(
    points: &[PackedPoint],
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
) -> StepCost {
    kernel(points, obstacles, delta, s)
}

/// The cost of one step (`points` = that step's body points), summed point by point,
/// obstacle by obstacle within each point's order of obstacles.
pub fn sample_cost(
    points: &[PackedPoint],
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
) -> StepCost {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2 (checked just above).
            return unsafe { kernel_avx2(points, obstacles, delta, s) };
        }
    }
    kernel(points, obstacles, delta, s)
}

//! CPU twin of `shaders/sample_cost.wgsl`: the cost of one step of one row, over all
//! body points and obstacles.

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

/// `d / 2 = sum_h max(n_h . b - o_h - r, 0)` for one point and one obstacle, in f64.
#[inline(always)]
pub fn half_d(planes: &[[f64; 4]], x: f64, y: f64, z: f64, r: f64) -> f64 {
    let mut s = 0.0;
    for p in planes {
        let dh = p[0] * x + p[1] * y + p[2] * z - p[3] - r;
        s += dh.max(0.0);
    }
    s
}

/// The cost of one step (`points` = that step's body points).
pub fn sample_cost(points: &[PackedPoint], obstacles: &WidePlanes, delta: f64) -> StepCost {
    let n_obs = obstacles.len() as u32;
    let mut out = StepCost {
        cost: 0.0,
        colliding: 0,
        min_half_d: f64::INFINITY,
        first: u32::MAX,
    };
    for (j, b) in points.iter().enumerate() {
        let (x, y, z, r) = (b.x as f64, b.y as f64, b.z as f64, b.r as f64);
        for (i, planes) in obstacles.iter().enumerate() {
            let h = half_d(planes, x, y, z, r);
            out.cost += 1.0 / (2.0 * h + delta);
            if h <= 0.0 {
                out.colliding += 1;
                if out.first == u32::MAX {
                    out.first = j as u32 * n_obs + i as u32;
                }
            }
            if h < out.min_half_d {
                out.min_half_d = h;
            }
        }
    }
    out
}

//! CPU twin of `shaders/sample_cost.wgsl`: the cost of every step of one row, over all
//! body spheres and obstacles.
//!
//! Per (step, frame, obstacle), the frame's bounding sphere decides each plane first:
//! when it lies wholly outside a plane (by more than [`MARGIN`]) every sphere's excess
//! over it is positive, so those planes add one linear function of the sphere's centre
//! and radius (`A . c - B - k r`); wholly inside, the plane adds nothing. Only the
//! planes it straddles are evaluated per sphere, moved into the frame once. The result
//! is `d / 2 = sum_h max(dhat_h, 0)` exactly as eq. 11-13 define it.

use crate::batch::{PackedObstacles, PackedPose};

/// The cost of one step: what `sample_cost.wgsl` writes per (row, step).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StepCost {
    /// `sum_j sum_i 1 / (d_i + delta)`.
    pub cost: f64,
    /// Samples with `d = 0`.
    pub colliding: u32,
    /// Smallest clearance bound over the samples, `max(0, max_h dhat_h)` or less (for a
    /// plane the frame's bound decides, its excess at the bound's surface): never more
    /// than the sphere's distance to the obstacle; +inf with no obstacles.
    pub min_clearance: f64,
    /// First colliding (point, obstacle) as `point * n_obstacles + obstacle`; `u32::MAX` if none.
    pub first: u32,
}

/// A bounding sphere decides a plane only when it clears it by this much (m), so f32
/// rounding cannot put a sphere on the wrong side.
pub const MARGIN: f64 = 1e-6;

/// Obstacles widened to f64 from their f32 values, one plane list each, with the body
/// points each one skips (allowed contacts).
#[derive(Debug, Clone, Default)]
pub struct WidePlanes {
    pub planes: Vec<Vec<[f64; 4]>>,
    /// The objects, `(first piece, pieces, clearance scale)` (see
    /// [`crate::batch::ObjectPieces`]).
    pub objects: Vec<(usize, usize, f64)>,
    /// Per obstacle, one flag per body point (`true`: skipped); `None`: none skipped.
    pub skip: Vec<Option<Vec<bool>>>,
}

/// Widen the packed f32 planes once per score call (`points`: body points per step).
pub fn widen(o: &PackedObstacles, points: usize) -> WidePlanes {
    WidePlanes {
        planes: (0..o.len())
            .map(|i| {
                o.plane_list(i)
                    .iter()
                    .map(|p| [p.nx as f64, p.ny as f64, p.nz as f64, p.o as f64])
                    .collect()
            })
            .collect(),
        skip: o.skip_flags(points),
        objects: o
            .objects
            .iter()
            .map(|b| (b.first as usize, b.count as usize, b.clear_scale as f64))
            .collect(),
    }
}

/// One frame's spheres widened to f64, structure-of-arrays, and its bound.
#[derive(Debug, Clone, Default)]
pub struct WideFrame {
    /// Index of the frame's first sphere among all body points.
    pub first: usize,
    pub x: Vec<f64>,
    pub y: Vec<f64>,
    pub z: Vec<f64>,
    pub r: Vec<f64>,
    /// Bounding sphere centre (frame coordinates) and radius plus [`MARGIN`].
    pub centre: [f64; 3],
    pub reach: f64,
}

/// The sphere table widened once at load.
pub fn widen_table(t: &crate::batch::SphereTable) -> Vec<WideFrame> {
    t.frames
        .iter()
        .map(|f| {
            let s = &t.spheres[f.first as usize..(f.first + f.count) as usize];
            WideFrame {
                first: f.first as usize,
                x: s.iter().map(|p| p.x as f64).collect(),
                y: s.iter().map(|p| p.y as f64).collect(),
                z: s.iter().map(|p| p.z as f64).collect(),
                r: s.iter().map(|p| p.r as f64).collect(),
                centre: [f.bound[0] as f64, f.bound[1] as f64, f.bound[2] as f64],
                // a frame of few spheres: no plane is decided by its bound
                reach: if f.count <= crate::batch::DIRECT_SPHERES {
                    f64::INFINITY
                } else {
                    f.bound[3] as f64 + MARGIN
                },
            }
        })
        .collect()
}

/// Per-thread scratch.
#[derive(Debug, Default, Clone)]
pub struct Scratch {
    h: Vec<f64>,
    top: Vec<f64>,
    undecided: Vec<[f64; 4]>,
}

const EMPTY: StepCost = StepCost {
    cost: 0.0,
    colliding: 0,
    min_clearance: f64::INFINITY,
    first: u32::MAX,
};

/// `R^T v`.
#[inline(always)]
fn rt(r: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
    [
        r[0][0] * v[0] + r[1][0] * v[1] + r[2][0] * v[2],
        r[0][1] * v[0] + r[1][1] * v[1] + r[2][1] * v[2],
        r[0][2] * v[0] + r[1][2] * v[1] + r[2][2] * v[2],
    ]
}

#[inline(always)]
fn kernel(
    row: &[PackedPose],
    table: &[WideFrame],
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
    out: &mut Vec<StepCost>,
) {
    let n_frames = table.len();
    let steps = row.len().checked_div(n_frames).unwrap_or(0);
    out.clear();
    out.resize(steps, EMPTY);
    if obstacles.planes.is_empty() {
        return;
    }
    let n_obs = obstacles.planes.len() as u32;
    let widest = table.iter().map(|f| f.x.len()).max().unwrap_or(0);
    s.h.resize(widest, 0.0);
    s.top.resize(widest, 0.0);
    for (k, o) in out.iter_mut().enumerate() {
        let mut first = (u32::MAX, u32::MAX);
        for (f, fr) in table.iter().enumerate() {
            let n = fr.x.len();
            if n == 0 {
                continue;
            }
            let m = &row[k * n_frames + f].rows;
            let rm = [
                [m[0][0] as f64, m[0][1] as f64, m[0][2] as f64],
                [m[1][0] as f64, m[1][1] as f64, m[1][2] as f64],
                [m[2][0] as f64, m[2][1] as f64, m[2][2] as f64],
            ];
            let t = [m[0][3] as f64, m[1][3] as f64, m[2][3] as f64];
            let c = &fr.centre;
            let cw = [
                rm[0][0] * c[0] + rm[0][1] * c[1] + rm[0][2] * c[2] + t[0],
                rm[1][0] * c[0] + rm[1][1] * c[1] + rm[1][2] * c[2] + t[1],
                rm[2][0] * c[0] + rm[2][1] * c[1] + rm[2][2] * c[2] + t[2],
            ];
            let (xs, ys, zs, rs) = (&fr.x[..n], &fr.y[..n], &fr.z[..n], &fr.r[..n]);
            for &(first_piece, pieces, clear_scale) in &obstacles.objects {
                if pieces > 1 {
                    let posed = (&rm, &t, fr);
                    let object = (first_piece, pieces, clear_scale);
                    nearest_piece(posed, obstacles, object, delta, s, o, &mut first);
                    continue;
                }
                let i = first_piece;
                let planes = &obstacles.planes[i];
                // each plane: decided by the frame's bound (active: every sphere outside
                // it; inactive: every sphere inside it) or left to each sphere
                let (mut a, mut b, mut active) = ([0.0f64; 3], 0.0f64, 0u32);
                let mut top0 = f64::NEG_INFINITY;
                s.undecided.clear();
                for p in planes {
                    let sh = p[0] * cw[0] + p[1] * cw[1] + p[2] * cw[2] - p[3];
                    if sh >= fr.reach {
                        a = [a[0] + p[0], a[1] + p[1], a[2] + p[2]];
                        b += p[3];
                        active += 1;
                        top0 = top0.max(sh - fr.reach);
                    } else if sh > -fr.reach {
                        // n . (R c + t) - o = (R^T n) . c - (o - n . t)
                        let nl = rt(&rm, [p[0], p[1], p[2]]);
                        let ol = p[3] - (p[0] * t[0] + p[1] * t[1] + p[2] * t[2]);
                        s.undecided.push([nl[0], nl[1], nl[2], ol]);
                    }
                }
                let skip = obstacles.skip.get(i).and_then(|v| v.as_deref());
                if s.undecided.is_empty() && skip.is_none() {
                    // the bound decides every plane: one fused pass, nothing stored
                    if active == 0 {
                        // inside every plane: every sphere collides, d = 0
                        o.cost += n as f64 / delta;
                        o.colliding += n as u32;
                        o.min_clearance = 0.0;
                        let jj = fr.first as u32;
                        if (jj, i as u32) < first {
                            first = (jj, i as u32);
                        }
                        continue;
                    }
                    let al = rt(&rm, a);
                    let bl = b - (a[0] * t[0] + a[1] * t[1] + a[2] * t[2]);
                    let kf = active as f64;
                    let mut acc = [0.0f64; 8];
                    let full = n / 8 * 8;
                    for j0 in (0..full).step_by(8) {
                        for (l, a) in acc.iter_mut().enumerate() {
                            let j = j0 + l;
                            let h = al[0] * xs[j] + al[1] * ys[j] + al[2] * zs[j] - bl - kf * rs[j];
                            *a += 1.0 / (2.0 * h + delta);
                        }
                    }
                    for j in full..n {
                        let h = al[0] * xs[j] + al[1] * ys[j] + al[2] * zs[j] - bl - kf * rs[j];
                        acc[j - full] += 1.0 / (2.0 * h + delta);
                    }
                    o.cost += ((acc[0] + acc[1]) + (acc[2] + acc[3]))
                        + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
                    let c = if top0 > 0.0 { top0 } else { 0.0 };
                    o.min_clearance = if c < o.min_clearance {
                        c
                    } else {
                        o.min_clearance
                    };
                    continue;
                }
                let (h, top) = (&mut s.h[..n], &mut s.top[..n]);
                if active > 0 {
                    // A . (R c + t) - B = (R^T A) . c - (B - A . t)
                    let al = rt(&rm, a);
                    let bl = b - (a[0] * t[0] + a[1] * t[1] + a[2] * t[2]);
                    let kf = active as f64;
                    for j in 0..n {
                        h[j] = al[0] * xs[j] + al[1] * ys[j] + al[2] * zs[j] - bl - kf * rs[j];
                    }
                } else {
                    h.fill(0.0);
                }
                top.fill(top0);
                for p in &s.undecided {
                    for j in 0..n {
                        let dh = p[0] * xs[j] + p[1] * ys[j] + p[2] * zs[j] - p[3] - rs[j];
                        h[j] += if dh > 0.0 { dh } else { 0.0 };
                        top[j] = if dh > top[j] { dh } else { top[j] };
                    }
                }
                let mut sum = 0.0f64;
                let mut clear = o.min_clearance;
                match skip {
                    None => {
                        // eight partial sums and minima (fixed order): no add waits on the last
                        let mut acc = [0.0f64; 8];
                        let mut low = [f64::INFINITY; 8];
                        let full = n / 8 * 8;
                        for (hc, tc) in h[..full].chunks_exact(8).zip(top[..full].chunks_exact(8)) {
                            let hc: &[f64; 8] = hc.try_into().unwrap_or(&[0.0; 8]);
                            let tc: &[f64; 8] = tc.try_into().unwrap_or(&[0.0; 8]);
                            for l in 0..8 {
                                acc[l] += 1.0 / (2.0 * hc[l] + delta);
                                let c = if tc[l] > 0.0 { tc[l] } else { 0.0 };
                                low[l] = if c < low[l] { c } else { low[l] };
                            }
                        }
                        for j in full..n {
                            acc[j - full] += 1.0 / (2.0 * h[j] + delta);
                            let c = if top[j] > 0.0 { top[j] } else { 0.0 };
                            low[j - full] = if c < low[j - full] { c } else { low[j - full] };
                        }
                        sum = ((acc[0] + acc[1]) + (acc[2] + acc[3]))
                            + ((acc[4] + acc[5]) + (acc[6] + acc[7]));
                        for v in low {
                            clear = if v < clear { v } else { clear };
                        }
                        let hits = h.iter().filter(|v| **v <= 0.0).count() as u32;
                        if hits > 0 {
                            o.colliding += hits;
                            let j = h.iter().position(|v| *v <= 0.0).unwrap_or(0);
                            let jj = (fr.first + j) as u32;
                            if (jj, i as u32) < first {
                                first = (jj, i as u32);
                            }
                        }
                    }
                    Some(sk) => {
                        for j in 0..n {
                            let jj = fr.first + j;
                            if sk[jj] {
                                continue; // an allowed contact: no cost, no collision
                            }
                            sum += 1.0 / (2.0 * h[j] + delta);
                            let c = if top[j] > 0.0 { top[j] } else { 0.0 };
                            clear = if c < clear { c } else { clear };
                            if h[j] <= 0.0 {
                                o.colliding += 1;
                                if (jj as u32, i as u32) < first {
                                    first = (jj as u32, i as u32);
                                }
                            }
                        }
                    }
                }
                o.cost += sum;
                o.min_clearance = clear;
            }
        }
        if first.0 != u32::MAX {
            o.first = first.0 * n_obs + first.1;
        }
    }
}

/// One frame (pose rows `rm`, translation `t`) against an object of several pieces
/// (`first .. first + pieces`, clearance scale `scale`), by brute force: each sphere's
/// `h` against every piece it does not skip, the smallest taken (`+inf`: it skips all,
/// no term); one term `1 / (2 h + delta)` per sphere, a collision where `h = 0` (the
/// first at the sphere's lowest-numbered piece with `h = 0`), clearance `h * scale`.
#[inline(always)]
fn nearest_piece(
    (rm, t, fr): (&[[f64; 3]; 3], &[f64; 3], &WideFrame),
    obstacles: &WidePlanes,
    (first_piece, pieces, scale): (usize, usize, f64),
    delta: f64,
    s: &mut Scratch,
    o: &mut StepCost,
    first: &mut (u32, u32),
) {
    let n = fr.x.len();
    let (xs, ys, zs, rs) = (&fr.x[..n], &fr.y[..n], &fr.z[..n], &fr.r[..n]);
    // per sphere: the smallest h so far and the first piece with h = 0
    let (hmin, hit) = (&mut s.h[..n], &mut s.top[..n]);
    hmin.fill(f64::INFINITY);
    hit.fill(f64::INFINITY);
    for i in first_piece..first_piece + pieces {
        s.undecided.clear();
        for p in &obstacles.planes[i] {
            let nl = rt(rm, [p[0], p[1], p[2]]);
            let ol = p[3] - (p[0] * t[0] + p[1] * t[1] + p[2] * t[2]);
            s.undecided.push([nl[0], nl[1], nl[2], ol]);
        }
        let skip = obstacles.skip.get(i).and_then(|v| v.as_deref());
        for j in 0..n {
            if skip.is_some_and(|sk| sk[fr.first + j]) {
                continue;
            }
            let mut h = 0.0f64;
            for p in &s.undecided {
                let dh = p[0] * xs[j] + p[1] * ys[j] + p[2] * zs[j] - p[3] - rs[j];
                h += if dh > 0.0 { dh } else { 0.0 };
            }
            if h <= 0.0 && hit[j] == f64::INFINITY {
                hit[j] = i as f64;
            }
            hmin[j] = hmin[j].min(h);
        }
    }
    for j in 0..n {
        let h = hmin[j];
        if h == f64::INFINITY {
            continue; // every piece skips this sphere
        }
        o.cost += 1.0 / (2.0 * h + delta);
        o.min_clearance = o.min_clearance.min(h * scale);
        if h <= 0.0 {
            o.colliding += 1;
            let key = ((fr.first + j) as u32, hit[j] as u32);
            if key < *first {
                *first = key;
            }
        }
    }
}

/// The cost of every step of one row (`row` = its `steps x frames` poses), into `out`,
/// one [`StepCost`] per step: what the shader writes per (row, step). Within a step
/// the terms are summed frame by frame, obstacle by obstacle, sphere by sphere, in f64.
pub fn sample_cost_row(
    row: &[PackedPose],
    table: &[WideFrame],
    obstacles: &WidePlanes,
    delta: f64,
    s: &mut Scratch,
    out: &mut Vec<StepCost>,
) {
    // compiled for the best instruction set this CPU has: the same f64 code, the
    // same bits
    crate::math::isa::on_isa!(crate::math::Isa::best(), kernel(
        row: &[PackedPose],
        table: &[WideFrame],
        obstacles: &WidePlanes,
        delta: f64,
        s: &mut Scratch,
        out: &mut Vec<StepCost>,
    ) -> ())
}

//! The f32 SIMD twin of `shaders/sample_cost.wgsl` (and of the f64 reference,
//! `cost/cpu/sample_cost.rs`): the cost of every step of one row.
//!
//! Lanes run across steps: one vector holds `W` consecutive steps of a row (16 on
//! AVX-512), so each lane accumulates its own step and nothing is reduced across lanes.
//! Per (frame, obstacle) every plane is decided per lane by the frame's bounding sphere
//! exactly as in the reference: planes the bound lies wholly outside add one linear
//! function of each sphere, planes it lies inside add nothing, the rest are evaluated
//! per sphere. Sphere centres are kept relative to the bound's centre and the plane
//! offsets are taken at the bound's centre, so every f32 term is a difference of
//! numbers of the link's size, not of the scene's. Each sphere's term `1 / (d + delta)`
//! is a reciprocal estimate plus one Newton step; a (frame, obstacle) block's terms
//! (at most a frame's spheres) are summed in f32 and the blocks in f64.

use super::lanes::Lanes;
use crate::batch::PackedPose;
use crate::cost::cpu::StepCost;

/// One frame's spheres relative to its bound's centre, f32.
#[derive(Debug, Clone, Default)]
pub struct LaneFrame {
    /// Index of the frame's first sphere among all body points.
    pub first: u32,
    /// The bound's centre (frame coordinates, m).
    pub centre: [f32; 3],
    /// The bound's radius plus [`crate::cost::cpu::MARGIN`] (m).
    pub reach: f32,
    /// Per sphere: centre minus the bound's centre, and radius (m).
    pub spheres: Vec<[f32; 4]>,
}

/// The obstacles as the kernel reads them.
#[derive(Debug, Clone, Default)]
pub struct LaneObstacles {
    /// Per obstacle, its planes `[nx, ny, nz, o]` (world frame).
    pub planes: Vec<Vec<[f32; 4]>>,
    /// Per obstacle, one flag per body point (`true`: skipped); `None`: none skipped.
    pub skip: Vec<Option<Vec<bool>>>,
    /// Per obstacle, per frame: the spheres not skipped, and the first of them
    /// (body point index, as f32; exact below 2^24).
    pub live: Vec<Vec<(u32, f32)>>,
}

/// Per-thread scratch: the undecided planes of one block, `4 * W` f32 each.
#[derive(Debug, Default, Clone)]
pub struct LaneScratch {
    undecided: Vec<f32>,
}

const EMPTY: StepCost = StepCost {
    cost: 0.0,
    colliding: 0,
    min_clearance: f64::INFINITY,
    first: u32::MAX,
};

/// Stands for "no plane" in the undecided list: its excess is never positive and
/// never the largest.
const FAR_BELOW: f32 = -1e30;

#[inline(always)]
pub(super) fn kernel<V: Lanes>(
    row: &[PackedPose],
    frames: &[LaneFrame],
    obstacles: &LaneObstacles,
    delta: f32,
    s: &mut LaneScratch,
    out: &mut Vec<StepCost>,
) {
    let w = V::W;
    let n_frames = frames.len();
    let steps = row.len().checked_div(n_frames).unwrap_or(0);
    out.clear();
    out.resize(steps, EMPTY);
    if obstacles.planes.is_empty() || steps == 0 {
        return;
    }
    let n_obs = obstacles.planes.len() as u32;
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    let inf = V::splat(f32::INFINITY);
    let dv = V::splat(delta);
    let mut tmp = [0.0f32; 16];
    for g0 in (0..steps).step_by(w) {
        let valid = w.min(steps - g0);
        let mut cost = [0.0f64; 16];
        let mut colliding = [0u32; 16];
        let mut first = [u32::MAX; 16];
        let mut clear = inf;
        for (f, fr) in frames.iter().enumerate() {
            if fr.spheres.is_empty() {
                continue;
            }
            // this frame's pose at each lane's step (lanes past the row's end repeat
            // its last step; their results are dropped)
            let mut m = [[0.0f32; 16]; 12];
            for l in 0..w {
                let p = &row[(g0 + l.min(valid - 1)) * n_frames + f].rows;
                for a in 0..3 {
                    for b in 0..4 {
                        m[a * 4 + b][l] = p[a][b];
                    }
                }
            }
            let r: [V; 12] = std::array::from_fn(|i| V::load(&m[i]));
            let c = fr.centre.map(V::splat);
            // the bound's centre in the world
            let cw: [V; 3] = std::array::from_fn(|a| {
                r[a * 4].mul_add(
                    c[0],
                    r[a * 4 + 1].mul_add(c[1], r[a * 4 + 2].mul_add(c[2], r[a * 4 + 3])),
                )
            });
            let reach = V::splat(fr.reach);
            for (i, planes) in obstacles.planes.iter().enumerate() {
                let (live, first_live) = obstacles.live[i][f];
                if live == 0 {
                    continue;
                }
                let skip = obstacles.skip[i].as_deref();
                // per lane: the sum of the planes the bound lies outside (normal, excess
                // at the centre, count) and the largest such excess at the bound
                let (mut ax, mut ay, mut az) = (zero, zero, zero);
                let (mut e0, mut k) = (zero, zero);
                let mut top0 = V::splat(f32::NEG_INFINITY);
                s.undecided.clear();
                for p in planes {
                    let (nx, ny, nz) = (V::splat(p[0]), V::splat(p[1]), V::splat(p[2]));
                    let sh =
                        nx.mul_add(cw[0], ny.mul_add(cw[1], nz.mul_add(cw[2], V::splat(-p[3]))));
                    let act = sh.ge(reach);
                    ax = ax.add(V::select(act, nx, zero));
                    ay = ay.add(V::select(act, ny, zero));
                    az = az.add(V::select(act, nz, zero));
                    e0 = e0.add(V::select(act, sh, zero));
                    k = k.add(V::select(act, one, zero));
                    top0 = top0.max(V::select(act, sh.sub(reach), top0));
                    let und = sh.inside(reach);
                    if V::any(und) {
                        // the plane in the frame: R^T n, excess at the centre
                        let nl: [V; 3] = std::array::from_fn(|b| {
                            r[b].mul_add(nx, r[4 + b].mul_add(ny, r[8 + b].mul(nz)))
                        });
                        for v in [nl[0], nl[1], nl[2]] {
                            V::select(und, v, zero).store(&mut tmp);
                            s.undecided.extend_from_slice(&tmp[..w]);
                        }
                        V::select(und, sh, V::splat(FAR_BELOW)).store(&mut tmp);
                        s.undecided.extend_from_slice(&tmp[..w]);
                    }
                }
                // the summed normal in the frame
                let al: [V; 3] = std::array::from_fn(|b| {
                    r[b].mul_add(ax, r[4 + b].mul_add(ay, r[8 + b].mul(az)))
                });
                let mut sum = zero;
                let mut hits = zero;
                let mut first_j = inf;
                if s.undecided.is_empty() {
                    // every plane decided: 2 h + delta = 2 al . u + 2 e0 + delta - 2 k r,
                    // never below delta (h >= 0: f32 rounding must not make it negative)
                    let two = V::splat(2.0);
                    let (bx, by, bz) = (al[0].mul(two), al[1].mul(two), al[2].mul(two));
                    let bk = k.mul(V::splat(-2.0));
                    let b0 = e0.mul_add(two, dv);
                    let mut acc = [zero; 2];
                    for (j, u) in fr.spheres.iter().enumerate() {
                        if skip.is_some_and(|sk| sk[fr.first as usize + j]) {
                            continue;
                        }
                        let den = bx.mul_add(
                            V::splat(u[0]),
                            by.mul_add(
                                V::splat(u[1]),
                                bz.mul_add(V::splat(u[2]), bk.mul_add(V::splat(u[3]), b0)),
                            ),
                        );
                        acc[j & 1] = acc[j & 1].add(den.max(dv).recip());
                    }
                    sum = acc[0].add(acc[1]);
                    // lanes inside every plane: every live sphere collides
                    let inside = k.le(zero);
                    if V::any(inside) {
                        hits = V::select(inside, V::splat(live as f32), zero);
                        first_j = V::select(inside, V::splat(first_live), inf);
                    }
                    clear = clear.min(top0.max(zero));
                } else {
                    let und = &s.undecided[..];
                    let n_und = und.len() / (4 * w);
                    for (j, u) in fr.spheres.iter().enumerate() {
                        if skip.is_some_and(|sk| sk[fr.first as usize + j]) {
                            continue;
                        }
                        let (ux, uy, uz, ur) = (
                            V::splat(u[0]),
                            V::splat(u[1]),
                            V::splat(u[2]),
                            V::splat(u[3]),
                        );
                        let mut h = al[0]
                            .mul_add(ux, al[1].mul_add(uy, al[2].mul_add(uz, e0.sub(k.mul(ur)))));
                        let mut top = top0;
                        for q in 0..n_und {
                            let b = q * 4 * w;
                            let nx = V::load(&und[b..]);
                            let ny = V::load(&und[b + w..]);
                            let nz = V::load(&und[b + 2 * w..]);
                            let sh = V::load(&und[b + 3 * w..]);
                            let dh = nx.mul_add(ux, ny.mul_add(uy, nz.mul_add(uz, sh.sub(ur))));
                            h = h.add(dh.max(zero));
                            top = top.max(dh);
                        }
                        let hit = h.le(zero);
                        hits = hits.add(V::select(hit, one, zero));
                        first_j = first_j.min(V::select(
                            hit,
                            V::splat((fr.first as usize + j) as f32),
                            inf,
                        ));
                        sum = sum.add(h.max(zero).mul_add(V::splat(2.0), dv).recip());
                        clear = clear.min(top.max(zero));
                    }
                }
                sum.store(&mut tmp);
                for l in 0..w {
                    cost[l] += tmp[l] as f64;
                }
                if V::any(hits.ge(one)) {
                    let mut fj = [0.0f32; 16];
                    first_j.store(&mut fj);
                    hits.store(&mut tmp);
                    for l in 0..w {
                        if tmp[l] >= 1.0 {
                            colliding[l] += tmp[l] as u32;
                            first[l] = first[l].min(fj[l] as u32 * n_obs + i as u32);
                        }
                    }
                }
            }
        }
        clear.store(&mut tmp);
        for l in 0..valid {
            out[g0 + l] = StepCost {
                cost: cost[l],
                colliding: colliding[l],
                min_clearance: tmp[l] as f64,
                first: first[l],
            };
        }
    }
}

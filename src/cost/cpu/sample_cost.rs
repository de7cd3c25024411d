//! The f32 SIMD twin of `shaders/sample_cost.wgsl` (and of the f64 reference,
//! `cost/cpu/sample_cost.rs`): the cost of every step of one row.
//!
//! Lanes run across steps: one vector holds `W` consecutive steps of a row (16 on
//! AVX-512), so each lane accumulates its own step and nothing is reduced across lanes.
//! Per (frame, obstacle) every plane is decided per lane by the frame's bounding sphere
//! exactly as in the reference: planes the bound lies wholly outside add one linear
//! function of each sphere, planes it lies inside add nothing, the rest are evaluated
//! per sphere. A frame's spheres are split into clusters of at most
//! [`CLUSTER_SPHERES`], each with its own bound, which decides again the planes its
//! frame's bound left undecided, so most spheres take the fused form (one linear
//! function, a reciprocal). Sphere centres are kept relative to their cluster's centre
//! and plane offsets are taken there, so every f32 term is a difference of numbers of
//! a link's size, not of the scene's. Two spheres' terms share one reciprocal
//! (`1/a + 1/b = (a + b) / (a b)`: an estimate plus one Newton step), on every path
//! alike, so a lane's cost never depends on the path its neighbours needed; one
//! (frame, obstacle) block's terms are summed in f32, the blocks in f64.
//!
//! Frames of at most [`crate::batch::DIRECT_SPHERES`] spheres skip the bounds: all such
//! frames' spheres together form one block per obstacle, each sphere's world centre
//! against the obstacle's planes, a box's opposite faces taken as one slab
//! ([`DirectPlanes`]). A batch scored again and again keeps those centres in lane-group
//! order and the kernel asks for the next groups' lines while it works on this one's
//! ([`PREFETCH_GROUPS`]); a score from the poses reads each lane's pose by one load
//! and a transpose ([`Lanes::gather12`]) and asks for a later group's poses a few
//! lines at a time ([`PosesAhead`]). Per lane the totals are kept in f64 without
//! branches ([`LaneTotals`]) and each step goes straight into its row's reduction
//! ([`RowReduce`]), in step order, as the reference reduces a row.
//!
//! What it computes is the reference's, term for term: a plane a cluster's bound
//! decides adds to each sphere exactly what it adds in the reference (its excess when
//! outside, nothing when inside). The clearance is the reference's too (each sphere's
//! largest excess over the planes its frame's bound leaves undecided, or that bound's
//! excess), computed per sphere only where it can lower a lane's running minimum.

use super::vector::Lanes;
use crate::batch::PackedPose;
use crate::cost::reference::{RowReduce, StepCost};

/// Most spheres in one cluster.
pub const CLUSTER_SPHERES: usize = 24;

/// Spheres of one frame that share a bound.
#[derive(Debug, Clone, Default)]
pub struct LaneCluster {
    /// The cluster bound's centre relative to its frame's bound centre (m).
    pub centre: [f32; 3],
    /// The cluster bound's radius plus [`crate::cost::reference::MARGIN`] (m).
    pub reach: f32,
    /// Per sphere: centre minus the cluster's centre, and radius (m).
    pub spheres: Vec<[f32; 4]>,
    /// Per sphere, its body point index.
    pub index: Vec<u32>,
}

/// One frame's spheres in clusters, f32.
#[derive(Debug, Clone, Default)]
pub struct LaneFrame {
    /// The bound's centre (frame coordinates, m).
    pub centre: [f32; 3],
    /// The bound's radius plus [`crate::cost::reference::MARGIN`] (m).
    pub reach: f32,
    /// Index of this frame's first cluster among all clusters.
    pub first_cluster: usize,
    pub clusters: Vec<LaneCluster>,
    /// A frame of at most [`crate::batch::DIRECT_SPHERES`] spheres: each sphere (centre
    /// in the frame, radius; body index), tested against every plane with no bound
    /// decisions, from its world centre in the backend's [`kept_values`]. Empty for
    /// larger frames.
    pub direct: Vec<([f32; 4], u32)>,
    /// Index of this frame's first direct sphere among all frames' direct spheres.
    pub direct_first: usize,
}

/// All frames' direct spheres (see [`LaneFrame::direct`]).
pub fn direct_spheres(frames: &[LaneFrame]) -> usize {
    frames.iter().map(|f| f.direct.len()).sum()
}

/// Frames whose poses the kernel reads to place their clusters (spheres, but more than
/// a direct frame has): kept in lane-group order with the direct centres.
pub fn kept_frames(frames: &[LaneFrame]) -> usize {
    frames.iter().filter(|f| reads_pose(f)).count()
}

/// Does the kernel read this frame's pose for its clusters?
#[inline(always)]
fn reads_pose(f: &LaneFrame) -> bool {
    !f.clusters.is_empty() && f.direct.is_empty()
}

/// Floats of one lane group of `w` lanes in what a batch scored again and again keeps
/// ([`kept_values`]): each direct sphere's world centre (`x`, `y`, `z`), then each
/// [`kept_frames`] frame's pose (12 rows), `w` lanes each.
pub fn kept_group_floats(frames: &[LaneFrame], w: usize) -> usize {
    (direct_spheres(frames) * 3 + kept_frames(frames) * 12) * w
}

/// The obstacles as the kernel reads them.
#[derive(Debug, Clone, Default)]
pub struct LaneObstacles {
    /// Per obstacle, its planes `[nx, ny, nz, o]` (world frame).
    pub planes: Vec<Vec<[f32; 4]>>,
    /// Per obstacle, one flag per body point (`true`: skipped); `None`: none skipped.
    pub skip: Vec<Option<Vec<bool>>>,
    /// Per obstacle, per cluster (all frames'): the spheres not skipped, the smallest
    /// body index among them (f32; exact below 2^24), and whether any is skipped.
    pub live: Vec<Vec<(u32, f32, bool)>>,
    /// Per obstacle, per frame: spheres not skipped.
    pub frame_live: Vec<Vec<u32>>,
    /// Per obstacle, its planes as the direct frames take them.
    pub direct: Vec<DirectPlanes>,
    /// Per direct sphere (all frames', in order), its body index (f32; exact below
    /// 2^24).
    pub direct_index: Vec<f32>,
}

/// One obstacle's planes as the direct frames' spheres take them: opposite planes
/// paired into slabs (`n . x <= o1` and `-n . x <= o2` with `o1 + o2 >= 0`, as a box's
/// faces are), the rest one by one. A slab's two excesses over a sphere of radius `r`
/// are `s - w - r` and `-s - w - r` with `s = n . c - m`, `m = (o1 - o2) / 2`, `w =
/// (o1 + o2) / 2 >= 0`: at most one is positive, so the slab adds `max(|s| - w - r, 0)`
/// to the sphere's excess and `|s| - w - r` is the larger of its two plane excesses,
/// exactly (one dot product for two planes).
#[derive(Debug, Clone, Default)]
pub struct DirectPlanes {
    /// Per slab `[nx, ny, nz, -m]` (world frame, m).
    pub slabs: Vec<[f32; 4]>,
    /// The unpaired planes' normals `[nx, ny, nz, 0]`.
    pub singles: Vec<[f32; 4]>,
    /// Per direct sphere: per slab `w + r` (never below 0), then per single plane
    /// `-(o + r)`, each rounded once from f64 (m).
    pub off: Vec<f32>,
    /// Per direct sphere, skipped for this obstacle; `None`: none is.
    pub skip: Option<Vec<bool>>,
    /// Direct spheres not skipped.
    pub live: usize,
}

impl DirectPlanes {
    /// `planes` (`[nx, ny, nz, o]`, `n . x <= o` inside) for direct spheres of radii
    /// `radii` and skip flags `skip` (`None`: none skipped).
    pub fn new(planes: &[[f32; 4]], radii: &[f32], skip: Option<Vec<bool>>) -> Self {
        let (pairs, lone) = crate::batch::opposite_pairs(planes);
        // (slab: normal, o1, o2) or (single: normal, o)
        let slabs: Vec<([f32; 3], f64, f64)> = pairs
            .iter()
            .map(|&(a, b)| {
                let p = &planes[a];
                ([p[0], p[1], p[2]], p[3] as f64, planes[b][3] as f64)
            })
            .collect();
        let singles: Vec<([f32; 3], f64)> = lone
            .iter()
            .map(|&a| {
                let p = &planes[a];
                ([p[0], p[1], p[2]], p[3] as f64)
            })
            .collect();
        let off = radii
            .iter()
            .flat_map(|&r| {
                let r = r as f64;
                let slab = slabs
                    .iter()
                    .map(move |&(_, o1, o2)| ((o1 + o2) / 2.0 + r) as f32);
                let single = singles.iter().map(move |&(_, o)| -(o + r) as f32);
                slab.chain(single).collect::<Vec<_>>()
            })
            .collect();
        let live = match &skip {
            Some(sk) => sk.iter().filter(|&&x| !x).count(),
            None => radii.len(),
        };
        Self {
            slabs: slabs
                .iter()
                .map(|&(n, o1, o2)| [n[0], n[1], n[2], (-(o1 - o2) / 2.0) as f32])
                .collect(),
            singles: singles
                .iter()
                .map(|&(n, _)| [n[0], n[1], n[2], 0.0])
                .collect(),
            off,
            skip,
            live,
        }
    }
}

/// Planes of one block, per lane: normal in the frame, excess at a bound's centre;
/// lanes without the plane hold a zero normal and [`FAR_BELOW`]. Each list is as long
/// as the largest obstacle's plane list, allocated once per row: the hot loops make
/// no calls (a call would spill every vector register).
struct PlaneLists<V> {
    /// Left undecided by the frame's bound.
    frame: Vec<[V; 4]>,
    /// Left undecided by a cluster's bound.
    cluster: Vec<[V; 4]>,
    /// Undecided by the frame's bound, wholly outside by the cluster's.
    outside: Vec<[V; 4]>,
}

const EMPTY: StepCost = StepCost {
    cost: 0.0,
    colliding: 0,
    min_clearance: f64::INFINITY,
    first: u32::MAX,
};

/// Stands for "no plane" in a plane list: its excess is never positive and never the
/// largest.
const FAR_BELOW: f32 = -1e30;

/// Lane groups of `rows` rows of `steps` steps: every row's full groups of `w`
/// consecutive steps, then the rows' leftover steps packed together, so a group's
/// lanes may come from different rows. Each group: its lanes' (row, step) and how
/// many are real (the rest repeat the last real one).
pub(super) fn lane_groups(rows: usize, steps: usize, w: usize) -> Vec<LaneGroup> {
    let mut groups = Vec::with_capacity(rows * steps.div_ceil(w));
    let full = steps / w * w;
    for r in 0..rows {
        for g0 in (0..full).step_by(w) {
            groups.push((
                std::array::from_fn(|l| (r as u32, (g0 + l.min(w - 1)) as u32)),
                w,
            ));
        }
    }
    let tails: Vec<(u32, u32)> = (0..rows)
        .flat_map(|r| (full..steps).map(move |k| (r as u32, k as u32)))
        .collect();
    for c in tails.chunks(w) {
        groups.push((std::array::from_fn(|l| c[l.min(c.len() - 1)]), c.len()));
    }
    groups
}

/// One lane group: its lanes' (row, step) and how many are real.
pub type LaneGroup = ([(u32, u32); 16], usize);

/// Lane groups of a task of `rows` rows (see [`lane_groups`]).
pub fn lane_group_count(rows: usize, steps: usize, w: usize) -> usize {
    rows * (steps / w) + (rows * (steps % w)).div_ceil(w)
}

/// A direct frame's sphere centres in the world, `c = R p + t` per lane (f32 with
/// FMA), from the frame's pose rows `r`, stored as [`kept_values`] lays them out: for
/// its `k`-th sphere, `x`, `y`, `z` at `out[(first + k) * 3 * W..]`, `W` lanes each
/// (`first`: the frame's first direct sphere). The one formula of [`kept_values`] and
/// of a score without them, so both give the same bits; stored straight from
/// registers (returning the centres as an array cost a 2.3 KB fill and copy per frame
/// and lane group: 9 % of a one-shot score's time).
#[inline(always)]
fn store_frame_centres<V: Lanes>(
    r: &[V; 12],
    direct: &[([f32; 4], u32)],
    first: usize,
    out: &mut [f32],
) {
    let w = V::W;
    for (k, (p, _)) in direct.iter().enumerate() {
        let (px, py, pz) = (V::splat(p[0]), V::splat(p[1]), V::splat(p[2]));
        let at = (first + k) * 3 * w;
        for a in 0..3 {
            let v = r[a * 4].mul_add(
                px,
                r[a * 4 + 1].mul_add(py, r[a * 4 + 2].mul_add(pz, r[a * 4 + 3])),
            );
            v.store(&mut out[at + a * w..]);
        }
    }
}

/// What a batch scored again and again keeps, for the lane groups of `n_rows`
/// consecutive rows (`rows`: their poses, each `steps x frames`), in `out`: per lane
/// group ([`kept_group_floats`] floats), per direct sphere (all frames' in order) its
/// world centre `x`, `y`, `z` (`c = R p + t`, f32 with FMA), then per
/// [`kept_frames`] frame its pose's 12 rows, `W` lanes each. Lanes past a group's real
/// ones repeat its last. Written once before the first re-score, so the kernel reads
/// each direct sphere's centre as three contiguous vectors and each clustered frame's
/// pose as twelve, instead of gathering poses at every score (a gather of lanes 384 B
/// apart costs far more than a load: on the 2-core dev VM, the clustered hand's
/// gathers were a third of a live frame's kernel).
#[inline(always)]
pub(super) fn kept_values<V: Lanes>(
    rows: &[PackedPose],
    n_rows: usize,
    steps: usize,
    frames: &[LaneFrame],
    out: &mut [f32],
) {
    let w = V::W;
    let stride = kept_group_floats(frames, w);
    let n_frames = frames.len();
    if stride == 0 || steps == 0 {
        return;
    }
    let poses_at = direct_spheres(frames) * 3 * w;
    let floats: &[f32] = bytemuck::cast_slice(rows);
    for (g, (lanes, valid)) in lane_groups(n_rows, steps, w).into_iter().enumerate() {
        let idx: [i32; 16] = std::array::from_fn(|l| {
            let (r, k) = lanes[l.min(valid - 1)];
            ((r as usize * steps + k as usize) * n_frames * 12) as i32
        });
        let group = &mut out[g * stride..(g + 1) * stride];
        let mut kept = 0;
        for (f, fr) in frames.iter().enumerate() {
            let kept_pose = reads_pose(fr);
            if fr.direct.is_empty() && !kept_pose {
                continue;
            }
            // SAFETY: as in `kernel`: every lane's pose lies inside the rows
            let r = unsafe { V::gather12(&floats[f * 12..], &idx) };
            if kept_pose {
                for (i, ri) in r.iter().enumerate() {
                    ri.store(&mut group[poses_at + (kept * 12 + i) * w..]);
                }
                kept += 1;
                continue;
            }
            store_frame_centres(&r, &fr.direct, fr.direct_first, group);
        }
    }
}

/// The cost of every step of `outs.len()` consecutive rows (`rows`: their poses, each
/// `steps x frames`; `centres`: their [`kept_values`], or empty: then the direct
/// frames' centres are computed from their poses, by the same formula), each step's
/// [`StepCost`] pushed into its row's [`RowReduce`] in `outs`, in step order; `groups`:
/// their [`lane_groups`] at `V::W` lanes.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub(super) fn kernel<V: Lanes>(
    rows: &[PackedPose],
    centres: &[f32],
    steps: usize,
    groups: &[LaneGroup],
    frames: &[LaneFrame],
    obstacles: &LaneObstacles,
    delta: f32,
    outs: &mut [RowReduce],
) {
    // one instance each, so the kept path carries nothing of the other
    if centres.is_empty() {
        kernel_with::<V, false>(rows, centres, steps, groups, frames, obstacles, delta, outs)
    } else {
        kernel_with::<V, true>(rows, centres, steps, groups, frames, obstacles, delta, outs)
    }
}

/// [`kernel`] with the direct centres kept (`KEPT`) or computed from the poses.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn kernel_with<V: Lanes, const KEPT: bool>(
    rows: &[PackedPose],
    centres: &[f32],
    steps: usize,
    groups: &[LaneGroup],
    frames: &[LaneFrame],
    obstacles: &LaneObstacles,
    delta: f32,
    outs: &mut [RowReduce],
) {
    let w = V::W;
    let widest = obstacles.planes.iter().map(Vec::len).max().unwrap_or(0);
    let blank = [V::splat(0.0); 4];
    let mut s = PlaneLists::<V> {
        frame: vec![blank; widest],
        cluster: vec![blank; widest],
        outside: vec![blank; widest],
    };
    let n_frames = frames.len();
    let n_rows = outs.len();
    if obstacles.planes.is_empty() || steps == 0 || n_frames == 0 {
        for out in outs.iter_mut() {
            for k in 0..steps {
                out.push(k as u32, &EMPTY);
            }
        }
        return;
    }
    debug_assert_eq!(rows.len(), n_rows * steps * n_frames);
    let n_obs = obstacles.planes.len() as u32;
    let zero = V::splat(0.0);
    let inf = V::splat(f32::INFINITY);
    let dv = V::splat(delta);
    let mut tmp = [0.0f32; 16];
    let floats: &[f32] = bytemuck::cast_slice(rows);
    let nd = direct_spheres(frames);
    let direct_floats = nd * 3 * w;
    let stride = kept_group_floats(frames, w);
    // kept values are asked for groups ahead of their use (see `fetch_ahead`)
    let group = if KEPT { stride } else { 0 };
    // the direct frames' centres in this group, computed from their poses (when none
    // are kept), laid out as kept ones
    let mut here = if KEPT {
        Vec::new()
    } else {
        vec![0.0f32; direct_floats]
    };
    debug_assert_eq!(groups.len(), lane_group_count(n_rows, steps, w));
    for (g, &(lanes, valid)) in groups.iter().enumerate() {
        let idx: [i32; 16] = std::array::from_fn(|l| {
            let (r, k) = lanes[l.min(valid - 1)];
            ((r as usize * steps + k as usize) * n_frames * 12) as i32
        });
        // the poses of a group ahead, asked for a few lines at a time as this one goes
        let mut ahead = match groups.get(g + PREFETCH_GROUPS) {
            Some(&(lanes, n)) if !KEPT => PosesAhead::new(floats, &lanes[..n], steps, n_frames),
            _ => PosesAhead::NONE,
        };
        let mut totals = LaneTotals::EMPTY;
        let mut clear = inf;
        if nd > 0 {
            // every direct sphere's world centre (kept, or from its frame's pose) against
            // every obstacle, all frames' spheres in one pass
            let cen: &[f32] = if KEPT {
                &centres[g * stride..g * stride + direct_floats]
            } else {
                for (f, fr) in frames.iter().enumerate() {
                    if fr.direct.is_empty() {
                        continue;
                    }
                    // SAFETY: as for the frames below
                    let r = unsafe { V::gather12(&floats[f * 12..], &idx) };
                    store_frame_centres(&r, &fr.direct, fr.direct_first, &mut here);
                }
                &here
            };
            // the smallest of the spheres' largest excesses
            let mut top = inf;
            for (i, d) in obstacles.direct.iter().enumerate() {
                if d.live == 0 {
                    continue;
                }
                let index = &obstacles.direct_index;
                let (sum, hits, first_j) = match (d.slabs.len(), d.singles.len(), &d.skip) {
                    // a box, nothing skipped: the planes in registers, the loops unrolled
                    (3, 0, None) => direct_fixed::<V, 3>(cen, group, d, index, dv, &mut top),
                    _ => direct(cen, group, d, index, dv, &mut top),
                };
                totals.record((sum, hits, first_j, i as u32), n_obs);
                if !KEPT {
                    ahead.issue(AHEAD_LINES);
                }
            }
            clear = clear.min(top.max(zero));
        }
        let mut kept = 0;
        for (f, fr) in frames.iter().enumerate() {
            if !reads_pose(fr) {
                continue;
            }
            // this frame's pose at each lane's (row, step) (lanes past the real ones
            // repeat the last; their results are dropped): kept, or gathered
            // plain loops, not `from_fn`/`map` closures: a closure does not inherit the
            // kernel's target features and is not always inlined (measured slower)
            let mut r = [zero; 12];
            if KEPT {
                let at = g * stride + direct_floats + kept * 12 * w;
                let kept_pose = &centres[at..at + 12 * w];
                for (i, ri) in r.iter_mut().enumerate() {
                    let v = &kept_pose[i * w..];
                    fetch_line_ahead(v.as_ptr(), group);
                    *ri = V::load(v);
                }
                kept += 1;
            } else {
                // SAFETY: lane l reads floats (r * steps + k) * n_frames * 12 + f * 12
                // + i, i < 12, with r < n_rows, k < steps and f < n_frames: inside the
                // rows' n_rows * steps * n_frames * 12 floats
                r = unsafe { V::gather12(&floats[f * 12..], &idx) };
            }
            let c = [
                V::splat(fr.centre[0]),
                V::splat(fr.centre[1]),
                V::splat(fr.centre[2]),
            ];
            // the bound's centre in the world
            let mut cw = [zero; 3];
            for (a, w) in cw.iter_mut().enumerate() {
                *w = r[a * 4].mul_add(
                    c[0],
                    r[a * 4 + 1].mul_add(c[1], r[a * 4 + 2].mul_add(c[2], r[a * 4 + 3])),
                );
            }
            for (i, planes) in obstacles.planes.iter().enumerate() {
                if obstacles.frame_live[i][f] == 0 {
                    continue;
                }
                let skip = obstacles.skip[i].as_deref();
                let (sum, hits, first_j) = frame_against(
                    &mut s,
                    (&r, &cw),
                    fr,
                    (planes, &obstacles.live[i], skip),
                    dv,
                    &mut clear,
                );
                totals.record((sum, hits, first_j, i as u32), n_obs);
                if !KEPT {
                    ahead.issue(AHEAD_LINES);
                }
            }
        }
        if !KEPT {
            ahead.issue(usize::MAX);
        }
        clear.store(&mut tmp);
        let (r0, k0) = lanes[0];
        if valid == w && lanes[w - 1] == (r0, k0 + w as u32 - 1) {
            // a full group: one row's consecutive steps
            let t = &totals;
            outs[r0 as usize].push_run(
                k0,
                &t.cost[..w],
                &t.colliding[..w],
                &tmp[..w],
                &t.first[..w],
            );
        } else {
            for l in 0..valid {
                let (r, k) = lanes[l];
                outs[r as usize].push(k, &totals.step(l, tmp[l]));
            }
        }
    }
}

/// One frame against one obstacle, per lane: the planes its bound decides, then each
/// live cluster ([`cluster_against`]); `(sum, hits, first)` over its spheres. `r`: the
/// frame's pose per lane (row-major 3x4), `cw`: its bound's world centre.
#[inline(always)]
fn frame_against<V: Lanes>(
    s: &mut PlaneLists<V>,
    (r, cw): (&[V; 12], &[V; 3]),
    fr: &LaneFrame,
    (planes, live, skip): (&[[f32; 4]], &[(u32, f32, bool)], Option<&[bool]>),
    dv: V,
    clear: &mut V,
) -> (V, V, V) {
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    let inf = V::splat(f32::INFINITY);
    let far = V::splat(FAR_BELOW);
    let reach = V::splat(fr.reach);
    // per lane: the planes the frame's bound lies wholly outside summed
    // (normal, excess at the centre, count), the largest such excess at the
    // bound; the planes it straddles listed
    let (mut ax, mut ay, mut az) = (zero, zero, zero);
    let (mut e0, mut k) = (zero, zero);
    let mut top0 = V::splat(f32::NEG_INFINITY);
    let mut n_frame = 0;
    for p in planes {
        let (nx, ny, nz) = (V::splat(p[0]), V::splat(p[1]), V::splat(p[2]));
        let sh = nx.mul_add(cw[0], ny.mul_add(cw[1], nz.mul_add(cw[2], V::splat(-p[3]))));
        let act = sh.ge(reach);
        ax = ax.add_where(act, nx);
        ay = ay.add_where(act, ny);
        az = az.add_where(act, nz);
        e0 = e0.add_where(act, sh);
        k = k.add_where(act, one);
        top0 = top0.max_where(act, sh.sub(reach));
        let und = sh.inside(reach);
        if V::any(und) {
            let nl = local(r, nx, ny, nz);
            s.frame[n_frame] = [
                V::select(und, nl[0], zero),
                V::select(und, nl[1], zero),
                V::select(und, nl[2], zero),
                V::select(und, sh, far),
            ];
            n_frame += 1;
        }
    }
    let al = local(r, ax, ay, az);

    let floor0 = top0.max(zero);
    let lin = FrameLinear {
        al,
        e0,
        k,
        top0,
        floor0,
        n_frame,
    };
    let mut sum = zero;
    let mut hits = zero;
    let mut first_j = inf;
    for (ci, cl) in fr.clusters.iter().enumerate() {
        let cl_live = live[fr.first_cluster + ci];
        if cl_live.0 == 0 {
            continue;
        }
        let (t, h, f) = cluster_against(s, &lin, cl, cl_live, skip, dv, clear);
        sum = sum.add(t);
        hits = hits.add(h);
        first_j = first_j.min(f);
    }
    (sum, hits, first_j)
}

/// A frame's linear part against one obstacle, per lane: the planes its bound lies
/// wholly outside summed (normal in the frame, excess at the bound's centre, count),
/// the largest such excess at the bound and its floor; `n_frame` planes it straddles
/// listed in [`PlaneLists::frame`].
#[derive(Clone, Copy)]
struct FrameLinear<V> {
    al: [V; 3],
    e0: V,
    k: V,
    top0: V,
    floor0: V,
    n_frame: usize,
}

/// One cluster of a frame against one obstacle, per lane: its spheres' summed terms,
/// collisions and first colliding body index (`(sum, hits, first)`), lowering `clear`
/// where a sphere's clearance can. `live`: the cluster's (live spheres, first live
/// index, any skipped); `skip`: the obstacle's skip flags per body index.
#[inline(always)]
fn cluster_against<V: Lanes>(
    s: &mut PlaneLists<V>,
    lin0: &FrameLinear<V>,
    cl: &LaneCluster,
    live: (u32, f32, bool),
    skip: Option<&[bool]>,
    dv: V,
    clear: &mut V,
) -> (V, V, V) {
    let FrameLinear {
        al,
        e0,
        k,
        top0,
        floor0,
        n_frame,
    } = *lin0;
    let zero = V::splat(0.0);
    let one = V::splat(1.0);
    let two = V::splat(2.0);
    let inf = V::splat(f32::INFINITY);
    let far = V::splat(FAR_BELOW);
    let mut hits = zero;
    let mut first_j = inf;
    let (live, first_live, any_skip) = live;
    let cc = [
        V::splat(cl.centre[0]),
        V::splat(cl.centre[1]),
        V::splat(cl.centre[2]),
    ];
    // the linear part at the cluster's centre
    let (mut bx, mut by, mut bz) = (al[0], al[1], al[2]);
    let mut e = al[0].mul_add(cc[0], al[1].mul_add(cc[1], al[2].mul_add(cc[2], e0)));
    let mut kc = k;
    // a lower bound on each sphere's clearance term
    let mut floor = floor0;
    let (mut n_und, mut n_out) = (0, 0);
    // the floor only rises: where it already cannot lower any lane's
    // minimum, neither the floor nor the outside list is kept
    let track = V::any(V::lt(floor0, *clear));
    if n_frame > 0 {
        let rc = V::splat(cl.reach);
        for &[nx, ny, nz, sh] in &s.frame[..n_frame] {
            let shc = nx.mul_add(cc[0], ny.mul_add(cc[1], nz.mul_add(cc[2], sh)));
            // no branches: each list's next slot is written always and
            // kept when some lane needs it (a mispredicted branch per
            // plane would cost more than the writes)
            let act = shc.ge(rc);
            bx = bx.add_where(act, nx);
            by = by.add_where(act, ny);
            bz = bz.add_where(act, nz);
            e = e.add_where(act, shc);
            kc = kc.add_where(act, one);
            if track {
                floor = floor.max_where(act, shc.sub(rc));
                s.outside[n_out] = [
                    V::select(act, nx, zero),
                    V::select(act, ny, zero),
                    V::select(act, nz, zero),
                    V::select(act, shc, far),
                ];
                n_out += V::any(act) as usize;
            }
            let und = shc.inside(rc);
            s.cluster[n_und] = [
                V::select(und, nx, zero),
                V::select(und, ny, zero),
                V::select(und, nz, zero),
                V::select(und, shc, far),
            ];
            n_und += V::any(und) as usize;
        }
    }

    // per-sphere clearance only where it can lower a lane's minimum
    let need_clear = track && V::any(V::lt(floor, *clear));
    if !need_clear {
        n_out = 0;
    }
    // no lane can hit unless some lane has no plane wholly outside
    let can_hit = V::any(kc.le(zero));
    let live_j = |j: usize| !(any_skip && skip.is_some_and(|sk| sk[cl.index[j] as usize]));
    let lin = [bx, by, bz, kc.mul(V::splat(-1.0)), e];
    // the cluster's skip flags, where any of its spheres is skipped
    let cl_skip = any_skip.then_some(skip).flatten();
    let spheres = (&cl.spheres[..], cl_skip, &cl.index[..]);
    if n_und == 0 && n_out == 0 {
        // 2 h + delta = 2 (b . u + e - k r) + delta, never below delta
        let sum = straddled::<V, 0, false>(lin, [], spheres, dv).0;
        // exact: every plane the frame's bound left open is inside this
        // cluster's (or the minimum cannot drop here)
        *clear = clear.min(floor);
        if !can_hit {
            return (sum, zero, inf);
        }
        // lanes inside every plane: every live sphere collides
        let inside = kc.le(zero);
        return (
            sum,
            V::select(inside, V::splat(live as f32), zero),
            V::select(inside, V::splat(first_live), inf),
        );
    }
    if !need_clear && n_und <= 4 {
        // the common straddle: up to four planes and no clearance to
        // track; each sphere in one pass, in registers
        let (c, delta) = (&s.cluster, dv);
        let (t, h, f) = match (n_und, can_hit) {
            (1, false) => straddled::<V, 1, false>(lin, [c[0]], spheres, delta),
            (2, false) => straddled::<V, 2, false>(lin, [c[0], c[1]], spheres, delta),
            (3, false) => straddled::<V, 3, false>(lin, [c[0], c[1], c[2]], spheres, delta),
            (_, false) => straddled::<V, 4, false>(lin, [c[0], c[1], c[2], c[3]], spheres, delta),
            (1, true) => straddled::<V, 1, true>(lin, [c[0]], spheres, delta),
            (2, true) => straddled::<V, 2, true>(lin, [c[0], c[1]], spheres, delta),
            (3, true) => straddled::<V, 3, true>(lin, [c[0], c[1], c[2]], spheres, delta),
            (_, true) => straddled::<V, 4, true>(lin, [c[0], c[1], c[2], c[3]], spheres, delta),
        };
        return (t, h, f);
    }
    // sphere by sphere, each one's sum and largest excess in
    // registers through the planes (the planes' order per sphere is
    // the reference's), its term summed as `straddled` sums them
    // (pairs sharing a reciprocal), so a lane's cost never depends
    // on which path its neighbours needed
    let nk = kc.mul(V::splat(-1.0));
    let (und, out) = (&s.cluster[..n_und], &s.outside[..n_out]);
    let mut terms = PairedSum::new();
    for (j, u) in cl.spheres.iter().enumerate() {
        let mut h = bx.mul_add(
            V::splat(u[0]),
            by.mul_add(
                V::splat(u[1]),
                bz.mul_add(V::splat(u[2]), nk.mul_add(V::splat(u[3]), e)),
            ),
        );
        let mut t = top0;
        if need_clear {
            for p in und {
                let dh = excess(p, u);
                h = h.add(dh.max(zero));
                t = t.max(dh);
            }
            for p in out {
                t = t.max(excess(p, u));
            }
        } else {
            for p in und {
                h = h.add(excess(p, u).max(zero));
            }
        }
        if !live_j(j) {
            continue;
        }
        if can_hit {
            let hit = h.le(zero);
            hits = hits.add_where(hit, one);
            first_j = first_j.min(V::select(hit, V::splat(cl.index[j] as f32), inf));
        }
        if need_clear {
            *clear = clear.min(t.max(zero));
        }
        let term = h.max(zero).mul_add(two, dv);
        if cl_skip.is_some() {
            terms.alone(term);
        } else {
            terms.pair(term);
        }
    }
    (terms.finish(), hits, first_j)
}

/// A lane group's totals per lane, in f64 (exact for counts and keys below 2^53):
/// cost, colliding spheres, first collision (`body index * obstacles + obstacle`; +inf
/// if none).
struct LaneTotals {
    cost: [f64; 16],
    colliding: [f64; 16],
    first: [f64; 16],
}

impl LaneTotals {
    const EMPTY: Self = Self {
        cost: [0.0; 16],
        colliding: [0.0; 16],
        first: [f64::INFINITY; 16],
    };

    /// One (frame, obstacle) block's results: `sum` its terms, `hits` its colliding
    /// spheres and `first_j` the smallest colliding body index per lane (+inf if none),
    /// `i` the obstacle (of `n_obs`). No branches: which lanes collide is data.
    #[inline(always)]
    fn record<V: Lanes>(&mut self, (sum, hits, first_j, i): (V, V, V, u32), n_obs: u32) {
        sum.accumulate(&mut self.cost);
        hits.accumulate(&mut self.colliding);
        first_j.min_key(n_obs as f64, i as f64, &mut self.first);
    }

    /// Lane `l`'s step result, its clearance `clear`.
    #[inline(always)]
    fn step(&self, l: usize, clear: f32) -> StepCost {
        let f = self.first[l];
        StepCost {
            cost: self.cost[l],
            colliding: self.colliding[l] as u32,
            min_clearance: clear as f64,
            first: if f.is_finite() { f as u32 } else { u32::MAX },
        }
    }
}

/// Kept direct centres are read this many lane groups ahead of their use.
const PREFETCH_GROUPS: usize = 2;
/// ... and into L2 this many ahead, so the lines L1 waits for come from L2, not memory
/// (on the 2-core dev VM, `bench cost` at 20 points: about 14.5 -> 13 ms a frame).
const PREFETCH_L2_GROUPS: usize = 16;

/// One obstacle's terms over every direct sphere (see [`LaneFrame::direct`] and
/// [`DirectPlanes`]): `cen` the spheres' centres in this lane group (as
/// [`kept_values`] lays them out: `x`, `y`, `z`, `W` lanes each, per sphere; `group`
/// the floats of one lane group, 0: nothing asked for ahead), `index` their body
/// indices. Each sphere's `h` sums its slabs' then its single planes' excesses, its
/// clearance term is the largest excess (slabs' clamped at 0, see [`slab_excess`];
/// it lowers `top`); live spheres' terms are summed in pairs ([`add_pair`]). Returns the summed terms, the colliding spheres and the smallest
/// colliding body index per lane (+inf if none).
#[inline(always)]
fn direct<V: Lanes>(
    cen: &[f32],
    group: usize,
    d: &DirectPlanes,
    index: &[f32],
    dv: V,
    top: &mut V,
) -> (V, V, V) {
    let zero = V::splat(0.0);
    let np = d.slabs.len() + d.singles.len();
    let mut sums = DirectSums::new();
    for (k, &j) in index.iter().enumerate() {
        if d.skip.as_ref().is_some_and(|sk| sk[k]) {
            continue;
        }
        let (cx, cy, cz) = centre(cen, group, k);
        let off = &d.off[k * np..(k + 1) * np];
        let (mut h, mut t) = (zero, V::splat(f32::NEG_INFINITY));
        for (p, a) in d.slabs.iter().zip(off) {
            let p = [
                V::splat(p[0]),
                V::splat(p[1]),
                V::splat(p[2]),
                V::splat(p[3]),
            ];
            let e = slab_excess(p, cx, cy, cz, *a);
            h = h.add(e);
            t = t.max(e);
        }
        for (p, o) in d.singles.iter().zip(&off[d.slabs.len()..]) {
            let e = V::splat(p[0]).mul_add(
                cx,
                V::splat(p[1]).mul_add(cy, V::splat(p[2]).mul_add(cz, V::splat(*o))),
            );
            h = h.add(e.max(zero));
            t = t.max(e);
        }
        sums.sphere(h, t, j, dv, top);
    }
    sums.finish()
}

/// Terms `2 h + delta` summed as reciprocals, two at a time sharing one ([`add_pair`]),
/// in the order they come.
struct PairedSum<V> {
    acc: V,
    /// The term waiting for its pair.
    pending: Option<V>,
}

impl<V: Lanes> PairedSum<V> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            acc: V::splat(0.0),
            pending: None,
        }
    }

    /// The next term, paired with the one before it if that one waits.
    #[inline(always)]
    fn pair(&mut self, term: V) {
        self.pending = match self.pending {
            None => Some(term),
            Some(a) => {
                self.acc = add_pair(self.acc, a, term);
                None
            }
        };
    }

    /// A term summed on its own (no pair), where none waits.
    #[inline(always)]
    fn alone(&mut self, term: V) {
        debug_assert!(self.pending.is_none());
        self.acc = self.acc.add(term.recip());
    }

    /// The sum, a term still waiting taken on its own.
    #[inline(always)]
    fn finish(self) -> V {
        match self.pending {
            Some(a) => self.acc.add(a.recip()),
            None => self.acc,
        }
    }
}

/// A direct block's running sums: the live spheres' terms in pairs sharing a
/// reciprocal ([`PairedSum`]), the colliding spheres and the smallest colliding body
/// index per lane (+inf if none).
struct DirectSums<V> {
    terms: PairedSum<V>,
    hits: V,
    first: V,
}

impl<V: Lanes> DirectSums<V> {
    #[inline(always)]
    fn new() -> Self {
        Self {
            terms: PairedSum::new(),
            hits: V::splat(0.0),
            first: V::splat(f32::INFINITY),
        }
    }

    /// One live sphere: `h` the sum of its excesses (never below 0: a sum of terms
    /// `max(e, 0)`), `t` its largest excess (slabs' clamped at 0, see [`slab_excess`];
    /// lowers `top`), `j` its body index.
    #[inline(always)]
    fn sphere(&mut self, h: V, t: V, j: f32, dv: V, top: &mut V) {
        let hit = h.le(V::splat(0.0));
        self.hits = self.hits.add_where(hit, V::splat(1.0));
        self.first = self.first.min_where(hit, V::splat(j));
        *top = top.min(t);
        self.terms.pair(h.mul_add(V::splat(2.0), dv));
    }

    /// The summed terms, the colliding spheres, the smallest colliding body index.
    #[inline(always)]
    fn finish(self) -> (V, V, V) {
        (self.terms.finish(), self.hits, self.first)
    }
}

/// [`direct`] for an obstacle of `S` slabs, no single planes and no sphere skipped (a
/// box): the slabs held in registers and the loops unrolled; the same operations in
/// the same order, so the same bits.
#[inline(always)]
fn direct_fixed<V: Lanes, const S: usize>(
    cen: &[f32],
    group: usize,
    d: &DirectPlanes,
    index: &[f32],
    dv: V,
    top: &mut V,
) -> (V, V, V) {
    let zero = V::splat(0.0);
    let mut slabs = [[zero; 4]; S];
    for (v, p) in slabs.iter_mut().zip(&d.slabs) {
        *v = [
            V::splat(p[0]),
            V::splat(p[1]),
            V::splat(p[2]),
            V::splat(p[3]),
        ];
    }
    let w = V::W;
    let (offs, _) = d.off.as_chunks::<S>();
    let n = index.len();
    let (cen, offs) = (&cen[..n * 3 * w], &offs[..n]);
    let mut sums = DirectSums::new();
    for ((c, off), &j) in cen.chunks_exact(3 * w).zip(offs).zip(index) {
        fetch_ahead(c, group, w);
        let (cx, cy, cz) = (V::load(c), V::load(&c[w..]), V::load(&c[2 * w..]));
        let mut e = [zero; S];
        for s in 0..S {
            e[s] = slab_excess(slabs[s], cx, cy, cz, off[s]);
        }
        // as `direct` sums them: 0 + e is e and max(-inf, e) is e
        let (mut h, mut t) = (e[0], e[0]);
        for v in &e[1..] {
            h = h.add(*v);
            t = t.max(*v);
        }
        sums.sphere(h, t, j, dv, top);
    }
    sums.finish()
}

/// Direct sphere `k`'s centre in this lane group (`x`, `y`, `z`), the same sphere's
/// lines in later groups asked for ([`fetch_ahead`]; `group`: floats a lane group, 0: none).
#[inline(always)]
fn centre<V: Lanes>(cen: &[f32], group: usize, k: usize) -> (V, V, V) {
    let w = V::W;
    let c = &cen[k * 3 * w..(k + 1) * 3 * w];
    fetch_ahead(c, group, w);
    (V::load(c), V::load(&c[w..]), V::load(&c[2 * w..]))
}

/// Ask for the lines of one kept sphere centre (`c`: its `x`, `y`, `z`, `w` lanes
/// each) [`PREFETCH_GROUPS`] lane groups of `group` floats on into L1 and
/// [`PREFETCH_L2_GROUPS`] on into L2; nothing when `group` is 0.
#[inline(always)]
fn fetch_ahead(c: &[f32], group: usize, w: usize) {
    for a in 0..3 {
        fetch_line_ahead(c.as_ptr().wrapping_add(a * w), group);
    }
}

/// Lines of a later lane group's poses asked for into L1, [`AHEAD_LINES`] at a time
/// as the current group is scored (per obstacle), the rest at its end. A score from
/// the poses reads them lane by lane ([`Lanes::gather12`]), and a read that misses
/// waits on memory for its lines: on the 2-core dev VM, before this, the first gather
/// of each group was a sixth of a one-shot score's time. Asking for a group's 96 lines
/// at once stalls as long, once the core's few outstanding misses are taken, so they
/// are spread out.
struct PosesAhead {
    /// Spans of consecutive steps' poses: the address of the first line, one past the last.
    spans: [(usize, usize); 16],
    n: usize,
    /// The span being asked for, and its next line.
    at: usize,
    line: usize,
}

/// Lines a [`PosesAhead`] asks for per obstacle scored.
const AHEAD_LINES: usize = 12;

impl PosesAhead {
    const NONE: Self = Self {
        spans: [(0, 0); 16],
        n: 0,
        at: 0,
        line: 0,
    };

    /// The poses of the steps `lanes` (each `(row, step)`, every frame's pose).
    #[inline(always)]
    fn new(floats: &[f32], lanes: &[(u32, u32)], steps: usize, n_frames: usize) -> Self {
        let record = n_frames * 12;
        let at = |(r, k): (u32, u32)| (r as usize * steps + k as usize) * record;
        let base = floats.as_ptr() as usize;
        let mut me = Self::NONE;
        let mut i = 0;
        while i < lanes.len() {
            // the run of lanes whose records follow one another
            let start = at(lanes[i]);
            let mut end = start + record;
            i += 1;
            while i < lanes.len() && at(lanes[i]) == end {
                end += record;
                i += 1;
            }
            me.spans[me.n] = ((base + start * 4) & !63, base + end * 4);
            me.n += 1;
        }
        me.line = me.spans[0].0;
        me
    }

    /// Ask for up to `lines` more lines.
    #[inline(always)]
    fn issue(&mut self, mut lines: usize) {
        while lines > 0 && self.at < self.n {
            let end = self.spans[self.at].1;
            while lines > 0 && self.line < end {
                super::vector::prefetch::<1>(self.line as *const f32);
                self.line += 64;
                lines -= 1;
            }
            if self.line >= end {
                self.at += 1;
                if self.at < self.n {
                    self.line = self.spans[self.at].0;
                }
            }
        }
    }
}

/// [`fetch_ahead`] for one vector's line (`p`: its first lane).
#[inline(always)]
fn fetch_line_ahead(p: *const f32, group: usize) {
    if group > 0 {
        super::vector::prefetch::<1>(p.wrapping_add(group * PREFETCH_GROUPS));
        super::vector::prefetch::<2>(p.wrapping_add(group * PREFETCH_L2_GROUPS));
    }
}

/// A slab's excess over a sphere at `(cx, cy, cz)`, 0 within: `max(|n . c - m| - (w +
/// r), 0)` (slab `[nx, ny, nz, -m]`, `a = w + r`; see [`DirectPlanes`]), by
/// [`Lanes::excess`] (two operations after the dot product on AVX-512). A sphere's
/// clearance term takes the largest of these clamped excesses where the reference
/// takes the largest excess: the same clearance, which is clamped at 0 in the end.
#[inline(always)]
fn slab_excess<V: Lanes>(p: [V; 4], cx: V, cy: V, cz: V, a: f32) -> V {
    p[0].mul_add(cx, p[1].mul_add(cy, p[2].mul_add(cz, p[3])))
        .excess(V::splat(a))
}

/// A cluster's spheres, its skip flags (where any is set) and its body indices.
type ClusterRecords<'a> = (&'a [[f32; 4]], Option<&'a [bool]>, &'a [u32]);

/// The summed terms of a cluster's live spheres with `K` straddled planes and no
/// clearance to track: `lin = [bx, by, bz, -k, e]` is the linear part (`k`: planes
/// wholly outside), `planes` the straddled ones `[nx, ny, nz, e]`, `(spheres, skip,
/// index)` the cluster's records, the skip flags (where any is set) and body indices.
/// Each sphere's `h` is worked as the reference does (plane by plane, so a sphere
/// inside every plane has `h = 0` exactly) and its term is `1 / (2 max(h, 0) + delta)`.
/// Live spheres are taken two at a time, `1/a + 1/b = (a + b) / (a b)`, one reciprocal
/// per pair (`a b` stays inside f32: `delta >= 1e-6`); the general path sums the same
/// way. With `HIT`, also per lane the spheres that collide (`h <= 0`) and the smallest
/// body index among them (+inf if none).
#[inline(always)]
fn straddled<V: Lanes, const K: usize, const HIT: bool>(
    lin: [V; 5],
    planes: [[V; 4]; K],
    (spheres, skip, index): ClusterRecords,
    dv: V,
) -> (V, V, V) {
    let (zero, one, two, inf) = (
        V::splat(0.0),
        V::splat(1.0),
        V::splat(2.0),
        V::splat(f32::INFINITY),
    );
    let (mut acc, mut hits, mut first) = (zero, zero, inf);
    // one sphere's 2 h + delta (no closure: a closure would not inherit the
    // kernel's target features and every lane operation would become a call)
    macro_rules! term {
        ($j:expr) => {{
            let j = $j;
            let h = sphere_h(&lin, &planes, &spheres[j]);
            if HIT {
                let hit = h.le(zero);
                hits = hits.add_where(hit, one);
                first = first.min(V::select(hit, V::splat(index[j] as f32), inf));
            }
            h.max(zero).mul_add(two, dv)
        }};
    }
    match skip {
        Some(sk) => {
            for j in 0..spheres.len() {
                if !sk[index[j] as usize] {
                    acc = acc.add(term!(j).recip());
                }
            }
        }
        None => {
            let pairs = spheres.len() / 2;
            for j in 0..pairs {
                let a = term!(2 * j);
                let b = term!(2 * j + 1);
                acc = add_pair(acc, a, b);
            }
            if spheres.len() % 2 == 1 {
                acc = acc.add(term!(spheres.len() - 1).recip());
            }
        }
    }
    (acc, hits, first)
}

/// `acc + 1/a + 1/b`, as `(a + b) / (a b)`: one reciprocal for two terms. Every path
/// sums pairs with this, so a lane's cost never depends on the path taken.
#[inline(always)]
fn add_pair<V: Lanes>(acc: V, a: V, b: V) -> V {
    a.add(b).mul_add(a.mul(b).recip(), acc)
}

/// `h = b . u - k r + e + sum_planes max(n . u + e_p - r, 0)` for one sphere `u`
/// (`lin = [bx, by, bz, -k, e]`), as the reference works it.
#[inline(always)]
fn sphere_h<V: Lanes, const K: usize>(lin: &[V; 5], planes: &[[V; 4]; K], u: &[f32; 4]) -> V {
    let (ux, uy, uz, ur) = (
        V::splat(u[0]),
        V::splat(u[1]),
        V::splat(u[2]),
        V::splat(u[3]),
    );
    let mut h = lin[0].mul_add(
        ux,
        lin[1].mul_add(uy, lin[2].mul_add(uz, lin[3].mul_add(ur, lin[4]))),
    );
    for p in planes {
        let dh = p[0].mul_add(ux, p[1].mul_add(uy, p[2].mul_add(uz, p[3].sub(ur))));
        h = h.add(dh.max(V::splat(0.0)));
    }
    h
}

/// `R^T v`: a world direction `(x, y, z)` in the frame whose pose rows are `r`.
#[inline(always)]
fn local<V: Lanes>(r: &[V; 12], x: V, y: V, z: V) -> [V; 3] {
    [
        r[0].mul_add(x, r[4].mul_add(y, r[8].mul(z))),
        r[1].mul_add(x, r[5].mul_add(y, r[9].mul(z))),
        r[2].mul_add(x, r[6].mul_add(y, r[10].mul(z))),
    ]
}

/// A plane's excess over one sphere: `n . u + e - r` (plane `[nx, ny, nz, e]`).
#[inline(always)]
fn excess<V: Lanes>(p: &[V; 4], u: &[f32; 4]) -> V {
    p[0].mul_add(
        V::splat(u[0]),
        p[1].mul_add(
            V::splat(u[1]),
            p[2].mul_add(V::splat(u[2]), p[3].sub(V::splat(u[3]))),
        ),
    )
}

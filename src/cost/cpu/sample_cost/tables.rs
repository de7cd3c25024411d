//! The kernel's tables: frames in clusters, obstacles per lane, lane groups and the
//! values a batch scored again and again keeps.

use crate::batch::PackedPose;
use crate::cost::cpu::vector::Lanes;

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
    /// Every direct sphere lies within this of the first one's centre (m, with
    /// [`crate::cost::reference::MARGIN`]): the bound of the nearest-piece cull.
    pub direct_reach: f32,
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
pub(crate) fn reads_pose(f: &LaneFrame) -> bool {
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
    /// The objects, `(first piece, pieces, clearance scale)` (see
    /// [`crate::batch::ObjectPieces`]).
    pub objects: Vec<(usize, usize, f32)>,
    /// Per obstacle: its planes' normals are those of its object's first piece, in the
    /// same order (a tiling, a cloud's boxes): pieces then compare plane by plane.
    pub same_normals: Vec<bool>,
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

/// Lane groups of `rows` rows of `steps` steps: every row's full groups of `w`
/// consecutive steps, then the rows' leftover steps packed together, so a group's
/// lanes may come from different rows. Each group: its lanes' (row, step) and how
/// many are real (the rest repeat the last real one).
pub(crate) fn lane_groups(rows: usize, steps: usize, w: usize) -> Vec<LaneGroup> {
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
pub(crate) fn store_frame_centres<V: Lanes>(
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
pub(crate) fn kept_values<V: Lanes>(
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

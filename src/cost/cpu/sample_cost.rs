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

mod ahead;
mod clusters;
mod direct;
mod pieces;
mod tables;

use self::ahead::{AHEAD_LINES, PosesAhead, fetch_line_ahead};
use self::clusters::{PlaneLists, frame_against};
use self::direct::{PREFETCH_GROUPS, direct, direct_fixed};
use self::pieces::{PieceScratch, direct_object, frame_object};
use super::vector::Lanes;
use crate::batch::PackedPose;
use crate::cost::reference::{RowReduce, StepCost};

pub use tables::*;

pub(crate) const EMPTY: StepCost = StepCost {
    cost: 0.0,
    colliding: 0,
    min_clearance: f64::INFINITY,
    first: u32::MAX,
};

/// What one kernel call scores: `rows` consecutive rows' poses (each `steps x frames`),
/// `centres` their [`kept_values`] (or empty: then the direct frames' centres are
/// computed from their poses, by the same formula), `groups` their [`lane_groups`] at
/// the kernel's lanes, the scene's `frames` and `obstacles`, and `delta`.
#[derive(Clone, Copy)]
pub struct KernelArgs<'a> {
    pub rows: &'a [PackedPose],
    pub centres: &'a [f32],
    pub steps: usize,
    pub groups: &'a [LaneGroup],
    pub frames: &'a [LaneFrame],
    pub obstacles: &'a LaneObstacles,
    pub delta: f32,
    /// Frames whose terms are known already (the same for every lane), and those
    /// terms: each lane starts from them and skips those frames. `None`: none.
    pub fixed: Option<&'a FixedTerms>,
}

/// Terms known before a score reaches them: `skip[f]` marks the clustered frames they
/// cover (`skip_direct`: the direct block too), `step` is what those frames add to
/// every step (their cost, colliding spheres, first collision key, clearance).
#[derive(Debug, Clone)]
pub struct FixedTerms {
    pub skip: Vec<bool>,
    pub skip_direct: bool,
    pub step: StepCost,
}

/// The cost of every step of `outs.len()` consecutive rows ([`KernelArgs`]), each
/// step's [`StepCost`] pushed into its row's [`RowReduce`] in `outs`, in step order.
#[inline(always)]
pub(crate) fn kernel<V: Lanes>(a: &KernelArgs<'_>, outs: &mut [RowReduce]) {
    // one instance each, so the kept path carries nothing of the other
    if a.centres.is_empty() {
        kernel_with::<V, false>(a, outs)
    } else {
        kernel_with::<V, true>(a, outs)
    }
}

/// [`kernel`] with the direct centres kept (`KEPT`) or computed from the poses.
#[inline(always)]
pub(crate) fn kernel_with<V: Lanes, const KEPT: bool>(a: &KernelArgs<'_>, outs: &mut [RowReduce]) {
    let KernelArgs {
        rows,
        centres,
        steps,
        groups,
        frames,
        obstacles,
        delta,
        fixed,
    } = *a;
    let skip = fixed.map(|x| &x.skip[..]);
    let w = V::W;
    let widest = obstacles.planes.iter().map(Vec::len).max().unwrap_or(0);
    let mut s = PlaneLists::<V>::new(widest);
    let mut ps = piece_scratch::<V>(obstacles, frames, widest);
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
        let (mut totals, mut clear) = match fixed {
            Some(x) => (
                LaneTotals::starting_at(&x.step),
                V::splat(x.step.min_clearance as f32),
            ),
            None => (LaneTotals::EMPTY, inf),
        };
        if nd > 0 && !fixed.is_some_and(|x| x.skip_direct) {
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
            for &(first, pieces, scale) in &obstacles.objects {
                if pieces > 1 {
                    for fr in frames.iter().filter(|f| !f.direct.is_empty()) {
                        let object = (first, pieces, scale);
                        let t = direct_object(&mut ps, cen, fr, obstacles, object, dv, &mut top);
                        totals.record_pieces(t, n_obs);
                    }
                    continue;
                }
                let i = first;
                let d = &obstacles.direct[i];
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
            let kept_at = kept;
            kept += 1;
            if skip.is_some_and(|s| s[f]) {
                continue;
            }
            // this frame's pose at each lane's (row, step) (lanes past the real ones
            // repeat the last; their results are dropped): kept, or gathered
            // plain loops, not `from_fn`/`map` closures: a closure does not inherit the
            // kernel's target features and is not always inlined (measured slower)
            let mut r = [zero; 12];
            if KEPT {
                let at = g * stride + direct_floats + kept_at * 12 * w;
                let kept_pose = &centres[at..at + 12 * w];
                for (i, ri) in r.iter_mut().enumerate() {
                    let v = &kept_pose[i * w..];
                    fetch_line_ahead(v.as_ptr(), group);
                    *ri = V::load(v);
                }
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
            for &(first, pieces, scale) in &obstacles.objects {
                if pieces > 1 {
                    if (first..first + pieces).all(|i| obstacles.frame_live[i][f] == 0) {
                        continue;
                    }
                    let object = (first, pieces, scale);
                    let t = frame_object(&mut ps, (&r, &cw), fr, obstacles, object, dv, &mut clear);
                    totals.record_pieces(t, n_obs);
                    continue;
                }
                let i = first;
                let planes = &obstacles.planes[i];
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
        push_group(outs, &lanes[..valid], w, &totals, &tmp);
    }
}

/// Scratch for the obstacles of several pieces: sized for the most pieces one has, the
/// widest plane list and the most spheres a frame scores (empty when every obstacle is
/// one piece).
fn piece_scratch<V: Lanes>(
    obstacles: &LaneObstacles,
    frames: &[LaneFrame],
    widest: usize,
) -> PieceScratch<V> {
    let most_pieces = obstacles.objects.iter().map(|o| o.1).max().unwrap_or(0);
    if most_pieces <= 1 {
        return PieceScratch::<V>::new(0, 0, 0);
    }
    let spheres = frames
        .iter()
        .map(|f| {
            let clustered: usize = f.clusters.iter().map(|c| c.spheres.len()).sum();
            clustered.max(f.direct.len())
        })
        .max()
        .unwrap_or(0);
    PieceScratch::<V>::new(most_pieces, widest, spheres)
}

/// A lane group's results to its rows: `lanes` the (row, step) of each real lane, `w`
/// the lane width, `clear` each lane's clearance.
#[inline(always)]
fn push_group(
    outs: &mut [RowReduce],
    lanes: &[(u32, u32)],
    w: usize,
    t: &LaneTotals,
    clear: &[f32; 16],
) {
    let (r0, k0) = lanes[0];
    if lanes.len() == w && lanes[w - 1] == (r0, k0 + w as u32 - 1) {
        // a full group: one row's consecutive steps
        outs[r0 as usize].push_run(
            k0,
            &t.cost[..w],
            &t.colliding[..w],
            &clear[..w],
            &t.first[..w],
        );
    } else {
        for (l, &(r, k)) in lanes.iter().enumerate() {
            outs[r as usize].push(k, &t.step(l, clear[l]));
        }
    }
}

/// A lane group's totals per lane, in f64 (exact for counts and keys below 2^53):
/// cost, colliding spheres, first collision (`body index * obstacles + obstacle`; +inf
/// if none).
pub(crate) struct LaneTotals {
    cost: [f64; 16],
    colliding: [f64; 16],
    first: [f64; 16],
}

impl LaneTotals {
    pub(crate) const EMPTY: Self = Self {
        cost: [0.0; 16],
        colliding: [0.0; 16],
        first: [f64::INFINITY; 16],
    };

    /// One (frame, obstacle) block's results: `sum` its terms, `hits` its colliding
    /// spheres and `first_j` the smallest colliding body index per lane (+inf if none),
    /// `i` the obstacle (of `n_obs`). No branches: which lanes collide is data.
    #[inline(always)]
    pub(crate) fn record<V: Lanes>(&mut self, (sum, hits, first_j, i): (V, V, V, u32), n_obs: u32) {
        sum.accumulate(&mut self.cost);
        hits.accumulate(&mut self.colliding);
        first_j.min_key(n_obs as f64, i as f64, &mut self.first);
    }

    /// One block of an object of pieces: `(sum, hits, first_j, piece)` as
    /// [`LaneTotals::record`] takes them, the first collision's obstacle per lane
    /// (`piece`, where `first_j` is finite).
    #[inline(always)]
    pub(crate) fn record_pieces<V: Lanes>(
        &mut self,
        (sum, hits, first_j, piece): (V, V, V, V),
        n_obs: u32,
    ) {
        sum.accumulate(&mut self.cost);
        hits.accumulate(&mut self.colliding);
        let (mut j, mut p) = ([0.0f32; 16], [0.0f32; 16]);
        first_j.store(&mut j);
        piece.store(&mut p);
        for l in 0..V::W {
            if j[l].is_finite() {
                let key = j[l] as f64 * n_obs as f64 + p[l] as f64;
                self.first[l] = self.first[l].min(key);
            }
        }
    }

    /// Every lane at `s`'s cost, colliding spheres and first collision key.
    #[inline(always)]
    pub(crate) fn starting_at(s: &StepCost) -> Self {
        let first = if s.first == u32::MAX {
            f64::INFINITY
        } else {
            s.first as f64
        };
        Self {
            cost: [s.cost; 16],
            colliding: [s.colliding as f64; 16],
            first: [first; 16],
        }
    }

    /// Lane `l`'s step result, its clearance `clear`.
    #[inline(always)]
    pub(crate) fn step(&self, l: usize, clear: f32) -> StepCost {
        let f = self.first[l];
        StepCost {
            cost: self.cost[l],
            colliding: self.colliding[l] as u32,
            min_clearance: clear as f64,
            first: if f.is_finite() { f as u32 } else { u32::MAX },
        }
    }
}

//! The fast CPU backend: the same cost in f32 SIMD lanes (AVX-512 where the CPU has
//! it, else portable code the compiler vectorises for AVX2 or NEON), rayon over rows.
//!
//! It agrees with the f64 reference ([`crate::cost::reference`]) per row to 1e-5 relative
//! in cost and 1e-6 m in clearance, and on collisions except where a sphere lies
//! within about 1e-6 m of an obstacle (the f32 tie rule: such rows have a clearance
//! below [`crate::verdict::NEAR`], so the narrow phase decides them in f64 anyway).

mod fixed_frames;
mod moves;
pub mod peak;
mod sample_cost;
mod vector;

use std::sync::Arc;

use rayon::prelude::*;

pub use moves::{MoveBound, max_step_displacement};
pub use sample_cost::{
    CLUSTER_SPHERES, DirectPlanes, LaneCluster, LaneFrame, LaneObstacles, direct_spheres,
    kept_frames, kept_group_floats, lane_group_count,
};
pub(crate) use vector::prefetch;

use super::reference::{MARGIN, RowReduce, check_batch, check_obstacles};
use super::{CostBackend, CostParams, RowCost, StageTiming};
use crate::batch::{
    Batch, PackedObstacles, PackedPoint, PackedPose, SphereTable, round_up_radius, sphere_bound,
};
use crate::error::{Error, Result};

pub use crate::math::isa::Isa;

/// Split `(record, body index)` pairs into clusters of at most [`CLUSTER_SPHERES`]:
/// halves at the median along the centres' longest extent, recursively.
fn split(mut s: Vec<([f32; 4], u32)>, out: &mut Vec<Vec<([f32; 4], u32)>>) {
    if s.len() <= sample_cost::CLUSTER_SPHERES {
        out.push(s);
        return;
    }
    let ext = |a: usize| {
        let (lo, hi) = s
            .iter()
            .fold((f32::INFINITY, f32::NEG_INFINITY), |(l, h), p| {
                (l.min(p.0[a]), h.max(p.0[a]))
            });
        hi - lo
    };
    let axis = (0..3).fold(0, |b, a| if ext(a) > ext(b) { a } else { b });
    s.sort_by(|p, q| p.0[axis].total_cmp(&q.0[axis]).then(p.1.cmp(&q.1)));
    let rest = s.split_off(s.len() / 2);
    split(s, out);
    split(rest, out);
}

/// The sphere table in clusters, centres relative to each cluster's bound, f32.
pub fn lane_frames(t: &SphereTable) -> Vec<LaneFrame> {
    let (mut next_cluster, mut next_direct) = (0, 0);
    t.frames
        .iter()
        .map(|f| {
            let fc = [f.bound[0], f.bound[1], f.bound[2]];
            let js = f.first..f.first + f.count;
            // relative to the frame's centre
            let rel: Vec<([f32; 4], u32)> = js
                .map(|j| {
                    let p = &t.spheres[j as usize];
                    let d = [p.x, p.y, p.z]
                        .iter()
                        .zip(fc)
                        .map(|(v, c)| (*v as f64 - c as f64) as f32)
                        .collect::<Vec<_>>();
                    ([d[0], d[1], d[2], p.r], j)
                })
                .collect();
            let direct = if f.count <= crate::batch::DIRECT_SPHERES {
                (f.first..f.first + f.count)
                    .map(|j| {
                        let p = &t.spheres[j as usize];
                        ([p.x, p.y, p.z, p.r], j)
                    })
                    .collect()
            } else {
                Vec::new()
            };
            let mut groups = Vec::new();
            if !rel.is_empty() {
                split(rel, &mut groups);
            }
            let clusters: Vec<LaneCluster> = groups
                .into_iter()
                .map(|g| {
                    let recs: Vec<PackedPoint> = g
                        .iter()
                        .map(|(p, _)| PackedPoint {
                            x: p[0],
                            y: p[1],
                            z: p[2],
                            r: p[3],
                        })
                        .collect();
                    let b = sphere_bound(&recs);
                    let cc = [b[0], b[1], b[2]];
                    let spheres: Vec<[f32; 4]> = recs
                        .iter()
                        .map(|p| {
                            let u = [p.x, p.y, p.z]
                                .iter()
                                .zip(cc)
                                .map(|(v, c)| (*v as f64 - c as f64) as f32)
                                .collect::<Vec<_>>();
                            [u[0], u[1], u[2], p.r]
                        })
                        .collect();
                    // the radius about the cluster's centre, measured on the stored values
                    let r = spheres
                        .iter()
                        .map(|u| (u[0] as f64).hypot(u[1] as f64).hypot(u[2] as f64) + u[3] as f64)
                        .fold(0.0f64, f64::max);
                    LaneCluster {
                        centre: cc,
                        reach: (round_up_radius(r) as f64 + MARGIN) as f32,
                        spheres,
                        index: g.iter().map(|x| x.1).collect(),
                    }
                })
                .collect();
            // the direct spheres within this of the first one's centre (m)
            let direct_reach = direct.first().map_or(0.0, |(p0, _)| {
                let r = direct
                    .iter()
                    .map(|(p, _)| {
                        let d = (p[0] as f64 - p0[0] as f64)
                            .hypot(p[1] as f64 - p0[1] as f64)
                            .hypot(p[2] as f64 - p0[2] as f64);
                        d + p[3] as f64
                    })
                    .fold(0.0f64, f64::max);
                (round_up_radius(r) as f64 + MARGIN) as f32
            });
            let frame = LaneFrame {
                direct_reach,
                centre: fc,
                reach: (f.bound[3] as f64 + MARGIN) as f32,
                first_cluster: next_cluster,
                clusters,
                direct_first: next_direct,
                direct,
            };
            next_cluster += frame.clusters.len();
            next_direct += frame.direct.len();
            frame
        })
        .collect()
}

/// The packed obstacles as the kernel reads them, for `frames` of `points` spheres.
pub fn lane_obstacles(o: &PackedObstacles, frames: &[LaneFrame], points: usize) -> LaneObstacles {
    let skip = o.skip_flags(points);
    let skipped = |sk: &Option<Vec<bool>>, j: u32| sk.as_ref().is_some_and(|s| s[j as usize]);
    let live: Vec<Vec<(u32, f32, bool)>> = skip
        .iter()
        .map(|sk| {
            frames
                .iter()
                .flat_map(|f| &f.clusters)
                .map(|c| {
                    let seen: Vec<u32> = c
                        .index
                        .iter()
                        .copied()
                        .filter(|&j| !skipped(sk, j))
                        .collect();
                    let lowest = seen.iter().copied().min().unwrap_or(0);
                    (seen.len() as u32, lowest as f32, seen.len() < c.index.len())
                })
                .collect()
        })
        .collect();
    let frame_live = live
        .iter()
        .map(|per_cluster| {
            frames
                .iter()
                .map(|f| {
                    per_cluster[f.first_cluster..f.first_cluster + f.clusters.len()]
                        .iter()
                        .map(|x| x.0)
                        .sum()
                })
                .collect()
        })
        .collect();
    let direct: Vec<&([f32; 4], u32)> = frames.iter().flat_map(|f| &f.direct).collect();
    let radii: Vec<f32> = direct.iter().map(|(p, _)| p[3]).collect();
    let planes: Vec<Vec<[f32; 4]>> = (0..o.len())
        .map(|i| {
            o.plane_list(i)
                .iter()
                .map(|p| [p.nx, p.ny, p.nz, p.o])
                .collect()
        })
        .collect();
    LaneObstacles {
        direct: planes
            .iter()
            .zip(&skip)
            .map(|(planes, sk)| {
                let flags = sk
                    .as_ref()
                    .map(|sk| direct.iter().map(|(_, j)| sk[*j as usize]).collect());
                DirectPlanes::new(planes, &radii, flags)
            })
            .collect(),
        direct_index: direct.iter().map(|(_, j)| *j as f32).collect(),
        objects: o
            .objects
            .iter()
            .map(|b| (b.first as usize, b.count as usize, b.clear_scale))
            .collect(),
        same_normals: o
            .objects
            .iter()
            .flat_map(|b| {
                let normals = |i: u32| -> Vec<[u32; 3]> {
                    o.plane_list(i as usize)
                        .iter()
                        .map(|p| [p.nx.to_bits(), p.ny.to_bits(), p.nz.to_bits()])
                        .collect()
                };
                let lead = normals(b.first);
                (b.first..b.first + b.count).map(move |i| normals(i) == lead)
            })
            .collect(),
        planes,
        skip,
        live,
        frame_live,
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f,avx512dq")]
fn kernel_avx512(a: &sample_cost::KernelArgs<'_>, outs: &mut [RowReduce]) {
    sample_cost::kernel::<vector::Avx512>(a, outs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2(a: &sample_cost::KernelArgs<'_>, outs: &mut [RowReduce]) {
    sample_cost::kernel::<vector::Avx2>(a, outs)
}

/// The cost of every step of `outs.len()` consecutive rows, each step pushed into its
/// row's [`RowReduce`], on `isa` (which the caller checked is [`Isa::available`];
/// portable code where it is not). In `a`: the rows' poses (at most `i32::MAX` floats
/// in all), their [`kept_values_rows`] on the same `isa` (or empty: computed from the
/// poses), their lane groups at [`lane_width`] lanes as [`task_lane_groups`] gives them.
pub fn sample_cost_rows(isa: Isa, a: &sample_cost::KernelArgs<'_>, outs: &mut [RowReduce]) {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512
            && std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512dq")
        {
            // SAFETY: the CPU supports AVX-512F and DQ (checked just above).
            return unsafe { kernel_avx512(a, outs) };
        }
        if isa == Isa::Avx2
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { kernel_avx2(a, outs) };
        }
    }
    let _ = isa;
    sample_cost::kernel::<vector::Portable>(a, outs)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn kept_avx512(
    rows: &[crate::batch::PackedPose],
    n_rows: usize,
    steps: usize,
    frames: &[LaneFrame],
    out: &mut [f32],
) {
    sample_cost::kept_values::<vector::Avx512>(rows, n_rows, steps, frames, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kept_avx2(
    rows: &[crate::batch::PackedPose],
    n_rows: usize,
    steps: usize,
    frames: &[LaneFrame],
    out: &mut [f32],
) {
    sample_cost::kept_values::<vector::Avx2>(rows, n_rows, steps, frames, out)
}

/// The lanes `isa` runs (16 for AVX-512, else 8).
fn lane_width(isa: Isa) -> usize {
    match isa {
        Isa::Avx512 => 16,
        Isa::Avx2 | Isa::Portable => 8,
    }
}

/// What a batch scored again and again keeps for the lane groups of `n_rows`
/// consecutive rows (`rows`: their poses): the direct frames' sphere centres in the
/// world and the clustered frames' poses, as the kernel on `isa` reads them (see
/// `sample_cost::kept_values`), into `out`: [`lane_group_count`] groups of
/// [`kept_group_floats`] floats at [`lane_width`] lanes.
pub fn kept_values_rows(
    isa: Isa,
    rows: &[crate::batch::PackedPose],
    n_rows: usize,
    steps: usize,
    frames: &[LaneFrame],
    out: &mut [f32],
) {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512 && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { kept_avx512(rows, n_rows, steps, frames, out) };
        }
        if isa == Isa::Avx2
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { kept_avx2(rows, n_rows, steps, frames, out) };
        }
    }
    let _ = isa;
    sample_cost::kept_values::<vector::Portable>(rows, n_rows, steps, frames, out)
}

/// The lane groups of `rows` consecutive rows of `steps` steps on `isa` (the same for
/// every task of as many rows: a score works them out once per task size).
pub fn task_lane_groups(isa: Isa, rows: usize, steps: usize) -> Vec<sample_cost::LaneGroup> {
    sample_cost::lane_groups(rows, steps, lane_width(isa))
}

/// Rows scored together, so their leftover steps fill whole lane groups.
const ROWS_PER_TASK: usize = 4;

/// Rows per task for rows of `row_len` poses: [`ROWS_PER_TASK`], or 1 where a task's
/// poses would pass the kernel's 32-bit lane indices.
fn rows_per_task(row_len: usize) -> usize {
    if ROWS_PER_TASK * row_len * 12 < i32::MAX as usize {
        ROWS_PER_TASK
    } else {
        1
    }
}

/// The kernel set up for one score of rows of one shape against one set of obstacles
/// (lane frames and obstacles, the lane groups of a whole task): what
/// [`CpuBackend::score`] runs on each task of its batch, and what a sweep that scores
/// each group of rows right after its IK runs on that group (`crate::sweep`), so both
/// compute the same bits.
#[derive(Debug)]
pub struct RowScorer<'a> {
    isa: Isa,
    /// The table's lane frames: the scorer's own, or the backend's it was made from.
    frames: std::borrow::Cow<'a, [LaneFrame]>,
    obstacles: LaneObstacles,
    n_obstacles: u32,
    delta: f32,
    profile: bool,
    steps: usize,
    /// The lane groups of a task of [`rows_per_task`] rows.
    full: Vec<sample_cost::LaneGroup>,
    per_task: usize,
    /// The frames fixed in the first task of at least two steps, and their terms.
    fixed: std::sync::OnceLock<Option<fixed_frames::FixedFrames>>,
}

impl<'a> RowScorer<'a> {
    /// For rows shaped as `batch`'s (its sphere table and steps; its poses are not read)
    /// against `obstacles` (checked against the table here), on `isa` (portable code
    /// where this CPU lacks it).
    pub fn new(
        isa: Isa,
        obstacles: &PackedObstacles,
        batch: &Batch,
        params: &CostParams,
    ) -> Result<Self> {
        let isa = if isa.available() { isa } else { Isa::Portable };
        check_obstacles(obstacles, batch.points())?;
        check_row_len(batch)?;
        Ok(Self::with_frames(
            isa,
            lane_frames(&batch.table).into(),
            obstacles,
            batch,
            params,
        ))
    }

    fn with_frames(
        isa: Isa,
        frames: std::borrow::Cow<'a, [LaneFrame]>,
        obstacles: &PackedObstacles,
        batch: &Batch,
        params: &CostParams,
    ) -> Self {
        let o = lane_obstacles(obstacles, &frames, batch.points());
        let per_task = rows_per_task(batch.row_len());
        Self {
            isa,
            n_obstacles: o.planes.len() as u32,
            obstacles: o,
            frames,
            delta: params.delta as f32,
            profile: params.profile,
            steps: batch.steps,
            full: task_lane_groups(isa, per_task, batch.steps),
            per_task,
            fixed: std::sync::OnceLock::new(),
        }
    }

    /// Rows scored together in one task (their leftover steps share lane groups).
    pub fn rows_per_task(&self) -> usize {
        self.per_task
    }

    /// The costs of `n` consecutive rows (`poses`: theirs, `n x steps x frames`),
    /// at most [`RowScorer::rows_per_task`]; `centres`: their kept values, or empty.
    pub fn task(&self, poses: &[PackedPose], centres: &[f32], n: usize) -> Vec<RowCost> {
        let mut outs: Vec<RowReduce> = (0..n)
            .map(|_| RowReduce::new(self.n_obstacles, self.profile, self.steps))
            .collect();
        let own;
        let groups = if n == self.per_task {
            &self.full[..]
        } else {
            own = task_lane_groups(self.isa, n, self.steps);
            &own[..]
        };
        let fixed = self.fixed_in(poses, n).map(|x| &x.terms);
        let args = sample_cost::KernelArgs {
            rows: poses,
            centres,
            steps: self.steps,
            groups,
            frames: &self.frames,
            obstacles: &self.obstacles,
            delta: self.delta,
            fixed,
        };
        sample_cost_rows(self.isa, &args, &mut outs);
        outs.into_iter().map(RowReduce::finish).collect()
    }

    /// The fixed frames, where these `n` rows (`poses`) hold them: found in the first
    /// task of at least two steps, then checked for each task.
    fn fixed_in(&self, poses: &[PackedPose], n: usize) -> Option<&fixed_frames::FixedFrames> {
        let nf = self.frames.len();
        let found = match self.fixed.get() {
            Some(f) => f.as_ref(),
            None if n * self.steps >= 2 => self
                .fixed
                .get_or_init(|| {
                    fixed_frames::FixedFrames::find(
                        self.isa,
                        &self.frames,
                        &self.obstacles,
                        self.delta,
                        poses,
                        (n, self.steps),
                    )
                })
                .as_ref(),
            None => None,
        }?;
        found.hold(poses, n, self.steps, nf).then_some(found)
    }

    /// The frames scored once per score rather than per lane (fixed in every row
    /// seen so far), as lane-frame indices.
    pub fn fixed_frames(&self) -> Vec<usize> {
        self.fixed
            .get()
            .and_then(|f| f.as_ref())
            .map(|f| f.frames().collect())
            .unwrap_or_default()
    }

    /// The costs of `n` consecutive rows (`poses`: theirs), task after task, on this
    /// thread.
    pub fn rows(&self, poses: &[PackedPose], n: usize) -> Vec<RowCost> {
        let row_len = poses.len() / n.max(1);
        let mut out = Vec::with_capacity(n);
        for a in (0..n).step_by(self.per_task) {
            let b = (a + self.per_task).min(n);
            out.extend(self.task(&poses[a * row_len..b * row_len], &[], b - a));
        }
        out
    }
}

/// A row of `batch`'s shape must fit the kernel's 32-bit lane indices.
fn check_row_len(batch: &Batch) -> Result<()> {
    if batch.row_len() * 12 >= i32::MAX as usize {
        return Err(Error::Backend(format!(
            "a row of {} poses is too long for the SIMD kernel's 32-bit lane indices; use --backend reference",
            batch.row_len()
        )));
    }
    Ok(())
}

/// The fast CPU backend.
#[derive(Debug)]
pub struct CpuBackend {
    isa: Isa,
    batch: Option<Arc<Batch>>,
    frames: Vec<LaneFrame>,
    /// What the loaded batch keeps to be scored again and again: its direct sphere
    /// centres and clustered frames' poses (see `sample_cost::kept_values`),
    /// task after task, once [`CostBackend::prepare_rescoring`] asked for them; empty
    /// before, or where no frame is direct (scores then take them from the poses).
    centres: crate::memory::LineBuffer,
    timing: StageTiming,
}

impl Default for CpuBackend {
    fn default() -> Self {
        Self::new()
    }
}

impl CpuBackend {
    /// On the instruction set [`Isa::detect`] gives: the best this CPU has, unless
    /// [`Isa::choose`] chose another.
    pub fn new() -> Self {
        Self::with_isa(Isa::detect())
    }

    /// On `isa`, or portable code where this CPU lacks it.
    pub fn with_isa(isa: Isa) -> Self {
        Self {
            isa: if isa.available() { isa } else { Isa::Portable },
            batch: None,
            frames: Vec::new(),
            centres: Default::default(),
            timing: StageTiming::default(),
        }
    }

    /// The instruction set in use.
    pub fn isa(&self) -> Isa {
        self.isa
    }
}

impl CpuBackend {
    /// Floats of kept values per task of [`rows_per_task`] rows.
    fn task_floats(&self, batch: &Batch) -> usize {
        let w = lane_width(self.isa);
        let per_task = rows_per_task(batch.row_len());
        lane_group_count(per_task, batch.steps, w) * kept_group_floats(&self.frames, w)
    }

    /// The kept values of `batch` (see `sample_cost::kept_values`), task after task,
    /// each task's first touched by the thread that writes it.
    fn kept_values(&self, batch: &Batch) -> Result<crate::memory::LineBuffer> {
        let row_len = batch.row_len();
        let task_floats = self.task_floats(batch);
        if task_floats == 0 || batch.rows == 0 {
            return Ok(Default::default());
        }
        let per_task = rows_per_task(row_len);
        let tasks = batch.rows.div_ceil(per_task);
        let floats = tasks.checked_mul(task_floats).ok_or_else(|| {
            Error::TooLarge(format!(
                "kept sphere centres and poses of {} rows",
                batch.rows
            ))
        })?;
        let (isa, frames) = (self.isa, &self.frames[..]);
        crate::memory::LineBuffer::par_filled(
            floats,
            task_floats,
            "the CPU kernel's kept sphere centres and poses",
            |t, chunk| {
                let (a, b) = (t * per_task, ((t + 1) * per_task).min(batch.rows));
                let poses = &batch.poses[a * row_len..b * row_len];
                kept_values_rows(isa, poses, b - a, batch.steps, frames, chunk);
            },
        )
    }
}

impl CostBackend for CpuBackend {
    fn name(&self) -> String {
        format!(
            "cpu (f32 {}, rayon, {} threads)",
            self.isa.label(),
            rayon::current_num_threads()
        )
    }

    fn timing(&self) -> StageTiming {
        self.timing
    }

    fn scores_in_groups(&self) -> Option<Isa> {
        Some(self.isa)
    }

    /// The poses of the frames the kernel gathers (those with spheres), or, once they
    /// are kept, the kept centres and poses instead.
    fn read_bytes(&self) -> Option<u64> {
        let batch = self.batch.as_ref()?;
        if !self.centres.as_slice().is_empty() {
            return Some(self.centres.as_slice().len() as u64 * 4);
        }
        let gathered = self
            .frames
            .iter()
            .filter(|f| !f.clusters.is_empty())
            .count();
        let poses = batch.rows * batch.steps * gathered * std::mem::size_of::<PackedPose>();
        Some(poses as u64)
    }

    fn prepare_rescoring(&mut self) -> Result<()> {
        let t = std::time::Instant::now();
        if let Some(batch) = &self.batch
            && self.centres.as_slice().is_empty()
        {
            self.centres = self.kept_values(batch)?;
        }
        self.timing.upload_s += t.elapsed().as_secs_f64();
        Ok(())
    }

    fn load(&mut self, batch: Arc<Batch>) -> Result<()> {
        let t = std::time::Instant::now();
        check_batch(&batch)?;
        self.batch = None;
        self.centres = Default::default();
        self.frames = lane_frames(&batch.table);
        check_row_len(&batch)?;
        self.batch = Some(batch);
        self.timing.upload_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>> {
        let batch = crate::cost::reference::loaded(&self.batch, obstacles)?;
        let t = std::time::Instant::now();
        let scorer =
            RowScorer::with_frames(self.isa, self.frames[..].into(), obstacles, batch, params);
        let row_len = batch.row_len();
        let per_task = rows_per_task(row_len);
        let centres = self.centres.as_slice();
        // per task: its part of the kept centres, or none (from the poses)
        let task_floats = if centres.is_empty() {
            0
        } else {
            self.task_floats(batch)
        };
        let tasks = batch.rows.div_ceil(per_task);
        let out: Vec<RowCost> = (0..tasks)
            .into_par_iter()
            .map(|t| {
                let (a, b) = (t * per_task, ((t + 1) * per_task).min(batch.rows));
                let poses = &batch.poses[a * row_len..b * row_len];
                scorer.task(poses, &centres[t * task_floats..], b - a)
            })
            .flatten_iter()
            .collect();
        self.timing.kernel_s = t.elapsed().as_secs_f64();
        self.timing.readback_s = 0.0;
        Ok(out)
    }
}

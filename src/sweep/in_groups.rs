//! A one-shot sweep on the fast CPU backend, scored group by group: each group of
//! grasps ([`crate::ik::grasps_per_group`]) is scored by the CPU kernel
//! ([`crate::cost::cpu::RowScorer`]) and its flagged rows decided by the narrow phase
//! ([`crate::verdict`]) right after the group's IK, while the group's poses (300 KB
//! for the Panda at 100 samples) are in its thread's cache. No batch of every row's
//! poses is made: for 10,000 grasps that is 384 MB not backed with pages, not written
//! and not read back. The kernel and the narrow phase are the ones a batch is scored
//! with, on the same rows, so the results are the same bits; only who holds the
//! poses, and when, changes.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Instant;

use indexmap::IndexMap;

use super::{IkOutcome, Prepared, SweepOptions, SweepReport, pose_row};
use crate::batch::{Batch, PackedObstacles, PackedPose, SphereTable};
use crate::cost::cpu::{Isa, MoveBound, RowScorer};
use crate::cost::{CostParams, RowCost};
use crate::error::{Error, Result};
use crate::scene::Scene;
use crate::verdict::{Narrow, NarrowStats, flagged};

/// What every pass of a sweep scored in groups shares: the kernel's instruction set,
/// the obstacles, the narrow phase's setup, and the threads' time per stage.
pub(crate) struct InGroups<'a> {
    isa: Isa,
    packed: &'a PackedObstacles,
    narrow: Narrow<'a>,
    params: CostParams,
    /// Nanoseconds the threads spent in IK (with the sampling bound), in the kernel,
    /// and in the narrow phase.
    clock: [AtomicU64; 3],
}

/// One pass (one sampling of the trajectory): the kernel set up for its rows' shape.
pub(crate) struct GroupPass<'a> {
    groups: &'a InGroups<'a>,
    scorer: RowScorer<'static>,
    /// A batch of no rows: the shape (sphere table, steps) each row has.
    shape: Batch,
    /// The carried object's pose per step.
    object_path: Option<crate::verdict::ObjectPath>,
}

impl<'a> InGroups<'a> {
    pub(crate) fn new(
        scene: &'a Scene,
        isa: Isa,
        planes: &[Vec<[f64; 4]>],
        packed: &'a PackedObstacles,
        params: CostParams,
    ) -> Result<Self> {
        Ok(Self {
            isa,
            packed,
            narrow: Narrow::new(scene, planes, packed)?,
            params,
            clock: Default::default(),
        })
    }

    /// The pass for rows along `traj` (world from object per sample).
    pub(crate) fn pass(
        &'a self,
        scene: &Scene,
        traj: &[crate::robot::Pose],
    ) -> Result<GroupPass<'a>> {
        let steps = scene.steps(traj.len());
        let shape = Batch {
            rows: 0,
            steps,
            table: scene.body_points.sphere_table(scene.chain.dof()),
            poses: Vec::new(),
        };
        Ok(GroupPass {
            groups: self,
            scorer: RowScorer::new(self.isa, self.packed, &shape, &self.params)?,
            shape,
            object_path: crate::verdict::ObjectPath::new(scene, traj),
        })
    }

    /// The threads' seconds in IK, kernel and narrow phase so far.
    fn seconds(&self) -> [f64; 3] {
        self.clock
            .each_ref()
            .map(|c| c.load(Ordering::Relaxed) as f64 * 1e-9)
    }
}

impl GroupPass<'_> {
    pub(crate) fn table(&self) -> &SphereTable {
        &self.shape.table
    }

    pub(crate) fn steps(&self) -> usize {
        self.shape.steps
    }

    /// Score one group right after its IK: `outcomes` the group's, `rows` the
    /// thread's scratch, holding at `l` the row the IK captured for grasp `l` of the
    /// group (one branch); every other row (not captured, or IK branches) is computed
    /// here from its joints, with its sampling bound when `bound` is given. Each row's
    /// cost goes to its outcome, branch by branch, and the best branch's (lowest cost)
    /// exact verdict, as [`crate::sweep::refine_verdicts`] gives it.
    pub(crate) fn score_group(
        &self,
        scene: &Scene,
        outcomes: &mut [IkOutcome],
        rows: &mut Vec<PackedPose>,
        bound: Option<&MoveBound>,
        chain: &mut crate::robot::ChainData,
        started: Instant,
    ) {
        let steps = self.shape.steps;
        let row_len = self.shape.row_len();
        // the group's rows side by side in row order (grasp, then branch): a captured
        // row moves down from its slot (`n <= l`, and slot `n` is free by then), the
        // others are computed in place by FK of their joints, as `pack` does
        let mut n = 0;
        for (l, o) in outcomes.iter_mut().enumerate() {
            for (_, q) in &o.branches {
                if rows.len() < (n + 1) * row_len {
                    rows.resize((n + 1) * row_len, PackedPose::translation([0.0; 3]));
                }
                if o.captured {
                    if l != n {
                        rows.copy_within(l * row_len..(l + 1) * row_len, n * row_len);
                    }
                    o.branch_moves.push(o.moved);
                } else {
                    let row = &mut rows[n * row_len..(n + 1) * row_len];
                    pose_row(scene, q, steps, chain, row);
                    if let Some(b) = bound {
                        let m = b.row(row, steps);
                        o.moved = o.moved.max(m);
                        o.branch_moves.push(m);
                    }
                }
                n += 1;
            }
        }
        let t_ik = Instant::now();
        let mut costs = self.scorer.rows(&rows[..n * row_len], n).into_iter();
        let t_cost = Instant::now();
        let mut stats = NarrowStats::default();
        let mut first_row = 0;
        for o in outcomes.iter_mut() {
            let n_branches = o.branches.len();
            let first = o.scored.len();
            o.scored.extend(costs.by_ref().take(n_branches));
            let scored = &mut o.scored[first..];
            // the exact verdict of the best branch only, as `sweep::refine_verdicts` gives it
            if let Some(b) = super::best_branch(scored) {
                let r = first_row + b;
                let row = &rows[r * row_len..(r + 1) * row_len];
                let (table, q) = (&self.shape.table, &o.branches[b].1);
                let narrow = &self.groups.narrow;
                if flagged(&scored[b]) {
                    narrow
                        .examine(table, row, q, chain)
                        .apply(&mut scored[b], &mut stats);
                }
                let path = self.object_path.as_ref();
                let (hits, s) = narrow.arm_contacts(table, row, q, chain, path);
                hits.apply(&mut scored[b]);
                stats.add_arm(s);
            }
            first_row += n_branches;
        }
        let t_narrow = Instant::now();
        let clock = &self.groups.clock;
        for (c, d) in clock
            .iter()
            .zip([t_ik - started, t_cost - t_ik, t_narrow - t_cost])
        {
            c.fetch_add(d.as_nanos() as u64, Ordering::Relaxed);
        }
    }

    /// After the pass: the batch (of `rows` rows, no poses: they were scored in their
    /// groups) and each row's sampling-rule bound, m, as `pack` gives them.
    pub(crate) fn finish(
        &self,
        outcomes: &[IkOutcome],
        rows: usize,
        moves: bool,
    ) -> (Batch, Vec<f64>) {
        let steps = self.shape.steps;
        // as `pack`: no sphere on any frame, nothing moves
        let spheres = self.shape.table.points() > 0;
        let counts = moves && steps >= 2 && rows > 0 && spheres;
        let moved = outcomes
            .iter()
            .flat_map(|o| {
                let each = |b: usize| o.branch_moves.get(b).copied().unwrap_or(o.moved);
                (0..o.branches.len()).map(each)
            })
            .map(|m| {
                if counts {
                    MoveBound::rounded_up(m)
                } else {
                    0.0
                }
            })
            .collect();
        let batch = Batch {
            rows,
            ..self.shape.clone()
        };
        (batch, moved)
    }
}

/// The sweep of `scene` on the fast CPU backend (`isa`, named `backend`), scored
/// group by group; its trajectory as used, too. See the module's doc.
pub(crate) fn run(
    scene: &Scene,
    isa: Isa,
    backend: String,
    planes: &[Vec<[f64; 4]>],
    opts: &SweepOptions,
) -> Result<(SweepReport, Vec<crate::robot::Pose>)> {
    let packed = super::score::packed_obstacles(scene, planes)?;
    let params = CostParams {
        delta: scene.delta,
        profile: opts.profile,
    };
    let groups = InGroups::new(scene, isa, planes, &packed, params)?;
    let mut prepared = super::prepare::prepare_with(scene, opts, Some(&groups))?;
    let costs: Vec<RowCost> = prepared
        .outcomes
        .iter_mut()
        .flat_map(|o| std::mem::take(&mut o.scored))
        .collect();
    if costs.len() != prepared.batch.rows {
        return Err(Error::Backend(format!(
            "{backend} scored {} rows for {} in groups",
            costs.len(),
            prepared.batch.rows
        )));
    }
    super::score::check_finite(scene, &prepared, &costs, &backend)?;
    let mut timing = prepared.timing.clone();
    split_timing(&mut timing, groups.seconds());
    let warnings = prepared.warnings.clone();
    let report = super::results::report(
        scene, &prepared, planes, costs, backend, timing, warnings, opts,
    )?;
    let Prepared { trajectory, .. } = prepared;
    Ok((report, trajectory))
}

/// The IK stage's wall time, in which the kernel and the narrow phase ran group by
/// group, split between `ik`, `cost` and `narrow` by the threads' time in each
/// (`threads`: IK, kernel, narrow phase seconds summed over threads).
fn split_timing(timing: &mut IndexMap<String, f64>, threads: [f64; 3]) {
    let wall = timing.get("ik").copied().unwrap_or(0.0);
    let sum: f64 = threads.iter().sum();
    let share = |i: usize| {
        if sum > 0.0 {
            wall * threads[i] / sum
        } else {
            0.0
        }
    };
    let (ik, cost, narrow) = (share(0), share(1), share(2));
    timing.insert("ik".into(), ik);
    timing.insert("cost".into(), cost);
    timing.insert("narrow".into(), narrow);
}

//! The pipeline: grasps -> IK (rayon) -> packed batch -> cost backend -> ranking.

use std::io::IsTerminal;
use std::sync::Arc;
use std::time::Instant;

use indexmap::IndexMap;
use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::batch::{Batch, PackedObstacles, PackedPose};
use crate::cost::{CostBackend, CostParams, RowCost};
use crate::error::Result;
use crate::ik::{self, IkData};
use crate::robot::pose_to_matrix;
use crate::scene::{Scene, refine};

mod in_groups;
mod narrow;

pub use narrow::refine_verdicts;

/// Sweep options.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Keep the per-step cost profile of each grasp.
    pub profile: bool,
    /// Keep each grasp's joint trajectory (chain order, base to tip).
    pub emit_joints: bool,
    /// Keep each grasp's IK targets (`base_from_tcp` per sample).
    pub emit_targets: bool,
    /// Draw a progress bar on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// When the backend fails (device lost, out of memory), score on the CPU instead
    /// and say so in the warnings (`--backend auto`).
    pub cpu_fallback: bool,
    /// Memory budget (bytes); `None`: half of the machine's memory
    /// ([`crate::memory::budget`]). A run estimated above it is refused before IK.
    pub max_memory: Option<u64>,
    /// Who holds the poses in a one-shot sweep ([`run`]) on a backend that can score
    /// in groups; what is computed is the same.
    pub scoring: Scoring,
}

/// How a one-shot sweep on a backend that can score group by group
/// ([`CostBackend::scores_in_groups`]: the fast CPU backend) is run. Either way the
/// report is the same bits; only who holds the poses, and when, changes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Scoring {
    /// In groups when the sweep has at least [`GROUPS_PER_THREAD`] groups of grasps per
    /// thread, or when its batch would not fit the memory budget; else as a batch,
    /// whose kernel and narrow phase spread over every thread (a few groups on many
    /// threads would leave threads idle).
    #[default]
    Auto,
    /// Each group of grasps scored right after its IK ([`in_groups`]), no batch.
    InGroups,
    /// Packed as a batch, then scored.
    Batch,
}

/// Groups of [`crate::math::real::LANES`] grasps per thread from which [`Scoring::Auto`]
/// scores in groups.
pub const GROUPS_PER_THREAD: usize = 4;

impl Scene {
    /// The memory a sweep of this scene needs, estimated from its sizes, at `samples`
    /// samples per trajectory, with the batch kept (packed, then scored; what `live` and
    /// the GPU and reference backends need).
    pub fn memory_estimate(
        &self,
        opts: &SweepOptions,
        samples: usize,
    ) -> crate::memory::MemoryEstimate {
        self.memory_estimate_with(opts, samples, false)
    }

    /// The same, for a sweep scored group by group (the fast CPU backend: no batch).
    pub fn memory_estimate_in_groups(
        &self,
        opts: &SweepOptions,
        samples: usize,
    ) -> crate::memory::MemoryEstimate {
        self.memory_estimate_with(opts, samples, true)
    }

    fn memory_estimate_with(
        &self,
        opts: &SweepOptions,
        samples: usize,
        in_groups: bool,
    ) -> crate::memory::MemoryEstimate {
        let dof = self.chain.dof();
        let table = self.body_points.sphere_table(dof);
        crate::memory::sweep_estimate(
            self.grasps.len(),
            self.branches,
            self.steps(samples),
            table.frames(),
            table.direct_spheres(),
            table.clustered_frames(),
            dof,
            self.obstacles.len(),
            opts.profile,
            opts.emit_joints,
            in_groups,
        )
    }
}

fn trajectory_phase() -> String {
    "trajectory".into()
}

/// The first collision of a grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FirstCollision {
    /// Step index (0-based) over the whole motion: approach, trajectory, retreat.
    pub step: usize,
    /// Where that step lies: "approach", "trajectory" or "retreat".
    #[serde(default = "trajectory_phase")]
    pub phase: String,
    /// The step's index within its phase.
    #[serde(default)]
    pub phase_step: usize,
    /// Body point index.
    pub body_point: usize,
    /// The link carrying that point.
    pub link: String,
    /// Obstacle name.
    pub obstacle: String,
}

/// One grasp's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspResult {
    /// Position in the scene's grasp list (0-based here, from 1 in JSON and tables).
    #[serde(with = "crate::numbering::one")]
    pub index: usize,
    pub name: String,
    /// `J` of the best branch (1/m); null when infeasible.
    pub cost: Option<f64>,
    /// `J / samples` (1/m): the mean cost of one sample, comparable between runs with
    /// different sampling (`J` itself grows with the number of samples).
    pub mean_cost: Option<f64>,
    pub feasible: bool,
    pub infeasible_reason: Option<String>,
    pub collision_free: Option<bool>,
    /// Samples (steps) at which some link hull touches some obstacle (narrow phase).
    pub colliding_samples: Option<u64>,
    /// A lower bound (m) on the smallest distance between the robot's collision hulls
    /// and any obstacle over the motion; 0 in contact; null when infeasible or without
    /// obstacles.
    pub min_clearance: Option<f64>,
    pub first_collision: Option<FirstCollision>,
    /// The IK branch that scored best.
    pub branch: Option<usize>,
    /// Branches that were feasible.
    pub feasible_branches: usize,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub profile: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub joints: Option<Vec<Vec<f64>>>,
    /// `base_from_tcp` at every sample as `[x, y, z, qx, qy, qz, qw]` (with
    /// `--emit-targets`, feasible or not): what IK was asked, for independent checks.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub targets: Option<Vec<[f64; 7]>>,
}

/// The robot as used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotInfo {
    pub urdf: String,
    pub base: String,
    pub tip: String,
    pub world_from_base: [[f64; 4]; 4],
}

/// An obstacle as used (world frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleInfo {
    pub name: String,
    /// The scene obstacle it is a piece of (its own name when it is whole).
    #[serde(default)]
    pub group: String,
    pub planes: Vec<[f64; 4]>,
}

/// An allowed contact as used: these links neither collide with nor add cost for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AllowedContact {
    pub obstacle: String,
    pub links: Vec<String>,
}

/// The whole result of a sweep (the `--json` document).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// The best grasp (lowest cost among feasible; ties by number); 0-based here,
    /// numbered from 1 in JSON (see [`crate::numbering`]).
    #[serde(with = "crate::numbering::option")]
    pub best: Option<usize>,
    /// Feasible grasps, best first (0-based here, from 1 in JSON).
    #[serde(with = "crate::numbering::list")]
    pub ranking: Vec<usize>,
    pub grasps: Vec<GraspResult>,
    pub robot: RobotInfo,
    pub obstacles: Vec<ObstacleInfo>,
    #[serde(default)]
    pub allowed_contacts: Vec<AllowedContact>,
    /// The meshes obstacle pieces were decomposed from (for replays on the exact mesh).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mesh_sources: Vec<crate::scene::MeshSource>,
    /// Who computed the cost.
    pub backend: String,
    /// Trajectory samples used (after any resampling).
    pub samples: usize,
    pub body_points: usize,
    pub delta: f64,
    pub warnings: Vec<String>,
    /// Seconds per phase: ik, pack (with the sampling rule's check), cost, narrow, rank,
    /// total.
    pub timing: IndexMap<String, f64>,
}

impl SweepReport {
    /// The report of grasps `start..` of a larger scene ([`Scene::select_grasps`])
    /// numbered as in the whole scene: indices, `best` and `ranking` shifted by `start`.
    pub fn renumber_from(&mut self, start: usize) {
        for g in &mut self.grasps {
            g.index += start;
        }
        for r in &mut self.ranking {
            *r += start;
        }
        if let Some(b) = &mut self.best {
            *b += start;
        }
    }
}

/// Joint trajectories of every grasp: feasible branches, or the reason none is.
pub(crate) struct IkOutcome {
    branches: Vec<(usize, Vec<f64>)>,
    /// The grasp's slot of the batch already holds its one row's poses (taken from the
    /// IK's own FK while tracking).
    captured: bool,
    failure: Option<String>,
    /// When the failure was a joint jump beyond the continuity bound: how many times
    /// the bound the jump was (a verdict that depends on the sampling).
    jump: Option<f64>,
    /// For a captured row, when the sampling rule is checked: its largest sphere
    /// displacement between samples ([`crate::cost::cpu::MoveBound::row`], m, before
    /// rounding up), taken right after its group's IK while the poses are in cache.
    moved: f32,
    /// In a sweep scored group by group ([`in_groups`]): its rows' costs and exact
    /// verdicts (one per branch), taken right after its group's IK.
    scored: Vec<RowCost>,
}

/// How many times the continuity bound a failure's jump is, when it is one.
fn jump_ratio(f: &ik::TrajectoryFailure) -> Option<f64> {
    let mut r = &f.reason;
    while let ik::StepFailure::NoPath { tracker, .. } = r {
        r = tracker;
    }
    match r {
        ik::StepFailure::Jump { step, bound, .. } if *bound > 0.0 => Some(step / bound),
        _ => None,
    }
}

/// A failure as the report says it; a jump says that the verdict depends on the
/// sampling.
/// The failure in words, its step named by phase ("approach: sample 3: ...").
fn failure_text(scene: &Scene, samples: usize, f: &ik::TrajectoryFailure) -> String {
    let at = scene.phase(f.step, samples);
    let text = format!("{at}: {}", f.reason.describe());
    match jump_ratio(f) {
        Some(_) => {
            format!(
                "{text} (a jump between samples: at finer sampling the motion may be continuous)"
            )
        }
        None => text,
    }
}

/// IK of every grasp, in groups of [`crate::ik::grasps_per_group`]. `slots`: a batch
/// of one row per grasp that the IK fills as it tracks (one branch). `pass`: instead, each
/// group's rows go to its thread's scratch and are scored there, right after the IK
/// (one branch, the fast CPU backend: [`in_groups`]). With `moves`, each row's
/// sampling bound too.
fn solve_ik(
    scene: &Scene,
    traj: &[crate::robot::Pose],
    opts: &SweepOptions,
    hand_blocked: &[Option<String>],
    slots: Option<&mut Batch>,
    pass: Option<&in_groups::GroupPass>,
    moves: bool,
) -> Vec<IkOutcome> {
    let base_from_world = scene.world_from_base.inverse();
    let bar = (opts.progress && std::io::stderr().is_terminal() && scene.grasps.len() >= 200).then(
        || {
            let b = indicatif::ProgressBar::new(scene.grasps.len() as u64);
            b.set_style(
                indicatif::ProgressStyle::with_template(
                    "IK {bar:40} {pos}/{len} grasps {elapsed}/{eta}",
                )
                .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
            );
            b
        },
    );
    // with one branch a grasp has at most one row: its slot of the batch (or of its
    // thread's scratch) takes the world-frame poses from the IK's converged FK, as
    // each sample is solved
    let table = slots.as_ref().map(|b| &b.table).or(pass.map(|p| p.table()));
    let frames = table.map_or(0, |t| t.frames());
    let steps = slots
        .as_ref()
        .map(|b| b.steps)
        .or(pass.map(|p| p.steps()))
        .unwrap_or(0);
    let row_len = steps * frames;
    // the sampling rule's bound of each captured row, while its group's rows are in
    // cache (a group's rows: LANES x steps x frames poses, 300 KB for the Panda at
    // 100 samples), not by reading the whole batch again in pack
    let bound = table
        .filter(|_| moves)
        .map(|t| crate::cost::cpu::MoveBound::new(t, crate::cost::cpu::Isa::detect()));
    let mut slot_rows: Vec<Option<&mut [PackedPose]>> = match slots {
        Some(b) if row_len > 0 => b.poses.chunks_mut(row_len).map(Some).collect(),
        _ => (0..scene.grasps.len()).map(|_| None).collect(),
    };
    let pass = pass.filter(|_| row_len > 0);
    // grasps go in groups of `LANES`: a group's trajectories are tracked side by side
    // in vector lanes (`ik::solve_trajectories_with`), each as it would be alone; with
    // IK branches, `LANES / branches` grasps a group fill the lanes with their branches
    // (`ik::solve_branches_of`) and make more, smaller tasks for the threads
    let lanes = crate::ik::grasps_per_group(scene.branches);
    let indices: Vec<usize> = (0..scene.grasps.len()).collect();
    let scratch = IkData::with_closed_form(&scene.chain);
    let groups: Vec<Vec<IkOutcome>> = indices
        .par_chunks(lanes)
        .zip(hand_blocked.par_chunks(lanes))
        .zip(slot_rows.par_chunks_mut(lanes))
        .map_init(
            || (scratch.clone(), Vec::new(), scene.chain.data()),
            |(data, rows, chain), ((group, blocked), slots)| {
                let started = Instant::now();
                let targets: Vec<Vec<crate::robot::Pose>> = group
                    .iter()
                    .zip(blocked)
                    .map(|(&gi, why)| {
                        if why.is_some() {
                            return Vec::new();
                        }
                        let mut targets = scene.tcp_targets(traj, gi);
                        for t in &mut targets {
                            *t = base_from_world * *t;
                        }
                        targets
                    })
                    .collect();
                let solve = |slots: &mut [Option<&mut [PackedPose]>], data: &mut IkData| {
                    let outcomes = if scene.branches <= 1 {
                        one_branch(scene, traj, &targets, blocked, slots, frames, data)
                    } else {
                        branches(scene, traj, &targets, blocked, data)
                    };
                    let mut outcomes: Vec<IkOutcome> =
                        outcomes.into_iter().map(finite_only).collect();
                    if let Some(bound) = &bound {
                        for (o, row) in outcomes.iter_mut().zip(slots.iter()) {
                            if let (true, Some(row)) = (o.captured, row) {
                                o.moved = bound.row(row, steps);
                            }
                        }
                    }
                    outcomes
                };
                let mut outcomes = match pass {
                    // scored in groups: the group's slots are rows of this thread's scratch
                    Some(_) => {
                        rows.resize(group.len() * row_len, PackedPose::translation([0.0; 3]));
                        let mut own: Vec<Option<&mut [PackedPose]>> =
                            rows.chunks_mut(row_len).map(Some).collect();
                        solve(&mut own, data)
                    }
                    None => solve(slots, data),
                };
                if let Some(b) = &bar {
                    b.inc(group.len() as u64);
                }
                if let Some(pass) = pass {
                    pass.score_group(scene, &mut outcomes, rows, bound.as_ref(), chain, started);
                }
                outcomes
            },
        )
        .collect();
    let out = groups.into_iter().flatten().collect();
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    out
}

/// The outcome of a grasp the hand alone already rules out.
fn blocked_outcome(why: &str) -> IkOutcome {
    IkOutcome {
        branches: vec![],
        captured: false,
        failure: Some(why.to_string()),
        jump: None,
        moved: 0.0,
        scored: Vec::new(),
    }
}

/// One branch per grasp, a group of grasps at once (blocked ones have no targets):
/// each slot of the batch (`frames` poses a step) takes its grasp's world-frame poses
/// from the IK's converged FK, as each sample is solved.
fn one_branch(
    scene: &Scene,
    traj: &[crate::robot::Pose],
    targets: &[Vec<crate::robot::Pose>],
    blocked: &[Option<String>],
    slots: &mut [Option<&mut [PackedPose]>],
    frames: usize,
    data: &mut IkData,
) -> Vec<IkOutcome> {
    let open: Vec<usize> = (0..targets.len())
        .filter(|&l| blocked[l].is_none())
        .collect();
    let lane_targets: Vec<&[crate::robot::Pose]> =
        open.iter().map(|&l| targets[l].as_slice()).collect();
    let mut sink = |lane: usize, k: usize, moving: ik::Moving<'_>| {
        if let Some(row) = slots[open[lane]].as_deref_mut() {
            world_poses(scene, moving, &mut row[k * frames..(k + 1) * frames]);
        }
    };
    let results = ik::solve_trajectories_with(
        &scene.chain,
        &scene.ik,
        &lane_targets,
        &scene.ik_seed,
        data,
        Some(&mut sink),
    );
    let mut results = results.into_iter();
    (0..targets.len())
        .map(|l| {
            if let Some(why) = &blocked[l] {
                return blocked_outcome(why);
            }
            let (result, whole) = results.next().expect("a result per open grasp");
            match result {
                Ok(q) => IkOutcome {
                    branches: vec![(0, q)],
                    captured: whole && slots[l].is_some(),
                    failure: None,
                    jump: None,
                    moved: 0.0,
                    scored: Vec::new(),
                },
                Err(e) => IkOutcome {
                    branches: vec![],
                    captured: false,
                    failure: Some(failure_text(scene, traj.len(), &e)),
                    jump: jump_ratio(&e),
                    moved: 0.0,
                    scored: Vec::new(),
                },
            }
        })
        .collect()
}

/// Several IK branches of each grasp of a group (blocked ones have no targets), scored
/// by the best; the group's branches are followed side by side in vector lanes.
fn branches(
    scene: &Scene,
    traj: &[crate::robot::Pose],
    targets: &[Vec<crate::robot::Pose>],
    blocked: &[Option<String>],
    data: &mut IkData,
) -> Vec<IkOutcome> {
    let open: Vec<&[crate::robot::Pose]> = targets
        .iter()
        .zip(blocked)
        .filter(|(_, why)| why.is_none())
        .map(|(t, _)| t.as_slice())
        .collect();
    let mut solved = ik::solve_branches_of(
        &scene.chain,
        &scene.ik,
        &open,
        &scene.ik_seed,
        scene.branches,
        data,
    )
    .into_iter();
    blocked
        .iter()
        .map(|why| match why {
            Some(why) => blocked_outcome(why),
            None => branch_outcome(
                scene,
                traj,
                solved.next().expect("branches for every open grasp"),
            ),
        })
        .collect()
}

/// A grasp's outcome from its IK branches.
fn branch_outcome(scene: &Scene, traj: &[crate::robot::Pose], bs: Vec<ik::Branch>) -> IkOutcome {
    let mut ok = Vec::new();
    let mut first_err = None;
    let mut jump = None;
    for (i, b) in bs.into_iter().enumerate() {
        match b.trajectory {
            Ok(q) => ok.push((i, q)),
            Err(e) => {
                if first_err.is_none() {
                    jump = jump_ratio(&e);
                    first_err = Some(format!(
                        "branch {i}: {}",
                        failure_text(scene, traj.len(), &e)
                    ));
                }
            }
        }
    }
    let failure = ok
        .is_empty()
        .then(|| first_err.unwrap_or_else(|| "no IK branch".into()));
    IkOutcome {
        jump: if ok.is_empty() { jump } else { None },
        branches: ok,
        captured: false,
        failure,
        moved: 0.0,
        scored: Vec::new(),
    }
}

/// A joint trajectory with a non-finite value never reaches the cost: a feasible
/// grasp always gets a finite cost.
fn finite_only(mut outcome: IkOutcome) -> IkOutcome {
    let before = outcome.branches.len();
    outcome
        .branches
        .retain(|(_, q)| q.iter().all(|v| v.is_finite()));
    if outcome.branches.is_empty() && before > 0 {
        outcome.failure = Some("IK gave non-finite joint values".into());
        outcome.captured = false;
    }
    outcome
}

/// One step's packed world-frame poses from the chain's `base_from_moving` frames:
/// frame 0 the base, frame `m + 1` moving frame `m` premultiplied by `world_from_base`
/// (skipped for an identity base). The IK's poses and pack's come from here alike.
fn world_poses(scene: &Scene, moving: ik::Moving<'_>, out: &mut [PackedPose]) {
    let world = &scene.world_from_base;
    out[0] = PackedPose::from_pose(world);
    let identity = *world == crate::robot::Pose::identity();
    for (m, o) in out[1..].iter_mut().enumerate().take(moving.len()) {
        *o = if identity {
            moving.packed(m)
        } else {
            PackedPose::from_pose(&(world * moving.pose(m)))
        };
    }
}

/// A row's poses (`steps x frames`) from FK of its joints `q`.
pub(crate) fn pose_row(
    scene: &Scene,
    q: &[f64],
    steps: usize,
    data: &mut crate::robot::ChainData,
    out: &mut [PackedPose],
) {
    let n = scene.chain.dof();
    let frames = out.len() / steps.max(1);
    for k in 0..steps {
        scene.chain.forward_moving(&q[k * n..(k + 1) * n], data);
        world_poses(
            scene,
            ik::Moving::Poses(&data.moving),
            &mut out[k * frames..(k + 1) * frames],
        );
    }
}

/// Frame poses of every (grasp, branch) row, world frame, packed: frame 0 the base,
/// frame `m + 1` moving frame `m`. `slots`, when given, is a batch of one row per grasp
/// in which the IK already wrote the rows it captured (`captured[g]`: `Some` with the
/// row's sampling bound, which the IK took too): those rows are moved down into place
/// (no FK again), the others computed. With `moves`, also the sampling rule's bound
/// (the largest sphere displacement between consecutive samples, m;
/// [`crate::cost::cpu::max_step_displacement`]), each row's taken while its poses are
/// still in cache, not by reading the whole batch again.
fn pack(
    scene: &Scene,
    rows: &[(usize, &[f64])],
    captured: &[Option<f32>],
    slots: Option<Batch>,
    steps: usize,
    moves: bool,
) -> (Batch, f64) {
    let mut batch = match slots {
        Some(mut b) => {
            // rows are in grasp order, at most one per grasp: each moves down or stays
            let row_len = steps * b.frames();
            for (r, (g, _)) in rows.iter().enumerate() {
                if *g != r && captured[*g].is_some() {
                    b.poses
                        .copy_within(g * row_len..(g + 1) * row_len, r * row_len);
                }
            }
            b.poses.truncate(rows.len() * row_len);
            b.rows = rows.len();
            b
        }
        None => Batch::zeros(
            rows.len(),
            steps,
            scene.body_points.sphere_table(scene.chain.dof()),
        ),
    };
    let row_len = steps * batch.frames();
    if row_len == 0 || rows.is_empty() {
        return (batch, 0.0);
    }
    let bound = crate::cost::cpu::MoveBound::new(&batch.table, crate::cost::cpu::Isa::detect());
    let moved = batch
        .poses
        .par_chunks_mut(row_len)
        .zip(rows.par_iter())
        .map_init(
            || scene.chain.data(),
            |data, (chunk, (g, q))| match captured.get(*g).copied().flatten() {
                Some(moved) => moved,
                None => {
                    pose_row(scene, q, steps, data, chunk);
                    if moves { bound.row(chunk, steps) } else { 0.0 }
                }
            },
        )
        .reduce(|| 0.0, f32::max);
    let moved = if moves && steps >= 2 && !bound.is_empty() {
        crate::cost::cpu::MoveBound::rounded_up(moved)
    } else {
        0.0
    };
    (batch, moved)
}

/// An upper bound on the largest body-sphere displacement between consecutive samples
/// over all rows (m): per frame, the bound centre's move plus the rotation's change
/// times the farthest sphere centre from it.
pub fn max_step_displacement(batch: &Batch) -> f64 {
    let frames = batch.frames();
    let spread: Vec<f64> = batch
        .table
        .frames
        .iter()
        .map(|f| {
            let c = [f.bound[0] as f64, f.bound[1] as f64, f.bound[2] as f64];
            batch.table.spheres[f.first as usize..(f.first + f.count) as usize]
                .iter()
                .map(|s| {
                    ((s.x as f64 - c[0]).powi(2)
                        + (s.y as f64 - c[1]).powi(2)
                        + (s.z as f64 - c[2]).powi(2))
                    .sqrt()
                })
                .fold(0.0, f64::max)
        })
        .collect();
    (0..batch.rows)
        .into_par_iter()
        .map(|r| {
            let row = batch.row(r);
            let mut m = 0.0f64;
            for k in 1..batch.steps {
                for (f, fr) in batch.table.frames.iter().enumerate() {
                    if fr.count == 0 {
                        continue;
                    }
                    let (a, b) = (&row[(k - 1) * frames + f], &row[k * frames + f]);
                    let c = [fr.bound[0] as f64, fr.bound[1] as f64, fr.bound[2] as f64];
                    let (pa, pb) = (a.apply(c), b.apply(c));
                    let moved = ((pa[0] - pb[0]).powi(2)
                        + (pa[1] - pb[1]).powi(2)
                        + (pa[2] - pb[2]).powi(2))
                    .sqrt();
                    // Frobenius norm of the rotation's change bounds its spectral norm
                    let mut dr = 0.0f64;
                    for i in 0..3 {
                        for j in 0..3 {
                            dr += (a.rows[i][j] as f64 - b.rows[i][j] as f64).powi(2);
                        }
                    }
                    m = m.max(moved + dr.sqrt() * spread[f]);
                }
            }
            m
        })
        .reduce(|| 0.0, f64::max)
}

/// IK, packing and the sampling rule: everything that does not depend on obstacle
/// positions. Live re-scoring keeps this and scores it again and again.
pub struct Prepared {
    pub(crate) outcomes: Vec<IkOutcome>,
    /// `world_from_object` at every sample, as used (after any resampling).
    pub trajectory: Vec<crate::robot::Pose>,
    /// The packed body points of every feasible (grasp, branch) row.
    pub batch: Arc<Batch>,
    /// `(grasp, branch)` of each batch row.
    pub rows_index: Vec<(usize, usize)>,
    /// Seconds per phase so far.
    pub timing: IndexMap<String, f64>,
    pub warnings: Vec<String>,
    started: Instant,
}

impl Prepared {
    /// The joint trajectory of batch row `r` (steps x dof, chain order).
    pub fn row_joints(&self, r: usize) -> &[f64] {
        let (g, b) = self.rows_index[r];
        self.outcomes[g]
            .branches
            .iter()
            .find(|(i, _)| *i == b)
            .map(|(_, q)| q.as_slice())
            .unwrap_or(&[])
    }
}

/// Run IK and pack the batch (resampling when the scene asks and the rule fails).
/// Refuses, before any of it, a run whose memory estimate is above the budget.
pub fn prepare(scene: &Scene, opts: &SweepOptions) -> Result<Prepared> {
    prepare_with(scene, opts, None)
}

/// [`prepare`], or with `groups` each group of grasps scored right after its IK
/// ([`in_groups`]): its batch then has no poses.
fn prepare_with(
    scene: &Scene,
    opts: &SweepOptions,
    groups: Option<&in_groups::InGroups>,
) -> Result<Prepared> {
    let budget = crate::memory::budget(opts.max_memory);
    let estimate = |samples: usize| match groups {
        Some(_) => scene.memory_estimate_in_groups(opts, samples),
        None => scene.memory_estimate(opts, samples),
    };
    estimate(scene.trajectory.len()).check(budget)?;
    let started = Instant::now();
    let mut timing = IndexMap::new();
    let mut warnings = scene.warnings.clone();
    let mut traj = scene.trajectory.clone();
    let smallest = scene
        .obstacles
        .iter()
        .map(|o| o.min_dimension)
        .fold(f64::INFINITY, f64::min);

    // the hand at each grasp, open to the grasp's width, against the obstacles
    let hand_blocked: Vec<Option<String>> = match &scene.gripper {
        Some(_) => {
            let planes: Vec<Vec<[f64; 4]>> =
                scene.obstacles.iter().map(|o| o.planes.clone()).collect();
            let shapes = crate::verdict::obstacle_shapes(scene, &planes)?;
            (0..scene.grasps.len())
                .into_par_iter()
                .map(|g| crate::verdict::hand_at_grasp(scene, &shapes, g))
                .collect()
        }
        None => vec![None; scene.grasps.len()],
    };
    let (outcomes, batch, rows_index) = loop {
        let t = Instant::now();
        let steps = scene.steps(traj.len());
        let pass = match groups {
            Some(g) => Some(g.pass(scene, steps)?),
            None => None,
        };
        // one branch: a slot per grasp, filled by the IK itself (see `pack`)
        let mut slots = (scene.branches <= 1 && pass.is_none()).then(|| {
            let mut b = Batch::zeros(
                scene.grasps.len(),
                steps,
                scene.body_points.sphere_table(scene.chain.dof()),
            );
            crate::memory::populate(&mut b.poses);
            b
        });
        let check = scene.sampling_check && smallest.is_finite();
        let outcomes = solve_ik(
            scene,
            &traj,
            opts,
            &hand_blocked,
            slots.as_mut(),
            pass.as_ref(),
            check,
        );
        *timing.entry("ik".to_string()).or_insert(0.0) += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let rows: Vec<(usize, &[f64])> = outcomes
            .iter()
            .enumerate()
            .flat_map(|(g, o)| o.branches.iter().map(move |(_, q)| (g, q.as_slice())))
            .collect();
        let captured: Vec<Option<f32>> = outcomes
            .iter()
            .map(|o| o.captured.then_some(o.moved))
            .collect();
        let (batch, moved) = match &pass {
            Some(p) => p.finish(&outcomes, rows.len(), check),
            None => pack(scene, &rows, &captured, slots, steps, check),
        };
        *timing.entry("pack".to_string()).or_insert(0.0) += t.elapsed().as_secs_f64();
        let rows_index: Vec<(usize, usize)> = outcomes
            .iter()
            .enumerate()
            .flat_map(|(g, o)| o.branches.iter().map(move |(b, _)| (g, *b)))
            .collect();
        // every grasp lost, some to jumps between samples: a jump at coarse sampling is
        // no evidence of infeasibility, so refine (when asked) and solve again
        let first_pass = traj.len() == scene.trajectory.len();
        if batch.rows == 0
            && scene.sampling_check
            && let Some(r) = outcomes
                .iter()
                .filter_map(|o| o.jump)
                .max_by(|a, b| a.total_cmp(b))
        {
            let factor = (r.ceil() as usize).clamp(2, crate::scene::MAX_RESAMPLE);
            let wanted = (traj.len() - 1) * factor + 1;
            let fits =
                estimate(wanted).check(budget).is_ok() && wanted <= crate::scene::MAX_SAMPLES;
            if scene.resample && first_pass && fits {
                warnings.push(format!(
                    "sampling: every grasp failed IK, some by joint jumps between samples (up to {r:.1}x the bound), which coarse sampling can cause; resampled {} -> {wanted} samples ({factor}x, [sampling] resample = true) and solved again",
                    traj.len()
                ));
                traj = refine(&traj, factor);
                continue;
            }
            warnings.push(format!(
                "sampling: every grasp failed IK, some by joint jumps between samples (up to {r:.1}x the bound): a jump at coarse sampling is not evidence of infeasibility; {}",
                if scene.resample && !first_pass {
                    "this is after resampling once".to_string()
                } else if scene.resample {
                    format!("resampling to {wanted} samples would not fit (memory or the sample cap)")
                } else {
                    format!("try about {wanted} samples, or [sampling] resample = true")
                }
            ));
        }
        if check && batch.rows > 0 {
            let m = moved;
            if m > smallest {
                let factor = (m / smallest).floor() as usize + 1;
                let wanted = (traj.len() - 1) * factor + 1;
                let fits = estimate(wanted).check(budget).err().map(|e| e.to_string());
                let cap = crate::scene::MAX_RESAMPLE;
                if scene.resample
                    && first_pass
                    && factor <= cap
                    && wanted <= crate::scene::MAX_SAMPLES
                    && fits.is_none()
                {
                    warnings.push(format!(
                        "sampling: a body point moved {m:.4} m between samples, more than the smallest obstacle dimension {smallest:.4} m; resampled {} -> {wanted} samples ({factor}x, [sampling] resample = true)",
                        traj.len(),
                    ));
                    traj = refine(&traj, factor);
                    continue;
                }
                let why = if !scene.resample {
                    format!("use about {wanted} samples, or [sampling] resample = true")
                } else if !first_pass {
                    format!(
                        "this is after resampling {} -> {} samples once; resampling runs once, so give trajectory.samples = {wanted} or more",
                        scene.trajectory.len(),
                        traj.len()
                    )
                } else if factor > cap {
                    format!(
                        "not resampled: it needs {factor}x, past the cap of {cap}x; give trajectory.samples = {wanted} or more, or a slower motion"
                    )
                } else if wanted > crate::scene::MAX_SAMPLES {
                    format!(
                        "not resampled: {wanted} samples is past the cap of {}",
                        crate::scene::MAX_SAMPLES
                    )
                } else {
                    format!("not resampled: {}", fits.unwrap_or_default())
                };
                warnings.push(format!(
                    "sampling: a body point moves {m:.4} m between samples, more than the smallest obstacle dimension {smallest:.4} m: a collision can fall between samples ({why})"
                ));
            }
        }
        break (outcomes, batch, rows_index);
    };
    Ok(Prepared {
        trajectory: traj,
        outcomes,
        batch: Arc::new(batch),
        rows_index,
        timing,
        warnings,
        started,
    })
}

/// Whether branch row `a` beats `b`, the best of its grasp so far in branch order:
/// a lower cost (so ties keep the lower branch). The one rule for the best branch.
fn beats(a: &RowCost, b: &RowCost) -> bool {
    a.cost < b.cost
}

/// The best of one grasp's branch rows `costs`, in branch order ([`best_rows`]'s rule).
pub(crate) fn best_branch(costs: &[RowCost]) -> Option<usize> {
    (0..costs.len()).reduce(|b, r| if beats(&costs[r], &costs[b]) { r } else { b })
}

/// For each grasp, the batch row of its best branch (lowest cost; ties: lower branch).
pub fn best_rows(
    n_grasps: usize,
    rows_index: &[(usize, usize)],
    costs: &[RowCost],
) -> Vec<Option<usize>> {
    let mut best: Vec<Option<usize>> = vec![None; n_grasps];
    for (r, (g, _)) in rows_index.iter().enumerate() {
        if best[*g].is_none_or(|b| beats(&costs[r], &costs[b])) {
            best[*g] = Some(r);
        }
    }
    best
}

/// The first of [`ranking`], by one scan instead of a sort: what a live frame needs.
pub fn best_grasp(best: &[Option<usize>], costs: &[RowCost]) -> Option<usize> {
    let mut top: Option<(f64, usize)> = None;
    for (g, r) in best.iter().enumerate() {
        if let Some(r) = r {
            let c = costs[*r].cost;
            // strictly lower wins: ties keep the lower index, as the ranking's sort does
            if top.is_none_or(|(t, _)| c.total_cmp(&t).is_lt()) {
                top = Some((c, g));
            }
        }
    }
    top.map(|t| t.1)
}

/// Feasible grasps, best first (ties by index).
pub fn ranking(best: &[Option<usize>], costs: &[RowCost]) -> Vec<usize> {
    let mut order: Vec<usize> = (0..best.len()).filter(|g| best[*g].is_some()).collect();
    let cost = |g: usize| best[g].map(|r| costs[r].cost).unwrap_or(f64::INFINITY);
    order.sort_by(|a, b| cost(*a).total_cmp(&cost(*b)).then(a.cmp(b)));
    order
}

/// Run the sweep on `scene` with `backend`.
pub fn run(
    scene: &Scene,
    backend: &mut dyn CostBackend,
    opts: &SweepOptions,
) -> Result<SweepReport> {
    run_with_trajectory(scene, backend, opts).map(|(report, _)| report)
}

/// [`run`], and the trajectory (`world_from_object` at every sample) as used, after
/// any resampling. On the fast CPU backend each group of grasps is scored right after
/// its IK ([`in_groups`]; see [`Scoring`]); elsewhere the batch is packed, then scored:
/// the same results either way.
pub fn run_with_trajectory(
    scene: &Scene,
    backend: &mut dyn CostBackend,
    opts: &SweepOptions,
) -> Result<(SweepReport, Vec<crate::robot::Pose>)> {
    let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
    if let Some(isa) = backend.scores_in_groups()
        && scores_in_groups(scene, opts)
    {
        return in_groups::run(scene, isa, backend.name(), &planes, opts);
    }
    let prepared = prepare(scene, opts)?;
    let report = score(scene, &prepared, backend, &planes, opts)?;
    Ok((report, prepared.trajectory))
}

/// Whether a sweep of `scene` with `opts`, on a backend that can, is scored in groups
/// ([`Scoring`]).
pub fn scores_in_groups(scene: &Scene, opts: &SweepOptions) -> bool {
    match opts.scoring {
        Scoring::InGroups => true,
        Scoring::Batch => false,
        Scoring::Auto => {
            let groups = scene.grasps.len().div_ceil(crate::math::real::LANES);
            let samples = scene.trajectory.len();
            groups >= GROUPS_PER_THREAD * rayon::current_num_threads()
                || scene
                    .memory_estimate(opts, samples)
                    .check(crate::memory::budget(opts.max_memory))
                    .is_err()
        }
    }
}

/// The scene's obstacles at `planes` (one list per scene obstacle, in scene order),
/// packed for the backends with their allowed contacts' skips.
fn packed_obstacles(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Result<PackedObstacles> {
    if planes.len() != scene.obstacles.len() {
        return Err(crate::Error::Invalid(format!(
            "{} plane lists for the scene's {} obstacles",
            planes.len(),
            scene.obstacles.len()
        )));
    }
    Ok(PackedObstacles::new(planes.iter().map(|p| p.as_slice())).with_skips(&scene.point_skips))
}

/// Score a prepared sweep against obstacle planes (world frame, one list per scene
/// obstacle, in scene order) and report.
pub fn score(
    scene: &Scene,
    prepared: &Prepared,
    backend: &mut dyn CostBackend,
    planes: &[Vec<[f64; 4]>],
    opts: &SweepOptions,
) -> Result<SweepReport> {
    let packed = packed_obstacles(scene, planes)?;
    let obstacles = &packed;
    let mut timing = prepared.timing.clone();
    let mut warnings = prepared.warnings.clone();
    let batch = prepared.batch.clone();
    let t = Instant::now();

    let params = CostParams {
        delta: scene.delta,
        profile: opts.profile,
    };
    let n_rows = batch.rows;
    let mut backend_name = backend.name();
    let mut costs: Vec<RowCost> = if n_rows == 0 {
        Vec::new()
    } else {
        match backend.evaluate(batch.clone(), obstacles, &params) {
            Ok(c) => c,
            Err(e) if opts.cpu_fallback => {
                let mut cpu = crate::cost::cpu::CpuBackend::new();
                warnings.push(format!("{e}; scored on the CPU instead"));
                backend_name = cpu.name();
                cpu.evaluate(batch.clone(), obstacles, &params)?
            }
            Err(e) => return Err(e),
        }
    };
    if costs.len() != n_rows {
        return Err(crate::Error::Backend(format!(
            "{} returned {} rows for {n_rows}",
            backend.name(),
            costs.len()
        )));
    }
    check_finite(scene, prepared, &costs, &backend_name)?;
    timing.insert("cost".into(), t.elapsed().as_secs_f64());
    let t = Instant::now();
    refine_verdicts(scene, prepared, planes, obstacles, &mut costs)?;
    timing.insert("narrow".into(), t.elapsed().as_secs_f64());
    report(
        scene,
        prepared,
        planes,
        costs,
        backend_name,
        timing,
        warnings,
        opts,
    )
}

/// A feasible grasp always gets a finite cost: a backend that gave another is an error.
fn check_finite(
    scene: &Scene,
    prepared: &Prepared,
    costs: &[RowCost],
    backend_name: &str,
) -> Result<()> {
    match costs.iter().position(|c| !c.cost.is_finite()) {
        Some(r) => Err(crate::Error::Backend(format!(
            "{backend_name} gave a non-finite cost ({}) for grasp {} '{}'; nothing was written",
            costs[r].cost,
            crate::numbering::number(prepared.rows_index[r].0),
            scene.grasps[prepared.rows_index[r].0].name
        ))),
        None => Ok(()),
    }
}

/// The report of a prepared sweep whose rows have their exact verdicts (`costs`, one
/// per batch row), scored by `backend_name`.
#[allow(clippy::too_many_arguments)]
fn report(
    scene: &Scene,
    prepared: &Prepared,
    planes: &[Vec<[f64; 4]>],
    costs: Vec<RowCost>,
    backend_name: String,
    mut timing: IndexMap<String, f64>,
    warnings: Vec<String>,
    opts: &SweepOptions,
) -> Result<SweepReport> {
    let outcomes = &prepared.outcomes;
    let rows_index = &prepared.rows_index;
    let steps = prepared.batch.steps;
    let t = Instant::now();
    let n_dof = scene.chain.dof();
    let best_row = best_rows(scene.grasps.len(), rows_index, &costs);
    let base_from_world = scene.world_from_base.inverse();
    let targets_of = |g: usize| -> Option<Vec<[f64; 7]>> {
        opts.emit_targets.then(|| {
            scene
                .tcp_targets(&prepared.trajectory, g)
                .iter()
                .map(|w| {
                    let t = base_from_world * w;
                    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&t.rotation);
                    let v = t.translation.vector;
                    [v.x, v.y, v.z, q.i, q.j, q.k, q.w]
                })
                .collect()
        })
    };
    let grasps: Vec<GraspResult> = scene
        .grasps
        .iter()
        .enumerate()
        .map(|(g, grasp)| {
            let o = &outcomes[g];
            match best_row[g] {
                None => GraspResult {
                    index: g,
                    name: grasp.name.clone(),
                    cost: None,
                    mean_cost: None,
                    feasible: false,
                    infeasible_reason: o.failure.clone(),
                    collision_free: None,
                    colliding_samples: None,
                    min_clearance: None,
                    first_collision: None,
                    branch: None,
                    feasible_branches: 0,
                    profile: None,
                    joints: None,
                    targets: targets_of(g),
                },
                Some(r) => {
                    let c = &costs[r];
                    let branch = rows_index[r].1;
                    GraspResult {
                        index: g,
                        name: grasp.name.clone(),
                        cost: Some(c.cost),
                        mean_cost: Some(c.cost / steps.max(1) as f64),
                        feasible: true,
                        infeasible_reason: None,
                        collision_free: Some(c.colliding_samples == 0),
                        colliding_samples: Some(c.colliding_samples),
                        min_clearance: c.min_clearance.is_finite().then_some(c.min_clearance),
                        first_collision: c.first_collision.map(|f| FirstCollision {
                            step: f.step as usize,
                            phase: match scene.phase(f.step as usize, prepared.trajectory.len()) {
                                crate::scene::Phase::Approach(_) => "approach",
                                crate::scene::Phase::Trajectory(_) => "trajectory",
                                crate::scene::Phase::Retreat(_) => "retreat",
                            }
                            .into(),
                            phase_step: match scene
                                .phase(f.step as usize, prepared.trajectory.len())
                            {
                                crate::scene::Phase::Approach(k)
                                | crate::scene::Phase::Trajectory(k)
                                | crate::scene::Phase::Retreat(k) => k,
                            },
                            body_point: f.point as usize,
                            link: scene.body_points.points[f.point as usize].link.clone(),
                            obstacle: scene.obstacles[f.obstacle as usize].name.clone(),
                        }),
                        branch: Some(branch),
                        feasible_branches: o.branches.len(),
                        profile: c.profile.clone(),
                        joints: opts.emit_joints.then(|| {
                            let q = &o
                                .branches
                                .iter()
                                .find(|(b, _)| *b == branch)
                                .map(|(_, q)| q.as_slice())
                                .unwrap_or(&[]);
                            q.chunks(n_dof).map(|s| s.to_vec()).collect()
                        }),
                        targets: targets_of(g),
                    }
                }
            }
        })
        .collect();
    let ranking = ranking(&best_row, &costs);
    timing.insert("rank".into(), t.elapsed().as_secs_f64());
    timing.insert("total".into(), prepared.started.elapsed().as_secs_f64());

    Ok(SweepReport {
        best: ranking.first().copied(),
        ranking,
        grasps,
        robot: RobotInfo {
            urdf: scene.urdf.display().to_string(),
            base: scene.chain.base.clone(),
            tip: scene.chain.tip.clone(),
            world_from_base: pose_to_matrix(&scene.world_from_base),
        },
        obstacles: scene
            .obstacles
            .iter()
            .zip(planes)
            .map(|(o, p)| ObstacleInfo {
                name: o.name.clone(),
                group: o.group.clone(),
                planes: p.clone(),
            })
            .collect(),
        mesh_sources: scene.mesh_sources.clone(),
        allowed_contacts: scene
            .allowed_contacts
            .iter()
            .map(|(o, l)| AllowedContact {
                obstacle: o.clone(),
                links: l.clone(),
            })
            .collect(),
        backend: backend_name,
        samples: steps,
        body_points: scene.body_points.len(),
        delta: scene.delta,
        warnings,
        timing,
    })
}

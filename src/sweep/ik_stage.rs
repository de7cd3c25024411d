//! The IK stage: every grasp's joint trajectories along the motion (rayon, in groups
//! of lanes), or the reason it has none.

use std::time::Instant;

use rayon::prelude::*;

use super::pack::world_poses;
use super::{SweepOptions, in_groups};
use crate::batch::{Batch, PackedPose};
use crate::cost::RowCost;
use crate::ik::{self, IkData};
use crate::scene::Scene;

/// Joint trajectories of every grasp: feasible branches, or the reason none is.
pub(crate) struct IkOutcome {
    pub(super) branches: Vec<(usize, Vec<f64>)>,
    /// The grasp's slot of the batch already holds its one row's poses (taken from the
    /// IK's own FK while tracking).
    pub(super) captured: bool,
    pub(super) failure: Option<String>,
    /// When the failure was a joint jump beyond the continuity bound: how many times
    /// the bound the jump was (a verdict that depends on the sampling).
    pub(super) jump: Option<f64>,
    /// For a captured row, when the sampling rule is checked: its largest sphere
    /// displacement between samples ([`crate::cost::cpu::MoveBound::row`], m, before
    /// rounding up), taken right after its group's IK while the poses are in cache.
    pub(super) moved: f32,
    /// In a sweep scored group by group, when the sampling rule is checked: each
    /// branch row's largest sphere displacement, as `moved` (empty otherwise).
    pub(super) branch_moves: Vec<f32>,
    /// In a sweep scored group by group ([`in_groups`]): its rows' costs and exact
    /// verdicts (one per branch), taken right after its group's IK.
    pub(super) scored: Vec<RowCost>,
}

/// How many times the continuity bound a failure's jump is, when it is one.
pub(super) fn jump_ratio(f: &ik::TrajectoryFailure) -> Option<f64> {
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
pub(super) fn failure_text(scene: &Scene, samples: usize, f: &ik::TrajectoryFailure) -> String {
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
pub(super) fn solve_ik(
    scene: &Scene,
    traj: &[crate::robot::Pose],
    opts: &SweepOptions,
    hand_blocked: &[Option<String>],
    slots: Option<&mut Batch>,
    pass: Option<&in_groups::GroupPass>,
    moves: bool,
) -> Vec<IkOutcome> {
    let base_from_world = scene.world_from_base.inverse();
    let bar = (opts.progress && scene.grasps.len() >= 200)
        .then(|| {
            crate::progress::bar(
                scene.grasps.len(),
                "IK {bar:40} {pos}/{len} grasps {elapsed}/{eta}",
            )
        })
        .flatten();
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
pub(super) fn blocked_outcome(why: &str) -> IkOutcome {
    IkOutcome {
        branches: vec![],
        captured: false,
        failure: Some(why.to_string()),
        jump: None,
        moved: 0.0,
        branch_moves: Vec::new(),
        scored: Vec::new(),
    }
}

/// One branch per grasp, a group of grasps at once (blocked ones have no targets):
/// each slot of the batch (`frames` poses a step) takes its grasp's world-frame poses
/// from the IK's converged FK, as each sample is solved.
pub(super) fn one_branch(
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
                    branch_moves: Vec::new(),
                    scored: Vec::new(),
                },
                Err(e) => IkOutcome {
                    branches: vec![],
                    captured: false,
                    failure: Some(failure_text(scene, traj.len(), &e)),
                    jump: jump_ratio(&e),
                    moved: 0.0,
                    branch_moves: Vec::new(),
                    scored: Vec::new(),
                },
            }
        })
        .collect()
}

/// Several IK branches of each grasp of a group (blocked ones have no targets), scored
/// by the best; the group's branches are followed side by side in vector lanes.
pub(super) fn branches(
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
pub(super) fn branch_outcome(
    scene: &Scene,
    traj: &[crate::robot::Pose],
    bs: Vec<ik::Branch>,
) -> IkOutcome {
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
        branch_moves: Vec::new(),
        scored: Vec::new(),
    }
}

/// A joint trajectory with a non-finite value never reaches the cost: a feasible
/// grasp always gets a finite cost.
pub(super) fn finite_only(mut outcome: IkOutcome) -> IkOutcome {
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

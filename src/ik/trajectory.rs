//! Trajectory IK (paper eq. 7): each sample warm-started from the previous one, with a
//! continuity bound and null-space redundancy resolution; and IK branches.
//!
//! Redundancy: each sample starts from a first-order prediction of the last two
//! samples and takes minimum-norm LM steps from it, so the arm stays near its previous
//! motion (smooth, no wandering along the self-motion manifold). In the first step a
//! secondary motion `z` away from joint limits, active only in the outer tenth of a
//! joint's range, is projected into the task's (damped) null space, `dq += z - J# J z`.

use super::IkParams;
use super::data::{IkData, random_within_limits};
use super::follow::{
    FrameSink, StepFailure, TrajectoryFailure, TrajectoryResult, at_limit_joint, follow_with,
};
use super::solve::solve;
use crate::rng::Rng;
use crate::robot::{Chain, Pose};

/// One IK branch of a grasp: a distinct first-pose solution followed along the trajectory.
#[derive(Debug, Clone, PartialEq)]
pub struct Branch {
    /// The first-pose solution this branch starts from.
    pub q0: Vec<f64>,
    /// The joint trajectory or the first failure.
    pub trajectory: TrajectoryResult,
}

/// Solve a whole trajectory. Sample 0 is solved from `seed` (with restarts); each later
/// sample is warm-started from the one before, within `max_joint_step`.
pub fn solve_trajectory(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    seed: &[f64],
    data: &mut IkData,
) -> TrajectoryResult {
    solve_trajectory_with(chain, p, targets, seed, data, None).0
}

/// As [`solve_trajectory`], handing `sink` (when given) the chain's moving frames
/// (`base_from_moving`, the FK the converged IK step already computed) at every sample
/// of the path it returns, in step order. Returns `true` beside the path when `sink`
/// saw the whole of it; `false` when the path came from the global search (`sink` then
/// saw only the tracker's lost attempt and its calls are to be dropped).
pub fn solve_trajectory_with(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    seed: &[f64],
    data: &mut IkData,
    sink: Option<FrameSink>,
) -> (TrajectoryResult, bool) {
    let Some(first) = targets.first() else {
        return (Ok(Vec::new()), true);
    };
    if let Some(f) = proved_out_of_reach(chain, p, targets, PROBE_STRIDE, data) {
        return (Err(f), false);
    }
    let q0 = match first_pose(chain, p, first, seed, data) {
        Ok(q0) => q0,
        Err(f) => return (Err(f), false),
    };
    match follow_with(chain, p, targets, &q0, data, sink) {
        Ok(q) => (Ok(q), true),
        Err(f) => (rescue(chain, p, targets, &q0, f, data), false),
    }
}

/// Sample 0 solved from `seed` with restarts, or why not.
fn first_pose(
    chain: &Chain,
    p: &IkParams,
    first: &Pose,
    seed: &[f64],
    data: &mut IkData,
) -> Result<Vec<f64>, TrajectoryFailure> {
    let r = solve(chain, p, first, seed, data);
    if r.converged {
        return Ok(r.q);
    }
    let reason = match at_limit_joint(chain, &r.q) {
        Some(joint) => StepFailure::JointLimit { joint },
        None => StepFailure::Unreachable {
            position_error: r.position_error,
            rotation_error: r.rotation_error,
        },
    };
    Err(TrajectoryFailure { step: 0, reason })
}

/// [`solve_trajectory_with`] for several grasps at once (`targets[l]` for lane `l`),
/// tracked side by side in vector lanes ([`super::follow_lanes`], at most
/// [`crate::math::real::LANES`] a call); each result, and what the sink sees of it, is
/// the one `solve_trajectory_with` gives for that grasp alone.
pub fn solve_trajectories_with(
    chain: &Chain,
    p: &IkParams,
    targets: &[&[Pose]],
    seed: &[f64],
    data: &mut IkData,
    sink: Option<super::LaneSink>,
) -> Vec<(TrajectoryResult, bool)> {
    let mut out: Vec<Option<(TrajectoryResult, bool)>> = vec![None; targets.len()];
    let mut open = Vec::new();
    for (l, t) in targets.iter().enumerate() {
        if t.is_empty() {
            out[l] = Some((Ok(Vec::new()), true));
            continue;
        }
        if let Some(f) = proved_out_of_reach(chain, p, t, PROBE_STRIDE, data) {
            out[l] = Some((Err(f), false));
            continue;
        }
        open.push(l);
    }
    // the first poses' attempts from the seed side by side; a pose that attempt does
    // not settle is solved alone, restarts and all (the same result either way)
    let firsts: Vec<&Pose> = open.iter().map(|&l| &targets[l][0]).collect();
    let seeded: Vec<Option<Vec<f64>>> = firsts
        .chunks(crate::math::real::LANES)
        .flat_map(|c| match c.len() {
            1 => vec![None],
            _ => super::lanes::seed_attempts(chain, p, c, seed, data),
        })
        .collect();
    let mut group = Vec::new();
    let mut starts = Vec::new();
    for ((&l, first), q0) in open.iter().zip(&firsts).zip(seeded) {
        match q0.map_or_else(|| first_pose(chain, p, first, seed, data), Ok) {
            Ok(q0) => {
                group.push(l);
                starts.push(q0);
            }
            Err(f) => out[l] = Some((Err(f), false)),
        }
    }
    let lane_targets: Vec<&[Pose]> = group.iter().map(|&l| targets[l]).collect();
    let lane_q0: Vec<&[f64]> = starts.iter().map(|q| q.as_slice()).collect();
    let results = match sink {
        Some(sink) => {
            let mut inner = |g: usize, k: usize, m: super::Moving<'_>| sink(group[g], k, m);
            super::follow_lanes(chain, p, &lane_targets, &lane_q0, data, Some(&mut inner))
        }
        None => super::follow_lanes(chain, p, &lane_targets, &lane_q0, data, None),
    };
    for ((&l, q0), r) in group.iter().zip(&starts).zip(results) {
        out[l] = Some(match r {
            Ok(q) => (Ok(q), true),
            Err(f) => (rescue(chain, p, targets[l], q0, f, data), false),
        });
    }
    out.into_iter()
        .map(|r| r.expect("every lane has a result"))
        .collect()
}

/// Every how many samples a trajectory is probed with the reach bound before it is
/// solved (and its last sample): a few proofs a grasp, against the whole budget of a
/// search for a trajectory that has none. Every sample is checked once tracking fails.
const PROBE_STRIDE: usize = 8;

/// The first sample that the chain's closed form proves out of reach
/// ([`super::solve::reach_gap`]) as the trajectory's failure, when one of the samples
/// probed (every `stride`-th and the last) is: then every sample is checked, so the
/// failure is the first proved sample whatever the stride.
fn proved_out_of_reach(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    stride: usize,
    data: &mut IkData,
) -> Option<TrajectoryFailure> {
    if !p.reach_bound || targets.is_empty() {
        return None;
    }
    let last = targets.len() - 1;
    let mut probed = (0..targets.len()).step_by(stride.max(1)).chain([last]);
    let gap = |k: usize, data: &mut IkData| super::solve::reach_gap(chain, p, &targets[k], data);
    if !probed.any(|k| gap(k, data).is_some()) {
        return None;
    }
    (0..targets.len()).find_map(|k| {
        gap(k, data).map(|gap| TrajectoryFailure {
            step: k,
            reason: StepFailure::OutOfReach { gap },
        })
    })
}

/// Where tracking failed: search the whole self-motion (see `search.rs`) for a path,
/// nearest `hint` first; without one, the tracker's failure with what was searched.
fn rescue(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    hint: &[f64],
    failure: TrajectoryFailure,
    data: &mut IkData,
) -> TrajectoryResult {
    // a sample the closed form proves out of reach: no path exists, no search
    if let Some(f) = proved_out_of_reach(chain, p, targets, 1, data) {
        return Err(f);
    }
    let Some(sp) = &p.search else {
        return Err(failure);
    };
    super::search::search_path(chain, p, sp, targets, hint, data).map_err(|searched| {
        TrajectoryFailure {
            step: failure.step,
            reason: StepFailure::NoPath {
                tracker: Box::new(failure.reason),
                searched: searched.to_string(),
            },
        }
    })
}

/// Up to `n` distinct IK branches for `targets[0]` (different elbow / redundancy
/// choices), each followed along the trajectory. Branch 0 starts from `seed`; the
/// others from seeded random restarts. Solutions count as distinct when some joint
/// differs by more than 0.5 rad. Deterministic for a given `p.seed`.
pub fn solve_branches(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    seed: &[f64],
    n: usize,
    data: &mut IkData,
) -> Vec<Branch> {
    solve_branches_of(chain, p, &[targets], seed, n, data)
        .pop()
        .unwrap_or_default()
}

/// [`solve_branches`] of several grasps at once (`targets`: one trajectory each, all of
/// the same length): the branches of all of them are followed side by side in vector
/// lanes, full groups of [`crate::math::real::LANES`] rather than one grasp's few, each
/// branch as [`solve_branches`] of its grasp alone gives it.
pub fn solve_branches_of(
    chain: &Chain,
    p: &IkParams,
    targets: &[&[Pose]],
    seed: &[f64],
    n: usize,
    data: &mut IkData,
) -> Vec<Vec<Branch>> {
    // each grasp's first-pose solutions, or its whole answer when it has none
    let starts: Vec<Result<Vec<Vec<f64>>, Vec<Branch>>> = targets
        .iter()
        .map(|t| branch_starts(chain, p, t, seed, n, data))
        .collect();
    let mut out: Vec<Vec<Branch>> = starts
        .iter()
        .map(|s| s.as_ref().err().cloned().unwrap_or_default())
        .collect();
    // every grasp's branches side by side in vector lanes, each as `follow` gives it
    let jobs: Vec<(usize, &[f64])> = starts
        .iter()
        .enumerate()
        .filter_map(|(g, s)| s.as_ref().ok().map(|s| (g, s)))
        .flat_map(|(g, s)| s.iter().map(move |q| (g, q.as_slice())))
        .collect();
    for group in jobs.chunks(crate::math::real::LANES) {
        let lane_targets: Vec<&[Pose]> = group.iter().map(|(g, _)| targets[*g]).collect();
        let q0: Vec<&[f64]> = group.iter().map(|(_, q)| *q).collect();
        let results = super::follow_lanes(chain, p, &lane_targets, &q0, data, None);
        for ((g, q0), trajectory) in group.iter().zip(results) {
            out[*g].push(Branch {
                q0: q0.to_vec(),
                trajectory,
            });
        }
    }
    // a grasp whose every branch lost: the search decides, once for the grasp
    for (g, branches) in out.iter_mut().enumerate() {
        if starts[g].is_ok()
            && branches.iter().all(|b| b.trajectory.is_err())
            && let Some(Err(f)) = branches.first().map(|b| b.trajectory.clone())
        {
            let hint = branches[0].q0.clone();
            match rescue(chain, p, targets[g], &hint, f, data) {
                Ok(q) => branches.push(Branch {
                    q0: q[..chain.dof()].to_vec(),
                    trajectory: Ok(q),
                }),
                Err(e) => branches[0].trajectory = Err(e),
            }
        }
    }
    out
}

/// The distinct first-pose solutions [`solve_branches`] follows (at least one), or,
/// when there are none, its whole answer: the first pose's failure.
fn branch_starts(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    seed: &[f64],
    n: usize,
    data: &mut IkData,
) -> Result<Vec<Vec<f64>>, Vec<Branch>> {
    let Some(first) = targets.first() else {
        return Err(Vec::new());
    };
    if let Some(f) = proved_out_of_reach(chain, p, targets, PROBE_STRIDE, data) {
        return Err(vec![Branch {
            q0: seed.to_vec(),
            trajectory: Err(f),
        }]);
    }
    let mut starts: Vec<Vec<f64>> = Vec::new();
    let mut rng = Rng::new(p.seed ^ 0x5EED_B4A4_C4E5);
    let tries = 8 * n.max(1);
    // a planar arm's pose has at most so many solutions: once the search holds them
    // all, no further try can add one
    let most = super::data::planar_solution_bound(chain, p, first, data).unwrap_or(usize::MAX);
    let mut cold = p.clone();
    for t in 0..tries {
        if starts.len() >= n.min(most) {
            break;
        }
        let s: Vec<f64> = if t == 0 {
            seed.to_vec()
        } else {
            let mut q = vec![0.0; chain.dof()];
            random_within_limits(chain, &mut rng, &mut q);
            q
        };
        cold.seed = rng.next_u64();
        // when the first try, with the whole restart budget, fails, the first pose is
        // out of reach for every branch: no more tries
        let r = solve(chain, &cold, first, &s, data);
        if t == 0 && !r.converged {
            break;
        }
        if r.converged
            && !starts
                .iter()
                .any(|o| o.iter().zip(&r.q).all(|(a, b)| (a - b).abs() <= 0.5))
        {
            starts.push(r.q);
        }
    }
    if starts.is_empty() {
        // report the failure of the first pose through the normal path
        return Err(vec![Branch {
            q0: seed.to_vec(),
            trajectory: solve_trajectory(chain, p, targets, seed, data),
        }]);
    }
    Ok(starts)
}

//! The path search behind "infeasible": when the local tracker fails, look for a
//! continuous joint path over the whole self-motion of the arm before giving up.
//!
//! Layers of solutions, one per trajectory sample (as ROS-Industrial's Descartes
//! does): the arm's redundancy is sampled by fixing one *free* joint (the last one: q7
//! on the Panda, the parameter of He & Liu's analytic IK) on a grid over its range, and
//! for each grid value every solution family of the rest of the arm is a node. Two
//! nodes of consecutive samples are linked when every joint moves by at most
//! `max_joint_step` and both lie inside the limits. A depth-first search from every
//! family of the first sample (nearest the tracker's start first) descends into the
//! first successor that works: the free-joint step, then the grid values nearest the
//! node's own. Nodes are made lazily, by warm-started LM from their parent, and each
//! one is explored once (a node that led nowhere leads nowhere from any parent;
//! solutions within `same_node` count as one, so the search is exhaustive up to that).
//! When it finds nothing, it searches again from the last sample backwards. Arms
//! without redundancy (6 dof, full pose) have finitely many families, all tried.
//! The search changes no verdict the tracker reaches: it runs only where it fails.
//!
//! On a chain with a closed form ([`super::PandaIk`]: the Panda, full-pose tasks) the
//! nodes are its solutions instead of LM's: every family of a grid value at once, a
//! successor as the solution nearest its parent. Same graph, exact nodes, no restarts.

use super::IkParams;
use super::data::{IkData, sqrt_weights};
use super::self_motion::{SearchFailure, SearchParams, inside, max_step, search_once};
use crate::robot::{Chain, Pose};

/// Search a continuous joint path through `targets` (base frame); `hint` orders the
/// first-sample families (nearest first). Returns the path, sample-major and
/// flattened, or what was searched. Where the search from the first sample finds
/// none, it searches again from the last sample backwards (the same graph, made from
/// the other end: nodes stand for their neighbours within `same_node`, so the two
/// passes are not the same search).
pub fn search_path(
    chain: &Chain,
    p: &IkParams,
    sp: &SearchParams,
    targets: &[Pose],
    hint: &[f64],
    data: &mut IkData,
) -> Result<Vec<f64>, SearchFailure> {
    let failure = match search_once(chain, p, sp, targets, hint, data) {
        Ok(path) => return Ok(path),
        // a sample no value of the free joint reaches: no search from the other end
        Err((failure, true)) => return Err(failure),
        Err((failure, false)) => failure,
    };
    let n = chain.dof();
    let reversed: Vec<Pose> = targets.iter().rev().copied().collect();
    match search_once(chain, p, sp, &reversed, hint, data) {
        Ok(back) => Ok(back.chunks(n).rev().flatten().copied().collect()),
        Err((b, _)) => Err(SearchFailure {
            nodes: failure.nodes + b.nodes,
            exhausted: failure.exhausted || b.exhausted,
            ..failure
        }),
    }
}

/// Check a joint path: every sample within `tol` of its target (position m, rotation
/// rad, on the constrained axes), inside the limits, every joint step within
/// `max_joint_step`. `Err` names the first sample that breaks it.
pub fn verify_path(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    path: &[f64],
) -> Result<(), String> {
    let n = chain.dof();
    if path.len() != n * targets.len() {
        return Err(format!(
            "{} values for {} samples of {n} joints",
            path.len(),
            targets.len()
        ));
    }
    let sw = sqrt_weights(p);
    for (k, target) in targets.iter().enumerate() {
        let q = &path[k * n..(k + 1) * n];
        if !inside(chain, q) {
            return Err(format!("sample {k}: outside the joint limits"));
        }
        let (_, pe, re) = super::data::task_error(target, &chain.tip_pose(q), &sw);
        if !(pe <= p.tol_position * 1.000001 && re <= p.tol_rotation * 1.000001) {
            return Err(format!("sample {k}: pose error {pe:.2e} m, {re:.2e} rad"));
        }
        if k > 0 {
            let (j, step) = max_step(q, &path[(k - 1) * n..k * n]);
            if step > p.max_joint_step * (1.0 + 1e-12) {
                return Err(format!(
                    "sample {k}: joint {} steps {step:.4} > {}",
                    chain.dofs[j].name, p.max_joint_step
                ));
            }
        }
    }
    Ok(())
}

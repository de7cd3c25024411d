//! The narrow phase as the sweep runs it: the exact verdict of each grasp's best
//! branch, where the broad phase flagged it.

use std::time::Instant;

use rayon::prelude::*;

use super::{Prepared, best_rows};
use crate::batch::PackedObstacles;
use crate::cost::RowCost;
use crate::error::Result;
use crate::scene::Scene;

/// Replace the broad-phase verdict of every flagged row of `costs` that is its grasp's
/// best branch ([`best_rows`]: the verdict never changes which that is)
/// by the exact one, and give each of those rows its self-contact. A grasp's other branches keep the broad-phase verdict: nothing
/// reports them, so with `branches = 4` the narrow phase does one grasp's work, not four.
pub fn refine_verdicts(
    scene: &Scene,
    prepared: &Prepared,
    planes: &[Vec<[f64; 4]>],
    packed: &PackedObstacles,
    costs: &mut [RowCost],
) -> Result<crate::verdict::NarrowStats> {
    let t = Instant::now();
    let best = examined_rows(scene, prepared, costs);
    if best.is_empty() {
        return Ok(Default::default());
    }
    let narrow = crate::verdict::Narrow::new(scene, planes, packed)?;
    let mut stats = refine_on(&narrow, scene, prepared, &best, costs);
    stats.seconds = t.elapsed().as_secs_f64();
    Ok(stats)
}

/// The rows of `costs` that [`refine_verdicts`] examines: each grasp's best branch.
fn examined_rows(scene: &Scene, prepared: &Prepared, costs: &[RowCost]) -> Vec<usize> {
    best_rows(scene.grasps.len(), &prepared.rows_index, costs)
        .into_iter()
        .flatten()
        .collect()
}

/// [`refine_verdicts`] on the rows `best` (each grasp's best branch) with the narrow
/// phase already built (for the obstacles at the planes it was built for).
pub(crate) fn refine_on(
    narrow: &crate::verdict::Narrow,
    scene: &Scene,
    prepared: &Prepared,
    best: &[usize],
    costs: &mut [RowCost],
) -> crate::verdict::NarrowStats {
    let t = Instant::now();
    let mut stats = crate::verdict::NarrowStats::default();
    let batch = &prepared.batch;
    type Decided = (
        usize,
        Option<crate::verdict::RowVerdict>,
        [crate::verdict::SelfStats; 2],
    );
    let results: Vec<Decided> = best
        .par_iter()
        .map_init(
            || scene.chain.data(),
            |data, &r| {
                let (row, q) = (batch.row(r), prepared.row_joints(r));
                let v = crate::verdict::flagged(&costs[r])
                    .then(|| narrow.examine(&batch.table, row, q, data));
                // the arm against itself and the carried object: once per row,
                // whatever the obstacles
                let mut s = Default::default();
                prepared.arm_contacts[r].get_or_init(|| {
                    let path = prepared.object_path.as_ref();
                    let (hits, stats) = narrow.arm_contacts(&batch.table, row, q, data, path);
                    s = stats;
                    hits
                });
                (r, v, s)
            },
        )
        .collect();
    for (r, v, s) in results {
        if let Some(v) = v {
            v.apply(&mut costs[r], &mut stats);
        }
        if let Some(a) = prepared.arm_contacts[r].get() {
            a.apply(&mut costs[r]);
        }
        stats.add_arm(s);
    }
    stats.seconds = t.elapsed().as_secs_f64();
    stats
}

/// A joint path `q` (`steps x dof`, chain order) packed as a sweep packs its rows:
/// the row, its frames per step, and the chain data. An error when `q` is not whole
/// steps of finite joints.
fn packed_path(
    scene: &Scene,
    q: &[f64],
) -> Result<(
    Vec<crate::batch::PackedPose>,
    usize,
    crate::robot::ChainData,
)> {
    let n_dof = scene.chain.dof();
    if n_dof == 0 || !q.len().is_multiple_of(n_dof) || q.iter().any(|v| !v.is_finite()) {
        return Err(crate::error::Error::Invalid(format!(
            "a joint path of {} values is not whole steps of {n_dof} finite joints",
            q.len()
        )));
    }
    let (steps, frames) = (q.len() / n_dof, n_dof + 1);
    let mut data = scene.chain.data();
    let mut row = vec![crate::batch::PackedPose::translation([0.0; 3]); steps * frames];
    super::pose_row(scene, q, steps, &mut data, &mut row);
    Ok((row, frames, data))
}

/// The self-contact of a joint path of `scene`'s robot: `q` is `steps x dof` (chain
/// order), packed and decided as a sweep decides its rows. `None`: no checked pair of
/// links touches at any step. An error when `q` is not whole steps of finite joints.
pub fn joint_path_self_contact(scene: &Scene, q: &[f64]) -> Result<Option<crate::cost::SelfHit>> {
    let (row, frames, mut data) = packed_path(scene, q)?;
    let travel = crate::verdict::Travel::new(&row, frames, row.len() / frames);
    Ok(crate::verdict::self_contact_of_row(scene, frames, &row, q, &mut data, &travel).0)
}

/// The carried object's contact with a joint path of `scene`'s robot, decided as a
/// sweep decides its rows: `q` is `steps x dof` (chain order), `world_from_object`
/// the object's pose at each step. `None`: no link but those allowed touches it at
/// any step, or the scene carries no object. An error when `q` is not whole steps of
/// finite joints, or the poses are not one per step.
pub fn joint_path_object_contact(
    scene: &Scene,
    q: &[f64],
    world_from_object: &[crate::robot::Pose],
) -> Result<Option<crate::cost::ObjectHit>> {
    let (row, frames, mut data) = packed_path(scene, q)?;
    let steps = row.len() / frames;
    if world_from_object.len() != steps {
        return Err(crate::error::Error::Invalid(format!(
            "{} object poses for a joint path of {steps} steps: give one per step",
            world_from_object.len()
        )));
    }
    // a path through the given poses: step k at sample k
    let Some(path) = crate::verdict::ObjectPath::along(scene, world_from_object) else {
        return Ok(None);
    };
    let travel = crate::verdict::Travel::new(&row, frames, steps);
    Ok(crate::verdict::object_contact_of_row(scene, frames, &row, q, &mut data, &path, &travel).0)
}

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
/// by the exact one. A grasp's other branches keep the broad-phase verdict: nothing
/// reports them, so with `branches = 4` the narrow phase does one grasp's work, not four.
pub fn refine_verdicts(
    scene: &Scene,
    prepared: &Prepared,
    planes: &[Vec<[f64; 4]>],
    packed: &PackedObstacles,
    costs: &mut [RowCost],
) -> Result<crate::verdict::NarrowStats> {
    let t = Instant::now();
    let best = best_rows(scene.grasps.len(), &prepared.rows_index, costs);
    let rows: Vec<usize> = best
        .into_iter()
        .flatten()
        .filter(|&r| crate::verdict::flagged(&costs[r]))
        .collect();
    if rows.is_empty() {
        return Ok(crate::verdict::NarrowStats::default());
    }
    let narrow = crate::verdict::Narrow::new(scene, planes, packed)?;
    let batch = &prepared.batch;
    let results: Vec<(usize, crate::verdict::RowVerdict)> = rows
        .par_iter()
        .map_init(
            || scene.chain.data(),
            |data, &r| {
                let v = narrow.examine(&batch.table, batch.row(r), prepared.row_joints(r), data);
                (r, v)
            },
        )
        .collect();
    let mut stats = crate::verdict::NarrowStats::default();
    for (r, v) in results {
        v.apply(&mut costs[r], &mut stats);
    }
    stats.seconds = t.elapsed().as_secs_f64();
    Ok(stats)
}

//! The CPU reference backend: f64 accumulation from the same f32 inputs, rayon over rows.
//! Each file is the twin of the same-named shader stage in `shaders/`.

mod reduce_rows;
mod sample_cost;
mod transpose_poses;

use std::sync::Arc;

use rayon::prelude::*;

pub use reduce_rows::{RowReduce, reduce_row};
pub use sample_cost::{
    MARGIN, Scratch, StepCost, WideFrame, WidePlanes, sample_cost_row, widen, widen_table,
};
pub use transpose_poses::transpose_poses;

use super::{CostBackend, CostParams, RowCost, StageTiming};
use crate::batch::{Batch, PackedObstacles};
use crate::error::{Error, Result};

/// The reference backend.
#[derive(Debug, Default)]
pub struct ReferenceBackend {
    batch: Option<Arc<Batch>>,
    /// The resident batch's sphere table, widened once at load.
    table: Vec<WideFrame>,
    timing: StageTiming,
}

impl ReferenceBackend {
    pub fn new() -> Self {
        Self::default()
    }
}

/// The batch's shape must be consistent: poses for every (row, step, frame), frame
/// ranges inside the sphere list and in order.
pub(crate) fn check_batch(batch: &Batch) -> Result<()> {
    let want = batch.rows * batch.steps * batch.frames();
    if batch.poses.len() != want {
        return Err(Error::Backend(format!(
            "batch holds {} poses, its shape {} x {} x {} frames needs {want}",
            batch.poses.len(),
            batch.rows,
            batch.steps,
            batch.frames()
        )));
    }
    let mut next = 0u32;
    for (f, fr) in batch.table.frames.iter().enumerate() {
        if fr.first != next || (fr.first + fr.count) as usize > batch.table.spheres.len() {
            return Err(Error::Backend(format!(
                "frame {f}: spheres {}..{} out of order or outside the {} given",
                fr.first,
                fr.first + fr.count,
                batch.table.spheres.len()
            )));
        }
        next += fr.count;
    }
    Ok(())
}

impl CostBackend for ReferenceBackend {
    fn name(&self) -> String {
        format!(
            "reference (f64, rayon, {} threads)",
            rayon::current_num_threads()
        )
    }

    fn timing(&self) -> StageTiming {
        self.timing
    }

    fn load(&mut self, batch: Arc<Batch>) -> Result<()> {
        let t = std::time::Instant::now();
        check_batch(&batch)?;
        self.table = widen_table(&batch.table);
        self.batch = Some(batch);
        self.timing.upload_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>> {
        let batch = loaded(&self.batch, obstacles)?;
        let t = std::time::Instant::now();
        let planes = sample_cost::widen(obstacles, batch.points());
        let out: Vec<RowCost> = (0..batch.rows)
            .into_par_iter()
            .map_init(
                || (Scratch::default(), Vec::with_capacity(batch.steps)),
                |(scratch, steps): &mut (Scratch, Vec<StepCost>), r| {
                    sample_cost_row(
                        batch.row(r),
                        &self.table,
                        &planes,
                        params.delta,
                        scratch,
                        steps,
                    );
                    reduce_row(steps, planes.planes.len() as u32, params.profile)
                },
            )
            .collect();
        self.timing.kernel_s = t.elapsed().as_secs_f64();
        self.timing.readback_s = 0.0;
        Ok(out)
    }
}

/// The batch a backend loaded, checked against `obstacles` ([`check_obstacles`]); an
/// error before any load.
pub(crate) fn loaded<'b>(
    batch: &'b Option<Arc<Batch>>,
    obstacles: &PackedObstacles,
) -> Result<&'b Arc<Batch>> {
    let batch = batch
        .as_ref()
        .ok_or_else(|| Error::Backend("score called before load".into()))?;
    check_obstacles(obstacles, batch.points())?;
    Ok(batch)
}

/// Ranges must lie inside the plane list, masks inside the mask list.
pub(crate) fn check_obstacles(o: &PackedObstacles, points: usize) -> Result<()> {
    for (i, r) in o.ranges.iter().enumerate() {
        if r.mask != crate::batch::NO_MASK && r.mask as usize + points.div_ceil(32) > o.masks.len()
        {
            return Err(Error::Backend(format!(
                "obstacle {i}: skip mask at {} outside the {} mask words given",
                r.mask,
                o.masks.len()
            )));
        }
        if (r.first as usize + r.count as usize) > o.planes.len() {
            return Err(Error::Backend(format!(
                "obstacle {i}: planes {}..{} outside the {} planes given",
                r.first,
                r.first + r.count,
                o.planes.len()
            )));
        }
    }
    // the objects cover every obstacle once, in order, each with a piece
    let mut next = 0u32;
    for (k, ob) in o.objects.iter().enumerate() {
        if ob.first != next || ob.count == 0 || !(ob.clear_scale > 0.0 && ob.clear_scale <= 1.0) {
            return Err(Error::Backend(format!(
                "object {k}: pieces {}..{} (clearance scale {}) do not follow on from obstacle {next}",
                ob.first,
                ob.first as u64 + ob.count as u64,
                ob.clear_scale
            )));
        }
        next = next.saturating_add(ob.count);
    }
    if next as usize != o.ranges.len() {
        return Err(Error::Backend(format!(
            "the objects cover {next} of the {} obstacles",
            o.ranges.len()
        )));
    }
    Ok(())
}

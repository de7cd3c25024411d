//! The CPU reference backend: f64 accumulation from the same f32 inputs, rayon over rows.
//! Each file is the twin of the same-named shader stage in `shaders/`.

mod reduce_rows;
mod sample_cost;

use std::sync::Arc;

use rayon::prelude::*;

pub use reduce_rows::reduce_row;
pub use sample_cost::{Scratch, StepCost, sample_cost};

use super::{CostBackend, CostParams, RowCost};
use crate::batch::{Batch, PackedObstacles};
use crate::error::{Error, Result};

/// The reference backend.
#[derive(Debug, Default)]
pub struct CpuBackend {
    batch: Option<Arc<Batch>>,
}

impl CpuBackend {
    pub fn new() -> Self {
        Self::default()
    }
}

impl CostBackend for CpuBackend {
    fn name(&self) -> String {
        format!("cpu (rayon, {} threads)", rayon::current_num_threads())
    }

    fn load(&mut self, batch: Arc<Batch>) -> Result<()> {
        if batch.data.len() != batch.rows * batch.steps * batch.points {
            return Err(Error::Backend(format!(
                "batch holds {} entries, its shape {} x {} x {} needs {}",
                batch.data.len(),
                batch.rows,
                batch.steps,
                batch.points,
                batch.rows * batch.steps * batch.points
            )));
        }
        self.batch = Some(batch);
        Ok(())
    }

    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>> {
        let batch = self
            .batch
            .as_ref()
            .ok_or_else(|| Error::Backend("score called before load".into()))?;
        check_obstacles(obstacles)?;
        let planes = sample_cost::widen(obstacles);
        Ok((0..batch.rows)
            .into_par_iter()
            .map_init(
                || (Scratch::default(), Vec::with_capacity(batch.steps)),
                |(scratch, steps): &mut (Scratch, Vec<StepCost>), r| {
                    let row = batch.row(r);
                    steps.clear();
                    for k in 0..batch.steps {
                        let pts = &row[k * batch.points..(k + 1) * batch.points];
                        steps.push(sample_cost(pts, &planes, params.delta, scratch));
                    }
                    reduce_row(steps, planes.len() as u32, params.profile)
                },
            )
            .collect())
    }
}

/// Ranges must lie inside the plane list.
pub(crate) fn check_obstacles(o: &PackedObstacles) -> Result<()> {
    for (i, r) in o.ranges.iter().enumerate() {
        if (r.first as usize + r.count as usize) > o.planes.len() {
            return Err(Error::Backend(format!(
                "obstacle {i}: planes {}..{} outside the {} planes given",
                r.first,
                r.first + r.count,
                o.planes.len()
            )));
        }
    }
    Ok(())
}

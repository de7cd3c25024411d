//! The CPU reference backend: f64 accumulation from the same f32 inputs, rayon over rows.
//! Each file is the twin of the same-named shader stage in `shaders/`.

mod reduce_rows;
mod sample_cost;

use std::sync::Arc;

use rayon::prelude::*;

pub use reduce_rows::reduce_row;
pub use sample_cost::{
    Scratch, Soa, SoaSlice, StepCost, WidePlanes, sample_cost, sample_cost_row, widen,
};

use super::{CostBackend, CostParams, RowCost, StageTiming};
use crate::batch::{Batch, PackedObstacles};
use crate::error::{Error, Result};

/// The reference backend.
#[derive(Debug, Default)]
pub struct CpuBackend {
    batch: Option<Arc<Batch>>,
    /// The resident batch transposed once at load.
    soa: Soa,
    timing: StageTiming,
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

    fn timing(&self) -> StageTiming {
        self.timing
    }

    fn load(&mut self, batch: Arc<Batch>) -> Result<()> {
        let t = std::time::Instant::now();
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
        self.soa = transpose(&batch);
        self.batch = Some(batch);
        self.timing.upload_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>> {
        let batch = self
            .batch
            .as_ref()
            .ok_or_else(|| Error::Backend("score called before load".into()))?;
        check_obstacles(obstacles, batch.points)?;
        let t = std::time::Instant::now();
        let planes = sample_cost::widen(obstacles, batch.points);
        let out: Vec<RowCost> = (0..batch.rows)
            .into_par_iter()
            .map_init(
                || (Scratch::default(), Vec::with_capacity(batch.steps)),
                |(scratch, steps): &mut (Scratch, Vec<StepCost>), r| {
                    let n = batch.row_len();
                    sample_cost_row(
                        self.soa.slice(r * n, (r + 1) * n),
                        batch.points,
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

/// The batch as SoA, in parallel over rows.
fn transpose(batch: &Batch) -> Soa {
    let n = batch.data.len();
    let mut soa = Soa {
        x: vec![0.0; n],
        y: vec![0.0; n],
        z: vec![0.0; n],
        r: vec![0.0; n],
    };
    let chunk = batch.row_len().max(1);
    soa.x
        .par_chunks_mut(chunk)
        .zip(soa.y.par_chunks_mut(chunk))
        .zip(soa.z.par_chunks_mut(chunk))
        .zip(soa.r.par_chunks_mut(chunk))
        .zip(batch.data.par_chunks(chunk))
        .for_each(|((((x, y), z), r), src)| {
            for (j, p) in src.iter().enumerate() {
                x[j] = p.x;
                y[j] = p.y;
                z[j] = p.z;
                r[j] = p.r;
            }
        });
    soa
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
    Ok(())
}

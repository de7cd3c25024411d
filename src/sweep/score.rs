//! Scoring a prepared sweep: the broad phase on a backend (falling back to the CPU
//! when asked), then the exact narrow phase, then the report.

use std::time::Instant;

use super::narrow::refine_verdicts;
use super::results::report;
use super::{Prepared, SweepOptions, SweepReport};
use crate::batch::PackedObstacles;
use crate::cost::{CostBackend, CostParams, RowCost};
use crate::error::Result;
use crate::scene::Scene;

/// The scene's obstacles at `planes` (one list per scene obstacle, in scene order),
/// packed for the backends with their allowed contacts' skips.
pub(super) fn packed_obstacles(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Result<PackedObstacles> {
    if planes.len() != scene.obstacles.len() {
        return Err(crate::Error::Invalid(format!(
            "{} plane lists for the scene's {} obstacles",
            planes.len(),
            scene.obstacles.len()
        )));
    }
    Ok(scene.pack_obstacles(planes))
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
pub(super) fn check_finite(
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

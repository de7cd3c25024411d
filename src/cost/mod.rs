//! The paper's cost (eq. 11-13) over a packed batch, behind one backend interface.
//!
//! For body point `b` with radius `r` and obstacle `i` with planes `(n_h, o_h)`:
//! `dhat_h = n_h . b - o_h - r`, `d_i = sum_h (dhat_h + |dhat_h|) = 2 sum_h max(dhat_h, 0)`,
//! and a row's cost is `J = sum_k sum_j sum_i 1 / (d_i + delta)`. A sample (one step,
//! body point and obstacle) collides exactly when `d_i = 0`. A backend changes who
//! computes, never what is computed.

pub mod cpu;
pub mod reference;

use std::sync::Arc;

use crate::batch::{Batch, PackedObstacles};
use crate::error::Result;

/// Cost tunables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CostParams {
    /// `1/delta` is the largest cost one sample adds (1/m). Default 0.01 m.
    pub delta: f64,
    /// Also return the per-step cost profile of each row.
    pub profile: bool,
}

impl Default for CostParams {
    fn default() -> Self {
        Self {
            delta: 0.01,
            profile: false,
        }
    }
}

/// The first collision of a row: smallest step, then body point, then obstacle.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct CollisionIndex {
    pub step: u32,
    pub point: u32,
    pub obstacle: u32,
}

/// A row's contact of the arm with itself (the narrow phase's self-collision check).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct SelfHit {
    /// Steps at which some checked pair of links touches.
    pub samples: u64,
    /// The first such step.
    pub step: u32,
    /// The first pair in contact there (indices into the chain's links): the one
    /// farther from the base, and the other.
    pub link: u32,
    pub other: u32,
}

/// A row's contact of an arm link with the object it carries.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ObjectHit {
    /// Steps at which some checked link touches the object.
    pub samples: u64,
    /// The first such step.
    pub step: u32,
    /// The first link in contact there (index into the chain's links).
    pub link: u32,
}

/// The cost of one row.
#[derive(Debug, Clone, PartialEq)]
pub struct RowCost {
    /// `J` (1/m).
    pub cost: f64,
    /// Samples (step, point, obstacle) with `d = 0`.
    pub colliding_samples: u64,
    /// Smallest clearance bound over all samples, `max(0, max_h dhat_h)` (m): a lower
    /// bound on every sphere's distance to every obstacle; 0 in contact, +inf with none.
    pub min_clearance: f64,
    /// First collision, if any.
    pub first_collision: Option<CollisionIndex>,
    /// Per-step cost, when asked for.
    pub profile: Option<Vec<f64>>,
    /// The arm against itself: set by the narrow phase for the rows it reports
    /// (backends leave it `None`).
    pub self_contact: Option<SelfHit>,
    /// The arm against the object it carries: set as `self_contact` is.
    pub object_contact: Option<ObjectHit>,
}

impl RowCost {
    /// No link touches an obstacle, the arm does not touch itself, and no link but
    /// those allowed touches the carried object (as far as the narrow phase has
    /// decided the row).
    pub fn collision_free(&self) -> bool {
        self.colliding_samples == 0 && self.self_contact.is_none() && self.object_contact.is_none()
    }
}

/// Seconds spent by a backend's last `load` (upload) and `score` (kernel, readback).
#[derive(Debug, Clone, Copy, Default, PartialEq, serde::Serialize)]
pub struct StageTiming {
    pub upload_s: f64,
    pub kernel_s: f64,
    pub readback_s: f64,
    /// The device's own time from the first kernel's start to the last one's end (s),
    /// from GPU timestamp queries, where the adapter has them; `kernel_s` is the host's
    /// submit-to-finish time.
    pub device_kernel_s: Option<f64>,
    /// The passes over the frames and obstacles the last score took, on a GPU backend:
    /// 1, but where the adapter's loop limit split them (llvmpipe; see
    /// [`gpu::layout::score_passes`]).
    pub score_passes: Option<u32>,
}

/// A cost backend: load a batch once (it stays resident), then score it against any
/// number of obstacle sets. Joint trajectories do not depend on obstacles, so live
/// re-scoring only sends planes again.
pub trait CostBackend {
    /// Who computes: "cpu (f32 avx512, rayon, N threads)", "reference (f64, ...)", or the
    /// adapter's name.
    fn name(&self) -> String;
    /// Make `batch` the resident batch.
    fn load(&mut self, batch: Arc<Batch>) -> Result<()>;
    /// Score the resident batch against `obstacles`.
    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>>;
    /// Seconds of the last `load` (upload) and `score` (kernel, readback).
    fn timing(&self) -> StageTiming {
        StageTiming::default()
    }
    /// The resident batch will be scored many times (a live session): build now what
    /// makes each later score faster, if anything (the CPU backend: the world centres of
    /// its small frames' spheres); its seconds are added to `timing().upload_s`. What is
    /// computed does not change.
    fn prepare_rescoring(&mut self) -> Result<()> {
        Ok(())
    }
    /// Scores this backend can hold in flight at once ([`CostBackend::submit`]); 1: it
    /// scores synchronously, and `submit` / `finish` are not offered.
    fn max_in_flight(&self) -> usize {
        1
    }
    /// Start scoring the resident batch against `obstacles` without waiting for it
    /// (at most [`CostBackend::max_in_flight`] at once); [`CostBackend::finish`] gives
    /// the results, oldest first. What is computed is what `score` computes.
    fn submit(&mut self, _obstacles: &PackedObstacles, _params: &CostParams) -> Result<()> {
        Err(crate::Error::Backend(format!(
            "{} scores synchronously: use score",
            self.name()
        )))
    }
    /// The results of the oldest score [`CostBackend::submit`] started.
    fn finish(&mut self) -> Result<Vec<RowCost>> {
        Err(crate::Error::Backend(format!(
            "{} scores synchronously: nothing is in flight",
            self.name()
        )))
    }
    /// Where this is the fast CPU backend, its instruction set: a one-shot sweep can
    /// then run its kernel ([`crate::cost::cpu::RowScorer`]) on each group of rows
    /// right after the group's IK, while the poses are in cache, instead of keeping
    /// every row's poses for one `score` (see [`crate::sweep::Scoring`]). The same
    /// kernel on the same rows: the same bits.
    fn scores_in_groups(&self) -> Option<crate::cost::cpu::Isa> {
        None
    }
    /// Bytes of resident data one score reads, where the backend keeps something else
    /// than the batch's frame poses (`None`: those poses, all of them).
    fn read_bytes(&self) -> Option<u64> {
        None
    }
    /// `load` then `score`.
    fn evaluate(
        &mut self,
        batch: Arc<Batch>,
        obstacles: &PackedObstacles,
        params: &CostParams,
    ) -> Result<Vec<RowCost>> {
        self.load(batch)?;
        self.score(obstacles, params)
    }
}
pub mod gpu;

/// The backend called `name`: `cpu` (f32 SIMD), `reference` (f64), `gpu` (the adapter
/// `adapter` selects, software included), `auto` (a hardware GPU adapter, never a
/// software one, else the CPU: then the second value says why). Errors name the
/// choices.
pub fn backend_named(
    name: &str,
    adapter: Option<&str>,
) -> crate::Result<(Box<dyn CostBackend>, Option<String>)> {
    let gpu = |hardware_only: bool| {
        gpu::GpuBackend::new(&gpu::GpuOptions {
            adapter: adapter.map(str::to_string),
            hardware_only,
            ..Default::default()
        })
    };
    match name {
        "cpu" => Ok((Box::new(cpu::CpuBackend::new()), None)),
        "reference" => Ok((Box::new(reference::ReferenceBackend::new()), None)),
        "gpu" => Ok((Box::new(gpu(false)?), None)),
        // an explicit adapter is a request for that adapter, software or not
        "auto" => match gpu(adapter.is_none()) {
            Ok(g) => Ok((Box::new(g), None)),
            Err(e) => Ok((
                Box::new(cpu::CpuBackend::new()),
                Some(format!("{e}; using the CPU backend")),
            )),
        },
        other => Err(crate::Error::Invalid(format!(
            "'{other}' is not one of auto, cpu, reference, gpu"
        ))),
    }
}

//! The fast CPU backend: the same cost in f32 SIMD lanes (AVX-512 where the CPU has
//! it, else portable code the compiler vectorises for AVX2 or NEON), rayon over rows.
//!
//! It agrees with the f64 reference ([`crate::cost::cpu`]) per row to 1e-5 relative
//! in cost and 1e-6 m in clearance, and on collisions except where a sphere lies
//! within about 1e-6 m of an obstacle (the f32 tie rule: such rows have a clearance
//! below [`crate::verdict::NEAR`], so the narrow phase decides them in f64 anyway).

mod lanes;
mod sample_cost;

use std::sync::Arc;

use rayon::prelude::*;

pub use sample_cost::{LaneFrame, LaneObstacles, LaneScratch};

use super::cpu::{MARGIN, StepCost, check_batch, check_obstacles, reduce_row};
use super::{CostBackend, CostParams, RowCost, StageTiming};
use crate::batch::{Batch, PackedObstacles, SphereTable};
use crate::error::{Error, Result};

/// Which instruction set the kernel runs on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Isa {
    /// 16 lanes with AVX-512F intrinsics (x86-64 only).
    Avx512,
    /// 8 lanes of portable code compiled for AVX2 and FMA (x86-64 only).
    Avx2,
    /// 8 lanes of portable code for whatever the target is built for (NEON on
    /// aarch64, SSE2 on a plain x86-64 build).
    Portable,
}

impl Isa {
    /// The best this CPU has.
    pub fn detect() -> Self {
        #[cfg(target_arch = "x86_64")]
        {
            if std::arch::is_x86_feature_detected!("avx512f") {
                return Isa::Avx512;
            }
            if std::arch::is_x86_feature_detected!("avx2")
                && std::arch::is_x86_feature_detected!("fma")
            {
                return Isa::Avx2;
            }
        }
        Isa::Portable
    }

    /// Does this CPU have it?
    pub fn available(self) -> bool {
        match self {
            Isa::Portable => true,
            #[cfg(target_arch = "x86_64")]
            Isa::Avx512 => std::arch::is_x86_feature_detected!("avx512f"),
            #[cfg(target_arch = "x86_64")]
            Isa::Avx2 => {
                std::arch::is_x86_feature_detected!("avx2")
                    && std::arch::is_x86_feature_detected!("fma")
            }
            #[cfg(not(target_arch = "x86_64"))]
            _ => false,
        }
    }

    fn label(self) -> &'static str {
        match self {
            Isa::Avx512 => "avx512",
            Isa::Avx2 => "avx2",
            Isa::Portable => "portable",
        }
    }
}

/// The sphere table with centres relative to each frame's bound, f32.
pub fn lane_frames(t: &SphereTable) -> Vec<LaneFrame> {
    t.frames
        .iter()
        .map(|f| {
            let c = [f.bound[0], f.bound[1], f.bound[2]];
            let s = &t.spheres[f.first as usize..(f.first + f.count) as usize];
            LaneFrame {
                first: f.first,
                centre: c,
                reach: (f.bound[3] as f64 + MARGIN) as f32,
                spheres: s
                    .iter()
                    .map(|p| {
                        [
                            (p.x as f64 - c[0] as f64) as f32,
                            (p.y as f64 - c[1] as f64) as f32,
                            (p.z as f64 - c[2] as f64) as f32,
                            p.r,
                        ]
                    })
                    .collect(),
            }
        })
        .collect()
}

/// The packed obstacles as the kernel reads them, for `table`'s frames.
pub fn lane_obstacles(o: &PackedObstacles, table: &SphereTable) -> LaneObstacles {
    let points = table.points();
    let skip: Vec<Option<Vec<bool>>> = (0..o.len())
        .map(|i| {
            (o.ranges[i].mask != crate::batch::NO_MASK)
                .then(|| (0..points).map(|j| o.skips(i, j)).collect())
        })
        .collect();
    let live = skip
        .iter()
        .map(|sk| {
            table
                .frames
                .iter()
                .map(|f| {
                    let js = f.first as usize..(f.first + f.count) as usize;
                    let mut seen = js.filter(|&j| !sk.as_ref().is_some_and(|s| s[j]));
                    match seen.next() {
                        Some(j0) => (1 + seen.count() as u32, j0 as f32),
                        None => (0, 0.0),
                    }
                })
                .collect()
        })
        .collect();
    LaneObstacles {
        planes: o
            .ranges
            .iter()
            .map(|r| {
                o.planes[r.first as usize..(r.first + r.count) as usize]
                    .iter()
                    .map(|p| [p.nx, p.ny, p.nz, p.o])
                    .collect()
            })
            .collect(),
        skip,
        live,
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn kernel_avx512(
    row: &[crate::batch::PackedPose],
    frames: &[LaneFrame],
    o: &LaneObstacles,
    delta: f32,
    s: &mut LaneScratch,
    out: &mut Vec<StepCost>,
) {
    sample_cost::kernel::<lanes::Avx512>(row, frames, o, delta, s, out)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn kernel_avx2(
    row: &[crate::batch::PackedPose],
    frames: &[LaneFrame],
    o: &LaneObstacles,
    delta: f32,
    s: &mut LaneScratch,
    out: &mut Vec<StepCost>,
) {
    sample_cost::kernel::<lanes::Portable>(row, frames, o, delta, s, out)
}

/// The cost of every step of one row on `isa` (which the caller checked is
/// [`Isa::available`]); falls back to portable code where it is not.
pub fn sample_cost_row(
    isa: Isa,
    row: &[crate::batch::PackedPose],
    frames: &[LaneFrame],
    o: &LaneObstacles,
    delta: f32,
    s: &mut LaneScratch,
    out: &mut Vec<StepCost>,
) {
    #[cfg(target_arch = "x86_64")]
    {
        if isa == Isa::Avx512 && std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F (checked just above).
            return unsafe { kernel_avx512(row, frames, o, delta, s, out) };
        }
        if isa == Isa::Avx2
            && std::arch::is_x86_feature_detected!("avx2")
            && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA (checked just above).
            return unsafe { kernel_avx2(row, frames, o, delta, s, out) };
        }
    }
    let _ = isa;
    sample_cost::kernel::<lanes::Portable>(row, frames, o, delta, s, out)
}

/// The fast CPU backend.
#[derive(Debug)]
pub struct SimdBackend {
    isa: Isa,
    batch: Option<Arc<Batch>>,
    frames: Vec<LaneFrame>,
    timing: StageTiming,
}

impl Default for SimdBackend {
    fn default() -> Self {
        Self::new()
    }
}

impl SimdBackend {
    /// On the best instruction set this CPU has.
    pub fn new() -> Self {
        Self::with_isa(Isa::detect())
    }

    /// On `isa`, or portable code where this CPU lacks it.
    pub fn with_isa(isa: Isa) -> Self {
        Self {
            isa: if isa.available() { isa } else { Isa::Portable },
            batch: None,
            frames: Vec::new(),
            timing: StageTiming::default(),
        }
    }

    /// The instruction set in use.
    pub fn isa(&self) -> Isa {
        self.isa
    }
}

impl CostBackend for SimdBackend {
    fn name(&self) -> String {
        format!(
            "cpu (f32 {}, rayon, {} threads)",
            self.isa.label(),
            rayon::current_num_threads()
        )
    }

    fn timing(&self) -> StageTiming {
        self.timing
    }

    fn load(&mut self, batch: Arc<Batch>) -> Result<()> {
        let t = std::time::Instant::now();
        check_batch(&batch)?;
        self.frames = lane_frames(&batch.table);
        self.batch = Some(batch);
        self.timing.upload_s = t.elapsed().as_secs_f64();
        Ok(())
    }

    fn score(&mut self, obstacles: &PackedObstacles, params: &CostParams) -> Result<Vec<RowCost>> {
        let batch = self
            .batch
            .as_ref()
            .ok_or_else(|| Error::Backend("score called before load".into()))?;
        check_obstacles(obstacles, batch.points())?;
        let t = std::time::Instant::now();
        let o = lane_obstacles(obstacles, &batch.table);
        let (isa, frames, delta) = (self.isa, &self.frames, params.delta as f32);
        let out: Vec<RowCost> = (0..batch.rows)
            .into_par_iter()
            .map_init(
                || (LaneScratch::default(), Vec::with_capacity(batch.steps)),
                |(scratch, steps): &mut (LaneScratch, Vec<StepCost>), r| {
                    sample_cost_row(isa, batch.row(r), frames, &o, delta, scratch, steps);
                    reduce_row(steps, o.planes.len() as u32, params.profile)
                },
            )
            .collect();
        self.timing.kernel_s = t.elapsed().as_secs_f64();
        self.timing.readback_s = 0.0;
        Ok(out)
    }
}

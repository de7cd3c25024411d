//! Terms that are the same for every grasp: clustered frames whose pose is the same
//! at every step of every row (the fixed base, or any link before the first moving
//! joint while the base stands still) are scored once per score, not once per lane.
//!
//! `J` keeps them: every row starts from the same constant, so costs stay comparable
//! across grasps and equal what scoring those frames lane by lane gives (to the order
//! of an f64 sum). Which frames are fixed is read from the poses themselves, bit for
//! bit, and checked again for every task: a task whose poses differ scores every frame.

use super::sample_cost::{self, FixedTerms, KernelArgs, LaneFrame, LaneObstacles, reads_pose};
use super::{Isa, lane_width, sample_cost_rows};
use crate::batch::PackedPose;
use crate::cost::reference::{RowReduce, StepCost};

/// The fixed frames of one score: their poses' bits and their terms.
#[derive(Debug, Clone)]
pub struct FixedFrames {
    /// (frame, its 12 pose values' bits).
    poses: Vec<(usize, [u32; 12])>,
    pub terms: FixedTerms,
}

/// Frame `f`'s pose at (row `r`, step `k`) of `poses` (`steps x n_frames` per row).
#[inline]
fn pose_bits(
    poses: &[PackedPose],
    r: usize,
    k: usize,
    steps: usize,
    nf: usize,
    f: usize,
) -> [u32; 12] {
    let p: &[f32; 12] = bytemuck::cast_ref(&poses[(r * steps + k) * nf + f]);
    p.map(f32::to_bits)
}

impl FixedFrames {
    /// The clustered frames whose pose is the same at every step of the `n` rows of
    /// `poses` (at least two steps in all), their terms against `obstacles` worked
    /// out by the kernel on `isa` from one step. `None` where no frame is fixed.
    pub fn find(
        isa: Isa,
        frames: &[LaneFrame],
        obstacles: &LaneObstacles,
        delta: f32,
        poses: &[PackedPose],
        (n, steps): (usize, usize),
    ) -> Option<Self> {
        let nf = frames.len();
        if n * steps < 2 || poses.len() < n * steps * nf || obstacles.planes.is_empty() {
            return None;
        }
        let fixed: Vec<(usize, [u32; 12])> = (0..nf)
            .filter(|&f| reads_pose(&frames[f]))
            .map(|f| (f, pose_bits(poses, 0, 0, steps, nf, f)))
            .filter(|(f, bits)| {
                (0..n).all(|r| (0..steps).all(|k| pose_bits(poses, r, k, steps, nf, *f) == *bits))
            })
            .collect();
        if fixed.is_empty() {
            return None;
        }
        // one step of one row, with every frame but the fixed ones skipped
        let mut only = vec![true; nf];
        for (f, _) in &fixed {
            only[*f] = false;
        }
        let inverse = FixedTerms {
            skip: only,
            skip_direct: true,
            step: crate::cost::cpu::sample_cost::EMPTY,
        };
        let groups = sample_cost::lane_groups(1, 1, lane_width(isa));
        let n_obs = obstacles.planes.len() as u32;
        let mut out = [RowReduce::new(n_obs, false, 1)];
        let args = KernelArgs {
            rows: &poses[..nf],
            centres: &[],
            steps: 1,
            groups: &groups,
            frames,
            obstacles,
            delta,
            fixed: Some(&inverse),
        };
        sample_cost_rows(isa, &args, &mut out);
        let [row] = out;
        let row = row.finish();
        let step = StepCost {
            cost: row.cost,
            colliding: row.colliding_samples as u32,
            min_clearance: row.min_clearance,
            first: row
                .first_collision
                .map_or(u32::MAX, |c| c.point * n_obs + c.obstacle),
        };
        let mut skip = vec![false; nf];
        for (f, _) in &fixed {
            skip[*f] = true;
        }
        Some(FixedFrames {
            poses: fixed,
            terms: FixedTerms {
                skip,
                skip_direct: false,
                step,
            },
        })
    }

    /// Do the `n` rows of `poses` hold the fixed frames at their poses at every step?
    pub fn hold(&self, poses: &[PackedPose], n: usize, steps: usize, nf: usize) -> bool {
        self.poses.iter().all(|(f, bits)| {
            (0..n).all(|r| (0..steps).all(|k| pose_bits(poses, r, k, steps, nf, *f) == *bits))
        })
    }

    /// The fixed frames (indices into the lane frames).
    pub fn frames(&self) -> impl Iterator<Item = usize> + '_ {
        self.poses.iter().map(|(f, _)| *f)
    }
}

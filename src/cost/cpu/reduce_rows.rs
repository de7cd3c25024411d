//! CPU twin of the row reduction that ends `shaders/sample_cost.wgsl`: a row's steps reduced to its cost.

use super::sample_cost::StepCost;
use crate::cost::{CollisionIndex, RowCost};

/// Reduce the per-step results of one row (f64 sums in step order); `n_obstacles`
/// decodes `StepCost::first`.
pub fn reduce_row(steps: &[StepCost], n_obstacles: u32, profile: bool) -> RowCost {
    let mut out = RowCost {
        cost: 0.0,
        colliding_samples: 0,
        min_clearance: f64::INFINITY,
        first_collision: None,
        profile: profile.then(|| steps.iter().map(|s| s.cost).collect()),
    };
    for (k, s) in steps.iter().enumerate() {
        out.cost += s.cost;
        out.colliding_samples += s.colliding as u64;
        out.min_clearance = out.min_clearance.min(s.min_clearance);
        if out.first_collision.is_none() && s.first != u32::MAX {
            out.first_collision = Some(CollisionIndex {
                step: k as u32,
                point: s.first / n_obstacles.max(1),
                obstacle: s.first % n_obstacles.max(1),
            });
        }
    }
    out
}

//! CPU twin of the row reduction that ends `shaders/sample_cost.wgsl`: a row's steps reduced to its cost.

use super::sample_cost::StepCost;
use crate::cost::{CollisionIndex, RowCost};

/// Reduce the per-step results of one row (f64 sums in step order); `n_obstacles`
/// decodes `StepCost::first`.
pub fn reduce_row(steps: &[StepCost], n_obstacles: u32, profile: bool) -> RowCost {
    let mut row = RowReduce::new(n_obstacles, profile, steps.len());
    for (k, s) in steps.iter().enumerate() {
        row.push(k as u32, s);
    }
    row.finish()
}

/// A row's reduction taken step by step as the steps are scored (what [`reduce_row`]
/// does, in the same order, so the same bits), without keeping the steps.
#[derive(Debug, Clone)]
pub struct RowReduce {
    out: RowCost,
    n_obstacles: u32,
}

impl RowReduce {
    /// An empty row of `steps` steps (the profile's capacity) against `n_obstacles`.
    pub fn new(n_obstacles: u32, profile: bool, steps: usize) -> Self {
        Self {
            out: RowCost {
                cost: 0.0,
                colliding_samples: 0,
                min_clearance: f64::INFINITY,
                first_collision: None,
                profile: profile.then(|| Vec::with_capacity(steps)),
                self_contact: None,
                object_contact: None,
            },
            n_obstacles: n_obstacles.max(1),
        }
    }

    /// Step `k`'s result; steps come in order, `0, 1, ...`.
    #[inline]
    pub fn push(&mut self, k: u32, s: &StepCost) {
        let out = &mut self.out;
        out.cost += s.cost;
        out.colliding_samples += s.colliding as u64;
        out.min_clearance = out.min_clearance.min(s.min_clearance);
        if out.first_collision.is_none() && s.first != u32::MAX {
            out.first_collision = Some(CollisionIndex {
                step: k,
                point: s.first / self.n_obstacles,
                obstacle: s.first % self.n_obstacles,
            });
        }
        if let Some(p) = &mut out.profile {
            debug_assert_eq!(p.len(), k as usize, "steps out of order");
            p.push(s.cost);
        }
    }

    /// Steps `k0, k0 + 1, ...` at once, one per entry of `cost` (each step's cost),
    /// `colliding` (its colliding samples, whole numbers), `clear` (its clearance) and
    /// `first` (its first collision key as [`StepCost::first`] holds it, +inf if none):
    /// what pushing them one by one does, the same bits (the costs summed in step order).
    #[inline]
    pub fn push_run(
        &mut self,
        k0: u32,
        cost: &[f64],
        colliding: &[f64],
        clear: &[f32],
        first: &[f64],
    ) {
        let out = &mut self.out;
        for c in cost {
            out.cost += c;
        }
        out.colliding_samples += colliding.iter().sum::<f64>() as u64;
        let low = clear.iter().fold(f32::INFINITY, |m, &c| m.min(c));
        out.min_clearance = out.min_clearance.min(low as f64);
        if out.first_collision.is_none()
            && let Some(l) = first.iter().position(|f| f.is_finite())
        {
            let f = first[l] as u32;
            out.first_collision = Some(CollisionIndex {
                step: k0 + l as u32,
                point: f / self.n_obstacles,
                obstacle: f % self.n_obstacles,
            });
        }
        if let Some(p) = &mut out.profile {
            debug_assert_eq!(p.len(), k0 as usize, "steps out of order");
            p.extend_from_slice(cost);
        }
    }

    /// The row's result.
    pub fn finish(self) -> RowCost {
        self.out
    }
}

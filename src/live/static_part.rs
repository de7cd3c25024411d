//! The obstacles a live session has not moved, scored once and kept: each frame then
//! scores only the obstacles that move and adds what the others keep adding.
//!
//! Every part of a row's result is a sum or a minimum over obstacles (the cost, the
//! colliding samples, the clearance, the first collision by step, body point and
//! obstacle), so a row's result from two disjoint sets of obstacles is the result from
//! all of them: the same counts, clearance and first collision, and the same cost to
//! the order of an f64 sum.

use crate::batch::PackedObstacles;
use crate::cost::{CostBackend, CostParams, RowCost};
use crate::error::Result;

/// The rows' results against the obstacles that have not moved.
#[derive(Debug, Clone)]
pub(crate) struct StaticPart {
    /// Per obstacle: has it moved (then it is scored every frame)?
    moved: Vec<bool>,
    /// The obstacles scored every frame, in scene order.
    moving: Vec<usize>,
    /// Every row against the others, obstacles numbered as in the scene.
    costs: Vec<RowCost>,
}

/// `idx`'s obstacles packed, with their allowed-contact masks and grouped into their
/// objects (`objects`: each scene obstacle's object, [`crate::scene::Scene::obstacle_objects`]).
pub(crate) fn pack_subset(
    planes: &[Vec<[f64; 4]>],
    skips: &[Option<&[bool]>],
    objects: &[&str],
    idx: &[usize],
) -> PackedObstacles {
    let sub_skips: Vec<Option<&[bool]>> = idx
        .iter()
        .map(|&i| skips.get(i).copied().flatten())
        .collect();
    let sub_objects: Vec<&str> = idx.iter().map(|&i| objects[i]).collect();
    PackedObstacles::new(idx.iter().map(|&i| planes[i].as_slice()))
        .with_skips(&sub_skips)
        .with_objects(&sub_objects)
}

/// Number the obstacles of `costs` (scored against `idx`'s) as in the scene.
fn renumber(costs: &mut [RowCost], idx: &[usize]) {
    for c in costs {
        if let Some(f) = &mut c.first_collision {
            f.obstacle = idx[f.obstacle as usize] as u32;
        }
    }
}

/// `a` and `b`, scored against disjoint sets of obstacles (numbered as in the scene),
/// as one result: sums and minima, the earlier first collision (by step, body point,
/// obstacle).
fn merge(a: &RowCost, b: &RowCost) -> RowCost {
    let first = match (a.first_collision, b.first_collision) {
        (Some(x), Some(y)) => Some(
            if (x.step, x.point, x.obstacle) <= (y.step, y.point, y.obstacle) {
                x
            } else {
                y
            },
        ),
        (x, y) => x.or(y),
    };
    RowCost {
        cost: a.cost + b.cost,
        colliding_samples: a.colliding_samples + b.colliding_samples,
        min_clearance: a.min_clearance.min(b.min_clearance),
        first_collision: first,
        profile: match (&a.profile, &b.profile) {
            (Some(p), Some(q)) => Some(p.iter().zip(q).map(|(x, y)| x + y).collect()),
            _ => None,
        },
        self_contact: None,
        object_contact: None,
    }
}

impl StaticPart {
    /// Kept for the obstacles `moved` leaves unmoved, scored now on `backend`; `None`
    /// where that would not save work (every obstacle moves, or none does). An object
    /// one of whose pieces moved (`objects`: each obstacle's object) is scored whole
    /// with the moving ones: its term is over its nearest piece.
    pub(crate) fn new(
        backend: &mut dyn CostBackend,
        planes: &[Vec<[f64; 4]>],
        (skips, objects): (&[Option<&[bool]>], &[&str]),
        moved: &[bool],
        params: &CostParams,
    ) -> Result<Option<Self>> {
        let moved_objects: std::collections::HashSet<&str> = (0..planes.len())
            .filter(|&j| moved[j])
            .map(|j| objects[j])
            .collect();
        let (moving, still): (Vec<usize>, Vec<usize>) =
            (0..planes.len()).partition(|&i| moved_objects.contains(objects[i]));
        if moving.is_empty() || still.is_empty() {
            return Ok(None);
        }
        let mut costs = backend.score(&pack_subset(planes, skips, objects, &still), params)?;
        renumber(&mut costs, &still);
        Ok(Some(Self {
            moved: moved.to_vec(),
            moving,
            costs,
        }))
    }

    /// Was this kept for the obstacles `moved` marks?
    pub(crate) fn holds_for(&self, moved: &[bool]) -> bool {
        self.moved == moved
    }

    /// The obstacles scored every frame, in scene order.
    pub(crate) fn moving(&self) -> &[usize] {
        &self.moving
    }

    /// Every row's result against all obstacles, from its result against the moving
    /// ones (`moving_costs`, numbered as in [`StaticPart::moving`]).
    pub(crate) fn complete(&self, mut moving_costs: Vec<RowCost>) -> Vec<RowCost> {
        renumber(&mut moving_costs, &self.moving);
        self.costs
            .iter()
            .zip(&moving_costs)
            .map(|(s, m)| merge(s, m))
            .collect()
    }
}

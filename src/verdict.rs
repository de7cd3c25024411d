//! The narrow phase of the collision verdict, on the CPU, for the rows the broad phase
//! flags.
//!
//! The cost backend (CPU or GPU) is the broad phase: it flags every (step, body sphere,
//! obstacle) whose sphere touches the obstacle. Here, for each row with a flag (or a
//! sphere within [`NEAR`] of an obstacle), every flagged (step, link, obstacle) is
//! decided on the link's convex collision hulls against the obstacle polytope (GJK,
//! [`crate::geometry`]), and the row's `colliding_samples`, `first_collision` and
//! `min_clearance` are replaced by exact ones. `cost` (the paper's `J`) is left as
//! the backend computed it over the spheres.

use std::time::Instant;

use rayon::prelude::*;

use crate::batch::PackedObstacles;
use crate::cost::{CollisionIndex, RowCost};
use crate::error::{Error, Result};
use crate::geometry::{ObstacleShape, hull_distance, hull_intersects};
use crate::scene::Scene;
use crate::sweep::Prepared;

/// Rows whose smallest sphere clearance is below this (m) are examined even without a
/// flag, so f32 rounding in a backend cannot hide a touching sphere.
pub const NEAR: f64 = 1e-5;

/// What the narrow phase did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NarrowStats {
    /// Rows examined.
    pub rows: usize,
    /// Flagged (step, link, obstacle) triples decided.
    pub pairs: u64,
    /// Of those, decided by GJK on the hulls (the rest had a sphere centre, which lies
    /// inside the hull, inside the obstacle: certain contact; or a link without hulls).
    pub gjk: u64,
    /// Seconds.
    pub seconds: f64,
}

/// The obstacle polytopes for GJK, clipped to a cube around the robot base that holds
/// everything the robot can reach.
pub fn obstacle_shapes(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Result<Vec<ObstacleShape>> {
    let centre = scene.world_from_base.translation.vector;
    let half = scene.chain.reach() + 1.0;
    planes
        .iter()
        .zip(&scene.obstacles)
        .map(|(p, o)| {
            ObstacleShape::from_planes(p, centre, half)
                .map_err(|m| Error::Invalid(format!("obstacle '{}': narrow phase: {m}", o.name)))
        })
        .collect()
}

/// Replace the broad-phase verdict of every flagged row of `costs` by the exact one.
pub fn refine(
    scene: &Scene,
    prepared: &Prepared,
    planes: &[Vec<[f64; 4]>],
    packed: &PackedObstacles,
    costs: &mut [RowCost],
) -> Result<NarrowStats> {
    let t = Instant::now();
    let rows: Vec<usize> = (0..costs.len())
        .filter(|&r| costs[r].colliding_samples > 0 || costs[r].min_clearance < NEAR)
        .collect();
    if rows.is_empty() {
        return Ok(NarrowStats::default());
    }
    let shapes = obstacle_shapes(scene, planes)?;
    let point_link: Vec<usize> = scene
        .body_points
        .points
        .iter()
        .map(|p| scene.chain.link_index(&p.link).unwrap_or(usize::MAX))
        .collect();
    // the planes exactly as the backends saw them: the packed f32 values, widened
    let wide = crate::cost::cpu::widen(packed, 0).planes;
    let ctx = Ctx {
        scene,
        prepared,
        wide: &wide,
        packed,
        shapes: &shapes,
        point_link: &point_link,
    };
    let results: Vec<(usize, RowVerdict)> = rows
        .par_iter()
        .map_init(|| scene.chain.data(), |data, &r| (r, ctx.examine(r, data)))
        .collect();
    let mut stats = NarrowStats {
        rows: rows.len(),
        ..Default::default()
    };
    for (r, v) in results {
        let c = &mut costs[r];
        c.colliding_samples = v.colliding;
        c.first_collision = v.first;
        c.min_clearance = v.min_clearance;
        stats.pairs += v.pairs;
        stats.gjk += v.gjk;
    }
    stats.seconds = t.elapsed().as_secs_f64();
    Ok(stats)
}

struct RowVerdict {
    colliding: u64,
    first: Option<CollisionIndex>,
    min_clearance: f64,
    pairs: u64,
    gjk: u64,
}

/// What every row's examination reads.
struct Ctx<'a> {
    scene: &'a Scene,
    prepared: &'a Prepared,
    wide: &'a [Vec<[f64; 4]>],
    packed: &'a PackedObstacles,
    shapes: &'a [ObstacleShape],
    point_link: &'a [usize],
}

impl Ctx<'_> {
    fn examine(&self, r: usize, data: &mut crate::robot::ChainData) -> RowVerdict {
        let Ctx {
            scene,
            prepared,
            wide,
            packed,
            shapes,
            point_link,
        } = *self;
        let batch = &prepared.batch;
        let (p, steps) = (batch.points, batch.steps);
        let n_dof = scene.chain.dof();
        let q = prepared.row_joints(r);
        let row = batch.row(r);
        let mut v = RowVerdict {
            colliding: 0,
            first: None,
            min_clearance: f64::INFINITY,
            pairs: 0,
            gjk: 0,
        };
        // per step and obstacle: flagged links, with their first flagged point and whether
        // a flagged sphere's centre (inside its hull) is inside the obstacle
        let mut flagged: Vec<(usize, usize, bool)> = Vec::new();
        for k in 0..steps {
            let pts = &row[k * p..(k + 1) * p];
            let mut posed = false;
            for (i, obstacle) in wide.iter().enumerate() {
                flagged.clear();
                for (j, b) in pts.iter().enumerate() {
                    if packed.skips(i, j) {
                        continue;
                    }
                    let (x, y, z, rr) = (b.x as f64, b.y as f64, b.z as f64, b.r as f64);
                    let mut h = 0.0f64;
                    let mut top = f64::NEG_INFINITY;
                    for pl in obstacle {
                        let dh = pl[0] * x + pl[1] * y + pl[2] * z - pl[3] - rr;
                        h += dh.max(0.0);
                        top = top.max(dh);
                    }
                    if h <= 0.0 {
                        let centre_in = top + rr <= 0.0 && scene.body_points.points[j].inside_hull;
                        match flagged.iter_mut().find(|f| f.0 == point_link[j]) {
                            Some(f) => f.2 |= centre_in,
                            None => flagged.push((point_link[j], j, centre_in)),
                        }
                    } else {
                        v.min_clearance = v.min_clearance.min(top.max(0.0));
                    }
                }
                for &(li, j, certain) in &flagged {
                    v.pairs += 1;
                    let link = scene.chain.links.get(li);
                    let hulls = link.map(|l| l.hulls.as_slice()).unwrap_or(&[]);
                    let hit = if certain || hulls.is_empty() {
                        true
                    } else {
                        v.gjk += 1;
                        if !posed {
                            scene
                                .chain
                                .forward_moving(&q[k * n_dof..(k + 1) * n_dof], data);
                            posed = true;
                        }
                        let l = &scene.chain.links[li];
                        let base_from_link = match l.moving {
                            Some(m) => data.moving[m] * l.moving_from_link,
                            None => l.moving_from_link,
                        };
                        let world_from_link = scene.world_from_base * base_from_link;
                        let hit = hulls
                            .iter()
                            .any(|h| hull_intersects(&h.hull, &world_from_link, &shapes[i]));
                        if !hit {
                            let d = hulls
                                .iter()
                                .map(|h| hull_distance(&h.hull, &world_from_link, &shapes[i]))
                                .fold(f64::INFINITY, f64::min);
                            v.min_clearance = v.min_clearance.min(d);
                        }
                        hit
                    };
                    if hit {
                        v.colliding += 1;
                        v.min_clearance = 0.0;
                        let c = CollisionIndex {
                            step: k as u32,
                            point: j as u32,
                            obstacle: i as u32,
                        };
                        if v.first.is_none_or(|f| {
                            (c.step, c.point, c.obstacle) < (f.step, f.point, f.obstacle)
                        }) {
                            v.first = Some(c);
                        }
                    }
                }
            }
        }
        v
    }
}

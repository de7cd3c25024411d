//! Packing: each feasible (grasp, branch) row's frame poses at every step, in the
//! batch layout the backends read, and the sampling rule's largest displacement.

use rayon::prelude::*;

use crate::batch::{Batch, PackedPose};
use crate::ik;
use crate::scene::Scene;

/// One step's packed world-frame poses from the chain's `base_from_moving` frames:
/// frame 0 the base, frame `m + 1` moving frame `m` premultiplied by `world_from_base`
/// (skipped for an identity base). The IK's poses and pack's come from here alike.
pub(super) fn world_poses(scene: &Scene, moving: ik::Moving<'_>, out: &mut [PackedPose]) {
    let world = &scene.world_from_base;
    out[0] = PackedPose::from_pose(world);
    let identity = *world == crate::robot::Pose::identity();
    for (m, o) in out[1..].iter_mut().enumerate().take(moving.len()) {
        *o = if identity {
            moving.packed(m)
        } else {
            PackedPose::from_pose(&(world * moving.pose(m)))
        };
    }
}

/// A row's poses (`steps x frames`) from FK of its joints `q`.
pub(crate) fn pose_row(
    scene: &Scene,
    q: &[f64],
    steps: usize,
    data: &mut crate::robot::ChainData,
    out: &mut [PackedPose],
) {
    let n = scene.chain.dof();
    let frames = out.len() / steps.max(1);
    for k in 0..steps {
        scene.chain.forward_moving(&q[k * n..(k + 1) * n], data);
        world_poses(
            scene,
            ik::Moving::Poses(&data.moving),
            &mut out[k * frames..(k + 1) * frames],
        );
    }
}

/// Frame poses of every (grasp, branch) row, world frame, packed: frame 0 the base,
/// frame `m + 1` moving frame `m`. `slots`, when given, is a batch of one row per grasp
/// in which the IK already wrote the rows it captured (`captured[g]`: `Some` with the
/// row's sampling bound, which the IK took too): those rows are moved down into place
/// (no FK again), the others computed. With `moves`, also each row's sampling-rule
/// bound (its largest sphere displacement between consecutive samples, m;
/// [`crate::cost::cpu::max_step_displacement`]; 0 without `moves`), taken while its
/// poses are still in cache, not by reading the whole batch again.
pub(super) fn pack(
    scene: &Scene,
    rows: &[(usize, &[f64])],
    captured: &[Option<f32>],
    slots: Option<Batch>,
    steps: usize,
    moves: bool,
) -> (Batch, Vec<f64>) {
    let mut batch = match slots {
        Some(mut b) => {
            // rows are in grasp order, at most one per grasp: each moves down or stays
            let row_len = steps * b.frames();
            for (r, (g, _)) in rows.iter().enumerate() {
                if *g != r && captured[*g].is_some() {
                    b.poses
                        .copy_within(g * row_len..(g + 1) * row_len, r * row_len);
                }
            }
            b.poses.truncate(rows.len() * row_len);
            b.rows = rows.len();
            b
        }
        None => Batch::zeros(
            rows.len(),
            steps,
            scene.body_points.sphere_table(scene.chain.dof()),
        ),
    };
    let row_len = steps * batch.frames();
    if row_len == 0 || rows.is_empty() {
        return (batch, vec![0.0; rows.len()]);
    }
    let bound = crate::cost::cpu::MoveBound::new(&batch.table, crate::cost::cpu::Isa::detect());
    let moved: Vec<f32> = batch
        .poses
        .par_chunks_mut(row_len)
        .zip(rows.par_iter())
        .map_init(
            || scene.chain.data(),
            |data, (chunk, (g, q))| match captured.get(*g).copied().flatten() {
                Some(moved) => moved,
                None => {
                    pose_row(scene, q, steps, data, chunk);
                    if moves { bound.row(chunk, steps) } else { 0.0 }
                }
            },
        )
        .collect();
    let counts = moves && steps >= 2 && !bound.is_empty();
    let moved = moved
        .into_iter()
        .map(|m| {
            if counts {
                crate::cost::cpu::MoveBound::rounded_up(m)
            } else {
                0.0
            }
        })
        .collect();
    (batch, moved)
}

/// An upper bound on the largest body-sphere displacement between consecutive samples
/// over all rows (m): per frame, the bound centre's move plus the rotation's change
/// times the farthest sphere centre from it.
pub fn max_step_displacement(batch: &Batch) -> f64 {
    let frames = batch.frames();
    let spread: Vec<f64> = batch
        .table
        .frames
        .iter()
        .map(|f| {
            let c = [f.bound[0] as f64, f.bound[1] as f64, f.bound[2] as f64];
            batch.table.spheres[f.first as usize..(f.first + f.count) as usize]
                .iter()
                .map(|s| {
                    ((s.x as f64 - c[0]).powi(2)
                        + (s.y as f64 - c[1]).powi(2)
                        + (s.z as f64 - c[2]).powi(2))
                    .sqrt()
                })
                .fold(0.0, f64::max)
        })
        .collect();
    (0..batch.rows)
        .into_par_iter()
        .map(|r| {
            let row = batch.row(r);
            let mut m = 0.0f64;
            for k in 1..batch.steps {
                for (f, fr) in batch.table.frames.iter().enumerate() {
                    if fr.count == 0 {
                        continue;
                    }
                    let (a, b) = (&row[(k - 1) * frames + f], &row[k * frames + f]);
                    let c = [fr.bound[0] as f64, fr.bound[1] as f64, fr.bound[2] as f64];
                    let (pa, pb) = (a.apply(c), b.apply(c));
                    let moved = ((pa[0] - pb[0]).powi(2)
                        + (pa[1] - pb[1]).powi(2)
                        + (pa[2] - pb[2]).powi(2))
                    .sqrt();
                    // Frobenius norm of the rotation's change bounds its spectral norm
                    let mut dr = 0.0f64;
                    for i in 0..3 {
                        for j in 0..3 {
                            dr += (a.rows[i][j] as f64 - b.rows[i][j] as f64).powi(2);
                        }
                    }
                    m = m.max(moved + dr.sqrt() * spread[f]);
                }
            }
            m
        })
        .reduce(|| 0.0, f64::max)
}

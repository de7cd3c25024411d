//! The GPU backend against the CPU reference on seeded random batches.
//!
//! Without an adapter these tests skip with a loud message, unless
//! POSTGRASP_REQUIRE_GPU=1 (CI sets it, with lavapipe installed), when they fail.

mod common;

use std::sync::Arc;

use common::equivalence::{self, both, compare, random_case, world_points};
use postgrasp::batch::{Batch, PackedPoint};
use postgrasp::cost::gpu::GpuOptions;
use postgrasp::cost::{CostBackend, CostParams};
use postgrasp::rng::Rng;
use postgrasp::scene::box_planes;

use common::gpu;

#[test]
fn seeded_random_batches_match_the_cpu() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    equivalence::seeded_random_batches(&mut g);
    assert!(
        g.scored_from_uniform_tables(),
        "small tables go in uniform buffers"
    );
}

#[test]
fn scene_tables_in_storage_buffers_match_the_cpu() {
    let Some(mut g) = gpu(&GpuOptions {
        max_uniform_bytes: Some(0),
        ..Default::default()
    }) else {
        return;
    };
    equivalence::seeded_random_batches(&mut g);
    equivalence::slabs_mixed_with_single_planes(&mut g);
    assert!(!g.scored_from_uniform_tables());
}

#[test]
fn tables_beyond_a_uniform_buffer_fall_back_to_storage_buffers() {
    // 256 B tables: 16 plane vec4s (a box takes 6), 16 obstacles, 16 spheres, 8 frames
    let Some(mut g) = gpu(&GpuOptions {
        max_uniform_bytes: Some(256),
        ..Default::default()
    }) else {
        return;
    };
    let mut rng = Rng::new(12);
    let (batch, _) = random_case(&mut rng, 20, 40, 12, 0);
    let batch = Arc::new(batch);
    let mut cpu = postgrasp::cost::reference::ReferenceBackend::new();
    cpu.load(batch.clone()).unwrap();
    g.load(batch.clone()).unwrap();
    let params = CostParams::default();
    for (n, uniform) in [(1, true), (3, false), (2, true), (5, false), (0, true)] {
        let obs: Vec<Vec<[f64; 4]>> = (0..n)
            .map(|b| {
                box_planes(
                    [-0.3 + 0.2 * b as f64, 0.1, 0.45],
                    [0.2, 0.3, 0.25],
                    &nalgebra::Rotation3::from_euler_angles(0.1, 0.0, 0.4 * b as f64),
                )
            })
            .collect();
        let packed = postgrasp::batch::PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
        let c = cpu.score(&packed, &params).unwrap();
        let gg = g.score(&packed, &params).unwrap();
        compare(&c, &gg, &equivalence::near_plane(&batch, &obs))
            .unwrap_or_else(|e| panic!("{n} boxes: {e}"));
        assert_eq!(g.scored_from_uniform_tables(), uniform, "{n} boxes");
    }
    // more spheres than a table holds
    let (batch, obs) = random_case(&mut rng, 10, 30, 20, 1);
    let (c, gg, near) = both(&mut g, batch, &obs, params);
    compare(&c, &gg, &near).unwrap();
    assert!(!g.scored_from_uniform_tables());
}

#[test]
fn a_deliberately_wrong_gpu_result_is_caught() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    equivalence::a_deliberately_wrong_result_is_caught(&mut g);
}

#[test]
fn edge_cases() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    equivalence::edge_cases(&mut g);
}

#[test]
fn resident_batch_rescored_with_moving_obstacles() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    equivalence::resident_batch_rescored(&mut g);
}

#[test]
fn slabs_mixed_with_single_planes_match_the_cpu() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    equivalence::slabs_mixed_with_single_planes(&mut g);
}

#[test]
fn allowed_contact_masks_match_the_cpu() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    equivalence::allowed_contact_masks(&mut g);
}

#[test]
fn batches_larger_than_one_binding_are_split() {
    // 4 KiB bindings: 85 frame poses each
    let Some(mut g) = gpu(&GpuOptions {
        max_chunk_bytes: Some(4096),
        ..Default::default()
    }) else {
        return;
    };
    let mut rng = Rng::new(31);
    let params = CostParams {
        delta: 0.01,
        profile: true,
    };
    // rows that fit (3 steps x up to 6 frames <= 864 B): many chunks of whole rows
    let (batch, obs) = random_case(&mut rng, 100, 3, 8, 3);
    let (c, gg, n) = both(&mut g, batch, &obs, params);
    compare(&c, &gg, &n).unwrap();
    // rows longer than one binding: split into segments of steps and recombined
    let (batch, obs) = random_case(&mut rng, 3, 700, 8, 3);
    let (c, gg, n) = both(&mut g, batch, &obs, params);
    compare(&c, &gg, &n).unwrap();
    // a first collision deep in the last segments of a split row
    let far = PackedPoint {
        x: 5.0,
        y: 5.0,
        z: 5.0,
        r: 0.01,
    };
    let mut pts = vec![far; 2 * 700 * 8];
    pts[(700 + 523) * 8 + 3] = PackedPoint {
        x: 0.0,
        y: 0.0,
        z: 0.5,
        r: 0.01,
    };
    pts[(700 + 640) * 8 + 1] = PackedPoint {
        x: 0.0,
        y: 0.0,
        z: 0.5,
        r: 0.01,
    };
    let batch = Batch::from_world_points(2, 700, 8, &pts);
    let obs = vec![box_planes(
        [0.0, 0.0, 0.5],
        [0.1, 0.1, 0.1],
        &nalgebra::Rotation3::identity(),
    )];
    let (c, gg, n) = both(&mut g, batch, &obs, params);
    compare(&c, &gg, &n).unwrap();
    let f = gg[1].first_collision.unwrap();
    assert_eq!((f.step, f.point, f.obstacle), (523, 3, 0));
    assert_eq!(gg[1].colliding_samples, 2);
    assert!(gg[0].first_collision.is_none());
    // a step wider than a binding is refused, clearly
    let batch = Batch::from_world_points(1, 1, 100, &world_points(&mut rng, 1, 1, 100));
    let e = g.load(Arc::new(batch)).unwrap_err();
    assert!(e.to_string().contains("storage binding limit"), "{e}");
}

#[test]
fn gpu_timestamps_give_the_devices_kernel_time() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let (batch, obstacles) = postgrasp::bench::random_cost_case(300, 100, 20, 3, 11);
    g.load(Arc::new(batch)).unwrap();
    g.score(&obstacles, &CostParams::default()).unwrap();
    let t = g.timing();
    match t.device_kernel_s {
        // the device's interval lies inside the host's submit-to-finish wait
        Some(d) => {
            assert!(g.has_timestamps());
            assert!(
                d > 0.0 && d <= t.kernel_s * 1.05 + 1e-4,
                "{d} s vs host {}",
                t.kernel_s
            );
        }
        None => assert!(
            !g.has_timestamps(),
            "the adapter has timestamp queries but the score gave no device time"
        ),
    }
}

/// The device's transposition of the resident poses (transpose_poses.wgsl) against its
/// CPU twin, chunk by chunk, on a batch split into several chunks; and a wrong order
/// (the batch's own) is told apart.
#[test]
fn resident_poses_are_transposed_as_the_cpu_twin_does() {
    let Some(mut g) = gpu(&GpuOptions {
        max_chunk_bytes: Some(48 * 8 * 100 * 7),
        ..GpuOptions::default()
    }) else {
        return;
    };
    let (batch, _) = postgrasp::bench::random_cost_case(20, 100, 20, 1, 5);
    let frames = batch.frames();
    let per_row = batch.steps * frames;
    let batch = Arc::new(batch);
    g.load(batch.clone()).unwrap();
    assert!(g.chunks() >= 3, "{} chunks", g.chunks());
    let mut row = 0;
    for c in 0..g.chunks() {
        let got = g.resident_poses(c).unwrap();
        let rows = got.len() / 3 / per_row;
        let src = &batch.poses[row * per_row..(row + rows) * per_row];
        let want = postgrasp::cost::reference::transpose_poses(src, frames);
        assert_eq!(got, want, "chunk {c}");
        let untransposed: &[[f32; 4]] = bytemuck::cast_slice(src);
        assert_ne!(got.as_slice(), untransposed, "chunk {c}");
        row += rows;
    }
    assert_eq!(row, batch.rows);
}

/// llvmpipe ends an invocation's loops after 65,535 iterations in all, silently: a
/// score that could run longer is refused there, with the reason, and every score it
/// takes matches the CPU (400 spheres in 4 frames against more and more boxes, one step
/// and two per invocation). On other adapters every score must match.
/// Scores beyond llvmpipe's loop limit (400 spheres against 20-40 boxes, one and two
/// steps per invocation) were cut short there, then refused; now their obstacles are
/// split into passes, and every case equals the CPU on every adapter.
#[test]
fn scores_beyond_llvmpipes_loop_limit_are_split_into_passes_and_match() {
    let Some(mut g) = gpu(&GpuOptions::default()) else {
        return;
    };
    let llvmpipe = postgrasp::cost::CostBackend::name(&g).contains("llvmpipe");
    let mut split = 0;
    for (steps, boxes) in [
        (1, 20),
        (1, 26),
        (1, 28),
        (1, 40),
        (65, 12),
        (65, 14),
        (65, 20),
    ] {
        let mut rng = Rng::new(3);
        let (batch, obs) = random_case(&mut rng, 2, steps, 400, boxes);
        let near = equivalence::near_plane(&batch, &obs);
        let packed = postgrasp::batch::PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
        let batch = Arc::new(batch);
        let params = CostParams::default();
        let c = postgrasp::cost::reference::ReferenceBackend::new()
            .evaluate(batch.clone(), &packed, &params)
            .unwrap();
        let gg = g
            .evaluate(batch, &packed, &params)
            .unwrap_or_else(|e| panic!("{steps} steps, {boxes} boxes: {e}"));
        compare(&c, &gg, &near).unwrap_or_else(|e| panic!("{steps} steps, {boxes} boxes: {e}"));
        split += (g.score_passes() > 1) as usize;
    }
    match llvmpipe {
        true => assert!(split >= 3, "{split} scores split"),
        false => assert_eq!(split, 0, "no limit, no split"),
    }
}

/// Scores split into passes (forced on any adapter by `max_loop_iterations`) combine
/// into the CPU's rows: costs, colliding samples, the least clearance, the first
/// collision across passes and the profile; the obstacles split, then the frames too;
/// one frame against one obstacle beyond the limit is refused, never cut short.
#[test]
fn scores_split_into_passes_combine_into_the_cpus_rows() {
    // the first seed from 31 whose spheres ride on at least 3 frames (to split)
    let (batch, obs) = (31..)
        .map(|seed| random_case(&mut Rng::new(seed), 24, 130, 60, 6))
        .find(|(b, _)| b.table.frames.len() >= 3)
        .unwrap();
    let near = equivalence::near_plane(&batch, &obs);
    let packed = postgrasp::batch::PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
    let ranges = postgrasp::cost::gpu::layout::GpuObstacles::new(&packed).ranges;
    let counts: Vec<u32> = batch.table.frames.iter().map(|f| f.count).collect();
    // 130 steps: 3 per invocation
    let bound = |frames: &[u32], r: &[[u32; 4]]| {
        postgrasp::cost::gpu::layout::loop_iterations_bound(3, frames, r)
    };
    let batch = Arc::new(batch);
    let mut cpu = postgrasp::cost::reference::ReferenceBackend::new();
    cpu.load(batch.clone()).unwrap();
    let score = |limit: u64, params: &CostParams| {
        let mut g = gpu(&GpuOptions {
            max_loop_iterations: Some(limit),
            ..Default::default()
        })?;
        let rows = g.evaluate(batch.clone(), &packed, params);
        Some((rows, g.score_passes()))
    };
    // the most spheres in a frame: one box against it alone is the least a split needs
    let (most, _) = counts
        .iter()
        .enumerate()
        .rev()
        .max_by_key(|(_, n)| **n)
        .unwrap();
    let least = bound(&counts[most..most + 1], &ranges[..1]);
    for profile in [false, true] {
        let params = CostParams {
            profile,
            ..Default::default()
        };
        let c = cpu.score(&packed, &params).unwrap();
        assert!(
            c.iter()
                .any(|r| r.first_collision.is_some_and(|f| f.obstacle > 0)),
            "some first collisions are in later passes"
        );
        // all at once, two boxes at a time, each box alone, then the frames split too
        for (limit, passes) in [
            (bound(&counts, &ranges), Some(1)),
            (bound(&counts, &ranges[..2]), Some(3)),
            (bound(&counts, &ranges[..1]), Some(6)),
            (bound(&counts, &ranges[..1]) - 1, None),
            (least, None),
        ] {
            let Some((rows, took)) = score(limit, &params) else {
                return;
            };
            let gg = rows.unwrap_or_else(|e| panic!("limit {limit}: {e}"));
            match passes {
                Some(n) => assert_eq!(took, n, "limit {limit}"),
                None => assert!(took > 6, "limit {limit}: {took} passes"),
            }
            compare(&c, &gg, &near)
                .unwrap_or_else(|e| panic!("{took} passes, profile {profile}: {e}"));
        }
    }
    let Some((rows, _)) = score(least - 1, &CostParams::default()) else {
        return;
    };
    let e = rows.unwrap_err().to_string();
    assert!(
        e.contains(&format!("frame {most}'s {} body spheres", counts[most]))
            && e.contains("obstacle 0")
            && e.contains("cut short")
            && e.contains("--backend cpu"),
        "{e}"
    );
}

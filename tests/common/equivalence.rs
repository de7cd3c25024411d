//! The equivalence rule every backend meets against the f64 reference, and the seeded
//! cases it is checked on (used by the GPU and the SIMD CPU tests).
#![allow(dead_code)]

use std::sync::Arc;

use postgrasp::batch::{Batch, PackedObstacles, PackedPoint, SphereTable};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::cost::{CostBackend, CostParams, RowCost};
use postgrasp::rng::Rng;
use postgrasp::scene::box_planes;

/// Random rows of posed frames carrying spheres (random local offsets and radii, random
/// rotations), and random boxes.
pub fn random_case(
    rng: &mut Rng,
    rows: usize,
    steps: usize,
    points: usize,
    boxes: usize,
) -> (Batch, Vec<Vec<[f64; 4]>>) {
    let frames = 1 + (rng.next_u64() % points.clamp(1, 6) as u64) as usize;
    let mut per_frame = vec![Vec::new(); frames];
    for j in 0..points {
        per_frame[j * frames / points.max(1)].push(PackedPoint {
            x: rng.uniform(-0.15, 0.15) as f32,
            y: rng.uniform(-0.15, 0.15) as f32,
            z: rng.uniform(-0.15, 0.15) as f32,
            r: rng.uniform(0.0, 0.08) as f32,
        });
    }
    let mut batch = Batch::zeros(rows, steps, SphereTable::new(&per_frame));
    for p in batch.poses.iter_mut() {
        *p = postgrasp::bench::random_pose(rng);
    }
    let mut obs = Vec::new();
    for _ in 0..boxes {
        let c = [
            rng.uniform(-0.5, 0.5),
            rng.uniform(-0.5, 0.5),
            rng.uniform(0.1, 0.9),
        ];
        let s = [
            rng.uniform(0.05, 0.4),
            rng.uniform(0.05, 0.4),
            rng.uniform(0.05, 0.4),
        ];
        let rot = nalgebra::Rotation3::from_euler_angles(
            rng.uniform(-1.0, 1.0),
            rng.uniform(-1.0, 1.0),
            rng.uniform(-3.0, 3.0),
        );
        obs.push(box_planes(c, s, &rot));
    }
    (batch, obs)
}

/// World points `[row][step][point]` with random radii constant per point.
pub fn world_points(rng: &mut Rng, rows: usize, steps: usize, points: usize) -> Vec<PackedPoint> {
    let radii: Vec<f32> = (0..points).map(|_| rng.uniform(0.0, 0.08) as f32).collect();
    (0..rows * steps * points)
        .map(|e| PackedPoint {
            x: rng.uniform(-0.6, 0.6) as f32,
            y: rng.uniform(-0.6, 0.6) as f32,
            z: rng.uniform(0.0, 1.0) as f32,
            r: radii[e % points],
        })
        .collect()
}

/// The equivalence rule: costs within 1e-5 relative + 1e-6, the same colliding counts
/// and first collisions (unless some sample is within `tol` of a plane), the same argmin
/// when the costs differ by more than the tolerance. Returns the first violation.
pub fn compare(cpu: &[RowCost], gpu: &[RowCost], near_plane: &[bool]) -> Result<(), String> {
    if cpu.len() != gpu.len() {
        return Err(format!("{} rows vs {}", cpu.len(), gpu.len()));
    }
    let tol = |c: f64| 1e-5 * c.abs() + 1e-6;
    for (i, (c, g)) in cpu.iter().zip(gpu).enumerate() {
        if (c.cost - g.cost).abs() > tol(c.cost) {
            return Err(format!("row {i}: J cpu {} gpu {}", c.cost, g.cost));
        }
        if !near_plane[i] {
            if c.colliding_samples != g.colliding_samples {
                return Err(format!(
                    "row {i}: colliding cpu {} gpu {}",
                    c.colliding_samples, g.colliding_samples
                ));
            }
            if c.first_collision != g.first_collision {
                return Err(format!(
                    "row {i}: first collision {:?} vs {:?}",
                    c.first_collision, g.first_collision
                ));
            }
        }
        let (a, b) = (c.min_clearance, g.min_clearance);
        if a.is_finite() != b.is_finite() || (a.is_finite() && (a - b).abs() > 1e-5) {
            return Err(format!("row {i}: min d/2 cpu {a} gpu {b}"));
        }
        if let (Some(pc), Some(pg)) = (&c.profile, &g.profile) {
            if pc.len() != pg.len() {
                return Err(format!(
                    "row {i}: profile lengths {} vs {}",
                    pc.len(),
                    pg.len()
                ));
            }
            // one step can hang on a single near-collision term, whose f32 distance is
            // good to ~1e-7 m against delta: per-step costs agree to 1e-4
            for (k, (x, y)) in pc.iter().zip(pg).enumerate() {
                if (x - y).abs() > 1e-4 * x.abs() + 1e-6 {
                    return Err(format!("row {i} step {k}: profile {x} vs {y}"));
                }
            }
        }
    }
    let argmin = |v: &[RowCost]| {
        v.iter()
            .enumerate()
            .min_by(|a, b| a.1.cost.total_cmp(&b.1.cost))
            .map(|x| x.0)
    };
    if let (Some(a), Some(b)) = (argmin(cpu), argmin(gpu))
        && a != b
        && (cpu[a].cost - cpu[b].cost).abs() > tol(cpu[a].cost)
    {
        return Err(format!("argmin cpu {a} gpu {b}"));
    }
    Ok(())
}

/// Rows with some sample within 1e-5 of a plane (where f32 and f64 may disagree on "inside").
pub fn near_plane(batch: &Batch, obs: &[Vec<[f64; 4]>]) -> Vec<bool> {
    (0..batch.rows)
        .map(|r| {
            (0..batch.steps).any(|k| {
                (0..batch.points()).any(|j| {
                    let (w, rr) = batch.world_sphere(r, k, j);
                    obs.iter().any(|planes| {
                        planes.iter().any(|p| {
                            let dh = p[0] * w[0] + p[1] * w[1] + p[2] * w[2] - p[3] - rr;
                            dh.abs() < 1e-5
                        })
                    })
                })
            })
        })
        .collect()
}

pub fn both(
    g: &mut dyn CostBackend,
    batch: Batch,
    obs: &[Vec<[f64; 4]>],
    params: CostParams,
) -> (Vec<RowCost>, Vec<RowCost>, Vec<bool>) {
    let packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
    let near = near_plane(&batch, obs);
    let batch = Arc::new(batch);
    let c = ReferenceBackend::new()
        .evaluate(batch.clone(), &packed, &params)
        .unwrap();
    let gg = g.evaluate(batch, &packed, &params).unwrap();
    (c, gg, near)
}

/// Twelve seeded random batches (collisions among them; frames of at most
/// `DIRECT_SPHERES` spheres and larger ones among them) agree with the reference.
pub fn seeded_random_batches(g: &mut dyn CostBackend) {
    let mut rng = Rng::new(2024);
    let (mut collided, mut direct, mut clustered) = (0, 0, 0);
    // up to six frames: up to six times a direct frame's spheres makes both kinds
    let most = 6 * postgrasp::batch::DIRECT_SPHERES as u64;
    for case in 0..12 {
        let rows = 1 + (rng.next_u64() % 40) as usize;
        let steps = 1 + (rng.next_u64() % 300) as usize;
        let points = 1 + (rng.next_u64() % most) as usize;
        let boxes = (rng.next_u64() % 6) as usize;
        let (batch, obs) = random_case(&mut rng, rows, steps, points, boxes);
        direct += (batch.table.direct_spheres() > 0) as usize;
        clustered += (batch.table.clustered_frames() > 0) as usize;
        let params = CostParams {
            delta: rng.uniform(0.002, 0.05),
            profile: case % 3 == 0,
        };
        let (c, gg, near) = both(g, batch, &obs, params);
        collided += c.iter().filter(|r| r.colliding_samples > 0).count();
        compare(&c, &gg, &near).unwrap_or_else(|e| {
            panic!("case {case} ({rows}x{steps}x{points}, {boxes} boxes): {e}")
        });
    }
    assert!(collided > 0, "the cases include collisions");
    assert!(
        direct >= 3 && clustered >= 3,
        "{direct} direct, {clustered} clustered"
    );
}

/// Obstacles shifted by 1 mm or a wrong delta are rejected by [`compare`]; the right
/// result passes.
pub fn a_deliberately_wrong_result_is_caught(g: &mut dyn CostBackend) {
    let mut rng = Rng::new(99);
    let (batch, obs) = random_case(&mut rng, 20, 50, 10, 3);
    let params = CostParams::default();
    let near = near_plane(&batch, &obs);
    let packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
    let batch = Arc::new(batch);
    let cpu = ReferenceBackend::new()
        .evaluate(batch.clone(), &packed, &params)
        .unwrap();
    // the GPU scores obstacles shifted by 1 mm: the comparison must reject it
    let shifted: Vec<Vec<[f64; 4]>> = obs
        .iter()
        .map(|o| o.iter().map(|p| [p[0], p[1], p[2], p[3] + 1e-3]).collect())
        .collect();
    let wrong = g
        .evaluate(
            batch.clone(),
            &PackedObstacles::new(shifted.iter().map(|o| o.as_slice())),
            &params,
        )
        .unwrap();
    assert!(compare(&cpu, &wrong, &near).is_err());
    // and a wrong delta
    let wrong = g
        .score(
            &packed,
            &CostParams {
                delta: 0.0101,
                ..params
            },
        )
        .unwrap();
    assert!(compare(&cpu, &wrong, &near).is_err());
    // while the right one passes
    let right = g.score(&packed, &params).unwrap();
    compare(&cpu, &right, &near).unwrap();
}

/// No rows, one sample, no obstacles, a table plane, a point on a plane, one long row.
pub fn edge_cases(g: &mut dyn CostBackend) {
    let mut rng = Rng::new(7);
    let params = CostParams {
        delta: 0.01,
        profile: true,
    };
    // 0 grasps
    let (c, gg, n) = both(g, random_case(&mut rng, 0, 10, 5, 0).0, &[], params);
    assert!(c.is_empty() && gg.is_empty());
    compare(&c, &gg, &n).unwrap();
    // 1 grasp, 1 sample; 0 obstacles
    for boxes in [0, 2] {
        let (batch, obs) = random_case(&mut rng, 1, 1, 7, boxes);
        let (c, gg, n) = both(g, batch, &obs, params);
        compare(&c, &gg, &n).unwrap();
    }
    // an unbounded obstacle (a table) and a point exactly on a plane
    let table = vec![vec![[0.0, 0.0, 1.0, 0.25]]];
    let mut pts = world_points(&mut rng, 5, 40, 6);
    pts[3] = PackedPoint {
        x: 0.1,
        y: 0.2,
        z: 0.25,
        r: pts[3].r,
    };
    pts[9] = PackedPoint {
        x: 0.1,
        y: 0.2,
        z: 0.5 + pts[3].r,
        r: pts[3].r,
    };
    let batch = Batch::from_world_points(5, 40, 6, &pts);
    let (c, gg, n) = both(g, batch, &table, params);
    assert_eq!(
        c[0].first_collision.map(|f| f.step),
        gg[0].first_collision.map(|f| f.step)
    );
    compare(&c, &gg, &n).unwrap();
    // one long row: many samples
    let (batch, obs) = random_case(&mut rng, 1, 20_000, 4, 2);
    let (c, gg, n) = both(g, batch, &obs, params);
    compare(&c, &gg, &n).unwrap();
}

/// One resident batch scored against a moving box, then against sets of 0 to 5 boxes
/// in turn, with and without the per-step profile (a backend that keeps buffers or
/// bindings between scores must notice when their sizes change).
pub fn resident_batch_rescored(g: &mut dyn CostBackend) {
    let mut rng = Rng::new(5);
    let (batch, _) = random_case(&mut rng, 30, 60, 12, 0);
    let batch = Arc::new(batch);
    let mut cpu = ReferenceBackend::new();
    cpu.load(batch.clone()).unwrap();
    g.load(batch.clone()).unwrap();
    let params = CostParams::default();
    for k in 0..5 {
        let x = -0.4 + 0.2 * k as f64;
        let obs = vec![box_planes(
            [x, 0.0, 0.5],
            [0.2, 0.2, 0.2],
            &nalgebra::Rotation3::identity(),
        )];
        let packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
        let c = cpu.score(&packed, &params).unwrap();
        let gg = g.score(&packed, &params).unwrap();
        compare(&c, &gg, &near_plane(&batch, &obs)).unwrap();
    }
    for (k, n) in [1usize, 3, 1, 5, 0, 2, 5].into_iter().enumerate() {
        let obs: Vec<Vec<[f64; 4]>> = (0..n)
            .map(|b| {
                box_planes(
                    [-0.3 + 0.15 * b as f64, 0.1 * k as f64 - 0.2, 0.45],
                    [0.15, 0.25, 0.2],
                    &nalgebra::Rotation3::from_euler_angles(0.0, 0.0, 0.3 * b as f64),
                )
            })
            .collect();
        let packed = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
        let params = CostParams {
            profile: k % 2 == 1,
            ..CostParams::default()
        };
        let c = cpu.score(&packed, &params).unwrap();
        let gg = g.score(&packed, &params).unwrap();
        compare(&c, &gg, &near_plane(&batch, &obs))
            .unwrap_or_else(|e| panic!("set {k} ({n} boxes): {e}"));
        for (r, (a, b)) in c.iter().zip(&gg).enumerate() {
            match (&a.profile, &b.profile) {
                (None, None) => assert!(!params.profile),
                (Some(pa), Some(pb)) => {
                    assert_eq!(pa.len(), pb.len());
                    for (x, y) in pa.iter().zip(pb) {
                        assert!(
                            (x - y).abs() <= 1e-5 * x.abs().max(1.0),
                            "set {k} row {r}: step cost {x} against {y}"
                        );
                    }
                }
                _ => panic!("set {k} row {r}: a profile on one side only"),
            }
        }
    }
}

/// Skip masks (allowed contacts) agree, and do something.
pub fn allowed_contact_masks(g: &mut dyn CostBackend) {
    let mut rng = Rng::new(17);
    let (batch, obs) = random_case(&mut rng, 12, 40, 40, 3);
    let points = batch.points();
    let params = CostParams::default();
    // obstacle 0 skips every third sphere, obstacle 2 the first 35 (more than a word)
    let skips = [
        Some((0..points).map(|j| j % 3 == 0).collect::<Vec<bool>>()),
        None,
        Some((0..points).map(|j| j < 35).collect()),
    ];
    let plain = PackedObstacles::new(obs.iter().map(|o| o.as_slice()));
    let as_slices: Vec<Option<&[bool]>> = skips.iter().map(|s| s.as_deref()).collect();
    let masked = plain.clone().with_skips(&as_slices);
    let near = near_plane(&batch, &obs);
    let batch = Arc::new(batch);
    let mut cpu = ReferenceBackend::new();
    let c = cpu.evaluate(batch.clone(), &masked, &params).unwrap();
    let gg = g.evaluate(batch.clone(), &masked, &params).unwrap();
    compare(&c, &gg, &near).unwrap();
    // the masks do something, and the comparison sees it
    let unmasked = cpu.score(&plain, &params).unwrap();
    assert!(c.iter().zip(&unmasked).all(|(m, u)| m.cost < u.cost));
    assert!(compare(&unmasked, &gg, &near).is_err());
}

/// Obstacles that are not boxes: a box with a slanted cap (three slabs and a single
/// plane), a wedge (no opposite faces), and two opposite planes of an empty slab (`o1 +
/// o2 < 0`, which never pair), over clustered and direct frames, with collisions.
pub fn slabs_mixed_with_single_planes(g: &mut dyn CostBackend) {
    let mut rng = Rng::new(31);
    let s = 0.5f64.sqrt();
    let mut collided = 0;
    for case in 0..6 {
        let points = [5, 40, 17, 60, 3, 30][case];
        let (batch, mut obs) = random_case(&mut rng, 12, 70, points, 1);
        let cap = obs[0][0][3].abs() + 0.3;
        obs[0].insert(1, [0.0, s, s, cap]);
        obs.push(vec![
            [s, 0.0, s, 0.6],
            [-s, 0.0, s, 0.6],
            [0.0, 0.0, -1.0, -0.1],
            [0.0, 1.0, 0.0, 0.3],
            [0.0, -1.0, 0.0, 0.3],
        ]);
        if case % 2 == 1 {
            obs.push(vec![[1.0, 0.0, 0.0, -0.2], [-1.0, 0.0, 0.0, 0.1]]);
        }
        let params = CostParams {
            delta: 0.01,
            profile: case == 0,
        };
        let (c, gg, near) = both(g, batch, &obs, params);
        collided += c.iter().filter(|r| r.colliding_samples > 0).count();
        compare(&c, &gg, &near).unwrap_or_else(|e| panic!("case {case} ({points} points): {e}"));
    }
    assert!(collided > 0, "the cases include collisions");
}

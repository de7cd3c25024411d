//! Obstacles made of pieces are scored by their nearest piece: one term per (step,
//! sphere, object), `1 / (2 min_pieces h + delta)`. Every backend against a brute-force
//! minimum written here from the spheres' world centres, a box cut into slices against
//! the same box whole, and the sum over pieces (what a scorer without objects gives)
//! rejected.

mod common;

use std::sync::Arc;

use common::equivalence::{compare, near_plane, random_case};
use postgrasp::batch::{Batch, PackedObstacles};
use postgrasp::cost::cpu::{CpuBackend, Isa};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::cost::{CostBackend, CostParams, RowCost};
use postgrasp::rng::Rng;
use postgrasp::scene::box_planes;

/// `[[min, max]; 3]` boxes, axis-aligned, as plane lists.
fn aabb(lo: [f64; 3], hi: [f64; 3]) -> Vec<[f64; 4]> {
    let c = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
    let s = [0, 1, 2].map(|a| hi[a] - lo[a]);
    box_planes(c, s, &nalgebra::Rotation3::identity())
}

/// A box cut along x into `k` slices that tile it.
fn slices(lo: [f64; 3], hi: [f64; 3], k: usize) -> Vec<Vec<[f64; 4]>> {
    (0..k)
        .map(|i| {
            let x0 = lo[0] + (hi[0] - lo[0]) * i as f64 / k as f64;
            let x1 = lo[0] + (hi[0] - lo[0]) * (i + 1) as f64 / k as f64;
            aabb([x0, lo[1], lo[2]], [x1, hi[1], hi[2]])
        })
        .collect()
}

/// Per row: `J` and colliding (sample, sphere, object) terms, by brute force in f64
/// from the packed (f32) planes and the spheres' world centres.
fn brute_force(batch: &Batch, packed: &PackedObstacles, delta: f64) -> Vec<(f64, u32)> {
    let planes: Vec<Vec<[f64; 4]>> = (0..packed.len())
        .map(|i| {
            packed
                .plane_list(i)
                .iter()
                .map(|p| [p.nx as f64, p.ny as f64, p.nz as f64, p.o as f64])
                .collect()
        })
        .collect();
    (0..batch.rows)
        .map(|r| {
            let (mut cost, mut hits) = (0.0, 0u32);
            for k in 0..batch.steps {
                for j in 0..batch.points() {
                    let (c, rad) = batch.world_sphere(r, k, j);
                    for o in &packed.objects {
                        let h = (o.first..o.first + o.count)
                            .map(|i| {
                                planes[i as usize]
                                    .iter()
                                    .map(|p| {
                                        (p[0] * c[0] + p[1] * c[1] + p[2] * c[2] - p[3] - rad)
                                            .max(0.0)
                                    })
                                    .sum::<f64>()
                            })
                            .fold(f64::INFINITY, f64::min);
                        cost += 1.0 / (2.0 * h + delta);
                        hits += (h <= 0.0) as u32;
                    }
                }
            }
            (cost, hits)
        })
        .collect()
}

fn score(
    b: &mut dyn CostBackend,
    batch: &Arc<Batch>,
    o: &PackedObstacles,
    delta: f64,
) -> Vec<RowCost> {
    let params = CostParams {
        delta,
        profile: false,
    };
    b.evaluate(batch.clone(), o, &params).expect("scored")
}

/// Objects of random pieces (overlapping, apart, one inside another) with one-piece
/// boxes between them.
fn objects_case(rng: &mut Rng, boxes: &[Vec<[f64; 4]>]) -> (Vec<Vec<[f64; 4]>>, Vec<usize>) {
    let (mut planes, mut keys) = (Vec::new(), Vec::new());
    for (o, b) in boxes.iter().enumerate() {
        // every other obstacle an object of 2..9 pieces around a random centre
        if o % 2 == 0 {
            planes.push(b.clone());
            keys.push(o);
            continue;
        }
        let n = 2 + (rng.next_u64() % 8) as usize;
        let c = [
            rng.uniform(-0.4, 0.4),
            rng.uniform(-0.4, 0.4),
            rng.uniform(0.1, 0.8),
        ];
        // every other object's pieces turned each its own way (no shared normals)
        let turned = o % 4 != 1;
        for _ in 0..n {
            let lo = [0, 1, 2].map(|a| c[a] + rng.uniform(-0.3, 0.2));
            let hi = [0, 1, 2].map(|a| lo[a] + rng.uniform(0.02, 0.3));
            if turned {
                let centre = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
                let size = [0, 1, 2].map(|a| hi[a] - lo[a]);
                let rot = nalgebra::Rotation3::from_euler_angles(
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-1.0, 1.0),
                    rng.uniform(-3.0, 3.0),
                );
                planes.push(box_planes(centre, size, &rot));
            } else {
                planes.push(aabb(lo, hi));
            }
            keys.push(o);
        }
    }
    (planes, keys)
}

fn isas() -> Vec<Isa> {
    let isas: Vec<Isa> = [Isa::Avx512, Isa::Avx2, Isa::Portable]
        .into_iter()
        .filter(|i| i.available())
        .collect();
    assert!(!isas.is_empty());
    isas
}

#[test]
fn objects_of_pieces_match_a_brute_force_minimum_on_every_path() {
    let mut rng = Rng::new(77);
    let (mut collided, mut objects) = (0, 0);
    let most = 6 * postgrasp::batch::DIRECT_SPHERES as u64;
    for case in 0..10 {
        let rows = 1 + (rng.next_u64() % 12) as usize;
        let steps = 1 + (rng.next_u64() % 90) as usize;
        let points = 1 + (rng.next_u64() % most) as usize;
        let (batch, boxes) = random_case(&mut rng, rows, steps, points, 4 + case % 3);
        let (planes, keys) = objects_case(&mut rng, &boxes);
        let packed = PackedObstacles::new(planes.iter().map(|p| p.as_slice())).with_objects(&keys);
        assert!(packed.has_pieces());
        objects += packed.objects.iter().filter(|o| o.count > 1).count();
        let batch = Arc::new(batch);
        let delta = rng.uniform(0.002, 0.05);
        let want = brute_force(&batch, &packed, delta);
        let reference = score(&mut ReferenceBackend::new(), &batch, &packed, delta);
        let near = near_plane(&batch, &planes);
        for (r, (c, w)) in reference.iter().zip(&want).enumerate() {
            assert!(
                (c.cost - w.0).abs() <= 1e-9 * w.0,
                "case {case} row {r}: reference J {} brute force {}",
                c.cost,
                w.0
            );
            if !near[r] {
                assert_eq!(c.colliding_samples, w.1 as u64, "case {case} row {r}");
            }
            collided += (w.1 > 0) as usize;
        }
        for isa in isas() {
            let got = score(&mut CpuBackend::with_isa(isa), &batch, &packed, delta);
            compare(&reference, &got, &near)
                .unwrap_or_else(|e| panic!("case {case} {isa:?} ({rows}x{steps}x{points}): {e}"));
        }
        // the sum over every piece is another cost, and the rule says so
        let summed = PackedObstacles::new(planes.iter().map(|p| p.as_slice()));
        let wrong = score(&mut ReferenceBackend::new(), &batch, &summed, delta);
        assert!(
            compare(&reference, &wrong, &near).is_err(),
            "case {case}: summing every piece must not pass as the nearest piece"
        );
    }
    assert!(
        collided > 0 && objects >= 10,
        "{collided} colliding rows, {objects} objects"
    );
}

#[test]
fn a_box_cut_into_slices_scores_as_the_box() {
    let mut rng = Rng::new(5);
    let (lo, hi) = ([-0.2, -0.15, 0.2], [0.25, 0.1, 0.6]);
    let whole = PackedObstacles::new([aabb(lo, hi).as_slice()]);
    for k in [2, 7, 40] {
        let pieces = slices(lo, hi, k);
        let cut =
            PackedObstacles::new(pieces.iter().map(|p| p.as_slice())).with_objects(&vec![0; k]);
        let (batch, _) = random_case(&mut rng, 8, 60, 70, 0);
        let batch = Arc::new(batch);
        let delta = 0.01;
        let box_ref = score(&mut ReferenceBackend::new(), &batch, &whole, delta);
        let cut_ref = score(&mut ReferenceBackend::new(), &batch, &cut, delta);
        let near = vec![false; batch.rows];
        for (a, b) in box_ref.iter().zip(&cut_ref) {
            assert!(
                (a.cost - b.cost).abs() <= 1e-6 * a.cost,
                "{k} slices: J {} vs the box's {}",
                b.cost,
                a.cost
            );
            assert_eq!(a.colliding_samples, b.colliding_samples, "{k} slices");
        }
        for isa in isas() {
            let got = score(&mut CpuBackend::with_isa(isa), &batch, &cut, delta);
            let costs_only: Vec<RowCost> = got
                .iter()
                .zip(&box_ref)
                .map(|(g, b)| RowCost {
                    first_collision: b.first_collision,
                    min_clearance: b.min_clearance,
                    ..g.clone()
                })
                .collect();
            compare(&box_ref, &costs_only, &near)
                .unwrap_or_else(|e| panic!("{k} slices, {isa:?}: {e}"));
        }
        // the same slices summed count a far sphere k times
        let summed = PackedObstacles::new(pieces.iter().map(|p| p.as_slice()));
        let wrong = score(&mut ReferenceBackend::new(), &batch, &summed, delta);
        assert!(
            compare(&box_ref, &wrong, &near).is_err(),
            "{k} slices summed"
        );
    }
}

#[test]
fn objects_that_do_not_follow_on_are_refused() {
    let planes = slices([0.0; 3], [0.3, 0.3, 0.3], 3);
    let mut packed =
        PackedObstacles::new(planes.iter().map(|p| p.as_slice())).with_objects(&[0, 0, 1]);
    packed.objects[1].first = 1; // overlaps the first object
    let (batch, _) = random_case(&mut Rng::new(1), 1, 3, 5, 0);
    let params = CostParams {
        delta: 0.01,
        profile: false,
    };
    for b in [
        &mut ReferenceBackend::new() as &mut dyn CostBackend,
        &mut CpuBackend::new(),
    ] {
        let e = b
            .evaluate(Arc::new(batch.clone()), &packed, &params)
            .expect_err("refused");
        assert!(e.to_string().contains("object 1"), "{e}");
    }
}

#[test]
fn the_gpu_backend_scores_objects_of_pieces_by_their_nearest_piece() {
    let Some(mut g) = common::gpu(&Default::default()) else {
        return;
    };
    let mut rng = Rng::new(9);
    let (batch, boxes) = random_case(&mut rng, 6, 40, 50, 4);
    let (planes, keys) = objects_case(&mut rng, &boxes);
    let packed = PackedObstacles::new(planes.iter().map(|p| p.as_slice())).with_objects(&keys);
    let batch = Arc::new(batch);
    let reference = score(&mut ReferenceBackend::new(), &batch, &packed, 0.01);
    let got = score(&mut g, &batch, &packed, 0.01);
    let near = near_plane(&batch, &planes);
    compare(&reference, &got, &near).expect("the GPU backend's nearest pieces");
    // one-piece obstacles stay on the device
    let plain = PackedObstacles::new(boxes.iter().map(|p| p.as_slice()));
    let reference = score(&mut ReferenceBackend::new(), &batch, &plain, 0.01);
    let got = score(&mut g, &batch, &plain, 0.01);
    compare(&reference, &got, &near_plane(&batch, &boxes)).expect("boxes on the GPU");
}

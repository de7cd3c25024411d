//! The CPU reference cost on cases worked out by hand (paper eq. 11-13).

use std::sync::Arc;

use postgrasp::batch::{Batch, PackedObstacles, PackedPoint};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::cost::{CostBackend, CostParams};
use postgrasp::scene::box_planes;

fn unit_box() -> Vec<[f64; 4]> {
    box_planes([0.0; 3], [2.0; 3], &nalgebra::Rotation3::identity())
}

#[test]
fn one_point_one_box_known_distances() {
    // a sphere of radius 0.25: step 0: outside along x by 1.25 m -> d = 2; step 1:
    // inside -> d = 0; step 2: off a vertical edge by 0.75 m in x and y -> d = 2 * 1.0
    let pts = [
        PackedPoint {
            x: 2.25,
            y: 0.0,
            z: 0.0,
            r: 0.25,
        },
        PackedPoint {
            x: 0.5,
            y: 0.0,
            z: 0.0,
            r: 0.25,
        },
        PackedPoint {
            x: 1.75,
            y: 1.75,
            z: 0.0,
            r: 0.25,
        },
    ];
    let batch = Batch::from_world_points(1, 3, 1, &pts);
    let planes = unit_box();
    let obs = PackedObstacles::new([planes.as_slice()]);
    let delta = 0.01;
    let r = ReferenceBackend::new()
        .evaluate(
            Arc::new(batch),
            &obs,
            &CostParams {
                delta,
                profile: true,
            },
        )
        .unwrap();
    let want = [1.0 / (2.0 + delta), 1.0 / delta, 1.0 / (2.0 + delta)];
    assert!(
        (r[0].cost - want.iter().sum::<f64>()).abs() < 1e-12,
        "{}",
        r[0].cost
    );
    let prof = r[0].profile.as_ref().unwrap();
    for (p, w) in prof.iter().zip(want) {
        assert!((p - w).abs() < 1e-12);
    }
    assert_eq!(r[0].colliding_samples, 1);
    let f = r[0].first_collision.unwrap();
    assert_eq!((f.step, f.point, f.obstacle), (1, 0, 0));
    assert_eq!(r[0].min_clearance, 0.0);
}

#[test]
fn a_sphere_touching_a_table_plane_collides_and_one_above_does_not() {
    // a single plane is an unbounded obstacle: the table z <= 0
    let table = [[0.0, 0.0, 1.0, 0.0]];
    let obs = PackedObstacles::new([table.as_slice()]);
    let pts = vec![
        PackedPoint {
            x: 0.3,
            y: 0.0,
            z: 0.05,
            r: 0.05,
        }, // touching: d = 0
        PackedPoint {
            x: 0.3,
            y: 0.0,
            z: 0.15,
            r: 0.05,
        }, // 0.1 above: d = 0.2
    ];
    let batch = Batch::from_world_points(2, 1, 1, &pts);
    let r = ReferenceBackend::new()
        .evaluate(Arc::new(batch), &obs, &CostParams::default())
        .unwrap();
    assert_eq!(r[0].colliding_samples, 1);
    assert_eq!(r[1].colliding_samples, 0);
    // conservative: at most the true 0.1 m, short of it by the bound's margin at most
    let c = r[1].min_clearance;
    assert!(c <= 0.1 + 1e-7 && c > 0.1 - 3e-6, "{c}");
    assert!((r[1].cost - 1.0 / (0.2 + 0.01)).abs() < 1e-4);
}

#[test]
fn no_obstacles_cost_nothing_and_an_unloaded_backend_says_so() {
    let table = postgrasp::batch::SphereTable::new(&[vec![
        PackedPoint {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            r: 0.1,
        };
        2
    ]]);
    let batch = Batch::zeros(3, 4, table.clone());
    let r = ReferenceBackend::new()
        .evaluate(
            Arc::new(batch),
            &PackedObstacles::default(),
            &CostParams::default(),
        )
        .unwrap();
    assert_eq!(r.len(), 3);
    assert!(
        r.iter()
            .all(|c| c.cost == 0.0 && c.colliding_samples == 0 && c.min_clearance.is_infinite())
    );
    let e = ReferenceBackend::new()
        .score(&PackedObstacles::default(), &CostParams::default())
        .unwrap_err();
    assert!(e.to_string().contains("before load"));
    let bad = Batch {
        rows: 2,
        steps: 2,
        table,
        poses: vec![],
    };
    assert!(ReferenceBackend::new().load(Arc::new(bad)).is_err());
}

/// Eq. 11-13 by brute force: every sphere posed in the world, every plane evaluated.
fn brute_force(batch: &Batch, obs: &[Vec<[f64; 4]>], delta: f64) -> Vec<(f64, u64)> {
    (0..batch.rows)
        .map(|r| {
            let (mut j_cost, mut hits) = (0.0, 0);
            for k in 0..batch.steps {
                for j in 0..batch.points() {
                    let (w, rr) = batch.world_sphere(r, k, j);
                    for planes in obs {
                        let h: f64 = planes
                            .iter()
                            .map(|p| (p[0] * w[0] + p[1] * w[1] + p[2] * w[2] - p[3] - rr).max(0.0))
                            .sum();
                        j_cost += 1.0 / (2.0 * h + delta);
                        hits += (h <= 0.0) as u64;
                    }
                }
            }
            (j_cost, hits)
        })
        .collect()
}

#[test]
fn posed_frames_give_eq_11_13_exactly_as_brute_force_and_a_wrong_plane_shows() {
    // rotated frames carrying many spheres, boxes near and far: the kernel's bound
    // decisions (linear planes, straddled planes) must add up to the brute-force cost
    let (batch, packed) = postgrasp::bench::random_cost_case(40, 30, 48, 6, 11);
    let obs = postgrasp::cost::reference::widen(&packed, 0).planes;
    let delta = 0.01;
    let batch = Arc::new(batch);
    let got = ReferenceBackend::new()
        .evaluate(
            batch.clone(),
            &packed,
            &CostParams {
                delta,
                profile: false,
            },
        )
        .unwrap();
    let want = brute_force(&batch, &obs, delta);
    let mut collided = 0;
    for (g, w) in got.iter().zip(&want) {
        assert!((g.cost - w.0).abs() <= 1e-9 * w.0, "{} vs {}", g.cost, w.0);
        assert_eq!(g.colliding_samples, w.1);
        collided += w.1;
    }
    assert!(collided > 0, "the case has collisions");
    // the comparison can fail: one plane moved by 1 mm changes the costs
    let mut moved = obs.clone();
    moved[0][0][3] += 1e-3;
    let wrong = brute_force(&batch, &moved, delta);
    assert!(
        got.iter()
            .zip(&wrong)
            .any(|(g, w)| (g.cost - w.0).abs() > 1e-9 * w.0)
    );
}

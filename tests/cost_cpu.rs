//! The CPU reference cost on cases worked out by hand (paper eq. 11-13).

use std::sync::Arc;

use postgrasp::batch::{Batch, PackedObstacles, PackedPoint};
use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::{CostBackend, CostParams};
use postgrasp::scene::box_planes;

fn unit_box() -> Vec<[f64; 4]> {
    box_planes([0.0; 3], [2.0; 3], &nalgebra::Rotation3::identity())
}

#[test]
fn one_point_one_box_known_distances() {
    // step 0: outside along x by 1 m -> d = 2; step 1: inside -> d = 0;
    // step 2: off a vertical edge by 0.25 m in x and y with r = 0.25 -> d = 2 * 0.5
    let pts = [
        PackedPoint {
            x: 2.0,
            y: 0.0,
            z: 0.0,
            r: 0.0,
        },
        PackedPoint {
            x: 0.5,
            y: 0.0,
            z: 0.0,
            r: 0.0,
        },
        PackedPoint {
            x: 1.5,
            y: 1.5,
            z: 0.0,
            r: 0.25,
        },
    ];
    let batch = Batch {
        rows: 1,
        steps: 3,
        points: 1,
        data: pts.to_vec(),
    };
    let planes = unit_box();
    let obs = PackedObstacles::new([planes.as_slice()]);
    let delta = 0.01;
    let r = CpuBackend::new()
        .evaluate(
            Arc::new(batch),
            &obs,
            &CostParams {
                delta,
                profile: true,
            },
        )
        .unwrap();
    let want = [1.0 / (2.0 + delta), 1.0 / delta, 1.0 / (1.0 + delta)];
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
    let batch = Batch {
        rows: 2,
        steps: 1,
        points: 1,
        data: pts,
    };
    let r = CpuBackend::new()
        .evaluate(Arc::new(batch), &obs, &CostParams::default())
        .unwrap();
    assert_eq!(r[0].colliding_samples, 1);
    assert_eq!(r[1].colliding_samples, 0);
    assert!((r[1].min_clearance - 0.1).abs() < 1e-7);
    assert!((r[1].cost - 1.0 / (0.2 + 0.01)).abs() < 1e-4);
}

#[test]
fn no_obstacles_cost_nothing_and_an_unloaded_backend_says_so() {
    let batch = Batch::zeros(3, 4, 2);
    let r = CpuBackend::new()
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
    let e = CpuBackend::new()
        .score(&PackedObstacles::default(), &CostParams::default())
        .unwrap_err();
    assert!(e.to_string().contains("before load"));
    let bad = Batch {
        rows: 2,
        steps: 2,
        points: 2,
        data: vec![],
    };
    assert!(CpuBackend::new().load(Arc::new(bad)).is_err());
}

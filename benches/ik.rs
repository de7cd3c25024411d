//! Criterion benches for IK on the Panda: `ik/cold`, `ik/warm`, `ik/trajectory100`,
//! eight in lanes, and four IK branches of two grasps, together and one grasp at a time.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use nalgebra::{Translation3, Vector3};
use postgrasp::ik::{self, IkData, IkParams};
use postgrasp::robot::{Chain, Pose};

fn benches(c: &mut Criterion) {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
    let chain = Chain::from_urdf_file(&p, "panda_link0", "panda_hand_tcp").expect("panda loads");
    let truth = [0.3, -0.4, 0.2, -2.0, 0.1, 1.9, 0.4];
    let target = chain.tip_pose(&truth);
    let mid: Vec<f64> = chain
        .dofs
        .iter()
        .map(|d| 0.5 * (d.lower + d.upper))
        .collect();
    let warm_seed: Vec<f64> = truth
        .iter()
        .enumerate()
        .map(|(i, v)| v + if i % 2 == 0 { 0.05 } else { -0.05 })
        .collect();
    let mut data = IkData::new(&chain);
    let cold = IkParams {
        tol_position: 1e-5,
        tol_rotation: 1e-5,
        ..IkParams::default()
    };
    c.bench_function("ik/cold", |b| {
        b.iter(|| {
            black_box(ik::solve(
                &chain,
                &cold,
                black_box(&target),
                &mid,
                &mut data,
            ))
        })
    });
    let warm = IkParams {
        max_restarts: 0,
        ..IkParams::default()
    };
    c.bench_function("ik/warm", |b| {
        b.iter(|| {
            black_box(ik::solve(
                &chain,
                &warm,
                black_box(&target),
                &warm_seed,
                &mut data,
            ))
        })
    });
    let start = chain.tip_pose(&truth);
    let poses: Vec<Pose> = (0..100)
        .map(|k| {
            let t = k as f64 / 99.0;
            Pose::from_parts(
                Translation3::from(start.translation.vector + Vector3::new(0.1, -0.15, 0.1) * t),
                start.rotation,
            )
        })
        .collect();
    let tp = IkParams::default();
    c.bench_function("ik/trajectory100", |b| {
        b.iter(|| {
            black_box(ik::follow(
                &chain,
                &tp,
                black_box(&poses),
                &truth,
                &mut data,
            ))
        })
    });
    // eight trajectories side by side in vector lanes (as the sweep tracks), per call
    let lanes: Vec<Vec<Pose>> = (0..8)
        .map(|l| {
            let shift = Vector3::new(0.0, 0.004 * l as f64, 0.0);
            poses
                .iter()
                .map(|p| {
                    Pose::from_parts(Translation3::from(p.translation.vector + shift), p.rotation)
                })
                .collect()
        })
        .collect();
    let starts: Vec<Vec<f64>> = lanes
        .iter()
        .map(|t| ik::solve(&chain, &tp, &t[0], &truth, &mut data).q)
        .collect();
    let targets: Vec<&[Pose]> = lanes.iter().map(|t| t.as_slice()).collect();
    let q0: Vec<&[f64]> = starts.iter().map(|q| q.as_slice()).collect();
    c.bench_function("ik/trajectory100_x8_lanes", |b| {
        b.iter(|| {
            black_box(ik::follow_lanes(
                &chain,
                &tp,
                black_box(&targets),
                &q0,
                &mut data,
                None,
            ))
        })
    });
    // four IK branches of each of two grasps, as a sweep's group with `branches = 4`
    // solves them (every branch of both side by side in lanes), and one grasp at a time
    let two: Vec<&[Pose]> = vec![targets[0], targets[4]];
    c.bench_function("ik/branches4_x2_together", |b| {
        b.iter(|| {
            black_box(ik::solve_branches_of(
                &chain,
                &tp,
                black_box(&two),
                &truth,
                4,
                &mut data,
            ))
        })
    });
    c.bench_function("ik/branches4_x2_one_by_one", |b| {
        b.iter(|| {
            for t in &two {
                black_box(ik::solve_branches(
                    &chain,
                    &tp,
                    black_box(t),
                    &truth,
                    4,
                    &mut data,
                ));
            }
        })
    });
}

criterion_group!(ik_benches, benches);
criterion_main!(ik_benches);

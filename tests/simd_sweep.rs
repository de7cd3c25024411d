//! The SIMD CPU backend on real Panda scenes (444 fitted spheres in clusters, allowed
//! contacts, collisions), against the f64 reference: sweeps of the example scenes, and
//! row by row on the synthetic bench scene.

mod common;

use std::path::PathBuf;
use std::sync::Arc;

use common::equivalence::{compare, near_plane};
use common::isas;
use postgrasp::batch::PackedObstacles;
use postgrasp::cost::cpu::{CpuBackend, lane_frames};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::cost::{CostBackend, CostParams};
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

#[test]
fn simd_sweeps_equal_reference_sweeps_on_the_example_scenes() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let opts = SweepOptions {
        profile: true,
        ..Default::default()
    };
    for name in [
        "planar_fig3.toml",
        "peg_push.toml",
        "peg_rotate.toml",
        "pick_place.toml",
        "table_mount.toml",
    ] {
        let scene = Scene::load(&dir.join(name)).unwrap();
        let c = sweep::run(&scene, &mut ReferenceBackend::new(), &opts).unwrap();
        for isa in isas() {
            let g = sweep::run(&scene, &mut CpuBackend::with_isa(isa), &opts).unwrap();
            assert!(g.backend.starts_with("cpu (f32"), "{}", g.backend);
            assert_eq!(c.best, g.best, "{name} {isa:?}");
            assert_eq!(c.ranking, g.ranking, "{name} {isa:?}");
            for (a, b) in c.grasps.iter().zip(&g.grasps) {
                assert_eq!(a.cost.is_some(), b.cost.is_some());
                if let (Some(x), Some(y)) = (a.cost, b.cost) {
                    assert!(
                        (x - y).abs() <= 1e-5 * x.abs() + 1e-6,
                        "{name} {isa:?} {}: {x} vs {y}",
                        a.name
                    );
                }
                assert_eq!(
                    a.colliding_samples, b.colliding_samples,
                    "{name} {}",
                    a.name
                );
                assert_eq!(a.collision_free, b.collision_free);
                assert_eq!(a.first_collision, b.first_collision, "{name} {}", a.name);
            }
        }
    }
}

#[test]
fn clusters_hold_their_spheres() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let scene = Scene::load(&dir.join("pick_place.toml")).unwrap();
    let prepared = sweep::prepare(&scene, &SweepOptions::default()).unwrap();
    let table = &prepared.batch.table;
    let frames = lane_frames(table);
    let mut seen = vec![false; table.points()];
    let mut clusters = 0;
    for (f, fr) in frames.iter().zip(&table.frames) {
        let fc = [f.centre[0] as f64, f.centre[1] as f64, f.centre[2] as f64];
        for c in &f.clusters {
            clusters += 1;
            assert!(c.spheres.len() <= postgrasp::cost::cpu::CLUSTER_SPHERES);
            for (u, &j) in c.spheres.iter().zip(&c.index) {
                assert!(j >= fr.first && j < fr.first + fr.count);
                assert!(!seen[j as usize], "sphere {j} in two clusters");
                seen[j as usize] = true;
                // the record is the sphere, relative to the cluster's centre
                let s = &table.spheres[j as usize];
                for a in 0..3 {
                    let back = fc[a] + c.centre[a] as f64 + u[a] as f64;
                    let orig = [s.x, s.y, s.z][a] as f64;
                    assert!((back - orig).abs() < 1e-6, "sphere {j}: {back} vs {orig}");
                }
                let d = (u[0] as f64).hypot(u[1] as f64).hypot(u[2] as f64) + u[3] as f64;
                assert!(d <= c.reach as f64, "sphere {j} sticks out of its cluster");
            }
        }
    }
    assert!(seen.iter().all(|s| *s), "every sphere in a cluster");
    assert!(
        clusters > frames.len(),
        "the Panda's frames are split ({clusters} clusters)"
    );
}

#[test]
fn rows_of_the_bench_scene_match_the_reference() {
    let dir = tempdir("simd-bench");
    let o = postgrasp::bench::PipelineOptions {
        grasps: 120,
        samples: 37,
        boxes: 10,
        seed: 3,
        tolerance: None,
        pieces: 1,
    };
    let path = postgrasp::bench::write_synthetic_scene(&dir, &o).unwrap();
    let scene = Scene::load(&path).unwrap();
    let prepared = sweep::prepare(&scene, &SweepOptions::default()).unwrap();
    let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
    let packed = PackedObstacles::new(planes.iter().map(|p| p.as_slice()));
    let params = CostParams {
        delta: scene.delta,
        profile: true,
    };
    let batch: Arc<_> = prepared.batch.clone();
    let near = near_plane(&batch, &planes);
    let reference = ReferenceBackend::new()
        .evaluate(batch.clone(), &packed, &params)
        .unwrap();
    assert!(reference.iter().any(|r| r.colliding_samples > 0));
    // one box crossing the workspace, as `live` moves it: clearances as well as contacts
    let mut reference_rt = ReferenceBackend::new();
    reference_rt.load(batch.clone()).unwrap();
    let crossing: Vec<Vec<Vec<[f64; 4]>>> = (0..4)
        .map(|f| {
            vec![postgrasp::scene::box_planes(
                [0.2 + 0.15 * f as f64, 0.0, 0.35],
                [0.12, 0.12, 0.3],
                &nalgebra::Rotation3::identity(),
            )]
        })
        .collect();
    let crossing_ref: Vec<_> = crossing
        .iter()
        .map(|o| {
            let r = reference_rt
                .score(
                    &PackedObstacles::new(o.iter().map(|p| p.as_slice())),
                    &params,
                )
                .unwrap();
            (r, near_plane(&batch, o))
        })
        .collect();
    assert!(
        crossing_ref
            .iter()
            .any(|(r, _)| r.iter().any(|x| x.min_clearance > 0.0))
    );
    assert!(
        crossing_ref
            .iter()
            .any(|(r, _)| r.iter().any(|x| x.colliding_samples > 0))
    );
    for isa in isas() {
        let mut b = CpuBackend::with_isa(isa);
        let got = b.evaluate(batch.clone(), &packed, &params).unwrap();
        compare(&reference, &got, &near).unwrap_or_else(|e| panic!("{isa:?}: {e}"));
        for (o, (r, n)) in crossing.iter().zip(&crossing_ref) {
            let got = b
                .score(
                    &PackedObstacles::new(o.iter().map(|p| p.as_slice())),
                    &params,
                )
                .unwrap();
            compare(r, &got, n).unwrap_or_else(|e| panic!("{isa:?}, one box: {e}"));
        }
        // a box moved by 2 mm is told apart
        let moved: Vec<Vec<[f64; 4]>> = planes
            .iter()
            .enumerate()
            .map(|(i, p)| {
                p.iter()
                    .map(|q| [q[0], q[1], q[2], q[3] + if i == 3 { 2e-3 } else { 0.0 }])
                    .collect()
            })
            .collect();
        let wrong = b
            .score(
                &PackedObstacles::new(moved.iter().map(|p| p.as_slice())),
                &params,
            )
            .unwrap();
        assert!(compare(&reference, &wrong, &near).is_err(), "{isa:?}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

fn tempdir(what: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("postgrasp-{what}-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn the_sampling_rule_bound_in_lanes_bounds_the_f64_one_tightly() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    for name in ["peg_push.toml", "pick_place.toml", "table_mount.toml"] {
        let scene = Scene::load(&dir.join(name)).unwrap();
        let prepared = sweep::prepare(&scene, &SweepOptions::default()).unwrap();
        let exact = sweep::max_step_displacement(&prepared.batch);
        assert!(exact > 0.0, "{name}");
        for isa in isas() {
            let m = postgrasp::cost::cpu::max_step_displacement(&prepared.batch, isa);
            assert!(m >= exact, "{name} {isa:?}: {m} < {exact}");
            assert!(
                m <= exact * (1.0 + 1e-4) + 2e-6,
                "{name} {isa:?}: {m} vs {exact}"
            );
        }
    }
}

/// Regression: a row's cost must not depend on the rows scored beside it. Rows share
/// lane groups (their leftover steps are packed together) and a lane group takes the
/// slower exact path when any lane needs it; once, that path rounded a term
/// differently, and a grasp's cost changed in its last digits with the grasps swept
/// beside it (Python's chunked sweeps then differed from whole ones).
#[test]
fn a_rows_cost_does_not_depend_on_the_rows_scored_beside_it() {
    let dir = tempdir("simd-neighbours");
    let o = postgrasp::bench::PipelineOptions {
        grasps: 90,
        samples: 37,
        boxes: 10,
        seed: 11,
        tolerance: None,
        pieces: 1,
    };
    let path = postgrasp::bench::write_synthetic_scene(&dir, &o).unwrap();
    let scene = Scene::load(&path).unwrap();
    let prepared = sweep::prepare(&scene, &SweepOptions::default()).unwrap();
    // a small box in the workspace and a far one: contacts, clearances (rows that
    // stay free) and far blocks all occur
    let all: Vec<Vec<[f64; 4]>> = [([0.6, 0.05, 0.4], 0.1), ([0.2, 0.7, 1.1], 0.2)]
        .iter()
        .map(|(c, s)| {
            postgrasp::scene::box_planes(*c, [*s, *s, *s], &nalgebra::Rotation3::identity())
        })
        .collect();
    let packed = PackedObstacles::new(all.iter().map(|p| p.as_slice()));
    let params = CostParams {
        delta: scene.delta,
        profile: false,
    };
    let batch = &prepared.batch;
    let sub = |rows: &[usize]| {
        let mut b = postgrasp::batch::Batch {
            rows: rows.len(),
            steps: batch.steps,
            table: batch.table.clone(),
            poses: Vec::with_capacity(rows.len() * batch.row_len()),
        };
        for &r in rows {
            b.poses.extend_from_slice(batch.row(r));
        }
        Arc::new(b)
    };
    for isa in isas() {
        let mut g = CpuBackend::with_isa(isa);
        g.load(batch.clone()).unwrap();
        let whole = g.score(&packed, &params).unwrap();
        assert!(whole.iter().any(|r| r.colliding_samples > 0));
        assert!(whole.iter().any(|r| r.min_clearance > 0.0));
        let n = batch.rows;
        for rows in [
            (1..n).collect::<Vec<_>>(),
            (0..n).rev().collect(),
            vec![n / 2],
            (0..n).step_by(3).collect(),
        ] {
            g.load(sub(&rows)).unwrap();
            let part = g.score(&packed, &params).unwrap();
            for (p, &r) in part.iter().zip(&rows) {
                let w = &whole[r];
                assert!(
                    p.cost.to_bits() == w.cost.to_bits()
                        && p.colliding_samples == w.colliding_samples
                        && p.first_collision == w.first_collision
                        && p.min_clearance.to_bits() == w.min_clearance.to_bits(),
                    "{isa:?}: row {r} alone or beside others: {p:?} against {w:?}"
                );
            }
        }
    }
}

//! `sweep` with the GPU backend equals the CPU backend on every example scene: the cost
//! (broad phase on the GPU) within the tolerance, the verdict (narrow phase) exactly;
//! on llvmpipe the scenes beyond its loop limit (mesh-made spheres against hundreds of
//! obstacles) too, their obstacles split into passes.

mod common;

use std::path::PathBuf;

use postgrasp::cost::gpu::GpuOptions;
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

#[test]
fn gpu_sweeps_equal_cpu_sweeps_on_the_example_scenes() {
    let Some(mut gpu) = common::gpu(&GpuOptions::default()) else {
        return;
    };
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let opts = SweepOptions {
        profile: true,
        ..Default::default()
    };
    let llvmpipe = postgrasp::cost::CostBackend::name(&gpu).contains("llvmpipe");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml") && !n.starts_with('_'))
        // robots read through `package://` from example-robot-data (found through
        // AMENT_PREFIX_PATH, which the CLI tests of tests/examples.rs set)
        .filter(|n| {
            !std::fs::read_to_string(dir.join(n))
                .unwrap()
                .contains("urdf = \"package://")
        })
        .collect();
    names.sort();
    assert!(names.len() >= 11, "{names:?}");
    let (mut split, mut pieces) = (Vec::new(), Vec::new());
    for name in &names {
        let name = name.as_str();
        let scene = Scene::load(&dir.join(name)).unwrap();
        let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
        if scene.pack_obstacles(&planes).has_pieces() {
            // scored on the CPU kernel by the GPU backend (the nearest piece)
            pieces.push(name);
        }
        let c = sweep::run(&scene, &mut ReferenceBackend::new(), &opts).unwrap();
        let g = sweep::run(&scene, &mut gpu, &opts).unwrap_or_else(|e| panic!("{name}: {e}"));
        if gpu.score_passes() > 1 {
            split.push(name);
        }
        assert!(g.backend.starts_with("gpu"), "{}", g.backend);
        assert_eq!(c.best, g.best, "{name}");
        assert_eq!(c.ranking, g.ranking, "{name}");
        for (a, b) in c.grasps.iter().zip(&g.grasps) {
            assert_eq!(a.feasible, b.feasible, "{name} {}", a.name);
            let (Some(x), Some(y)) = (a.cost, b.cost) else {
                assert_eq!(a.cost, b.cost, "{name} {}: infeasible on one side", a.name);
                continue;
            };
            assert!(
                (x - y).abs() <= 1e-5 * x.abs() + 1e-6,
                "{name} {}: {x} vs {y}",
                a.name
            );
            assert_eq!(
                a.colliding_samples, b.colliding_samples,
                "{name} {}",
                a.name
            );
            assert_eq!(a.collision_free, b.collision_free);
            assert_eq!(a.first_collision, b.first_collision, "{name} {}", a.name);
        }
    }
    // the scenes of obstacles made of pieces (shelf_mesh, table_cloud, workcell_urdf)
    // score their nearest pieces on the CPU kernel; llvmpipe's loop limit may split the
    // others into passes, no other adapter's
    assert!(pieces.len() >= 3, "obstacles of pieces: {pieces:?}");
    if !llvmpipe {
        assert!(split.is_empty(), "split: {split:?}");
    }
    eprintln!(
        "GPU sweeps equal the CPU's on {} scenes; obstacles of pieces (on the CPU kernel): {pieces:?}; split into passes (llvmpipe's loop limit): {split:?}",
        names.len()
    );
}

//! `sweep` with the GPU backend equals the CPU backend on every example scene: the cost
//! (broad phase on the GPU) within the tolerance, the verdict (narrow phase) exactly.

use std::path::PathBuf;

use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::gpu::{GpuBackend, GpuOptions};
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

#[test]
fn gpu_sweeps_equal_cpu_sweeps_on_the_example_scenes() {
    let mut gpu = match GpuBackend::new(&GpuOptions::default()) {
        Ok(g) => g,
        Err(e) => {
            if std::env::var("POSTGRASP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("POSTGRASP_REQUIRE_GPU=1 but no GPU backend: {e}");
            }
            eprintln!("\n!!! SKIPPING GPU TEST: {e}\n");
            return;
        }
    };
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
        let c = sweep::run(&scene, &mut CpuBackend::new(), &opts).unwrap();
        let g = sweep::run(&scene, &mut gpu, &opts).unwrap();
        assert!(g.backend.starts_with("gpu"), "{}", g.backend);
        assert_eq!(c.best, g.best, "{name}");
        assert_eq!(c.ranking, g.ranking, "{name}");
        for (a, b) in c.grasps.iter().zip(&g.grasps) {
            let (x, y) = (a.cost.unwrap(), b.cost.unwrap());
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
}

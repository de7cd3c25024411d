//! `sweep` with the GPU backend equals the CPU backend on every example scene: the cost
//! (broad phase on the GPU) within the tolerance, the verdict (narrow phase) exactly;
//! on llvmpipe a scene beyond its loop limit is refused instead (never cut short).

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
    let llvmpipe = postgrasp::cost::CostBackend::name(&gpu).contains("llvmpipe");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml") && !n.starts_with('_'))
        .collect();
    names.sort();
    assert!(names.len() >= 11, "{names:?}");
    let mut refused = Vec::new();
    for name in &names {
        let name = name.as_str();
        let scene = Scene::load(&dir.join(name)).unwrap();
        let c = sweep::run(&scene, &mut CpuBackend::new(), &opts).unwrap();
        let g = match sweep::run(&scene, &mut gpu, &opts) {
            Ok(g) => g,
            // llvmpipe's loop limit: refused, never cut short (see gpu_equivalence.rs)
            Err(e) if llvmpipe && e.to_string().contains("cut short") => {
                refused.push(name);
                continue;
            }
            Err(e) => panic!("{name}: {e}"),
        };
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
    // the scenes of a few boxes fit llvmpipe's limit; only those of mesh-made spheres
    // or obstacles (hundreds of each) may not
    assert!(
        refused.len() + 5 <= names.len(),
        "refused on {}: {refused:?}",
        postgrasp::cost::CostBackend::name(&gpu)
    );
    eprintln!(
        "GPU sweeps equal the CPU's on {} scenes; refused (llvmpipe's loop limit): {refused:?}",
        names.len() - refused.len()
    );
}

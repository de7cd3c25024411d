//! Criterion benches for the f32 SIMD cost kernel on `postgrasp bench`'s scene
//! (10,000 grasps x 100 samples, the body spheres at a 0.1 m fit tolerance):
//! `cost/one_shot_10_boxes` (a batch scored once, poses read from the batch),
//! `cost/kept_10_boxes` and `cost/kept_1_box` (scored again and again, as live does,
//! from the kept sphere centres).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use postgrasp::batch::PackedObstacles;
use postgrasp::bench::{PipelineOptions, TempDir, write_synthetic_scene};
use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::{CostBackend, CostParams};

fn benches(c: &mut Criterion) {
    let o = PipelineOptions {
        tolerance: Some(0.1),
        ..PipelineOptions::default()
    };
    let dir = TempDir::new("cost-bench").expect("a temporary folder");
    let path = write_synthetic_scene(dir.path(), &o).expect("the scene is written");
    let scene = postgrasp::scene::Scene::load(&path).expect("the scene loads");
    let opts = postgrasp::sweep::SweepOptions::default();
    let prepared = postgrasp::sweep::prepare(&scene, &opts).expect("IK and pack");
    let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
    let boxes10 = PackedObstacles::new(planes.iter().map(|p| p.as_slice()));
    let boxes1 = PackedObstacles::new(planes[..1].iter().map(|p| p.as_slice()));
    let params = CostParams {
        delta: scene.delta,
        profile: false,
    };
    let mut backend = CpuBackend::new();
    backend
        .load(prepared.batch.clone())
        .expect("the batch loads");
    let mut g = c.benchmark_group("cost");
    g.sample_size(20);
    g.bench_function("one_shot_10_boxes", |b| {
        b.iter(|| black_box(backend.score(&boxes10, &params).expect("scored")))
    });
    backend.prepare_rescoring().expect("kept values");
    g.bench_function("kept_10_boxes", |b| {
        b.iter(|| black_box(backend.score(&boxes10, &params).expect("scored")))
    });
    g.bench_function("kept_1_box", |b| {
        b.iter(|| black_box(backend.score(&boxes1, &params).expect("scored")))
    });
    g.finish();
}

criterion_group!(cost, benches);
criterion_main!(cost);

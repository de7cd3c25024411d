//! Criterion benches: `fk/tip`, `fk/all_frames`, `jacobian` (Panda, link0 -> hand_tcp).

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use postgrasp::robot::Chain;

fn panda() -> Chain {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
    Chain::from_urdf_file(&p, "panda_link0", "panda_hand_tcp").expect("panda loads")
}

fn benches(c: &mut Criterion) {
    let chain = panda();
    let q = [0.1, -0.6, 0.2, -2.2, 0.3, 1.7, 0.5];
    let mut data = chain.data();
    c.bench_function("fk/tip", |b| {
        b.iter(|| black_box(chain.tip_pose(black_box(&q))))
    });
    c.bench_function("fk/all_frames", |b| {
        b.iter(|| {
            chain.forward(black_box(&q), &mut data);
            black_box(&data.links);
        })
    });
    c.bench_function("jacobian", |b| {
        b.iter(|| {
            chain.forward_moving(black_box(&q), &mut data);
            chain.tip_jacobian(&mut data);
            black_box(&data.jacobian);
        })
    });
    c.bench_function("fk/all_frames+jacobian", |b| {
        b.iter(|| {
            chain.forward(black_box(&q), &mut data);
            chain.tip_jacobian(&mut data);
            black_box(&data.jacobian);
        })
    });
}

criterion_group!(kinematics, benches);
criterion_main!(kinematics);

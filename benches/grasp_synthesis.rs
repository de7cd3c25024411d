//! Criterion bench `grasps/blob_10k_1000`: 1,000 antipodal grasps of a 10,224-triangle
//! blob (a bumpy ellipsoid, 5 x 7 x 10 cm) for the Panda hand, all threads; and
//! `grasps/learned_blob_5k_1000`: the learned method (eq. 1-5) on the same blob as a
//! 5,000-point cloud, 1,000 candidates climbed and checked, the model learned once
//! from the can's demonstration (assets/demos/can_side.toml).

use std::path::Path;

use criterion::{Criterion, criterion_group, criterion_main};
use postgrasp::geometry::{ObjectMesh, TriMesh};
use postgrasp::grasp::{
    AntipodalParams, GraspObject, Gripper, LearnedParams, generate, learn, read_demonstrations,
    synthesize,
};

/// A UV sphere of 72 x 72 cells with radial bumps, scaled to an ellipsoid.
fn blob() -> TriMesh {
    let (nu, nv) = (72usize, 72usize);
    let mut v = vec![[0.0, 0.0, 1.0]];
    for i in 1..nv {
        let th = std::f64::consts::PI * i as f64 / nv as f64;
        for j in 0..nu {
            let ph = std::f64::consts::TAU * j as f64 / nu as f64;
            v.push([th.sin() * ph.cos(), th.sin() * ph.sin(), th.cos()]);
        }
    }
    v.push([0.0, 0.0, -1.0]);
    let idx = |i: usize, j: usize| (1 + (i - 1) * nu + (j % nu)) as u32;
    let mut t = Vec::new();
    for j in 0..nu {
        t.push([0, idx(1, j), idx(1, j + 1)]);
    }
    for i in 1..nv - 1 {
        for j in 0..nu {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            t.push([a, c, d]);
            t.push([a, d, b]);
        }
    }
    let last = (v.len() - 1) as u32;
    for j in 0..nu {
        t.push([last, idx(nv - 1, j + 1), idx(nv - 1, j)]);
    }
    let scale = [0.025, 0.035, 0.05];
    let vertices = v
        .iter()
        .map(|d| {
            let r = 1.0
                + 0.15 * (3.0 * d[0] + 1.0).sin() * (2.0 * d[1]).cos()
                + 0.1 * (4.0 * d[2]).sin();
            [
                d[0] * r * scale[0],
                d[1] * r * scale[1],
                d[2] * r * scale[2],
            ]
        })
        .collect();
    TriMesh {
        vertices,
        triangles: t,
    }
}

fn benches(c: &mut Criterion) {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
    let (_, gripper) = Gripper::load(&urdf, "panda_hand_tcp", None).expect("the Panda hand");
    let mesh = blob();
    assert!(mesh.triangles.len() >= 10_000);
    let object = GraspObject::Mesh(ObjectMesh::new(&mesh).expect("the blob"));
    let params = AntipodalParams {
        count: 1000,
        ..Default::default()
    };
    let mut g = c.benchmark_group("grasps");
    g.sample_size(10);
    g.bench_function("blob_10k_1000", |b| {
        b.iter(|| synthesize(&object, &gripper, &params).expect("grasps"))
    });
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let (on, scale, demos) =
        read_demonstrations(&root.join("assets/demos/can_side.toml")).expect("the demo");
    let lp = LearnedParams {
        count: 100,
        ..Default::default()
    };
    let model = learn(
        &GraspObject::load(&on, scale).expect("the can"),
        &gripper,
        &demos,
        &lp,
    )
    .expect("a model");
    let cloud = GraspObject::Cloud(
        postgrasp::grasp::object_cloud(&object, 5000, 1, None).expect("the blob's cloud"),
    );
    g.bench_function("learned_blob_5k_1000", |b| {
        b.iter(|| generate(&model, &cloud, &gripper, &lp, None).expect("grasps"))
    });
    g.finish();
}

criterion_group! {
    name = grasps;
    // no plots: criterion's PDF plotter panics on this machine's fonts for a group of
    // ten samples; the numbers are all this bench is for
    config = Criterion::default().without_plots();
    targets = benches
}
criterion_main!(grasps);

//! The closing check as a real hand meets it: the open hand at the opening it will
//! use (width plus the open margin), coupled fingers centred on their touches, the
//! touches on the pads and clear of their edges, the normals over the pressed area,
//! force closure (Nguyen) and the pose error a grasp tolerates. Each rule is tested
//! with a case it rejects.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use postgrasp::geometry::{ObstacleShape, hull_intersects};
use postgrasp::grasp::{
    AntipodalParams, ForceClosure, GraspObject, Gripper, GripperSpec, OPEN_MARGIN, Synthesis,
    synthesize,
};

mod common;
use common::{box_mesh, box_planes, write_obj};

const PANDA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/robots/panda/panda.urdf"
);

fn gripper() -> Gripper {
    Gripper::load(Path::new(PANDA), "panda_hand_tcp", None)
        .expect("the Panda's gripper")
        .1
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pg-closing-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

const SIZE: [f64; 3] = [0.04, 0.06, 0.10];

fn box_grasps(p: AntipodalParams) -> (Gripper, Synthesis) {
    let d = tmp(&format!("box-{}", p.seed));
    let (v, f) = box_mesh(SIZE);
    write_obj(&d.join("box.obj"), &v, &f);
    let g = gripper();
    let obj = GraspObject::load(&d.join("box.obj"), 1.0).unwrap();
    let s = synthesize(&obj, &g, &p).unwrap();
    (g, s)
}

/// How many grasps' hands, open to their width plus `extra` (m), touch the box
/// (independent of the sampler: GJK against the box polytope).
fn hands_hitting(g: &Gripper, s: &Synthesis, extra: f64) -> usize {
    let shape = ObstacleShape::from_planes(&box_planes(SIZE), Vector3::zeros(), 1.0).unwrap();
    s.grasps
        .iter()
        .filter(|x| {
            let object_from_hand = x.object_from_tcp * g.hand_from_tcp.inverse();
            g.hand_hulls((x.width + extra).min(g.max_width))
                .iter()
                .any(|(_, h, p)| hull_intersects(h, &(object_from_hand * p), &shape))
        })
        .count()
}

#[test]
fn the_open_hand_is_free_at_the_opening_it_will_use() {
    let (g, s) = box_grasps(AntipodalParams {
        count: 60,
        ..Default::default()
    });
    assert_eq!(s.grasps.len(), 60, "{:?}", s.stats);
    assert_eq!(hands_hitting(&g, &s, OPEN_MARGIN - 1e-4), 0);
    // the rejecting case: opened 1 mm narrower than the object, every hand is in it
    assert_eq!(hands_hitting(&g, &s, -0.001), s.grasps.len());
}

#[test]
fn coupled_fingers_are_centred_on_their_touches() {
    let (g, s) = box_grasps(AntipodalParams {
        count: 60,
        seed: 3,
        ..Default::default()
    });
    for x in &s.grasps {
        let hand_from_object = (x.object_from_tcp * g.hand_from_tcp.inverse()).inverse();
        let mid = g.pad_midpoint_at(x.width);
        // each touch's distance from the pads' midpoint along the closing axis
        let [a, b] = x.contacts.map(|c| {
            ((hand_from_object * Point3::from(c)).coords - mid)
                .dot(&g.closing_axis)
                .abs()
        });
        assert!(
            (a - b).abs() < 1e-4,
            "{}: touches {a} and {b} off centre",
            x.name
        );
    }
}

#[test]
fn touches_are_on_the_pads_and_pressed_surfaces_clear_of_their_edges() {
    let p = AntipodalParams {
        count: 60,
        seed: 5,
        ..Default::default()
    };
    let (g, s) = box_grasps(p.clone());
    let half = [g.pad_size[0] / 2.0, g.pad_size[1] / 2.0];
    let across = g.closing_axis.cross(&g.approach_axis);
    for x in &s.grasps {
        let hand_from_object = (x.object_from_tcp * g.hand_from_tcp.inverse()).inverse();
        let pads = g.pads_at(x.width);
        for (k, pad) in pads.iter().enumerate() {
            let on = |c: &Vector3<f64>| {
                let d = (hand_from_object * Point3::from(*c)).coords - pad;
                [d.dot(&g.approach_axis).abs(), d.dot(&across).abs()]
            };
            let t = on(&x.contacts[k]);
            assert!(
                t[0] <= half[0] + 1e-6 && t[1] <= half[1] + 1e-6,
                "{}: touch off the pad {t:?}",
                x.name
            );
            let c = on(&x.pressed[k]);
            assert!(
                c[0] <= half[0] - p.pad_margin + 1e-6 && c[1] <= half[1] - p.pad_margin + 1e-6,
                "{}: pressed centre {c:?} within the margin of the pad's edge",
                x.name
            );
            // a box face, with a sliver of the next where the pad meets an edge: the
            // pressed surface's mean normal is near the face's
            let n = x.normals[k];
            assert!(
                (0..3).any(|a| n[a].abs() > 0.95),
                "{}: normal {n:?}",
                x.name
            );
        }
    }
    // the rejecting case: a margin wider than half the pad leaves nothing
    let wide = AntipodalParams {
        pad_margin: 0.01,
        max_pairs: Some(2000),
        ..p
    };
    let d = tmp("margin");
    let (v, f) = box_mesh(SIZE);
    write_obj(&d.join("box.obj"), &v, &f);
    let obj = GraspObject::load(&d.join("box.obj"), 1.0).unwrap();
    let e = synthesize(&obj, &g, &wide).unwrap_err().to_string();
    assert!(e.contains("of a pad's edge"), "{e}");
}

/// Nguyen's two-contact test, written again: the line between the pressed centres
/// inside both friction cones.
fn nguyen(x: &postgrasp::grasp::SynthesizedGrasp, mu: f64) -> bool {
    let u = (x.pressed[1] - x.pressed[0]).normalize();
    let inside = |m: Vector3<f64>, n: Vector3<f64>| {
        let c = -m.dot(&n);
        c > 0.0 && (1.0 - c * c).max(0.0).sqrt() / c <= mu + 1e-12
    };
    inside(u, x.normals[0]) && inside(-u, x.normals[1])
}

#[test]
fn force_closure_is_reported_preferred_and_required() {
    // a lumpy, faceted solid: many grasps whose normals pass the cone are not in
    // force closure
    let d = tmp("lumpy");
    let (mut v, f) = common::box_mesh([0.05, 0.04, 0.06]);
    let (v2, f2) = subdivided(&v, &f, 3);
    v = v2;
    let mut rng = 7u64;
    for p in &mut v {
        for c in p.iter_mut() {
            rng = rng
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            *c += ((rng >> 33) as f64 / (1u64 << 31) as f64 - 0.5) * 0.006;
        }
    }
    write_obj(&d.join("lumpy.obj"), &v, &f2);
    let g = gripper();
    let obj = GraspObject::load(&d.join("lumpy.obj"), 1.0).unwrap();
    let run = |force_closure| {
        synthesize(
            &obj,
            &g,
            &AntipodalParams {
                count: 60,
                force_closure,
                ..Default::default()
            },
        )
        .unwrap()
    };
    let ignored = run(ForceClosure::Ignore);
    for x in &ignored.grasps {
        assert_eq!(x.force_closure, nguyen(x, 0.4), "{}", x.name);
    }
    let open = ignored.grasps.iter().filter(|x| !x.force_closure).count();
    assert!(
        open > 0,
        "the rejecting case: some grasps are not in force closure"
    );
    let preferred = run(ForceClosure::Prefer);
    let closed = preferred.grasps.iter().filter(|x| x.force_closure).count();
    assert!(closed > ignored.grasps.len() - open, "{closed}");
    assert!(
        run(ForceClosure::Require)
            .grasps
            .iter()
            .all(|x| x.force_closure)
    );
}

/// Each triangle cut into `n * n` (midpoint subdivision by rows).
fn subdivided(v: &[[f64; 3]], f: &[[usize; 3]], n: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let mut ov: Vec<[f64; 3]> = Vec::new();
    let mut of = Vec::new();
    let mut index = std::collections::HashMap::new();
    let mut at = |p: Vector3<f64>| -> usize {
        let key = [0, 1, 2].map(|a| (p[a] * 1e7).round() as i64);
        *index.entry(key).or_insert_with(|| {
            ov.push([p.x, p.y, p.z]);
            ov.len() - 1
        })
    };
    for t in f {
        let [a, b, c] = t.map(|i| Vector3::from(v[i]));
        let p = |i: usize, j: usize| {
            a + (b - a) * (i as f64 / n as f64) + (c - a) * (j as f64 / n as f64)
        };
        for i in 0..n {
            for j in 0..n - i {
                of.push([at(p(i, j)), at(p(i + 1, j)), at(p(i, j + 1))]);
                if i + j + 1 < n {
                    of.push([at(p(i + 1, j)), at(p(i + 1, j + 1)), at(p(i, j + 1))]);
                }
            }
        }
    }
    (ov, of)
}

#[test]
fn the_pose_error_a_grasp_tolerates_is_measured() {
    let (_, s) = box_grasps(AntipodalParams {
        count: 20,
        tolerance_samples: 4,
        ..Default::default()
    });
    for x in &s.grasps {
        let [m, rad] = x.tolerance.expect("measured");
        // the hand opens 2 mm a side wider than the box: no error beyond that passes
        assert!(
            m <= 0.002 + 1e-12 && (0.0..=0.2).contains(&rad),
            "{}: {m} m, {rad} rad",
            x.name
        );
    }
    assert!(s.grasps.iter().any(|x| x.tolerance.unwrap()[0] >= 0.0005));
    let (_, none) = box_grasps(AntipodalParams {
        count: 5,
        ..Default::default()
    });
    assert!(none.grasps.iter().all(|x| x.tolerance.is_none()));
}

#[test]
fn a_gripper_table_says_whether_the_fingers_are_coupled() {
    let g = gripper();
    assert!(g.coupled, "the Panda's fingers follow one joint (mimic)");
    let d = tmp("coupled");
    let file = d.join("hand.toml");
    std::fs::write(
        &file,
        "[gripper]\nopening = [0.0, 0.08]\nfinger = [0.01, 0.02, 0.05]\ncoupled = false\n",
    )
    .unwrap();
    let spec = GripperSpec::from_file(&file).unwrap();
    let hand = spec.gripper(None, "hand.toml").unwrap();
    assert!(!hand.coupled);
    std::fs::write(
        &file,
        "[gripper]\nopening = [0.0, 0.08]\nfinger = [0.01, 0.02, 0.05]\n",
    )
    .unwrap();
    assert!(
        GripperSpec::from_file(&file)
            .unwrap()
            .gripper(None, "h")
            .unwrap()
            .coupled
    );
}

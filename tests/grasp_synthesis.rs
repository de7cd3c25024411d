//! Antipodal grasp synthesis on objects with known antipodal pairs (box, cylinder,
//! sphere), clouds with and without normals, an object too wide for the hand, bad
//! files, determinism, and the output read back as a scene's grasp file.

use std::f64::consts::PI;
use std::path::{Path, PathBuf};

use nalgebra::{Point3, Vector3};
use postgrasp::geometry::{ObstacleShape, hull_intersects};
use postgrasp::grasp::{AntipodalParams, GraspObject, Gripper, Synthesis, synthesize};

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
    let d = std::env::temp_dir().join(format!("pg-grasps-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn cylinder_mesh(r: f64, h: f64, n: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let mut v = Vec::new();
    let mut f = Vec::new();
    for i in 0..n {
        let a = 2.0 * PI * i as f64 / n as f64;
        v.push([r * a.cos(), r * a.sin(), -h / 2.0]);
        v.push([r * a.cos(), r * a.sin(), h / 2.0]);
    }
    v.push([0.0, 0.0, -h / 2.0]);
    v.push([0.0, 0.0, h / 2.0]);
    let (b, t) = (2 * n, 2 * n + 1);
    for i in 0..n {
        let j = (i + 1) % n;
        f.push([2 * i, 2 * j, 2 * j + 1]);
        f.push([2 * i, 2 * j + 1, 2 * i + 1]);
        f.push([b, 2 * j, 2 * i]);
        f.push([t, 2 * i + 1, 2 * j + 1]);
    }
    (v, f)
}

/// A UV sphere (fine enough that its faceting is below 0.5 mm).
fn sphere_mesh(r: f64, n: usize) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let mut v = vec![[0.0, 0.0, r]];
    for i in 1..n {
        let th = PI * i as f64 / n as f64;
        for j in 0..2 * n {
            let ph = PI * j as f64 / n as f64;
            v.push([
                r * th.sin() * ph.cos(),
                r * th.sin() * ph.sin(),
                r * th.cos(),
            ]);
        }
    }
    v.push([0.0, 0.0, -r]);
    let m = 2 * n;
    let idx = |i: usize, j: usize| 1 + (i - 1) * m + (j % m);
    let mut f = Vec::new();
    for j in 0..m {
        f.push([0, idx(1, j), idx(1, j + 1)]);
    }
    for i in 1..n - 1 {
        for j in 0..m {
            let (a, b, c, d) = (idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1));
            f.push([a, c, d]);
            f.push([a, d, b]);
        }
    }
    let last = v.len() - 1;
    for j in 0..m {
        f.push([last, idx(n - 1, j + 1), idx(n - 1, j)]);
    }
    (v, f)
}

fn params(count: usize) -> AntipodalParams {
    AntipodalParams {
        count,
        ..Default::default()
    }
}

/// The closing axis of a grasp in the object frame.
fn closing_axis(g: &Gripper, object_from_tcp: &postgrasp::robot::Pose) -> Vector3<f64> {
    let object_from_hand = object_from_tcp * g.hand_from_tcp.inverse();
    object_from_hand.rotation * g.closing_axis
}

/// Independent of the sampler: every hand hull at full opening is tested against the
/// box polytope by the narrow phase (GJK).
fn open_hand_hits_box(g: &Gripper, s: &Synthesis, size: [f64; 3]) -> usize {
    let shape = ObstacleShape::from_planes(&box_planes(size), Vector3::zeros(), 1.0).unwrap();
    s.grasps
        .iter()
        .filter(|x| {
            let object_from_hand = x.object_from_tcp * g.hand_from_tcp.inverse();
            g.hand_hulls(g.max_width)
                .iter()
                .any(|(_, h, p)| hull_intersects(h, &(object_from_hand * p), &shape))
        })
        .count()
}

#[test]
fn box_grasps_close_on_opposite_faces_within_the_opening() {
    let d = tmp("box");
    let size = [0.04, 0.06, 0.10];
    let (v, f) = box_mesh(size);
    write_obj(&d.join("box.obj"), &v, &f);
    let g = gripper();
    let obj = GraspObject::load(&d.join("box.obj"), 1.0).unwrap();
    let s = synthesize(&obj, &g, &params(150)).unwrap();
    assert_eq!(s.grasps.len(), 150, "{:?}", s.stats);
    for x in &s.grasps {
        // both contacts on the surface, on opposite faces across x or y (z is 0.10 m,
        // wider than the 0.08 m opening)
        let [c0, c1] = x.contacts;
        let on = |c: &Vector3<f64>, a: usize| (c[a].abs() - size[a] / 2.0).abs() < 1e-6;
        // the pair of faces the closing axis is within the friction cone of
        let c = closing_axis(&g, &x.object_from_tcp);
        let cone = 1.0 / (1.0 + 0.4f64 * 0.4).sqrt() - 1e-9;
        let axis =
            (0..2).find(|&a| on(&c0, a) && on(&c1, a) && c0[a] * c1[a] < 0.0 && c[a].abs() >= cone);
        let Some(a) = axis else {
            panic!(
                "{}: contacts {c0:?} {c1:?}, axis {c:?}: not on opposite x or y faces across the axis",
                x.name
            );
        };
        // the opening is the pads' distance: the contacts, on the pad faces, are that
        // far apart along the closing axis
        assert!(
            (x.width - (c0 - c1).dot(&c).abs()).abs() < 1e-6,
            "{}: width {} for contacts {} apart along the axis",
            x.name,
            x.width,
            (c0 - c1).dot(&c).abs()
        );
        assert!(
            x.width >= size[a] - 1e-9 && x.width <= 0.08,
            "{}: width {} for faces {} apart",
            x.name,
            x.width,
            size[a]
        );
        assert!(x.quality <= 0.4 + 1e-12);
    }
    assert_eq!(
        open_hand_hits_box(&g, &s, size),
        0,
        "the open hand must be free of the box"
    );
}

#[test]
fn the_open_hand_check_sees_a_hand_moved_into_the_box() {
    // the rejecting case of the check above: the same grasps with the hand pushed
    // 2 cm towards the box along its approach axis collide
    let d = tmp("box-reject");
    let size = [0.04, 0.06, 0.10];
    let (v, f) = box_mesh(size);
    write_obj(&d.join("box.obj"), &v, &f);
    let g = gripper();
    let obj = GraspObject::load(&d.join("box.obj"), 1.0).unwrap();
    let mut s = synthesize(&obj, &g, &params(40)).unwrap();
    for x in &mut s.grasps {
        let object_from_hand = x.object_from_tcp * g.hand_from_tcp.inverse();
        let a = object_from_hand.rotation * g.approach_axis;
        x.object_from_tcp = nalgebra::Translation3::from(a * 0.05) * x.object_from_tcp;
    }
    assert!(
        open_hand_hits_box(&g, &s, size) >= 30,
        "pushed hands must collide"
    );
}

#[test]
fn cylinder_grasps_pinch_the_side_across_the_axis() {
    let d = tmp("cyl");
    let (r, h) = (0.025, 0.10);
    let (v, f) = cylinder_mesh(r, h, 96);
    write_obj(&d.join("cyl.obj"), &v, &f);
    let g = gripper();
    let obj = GraspObject::load(&d.join("cyl.obj"), 1.0).unwrap();
    let s = synthesize(&obj, &g, &params(120)).unwrap();
    assert!(s.grasps.len() >= 100, "{:?}", s.stats);
    for x in &s.grasps {
        for c in &x.contacts {
            let rho = (c.x * c.x + c.y * c.y).sqrt();
            // on the side (the 96-gon lies between r cos(pi/96) and r)
            assert!(
                rho <= r + 1e-6 && rho >= r * (PI / 96.0).cos() - 1e-6,
                "{}: contact {c:?} not on the side",
                x.name
            );
        }
        // the closing axis lies across the cylinder's axis (within the cone)
        let c = closing_axis(&g, &x.object_from_tcp);
        assert!(
            c.z.abs() <= 0.4f64.atan().sin() + 1e-6,
            "{}: axis {c:?}",
            x.name
        );
        let across = (x.contacts[0] - x.contacts[1]).xy().norm();
        assert!(across <= 2.0 * r + 1e-6, "{}: {across} m across", x.name);
    }
}

#[test]
fn every_sphere_grasp_passes_through_the_centre() {
    let d = tmp("sphere");
    let r = 0.03;
    let (v, f) = sphere_mesh(r, 48);
    write_obj(&d.join("sphere.obj"), &v, &f);
    let g = gripper();
    let obj = GraspObject::load(&d.join("sphere.obj"), 1.0).unwrap();
    let s = synthesize(&obj, &g, &params(100)).unwrap();
    assert_eq!(s.grasps.len(), 100);
    for x in &s.grasps {
        let [c0, c1] = x.contacts;
        // flat pads touch a sphere where its normal is the closing axis: the contacts
        // lie on the line through the centre along the closing axis
        let axis = closing_axis(&g, &x.object_from_tcp);
        let off0 = (c0 - axis * c0.dot(&axis)).norm();
        let off1 = (c1 - axis * c1.dot(&axis)).norm();
        assert!(
            off0 < 2e-3 && off1 < 2e-3,
            "{}: contacts {c0:?} {c1:?} off the centre line",
            x.name
        );
        assert!(
            (x.width - 2.0 * r).abs() < 1e-3,
            "{}: width {}",
            x.name,
            x.width
        );
        // the normal is the mean over the cap the pad presses (1 mm deep, about 7.7 mm
        // across on this sphere), cut by the pad's edge where the touch is off its
        // centre: a few degrees off the closing axis
        assert!(x.quality < 0.15, "{}: quality {}", x.name, x.quality);
        for n in &x.normals {
            assert!(n.dot(&axis).abs() > 0.98, "{}: normal {n:?}", x.name);
        }
    }
}

#[test]
fn an_object_too_wide_for_the_hand_gets_no_grasps_and_says_why() {
    let d = tmp("wide");
    let (v, f) = box_mesh([0.2, 0.2, 0.2]);
    write_obj(&d.join("wide.obj"), &v, &f);
    let obj = GraspObject::load(&d.join("wide.obj"), 1.0).unwrap();
    let e = synthesize(&obj, &gripper(), &params(10))
        .unwrap_err()
        .to_string();
    assert!(e.contains("too wide"), "{e}");
    assert!(e.contains("0.0800"), "{e}");
}

/// Points on the box surface with their normals, on a grid of `step` (m).
fn box_cloud(size: [f64; 3], step: f64) -> Vec<([f64; 3], [f64; 3])> {
    let mut out = Vec::new();
    for a in 0..3 {
        let (b, c) = ((a + 1) % 3, (a + 2) % 3);
        let nb = (size[b] / step).round() as usize;
        let nc = (size[c] / step).round() as usize;
        for s in [-1.0, 1.0] {
            for i in 0..=nb {
                for j in 0..=nc {
                    let mut p = [0.0; 3];
                    p[a] = s * size[a] / 2.0;
                    p[b] = -size[b] / 2.0 + size[b] * i as f64 / nb as f64;
                    p[c] = -size[c] / 2.0 + size[c] * j as f64 / nc as f64;
                    // faces' edges belong to two faces: keep one
                    if (p[b].abs() - size[b] / 2.0).abs() < 1e-12
                        || (p[c].abs() - size[c] / 2.0).abs() < 1e-12
                    {
                        continue;
                    }
                    let mut n = [0.0; 3];
                    n[a] = s;
                    out.push((p, n));
                }
            }
        }
    }
    out
}

fn check_cloud_grasps(s: &Synthesis, size: [f64; 3]) {
    for x in &s.grasps {
        let [c0, c1] = x.contacts;
        let on = |c: &Vector3<f64>, a: usize| (c[a].abs() - size[a] / 2.0).abs() < 1e-9;
        assert!(
            (0..2).any(|a| on(&c0, a) && on(&c1, a) && c0[a] * c1[a] < 0.0),
            "{}: contacts {c0:?} {c1:?} not on opposite faces",
            x.name
        );
    }
}

#[test]
fn clouds_with_and_without_normals_give_box_grasps() {
    let d = tmp("cloud");
    let size = [0.04, 0.06, 0.10];
    let pts = box_cloud(size, 0.003);
    let with: String = pts
        .iter()
        .map(|(p, n)| format!("{} {} {} {} {} {}\n", p[0], p[1], p[2], n[0], n[1], n[2]))
        .collect();
    let without: String = pts
        .iter()
        .map(|(p, _)| format!("{} {} {}\n", p[0], p[1], p[2]))
        .collect();
    std::fs::write(d.join("with.xyz"), with).unwrap();
    std::fs::write(d.join("without.xyz"), without).unwrap();
    // and a PCD with normals
    let mut pcd = format!(
        "VERSION 0.7\nFIELDS x y z normal_x normal_y normal_z\nSIZE 4 4 4 4 4 4\nTYPE F F F F F F\nCOUNT 1 1 1 1 1 1\nWIDTH {n}\nHEIGHT 1\nPOINTS {n}\nDATA ascii\n",
        n = pts.len()
    );
    for (p, n) in &pts {
        pcd += &format!("{} {} {} {} {} {}\n", p[0], p[1], p[2], n[0], n[1], n[2]);
    }
    std::fs::write(d.join("with.pcd"), pcd).unwrap();
    let g = gripper();
    for (file, estimated) in [
        ("with.xyz", false),
        ("without.xyz", true),
        ("with.pcd", false),
    ] {
        let obj = GraspObject::load(&d.join(file), 1.0).unwrap();
        match &obj {
            GraspObject::Cloud(c) => {
                assert_eq!(c.estimated_normals, estimated, "{file}");
                // normals point out of the box; away from the edges (where PCA blends
                // two faces) along the face normal
                let mut along = 0;
                for (n, (_, want)) in c.normals.iter().zip(&pts) {
                    let dot = n.dot(&Vector3::from(*want));
                    assert!(dot > 0.5, "{file}: normal {n:?}, face {want:?}");
                    along += (dot > 0.99) as usize;
                }
                assert!(
                    along as f64 >= 0.75 * pts.len() as f64,
                    "{file}: {along} of {} along their face",
                    pts.len()
                );
            }
            GraspObject::Mesh(_) => panic!("{file} is a cloud"),
        }
        let s = synthesize(&obj, &g, &params(60)).unwrap();
        assert!(s.grasps.len() >= 50, "{file}: {:?}", s.stats);
        check_cloud_grasps(&s, size);
    }
}

#[test]
fn same_seed_same_grasps_whatever_the_threads() {
    let d = tmp("seed");
    let (v, f) = cylinder_mesh(0.03, 0.12, 48);
    write_obj(&d.join("c.obj"), &v, &f);
    let obj = GraspObject::load(&d.join("c.obj"), 1.0).unwrap();
    let g = gripper();
    let a = synthesize(&obj, &g, &params(80)).unwrap();
    let one = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let b = one.install(|| synthesize(&obj, &g, &params(80)).unwrap());
    assert_eq!(a.grasps, b.grasps);
    let c = synthesize(
        &obj,
        &g,
        &AntipodalParams {
            seed: 2,
            ..params(80)
        },
    )
    .unwrap();
    assert_ne!(a.grasps, c.grasps, "another seed, other grasps");
    // no two grasps are near-duplicates
    for (i, x) in a.grasps.iter().enumerate() {
        for y in &a.grasps[..i] {
            let dt = (x.object_from_tcp.translation.vector - y.object_from_tcp.translation.vector)
                .norm();
            let r = x.object_from_tcp.rotation.inverse() * y.object_from_tcp.rotation;
            let da = ((r.matrix().trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos();
            assert!(
                dt > 0.005 || da > 0.25,
                "{} and {} are duplicates: {dt} m, {da} rad",
                x.name,
                y.name
            );
        }
    }
}

#[test]
fn bad_object_files_are_named_errors() {
    let d = tmp("bad");
    std::fs::write(d.join("junk.obj"), "this is not an obj\nf 1 2 3\n").unwrap();
    std::fs::write(d.join("nan.xyz"), "0 0 0\nnan 0 0\n").unwrap();
    std::fs::write(
        d.join("zero.xyz"),
        (0..20)
            .map(|i| format!("{i} 0 0 0 0 0\n"))
            .collect::<String>(),
    )
    .unwrap();
    std::fs::write(d.join("few.xyz"), "0 0 0\n1 0 0\n").unwrap();
    std::fs::write(d.join("x.dxf"), "0").unwrap();
    let cases = [
        ("missing.obj", "cannot read"),
        ("junk.obj", "junk.obj"),
        ("nan.xyz", "not finite"),
        ("zero.xyz", "no direction"),
        ("few.xyz", "at least"),
        ("x.dxf", "unknown object format"),
    ];
    for (f, want) in cases {
        let e = match GraspObject::load(&d.join(f), 1.0) {
            Ok(_) => panic!("{f} loaded"),
            Err(e) => e.to_string(),
        };
        assert!(e.contains(want), "{f}: {e}");
    }
    let (v, f) = box_mesh([0.04, 0.04, 0.04]);
    write_obj(&d.join("b.obj"), &v, &f);
    let obj = GraspObject::load(&d.join("b.obj"), 1.0).unwrap();
    for (p, want) in [
        (
            AntipodalParams {
                friction: 0.0,
                ..params(5)
            },
            "friction",
        ),
        (
            AntipodalParams {
                friction: f64::NAN,
                ..params(5)
            },
            "friction",
        ),
        (
            AntipodalParams {
                count: 0,
                ..params(5)
            },
            "count",
        ),
        (
            AntipodalParams {
                roll_steps: 0,
                ..params(5)
            },
            "roll_steps",
        ),
    ] {
        let e = synthesize(&obj, &gripper(), &p).unwrap_err().to_string();
        assert!(e.contains(want), "{e}");
    }
    let e = GraspObject::load(&d.join("b.obj"), -1.0)
        .err()
        .unwrap()
        .to_string();
    assert!(e.contains("scale"), "{e}");
    let e = Gripper::load(Path::new(PANDA), "panda_hand_tcp", Some("panda_link3"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("panda_link3") && e.contains("panda_joint4"),
        "{e}"
    );
    let e = Gripper::load(Path::new(PANDA), "panda_hand_tcp", Some("no_such"))
        .unwrap_err()
        .to_string();
    assert!(e.contains("no_such"), "{e}");
}

#[test]
fn the_panda_gripper_is_read_from_its_urdf() {
    let g = gripper();
    assert_eq!(g.hand, "panda_hand");
    assert_eq!(g.fingers[0].link, "panda_leftfinger");
    assert!((g.max_width - 0.08).abs() < 1e-3, "{}", g.max_width);
    assert!((g.approach_axis - Vector3::z()).norm() < 1e-9);
    assert!((g.closing_axis.dot(&Vector3::y()).abs() - 1.0).abs() < 1e-9);
    // the pads sit 1 cm around the TCP along the approach axis, 17.5 x 18.5 mm
    let tcp = g.hand_from_tcp * Point3::origin();
    assert!((g.pad_midpoint_at(g.max_width) - tcp.coords).norm() < 1e-3);
    assert!(
        (g.pad_size[0] - 0.0185).abs() < 1e-4 && (g.pad_size[1] - 0.0175).abs() < 1e-4,
        "{:?}",
        g.pad_size
    );
    assert!(!g.palm.is_empty());
}

#[test]
fn cli_grasps_write_files_a_scene_reads_and_fail_clearly() {
    let d = tmp("cli");
    let exe = env!("CARGO_BIN_EXE_postgrasp");
    let can = concat!(env!("CARGO_MANIFEST_DIR"), "/assets/objects/can.obj");
    let out = std::process::Command::new(exe)
        .args(["grasps", can, "--count", "20", "--json"])
        .arg(d.join("g.json"))
        .arg("--csv")
        .arg(d.join("g.csv"))
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("g.json")).unwrap()).unwrap();
    assert_eq!(v["grasps"].as_array().unwrap().len(), 20);
    assert_eq!(v["gripper"]["hand"], "panda_hand");
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/robots/panda/panda.urdf"
    );
    for file in ["g.json", "g.csv"] {
        let scene = format!(
            "grasp_files = [\"{file}\"]\n[robot]\nurdf = \"{urdf}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n[trajectory]\nwaypoints = [{{ xyz = [0.5, 0.0, 0.3] }}, {{ xyz = [0.5, 0.1, 0.3] }}]\nsamples = 5\n"
        );
        std::fs::write(d.join("s.toml"), scene).unwrap();
        let s = postgrasp::scene::Scene::load(&d.join("s.toml"))
            .unwrap_or_else(|e| panic!("{file}: {e}"));
        assert_eq!(s.grasps.len(), 20, "{file}");
        assert!(
            s.grasps.iter().all(|g| g.width.is_some()),
            "{file}: widths read"
        );
        assert!(s.gripper.is_some());
    }
    // too wide: exit 2, the reason on stderr, nothing written
    let (v, f) = box_mesh([0.2, 0.2, 0.2]);
    write_obj(&d.join("wide.obj"), &v, &f);
    let out = std::process::Command::new(exe)
        .args(["grasps"])
        .arg(d.join("wide.obj"))
        .arg("--json")
        .arg(d.join("w.json"))
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&out.stderr).contains("too wide"));
    assert!(!d.join("w.json").exists());
    // negative numbers are read and answered
    let out = std::process::Command::new(exe)
        .args(["grasps", can, "--count", "-3"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("at least 1"));
}

#[test]
fn flat_objects_say_they_are_flat_and_inverted_meshes_still_work() {
    let d = tmp("flat");
    write_obj(
        &d.join("flat.obj"),
        &[
            [0.0, 0.0, 0.0],
            [0.05, 0.0, 0.0],
            [0.05, 0.05, 0.0],
            [0.0, 0.05, 0.0],
        ],
        &[[0, 1, 2], [0, 2, 3]],
    );
    let obj = GraspObject::load(&d.join("flat.obj"), 1.0).unwrap();
    let e = synthesize(&obj, &gripper(), &params(5))
        .unwrap_err()
        .to_string();
    assert!(e.contains("flat or open"), "{e}");
    // a box wound inwards (every triangle reversed) is oriented by its volume
    let size = [0.04, 0.06, 0.10];
    let (v, f) = box_mesh(size);
    let inv: Vec<[usize; 3]> = f.iter().map(|t| [t[0], t[2], t[1]]).collect();
    write_obj(&d.join("inv.obj"), &v, &inv);
    let obj = GraspObject::load(&d.join("inv.obj"), 1.0).unwrap();
    let g = gripper();
    let s = synthesize(&obj, &g, &params(40)).unwrap();
    assert_eq!(s.grasps.len(), 40);
    assert_eq!(open_hand_hits_box(&g, &s, size), 0);
}

#[test]
fn a_scene_names_its_grasp_synthesis_errors() {
    let d = tmp("scene-errors");
    let (v, f) = box_mesh([0.2, 0.2, 0.2]);
    write_obj(&d.join("wide.obj"), &v, &f);
    let (v, f) = box_mesh([0.04, 0.04, 0.04]);
    write_obj(&d.join("cube.obj"), &v, &f);
    for (body, want) in [
        ("object = \"missing.obj\"", "grasp_synthesis.object"),
        ("object = \"wide.obj\"", "too wide"),
        ("object = \"cube.obj\"\nfriction = -1.0", "friction"),
        (
            "object = \"cube.obj\"\nhand = \"panda_link2\"",
            "grasp_synthesis.hand",
        ),
        ("object = \"cube.obj\"\ncolour = 1", "colour"),
    ] {
        let scene = format!(
            "[robot]\nurdf = \"{PANDA}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n[trajectory]\nwaypoints = [{{ xyz = [0.5, 0.0, 0.3] }}, {{ xyz = [0.5, 0.1, 0.3] }}]\nsamples = 5\n[grasp_synthesis]\n{body}\n"
        );
        std::fs::write(d.join("s.toml"), scene).unwrap();
        let e = postgrasp::scene::Scene::load(&d.join("s.toml"))
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(want), "{body}: {e}");
    }
    // a good one adds its grasps, named after the object
    let scene = format!(
        "[robot]\nurdf = \"{PANDA}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n[trajectory]\nwaypoints = [{{ xyz = [0.5, 0.0, 0.3] }}, {{ xyz = [0.5, 0.1, 0.3] }}]\nsamples = 5\n[grasp_synthesis]\nobject = \"cube.obj\"\ncount = 12\n"
    );
    std::fs::write(d.join("s.toml"), scene).unwrap();
    let s = postgrasp::scene::Scene::load(&d.join("s.toml")).unwrap();
    assert_eq!(s.grasps.len(), 12);
    assert!(s.grasps.iter().all(|g| g.name.starts_with("cube-a")));
}

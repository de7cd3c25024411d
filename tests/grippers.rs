//! Grippers beyond two prismatic fingers: the shipped parallel-linkage gripper (revolute
//! fingers through mimic joints) against Pinocchio, grasps of it checked by an
//! independent narrow phase, a hand described by its dimensions, and the `[gripper]`
//! table in scenes and `--gripper` files.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix4, Point3, Vector3};
use postgrasp::geometry::{ObstacleShape, hull_intersects};
use postgrasp::grasp::{
    AntipodalParams, FingerMotion, GraspObject, Gripper, GripperSpec, synthesize,
};
use postgrasp::robot::Pose;

mod common;
use common::{box_mesh, box_planes, write_obj};

const LINKAGE: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/robots/linkage_2f/linkage_2f.urdf"
);
const PANDA: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/robots/panda/panda.urdf"
);

fn write_box(path: &Path, size: [f64; 3]) {
    let (v, f) = box_mesh(size);
    write_obj(path, &v, &f);
}

fn box_shape(size: [f64; 3]) -> ObstacleShape {
    ObstacleShape::from_planes(&box_planes(size), Vector3::zeros(), 1.0).unwrap()
}

fn linkage() -> Gripper {
    Gripper::load(Path::new(LINKAGE), "gripper_tcp", None)
        .expect("the linkage gripper")
        .1
}

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pg-grippers-{}-{name}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// Whether the hand at `object_from_hand`, pads `width` apart, overlaps the box
/// (GJK on every hull: the narrow phase, not the sampler's casts).
fn hand_hits(g: &Gripper, object_from_hand: &Pose, width: f64, shape: &ObstacleShape) -> bool {
    g.hand_hulls(width)
        .iter()
        .any(|(_, h, p)| hull_intersects(h, &(object_from_hand * p), shape))
}

#[test]
fn the_linkage_gripper_moves_as_pinocchio_moves_it() {
    let g = linkage();
    let text = std::fs::read_to_string(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/tests/data/linkage_2f_fk.json"
    ))
    .unwrap();
    let doc: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(doc["driver"], "finger_joint");
    assert_eq!(g.driver, "finger_joint");
    let mut worst: f64 = 0.0;
    let mut compared = 0;
    for s in doc["samples"].as_array().unwrap() {
        let drive = s["drive"].as_f64().unwrap();
        for (link, pose) in g.link_poses(drive) {
            let Some(m) = s["links"][link].as_array() else {
                continue;
            };
            let want = Matrix4::from_fn(|i, j| m[i][j].as_f64().unwrap());
            worst = worst.max((pose.to_homogeneous() - want).abs().max());
            compared += 1;
        }
    }
    // 7 links below the hand at 9 drive values
    assert_eq!(compared, 63);
    assert!(worst < 1e-9, "worst entry {worst:e}");
    // a deliberately wrong hand: the mimic multiplier of one fingertip flipped
    let wrong = std::fs::read_to_string(LINKAGE).unwrap().replacen(
        "<mimic joint=\"finger_joint\" multiplier=\"-1\"",
        "<mimic joint=\"finger_joint\" multiplier=\"1\"",
        1,
    );
    let d = tmp("wrong");
    std::fs::write(d.join("wrong.urdf"), wrong).unwrap();
    let w = Gripper::load(&d.join("wrong.urdf"), "gripper_tcp", None)
        .unwrap()
        .1;
    let s = &doc["samples"][4];
    let drive = s["drive"].as_f64().unwrap();
    let (_, pose) = w
        .link_poses(drive)
        .into_iter()
        .find(|(l, _)| *l == "left_inner_finger")
        .unwrap();
    let m = s["links"]["left_inner_finger"].as_array().unwrap();
    let want = Matrix4::from_fn(|i, j| m[i][j].as_f64().unwrap());
    assert!((pose.to_homogeneous() - want).abs().max() > 1e-3);
}

#[test]
fn the_linkage_gripper_is_read_from_its_urdf() {
    let g = linkage();
    assert_eq!(g.hand, "gripper_base");
    assert_eq!(g.motion, FingerMotion::Arc);
    assert_eq!(g.fingers[0].link, "left_inner_finger");
    assert_eq!(g.fingers[1].link, "right_inner_finger");
    assert_eq!(g.fingers[0].parts.len(), 3);
    assert!((g.max_width - 0.085).abs() < 1e-5, "{}", g.max_width);
    assert!(g.min_width.abs() < 1e-5, "{}", g.min_width);
    assert!((g.closing_axis - Vector3::x()).norm() < 1e-9);
    assert!((g.approach_axis - Vector3::z()).norm() < 1e-9);
    assert!(
        (g.pad_size[0] - 0.038).abs() < 1e-9 && (g.pad_size[1] - 0.022).abs() < 1e-9,
        "{:?}",
        g.pad_size
    );
    // the pads move on arcs: closing lifts their midpoint along the approach axis
    let (open, mid) = (g.pad_midpoint_at(0.085), g.pad_midpoint_at(0.04));
    let lift = (mid - open).dot(&g.approach_axis);
    assert!(lift > 0.008 && lift < 0.02, "{lift}");
    assert!((mid - open).dot(&g.closing_axis).abs() < 1e-9);
    // opening <-> drive both ways
    for w in [0.0, 0.01, 0.05, 0.085] {
        assert!((g.width_at(g.drive_at(w)) - w).abs() < 1e-6, "{w}");
    }
    // the pads are `width` apart at `width`
    let [p0, p1] = g.pads_at(0.05);
    assert!(((p0 - p1).dot(&g.closing_axis) - 0.05).abs() < 1e-6);
    // the closing is cut into chords, open to closed
    let c = g.closing();
    assert!(c.len() > 10);
    assert!((c[0].width - g.max_width).abs() < 1e-12);
    assert!(c.windows(2).all(|w| w[1].width < w[0].width));
}

#[test]
fn linkage_grasps_of_a_box_close_on_opposite_faces_with_the_hand_clear() {
    let d = tmp("box");
    let size = [0.05, 0.06, 0.12];
    write_box(&d.join("box.obj"), size);
    let g = linkage();
    let obj = GraspObject::load(&d.join("box.obj"), 1.0).unwrap();
    let p = AntipodalParams {
        count: 60,
        ..Default::default()
    };
    let s = synthesize(&obj, &g, &p).unwrap();
    assert_eq!(s.grasps.len(), 60, "{:?}", s.stats);
    let shape = box_shape(size);
    for x in &s.grasps {
        // both contacts on the surface, on opposite faces across x or y
        let [c0, c1] = x.contacts;
        let on = |c: &Vector3<f64>, a: usize| (c[a].abs() - size[a] / 2.0).abs() < 1e-6;
        let axis = (0..2)
            .find(|&a| on(&c0, a) && on(&c1, a) && c0[a] * c1[a] < 0.0)
            .unwrap_or_else(|| panic!("{}: contacts {c0:?} {c1:?} not on opposite faces", x.name));
        // the opening at the touches: the box's thickness, more when the hand is tilted
        // in the friction cone
        assert!(
            x.width > size[axis] - 1e-3 && x.width < size[axis] + 0.03,
            "{}",
            x.width
        );
        // the hand opened a little wider than the grasp is clear of the box (GJK)...
        let object_from_hand = x.object_from_tcp * g.hand_from_tcp.inverse();
        assert!(
            !hand_hits(&g, &object_from_hand, x.width + 0.004, &shape),
            "{}",
            x.name
        );
        // ...and the contacts lie on the two pads' faces at that width
        let pads = g.pads_at(x.width);
        for (c, pad) in [c0, c1].iter().zip(pads) {
            let at = object_from_hand * Point3::from(pad);
            let off = (c - at.coords).norm();
            assert!(off < 0.03, "{} contact {off} m from the pad centre", x.name);
        }
        // a deliberately wrong grasp: 3 cm deeper along the approach, the palm hits
        let deeper = object_from_hand
            * Pose::from_parts(
                nalgebra::Translation3::from(g.approach_axis * 0.04),
                nalgebra::Rotation3::identity(),
            );
        assert!(
            hand_hits(&g, &deeper, x.width + 0.004, &shape),
            "{}",
            x.name
        );
    }
}

#[test]
fn a_described_hand_grasps_and_bad_descriptions_are_named() {
    let spec = GripperSpec {
        opening: Some([0.01, 0.1]),
        finger: Some([0.01, 0.02, 0.06]),
        pad: Some([0.03, 0.02]),
        ..Default::default()
    };
    let g = spec.described("hand.toml").unwrap();
    assert_eq!(g.motion, FingerMotion::Straight);
    assert!((g.max_width - 0.1).abs() < 1e-12 && (g.min_width - 0.01).abs() < 1e-12);
    assert_eq!(g.pad_size, [0.03, 0.02]);
    // TCP at the pads' centre: 4.5 cm out from the palm's face
    let tcp = g.hand_from_tcp * Point3::origin();
    assert!((tcp.coords - Vector3::new(0.0, 0.0, 0.045)).norm() < 1e-12);
    assert!((g.pad_midpoint_at(0.05) - tcp.coords).norm() < 1e-12);
    let [p0, p1] = g.pads_at(0.05);
    assert!((p0.x - 0.025).abs() < 1e-12 && (p1.x + 0.025).abs() < 1e-12);
    let d = tmp("described");
    write_box(&d.join("box.obj"), [0.04, 0.05, 0.2]);
    let obj = GraspObject::load(&d.join("box.obj"), 1.0).unwrap();
    let s = synthesize(
        &obj,
        &g,
        &AntipodalParams {
            count: 30,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(s.grasps.len(), 30);
    // an object thinner than the closed hand: a clear error
    write_box(&d.join("thin.obj"), [0.005, 0.2, 0.2]);
    let thin = GraspObject::load(&d.join("thin.obj"), 1.0).unwrap();
    let e = synthesize(&thin, &g, &AntipodalParams::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("too thin") || e.contains("too wide"), "{e}");
    for (bad, want) in [
        (
            GripperSpec {
                opening: Some([0.1, 0.05]),
                ..spec.clone()
            },
            "opening",
        ),
        (
            GripperSpec {
                finger: Some([0.01, f64::NAN, 0.06]),
                ..spec.clone()
            },
            "finger",
        ),
        (
            GripperSpec {
                pad: Some([0.1, 0.02]),
                ..spec.clone()
            },
            "pad",
        ),
        (
            GripperSpec {
                palm: Some(vec![[0.0, 0.0, 0.0, -0.1, 0.1, 0.1]]),
                ..spec.clone()
            },
            "palm box 1",
        ),
        (
            GripperSpec {
                tcp_offset: Some(vec![0.0, 0.0]),
                ..spec.clone()
            },
            "tcp_offset",
        ),
        (
            GripperSpec {
                finger: None,
                ..spec.clone()
            },
            "finger",
        ),
    ] {
        let e = bad.described("hand.toml").unwrap_err().to_string();
        assert!(e.contains(want) && e.contains("hand.toml"), "{want}: {e}");
    }
}

#[test]
fn gripper_files_and_scene_tables_choose_the_hand() {
    let exe = env!("CARGO_BIN_EXE_postgrasp");
    let d = tmp("files");
    write_box(&d.join("box.obj"), [0.05, 0.06, 0.12]);
    std::fs::write(
        d.join("linkage.toml"),
        format!("[gripper]\nurdf = \"{LINKAGE}\"\ntcp = \"gripper_tcp\"\n"),
    )
    .unwrap();
    std::fs::write(
        d.join("described.toml"),
        "opening = [0.0, 0.09]\nfinger = [0.01, 0.02, 0.05]\n",
    )
    .unwrap();
    for (file, hand, motion) in [
        ("linkage.toml", "gripper_base", "arc"),
        ("described.toml", "hand", "straight"),
    ] {
        let out = std::process::Command::new(exe)
            .args(["grasps"])
            .arg(d.join("box.obj"))
            .args(["--count", "20", "--gripper"])
            .arg(d.join(file))
            .args(["--json", "-"])
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{}",
            String::from_utf8_lossy(&out.stderr)
        );
        let doc: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
        assert_eq!(doc["gripper"]["hand"], hand);
        assert_eq!(doc["gripper"]["motion"], motion);
        assert_eq!(doc["grasps"].as_array().unwrap().len(), 20);
    }
    // a bad file: named, non-zero, nothing on stdout
    std::fs::write(
        d.join("bad.toml"),
        "[gripper]\nopening = [0.0, 0.09]\nfingre = 1\n",
    )
    .unwrap();
    let out = std::process::Command::new(exe)
        .args(["grasps"])
        .arg(d.join("box.obj"))
        .arg("--gripper")
        .arg(d.join("bad.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success() && out.stdout.is_empty());
    let e = String::from_utf8_lossy(&out.stderr);
    assert!(e.contains("bad.toml") && e.contains("fingre"), "{e}");
    // a scene: a described hand on the Panda's flange checks the grasp's opening
    let scene = |gripper: &str| {
        format!(
            r#"
[robot]
urdf = "{PANDA}"
base = "panda_link0"
tip = "panda_hand_tcp"
[trajectory]
poses = [{{ xyz = [0.4, 0.0, 0.5] }}, {{ xyz = [0.4, 0.02, 0.5] }}]
[[grasps]]
pose = {{ xyz = [0, 0, 0], rpy = [3.141592653589793, 0, 0] }}
{gripper}
"#
        )
    };
    let s = postgrasp::scene::Scene::from_toml(
        &scene(
            "[gripper]\nhand = \"panda_hand\"\nopening = [0.0, 0.1]\nfinger = [0.01, 0.02, 0.05]\n",
        ),
        &d.join("s.toml"),
    )
    .unwrap();
    let g = s.gripper.as_ref().expect("the described hand");
    assert_eq!(g.driver, "opening");
    assert_eq!(g.hand, "panda_hand");
    // the Panda's TCP is 10.34 cm beyond its hand link
    assert!(((g.hand_from_tcp * Point3::origin()).z - 0.1034).abs() < 1e-9);
    let s = postgrasp::scene::Scene::from_toml(&scene("[gripper]\n"), &d.join("s.toml")).unwrap();
    assert_eq!(s.gripper.as_ref().unwrap().driver, "panda_finger_joint1");
    for (table, want) in [
        (
            "[gripper]\nhand = \"no_link\"\nopening = [0.0, 0.1]\nfinger = [0.01, 0.02, 0.05]\n",
            "no_link",
        ),
        (
            "[gripper]\nopening = [0.0, 0.1]\nfinger = [0.01, 0.02, 0.05]\ntcp_offset = [0, 0, 0.1]\n",
            "tcp_offset",
        ),
        ("[gripper]\nurdf = \"g.urdf\"\n", "urdf"),
    ] {
        let e = postgrasp::scene::Scene::from_toml(&scene(table), &d.join("s.toml"))
            .err()
            .unwrap()
            .to_string();
        assert!(e.contains("gripper") && e.contains(want), "{want}: {e}");
    }
}

#[test]
fn hands_that_are_not_two_fingers_are_refused_by_name() {
    let d = tmp("bad-hands");
    let text = std::fs::read_to_string(LINKAGE).unwrap();
    // the right finger turned the same way as the left: both move one way
    let same = text.replace(
        "<mimic joint=\"finger_joint\" multiplier=\"1\" offset=\"0\"/>\n  </joint>\n  <joint name=\"right_inner_knuckle_joint\"",
        "<mimic joint=\"finger_joint\" multiplier=\"-1\" offset=\"0\"/>\n  </joint>\n  <joint name=\"right_inner_knuckle_joint\"",
    );
    assert_ne!(same, text);
    std::fs::write(d.join("same.urdf"), &same).unwrap();
    let Err(e) = Gripper::load(&d.join("same.urdf"), "gripper_tcp", None) else {
        panic!("fingers moving one way are refused");
    };
    let e = e.to_string();
    assert!(e.contains("same.urdf") && e.contains("gripper"), "{e}");
    // a driver range over which the opening shrinks and grows again
    let back = text.replace(
        "<limit lower=\"0\" upper=\"0.8\" effort=\"60\" velocity=\"2\"/>\n  </joint>\n  <joint name=\"left_inner_knuckle_joint\"",
        "<limit lower=\"0\" upper=\"3.0\" effort=\"60\" velocity=\"2\"/>\n  </joint>\n  <joint name=\"left_inner_knuckle_joint\"",
    );
    assert_ne!(back, text);
    std::fs::write(d.join("back.urdf"), &back).unwrap();
    let Err(e) = Gripper::load(&d.join("back.urdf"), "gripper_tcp", None) else {
        panic!("a hand that opens again is refused");
    };
    let e = e.to_string();
    assert!(
        e.contains("does not shrink steadily") && e.contains("finger_joint"),
        "{e}"
    );
}

#[test]
fn a_chain_joint_that_mimics_a_joint_off_the_chain_is_refused_by_name() {
    // the Panda's right finger mimics the left, which is not on a chain ending at the
    // right finger: its value would be fixed
    let Err(e) = postgrasp::robot::Chain::from_urdf_file(
        Path::new(PANDA),
        "panda_link0",
        "panda_rightfinger",
    ) else {
        panic!("a mimic joint on the chain is refused");
    };
    let e = e.to_string();
    assert!(
        e.contains("panda_finger_joint2") && e.contains("mimics 'panda_finger_joint1'"),
        "{e}"
    );
    // the chain to the left finger (no mimic) is read
    let c = postgrasp::robot::Chain::from_urdf_file(
        Path::new(PANDA),
        "panda_link0",
        "panda_leftfinger",
    )
    .unwrap();
    assert_eq!(c.dof(), 8);
}

//! The hand at the grasp, open to the grasp's width, is checked against the
//! obstacles (palm and fingers): fingertips pushed into the table make a grasp
//! infeasible with a reason that names the finger and the table; the same grasp
//! without a width is not checked.

use std::path::{Path, PathBuf};

use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

fn scene(dir: &Path, grasps: &str, file: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join(file), grasps).unwrap();
    let urdf = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/assets/robots/panda/panda.urdf"
    );
    let text = format!(
        r#"
grasp_files = ["{file}"]

[robot]
urdf = "{urdf}"
base = "panda_link0"
tip = "panda_hand_tcp"

# a can standing on a table: its centre 61 mm above the top
[trajectory]
waypoints = [{{ xyz = [0.5, 0.0, 0.061] }}, {{ xyz = [0.5, 0.0, 0.20] }}]
samples = 20

[[obstacles]]
name = "table"
box = {{ centre = [0.5, 0.0, -0.05], size = [0.6, 0.8, 0.1] }}

[[allowed_contacts]]
obstacle = "table"
links = ["panda_link0"]
"#
    );
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

// top-down grasps (the TCP's z pointing down): at mid-height, and with the TCP 2 mm
// above the table, where the 18.5 mm pads reach 7 mm into it
const GRASPS: &str = r#"{"grasps": [
  {"name": "middle", "xyz": [0, 0, 0.0], "quat": [1, 0, 0, 0], "width": 0.066},
  {"name": "bottom", "xyz": [0, 0, -0.059], "quat": [1, 0, 0, 0], "width": 0.066}
]}"#;

#[test]
fn fingertips_in_the_table_make_the_grasp_infeasible() {
    let d = std::env::temp_dir().join(format!("pg-hand-{}", std::process::id()));
    let s = Scene::load(&scene(&d, GRASPS, "g.json")).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.gripper.is_some());
    let r = sweep::run(&s, &mut ReferenceBackend::new(), &SweepOptions::default()).unwrap();
    let middle = &r.grasps[0];
    assert!(middle.feasible, "{:?}", middle.infeasible_reason);
    let bottom = &r.grasps[1];
    assert!(!bottom.feasible);
    let why = bottom.infeasible_reason.clone().unwrap_or_default();
    assert!(
        why.contains("hand at the grasp") && why.contains("finger") && why.contains("'table'"),
        "{why}"
    );
}

#[test]
fn a_grasp_without_a_width_is_not_checked_open() {
    // the rejecting case: the same poses as CSV without widths pass this check
    let d = std::env::temp_dir().join(format!("pg-hand-nw-{}", std::process::id()));
    let csv = "name,x,y,z,qx,qy,qz,qw\nmiddle,0,0,0,1,0,0,0\nbottom,0,0,-0.059,1,0,0,0\n";
    let s = Scene::load(&scene(&d, csv, "g.csv")).unwrap_or_else(|e| panic!("{e}"));
    assert!(s.gripper.is_none());
    let r = sweep::run(&s, &mut ReferenceBackend::new(), &SweepOptions::default()).unwrap();
    let why = r.grasps[1].infeasible_reason.clone().unwrap_or_default();
    assert!(!why.contains("hand at the grasp"), "{why}");
}

//! Scene validation: each error names the file, the key and what was expected.

use std::path::{Path, PathBuf};

use postgrasp::scene::Scene;

fn urdf() -> String {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/robots/planar3/planar3.urdf")
        .display()
        .to_string()
}

fn base(extra: &str) -> String {
    format!(
        r#"[robot]
urdf = "{}"
base = "base"
tip = "tool"

[trajectory]
waypoints = [ {{ xyz = [0.8, 0.0, 0.0] }}, {{ xyz = [0.6, 0.3, 0.0] }} ]
samples = 20

[[grasps]]
pose = {{ xyz = [0.0, 0.0, 0.0] }}

[ik]
mode = "planar"
{extra}"#,
        urdf()
    )
}

fn load(text: &str) -> Result<Scene, String> {
    Scene::from_toml(text, Path::new("/tmp/scene.toml")).map_err(|e| e.to_string())
}

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("postgrasp-scene-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn a_good_scene_loads() {
    let s = load(&base("")).unwrap();
    assert_eq!(s.trajectory.len(), 20);
    assert_eq!(s.grasps.len(), 1);
    assert_eq!(s.grasps[0].name, "g1");
}

#[test]
fn unknown_keys_are_rejected_with_their_line() {
    let e = load(&base("colour = \"red\"")).unwrap_err();
    assert!(
        e.contains("/tmp/scene.toml") && e.contains("colour") && e.contains("line"),
        "{e}"
    );
    let e = load(&base("").replace("base = \"base\"", "base = \"base\"\nbasse = 1")).unwrap_err();
    assert!(e.contains("basse"), "{e}");
}

#[test]
fn nan_and_infinity_are_rejected() {
    let e = load(&base("").replace("[0.8, 0.0, 0.0]", "[nan, 0.0, 0.0]")).unwrap_err();
    assert!(
        e.contains("trajectory.waypoints[0].xyz") && e.contains("finite"),
        "{e}"
    );
    let t = format!(
        "{}\n[[obstacles]]\nname = \"b\"\nbox = {{ centre = [0.5, 0.0, 0.0], size = [inf, 0.1, 0.1] }}\n",
        base("")
    );
    let e = load(&t).unwrap_err();
    assert!(e.contains("obstacles[0] ('b').box.size"), "{e}");
}

#[test]
fn a_zero_normal_and_an_empty_obstacle_are_rejected() {
    let t = format!(
        "{}\n[[obstacles]]\nname = \"p\"\nplanes = [[0.0, 0.0, 1.0, 0.0], [0.0, 0.0, 0.0, 1.0]]\n",
        base("")
    );
    let e = load(&t).unwrap_err();
    assert!(
        e.contains("obstacles[0] ('p').planes")
            && e.contains("plane 2")
            && e.contains("zero normal"),
        "{e}"
    );
    let t = format!(
        "{}\n[[obstacles]]\nname = \"p\"\nplanes = [[1.0, 0.0, 0.0, -1.0], [-1.0, 0.0, 0.0, -1.0]]\n",
        base("")
    );
    assert!(load(&t).unwrap_err().contains("nothing inside"));
}

#[test]
fn fewer_than_two_samples_are_rejected() {
    let e = load(&base("").replace("samples = 20", "samples = 1")).unwrap_err();
    assert!(
        e.contains("trajectory.samples") && e.contains("at least 2"),
        "{e}"
    );
    let t = base("").replace(
        "waypoints = [ { xyz = [0.8, 0.0, 0.0] }, { xyz = [0.6, 0.3, 0.0] } ]\nsamples = 20",
        "poses = [ { xyz = [0.8, 0.0, 0.0] } ]",
    );
    assert!(load(&t).unwrap_err().contains("at least 2"));
}

#[test]
fn a_missing_urdf_is_named() {
    let e = load(&base("").replace(&urdf(), "/no/such/robot.urdf")).unwrap_err();
    assert!(
        e.contains("robot.urdf") && e.contains("/no/such/robot.urdf"),
        "{e}"
    );
}

#[test]
fn grasp_files_with_bad_rows_name_the_row_and_column() {
    let d = dir();
    let f = d.join("grasps.csv");
    std::fs::write(
        &f,
        "name,x,y,z,qx,qy,qz,qw\na,0,0,0,0,0,0,1\nb,0,0,zz,0,0,0,1\n",
    )
    .unwrap();
    // grasp_files is a top-level key: it goes before the first table
    let t = format!("grasp_files = [\"{}\"]\n{}", f.display(), base(""));
    let e = load(&t).unwrap_err();
    assert!(
        e.contains("grasps.csv")
            && e.contains("row 3")
            && e.contains("column 4")
            && e.contains("'zz'"),
        "{e}"
    );
    std::fs::write(&f, "0,0,0,0,0,0\n").unwrap();
    let e = load(&t).unwrap_err();
    assert!(
        e.contains("row 1") && e.contains("expected 7 numbers"),
        "{e}"
    );
    std::fs::write(&f, "a,0.1,0,0,0,0,0,2\n0.2,0,0,0,0,0,1\n").unwrap();
    let s = load(&t).unwrap();
    assert_eq!(s.grasps.len(), 3);
    assert_eq!(s.grasps[1].name, "a");
    assert_eq!(s.grasps[2].name, "grasps-2");
    let j = d.join("grasps.json");
    std::fs::write(&j, r#"{"grasps": [{"name": "j1", "xyz": [0.1, 0, 0], "quat": [0, 0, 0, 1]}, {"xyz": [0.1, 0, 0], "rpy": [0, 0, 0.5]}]}"#).unwrap();
    let tj = format!("grasp_files = [\"{}\"]\n{}", j.display(), base(""));
    assert_eq!(load(&tj).unwrap().grasps.len(), 3);
    std::fs::write(
        &j,
        r#"[{"name": "j1", "xyz": [0.1, 0, 0], "quat": [0, 0, 0, 0]}]"#,
    )
    .unwrap();
    assert!(load(&tj).unwrap_err().contains("zero-length quaternion"));
}

#[test]
fn quaternions_are_normalised_and_zero_ones_rejected() {
    let s = load(&base("").replace(
        "pose = { xyz = [0.0, 0.0, 0.0] }",
        "pose = { xyz = [0.0, 0.0, 0.0], quat = [0.0, 0.0, 0.0, 2.0] }",
    ))
    .unwrap();
    assert!(
        (s.grasps[0].object_from_grasp.rotation.matrix() - nalgebra::Matrix3::identity()).norm()
            < 1e-15
    );
    let e = load(&base("").replace(
        "pose = { xyz = [0.0, 0.0, 0.0] }",
        "pose = { quat = [0.0, 0.0, 0.0, 0.0] }",
    ))
    .unwrap_err();
    assert!(
        e.contains("grasps[0].pose.quat") && e.contains("zero-length"),
        "{e}"
    );
    let e = load(&base("").replace(
        "pose = { xyz = [0.0, 0.0, 0.0] }",
        "pose = { rpy = [0.0, 0.0, 0.0], quat = [0.0, 0.0, 0.0, 1.0] }",
    ))
    .unwrap_err();
    assert!(e.contains("not both"), "{e}");
}

#[test]
fn sweeps_make_named_grasps() {
    let t = format!(
        "{}\n[[grasp_sweeps]]\nname = \"L\"\nline = {{ from = [0.0, 0.0, 0.0], to = [0.2, 0.0, 0.0], count = 5 }}\n\n[[grasp_sweeps]]\nring = {{ radius = 0.05, count = 8 }}\n\n[[grasp_sweeps]]\ngrid = {{ size = [0.1, 0.2, 0.3], face = \"+z\", counts = [2, 3] }}\n",
        base("")
    );
    let s = load(&t).unwrap();
    assert_eq!(s.grasps.len(), 1 + 5 + 8 + 6);
    assert_eq!(s.grasps[1].name, "L-1");
    let l5 = &s.grasps[5].object_from_grasp;
    assert!((l5.translation.vector.x - 0.2).abs() < 1e-15);
    // a ring grasp sits on the ring and approaches the axis
    let r = &s.grasps[7].object_from_grasp;
    let p = r.translation.vector;
    assert!((p.xy().norm() - 0.05).abs() < 1e-12);
    let z: nalgebra::Vector3<f64> = r.rotation.matrix().column(2).into_owned();
    assert!((z + p / p.norm()).norm() < 1e-12);
    // a grid grasp on +z sits on the face and points down into it
    let g = &s.grasps[14].object_from_grasp;
    assert!((g.translation.vector.z - 0.15).abs() < 1e-12);
    assert!((g.rotation.matrix()[(2, 2)] + 1.0).abs() < 1e-12);
    let bad = format!(
        "{}\n[[grasp_sweeps]]\ngrid = {{ size = [0.1, 0.2, 0.3], face = \"up\", counts = [2, 3] }}\n",
        base("")
    );
    assert!(
        load(&bad)
            .unwrap_err()
            .contains("grasp_sweeps[0].grid.face")
    );
}

#[test]
fn no_grasps_and_bad_body_points_are_rejected() {
    let t = base("").replace("[[grasps]]\npose = { xyz = [0.0, 0.0, 0.0] }\n", "");
    assert!(load(&t).unwrap_err().contains("no grasps"));
    let t = format!(
        "[body_points]\nrule = \"explicit\"\npoints = [ {{ link = \"wing\" }} ]\n{}",
        base("")
    );
    assert!(load(&t).unwrap_err().contains("'wing'"));
    let t = format!("[body_points]\nradius = \"fat\"\n{}", base(""));
    assert!(load(&t).unwrap_err().contains("body_points.radius"));
}

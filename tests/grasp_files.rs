//! Grasps from generators' NumPy files (written by numpy itself, by
//! tools/make_grasp_arrays.py): (N, 4, 4) poses in .npy and .npz, GraspNet (N, 17)
//! arrays, the frame offset, the grasp filter, and the readers' errors.

mod common;

use std::path::PathBuf;

use postgrasp::scene::Scene;

fn fixture(name: &str) -> PathBuf {
    common::root().join("tests/reference/grasps").join(name)
}

/// The pick-and-place scene's robot and path with `extra` TOML (grasp files, filter)
/// and no inline grasps.
fn scene_with(extra: &str) -> Result<Scene, String> {
    let base =
        std::fs::read_to_string(common::root().join("assets/scenes/pick_place.toml")).unwrap();
    let head = &base[..base.find("# 1: from").unwrap()];
    let urdf = common::root().join("assets/robots/panda/panda.urdf");
    let text = extra.to_string()
        + "\n"
        + &head.replace("../robots/panda/panda.urdf", &urdf.display().to_string());
    let dir = std::env::temp_dir().join(format!("postgrasp-grasp-files-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let p = dir.join(format!("s{}.toml", text.len()));
    std::fs::write(&p, text).unwrap();
    Scene::load(&p).map_err(|e| e.to_string())
}

fn files(list: &str) -> String {
    format!("grasp_files = [{list}]")
}

fn close(a: &postgrasp::robot::Pose, b: &postgrasp::robot::Pose) -> bool {
    (a.translation.vector - b.translation.vector).norm() < 1e-6
        && a.rotation.angle_to(&b.rotation) < 1e-6
}

#[test]
fn poses_from_npy_and_npz_and_the_frame_offset() {
    let npy = scene_with(&files(&format!("\"{}\"", fixture("poses.npy").display()))).unwrap();
    assert_eq!(npy.grasps.len(), 3);
    assert_eq!(npy.grasps[0].name, "poses-1");
    // the first grasp: from the top, 8 cm above the object's origin, TCP z down
    let g = &npy.grasps[0].object_from_grasp;
    assert!((g.translation.vector - nalgebra::Vector3::new(0.0, 0.0, 0.08)).norm() < 1e-12);
    assert!(((g.rotation * nalgebra::Vector3::z()) + nalgebra::Vector3::z()).norm() < 1e-12);
    // the same poses from a Contact-GraspNet-style .npz (float32, a named key)
    let npz = scene_with(&files(&format!(
        "{{ file = \"{}\", key = \"pred_grasps_cam\" }}",
        fixture("cgn.npz").display()
    )))
    .unwrap();
    for (a, b) in npy.grasps.iter().zip(&npz.grasps) {
        assert!(close(&a.object_from_grasp, &b.object_from_grasp));
    }
    // a frame offset (generator_from_tcp) moves every grasp: object_from_tcp = pose * frame
    let off = scene_with(&files(&format!(
        "{{ file = \"{}\", frame = {{ xyz = [0.0, 0.0, 0.1034], rpy = [0.0, 0.0, 1.5707963267948966] }} }}",
        fixture("poses.npy").display()
    )))
    .unwrap();
    let frame = postgrasp::robot::Pose::from_parts(
        nalgebra::Translation3::new(0.0, 0.0, 0.1034),
        nalgebra::Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_2),
    );
    for (a, b) in npy.grasps.iter().zip(&off.grasps) {
        assert!(close(&(a.object_from_grasp * frame), &b.object_from_grasp));
        assert!(!close(&a.object_from_grasp, &b.object_from_grasp));
    }
}

#[test]
fn graspnet_arrays_and_the_grasp_filter() {
    let gn = format!(
        "{{ file = \"{}\", key = \"grasps\" }}",
        fixture("graspnet.npz").display()
    );
    let all = scene_with(&files(&gn)).unwrap();
    assert_eq!(all.grasps.len(), 4);
    // GraspNet's rotation row-major and translation: the second grasp turned 0.5 rad
    // about z, taken at its fingertips (its depth, 0.03 m, along its approach x)
    let g = &all.grasps[1].object_from_grasp;
    let tips = nalgebra::Vector3::new(0.01 + 0.03 * 0.5f64.cos(), 0.03 * 0.5f64.sin(), 0.05);
    assert!((g.translation.vector - tips).norm() < 1e-6);
    assert!((g.rotation.angle() - 0.5).abs() < 1e-6);
    // widths 0.02, 0.05, 0.09, 0.12: at most 0.08 m keeps two
    let w = scene_with(&(files(&gn) + "\n[grasp_filter]\nmax_width = 0.08")).unwrap();
    assert_eq!(w.grasps.len(), 2);
    assert!(
        w.warnings.iter().any(|m| m.contains("removed 2 of 4")),
        "{:?}",
        w.warnings
    );
    // approach within 0.6 rad of straight down (world -z at the first sample) keeps the
    // top grasp of poses.npy only
    let p = files(&format!("\"{}\"", fixture("poses.npy").display()));
    let a = scene_with(
        &(p.clone() + "\n[grasp_filter]\napproach = { axis = [0.0, 0.0, -1.0], max_angle = 0.6 }"),
    )
    .unwrap();
    assert_eq!(a.grasps.len(), 1);
    assert_eq!(a.grasps[0].name, "poses-1");
    assert!(
        a.warnings.iter().any(|m| m.contains("removed 2 of 3")),
        "{:?}",
        a.warnings
    );
    // a filter that leaves nothing is an error saying so
    let e = scene_with(
        &(p + "\n[grasp_filter]\napproach = { axis = [0.0, 0.0, 1.0], max_angle = 0.1 }"),
    )
    .unwrap_err();
    assert!(e.contains("no grasp is left"), "{e}");
}

#[test]
fn bad_grasp_arrays_are_clear_errors() {
    let cases: Vec<(String, &str)> = vec![
        (
            format!("\"{}\"", fixture("bad_shape.npy").display()),
            "shape [2, 3, 3]",
        ),
        (
            format!("\"{}\"", fixture("nan.npy").display()),
            "grasp 1: a value is not finite",
        ),
        (
            format!("\"{}\"", fixture("not_rotation.npy").display()),
            "grasp 0: the rotation is not a rotation",
        ),
        (
            format!("\"{}\"", fixture("pickled.npy").display()),
            "pickled",
        ),
        (format!("\"{}\"", fixture("ints.npy").display()), "dtype"),
        (
            format!("\"{}\"", fixture("truncated.npy").display()),
            "cannot be read",
        ),
        (
            format!("\"{}\"", fixture("cgn.npz").display()),
            "name one with key",
        ),
        (
            format!(
                "{{ file = \"{}\", key = \"nope\" }}",
                fixture("cgn.npz").display()
            ),
            "no array 'nope'",
        ),
        (
            format!(
                "{{ file = \"{}\", key = \"x\" }}",
                fixture("poses.npy").display()
            ),
            "an .npy holds one",
        ),
        (
            format!(
                "{{ file = \"{}\", format = \"graspnet\" }}",
                fixture("poses.npy").display()
            ),
            "(N, 17)",
        ),
        (
            format!(
                "{{ file = \"{}\", format = \"contact\" }}",
                fixture("poses.npy").display()
            ),
            "not one of poses, graspnet",
        ),
        ("\"/no/such/grasps.npy\"".to_string(), "/no/such/grasps.npy"),
    ];
    for (entry, want) in cases {
        let e = scene_with(&files(&entry)).expect_err(&entry);
        assert!(e.contains("grasp_files[0]"), "{entry}: {e}");
        assert!(e.contains(want), "{entry}: wanted '{want}' in: {e}");
    }
}

/// A grasp CSV is read by its header, in any column order; unknown and missing columns
/// are errors naming them; a headerless file keeps the fixed order.
#[test]
fn grasp_csv_files_are_read_by_their_header() {
    let dir = std::env::temp_dir().join(format!("pg-csv-header-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene_text = |file: &str| {
        format!(
            "grasp_files = [\"{file}\"]\n\n[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[trajectory]\nposes = [{{ xyz = [0.45, 0, 0.4] }}, {{ xyz = [0.45, 0.05, 0.4] }}]\n",
            common::root()
                .join("assets/robots/panda/panda.urdf")
                .display()
        )
    };
    let load = |name: &str, csv: &str| {
        std::fs::write(dir.join(format!("{name}.csv")), csv).unwrap();
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, scene_text(&format!("{name}.csv"))).unwrap();
        postgrasp::scene::Scene::load(&p)
    };
    // the same two grasps in four orders: name first, quaternion w first, pose last, no name
    let a = load(
        "plain",
        "name,x,y,z,qx,qy,qz,qw\ntop,0.01,0.02,0.03,1,0,0,0\nside,0,0,-0.02,0,0.7071067811865476,0,0.7071067811865476\n",
    )
    .unwrap();
    for (name, csv) in [
        (
            "wfirst",
            "name,qw,qx,qy,qz,x,y,z\ntop,0,1,0,0,0.01,0.02,0.03\nside,0.7071067811865476,0,0.7071067811865476,0,0,0,-0.02\n",
        ),
        (
            "poselast",
            "qx,qy,qz,qw,x,y,z,name\n1,0,0,0,0.01,0.02,0.03,top\n0,0.7071067811865476,0,0.7071067811865476,0,0,-0.02,side\n",
        ),
        (
            "aliases",
            "id,pos_x,pos_y,pos_z,quat_x,quat_y,quat_z,quat_w,score\ntop,0.01,0.02,0.03,1,0,0,0,0.9\nside,0,0,-0.02,0,0.7071067811865476,0,0.7071067811865476,0.8\n",
        ),
    ] {
        let b = load(name, csv).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(b.grasps.len(), 2, "{name}");
        for (g, h) in a.grasps.iter().zip(&b.grasps) {
            assert_eq!(g.name, h.name, "{name}");
            assert_eq!(g.object_from_grasp, h.object_from_grasp, "{name}");
        }
    }
    // a wrong order read by position would differ: the qw-first file read as x-first is
    // a different grasp
    let c = load("positional", "top,0,1,0,0,0.01,0.02,0.03\n").unwrap();
    assert_ne!(c.grasps[0].object_from_grasp, a.grasps[0].object_from_grasp);
    // unknown, missing and repeated columns are named
    let e = load(
        "unknown",
        "name,x,y,z,qx,qy,qz,qw,colour\ntop,0,0,0,1,0,0,0,red\n",
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("colour") && e.contains("header"), "{e}");
    let e = load("missing", "name,x,y,z,qx,qy,qz\ntop,0,0,0,1,0,0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("no 'qw' column"), "{e}");
    let e = load("twice", "x,y,z,qx,qy,qz,qw,x\n0,0,0,1,0,0,0,0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("'x' is given twice"), "{e}");
    let e = load("short", "name,x,y,z,qx,qy,qz,qw\ntop,0,0,0,1,0,0\n")
        .unwrap_err()
        .to_string();
    assert!(e.contains("row 2") && e.contains("7 cells"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn a_headerless_grasp_csv_is_read_in_the_columns_the_scene_names() {
    let dir = std::env::temp_dir().join(format!("pg-csv-columns-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let load = |name: &str, csv: &str, table: &str| {
        let file = format!("{name}.csv");
        std::fs::write(dir.join(&file), csv).unwrap();
        let text = format!(
            "grasp_files = [{{ file = \"{file}\"{table} }}]\n\n[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[trajectory]\nposes = [{{ xyz = [0.45, 0, 0.4] }}, {{ xyz = [0.45, 0.05, 0.4] }}]\n",
            common::root()
                .join("assets/robots/panda/panda.urdf")
                .display()
        );
        let p = dir.join(format!("{name}.toml"));
        std::fs::write(&p, text).unwrap();
        Scene::load(&p).map_err(|e| e.to_string())
    };
    let rows = "top,0,1,0,0,0.01,0.02,0.03,0.05\nside,0.7071067811865476,0,0.7071067811865476,0,0,0,-0.02,0.06\n";
    let order =
        ", columns = [\"name\", \"qw\", \"qx\", \"qy\", \"qz\", \"x\", \"y\", \"z\", \"width\"]";
    let with_columns = load("ordered", rows, order).unwrap();
    let header = load(
        "header",
        &format!("name,qw,qx,qy,qz,x,y,z,width\n{rows}"),
        "",
    )
    .unwrap();
    assert_eq!(with_columns.grasps.len(), 2);
    for (g, h) in with_columns.grasps.iter().zip(&header.grasps) {
        assert_eq!(g.name, h.name);
        assert_eq!(g.object_from_grasp, h.object_from_grasp);
        assert_eq!(g.width, h.width);
    }
    assert_eq!(with_columns.grasps[1].width, Some(0.06));
    // without `columns` the same rows (less the width) are read by position: other
    // grasps
    let bare = "top,0,1,0,0,0.01,0.02,0.03\n";
    let bare_order = ", columns = [\"name\", \"qw\", \"qx\", \"qy\", \"qz\", \"x\", \"y\", \"z\"]";
    let positional = load("positional", bare, "").unwrap();
    let ordered = load("bare", bare, bare_order).unwrap();
    assert_eq!(
        ordered.grasps[0].object_from_grasp,
        with_columns.grasps[0].object_from_grasp
    );
    assert_ne!(
        positional.grasps[0].object_from_grasp,
        ordered.grasps[0].object_from_grasp
    );
    // a column that is no column, and a file that has a header after all
    let e = load(
        "colour",
        rows,
        ", columns = [\"name\", \"qw\", \"qx\", \"qy\", \"qz\", \"x\", \"y\", \"z\", \"colour\"]",
    )
    .unwrap_err();
    assert!(
        e.contains("grasp_files[0].columns") && e.contains("'colour'"),
        "{e}"
    );
    let e = load(
        "both",
        &format!("name,qw,qx,qy,qz,x,y,z,width\n{rows}"),
        order,
    )
    .unwrap_err();
    assert!(e.contains("looks like a header"), "{e}");
    let e = load("missing", rows, ", columns = [\"name\", \"qw\", \"qx\"]").unwrap_err();
    assert!(
        e.contains("no 'qy' column") || e.contains("no 'x' column"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

//! Robots postgrasp does not ship, read from their own unedited files: the URDFs of the
//! PyPI package `example-robot-data` (installed by `tools/test_all.sh`). FK against
//! Pinocchio's (`tests/data/third_party_fk.json`, made by `tools/third_party_fk.py`),
//! collision meshes through every `package://` route, COLLADA, and sweeps.

mod common;

use std::path::{Path, PathBuf};

use postgrasp::geometry::{MeshResolver, Route};
use postgrasp::robot::{Chain, UrdfOptions};

fn robots_dir() -> Option<PathBuf> {
    common::example_robot_data()
}

/// `cmeel.prefix` (an AMENT_PREFIX_PATH entry) and `cmeel.prefix/share` (a folder that
/// holds the package `example-robot-data`) for a robots folder.
fn prefix_and_share(robots: &Path) -> (PathBuf, PathBuf) {
    let share = robots.parent().unwrap().parent().unwrap().to_path_buf();
    (share.parent().unwrap().to_path_buf(), share)
}

fn reference() -> serde_json::Value {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/third_party_fk.json"),
    )
    .unwrap();
    serde_json::from_str(&text).unwrap()
}

#[test]
fn fk_equals_pinocchio_on_five_unedited_urdfs_with_no_mesh_read() {
    let Some(robots) = robots_dir() else { return };
    let r = reference();
    let mut worst = 0.0f64;
    for robot in r["robots"].as_array().unwrap() {
        let urdf = robots.join(robot["urdf"].as_str().unwrap());
        let (base, tip) = (
            robot["base"].as_str().unwrap(),
            robot["tip"].as_str().unwrap(),
        );
        // kinematics only: no package path is given and no mesh is looked up
        let opts = UrdfOptions {
            kinematics_only: true,
            ..Default::default()
        };
        let chain = Chain::from_urdf_file_with(&urdf, base, tip, &opts)
            .unwrap_or_else(|e| panic!("{}: {e}", robot["name"]));
        assert!(chain.mesh_files.is_empty() && chain.expanded_with.is_none());
        let names: Vec<&str> = chain.dofs.iter().map(|d| d.name.as_str()).collect();
        let want: Vec<&str> = robot["joints"]
            .as_array()
            .unwrap()
            .iter()
            .map(|j| j.as_str().unwrap())
            .collect();
        assert_eq!(names, want, "{}", robot["name"]);
        for s in robot["samples"].as_array().unwrap() {
            let q: Vec<f64> = serde_json::from_value(s["q"].clone()).unwrap();
            let m: Vec<Vec<f64>> = serde_json::from_value(s["base_from_tip"].clone()).unwrap();
            let got = postgrasp::robot::pose_to_matrix(&chain.tip_pose(&q));
            for i in 0..4 {
                for j in 0..4 {
                    worst = worst.max((got[i][j] - m[i][j]).abs());
                }
            }
        }
    }
    eprintln!("worst FK difference against Pinocchio: {worst:e}");
    assert!(worst < 1e-9, "FK differs from Pinocchio by {worst}");
}

/// The chain with its collision geometry, meshes found by `resolver` alone.
fn with_geometry(urdf: &Path, base: &str, tip: &str, resolver: &MeshResolver) -> Chain {
    let (text, _) = postgrasp::robot::read_urdf_text(urdf).unwrap();
    let robot = urdf_rs::read_from_string(&text).unwrap();
    Chain::from_urdf_robot_with(
        &robot,
        &urdf.display().to_string(),
        base,
        tip,
        resolver,
        &UrdfOptions::default(),
    )
    .unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn collision_meshes_through_every_route_and_collada() {
    let Some(robots) = robots_dir() else { return };
    let (prefix, share) = prefix_and_share(&robots);
    // a URDF copied where no upward search can find its package
    let away = std::env::temp_dir().join(format!("pg-third-party-{}", std::process::id()));
    std::fs::create_dir_all(&away).unwrap();
    let cases: [(&str, &str, &str, &str, Route); 5] = [
        (
            "panda",
            "panda_description/urdf/panda.urdf",
            "panda_link0",
            "panda_hand",
            Route::Upward,
        ),
        (
            "ur5",
            "ur_description/urdf/ur5_robot.urdf",
            "base_link",
            "tool0",
            Route::RosPackagePath,
        ),
        (
            "kinova",
            "kinova_description/robots/kinova.urdf",
            "base",
            "j2s6s200_end_effector",
            Route::AmentPrefixPath,
        ),
        (
            "xarm7",
            "xarm_description/urdf/xarm7.urdf",
            "link_base",
            "link_eef",
            Route::PackagePaths,
        ),
        (
            "z1",
            "z1_description/urdf/z1.urdf",
            "link00",
            "gripperStator",
            Route::Upward,
        ),
    ];
    for (name, rel, base, tip, route) in cases {
        let original = robots.join(rel);
        let urdf = if route == Route::Upward {
            original.clone()
        } else {
            let copy = away.join(format!("{name}.urdf"));
            std::fs::copy(&original, &copy).unwrap();
            copy
        };
        let mut resolver = MeshResolver {
            urdf_dir: urdf.parent().unwrap().to_path_buf(),
            ..Default::default()
        };
        match route {
            Route::PackagePaths => resolver.package_paths = vec![share.clone()],
            Route::RosPackagePath => resolver.ros_package_path = vec![share.clone()],
            Route::AmentPrefixPath => resolver.ament_prefixes = vec![prefix.clone()],
            _ => {}
        }
        let chain = with_geometry(&urdf, base, tip, &resolver);
        assert!(!chain.mesh_files.is_empty(), "{name}: meshes read");
        assert!(
            chain
                .mesh_files
                .iter()
                .all(|m| m.route == route && m.path.is_file()),
            "{name}: every mesh by {route:?}"
        );
        let hulls: usize = chain.links.iter().map(|l| l.hulls.len()).sum();
        assert!(hulls >= chain.dof(), "{name}: {hulls} hulls");
        if name == "kinova" {
            assert!(
                chain
                    .mesh_files
                    .iter()
                    .all(|m| m.reference.ends_with(".dae"))
            );
            // the COLLADA hulls are metres and where the links are: the arm's links span
            // tens of centimetres, not metres or millimetres
            for l in chain.links.iter().filter(|l| !l.hulls.is_empty()) {
                let (lo, hi) = postgrasp::geometry::bounds(
                    l.hulls.iter().flat_map(|h| h.hull.vertices.iter()),
                );
                let size = (hi - lo).norm();
                assert!((0.02..0.8).contains(&size), "{}: {size} m across", l.name);
            }
        }
        // the same URDF away from its package with no route: every place tried, in order
        if route != Route::Upward {
            let e = Chain::from_urdf_file_with(&urdf, base, tip, &UrdfOptions::default());
            if std::env::var_os("ROS_PACKAGE_PATH").is_none()
                && std::env::var_os("AMENT_PREFIX_PATH").is_none()
            {
                let m = e.unwrap_err().to_string();
                assert!(
                    m.contains("not found; tried, in order: 1. ")
                        && m.contains("upward from the URDF")
                        && m.contains("package_paths"),
                    "{m}"
                );
            }
        }
    }
    let _ = std::fs::remove_dir_all(&away);
}

#[test]
fn the_panda_srdf_of_example_robot_data_gives_group_seed_and_disabled_pairs() {
    let Some(robots) = robots_dir() else { return };
    let urdf = robots.join("panda_description/urdf/panda.urdf");
    let dir = std::env::temp_dir().join(format!("pg-srdf-erd-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // no srdf named: the package's srdf/panda.srdf is found; group "arm" is the chain,
    // its end effector's parent link the tip; seed "default" the named state
    let scene = format!(
        "[robot]\nurdf = \"{}\"\ngroup = \"arm\"\n\n[ik]\nseed = \"default\"\n\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.4] }}, {{ xyz = [0.4, 0.01, 0.4] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0], rpy = [3.141592653589793, 0, 0] }}\n",
        urdf.display()
    );
    std::fs::write(dir.join("s.toml"), &scene).unwrap();
    let s = postgrasp::scene::Scene::load(&dir.join("s.toml")).unwrap();
    let srdf = s.srdf.as_ref().expect("found beside the package");
    assert_eq!(s.srdf_found.as_deref(), Some("found for the URDF"));
    assert!(srdf.path.ends_with("panda_description/srdf/panda.srdf"));
    assert_eq!(srdf.disabled_collisions.len(), 35);
    assert_eq!(
        (s.chain.base.as_str(), s.chain.tip.as_str()),
        ("panda_link0", "panda_hand_tcp")
    );
    // the SRDF's own digits, not pi's
    #[allow(clippy::approx_constant)]
    let want = [0.0, -0.785398, 0.0, -2.35619, 0.0, 1.5707, 0.785398];
    assert_eq!(s.ik_seed, want);
    // check --json keeps the pairs and says where the SRDF came from
    let (rc, out, err) =
        common::run_cli(&["check", dir.join("s.toml").to_str().unwrap(), "--json"]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let d = &v["robot"]["srdf"];
    assert_eq!(d["found"], "found for the URDF");
    assert_eq!(d["disabled_collisions"].as_array().unwrap().len(), 35);
    assert_eq!(d["disabled_collisions"][0]["link1"], "panda_hand");
    assert_eq!(d["disabled_collisions"][0]["reason"], "Adjacent");
    // a state that is not there, named in the error with the states there are
    std::fs::write(
        dir.join("s2.toml"),
        scene.replace("seed = \"default\"", "seed = \"ready\""),
    )
    .unwrap();
    let e = postgrasp::scene::Scene::load(&dir.join("s2.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("ik.seed") && e.contains("'ready'") && e.contains("default"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn an_srdf_found_that_disagrees_is_a_warning_and_named_one_an_error() {
    let Some(robots) = robots_dir() else { return };
    // z1's srdf/z1.srdf has a group_state without its group attribute
    let urdf = robots.join("z1_description/urdf/z1.urdf");
    let dir = std::env::temp_dir().join(format!("pg-srdf-z1-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = format!(
        "[robot]\nurdf = \"{}\"\nbase = \"link00\"\ntip = \"gripperStator\"\n\n[trajectory]\nposes = [{{ xyz = [0.3, 0.0, 0.3] }}, {{ xyz = [0.3, 0.01, 0.3] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n",
        urdf.display()
    );
    std::fs::write(dir.join("s.toml"), &scene).unwrap();
    let s = postgrasp::scene::Scene::load(&dir.join("s.toml")).unwrap();
    assert!(s.srdf.is_none());
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("z1.srdf") && w.contains("not used") && w.contains("group")),
        "{:?}",
        s.warnings
    );
    let named = scene.replace(
        "tip = \"gripperStator\"",
        &format!(
            "tip = \"gripperStator\"\nsrdf = \"{}\"",
            robots.join("z1_description/srdf/z1.srdf").display()
        ),
    );
    std::fs::write(dir.join("s2.toml"), named).unwrap();
    let e = postgrasp::scene::Scene::load(&dir.join("s2.toml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("robot.srdf") && e.contains("<group_state>") && e.contains("line"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// A scene for `robot` whose object moves with the tip along a joint-space line from
/// `q` (so every sample is reachable): three grasps (the tip itself and two turns
/// about its axis), one box beside the path and one far from it.
fn sweep_scene(urdf: &Path, base: &str, tip: &str, chain: &Chain, q: &[f64]) -> String {
    let mut poses = Vec::new();
    for k in 0..12 {
        let qk: Vec<f64> = q.iter().map(|v| v + 0.02 * k as f64).collect();
        let t = chain.tip_pose(&qk);
        let (p, r) = (t.translation.vector, t.rotation.euler_angles());
        poses.push(format!(
            "{{ xyz = [{}, {}, {}], rpy = [{}, {}, {}] }}",
            p.x, p.y, p.z, r.0, r.1, r.2
        ));
    }
    let p = chain.tip_pose(q).translation.vector;
    format!(
        "[robot]\nurdf = \"{}\"\nbase = \"{base}\"\ntip = \"{tip}\"\n\n[ik]\nseed = {q:?}\n\n[trajectory]\nposes = [{}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0], rpy = [0, 0, 0.3] }}\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0], rpy = [0, 0, -0.3] }}\n\n[[obstacles]]\nname = \"near\"\nbox = {{ centre = [{}, {}, {}], size = [0.05, 0.05, 0.05] }}\n\n[[obstacles]]\nname = \"far\"\nbox = {{ centre = [3, 3, 0], size = [0.1, 0.1, 0.1] }}\n",
        urdf.display(),
        poses.join(", "),
        p.x,
        p.y + 0.25,
        p.z
    )
}

#[test]
fn sweeps_run_on_five_robots_from_their_own_files_with_fitted_spheres() {
    let Some(robots) = robots_dir() else { return };
    let r = reference();
    let dir = std::env::temp_dir().join(format!("pg-sweep-five-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    for robot in r["robots"].as_array().unwrap() {
        let name = robot["name"].as_str().unwrap();
        let urdf = robots.join(robot["urdf"].as_str().unwrap());
        let (base, tip) = (
            robot["base"].as_str().unwrap(),
            robot["tip"].as_str().unwrap(),
        );
        let chain = Chain::from_urdf_file(&urdf, base, tip).unwrap();
        // the reference's joint vector nearest the middle of the limits
        let mid = chain.mid_configuration();
        let off_centre = |q: &[f64]| -> f64 {
            q.iter()
                .zip(&mid)
                .zip(&chain.dofs)
                .map(|((v, m), d)| {
                    let (lo, hi) = d.range();
                    ((v - m) / (hi - lo)).abs()
                })
                .fold(0.0, f64::max)
        };
        let q: Vec<f64> = robot["samples"]
            .as_array()
            .unwrap()
            .iter()
            .map(|s| serde_json::from_value::<Vec<f64>>(s["q"].clone()).unwrap())
            .min_by(|a, b| off_centre(a).total_cmp(&off_centre(b)))
            .unwrap();
        let file = dir.join(format!("{name}.toml"));
        std::fs::write(&file, sweep_scene(&urdf, base, tip, &chain, &q)).unwrap();
        let (rc, out, err) = common::run_cli(&[
            "sweep",
            file.to_str().unwrap(),
            "--backend",
            "cpu",
            "--json",
            "-",
            "--no-timing",
        ]);
        assert_eq!(rc, 0, "{name}: {err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let grasps = v["grasps"].as_array().unwrap();
        assert_eq!(grasps.len(), 3, "{name}");
        assert!(
            grasps.iter().any(|g| g["feasible"] == true),
            "{name}: no grasp is feasible: {out}"
        );
        // the default body points are the fitted spheres, on every link with geometry
        let s = postgrasp::scene::Scene::load(&file).unwrap();
        assert!(
            !s.body_points.fits.is_empty(),
            "{name}: spheres fitted to the hulls"
        );
        assert!(
            s.body_points.len() > 50,
            "{name}: {} spheres",
            s.body_points.len()
        );
    }
    let _ = std::fs::remove_dir_all(&dir);
}

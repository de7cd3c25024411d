//! Robots postgrasp does not ship, read from their own unedited files: the URDFs of the
//! PyPI package `example-robot-data` (installed by `tools/test_all.sh`). FK against
//! Pinocchio's (`tests/data/third_party_fk.json`, made by `tools/third_party_fk.py`),
//! collision meshes through every `package://` route, COLLADA, and sweeps.

mod common;

use std::path::{Path, PathBuf};

use postgrasp::geometry::{MeshResolver, Route};
use postgrasp::robot::{Chain, UrdfOptions};

/// `.../share/example-robot-data/robots`, or `None` (the test says so and passes,
/// unless `POSTGRASP_REQUIRE_THIRD_PARTY=1`, as in CI).
fn robots_dir() -> Option<PathBuf> {
    let found = std::env::var_os("EXAMPLE_ROBOT_DATA_ROBOTS")
        .map(PathBuf::from)
        .or_else(|| {
            let out = std::process::Command::new("python3")
                .args([
                    "-c",
                    "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                ])
                .output()
                .ok()?;
            let purelib = String::from_utf8(out.stdout).ok()?;
            Some(Path::new(purelib.trim()).join("cmeel.prefix/share/example-robot-data/robots"))
        })
        .filter(|d| d.is_dir());
    if found.is_none() {
        assert!(
            std::env::var("POSTGRASP_REQUIRE_THIRD_PARTY").as_deref() != Ok("1"),
            "example-robot-data is not installed (python3 -m pip install example-robot-data==6.0.0)"
        );
        eprintln!("skipped: example-robot-data is not installed");
    }
    found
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

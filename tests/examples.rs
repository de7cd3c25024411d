//! The example scenes reproduce the paper's outcomes, from the computation.

mod common;

use std::path::PathBuf;

use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions, SweepReport};

fn run(name: &str) -> SweepReport {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
        .join("assets/scenes")
        .join(name);
    let scene = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
    reference_sweep(&scene)
}

/// `scene` swept on the f64 reference backend with the default options.
fn reference_sweep(scene: &Scene) -> SweepReport {
    sweep::run(
        scene,
        &mut ReferenceBackend::new(),
        &SweepOptions::default(),
    )
    .unwrap()
}

fn by_name<'a>(r: &'a SweepReport, name: &str) -> &'a postgrasp::sweep::GraspResult {
    r.grasps
        .iter()
        .find(|g| g.name == name)
        .unwrap_or_else(|| panic!("{name}"))
}

#[test]
fn planar_fig3_leftmost_grasps_collide_and_the_far_right_one_is_best() {
    let r = run("planar_fig3.toml");
    assert_eq!(r.grasps.len(), 9);
    assert!(r.grasps.iter().all(|g| g.feasible));
    assert_eq!(r.best, Some(8), "the far right grasp");
    for left in ["edge-1", "edge-2", "edge-3"] {
        assert_eq!(by_name(&r, left).collision_free, Some(false), "{left}");
    }
    assert_eq!(by_name(&r, "edge-9").collision_free, Some(true));
    // costs fall from left to right
    let c: Vec<f64> = r.grasps.iter().map(|g| g.cost.unwrap()).collect();
    assert!(c.windows(2).all(|w| w[0] > w[1]), "{c:?}");
}

#[test]
fn peg_push_prefers_grasp_2_and_peg_rotate_prefers_grasp_1() {
    let push = run("peg_push.toml");
    assert_eq!(push.best, Some(1), "grasp 2 for pushing");
    assert_eq!(by_name(&push, "grasp1-top").collision_free, Some(false));
    assert_eq!(by_name(&push, "grasp2-axial").collision_free, Some(true));
    let rot = run("peg_rotate.toml");
    assert_eq!(rot.best, Some(0), "grasp 1 for rotating");
    assert_eq!(by_name(&rot, "grasp1-top").collision_free, Some(true));
    assert_eq!(by_name(&rot, "grasp2-axial").collision_free, Some(false));
}

#[test]
fn pick_place_grasps_5_and_6_are_free_and_1_to_4_collide() {
    let r = run("pick_place.toml");
    assert_eq!(r.grasps.len(), 6);
    for (i, g) in r.grasps.iter().enumerate() {
        assert!(g.feasible, "{}: {:?}", g.name, g.infeasible_reason);
        let free = g.collision_free.unwrap();
        assert_eq!(free, i >= 4, "grasp {}: {}", i + 1, g.name);
        if !free {
            assert!(
                g.first_collision
                    .as_ref()
                    .unwrap()
                    .obstacle
                    .starts_with("wall")
            );
        }
    }
    assert!(matches!(r.best, Some(4) | Some(5)));
    assert!(r.warnings.is_empty(), "{:?}", r.warnings);
}

#[test]
fn the_same_result_twice_bit_for_bit() {
    let a = run("pick_place.toml");
    let b = run("pick_place.toml");
    for (x, y) in a.grasps.iter().zip(&b.grasps) {
        assert_eq!(x.cost.map(f64::to_bits), y.cost.map(f64::to_bits));
        assert_eq!(
            x.min_clearance.map(f64::to_bits),
            y.min_clearance.map(f64::to_bits)
        );
        assert_eq!(x.colliding_samples, y.colliding_samples);
        assert_eq!(x.branch, y.branch);
    }
    assert_eq!(a.ranking, b.ranking);
}

#[test]
fn json_round_trips_through_serde() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/peg_rotate.toml");
    let scene = Scene::load(&p).unwrap();
    let opts = SweepOptions {
        emit_joints: true,
        profile: true,
        ..Default::default()
    };
    let r = sweep::run(&scene, &mut ReferenceBackend::new(), &opts).unwrap();
    let text = serde_json::to_string(&r).unwrap();
    let back: SweepReport = serde_json::from_str(&text).unwrap();
    assert!(back == r, "the report changed in a JSON round trip");
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    for k in ["best", "grasps", "robot", "obstacles", "timing"] {
        assert!(v.get(k).is_some(), "{k}");
    }
    let g = &v["grasps"][0];
    for k in [
        "index",
        "name",
        "cost",
        "feasible",
        "infeasible_reason",
        "collision_free",
        "colliding_samples",
        "min_clearance",
        "first_collision",
        "branch",
        "joints",
    ] {
        assert!(g.get(k).is_some(), "grasp key {k}");
    }
    assert_eq!(g["joints"].as_array().unwrap().len(), 100);
    assert_eq!(g["joints"][0].as_array().unwrap().len(), 7);
    assert_eq!(v["obstacles"][0]["planes"].as_array().unwrap().len(), 6);
}

#[test]
fn the_sampling_rule_warns_and_resamples() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/planar_fig3.toml");
    // a thin sheet far away makes the smallest obstacle dimension 1 cm
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("samples = 100", "samples = 40")
        + "\n[[obstacles]]\nname = \"sheet\"\nbox = { centre = [-1.5, -1.5, 0.0], size = [0.01, 0.5, 0.5] }\n";
    let r = reference_sweep(&Scene::from_toml(&text, &p).unwrap());
    assert_eq!(r.samples, 40);
    assert!(
        r.warnings
            .iter()
            .any(|w| w.contains("can fall between samples")),
        "{:?}",
        r.warnings
    );
    // the same, with every grasp in collision at its samples (a block over the whole
    // workspace): a collision between samples would change no verdict, so no warning
    let blocked = format!(
        "{text}\n[[obstacles]]\nname = \"block\"\nbox = {{ centre = [0.0, 0.0, 0.0], size = [8.0, 8.0, 8.0] }}\n"
    );
    let r = reference_sweep(&Scene::from_toml(&blocked, &p).unwrap());
    assert!(r.grasps.iter().all(|g| g.collision_free != Some(true)));
    assert!(
        !r.warnings
            .iter()
            .any(|w| w.contains("can fall between samples")),
        "{:?}",
        r.warnings
    );
    let text = format!("{text}\n[sampling]\nresample = true\n");
    let r = reference_sweep(&Scene::from_toml(&text, &p).unwrap());
    assert!(r.samples > 40, "{}", r.samples);
    assert!(
        r.warnings[0].contains("resampled 40 ->"),
        "{:?}",
        r.warnings
    );
}

#[test]
fn table_mount_top_grasps_are_free_with_the_base_on_its_table() {
    let r = run("table_mount.toml");
    for g in ["top-x", "top-y"] {
        assert_eq!(by_name(&r, g).collision_free, Some(true), "{g}");
    }
    let side = by_name(&r, "side-y");
    assert_eq!(side.collision_free, Some(false));
    assert_eq!(side.first_collision.as_ref().unwrap().link, "panda_hand");
    assert_ne!(r.best, Some(2));
    assert_eq!(r.allowed_contacts.len(), 1);
    assert!(
        r.grasps
            .iter()
            .filter_map(|g| g.first_collision.as_ref())
            .all(|f| f.link != "panda_link0"),
        "the allowed contact never collides"
    );
}

#[test]
fn can_slot_synthesized_grasps_most_ruled_out_the_free_ones_from_above() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/can_slot.toml");
    let scene = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.grasps.len(), 200, "200 grasps from [grasp_synthesis]");
    assert!(
        scene
            .grasps
            .iter()
            .all(|g| g.width.is_some_and(|w| w > 0.06 && w < 0.1))
    );
    let r = sweep::run(
        &scene,
        &mut ReferenceBackend::new(),
        &SweepOptions::default(),
    )
    .unwrap();
    let free: Vec<usize> = r
        .grasps
        .iter()
        .enumerate()
        .filter(|(_, g)| g.feasible && g.collision_free == Some(true))
        .map(|(i, _)| i)
        .collect();
    assert!(free.len() >= 10, "{} free", free.len());
    assert!(
        free.len() <= 80,
        "most grasps are ruled out: {} free of 200",
        free.len()
    );
    for i in free {
        // the approach (the TCP's z) points down: the hand comes from above the walls
        let z = scene.grasps[i].object_from_grasp.rotation * nalgebra::Vector3::z();
        assert!(z.z < 0.0, "{}: approach {z:?}", scene.grasps[i].name);
    }
    let best = r.best.expect("a best grasp");
    assert_eq!(r.grasps[best].collision_free, Some(true));
}

#[test]
fn learned_carton_demonstrated_on_a_can_generated_on_a_carton_carried_through_the_slot() {
    let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/learned_carton.toml");
    let scene = Scene::load(&p).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(
        scene.grasps.len(),
        40,
        "40 learned grasps from [grasp_synthesis]"
    );
    assert!(scene.grasps.iter().all(|g| g.name.starts_with("carton-l")));
    // every grasp closes across the carton (50 to 70 mm faces, some turned within the
    // friction cone), contact to contact as the check measured
    assert!(
        scene
            .grasps
            .iter()
            .all(|g| g.width.is_some_and(|w| w > 0.045 && w < 0.09)),
        "{:?}",
        scene.grasps.iter().map(|g| g.width).collect::<Vec<_>>()
    );
    let r = sweep::run(
        &scene,
        &mut ReferenceBackend::new(),
        &SweepOptions::default(),
    )
    .unwrap();
    let free = r
        .grasps
        .iter()
        .filter(|g| g.collision_free == Some(true))
        .count();
    assert!(
        (5..40).contains(&free),
        "{free} free of 40: the walls rule some out"
    );
    let best = r.best.expect("a best grasp");
    assert_eq!(r.grasps[best].collision_free, Some(true));
}

/// A shipped scene whose robot comes from example-robot-data, through
/// `AMENT_PREFIX_PATH` as its comment says: (name, free) of every grasp.
fn run_third_party(scene: &str) -> Option<Vec<(String, bool)>> {
    let robots = common::example_robot_data()?;
    let prefix = robots.parent()?.parent()?.parent()?.to_path_buf();
    let path = format!("assets/scenes/{scene}");
    let (rc, out, err) = common::run_cli_env(
        &[
            "sweep",
            &path,
            "--backend",
            "cpu",
            "--json",
            "-",
            "--no-timing",
        ],
        &[("AMENT_PREFIX_PATH", &prefix)],
    );
    assert_eq!(rc, 0, "{scene}: {err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    Some(
        v["grasps"]
            .as_array()
            .unwrap()
            .iter()
            .map(|g| {
                assert_eq!(g["feasible"], true, "{scene}: {g}");
                (
                    g["name"].as_str().unwrap().to_string(),
                    g["collision_free"] == true,
                )
            })
            .collect(),
    )
}

#[test]
fn ur5_under_a_shelf_only_the_level_side_grasp_is_free() {
    let Some(r) = run_third_party("ur5_shelf.toml") else {
        return;
    };
    let free: Vec<&str> = r.iter().filter(|g| g.1).map(|g| g.0.as_str()).collect();
    assert_eq!(free, ["side-x"], "{r:?}");
    assert_eq!(r.len(), 4);
}

#[test]
fn xarm7_through_a_slot_the_top_grasps_are_free_and_the_side_grasps_collide() {
    let Some(r) = run_third_party("xarm7_slot.toml") else {
        return;
    };
    let mut free: Vec<&str> = r.iter().filter(|g| g.1).map(|g| g.0.as_str()).collect();
    free.sort();
    assert_eq!(free, ["top-x", "top-y"], "{r:?}");
    assert_eq!(r.len(), 4);
}

#[test]
fn a_package_urdf_no_route_finds_is_an_error_naming_the_key_and_the_places_tried() {
    let dir = std::env::temp_dir().join(format!("pg-pkg-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = dir.join("s.toml");
    std::fs::write(
        &scene,
        "[robot]\nurdf = \"package://no_such_description/urdf/arm.urdf\"\nbase = \"a\"\ntip = \"b\"\n\n[trajectory]\nposes = [{ xyz = [0, 0, 0] }]\n",
    )
    .unwrap();
    let e = Scene::load(&scene).unwrap_err().to_string();
    assert!(
        e.contains("robot.urdf") && e.contains("no_such_description") && e.contains("tried"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

/// Every shipped example is sampled finely enough for itself: no sweep warns that a
/// collision can fall between samples of a collision-free grasp (a scene may
/// resample, and says so). The two exceptions, `shelf_mesh.toml` and `can_slot.toml`,
/// say in their headers why they warn at any sampling, and must go on warning.
#[test]
fn no_example_warns_that_a_collision_can_fall_between_samples() {
    let dir = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .filter_map(|e| e.ok()?.file_name().into_string().ok())
        .filter(|n| n.ends_with(".toml"))
        .collect();
    names.sort();
    let mut swept = 0;
    for name in &names {
        // the third-party robots' scenes need example-robot-data
        let Ok(scene) = Scene::load(&dir.join(name)) else {
            assert!(
                name == "ur5_shelf.toml" || name == "xarm7_slot.toml",
                "{name} loads"
            );
            continue;
        };
        let r = reference_sweep(&scene);
        swept += 1;
        let coarse: Vec<&String> = r
            .warnings
            .iter()
            .filter(|w| {
                w.contains("can fall between samples") || w.contains("every grasp failed IK")
            })
            .collect();
        if name == "shelf_mesh.toml" || name == "can_slot.toml" {
            assert!(!coarse.is_empty(), "{name} warns, as its header says");
        } else {
            assert!(coarse.is_empty(), "{name}: {coarse:?}");
        }
    }
    assert_eq!(
        swept + 2,
        names.len(),
        "every example but the two third-party ones swept"
    );
}

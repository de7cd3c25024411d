//! `[approach]` and `[retreat]`: straight TCP motions along the TCP's own z, solved by
//! IK and scored with the trajectory; their failures and collisions are named by
//! phase.

use std::path::{Path, PathBuf};

use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::{Phase, Scene};
use postgrasp::sweep::{self, SweepOptions, SweepReport};

const URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/robots/panda/panda.urdf"
);

/// An object at (0.5, 0, 0.3) lifted 0.1 m; a top-down grasp and one from the far
/// side (its TCP z along -x, so its approach comes from x > 0.5); a small roof box
/// 0.4 m above the object, clear of the arm on the trajectory (by 3 cm) but in the way
/// of a hand coming down from 0.25 m above the grasp.
fn scene(dir: &Path, extra: &str, roof: bool) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    let roof = if roof {
        "[[obstacles]]\nname = \"roof\"\nbox = { centre = [0.5, 0.0, 0.7], size = [0.06, 0.06, 0.02] }\n"
    } else {
        ""
    };
    let text = format!(
        r#"
[robot]
urdf = "{URDF}"
base = "panda_link0"
tip = "panda_hand_tcp"

[trajectory]
waypoints = [{{ xyz = [0.5, 0.0, 0.3] }}, {{ xyz = [0.5, 0.0, 0.33] }}]
samples = 10

[[grasps]]
name = "top"
pose = {{ xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }}

[[grasps]]
name = "far-side"
pose = {{ xyz = [0.0, 0.0, 0.0], rpy = [0.0, -1.5707963267948966, 0.0] }}

[ik]
seed = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]

{roof}
{extra}
"#
    );
    let p = dir.join("scene.toml");
    std::fs::write(&p, text).unwrap();
    p
}

fn run(p: &Path) -> (Scene, SweepReport) {
    let s = Scene::load(p).unwrap_or_else(|e| panic!("{e}"));
    let r = sweep::run(&s, &mut ReferenceBackend::new(), &SweepOptions::default()).unwrap();
    (s, r)
}

fn dir(name: &str) -> PathBuf {
    std::env::temp_dir().join(format!("pg-approach-{}-{name}", std::process::id()))
}

#[test]
fn the_approach_is_scored_and_its_collision_named() {
    // without an approach the top grasp passes under the roof; with a 0.25 m approach
    // from above the arm comes down through it
    let (_, plain) = run(&scene(&dir("plain"), "", true));
    assert_eq!(
        plain.grasps[0].collision_free,
        Some(true),
        "{:?}",
        plain.grasps[0]
    );
    let (s, r) = run(&scene(
        &dir("with"),
        "[approach]\ndistance = 0.25\nsamples = 25\n",
        true,
    ));
    assert_eq!(s.steps(s.trajectory.len()), 25 + 10);
    let top = &r.grasps[0];
    assert!(top.feasible, "{:?}", top.infeasible_reason);
    assert_eq!(top.collision_free, Some(false));
    let f = top.first_collision.clone().unwrap();
    assert_eq!(f.phase, "approach");
    assert_eq!(f.obstacle, "roof");
    assert!(f.phase_step < 25);
}

#[test]
fn approach_targets_run_along_the_tcp_z_to_the_grasp() {
    let (s, _) = run(&scene(
        &dir("targets"),
        "[approach]\ndistance = 0.1\nsamples = 4\n[retreat]\ndistance = 0.05\nsamples = 5\n",
        false,
    ));
    let t = s.tcp_targets(&s.trajectory, 0);
    assert_eq!(t.len(), 4 + 10 + 5);
    let grasp = s.trajectory[0] * s.grasps[0].object_from_grasp;
    let z = grasp.rotation * nalgebra::Vector3::z();
    // approach step i sits 0.1 (4 - i) / 4 m behind the grasp along -z
    for (i, p) in t[..4].iter().enumerate() {
        let want = grasp.translation.vector - z * (0.1 * (4 - i) as f64 / 4.0);
        assert!((p.translation.vector - want).norm() < 1e-12, "step {i}");
        assert!(p.rotation.angle_to(&grasp.rotation) < 1e-9);
    }
    assert_eq!(t[4], grasp);
    let last = s.trajectory[9] * s.grasps[0].object_from_grasp;
    let want = last.translation.vector - (last.rotation * nalgebra::Vector3::z()) * 0.05;
    assert!((t[18].translation.vector - want).norm() < 1e-12);
    assert_eq!(s.phase(3, 10), Phase::Approach(3));
    assert_eq!(s.phase(4, 10), Phase::Trajectory(0));
    assert_eq!(s.phase(14, 10), Phase::Retreat(0));
}

#[test]
fn an_unreachable_pre_grasp_is_infeasible_with_an_approach_reason() {
    // the far-side grasp's approach starts 0.9 m out along +x: beyond the arm's reach
    let (_, r) = run(&scene(
        &dir("far"),
        "[approach]\ndistance = 0.9\nsamples = 10\n",
        false,
    ));
    let far = &r.grasps[1];
    assert!(!far.feasible);
    let why = far.infeasible_reason.clone().unwrap_or_default();
    assert!(why.contains("approach: sample 0"), "{why}");
    // the same grasp with no approach is feasible: the failure is the approach's
    let (_, plain) = run(&scene(&dir("far-plain"), "", false));
    assert!(
        plain.grasps[1].feasible,
        "{:?}",
        plain.grasps[1].infeasible_reason
    );
}

#[test]
fn a_retreat_into_the_roof_is_named() {
    // backing out 0.25 m upwards after the last sample hits the roof
    let (_, r) = run(&scene(
        &dir("retreat"),
        "[retreat]\ndistance = 0.25\n",
        true,
    ));
    let top = &r.grasps[0];
    assert!(top.feasible, "{:?}", top.infeasible_reason);
    let f = top.first_collision.clone().expect("the retreat collides");
    assert_eq!(f.phase, "retreat");
}

#[test]
fn bad_approach_values_name_the_key() {
    for (extra, key) in [
        ("[approach]\ndistance = 0.0\n", "approach.distance"),
        ("[approach]\ndistance = nan\n", "approach.distance"),
        ("[retreat]\ndistance = 2.0\n", "retreat.distance"),
        (
            "[retreat]\ndistance = 0.1\nsamples = 0\n",
            "retreat.samples",
        ),
        ("[approach]\ndistanse = 0.1\n", "distanse"),
    ] {
        let p = scene(&dir("bad"), extra, false);
        let e = Scene::load(&p)
            .err()
            .map(|e| e.to_string())
            .unwrap_or_default();
        assert!(e.contains(key), "{extra}: {e}");
    }
}

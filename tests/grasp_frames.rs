//! Grasps where users have them: in the camera or world frame (a Contact-GraspNet-style
//! (N, 4, 4) array and GraspNet (N, 17) rows with their depth), ranked as the same
//! grasps converted by hand into the object frame; the report's poses for a planner;
//! rankings by the generator's score.

mod common;

use std::path::{Path, PathBuf};

use nalgebra::{Rotation3, Translation3, Vector3};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::robot::Pose;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, RankRule, SweepOptions, SweepReport};

fn dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("postgrasp-frames-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The pick-and-place scene (its robot, path, walls) with `grasps` instead of its own,
/// written into `d` as `name`.
fn scene(d: &Path, name: &str, grasps: &str) -> PathBuf {
    scene_from(d, name, grasps, "# The slot:")
}

/// As [`scene`], the example's text from `tail` on (from `[cost]`: no walls).
fn scene_from(d: &Path, name: &str, grasps: &str, tail: &str) -> PathBuf {
    let base =
        std::fs::read_to_string(common::root().join("assets/scenes/pick_place.toml")).unwrap();
    let head = &base[..base.find("# 1: from").unwrap()];
    let tail = &base[base.find(tail).unwrap()..];
    let urdf = common::root().join("assets/robots/panda/panda.urdf");
    let text = grasps.to_string()
        + "\n"
        + &head.replace("../robots/panda/panda.urdf", &urdf.display().to_string())
        + tail;
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn sweep_of(path: &Path) -> SweepReport {
    let s = Scene::load(path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    let mut r = sweep::run(&s, &mut ReferenceBackend::new(), &SweepOptions::default()).unwrap();
    r.timing.clear();
    r
}

/// A float64 C-order `.npy` of `shape`, as numpy writes it (format 1.0).
fn write_npy(path: &Path, shape: &[usize], data: &[f64]) {
    let dims: Vec<String> = shape.iter().map(|d| d.to_string()).collect();
    let tuple = if dims.len() == 1 {
        format!("{},", dims[0])
    } else {
        dims.join(", ")
    };
    let mut header = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': ({tuple}), }}");
    while (10 + header.len() + 1) % 64 != 0 {
        header.push(' ');
    }
    header.push('\n');
    let mut b = b"\x93NUMPY\x01\x00".to_vec();
    b.extend((header.len() as u16).to_le_bytes());
    b.extend(header.as_bytes());
    for v in data {
        b.extend(v.to_le_bytes());
    }
    std::fs::write(path, b).unwrap();
}

fn rows4(p: &Pose) -> [f64; 16] {
    let m = p.to_homogeneous();
    std::array::from_fn(|k| m[(k / 4, k % 4)])
}

/// The six grasps of the example, in the object frame.
fn example_grasps() -> Vec<Pose> {
    let s = Scene::load(&common::root().join("assets/scenes/pick_place.toml")).unwrap();
    s.grasps.iter().map(|g| g.object_from_grasp).collect()
}

fn json_list(poses: &[Pose]) -> String {
    let rows: Vec<serde_json::Value> = poses
        .iter()
        .enumerate()
        .map(|(k, p)| {
            let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
            let t = p.translation.vector;
            serde_json::json!({"name": format!("g-{}", k + 1), "xyz": [t.x, t.y, t.z], "quat": [q.i, q.j, q.k, q.w]})
        })
        .collect();
    serde_json::to_string(&rows).unwrap()
}

fn same_ranking(a: &SweepReport, b: &SweepReport) -> bool {
    a.ranking == b.ranking
        && a.grasps.iter().zip(&b.grasps).all(|(x, y)| {
            x.collision_free == y.collision_free
                && match (x.cost, y.cost) {
                    (Some(p), Some(q)) => (p - q).abs() <= 1e-9 * p.abs().max(1.0),
                    (None, None) => true,
                    _ => false,
                }
        })
}

fn world_from_camera() -> Pose {
    // a camera 1.2 m up and 0.8 m out, looking down at the table
    Pose::from_parts(
        Translation3::new(0.9, -0.4, 1.2),
        Rotation3::from_euler_angles(2.6, 0.1, 2.2),
    )
}

const CAMERA: &str = "world_from_camera = { xyz = [0.9, -0.4, 1.2], rpy = [2.6, 0.1, 2.2] }";

#[test]
fn camera_and_world_grasps_rank_as_the_same_grasps_in_the_object_frame() {
    let d = dir();
    let grasps = example_grasps();
    let traj = Scene::load(&common::root().join("assets/scenes/pick_place.toml"))
        .unwrap()
        .trajectory;
    // converted by hand: into the object frame at sample 0 and at sample 30
    std::fs::write(d.join("object.json"), json_list(&grasps)).unwrap();
    let by_hand = sweep_of(&scene(&d, "object.toml", "grasp_files = [\"object.json\"]"));
    assert!(
        by_hand
            .grasps
            .iter()
            .any(|g| g.collision_free == Some(true))
    );
    assert!(
        by_hand
            .grasps
            .iter()
            .any(|g| g.collision_free == Some(false))
    );
    for at in [0usize, 30] {
        let world_from_object = traj[at];
        let cam: Vec<f64> = grasps
            .iter()
            .flat_map(|g| rows4(&(world_from_camera().inverse() * world_from_object * g)))
            .collect();
        write_npy(&d.join(format!("cam{at}.npy")), &[grasps.len(), 4, 4], &cam);
        let world: Vec<Pose> = grasps.iter().map(|g| world_from_object * g).collect();
        std::fs::write(d.join(format!("world{at}.json")), json_list(&world)).unwrap();
        let sample = if at == 0 {
            String::new()
        } else {
            format!(", at_sample = {at}")
        };
        let c = sweep_of(&scene(
            &d,
            &format!("cam{at}.toml"),
            &format!(
                "grasp_files = [{{ file = \"cam{at}.npy\", coordinates = \"camera\", {CAMERA}{sample} }}]"
            ),
        ));
        assert!(same_ranking(&c, &by_hand), "camera grasps at sample {at}");
        let w = sweep_of(&scene(
            &d,
            &format!("world{at}.toml"),
            &format!(
                "grasp_files = [{{ file = \"world{at}.json\", coordinates = \"world\"{sample} }}]"
            ),
        ));
        assert!(same_ranking(&w, &by_hand), "world grasps at sample {at}");
    }
    // a deliberately wrong conversion is caught: the sample-30 camera grasps taken at
    // sample 0
    let wrong = sweep_of(&scene(
        &d,
        "wrong.toml",
        &format!("grasp_files = [{{ file = \"cam30.npy\", coordinates = \"camera\", {CAMERA} }}]"),
    ));
    assert!(!same_ranking(&wrong, &by_hand));
}

/// GraspNet's frame for the Panda's TCP: its approach is x (the TCP's z), its closing y.
const GRASPNET_FRAME: &str = "frame = { rpy = [0.0, 1.5707963267948966, 0.0] }";

#[test]
fn graspnet_rows_with_depth_rank_as_the_same_grasps_in_the_object_frame() {
    let d = dir();
    let grasps = example_grasps();
    let traj = Scene::load(&common::root().join("assets/scenes/pick_place.toml"))
        .unwrap()
        .trajectory;
    let generator_from_tcp = Pose::from_parts(
        Translation3::identity(),
        Rotation3::from_euler_angles(0.0, std::f64::consts::FRAC_PI_2, 0.0),
    );
    std::fs::write(d.join("gn_object.json"), json_list(&grasps)).unwrap();
    let by_hand = sweep_of(&scene(
        &d,
        "gn_object.toml",
        "grasp_files = [\"gn_object.json\"]",
    ));
    // rows as GraspNet writes them: the grasp point `depth` behind the fingertips
    let rows = |depth_column: bool| -> Vec<f64> {
        grasps
            .iter()
            .enumerate()
            .flat_map(|(k, g)| {
                let depth = 0.01 + 0.005 * k as f64;
                let tips =
                    world_from_camera().inverse() * traj[0] * g * generator_from_tcp.inverse();
                let point = tips * Translation3::new(-depth, 0.0, 0.0);
                let r = point.rotation.matrix();
                let t = point.translation.vector;
                let mut row = vec![
                    0.9 - 0.1 * k as f64,
                    0.05,
                    0.02,
                    if depth_column { depth } else { 0.0 },
                ];
                row.extend((0..9).map(|i| r[(i / 3, i % 3)]));
                row.extend([t.x, t.y, t.z, 3.0]);
                row
            })
            .collect()
    };
    write_npy(&d.join("gn.npy"), &[grasps.len(), 17], &rows(true));
    let gn = format!(
        "grasp_files = [{{ file = \"gn.npy\", format = \"graspnet\", coordinates = \"camera\", {CAMERA}, {GRASPNET_FRAME} }}]"
    );
    let r = sweep_of(&scene(&d, "gn.toml", &gn));
    assert!(same_ranking(&r, &by_hand));
    // the scores are carried into the report
    assert_eq!(r.grasps[1].generator_score, Some(0.8));
    // depth left out: caught
    write_npy(&d.join("gn0.npy"), &[grasps.len(), 17], &rows(false));
    let r0 = sweep_of(&scene(&d, "gn0.toml", &gn.replace("gn.npy", "gn0.npy")));
    assert!(!same_ranking(&r0, &by_hand));
}

#[test]
fn the_report_gives_each_grasp_its_poses_and_joints() {
    let d = dir();
    let mut text = String::from("[approach]\ndistance = 0.1\nsamples = 5\n");
    text.push_str("grasp_files = [\"object.json\"]");
    std::fs::write(d.join("object.json"), json_list(&example_grasps())).unwrap();
    let p = scene(
        &d,
        "poses.toml",
        &text.replace("grasp_files", "\ngrasp_files"),
    );
    // [approach] must come after top-level keys: move the grasp list first
    let body = std::fs::read_to_string(&p).unwrap();
    let (approach, rest) = body.split_at(body.find("grasp_files").unwrap());
    let (files_line, rest) = rest.split_at(rest.find('\n').unwrap());
    std::fs::write(&p, format!("{files_line}\n{rest}\n{approach}")).unwrap();
    let s = Scene::load(&p).unwrap();
    let r = sweep::run(&s, &mut ReferenceBackend::new(), &SweepOptions::default()).unwrap();
    let q7 = |v: &[f64; 7]| {
        Pose::from_parts(
            Translation3::new(v[0], v[1], v[2]),
            nalgebra::UnitQuaternion::from_quaternion(nalgebra::Quaternion::new(
                v[6], v[3], v[4], v[5],
            ))
            .to_rotation_matrix(),
        )
    };
    let mut feasible = 0;
    for (g, row) in s.grasps.iter().zip(&r.grasps) {
        let o = q7(&row.object_from_tcp);
        assert!((o.translation.vector - g.object_from_grasp.translation.vector).norm() < 1e-12);
        assert!((o.rotation.matrix() - g.object_from_grasp.rotation.matrix()).norm() < 1e-12);
        let target = s.trajectory[0] * g.object_from_grasp;
        let w = q7(&row.world_from_tcp);
        match &row.grasp_joints {
            Some(q) => {
                feasible += 1;
                // FK of the joints at the grasp, and within IK's tolerance of the target
                let fk = s.world_from_base * s.chain.tip_pose(q);
                assert!((fk.translation.vector - w.translation.vector).norm() < 1e-9);
                assert!((fk.rotation.matrix() - w.rotation.matrix()).norm() < 1e-9);
                assert!((target.translation.vector - w.translation.vector).norm() < 1e-5);
                assert!((target.rotation.matrix() - w.rotation.matrix()).norm() < 1e-5);
                // the approach starts 0.1 m back along the TCP's z
                let a = q7(row.approach_from.as_ref().unwrap());
                let back = target.rotation * Vector3::new(0.0, 0.0, -0.1);
                assert!((a.translation.vector - (target.translation.vector + back)).norm() < 1e-9);
            }
            None => {
                assert!((target.translation.vector - w.translation.vector).norm() < 1e-12);
            }
        }
    }
    assert!(feasible >= 2, "{feasible} feasible");
}

#[test]
fn rankings_by_the_generators_score() {
    let d = dir();
    // four top grasps in a scene without obstacles: all cost exactly 0; the scores
    // favour the last
    let top = |dx: f64| {
        Pose::from_parts(
            Translation3::new(dx, 0.0, 0.08),
            Rotation3::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
        )
    };
    let list = [top(0.0), top(0.001), top(-0.001), top(0.002)];
    let mut rows: Vec<serde_json::Value> = serde_json::from_str(&json_list(&list)).unwrap();
    for (k, r) in rows.iter_mut().enumerate() {
        r["score"] = serde_json::json!(0.1 * (k + 1) as f64);
    }
    std::fs::write(d.join("scored.json"), serde_json::to_string(&rows).unwrap()).unwrap();
    let mut r = sweep_of(&scene_from(
        &d,
        "scored.toml",
        "grasp_files = [\"scored.json\"]",
        "[cost]",
    ));
    let costs: Vec<f64> = r.grasps.iter().map(|g| g.cost.unwrap()).collect();
    assert!(costs.iter().all(|c| *c == 0.0), "{costs:?}");
    assert_eq!(r.ranking, vec![0, 1, 2, 3]);
    r.rank_by(RankRule::CostThenScore).unwrap();
    assert_eq!(r.ranking, vec![3, 2, 1, 0]);
    assert_eq!(r.best, Some(3));
    r.rank_by(RankRule::Cost).unwrap();
    assert_eq!(r.ranking, vec![0, 1, 2, 3]);
    r.rank_by(RankRule::Weighted { score_weight: 10.0 })
        .unwrap();
    assert_eq!(r.ranking, vec![3, 2, 1, 0]);
    // a weighted rule needs every score
    let mut plain = sweep_of(&scene_from(
        &d,
        "plain.toml",
        &format!("grasp_files = [\"{}\"]", {
            std::fs::write(d.join("plain.json"), json_list(&list)).unwrap();
            "plain.json"
        }),
        "[cost]",
    ));
    let e = plain
        .rank_by(RankRule::Weighted { score_weight: 1.0 })
        .unwrap_err();
    assert!(e.contains("no generator score"), "{e}");
    assert!("weighted:-1".parse::<RankRule>().is_err());
    assert!("score".parse::<RankRule>().is_err());
}

#[test]
fn frame_keys_are_checked() {
    let d = dir();
    std::fs::write(d.join("object.json"), json_list(&example_grasps())).unwrap();
    for (extra, want) in [
        ("coordinates = \"camera\"", "needs the camera's pose"),
        ("coordinates = \"sensor\"", "'sensor'"),
        (
            "coordinates = \"world\", at_sample = 100000",
            "the trajectory has",
        ),
        (
            "world_from_camera = { xyz = [0, 0, 1] }",
            "is for coordinates = \"camera\"",
        ),
        ("at_sample = 3", "is for coordinates"),
    ] {
        let p = scene(
            &d,
            "keys.toml",
            &format!("grasp_files = [{{ file = \"object.json\", {extra} }}]"),
        );
        let e = Scene::load(&p).map(|_| ()).unwrap_err().to_string();
        assert!(
            e.contains(want) && e.contains("grasp_files[0]"),
            "{extra}: {e}"
        );
    }
}

//! The packed batch holds, for every row, the world-frame pose of every frame at every
//! step of the row's joint trajectory: whether the IK handed the poses over while
//! tracking (one branch) or pack computed them (several branches, or a path found by
//! the search). Regression for taking the poses from the IK's converged FK.

use std::path::{Path, PathBuf};

use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// `name` from assets/scenes, with `edit` applied to its text, loaded from a copy
/// beside the original (relative paths keep working).
fn scene(name: &str, edit: impl Fn(String) -> String) -> Scene {
    let src = root().join("assets/scenes").join(name);
    let text = edit(std::fs::read_to_string(&src).unwrap());
    let p = src.with_file_name(format!("pack-test-{}-{name}", std::process::id()));
    std::fs::write(&p, text).unwrap();
    let s = Scene::load(Path::new(&p));
    let _ = std::fs::remove_file(&p);
    s.unwrap()
}

/// The largest difference (m, or unitless for rotations) between the batch's poses and
/// FK of each row's joints from `world_from_base`; and the rows checked.
fn worst_pose_error(scene: &Scene) -> (f64, usize) {
    let prepared = sweep::prepare(scene, &SweepOptions::default()).unwrap();
    let b = &prepared.batch;
    let n = scene.chain.dof();
    let frames = b.frames();
    let mut data = scene.chain.data();
    let mut worst = 0.0f64;
    for r in 0..b.rows {
        let q = prepared.row_joints(r);
        let row = b.row(r);
        for k in 0..b.steps {
            scene.chain.forward_moving_from(
                &scene.world_from_base,
                &q[k * n..(k + 1) * n],
                &mut data,
            );
            let want = std::iter::once(scene.world_from_base).chain(data.moving.iter().copied());
            for (f, w) in want.enumerate().take(frames) {
                let got = &row[k * frames + f];
                let m = w.to_homogeneous();
                for i in 0..3 {
                    for j in 0..4 {
                        worst = worst.max((got.rows[i][j] as f64 - m[(i, j)]).abs());
                    }
                }
            }
        }
    }
    (worst, b.rows)
}

#[test]
fn rows_from_the_trackers_fk_equal_fk_of_their_joints() {
    let s = scene("table_mount.toml", |t| {
        t.replace("branches = 2", "branches = 1")
    });
    assert!(s.branches == 1);
    let (e, rows) = worst_pose_error(&s);
    assert!(rows >= 3, "{rows} rows");
    assert!(e < 2e-6, "{e}");
}

#[test]
fn rows_under_a_moved_base_equal_fk_of_their_joints() {
    let s = scene("pick_place.toml", |t| {
        t.replacen(
            "[robot]\n",
            "[robot]\nbase_pose = { xyz = [0.05, -0.04, 0.02], rpy = [0.0, 0.0, 0.2] }\n",
            1,
        )
        .replace("branches = 4", "branches = 1")
    });
    assert!(s.world_from_base != postgrasp::robot::Pose::identity() && s.branches == 1);
    let (e, rows) = worst_pose_error(&s);
    assert!(rows >= 1, "{rows} rows");
    assert!(e < 2e-6, "{e}");
}

#[test]
fn rows_of_several_branches_equal_fk_of_their_joints() {
    let s = scene("can_slot.toml", |t| t);
    assert!(s.branches > 1);
    let (e, rows) = worst_pose_error(&s);
    assert!(rows >= 1, "{rows} rows");
    assert!(e < 2e-6, "{e}");
}

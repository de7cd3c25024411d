//! The Panda's reach bound (`[ik] reach_bound`): grasps whose motion leaves the arm's
//! reach fail at once, proved, and no verdict or cost changes.

mod common;

/// `assets/scenes/NAME` written into a temporary folder with its paths made absolute
/// and `extra` appended to its `[ik]` section.
fn scene_copy(name: &str, tag: &str, extra: &str) -> String {
    let root = common::root();
    let text = std::fs::read_to_string(root.join("assets/scenes").join(name)).unwrap();
    let assets = root.join("assets").display().to_string();
    let text = text
        .replace("\"../", &format!("\"{assets}/"))
        .replace("[ik]\n", &format!("[ik]\n{extra}\n"));
    let dir = std::env::temp_dir().join(format!("pg-reach-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join(format!("{tag}-{name}"));
    std::fs::write(&path, text).unwrap();
    path.display().to_string()
}

fn sweep(scene: &str) -> serde_json::Value {
    let (rc, out, err) = common::run_cli(&[
        "sweep",
        scene,
        "--backend",
        "cpu",
        "--no-timing",
        "--json",
        "-",
    ]);
    assert_eq!(rc, 0, "{err}");
    serde_json::from_str(&out).unwrap()
}

/// `Err` naming the first grasp whose verdict or cost differs between two reports.
fn same_verdicts(a: &serde_json::Value, b: &serde_json::Value) -> Result<(), String> {
    let (ga, gb) = (
        a["grasps"].as_array().unwrap(),
        b["grasps"].as_array().unwrap(),
    );
    if ga.len() != gb.len() {
        return Err(format!("{} grasps against {}", ga.len(), gb.len()));
    }
    for (x, y) in ga.iter().zip(gb) {
        for key in ["name", "feasible", "cost", "collision_free", "branch"] {
            if x[key] != y[key] {
                return Err(format!(
                    "grasp {}: {key} {} against {}",
                    x["name"], x[key], y[key]
                ));
            }
        }
    }
    if a["best"] != b["best"] {
        return Err(format!("best {} against {}", a["best"], b["best"]));
    }
    Ok(())
}

fn proved(report: &serde_json::Value) -> Vec<String> {
    report["grasps"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|g| g["infeasible_reason"].as_str())
        .filter(|r| r.contains("out of reach within the joint limits (proved"))
        .map(str::to_string)
        .collect()
}

#[test]
fn grasps_out_of_reach_fail_proved_and_no_verdict_changes() {
    // 200 antipodal grasps of a can pushed through a slot, four branches each: some
    // grasps' first poses, and some later samples, are beyond the arm
    let on = sweep(&scene_copy("can_slot.toml", "on", ""));
    let off = sweep(&scene_copy("can_slot.toml", "off", "reach_bound = false"));
    same_verdicts(&on, &off).unwrap();
    let with_bound = proved(&on);
    assert!(
        with_bound.len() >= 30,
        "{} proved: {with_bound:?}",
        with_bound.len()
    );
    assert!(proved(&off).is_empty());
    // at the first pose and later, each naming its sample and the wrist's gap
    assert!(with_bound.iter().any(|r| r.contains("sample 0:")));
    assert!(with_bound.iter().any(|r| !r.contains("sample 0:")));
    assert!(
        with_bound
            .iter()
            .all(|r| r.contains("m beyond the arm's reach"))
    );
    // the comparison tells a changed verdict apart
    let mut flipped = off.clone();
    let g = &mut flipped["grasps"][3];
    g["feasible"] = serde_json::Value::Bool(g["feasible"] != true);
    assert!(same_verdicts(&on, &flipped).is_err());
}

#[test]
fn a_later_sample_out_of_reach_fails_the_trajectory_at_that_sample() {
    use postgrasp::ik::{self, IkData, IkParams, StepFailure};
    let chain = common::panda();
    // a reachable line whose samples 30 onwards turn the tool back at the shoulder
    // 0.7 m out, inside the tip's reach ball: the wrist is beyond the arm
    let q: Vec<f64> = vec![0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];
    let mut targets: Vec<_> = (0..40)
        .map(|k| {
            let mut qk = q.clone();
            qk[0] += 0.005 * k as f64;
            chain.tip_pose(&qk)
        })
        .collect();
    let out = nalgebra::Vector3::new(0.6, 0.2, 0.1).normalize();
    let z = -out;
    let x = z.cross(&nalgebra::Vector3::z()).normalize();
    let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        x,
        z.cross(&x),
        z,
    ]));
    let far = postgrasp::robot::Pose::from_parts(
        nalgebra::Translation3::from(nalgebra::Vector3::new(0.0, 0.0, 0.333) + 0.7 * out),
        r,
    );
    for t in targets.iter_mut().skip(30) {
        *t = far;
    }
    let mut data = IkData::new(&chain);
    let p = IkParams::default();
    let err = ik::solve_trajectory(&chain, &p, &targets, &q, &mut data).unwrap_err();
    assert_eq!(err.step, 30, "{err}");
    assert!(
        matches!(err.reason, StepFailure::OutOfReach { gap } if gap > 0.05),
        "{err}"
    );
    // the same verdict with the bound off, from the tracker and the search
    let off = IkParams {
        reach_bound: false,
        ..IkParams::default()
    };
    let err_off = ik::solve_trajectory(&chain, &off, &targets, &q, &mut data).unwrap_err();
    assert!(
        !matches!(err_off.reason, StepFailure::OutOfReach { .. }),
        "{err_off}"
    );
    assert!(err_off.step >= 29 && err_off.step <= 30, "{err_off}");
    // and grouped in lanes, and with branches: the same failure
    let grouped = ik::solve_trajectories_with(&chain, &p, &[&targets[..]], &q, &mut data, None);
    assert_eq!(grouped[0].0.as_ref().unwrap_err(), &err);
    let branches = ik::solve_branches(&chain, &p, &targets, &q, 4, &mut data);
    assert_eq!(branches.len(), 1);
    assert_eq!(branches[0].trajectory.as_ref().unwrap_err(), &err);
}

#[test]
fn a_planar_arm_carried_out_of_reach_fails_proved_and_no_verdict_changes() {
    // planar_fig3 with the box carried on to x = -0.75 m: every grasp's wrist ends
    // beyond the arm's 0.9 m (its two links), proved by the planar arm's closed form
    let far = |tag: &str, extra: &str| {
        let path = scene_copy("planar_fig3.toml", tag, extra);
        let text = std::fs::read_to_string(&path).unwrap();
        let moved = text.replace(
            "{ xyz = [-0.15, 0.45, 0.0] }",
            "{ xyz = [-0.75, 0.45, 0.0] }",
        );
        assert_ne!(moved, text);
        std::fs::write(&path, moved).unwrap();
        path
    };
    let on = sweep(&far("far-on", ""));
    let off = sweep(&far("far-off", "reach_bound = false"));
    same_verdicts(&on, &off).unwrap();
    let with_bound = proved(&on);
    assert_eq!(with_bound.len(), 9, "{with_bound:?}");
    assert!(with_bound.iter().all(|r| !r.contains("sample 0:")));
    assert!(proved(&off).is_empty());
    assert!(
        on["grasps"]
            .as_array()
            .unwrap()
            .iter()
            .all(|g| g["feasible"] == false)
    );
}

//! "Infeasible" means infeasible (issue 17): where the local tracker fails, the search
//! over the self-motion finds a continuous path whenever one exists.

mod common;

use nalgebra::{Rotation3, Translation3};
use postgrasp::ik::{self, IkData, IkParams};
use postgrasp::robot::Pose;

/// TCP pointing down at `xyz`, turned about its own axis from `a0` by `total` rad.
fn twist(xyz: [f64; 3], a0: f64, total: f64, samples: usize) -> Vec<Pose> {
    (0..samples)
        .map(|k| {
            let a = a0 + total * k as f64 / (samples - 1) as f64;
            Pose::from_parts(
                Translation3::new(xyz[0], xyz[1], xyz[2]),
                Rotation3::from_euler_angles(std::f64::consts::PI, 0.0, 0.0)
                    * Rotation3::from_euler_angles(0.0, 0.0, a),
            )
        })
        .collect()
}

const SEED: [f64; 7] = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];

/// A straight line from `a` to `b` turning through `turn` (rpy rates) from `r0`.
fn line(a: [f64; 3], b: [f64; 3], r0: [f64; 3], turn: [f64; 3], samples: usize) -> Vec<Pose> {
    (0..samples)
        .map(|k| {
            let t = k as f64 / (samples - 1) as f64;
            Pose::from_parts(
                Translation3::new(
                    a[0] + (b[0] - a[0]) * t,
                    a[1] + (b[1] - a[1]) * t,
                    a[2] + (b[2] - a[2]) * t,
                ),
                Rotation3::from_euler_angles(
                    r0[0] + turn[0] * t,
                    r0[1] + turn[1] * t,
                    r0[2] + turn[2] * t,
                ),
            )
        })
        .collect()
}

fn tracker_only() -> IkParams {
    IkParams {
        search: None,
        ..IkParams::default()
    }
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_grasp_whose_first_family_is_wrong_gets_a_path_from_another() {
    // the TCP turns 5 rad about its own axis: joint 7 alone spans 5.79 rad, so the path
    // must start with joint 7 near one limit; the tracker starts mid-range and runs out
    let chain = common::panda();
    let targets = twist([0.5, 0.0, 0.4], -2.5, 5.0, 100);
    let mut data = IkData::new(&chain);
    let lost = ik::solve_trajectory(&chain, &tracker_only(), &targets, &SEED, &mut data);
    let err = lost.expect_err("the tracker alone runs into joint 7's limit");
    assert!(err.to_string().contains("panda_joint7"), "{err}");
    let p = IkParams::default();
    let q = ik::solve_trajectory(&chain, &p, &targets, &SEED, &mut data).expect("a path exists");
    ik::verify_path(&chain, &p, &targets, &q).unwrap();
    // the path does not start where the tracker did: elsewhere on the self-motion
    // (the closed-form search starts 0.43 rad away in joints 1 and 3, joint 7 nearer
    // its lower limit) or in another family
    let first = ik::solve_pose(&chain, &tracker_only(), &targets[0], &SEED).q;
    assert!(
        max_diff(&q[..7], &first) > 0.25,
        "the path starts in another family: {:?} vs {:?}",
        &q[..7],
        first
    );
}

#[test]
fn a_drift_that_must_be_backed_out_of() {
    // the tracker starts in the right family but drifts into a corner at joint 6's
    // limit; the path from (nearly) the same start exists
    let chain = common::panda();
    let targets = line(
        [0.560371270543782, -0.06984642169676472, 0.5444758883262056],
        [0.4256835195411858, 0.09452640815925095, 0.13783045157270793],
        [2.127393922812285, -0.3732269840828806, 0.47769676947442274],
        [-2.1209669680615613, -0.4977124591150255, 1.0407734295677584],
        60,
    );
    let mut data = IkData::new(&chain);
    let off = tracker_only();
    let q0 = ik::solve_pose(&chain, &off, &targets[0], &SEED);
    assert!(q0.converged);
    let err = ik::follow(&chain, &off, &targets, &q0.q, &mut data).expect_err("the tracker drifts");
    assert!(err.step > 10, "it fails late, not at the start: {err}");
    let p = IkParams::default();
    let q = ik::solve_trajectory(&chain, &p, &targets, &SEED, &mut data).expect("a path exists");
    ik::verify_path(&chain, &p, &targets, &q).unwrap();
    // the same family (within the 0.5 rad that tells branches apart), a little further
    // along its self-motion
    let d = max_diff(&q[..7], &q0.q);
    assert!(
        d < 0.5,
        "the same family as the tracker's start: {d} {:?} {:?}",
        &q[..7],
        q0.q
    );
}

#[test]
fn a_joint_pinned_at_its_limit_is_moved_back_inside() {
    let chain = common::panda();
    let targets = line(
        [0.5116367079207725, 0.10984352154364463, 0.3820219740892715],
        [
            0.46446831383512627,
            -0.07744446823988735,
            0.10018182299090486,
        ],
        [2.532520387359802, -0.5115138561522745, 0.0971851051441961],
        [0.8976545420308564, -1.048177870133237, -1.7400689107605811],
        60,
    );
    let mut data = IkData::new(&chain);
    let err = ik::solve_trajectory(&chain, &tracker_only(), &targets, &SEED, &mut data)
        .expect_err("the tracker pins joint 7");
    assert!(
        err.to_string().contains("joint limit of 'panda_joint7'"),
        "{err}"
    );
    let p = IkParams::default();
    let q = ik::solve_trajectory(&chain, &p, &targets, &SEED, &mut data).expect("a path exists");
    ik::verify_path(&chain, &p, &targets, &q).unwrap();
    // at the sample where the tracker stopped, the path's joint 7 is off its limit
    let lim = chain.dofs[6].upper.min(-chain.dofs[6].lower);
    assert!(q[err.step * 7 + 6].abs() < lim - 1e-3);
}

#[test]
fn a_three_radian_reconfiguration_stays_infeasible_with_what_was_searched() {
    // between samples 30 and 31 the target turns 3 rad about the TCP axis: seven joints
    // each moving at most 0.15 rad turn the hand by at most 1.05 rad, so no path exists
    let chain = common::panda();
    let mut targets = twist([0.5, 0.0, 0.4], 0.0, 0.0, 60);
    for t in targets.iter_mut().skip(31) {
        *t = Pose::from_parts(
            t.translation,
            t.rotation * Rotation3::from_euler_angles(0.0, 0.0, 3.0),
        );
    }
    let mut data = IkData::new(&chain);
    let p = IkParams::default();
    let t = std::time::Instant::now();
    let err = ik::solve_trajectory(&chain, &p, &targets, &SEED, &mut data).expect_err("infeasible");
    let text = err.to_string();
    assert_eq!(err.step, 31, "{text}");
    assert!(text.contains("no continuous path among"), "{text}");
    assert!(text.contains("closest: sample 31"), "{text}");
    assert!(text.contains("needs"), "{text}");
    assert!(t.elapsed().as_secs_f64() < 5.0);
}

#[test]
fn reachable_grasps_never_reach_the_search() {
    // a path the tracker follows is returned as the tracker made it
    let chain = common::panda();
    let targets = twist([0.5, 0.0, 0.4], -1.0, 2.0, 50);
    let mut data = IkData::new(&chain);
    let a = ik::solve_trajectory(&chain, &tracker_only(), &targets, &SEED, &mut data).unwrap();
    let b = ik::solve_trajectory(&chain, &IkParams::default(), &targets, &SEED, &mut data).unwrap();
    assert_eq!(a, b);
}

#[test]
fn verify_path_rejects_a_path_with_a_jump() {
    let chain = common::panda();
    let targets = twist([0.5, 0.0, 0.4], -2.5, 5.0, 100);
    let mut data = IkData::new(&chain);
    let p = IkParams::default();
    let mut q = ik::solve_trajectory(&chain, &p, &targets, &SEED, &mut data).unwrap();
    q[50 * 7 + 2] += 0.3; // a deliberately wrong sample
    assert!(ik::verify_path(&chain, &p, &targets, &q).is_err());
}

#[test]
fn jumps_at_coarse_sampling_refine_the_trajectory_instead_of_rejecting_every_grasp() {
    let dir = std::env::temp_dir().join(format!("pg-jump-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let scene = |resample: bool| {
        let text = format!(
            r#"[robot]
urdf = "{}/assets/robots/panda/panda.urdf"
base = "panda_link0"
tip = "panda_hand_tcp"

[body_points]
rule = "paper"
radius = "collision"

[trajectory]
waypoints = [ {{ xyz = [0.5, 0.0, 0.4], rpy = [0.0, 0.0, -1.5] }}, {{ xyz = [0.5, 0.0, 0.4], rpy = [0.0, 0.0, 1.5] }} ]
samples = 8

[[grasps]]
name = "top"
pose = {{ xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }}

[sampling]
resample = {resample}
"#,
            env!("CARGO_MANIFEST_DIR")
        );
        let p = dir.join(format!("jump-{resample}.toml"));
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    // 3 rad of turn in 8 samples: every grasp would jump; the verdict says it depends
    // on the sampling, and the warning says what to do
    let (rc, out, err) =
        common::run_cli(&["sweep", &scene(false), "--backend", "cpu", "--json", "-"]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let reason = v["grasps"][0]["infeasible_reason"].as_str().unwrap();
    assert!(reason.contains("at finer sampling"), "{reason}");
    assert!(reason.contains("no continuous path among"), "{reason}");
    assert!(err.contains("not evidence of infeasibility"), "{err}");
    // with resample: refined and solved again, and the grasp is kept
    let (rc, out, err) =
        common::run_cli(&["sweep", &scene(true), "--backend", "cpu", "--json", "-"]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["grasps"][0]["feasible"], true, "{err}");
    assert!(v["samples"].as_u64().unwrap() > 8);
    assert!(err.contains("resampled 8 ->"), "{err}");
}

#[test]
fn an_arm_without_redundancy_tries_every_branch() {
    // planar3 in planar mode (x, y, yaw: as many task axes as joints): two elbow
    // branches, no self-motion. The wrist sweeps behind the base from 2.0 to 2.8 rad:
    // one branch needs joint 1 past its limit of pi, the other stays inside
    let chain = common::planar3();
    let targets: Vec<Pose> = (0..60)
        .map(|k| {
            let th = 2.0 + 0.8 * k as f64 / 59.0;
            let r = 0.6 + 0.2; // the wrist at 0.6 m, the tool 0.2 m beyond, pointing out
            Pose::from_parts(
                Translation3::new(r * th.cos(), r * th.sin(), 0.0),
                Rotation3::from_euler_angles(0.0, 0.0, th),
            )
        })
        .collect();
    let p = IkParams {
        mode: ik::IkMode::Planar,
        ..IkParams::default()
    };
    let off = IkParams {
        search: None,
        ..p.clone()
    };
    let mut data = IkData::new(&chain);
    let seed_a = [2.7, -1.2, 0.5];
    let seed_b = [1.3, 1.2, -0.5];
    let a = ik::solve_trajectory(&chain, &off, &targets, &seed_a, &mut data);
    let b = ik::solve_trajectory(&chain, &off, &targets, &seed_b, &mut data);
    // exactly one of the two starts leads through
    assert!(a.is_err() != b.is_err(), "{a:?} / {b:?}");
    let lost = if a.is_err() { seed_a } else { seed_b };
    let q = ik::solve_trajectory(&chain, &p, &targets, &lost, &mut data).expect("the other branch");
    ik::verify_path(&chain, &p, &targets, &q).unwrap();
}

#[test]
fn the_closed_form_search_finds_every_path_the_numeric_one_finds() {
    // 400 hard trajectories (lines turning up to 2.5 rad): where the tracker is lost,
    // the Panda's closed-form search and the LM search (closed_form = false, the path
    // every other arm takes) must agree on which have a path; every path verified.
    // The free step once took the free joint from one LM step alone and lost one of
    // these (trajectory 117: joint 3 needed 0.157 rad against 0.15); it now searches
    // the free joint's value with the least joint step.
    let chain = common::panda();
    let off = tracker_only();
    let closed = ik::SearchParams::default();
    let numeric = ik::SearchParams {
        closed_form: false,
        ..ik::SearchParams::default()
    };
    let mut data = IkData::new(&chain);
    let mid = chain.mid_configuration();
    let (mut lost, mut found) = (0, 0);
    for (i, poses) in postgrasp::bench::hard_trajectories(400, 7)
        .iter()
        .enumerate()
    {
        let r = ik::solve(&chain, &off, &poses[0], &mid, &mut data);
        if !r.converged || ik::follow(&chain, &off, poses, &r.q, &mut data).is_ok() {
            continue;
        }
        lost += 1;
        let a = ik::search_path(&chain, &off, &closed, poses, &r.q, &mut data);
        let b = ik::search_path(&chain, &off, &numeric, poses, &r.q, &mut data);
        for path in [&a, &b].into_iter().flatten() {
            ik::verify_path(&chain, &off, poses, path).unwrap();
        }
        assert_eq!(
            a.is_ok(),
            b.is_ok(),
            "trajectory {i}: closed form {:?}, numeric {:?}",
            a.as_ref().err().map(|e| e.to_string()),
            b.as_ref().err().map(|e| e.to_string())
        );
        found += a.is_ok() as usize;
    }
    assert!(lost > 100, "only {lost} trajectories lost by the tracker");
    // about half have a path: neither search finds all nor none
    assert!(found > lost / 4 && found < lost, "{found} of {lost}");
}

#[test]
fn a_sample_no_self_motion_reaches_ends_the_search_with_that_reason() {
    // the line leaves the workspace: sample 40 onwards is 1.3 m out
    let chain = common::panda();
    let mut targets = twist([0.5, 0.0, 0.4], 0.0, 0.2, 60);
    for (k, t) in targets.iter_mut().enumerate().skip(40) {
        t.translation.vector.x = 0.5 + 0.05 * (k - 39) as f64 + 1.0;
    }
    let mut data = IkData::new(&chain);
    let off = tracker_only();
    let q0 = ik::solve_pose(&chain, &off, &targets[0], &SEED);
    let err = ik::search_path(
        &chain,
        &off,
        &ik::SearchParams::default(),
        &targets,
        &q0.q,
        &mut data,
    )
    .expect_err("no path past sample 40");
    assert_eq!(err.deepest, 39, "{err}");
    assert!(err.closest.is_none(), "{err}");
    assert!(err.to_string().contains("out of reach"), "{err}");
}

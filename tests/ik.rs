//! IK: round trips, unreachable poses, limits, continuity, planar, branches (seeded).

mod common;

use common::{panda, planar3};
use nalgebra::{Rotation3, Translation3, Vector3};
use postgrasp::ik::{self, IkData, IkMode, IkParams, StepFailure};
use postgrasp::rng::Rng;
use postgrasp::robot::{Chain, Pose};

fn random_q(chain: &Chain, rng: &mut Rng) -> Vec<f64> {
    chain
        .dofs
        .iter()
        .map(|d| rng.uniform(d.lower, d.upper))
        .collect()
}

fn within_limits(chain: &Chain, q: &[f64]) -> bool {
    q.iter()
        .zip(&chain.dofs)
        .all(|(v, d)| *v >= d.lower && *v <= d.upper)
}

fn pose_err(a: &Pose, b: &Pose) -> (f64, f64) {
    (
        (a.translation.vector - b.translation.vector).norm(),
        // chordal: the angle to first order, without acos's NaN just above 1
        (a.rotation.matrix() - b.rotation.matrix()).norm() / std::f64::consts::SQRT_2,
    )
}

#[test]
fn cold_round_trips_on_random_reachable_poses() {
    let chain = panda();
    let mut rng = Rng::new(11);
    let mid: Vec<f64> = chain
        .dofs
        .iter()
        .map(|d| 0.5 * (d.lower + d.upper))
        .collect();
    let p = IkParams::default();
    let mut data = IkData::new(&chain);
    let mut ok = 0;
    for _ in 0..300 {
        let target = chain.tip_pose(&random_q(&chain, &mut rng));
        let r = ik::solve(&chain, &p, &target, &mid, &mut data);
        assert!(within_limits(&chain, &r.q));
        if r.converged {
            ok += 1;
            let (dp, dr) = pose_err(&chain.tip_pose(&r.q), &target);
            assert!(dp <= 1e-6 && dr <= 2e-6, "{dp} {dr}");
            assert!(r.position_error <= 1e-6 && r.rotation_error <= 1e-6);
        }
    }
    assert!(ok >= 299, "{ok}/300 converged");
}

#[test]
fn unreachable_pose_reports_not_converged() {
    let chain = panda();
    let target = Pose::from_parts(Translation3::new(2.0, 0.0, 0.5), Rotation3::identity());
    let p = IkParams {
        max_restarts: 20,
        ..Default::default()
    };
    let r = ik::solve_pose(&chain, &p, &target, &[0.0, -0.7, 0.0, -2.3, 0.0, 1.5, 0.7]);
    assert!(!r.converged);
    assert!(r.position_error > 0.8, "{}", r.position_error);
    // beyond the tip's reach: one attempt, not the restart budget
    assert_eq!(r.restarts, 0);
    assert!(within_limits(&chain, &r.q));
}

#[test]
fn the_tip_reach_ball_holds_every_tip_and_is_tight() {
    let chain = panda();
    let (centre, radius) = chain.tip_reach();
    let mut rng = Rng::new(3);
    let mut far = 0.0f64;
    for _ in 0..20_000 {
        let tip = chain.tip_pose(&random_q(&chain, &mut rng));
        let d = (tip.translation.vector - centre).norm();
        assert!(
            d <= radius + 1e-12,
            "tip {d} m from the centre, the ball is {radius} m"
        );
        far = far.max(d);
    }
    // not a trivially huge ball: random configurations come within 15 % of it
    assert!(far > 0.85 * radius, "farthest {far} of {radius}");
    // a pose just inside the ball is still solved with restarts as before
    let inside = Pose::from_parts(
        Translation3::new(0.5, 0.0, 0.4),
        Rotation3::from_euler_angles(std::f64::consts::PI, 0.0, 0.0),
    );
    let r = ik::solve_pose(
        &chain,
        &IkParams::default(),
        &inside,
        &[0.0, -0.7, 0.0, -2.3, 0.0, 1.5, 0.7],
    );
    assert!(r.converged);
}

/// A Cartesian straight line of the tip from the pose at `q`, `k` samples.
fn line(chain: &Chain, q: &[f64], delta: Vector3<f64>, k: usize) -> Vec<Pose> {
    let start = chain.tip_pose(q);
    (0..k)
        .map(|s| {
            let t = s as f64 / (k - 1) as f64;
            Pose::from_parts(
                Translation3::from(start.translation.vector + delta * t),
                start.rotation,
            )
        })
        .collect()
}

const READY: [f64; 7] = [0.0, -0.785, 0.0, -2.356, 0.0, 1.571, 0.785];

#[test]
fn trajectories_keep_continuity_and_limits() {
    let chain = panda();
    let p = IkParams::default();
    let mut data = IkData::new(&chain);
    let targets = line(&chain, &READY, Vector3::new(0.15, -0.2, 0.1), 100);
    let q = ik::solve_trajectory(&chain, &p, &targets, &READY, &mut data).expect("solvable");
    assert_eq!(q.len(), 100 * 7);
    for (k, w) in q.chunks(7).collect::<Vec<_>>().windows(2).enumerate() {
        let step = w[0]
            .iter()
            .zip(w[1])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(step <= p.max_joint_step, "sample {k}: step {step}");
        assert!(within_limits(&chain, w[1]));
    }
    for (s, t) in q.chunks(7).zip(&targets) {
        let (dp, dr) = pose_err(&chain.tip_pose(s), t);
        assert!(dp < 1e-6 && dr < 2e-6);
    }
}

#[test]
fn a_tight_continuity_bound_reports_a_jump_at_the_first_sample_that_breaks_it() {
    let chain = panda();
    let p = IkParams {
        max_joint_step: 1e-3,
        max_substeps: 1,
        ..Default::default()
    };
    let mut data = IkData::new(&chain);
    let targets = line(&chain, &READY, Vector3::new(0.3, 0.0, 0.0), 20);
    let e = ik::solve_trajectory(&chain, &p, &targets, &READY, &mut data).unwrap_err();
    assert_eq!(e.step, 1);
    // the tracker's jump, and the search over the self-motion found no path either
    match &e.reason {
        StepFailure::NoPath { tracker, searched } => {
            assert!(matches!(**tracker, StepFailure::Jump { .. }), "{e}");
            assert!(searched.contains("no continuous path"), "{e}");
        }
        other => panic!("{other:?}"),
    }
    assert!(e.to_string().contains("sample 1"));
}

#[test]
fn leaving_the_workspace_names_the_first_failing_sample() {
    let chain = panda();
    let p = IkParams::default();
    let mut data = IkData::new(&chain);
    // 2 m along x from the ready pose: the reach ends (about 0.85 m) well before the end
    let targets = line(&chain, &READY, Vector3::new(2.0, 0.0, 0.0), 101);
    let e = ik::solve_trajectory(&chain, &p, &targets, &READY, &mut data).unwrap_err();
    // whichever comes first at the edge: out of reach, a limit, or the straightening
    // arm needing a jump; never a silent flip
    assert!(e.step > 5 && e.step < 60, "{e}");
}

#[test]
fn planar_and_position_ik_on_planar3() {
    let chain = planar3();
    let mut rng = Rng::new(5);
    let mut data = IkData::new(&chain);
    for mode in [IkMode::Planar, IkMode::Position] {
        let p = IkParams {
            mode,
            ..Default::default()
        };
        for _ in 0..50 {
            let truth = random_q(&chain, &mut rng);
            let target = chain.tip_pose(&truth);
            let r = ik::solve(&chain, &p, &target, &[0.1, 0.1, 0.1], &mut data);
            assert!(r.converged, "{mode:?}");
            let got = chain.tip_pose(&r.q);
            let d = got.translation.vector - target.translation.vector;
            assert!(d.xy().norm() < 1e-6);
            if mode == IkMode::Planar {
                let dyaw = (got.rotation.euler_angles().2 - target.rotation.euler_angles().2).sin();
                assert!(dyaw.abs() < 1e-6);
            }
        }
    }
}

#[test]
fn branches_differ_are_each_continuous_and_deterministic() {
    let chain = panda();
    let p = IkParams::default();
    let mut data = IkData::new(&chain);
    let targets = line(&chain, &READY, Vector3::new(0.0, 0.15, -0.1), 50);
    let b1 = ik::solve_branches(&chain, &p, &targets, &READY, 4, &mut data);
    let b2 = ik::solve_branches(&chain, &p, &targets, &READY, 4, &mut IkData::new(&chain));
    assert_eq!(b1, b2, "deterministic");
    assert!(b1.len() >= 3, "{} branches", b1.len());
    for (i, a) in b1.iter().enumerate() {
        for b in &b1[i + 1..] {
            let d =
                a.q0.iter()
                    .zip(&b.q0)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
            assert!(d > 0.5, "branches {i} differ by {d}");
        }
    }
    let mut solved = 0;
    for b in &b1 {
        if let Ok(q) = &b.trajectory {
            solved += 1;
            for w in q.chunks(7).collect::<Vec<_>>().windows(2) {
                let step = w[0]
                    .iter()
                    .zip(w[1])
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(step <= p.max_joint_step);
            }
        }
    }
    assert!(solved >= 2);
}

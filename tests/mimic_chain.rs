//! Mimic joints on the arm's chain: FK against Pinocchio (`tests/data/mimic_chain_fk.json`,
//! made by `tools/mimic_chain_fk.py`, which folds the mimic joints), IK that keeps every
//! mimic joint on its source, and the errors of couplings that cannot hold.

mod common;

use postgrasp::ik::{self, IkData, IkParams};
use postgrasp::robot::{Chain, Mimic};

const URDF: &str = "tests/data/mimic_chain.urdf";

fn chain() -> Chain {
    Chain::from_urdf_file(&common::root().join(URDF), "base", "tip").unwrap()
}

/// The full joint vector (j1..j8) of Pinocchio's free joints (j1, j2, j4, j5, j6, j8).
fn full(c: &Chain, free: &[f64]) -> Vec<f64> {
    let mut q = vec![0.0; c.dof()];
    let mut it = free.iter();
    for (i, d) in c.dofs.iter().enumerate() {
        if d.mimic.is_none() {
            q[i] = *it.next().unwrap();
        }
    }
    c.couple(&mut q);
    q
}

fn samples() -> Vec<(Vec<f64>, nalgebra::Matrix4<f64>)> {
    let text =
        std::fs::read_to_string(common::root().join("tests/data/mimic_chain_fk.json")).unwrap();
    let r: serde_json::Value = serde_json::from_str(&text).unwrap();
    r["samples"]
        .as_array()
        .unwrap()
        .iter()
        .map(|s| {
            let m = common::mat4(&s["matrix"]);
            (
                common::f64s(&s["q_free"]),
                nalgebra::Matrix4::from_fn(|i, j| m[i][j]),
            )
        })
        .collect()
}

#[test]
fn mimics_resolve_to_free_joints_with_narrowed_limits() {
    let c = chain();
    assert_eq!((c.dof(), c.free_dofs()), (8, 6));
    assert_eq!(
        c.dofs[2].mimic,
        Some(Mimic {
            source: 1,
            multiplier: -0.8,
            offset: 0.3
        })
    );
    // j7 follows j3, which follows j2: 0.5 * (-0.8 j2 + 0.3) - 0.1
    let m = c.dofs[6].mimic.unwrap();
    assert_eq!(m.source, 1);
    assert!((m.multiplier + 0.4).abs() < 1e-15 && (m.offset - 0.05).abs() < 1e-15);
    // j3 in [-1.5, 2.0] keeps j2 in [-2.125, 2.25]: j2's own [-1.8, 1.8] stands; j3's
    // range is the image of j2's
    assert_eq!((c.dofs[1].lower, c.dofs[1].upper), (-1.8, 1.8));
    assert!((c.dofs[2].lower - (-0.8 * 1.8 + 0.3)).abs() < 1e-15);
    assert!((c.dofs[2].upper - (0.8 * 1.8 + 0.3)).abs() < 1e-15);
}

#[test]
fn fk_with_mimic_joints_on_the_chain_equals_pinocchio() {
    let c = chain();
    let mut worst = 0.0f64;
    for (free, want) in samples() {
        let got = postgrasp::robot::pose_to_matrix(&c.tip_pose(&full(&c, &free)));
        for i in 0..4 {
            for j in 0..4 {
                worst = worst.max((got[i][j] - want[(i, j)]).abs());
            }
        }
    }
    eprintln!("worst {worst:e}");
    assert!(worst < 1e-9, "worst {worst:e}");
    // a wrong coupling is caught: the same free values with j3 left at zero
    let (free, want) = &samples()[0];
    let mut q = full(&c, free);
    q[2] = 0.0;
    let got = postgrasp::robot::pose_to_matrix(&c.tip_pose(&q));
    let d = (0..3)
        .map(|i| (got[i][3] - want[(i, 3)]).abs())
        .fold(0.0, f64::max);
    assert!(d > 1e-3, "{d}");
}

#[test]
fn a_joint_vector_that_breaks_a_coupling_is_refused_by_name() {
    let c = chain();
    let mut q = full(&c, &[0.1, 0.2, 0.3, 0.4, 0.5, 0.6]);
    c.check_q(&q).unwrap();
    q[6] += 0.01;
    let e = c.check_q(&q).unwrap_err().to_string();
    assert!(
        e.contains("j7") && e.contains("mimics") && e.contains("j2"),
        "{e}"
    );
}

#[test]
fn ik_reaches_pinocchio_poses_keeping_every_mimic_joint_on_its_source() {
    let c = chain();
    let p = IkParams::default();
    let mut data = IkData::new(&c);
    let seed = full(&c, &[0.0; 6]);
    let mut ok = 0;
    let all = samples();
    for (_, m) in &all {
        let rot = nalgebra::Rotation3::from_matrix(&m.fixed_view::<3, 3>(0, 0).into_owned());
        let target = postgrasp::robot::Pose::from_parts(
            nalgebra::Translation3::new(m[(0, 3)], m[(1, 3)], m[(2, 3)]),
            rot,
        );
        let r = ik::solve(&c, &p, &target, &seed, &mut data);
        if r.converged {
            ok += 1;
            c.check_q(&r.q).unwrap();
            let t = c.tip_pose(&r.q);
            let dp = (t.translation.vector - target.translation.vector).norm();
            assert!(dp < 1e-6, "{dp}");
            for (v, d) in r.q.iter().zip(&c.dofs) {
                assert!(*v >= d.lower && *v <= d.upper, "{} = {v}", d.name);
            }
        }
    }
    eprintln!("{ok}/{} converged", all.len());
    assert!(ok >= all.len() - 1, "{ok}/{} converged", all.len());
}

#[test]
fn a_trajectory_is_tracked_with_the_coupling_kept() {
    let c = chain();
    let targets: Vec<_> = (0..30)
        .map(|k| {
            let s = k as f64 * 0.02;
            c.tip_pose(&full(&c, &[0.2 + s, 0.3 - s, 0.5, 0.1 + s, 0.4, -0.3 + s]))
        })
        .collect();
    let mut data = IkData::new(&c);
    let seed = full(&c, &[0.2, 0.3, 0.5, 0.1, 0.4, -0.3]);
    let q = ik::solve_trajectory(&c, &IkParams::default(), &targets, &seed, &mut data)
        .expect("solvable");
    for (step, t) in q.chunks(c.dof()).zip(&targets) {
        c.check_q(step).unwrap();
        let dp = (c.tip_pose(step).translation.vector - t.translation.vector).norm();
        assert!(dp < 1e-6, "{dp}");
    }
}

fn error_of(replace: &str, with: &str) -> String {
    errors_of(&[(replace, with)])
}

fn errors_of(edits: &[(&str, &str)]) -> String {
    let mut text = std::fs::read_to_string(common::root().join(URDF)).unwrap();
    for (replace, with) in edits {
        assert!(text.contains(replace));
        text = text.replace(replace, with);
    }
    let with = edits.iter().map(|e| e.1).collect::<String>();
    let dir = std::env::temp_dir().join(format!(
        "pg-mimic-chain-{}-{}",
        std::process::id(),
        with.len()
    ));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("arm.urdf");
    std::fs::write(&f, text).unwrap();
    let e = Chain::from_urdf_file(&f, "base", "tip")
        .map(|_| String::from("accepted"))
        .unwrap_or_else(|e| e.to_string());
    let _ = std::fs::remove_dir_all(&dir);
    e
}

#[test]
fn couplings_that_cannot_hold_are_errors_naming_the_joints() {
    // a follower whose limits no value of its source keeps it within
    let e = error_of(
        r#"<mimic joint="j2" multiplier="-0.8" offset="0.3"/>"#,
        r#"<mimic joint="j2" multiplier="1" offset="5"/>"#,
    );
    assert!(
        e.contains("j3") && e.contains("j2") && e.contains("limits"),
        "{e}"
    );
    // mimics going round in a circle on the chain
    let e = error_of(
        r#"<mimic joint="j2" multiplier="-0.8" offset="0.3"/>"#,
        r#"<mimic joint="j7" multiplier="-0.8" offset="0.3"/>"#,
    );
    assert!(e.contains("circle") || e.contains("cycle"), "{e}");
    // a chain joint following a joint that is not on the chain
    let side = r#"<link name="tip"/><link name="side"/><joint name="js" type="revolute"><parent link="l1"/><child link="side"/><axis xyz="1 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    assert_eq!(error_of(r#"<link name="tip"/>"#, side), "accepted");
    let e = errors_of(&[
        (r#"<link name="tip"/>"#, side),
        (
            r#"<mimic joint="j3" multiplier="0.5" offset="-0.1"/>"#,
            r#"<mimic joint="js" multiplier="0.5" offset="-0.1"/>"#,
        ),
    ]);
    assert!(
        e.contains("j7") && e.contains("js") && e.contains("not a moving joint"),
        "{e}"
    );
}

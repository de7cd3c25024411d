//! Forward kinematics against Pinocchio's reference, the Jacobian against finite
//! differences, and planar3 against values worked out by hand.

mod common;

use common::{mat4, panda, planar3, reference};
use nalgebra::{Point3, Vector3};
use postgrasp::rng::Rng;
use postgrasp::robot::{Pose, pose_from_matrix};

fn pose_errors(a: &Pose, b: &Pose) -> (f64, f64) {
    let dp = (a.translation.vector - b.translation.vector).norm();
    // chordal distance: equals the angle to first order, without acos's loss near 0
    let dr = (a.rotation.matrix() - b.rotation.matrix()).norm() / std::f64::consts::SQRT_2;
    (dp, dr)
}

#[test]
fn panda_fk_matches_pinocchio_on_all_frames() {
    let chain = panda();
    let r = reference("panda_fk_reference.json");
    let names: Vec<String> = r["frame_names"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_str().unwrap().to_string())
        .collect();
    assert_eq!(names.len(), 11);
    let mut data = chain.data();
    let samples = r["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 205);
    let (mut worst_p, mut worst_r) = (0.0f64, 0.0f64);
    for s in samples {
        let q = common::f64s(&s["q"]);
        chain.check_q(&q).unwrap();
        chain.forward(&q, &mut data);
        for name in &names {
            let idx = chain
                .link_index(name)
                .unwrap_or_else(|| panic!("frame {name}"));
            let want = pose_from_matrix(&mat4(&s["frames"][name]));
            let (dp, dr) = pose_errors(&data.links[idx], &want);
            worst_p = worst_p.max(dp);
            worst_r = worst_r.max(dr);
            // elementwise too, so the rotation's orthogonality in the reference is not assumed
            let got = postgrasp::robot::pose_to_matrix(&data.links[idx]);
            let m = mat4(&s["frames"][name]);
            for i in 0..4 {
                for j in 0..4 {
                    assert!(
                        (got[i][j] - m[i][j]).abs() < 1e-9,
                        "{name} q={q:?} [{i}][{j}]"
                    );
                }
            }
        }
        let tip = chain.tip_pose(&q);
        let (dp, dr) = pose_errors(&tip, &data.links[chain.tip_index()]);
        assert!(dp < 1e-12 && dr < 1e-12, "tip_pose agrees with forward");
    }
    assert!(worst_p < 1e-9, "worst position error {worst_p}");
    assert!(worst_r < 1e-9, "worst rotation error {worst_r}");
}

#[test]
fn fk_rejects_a_wrong_chain() {
    // the comparison above can fail: shift one joint origin by 1 um and it must
    let text = std::fs::read_to_string(common::root().join("assets/robots/panda/panda.urdf"))
        .unwrap()
        .replace("xyz=\"0 -0.316 0\"", "xyz=\"0 -0.316001 0\"");
    let chain =
        postgrasp::robot::Chain::from_urdf_str(&text, "bent", "panda_link0", "panda_hand_tcp")
            .unwrap();
    let r = reference("panda_fk_reference.json");
    let s = &r["samples"][0];
    let q = common::f64s(&s["q"]);
    let want = pose_from_matrix(&mat4(&s["frames"]["panda_hand_tcp"]));
    let (dp, _) = pose_errors(&chain.tip_pose(&q), &want);
    assert!(dp > 1e-7);
}

/// Angular velocity from two rotations h apart (central difference).
fn fd_jacobian(
    chain: &postgrasp::robot::Chain,
    q: &[f64],
    point: impl Fn(&[f64]) -> (Point3<f64>, Pose),
) -> nalgebra::Matrix6xX<f64> {
    let h = 1e-6;
    let mut j = nalgebra::Matrix6xX::zeros(chain.dof());
    for i in 0..chain.dof() {
        let mut qp = q.to_vec();
        let mut qm = q.to_vec();
        qp[i] += h;
        qm[i] -= h;
        let (pp, fp) = point(&qp);
        let (pm, fm) = point(&qm);
        let v = (pp - pm) / (2.0 * h);
        // the skew part of the small rotation between them: sin(angle) * axis
        let d = (fp.rotation * fm.rotation.inverse()).into_inner();
        let w = Vector3::new(
            d[(2, 1)] - d[(1, 2)],
            d[(0, 2)] - d[(2, 0)],
            d[(1, 0)] - d[(0, 1)],
        ) / (4.0 * h);
        j.column_mut(i).fixed_rows_mut::<3>(0).copy_from(&v);
        j.column_mut(i).fixed_rows_mut::<3>(3).copy_from(&w);
    }
    j
}

#[test]
fn tip_and_point_jacobians_match_central_differences() {
    let chain = panda();
    let mut rng = Rng::new(42);
    let mut data = chain.data();
    for _ in 0..50 {
        let q: Vec<f64> = chain
            .dofs
            .iter()
            .map(|d| rng.uniform(d.lower, d.upper))
            .collect();
        chain.forward_moving(&q, &mut data);
        chain.tip_jacobian(&mut data);
        let fd = fd_jacobian(&chain, &q, |q| {
            let t = chain.tip_pose(q);
            (Point3::from(t.translation.vector), t)
        });
        let err = (&data.jacobian - &fd).abs().max();
        assert!(err < 1e-6, "tip Jacobian differs by {err}");

        // a point fixed on panda_link4, 5 cm off its origin
        let li = chain.link_index("panda_link4").unwrap();
        let off = Point3::new(0.02, 0.05, -0.01);
        let moving = chain.links[li].moving;
        let mut d2 = chain.data();
        chain.forward(&q, &mut d2);
        let p = d2.links[li] * off;
        chain.point_jacobian(&mut d2, moving, &p);
        let fd = fd_jacobian(&chain, &q, |q| {
            let mut d = chain.data();
            chain.forward(q, &mut d);
            (d.links[li] * off, d.links[li])
        });
        let err = (&d2.jacobian - &fd).abs().max();
        assert!(err < 1e-6, "point Jacobian differs by {err}");
        for c in 4..7 {
            assert_eq!(
                d2.jacobian.column(c).abs().max(),
                0.0,
                "joints past link4 do not move it"
            );
        }
    }
}

#[test]
fn planar3_fk_matches_hand_computation() {
    let chain = planar3();
    assert_eq!(chain.dof(), 3);
    let (l1, l2, l3) = (0.5, 0.4, 0.2);
    for q in [
        [0.0, 0.0, 0.0],
        [std::f64::consts::FRAC_PI_2, 0.0, 0.0],
        [0.3, -0.7, 1.1],
        [-0.5, 1.2, 0.0],
    ] {
        let (a1, a2, a3) = (q[0], q[0] + q[1], q[0] + q[1] + q[2]);
        let x = l1 * a1.cos() + l2 * a2.cos() + l3 * a3.cos();
        let y = l1 * a1.sin() + l2 * a2.sin() + l3 * a3.sin();
        let t = chain.tip_pose(&q);
        assert!(
            (t.translation.vector - Vector3::new(x, y, 0.0)).norm() < 1e-12,
            "{q:?}"
        );
        let yaw = t.rotation.euler_angles().2;
        let dyaw = (yaw - a3).sin().abs();
        assert!(dyaw < 1e-12, "{q:?}: yaw {yaw} vs {a3}");
    }
    // elbow at (0, 0.5) for q1 = pi/2
    let mut data = chain.data();
    chain.forward(&[std::f64::consts::FRAC_PI_2, 0.0, 0.0], &mut data);
    let l2i = chain.link_index("link2").unwrap();
    assert!((data.links[l2i].translation.vector - Vector3::new(0.0, 0.5, 0.0)).norm() < 1e-12);
}

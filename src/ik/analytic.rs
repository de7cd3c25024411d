//! Closed-form IK of the Franka Emika Panda with the last joint free: the geometry of
//! He & Liu, "Analytical Inverse Kinematics for Franka Emika Panda - a Geometrical
//! Solver for 7-DOF Manipulators with Unconventional Design" (ICCAR 2021), written
//! here from the paper's construction.
//!
//! Given `q7`, the flange pose fixes the wrist point `p6` (joints 5 and 6); the
//! shoulder `p2` (joints 1 and 2) is fixed on the base. The triangle shoulder, elbow,
//! wrist gives `q4`; the wrist plane gives two `q6`; each gives two `(q1, q2)`; then
//! `q3` and `q5` follow. The elbow may lie on either side of the shoulder-wrist line
//! (the paper's construction takes the bent side; the other reaches the rest of q4's
//! range): up to eight solutions per `q7`, exact to rounding.
//!
//! It is an acceleration, not the only way: [`PandaIk::detect`] accepts a chain only
//! when the closed form reproduces its own FK (random joint vectors through FK and
//! back), so another arm, a different tool frame or a modified model falls back to
//! the numeric solver. The tool may sit anywhere on the joint-7 axis, turned about it.

use nalgebra::{Matrix3, Vector3};

use super::IkParams;
use super::closed_form::{ClosedForm, Solutions};
use crate::math::trig;
use crate::rng::Rng;
use crate::robot::{Chain, DofKind, Pose};

// The Panda's kinematic constants (m), from the maker's URDF (panda_arm.xacro).
const D1: f64 = 0.333;
const D3: f64 = 0.316;
const D5: f64 = 0.384;
const A4: f64 = 0.0825;
const A7: f64 = 0.088;

/// The closed-form solver for one chain whose kinematics are the Panda's.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PandaIk {
    /// The tool's offset along the joint-7 axis from the joint-7 frame (m).
    tool_z: f64,
    /// The tool's turn about the joint-7 axis (rad).
    tool_turn: f64,
    lower: [f64; 7],
    upper: [f64; 7],
    angles: Angles,
    /// The least and greatest shoulder-wrist distance (m) over q4's range.
    elbow: (f64, f64),
    /// (sin, cos) of the tool's turn with q7 in the middle of its range.
    mid_turn: (f64, f64),
}

/// The arm's fixed triangle sides (m) and angles (rad).
#[derive(Debug, Clone, Copy, PartialEq)]
struct Angles {
    /// Shoulder to elbow, elbow to wrist.
    l24: f64,
    l46: f64,
    theta_h46: f64,
    theta342: f64,
    theta46h: f64,
}

impl Angles {
    fn new() -> Self {
        Self {
            l24: A4.hypot(D3),
            l46: A4.hypot(D5),
            theta_h46: (D5 / A4).atan(),
            theta342: (D3 / A4).atan(),
            theta46h: (A4 / D5).atan(),
        }
    }

    /// The least and greatest shoulder-wrist distance (m) for q4 in `[lo, hi]` (rad):
    /// `|p6 - p2|^2 = l24^2 + l46^2 - 2 l24 l46 cos(q4 - theta_h46 - theta342)`.
    fn shoulder_wrist(&self, lo: f64, hi: f64) -> (f64, f64) {
        let c = self.theta_h46 + self.theta342;
        let (e_lo, e_hi) = cos_range(lo - c, hi - c);
        let arm = self.l24 * self.l24 + self.l46 * self.l46;
        let cross = 2.0 * self.l24 * self.l46;
        (
            (arm - cross * e_hi).max(0.0).sqrt(),
            (arm - cross * e_lo).max(0.0).sqrt(),
        )
    }
}

// Up to eight solutions (joint vectors, chain order) for one pose and one `q7`: two
// elbow sides, two wrists, two shoulders.

impl PandaIk {
    /// The solver for `chain` when the closed form reproduces the chain's FK: seven
    /// revolute joints, the tip on joint 7's axis, and 32 random joint vectors inside
    /// the limits recovered from their FK to 1e-9 rad. `None` otherwise.
    pub fn detect(chain: &Chain) -> Option<PandaIk> {
        if chain.dof() != 7
            || chain.free_dofs() != 7
            || chain.dofs.iter().any(|d| d.kind != DofKind::Revolute)
        {
            return None;
        }
        let tip = &chain.links[chain.tip_index()];
        if tip.moving != Some(6) {
            return None;
        }
        let t = tip.moving_from_link;
        let r = t.rotation.matrix();
        let v = t.translation.vector;
        if (r[(2, 2)] - 1.0).abs() > 1e-12 || v.x.abs() > 1e-12 || v.y.abs() > 1e-12 {
            return None;
        }
        let mut lower = [0.0; 7];
        let mut upper = [0.0; 7];
        for (i, d) in chain.dofs.iter().enumerate() {
            let (lo, hi) = d.range();
            lower[i] = lo;
            upper[i] = hi;
        }
        let angles = Angles::new();
        let tool_turn = r[(1, 0)].atan2(r[(0, 0)]);
        let ik = PandaIk {
            tool_z: v.z,
            tool_turn,
            lower,
            upper,
            angles,
            elbow: angles.shoulder_wrist(lower[3], upper[3]),
            mid_turn: (0.5 * (lower[6] + upper[6]) + tool_turn).sin_cos(),
        };
        let mut rng = Rng::new(0x9A7D_A11C);
        for _ in 0..32 {
            let q: [f64; 7] = std::array::from_fn(|i| {
                // away from the limits, where the wrap-around of q1 and q6 is unambiguous
                rng.uniform(lower[i] + 0.05, upper[i] - 0.05)
            });
            let pose = chain.tip_pose(&q);
            let found = ik
                .solve(&pose, q[6], q[0])
                .iter()
                .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-9));
            if !found {
                return None;
            }
        }
        Some(ik)
    }

    /// Every solution inside the joint limits for `base_from_tip` with joint 7 at
    /// `q7` (rad). `q1_singular` is taken for q1 where the shoulder is singular (the
    /// wrist straight above it), where q1 is free.
    pub fn solve(&self, base_from_tip: &Pose, q7: f64, q1_singular: f64) -> Solutions {
        let mut out = Solutions::none(7);
        if !(q7 >= self.lower[6] && q7 <= self.upper[6]) {
            return out;
        }
        let r_ee: Matrix3<f64> = *base_from_tip.rotation.matrix();
        let p_ee = base_from_tip.translation.vector;
        let z_ee: Vector3<f64> = r_ee.column(2).into_owned();
        // joint 7's origin, and joint 6's x axis: known once q7 is
        let p7 = p_ee - self.tool_z * z_ee;
        let a = q7 + self.tool_turn;
        let (sa, ca) = trig::sin_cos(a);
        let x6 = (r_ee * Vector3::new(ca, -sa, 0.0)).normalize();
        let p6 = p7 - A7 * x6;
        // the shoulder-elbow-wrist triangle: q4
        let p2 = Vector3::new(0.0, 0.0, D1);
        let v26 = p6 - p2;
        let l26 = v26.norm();
        let Angles {
            l24,
            l46,
            theta_h46,
            theta342,
            theta46h,
        } = self.angles;
        if l24 + l46 < l26 || l24 + l26 < l46 || l26 + l46 < l24 {
            return out;
        }
        let cos_at = |adj1: f64, adj2: f64, opp: f64| {
            ((adj1 * adj1 + adj2 * adj2 - opp * opp) / (2.0 * adj1 * adj2)).clamp(-1.0, 1.0)
        };
        let theta246 = cos_at(l24, l46, l26).acos();
        let theta462 = cos_at(l26, l46, l24).acos();
        let pi = std::f64::consts::PI;
        let tau = 2.0 * pi;
        // the wrist's frame: x6 known, z6 normal to the flange axis and x6
        let z6 = z_ee.cross(&x6);
        let y6 = z6.cross(&x6);
        let r6 = Matrix3::from_columns(&[x6, y6.normalize(), z6.normalize()]);
        let v6_62 = r6.transpose() * (-v26);
        let phi6 = v6_62.y.atan2(v6_62.x);
        let rho = (v6_62.x * v6_62.x + v6_62.y * v6_62.y).sqrt();
        // the elbow on either side of the shoulder-wrist line: the triangle's angles
        // signed (He & Liu's construction covers the bent side, q4 < -0.47 on the Panda;
        // the other side reaches the rest of q4's range)
        for side in [1.0, -1.0] {
            let (t246, t462) = (side * theta246, side * theta462);
            let q4 = t246 + theta_h46 + theta342 - if side > 0.0 { tau } else { 0.0 };
            if !(q4 >= self.lower[3] && q4 <= self.upper[3]) || (side < 0.0 && theta246 == 0.0) {
                continue;
            }
            let theta26h = theta46h + t462;
            let d26 = -l26 * theta26h.cos();
            if rho < 1e-12 || (d26 / rho).abs() > 1.0 {
                continue;
            }
            let big_theta6 = (d26 / rho).asin();
            let theta_p26 = 1.5 * pi - t462 - t246 - theta342;
            let theta_p = pi - theta_p26 - theta26h;
            let lp6 = l26 * theta_p26.sin() / theta_p.sin();
            self.wrist_and_shoulder(
                [big_theta6, phi6, lp6, q4, q7, q1_singular],
                &r6,
                &p6,
                &p2,
                &v26,
                &mut out,
            );
        }
        out
    }

    /// How far (m) the wrist misses the arm's reach for `base_from_tip`, where it does
    /// by more than `slack_position` (m) and `slack_rotation` (rad) allow: `Some`
    /// proves that no joint vector inside the limits reaches the pose, nor any pose
    /// within the slack of it (exact geometry, no sampling). The wrist point (joints 5
    /// and 6) lies on a circle of radius [`A7`] about joint 7's axis as q7 turns, and
    /// its distance from the shoulder (joints 1 and 2) depends on q4 alone; the gap is
    /// how far apart the two ranges of that distance are. `None` proves nothing.
    pub fn reach_gap(
        &self,
        base_from_tip: &Pose,
        slack_position: f64,
        slack_rotation: f64,
    ) -> Option<f64> {
        let r_ee: Matrix3<f64> = *base_from_tip.rotation.matrix();
        let p_ee = base_from_tip.translation.vector;
        let p7 = p_ee - self.tool_z * r_ee.column(2);
        let w = p7 - Vector3::new(0.0, 0.0, D1);
        // a pose within the slack moves the wrist point by at most this (m), plus
        // rounding
        let slack = slack_position + (self.tool_z.abs() + A7) * slack_rotation + 1e-9;
        let (elbow_near, elbow_far) = self.elbow;
        // |p6 - p2|^2 = |w|^2 + A7^2 - 2 A7 (u cos a - v sin a), a = q7 + tool turn
        let (u, v) = (w.dot(&r_ee.column(0)), w.dot(&r_ee.column(1)));
        let base = w.norm_squared() + A7 * A7;
        // most poses: the wrist with q7 in the middle of its range is within reach
        let (s_mid, c_mid) = self.mid_turn;
        let mid = base - 2.0 * A7 * (u * c_mid - v * s_mid);
        let near = (elbow_near - slack).max(0.0);
        if mid >= near * near && mid <= (elbow_far + slack) * (elbow_far + slack) {
            return None;
        }
        // the whole arc of q7: u cos a - v sin a = rho cos(a + phi)
        let (rho, phi) = (u.hypot(v), v.atan2(u));
        let a = self.lower[6] + self.tool_turn + phi;
        let b = self.upper[6] + self.tool_turn + phi;
        let (c_lo, c_hi) = cos_range(a, b);
        let wrist_near = (base - 2.0 * A7 * rho * c_hi).max(0.0).sqrt();
        let wrist_far = (base - 2.0 * A7 * rho * c_lo).max(0.0).sqrt();
        let gap = (wrist_near - elbow_far).max(elbow_near - wrist_far) - slack;
        (gap > 0.0).then_some(gap)
    }

    /// For one elbow side: both q6, and for each both (q1, q2), then q3 and q5.
    /// `k` = [Theta6, Phi6, LP6, q4, q7, q1 at the singularity].
    fn wrist_and_shoulder(
        &self,
        k: [f64; 6],
        r6: &Matrix3<f64>,
        p6: &Vector3<f64>,
        p2: &Vector3<f64>,
        v26: &Vector3<f64>,
        out: &mut Solutions,
    ) {
        let [big_theta6, phi6, lp6, q4, q7, q1_singular] = k;
        let pi = std::f64::consts::PI;
        let tau = 2.0 * pi;
        for q6 in [pi - big_theta6 - phi6, big_theta6 - phi6] {
            let mut q6 = q6;
            if q6 <= self.lower[5] {
                q6 += tau;
            } else if q6 >= self.upper[5] {
                q6 -= tau;
            }
            if !(q6 >= self.lower[5] && q6 <= self.upper[5]) {
                continue;
            }
            // joint 5's axis, and the point P where the elbow's plane meets it: q1, q2
            let (s6, c6) = trig::sin_cos(q6);
            let z5 = r6 * Vector3::new(s6, c6, 0.0);
            let v2p = p6 - lp6 * z5 - p2;
            let l2p = v2p.norm();
            // (q1, q2) with their sines and cosines: the upper arm along v2p
            let hxy = v2p.x.hypot(v2p.y);
            let pairs: [[f64; 6]; 2];
            let count;
            if hxy < 1e-9 * l2p {
                let (s1, c1) = trig::sin_cos(q1_singular);
                pairs = [[q1_singular, 0.0, s1, c1, 0.0, 1.0]; 2];
                count = 1;
            } else {
                let q1 = v2p.y.atan2(v2p.x);
                let (c2, s2) = (v2p.z / l2p, hxy / l2p);
                let q2 = c2.clamp(-1.0, 1.0).acos();
                let (s1, c1) = (v2p.y / hxy, v2p.x / hxy);
                let q1b = if q1 < 0.0 { q1 + pi } else { q1 - pi };
                pairs = [[q1, q2, s1, c1, s2, c2], [q1b, -q2, -s1, -c1, -s2, c2]];
                count = 2;
            }
            for &[q1, q2, s1, c1, s2, c2] in &pairs[..count] {
                if !(q1 >= self.lower[0]
                    && q1 <= self.upper[0]
                    && q2 >= self.lower[1]
                    && q2 <= self.upper[1])
                {
                    continue;
                }
                // q3: the elbow's plane about the upper arm
                let z3 = v2p / l2p;
                let y3 = (-v26.cross(&v2p)).normalize();
                let x3 = y3.cross(&z3);
                let r1 = Matrix3::new(c1, -s1, 0.0, s1, c1, 0.0, 0.0, 0.0, 1.0);
                let r12 = Matrix3::new(c2, -s2, 0.0, 0.0, 0.0, 1.0, -s2, -c2, 0.0);
                let r2 = r1 * r12;
                let x2_3 = r2.transpose() * x3;
                let q3 = x2_3.z.atan2(x2_3.x);
                if !(q3 >= self.lower[2] && q3 <= self.upper[2]) {
                    continue;
                }
                // q5: the forearm about joint 5
                let vh4 = p2 + D3 * z3 + A4 * x3 - p6 + D5 * z5;
                let r56 = Matrix3::new(c6, -s6, 0.0, 0.0, 0.0, -1.0, s6, c6, 0.0);
                let r5 = r6 * r56.transpose();
                let v5_h4 = r5.transpose() * vh4;
                let q5 = -v5_h4.y.atan2(v5_h4.x);
                if !(q5 >= self.lower[4] && q5 <= self.upper[4]) {
                    continue;
                }
                let q = [q1, q2, q3, q4, q5, q6, q7];
                if q.iter().all(|v| v.is_finite()) {
                    out.push(&q);
                }
            }
        }
    }
}

/// The least and greatest of cos(x) for x in [a, b] (rad, a <= b).
fn cos_range(a: f64, b: f64) -> (f64, f64) {
    let tau = std::f64::consts::TAU;
    let (ca, cb) = (a.cos(), b.cos());
    // a multiple of 2 pi (cos = 1), or an odd multiple of pi (cos = -1), inside
    let has = |offset: f64| ((a - offset) / tau).ceil() * tau + offset <= b;
    let hi = if has(0.0) { 1.0 } else { ca.max(cb) };
    let lo = if has(std::f64::consts::PI) {
        -1.0
    } else {
        ca.min(cb)
    };
    (lo, hi)
}

impl ClosedForm for PandaIk {
    fn arm(&self) -> &'static str {
        "the Panda"
    }

    /// The full pose, every axis weighted.
    fn applies(&self, p: &IkParams) -> bool {
        p.mode.weights().iter().all(|w| *w > 0.0)
    }

    fn reach_gap(
        &self,
        base_from_tip: &Pose,
        slack_position: f64,
        slack_rotation: f64,
    ) -> Option<f64> {
        PandaIk::reach_gap(self, base_from_tip, slack_position, slack_rotation)
    }

    /// Joint 7.
    fn free_joint(&self) -> Option<usize> {
        Some(6)
    }

    fn solve_free(&self, base_from_tip: &Pose, value: f64, hint: f64) -> Solutions {
        self.solve(base_from_tip, value, hint)
    }
}

#[cfg(test)]
pub(crate) mod tests {
    use super::*;

    /// The shipped Panda, base to TCP (for the IK's unit tests).
    pub(crate) fn panda() -> Chain {
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
        Chain::from_urdf_file(&urdf, "panda_link0", "panda_hand_tcp").unwrap()
    }

    #[test]
    fn the_shipped_panda_is_recognised_and_every_solution_reaches_the_pose() {
        let chain = panda();
        let ik = PandaIk::detect(&chain).expect("the Panda's closed form");
        let mut rng = Rng::new(7);
        let mut total = 0;
        for _ in 0..2000 {
            let q: Vec<f64> = chain
                .dofs
                .iter()
                .map(|d| rng.uniform(d.lower, d.upper))
                .collect();
            let pose = chain.tip_pose(&q);
            let sols = ik.solve(&pose, q[6], q[0]);
            let n = sols.len();
            total += n;
            assert!(
                sols.iter()
                    .any(|s| s.iter().zip(&q).all(|(a, b)| (a - b).abs() < 1e-8)),
                "q = {q:?} is not among its pose's {n} solutions"
            );
            for s in sols.iter() {
                let p = chain.tip_pose(s);
                assert!((p.translation.vector - pose.translation.vector).norm() < 1e-10);
                assert!((p.rotation.matrix() - pose.rotation.matrix()).norm() < 1e-10);
            }
        }
        assert!(total >= 2000, "{total} solutions for 2000 poses");
    }

    /// A random rotation of `angle` (rad) and a random displacement of `length` (m).
    fn nudge(pose: &Pose, rng: &mut Rng, length: f64, angle: f64) -> Pose {
        let mut dir = || {
            let v = Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            );
            v / v.norm().max(1e-12)
        };
        let (d, axis) = (dir() * length, dir() * angle);
        Pose::from_parts(
            nalgebra::Translation3::from(pose.translation.vector + d),
            nalgebra::Rotation3::new(axis) * pose.rotation,
        )
    }

    #[test]
    fn the_reach_bound_never_excludes_a_reachable_pose() {
        let chain = panda();
        let ik = PandaIk::detect(&chain).unwrap();
        let mut rng = Rng::new(11);
        for i in 0..20_000 {
            // inside the limits, and often on them (where the bound's ranges end)
            let q: Vec<f64> = chain
                .dofs
                .iter()
                .map(|d| {
                    let (lo, hi) = d.range();
                    match rng.next_u64() % 5 {
                        0 => lo,
                        1 => hi,
                        _ => rng.uniform(lo, hi),
                    }
                })
                .collect();
            let pose = chain.tip_pose(&q);
            assert!(
                ik.reach_gap(&pose, 0.0, 0.0).is_none(),
                "case {i}: q = {q:?}"
            );
            // a target within the tolerances of a reachable pose is reachable too
            let (tp, tr) = (10f64.powi(-(1 + i % 6)), 10f64.powi(-(1 + (i / 6) % 6)));
            let near = nudge(&pose, &mut rng, tp, tr);
            assert!(
                ik.reach_gap(&near, tp, tr).is_none(),
                "case {i}: q = {q:?}, {tp}, {tr}"
            );
        }
    }

    #[test]
    fn the_reach_bound_excludes_a_wrist_beyond_the_arm() {
        let chain = panda();
        let ik = PandaIk::detect(&chain).unwrap();
        // the tip 0.7 m out from the shoulder, inside the tip's reach ball, the tool
        // pointing back at the shoulder: the wrist would be 0.91 m out, the arm
        // reaches 0.79 m
        let shoulder = Vector3::new(0.0, 0.0, D1);
        let out = Vector3::new(0.6, 0.2, 0.1).normalize();
        let z = -out;
        let x = z.cross(&Vector3::z()).normalize();
        let r =
            nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, z.cross(&x), z]));
        let pose = Pose::from_parts(nalgebra::Translation3::from(shoulder + 0.7 * out), r);
        assert!(ik.reach_gap(&pose, 1e-6, 1e-6).is_some());
        // and a wrist too close to the shoulder: the tool pointing away from it
        let r_away = nalgebra::Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[
            -x,
            (-z).cross(&-x),
            -z,
        ]));
        let near = Pose::from_parts(
            nalgebra::Translation3::from(shoulder + (ik.tool_z + 0.02) * out),
            r_away,
        );
        assert!(ik.reach_gap(&near, 1e-6, 1e-6).is_some());
        // the same wrist well inside the arm's shell is not excluded
        let inside = Pose::from_parts(
            nalgebra::Translation3::from(shoulder + (ik.tool_z + 0.5) * out),
            r_away,
        );
        assert!(ik.reach_gap(&inside, 1e-6, 1e-6).is_none());
    }

    #[test]
    fn cos_range_holds_the_extremes_of_cos_on_the_interval() {
        let mut rng = Rng::new(3);
        for _ in 0..2000 {
            let a = rng.uniform(-10.0, 10.0);
            let b = a + rng.uniform(0.0, 8.0);
            let (lo, hi) = cos_range(a, b);
            let (mut slo, mut shi) = (f64::INFINITY, f64::NEG_INFINITY);
            for k in 0..=4000 {
                let c = (a + (b - a) * k as f64 / 4000.0).cos();
                slo = slo.min(c);
                shi = shi.max(c);
            }
            assert!(lo <= slo + 1e-12 && hi >= shi - 1e-12, "[{a}, {b}]");
            assert!(slo - lo < 1e-5 && hi - shi < 1e-5, "[{a}, {b}]: loose");
        }
    }

    #[test]
    fn another_tool_or_arm_is_not_taken_for_a_panda() {
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
        // a tip off the joint-7 axis (a finger): rejected by its frame
        if let Ok(c) = Chain::from_urdf_file(&urdf, "panda_link0", "panda_leftfinger") {
            assert_eq!(PandaIk::detect(&c), None);
        }
        // a shorter chain
        let c = Chain::from_urdf_file(&urdf, "panda_link0", "panda_link6").unwrap();
        assert_eq!(PandaIk::detect(&c), None);
    }
}

//! Planar arms of three revolute joints in the planar task (x, y and yaw): every joint
//! axis parallel to the base z axis. The yaw fixes where the last joint must be, and
//! the first two links reach it with the elbow on either side, so a pose has at most
//! two solutions a turn of the joints. The branch search (`solve_branches`) uses that
//! count to stop once it holds every solution a pose can have.

use nalgebra::{Matrix3, Vector2, Vector3};

use super::IkParams;
use super::closed_form::ClosedForm;
use crate::rng::Rng;
use crate::robot::{Chain, DofKind, Pose};

/// Widest a converged solution may stray from an exact one, first order, for a bound
/// to be given (rad). Two solutions count as distinct 0.5 rad apart, so one exact
/// solution can stand for at most one of them.
const SPREAD: f64 = 0.01;
/// How far outside the limits (rad) an exact solution still counts: a converged
/// solution within [`SPREAD`] of it may lie inside.
const LIMIT_MARGIN: f64 = 2.0 * SPREAD;

/// A planar 3-joint arm's kinematics in the base xy plane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PlanarIk {
    /// Joint 1's axis in the base xy plane (m).
    origin: Vector2<f64>,
    /// At q = 0: joint 1 to joint 2, joint 2 to joint 3, joint 3 to the tip (m).
    links: [Vector2<f64>; 3],
    /// The tip's yaw at q = 0 (rad).
    yaw0: f64,
    /// +1 or -1: each joint axis along or against the base z axis.
    signs: [f64; 3],
    lower: [f64; 3],
    upper: [f64; 3],
}

/// The rotation by `a` (rad) of `v` in the xy plane.
fn turn(a: f64, v: Vector2<f64>) -> Vector2<f64> {
    let (s, c) = a.sin_cos();
    Vector2::new(c * v.x - s * v.y, s * v.x + c * v.y)
}

fn angle(v: Vector2<f64>) -> f64 {
    v.y.atan2(v.x)
}

/// The yaw of a rotation about the base z axis, `None` for one that tilts z.
fn yaw_of(pose: &Pose) -> Option<f64> {
    let r = pose.rotation.matrix();
    ((r[(2, 2)] - 1.0).abs() <= 1e-9).then(|| r[(1, 0)].atan2(r[(0, 0)]))
}

impl PlanarIk {
    /// The model of `chain` when it is such an arm: three revolute joints with finite
    /// limits, axes along the base z axis, the tip turned about z only, and 32 random
    /// joint vectors inside the limits whose FK the model reproduces to 1e-9 (m, rad).
    /// `None` otherwise.
    pub fn detect(chain: &Chain) -> Option<PlanarIk> {
        if chain.dof() != 3
            || chain.free_dofs() != 3
            || chain.dofs.iter().any(|d| {
                d.kind != DofKind::Revolute || !(d.lower.is_finite() && d.upper.is_finite())
            })
        {
            return None;
        }
        let mut data = chain.data();
        chain.forward_moving(&[0.0; 3], &mut data);
        let mut signs = [0.0; 3];
        let mut axes = [Vector2::zeros(); 3];
        for (i, m) in data.moving.iter().enumerate() {
            let z = m.rotation * Vector3::z();
            if z.x.abs() > 1e-12 || z.y.abs() > 1e-12 {
                return None;
            }
            signs[i] = z.z.signum();
            axes[i] = m.translation.vector.xy();
        }
        let tip = chain.tip_pose(&[0.0; 3]);
        let yaw0 = yaw_of(&tip)?;
        let ik = PlanarIk {
            origin: axes[0],
            links: [
                axes[1] - axes[0],
                axes[2] - axes[1],
                tip.translation.vector.xy() - axes[2],
            ],
            yaw0,
            signs,
            lower: std::array::from_fn(|i| chain.dofs[i].lower),
            upper: std::array::from_fn(|i| chain.dofs[i].upper),
        };
        let mut rng = Rng::new(0x0091_A4A3);
        for _ in 0..32 {
            let q: [f64; 3] = std::array::from_fn(|i| rng.uniform(ik.lower[i], ik.upper[i]));
            let pose = chain.tip_pose(&q);
            let (xy, yaw) = ik.tip(&q);
            let r = pose.rotation.matrix();
            let (s, c) = yaw.sin_cos();
            let want = Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0);
            if (pose.translation.vector.xy() - xy).amax() > 1e-9 || (r - want).amax() > 1e-9 {
                return None;
            }
        }
        Some(ik)
    }

    /// The model's tip position (base xy, m) and yaw (rad) at `q`.
    fn tip(&self, q: &[f64; 3]) -> (Vector2<f64>, f64) {
        let t: [f64; 3] = std::array::from_fn(|i| self.signs[i] * q[i]);
        let [a1, a2, a3] = self.links;
        let xy = self.origin + turn(t[0], a1 + turn(t[1], a2 + turn(t[2], a3)));
        (xy, self.yaw0 + t[0] + t[1] + t[2])
    }

    /// At most how many solutions, pairwise distinct by more than 0.5 rad in some
    /// joint, the planar task at `base_from_tip` can have within `p`'s tolerances and
    /// inside the limits. The exact solutions are the two elbows, each with its copies
    /// a whole turn apart that lie within [`LIMIT_MARGIN`] of the limits; exact ones
    /// too close to tell apart count once ([`most_apart`]). `None` where that proves
    /// nothing: a target that tilts z, the elbow straight or folded (the two solutions
    /// meet), a pose out of reach, or one where the tolerances let a converged
    /// solution stray more than [`SPREAD`] from an exact one (to first order, through
    /// the Jacobian).
    pub fn solution_bound(&self, base_from_tip: &Pose, p: &IkParams) -> Option<usize> {
        let yaw = yaw_of(base_from_tip)?;
        let [a1, a2, a3] = self.links;
        let (l1, l2) = (a1.norm(), a2.norm());
        if l1 < 1e-9 || l2 < 1e-9 {
            return None;
        }
        // the yaw fixes joint 3's place; the triangle of links 1 and 2 the elbow
        let phi = yaw - self.yaw0;
        let target = base_from_tip.translation.vector.xy();
        let w = target - self.origin - turn(phi, a3);
        let cos = (w.norm_squared() - l1 * l1 - l2 * l2) / (2.0 * l1 * l2);
        if cos.is_nan() || cos.abs() >= 1.0 - 1e-9 {
            return None;
        }
        let beta = angle(a2) - angle(a1);
        let mut exact: Vec<[f64; 3]> = Vec::new();
        for elbow in [cos.acos(), -cos.acos()] {
            let t2 = elbow - beta;
            let reach = a1 + turn(t2, a2);
            let t1 = angle(w) - angle(reach);
            let t3 = phi - t1 - t2;
            // the Jacobian in (t1, t2, t3): each joint turns the tip about its axis
            let p2 = self.origin + turn(t1, a1);
            let p3 = p2 + turn(t1 + t2, a2);
            let arm = [target - self.origin, target - p2, target - p3];
            let j = Matrix3::from_fn(|r, c| match r {
                0 => -arm[c].y,
                1 => arm[c].x,
                _ => 1.0,
            });
            let inv = j.try_inverse()?;
            let spread = (0..3)
                .map(|r| {
                    inv[(r, 0)].hypot(inv[(r, 1)]) * p.tol_position
                        + inv[(r, 2)].abs() * p.tol_rotation
                })
                .fold(0.0, f64::max);
            if spread.is_nan() || spread > SPREAD {
                return None;
            }
            // every copy a whole turn away in each joint that stays near the limits
            let [s1, s2, s3] = self.signs;
            for q1 in self.turns(0, s1 * t1) {
                for q2 in self.turns(1, s2 * t2) {
                    exact.extend(self.turns(2, s3 * t3).map(|q3| [q1, q2, q3]));
                }
            }
        }
        Some(most_apart(&exact))
    }

    /// How far (m) joint 3's axis misses the reach of the first two links for the
    /// planar task at `base_from_tip`, where it does by more than `slack_position` (m)
    /// and `slack_rotation` (rad) allow: `Some` proves that no joint vector reaches the
    /// pose, nor any pose within the slack of it (the limits only take reach away).
    /// The yaw fixes where joint 3 must be; links 1 and 2 reach the annulus between
    /// the difference and the sum of their lengths about joint 1. `None` proves
    /// nothing (a target that tilts z among them).
    pub fn reach_gap(
        &self,
        base_from_tip: &Pose,
        slack_position: f64,
        slack_rotation: f64,
    ) -> Option<f64> {
        let yaw = yaw_of(base_from_tip)?;
        let [a1, a2, a3] = self.links;
        let (l1, l2) = (a1.norm(), a2.norm());
        let w = base_from_tip.translation.vector.xy() - self.origin - turn(yaw - self.yaw0, a3);
        // a pose within the slack moves joint 3's place by at most this (m), plus rounding
        let slack = slack_position + a3.norm() * slack_rotation + 1e-9;
        let r = w.norm();
        let gap = (r - (l1 + l2)).max((l1 - l2).abs() - r) - slack;
        (gap > 0.0).then_some(gap)
    }

    /// `q + 2 pi k` (rad) for every whole `k` that keeps joint `i` within
    /// [`LIMIT_MARGIN`] of its limits.
    fn turns(&self, i: usize, q: f64) -> impl Iterator<Item = f64> {
        let tau = std::f64::consts::TAU;
        let lo = ((self.lower[i] - LIMIT_MARGIN - q) / tau).ceil() as i64;
        let hi = ((self.upper[i] + LIMIT_MARGIN - q) / tau).floor() as i64;
        (lo..=hi).map(move |k| q + tau * k as f64)
    }
}

impl ClosedForm for PlanarIk {
    fn arm(&self) -> &'static str {
        "a planar 3-joint arm"
    }

    /// The planar task: x, y and yaw.
    fn applies(&self, p: &IkParams) -> bool {
        is_planar_task(p)
    }

    fn reach_gap(
        &self,
        base_from_tip: &Pose,
        slack_position: f64,
        slack_rotation: f64,
    ) -> Option<f64> {
        PlanarIk::reach_gap(self, base_from_tip, slack_position, slack_rotation)
    }

    fn solution_bound(&self, base_from_tip: &Pose, p: &IkParams) -> Option<usize> {
        PlanarIk::solution_bound(self, base_from_tip, p)
    }
}

/// The most of `exact` (joint vectors, rad) pairwise more than `0.5 - 2 SPREAD` apart in
/// some joint: converged solutions near two exact ones closer than that are within
/// 0.5 rad of each other in every joint, and count as one. Beyond 12 exact solutions,
/// all of them.
fn most_apart(exact: &[[f64; 3]]) -> usize {
    let n = exact.len();
    if n > 12 {
        return n;
    }
    let apart = |a: &[f64; 3], b: &[f64; 3]| {
        a.iter()
            .zip(b)
            .any(|(x, y)| (x - y).abs() > 0.5 - 2.0 * SPREAD)
    };
    (0u32..1 << n)
        .filter(|set| {
            (0..n).all(|i| {
                set & (1 << i) == 0
                    || (i + 1..n).all(|j| set & (1 << j) == 0 || apart(&exact[i], &exact[j]))
            })
        })
        .map(|set| set.count_ones() as usize)
        .max()
        .unwrap_or(0)
}

/// Whether `p`'s task is the planar one: x, y and yaw constrained, the rest free.
pub(crate) fn is_planar_task(p: &IkParams) -> bool {
    let w = p.mode.weights();
    w[0] > 0.0 && w[1] > 0.0 && w[2] == 0.0 && w[3] == 0.0 && w[4] == 0.0 && w[5] > 0.0
}

#[cfg(test)]
mod tests {
    use nalgebra::{Rotation3, Translation3};

    use super::*;
    use crate::ik::{IkData, IkMode, solve, solve_branches};

    fn planar3_text() -> String {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/robots/planar3/planar3.urdf");
        std::fs::read_to_string(path).unwrap()
    }

    fn chain_of(text: &str) -> Chain {
        Chain::from_urdf_str(text, "planar3 (test)", "base", "tool").unwrap()
    }

    /// planar3 with joint 1 free to turn almost twice (+-6 rad).
    fn wide_arm() -> Chain {
        chain_of(&planar3_text().replacen(
            r#"lower="-3.14159" upper="3.14159""#,
            r#"lower="-6" upper="6""#,
            1,
        ))
    }

    fn planar() -> IkParams {
        IkParams {
            mode: IkMode::Planar,
            ..IkParams::default()
        }
    }

    fn pose(x: f64, y: f64, yaw: f64) -> Pose {
        Pose::from_parts(
            Translation3::new(x, y, 0.0),
            Rotation3::from_euler_angles(0.0, 0.0, yaw),
        )
    }

    #[test]
    fn the_shipped_planar_arm_is_recognised_and_other_arms_are_not() {
        let text = planar3_text();
        assert!(PlanarIk::detect(&chain_of(&text)).is_some());
        // joint 3's frame tilted about x: its axis leaves the base z axis
        let tilted = text.replacen(
            r#"<origin xyz="0.4 0 0" rpy="0 0 0"/>"#,
            r#"<origin xyz="0.4 0 0" rpy="0.3 0 0"/>"#,
            1,
        );
        assert_ne!(tilted, text);
        assert!(PlanarIk::detect(&chain_of(&tilted)).is_none());
        // the tool turned about x: the tip's rotation is not a yaw
        let rolled = text.replacen(
            r#"<origin xyz="0.2 0 0" rpy="0 0 0"/>"#,
            r#"<origin xyz="0.2 0 0" rpy="0.5 0 0"/>"#,
            1,
        );
        assert!(PlanarIk::detect(&chain_of(&rolled)).is_none());
        // a continuous joint has a copy every turn: no count
        let endless = text.replacen(
            r#"name="joint2" type="revolute""#,
            r#"name="joint2" type="continuous""#,
            1,
        );
        assert!(PlanarIk::detect(&chain_of(&endless)).is_none());
        assert!(PlanarIk::detect(&crate::ik::analytic::tests::panda()).is_none());
    }

    #[test]
    fn no_pose_has_more_distinct_solutions_than_its_bound_and_most_have_as_many() {
        // 150 poses reached by random joint vectors, each solved from 40 random seeds:
        // the distinct converged solutions never outnumber the bound, and on most
        // poses reach it (a bound one lower would fail there)
        for chain in [chain_of(&planar3_text()), wide_arm()] {
            distinct_solutions_within_bounds(&chain);
        }
    }

    fn distinct_solutions_within_bounds(chain: &Chain) {
        let ik = PlanarIk::detect(chain).unwrap();
        let p = IkParams {
            max_restarts: 0,
            ..planar()
        };
        let mut data = IkData::new(chain);
        let mut rng = Rng::new(11);
        let (mut bounded, mut tight) = (0, 0);
        for _ in 0..150 {
            let q: [f64; 3] = std::array::from_fn(|i| rng.uniform(ik.lower[i], ik.upper[i]));
            let target = chain.tip_pose(&q);
            let Some(most) = ik.solution_bound(&target, &p) else {
                continue;
            };
            bounded += 1;
            let mut found: Vec<Vec<f64>> = Vec::new();
            for _ in 0..40 {
                let seed: Vec<f64> = (0..3)
                    .map(|i| rng.uniform(ik.lower[i], ik.upper[i]))
                    .collect();
                let r = solve(chain, &p, &target, &seed, &mut data);
                if r.converged
                    && !found
                        .iter()
                        .any(|o| o.iter().zip(&r.q).all(|(a, b)| (a - b).abs() <= 0.5))
                {
                    found.push(r.q);
                }
            }
            assert!(
                found.len() <= most,
                "{q:?}: {} solutions, bound {most}",
                found.len()
            );
            tight += usize::from(found.len() == most);
        }
        assert!(bounded >= 140, "{bounded} of 150 poses bounded");
        assert!(
            tight >= bounded * 9 / 10,
            "{tight} of {bounded} at the bound"
        );
    }

    #[test]
    fn a_tilted_target_a_straight_elbow_or_loose_tolerances_get_no_bound() {
        let chain = chain_of(&planar3_text());
        let ik = PlanarIk::detect(&chain).unwrap();
        let p = planar();
        assert_eq!(ik.solution_bound(&pose(0.5, 0.3, 0.2), &p), Some(2));
        let tilted = Pose::from_parts(
            Translation3::new(0.5, 0.3, 0.0),
            Rotation3::from_euler_angles(0.1, 0.0, 0.2),
        );
        assert_eq!(ik.solution_bound(&tilted, &p), None);
        // the wrist 0.9 m out (links of 0.5 and 0.4 straight), the tool 0.2 m beyond
        assert_eq!(ik.solution_bound(&pose(1.1, 0.0, 0.0), &p), None);
        let loose = IkParams {
            tol_position: 0.05,
            ..planar()
        };
        assert_eq!(ik.solution_bound(&pose(0.5, 0.3, 0.2), &loose), None);
        // out of reach altogether
        assert_eq!(ik.solution_bound(&pose(2.0, 0.0, 0.0), &p), None);
        // joint 1 within +-6 rad: of this pose's two elbows, one has joint 1 more than
        // 2 pi - 6 rad from 0 and so a copy a turn away inside the limits
        let wide = PlanarIk::detect(&wide_arm()).unwrap();
        assert_eq!(wide.solution_bound(&pose(0.5, 0.3, 0.2), &p), Some(3));
    }

    #[test]
    fn the_branch_search_stops_at_the_bound_with_the_same_branches() {
        // four branches asked of poses with two: the search with the bound gives the
        // same branches, bit for bit, as the one that spends all its tries, in fewer
        // LM iterations
        let chain = chain_of(&planar3_text());
        let p = planar();
        let targets: Vec<Pose> = (0..40)
            .map(|k| {
                let s = k as f64 / 39.0;
                pose(0.7 - 0.3 * s, -0.2 + 0.5 * s, 0.4)
            })
            .collect();
        let seed = [-0.8, 1.6, 0.8];
        let mut with = IkData::new(&chain);
        let mut without = IkData::new(&chain).without_closed_forms();
        let a = solve_branches(&chain, &p, &targets, &seed, 4, &mut with);
        let b = solve_branches(&chain, &p, &targets, &seed, 4, &mut without);
        assert_eq!(a.len(), 2);
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
        assert!(
            with.iterations * 3 < without.iterations * 2,
            "{} against {} iterations",
            with.iterations,
            without.iterations
        );
    }

    #[test]
    fn the_reach_gap_never_excludes_a_reachable_pose_and_proves_the_rest() {
        let chain = chain_of(&planar3_text());
        let ik = PlanarIk::detect(&chain).unwrap();
        let p = planar();
        let mut rng = Rng::new(5);
        for _ in 0..2000 {
            let q: [f64; 3] = std::array::from_fn(|i| rng.uniform(ik.lower[i], ik.upper[i]));
            let pose = chain.tip_pose(&q);
            assert_eq!(ik.reach_gap(&pose, 0.0, 0.0), None, "{q:?}");
        }
        // links of 0.5 and 0.4 m reach joint 3 between 0.1 and 0.9 m from joint 1; the
        // tool is 0.2 m beyond joint 3, along the yaw
        let far = pose(1.2, 0.0, 0.0);
        let gap = ik.reach_gap(&far, p.tol_position, p.tol_rotation).unwrap();
        assert!((gap - (0.1 - 1e-6 - 0.2e-6 - 1e-9)).abs() < 1e-12, "{gap}");
        let hole = pose(0.25, 0.0, 0.0);
        let gap = ik.reach_gap(&hole, 0.0, 0.0).unwrap();
        assert!((gap - (0.05 - 1e-9)).abs() < 1e-12, "{gap}");
        // at the edge, within the tolerance: no proof
        assert_eq!(ik.reach_gap(&pose(1.1 + 5e-7, 0.0, 0.0), 1e-6, 1e-6), None);
        // a tilted target proves nothing
        let tilted = Pose::from_parts(
            Translation3::new(1.2, 0.0, 0.0),
            Rotation3::from_euler_angles(0.1, 0.0, 0.0),
        );
        assert_eq!(ik.reach_gap(&tilted, 0.0, 0.0), None);
        // a solve takes the seed's attempt only, and without the bound spends its
        // restarts to the same end
        // (`hole`: within the tip's reach ball, which already stops `far`'s restarts)
        let mut data = IkData::new(&chain);
        let r = solve(&chain, &p, &hole, &[0.1, 0.2, 0.3], &mut data);
        assert!(
            !r.converged && r.restarts == 0 && r.out_of_reach.is_some(),
            "{r:?}"
        );
        let off = IkParams {
            reach_bound: false,
            ..planar()
        };
        let r = solve(&chain, &off, &hole, &[0.1, 0.2, 0.3], &mut data);
        assert!(!r.converged && r.restarts == off.max_restarts && r.out_of_reach.is_none());
    }

    #[test]
    fn a_planar_task_ignores_the_target_height_and_is_beyond_reach_only_across() {
        // the tip's reach ball is 1.1 m about joint 1: in the planar task only x and y
        // are held to it
        let chain = chain_of(&planar3_text());
        let mut data = IkData::new(&chain);
        let off = IkParams {
            reach_bound: false,
            ..planar()
        };
        let high = Pose::from_parts(
            Translation3::new(0.5, 0.3, 5.0),
            Rotation3::from_euler_angles(0.0, 0.0, 0.2),
        );
        assert!(solve(&chain, &off, &high, &[0.0; 3], &mut data).converged);
        let across = Pose::from_parts(
            Translation3::new(1.5, 0.0, 0.0),
            Rotation3::from_euler_angles(0.2, 0.0, 0.0),
        );
        let r = solve(&chain, &off, &across, &[0.0; 3], &mut data);
        assert!(!r.converged && r.restarts == 0, "{r:?}");
    }
}

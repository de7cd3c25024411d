//! Single-pose IK: Levenberg–Marquardt with error-dependent damping, joint limits by
//! projection, seeded random restarts within a budget.

use std::time::Instant;

use super::IkParams;
use super::data::{IkData, attempt, random_within_limits, sqrt_weights};
use crate::rng::Rng;
use crate::robot::{Chain, Pose};

/// The outcome of one single-pose solve.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct IkResult {
    /// Whether both tolerances were met.
    pub converged: bool,
    /// The joint vector (the best one found when not converged), within the limits.
    pub q: Vec<f64>,
    /// Position error on the constrained axes (m).
    pub position_error: f64,
    /// Rotation error on the constrained axes (rad).
    pub rotation_error: f64,
    /// Iterations over all attempts.
    pub iterations: usize,
    /// Random restarts used.
    pub restarts: usize,
    /// Whether some joint sits on a limit at the end.
    pub at_limit: bool,
    /// When the chain's closed form proved the target out of reach (see
    /// [`super::IkParams::reach_bound`]): by how far the wrist misses the arm (m, > 0).
    /// No restarts were taken then.
    pub out_of_reach: Option<f64>,
}

fn clamp_into(chain: &Chain, q: &mut [f64]) {
    for (v, d) in q.iter_mut().zip(&chain.dofs) {
        *v = v.clamp(d.lower, d.upper);
    }
}

/// Converged: both errors finite and within tolerance (a NaN never converges).
#[inline]
fn within(pe: f64, re: f64, p: &IkParams) -> bool {
    pe.is_finite() && re.is_finite() && pe <= p.tol_position && re <= p.tol_rotation
}

/// Solve for `base_from_tip = target` starting at `seed`, restarting from seeded random
/// configurations within the limits until converged or out of budget. `seed` must have
/// `chain.dof()` finite values (see `Chain::check_q`).
pub fn solve(
    chain: &Chain,
    p: &IkParams,
    target: &Pose,
    seed: &[f64],
    data: &mut IkData,
) -> IkResult {
    let sw = sqrt_weights(p);
    let start = p.time_budget.map(|_| Instant::now());
    let mut rng = Rng::new(p.seed);
    let n = chain.dof();
    // `starts` holds the attempts of one round (`count` of them, `n` joints each): the
    // seed alone, then the first restart alone (most solves need at most one), then
    // restarts eight at a time side by side in vector lanes (`lanes::attempts`), taken
    // in order as one by one: the first that converges ends the solve, and the result
    // is the one-by-one result bit for bit
    let mut starts = seed.to_vec();
    clamp_into(chain, &mut starts);
    let mut count = 1;
    let mut seeded = true;
    let mut best = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut iterations = 0;
    let mut restarts = 0;
    // a target outside the ball every tip position lies in cannot be reached: one
    // attempt (for the closest configuration and its error), no restarts
    // (on the constrained axes: a tip within the ball is within it on any of them)
    let (centre, radius) = chain.tip_reach();
    let w = p.mode.weights();
    let off = target.translation.vector - centre;
    let beyond = (0..3)
        .filter(|&i| w[i] > 0.0)
        .map(|i| off[i] * off[i])
        .sum::<f64>()
        .sqrt()
        > radius + p.tol_position;
    let mut max_restarts = if beyond { 0 } else { p.max_restarts };
    let mut out_of_reach = None;
    loop {
        let results = if count >= 2 && n > 0 {
            super::lanes::attempts(chain, p, &sw, target, &mut starts, data)
        } else {
            vec![attempt(chain, p, &sw, target, &mut starts, None, data)]
        };
        let mut done = false;
        for (j, (ok, pe, re, it)) in results.into_iter().enumerate() {
            restarts += usize::from(!seeded);
            iterations += it;
            let score = pe + re;
            if ok || score < best.0 {
                best = (score, pe, re);
                data.best.copy_from_slice(&starts[j * n..(j + 1) * n]);
            }
            if ok {
                done = true;
                break;
            }
        }
        let over_time = match (start, p.time_budget) {
            (Some(s), Some(b)) => s.elapsed().as_secs_f64() >= b,
            _ => false,
        };
        if seeded && !done && max_restarts > 0 {
            out_of_reach = reach_gap(chain, p, target, data);
            if out_of_reach.is_some() {
                // the closed form proves no joint vector within the limits reaches the
                // target: the seed's attempt (its closest configuration and error) stands
                max_restarts = 0;
            }
        }
        if done || restarts >= max_restarts || over_time {
            break;
        }
        seeded = false;
        let group = if restarts == 0 {
            1
        } else {
            crate::math::real::LANES
        };
        count = (max_restarts - restarts).min(group);
        starts.resize(count * n, 0.0);
        for q in starts.chunks_exact_mut(n.max(1)) {
            random_within_limits(chain, &mut rng, q);
        }
    }
    let q = data.best.clone();
    let at_limit = q
        .iter()
        .zip(&chain.dofs)
        .any(|(v, d)| (*v - d.lower).abs() < 1e-9 || (*v - d.upper).abs() < 1e-9);
    IkResult {
        converged: within(best.1, best.2, p) && q.iter().all(|v| v.is_finite()),
        q,
        position_error: best.1,
        rotation_error: best.2,
        iterations,
        restarts,
        at_limit,
        out_of_reach,
    }
}

/// How far the wrist misses the arm (m) where the chain's closed form for the task
/// proves `target` out of reach within the tolerances ([`super::ClosedForm::reach_gap`]:
/// the Panda's in the full-pose task, a planar 3-joint arm's in the planar one), found
/// once per scratch, the first time it is asked. `None` where
/// it proves nothing or does not apply (no closed form for the chain and task,
/// [`IkParams::reach_bound`] off).
pub(crate) fn reach_gap(
    chain: &Chain,
    p: &IkParams,
    target: &Pose,
    data: &mut IkData,
) -> Option<f64> {
    if !p.reach_bound {
        return None;
    }
    data.closed_form(chain, p)?
        .reach_gap(target, p.tol_position, p.tol_rotation)
}

/// Convenience: [`solve`] with fresh scratch.
pub fn solve_pose(chain: &Chain, p: &IkParams, target: &Pose, seed: &[f64]) -> IkResult {
    let mut data = IkData::new(chain);
    solve(chain, p, target, seed, &mut data)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The solve as it was before its restarts went into lanes: one attempt at a time.
    fn one_by_one(
        chain: &Chain,
        p: &IkParams,
        target: &Pose,
        seed: &[f64],
        data: &mut IkData,
    ) -> IkResult {
        let sw = sqrt_weights(p);
        let mut rng = Rng::new(p.seed);
        let mut q = seed.to_vec();
        clamp_into(chain, &mut q);
        let mut best = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
        let (mut iterations, mut restarts) = (0, 0);
        let (centre, radius) = chain.tip_reach();
        let beyond = (target.translation.vector - centre).norm() > radius + p.tol_position;
        let max_restarts = if beyond { 0 } else { p.max_restarts };
        loop {
            let (ok, pe, re, it) = attempt(chain, p, &sw, target, &mut q, None, data);
            iterations += it;
            if ok || pe + re < best.0 {
                best = (pe + re, pe, re);
                data.best.copy_from_slice(&q);
            }
            if ok || restarts >= max_restarts {
                break;
            }
            restarts += 1;
            random_within_limits(chain, &mut rng, &mut q);
        }
        let q = data.best.clone();
        IkResult {
            converged: within(best.1, best.2, p) && q.iter().all(|v| v.is_finite()),
            at_limit: q
                .iter()
                .zip(&chain.dofs)
                .any(|(v, d)| (*v - d.lower).abs() < 1e-9 || (*v - d.upper).abs() < 1e-9),
            q,
            position_error: best.1,
            rotation_error: best.2,
            iterations,
            restarts,
            out_of_reach: None,
        }
    }

    #[test]
    fn a_target_the_reach_bound_excludes_takes_no_restarts() {
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
        let chain = Chain::from_urdf_file(&urdf, "panda_link0", "panda_hand_tcp").unwrap();
        let mut data = IkData::new(&chain);
        let seed = chain.mid_configuration();
        // inside the tip's reach ball, the tool pointing back at the shoulder: the
        // wrist beyond the arm
        let out = nalgebra::Vector3::new(0.6, 0.2, 0.1).normalize();
        let z = -out;
        let x = z.cross(&nalgebra::Vector3::z()).normalize();
        let r = nalgebra::Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
            x,
            z.cross(&x),
            z,
        ]));
        let t = nalgebra::Vector3::new(0.0, 0.0, 0.333) + 0.7 * out;
        let target = Pose::from_parts(nalgebra::Translation3::from(t), r);
        let (centre, radius) = chain.tip_reach();
        assert!((t - centre).norm() < radius, "inside the ball");
        let p = IkParams::default();
        let fast = solve(&chain, &p, &target, &seed, &mut data);
        assert!(!fast.converged && fast.out_of_reach.is_some_and(|g| g > 0.1));
        assert_eq!(fast.restarts, 0);
        // without the bound: every restart, and still no solution
        let off = IkParams {
            reach_bound: false,
            ..p.clone()
        };
        let slow = solve(&chain, &off, &target, &seed, &mut data);
        assert!(!slow.converged && slow.out_of_reach.is_none());
        assert_eq!(slow.restarts, p.max_restarts);
        // the seed's attempt is the first of both: the restarts end as close or closer
        assert!(
            slow.position_error + slow.rotation_error <= fast.position_error + fast.rotation_error
        );
        // a reachable target is solved as before, the bound or not
        let q: Vec<f64> = seed.iter().map(|v| v + 0.3).collect();
        let reachable = chain.tip_pose(&q);
        let a = solve(&chain, &p, &reachable, &q, &mut data);
        let b = solve(&chain, &off, &reachable, &q, &mut data);
        assert!(a.converged);
        assert_eq!((a.q, a.restarts), (b.q, b.restarts));
    }

    #[test]
    fn restarts_in_lanes_give_the_one_by_one_result_bit_for_bit() {
        let urdf =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
        let chain = Chain::from_urdf_file(&urdf, "panda_link0", "panda_hand_tcp").unwrap();
        let mut rng = Rng::new(9);
        let mut data = IkData::new(&chain);
        let mut q = vec![0.0; chain.dof()];
        let p = IkParams {
            max_restarts: 37,   // four full groups of eight and a group of five
            reach_bound: false, // the poses out of reach spend every restart
            ..IkParams::default()
        };
        let (mut restarted, mut failed) = (0, 0);
        for i in 0..120 {
            random_within_limits(&chain, &mut rng, &mut q);
            let mut target = chain.tip_pose(&q);
            if i % 4 == 3 {
                // inside the reach ball, out of reach with this orientation: every restart
                target.translation.vector = nalgebra::Vector3::new(0.0, 0.05, -0.3);
            }
            let seed = if i % 2 == 0 {
                chain.mid_configuration()
            } else {
                vec![2.5, 1.5, -2.5, -0.2, 2.5, 0.5, -2.5]
            };
            let want = one_by_one(&chain, &p, &target, &seed, &mut data);
            let got = solve(&chain, &p, &target, &seed, &mut data);
            let bits = |r: &IkResult| {
                let mut v: Vec<u64> = r.q.iter().map(|x| x.to_bits()).collect();
                v.extend([r.position_error.to_bits(), r.rotation_error.to_bits()]);
                v.extend([r.iterations as u64, r.restarts as u64, r.converged as u64]);
                v
            };
            assert_eq!(bits(&got), bits(&want), "case {i}");
            restarted += (want.restarts > 0) as usize;
            failed += (!want.converged) as usize;
        }
        // both kinds were there: solves that restarted, and ones that spent every restart
        assert!(
            restarted >= 10 && failed >= 10,
            "{restarted} restarted, {failed} failed"
        );
        // and the comparison tells a different restart sequence apart
        let target = chain.tip_pose(&[2.0, 1.2, -2.0, -0.5, 2.0, 1.0, -2.0]);
        let seed = chain.mid_configuration();
        let other = IkParams {
            seed: 2,
            ..p.clone()
        };
        let a = solve(&chain, &p, &target, &seed, &mut data);
        let b = one_by_one(&chain, &other, &target, &seed, &mut data);
        assert!(a.restarts > 0 && (a.q != b.q || a.iterations != b.iterations));
    }
}

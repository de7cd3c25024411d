//! Single-pose IK: Levenberg–Marquardt with error-dependent damping, joint limits by
//! projection, seeded random restarts within a budget.

use std::time::Instant;

use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

use super::IkParams;
use crate::rng::Rng;
use crate::robot::{Chain, ChainData, DofKind, Pose};

/// Per-thread IK scratch for one chain.
#[derive(Debug, Clone)]
pub struct IkData {
    pub(crate) chain: ChainData,
    pub(crate) dq: Vec<f64>,
    pub(crate) z: Vec<f64>,
    pub(crate) best: Vec<f64>,
    pub(crate) accepted: Vec<f64>,
    /// A joint the LM must not move (the search fixes the redundant joint); `None`
    /// outside the search.
    pub(crate) frozen: Option<usize>,
    /// LM iterations (FK evaluations) run with this scratch so far; a statistic.
    pub iterations: u64,
    /// The chain's closed-form IK, when it has one ([`super::PandaIk::detect`]); found
    /// the first time the search needs it.
    pub(crate) closed_form: Option<Option<super::PandaIk>>,
}

impl IkData {
    /// Scratch sized for `chain`.
    pub fn new(chain: &Chain) -> Self {
        let n = chain.dof();
        Self {
            chain: chain.data(),
            dq: vec![0.0; n],
            z: vec![0.0; n],
            best: vec![0.0; n],
            accepted: vec![0.0; n],
            frozen: None,
            iterations: 0,
            closed_form: None,
        }
    }
}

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
}

/// The log of a rotation matrix (rotation vector, rad), accurate near 0.
pub(crate) fn rot_log(r: &Matrix3<f64>) -> Vector3<f64> {
    let v = Vector3::new(
        r[(2, 1)] - r[(1, 2)],
        r[(0, 2)] - r[(2, 0)],
        r[(1, 0)] - r[(0, 1)],
    ) * 0.5;
    let s = v.norm();
    let c = 0.5 * (r.trace() - 1.0);
    if s < 1e-7 {
        if c > 0.0 {
            return v; // theta / sin(theta) = 1 + O(theta^2)
        }
        return nalgebra::Rotation3::from_matrix_unchecked(*r).scaled_axis();
    }
    v * (s.atan2(c) / s)
}

/// Task error `target - current` in the base frame, weighted by `sw` (square roots of
/// the weights), with the unweighted position and rotation error norms on the
/// constrained axes.
#[inline]
pub(crate) fn task_error(target: &Pose, cur: &Pose, sw: &[f64; 6]) -> (Vector6<f64>, f64, f64) {
    let ep = target.translation.vector - cur.translation.vector;
    let er = rot_log(&(target.rotation.matrix() * cur.rotation.matrix().transpose()));
    let mut e = Vector6::zeros();
    let (mut pe, mut re) = (0.0, 0.0);
    for i in 0..3 {
        if sw[i] > 0.0 {
            pe += ep[i] * ep[i];
            e[i] = sw[i] * ep[i];
        }
        if sw[i + 3] > 0.0 {
            re += er[i] * er[i];
            e[i + 3] = sw[i + 3] * er[i];
        }
    }
    (e, pe.sqrt(), re.sqrt())
}

pub(crate) fn sqrt_weights(p: &IkParams) -> [f64; 6] {
    p.mode.weights().map(|w| w.max(0.0).sqrt())
}

fn clamp_into(chain: &Chain, q: &mut [f64]) {
    for (v, d) in q.iter_mut().zip(&chain.dofs) {
        *v = v.clamp(d.lower, d.upper);
    }
}

/// Null-space objective for trajectories: keep off the joint limits. It acts only in
/// the outer tenth of each joint's range (`|u| > 0.8`, `u` = -1..1 across the range),
/// so elsewhere the step stays the minimum-norm LM step from the seed (and the damped
/// projector's small leak into the task costs no extra iteration).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Nullspace {
    pub limit_gain: f64,
}

/// One LM attempt from `q` (in place). Returns (converged, position error, rotation error, iterations).
pub(crate) fn attempt(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    target: &Pose,
    q: &mut [f64],
    ns: Option<Nullspace>,
    data: &mut IkData,
) -> (bool, f64, f64, usize) {
    // Tracking (with a null-space objective) uses strict Levenberg–Marquardt
    // acceptance: a step that raises the error is taken back and the damping
    // multiplier `mu` grows tenfold; accepted steps shrink it again. That keeps a
    // trajectory on its branch near singularities. Single-pose solves take every step
    // (mu = 1) and stop when the error stalls: a restart explores better than a
    // cautious descent into a local minimum.
    let strict = ns.is_some();
    let mut mu = 1.0f64;
    let mut stalls = 0;
    let mut accepted_e = f64::INFINITY;
    data.accepted.copy_from_slice(q);
    for it in 0..p.max_iterations {
        data.iterations += 1;
        chain.forward_moving(q, &mut data.chain);
        let mut tip = chain.tip_from_data(&data.chain);
        let (mut e, mut pe, mut re) = task_error(target, &tip, sw);
        if within(pe, re, p) {
            return (true, pe, re, it);
        }
        let mut big_e = 0.5 * e.norm_squared();
        if !strict {
            if big_e > 0.999 * accepted_e {
                stalls += 1;
                if stalls >= 3 {
                    return (false, pe, re, it + 1);
                }
            } else {
                stalls = 0;
            }
            accepted_e = big_e;
        } else if big_e > accepted_e {
            mu *= 10.0;
            if mu > 1e6 {
                q.copy_from_slice(&data.accepted);
                chain.forward_moving(q, &mut data.chain);
                let (_, pe, re) = task_error(target, &chain.tip_from_data(&data.chain), sw);
                return (false, pe, re, it + 1);
            }
            q.copy_from_slice(&data.accepted);
            chain.forward_moving(q, &mut data.chain);
            tip = chain.tip_from_data(&data.chain);
            (e, pe, re) = task_error(target, &tip, sw);
            big_e = 0.5 * e.norm_squared();
        } else {
            accepted_e = big_e;
            data.accepted.copy_from_slice(q);
            mu = (mu * 0.1).max(1.0);
        }
        // geometric Jacobian of the tip, rows scaled by the weights, column-major 6 x n
        let tip_moving = chain.links[chain.tip_index()].moving;
        let jac = data.chain.jacobian.as_mut_slice();
        let pt = tip.translation.vector;
        for (i, col) in jac.chunks_exact_mut(6).enumerate() {
            if tip_moving.is_none_or(|last| i > last) || data.frozen == Some(i) {
                col.fill(0.0);
                continue;
            }
            let m = &data.chain.moving[i];
            let r = m.rotation.matrix();
            let z = Vector3::new(r[(0, 2)], r[(1, 2)], r[(2, 2)]);
            let (v, w) = match chain.dofs[i].kind {
                DofKind::Revolute => (z.cross(&(pt - m.translation.vector)), z),
                DofKind::Prismatic => (z, Vector3::zeros()),
            };
            col[0] = sw[0] * v.x;
            col[1] = sw[1] * v.y;
            col[2] = sw[2] * v.z;
            col[3] = sw[3] * w.x;
            col[4] = sw[4] * w.y;
            col[5] = sw[5] * w.z;
        }
        let mut a = Matrix6::<f64>::zeros();
        for col in jac.chunks_exact(6) {
            for r in 0..6 {
                let cr = col[r];
                for c in r..6 {
                    a[(r, c)] += cr * col[c];
                }
            }
        }
        for r in 0..6 {
            for c in 0..r {
                a[(r, c)] = a[(c, r)];
            }
        }
        let lambda = mu * (big_e + p.damping);
        for d in 0..6 {
            a[(d, d)] += lambda;
        }
        let Some(chol) = Chol6::factor(&a) else {
            return (false, pe, re, it + 1);
        };
        let y = chol.solve(&e);
        for (col, dq) in jac.chunks_exact(6).zip(data.dq.iter_mut()) {
            *dq = (0..6).map(|r| col[r] * y[r]).sum();
        }
        // redundancy: only in the first steps of an attempt, so that the damped
        // projector's small leak into the task cannot keep it from converging
        let mut active = false;
        if let Some(ns) = ns.filter(|_| it == 0) {
            for (i, (z, d)) in data.z.iter_mut().zip(&chain.dofs).enumerate() {
                *z = 0.0;
                if d.lower.is_finite() && d.upper.is_finite() && d.upper > d.lower {
                    let mid = 0.5 * (d.lower + d.upper);
                    let half = 0.5 * (d.upper - d.lower);
                    let u = (q[i] - mid) / half; // -1..1
                    let excess = u.abs() - 0.8;
                    if excess > 0.0 {
                        *z = -ns.limit_gain * 5.0 * excess * u.signum() * half;
                        active = true;
                    }
                }
            }
        }
        if active {
            let mut jz = Vector6::zeros();
            for (col, z) in jac.chunks_exact(6).zip(&data.z) {
                for r in 0..6 {
                    jz[r] += col[r] * z;
                }
            }
            let y2 = chol.solve(&jz);
            for ((col, dq), z) in jac.chunks_exact(6).zip(data.dq.iter_mut()).zip(&data.z) {
                let back: f64 = (0..6).map(|r| col[r] * y2[r]).sum();
                *dq += z - back;
            }
        }
        let m = data.dq.iter().fold(0.0f64, |m, v| m.max(v.abs()));
        let scale = if m > p.max_iteration_step {
            p.max_iteration_step / m
        } else {
            1.0
        };
        for (qi, dq) in q.iter_mut().zip(&data.dq) {
            *qi += scale * dq;
        }
        clamp_into(chain, q);
    }
    chain.forward_moving(q, &mut data.chain);
    let (_, pe, re) = task_error(target, &chain.tip_from_data(&data.chain), sw);
    if within(pe, re, p) {
        return (true, pe, re, p.max_iterations);
    }
    (false, pe, re, p.max_iterations)
}

/// The Cholesky factor `L` (`A = L L^T`) of a symmetric positive definite 6 x 6
/// matrix, unrolled (the LM step's normal equations, solved once or twice per
/// iteration).
struct Chol6 {
    l: [[f64; 6]; 6],
}

impl Chol6 {
    /// `None` when `a` is not positive definite (or not finite).
    #[inline]
    #[allow(clippy::needless_range_loop)] // the textbook recurrence, index for index
    fn factor(a: &Matrix6<f64>) -> Option<Self> {
        let mut l = [[0.0f64; 6]; 6];
        for j in 0..6 {
            let mut d = a[(j, j)];
            for k in 0..j {
                d -= l[j][k] * l[j][k];
            }
            if !(d > 0.0 && d.is_finite()) {
                return None;
            }
            let ljj = d.sqrt();
            l[j][j] = ljj;
            let inv = 1.0 / ljj;
            for i in j + 1..6 {
                let mut v = a[(i, j)];
                for k in 0..j {
                    v -= l[i][k] * l[j][k];
                }
                l[i][j] = v * inv;
            }
        }
        Some(Chol6 { l })
    }

    /// `A^-1 b`.
    #[inline]
    #[allow(clippy::needless_range_loop)]
    fn solve(&self, b: &Vector6<f64>) -> Vector6<f64> {
        let l = &self.l;
        let mut y = [0.0f64; 6];
        for i in 0..6 {
            let mut v = b[i];
            for k in 0..i {
                v -= l[i][k] * y[k];
            }
            y[i] = v / l[i][i];
        }
        for i in (0..6).rev() {
            let mut v = y[i];
            for k in i + 1..6 {
                v -= l[k][i] * y[k];
            }
            y[i] = v / l[i][i];
        }
        Vector6::from(y)
    }
}

/// A configuration drawn uniformly within the limits (continuous joints over +-pi).
pub(crate) fn random_within_limits(chain: &Chain, rng: &mut Rng, q: &mut [f64]) {
    for (v, d) in q.iter_mut().zip(&chain.dofs) {
        let (lo, hi) = d.range();
        *v = rng.uniform(lo, hi);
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
    let mut q = seed.to_vec();
    clamp_into(chain, &mut q);
    let mut best = (f64::INFINITY, f64::INFINITY, f64::INFINITY);
    let mut iterations = 0;
    let mut restarts = 0;
    // a target outside the ball every tip position lies in cannot be reached: one
    // attempt (for the closest configuration and its error), no restarts
    let (centre, radius) = chain.tip_reach();
    let beyond = (target.translation.vector - centre).norm() > radius + p.tol_position
        && p.mode != super::IkMode::Planar;
    let max_restarts = if beyond { 0 } else { p.max_restarts };
    loop {
        let (ok, pe, re, it) = attempt(chain, p, &sw, target, &mut q, None, data);
        iterations += it;
        let score = pe + re;
        if ok || score < best.0 {
            best = (score, pe, re);
            data.best.copy_from_slice(&q);
        }
        if ok {
            break;
        }
        let over_time = match (start, p.time_budget) {
            (Some(s), Some(b)) => s.elapsed().as_secs_f64() >= b,
            _ => false,
        };
        if restarts >= max_restarts || over_time {
            break;
        }
        restarts += 1;
        random_within_limits(chain, &mut rng, &mut q);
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
    }
}

/// Convenience: [`solve`] with fresh scratch.
pub fn solve_pose(chain: &Chain, p: &IkParams, target: &Pose, seed: &[f64]) -> IkResult {
    let mut data = IkData::new(chain);
    solve(chain, p, target, seed, &mut data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn chol6_solves_like_nalgebra_and_rejects_indefinite_matrices() {
        let mut rng = Rng::new(5);
        for _ in 0..200 {
            let j = nalgebra::Matrix6x4::<f64>::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            let a = j * j.transpose() + Matrix6::identity() * rng.uniform(1e-6, 1.0);
            let b = Vector6::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            let ours = Chol6::factor(&a).expect("positive definite").solve(&b);
            let theirs = a.cholesky().unwrap().solve(&b);
            let rel = (ours - theirs).norm() / theirs.norm();
            assert!(rel < 1e-9, "{rel}");
            assert!((a * ours - b).norm() < 1e-9 * (1.0 + a.norm() * ours.norm()));
        }
        let mut bad = Matrix6::<f64>::identity();
        bad[(3, 3)] = -1.0;
        assert!(Chol6::factor(&bad).is_none());
        bad[(3, 3)] = f64::NAN;
        assert!(Chol6::factor(&bad).is_none());
        // singular: a rank-5 matrix
        let mut sing = Matrix6::<f64>::identity();
        sing[(5, 5)] = 0.0;
        assert!(Chol6::factor(&sing).is_none());
    }
}

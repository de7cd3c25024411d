//! One Levenberg–Marquardt attempt, written once over [`Real`]: on one f64 (every
//! single-pose solve, the search, the scalar tracker) or on eight grasps side by side
//! in f64 lanes (the lane tracker, `lanes.rs`). Each lane takes exactly the scalar
//! attempt's operations, so a lane's result has the scalar result's bits: a backend
//! changes who computes, never what is computed.
//!
//! Lanes finish at different iterations; a finished lane keeps its `q` (its FK is
//! recomputed with the others and gives the same frames). The one case only the
//! scalar code handles, a rotation error within 1e-7 of a half turn, makes a lane
//! *bail*: its result is void and its caller redoes it in f64.

use super::IkParams;
use crate::math::real::{F64x8, Mask, Real};
use crate::robot::{Chain, DofKind, Frame};

/// [`Real`] with the IK's one scalar-only case.
pub(crate) trait LmReal: Real {
    /// The rotation vector (rad) of `r`, and the lanes whose rotation is within 1e-7
    /// of a half turn and were not computed (never set for f64, which computes them).
    fn rot_log(r: &[[Self; 3]; 3]) -> ([Self; 3], Self::Mask);
}

impl LmReal for f64 {
    #[inline(always)]
    fn rot_log(r: &[[f64; 3]; 3]) -> ([f64; 3], bool) {
        let (v, near_pi) = rot_log_core(r);
        if !near_pi {
            return (v, false);
        }
        let m = nalgebra::Matrix3::from_fn(|i, j| r[i][j]);
        let a = nalgebra::Rotation3::from_matrix_unchecked(m).scaled_axis();
        ([a.x, a.y, a.z], false)
    }
}

impl LmReal for F64x8 {
    #[inline(always)]
    fn rot_log(r: &[[F64x8; 3]; 3]) -> ([F64x8; 3], crate::math::real::M8) {
        rot_log_core(r)
    }
}

/// The log of a rotation matrix, accurate near 0; lanes within 1e-7 of a half turn
/// flagged (their value is not the log).
#[inline(always)]
fn rot_log_core<T: Real>(r: &[[T; 3]; 3]) -> ([T; 3], T::Mask) {
    let k = T::splat;
    let h = k(0.5);
    let v = [
        (r[2][1] - r[1][2]) * h,
        (r[0][2] - r[2][0]) * h,
        (r[1][0] - r[0][1]) * h,
    ];
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let c = h * (r[0][0] + r[1][1] + r[2][2] - k(1.0));
    let small = s.lt(k(1e-7));
    // theta / sin(theta) = 1 + O(theta^2) near 0
    let f = angle(s, c) / s;
    let out = v.map(|x| T::select(small, x, x * f));
    (out, small & !c.gt(k(0.0)))
}

/// `atan2(s, c)` for `s > 0`: in (0, pi).
#[inline(always)]
fn angle<T: Real>(s: T, c: T) -> T {
    let k = T::splat;
    let pos = c.gt(k(0.0));
    // both arguments finite and >= 0: atan(s / c) below a quarter turn, else a quarter
    // turn plus atan(-c / s)
    let a = atan_nonneg(T::select(pos, s / c, -c / s));
    T::select(pos, a, k(std::f64::consts::FRAC_PI_2) + a)
}

/// `atan(x)` for `x >= 0` (Cephes' `atan`: three ranges, a 4/5 rational, within a
/// couple of ulps).
#[inline(always)]
#[allow(clippy::excessive_precision)] // Cephes' constants, digits as published
pub(crate) fn atan_nonneg<T: Real>(x: T) -> T {
    const MOREBITS: f64 = 6.123_233_995_736_765_886_130e-17;
    let k = T::splat;
    let big = x.gt(k(2.414_213_562_373_095_048_80));
    let mid = !big & x.gt(k(0.66));
    let xr = T::select(
        big,
        -(k(1.0) / x),
        T::select(mid, (x - k(1.0)) / (x + k(1.0)), x),
    );
    let y0 = T::select(
        big,
        k(std::f64::consts::FRAC_PI_2),
        T::select(mid, k(std::f64::consts::FRAC_PI_4), k(0.0)),
    );
    let more = T::select(big, k(MOREBITS), T::select(mid, k(0.5 * MOREBITS), k(0.0)));
    let z = xr * xr;
    let p = (((k(-8.750_608_600_031_904_122_785e-1) * z + k(-1.615_753_718_733_365_076_637e1))
        * z
        + k(-7.500_855_792_314_704_667_340e1))
        * z
        + k(-1.228_866_684_490_136_173_410e2))
        * z
        + k(-6.485_021_904_942_025_371_773e1);
    let q = ((((z + k(2.485_846_490_142_306_297_962e1)) * z + k(1.650_270_098_316_988_542_046e2))
        * z
        + k(4.328_810_604_912_902_668_951e2))
        * z
        + k(4.853_903_996_359_136_964_868e2))
        * z
        + k(1.945_506_571_482_613_964_425e2);
    let z = z * p / q;
    let z = xr * z + xr + more;
    y0 + z
}

/// Task error `target - current` (base frame) weighted by `sw`, with the unweighted
/// position and rotation error norms on the constrained axes, and the lanes that bail.
#[inline(always)]
pub(crate) fn task_error<T: LmReal>(
    target: &Frame<T>,
    cur: &Frame<T>,
    sw: &[f64; 6],
) -> ([T; 6], T, T, T::Mask) {
    let k = T::splat;
    let ep: [T; 3] = std::array::from_fn(|i| target.t[i] - cur.t[i]);
    let (a, b) = (&target.r, &cur.r);
    let r: [[T; 3]; 3] = std::array::from_fn(|i| {
        std::array::from_fn(|j| a[i][0] * b[j][0] + a[i][1] * b[j][1] + a[i][2] * b[j][2])
    });
    let (er, bail) = T::rot_log(&r);
    let mut e = [k(0.0); 6];
    let (mut pe, mut re) = (k(0.0), k(0.0));
    for i in 0..3 {
        if sw[i] > 0.0 {
            pe = pe + ep[i] * ep[i];
            e[i] = k(sw[i]) * ep[i];
        }
        if sw[i + 3] > 0.0 {
            re = re + er[i] * er[i];
            e[i + 3] = k(sw[i + 3]) * er[i];
        }
    }
    (e, pe.sqrt(), re.sqrt(), bail)
}

/// Converged: both errors finite and within tolerance (a NaN never converges).
#[inline(always)]
fn within<T: Real>(pe: T, re: T, p: &IkParams) -> T::Mask {
    pe.is_finite()
        & re.is_finite()
        & pe.le(T::splat(p.tol_position))
        & re.le(T::splat(p.tol_rotation))
}

/// The Cholesky factor `L` (`A = L L^T`) of a symmetric 6 x 6 matrix, and the lanes
/// where it is positive definite and finite.
#[inline(always)]
#[allow(clippy::needless_range_loop)] // the textbook recurrence, index for index
pub(crate) fn chol6<T: Real>(a: &[[T; 6]; 6]) -> ([[T; 6]; 6], T::Mask) {
    let k = T::splat;
    let mut l = [[k(0.0); 6]; 6];
    let mut ok = T::Mask::splat(true);
    for j in 0..6 {
        let mut d = a[j][j];
        for m in 0..j {
            d = d - l[j][m] * l[j][m];
        }
        ok = ok & d.gt(k(0.0)) & d.is_finite();
        let ljj = d.sqrt();
        l[j][j] = ljj;
        let inv = k(1.0) / ljj;
        for i in j + 1..6 {
            let mut v = a[i][j];
            for m in 0..j {
                v = v - l[i][m] * l[j][m];
            }
            l[i][j] = v * inv;
        }
    }
    (l, ok)
}

/// `A^-1 b` from `A`'s factor.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
pub(crate) fn chol6_solve<T: Real>(l: &[[T; 6]; 6], b: &[T; 6]) -> [T; 6] {
    let mut y = *b;
    for i in 0..6 {
        let mut v = b[i];
        for m in 0..i {
            v = v - l[i][m] * y[m];
        }
        y[i] = v / l[i][i];
    }
    for i in (0..6).rev() {
        let mut v = y[i];
        for m in i + 1..6 {
            v = v - l[m][i] * y[m];
        }
        y[i] = v / l[i][i];
    }
    y
}

/// `a . b` over six, left to right.
#[inline(always)]
fn dot<T: Real>(a: &[T; 6], b: &[T; 6]) -> T {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3] + a[4] * b[4] + a[5] * b[5]
}

/// `|e|^2`.
#[inline(always)]
fn norm2<T: Real>(e: &[T; 6]) -> T {
    dot(e, e)
}

/// Scratch of one attempt: frames, Jacobian columns, steps.
#[derive(Debug, Clone)]
pub(crate) struct LmScratch<T> {
    /// `base_from_moving(i)` of the last FK: of the attempt's final `q` once it returns.
    pub frames: Vec<Frame<T>>,
    jac: Vec<[T; 6]>,
    dq: Vec<T>,
    z: Vec<T>,
    accepted: Vec<T>,
}

impl<T: Real> LmScratch<T> {
    pub fn new(chain: &Chain) -> Self {
        let n = chain.dof();
        let zero = T::splat(0.0);
        let frame = Frame::splat(&crate::robot::Pose::identity());
        LmScratch {
            frames: vec![frame; n],
            jac: vec![[zero; 6]; n],
            dq: vec![zero; n],
            z: vec![zero; n],
            accepted: vec![zero; n],
        }
    }
}

/// What one attempt gave, per lane.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Attempt<T: Real> {
    pub converged: T::Mask,
    /// Lanes that met the scalar-only case: redo them in f64.
    pub bail: T::Mask,
    /// Position (m) and rotation (rad) error at the end.
    pub pe: T,
    pub re: T,
    /// Iterations the attempt reports (as the scalar solver always has: the index of
    /// the converging iteration, one past a failing one).
    pub reported: T,
    /// Loop iterations run (FK evaluations at their start); a statistic.
    pub iterations: T,
}

impl<T: Real> Attempt<T> {
    #[inline(always)]
    fn finish(&mut self, m: T::Mask, conv: bool, pe: T, re: T, it: usize) {
        if conv {
            self.converged = self.converged | m;
        }
        self.pe = T::select(m, pe, self.pe);
        self.re = T::select(m, re, self.re);
        self.reported = T::select(m, T::splat(it as f64), self.reported);
    }
}

/// One LM attempt from `q` (in place) towards `base_from_tip = target`, in the lanes
/// of `live` (the others' `q` is left as it is). With `ns` (tracking): strict
/// acceptance, a step that raises the error is taken back and the damping multiplier
/// grows tenfold, and joint-limit avoidance in the first step. Without (single-pose
/// solves): every step taken, stop when the error stalls. `frozen`: a joint that
/// must not move.
#[inline(always)]
#[allow(clippy::too_many_arguments, clippy::needless_range_loop)]
pub(crate) fn attempt<T: LmReal>(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    target: &Frame<T>,
    q: &mut [T],
    ns: Option<Nullspace>,
    frozen: Option<usize>,
    s: &mut LmScratch<T>,
    live: T::Mask,
) -> Attempt<T> {
    let k = T::splat;
    let strict = ns.is_some();
    let mut active = live;
    let zero = k(0.0);
    let mut out = Attempt {
        converged: T::Mask::splat(false),
        bail: T::Mask::splat(false),
        pe: zero,
        re: zero,
        reported: zero,
        iterations: zero,
    };
    let mut mu = k(1.0);
    let mut stalls = zero;
    let mut accepted_e = k(f64::INFINITY);
    // mimic joints on the chain follow their sources (nothing to do on most arms)
    let coupled = chain.free_dofs() < chain.dof();
    if coupled {
        chain.couple(q);
    }
    s.accepted.copy_from_slice(q);
    for it in 0..p.max_iterations {
        out.iterations = T::select(active, out.iterations + k(1.0), out.iterations);
        chain.forward_frames(q, &mut s.frames);
        let mut tip = chain.tip_from_frames(&s.frames);
        let (mut e, mut pe, mut re, bail) = task_error(target, &tip, sw);
        let bail = active & bail;
        out.bail = out.bail | bail;
        active = active & !bail;
        let conv = active & within(pe, re, p);
        out.finish(conv, true, pe, re, it);
        active = active & !conv;
        if !active.any() {
            break;
        }
        let mut big_e = k(0.5) * norm2(&e);
        if !strict {
            let rising = big_e.gt(k(0.999) * accepted_e);
            stalls = T::select(rising, stalls + k(1.0), zero);
            let stop = active & stalls.gt(k(2.5));
            out.finish(stop, false, pe, re, it + 1);
            active = active & !stop;
            accepted_e = big_e;
        } else {
            let up = active & big_e.gt(accepted_e);
            if up.any() {
                // take the step back: the others' q is unchanged, so is their FK
                mu = T::select(up, mu * k(10.0), mu);
                for (qi, a) in q.iter_mut().zip(&s.accepted) {
                    *qi = T::select(up, *a, *qi);
                }
                chain.forward_frames(q, &mut s.frames);
                tip = chain.tip_from_frames(&s.frames);
                let bail;
                (e, pe, re, bail) = task_error(target, &tip, sw);
                let bail = up & bail;
                out.bail = out.bail | bail;
                active = active & !bail;
                let give_up = active & up & mu.gt(k(1e6));
                out.finish(give_up, false, pe, re, it + 1);
                active = active & !give_up;
                big_e = k(0.5) * norm2(&e);
            }
            let take = active & !up;
            accepted_e = T::select(take, big_e, accepted_e);
            for (a, qi) in s.accepted.iter_mut().zip(q.iter()) {
                *a = T::select(take, *qi, *a);
            }
            mu = T::select(take, (mu * k(0.1)).max(k(1.0)), mu);
        }
        if !active.any() {
            break;
        }
        // geometric Jacobian of the tip, rows scaled by the weights
        weighted_jacobian(chain, &s.frames, tip.t, sw, (frozen, coupled), &mut s.jac);
        let mut a = gram(&s.jac);
        let lambda = mu * (big_e + k(p.damping));
        for (d, row) in a.iter_mut().enumerate() {
            row[d] = row[d] + lambda;
        }
        let (l, ok) = chol6(&a);
        let singular = active & !ok;
        out.finish(singular, false, pe, re, it + 1);
        active = active & !singular;
        if !active.any() {
            break;
        }
        let y = chol6_solve(&l, &e);
        for (dq, col) in s.dq.iter_mut().zip(&s.jac) {
            *dq = dot(col, &y);
        }
        // redundancy: only in the first step of an attempt, so that the damped
        // projector's small leak into the task cannot keep it from converging
        if let Some(ns) = ns.filter(|_| it == 0) {
            let mut pushed = T::Mask::splat(false);
            for ((z, d), qi) in s.z.iter_mut().zip(&chain.dofs).zip(q.iter()) {
                *z = zero;
                if d.mimic.is_none()
                    && d.lower.is_finite()
                    && d.upper.is_finite()
                    && d.upper > d.lower
                {
                    let mid = 0.5 * (d.lower + d.upper);
                    let half = 0.5 * (d.upper - d.lower);
                    let u = (*qi - k(mid)) / k(half); // -1..1
                    let excess = u.abs() - k(0.8);
                    let on = excess.gt(zero);
                    let sign = T::select(u.lt(zero), k(-1.0), k(1.0));
                    let push = k(-ns.limit_gain) * k(5.0) * excess * sign * k(half);
                    *z = T::select(on, push, zero);
                    pushed = pushed | on;
                }
            }
            let pushed = pushed & active;
            if pushed.any() {
                let mut jz = [zero; 6];
                for (col, z) in s.jac.iter().zip(&s.z) {
                    for r in 0..6 {
                        jz[r] = jz[r] + col[r] * *z;
                    }
                }
                let y2 = chol6_solve(&l, &jz);
                for ((col, dq), z) in s.jac.iter().zip(s.dq.iter_mut()).zip(&s.z) {
                    let back = dot(col, &y2);
                    *dq = T::select(pushed, *dq + (*z - back), *dq);
                }
            }
        }
        let m = s.dq.iter().fold(zero, |m, v| m.max(v.abs()));
        let cap = k(p.max_iteration_step);
        let scale = T::select(m.gt(cap), cap / m, k(1.0));
        for ((qi, dq), d) in q.iter_mut().zip(&s.dq).zip(&chain.dofs) {
            *qi = T::select(active, (*qi + scale * *dq).clamp(d.lower, d.upper), *qi);
        }
        if coupled {
            chain.couple(q);
        }
    }
    if active.any() {
        // out of iterations
        chain.forward_frames(q, &mut s.frames);
        let tip = chain.tip_from_frames(&s.frames);
        let (_, pe, re, bail) = task_error(target, &tip, sw);
        let bail = active & bail;
        out.bail = out.bail | bail;
        active = active & !bail;
        let conv = active & within(pe, re, p);
        out.finish(conv, true, pe, re, p.max_iterations);
        out.finish(active & !conv, false, pe, re, p.max_iterations);
    }
    out
}

/// The geometric Jacobian of the tip at `pt` (base frame) from the chain's moving
/// `frames`, rows scaled by `sw`, into `jac` (one column per joint): a zero column for
/// the `frozen` joint and past the tip's moving frame; with `coupled`, each mimic
/// joint's column folded into its source's.
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn weighted_jacobian<T: LmReal>(
    chain: &Chain,
    frames: &[Frame<T>],
    pt: [T; 3],
    sw: &[f64; 6],
    (frozen, coupled): (Option<usize>, bool),
    jac: &mut [[T; 6]],
) {
    let k = T::splat;
    let zero = k(0.0);
    let tip_moving = chain.links[chain.tip_index()].moving;
    for (i, col) in jac.iter_mut().enumerate() {
        if tip_moving.is_none_or(|last| i > last) || frozen == Some(i) {
            *col = [zero; 6];
            continue;
        }
        let m = &frames[i];
        let z = [m.r[0][2], m.r[1][2], m.r[2][2]];
        let (v, w) = match chain.dofs[i].kind {
            DofKind::Revolute => {
                let d = [pt[0] - m.t[0], pt[1] - m.t[1], pt[2] - m.t[2]];
                (
                    [
                        z[1] * d[2] - z[2] * d[1],
                        z[2] * d[0] - z[0] * d[2],
                        z[0] * d[1] - z[1] * d[0],
                    ],
                    z,
                )
            }
            DofKind::Prismatic => (z, [zero; 3]),
        };
        *col = [
            k(sw[0]) * v[0],
            k(sw[1]) * v[1],
            k(sw[2]) * v[2],
            k(sw[3]) * w[0],
            k(sw[4]) * w[1],
            k(sw[5]) * w[2],
        ];
    }
    if coupled {
        // a mimic joint moves with its source: its column belongs to the source's
        for (i, d) in chain.dofs.iter().enumerate() {
            if let Some(m) = d.mimic {
                let c = jac[i];
                jac[i] = [zero; 6];
                if frozen != Some(m.source) {
                    for (x, y) in jac[m.source].iter_mut().zip(c) {
                        *x = *x + k(m.multiplier) * y;
                    }
                }
            }
        }
    }
}

/// `J^T J` of the columns `jac` (6 x 6, symmetric).
#[inline(always)]
#[allow(clippy::needless_range_loop)]
fn gram<T: LmReal>(jac: &[[T; 6]]) -> [[T; 6]; 6] {
    let zero = T::splat(0.0);
    let mut a = [[zero; 6]; 6];
    for col in jac {
        for r in 0..6 {
            for c in r..6 {
                a[r][c] = a[r][c] + col[r] * col[c];
            }
        }
    }
    for r in 0..6 {
        for c in 0..r {
            a[r][c] = a[c][r];
        }
    }
    a
}

/// Null-space objective for trajectories: keep off the joint limits. It acts only in
/// the outer tenth of each joint's range (`|u| > 0.8`, `u` = -1..1 across the range),
/// so elsewhere the step stays the minimum-norm LM step from the seed (and the damped
/// projector's small leak into the task costs no extra iteration).
#[derive(Debug, Clone, Copy)]
pub(crate) struct Nullspace {
    pub limit_gain: f64,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    #[test]
    fn atan_and_angle_match_std_within_a_few_ulps() {
        let mut worst = 0.0f64;
        let mut rng = Rng::new(11);
        for i in 0..200_000 {
            let x = if i % 2 == 0 {
                rng.uniform(0.0, 4.0)
            } else {
                10f64.powf(rng.uniform(-12.0, 12.0))
            };
            let got = atan_nonneg(x);
            let want = x.atan();
            worst = worst.max((got - want).abs() / want.abs().max(1e-300));
        }
        assert!(worst < 4e-16, "atan worst relative error {worst}");
        let mut worst = 0.0f64;
        for _ in 0..100_000 {
            let t = rng.uniform(1e-7, std::f64::consts::PI - 1e-9);
            let (s, c) = t.sin_cos();
            worst = worst.max((angle(s, c) - s.atan2(c)).abs());
        }
        assert!(worst < 5e-16, "angle worst error {worst}");
        assert_eq!(angle(1.0, 0.0), std::f64::consts::FRAC_PI_2);
    }

    #[test]
    fn chol6_solves_like_nalgebra_and_rejects_indefinite_matrices() {
        let mut rng = Rng::new(5);
        let arr = |m: &nalgebra::Matrix6<f64>| {
            std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]))
        };
        for _ in 0..200 {
            let j = nalgebra::Matrix6x4::<f64>::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            let a = j * j.transpose() + nalgebra::Matrix6::identity() * rng.uniform(1e-6, 1.0);
            let b = nalgebra::Vector6::from_fn(|_, _| rng.uniform(-1.0, 1.0));
            let (l, ok) = chol6(&arr(&a));
            assert!(ok);
            let ours = nalgebra::Vector6::from(chol6_solve(&l, &b.into()));
            let theirs = a.cholesky().unwrap().solve(&b);
            let rel = (ours - theirs).norm() / theirs.norm();
            assert!(rel < 1e-9, "{rel}");
        }
        let mut bad = nalgebra::Matrix6::<f64>::identity();
        bad[(3, 3)] = -1.0;
        assert!(!chol6(&arr(&bad)).1);
        bad[(3, 3)] = f64::NAN;
        assert!(!chol6(&arr(&bad)).1);
        let mut sing = nalgebra::Matrix6::<f64>::identity();
        sing[(5, 5)] = 0.0;
        assert!(!chol6(&arr(&sing)).1);
    }

    #[test]
    fn the_log_near_a_half_turn_is_left_to_f64() {
        let r = nalgebra::Rotation3::from_axis_angle(
            &nalgebra::Vector3::x_axis(),
            std::f64::consts::PI,
        );
        let m = r.matrix();
        let a: [[f64; 3]; 3] = std::array::from_fn(|i| std::array::from_fn(|j| m[(i, j)]));
        let (v, bail) = <f64 as LmReal>::rot_log(&a);
        assert!(
            !bail && (v[0].abs() - std::f64::consts::PI).abs() < 1e-9,
            "{v:?}"
        );
        let lanes: [[F64x8; 3]; 3] = a.map(|row| row.map(F64x8::splat));
        let (_, bail) = <F64x8 as LmReal>::rot_log(&lanes);
        assert!((0..8).all(|i| bail.lane(i)));
    }
}

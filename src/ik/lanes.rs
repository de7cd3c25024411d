//! Trajectory tracking for up to [`LANES`] grasps at once, side by side in f64 vector
//! lanes (AVX-512, AVX2 or portable code, chosen at run time).
//!
//! Every sample of every lane starts as the scalar tracker's first try does (the
//! prediction from the last two samples, one strict LM attempt with joint-limit
//! avoidance), in one [`super::lm::attempt`] over all lanes. A lane whose try
//! converged within the continuity bound takes it; any other lane (not converged, a
//! jump, a rotation error near a half turn) gives that sample to the scalar tracker,
//! which tries it again from the start and then in sub-steps, exactly as
//! [`super::follow`] does. The lane attempt computes the scalar one's bits, so each
//! lane's path is the path [`super::follow`] gives, bit for bit.

use super::IkParams;
use super::data::{IkData, sqrt_weights};
use super::follow::{TrajectoryFailure, TrajectoryResult, predict, track};
use super::lm::Nullspace;
use super::lm::{self, LmScratch};
use crate::math::Isa;
use crate::math::isa::on_isa;
use crate::math::real::{F64x8, LANES, M8, Mask, Real};
use crate::robot::{Chain, Frame, Pose};

/// Takes lane `l`'s moving frames (`base_from_moving`) at sample `k` once solved:
/// `(l, k, frames)`.
pub type LaneSink<'a> = &'a mut dyn FnMut(usize, usize, Moving<'_>);

/// A lane's moving frames (`base_from_moving`) at one sample, as a [`LaneSink`] gets
/// them: as poses (the first sample, and samples the scalar tracker took), or as lane
/// `l` of the frames the lanes computed side by side (not copied out first). Either
/// way frame `m` is the same numbers.
#[derive(Debug, Clone, Copy)]
pub enum Moving<'a> {
    Poses(&'a [Pose]),
    Lane(&'a [Frame<F64x8>], usize),
}

impl Moving<'_> {
    /// Number of frames.
    pub fn len(&self) -> usize {
        match self {
            Moving::Poses(p) => p.len(),
            Moving::Lane(f, _) => f.len(),
        }
    }

    /// True when there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// Frame `m` as a pose.
    #[inline]
    pub fn pose(&self, m: usize) -> Pose {
        match self {
            Moving::Poses(p) => p[m],
            Moving::Lane(f, l) => f[m].lane(*l),
        }
    }

    /// Frame `m` packed in f32: what [`crate::batch::PackedPose::from_pose`] gives for
    /// [`Moving::pose`], read straight from the lane.
    #[inline]
    pub fn packed(&self, m: usize) -> crate::batch::PackedPose {
        match self {
            Moving::Poses(p) => crate::batch::PackedPose::from_pose(&p[m]),
            Moving::Lane(f, l) => {
                let (f, l) = (&f[m], *l);
                let row = |i: usize| {
                    [
                        f.r[i][0].0[l] as f32,
                        f.r[i][1].0[l] as f32,
                        f.r[i][2].0[l] as f32,
                        f.t[i].0[l] as f32,
                    ]
                };
                crate::batch::PackedPose {
                    rows: [row(0), row(1), row(2)],
                }
            }
        }
    }

    /// Every frame as a pose.
    pub fn to_poses(&self) -> Vec<Pose> {
        (0..self.len()).map(|m| self.pose(m)).collect()
    }
}

/// [`super::follow_with`] for each lane `l`: the trajectory `targets[l]` from the
/// first-pose solution `q0[l]`, at most [`LANES`] lanes, all of one length (other
/// groups are followed one by one). The sink sees each lane's samples in order.
pub fn follow_lanes(
    chain: &Chain,
    p: &IkParams,
    targets: &[&[Pose]],
    q0: &[&[f64]],
    data: &mut IkData,
    sink: Option<LaneSink>,
) -> Vec<TrajectoryResult> {
    follow_lanes_on(Isa::detect(), chain, p, targets, q0, data, sink)
}

/// [`follow_lanes`] on instruction set `isa` (portable code where the CPU lacks it):
/// every one computes the same bits.
pub fn follow_lanes_on(
    isa: Isa,
    chain: &Chain,
    p: &IkParams,
    targets: &[&[Pose]],
    q0: &[&[f64]],
    data: &mut IkData,
    mut sink: Option<LaneSink>,
) -> Vec<TrajectoryResult> {
    let steps = targets.first().map_or(0, |t| t.len());
    let uniform = targets.len() == q0.len()
        && targets.len() <= LANES
        && targets.iter().all(|t| t.len() == steps);
    if !uniform || targets.len() < 2 {
        return targets
            .iter()
            .zip(q0)
            .enumerate()
            .map(|(l, (t, q))| match sink.as_deref_mut() {
                Some(sink) => {
                    let mut one = |k: usize, m: &[Pose]| sink(l, k, Moving::Poses(m));
                    super::follow_with(chain, p, t, q, data, Some(&mut one))
                }
                None => super::follow_with(chain, p, t, q, data, None),
            })
            .collect();
    }
    on_isa!(isa, follow_impl(
        chain: &Chain,
        p: &IkParams,
        targets: &[&[Pose]],
        q0: &[&[f64]],
        data: &mut IkData,
        sink: Option<LaneSink>,
    ) -> Vec<TrajectoryResult>)
}

#[inline(always)]
fn follow_impl(
    chain: &Chain,
    p: &IkParams,
    targets: &[&[Pose]],
    q0: &[&[f64]],
    data: &mut IkData,
    mut sink: Option<LaneSink>,
) -> Vec<TrajectoryResult> {
    let n = chain.dof();
    let lanes = targets.len();
    let steps = targets[0].len();
    let sw = sqrt_weights(p);
    let mut outs: Vec<Vec<f64>> = q0
        .iter()
        .map(|q| {
            let mut v = Vec::with_capacity(steps * n);
            v.extend_from_slice(q);
            v
        })
        .collect();
    let mut failed: Vec<Option<TrajectoryFailure>> = vec![None; lanes];
    if let Some(sink) = sink.as_deref_mut()
        && steps > 0
    {
        for (l, q) in q0.iter().enumerate() {
            chain.forward_moving(q, &mut data.chain);
            sink(l, 0, Moving::Poses(&data.chain.moving));
        }
    }
    let mut s = data
        .lanes
        .take()
        .unwrap_or_else(|| Box::new(LmScratch::new(chain)));
    let mut q = vec![F64x8::splat(0.0); n];
    let mut q_prev = vec![0.0; n];
    let mut q_pred = vec![0.0; n];
    let mut q_one = vec![0.0; n];
    let ns = Nullspace {
        limit_gain: p.nullspace_limit_gain,
    };
    for k in 1..steps {
        let mut live = [false; LANES];
        let Some(first) = (0..lanes).find(|&l| failed[l].is_none()) else {
            break;
        };
        // idle lanes repeat the first live one's problem (computed, not used)
        let mut target = Frame::<F64x8>::splat(&targets[first][k]);
        for l in 0..LANES {
            let src = if l < lanes && failed[l].is_none() {
                live[l] = true;
                l
            } else {
                first
            };
            if src != first {
                target.set_lane(l, &targets[src][k]);
            }
            predict(chain, &outs[src], k, &mut q_pred);
            for (qi, v) in q.iter_mut().zip(&q_pred) {
                qi.set_lane(l, *v);
            }
        }
        let r = lm::attempt::<F64x8>(
            chain,
            p,
            &sw,
            &target,
            &mut q,
            Some(ns),
            data.frozen,
            &mut s,
            M8::from_bools(live),
        );
        for l in (0..lanes).filter(|&l| live[l]) {
            data.iterations += r.iterations.lane(l) as u64;
            let prev = &outs[l][(k - 1) * n..k * n];
            let step = q
                .iter()
                .zip(prev)
                .map(|(a, b)| (a.lane(l) - b).abs())
                .fold(0.0, |m, x| if x > m { x } else { m });
            let taken = r.converged.lane(l) && !r.bail.lane(l) && step <= p.max_joint_step;
            if taken {
                outs[l].extend(q.iter().map(|v| v.lane(l)));
                if let Some(sink) = sink.as_deref_mut() {
                    sink(l, k, Moving::Lane(&s.frames, l));
                }
            } else {
                // the scalar tracker takes this sample from its start
                q_prev.copy_from_slice(prev);
                predict(chain, &outs[l], k, &mut q_pred);
                if let Some(reason) = track(
                    chain,
                    p,
                    &sw,
                    &targets[l][k - 1],
                    &targets[l][k],
                    &q_prev,
                    &q_pred,
                    &mut q_one,
                    data,
                ) {
                    failed[l] = Some(TrajectoryFailure { step: k, reason });
                    continue;
                }
                outs[l].extend_from_slice(&q_one);
                if let Some(sink) = sink.as_deref_mut() {
                    sink(l, k, Moving::Poses(&data.chain.moving));
                }
            }
        }
    }
    data.lanes = Some(s);
    outs.into_iter()
        .zip(failed)
        .map(|(q, f)| match f {
            Some(f) => Err(f),
            None => Ok(q),
        })
        .collect()
}

/// Single-pose LM attempts towards `target` from each of `starts` (sample-major, one
/// start of `chain.dof() > 0` joints each, at most [`LANES`]) side by side, as
/// [`super::solve`]'s restarts take them (no null-space step, every step taken):
/// each start's `q` is replaced by its attempt's end, and its (converged, position
/// error, rotation error, reported iterations) is the scalar attempt's, bit for bit.
pub(crate) fn attempts(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    target: &Pose,
    starts: &mut [f64],
    data: &mut IkData,
) -> Vec<(bool, f64, f64, usize)> {
    on_isa!(Isa::detect(), attempts_impl(
        chain: &Chain,
        p: &IkParams,
        sw: &[f64; 6],
        target: &Pose,
        starts: &mut [f64],
        data: &mut IkData,
    ) -> Vec<(bool, f64, f64, usize)>)
}

#[inline(always)]
fn attempts_impl(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    target: &Pose,
    starts: &mut [f64],
    data: &mut IkData,
) -> Vec<(bool, f64, f64, usize)> {
    let n = chain.dof();
    let count = starts.len() / n;
    // idle lanes repeat the first start (computed, not used)
    let mut q: Vec<F64x8> = (0..chain.dof())
        .map(|i| F64x8(std::array::from_fn(|l| starts[l.min(count - 1) * n + i])))
        .collect();
    let r = single_pose_attempt(chain, p, sw, &Frame::splat(target), &mut q, count, data);
    (0..count)
        .map(|l| {
            let q_l = &mut starts[l * n..(l + 1) * n];
            if r.bail.lane(l) {
                // a rotation error near a half turn: the scalar attempt, from the start
                return super::data::attempt(chain, p, sw, target, q_l, None, data);
            }
            data.iterations += r.iterations.lane(l) as u64;
            for (v, lane) in q_l.iter_mut().zip(&q) {
                *v = lane.lane(l);
            }
            (
                r.converged.lane(l),
                r.pe.lane(l),
                r.re.lane(l),
                r.reported.lane(l) as usize,
            )
        })
        .collect()
}

/// One single-pose LM attempt (no null-space step, as [`super::solve`] takes them)
/// towards `target` from `q` (in place) in lanes `0..count`, on the lane scratch
/// `data` keeps.
#[inline(always)]
fn single_pose_attempt(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    target: &Frame<F64x8>,
    q: &mut [F64x8],
    count: usize,
    data: &mut IkData,
) -> lm::Attempt<F64x8> {
    let mut s = data
        .lanes
        .take()
        .unwrap_or_else(|| Box::new(LmScratch::new(chain)));
    let live: [bool; LANES] = std::array::from_fn(|l| l < count);
    let r = lm::attempt::<F64x8>(
        chain,
        p,
        sw,
        target,
        q,
        None,
        data.frozen,
        &mut s,
        M8::from_bools(live),
    );
    data.lanes = Some(s);
    r
}

/// The first LM attempt of [`super::solve`] from `seed` towards each of `targets` (at
/// most [`LANES`], one per lane), side by side: per target, its joints when that
/// attempt converged (the scalar attempt's bits, so the solve would end there with
/// them), else `None` (the caller then runs the whole solve, restarts and all).
pub(crate) fn seed_attempts(
    chain: &Chain,
    p: &IkParams,
    targets: &[&Pose],
    seed: &[f64],
    data: &mut IkData,
) -> Vec<Option<Vec<f64>>> {
    on_isa!(Isa::detect(), seed_attempts_impl(
        chain: &Chain,
        p: &IkParams,
        targets: &[&Pose],
        seed: &[f64],
        data: &mut IkData,
    ) -> Vec<Option<Vec<f64>>>)
}

#[inline(always)]
fn seed_attempts_impl(
    chain: &Chain,
    p: &IkParams,
    targets: &[&Pose],
    seed: &[f64],
    data: &mut IkData,
) -> Vec<Option<Vec<f64>>> {
    let count = targets.len().min(LANES);
    if count == 0 || chain.dof() == 0 {
        return vec![None; targets.len()];
    }
    let sw = sqrt_weights(p);
    // the seed clamped into the limits, as `solve` starts from it
    let mut q: Vec<F64x8> = seed
        .iter()
        .zip(&chain.dofs)
        .map(|(v, d)| F64x8::splat(v.clamp(d.lower, d.upper)))
        .collect();
    // idle lanes repeat the first target (computed, not used)
    let mut target = Frame::<F64x8>::splat(targets[0]);
    for (l, t) in targets.iter().enumerate().take(count).skip(1) {
        target.set_lane(l, t);
    }
    let r = single_pose_attempt(chain, p, &sw, &target, &mut q, count, data);
    (0..targets.len())
        .map(|l| {
            // a rotation error near a half turn, or not converged: the whole solve
            let done = l < count && r.converged.lane(l) && !r.bail.lane(l);
            done.then(|| {
                data.iterations += r.iterations.lane(l) as u64;
                q.iter().map(|v| v.lane(l)).collect()
            })
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    use crate::ik::analytic::tests::panda;

    #[test]
    fn seed_attempts_settle_what_the_scalar_first_attempt_settles_bit_for_bit() {
        let chain = panda();
        let p = IkParams::default();
        let sw = sqrt_weights(&p);
        let seed = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785];
        let mut data = IkData::new(&chain);
        // reachable poses near the seed and far from it (some need restarts), one out
        // of reach, one a half turn from the seed's hand (the lanes bail there)
        let mut rng = crate::rng::Rng::new(3);
        let mut targets: Vec<Pose> = (0..6)
            .map(|i| {
                let spread = if i < 3 { 0.2 } else { 2.5 };
                let q: Vec<f64> = seed
                    .iter()
                    .zip(&chain.dofs)
                    .map(|(s, d)| (s + rng.uniform(-spread, spread)).clamp(d.lower, d.upper))
                    .collect();
                chain.tip_pose(&q)
            })
            .collect();
        targets.push(Pose::translation(2.0, 0.0, 0.5));
        let mut flipped = chain.tip_pose(&seed);
        flipped.rotation *= nalgebra::Rotation3::from_euler_angles(0.0, 0.0, 3.1);
        targets.push(flipped);
        let refs: Vec<&Pose> = targets.iter().collect();
        let lanes = seed_attempts(&chain, &p, &refs, &seed, &mut data);
        let (mut settled, mut left) = (0, 0);
        for (t, got) in targets.iter().zip(&lanes) {
            let mut q = seed.to_vec();
            let (ok, ..) = super::super::data::attempt(&chain, &p, &sw, t, &mut q, None, &mut data);
            match got {
                Some(g) => {
                    assert!(ok, "settled in lanes, not alone");
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(g), bits(&q));
                    settled += 1;
                }
                None => left += 1,
            }
        }
        assert!(settled >= 3 && left >= 2, "{settled} settled, {left} left");
        // and a lane whose joints were one bit off would be seen
        let mut q = seed.to_vec();
        super::super::data::attempt(&chain, &p, &sw, &targets[0], &mut q, None, &mut data);
        let mut off = lanes[0].clone().unwrap();
        off[2] = f64::from_bits(off[2].to_bits() + 1);
        assert_ne!(off, q);
    }
}

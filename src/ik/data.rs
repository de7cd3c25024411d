//! Per-thread IK scratch ([`IkData`]) and the one f64 LM attempt everything else
//! runs: the layer below single-pose solves, tracking and the search.

use nalgebra::Vector6;

use super::IkParams;
use super::lm::Nullspace;
use crate::rng::Rng;
use crate::robot::{Chain, ChainData, Frame, Pose};

/// Per-thread IK scratch for one chain.
#[derive(Debug, Clone)]
pub struct IkData {
    pub(crate) chain: ChainData,
    pub(crate) lm: super::lm::LmScratch<f64>,
    /// The lane tracker's scratch, made the first time it runs.
    pub(crate) lanes: Option<Box<super::lm::LmScratch<crate::math::real::F64x8>>>,
    pub(crate) best: Vec<f64>,
    /// A joint the LM must not move (the search fixes the redundant joint); `None`
    /// outside the search.
    pub(crate) frozen: Option<usize>,
    /// LM iterations (FK evaluations) run with this scratch so far; a statistic.
    pub iterations: u64,
    /// The chain's closed-form IK, when it has one ([`super::PandaIk::detect`]); found
    /// the first time the search or the reach bound needs it.
    pub(crate) closed_form: Option<Option<super::PandaIk>>,
    /// The chain as a planar 3-joint arm, when it is one ([`super::PlanarIk::detect`]);
    /// found the first time the branch search or the reach bound asks
    /// ([`IkData::planar_arm`]).
    pub(crate) planar: Option<Option<super::PlanarIk>>,
}

impl IkData {
    /// Scratch sized for `chain`.
    pub fn new(chain: &Chain) -> Self {
        let n = chain.dof();
        Self {
            chain: chain.data(),
            lm: super::lm::LmScratch::new(chain),
            lanes: None,
            best: vec![0.0; n],
            frozen: None,
            iterations: 0,
            closed_form: None,
            planar: None,
        }
    }

    /// Scratch with the chain's closed forms looked for up front (about 80 µs on the
    /// Panda): clones of it, one per thread, then never look again.
    pub fn with_closed_form(chain: &Chain) -> Self {
        let mut data = Self::new(chain);
        data.closed_form = Some(super::PandaIk::detect(chain));
        data.planar = Some(super::PlanarIk::detect(chain));
        data
    }

    /// The chain's planar closed form, looked for the first time it is asked.
    pub(crate) fn planar_arm(&mut self, chain: &Chain) -> Option<super::PlanarIk> {
        *self
            .planar
            .get_or_insert_with(|| super::PlanarIk::detect(chain))
    }
}

/// Task error `target - current` in the base frame, weighted by `sw` (square roots of
/// the weights), with the unweighted position and rotation error norms on the
/// constrained axes (the LM step's own, [`super::lm::task_error`]).
pub(crate) fn task_error(target: &Pose, cur: &Pose, sw: &[f64; 6]) -> (Vector6<f64>, f64, f64) {
    let (e, pe, re, _) = super::lm::task_error(&Frame::splat(target), &Frame::splat(cur), sw);
    (Vector6::from(e), pe, re)
}

pub(crate) fn sqrt_weights(p: &IkParams) -> [f64; 6] {
    p.mode.weights().map(|w| w.max(0.0).sqrt())
}

/// One LM attempt from `q` (in place), in f64 ([`super::lm::attempt`]). Returns
/// (converged, position error, rotation error, iterations); `data.chain.moving` holds
/// the FK of the final `q`.
pub(crate) fn attempt(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    target: &Pose,
    q: &mut [f64],
    ns: Option<Nullspace>,
    data: &mut IkData,
) -> (bool, f64, f64, usize) {
    let r = super::lm::attempt::<f64>(
        chain,
        p,
        sw,
        &Frame::splat(target),
        q,
        ns,
        data.frozen,
        &mut data.lm,
        true,
    );
    data.iterations += r.iterations as u64;
    for (o, f) in data.chain.moving.iter_mut().zip(&data.lm.frames) {
        *o = f.lane(0);
    }
    (r.converged, r.pe, r.re, r.reported as usize)
}

/// A configuration drawn uniformly within the limits (continuous joints over +-pi).
pub(crate) fn random_within_limits(chain: &Chain, rng: &mut Rng, q: &mut [f64]) {
    for (v, d) in q.iter_mut().zip(&chain.dofs) {
        let (lo, hi) = d.range();
        *v = rng.uniform(lo, hi);
    }
}

/// [`super::PlanarIk::solution_bound`] for `target` where the task is planar (x, y and yaw
/// constrained, the rest free) and the chain such an arm (found once per scratch);
/// `None` otherwise.
pub(crate) fn planar_solution_bound(
    chain: &Chain,
    p: &IkParams,
    target: &Pose,
    data: &mut IkData,
) -> Option<usize> {
    if !super::planar::is_planar_task(p) {
        return None;
    }
    data.planar_arm(chain)?.solution_bound(target, p)
}

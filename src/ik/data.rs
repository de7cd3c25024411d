//! Per-thread IK scratch ([`IkData`]) and the one f64 LM attempt everything else
//! runs: the layer below single-pose solves, tracking and the search.

use nalgebra::Vector6;

use std::sync::Arc;

use super::IkParams;
use super::closed_form::ClosedForm;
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
    /// The chain's closed forms ([`CLOSED_FORMS`]), looked for the first time the
    /// search, the branch search or the reach bound asks ([`IkData::closed_form`]).
    closed_forms: Option<Vec<Arc<dyn ClosedForm>>>,
}

/// A closed form's detection: the arm's solver for a chain whose FK it reproduces.
type Detect = fn(&Chain) -> Option<Arc<dyn ClosedForm>>;

/// Every closed form the solver knows, each with its own detection: a new arm's
/// closed form is its file and one line here.
const CLOSED_FORMS: &[Detect] = &[
    |c| super::PandaIk::detect(c).map(|x| Arc::new(x) as Arc<dyn ClosedForm>),
    |c| super::PlanarIk::detect(c).map(|x| Arc::new(x) as Arc<dyn ClosedForm>),
];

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
            closed_forms: None,
        }
    }

    /// Scratch with the chain's closed forms looked for up front (about 80 µs on the
    /// Panda): clones of it, one per thread, then never look again.
    pub fn with_closed_form(chain: &Chain) -> Self {
        let mut data = Self::new(chain);
        data.closed_forms = Some(detect_all(chain));
        data
    }

    /// This scratch with no closed form at all: the numeric solver alone (to compare
    /// against, or for a chain whose closed form is not wanted).
    pub fn without_closed_forms(mut self) -> Self {
        self.closed_forms = Some(Vec::new());
        self
    }

    /// The chain's closed form that answers task `p`, the forms looked for the first
    /// time one is asked.
    pub(crate) fn closed_form(
        &mut self,
        chain: &Chain,
        p: &IkParams,
    ) -> Option<Arc<dyn ClosedForm>> {
        self.closed_forms
            .get_or_insert_with(|| detect_all(chain))
            .iter()
            .find(|f| f.applies(p))
            .cloned()
    }
}

/// Every closed form of [`CLOSED_FORMS`] that accepts `chain`.
fn detect_all(chain: &Chain) -> Vec<Arc<dyn ClosedForm>> {
    CLOSED_FORMS
        .iter()
        .filter_map(|detect| detect(chain))
        .collect()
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

/// The chain's closed-form bound on distinct solutions for `target` in task `p`
/// ([`ClosedForm::solution_bound`]: a planar 3-joint arm's in the planar task), found
/// once per scratch; `None` otherwise.
pub(crate) fn planar_solution_bound(
    chain: &Chain,
    p: &IkParams,
    target: &Pose,
    data: &mut IkData,
) -> Option<usize> {
    data.closed_form(chain, p)?.solution_bound(target, p)
}

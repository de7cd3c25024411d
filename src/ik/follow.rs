//! Following a trajectory from a known solution: each sample warm-started from a
//! prediction of the last two, in sub-steps when the step is too long, with the
//! continuity bound; the failure reasons. The scalar tracker the lane tracker matches.

use nalgebra::Translation3;

use super::IkParams;
use super::data::{IkData, attempt, sqrt_weights};
use super::lm::Nullspace;
use crate::robot::{Chain, Pose};

/// Why a trajectory sample failed.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum StepFailure {
    /// No solution within tolerance near the previous sample.
    Unreachable {
        position_error: f64,
        rotation_error: f64,
    },
    /// Proved out of reach: no joint vector within the limits places the tip there
    /// (the chain's closed-form bound, [`super::PandaIk::reach_gap`] or
    /// [`super::PlanarIk::reach_gap`]); `gap`: how far the wrist misses the arm (m).
    OutOfReach { gap: f64 },
    /// The closest configuration found presses on a joint limit.
    JointLimit { joint: String },
    /// A solution exists only beyond the continuity bound (a branch would flip).
    Jump {
        joint: String,
        step: f64,
        bound: f64,
    },
    /// The tracker failed (`tracker`), and the search over the whole self-motion
    /// found no continuous path either (`searched`: what it searched, how close it came).
    NoPath {
        tracker: Box<StepFailure>,
        searched: String,
    },
}

impl StepFailure {
    /// The reason in words, without the sample.
    pub fn describe(&self) -> String {
        match self {
            StepFailure::Unreachable {
                position_error,
                rotation_error,
            } => format!(
                "unreachable (position error {position_error:.3e} m, rotation error {rotation_error:.3e} rad)"
            ),
            StepFailure::OutOfReach { gap } => format!(
                "out of reach within the joint limits (proved: the wrist would be {gap:.3e} m beyond the arm's reach)"
            ),
            StepFailure::JointLimit { joint } => format!("joint limit of '{joint}'"),
            StepFailure::Jump { joint, step, bound } => {
                format!("joint '{joint}' would jump {step:.3} (bound {bound:.3})")
            }
            StepFailure::NoPath { tracker, searched } => {
                format!("{}; {searched}", tracker.describe())
            }
        }
    }
}

/// The first failing sample of a trajectory and why.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct TrajectoryFailure {
    /// Sample index (0-based).
    pub step: usize,
    /// The reason.
    pub reason: StepFailure,
}

impl std::fmt::Display for TrajectoryFailure {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "sample {}: {}", self.step, self.reason.describe())
    }
}

/// A solved joint trajectory: `q` is sample-major, `[sample][joint]`, flattened.
pub type TrajectoryResult = Result<Vec<f64>, TrajectoryFailure>;

fn interpolate(a: &Pose, b: &Pose, t: f64) -> Pose {
    let tr = a.translation.vector.lerp(&b.translation.vector, t);
    Pose::from_parts(Translation3::from(tr), a.rotation.slerp(&b.rotation, t))
}

pub(super) fn at_limit_joint(chain: &Chain, q: &[f64]) -> Option<String> {
    q.iter()
        .zip(&chain.dofs)
        .find(|(v, d)| (**v - d.lower).abs() < 1e-9 || (**v - d.upper).abs() < 1e-9)
        .map(|(_, d)| d.name.clone())
}

/// Track one sample from `q_prev` (in `q`), first from the prediction `q_pred`
/// (a first-order extrapolation of the last two samples), then in sub-steps from
/// `q_prev`. Returns the failure reason, if any.
#[allow(clippy::too_many_arguments)]
pub(super) fn track(
    chain: &Chain,
    p: &IkParams,
    sw: &[f64; 6],
    from: &Pose,
    to: &Pose,
    q_prev: &[f64],
    q_pred: &[f64],
    q: &mut [f64],
    data: &mut IkData,
) -> Option<StepFailure> {
    let mut first = None;
    for sub in std::iter::once(1).chain(2..=p.max_substeps.max(1)) {
        q.copy_from_slice(if sub == 1 { q_pred } else { q_prev });
        let mut ok = true;
        let mut errs = (0.0, 0.0);
        for s in 1..=sub {
            let target = if sub == 1 {
                *to
            } else {
                interpolate(from, to, s as f64 / sub as f64)
            };
            let ns = Nullspace {
                limit_gain: p.nullspace_limit_gain,
            };
            let (conv, pe, re, _) = attempt(chain, p, sw, &target, q, Some(ns), data);
            if !conv {
                ok = false;
                errs = (pe, re);
                break;
            }
        }
        let reason = if ok {
            let (j, step) = q
                .iter()
                .zip(q_prev)
                .enumerate()
                .map(|(i, (a, b))| (i, (a - b).abs()))
                .fold((0, 0.0), |m, x| if x.1 > m.1 { x } else { m });
            if step <= p.max_joint_step {
                return None;
            }
            StepFailure::Jump {
                joint: chain.dofs[j].name.clone(),
                step,
                bound: p.max_joint_step,
            }
        } else if let Some(joint) = at_limit_joint(chain, q) {
            StepFailure::JointLimit { joint }
        } else {
            StepFailure::Unreachable {
                position_error: errs.0,
                rotation_error: errs.1,
            }
        };
        first.get_or_insert(reason);
    }
    first
}

/// Takes sample `k`'s moving frames (`base_from_moving`) once the sample is solved.
pub type FrameSink<'a> = &'a mut dyn FnMut(usize, &[Pose]);

/// Follow a trajectory from a known solution `q0` of `targets[0]`.
pub fn follow(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    q0: &[f64],
    data: &mut IkData,
) -> TrajectoryResult {
    follow_with(chain, p, targets, q0, data, None)
}

/// As [`follow`], handing `sink` (when given) the moving frames (`base_from_moving`)
/// at each sample once it is solved: the FK of the IK's converged step, not computed
/// again (sample 0's is computed once, for the sink only).
pub fn follow_with(
    chain: &Chain,
    p: &IkParams,
    targets: &[Pose],
    q0: &[f64],
    data: &mut IkData,
    mut sink: Option<FrameSink>,
) -> TrajectoryResult {
    let n = chain.dof();
    if let Some(sink) = sink.as_deref_mut()
        && !targets.is_empty()
    {
        chain.forward_moving(q0, &mut data.chain);
        sink(0, &data.chain.moving);
    }
    let sw = sqrt_weights(p);
    let mut out = Vec::with_capacity(targets.len() * n);
    out.extend_from_slice(q0);
    let mut q = q0.to_vec();
    let mut q_prev = q0.to_vec();
    let mut q_pred = q0.to_vec();
    for k in 1..targets.len() {
        q_prev.copy_from_slice(&out[(k - 1) * n..k * n]);
        predict(chain, &out, k, &mut q_pred);
        if let Some(reason) = track(
            chain,
            p,
            &sw,
            &targets[k - 1],
            &targets[k],
            &q_prev,
            &q_pred,
            &mut q,
            data,
        ) {
            return Err(TrajectoryFailure { step: k, reason });
        }
        // the last attempt ended on the FK of `q` itself: its frames are the sample's
        if let Some(sink) = sink.as_deref_mut() {
            sink(k, &data.chain.moving);
        }
        out.extend_from_slice(&q);
    }
    Ok(out)
}

/// Sample `k`'s start from the path so far (`path`: samples `0..k`, sample-major): a
/// first-order extrapolation of the last two within the limits, the last one at
/// `k = 1` (as [`follow_with`] predicts).
#[inline(always)]
pub(super) fn predict(chain: &Chain, path: &[f64], k: usize, out: &mut [f64]) {
    let n = chain.dof();
    let prev = &path[(k - 1) * n..k * n];
    if k >= 2 {
        let before = &path[(k - 2) * n..(k - 1) * n];
        for (i, d) in chain.dofs.iter().enumerate() {
            out[i] = (2.0 * prev[i] - before[i]).clamp(d.lower, d.upper);
        }
    } else {
        out.copy_from_slice(prev);
    }
}

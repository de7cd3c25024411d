//! What an arm's closed-form IK gives the solver, whatever the arm: proof that a
//! target is out of reach, a bound on how many distinct solutions a target has, and,
//! with one joint left free, every solution at a value of that joint (the search's
//! exact layers). Each arm's closed form is a file of its own that implements
//! [`ClosedForm`] and detects itself from a chain's own FK; the list of them is
//! `CLOSED_FORMS` in `data.rs`.

use std::fmt::Debug;

use super::IkParams;
use crate::robot::Pose;

/// The most solutions one closed-form solve gives.
pub const MOST_SOLUTIONS: usize = 8;
/// The most joints a closed form solves.
pub const MOST_JOINTS: usize = 7;

/// Up to [`MOST_SOLUTIONS`] joint vectors (rad, chain order) of one chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Solutions {
    q: [[f64; MOST_JOINTS]; MOST_SOLUTIONS],
    n: usize,
    dof: usize,
}

impl Solutions {
    /// None yet, for a chain of `dof` joints (at most [`MOST_JOINTS`]).
    pub fn none(dof: usize) -> Self {
        debug_assert!(dof <= MOST_JOINTS);
        Self {
            q: [[0.0; MOST_JOINTS]; MOST_SOLUTIONS],
            n: 0,
            dof: dof.min(MOST_JOINTS),
        }
    }

    /// Add `q` (its first `dof` joints); beyond [`MOST_SOLUTIONS`] it is dropped.
    pub fn push(&mut self, q: &[f64]) {
        if self.n < MOST_SOLUTIONS {
            self.q[self.n][..self.dof].copy_from_slice(&q[..self.dof]);
            self.n += 1;
        }
    }

    /// How many.
    pub fn len(&self) -> usize {
        self.n
    }

    /// None at all.
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// Solution `i` (`i < len()`).
    pub fn get(&self, i: usize) -> &[f64] {
        &self.q[i][..self.dof]
    }

    /// Every solution.
    pub fn iter(&self) -> impl Iterator<Item = &[f64]> {
        self.q[..self.n].iter().map(|q| &q[..self.dof])
    }
}

/// One arm's closed-form IK for one chain (found by the arm's own detection, which
/// accepts a chain only where the closed form reproduces the chain's FK).
pub trait ClosedForm: Debug + Send + Sync {
    /// The arm, for messages ("the Panda", "a planar 3-joint arm").
    fn arm(&self) -> &'static str;

    /// Whether it answers the task `p` (which pose components it constrains).
    fn applies(&self, p: &IkParams) -> bool;

    /// How far (m) `base_from_tip` lies out of reach, where it does by more than the
    /// slack (m, rad) allows: `Some` proves that no joint vector inside the limits
    /// reaches it, nor any pose within the slack of it. `None` proves nothing.
    fn reach_gap(
        &self,
        base_from_tip: &Pose,
        slack_position: f64,
        slack_rotation: f64,
    ) -> Option<f64>;

    /// The most distinct solutions a solve of task `p` at `base_from_tip` can find
    /// inside the limits, where the closed form knows it. `None` by default.
    fn solution_bound(&self, _base_from_tip: &Pose, _p: &IkParams) -> Option<usize> {
        None
    }

    /// The joint it leaves free (index, chain order), where it solves with one joint
    /// given ([`ClosedForm::solve_free`]). `None` by default.
    fn free_joint(&self) -> Option<usize> {
        None
    }

    /// Every solution inside the limits for `base_from_tip` with the free joint at
    /// `value` (rad); `hint` (rad) is taken for a joint a singularity leaves free.
    /// None by default.
    fn solve_free(&self, _base_from_tip: &Pose, _value: f64, _hint: f64) -> Solutions {
        Solutions::none(0)
    }
}

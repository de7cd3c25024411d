//! Inverse kinematics: single poses and whole trajectories, on any chain.
//!
//! The solver is Levenberg–Marquardt with error-dependent damping (Sugihara 2011):
//! `dq = Jw^T (Jw Jw^T + (E + lambda) I)^-1 ew`, with `E = |ew|^2 / 2`. Far from the
//! goal the damping is large and the step is a cautious gradient step; near it the
//! damping falls to `lambda` and the step becomes Gauss–Newton, so convergence is fast
//! without a tuned schedule. It is chosen over plain DLS for that reason. Joint limits
//! are kept by projecting every iterate into the box. Errors are in the base frame:
//! position (m) and the log of the rotation error (rad), each axis weighted.

mod analytic;
mod closed_form;
mod data;
mod follow;
mod lanes;
mod lm;
mod planar;
mod search;
mod self_motion;
mod solve;
mod trajectory;

pub use analytic::PandaIk;
pub use closed_form::{ClosedForm, MOST_JOINTS, MOST_SOLUTIONS, Solutions};
pub use data::IkData;
pub use follow::{
    FrameSink, StepFailure, TrajectoryFailure, TrajectoryResult, follow, follow_with,
};
pub use lanes::{LaneSink, Moving, follow_lanes, follow_lanes_on};
pub use planar::PlanarIk;
pub use search::{search_path, verify_path};
pub use self_motion::{SearchFailure, SearchParams};
pub use solve::{IkResult, solve, solve_pose};
pub use trajectory::{
    Branch, solve_branches, solve_branches_of, solve_trajectories_with, solve_trajectory,
    solve_trajectory_with,
};

/// Which pose components the task constrains.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum IkMode {
    /// Position and orientation (6-DoF).
    Full,
    /// Position only.
    Position,
    /// Planar: x, y and yaw (rotation about base z).
    Planar,
    /// Custom weights on `[x, y, z, rx, ry, rz]` (>= 0; 0 frees the axis).
    Weighted([f64; 6]),
}

impl IkMode {
    /// The per-axis weights.
    pub fn weights(&self) -> [f64; 6] {
        match *self {
            IkMode::Full => [1.0; 6],
            IkMode::Position => [1.0, 1.0, 1.0, 0.0, 0.0, 0.0],
            IkMode::Planar => [1.0, 1.0, 0.0, 0.0, 0.0, 1.0],
            IkMode::Weighted(w) => w,
        }
    }
}

/// IK tunables, with defaults and units.
#[derive(Debug, Clone, PartialEq)]
pub struct IkParams {
    /// Task components. Default `Full`.
    pub mode: IkMode,
    /// Position tolerance (m). Default 1e-6.
    pub tol_position: f64,
    /// Rotation tolerance (rad). Default 1e-6.
    pub tol_rotation: f64,
    /// Iterations per attempt before restarting. Default 40.
    pub max_iterations: usize,
    /// Random restarts after the first attempt. Default 200.
    pub max_restarts: usize,
    /// Wall-clock budget for one solve (s); `None` = restarts only (deterministic). Default `None`.
    pub time_budget: Option<f64>,
    /// Floor of the LM damping (dimensionless, on squared error units). Default 1e-7.
    pub damping: f64,
    /// Largest joint change per iteration (rad or m). Default 0.6.
    pub max_iteration_step: f64,
    /// Seed of the restart generator. Default 1.
    pub seed: u64,
    /// Trajectories: largest joint change between consecutive samples (rad or m). Default 0.15.
    pub max_joint_step: f64,
    /// Trajectories: null-space gain pushing away from joint limits (per step, as a
    /// fraction of the half range, at the limit). Default 0.05.
    pub nullspace_limit_gain: f64,
    /// Trajectories: sub-steps tried between two samples when the direct step fails. Default 4.
    pub max_substeps: usize,
    /// Trajectories: when tracking fails, search the whole self-motion for a
    /// continuous path before calling the grasp infeasible (`None`: tracking only).
    /// Default on.
    pub search: Option<SearchParams>,
    /// Fail fast: where the chain has a closed form for the task (the Panda's in the
    /// full pose, see [`PandaIk`]; a planar 3-joint arm's in the planar task, see
    /// [`PlanarIk`]), a target its exact reach bound excludes ([`PandaIk::reach_gap`],
    /// [`PlanarIk::reach_gap`]) gets the seed's attempt only, no restarts. The bound is
    /// a proof, not a guess: it never excludes a reachable target. Default on.
    pub reach_bound: bool,
}

impl Default for IkParams {
    fn default() -> Self {
        Self {
            mode: IkMode::Full,
            tol_position: 1e-6,
            tol_rotation: 1e-6,
            max_iterations: 40,
            max_restarts: 200,
            time_budget: None,
            damping: 1e-7,
            max_iteration_step: 0.6,
            seed: 1,
            max_joint_step: 0.15,
            nullspace_limit_gain: 0.05,
            max_substeps: 4,
            search: Some(SearchParams::default()),
            reach_bound: true,
        }
    }
}

/// Most random restarts one solve may take: past this a pose that has not converged
/// will not.
pub const MAX_RESTARTS: usize = 100_000;
/// Most LM iterations per attempt.
pub const MAX_ITERATIONS: usize = 10_000;
/// Most sub-steps between two samples.
pub const MAX_SUBSTEPS: usize = 64;
/// Most IK branches per grasp (each is a whole trajectory solve).
pub const MAX_BRANCHES: usize = 64;

impl IkParams {
    /// `Err` naming the first tunable outside its range: tolerances in (0, 0.1] (m,
    /// rad), `max_joint_step` and `max_iteration_step` in (0, 10], `damping` in
    /// (0, 1e3], `nullspace_limit_gain` in [0, 1], restarts <= [`MAX_RESTARTS`],
    /// 1 <= iterations <= [`MAX_ITERATIONS`], sub-steps <= [`MAX_SUBSTEPS`], a time
    /// budget in (0, 3600] s.
    pub fn validate(&self) -> Result<(), String> {
        let range = |name: &str, v: f64, lo: f64, lo_open: bool, hi: f64| {
            let ok = v.is_finite() && (if lo_open { v > lo } else { v >= lo }) && v <= hi;
            if ok {
                Ok(())
            } else {
                Err(format!(
                    "{name} = {v} is outside {}{lo}, {hi}]",
                    if lo_open { "(" } else { "[" }
                ))
            }
        };
        range("tolerance (position)", self.tol_position, 0.0, true, 0.1)?;
        range("tolerance (rotation)", self.tol_rotation, 0.0, true, 0.1)?;
        range("max_joint_step", self.max_joint_step, 0.0, true, 10.0)?;
        range(
            "max_iteration_step",
            self.max_iteration_step,
            0.0,
            true,
            10.0,
        )?;
        range("damping", self.damping, 0.0, true, 1e3)?;
        range(
            "nullspace_limit_gain",
            self.nullspace_limit_gain,
            0.0,
            false,
            1.0,
        )?;
        if let Some(b) = self.time_budget {
            range("time_budget", b, 0.0, true, 3600.0)?;
        }
        if self.max_restarts > MAX_RESTARTS {
            return Err(format!(
                "restarts = {} is above the cap of {MAX_RESTARTS}",
                self.max_restarts
            ));
        }
        if !(1..=MAX_ITERATIONS).contains(&self.max_iterations) {
            return Err(format!(
                "max_iterations = {} is outside [1, {MAX_ITERATIONS}]",
                self.max_iterations
            ));
        }
        if self.max_substeps > MAX_SUBSTEPS {
            return Err(format!(
                "max_substeps = {} is above the cap of {MAX_SUBSTEPS}",
                self.max_substeps
            ));
        }
        if let IkMode::Weighted(w) = self.mode
            && (w.iter().any(|v| !(v.is_finite() && *v >= 0.0)) || w.iter().all(|v| *v == 0.0))
        {
            return Err(format!(
                "mode weights {w:?} must be finite, >= 0 and not all 0"
            ));
        }
        Ok(())
    }
}

/// Grasps a group of the sweep's IK holds with `branches` IK branches each: [`LANES`](crate::math::real::LANES)
/// with one (their trajectories side by side), `LANES / branches` rounded up with more
/// (their branches side by side), so that the threads get more, smaller tasks.
pub fn grasps_per_group(branches: usize) -> usize {
    crate::math::real::LANES.div_ceil(branches.max(1))
}

//! The pipeline, one stage per file: the hand at each grasp and IK ([`ik_stage`]) ->
//! packed batch ([`pack`], [`prepare`]) -> cost backend, the broad phase ([`score`]) ->
//! exact verdicts, the narrow phase ([`narrow`]) -> ranking ([`rank`]) -> the report
//! ([`results`]). On the fast CPU backend, grasps are scored group by group right after
//! their IK ([`in_groups`]).

use crate::cost::CostBackend;
use crate::error::Result;
use crate::scene::Scene;

mod ik_stage;
mod in_groups;
mod narrow;
mod pack;
mod prepare;
mod rank;
mod results;
mod score;

pub(crate) use ik_stage::IkOutcome;
pub(crate) use narrow::refine_on;
pub use narrow::{joint_path_object_contact, joint_path_self_contact, refine_verdicts};
pub use pack::max_step_displacement;
pub(crate) use pack::pose_row;
pub use prepare::{Prepared, prepare};
pub(crate) use rank::best_branch;
pub use rank::{RankRule, best_grasp, best_rows, ranking};
pub use results::{
    AllowedContact, FirstCollision, GraspResult, ObstacleInfo, RobotInfo, SweepReport, pose7,
};
pub use score::score;

/// Sweep options.
#[derive(Debug, Clone, Default)]
pub struct SweepOptions {
    /// Keep the per-step cost profile of each grasp.
    pub profile: bool,
    /// Keep each grasp's joint trajectory (chain order, base to tip).
    pub emit_joints: bool,
    /// Keep each grasp's IK targets (`base_from_tcp` per sample).
    pub emit_targets: bool,
    /// Draw a progress bar on stderr (only when stderr is a terminal).
    pub progress: bool,
    /// When the backend fails (device lost, out of memory), score on the CPU instead
    /// and say so in the warnings (`--backend auto`).
    pub cpu_fallback: bool,
    /// Memory budget (bytes); `None`: half of the machine's memory
    /// ([`crate::memory::budget`]). A run estimated above it is refused before IK.
    pub max_memory: Option<u64>,
    /// Who holds the poses in a one-shot sweep ([`run`]) on a backend that can score
    /// in groups; what is computed is the same.
    pub scoring: Scoring,
}

/// How a one-shot sweep on a backend that can score group by group
/// ([`CostBackend::scores_in_groups`]: the fast CPU backend) is run. Either way the
/// report is the same bits; only who holds the poses, and when, changes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub enum Scoring {
    /// In groups when the sweep has at least [`GROUPS_PER_THREAD`] groups of grasps per
    /// thread, or when its batch would not fit the memory budget; else as a batch,
    /// whose kernel and narrow phase spread over every thread (a few groups on many
    /// threads would leave threads idle).
    #[default]
    Auto,
    /// Each group of grasps scored right after its IK ([`in_groups`]), no batch.
    InGroups,
    /// Packed as a batch, then scored.
    Batch,
}

/// Groups of [`crate::math::real::LANES`] grasps per thread from which [`Scoring::Auto`]
/// scores in groups.
pub const GROUPS_PER_THREAD: usize = 4;

impl Scene {
    /// The memory a sweep of this scene needs, estimated from its sizes, at `samples`
    /// samples per trajectory, with the batch kept (packed, then scored; what `live` and
    /// the GPU and reference backends need).
    pub fn memory_estimate(
        &self,
        opts: &SweepOptions,
        samples: usize,
    ) -> crate::memory::MemoryEstimate {
        self.memory_estimate_with(opts, samples, false)
    }

    /// The same, for a sweep scored group by group (the fast CPU backend: no batch).
    pub fn memory_estimate_in_groups(
        &self,
        opts: &SweepOptions,
        samples: usize,
    ) -> crate::memory::MemoryEstimate {
        self.memory_estimate_with(opts, samples, true)
    }

    fn memory_estimate_with(
        &self,
        opts: &SweepOptions,
        samples: usize,
        in_groups: bool,
    ) -> crate::memory::MemoryEstimate {
        let dof = self.chain.dof();
        let table = self.body_points.sphere_table(dof);
        crate::memory::sweep_estimate(&crate::memory::SweepSizes {
            grasps: self.grasps.len(),
            branches: self.branches,
            samples: self.steps(samples),
            frames: table.frames(),
            direct: table.direct_spheres(),
            clustered: table.clustered_frames(),
            dof,
            obstacles: self.obstacles.len(),
            profile: opts.profile,
            emit_joints: opts.emit_joints,
            in_groups,
        })
    }
}

/// Run the sweep on `scene` with `backend`.
pub fn run(
    scene: &Scene,
    backend: &mut dyn CostBackend,
    opts: &SweepOptions,
) -> Result<SweepReport> {
    run_with_trajectory(scene, backend, opts).map(|(report, _)| report)
}

/// [`run`], and the trajectory (`world_from_object` at every sample) as used, after
/// any resampling. On the fast CPU backend each group of grasps is scored right after
/// its IK ([`in_groups`]; see [`Scoring`]); elsewhere the batch is packed, then scored:
/// the same results either way.
pub fn run_with_trajectory(
    scene: &Scene,
    backend: &mut dyn CostBackend,
    opts: &SweepOptions,
) -> Result<(SweepReport, Vec<crate::robot::Pose>)> {
    let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
    if let Some(isa) = backend.scores_in_groups()
        && scores_in_groups(scene, opts)
    {
        return in_groups::run(scene, isa, backend.name(), &planes, opts);
    }
    let prepared = prepare(scene, opts)?;
    let report = score(scene, &prepared, backend, &planes, opts)?;
    Ok((report, prepared.trajectory))
}

/// Whether a sweep of `scene` with `opts`, on a backend that can, is scored in groups
/// ([`Scoring`]).
pub fn scores_in_groups(scene: &Scene, opts: &SweepOptions) -> bool {
    match opts.scoring {
        Scoring::InGroups => true,
        Scoring::Batch => false,
        Scoring::Auto => {
            let groups = scene.grasps.len().div_ceil(crate::math::real::LANES);
            let samples = scene.trajectory.len();
            groups >= GROUPS_PER_THREAD * rayon::current_num_threads()
                || scene
                    .memory_estimate(opts, samples)
                    .check(crate::memory::budget(opts.max_memory))
                    .is_err()
        }
    }
}

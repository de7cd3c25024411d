//! Preparing a sweep: everything that does not depend on obstacle positions (the hand
//! at each grasp, IK, packing, the sampling rule and resampling). Live re-scoring keeps
//! it and scores it again and again.

use std::sync::Arc;
use std::time::Instant;

use indexmap::IndexMap;
use rayon::prelude::*;

use super::ik_stage::{IkOutcome, solve_ik};
use super::pack::pack;
use super::{SweepOptions, in_groups};
use crate::batch::Batch;
use crate::cost::RowCost;
use crate::error::Result;
use crate::scene::{Scene, refine};

/// IK, packing and the sampling rule: everything that does not depend on obstacle
/// positions. Live re-scoring keeps this and scores it again and again.
pub struct Prepared {
    pub(crate) outcomes: Vec<IkOutcome>,
    /// `world_from_object` at every sample, as used (after any resampling).
    pub trajectory: Vec<crate::robot::Pose>,
    /// The packed body points of every feasible (grasp, branch) row.
    pub batch: Arc<Batch>,
    /// `(grasp, branch)` of each batch row.
    pub rows_index: Vec<(usize, usize)>,
    /// Seconds per phase so far.
    pub timing: IndexMap<String, f64>,
    pub warnings: Vec<String>,
    pub(super) started: Instant,
    /// Per batch row, its contacts with itself and with the carried object once the
    /// narrow phase has asked (they do not depend on the obstacles, so live frames ask
    /// once).
    pub(super) arm_contacts: Vec<std::sync::OnceLock<crate::verdict::ArmContacts>>,
    /// The carried object's pose per step of the rows (none carried: `None`).
    pub object_path: Option<crate::verdict::ObjectPath>,
    /// Per batch row, the sampling rule's bound on its largest body-point move between
    /// samples (m; 0 where the rule is off).
    pub(super) row_moves: Vec<f64>,
    /// Some row moves more than the smallest obstacle dimension between samples, even
    /// after any resampling: said for the rows the verdict calls collision-free.
    pub(super) sampling_risk: Option<SamplingRisk>,
}

/// Rows move farther between samples than the smallest obstacle is thick.
#[derive(Debug, Clone)]
pub(super) struct SamplingRisk {
    /// The smallest obstacle dimension (m).
    smallest: f64,
    /// The trajectory's samples as used.
    samples: usize,
    case: RiskCase,
}

/// Why the trajectory was not resampled (further).
#[derive(Debug, Clone)]
enum RiskCase {
    /// `[sampling] resample` is off.
    NotResampled,
    /// Resampled once already, from `from` samples.
    Resampled { from: usize },
    /// It needs more than [`crate::scene::MAX_RESAMPLE`] times the samples.
    PastFactorCap,
    /// It needs more than [`crate::scene::MAX_SAMPLES`] samples.
    PastSampleCap,
    /// The finer run would not fit in memory: the estimate's message.
    NoMemory(String),
}

impl SamplingRisk {
    /// What to do about a body point moving `m` (m) between samples, in words.
    fn advice(&self, m: f64) -> String {
        let factor = (m / self.smallest).floor() as usize + 1;
        let wanted = (self.samples - 1) * factor + 1;
        let cap = crate::scene::MAX_RESAMPLE;
        match &self.case {
            RiskCase::NotResampled => {
                format!("use about {wanted} samples, or [sampling] resample = true")
            }
            RiskCase::Resampled { from } => format!(
                "this is after resampling {from} -> {} samples once; resampling runs once, so give trajectory.samples = {wanted} or more",
                self.samples
            ),
            RiskCase::PastFactorCap => format!(
                "not resampled: it needs {factor}x, past the cap of {cap}x; give trajectory.samples = {wanted} or more, or a slower motion"
            ),
            RiskCase::PastSampleCap => format!(
                "not resampled: {wanted} samples is past the cap of {}",
                crate::scene::MAX_SAMPLES
            ),
            RiskCase::NoMemory(why) => format!("not resampled: {why}"),
        }
    }
}

impl Prepared {
    /// The sampling rule's warning: some row that `costs` calls collision-free (every
    /// row, without `costs`) moves a body point farther between two samples than the
    /// smallest obstacle dimension, so a collision could fall between them; it names
    /// the grasp that moves most. A row already in collision at a sample is in
    /// collision whatever lies between.
    pub fn sampling_warning(&self, scene: &Scene, costs: Option<&[RowCost]>) -> Option<String> {
        let risk = self.sampling_risk.as_ref()?;
        let (r, m) = self
            .row_moves
            .iter()
            .enumerate()
            .filter(|(r, _)| costs.is_none_or(|c| c.get(*r).is_none_or(|c| c.collision_free())))
            .map(|(r, m)| (r, *m))
            .fold((0, 0.0), |a, b| if b.1 > a.1 { b } else { a });
        let whose = if costs.is_some() {
            "of a collision-free grasp "
        } else {
            ""
        };
        let grasp = self
            .rows_index
            .get(r)
            .and_then(|(g, _)| scene.grasps.get(*g))
            .map_or(String::new(), |g| format!(" (most: grasp '{}')", g.name));
        (m > risk.smallest).then(|| {
            format!(
                "sampling: a body point {whose}moves {m:.4} m between samples{grasp}, more than the smallest obstacle dimension {:.4} m: a collision can fall between samples ({})",
                risk.smallest,
                risk.advice(m)
            )
        })
    }

    /// The joint trajectory of batch row `r` (steps x dof, chain order).
    pub fn row_joints(&self, r: usize) -> &[f64] {
        let (g, b) = self.rows_index[r];
        self.outcomes[g]
            .branches
            .iter()
            .find(|(i, _)| *i == b)
            .map(|(_, q)| q.as_slice())
            .unwrap_or(&[])
    }

    /// The arm at the grasp for batch row `r`: its joints at trajectory sample 0 (after
    /// the approach) and `world_from_tcp` there by FK; `None` for a row without joints.
    pub fn at_grasp(&self, scene: &Scene, r: usize) -> Option<(&[f64], crate::robot::Pose)> {
        let (a, dof) = (scene.approach.map_or(0, |a| a.samples), scene.chain.dof());
        let q = self.row_joints(r).get(a * dof..(a + 1) * dof)?;
        Some((q, scene.world_from_base * scene.chain.tip_pose(q)))
    }
}

/// Run IK and pack the batch (resampling when the scene asks and the rule fails).
/// Refuses, before any of it, a run whose memory estimate is above the budget.
pub fn prepare(scene: &Scene, opts: &SweepOptions) -> Result<Prepared> {
    prepare_with(scene, opts, None)
}

/// [`prepare`], or with `groups` each group of grasps scored right after its IK
/// ([`in_groups`]): its batch then has no poses.
pub(super) fn prepare_with(
    scene: &Scene,
    opts: &SweepOptions,
    groups: Option<&in_groups::InGroups>,
) -> Result<Prepared> {
    let budget = crate::memory::budget(opts.max_memory);
    let estimate = |samples: usize| match groups {
        Some(_) => scene.memory_estimate_in_groups(opts, samples),
        None => scene.memory_estimate(opts, samples),
    };
    estimate(scene.trajectory.len()).check(budget)?;
    let started = Instant::now();
    let mut timing = IndexMap::new();
    let mut warnings = scene.warnings.clone();
    let mut traj = scene.trajectory.clone();
    let smallest = scene
        .obstacles
        .iter()
        .map(|o| o.min_dimension)
        .fold(f64::INFINITY, f64::min);

    // the obstacles where the scene puts them, for the checks that do not depend on
    // a row: the hand at each grasp, the carried object, the links fixed to the base
    let placed = crate::verdict::ObstaclesAt::of_scene(scene)?;
    // the hand at each grasp, open to the grasp's width, against the obstacles
    let hand_blocked: Vec<Option<String>> = match &scene.gripper {
        Some(_) => (0..scene.grasps.len())
            .into_par_iter()
            .map(|g| placed.hand_at_grasp(g))
            .collect(),
        None => vec![None; scene.grasps.len()],
    };
    let mut sampling_risk = None;
    let (outcomes, batch, rows_index, row_moves) = loop {
        let t = Instant::now();
        let steps = scene.steps(traj.len());
        let pass = match groups {
            Some(g) => Some(g.pass(scene, &traj)?),
            None => None,
        };
        // one branch: a slot per grasp, filled by the IK itself (see `pack`)
        let mut slots = (scene.branches <= 1 && pass.is_none()).then(|| {
            let mut b = Batch::zeros(
                scene.grasps.len(),
                steps,
                scene.body_points.sphere_table(scene.chain.dof()),
            );
            crate::memory::populate(&mut b.poses);
            b
        });
        let check = scene.sampling_check && smallest.is_finite();
        let outcomes = solve_ik(
            scene,
            &traj,
            opts,
            &hand_blocked,
            slots.as_mut(),
            pass.as_ref(),
            check,
        );
        *timing.entry("ik".to_string()).or_insert(0.0) += t.elapsed().as_secs_f64();
        let t = Instant::now();
        let rows: Vec<(usize, &[f64])> = outcomes
            .iter()
            .enumerate()
            .flat_map(|(g, o)| o.branches.iter().map(move |(_, q)| (g, q.as_slice())))
            .collect();
        let captured: Vec<Option<f32>> = outcomes
            .iter()
            .map(|o| o.captured.then_some(o.moved))
            .collect();
        let (batch, row_moves) = match &pass {
            Some(p) => p.finish(&outcomes, rows.len(), check),
            None => pack(scene, &rows, &captured, slots, steps, check),
        };
        let moved = row_moves.iter().copied().fold(0.0, f64::max);
        *timing.entry("pack".to_string()).or_insert(0.0) += t.elapsed().as_secs_f64();
        let rows_index: Vec<(usize, usize)> = outcomes
            .iter()
            .enumerate()
            .flat_map(|(g, o)| o.branches.iter().map(move |(b, _)| (g, *b)))
            .collect();
        // every grasp lost, some to jumps between samples: a jump at coarse sampling is
        // no evidence of infeasibility, so refine (when asked) and solve again
        let first_pass = traj.len() == scene.trajectory.len();
        if batch.rows == 0
            && scene.sampling_check
            && let Some(r) = outcomes
                .iter()
                .filter_map(|o| o.jump)
                .max_by(|a, b| a.total_cmp(b))
        {
            let factor = (r.ceil() as usize).clamp(2, crate::scene::MAX_RESAMPLE);
            let wanted = (traj.len() - 1) * factor + 1;
            let fits =
                estimate(wanted).check(budget).is_ok() && wanted <= crate::scene::MAX_SAMPLES;
            if scene.resample && first_pass && fits {
                warnings.push(format!(
                    "sampling: every grasp failed IK, some by joint jumps between samples (up to {r:.1}x the bound), which coarse sampling can cause; resampled {} -> {wanted} samples ({factor}x, [sampling] resample = true) and solved again",
                    traj.len()
                ));
                traj = refine(&traj, factor);
                continue;
            }
            warnings.push(format!(
                "sampling: every grasp failed IK, some by joint jumps between samples (up to {r:.1}x the bound): a jump at coarse sampling is not evidence of infeasibility; {}",
                if scene.resample && !first_pass {
                    "this is after resampling once".to_string()
                } else if scene.resample {
                    format!("resampling to {wanted} samples would not fit (memory or the sample cap)")
                } else {
                    format!("try about {wanted} samples, or [sampling] resample = true")
                }
            ));
        }
        if check && batch.rows > 0 {
            let m = moved;
            if m > smallest {
                let factor = (m / smallest).floor() as usize + 1;
                let wanted = (traj.len() - 1) * factor + 1;
                let fits = estimate(wanted).check(budget).err().map(|e| e.to_string());
                let cap = crate::scene::MAX_RESAMPLE;
                if scene.resample
                    && first_pass
                    && factor <= cap
                    && wanted <= crate::scene::MAX_SAMPLES
                    && fits.is_none()
                {
                    warnings.push(format!(
                        "sampling: a body point moved {m:.4} m between samples, more than the smallest obstacle dimension {smallest:.4} m; resampled {} -> {wanted} samples ({factor}x, [sampling] resample = true)",
                        traj.len(),
                    ));
                    traj = refine(&traj, factor);
                    continue;
                }
                let case = if !scene.resample {
                    RiskCase::NotResampled
                } else if !first_pass {
                    RiskCase::Resampled {
                        from: scene.trajectory.len(),
                    }
                } else if factor > cap {
                    RiskCase::PastFactorCap
                } else if wanted > crate::scene::MAX_SAMPLES {
                    RiskCase::PastSampleCap
                } else {
                    RiskCase::NoMemory(fits.unwrap_or_default())
                };
                // said once the verdict is known: a row already in collision at a
                // sample cannot become free between samples
                sampling_risk = Some(SamplingRisk {
                    smallest,
                    samples: traj.len(),
                    case,
                });
            }
        }
        break (outcomes, batch, rows_index, row_moves);
    };
    // the object against the obstacles: the same for every grasp
    warnings.extend(placed.object_in_collision(&traj));
    // links no joint moves: the same contact for every grasp, said once
    warnings.extend(placed.fixed_links_in_contact());
    Ok(Prepared {
        arm_contacts: (0..batch.rows).map(|_| Default::default()).collect(),
        object_path: crate::verdict::ObjectPath::new(scene, &traj),
        trajectory: traj,
        outcomes,
        batch: Arc::new(batch),
        rows_index,
        timing,
        warnings,
        started,
        row_moves,
        sampling_risk,
    })
}

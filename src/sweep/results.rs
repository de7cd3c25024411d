//! What a sweep reports: per grasp its verdict, cost and first collision; the robot,
//! obstacles, backend, warnings and timing.

use std::time::Instant;

use indexmap::IndexMap;
use serde::{Deserialize, Serialize};

use super::rank::{best_rows, ranking};
use super::{Prepared, SweepOptions};
use crate::cost::RowCost;
use crate::error::Result;
use crate::robot::pose_to_matrix;
use crate::scene::Scene;

pub(super) fn trajectory_phase() -> String {
    "trajectory".into()
}

/// The first collision of a grasp.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FirstCollision {
    /// Step index (0-based) over the whole motion: approach, trajectory, retreat.
    pub step: usize,
    /// Where that step lies: "approach", "trajectory" or "retreat".
    #[serde(default = "trajectory_phase")]
    pub phase: String,
    /// The step's index within its phase.
    #[serde(default)]
    pub phase_step: usize,
    /// What the link hit: "obstacle", "self" (another link of the robot) or "object"
    /// (the object the robot carries).
    #[serde(default = "obstacle_kind")]
    pub kind: String,
    /// Body point index (the body sphere that flagged it); null for "self" and
    /// "object".
    pub body_point: Option<usize>,
    /// The link in contact.
    pub link: String,
    /// What it touches: the obstacle's name, for "self" the other link's, for "object"
    /// `object`.
    pub obstacle: String,
    /// For "self": the other link.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub other: Option<String>,
}

fn obstacle_kind() -> String {
    "obstacle".into()
}

impl FirstCollision {
    /// What it says in a sentence: "panda_link6 touches panda_link2 (the arm against
    /// itself) at sample 12".
    pub fn describe(&self) -> String {
        let at = match self.phase.as_str() {
            "trajectory" => format!("sample {}", self.phase_step),
            p => format!("{p}: sample {}", self.phase_step),
        };
        match self.kind.as_str() {
            "self" => format!(
                "{} touches {} (the arm against itself) at {at}",
                self.link, self.obstacle
            ),
            "object" => format!("{} touches the carried object at {at}", self.link),
            _ => format!("{} touches obstacle '{}' at {at}", self.link, self.obstacle),
        }
    }
}

/// One grasp's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct GraspResult {
    /// Position in the scene's grasp list (0-based here, from 1 in JSON and tables).
    #[serde(with = "crate::numbering::one")]
    pub index: usize,
    pub name: String,
    /// `J` of the best branch (1/m); null when infeasible.
    pub cost: Option<f64>,
    /// `J / samples` (1/m): the mean cost of one sample, comparable between runs with
    /// different sampling (`J` itself grows with the number of samples).
    pub mean_cost: Option<f64>,
    pub feasible: bool,
    pub infeasible_reason: Option<String>,
    pub collision_free: Option<bool>,
    /// Samples (steps) at which some link hull touches some obstacle (narrow phase).
    pub colliding_samples: Option<u64>,
    /// Samples (steps) at which two of the robot's links touch (pairs the SRDF or the
    /// scene allows, adjacent links and links on one rigid body left out).
    #[serde(default)]
    pub self_colliding_samples: Option<u64>,
    /// Samples (steps) at which a link not allowed to touch the carried object
    /// touches it; null without a carried object.
    #[serde(default)]
    pub object_colliding_samples: Option<u64>,
    /// A lower bound (m) on the smallest distance between the robot's collision hulls
    /// and any obstacle over the motion; 0 in contact; null when infeasible or without
    /// obstacles.
    pub min_clearance: Option<f64>,
    pub first_collision: Option<FirstCollision>,
    /// The IK branch that scored best.
    pub branch: Option<usize>,
    /// Branches that were feasible.
    pub feasible_branches: usize,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub profile: Option<Vec<f64>>,
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub joints: Option<Vec<Vec<f64>>>,
    /// `base_from_tcp` at every sample as `[x, y, z, qx, qy, qz, qw]` (with
    /// `--emit-targets`, feasible or not): what IK was asked, for independent checks.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub targets: Option<Vec<[f64; 7]>>,
    /// The generator's score, where the grasp file gave one.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub generator_score: Option<f64>,
    /// The grasp: the TCP in the object frame, `[x, y, z, qx, qy, qz, qw]`.
    #[serde(default)]
    pub object_from_tcp: [f64; 7],
    /// The TCP in the world at trajectory sample 0, `[x, y, z, qx, qy, qz, qw]`: FK of
    /// `grasp_joints` (within IK's tolerance of the grasp on the object there); for an
    /// infeasible grasp, the grasp on the object there.
    #[serde(default)]
    pub world_from_tcp: [f64; 7],
    /// The joints (rad, m) of the best branch at trajectory sample 0: the arm at the
    /// grasp. Null when infeasible.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub grasp_joints: Option<Vec<f64>>,
    /// Where the approach starts (`world_from_tcp`, the same layout), with `[approach]`.
    #[serde(skip_serializing_if = "Option::is_none", default)]
    pub approach_from: Option<[f64; 7]>,
}

/// A pose as `[x, y, z, qx, qy, qz, qw]`.
pub fn pose7(p: &crate::robot::Pose) -> [f64; 7] {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
    let v = p.translation.vector;
    [v.x, v.y, v.z, q.i, q.j, q.k, q.w]
}

/// The robot as used.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RobotInfo {
    pub urdf: String,
    pub base: String,
    pub tip: String,
    pub world_from_base: [[f64; 4]; 4],
}

/// An obstacle as used (world frame).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObstacleInfo {
    pub name: String,
    /// The scene obstacle it is a piece of (its own name when it is whole).
    #[serde(default)]
    pub group: String,
    pub planes: Vec<[f64; 4]>,
}

/// An allowed contact as used: these links neither collide with nor add cost for it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct AllowedContact {
    pub obstacle: String,
    pub links: Vec<String>,
}

/// The carried object as the sweep checked it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ObjectInfo {
    /// What it is ("box 0.050 x 0.050 x 0.200 m", "mesh 'can.obj' (384 triangles)").
    pub describe: String,
    /// The links that may touch it, and where that list came from.
    pub allowed: Vec<String>,
    pub allowed_from: String,
    /// The links checked against it.
    pub checked: Vec<String>,
    /// Its shape (object frame, m): a mesh's vertices and triangles (`convex` false),
    /// or the vertices and triangles of its convex hull (`convex` true).
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    pub convex: bool,
    /// `world_from_object` (4x4, row-major) at every step of the motion: approach,
    /// trajectory, retreat.
    pub world_from_object: Vec<[[f64; 4]; 4]>,
}

impl ObjectInfo {
    fn of(scene: &Scene, path: &[crate::robot::Pose]) -> Option<Self> {
        let o = scene.object.as_ref()?;
        let (vertices, triangles) = match (o.parts.is_empty(), &scene.object_surface) {
            (false, Some((v, t))) => (v.clone(), t.clone()),
            _ => (
                o.hull.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
                o.hull.triangles.clone(),
            ),
        };
        Some(ObjectInfo {
            describe: o.describe.clone(),
            allowed: o.allowed.clone(),
            allowed_from: o.allowed_from.clone(),
            checked: o
                .checked
                .iter()
                .map(|&i| {
                    scene.chain.links[scene.self_pairs.links[i].link]
                        .name
                        .clone()
                })
                .collect(),
            convex: o.parts.is_empty(),
            vertices,
            triangles,
            world_from_object: path.iter().map(pose_to_matrix).collect(),
        })
    }
}

/// The whole result of a sweep (the `--json` document).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepReport {
    /// The best grasp (lowest cost among feasible; ties by number); 0-based here,
    /// numbered from 1 in JSON (see [`crate::numbering`]).
    #[serde(with = "crate::numbering::option")]
    pub best: Option<usize>,
    /// Feasible grasps, best first (0-based here, from 1 in JSON).
    #[serde(with = "crate::numbering::list")]
    pub ranking: Vec<usize>,
    pub grasps: Vec<GraspResult>,
    pub robot: RobotInfo,
    pub obstacles: Vec<ObstacleInfo>,
    #[serde(default)]
    pub allowed_contacts: Vec<AllowedContact>,
    /// The meshes obstacle pieces were decomposed from (for replays on the exact mesh).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub mesh_sources: Vec<crate::scene::MeshSource>,
    /// The link pairs the self-collision check decided (for replays).
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub self_pairs: Vec<[String; 2]>,
    /// The carried object, when the scene checks one (for replays and viewers).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub object: Option<ObjectInfo>,
    /// Who computed the cost.
    pub backend: String,
    /// Trajectory samples used (after any resampling).
    pub samples: usize,
    pub body_points: usize,
    pub delta: f64,
    pub warnings: Vec<String>,
    /// Seconds per phase: ik, pack (with the sampling rule's check), cost, narrow, rank,
    /// total.
    pub timing: IndexMap<String, f64>,
}

impl SweepReport {
    /// The report of grasps `start..` of a larger scene ([`Scene::select_grasps`])
    /// numbered as in the whole scene: indices, `best` and `ranking` shifted by `start`.
    pub fn renumber_from(&mut self, start: usize) {
        for g in &mut self.grasps {
            g.index += start;
        }
        for r in &mut self.ranking {
            *r += start;
        }
        if let Some(b) = &mut self.best {
            *b += start;
        }
    }
}

/// The report of a prepared sweep whose rows have their exact verdicts (`costs`, one
/// per batch row), scored by `backend_name`.
#[allow(clippy::too_many_arguments)]
pub(super) fn report(
    scene: &Scene,
    prepared: &Prepared,
    planes: &[Vec<[f64; 4]>],
    costs: Vec<RowCost>,
    backend_name: String,
    mut timing: IndexMap<String, f64>,
    mut warnings: Vec<String>,
    opts: &SweepOptions,
) -> Result<SweepReport> {
    warnings.extend(prepared.sampling_warning(scene, Some(&costs)));
    let outcomes = &prepared.outcomes;
    let rows_index = &prepared.rows_index;
    let steps = prepared.batch.steps;
    let t = Instant::now();
    let n_dof = scene.chain.dof();
    let best_row = best_rows(scene.grasps.len(), rows_index, &costs);
    let base_from_world = scene.world_from_base.inverse();
    let targets_of = |g: usize| -> Option<Vec<[f64; 7]>> {
        opts.emit_targets.then(|| {
            scene
                .tcp_targets(&prepared.trajectory, g)
                .iter()
                .map(|w| pose7(&(base_from_world * w)))
                .collect()
        })
    };
    // the grasp's poses for the planner: in the object, in the world at sample 0 (FK
    // at the grasp's joints `at`, where it has them), and where the approach starts
    let placed = |g: usize,
                  at: Option<&crate::robot::Pose>|
     -> ([f64; 7], [f64; 7], Option<[f64; 7]>) {
        let grasp = &scene.grasps[g];
        let first = prepared
            .trajectory
            .first()
            .copied()
            .unwrap_or_else(crate::robot::Pose::identity);
        let world = match at {
            Some(w) => *w,
            None => first * grasp.object_from_grasp,
        };
        let approach = scene.approach.map(|_| {
            let t = scene.tcp_targets(&prepared.trajectory[..1.min(prepared.trajectory.len())], g);
            pose7(&t[0])
        });
        (pose7(&grasp.object_from_grasp), pose7(&world), approach)
    };
    let grasps: Vec<GraspResult> = scene
        .grasps
        .iter()
        .enumerate()
        .map(|(g, grasp)| {
            let o = &outcomes[g];
            match best_row[g] {
                None => {
                    let (object_from_tcp, world_from_tcp, approach_from) = placed(g, None);
                    GraspResult {
                        index: g,
                        name: grasp.name.clone(),
                        cost: None,
                        mean_cost: None,
                        feasible: false,
                        infeasible_reason: o.failure.clone(),
                        collision_free: None,
                        colliding_samples: None,
                        self_colliding_samples: None,
                        object_colliding_samples: None,
                        min_clearance: None,
                        first_collision: None,
                        branch: None,
                        feasible_branches: 0,
                        profile: None,
                        joints: None,
                        targets: targets_of(g),
                        generator_score: grasp.score,
                        object_from_tcp,
                        world_from_tcp,
                        grasp_joints: None,
                        approach_from,
                    }
                }
                Some(r) => {
                    let c = &costs[r];
                    let branch = rows_index[r].1;
                    let q_all = prepared.row_joints(r);
                    let at = prepared.at_grasp(scene, r);
                    let (object_from_tcp, world_from_tcp, approach_from) =
                        placed(g, at.as_ref().map(|(_, w)| w));
                    let grasp_joints = at.map(|(q, _)| q.to_vec());
                    GraspResult {
                        index: g,
                        name: grasp.name.clone(),
                        cost: Some(c.cost),
                        mean_cost: Some(c.cost / steps.max(1) as f64),
                        feasible: true,
                        infeasible_reason: None,
                        collision_free: Some(c.collision_free()),
                        colliding_samples: Some(c.colliding_samples),
                        self_colliding_samples: Some(c.self_contact.map_or(0, |h| h.samples)),
                        object_colliding_samples: scene
                            .object
                            .as_ref()
                            .map(|_| c.object_contact.map_or(0, |h| h.samples)),
                        min_clearance: c.min_clearance.is_finite().then_some(c.min_clearance),
                        first_collision: first_collision(scene, prepared.trajectory.len(), c),
                        branch: Some(branch),
                        feasible_branches: o.branches.len(),
                        profile: c.profile.clone(),
                        joints: opts
                            .emit_joints
                            .then(|| q_all.chunks(n_dof).map(|s| s.to_vec()).collect()),
                        targets: targets_of(g),
                        generator_score: grasp.score,
                        object_from_tcp,
                        world_from_tcp,
                        grasp_joints,
                        approach_from,
                    }
                }
            }
        })
        .collect();
    let ranking = ranking(&best_row, &costs);
    timing.insert("rank".into(), t.elapsed().as_secs_f64());
    timing.insert("total".into(), prepared.started.elapsed().as_secs_f64());

    Ok(SweepReport {
        best: ranking.first().copied(),
        ranking,
        grasps,
        robot: RobotInfo {
            urdf: scene.urdf.display().to_string(),
            base: scene.chain.base.clone(),
            tip: scene.chain.tip.clone(),
            world_from_base: pose_to_matrix(&scene.world_from_base),
        },
        obstacles: scene
            .obstacles
            .iter()
            .zip(planes)
            .map(|(o, p)| ObstacleInfo {
                name: o.name.clone(),
                group: o.group.clone(),
                planes: p.clone(),
            })
            .collect(),
        mesh_sources: scene.mesh_sources.clone(),
        allowed_contacts: scene
            .allowed_contacts
            .iter()
            .map(|(o, l)| AllowedContact {
                obstacle: o.clone(),
                links: l.clone(),
            })
            .collect(),
        self_pairs: scene
            .self_pairs
            .checked_names(&scene.chain)
            .map(|[a, b]| [a.to_string(), b.to_string()])
            .collect(),
        object: ObjectInfo::of(
            scene,
            prepared
                .object_path
                .as_ref()
                .map_or(&[][..], |p| p.poses.as_slice()),
        ),
        backend: backend_name,
        samples: steps,
        body_points: scene.body_points.len(),
        delta: scene.delta,
        warnings,
        timing,
    })
}

/// A row's first collision, obstacle or self, whichever comes at the earlier step
/// (the obstacle at the same step); `samples` the trajectory's.
fn first_collision(scene: &Scene, samples: usize, c: &RowCost) -> Option<FirstCollision> {
    let at = |step: u32| {
        let (phase, k) = match scene.phase(step as usize, samples) {
            crate::scene::Phase::Approach(k) => ("approach", k),
            crate::scene::Phase::Trajectory(k) => ("trajectory", k),
            crate::scene::Phase::Retreat(k) => ("retreat", k),
        };
        (step as usize, phase.to_string(), k)
    };
    let obstacle = c.first_collision.map(|f| {
        let (step, phase, phase_step) = at(f.step);
        FirstCollision {
            step,
            phase,
            phase_step,
            kind: obstacle_kind(),
            body_point: Some(f.point as usize),
            link: scene.body_points.points[f.point as usize].link.clone(),
            obstacle: scene.obstacles[f.obstacle as usize].name.clone(),
            other: None,
        }
    });
    let myself = c.self_contact.map(|h| {
        let (step, phase, phase_step) = at(h.step);
        let other = scene.chain.links[h.other as usize].name.clone();
        FirstCollision {
            step,
            phase,
            phase_step,
            kind: "self".into(),
            body_point: None,
            link: scene.chain.links[h.link as usize].name.clone(),
            obstacle: other.clone(),
            other: Some(other),
        }
    });
    let object = c.object_contact.map(|h| {
        let (step, phase, phase_step) = at(h.step);
        FirstCollision {
            step,
            phase,
            phase_step,
            kind: "object".into(),
            body_point: None,
            link: scene.chain.links[h.link as usize].name.clone(),
            obstacle: crate::scene::OBJECT_NAME.into(),
            other: None,
        }
    });
    // the earliest step; at one step an obstacle first, then the arm itself
    [obstacle, myself, object]
        .into_iter()
        .flatten()
        .min_by_key(|f| f.step)
}

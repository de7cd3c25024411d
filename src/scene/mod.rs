//! Scenes: the TOML file format, validated into poses, trajectories, grasps and obstacles.
//!
//! Every error names the file, the key (a path such as `obstacles[2].box.size`, with the
//! line where the TOML parser gives one) and what was expected.

mod build_body_points;
mod build_contacts;
mod build_grasps;
mod build_gripper;
use build_gripper::HandAndGrasps;
mod build_ik;
mod build_obstacles;
mod build_robot;
mod build_trajectory;
mod carried;
mod curobo_world;
pub use carried::{CarriedObject, OBJECT_NAME};
mod exact_meshes;
mod grasp_sweeps;
mod moveit_scene;
mod pose_rows;
mod sampling;
mod world_files;
use build_robot::RobotParts;
pub use pose_rows::POSE_COLUMNS;
pub(crate) use pose_rows::{PoseRow, pose_rows};
mod grasp_arrays;
mod imported;
mod obstacles;
pub mod spec;

use std::path::{Path, PathBuf};

use nalgebra::{Rotation3, Translation3, Vector3};

pub use exact_meshes::{ExactCloud, ExactMesh};
pub use grasp_arrays::{ArrayGrasp, array_grasps, read_array};
pub use imported::{DecompositionReport, MAX_CLOUD_BOXES, MeshSource};
pub use obstacles::{
    Obstacle, box_planes, hull_planes, min_width_of_planes, normalise_planes, transform_planes,
};
use spec::{PoseSpec, SceneSpec};

use crate::error::{Error, Result};
use crate::geometry::DecompositionParams;
use crate::ik::{IkMode, IkParams};
use crate::robot::{
    BodyPointParams, BodyPointSet, Chain, ExplicitPoint, MissingMeshes, PointRule, Pose,
    RadiusRule, SphereFitParams, UrdfOptions,
};

/// A straight TCP motion along its own z axis (m), in `samples` steps.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinearMove {
    pub distance: f64,
    pub samples: usize,
}

/// Most samples of an approach or a retreat.
pub const MAX_LINEAR_SAMPLES: usize = 1000;

/// A grasp candidate: the TCP pose in the object frame (the paper's `c x_g`).
#[derive(Debug, Clone, PartialEq)]
pub struct Grasp {
    pub name: String,
    pub object_from_grasp: Pose,
    /// The opening the grasp needs (m, between the pads), where its source gives one
    /// (GraspNet files, synthesis); `None` otherwise.
    pub width: Option<f64>,
    /// The generator's own score, where its file gives one (GraspNet's and
    /// Contact-GraspNet's `scores`, a JSON row's `score`); higher is better.
    pub score: Option<f64>,
}

/// A surface for drawing (m): vertices and triangles (none for a cloud's points).
pub type ObjectSurface = (Vec<[f64; 3]>, Vec<[u32; 3]>);

/// A validated scene. Built by [`Scene::load`]; everything in it has been checked.
#[derive(Debug, Clone)]
pub struct Scene {
    /// The scene file.
    pub path: PathBuf,
    /// The URDF, resolved relative to the scene file.
    pub urdf: PathBuf,
    pub chain: Chain,
    pub world_from_base: Pose,
    pub body_points: BodyPointSet,
    /// `world_from_object(k)`, k = 0..K.
    pub trajectory: Vec<Pose>,
    pub grasps: Vec<Grasp>,
    pub obstacles: Vec<Obstacle>,
    /// What decomposing each mesh obstacle (and environment mesh) gave.
    pub decompositions: Vec<DecompositionReport>,
    /// The meshes obstacle pieces were decomposed from, posed in the world.
    pub mesh_sources: Vec<MeshSource>,
    /// The same meshes read, for the narrow phase to decide contacts on (one per
    /// source, in order).
    pub exact_meshes: Vec<ExactMesh>,
    /// The cloud obstacles as balls, for the narrow phase to decide contacts with
    /// their boxes on.
    pub exact_clouds: Vec<ExactCloud>,
    /// `1/delta` is the largest cost one sample adds.
    pub delta: f64,
    pub ik: IkParams,
    /// IK branches per grasp.
    pub branches: usize,
    /// Seed for the first sample's IK.
    pub ik_seed: Vec<f64>,
    /// Warn on the paper's sampling rule.
    pub sampling_check: bool,
    /// Resample automatically when the rule fails.
    pub resample: bool,
    /// (obstacle, links) pairs of allowed contacts, as given.
    pub allowed_contacts: Vec<(String, Vec<String>)>,
    /// The link pairs the self-collision verdict checks (SRDF-disabled, allowed,
    /// adjacent and rigidly joined pairs left out).
    pub self_pairs: crate::robot::SelfPairs,
    /// What loading noticed (skipped meshes, the paper's radius-0 rule near obstacles).
    pub warnings: Vec<String>,
    /// What the sphere fit did while loading (hulls fitted now, not cached, and the
    /// seconds): a first run on a robot's meshes takes a while.
    pub sphere_fit: crate::robot::FitReport,
    /// The carried object's surface (object frame, m), `[object]` or the
    /// `[grasp_synthesis]` object: a mesh's vertices and triangles, or a cloud's points
    /// (no triangles). For drawing.
    pub object_surface: Option<ObjectSurface>,
    /// The carried object, checked against the arm's links (those allowed to touch it
    /// excepted); `None` when the scene has none or does not check it.
    pub object: Option<CarriedObject>,
    /// The robot's SRDF, when the scene names one or one was found for its URDF.
    pub srdf: Option<crate::robot::Srdf>,
    /// How the SRDF was had: "named by the scene" or "found beside the URDF".
    pub srdf_found: Option<String>,
    /// The robot's parallel-jaw gripper, read when some grasp has a width.
    pub gripper: Option<crate::grasp::Gripper>,
    /// `[approach]`: samples before the trajectory, the TCP moving along its z to the
    /// grasp from `distance` behind it.
    pub approach: Option<LinearMove>,
    /// `[retreat]`: samples after the trajectory, the TCP backing out along its z.
    pub retreat: Option<LinearMove>,
}

/// Where a step of a grasp's motion lies: its phase and its index in that phase.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Phase {
    Approach(usize),
    Trajectory(usize),
    Retreat(usize),
}

impl std::fmt::Display for Phase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Phase::Approach(k) => write!(f, "approach: sample {k}"),
            Phase::Trajectory(k) => write!(f, "sample {k}"),
            Phase::Retreat(k) => write!(f, "retreat: sample {k}"),
        }
    }
}

impl Scene {
    /// The object each obstacle is a piece of: its name up to the first `#` (a mesh's,
    /// cloud's, environment link's or world-file object's pieces are numbered `name#k`);
    /// the pieces of one object are consecutive in [`Scene::obstacles`].
    pub fn obstacle_objects(&self) -> Vec<&str> {
        self.obstacles
            .iter()
            .map(|o| o.name.split('#').next().unwrap_or(&o.name))
            .collect()
    }

    /// Per obstacle, the body points an allowed contact skips ([`Obstacle::skipped_points`]).
    pub fn point_skips(&self) -> Vec<Option<&[bool]>> {
        self.obstacles
            .iter()
            .map(Obstacle::skipped_points)
            .collect()
    }

    /// Obstacle planes (world frame, one list per scene obstacle, in scene order) as
    /// every backend takes them: packed in f32, with the allowed contacts' skips and
    /// the pieces grouped into their objects.
    pub fn pack_obstacles(&self, planes: &[Vec<[f64; 4]>]) -> crate::batch::PackedObstacles {
        crate::batch::PackedObstacles::new(planes.iter().map(|p| p.as_slice()))
            .with_skips(&self.point_skips())
            .with_objects(&self.obstacle_objects())
    }

    /// What loading did that took a while and will not be redone (spheres fitted and
    /// meshes decomposed now, kept in the cache): one sentence each, for a command line
    /// to say.
    pub fn first_run_notes(&self) -> Vec<String> {
        let kept = match crate::robot::cache_dir() {
            Some(d) => format!("kept in {} for the next runs", d.display()),
            None => "POSTGRASP_CACHE_DIR=off: done again next time".into(),
        };
        let f = &self.sphere_fit;
        let mut out = Vec::new();
        if f.fitted > 0 {
            out.push(format!(
                "fitted spheres to {} of {} collision hulls in {:.1} s (a first run on these meshes; {kept})",
                f.fitted, f.hulls, f.seconds
            ));
        }
        for d in self.decompositions.iter().filter(|d| !d.cached) {
            out.push(format!(
                "mesh '{}': {} triangles decomposed into {} convex pieces in {:.1} s (a first run on this mesh; {kept})",
                d.name, d.triangles, d.pieces, d.seconds
            ));
        }
        out
    }

    /// Keep only grasps `start..end` (0-based, in scene order): a chunk of a large
    /// scene, swept on its own. Every grasp's result is its own (IK, cost and verdict
    /// of one grasp do not depend on the others); [`crate::sweep::SweepReport::renumber_from`]
    /// gives the chunk's report the whole scene's numbers.
    pub fn select_grasps(&mut self, start: usize, end: usize) -> crate::error::Result<()> {
        let n = self.grasps.len();
        if start > end || end > n {
            return Err(crate::error::Error::Invalid(format!(
                "{}: grasps {start}..{end} (0-based, end excluded): the scene has {n}",
                self.path.display()
            )));
        }
        self.grasps = self.grasps[start..end].to_vec();
        Ok(())
    }

    /// Steps of every grasp's motion for a trajectory of `samples` samples: the
    /// approach's, the trajectory's, the retreat's.
    pub fn steps(&self, samples: usize) -> usize {
        self.approach.map_or(0, |a| a.samples) + samples + self.retreat.map_or(0, |r| r.samples)
    }

    /// The phase of step `k` of a motion over a trajectory of `samples` samples.
    pub fn phase(&self, k: usize, samples: usize) -> Phase {
        let a = self.approach.map_or(0, |a| a.samples);
        if k < a {
            Phase::Approach(k)
        } else if k < a + samples {
            Phase::Trajectory(k - a)
        } else {
            Phase::Retreat(k - a - samples)
        }
    }

    /// `world_from_tcp` at every step of grasp `g`'s motion along `traj` (world from
    /// object per sample): the approach (from `distance` behind the grasp along the
    /// TCP's z, ending one step short of it), the trajectory, the retreat (from one
    /// step past the last sample to `distance` behind it).
    pub fn tcp_targets(&self, traj: &[Pose], g: usize) -> Vec<Pose> {
        let grasp = self.grasps[g].object_from_grasp;
        let back =
            |d: f64| Pose::from_parts(Translation3::new(0.0, 0.0, -d), Rotation3::identity());
        let mut out = Vec::with_capacity(self.steps(traj.len()));
        if let (Some(a), Some(first)) = (self.approach, traj.first()) {
            let at = first * grasp;
            for i in 0..a.samples {
                out.push(at * back(a.distance * (a.samples - i) as f64 / a.samples as f64));
            }
        }
        out.extend(traj.iter().map(|w| w * grasp));
        if let (Some(r), Some(last)) = (self.retreat, traj.last()) {
            let at = last * grasp;
            for i in 1..=r.samples {
                out.push(at * back(r.distance * i as f64 / r.samples as f64));
            }
        }
        out
    }
}

/// Context for error messages: the file being read.
pub(crate) struct Ctx<'a> {
    pub file: &'a Path,
}

impl Ctx<'_> {
    pub fn err(&self, key: impl Into<String>, message: impl Into<String>) -> Error {
        Error::Scene {
            file: self.file.to_path_buf(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// The text of `file`, which `key` names; an error naming both when it cannot be read.
    pub fn read_text(&self, key: &str, file: &Path) -> Result<String> {
        std::fs::read_to_string(file).map_err(|e| {
            self.err(
                key,
                format!(
                    "cannot read '{}': {}",
                    file.display(),
                    crate::error::os_message(&e)
                ),
            )
        })
    }

    pub fn finite(&self, key: &str, v: &[f64]) -> Result<()> {
        match v.iter().position(|x| !x.is_finite()) {
            None => Ok(()),
            Some(i) => Err(self.err(
                key,
                format!("element {} is {}, expected a finite number", i + 1, v[i]),
            )),
        }
    }

    pub fn pose(&self, key: &str, p: &PoseSpec) -> Result<Pose> {
        self.finite(&format!("{key}.xyz"), &p.xyz)?;
        crate::math::pose::check_coordinates(&p.xyz)
            .map_err(|m| self.err(format!("{key}.xyz"), m))?;
        let rot = match (p.rpy, p.quat) {
            (Some(_), Some(_)) => return Err(self.err(key, "give rpy or quat, not both")),
            (Some(rpy), None) => {
                self.finite(&format!("{key}.rpy"), &rpy)?;
                Rotation3::from_euler_angles(rpy[0], rpy[1], rpy[2])
            }
            (None, Some(q)) => {
                self.finite(&format!("{key}.quat"), &q)?;
                quat_rotation(q)
                    .ok_or_else(|| self.err(format!("{key}.quat"), "zero-length quaternion"))?
            }
            (None, None) => Rotation3::identity(),
        };
        Ok(Pose::from_parts(
            Translation3::from(Vector3::from(p.xyz)),
            rot,
        ))
    }
}

/// The range of `[cost] delta` (m): below 1e-6 the cost of one colliding sample
/// (1/delta) outgrows f32 sums; above 10 m the cost no longer tells near from far.
pub const DELTA_RANGE: (f64, f64) = (1e-6, 10.0);
/// The largest body-point radius (m).
pub const MAX_BODY_RADIUS: f64 = 10.0;
/// Most trajectory samples (after resampling too): a million samples is far past the
/// paper's sampling rule for any real motion.
pub const MAX_SAMPLES: usize = 1_000_000;
/// Most grasps in one scene (sweeps and files together).
pub const MAX_GRASPS: usize = crate::grasp::MAX_COUNT;
/// Most obstacles in one scene.
pub const MAX_OBSTACLES: usize = 1024;
/// Most planes over all obstacles of a scene.
pub const MAX_SCENE_PLANES: usize = 16_384;
/// Most points per link segment (`rule = "per_segment"`).
pub const MAX_PER_SEGMENT: usize = 1000;
/// Most resampling: `[sampling] resample` refines at most this many times.
pub const MAX_RESAMPLE: usize = 16;

pub use crate::math::pose::quat_rotation;
use grasp_sweeps::{json_grasps, sweep_grasps};
pub use sampling::{interpolate, refine, resample_waypoints};

impl Scene {
    /// Read and validate a scene file.
    pub fn load(path: &Path) -> Result<Scene> {
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        Self::from_toml(&text, path)
    }

    /// Validate scene text; `path` names it in errors and anchors relative paths.
    pub fn from_toml(text: &str, path: &Path) -> Result<Scene> {
        let ctx = Ctx { file: path };
        let spec: SceneSpec = toml::from_str(text).map_err(|e| {
            let msg = e.message().to_string();
            let line = e
                .span()
                .map(|s| {
                    format!(
                        "line {}",
                        text[..s.start.min(text.len())].lines().count().max(1)
                    )
                })
                .unwrap_or_default();
            ctx.err(line, msg)
        })?;
        Self::build(&spec, path)
    }

    /// A scene from its typed spec (the TOML's shape, as `toml::from_str` gives it, or
    /// built in memory); `path` names it in errors and anchors its relative paths.
    pub fn build(spec: &SceneSpec, path: &Path) -> Result<Scene> {
        let ctx = Ctx { file: path };
        let dir = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &str| -> PathBuf {
            let p = Path::new(p);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        };

        let RobotParts {
            urdf,
            package_paths,
            robot,
            srdf,
            chain,
            mut warnings,
            world_from_base,
        } = build_robot::robot(&ctx, spec, dir, &resolve)?;

        let skipped = chain.skipped_meshes.len();
        if skipped > 0 && skipped * 2 >= skipped + chain.mesh_files.len() {
            warnings.push(format!(
                "robot: {skipped} of {} collision meshes were skipped (missing_meshes = \"skip\"): the body points cover only what is left, so a collision-free verdict does not hold for the robot",
                skipped + chain.mesh_files.len()
            ));
        }

        // body points
        let params = build_body_points::body_point_params(&ctx, &spec.body_points)?;
        let (body_points, fit) = BodyPointSet::new_with_report(&chain, &params)
            .map_err(|e| ctx.err("body_points", e.to_string()))?;
        if body_points.is_empty() {
            return Err(ctx.err(
                "body_points",
                "no body points (rule \"fitted\" needs links with collision geometry)",
            ));
        }

        let trajectory = build_trajectory::trajectory(&ctx, &spec.trajectory, &resolve)?;

        let HandAndGrasps {
            grasps,
            gripper,
            object_surface,
        } = build_gripper::hand_and_grasps(
            &ctx,
            spec,
            &resolve,
            (&chain, &robot, srdf.as_ref().map(|s| &s.0)),
            &trajectory,
            &mut warnings,
        )?;

        // obstacles
        if spec.obstacles.len() > MAX_OBSTACLES {
            return Err(ctx.err(
                "obstacles",
                format!(
                    "{} obstacles: a scene takes at most {MAX_OBSTACLES}",
                    spec.obstacles.len()
                ),
            ));
        }
        let (obstacles, decompositions, mesh_sources, exact_clouds) =
            build_obstacles::obstacles(&ctx, &spec.obstacles, &resolve, &package_paths)?;
        let total_planes: usize = obstacles.iter().map(|o: &Obstacle| o.planes.len()).sum();
        if total_planes > MAX_SCENE_PLANES {
            return Err(ctx.err(
                "obstacles",
                format!("{total_planes} planes in all: a scene takes at most {MAX_SCENE_PLANES}"),
            ));
        }

        let exact_meshes = exact_meshes::exact_meshes(&mesh_sources, &obstacles)
            .map_err(|m| ctx.err("obstacles", m))?;
        for (e, s) in exact_meshes.iter().zip(&mesh_sources) {
            let what = format!(
                "mesh obstacle '{}' ('{}')",
                s.pieces
                    .first()
                    .map_or("", |p| p.split('#').next().unwrap_or(p)),
                e.file.display()
            );
            // a robot's world is not kilometres across
            warnings.extend(exact_meshes::size_hint(&what, e.extent(), 50.0));
        }

        // the object first: an allowed contact may name it
        let mut object_warnings = Vec::new();
        let self_pairs = build_contacts::self_pairs(
            &ctx,
            &spec.allowed_self_contacts,
            &chain,
            srdf.as_ref().map(|s| &s.0),
        )?;

        let hand = gripper.as_ref().map(|g| g.hand.clone()).or_else(|| {
            srdf.as_ref()
                .and_then(|s| s.0.end_effector_hand(&robot))
                .filter(|h| chain.link_index(h).is_some())
        });
        let end_effector_links = srdf
            .as_ref()
            .map(|s| s.0.end_effector_links(&robot))
            .unwrap_or_default();
        let (object, object_surface) = carried::carried_object(
            &ctx,
            spec,
            &resolve,
            &carried::CarriedInputs {
                synthesized: spec
                    .grasp_synthesis
                    .as_ref()
                    .map(|g| g.object.as_str())
                    .zip(object_surface.as_ref()),
                chain: &chain,
                hand: hand.as_deref(),
                end_effector_links: &end_effector_links,
                self_pairs: &self_pairs,
            },
            &mut object_warnings,
        )?;

        let mut obstacles = obstacles;
        let allowed_contacts = build_contacts::allowed_contacts(
            &ctx,
            &spec.allowed_contacts,
            &mut obstacles,
            (&chain, &body_points),
            object.is_some(),
        )?;
        if matches!(params.rule, PointRule::Paper | PointRule::PerSegment(_))
            && params.radius == RadiusRule::Zero
            && !obstacles.is_empty()
        {
            warnings.push(
                "body points: the paper's radius-0 points see only the links' axes, so a verdict of collision-free does not hold for the links' real geometry (the default rule \"fitted\" does)".into(),
            );
        }

        warnings.extend(object_warnings);

        let (delta, ik_params, branches, ik_seed) =
            build_ik::cost_and_ik(&ctx, spec, &chain, srdf.as_ref().map(|s| &s.0))?;
        let approach = build_ik::linear_move(&ctx, "approach", &spec.approach)?;
        let retreat = build_ik::linear_move(&ctx, "retreat", &spec.retreat)?;
        let (srdf, srdf_found) = match srdf {
            Some((s, found)) => (Some(s), Some(found)),
            None => (None, None),
        };
        Ok(Scene {
            srdf,
            srdf_found,
            approach,
            retreat,
            object_surface,
            object,
            gripper,
            path: path.to_path_buf(),
            urdf,
            chain,
            world_from_base,
            body_points,
            trajectory,
            grasps,
            obstacles,
            decompositions,
            mesh_sources,
            exact_meshes,
            exact_clouds,
            delta,
            ik: ik_params,
            branches,
            ik_seed,
            sampling_check: spec.sampling.check.unwrap_or(true),
            resample: spec.sampling.resample.unwrap_or(false),
            allowed_contacts,
            self_pairs,
            warnings,
            sphere_fit: fit,
        })
    }
}

/// Keep the elements of `v` whose flag in `keep` is set.
fn keep_only<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    v.retain(|_| *k.next().unwrap_or(&true));
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Regression for parsing rows in parallel: the first bad row in the file is the
    /// one named, a header only counts as the first row, and rows keep their order.
    #[test]
    fn pose_rows_in_parallel_report_the_first_bad_row() {
        let file = Path::new("grasps.csv");
        let ctx = Ctx { file };
        let good = "0.1,0,0,0,0,0,1";
        let mut text = String::from("# grasps\nx,y,z,qx,qy,qz,qw\n");
        for i in 0..500 {
            text.push_str(&format!("{},0,0,0,0,0,1\n", i as f64 * 0.001));
        }
        let rows = pose_rows(&ctx, &text, "grasps", false).unwrap();
        assert_eq!(rows.len(), 500);
        assert!(
            rows.iter()
                .enumerate()
                .all(|(i, r)| (r.1.translation.x - i as f64 * 0.001).abs() < 1e-12)
        );
        // line 4 has a bad cell, line 6 a NaN, line 400 too few numbers: line 4 is named
        let mut bad: Vec<String> = (0..500).map(|_| good.to_string()).collect();
        bad[3] = "0.1,zero,0,0,0,0,1".into();
        bad[5] = "NaN,0,0,0,0,0,1".into();
        bad[399] = "0.1,0,0".into();
        let e = pose_rows(&ctx, &bad.join("\n"), "grasps", false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasps row 4") && e.contains("'zero'"), "{e}");
        bad[3] = good.into();
        let e = pose_rows(&ctx, &bad.join("\n"), "grasps", false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("grasps row 6") && e.contains("finite"), "{e}");
        // a header anywhere but first is a bad row
        let e = pose_rows(
            &ctx,
            &format!("{good}\nx,y,z,qx,qy,qz,qw\n"),
            "grasps",
            false,
        )
        .unwrap_err()
        .to_string();
        assert!(e.contains("grasps row 2"), "{e}");
    }
}

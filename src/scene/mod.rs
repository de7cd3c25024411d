//! Scenes: the TOML file format, validated into poses, trajectories, grasps and obstacles.
//!
//! Every error names the file, the key (a path such as `obstacles[2].box.size`, with the
//! line where the TOML parser gives one) and what was expected.

mod grasp_arrays;
mod imported;
mod obstacles;
pub mod spec;

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Rotation3, Translation3, Vector3};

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
    /// Per obstacle, the body points it skips (allowed contacts); `None`: none.
    pub point_skips: Vec<Option<Vec<bool>>>,
    /// (obstacle, links) pairs of allowed contacts, as given.
    pub allowed_contacts: Vec<(String, Vec<String>)>,
    /// What loading noticed (skipped meshes, the paper's radius-0 rule near obstacles).
    pub warnings: Vec<String>,
    /// Per grasp, its width (m) where its source gives one (synthesis, GraspNet, a
    /// grasp file's `width`): the hand is checked at the grasp open to it.
    pub grasp_widths: Vec<Option<f64>>,
    /// The `[grasp_synthesis]` object's surface (object frame, m): a mesh's vertices and
    /// triangles, or a cloud's points (no triangles). For drawing.
    pub object_surface: Option<ObjectSurface>,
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
        self.grasp_widths = self.grasp_widths[start..end].to_vec();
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
pub const MAX_GRASPS: usize = 10_000_000;
/// Most obstacles in one scene.
pub const MAX_OBSTACLES: usize = 1024;
/// Most planes over all obstacles of a scene.
pub const MAX_SCENE_PLANES: usize = 16_384;
/// Most points per link segment (`rule = "per_segment"`).
pub const MAX_PER_SEGMENT: usize = 1000;
/// Most resampling: `[sampling] resample` refines at most this many times.
pub const MAX_RESAMPLE: usize = 16;

pub use crate::math::pose::quat_rotation;

/// One row of a pose file: its name (if given), pose and width (m, if given).
pub(crate) type PoseRow = (Option<String>, Pose, Option<f64>);

/// Parse `x,y,z,qx,qy,qz,qw` rows (CSV; an optional leading name column; a header row
/// is allowed). With names, a row may also end in `width,quality` (what `postgrasp
/// grasps --csv` writes). Returns (name, pose, width) per row.
pub(crate) fn pose_rows(ctx: &Ctx, text: &str, key: &str, names: bool) -> Result<Vec<PoseRow>> {
    use rayon::prelude::*;
    let lines: Vec<(usize, &str)> = text
        .lines()
        .enumerate()
        .map(|(ln, line)| (ln, line.trim()))
        .filter(|(_, line)| !line.is_empty() && !line.starts_with('#'))
        .collect();
    // rows parse apart (in parallel: grasp files run to many thousands of rows); the
    // first row in the file that fails is the one reported
    let rows: Vec<Result<Option<PoseRow>>> = lines
        .par_iter()
        .enumerate()
        .map(|(i, &(ln, line))| pose_row(ctx, key, ln, line, i == 0, names))
        .collect();
    rows.into_iter().filter_map(Result::transpose).collect()
}

/// One row of [`pose_rows`] (`line`: trimmed, not empty, not a comment, at 0-based
/// line `ln` of `key`'s file): `None` for a header (`first`: the file's first row, and
/// no cell of it a number).
fn pose_row(
    ctx: &Ctx,
    key: &str,
    ln: usize,
    line: &str,
    first: bool,
    names: bool,
) -> Result<Option<PoseRow>> {
    // formatted only for an error
    let at = || format!("{key} row {}", ln + 1);
    let cells: Vec<&str> = line.split(',').map(|c| c.trim()).collect();
    let (name, nums) = if names && (cells.len() == 8 || cells.len() == 10) {
        (Some(cells[0].to_string()), &cells[1..])
    } else {
        (None, &cells[..])
    };
    let parsed: std::result::Result<Vec<f64>, _> = nums.iter().map(|c| c.parse::<f64>()).collect();
    let Ok(v) = parsed else {
        if first && nums.iter().all(|c| c.parse::<f64>().is_err()) {
            return Ok(None);
        }
        let bad = nums
            .iter()
            .position(|c| c.parse::<f64>().is_err())
            .unwrap_or(0);
        return Err(ctx.err(
            at(),
            format!(
                "column {} ('{}') is not a number",
                bad + 1 + name.is_some() as usize,
                nums[bad]
            ),
        ));
    };
    let width = if name.is_some() && v.len() == 9 {
        let w = v[7];
        if !(w.is_finite() && w >= 0.0) {
            return Err(ctx.err(
                at(),
                format!("width {w} is not a width (a finite number >= 0, m)"),
            ));
        }
        Some(w)
    } else {
        None
    };
    let v = if width.is_some() { &v[..7] } else { &v[..] };
    if v.len() != 7 {
        return Err(ctx.err(
            at(),
            format!(
                "expected 7 numbers x,y,z,qx,qy,qz,qw{}, got {}",
                if names {
                    " (after an optional name)"
                } else {
                    ""
                },
                v.len()
            ),
        ));
    }
    if v.iter().any(|x| !x.is_finite()) {
        ctx.finite(&at(), v)?;
    }
    crate::robot::check_coordinates(&[v[0], v[1], v[2]]).map_err(|m| ctx.err(at(), m))?;
    let rot = quat_rotation([v[3], v[4], v[5], v[6]])
        .ok_or_else(|| ctx.err(at(), "zero-length quaternion"))?;
    Ok(Some((
        name,
        Pose::from_parts(Translation3::new(v[0], v[1], v[2]), rot),
        width,
    )))
}

/// Samples spaced evenly along waypoints: length `|dp| + w * angle`, translation
/// linear, rotation by slerp.
pub fn resample_waypoints(way: &[Pose], samples: usize, rotation_weight: f64) -> Vec<Pose> {
    let seg: Vec<f64> = way
        .windows(2)
        .map(|w| {
            (w[1].translation.vector - w[0].translation.vector).norm()
                + rotation_weight * (w[0].rotation.inverse() * w[1].rotation).angle()
        })
        .collect();
    let total: f64 = seg.iter().sum();
    let uniform = total.is_nan() || total <= 0.0;
    let n_seg = seg.len();
    (0..samples)
        .map(|k| {
            let f = k as f64 / (samples - 1) as f64;
            let (i, t) = if uniform {
                let x = f * n_seg as f64;
                let i = (x.floor() as usize).min(n_seg - 1);
                (i, x - i as f64)
            } else {
                let target = f * total;
                let mut acc = 0.0;
                let mut pick = (n_seg - 1, 1.0);
                for (i, l) in seg.iter().enumerate() {
                    if target <= acc + l || i == n_seg - 1 {
                        pick = (
                            i,
                            if *l > 0.0 {
                                ((target - acc) / l).clamp(0.0, 1.0)
                            } else {
                                0.0
                            },
                        );
                        break;
                    }
                    acc += l;
                }
                pick
            };
            interpolate(&way[i], &way[i + 1], t)
        })
        .collect()
}

/// Linear translation and slerp rotation between two poses.
pub fn interpolate(a: &Pose, b: &Pose, t: f64) -> Pose {
    let tr = a.translation.vector.lerp(&b.translation.vector, t);
    Pose::from_parts(Translation3::from(tr), a.rotation.slerp(&b.rotation, t))
}

/// Insert `factor - 1` interpolated poses between consecutive samples.
pub fn refine(traj: &[Pose], factor: usize) -> Vec<Pose> {
    let mut out = Vec::with_capacity((traj.len() - 1) * factor + 1);
    for w in traj.windows(2) {
        for s in 0..factor {
            out.push(interpolate(&w[0], &w[1], s as f64 / factor as f64));
        }
    }
    if let Some(last) = traj.last() {
        out.push(*last);
    }
    out
}

fn frame_from_z_x(z: Vector3<f64>, x: Vector3<f64>) -> Rotation3<f64> {
    let z = z.normalize();
    let x = (x - z * z.dot(&x)).normalize();
    let y = z.cross(&x);
    Rotation3::from_matrix_unchecked(Matrix3::from_columns(&[x, y, z]))
}

fn linspace(a: f64, b: f64, n: usize) -> Vec<f64> {
    if n == 1 {
        return vec![0.5 * (a + b)];
    }
    (0..n)
        .map(|i| a + (b - a) * i as f64 / (n - 1) as f64)
        .collect()
}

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
        let dir = path.parent().unwrap_or(Path::new("."));
        let resolve = |p: &str| -> PathBuf {
            let p = Path::new(p);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                dir.join(p)
            }
        };

        // robot
        let mut package_paths = Vec::new();
        for (i, p) in spec.robot.package_paths.iter().enumerate() {
            let d = resolve(p);
            if !d.is_dir() {
                return Err(ctx.err(
                    format!("robot.package_paths[{i}]"),
                    format!("no such folder '{}'", d.display()),
                ));
            }
            package_paths.push(d);
        }
        let urdf = if spec.robot.urdf.starts_with("package://") {
            // found as a mesh of the robot would be: package_paths, ROS_PACKAGE_PATH,
            // AMENT_PREFIX_PATH, then upward from the scene's folder
            crate::geometry::MeshResolver::new(dir, package_paths.clone())
                .resolve(&spec.robot.urdf)
                .map_err(|tried| {
                    ctx.err(
                        "robot.urdf",
                        crate::geometry::not_found_message(&spec.robot.urdf, &tried),
                    )
                })?
        } else {
            resolve(&spec.robot.urdf)
        };
        if !urdf.exists() {
            return Err(ctx.err("robot.urdf", format!("no such file '{}'", urdf.display())));
        }
        let missing_meshes = match spec.robot.missing_meshes.as_deref() {
            None | Some("error") => MissingMeshes::Error,
            Some("skip") => MissingMeshes::Skip,
            Some(m) => {
                return Err(ctx.err(
                    "robot.missing_meshes",
                    format!("'{m}' is not one of error, skip"),
                ));
            }
        };
        let (robot, expanded_with) = crate::robot::read_urdf(&urdf)?;
        let mut srdf_warnings = Vec::new();
        let srdf = find_srdf(
            &ctx,
            &spec.robot,
            &urdf,
            &robot,
            &resolve,
            &mut srdf_warnings,
        )?;
        let (base, tip) = robot_ends(&ctx, &spec.robot, srdf.as_ref().map(|s| &s.0), &robot)?;
        let chain = Chain::from_read_urdf(
            &robot,
            &urdf,
            expanded_with,
            &base,
            &tip,
            &UrdfOptions {
                package_paths: package_paths.clone(),
                missing_meshes,
                ..UrdfOptions::default()
            },
        )?;
        let mut warnings: Vec<String> = srdf_warnings;
        warnings.extend(chain.warnings.iter().map(|w| format!("robot: {w}")));
        warnings.extend(chain.skipped_meshes.iter().map(|(l, f)| {
            format!("robot: link '{l}': collision mesh '{f}' not found or unreadable; skipped")
        }));
        let world_from_base = ctx.pose("robot.base_pose", &spec.robot.base_pose)?;

        // body points
        let bp = &spec.body_points;
        let radius = match &bp.radius {
            None => RadiusRule::Zero,
            Some(toml::Value::Float(r)) => RadiusRule::Fixed(*r),
            Some(toml::Value::Integer(r)) => RadiusRule::Fixed(*r as f64),
            Some(toml::Value::String(s)) if s == "collision" => RadiusRule::FromCollision,
            Some(v) => {
                return Err(ctx.err(
                    "body_points.radius",
                    format!("expected a number (m) or \"collision\", got {v}"),
                ));
            }
        };
        if let RadiusRule::Fixed(r) = radius
            && !(r.is_finite() && (0.0..=MAX_BODY_RADIUS).contains(&r))
        {
            return Err(ctx.err(
                "body_points.radius",
                format!("{r} is outside [0, {MAX_BODY_RADIUS}] m"),
            ));
        }
        if bp.tolerance.is_some() && bp.rule != "fitted" {
            return Err(ctx.err(
                "body_points.tolerance",
                format!("tolerance applies to rule \"fitted\", not \"{}\"", bp.rule),
            ));
        }
        let rule = match bp.rule.as_str() {
            "fitted" => {
                if bp.radius.is_some() {
                    return Err(ctx.err(
                        "body_points.radius",
                        "rule \"fitted\" sets its own radii (give tolerance instead)",
                    ));
                }
                let fp = SphereFitParams {
                    tolerance: bp.tolerance.unwrap_or(0.01),
                    sample_spacing: bp
                        .sample_spacing
                        .unwrap_or(SphereFitParams::default().sample_spacing),
                    ..SphereFitParams::default()
                };
                fp.validate()
                    .map_err(|m| ctx.err("body_points.tolerance", m))?;
                PointRule::Fitted(fp)
            }
            "paper" => PointRule::Paper,
            "collision" => PointRule::Collision,
            "per_segment" => {
                let n = bp.per_segment.ok_or_else(|| {
                    ctx.err(
                        "body_points.per_segment",
                        "rule \"per_segment\" needs per_segment = N",
                    )
                })?;
                if !(1..=MAX_PER_SEGMENT).contains(&n) {
                    return Err(ctx.err(
                        "body_points.per_segment",
                        format!("{n}: must be between 1 and {MAX_PER_SEGMENT}"),
                    ));
                }
                PointRule::PerSegment(n)
            }
            "explicit" => {
                if bp.points.is_empty() {
                    return Err(ctx.err(
                        "body_points.points",
                        "rule \"explicit\" needs at least one point",
                    ));
                }
                let mut list = Vec::new();
                for (i, p) in bp.points.iter().enumerate() {
                    ctx.finite(&format!("body_points.points[{i}].offset"), &p.offset)?;
                    if p.offset.iter().any(|v| v.abs() > 10.0) {
                        return Err(ctx.err(
                            format!("body_points.points[{i}].offset"),
                            format!("{:?}: more than 10 m from its link", p.offset),
                        ));
                    }
                    if let Some(r) = p.radius
                        && !(r.is_finite() && (0.0..=MAX_BODY_RADIUS).contains(&r))
                    {
                        return Err(ctx.err(
                            format!("body_points.points[{i}].radius"),
                            format!("{r} is outside [0, {MAX_BODY_RADIUS}] m"),
                        ));
                    }
                    list.push(ExplicitPoint {
                        link: p.link.clone(),
                        offset: p.offset,
                        radius: p.radius,
                    });
                }
                PointRule::Explicit(list)
            }
            other => {
                return Err(ctx.err(
                    "body_points.rule",
                    format!(
                        "'{other}' is not one of fitted, paper, per_segment, collision, explicit"
                    ),
                ));
            }
        };
        let params = BodyPointParams {
            rule,
            radius,
            sample_spacing: bp.sample_spacing.unwrap_or(0.005),
        };
        let body_points = BodyPointSet::new(&chain, &params)
            .map_err(|e| ctx.err("body_points", e.to_string()))?;
        if body_points.is_empty() {
            return Err(ctx.err(
                "body_points",
                "no body points (rule \"fitted\" needs links with collision geometry)",
            ));
        }

        // trajectory
        let t = &spec.trajectory;
        let given = [
            !t.waypoints.is_empty(),
            !t.poses.is_empty(),
            t.csv.is_some(),
        ];
        if given.iter().filter(|g| **g).count() != 1 {
            return Err(ctx.err(
                "trajectory",
                "give exactly one of waypoints (with samples), poses, csv",
            ));
        }
        let trajectory = if !t.waypoints.is_empty() {
            let way: Vec<Pose> = t
                .waypoints
                .iter()
                .enumerate()
                .map(|(i, w)| ctx.pose(&format!("trajectory.waypoints[{i}]"), w))
                .collect::<Result<_>>()?;
            if way.len() < 2 {
                return Err(ctx.err("trajectory.waypoints", "need at least 2 waypoints"));
            }
            let samples = t
                .samples
                .ok_or_else(|| ctx.err("trajectory.samples", "waypoints need a sample count"))?;
            if samples < 2 {
                return Err(ctx.err(
                    "trajectory.samples",
                    format!("need at least 2 samples, got {samples}"),
                ));
            }
            if samples > MAX_SAMPLES {
                return Err(ctx.err(
                    "trajectory.samples",
                    format!("{samples} samples: a trajectory takes at most {MAX_SAMPLES}"),
                ));
            }
            let w = t.rotation_weight.unwrap_or(0.1);
            if !(w.is_finite() && (0.0..=100.0).contains(&w)) {
                return Err(ctx.err(
                    "trajectory.rotation_weight",
                    format!("{w} is outside [0, 100] m/rad"),
                ));
            }
            resample_waypoints(&way, samples, w)
        } else if !t.poses.is_empty() {
            if t.samples.is_some() {
                return Err(ctx.err("trajectory.samples", "samples applies to waypoints only"));
            }
            t.poses
                .iter()
                .enumerate()
                .map(|(i, w)| ctx.pose(&format!("trajectory.poses[{i}]"), w))
                .collect::<Result<_>>()?
        } else {
            let file = resolve(t.csv.as_deref().unwrap_or_default());
            let text = std::fs::read_to_string(&file).map_err(|e| {
                ctx.err(
                    "trajectory.csv",
                    format!(
                        "cannot read '{}': {}",
                        file.display(),
                        crate::error::os_message(&e)
                    ),
                )
            })?;
            let fctx = Ctx { file: &file };
            pose_rows(&fctx, &text, "trajectory", false)?
                .into_iter()
                .map(|(_, p, _)| p)
                .collect()
        };
        if trajectory.len() < 2 {
            return Err(ctx.err(
                "trajectory",
                format!("need at least 2 samples, got {}", trajectory.len()),
            ));
        }
        if trajectory.len() > MAX_SAMPLES {
            return Err(ctx.err(
                "trajectory",
                format!(
                    "{} samples: a trajectory takes at most {MAX_SAMPLES}",
                    trajectory.len()
                ),
            ));
        }

        // grasps
        let mut grasps = Vec::new();
        for (i, g) in spec.grasps.iter().enumerate() {
            grasps.push(Grasp {
                name: g
                    .name
                    .clone()
                    .unwrap_or_else(|| format!("g{}", grasps.len() + 1)),
                object_from_grasp: ctx.pose(&format!("grasps[{i}].pose"), &g.pose)?,
            });
        }
        for (i, s) in spec.grasp_sweeps.iter().enumerate() {
            let key = format!("grasp_sweeps[{i}]");
            grasps.extend(sweep_grasps(&ctx, &key, s)?);
        }
        // widths where a file gives them (GraspNet), for the filter
        let mut widths: Vec<Option<f64>> = vec![None; grasps.len()];
        for (i, f) in spec.grasp_files.iter().enumerate() {
            let key = format!("grasp_files[{i}]");
            let (path, array_key, format, frame) = match f {
                spec::GraspFileSpec::Path(p) => (p.clone(), None, None, None),
                spec::GraspFileSpec::Table(t) => (
                    t.file.clone(),
                    t.key.clone(),
                    t.format.clone(),
                    t.frame.clone(),
                ),
            };
            let file = resolve(&path);
            let generator_from_tcp = match &frame {
                Some(p) => ctx.pose(&format!("{key}.frame"), p)?,
                None => Pose::identity(),
            };
            let ext = crate::geometry::extension(&file);
            let stem = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            if ext == "npy" || ext == "npz" {
                let (shape, values) = grasp_arrays::read_array(&file, array_key.as_deref())
                    .map_err(|m| ctx.err(&key, format!("'{}': {m}", file.display())))?;
                let got = grasp_arrays::array_grasps(&shape, &values, format.as_deref())
                    .map_err(|m| ctx.err(&key, format!("'{}': {m}", file.display())))?;
                for (k, g) in got.into_iter().enumerate() {
                    grasps.push(Grasp {
                        name: format!("{stem}-{}", k + 1),
                        object_from_grasp: g.pose * generator_from_tcp,
                    });
                    widths.push(g.width);
                }
                continue;
            }
            if array_key.is_some() || format.is_some() {
                return Err(ctx.err(
                    &key,
                    "key and format are for NumPy files (.npy, .npz); CSV and JSON hold poses",
                ));
            }
            let text = std::fs::read_to_string(&file).map_err(|e| {
                ctx.err(
                    &key,
                    format!(
                        "cannot read '{}': {}",
                        file.display(),
                        crate::error::os_message(&e)
                    ),
                )
            })?;
            let fctx = Ctx { file: &file };
            let rows = if ext == "json" {
                json_grasps(&fctx, &text)?
            } else {
                pose_rows(&fctx, &text, "grasps", true)?
            };
            if rows.is_empty() {
                return Err(fctx.err("grasps", "the file holds no grasps"));
            }
            for (k, (name, pose, width)) in rows.into_iter().enumerate() {
                grasps.push(Grasp {
                    name: name.unwrap_or_else(|| format!("{stem}-{}", k + 1)),
                    object_from_grasp: pose * generator_from_tcp,
                });
                widths.push(width);
            }
        }
        // grasps generated from the object (antipodal sampling or learned); the hand is
        // the SRDF's end effector where the scene names none
        let srdf_hand = srdf
            .as_ref()
            .and_then(|(s, _)| s.end_effector_hand(&robot))
            .filter(|h| chain.link_index(h).is_some());
        // the gripper: [gripper] (the URDF's hand or a described one), else the URDF's
        // hand named by [grasp_synthesis] hand or the SRDF's end effector, else found
        let synthesis_hand = spec.grasp_synthesis.as_ref().and_then(|g| g.hand.clone());
        if let (Some(gs), Some(h)) = (&spec.gripper, &synthesis_hand)
            && gs.hand.as_ref().is_some_and(|g| g != h)
        {
            return Err(ctx.err(
                "gripper.hand",
                format!(
                    "'{}' differs from grasp_synthesis.hand '{h}': give the hand once",
                    gs.hand.as_deref().unwrap_or("")
                ),
            ));
        }
        let gripper_of = |hand: Option<&str>| -> Result<crate::grasp::Gripper> {
            match &spec.gripper {
                Some(gs) => {
                    let mut gs = gs.clone();
                    if gs.hand.is_none() && !gs.is_described() {
                        gs.hand = hand.map(str::to_string);
                    }
                    gs.gripper(Some((&chain, &robot)), &chain.origin)
                        .map_err(|e| ctx.err("gripper", e.to_string()))
                }
                None => crate::grasp::Gripper::from_robot(&robot, &chain, hand),
            }
        };
        let mut object_surface = None;
        if let Some(gs) = &spec.grasp_synthesis {
            let key = "grasp_synthesis";
            let file = resolve(&gs.object);
            let object = crate::grasp::GraspObject::load(&file, gs.scale.unwrap_or(1.0))
                .map_err(|e| ctx.err(format!("{key}.object"), e.to_string()))?;
            let hand = gs.hand.clone().or_else(|| srdf_hand.clone());
            let gripper = gripper_of(hand.as_deref()).map_err(|e| match &spec.gripper {
                Some(_) => e,
                None => ctx.err(format!("{key}.hand"), e.to_string()),
            })?;
            let d = crate::grasp::AntipodalParams::default();
            let params = crate::grasp::AntipodalParams {
                count: gs.count.unwrap_or(d.count),
                friction: gs.friction.unwrap_or(d.friction),
                seed: gs.seed.unwrap_or(d.seed),
                roll_steps: gs.roll_steps.unwrap_or(d.roll_steps),
                ..d
            };
            let s = match gs.method.as_deref().unwrap_or("antipodal") {
                "antipodal" => {
                    if gs.demo.is_some() || gs.model.is_some() {
                        return Err(ctx.err(key, "demo and model are for method = \"learned\""));
                    }
                    crate::grasp::synthesize(&object, &gripper, &params)
                }
                "learned" => {
                    let lp = crate::grasp::LearnedParams {
                        count: params.count,
                        seed: params.seed,
                        check: params.clone(),
                        ..Default::default()
                    };
                    let model = match (&gs.demo, &gs.model) {
                        (Some(demo), None) => crate::grasp::LearnedModel::from_demo_file(
                            &resolve(demo),
                            &gripper,
                            &lp,
                        )
                        .map_err(|e| ctx.err(format!("{key}.demo"), e.to_string()))?,
                        (None, Some(model)) => crate::grasp::LearnedModel::load(&resolve(model))
                            .map_err(|e| ctx.err(format!("{key}.model"), e.to_string()))?,
                        _ => {
                            return Err(ctx.err(
                                key,
                                "method = \"learned\" needs demo or model (one of them)",
                            ));
                        }
                    };
                    crate::grasp::generate(&model, &object, &gripper, &lp, None)
                }
                other => {
                    return Err(ctx.err(
                        format!("{key}.method"),
                        format!("'{other}': give \"antipodal\" or \"learned\""),
                    ));
                }
            }
            .map_err(|e| ctx.err(key, format!("'{}': {e}", file.display())))?;
            let stem = file
                .file_stem()
                .map(|s| s.to_string_lossy().into_owned())
                .unwrap_or_default();
            object_surface = Some(match &object {
                crate::grasp::GraspObject::Mesh(m) => {
                    let (v, t) = m.surface();
                    (v.iter().map(|p| [p.x, p.y, p.z]).collect(), t.to_vec())
                }
                crate::grasp::GraspObject::Cloud(c) => (
                    c.points.iter().map(|p| [p.x, p.y, p.z]).collect(),
                    Vec::new(),
                ),
            });
            warnings.push(format!(
                "grasp synthesis: {} grasps of '{}' ({}) from {} contact pairs",
                s.grasps.len(),
                file.display(),
                object.describe(),
                s.stats.pairs
            ));
            for g in s.grasps {
                grasps.push(Grasp {
                    name: format!("{stem}-{}", g.name),
                    object_from_grasp: g.object_from_tcp,
                });
                widths.push(Some(g.width));
            }
        }
        // the grasp filter: approach cone and opening width, before any IK
        let mut filter_notes: Vec<String> = Vec::new();
        let gf = &spec.grasp_filter;
        if let Some(a) = &gf.approach {
            ctx.finite("grasp_filter.approach.axis", &a.axis)?;
            let axis = Vector3::from(a.axis);
            if axis.norm() < 1e-9 {
                return Err(ctx.err("grasp_filter.approach.axis", "a zero axis has no direction"));
            }
            if !(a.max_angle.is_finite() && (0.0..=std::f64::consts::PI).contains(&a.max_angle)) {
                return Err(ctx.err("grasp_filter.approach.max_angle", "must lie in [0, pi] rad"));
            }
            let axis = axis.normalize();
            let world_from_object = trajectory.first().copied().unwrap_or_else(Pose::identity);
            let before = grasps.len();
            let keep: Vec<bool> = grasps
                .iter()
                .map(|g: &Grasp| {
                    let z = (world_from_object * g.object_from_grasp).rotation * Vector3::z();
                    z.dot(&axis).clamp(-1.0, 1.0).acos() <= a.max_angle
                })
                .collect();
            keep_only(&mut grasps, &keep);
            keep_only(&mut widths, &keep);
            filter_notes.push(format!(
                "grasp filter: approach within {:.3} rad of {:?} removed {} of {before} grasps",
                a.max_angle,
                a.axis,
                before - grasps.len()
            ));
        }
        if let Some(w) = gf.max_width {
            if !(w.is_finite() && w > 0.0) {
                return Err(ctx.err("grasp_filter.max_width", "must be a finite width > 0 m"));
            }
            let before = grasps.len();
            let keep: Vec<bool> = widths.iter().map(|x| x.is_none_or(|x| x <= w)).collect();
            keep_only(&mut grasps, &keep);
            keep_only(&mut widths, &keep);
            filter_notes.push(format!(
                "grasp filter: width at most {w} m removed {} of {before} grasps (grasps without a width are kept)",
                before - grasps.len()
            ));
        }
        warnings.extend(filter_notes.iter().cloned());
        let hand = spec
            .grasp_synthesis
            .as_ref()
            .and_then(|g| g.hand.clone())
            .or_else(|| srdf_hand.clone());
        let hand = hand.as_deref();
        let gripper = if widths.iter().any(Option::is_some) || spec.gripper.is_some() {
            match gripper_of(hand) {
                Ok(g) => Some(g),
                Err(e) if spec.gripper.is_some() => return Err(e),
                Err(e) => {
                    warnings.push(format!(
                        "grasp widths: the hand is not checked open at the grasp: {e}"
                    ));
                    None
                }
            }
        } else {
            None
        };
        if grasps.is_empty() && !filter_notes.is_empty() {
            return Err(ctx.err(
                "grasp_filter",
                format!("no grasp is left: {}", filter_notes.join("; ")),
            ));
        }
        if grasps.is_empty() {
            return Err(ctx.err(
                "grasps",
                "no grasps: give grasps, grasp_sweeps, grasp_files or grasp_synthesis",
            ));
        }
        if grasps.len() > MAX_GRASPS {
            return Err(ctx.err(
                "grasps",
                format!(
                    "{} grasps: a scene takes at most {MAX_GRASPS}",
                    grasps.len()
                ),
            ));
        }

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
        let mut obstacles = Vec::new();
        let mut decompositions = Vec::new();
        let mut mesh_sources: Vec<MeshSource> = Vec::new();
        for (i, o) in spec.obstacles.iter().enumerate() {
            let key = format!("obstacles[{i}] ('{}')", o.name);
            let kinds = [
                o.box_.is_some(),
                o.planes.is_some(),
                o.hull.is_some(),
                o.mesh.is_some(),
                o.cloud.is_some(),
                o.urdf.is_some(),
            ];
            if kinds.iter().filter(|k| **k).count() != 1 {
                return Err(ctx.err(
                    &key,
                    "give exactly one of box, planes, hull, mesh, cloud, urdf",
                ));
            }
            if o.name.contains('#') {
                return Err(ctx.err(
                    &key,
                    "an obstacle name may not hold '#' (it names the pieces of meshes and clouds)",
                ));
            }
            if obstacles.iter().any(|x: &Obstacle| x.group == o.name) {
                return Err(ctx.err(&key, format!("two obstacles are named '{}'", o.name)));
            }
            // obstacles from files: pieces in the file's frame, posed by the scene
            if o.mesh.is_some() || o.cloud.is_some() || o.urdf.is_some() {
                let (pieces, pose_spec, what) = if let Some(m) = &o.mesh {
                    let k = format!("{key}.mesh");
                    let file = resolve(&m.file);
                    let scale = match &m.scale {
                        None => [1.0; 3],
                        Some(spec::ScaleSpec::Uniform(v)) => [*v; 3],
                        Some(spec::ScaleSpec::PerAxis(v)) => *v,
                    };
                    if !scale.iter().all(|v| v.is_finite() && *v > 0.0 && *v <= 1e3) {
                        return Err(ctx.err(
                            format!("{k}.scale"),
                            format!("{scale:?}: each scale must be a finite number in (0, 1000]"),
                        ));
                    }
                    let d = DecompositionParams::default();
                    let params = DecompositionParams {
                        concavity: m.concavity.unwrap_or(d.concavity),
                        resolution: m.resolution.unwrap_or(d.resolution),
                        max_pieces: m.max_pieces.unwrap_or(d.max_pieces),
                        ..d
                    };
                    if !(params.concavity.is_finite() && (0.0..=1.0).contains(&params.concavity)) {
                        return Err(ctx.err(format!("{k}.concavity"), "must lie in [0, 1]"));
                    }
                    if !(8..=512).contains(&params.resolution) {
                        return Err(ctx.err(format!("{k}.resolution"), "must lie in 8..=512"));
                    }
                    if !(1..=256).contains(&params.max_pieces) {
                        return Err(ctx.err(format!("{k}.max_pieces"), "must lie in 1..=256"));
                    }
                    let (pieces, report) = imported::mesh_pieces(&o.name, &file, scale, &params)
                        .map_err(|m| {
                            ctx.err(format!("{k}.file"), format!("'{}': {m}", file.display()))
                        })?;
                    decompositions.push(report);
                    // posed below, once the pose is known
                    mesh_sources.push(MeshSource {
                        file: std::fs::canonicalize(&file).unwrap_or(file.clone()),
                        scale,
                        world_from_mesh: imported::matrix(&Pose::identity()),
                        pieces: pieces.iter().map(|x| x.name.clone()).collect(),
                    });
                    (pieces, m.pose.clone(), "mesh")
                } else if let Some(c) = &o.cloud {
                    let k = format!("{key}.cloud");
                    let file = resolve(&c.file);
                    let points = crate::geometry::read_cloud(&file).map_err(|m| {
                        ctx.err(format!("{k}.file"), format!("'{}': {m}", file.display()))
                    })?;
                    let pieces = imported::cloud_pieces(&o.name, &points, c.voxel)
                        .map_err(|m| ctx.err(format!("{k}.voxel"), m))?;
                    (pieces, c.pose.clone(), "cloud")
                } else {
                    let u = o.urdf.as_ref().ok_or_else(|| ctx.err(&key, "no urdf"))?;
                    let k = format!("{key}.urdf");
                    let file = resolve(&u.file);
                    let (pieces, reports, sources) = imported::urdf_pieces(
                        &o.name,
                        &file,
                        &package_paths,
                        &DecompositionParams::default(),
                    )
                    .map_err(|m| {
                        ctx.err(format!("{k}.file"), format!("'{}': {m}", file.display()))
                    })?;
                    decompositions.extend(reports);
                    let world_from_root = match &u.pose {
                        Some(p) => ctx.pose(&format!("{key}.urdf.pose"), p)?,
                        None => Pose::identity(),
                    };
                    for (mut src, root_from_mesh) in sources {
                        src.world_from_mesh = imported::matrix(&(world_from_root * root_from_mesh));
                        mesh_sources.push(src);
                    }
                    (pieces, u.pose.clone(), "urdf")
                };
                let world_from_obstacle = match &pose_spec {
                    Some(p) => ctx.pose(&format!("{key}.{what}.pose"), p)?,
                    None => Pose::identity(),
                };
                if what == "mesh"
                    && let Some(src) = mesh_sources.last_mut()
                {
                    src.world_from_mesh = imported::matrix(&world_from_obstacle);
                }
                for piece in pieces {
                    obstacles.push(Obstacle {
                        name: piece.name,
                        group: o.name.clone(),
                        planes: transform_planes(&piece.local_planes, &world_from_obstacle),
                        local_planes: piece.local_planes,
                        world_from_obstacle,
                        min_dimension: piece.min_dimension,
                    });
                    if obstacles.len() > MAX_OBSTACLES {
                        return Err(ctx.err(
                            &key,
                            format!(
                                "more than {MAX_OBSTACLES} obstacles (pieces included): a scene takes at most {MAX_OBSTACLES}"
                            ),
                        ));
                    }
                }
                continue;
            }
            // planes in the obstacle's own frame, and its pose in the world (a box's
            // centre and rpy; identity for plane lists and hulls)
            let mut world_from_obstacle = Pose::identity();
            let (local_planes, min_dimension) = if let Some(b) = &o.box_ {
                ctx.finite(&format!("{key}.box.centre"), &b.centre)?;
                ctx.finite(&format!("{key}.box.size"), &b.size)?;
                ctx.finite(&format!("{key}.box.rpy"), &b.rpy)?;
                let thin = crate::geometry::MIN_HULL_THICKNESS;
                if b.size.iter().any(|s| *s < thin) {
                    return Err(ctx.err(
                        format!("{key}.box.size"),
                        format!(
                            "{:?}: every edge must be at least {thin} m (a thinner box is degenerate)",
                            b.size
                        ),
                    ));
                }
                if b.size
                    .iter()
                    .any(|s| *s > 2.0 * crate::robot::MAX_COORDINATE)
                {
                    return Err(ctx.err(
                        format!("{key}.box.size"),
                        format!(
                            "{:?}: an edge beyond {} m is an input error (use a plane list for a half-space)",
                            b.size,
                            2.0 * crate::robot::MAX_COORDINATE
                        ),
                    ));
                }
                crate::robot::check_coordinates(&b.centre)
                    .map_err(|m| ctx.err(format!("{key}.box.centre"), m))?;
                world_from_obstacle = Pose::from_parts(
                    Translation3::from(Vector3::from(b.centre)),
                    Rotation3::from_euler_angles(b.rpy[0], b.rpy[1], b.rpy[2]),
                );
                (
                    box_planes([0.0; 3], b.size, &Rotation3::identity()),
                    b.size.iter().cloned().fold(f64::INFINITY, f64::min),
                )
            } else if let Some(rows) = &o.planes {
                if rows.is_empty() {
                    return Err(ctx.err(format!("{key}.planes"), "need at least one plane"));
                }
                if rows.len() > crate::geometry::MAX_NARROW_PLANES {
                    return Err(ctx.err(
                        format!("{key}.planes"),
                        format!(
                            "{} planes: an obstacle takes at most {} (the narrow phase's limit)",
                            rows.len(),
                            crate::geometry::MAX_NARROW_PLANES
                        ),
                    ));
                }
                let planes =
                    normalise_planes(rows).map_err(|m| ctx.err(format!("{key}.planes"), m))?;
                let w = min_width_of_planes(&planes)
                    .map_err(|m| ctx.err(format!("{key}.planes"), m))?;
                if w < crate::geometry::MIN_HULL_THICKNESS {
                    return Err(ctx.err(
                        format!("{key}.planes"),
                        format!(
                            "opposite planes are {w:.2e} m apart, less than {} m: a degenerate obstacle",
                            crate::geometry::MIN_HULL_THICKNESS
                        ),
                    ));
                }
                if let Some(i) = planes.iter().position(|p| p[3].abs() > 1e6) {
                    return Err(ctx.err(
                        format!("{key}.planes"),
                        format!("plane {}: offset {} m is beyond 1e6 m", i + 1, planes[i][3]),
                    ));
                }
                (planes, w)
            } else {
                let pts = o.hull.as_deref().unwrap_or_default();
                for (k, p) in pts.iter().enumerate() {
                    ctx.finite(&format!("{key}.hull[{k}]"), p)?;
                }
                hull_planes(pts).map_err(|m| ctx.err(format!("{key}.hull"), m))?
            };
            obstacles.push(Obstacle {
                name: o.name.clone(),
                group: o.name.clone(),
                planes: transform_planes(&local_planes, &world_from_obstacle),
                local_planes,
                world_from_obstacle,
                min_dimension,
            });
        }

        let total_planes: usize = obstacles.iter().map(|o: &Obstacle| o.planes.len()).sum();
        if total_planes > MAX_SCENE_PLANES {
            return Err(ctx.err(
                "obstacles",
                format!("{total_planes} planes in all: a scene takes at most {MAX_SCENE_PLANES}"),
            ));
        }

        // allowed contacts
        let mut point_skips: Vec<Option<Vec<bool>>> = vec![None; obstacles.len()];
        let mut allowed_contacts = Vec::new();
        for (i, a) in spec.allowed_contacts.iter().enumerate() {
            let key = format!("allowed_contacts[{i}]");
            // an obstacle, or every piece of a mesh, cloud or environment by its name
            let pieces: Vec<usize> = (0..obstacles.len())
                .filter(|&k| obstacles[k].name == a.obstacle || obstacles[k].group == a.obstacle)
                .collect();
            pieces.first().copied().ok_or_else(|| {
                let names: Vec<&str> = obstacles.iter().map(|o| o.name.as_str()).collect();
                ctx.err(
                    format!("{key}.obstacle"),
                    format!(
                        "no obstacle named '{}' (obstacles: {})",
                        a.obstacle,
                        if names.is_empty() {
                            "none".into()
                        } else {
                            names.join(", ")
                        }
                    ),
                )
            })?;
            if a.links.is_empty() {
                return Err(ctx.err(format!("{key}.links"), "name at least one link"));
            }
            for (k, l) in a.links.iter().enumerate() {
                if chain.link_index(l).is_none() {
                    return Err(ctx.err(
                        format!("{key}.links[{k}]"),
                        format!(
                            "no link '{l}' on or attached to the chain {} -> {}",
                            chain.base, chain.tip
                        ),
                    ));
                }
            }
            for oi in pieces {
                let skip = point_skips[oi].get_or_insert_with(|| vec![false; body_points.len()]);
                for (j, p) in body_points.points.iter().enumerate() {
                    if a.links.contains(&p.link) {
                        skip[j] = true;
                    }
                }
            }
            allowed_contacts.push((a.obstacle.clone(), a.links.clone()));
        }
        if matches!(params.rule, PointRule::Paper | PointRule::PerSegment(_))
            && params.radius == RadiusRule::Zero
            && !obstacles.is_empty()
        {
            warnings.push(
                "body points: the paper's radius-0 points see only the links' axes, so a verdict of collision-free does not hold for the links' real geometry (the default rule \"fitted\" does)".into(),
            );
        }

        // cost and IK
        let delta = spec.cost.delta.unwrap_or(0.01);
        if !(delta.is_finite() && (DELTA_RANGE.0..=DELTA_RANGE.1).contains(&delta)) {
            return Err(ctx.err(
                "cost.delta",
                format!(
                    "{delta} is outside [{}, {}] m (1/delta, the most one sample adds, stays finite in f32)",
                    DELTA_RANGE.0, DELTA_RANGE.1
                ),
            ));
        }
        let ik = &spec.ik;
        let mode = match ik.mode.as_deref().unwrap_or("full") {
            "full" => IkMode::Full,
            "position" => IkMode::Position,
            "planar" => IkMode::Planar,
            m => {
                return Err(ctx.err(
                    "ik.mode",
                    format!("'{m}' is not one of full, position, planar"),
                ));
            }
        };
        let tol = ik.tolerance.unwrap_or(1e-6);
        if !(tol.is_finite() && tol > 0.0) {
            return Err(ctx.err("ik.tolerance", format!("{tol} must be finite and > 0")));
        }
        let step = ik.max_joint_step.unwrap_or(0.15);
        if !(step.is_finite() && step > 0.0) {
            return Err(ctx.err(
                "ik.max_joint_step",
                format!("{step} must be finite and > 0"),
            ));
        }
        let branches = ik.branches.unwrap_or(1);
        if !(1..=crate::ik::MAX_BRANCHES).contains(&branches) {
            return Err(ctx.err(
                "ik.branches",
                format!(
                    "{branches}: must be between 1 and {}",
                    crate::ik::MAX_BRANCHES
                ),
            ));
        }
        let ik_params = IkParams {
            mode,
            tol_position: tol,
            tol_rotation: tol,
            max_joint_step: step,
            max_restarts: ik.restarts.unwrap_or(200),
            seed: ik.rng_seed.unwrap_or(1),
            search: ik
                .search
                .unwrap_or(true)
                .then(crate::ik::SearchParams::default),
            reach_bound: ik.reach_bound.unwrap_or(true),
            ..IkParams::default()
        };
        if let Some(r) = ik.restarts
            && r > crate::ik::MAX_RESTARTS
        {
            return Err(ctx.err(
                "ik.restarts",
                format!("{r}: at most {}", crate::ik::MAX_RESTARTS),
            ));
        }
        ik_params.validate().map_err(|m| ctx.err("ik", m))?;
        let ik_seed = match &ik.seed {
            Some(spec::SeedSpec::Joints(s)) => {
                chain
                    .check_q(s)
                    .map_err(|e| ctx.err("ik.seed", e.to_string()))?;
                s.clone()
            }
            Some(spec::SeedSpec::Named(name)) => {
                let Some((srdf, _)) = &srdf else {
                    return Err(ctx.err(
                        "ik.seed",
                        format!("'{name}' names an SRDF group_state, and the scene has no SRDF ([robot] srdf)"),
                    ));
                };
                let names: Vec<&str> = chain.dofs.iter().map(|d| d.name.as_str()).collect();
                let q = srdf
                    .state(name, &names)
                    .map_err(|e| ctx.err("ik.seed", e.to_string()))?;
                chain
                    .check_q(&q)
                    .map_err(|e| ctx.err("ik.seed", e.to_string()))?;
                q
            }
            None => chain.mid_configuration(),
        };

        let linear = |key: &str, m: &Option<spec::LinearMoveSpec>| -> Result<Option<LinearMove>> {
            let Some(m) = m else { return Ok(None) };
            if !(m.distance.is_finite() && m.distance > 0.0 && m.distance <= 1.0) {
                return Err(ctx.err(
                    format!("{key}.distance"),
                    format!("{} must be a distance in (0, 1] m", m.distance),
                ));
            }
            let samples = m
                .samples
                .unwrap_or_else(|| ((m.distance / 0.01).ceil() as usize).max(2));
            if samples == 0 || samples > MAX_LINEAR_SAMPLES {
                return Err(ctx.err(
                    format!("{key}.samples"),
                    format!("{samples} must lie in 1..={MAX_LINEAR_SAMPLES}"),
                ));
            }
            Ok(Some(LinearMove {
                distance: m.distance,
                samples,
            }))
        };
        let approach = linear("approach", &spec.approach)?;
        let retreat = linear("retreat", &spec.retreat)?;
        let (srdf, srdf_found) = match srdf {
            Some((s, found)) => (Some(s), Some(found)),
            None => (None, None),
        };
        Ok(Scene {
            srdf,
            srdf_found,
            approach,
            retreat,
            grasp_widths: widths,
            object_surface,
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
            delta,
            ik: ik_params,
            branches,
            ik_seed,
            sampling_check: spec.sampling.check.unwrap_or(true),
            resample: spec.sampling.resample.unwrap_or(false),
            point_skips,
            allowed_contacts,
            warnings,
        })
    }
}

/// Keep the elements of `v` whose flag in `keep` is set.
fn keep_only<T>(v: &mut Vec<T>, keep: &[bool]) {
    let mut k = keep.iter();
    v.retain(|_| *k.next().unwrap_or(&true));
}

/// Grasps of a JSON file: `[{name, xyz, rpy | quat}]` or `{"grasps": [...]}` (what
/// `postgrasp grasps` writes: `width`, `quality` and `contacts` are read too).
fn json_grasps(ctx: &Ctx, text: &str) -> Result<Vec<PoseRow>> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Row {
        name: Option<String>,
        #[serde(default)]
        xyz: [f64; 3],
        rpy: Option<[f64; 3]>,
        quat: Option<[f64; 4]>,
        width: Option<f64>,
        #[allow(dead_code)]
        quality: Option<f64>,
        #[allow(dead_code)]
        contacts: Option<Vec<[f64; 3]>>,
    }
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum File {
        List(Vec<Row>),
        Wrapped { grasps: Vec<Row> },
    }
    let f: File = serde_json::from_str(text)
        .map_err(|e| ctx.err(format!("line {}", e.line()), e.to_string()))?;
    let rows = match f {
        File::List(r) | File::Wrapped { grasps: r } => r,
    };
    rows.into_iter()
        .enumerate()
        .map(|(i, r)| {
            let p = ctx.pose(
                &format!("grasps[{i}]"),
                &PoseSpec {
                    xyz: r.xyz,
                    rpy: r.rpy,
                    quat: r.quat,
                },
            )?;
            if let Some(w) = r.width
                && !(w.is_finite() && w >= 0.0)
            {
                return Err(ctx.err(
                    format!("grasps[{i}].width"),
                    format!("{w} is not a width (a finite number >= 0, m)"),
                ));
            }
            Ok((r.name, p, r.width))
        })
        .collect()
}

fn sweep_grasps(ctx: &Ctx, key: &str, s: &spec::GraspSweepSpec) -> Result<Vec<Grasp>> {
    let kinds = [s.line.is_some(), s.ring.is_some(), s.grid.is_some()];
    if kinds.iter().filter(|k| **k).count() != 1 {
        return Err(ctx.err(key, "give exactly one of line, ring, grid"));
    }
    let count = match (&s.line, &s.ring, &s.grid) {
        (Some(l), _, _) => l.count as u128,
        (_, Some(r), _) => r.count as u128,
        (_, _, Some(g)) => g.counts[0] as u128 * g.counts[1] as u128,
        _ => 0,
    };
    if count > MAX_GRASPS as u128 {
        return Err(ctx.err(
            key,
            format!("{count} grasps: a scene takes at most {MAX_GRASPS} (split the sweep)"),
        ));
    }
    let mut out = Vec::new();
    if let Some(l) = &s.line {
        let prefix = s.name.clone().unwrap_or_else(|| "line".into());
        ctx.finite(&format!("{key}.line.from"), &l.from)?;
        ctx.finite(&format!("{key}.line.to"), &l.to)?;
        if l.count == 0 {
            return Err(ctx.err(format!("{key}.line.count"), "must be at least 1"));
        }
        if l.orientation.xyz != [0.0; 3] {
            return Err(ctx.err(
                format!("{key}.line.orientation.xyz"),
                "orientation takes rpy or quat only",
            ));
        }
        let rot = ctx
            .pose(&format!("{key}.line.orientation"), &l.orientation)?
            .rotation;
        let (a, b) = (Vector3::from(l.from), Vector3::from(l.to));
        for (k, t) in linspace(0.0, 1.0, l.count).into_iter().enumerate() {
            let t = if l.count == 1 { 0.0 } else { t };
            out.push(Grasp {
                name: format!("{prefix}-{}", k + 1),
                object_from_grasp: Pose::from_parts(Translation3::from(a.lerp(&b, t)), rot),
            });
        }
    } else if let Some(r) = &s.ring {
        let prefix = s.name.clone().unwrap_or_else(|| "ring".into());
        ctx.finite(&format!("{key}.ring.centre"), &r.centre)?;
        let axis = Vector3::from(r.axis.unwrap_or([0.0, 0.0, 1.0]));
        ctx.finite(&format!("{key}.ring.axis"), axis.as_slice())?;
        if axis.norm() < 1e-12 {
            return Err(ctx.err(format!("{key}.ring.axis"), "zero axis"));
        }
        if !(r.radius.is_finite() && r.radius >= 0.0) || r.count == 0 {
            return Err(ctx.err(
                format!("{key}.ring"),
                "radius must be finite and >= 0, count >= 1",
            ));
        }
        if let Some(a) = &r.approach
            && a != "inward"
        {
            return Err(ctx.err(
                format!("{key}.ring.approach"),
                format!("'{a}': only \"inward\" is supported"),
            ));
        }
        let a = axis.normalize();
        let e1 = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = (e1 - a * a.dot(&e1)).normalize();
        let e2 = a.cross(&e1);
        let span = r.span.unwrap_or(std::f64::consts::TAU);
        let full = (span - std::f64::consts::TAU).abs() < 1e-9;
        for k in 0..r.count {
            let f = if full {
                k as f64 / r.count as f64
            } else if r.count == 1 {
                0.0
            } else {
                k as f64 / (r.count - 1) as f64
            };
            let th = r.start_angle + span * f;
            let radial = e1 * th.cos() + e2 * th.sin();
            let pos = Vector3::from(r.centre) + radial * r.radius;
            out.push(Grasp {
                name: format!("{prefix}-{}", k + 1),
                object_from_grasp: Pose::from_parts(
                    Translation3::from(pos),
                    frame_from_z_x(-radial, a),
                ),
            });
        }
    } else if let Some(g) = &s.grid {
        let prefix = s.name.clone().unwrap_or_else(|| "grid".into());
        ctx.finite(&format!("{key}.grid.size"), &g.size)?;
        if g.size.iter().any(|v| *v <= 0.0) || g.counts.contains(&0) {
            return Err(ctx.err(
                format!("{key}.grid"),
                "size edges must be > 0 and counts >= 1",
            ));
        }
        let (sign, ax) = match g.face.as_str() {
            "+x" => (1.0, 0),
            "-x" => (-1.0, 0),
            "+y" => (1.0, 1),
            "-y" => (-1.0, 1),
            "+z" => (1.0, 2),
            "-z" => (-1.0, 2),
            f => {
                return Err(ctx.err(
                    format!("{key}.grid.face"),
                    format!("'{f}' is not one of +x -x +y -y +z -z"),
                ));
            }
        };
        let (u, v) = ((ax + 1) % 3, (ax + 2) % 3);
        let mut n = Vector3::zeros();
        n[ax] = sign;
        let (mut eu, mut ev) = (Vector3::zeros(), Vector3::zeros());
        eu[u] = 1.0;
        ev[v] = 1.0;
        let hu = 0.5 * g.size[u] - g.margin;
        let hv = 0.5 * g.size[v] - g.margin;
        if hu < 0.0 || hv < 0.0 {
            return Err(ctx.err(
                format!("{key}.grid.margin"),
                "the margin leaves no room on the face",
            ));
        }
        let mut k = 0;
        for a in linspace(-hu, hu, g.counts[0]) {
            for b in linspace(-hv, hv, g.counts[1]) {
                k += 1;
                let pos = n * (0.5 * g.size[ax] + g.standoff) + eu * a + ev * b;
                out.push(Grasp {
                    name: format!("{prefix}-{k}"),
                    object_from_grasp: Pose::from_parts(
                        Translation3::from(pos),
                        frame_from_z_x(-n, eu),
                    ),
                });
            }
        }
    }
    Ok(out)
}

/// The scene's SRDF and how it was had: the one `[robot] srdf` names (errors are the
/// scene's), or one found for the URDF (used only when it is for the same robot and
/// agrees with the URDF; otherwise a warning says why not).
fn find_srdf(
    ctx: &Ctx,
    spec: &spec::RobotSpec,
    urdf: &Path,
    robot: &urdf_rs::Robot,
    resolve: &dyn Fn(&str) -> PathBuf,
    warnings: &mut Vec<String>,
) -> Result<Option<(crate::robot::Srdf, String)>> {
    if let Some(p) = &spec.srdf {
        let file = resolve(p);
        if !file.is_file() {
            return Err(ctx.err("robot.srdf", format!("no such file '{}'", file.display())));
        }
        let s =
            crate::robot::Srdf::load(&file).map_err(|e| ctx.err("robot.srdf", e.to_string()))?;
        s.validate(robot)
            .map_err(|e| ctx.err("robot.srdf", e.to_string()))?;
        return Ok(Some((s, "named by the scene".into())));
    }
    for file in crate::robot::srdf_candidates(urdf, &robot.name) {
        if !file.is_file() {
            continue;
        }
        let used = crate::robot::Srdf::load(&file).and_then(|s| {
            if s.robot != robot.name {
                return Err(crate::Error::Invalid(format!(
                    "it describes robot '{}', the URDF '{}'",
                    s.robot, robot.name
                )));
            }
            s.validate(robot).map(|_| s)
        });
        match used {
            Ok(s) => return Ok(Some((s, "found for the URDF".into()))),
            Err(e) => warnings.push(format!(
                "robot: the SRDF {} was found for the URDF but not used: {e}; name one with [robot] srdf",
                file.display()
            )),
        }
    }
    Ok(None)
}

/// The chain's base and tip: `[robot] base`/`tip`, or an SRDF group's where the scene
/// names `group` (an explicit base or tip wins over the group's).
fn robot_ends(
    ctx: &Ctx,
    spec: &spec::RobotSpec,
    srdf: Option<&crate::robot::Srdf>,
    robot: &urdf_rs::Robot,
) -> Result<(String, String)> {
    let from_group = match &spec.group {
        None => None,
        Some(g) => {
            let Some(s) = srdf else {
                return Err(ctx.err(
                    "robot.group",
                    format!("'{g}' names an SRDF group, and the scene has no SRDF ([robot] srdf)"),
                ));
            };
            Some(
                s.chain_of(g, robot)
                    .map_err(|e| ctx.err("robot.group", e.to_string()))?,
            )
        }
    };
    let pick = |key: &str, given: &Option<String>, grouped: Option<&String>| -> Result<String> {
        given.clone().or_else(|| grouped.cloned()).ok_or_else(|| {
            ctx.err(
                format!("robot.{key}"),
                "missing: give base and tip, or an SRDF group",
            )
        })
    };
    Ok((
        pick("base", &spec.base, from_group.as_ref().map(|g| &g.0))?,
        pick("tip", &spec.tip, from_group.as_ref().map(|g| &g.1))?,
    ))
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

//! The scene file as written (TOML), before validation. Unknown keys are rejected.

use serde::{Deserialize, Serialize};

pub use crate::math::pose::PoseSpec;

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SceneSpec {
    pub robot: RobotSpec,
    #[serde(default)]
    pub body_points: BodyPointsSpec,
    pub trajectory: TrajectorySpec,
    #[serde(default)]
    pub grasps: Vec<GraspSpec>,
    #[serde(default)]
    pub grasp_sweeps: Vec<GraspSweepSpec>,
    #[serde(default)]
    pub grasp_files: Vec<GraspFileSpec>,
    #[serde(default)]
    pub grasp_filter: GraspFilterSpec,
    /// Grasps generated from the object's mesh or cloud (antipodal sampling).
    pub grasp_synthesis: Option<GraspSynthesisSpec>,
    /// The gripper: the robot URDF's own hand (`hand`), or a hand described by its
    /// dimensions (`opening`, `finger`, ...). Default: the URDF's hand, found.
    pub gripper: Option<crate::grasp::GripperSpec>,
    #[serde(default)]
    pub obstacles: Vec<ObstacleSpec>,
    #[serde(default)]
    pub cost: CostSpec,
    #[serde(default)]
    pub ik: IkSpec,
    #[serde(default)]
    pub sampling: SamplingSpec,
    /// A straight approach of the TCP along its own approach axis (z) to the grasp,
    /// before the trajectory.
    pub approach: Option<LinearMoveSpec>,
    /// A straight retreat of the TCP back along its approach axis after the trajectory.
    pub retreat: Option<LinearMoveSpec>,
    /// Contacts that are allowed (MoveIt's allowed collision matrix): these links
    /// neither collide with nor add cost for that obstacle.
    #[serde(default)]
    pub allowed_contacts: Vec<AllowedContactSpec>,
    /// Pairs of the robot's links that may touch each other: the self-collision
    /// check leaves them out (as an SRDF's `<disable_collisions>` does).
    #[serde(default)]
    pub allowed_self_contacts: Vec<AllowedSelfContactSpec>,
    /// The object the robot carries, in the object frame (the frame the trajectory
    /// moves). Default: the `[grasp_synthesis]` object.
    pub object: Option<ObjectSpec>,
}

/// `[object]`: one of `box`, `hull`, `mesh` or `cloud`, in the object frame.
#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObjectSpec {
    #[serde(rename = "box")]
    pub box_: Option<BoxSpec>,
    /// Points (object frame, m) whose convex hull is the object.
    pub hull: Option<Vec<[f64; 3]>>,
    /// A mesh file (OBJ, STL, PLY), relative to the scene file: decided on its
    /// triangles.
    pub mesh: Option<String>,
    /// A point cloud file (PLY, PCD, XYZ), relative to the scene file: taken as the
    /// convex hull of its points.
    pub cloud: Option<String>,
    /// Multiply every coordinate of `mesh` or `cloud` (default 1).
    pub scale: Option<f64>,
    /// Check the arm against it (default true); `false` only draws it.
    pub check: Option<bool>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AllowedSelfContactSpec {
    /// Two or more link names (on the chain or attached to it): every pair of them
    /// may touch.
    pub links: Vec<String>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct AllowedContactSpec {
    /// Link names (on the chain or attached to it).
    pub links: Vec<String>,
    /// Obstacle name.
    pub obstacle: String,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RobotSpec {
    /// URDF path, relative to the scene file, or `package://NAME/rest`, found as the
    /// robot's meshes are (`package_paths`, `ROS_PACKAGE_PATH`, `AMENT_PREFIX_PATH`,
    /// then upward from the scene's folder).
    pub urdf: String,
    /// Base link; with `group`, the group's base by default.
    #[serde(default)]
    pub base: Option<String>,
    /// Tip link (the TCP); with `group`, the group's tip by default.
    #[serde(default)]
    pub tip: Option<String>,
    /// An SRDF planning group that is one chain, instead of `base` and `tip`.
    pub group: Option<String>,
    /// SRDF path, relative to the scene file. Default: one found beside the URDF or
    /// in its package's `srdf/` or `config/` folder, for the same robot.
    pub srdf: Option<String>,
    /// `world_from_base`. Default identity.
    #[serde(default)]
    pub base_pose: PoseSpec,
    /// Folders holding ROS packages for `package://NAME/...` meshes (package NAME is
    /// `DIR/NAME`), relative to the scene file; searched before `ROS_PACKAGE_PATH`.
    #[serde(default)]
    pub package_paths: Vec<String>,
    /// A collision mesh that cannot be found or read: "error" (default) or "skip"
    /// (a warning; the link keeps its other geometry).
    pub missing_meshes: Option<String>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BodyPointsSpec {
    /// "fitted" (default: spheres fitted to the collision hulls), "paper",
    /// "per_segment", "collision" or "explicit".
    #[serde(default = "default_rule")]
    pub rule: String,
    /// For "fitted": the most a sphere may stick out of its hull (m). Default 0.01.
    pub tolerance: Option<f64>,
    /// Points per segment for "per_segment".
    pub per_segment: Option<usize>,
    /// A number (m) or "collision" (derived from the URDF collision geometry). Default 0.
    pub radius: Option<toml::Value>,
    /// Surface sample spacing for derived radii (m). Default 0.005.
    pub sample_spacing: Option<f64>,
    /// The explicit list for "explicit".
    #[serde(default)]
    pub points: Vec<PointSpec>,
}

fn default_rule() -> String {
    "fitted".into()
}

impl Default for BodyPointsSpec {
    fn default() -> Self {
        Self {
            rule: default_rule(),
            tolerance: None,
            per_segment: None,
            radius: None,
            sample_spacing: None,
            points: Vec::new(),
        }
    }
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct PointSpec {
    pub link: String,
    #[serde(default)]
    pub offset: [f64; 3],
    pub radius: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectorySpec {
    /// Waypoints of `world_from_object`, resampled to `samples` poses spaced along the path.
    #[serde(default)]
    pub waypoints: Vec<PoseSpec>,
    /// Number of samples for `waypoints`.
    pub samples: Option<usize>,
    /// Metres counted per radian of rotation when spacing samples. Default 0.1 m/rad.
    pub rotation_weight: Option<f64>,
    /// An explicit list of `world_from_object` poses.
    #[serde(default)]
    pub poses: Vec<PoseSpec>,
    /// A CSV file of poses, `x,y,z,qx,qy,qz,qw` per row (a header row is allowed).
    pub csv: Option<String>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSpec {
    pub name: Option<String>,
    /// `object_from_grasp`: the TCP pose in the object frame.
    pub pose: PoseSpec,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSweepSpec {
    /// Name prefix; grasps are named `prefix-1`, `prefix-2`, ...
    pub name: Option<String>,
    /// Grasps on a segment with one orientation.
    pub line: Option<LineSweep>,
    /// Grasps on a ring around an axis (cylinders), approaching the axis.
    pub ring: Option<RingSweep>,
    /// Grasps on a grid over one face of a box centred on the object origin.
    pub grid: Option<GridSweep>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LineSweep {
    pub from: [f64; 3],
    pub to: [f64; 3],
    pub count: usize,
    /// The TCP orientation in the object frame (rpy or quat; xyz must be absent or 0).
    #[serde(default)]
    pub orientation: PoseSpec,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RingSweep {
    /// Ring centre in the object frame (m).
    #[serde(default)]
    pub centre: [f64; 3],
    /// Cylinder axis in the object frame. Default +z.
    pub axis: Option<[f64; 3]>,
    /// Ring radius (m): the TCP sits this far from the axis.
    pub radius: f64,
    pub count: usize,
    /// Start angle (rad) of the first grasp around the axis. Default 0.
    #[serde(default)]
    pub start_angle: f64,
    /// Angle spanned (rad). Default 2 pi (the last grasp does not repeat the first).
    pub span: Option<f64>,
    /// "inward" (the TCP z axis points at the axis; default).
    pub approach: Option<String>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GridSweep {
    /// Box size (m), centred on the object origin, axis-aligned in the object frame.
    pub size: [f64; 3],
    /// "+x", "-x", "+y", "-y", "+z" or "-z".
    pub face: String,
    /// Grasps along the face's two in-plane axes.
    pub counts: [usize; 2],
    /// Distance kept from the face edges (m). Default 0.
    #[serde(default)]
    pub margin: f64,
    /// TCP offset outward from the face (m). Default 0.
    #[serde(default)]
    pub standoff: f64,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ObstacleSpec {
    /// Required, except for `world` and `scene` (whose entries are named as in the
    /// file; a name given there prefixes them: `name/entry`).
    #[serde(default)]
    pub name: String,
    #[serde(rename = "box")]
    pub box_: Option<BoxSpec>,
    /// `[nx, ny, nz, o]` rows: inside is `n . x <= o`, in the world frame.
    pub planes: Option<Vec<[f64; 4]>>,
    /// Points (world frame) whose convex hull is the obstacle.
    pub hull: Option<Vec<[f64; 3]>>,
    /// A sphere, as an enclosing polytope.
    pub sphere: Option<SphereSpec>,
    /// A cylinder along its pose's z, centred on it, as an enclosing prism.
    pub cylinder: Option<RoundSpec>,
    /// A capsule along its pose's z, centred on it (`length` is the straight part), as
    /// an enclosing polytope.
    pub capsule: Option<RoundSpec>,
    /// A mesh file (OBJ, STL, PLY), decomposed into convex pieces that enclose it.
    pub mesh: Option<MeshObstacleSpec>,
    /// A point cloud file (PLY, PCD, XYZ), as occupied voxels merged into boxes.
    pub cloud: Option<CloudObstacleSpec>,
    /// A URDF environment: every link's collision geometry at the zero configuration.
    pub urdf: Option<UrdfObstacleSpec>,
    /// A cuRobo world YAML (`cuboid`, `sphere`, `capsule`, `cylinder`, `mesh`): one
    /// obstacle per entry, named as in the file.
    pub world: Option<WorldFileSpec>,
    /// A MoveIt `.scene` text file: one obstacle per object, named as in the file.
    pub scene: Option<WorldFileSpec>,
    /// A mesh given as arrays (what `pg.mesh(vertices, faces)` makes), decomposed as a
    /// mesh file is.
    pub inline_mesh: Option<InlineMeshSpec>,
    /// A point cloud given as points (what `pg.cloud(points, voxel)` makes), as
    /// occupied voxels merged into boxes.
    pub cloud_points: Option<CloudPointsSpec>,
}

/// `inline_mesh = { vertices, triangles, pose, scale }` (m; indices from 0).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct InlineMeshSpec {
    pub vertices: Vec<[f64; 3]>,
    pub triangles: Vec<[u32; 3]>,
    /// The mesh frame in the world. Default identity.
    pub pose: Option<PoseSpec>,
    /// Uniform scale, or one per axis. Default 1.
    pub scale: Option<ScaleSpec>,
}

/// `cloud_points = { points, voxel, pose }` (m).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CloudPointsSpec {
    pub points: Vec<[f64; 3]>,
    /// Voxel edge (m).
    pub voxel: f64,
    /// The cloud's frame in the world. Default identity.
    pub pose: Option<PoseSpec>,
}

/// `sphere = { centre, radius }` (world frame, m).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SphereSpec {
    pub centre: [f64; 3],
    pub radius: f64,
}

/// `cylinder` / `capsule = { radius, length, pose }` (m; along the pose's z).
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct RoundSpec {
    pub radius: f64,
    pub length: f64,
    /// The shape's centre and axes in the world. Default identity.
    pub pose: Option<PoseSpec>,
}

/// A world file: its path, or `{ file, pose }` with the file's frame in the world.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum WorldFileSpec {
    Path(String),
    Table(WorldFileTable),
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct WorldFileTable {
    /// Relative to the scene file's folder.
    pub file: String,
    /// The file's frame in the world (MoveIt's scene offset). Default identity.
    pub pose: Option<PoseSpec>,
}

impl WorldFileSpec {
    /// The file and its pose.
    pub fn parts(&self) -> (&str, Option<&PoseSpec>) {
        match self {
            WorldFileSpec::Path(p) => (p, None),
            WorldFileSpec::Table(t) => (&t.file, t.pose.as_ref()),
        }
    }
}

/// A grasp file: a path, or a table naming what to read and the generator's frame.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum GraspFileSpec {
    Path(String),
    Table(Box<GraspFileTable>),
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GraspFileTable {
    /// CSV, JSON, `.npy` or `.npz`; relative to the scene file's folder.
    pub file: String,
    /// The array of an `.npz` (default: its only one).
    pub key: Option<String>,
    /// "poses" ((N, 4, 4)) or "graspnet" ((N, 17)); default: from the shape.
    pub format: Option<String>,
    /// `generator_from_tcp`: the robot's TCP in the generator's gripper frame.
    /// Default identity.
    pub frame: Option<PoseSpec>,
    /// A CSV file with no header: its columns in order, by the names a header would
    /// use (`["name", "qw", "qx", "qy", "qz", "x", "y", "z"]`). Every line is then a row.
    pub columns: Option<Vec<String>>,
    /// The frame the file's poses are in: `"object"` (default), `"world"` or
    /// `"camera"` (then `world_from_camera` places the camera). World and camera
    /// grasps are taken at the object's pose at trajectory sample `at_sample`.
    pub coordinates: Option<String>,
    /// The camera in the world, for `coordinates = "camera"`.
    pub world_from_camera: Option<PoseSpec>,
    /// The trajectory sample (0-based, as `[trajectory]` gives them) whose object
    /// pose turns world and camera grasps into the object frame. Default 0.
    pub at_sample: Option<usize>,
    /// The `.npz` array of the generator's per-grasp scores, `(N,)` (Contact-GraspNet's
    /// `scores`).
    pub scores: Option<String>,
    /// The `.npz` array of per-grasp openings (m), `(N,)` (Contact-GraspNet's
    /// `gripper_openings`).
    pub widths: Option<String>,
}

/// `[approach]` / `[retreat]`: a straight TCP motion along its z axis.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct LinearMoveSpec {
    /// How far (m).
    pub distance: f64,
    /// Samples of the motion, the grasp (approach) or the last sample (retreat) not
    /// counted (default: one per centimetre, at least 2).
    pub samples: Option<usize>,
}

/// `[grasp_synthesis]`: antipodal grasps of the object, added to the scene's grasps.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GraspSynthesisSpec {
    /// The object's mesh or cloud, relative to the scene file, in the object frame.
    pub object: String,
    /// Multiply every object coordinate (default 1).
    pub scale: Option<f64>,
    /// Grasps wanted (default 100).
    pub count: Option<usize>,
    /// Friction coefficient of the pads (default 0.4).
    pub friction: Option<f64>,
    /// Seed (default 1).
    pub seed: Option<u64>,
    /// Approach directions per contact pair (default 8).
    pub roll_steps: Option<usize>,
    /// The hand link carrying the finger joints (default: found from the URDF).
    pub hand: Option<String>,
    /// `antipodal` (default) or `learned` (the paper's eq. 1-5, from `demo` or `model`).
    pub method: Option<String>,
    /// learned: a demonstration file (relative to the scene file).
    pub demo: Option<String>,
    /// learned: a model saved by `postgrasp grasps --save-model` (relative to the scene).
    pub model: Option<String>,
    /// Coupled fingers re-centred on their touches may still touch this far apart (m;
    /// default 0.002).
    pub max_off_centre: Option<f64>,
    /// The open hand backs out this far along its approach free of the object (m;
    /// default 0.05).
    pub approach_distance: Option<f64>,
    /// Each pressed surface is centred this far inside its pad's edge (m; default 0.001).
    pub pad_margin: Option<f64>,
    /// The depth of the pressed surface whose mean normal is each touch's (m; default
    /// 0.001).
    pub footprint_depth: Option<f64>,
    /// Two-contact force closure: `"prefer"` (default; those in it first),
    /// `"require"` or `"ignore"`.
    pub force_closure: Option<crate::grasp::ForceClosure>,
    /// Random pose errors per step when measuring each grasp's tolerance (default 0:
    /// not measured).
    pub tolerance_samples: Option<usize>,
}

impl GraspSynthesisSpec {
    /// The check's parameters: the defaults, with what this table sets.
    pub fn params(&self) -> crate::grasp::AntipodalParams {
        let d = crate::grasp::AntipodalParams::default();
        crate::grasp::AntipodalParams {
            count: self.count.unwrap_or(d.count),
            friction: self.friction.unwrap_or(d.friction),
            seed: self.seed.unwrap_or(d.seed),
            roll_steps: self.roll_steps.unwrap_or(d.roll_steps),
            max_off_centre: self.max_off_centre.unwrap_or(d.max_off_centre),
            approach_distance: self.approach_distance.unwrap_or(d.approach_distance),
            pad_margin: self.pad_margin.unwrap_or(d.pad_margin),
            footprint_depth: self.footprint_depth.unwrap_or(d.footprint_depth),
            force_closure: self.force_closure.unwrap_or(d.force_closure),
            tolerance_samples: self.tolerance_samples.unwrap_or(d.tolerance_samples),
            ..d
        }
    }
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct GraspFilterSpec {
    /// Keep grasps whose approach (the TCP's z axis in the world, at the first sample)
    /// lies within `max_angle` (rad) of `axis`.
    pub approach: Option<ApproachSpec>,
    /// Drop grasps wider than this (m), where the file gives widths (GraspNet).
    pub max_width: Option<f64>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct ApproachSpec {
    pub axis: [f64; 3],
    pub max_angle: f64,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct MeshObstacleSpec {
    /// Relative to the scene file's folder.
    pub file: String,
    /// The mesh frame in the world. Default identity.
    pub pose: Option<PoseSpec>,
    /// Uniform scale, or one per axis. Default 1.
    pub scale: Option<ScaleSpec>,
    /// V-HACD's largest concavity of a piece (fraction). Default 0.002.
    pub concavity: Option<f64>,
    /// V-HACD's voxel resolution. Default 64.
    pub resolution: Option<u32>,
    /// Most pieces. Default 64.
    pub max_pieces: Option<u32>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum ScaleSpec {
    Uniform(f64),
    PerAxis([f64; 3]),
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CloudObstacleSpec {
    /// Relative to the scene file's folder.
    pub file: String,
    /// Voxel edge (m).
    pub voxel: f64,
    /// The cloud's frame in the world. Default identity.
    pub pose: Option<PoseSpec>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct UrdfObstacleSpec {
    /// Relative to the scene file's folder; its meshes as the robot's (package paths).
    pub file: String,
    /// The URDF root's frame in the world. Default identity.
    pub pose: Option<PoseSpec>,
}

#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct BoxSpec {
    pub centre: [f64; 3],
    pub size: [f64; 3],
    /// Roll, pitch, yaw (rad). Default 0.
    #[serde(default)]
    pub rpy: [f64; 3],
    /// Or a quaternion in ROS order (x, y, z, w), normalised on load; not with `rpy`.
    pub quat: Option<[f64; 4]>,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct CostSpec {
    /// `1/delta` is the largest cost one sample adds. Default 0.01.
    pub delta: Option<f64>,
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct IkSpec {
    /// IK branches per grasp (scored by the best). Default 1.
    pub branches: Option<usize>,
    /// Position (m) and rotation (rad) tolerance. Default 1e-6.
    pub tolerance: Option<f64>,
    /// Largest joint step between samples (rad or m). Default 0.15.
    pub max_joint_step: Option<f64>,
    /// "full" (default), "position" or "planar".
    pub mode: Option<String>,
    /// Seed configuration for the first sample: joint values, or the name of an SRDF
    /// `group_state`. Default: the middle of the limits.
    pub seed: Option<SeedSpec>,
    /// Random restarts for the first sample. Default 200.
    pub restarts: Option<usize>,
    /// Seed of the restart generator. Default 1.
    pub rng_seed: Option<u64>,
    /// Where tracking fails, search the whole self-motion for a path before calling a
    /// grasp infeasible. Default true.
    pub search: Option<bool>,
    /// Fail fast where the chain's closed form (the Panda) proves a sample out of
    /// reach: no restarts, no search. Default true.
    pub reach_bound: Option<bool>,
}

/// An IK seed: joint values (rad or m), or an SRDF `group_state` by name.
#[derive(Debug, Clone, Deserialize, Serialize)]
#[serde(untagged)]
pub enum SeedSpec {
    Joints(Vec<f64>),
    Named(String),
}

#[derive(Debug, Clone, Default, Deserialize, Serialize)]
#[serde(deny_unknown_fields)]
pub struct SamplingSpec {
    /// Warn when a body point moves more than the smallest obstacle dimension between
    /// consecutive samples. Default true.
    pub check: Option<bool>,
    /// Resample the trajectory until the rule holds (at most 16x). Default false.
    pub resample: Option<bool>,
}

impl SceneSpec {
    /// A scene of `robot` carrying the object along `trajectory`, with nothing else
    /// yet: add grasps and obstacles (every other section at its default).
    pub fn new(robot: RobotSpec, trajectory: TrajectorySpec) -> Self {
        Self {
            robot,
            body_points: BodyPointsSpec::default(),
            trajectory,
            grasps: Vec::new(),
            grasp_sweeps: Vec::new(),
            grasp_files: Vec::new(),
            grasp_filter: GraspFilterSpec::default(),
            grasp_synthesis: None,
            gripper: None,
            obstacles: Vec::new(),
            cost: CostSpec::default(),
            ik: IkSpec::default(),
            sampling: SamplingSpec::default(),
            approach: None,
            retreat: None,
            allowed_contacts: Vec::new(),
            allowed_self_contacts: Vec::new(),
            object: None,
        }
    }
}

impl RobotSpec {
    /// The chain `base` -> `tip` of the URDF at `urdf` (a path, or `package://...`),
    /// every other key at its default.
    pub fn new(urdf: impl Into<String>, base: &str, tip: &str) -> Self {
        Self {
            urdf: urdf.into(),
            base: Some(base.into()),
            tip: Some(tip.into()),
            group: None,
            srdf: None,
            base_pose: PoseSpec::default(),
            package_paths: Vec::new(),
            missing_meshes: None,
        }
    }
}

impl TrajectorySpec {
    /// `samples` poses spaced along `waypoints`.
    pub fn waypoints(waypoints: Vec<PoseSpec>, samples: usize) -> Self {
        Self {
            waypoints,
            samples: Some(samples),
            rotation_weight: None,
            poses: Vec::new(),
            csv: None,
        }
    }
}

impl ObstacleSpec {
    /// The kinds this entry gives, by their keys (a valid entry gives one).
    pub fn kinds(&self) -> Vec<&'static str> {
        [
            ("box", self.box_.is_some()),
            ("planes", self.planes.is_some()),
            ("hull", self.hull.is_some()),
            ("sphere", self.sphere.is_some()),
            ("cylinder", self.cylinder.is_some()),
            ("capsule", self.capsule.is_some()),
            ("mesh", self.mesh.is_some()),
            ("cloud", self.cloud.is_some()),
            ("urdf", self.urdf.is_some()),
            ("world", self.world.is_some()),
            ("scene", self.scene.is_some()),
            ("inline_mesh", self.inline_mesh.is_some()),
            ("cloud_points", self.cloud_points.is_some()),
        ]
        .into_iter()
        .filter_map(|(k, given)| given.then_some(k))
        .collect()
    }

    /// A box obstacle named `name`.
    pub fn boxed(name: impl Into<String>, b: BoxSpec) -> Self {
        Self {
            name: name.into(),
            box_: Some(b),
            ..Self::default()
        }
    }
}

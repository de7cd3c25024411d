//! The robot model: the serial chain between two links of a URDF, in the crate's own types.
//!
//! URDF is read with `urdf-rs` and converted here, at the edge. Every moving joint is
//! re-expressed so that it moves about (or along) its own local z axis: the fixed
//! transforms before it absorb the axis alignment. That makes FK a product of
//! constant poses and `Rz(q)` / `Tz(q)`, with no per-call trigonometry beyond one
//! `sin_cos` per joint.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use nalgebra::{Rotation3, Unit, Vector3};

use super::geometry::{Shape, ShapeKind};
use crate::error::{Error, Result};
use crate::geometry::{ConvexHull, MeshResolver, Route, not_found_message, read_mesh_vertices};
use crate::math::pose::{Pose, pose_xyz_rpy};

/// What to do with a collision mesh that cannot be found or read.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum MissingMeshes {
    /// An error naming the link and every path tried (the default for files).
    #[default]
    Error,
    /// Skip it (listed in [`Chain::skipped_meshes`]); the link keeps its other geometry.
    Skip,
}

/// How a URDF is read and its collision meshes found.
#[derive(Debug, Clone, Default)]
pub struct UrdfOptions {
    /// Folders holding ROS packages (`package://NAME/...` is `DIR/NAME/...`, or the
    /// folder itself when it is package `NAME`), searched before `ROS_PACKAGE_PATH`,
    /// `AMENT_PREFIX_PATH` and the upward search from the URDF's folder.
    pub package_paths: Vec<PathBuf>,
    /// Missing or unreadable meshes: an error (default) or skipped.
    pub missing_meshes: MissingMeshes,
    /// Read no collision geometry at all (FK and IK need none): meshes are neither
    /// looked up nor read, and every link's `hulls` and `shapes` are empty.
    pub kinematics_only: bool,
}

/// A collision mesh that was read: which link, the URDF's reference, the file it
/// resolved to and the route that found it (for `check`).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MeshFile {
    /// The link it belongs to.
    pub link: String,
    /// The reference as the URDF writes it (`package://...`, `file://...`, a path).
    pub reference: String,
    /// The file read.
    pub path: PathBuf,
    /// How it was found.
    pub route: Route,
}

impl LinkHull {
    /// True for a URDF primitive (box, cylinder, ...), false for a mesh.
    pub fn is_primitive(&self) -> bool {
        matches!(
            self.source.as_str(),
            "box" | "cylinder" | "capsule" | "sphere"
        )
    }
}

/// A convex collision piece of a link, in the link frame.
#[derive(Debug, Clone, PartialEq)]
pub struct LinkHull {
    /// The convex hull (link frame, m).
    pub hull: ConvexHull,
    /// Where it came from: the mesh file, or the primitive (`box`, `cylinder`, ...).
    pub source: String,
}

/// How a degree of freedom moves.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DofKind {
    /// Rotation about the joint axis (rad). URDF `revolute` and `continuous`.
    Revolute,
    /// Translation along the joint axis (m). URDF `prismatic`.
    Prismatic,
}

/// One actuated joint of the chain.
#[derive(Debug, Clone)]
pub struct Dof {
    /// URDF joint name.
    pub name: String,
    /// Revolute or prismatic.
    pub kind: DofKind,
    /// Lower limit (rad or m); `-inf` for continuous joints.
    pub lower: f64,
    /// Upper limit (rad or m); `+inf` for continuous joints.
    pub upper: f64,
    /// Unit axis in the joint's URDF frame (as written, normalised).
    pub axis: Unit<Vector3<f64>>,
    /// `prev_moving_from_this_moving` at q = 0: previous moving frame (or the base
    /// link) to this joint's canonical frame, whose z axis is the joint axis.
    pub(crate) pre: Pose,
    /// Where `pre`'s rotation is a signed permutation (the usual quarter turns of
    /// URDF joint origins, snapped exactly): column `j` of it is `sign * e_i`, as
    /// `(i, sign)`, so FK takes a column of the frame instead of a 3x3 product.
    pub(crate) pre_columns: Option<[(usize, f64); 3]>,
    /// A `<mimic>` joint on the chain: no degree of freedom of its own, its value is
    /// `multiplier * q[source] + offset`. IK keeps it so; `check_q` refuses other values.
    pub mimic: Option<Mimic>,
}

/// How a mimic joint on the chain follows another joint of the chain.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Mimic {
    /// Index in `Chain::dofs` of the joint followed (itself no mimic joint).
    pub source: usize,
    /// Value per unit of the source (rad/rad, m/m, ...).
    pub multiplier: f64,
    /// Value at the source's zero (rad or m).
    pub offset: f64,
}

/// Entries within this of 0 or +-1 count as exact in a joint's constant rotation
/// (the cosine of a quarter turn written in decimal is 6e-17, not 0).
const SNAP: f64 = 1e-12;

/// If `pose`'s rotation is a signed permutation up to [`SNAP`], make it exactly one
/// and say which: column `j` is `sign * e_i`, as `(i, sign)`.
fn signed_permutation(pose: &mut Pose) -> Option<[(usize, f64); 3]> {
    let r = *pose.rotation.matrix();
    let mut cols = [(0usize, 0.0f64); 3];
    for (j, col) in cols.iter_mut().enumerate() {
        let big: Vec<usize> = (0..3).filter(|&i| r[(i, j)].abs() > SNAP).collect();
        match big.as_slice() {
            [i] if (r[(*i, j)].abs() - 1.0).abs() <= SNAP => {
                *col = (*i, r[(*i, j)].signum());
            }
            _ => return None,
        }
    }
    let mut m = nalgebra::Matrix3::zeros();
    for (j, &(i, sign)) in cols.iter().enumerate() {
        m[(i, j)] = sign;
    }
    if (m.determinant() - 1.0).abs() > 1e-9 {
        return None;
    }
    pose.rotation = nalgebra::Rotation3::from_matrix_unchecked(m);
    Some(cols)
}

impl Dof {
    /// The range to sample or centre on: the limits, with +-pi standing in for an
    /// unlimited (continuous) side.
    pub fn range(&self) -> (f64, f64) {
        let pi = std::f64::consts::PI;
        (
            if self.lower.is_finite() {
                self.lower
            } else {
                -pi
            },
            if self.upper.is_finite() {
                self.upper
            } else {
                pi
            },
        )
    }
}

/// A link frame that moves with the chain: one on the base-to-tip path, or one
/// rigidly attached to it (a finger, a sensor) at its zero joint position.
#[derive(Debug, Clone)]
pub struct LinkFrame {
    /// URDF link name.
    pub name: String,
    /// Index of the dof whose canonical moving frame carries this link; `None` for
    /// links fixed to the base.
    pub moving: Option<usize>,
    /// `moving_from_link`: the link frame in its carrying moving frame.
    pub(crate) moving_from_link: Pose,
    /// True for links on the base-to-tip path.
    pub on_chain: bool,
    /// Collision primitives of this link (URDF box, cylinder, capsule, sphere).
    pub shapes: Vec<Shape>,
    /// Every collision element as a convex hull in the link frame: meshes (their
    /// convex hull) and primitives (an enclosing polytope).
    pub hulls: Vec<LinkHull>,
}

/// An immutable serial chain from `base` to `tip`. `Sync`; share it between threads.
#[derive(Debug, Clone)]
pub struct Chain {
    /// Where the model came from (file path or a label), for messages.
    pub origin: String,
    /// Base link name; all poses are in this link's frame.
    pub base: String,
    /// Tip link name.
    pub tip: String,
    /// Actuated joints, base to tip.
    pub dofs: Vec<Dof>,
    /// Link frames: first the chain links base..=tip in order, then attached links.
    pub links: Vec<LinkFrame>,
    /// Number of chain links at the front of `links`.
    pub n_chain_links: usize,
    /// Collision meshes that were skipped (link, file).
    pub skipped_meshes: Vec<(String, String)>,
    /// Collision meshes that were read, with where they were found.
    pub mesh_files: Vec<MeshFile>,
    /// How the URDF text was had: `None` when read as it is, or the xacro command that
    /// expanded it.
    pub expanded_with: Option<String>,
    /// What the model could not follow as the URDF says (for `check` and the scene's
    /// warnings).
    pub warnings: Vec<String>,
}

/// Resolve the chain's mimic joints (`(dof, joint followed, multiplier, offset)`) to
/// joints of the chain that are no mimic joints, and narrow each source's limits to
/// where its followers stay within theirs. Errors name the joints.
fn couple_mimics(
    dofs: &mut [Dof],
    pending: &[(usize, String, f64, f64)],
    base: &str,
    tip: &str,
) -> std::result::Result<(), String> {
    let by_name = |n: &str| dofs.iter().position(|d| d.name == n);
    let direct: Vec<(usize, usize, f64, f64)> = pending
        .iter()
        .map(|(i, src, m, o)| {
            by_name(src).map(|s| (*i, s, *m, *o)).ok_or_else(|| {
                format!(
                    "joint '{}' on the path from '{base}' to '{tip}' mimics '{src}', which is not a moving joint of that path: its value would be fixed (choose a chain that holds both, or a tip before it)",
                    dofs[*i].name
                )
            })
        })
        .collect::<std::result::Result<_, _>>()?;
    for &(i, s, m, o) in &direct {
        // follow mimics of mimics to a free joint: value = m * q[root] + o
        let (mut root, mut mult, mut off) = (s, m, o);
        let mut hops = 0;
        while let Some(&(_, s2, m2, o2)) = direct.iter().find(|d| d.0 == root) {
            (root, mult, off) = (s2, mult * m2, mult * o2 + off);
            hops += 1;
            if hops > dofs.len() {
                return Err(format!(
                    "joint '{}': its <mimic> chain goes round in a circle",
                    dofs[i].name
                ));
            }
        }
        dofs[i].mimic = Some(Mimic {
            source: root,
            multiplier: mult,
            offset: off,
        });
    }
    // the source's range: where every follower stays within its own limits
    for i in 0..dofs.len() {
        let Some(Mimic {
            source,
            multiplier: m,
            offset: o,
        }) = dofs[i].mimic
        else {
            continue;
        };
        let (lo, hi) = (dofs[i].lower, dofs[i].upper);
        if m == 0.0 {
            if o < lo || o > hi {
                return Err(format!(
                    "joint '{}' mimics '{}' with multiplier 0: its value {o} is outside its limits [{lo}, {hi}]",
                    dofs[i].name, dofs[source].name
                ));
            }
            continue;
        }
        let (a, b) = ((lo - o) / m, (hi - o) / m);
        let (a, b) = if m > 0.0 { (a, b) } else { (b, a) };
        let d = &dofs[source];
        let (nlo, nhi) = (d.lower.max(a), d.upper.min(b));
        if nlo.is_nan() || nhi.is_nan() || nlo > nhi {
            return Err(format!(
                "joint '{}' mimics '{}' ({m} * value + {o}): no value of '{}' within its limits [{}, {}] keeps '{}' within [{lo}, {hi}]",
                dofs[i].name, d.name, d.name, d.lower, d.upper, dofs[i].name
            ));
        }
        (dofs[source].lower, dofs[source].upper) = (nlo, nhi);
    }
    // each follower's range: the image of its source's (so clamping never moves it)
    for i in 0..dofs.len() {
        if let Some(mm) = dofs[i].mimic {
            let (slo, shi) = (dofs[mm.source].lower, dofs[mm.source].upper);
            let (a, b) = (
                mm.multiplier * slo + mm.offset,
                mm.multiplier * shi + mm.offset,
            );
            if mm.multiplier != 0.0 {
                let (a, b) = if a <= b { (a, b) } else { (b, a) };
                let d = &mut dofs[i];
                (d.lower, d.upper) = (a.max(d.lower), b.min(d.upper));
            }
        }
    }
    Ok(())
}

fn fin3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

/// The rotation whose z axis is `axis` (exact for the coordinate axes).
fn align_z_to(axis: &Vector3<f64>) -> Rotation3<f64> {
    let z = Vector3::z();
    if (axis - z).norm() < 1e-15 {
        Rotation3::identity()
    } else if (axis + z).norm() < 1e-15 {
        Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_diagonal(&Vector3::new(
            1.0, -1.0, -1.0,
        )))
    } else {
        Rotation3::rotation_between(&z, axis).unwrap_or_else(Rotation3::identity)
    }
}

impl Chain {
    /// Load the chain `base` -> `tip` from a URDF file; collision meshes are resolved
    /// relative to it and through `ROS_PACKAGE_PATH`, and must exist.
    pub fn from_urdf_file(path: &Path, base: &str, tip: &str) -> Result<Chain> {
        Self::from_urdf_file_with(path, base, tip, &UrdfOptions::default())
    }

    /// Load the chain from a URDF file with explicit options. A xacro file is expanded
    /// by the `xacro` command when one is on `PATH`, and refused with the reason when
    /// not.
    pub fn from_urdf_file_with(
        path: &Path,
        base: &str,
        tip: &str,
        opts: &UrdfOptions,
    ) -> Result<Chain> {
        let (robot, expanded_with) = read_urdf(path)?;
        Self::from_read_urdf(&robot, path, expanded_with, base, tip, opts)
    }

    /// The chain of a URDF already read by [`read_urdf`] from `path` (meshes are
    /// resolved from its folder).
    pub fn from_read_urdf(
        robot: &urdf_rs::Robot,
        path: &Path,
        expanded_with: Option<String>,
        base: &str,
        tip: &str,
        opts: &UrdfOptions,
    ) -> Result<Chain> {
        let dir = path.parent().unwrap_or(Path::new("."));
        let resolver = MeshResolver::new(dir, opts.package_paths.clone());
        let origin = path.display().to_string();
        let mut chain = Self::from_urdf_robot_with(robot, &origin, base, tip, &resolver, opts)?;
        chain.expanded_with = expanded_with;
        Ok(chain)
    }

    /// Load the chain `base` -> `tip` from URDF text; `origin` names it in errors.
    /// Relative mesh paths are looked up from the working directory, and meshes that
    /// cannot be found are skipped (listed in `skipped_meshes`).
    pub fn from_urdf_str(text: &str, origin: &str, base: &str, tip: &str) -> Result<Chain> {
        check_not_xacro(text, origin)?;
        let robot = urdf_rs::read_from_string(text).map_err(|e| Error::MalformedUrdf {
            origin: origin.to_string(),
            message: e.to_string(),
        })?;
        let resolver = MeshResolver::new(Path::new("."), Vec::new());
        Self::from_urdf_robot(&robot, origin, base, tip, &resolver, MissingMeshes::Skip)
    }

    /// Convert a parsed `urdf_rs::Robot`, reading its collision meshes through `resolver`.
    pub fn from_urdf_robot(
        robot: &urdf_rs::Robot,
        origin: &str,
        base: &str,
        tip: &str,
        resolver: &MeshResolver,
        missing: MissingMeshes,
    ) -> Result<Chain> {
        let opts = UrdfOptions {
            missing_meshes: missing,
            ..UrdfOptions::default()
        };
        Self::from_urdf_robot_with(robot, origin, base, tip, resolver, &opts)
    }

    /// Convert a parsed `urdf_rs::Robot` with explicit options, reading its collision
    /// meshes (unless `opts.kinematics_only`) through `resolver`. The whole tree is
    /// validated first, not only the chain's path.
    pub fn from_urdf_robot_with(
        robot: &urdf_rs::Robot,
        origin: &str,
        base: &str,
        tip: &str,
        resolver: &MeshResolver,
        opts: &UrdfOptions,
    ) -> Result<Chain> {
        let missing = opts.missing_meshes;
        let o = || origin.to_string();
        let mut link_index: HashMap<&str, usize> = HashMap::new();
        for (i, l) in robot.links.iter().enumerate() {
            if link_index.insert(l.name.as_str(), i).is_some() {
                return Err(Error::NotATree {
                    origin: o(),
                    message: format!("two links are named '{}'", l.name),
                });
            }
        }
        let names = || {
            let v: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
            format!("the {} links are: {}", v.len(), v.join(", "))
        };
        // parent joint of each link; children of each link
        let mut parent_joint: HashMap<&str, usize> = HashMap::new();
        let mut children: HashMap<&str, Vec<usize>> = HashMap::new();
        for (ji, j) in robot.joints.iter().enumerate() {
            for (role, l) in [("parent", &j.parent.link), ("child", &j.child.link)] {
                if !link_index.contains_key(l.as_str()) {
                    return Err(Error::NoSuchLink {
                        origin: o(),
                        link: l.clone(),
                        context: format!("{role} of joint '{}'", j.name),
                    });
                }
            }
            if let Some(prev) = parent_joint.insert(j.child.link.as_str(), ji) {
                return Err(Error::NotATree {
                    origin: o(),
                    message: format!(
                        "link '{}' is the child of two joints, '{}' and '{}'",
                        j.child.link, robot.joints[prev].name, j.name
                    ),
                });
            }
            children.entry(j.parent.link.as_str()).or_default().push(ji);
        }
        if robot.links.is_empty() {
            return Err(Error::MalformedUrdf {
                origin: o(),
                message: "the robot has no links".into(),
            });
        }
        validate_tree(robot, origin, &parent_joint)?;
        for (which, l) in [("base", base), ("tip", tip)] {
            if !link_index.contains_key(l) {
                return Err(Error::NoSuchLink {
                    origin: o(),
                    link: l.to_string(),
                    context: format!("requested {which}; {}", names()),
                });
            }
        }
        if base == tip {
            return Err(Error::Invalid(format!(
                "{origin}: base and tip are the same link '{base}': a chain needs at least one joint between them"
            )));
        }
        // walk up from the tip to the base
        let mut path: Vec<usize> = Vec::new();
        let mut cur = tip;
        while cur != base {
            match parent_joint.get(cur) {
                Some(&ji) => {
                    path.push(ji);
                    if path.len() > robot.joints.len() {
                        return Err(Error::NotATree {
                            origin: o(),
                            message: format!("cycle through link '{cur}'"),
                        });
                    }
                    cur = robot.joints[ji].parent.link.as_str();
                }
                None => {
                    return Err(Error::NoPath {
                        origin: o(),
                        base: base.to_string(),
                        tip: tip.to_string(),
                    });
                }
            }
        }
        path.reverse();

        let mut mesh_files: Vec<MeshFile> = Vec::new();
        let mut shapes_of = |link: &str,
                             skipped: &mut Vec<(String, String)>|
         -> Result<(Vec<Shape>, Vec<LinkHull>)> {
            let l = &robot.links[link_index[link]];
            let mut out = Vec::new();
            let mut hulls = Vec::new();
            if opts.kinematics_only {
                return Ok((out, hulls));
            }
            for c in &l.collision {
                let (xyz, rpy) = (c.origin.xyz.0, c.origin.rpy.0);
                if !fin3(xyz) || !fin3(rpy) {
                    return Err(Error::MalformedUrdf {
                        origin: o(),
                        message: format!("link '{link}': collision origin is not finite"),
                    });
                }
                let link_from_shape = pose_xyz_rpy(xyz, rpy);
                let kind = match &c.geometry {
                    urdf_rs::Geometry::Box { size } => ShapeKind::Box { size: size.0 },
                    urdf_rs::Geometry::Cylinder { radius, length } => ShapeKind::Cylinder {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Capsule { radius, length } => ShapeKind::Capsule {
                        radius: *radius,
                        length: *length,
                    },
                    urdf_rs::Geometry::Sphere { radius } => ShapeKind::Sphere { radius: *radius },
                    urdf_rs::Geometry::Mesh { filename, scale } => {
                        let scale = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                        let fail = |why: String| Error::Mesh {
                            origin: o(),
                            link: link.to_string(),
                            file: filename.clone(),
                            message: why,
                        };
                        let loaded = resolver
                            .resolve_with_route(filename)
                            .map_err(|tried| fail(not_found_message(filename, &tried)))
                            .and_then(|(path, route)| {
                                mesh_files.push(MeshFile {
                                    link: link.to_string(),
                                    reference: filename.clone(),
                                    path: path.clone(),
                                    route,
                                });
                                let v = read_mesh_vertices(&path, scale)
                                    .map_err(|m| fail(format!("{}: {m}", path.display())))?;
                                let pts: Vec<[f64; 3]> = v
                                    .iter()
                                    .map(|p| {
                                        let q = link_from_shape
                                            * nalgebra::Point3::new(p[0], p[1], p[2]);
                                        [q.x, q.y, q.z]
                                    })
                                    .collect();
                                ConvexHull::from_points(&pts)
                                    .map_err(|m| fail(format!("{}: {m}", path.display())))
                            });
                        match loaded {
                            Ok(hull) => hulls.push(LinkHull {
                                hull,
                                source: filename.clone(),
                            }),
                            Err(_) if missing == MissingMeshes::Skip => {
                                skipped.push((link.to_string(), filename.clone()));
                            }
                            Err(e) => return Err(e),
                        }
                        continue;
                    }
                };
                kind.validate().map_err(|m| Error::MalformedUrdf {
                    origin: o(),
                    message: format!("link '{link}': collision {m}"),
                })?;
                let shape = Shape {
                    link_from_shape,
                    kind,
                };
                let hull = shape.enclosing_hull().map_err(|m| Error::MalformedUrdf {
                    origin: o(),
                    message: format!("link '{link}': collision {kind:?}: {m}"),
                })?;
                hulls.push(LinkHull {
                    hull,
                    source: shape.kind.name().to_string(),
                });
                out.push(shape);
            }
            Ok((out, hulls))
        };

        let mut skipped = Vec::new();
        let mut dofs: Vec<Dof> = Vec::new();
        // (dof index, joint followed, multiplier, offset) of mimic joints on the chain
        let mut pending_mimics: Vec<(usize, String, f64, f64)> = Vec::new();
        let (shapes, hulls) = shapes_of(base, &mut skipped)?;
        let mut links: Vec<LinkFrame> = vec![LinkFrame {
            name: base.to_string(),
            moving: None,
            moving_from_link: Pose::identity(),
            on_chain: true,
            shapes,
            hulls,
        }];
        let mut moving: Option<usize> = None;
        let mut acc = Pose::identity(); // moving_from_current_link
        // validate_tree has checked every joint's origin, axis and limits
        for &ji in &path {
            let j = &robot.joints[ji];
            let parent_from_joint = pose_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
            let kind = match j.joint_type {
                urdf_rs::JointType::Fixed => None,
                urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                    Some(DofKind::Revolute)
                }
                urdf_rs::JointType::Prismatic => Some(DofKind::Prismatic),
                ref other => {
                    return Err(Error::UnsupportedJoint {
                        origin: o(),
                        joint: j.name.clone(),
                        kind: format!("{other:?}").to_lowercase(),
                        base: base.to_string(),
                        tip: tip.to_string(),
                    });
                }
            };
            if let (Some(_), Some(m)) = (kind, &j.mimic) {
                pending_mimics.push((
                    dofs.len(),
                    m.joint.clone(),
                    m.multiplier.unwrap_or(1.0),
                    m.offset.unwrap_or(0.0),
                ));
            }
            match kind {
                None => acc *= parent_from_joint,
                Some(kind) => {
                    let a = j.axis.xyz.0;
                    let v = Vector3::new(a[0], a[1], a[2]);
                    let axis = Unit::new_unchecked(v / v.norm());
                    let (lower, upper) = if j.joint_type == urdf_rs::JointType::Continuous {
                        (f64::NEG_INFINITY, f64::INFINITY)
                    } else {
                        (j.limit.lower, j.limit.upper)
                    };
                    let align = align_z_to(&axis);
                    let mut pre =
                        acc * parent_from_joint * Pose::from_parts(Default::default(), align);
                    let pre_columns = signed_permutation(&mut pre);
                    dofs.push(Dof {
                        name: j.name.clone(),
                        kind,
                        lower,
                        upper,
                        axis,
                        pre,
                        pre_columns,
                        mimic: None,
                    });
                    moving = Some(dofs.len() - 1);
                    acc = Pose::from_parts(Default::default(), align.inverse());
                }
            }
            let (shapes, hulls) = shapes_of(&j.child.link, &mut skipped)?;
            links.push(LinkFrame {
                name: j.child.link.clone(),
                moving,
                moving_from_link: acc,
                on_chain: true,
                shapes,
                hulls,
            });
        }
        let n_chain_links = links.len();
        couple_mimics(&mut dofs, &pending_mimics, base, tip).map_err(|message| {
            Error::MalformedUrdf {
                origin: o(),
                message,
            }
        })?;

        // links hanging off the chain, rigidly at their zero (clamped) joint position
        let on_chain: std::collections::HashSet<String> =
            links.iter().map(|l| l.name.clone()).collect();
        let mut stack: Vec<usize> = (0..n_chain_links).collect();
        let mut warnings = Vec::new();
        while let Some(li) = stack.pop() {
            let (pname, pmoving, pacc) = {
                let l = &links[li];
                (l.name.clone(), l.moving, l.moving_from_link)
            };
            for &ji in children
                .get(pname.as_str())
                .map(|v| v.as_slice())
                .unwrap_or(&[])
            {
                let j = &robot.joints[ji];
                if on_chain.contains(&j.child.link) {
                    continue;
                }
                if let Some(m) = j.mimic.as_ref().filter(|m| {
                    j.joint_type != urdf_rs::JointType::Fixed
                        && dofs.iter().any(|d| d.name == m.joint)
                }) {
                    warnings.push(format!(
                        "link '{}' hangs off the chain by joint '{}', which mimics the chain's joint '{}': it is placed at the joint's zero value and does not follow it",
                        j.child.link, j.name, m.joint
                    ));
                }
                let mut p = pacc * pose_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
                let a = j.axis.xyz.0;
                let v = Vector3::new(a[0], a[1], a[2]);
                let q0 = 0.0f64.clamp(
                    j.limit.lower.min(j.limit.upper),
                    j.limit.upper.max(j.limit.lower),
                );
                if v.norm() > 1e-12 && q0 != 0.0 {
                    let axis = Unit::new_normalize(v);
                    match j.joint_type {
                        urdf_rs::JointType::Revolute => {
                            p *= Pose::from_parts(
                                Default::default(),
                                Rotation3::from_axis_angle(&axis, q0),
                            );
                        }
                        urdf_rs::JointType::Prismatic => {
                            p *= Pose::from_parts(
                                (axis.into_inner() * q0).into(),
                                Rotation3::identity(),
                            );
                        }
                        _ => {}
                    }
                }
                let (shapes, hulls) = shapes_of(&j.child.link, &mut skipped)?;
                links.push(LinkFrame {
                    name: j.child.link.clone(),
                    moving: pmoving,
                    moving_from_link: p,
                    on_chain: false,
                    shapes,
                    hulls,
                });
                stack.push(links.len() - 1);
            }
        }

        Ok(Chain {
            origin: origin.to_string(),
            base: base.to_string(),
            tip: tip.to_string(),
            dofs,
            links,
            n_chain_links,
            skipped_meshes: skipped,
            mesh_files,
            expanded_with: None,
            warnings,
        })
    }

    /// The joint offsets of `dofs` summed, with each prismatic joint's farthest travel
    /// (m): how far apart their frames can get.
    fn offsets(dofs: &[Dof]) -> f64 {
        dofs.iter()
            .map(|d| {
                let travel = match d.kind {
                    DofKind::Prismatic => d.lower.abs().max(d.upper.abs()),
                    DofKind::Revolute => 0.0,
                };
                d.pre.translation.vector.norm() + if travel.is_finite() { travel } else { 1e3 }
            })
            .sum()
    }

    /// A ball that holds every tip position at any joint values: its centre is the first
    /// joint's origin (a revolute joint turns about it) and its radius the sum of the
    /// joint offsets after it, prismatic travel, and the tip's offset (m).
    pub fn tip_reach(&self) -> (Vector3<f64>, f64) {
        let first_turns = self
            .dofs
            .first()
            .is_some_and(|d| d.kind == DofKind::Revolute);
        let (centre, from) = if first_turns {
            (self.dofs[0].pre.translation.vector, 1)
        } else {
            (Vector3::zeros(), 0)
        };
        let joints = Self::offsets(&self.dofs[from..]);
        let tip = self.links[self.tip_index()]
            .moving_from_link
            .translation
            .vector
            .norm();
        (centre, joints + tip)
    }

    /// An upper bound (m) on how far any collision hull of the chain can get from the
    /// base origin, at any joint values (prismatic joints at their farthest limit).
    pub fn reach(&self) -> f64 {
        let joints = Self::offsets(&self.dofs);
        let geometry = self
            .links
            .iter()
            .flat_map(|l| {
                l.hulls.iter().flat_map(move |h| {
                    h.hull.vertices.iter().map(move |v| {
                        (l.moving_from_link * nalgebra::Point3::from(*v))
                            .coords
                            .norm()
                    })
                })
            })
            .fold(0.0, f64::max);
        joints + geometry
    }

    /// Number of actuated joints (mimic joints on the chain included: joint vectors
    /// hold every joint's value).
    pub fn dof(&self) -> usize {
        self.dofs.len()
    }

    /// Number of joints that move on their own (not mimic joints).
    pub fn free_dofs(&self) -> usize {
        self.dofs.iter().filter(|d| d.mimic.is_none()).count()
    }

    /// Set every mimic joint's value from its source: `q[i] = m * q[source] + o`.
    pub fn couple<T: crate::math::real::Real>(&self, q: &mut [T]) {
        for (i, d) in self.dofs.iter().enumerate() {
            if let Some(m) = d.mimic {
                q[i] = T::splat(m.multiplier) * q[m.source] + T::splat(m.offset);
            }
        }
    }

    /// Index in `links` of a link by name (chain or attached).
    pub fn link_index(&self, name: &str) -> Option<usize> {
        self.links.iter().position(|l| l.name == name)
    }

    /// Index of the tip in `links`.
    pub fn tip_index(&self) -> usize {
        self.n_chain_links - 1
    }

    /// The chain's link frames, base..=tip.
    pub fn chain_links(&self) -> &[LinkFrame] {
        &self.links[..self.n_chain_links]
    }

    /// The middle of every joint's [`Dof::range`]: the default IK seed.
    pub fn mid_configuration(&self) -> Vec<f64> {
        self.dofs
            .iter()
            .map(|d| {
                let (lo, hi) = d.range();
                0.5 * (lo + hi)
            })
            .collect()
    }

    /// Lower limits (rad or m).
    pub fn lower(&self) -> Vec<f64> {
        self.dofs.iter().map(|d| d.lower).collect()
    }

    /// Upper limits (rad or m).
    pub fn upper(&self) -> Vec<f64> {
        self.dofs.iter().map(|d| d.upper).collect()
    }

    /// Check a joint vector once at the boundary: its length and that it is finite.
    pub fn check_q(&self, q: &[f64]) -> Result<()> {
        if q.len() != self.dof() {
            return Err(Error::JointCount {
                expected: self.dof(),
                got: q.len(),
                base: self.base.clone(),
                tip: self.tip.clone(),
            });
        }
        for (i, (v, d)) in q.iter().zip(&self.dofs).enumerate() {
            if !v.is_finite() {
                return Err(Error::NonFinite {
                    what: format!("joint {} ('{}')", i + 1, d.name),
                    value: *v,
                });
            }
        }
        for (i, d) in self.dofs.iter().enumerate() {
            if let Some(m) = d.mimic {
                let want = m.multiplier * q[m.source] + m.offset;
                if (q[i] - want).abs() > 1e-9 * (1.0 + want.abs()) {
                    return Err(Error::Invalid(format!(
                        "joint {} ('{}') mimics '{}': its value must be {} * {} + {} = {want}, got {}",
                        i + 1,
                        d.name,
                        self.dofs[m.source].name,
                        m.multiplier,
                        q[m.source],
                        m.offset,
                        q[i]
                    )));
                }
            }
        }
        Ok(())
    }
}

/// True when `text` uses xacro: an element in the xacro namespace (`<xacro:macro>`,
/// `<xacro:include>`, ...), or a `${...}` / `$(...)` substitution in an attribute or
/// text. A generated URDF that only declares `xmlns:xacro` is not xacro.
pub fn is_xacro(text: &str) -> bool {
    let subst = |s: &str| s.contains("${") || s.contains("$(");
    match roxmltree::Document::parse(text) {
        Ok(doc) => doc.descendants().any(|n| {
            (n.is_element()
                && (n
                    .tag_name()
                    .namespace()
                    .is_some_and(|ns| ns.contains("xacro"))
                    || n.attributes().any(|a| subst(a.value()))))
                || (n.is_text() && n.text().is_some_and(subst))
        }),
        // an undeclared `xacro:` prefix is not well-formed XML, but still xacro
        Err(_) => text.contains("<xacro:"),
    }
}

/// A URDF file's text, read once. A xacro file is expanded by `xacro` on `PATH`
/// (the command is returned), and refused with how to expand it when there is none.
pub fn read_urdf_text(path: &Path) -> Result<(String, Option<String>)> {
    let io = |cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    };
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        return Err(Error::MalformedUrdf {
            origin: path.display().to_string(),
            message: "not a regular file (a folder, pipe or device)".into(),
        });
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    if !is_xacro(&text) {
        return Ok((text, None));
    }
    let out = std::process::Command::new("xacro")
        .arg(path)
        .stdin(std::process::Stdio::null())
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let expanded = String::from_utf8(o.stdout).map_err(|e| Error::MalformedUrdf {
                origin: path.display().to_string(),
                message: format!("xacro's output is not UTF-8: {e}"),
            })?;
            Ok((expanded, Some(format!("xacro {}", path.display()))))
        }
        Ok(o) => Err(Error::MalformedUrdf {
            origin: path.display().to_string(),
            message: format!(
                "this is a xacro file and `xacro` failed expanding it: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ),
        }),
        Err(_) => check_not_xacro(&text, &path.display().to_string()).map(|_| (text, None)),
    }
}

/// A URDF file read once and parsed (a xacro file expanded as [`read_urdf_text`]
/// does), with the xacro command that expanded it.
pub fn read_urdf(path: &Path) -> Result<(urdf_rs::Robot, Option<String>)> {
    let (text, expanded_with) = read_urdf_text(path)?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| Error::MalformedUrdf {
        origin: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok((robot, expanded_with))
}

/// A xacro file (macros, `$(find ...)`, `${...}`) is not a URDF: say so and how to
/// expand it, instead of failing on its missing links.
fn check_not_xacro(text: &str, origin: &str) -> Result<()> {
    if is_xacro(text) {
        return Err(Error::MalformedUrdf {
            origin: origin.to_string(),
            message: "this is a xacro file (it uses xacro macros or ${...}/$(...) substitutions), not a URDF, and no `xacro` command is on PATH: expand it first (`xacro robot.urdf.xacro > robot.urdf`, or `ros2 run xacro xacro ...`)".into(),
        });
    }
    Ok(())
}

/// The whole tree, every joint: no cycle, unique joint names, moving joints with a
/// usable axis and limits, mimic joints naming a joint that exists.
fn validate_tree(
    robot: &urdf_rs::Robot,
    origin: &str,
    parent_joint: &HashMap<&str, usize>,
) -> Result<()> {
    let o = || origin.to_string();
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for (ji, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), ji).is_some() {
            return Err(Error::NotATree {
                origin: o(),
                message: format!("two joints are named '{}'", j.name),
            });
        }
    }
    // each link has at most one parent: a cycle is a walk up that comes back
    let mut done: std::collections::HashSet<&str> = std::collections::HashSet::new();
    for l in &robot.links {
        let mut walk: Vec<&str> = Vec::new();
        let mut cur = l.name.as_str();
        while !done.contains(cur) {
            if let Some(at) = walk.iter().position(|w| *w == cur) {
                let joints: Vec<&str> = walk[at..]
                    .iter()
                    .map(|c| robot.joints[parent_joint[c]].name.as_str())
                    .collect();
                return Err(Error::NotATree {
                    origin: o(),
                    message: format!(
                        "a cycle through links {} (joints {})",
                        walk[at..].join(" <- "),
                        joints.join(", ")
                    ),
                });
            }
            walk.push(cur);
            match parent_joint.get(cur) {
                Some(&ji) => cur = robot.joints[ji].parent.link.as_str(),
                None => break,
            }
        }
        done.extend(walk);
    }
    for j in &robot.joints {
        use urdf_rs::JointType as J;
        let (xyz, rpy) = (j.origin.xyz.0, j.origin.rpy.0);
        if !fin3(xyz) || !fin3(rpy) {
            return Err(Error::MalformedUrdf {
                origin: o(),
                message: format!("joint '{}': origin is not finite", j.name),
            });
        }
        if matches!(j.joint_type, J::Revolute | J::Continuous | J::Prismatic) {
            let a = j.axis.xyz.0;
            let n = Vector3::new(a[0], a[1], a[2]).norm();
            if !(n.is_finite() && n > 1e-12) {
                return Err(Error::ZeroAxis {
                    origin: o(),
                    joint: j.name.clone(),
                    axis: a,
                });
            }
        }
        if matches!(j.joint_type, J::Revolute | J::Prismatic) {
            let (lower, upper) = (j.limit.lower, j.limit.upper);
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(Error::BadLimits {
                    origin: o(),
                    joint: j.name.clone(),
                    lower,
                    upper,
                });
            }
        }
        if let Some(m) = &j.mimic {
            if !joint_names.contains_key(m.joint.as_str()) || m.joint == j.name {
                return Err(Error::MalformedUrdf {
                    origin: o(),
                    message: format!(
                        "joint '{}': <mimic joint=\"{}\"> names {}",
                        j.name,
                        m.joint,
                        if m.joint == j.name {
                            "the joint itself"
                        } else {
                            "no joint of the URDF"
                        }
                    ),
                });
            }
            let (mult, off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            if !mult.is_finite() || !off.is_finite() {
                return Err(Error::MalformedUrdf {
                    origin: o(),
                    message: format!(
                        "joint '{}': <mimic> multiplier {mult} or offset {off} is not finite",
                        j.name
                    ),
                });
            }
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rpy(r: f64, p: f64, y: f64) -> Pose {
        pose_xyz_rpy([0.1, -0.2, 0.3], [r, p, y])
    }

    #[test]
    fn quarter_turns_snap_to_signed_permutations() {
        let h = std::f64::consts::FRAC_PI_2;
        for (r, p, y) in [(h, 0.0, 0.0), (-h, 0.0, 0.0), (0.0, h, h), (h, 0.0, -h)] {
            let original = rpy(r, p, y);
            let mut snapped = original;
            let cols = signed_permutation(&mut snapped).expect("a quarter turn");
            let diff = (snapped.rotation.matrix() - original.rotation.matrix()).norm();
            assert!(diff < 1e-15, "snapping moved the rotation by {diff}");
            for (j, (i, sign)) in cols.iter().enumerate() {
                assert_eq!(snapped.rotation.matrix()[(*i, j)], *sign);
            }
        }
    }

    #[test]
    fn general_rotations_are_not_snapped() {
        let mut p = rpy(0.3, 0.0, 0.0);
        let before = p;
        assert!(signed_permutation(&mut p).is_none());
        assert_eq!(p, before);
        // a turn 1e-9 rad away from a quarter turn is left as it is
        let mut q = rpy(std::f64::consts::FRAC_PI_2 + 1e-9, 0.0, 0.0);
        assert!(signed_permutation(&mut q).is_none());
    }

    #[test]
    fn advancing_by_a_constant_frame_equals_the_product() {
        let h = std::f64::consts::FRAC_PI_2;
        let m = pose_xyz_rpy([0.4, 0.5, -0.6], [0.7, -0.2, 1.9]);
        for pre in [rpy(h, 0.0, 0.0), rpy(0.0, -h, h), rpy(0.3, 0.2, 0.1)] {
            let mut snapped = pre;
            let pre_columns = signed_permutation(&mut snapped);
            let dof = Dof {
                name: "j".into(),
                kind: DofKind::Revolute,
                lower: -1.0,
                upper: 1.0,
                axis: Vector3::z_axis(),
                pre: snapped,
                pre_columns,
                mimic: None,
            };
            let mut frame = crate::robot::Frame::<f64>::splat(&m);
            dof.advance(&mut frame, 0.0);
            let got = frame.lane(0);
            let want = m * pre;
            let dr = (got.rotation.matrix() - want.rotation.matrix()).norm();
            let dt = (got.translation.vector - want.translation.vector).norm();
            assert!(dr < 1e-15 && dt < 1e-15, "{dr} {dt}");
        }
    }
}

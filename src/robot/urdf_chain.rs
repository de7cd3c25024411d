//! Converting a parsed URDF (`urdf_rs::Robot`) into a [`Chain`]: the path from base to
//! tip, every moving joint re-expressed about its local z axis, each link's collision
//! shapes and hulls, and the links hanging off the chain.

use std::collections::HashMap;

use nalgebra::{Rotation3, Unit, Vector3};

use super::geometry::{Shape, ShapeKind};
use super::model::{
    Chain, Dof, DofKind, LinkFrame, LinkHull, MeshFile, Mimic, MissingMeshes, UrdfOptions,
    signed_permutation,
};
use super::urdf_read::{fin3, validate_tree};
use crate::error::{Error, Result};
use crate::geometry::{ConvexHull, MeshResolver, not_found_message, read_mesh_vertices};
use crate::math::pose::{Pose, pose_xyz_rpy};

impl Chain {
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
        let tree = Tree::index(robot, origin)?;
        let path = tree.path(base, tip)?;
        let mut shapes = LinkShapes {
            tree: &tree,
            resolver,
            opts,
            mesh_files: Vec::new(),
            skipped: Vec::new(),
        };
        let (mut dofs, mut links, mimics) = walk_chain(&tree, &path, (base, tip), &mut shapes)?;
        let n_chain_links = links.len();
        couple_mimics(&mut dofs, &mimics, base, tip).map_err(|message| Error::MalformedUrdf {
            origin: origin.to_string(),
            message,
        })?;
        let warnings = hang_off_chain(&tree, &dofs, &mut links, &mut shapes)?;
        let LinkShapes {
            mesh_files,
            skipped,
            ..
        } = shapes;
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
}

/// A URDF's links and joints indexed: each link's position, the joint whose child it
/// is, and the joints whose parent it is.
struct Tree<'a> {
    robot: &'a urdf_rs::Robot,
    origin: &'a str,
    link_index: HashMap<&'a str, usize>,
    parent_joint: HashMap<&'a str, usize>,
    children: HashMap<&'a str, Vec<usize>>,
}

impl<'a> Tree<'a> {
    /// Index `robot` and validate the whole tree: unique link names, joints between
    /// links that exist, one parent per link (see [`validate_tree`] for the rest).
    fn index(robot: &'a urdf_rs::Robot, origin: &'a str) -> Result<Self> {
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
        Ok(Self {
            robot,
            origin,
            link_index,
            parent_joint,
            children,
        })
    }

    /// The joints from `base` down to `tip`, in order; errors name a link that does
    /// not exist (listing them all) and a tip not below the base.
    fn path(&self, base: &str, tip: &str) -> Result<Vec<usize>> {
        let o = || self.origin.to_string();
        let robot = self.robot;
        for (which, l) in [("base", base), ("tip", tip)] {
            if !self.link_index.contains_key(l) {
                let v: Vec<&str> = robot.links.iter().map(|l| l.name.as_str()).collect();
                return Err(Error::NoSuchLink {
                    origin: o(),
                    link: l.to_string(),
                    context: format!(
                        "requested {which}; the {} links are: {}",
                        v.len(),
                        v.join(", ")
                    ),
                });
            }
        }
        if base == tip {
            return Err(Error::Invalid(format!(
                "{}: base and tip are the same link '{base}': a chain needs at least one joint between them",
                self.origin
            )));
        }
        // walk up from the tip to the base
        let mut path: Vec<usize> = Vec::new();
        let mut cur = tip;
        while cur != base {
            let Some(&ji) = self.parent_joint.get(cur) else {
                return Err(Error::NoPath {
                    origin: o(),
                    base: base.to_string(),
                    tip: tip.to_string(),
                });
            };
            path.push(ji);
            if path.len() > robot.joints.len() {
                return Err(Error::NotATree {
                    origin: o(),
                    message: format!("cycle through link '{cur}'"),
                });
            }
            cur = robot.joints[ji].parent.link.as_str();
        }
        path.reverse();
        Ok(path)
    }
}

/// Each link's collision shapes and hulls, read as the chain is built: the mesh files
/// found and the meshes skipped so far.
struct LinkShapes<'a> {
    tree: &'a Tree<'a>,
    resolver: &'a MeshResolver,
    opts: &'a UrdfOptions,
    mesh_files: Vec<MeshFile>,
    /// (link, mesh reference) of each mesh skipped ([`MissingMeshes::Skip`]).
    skipped: Vec<(String, String)>,
}

impl LinkShapes<'_> {
    /// The primitive shapes of `link` (link frame) and a hull of each of its collision
    /// elements, meshes included; none with `kinematics_only`.
    fn of(&mut self, link: &str) -> Result<(Vec<Shape>, Vec<LinkHull>)> {
        let l = &self.tree.robot.links[self.tree.link_index[link]];
        let mut out = Vec::new();
        let mut hulls = Vec::new();
        if self.opts.kinematics_only {
            return Ok((out, hulls));
        }
        for c in &l.collision {
            let (xyz, rpy) = (c.origin.xyz.0, c.origin.rpy.0);
            if !fin3(xyz) || !fin3(rpy) {
                return Err(Error::MalformedUrdf {
                    origin: self.tree.origin.to_string(),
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
                    match self.mesh_hull(link, filename, scale, &link_from_shape) {
                        Ok(hull) => hulls.push(LinkHull {
                            hull,
                            source: filename.clone(),
                        }),
                        Err(_) if self.opts.missing_meshes == MissingMeshes::Skip => {
                            self.skipped.push((link.to_string(), filename.clone()));
                        }
                        Err(e) => return Err(e),
                    }
                    continue;
                }
            };
            kind.validate().map_err(|m| Error::MalformedUrdf {
                origin: self.tree.origin.to_string(),
                message: format!("link '{link}': collision {m}"),
            })?;
            let shape = Shape {
                link_from_shape,
                kind,
            };
            let hull = shape.enclosing_hull().map_err(|m| Error::MalformedUrdf {
                origin: self.tree.origin.to_string(),
                message: format!("link '{link}': collision {kind:?}: {m}"),
            })?;
            hulls.push(LinkHull {
                hull,
                source: shape.kind.name().to_string(),
            });
            out.push(shape);
        }
        Ok((out, hulls))
    }

    /// The convex hull (link frame) of the mesh `filename` at `scale`, placed by
    /// `link_from_shape`; the file found is listed in `mesh_files`.
    fn mesh_hull(
        &mut self,
        link: &str,
        filename: &str,
        scale: [f64; 3],
        link_from_shape: &Pose,
    ) -> Result<ConvexHull> {
        let fail = |why: String| Error::Mesh {
            origin: self.tree.origin.to_string(),
            link: link.to_string(),
            file: filename.to_string(),
            message: why,
        };
        self.resolver
            .resolve_with_route(filename)
            .map_err(|tried| fail(not_found_message(filename, &tried)))
            .and_then(|(path, route)| {
                self.mesh_files.push(MeshFile {
                    link: link.to_string(),
                    reference: filename.to_string(),
                    path: path.clone(),
                    route,
                });
                let v = read_mesh_vertices(&path, scale)
                    .map_err(|m| fail(format!("{}: {m}", path.display())))?;
                let pts: Vec<[f64; 3]> = v
                    .iter()
                    .map(|p| {
                        let q = link_from_shape * nalgebra::Point3::new(p[0], p[1], p[2]);
                        [q.x, q.y, q.z]
                    })
                    .collect();
                ConvexHull::from_points(&pts).map_err(|m| fail(format!("{}: {m}", path.display())))
            })
    }
}

/// A mimic joint on the chain: (its dof, the joint it follows, multiplier, offset).
type PendingMimic = (usize, String, f64, f64);

/// The chain's dofs and links along `path` (the base link first), each moving joint
/// about its local z axis, and its mimic joints still to couple.
fn walk_chain(
    tree: &Tree<'_>,
    path: &[usize],
    (base, tip): (&str, &str),
    shapes: &mut LinkShapes<'_>,
) -> Result<(Vec<Dof>, Vec<LinkFrame>, Vec<PendingMimic>)> {
    let mut dofs: Vec<Dof> = Vec::new();
    let mut pending_mimics: Vec<PendingMimic> = Vec::new();
    let (base_shapes, hulls) = shapes.of(base)?;
    let mut links: Vec<LinkFrame> = vec![LinkFrame {
        name: base.to_string(),
        moving: None,
        moving_from_link: Pose::identity(),
        on_chain: true,
        parent: None,
        shapes: base_shapes,
        hulls,
    }];
    let mut moving: Option<usize> = None;
    let mut acc = Pose::identity(); // moving_from_current_link
    // validate_tree has checked every joint's origin, axis and limits
    for &ji in path {
        let j = &tree.robot.joints[ji];
        let parent_from_joint = pose_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0);
        let kind = match j.joint_type {
            urdf_rs::JointType::Fixed => None,
            urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                Some(DofKind::Revolute)
            }
            urdf_rs::JointType::Prismatic => Some(DofKind::Prismatic),
            ref other => {
                return Err(Error::UnsupportedJoint {
                    origin: tree.origin.to_string(),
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
                let mut pre = acc * parent_from_joint * Pose::from_parts(Default::default(), align);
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
        let (shapes, hulls) = shapes.of(&j.child.link)?;
        links.push(LinkFrame {
            name: j.child.link.clone(),
            moving,
            moving_from_link: acc,
            on_chain: true,
            parent: Some(links.len() - 1),
            shapes,
            hulls,
        });
    }
    Ok((dofs, links, pending_mimics))
}

/// Add the links hanging off the chain (rigidly, at their zero joint value clamped to
/// its limits) below each of `links`; the warnings about mimic joints among them.
fn hang_off_chain(
    tree: &Tree<'_>,
    dofs: &[Dof],
    links: &mut Vec<LinkFrame>,
    shapes: &mut LinkShapes<'_>,
) -> Result<Vec<String>> {
    let on_chain: std::collections::HashSet<String> =
        links.iter().map(|l| l.name.clone()).collect();
    let mut stack: Vec<usize> = (0..links.len()).collect();
    let mut warnings = Vec::new();
    while let Some(li) = stack.pop() {
        let (pname, pmoving, pacc) = {
            let l = &links[li];
            (l.name.clone(), l.moving, l.moving_from_link)
        };
        for &ji in tree
            .children
            .get(pname.as_str())
            .map(|v| v.as_slice())
            .unwrap_or(&[])
        {
            let j = &tree.robot.joints[ji];
            if on_chain.contains(&j.child.link) {
                continue;
            }
            if let Some(m) = j.mimic.as_ref().filter(|m| {
                j.joint_type != urdf_rs::JointType::Fixed && dofs.iter().any(|d| d.name == m.joint)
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
            let (shapes, hulls) = shapes.of(&j.child.link)?;
            links.push(LinkFrame {
                name: j.child.link.clone(),
                moving: pmoving,
                moving_from_link: p,
                on_chain: false,
                parent: Some(li),
                shapes,
                hulls,
            });
            stack.push(links.len() - 1);
        }
    }
    Ok(warnings)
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

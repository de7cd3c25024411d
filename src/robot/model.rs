//! The robot model: the serial chain between two links of a URDF, in the crate's own types.
//!
//! URDF is read with `urdf-rs` and converted here, at the edge. Every moving joint is
//! re-expressed so that it moves about (or along) its own local z axis: the fixed
//! transforms before it absorb the axis alignment. That makes FK a product of
//! constant poses and `Rz(q)` / `Tz(q)`, with no per-call trigonometry beyond one
//! `sin_cos` per joint.

use std::path::{Path, PathBuf};

use super::urdf_read::check_not_xacro;
pub use super::urdf_read::{is_xacro, read_urdf, read_urdf_text};

use nalgebra::{Unit, Vector3};

use super::geometry::Shape;
use crate::error::{Error, Result};
use crate::geometry::{ConvexHull, MeshResolver, Route};
use crate::math::pose::Pose;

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
pub(super) fn signed_permutation(pose: &mut Pose) -> Option<[(usize, f64); 3]> {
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
    /// Index in [`Chain::links`] of the URDF parent link; `None` for the base.
    pub parent: Option<usize>,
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::pose::pose_xyz_rpy;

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

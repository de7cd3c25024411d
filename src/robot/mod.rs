//! The robot: a serial chain read from URDF, its kinematics and its body points.
//!
//! Model and data are apart (as in Pinocchio): [`Chain`] is immutable and `Sync`;
//! [`ChainData`] is the per-thread scratch that kinematics writes into.

mod body_points;
mod geometry;
mod kinematics;
mod model;
mod self_pairs;
mod spheres;
mod srdf;
mod urdf_chain;
mod urdf_read;

pub mod bundled;

pub use crate::math::pose::{
    MAX_COORDINATE, Pose, check_coordinates, pose_from_matrix, pose_to_matrix, pose_xyz_rpy,
    quat_rotation,
};
pub use body_points::{
    BodyPoint, BodyPointParams, BodyPointSet, ExplicitPoint, FitReport, LinkFit, PointRule,
    RadiusRule,
};
pub use geometry::{Shape, ShapeKind};
pub use kinematics::{ChainData, Frame, Jacobian};
pub use model::{
    Chain, Dof, DofKind, LinkFrame, LinkHull, MeshFile, Mimic, MissingMeshes, UrdfOptions,
    is_xacro, read_urdf, read_urdf_text,
};
pub use self_pairs::{Exclusion, SelfLink, SelfPairs, reference_joints};
pub use spheres::{
    FittedSphere, HullFit, SphereFitParams, cache_dir, fit_hull, fit_hull_cached,
    fit_hull_cached_or_fitted,
};
pub use srdf::{DisabledPair, EndEffector, Group, GroupState, Srdf, srdf_candidates};

//! The robot: a serial chain read from URDF, its kinematics and its body points.
//!
//! Model and data are apart (as in Pinocchio): [`Chain`] is immutable and `Sync`;
//! [`ChainData`] is the per-thread scratch that kinematics writes into.

mod body_points;
mod geometry;
mod kinematics;
mod model;
mod pose;
pub mod trig;

pub use body_points::{
    BodyPoint, BodyPointParams, BodyPointSet, ExplicitPoint, PointRule, RadiusRule,
};
pub use geometry::{Shape, ShapeKind};
pub use kinematics::{ChainData, Jacobian};
pub use model::{Chain, Dof, DofKind, LinkFrame};
pub use pose::{Pose, pose_from_matrix, pose_to_matrix, pose_xyz_rpy};

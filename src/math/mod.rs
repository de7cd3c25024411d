//! The crate's base: poses, fast trigonometry, numbers in SIMD lanes (`Real`,
//! `F64x8`) and the CPU's instruction sets. It imports nothing else of the crate, so
//! every other module may build on it.

pub mod isa;
pub mod pose;
pub mod real;
pub mod trig;

pub use isa::Isa;
pub use pose::{
    MAX_COORDINATE, Pose, check_coordinates, pose_from_matrix, pose_to_matrix, pose_xyz_rpy,
    quat_rotation,
};

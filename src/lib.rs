//! postgrasp: choose robot grasps by what happens after the grasp.
//!
//! See `ARCHITECTURE.md` for the rooms and how data flows through them.

pub mod error;
pub mod geometry;
pub mod grasp;
pub mod robot;

pub use error::{Error, Result};
pub mod batch;
pub mod bench;
pub mod cost;
pub mod ik;
pub mod live;
pub mod math;
pub mod memory;
pub mod numbering;
pub mod progress;
pub mod report;
pub mod rng;
pub mod scene;
pub mod shard;
pub mod sweep;
pub mod tempfiles;
pub mod verdict;

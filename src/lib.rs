//! postgrasp: choose robot grasps by what happens after the grasp.
//!
//! See `ARCHITECTURE.md` for the rooms and how data flows through them.

pub mod error;
pub mod robot;

pub use error::{Error, Result};
pub mod bench;
pub mod ik;
pub mod rng;

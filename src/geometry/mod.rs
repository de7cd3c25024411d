//! Geometry at the edge and the exact narrow phase.
//!
//! External formats (STL, OBJ meshes) and parry3d's shapes are converted here into the
//! crate's own types: [`ConvexHull`] (vertices and outward planes, f64, metres) and
//! [`ObstacleShape`]. parry3d (GJK) answers the exact questions; nothing outside this
//! module sees its types.

mod hull;
mod mesh;
mod narrow;

pub use hull::{ConvexHull, MIN_HULL_THICKNESS};
pub use mesh::{MeshResolver, read_mesh_vertices};
pub use narrow::{MAX_NARROW_PLANES, ObstacleShape, hull_distance, hull_intersects};

//! Geometry at the edge and the exact narrow phase.
//!
//! External formats (STL, OBJ, PLY, COLLADA meshes; `package://` references) and parry3d's shapes are converted here into the
//! crate's own types: [`ConvexHull`] (vertices and outward planes, f64, metres) and
//! [`ObstacleShape`]. parry3d (GJK) answers the exact questions; nothing outside this
//! module sees its types.

mod ball_cloud;
mod collada;
mod decompose;
mod gltf;
mod hull;
mod hull_pair;
mod mesh;
mod mesh_query;
mod narrow;
mod resolve;

pub use ball_cloud::BallCloud;
pub use collada::{Asset, UpAxis, asset as collada_asset, read_collada, to_z_up, up_axis};
pub use decompose::{Decomposition, DecompositionParams, closed_volume, decompose};
pub use hull::{ConvexHull, MIN_HULL_THICKNESS, bounds};
pub use hull_pair::{ball_of, hull_ball, hulls_distance, hulls_intersect, penetration};
pub use mesh::{
    Cloud, MAX_CLOUD_POINTS, MAX_MESH_TRIANGLES, TriMesh, extension, open_buffered, read_cloud,
    read_cloud_normals, read_mesh_vertices, read_regular_file, read_trimesh, regular_file,
};
pub use mesh_query::{ObjectMesh, SurfaceHit};
pub use narrow::{
    ContactWitness, MAX_NARROW_PLANES, ObstacleShape, Surface, contact_witness, hull_distance,
    hull_intersects,
};
pub use resolve::{MeshResolver, Route, Tried, not_found_message};

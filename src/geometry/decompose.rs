//! Concave meshes as obstacles: convex pieces whose union encloses the mesh's surface.
//!
//! parry3d's V-HACD decomposes the mesh (voxelised, split where concave) and each part's
//! hull is taken over the mesh triangles clipped to it. V-HACD alone does not promise to
//! enclose: a voxelised part can miss a sliver of the surface. So every triangle is then
//! checked, and split into four while it is not inside one piece (at most
//! [`DecompositionParams::split_depth`] times); a piece of triangle still outside every
//! piece is added to the piece nearest to it, whose hull grows to hold it. Every
//! triangle, and so every vertex and the whole surface, ends inside the union (checked
//! again at the end). A mesh that is already convex (its volume within 0.5 % of its
//! hull's) is one piece, its hull.

use nalgebra::Vector3;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::transformation::vhacd::{VHACD, VHACDParameters};

use super::ConvexHull;
use super::mesh::TriMesh;

/// Decomposition tunables.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DecompositionParams {
    /// V-HACD voxel grid resolution along the longest axis. Default 64.
    pub resolution: u32,
    /// V-HACD's largest concavity of a part (fraction). Default 0.002 (0.01, V-HACD's
    /// own default, leaves 40 % excess volume on thin boards).
    pub concavity: f64,
    /// Most pieces. Default 64.
    pub max_pieces: u32,
    /// Times an uncovered triangle is split before its leftovers grow a piece. Default 6.
    pub split_depth: u32,
}

impl Default for DecompositionParams {
    fn default() -> Self {
        Self {
            resolution: 64,
            concavity: 0.002,
            max_pieces: 64,
            split_depth: 6,
        }
    }
}

/// Convex pieces and what they cost.
#[derive(Debug, Clone, PartialEq)]
pub struct Decomposition {
    /// Each piece's hull vertices (m, the mesh's frame).
    pub pieces: Vec<Vec<[f64; 3]>>,
    /// The mesh's volume (m^3) when it is closed (the divergence theorem), else `None`.
    pub mesh_volume: Option<f64>,
    /// The pieces' volumes summed (m^3): at least the union's.
    pub pieces_volume: f64,
    /// Triangle pieces that had to grow a hull to be enclosed.
    pub grown: usize,
}

impl Decomposition {
    /// `pieces_volume / mesh_volume - 1`: an upper bound on the excess volume of the
    /// union (overlaps counted twice), when the mesh is closed.
    pub fn excess(&self) -> Option<f64> {
        self.mesh_volume
            .filter(|v| *v > 0.0)
            .map(|v| self.pieces_volume / v - 1.0)
    }
}

/// Inside a hull, to this much (m).
const SLACK: f64 = 1e-9;

/// The volume (m^3) of a closed triangle mesh (signed tetrahedra), `None` when some edge
/// is not shared by exactly two triangles.
pub fn closed_volume(vertices: &[[f64; 3]], triangles: &[[u32; 3]]) -> Option<f64> {
    let mut edges = std::collections::HashMap::<(u32, u32), i32>::new();
    for t in triangles {
        for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
            *edges.entry((a.min(b), a.max(b))).or_insert(0) += 1;
        }
    }
    if edges.values().any(|c| *c != 2) {
        return None;
    }
    let v = |i: u32| Vector3::from(vertices[i as usize]);
    let vol: f64 = triangles
        .iter()
        .map(|t| v(t[0]).dot(&v(t[1]).cross(&v(t[2]))) / 6.0)
        .sum();
    Some(vol.abs())
}

fn hull_volume(h: &ConvexHull) -> f64 {
    closed_volume(
        &h.vertices
            .iter()
            .map(|v| [v.x, v.y, v.z])
            .collect::<Vec<_>>(),
        &h.triangles,
    )
    .unwrap_or(0.0)
}

fn inside(h: &ConvexHull, p: &Vector3<f64>) -> bool {
    h.depth(p) >= -SLACK
}

/// Decompose `mesh` into convex pieces whose union encloses it.
pub fn decompose(mesh: &TriMesh, p: &DecompositionParams) -> Result<Decomposition, String> {
    let whole = ConvexHull::from_points(&mesh.vertices)?;
    let mesh_volume = closed_volume(&mesh.vertices, &mesh.triangles);
    if mesh_volume.is_some_and(|v| v >= 0.995 * hull_volume(&whole)) {
        return Ok(Decomposition {
            pieces_volume: hull_volume(&whole),
            pieces: vec![whole.vertices.iter().map(|v| [v.x, v.y, v.z]).collect()],
            mesh_volume,
            grown: 0,
        });
    }
    let points: Vec<PVec> = mesh
        .vertices
        .iter()
        .map(|v| PVec::new(v[0], v[1], v[2]))
        .collect();
    let params = VHACDParameters {
        resolution: p.resolution,
        concavity: p.concavity,
        max_convex_hulls: p.max_pieces,
        ..Default::default()
    };
    let parts = VHACD::decompose(&params, &points, &mesh.triangles, true)
        .compute_exact_convex_hulls(&points, &mesh.triangles);
    let mut sets: Vec<Vec<[f64; 3]>> = parts
        .into_iter()
        .map(|(v, _)| v.iter().map(|q| [q.x, q.y, q.z]).collect::<Vec<_>>())
        .filter(|v| ConvexHull::from_points(v).is_ok())
        .collect();
    if sets.is_empty() {
        sets.push(mesh.vertices.clone());
    }
    let mut hulls: Vec<ConvexHull> = sets
        .iter()
        .map(|s| ConvexHull::from_points(s))
        .collect::<Result<_, _>>()?;
    // every triangle inside one piece, split where it is not; leftovers grow a piece
    let mut grown = 0;
    let mut stack: Vec<([Vector3<f64>; 3], u32)> = Vec::new();
    let mut dirty = vec![false; hulls.len()];
    for t in &mesh.triangles {
        stack.push((t.map(|i| Vector3::from(mesh.vertices[i as usize])), 0));
        while let Some((tri, depth)) = stack.pop() {
            if hulls.iter().any(|h| tri.iter().all(|c| inside(h, c))) {
                continue;
            }
            if depth < p.split_depth {
                let m = [
                    (tri[0] + tri[1]) * 0.5,
                    (tri[1] + tri[2]) * 0.5,
                    (tri[2] + tri[0]) * 0.5,
                ];
                for s in [
                    [tri[0], m[0], m[2]],
                    [m[0], tri[1], m[1]],
                    [m[2], m[1], tri[2]],
                    [m[0], m[1], m[2]],
                ] {
                    stack.push((s, depth + 1));
                }
                continue;
            }
            let centroid = (tri[0] + tri[1] + tri[2]) / 3.0;
            let nearest = (0..hulls.len())
                .max_by(|a, b| {
                    hulls[*a]
                        .depth(&centroid)
                        .total_cmp(&hulls[*b].depth(&centroid))
                })
                .unwrap_or(0);
            sets[nearest].extend(tri.iter().map(|c| [c.x, c.y, c.z]));
            dirty[nearest] = true;
            grown += 1;
        }
        // grow now, so later triangles see the larger hulls
        for (i, d) in dirty.iter_mut().enumerate() {
            if *d {
                hulls[i] = ConvexHull::from_points(&sets[i])?;
                *d = false;
            }
        }
    }
    // what is promised, checked: every vertex inside some piece
    if let Some(v) = mesh
        .vertices
        .iter()
        .map(|v| Vector3::from(*v))
        .find(|v| !hulls.iter().any(|h| inside(h, v)))
    {
        return Err(format!(
            "the decomposition leaves vertex {:?} outside every piece",
            [v.x, v.y, v.z]
        ));
    }
    Ok(Decomposition {
        pieces_volume: hulls.iter().map(hull_volume).sum(),
        pieces: hulls
            .iter()
            .map(|h| h.vertices.iter().map(|v| [v.x, v.y, v.z]).collect())
            .collect(),
        mesh_volume,
        grown,
    })
}

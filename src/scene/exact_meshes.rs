//! The meshes that mesh obstacles (and the mesh links of URDF environments) were
//! decomposed from, read again and posed in the world, and the clouds that cloud
//! obstacles were boxed from, as balls: the narrow phase decides a contact with one of
//! their pieces on the mesh or the balls themselves.

use std::sync::Arc;

use super::{MeshSource, Obstacle};
use crate::geometry::{BallCloud, ObjectMesh, TriMesh, closed_volume, read_trimesh};

/// Most connected parts one mesh is split into for the inside test; a mesh of more is
/// kept whole (its inside told by the parity of crossings over all of it).
pub const MAX_MESH_PARTS: usize = 256;

/// One connected part of a mesh (triangles sharing vertices), world frame.
#[derive(Clone)]
pub struct MeshPart {
    /// Its triangles, with a BVH.
    pub mesh: Arc<ObjectMesh>,
    /// Every edge shared by two triangles: a solid, whose inside counts as contact.
    /// An open part (a tray, a sheet) is only its surface.
    pub closed: bool,
}

/// A mesh obstacle as it is (world frame), and the obstacle pieces it became.
#[derive(Clone)]
pub struct ExactMesh {
    /// The mesh's file, for messages.
    pub file: std::path::PathBuf,
    /// Its connected parts: a shelf of seven boards is seven solids, whose union the
    /// parity of crossings over the whole mesh would miscount where they touch.
    pub parts: Vec<MeshPart>,
    /// Indices into the scene's obstacles of its pieces.
    pub pieces: Vec<usize>,
}

/// A point-cloud obstacle as it is (world frame): each point a ball of radius
/// `CLOUD_BALL` times the voxel, and the obstacle pieces (boxes) it became.
#[derive(Clone, Debug)]
pub struct ExactCloud {
    /// Its points as balls.
    pub balls: Arc<BallCloud>,
    /// Indices into the scene's obstacles of its pieces.
    pub pieces: Vec<usize>,
}

impl ExactMesh {
    /// Triangles over all parts.
    pub fn triangles(&self) -> usize {
        self.parts.iter().map(|p| p.mesh.triangles()).sum()
    }

    /// The largest extent (m) of its bounding box in the world.
    pub fn extent(&self) -> f64 {
        let (mut lo, mut hi) = (
            nalgebra::Vector3::repeat(f64::INFINITY),
            nalgebra::Vector3::repeat(f64::NEG_INFINITY),
        );
        for p in &self.parts {
            let (a, b) = p.mesh.aabb();
            lo = lo.inf(&a);
            hi = hi.sup(&b);
        }
        (hi - lo).max()
    }

    /// Every part closed.
    pub fn closed(&self) -> bool {
        self.parts.iter().all(|p| p.closed)
    }
}

impl std::fmt::Debug for ExactMesh {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ExactMesh")
            .field("file", &self.file)
            .field("parts", &self.parts.len())
            .field("triangles", &self.triangles())
            .field("pieces", &self.pieces.len())
            .finish()
    }
}

/// The connected parts of `m` (triangles joined by shared vertices), at most
/// [`MAX_MESH_PARTS`] (else the whole mesh as one).
fn parts_of(m: &TriMesh) -> Vec<TriMesh> {
    let n = m.vertices.len();
    let mut root: Vec<usize> = (0..n).collect();
    fn find(root: &mut [usize], mut i: usize) -> usize {
        while root[i] != i {
            root[i] = root[root[i]];
            i = root[i];
        }
        i
    }
    for t in &m.triangles {
        let a = find(&mut root, t[0] as usize);
        for &v in &t[1..] {
            let b = find(&mut root, v as usize);
            root[b] = a;
        }
    }
    let mut part_of = std::collections::HashMap::new();
    let mut parts: Vec<TriMesh> = Vec::new();
    let mut index: Vec<(usize, u32)> = vec![(usize::MAX, 0); n];
    for t in &m.triangles {
        let r = find(&mut root, t[0] as usize);
        let k = *part_of.entry(r).or_insert_with(|| {
            parts.push(TriMesh {
                vertices: Vec::new(),
                triangles: Vec::new(),
            });
            parts.len() - 1
        });
        if parts.len() > MAX_MESH_PARTS {
            return vec![m.clone()];
        }
        let tri = t.map(|v| {
            let v = v as usize;
            if index[v].0 != k {
                index[v] = (k, parts[k].vertices.len() as u32);
                parts[k].vertices.push(m.vertices[v]);
            }
            index[v].1
        });
        parts[k].triangles.push(tri);
    }
    parts
}

/// A hint when something of largest extent `extent` (m) is far from any size it can
/// have: beyond `most` m (likely millimetres: `scale = 0.001`) or below 5 mm. `what`
/// names it ("mesh obstacle 'shelf' ('shelf.obj')").
pub fn size_hint(what: &str, extent: f64, most: f64) -> Option<String> {
    if extent > most {
        Some(format!(
            "{what} is {extent:.1} m across: is it in millimetres? (scale = 0.001)"
        ))
    } else if extent < 0.005 {
        Some(format!(
            "{what} is {:.2} mm across: is its scale right?",
            extent * 1e3
        ))
    } else {
        None
    }
}

/// The connected parts of `m` with their BVHs, each closed or not; a part without
/// area (a stray degenerate triangle) touches nothing and is left out.
pub(in crate::scene) fn mesh_parts(m: &TriMesh) -> Vec<MeshPart> {
    parts_of(m)
        .iter()
        .filter_map(|p| {
            ObjectMesh::new(p).ok().map(|mesh| MeshPart {
                closed: closed_volume(&p.vertices, &p.triangles).is_some(),
                mesh: Arc::new(mesh),
            })
        })
        .collect()
}

/// Each of `sources` read, scaled and posed in the world, split into its connected
/// parts, with the indices of its pieces among `obstacles`.
pub(super) fn exact_meshes(
    sources: &[MeshSource],
    obstacles: &[Obstacle],
) -> Result<Vec<ExactMesh>, String> {
    sources
        .iter()
        .map(|s| {
            let mut m =
                read_trimesh(&s.file, 1.0).map_err(|e| format!("'{}': {e}", s.file.display()))?;
            let w = s.world_from_mesh;
            for v in &mut m.vertices {
                let p = [v[0] * s.scale[0], v[1] * s.scale[1], v[2] * s.scale[2]];
                *v = std::array::from_fn(|r| {
                    w[r][0] * p[0] + w[r][1] * p[1] + w[r][2] * p[2] + w[r][3]
                });
            }
            let parts = mesh_parts(&m);
            if parts.is_empty() {
                return Err(format!("'{}': the mesh has no area", s.file.display()));
            }
            let pieces = obstacles
                .iter()
                .enumerate()
                .filter(|(_, o)| s.pieces.contains(&o.name))
                .map(|(i, _)| i)
                .collect();
            Ok(ExactMesh {
                file: s.file.clone(),
                parts,
                pieces,
            })
        })
        .collect()
}

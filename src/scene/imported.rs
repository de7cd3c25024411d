//! Obstacles from files: meshes (decomposed into convex pieces that enclose them),
//! point clouds (occupied voxels merged into boxes) and URDF environments (every link's
//! collision geometry at the zero configuration). Each becomes convex pieces in its own
//! frame, posed by the scene.

use std::path::{Path, PathBuf};

use nalgebra::{Point3, Rotation3, Translation3, Vector3};

use super::obstacles::box_planes;
use crate::geometry::{ConvexHull, Decomposition, DecompositionParams, TriMesh};
use crate::robot::Pose;

/// One convex piece of an imported obstacle.
#[derive(Debug, Clone)]
pub struct Piece {
    /// `group`, or `group#k` when the group has several pieces (`kitchen/link#k` for an
    /// environment).
    pub name: String,
    /// Planes in the group's frame.
    pub local_planes: Vec<[f64; 4]>,
    /// The smallest width across the piece (m).
    pub min_dimension: f64,
}

/// What decomposing one mesh gave, for `check` and the README.
#[derive(Debug, Clone, serde::Serialize)]
pub struct DecompositionReport {
    /// The obstacle (or `env/link`) the mesh makes.
    pub name: String,
    pub file: PathBuf,
    pub triangles: usize,
    pub pieces: usize,
    /// m^3, when the mesh is closed.
    pub mesh_volume: Option<f64>,
    /// The pieces' volumes summed (m^3).
    pub pieces_volume: f64,
    /// `pieces_volume / mesh_volume - 1` (an upper bound on the union's excess).
    pub excess: Option<f64>,
    /// Loaded from the cache rather than decomposed.
    pub cached: bool,
    /// Seconds the decomposition took (0 from the cache).
    pub seconds: f64,
}

/// Each piece's vertices.
type Pieces = Vec<Vec<[f64; 3]>>;

/// One mesh of an environment link: its pieces' range among the link's hulls, their
/// vertices, and the file, scale and `root_from_mesh` it came from.
type LinkMesh = (std::ops::Range<usize>, Pieces, PathBuf, [f64; 3], Pose);

/// A mesh an obstacle was decomposed from, for replaying verdicts on the exact mesh.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct MeshSource {
    /// The mesh file.
    pub file: PathBuf,
    /// Per-axis scale applied to its vertices.
    pub scale: [f64; 3],
    /// `world_from_mesh` as a row-major 4 x 4 matrix.
    pub world_from_mesh: [[f64; 4]; 4],
    /// The obstacle pieces it became.
    pub pieces: Vec<String>,
}

/// A pose as a row-major 4 x 4 matrix.
pub fn matrix(p: &Pose) -> [[f64; 4]; 4] {
    let m = p.to_homogeneous();
    std::array::from_fn(|r| std::array::from_fn(|c| m[(r, c)]))
}

/// Most boxes one point cloud may become.
pub const MAX_CLOUD_BOXES: usize = 1024;

/// Pieces named after `group`.
fn name_pieces(group: &str, hulls: Vec<ConvexHull>) -> Vec<Piece> {
    let n = hulls.len();
    hulls
        .into_iter()
        .enumerate()
        .map(|(k, h)| Piece {
            name: if n == 1 {
                group.to_string()
            } else {
                format!("{group}#{k}")
            },
            min_dimension: h.thickness,
            local_planes: h.planes,
        })
        .collect()
}

/// FNV-1a's start.
pub(in crate::scene) const FNV_START: u64 = 0xcbf29ce484222325;

/// FNV-1a of `bytes`, continuing from `h` ([`FNV_START`] to begin).
pub(in crate::scene) fn fnv1a(mut h: u64, bytes: &[u8]) -> u64 {
    for b in bytes {
        h ^= *b as u64;
        h = h.wrapping_mul(0x100000001b3);
    }
    h
}

/// FNV-1a of the bytes and the parameters: the decomposition's cache key.
fn key(bytes: &[u8], scale: [f64; 3], p: &DecompositionParams) -> u64 {
    let mut h = fnv1a(fnv1a(FNV_START, b"decompose-v1"), bytes);
    for v in scale
        .iter()
        .chain([p.concavity].iter())
        .map(|v| v.to_bits())
        .chain([
            p.resolution as u64,
            p.max_pieces as u64,
            p.split_depth as u64,
        ])
    {
        h = fnv1a(h, &v.to_le_bytes());
    }
    h
}

/// The decomposition of the mesh in `file` (scaled per axis), from the cache when the
/// same bytes and parameters were decomposed before.
pub fn decompose_file(
    file: &Path,
    scale: [f64; 3],
    p: &DecompositionParams,
) -> Result<(Decomposition, usize, bool), String> {
    let bytes = crate::geometry::read_regular_file(file)?;
    let k = key(&bytes, scale, p);
    let cache = crate::robot::cache_dir().map(|d| d.join(format!("decompose-{k:016x}.json")));
    let mut mesh: TriMesh = crate::geometry::read_trimesh(file, 1.0)?;
    for v in &mut mesh.vertices {
        for a in 0..3 {
            v[a] *= scale[a];
        }
    }
    let triangles = mesh.triangles.len();
    if let Some(c) = &cache
        && let Ok(text) = std::fs::read_to_string(c)
        && let Ok((pieces, mesh_volume, pieces_volume, grown)) =
            serde_json::from_str::<(Vec<Vec<[f64; 3]>>, Option<f64>, f64, usize)>(&text)
    {
        return Ok((
            Decomposition {
                pieces,
                mesh_volume,
                pieces_volume,
                grown,
            },
            triangles,
            true,
        ));
    }
    // a first run on this mesh: a spinner while V-HACD works, where stderr is a terminal
    let spinner = crate::progress::spinner(format!(
        "decomposing '{}' ({triangles} triangles; a first run on this mesh, kept for the next)",
        file.display()
    ));
    let d = crate::geometry::decompose(&mesh, p);
    if let Some(b) = spinner {
        b.finish_and_clear();
    }
    let d = d?;
    if let Some(c) = &cache {
        // best effort: a cache that cannot be written costs time, not results
        let _ = std::fs::create_dir_all(c.parent().unwrap_or(Path::new(".")));
        let held =
            crate::tempfiles::TempPath::new(c.with_extension(format!("tmp{}", std::process::id())));
        let tmp = held.path();
        if let Ok(text) =
            serde_json::to_string(&(&d.pieces, d.mesh_volume, d.pieces_volume, d.grown))
            && std::fs::write(tmp, text).is_ok()
        {
            let _ = std::fs::rename(tmp, c);
        }
    }
    Ok((d, triangles, false))
}

/// A mesh obstacle: its pieces (planes in the mesh's frame, scaled) and the report.
pub fn mesh_pieces(
    group: &str,
    file: &Path,
    scale: [f64; 3],
    p: &DecompositionParams,
) -> Result<(Vec<Piece>, DecompositionReport), String> {
    let started = std::time::Instant::now();
    let (d, triangles, cached) = decompose_file(file, scale, p)?;
    let seconds = if cached {
        0.0
    } else {
        started.elapsed().as_secs_f64()
    };
    let hulls: Vec<ConvexHull> = d
        .pieces
        .iter()
        .enumerate()
        .map(|(k, v)| ConvexHull::from_points(v).map_err(|m| format!("piece {k}: {m}")))
        .collect::<Result<_, _>>()?;
    if let Some((k, h)) = hulls
        .iter()
        .enumerate()
        .find(|(_, h)| h.planes.len() > crate::geometry::MAX_NARROW_PLANES)
    {
        return Err(format!(
            "piece {k} has {} faces, more than the {} an obstacle takes (decompose more finely)",
            h.planes.len(),
            crate::geometry::MAX_NARROW_PLANES
        ));
    }
    let report = DecompositionReport {
        name: group.to_string(),
        file: file.to_path_buf(),
        triangles,
        pieces: hulls.len(),
        mesh_volume: d.mesh_volume,
        pieces_volume: d.pieces_volume,
        excess: d.excess(),
        cached,
        seconds,
    };
    let mut pieces = name_pieces(group, hulls);
    unsliver(&mut pieces, &d.pieces, p);
    Ok((pieces, report))
}

/// The sampling rule's size of a decomposed mesh's pieces: slivers thinner than one
/// V-HACD voxel are cuts through a thicker solid, so each piece counts as at least the
/// thinnest piece that is not a sliver.
fn unsliver(pieces: &mut [Piece], vertices: &[Vec<[f64; 3]>], p: &DecompositionParams) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for v in vertices.iter().flatten() {
        for a in 0..3 {
            lo[a] = lo[a].min(v[a]);
            hi[a] = hi[a].max(v[a]);
        }
    }
    let extent = (0..3).map(|a| hi[a] - lo[a]).fold(0.0f64, f64::max);
    let voxel = extent / p.resolution.max(1) as f64;
    let thinnest = pieces
        .iter()
        .map(|x| x.min_dimension)
        .filter(|t| *t >= voxel)
        .fold(f64::INFINITY, f64::min);
    if thinnest.is_finite() {
        for piece in pieces.iter_mut() {
            piece.min_dimension = piece.min_dimension.max(thinnest);
        }
    }
}

/// The radius of the ball each point of a cloud obstacle stands for, as a share of
/// the voxel: points one voxel apart make a closed surface.
pub const CLOUD_BALL: f64 = 0.5;

/// A point cloud as boxes: the voxels (edge `voxel`, m) that hold a point, merged
/// greedily (runs along x, then rows along y, then slabs along z) into boxes, each
/// grown by the points' ball radius (`CLOUD_BALL * voxel`), so that it holds the ball
/// of every point in its voxels. A box's `min_dimension` is a ball's diameter: what
/// the balls of one box make can be as thin as one ball.
pub fn cloud_pieces(group: &str, points: &[[f64; 3]], voxel: f64) -> Result<Vec<Piece>, String> {
    if !(voxel.is_finite() && voxel >= crate::geometry::MIN_HULL_THICKNESS) {
        return Err(format!(
            "voxel {voxel} must be a finite size of at least {} m",
            crate::geometry::MIN_HULL_THICKNESS
        ));
    }
    let cell = |v: f64| (v / voxel).floor();
    let mut lo = [f64::INFINITY; 3];
    for p in points {
        for a in 0..3 {
            lo[a] = lo[a].min(cell(p[a]));
        }
    }
    let mut occupied = std::collections::HashSet::<[i64; 3]>::new();
    for p in points {
        let c = [0, 1, 2].map(|a| (cell(p[a]) - lo[a]) as i64);
        if c.iter().any(|v| *v > 1 << 20) {
            return Err(format!(
                "the cloud spans more than 2^20 voxels of {voxel} m along an axis: use a larger voxel"
            ));
        }
        occupied.insert(c);
    }
    let mut cells: Vec<[i64; 3]> = occupied.iter().copied().collect();
    cells.sort_by_key(|c| (c[2], c[1], c[0]));
    let mut taken = std::collections::HashSet::<[i64; 3]>::new();
    let free = |c: [i64; 3], taken: &std::collections::HashSet<[i64; 3]>| {
        occupied.contains(&c) && !taken.contains(&c)
    };
    let mut boxes: Vec<([i64; 3], [i64; 3])> = Vec::new();
    for c in cells {
        if taken.contains(&c) {
            continue;
        }
        let mut hi = c;
        while free([hi[0] + 1, c[1], c[2]], &taken) {
            hi[0] += 1;
        }
        'y: loop {
            for x in c[0]..=hi[0] {
                if !free([x, hi[1] + 1, c[2]], &taken) {
                    break 'y;
                }
            }
            hi[1] += 1;
        }
        'z: loop {
            for y in c[1]..=hi[1] {
                for x in c[0]..=hi[0] {
                    if !free([x, y, hi[2] + 1], &taken) {
                        break 'z;
                    }
                }
            }
            hi[2] += 1;
        }
        for z in c[2]..=hi[2] {
            for y in c[1]..=hi[1] {
                for x in c[0]..=hi[0] {
                    taken.insert([x, y, z]);
                }
            }
        }
        boxes.push((c, hi));
        if boxes.len() > MAX_CLOUD_BOXES {
            return Err(format!(
                "the cloud needs more than {MAX_CLOUD_BOXES} boxes at voxel {voxel} m: use a larger voxel"
            ));
        }
    }
    let hulls: Vec<(Vec<[f64; 4]>, f64)> = boxes
        .iter()
        .map(|(a, b)| {
            let grow = CLOUD_BALL * voxel;
            let min = [0, 1, 2].map(|i| (a[i] as f64 + lo[i]) * voxel - grow);
            let max = [0, 1, 2].map(|i| (b[i] as f64 + 1.0 + lo[i]) * voxel + grow);
            let centre = [0, 1, 2].map(|i| 0.5 * (min[i] + max[i]));
            let size = [0, 1, 2].map(|i| max[i] - min[i]);
            (box_planes(centre, size, &Rotation3::identity()), 2.0 * grow)
        })
        .collect();
    let n = hulls.len();
    Ok(hulls
        .into_iter()
        .enumerate()
        .map(|(k, (planes, w))| Piece {
            name: if n == 1 {
                group.to_string()
            } else {
                format!("{group}#{k}")
            },
            local_planes: planes,
            min_dimension: w,
        })
        .collect())
}

/// An environment's pieces, its decompositions, and each mesh's source with its
/// `root_from_mesh`.
pub type Environment = (
    Vec<Piece>,
    Vec<DecompositionReport>,
    Vec<(MeshSource, Pose)>,
);

/// A URDF environment: every link's collision geometry at the zero configuration, in
/// the URDF root's frame. Boxes exactly, cylinders, spheres and capsules as enclosing
/// polytopes, meshes decomposed as mesh obstacles are. Pieces are named
/// `group/link` (`group/link#k` where a link has several).
pub fn urdf_pieces(
    group: &str,
    file: &Path,
    package_paths: &[PathBuf],
    p: &DecompositionParams,
) -> Result<Environment, String> {
    let robot = urdf_rs::read_file(file).map_err(|e| format!("not a readable URDF: {e}"))?;
    // poses at the zero configuration, from the root down
    let mut root_from_link = std::collections::HashMap::<String, Pose>::new();
    let children: std::collections::HashSet<&str> =
        robot.joints.iter().map(|j| j.child.link.as_str()).collect();
    for l in &robot.links {
        if !children.contains(l.name.as_str()) {
            root_from_link.insert(l.name.clone(), Pose::identity());
        }
    }
    if root_from_link.is_empty() && !robot.links.is_empty() {
        return Err("no root link (every link is some joint's child)".into());
    }
    let origin = |o: &urdf_rs::Pose| {
        Pose::from_parts(
            Translation3::new(o.xyz[0], o.xyz[1], o.xyz[2]),
            Rotation3::from_euler_angles(o.rpy[0], o.rpy[1], o.rpy[2]),
        )
    };
    for _ in 0..robot.joints.len() {
        let mut grew = false;
        for j in &robot.joints {
            if root_from_link.contains_key(&j.child.link) {
                continue;
            }
            if let Some(parent) = root_from_link.get(&j.parent.link).copied() {
                root_from_link.insert(j.child.link.clone(), parent * origin(&j.origin));
                grew = true;
            }
        }
        if !grew {
            break;
        }
    }
    let resolver = crate::geometry::MeshResolver::new(
        file.parent().unwrap_or(Path::new(".")),
        package_paths.to_vec(),
    );
    let mut pieces = Vec::new();
    let mut reports = Vec::new();
    // per mesh: its source (pieces named below) and root_from_mesh
    let mut sources: Vec<(MeshSource, Pose)> = Vec::new();
    for l in &robot.links {
        let Some(link_pose) = root_from_link.get(&l.name) else {
            return Err(format!("link '{}' is not connected to the root", l.name));
        };
        let mut hulls: Vec<ConvexHull> = Vec::new();
        // per mesh: its pieces' range among the link's hulls, their vertices, and the
        // file, scale and root_from_mesh it came from
        let mut meshes: Vec<LinkMesh> = Vec::new();
        let lname = format!("{group}/{}", l.name);
        for (ci, c) in l.collision.iter().enumerate() {
            let root_from_shape = *link_pose * origin(&c.origin);
            let at = |k: crate::robot::ShapeKind| {
                // a negative size is an error, as in a scene box (not its absolute value)
                k.validate()
                    .map_err(|m| format!("link '{}' collision {ci}: {m}", l.name))?;
                crate::robot::Shape {
                    link_from_shape: root_from_shape,
                    kind: k,
                }
                .enclosing_obstacle_hull()
                .map_err(|m| format!("link '{}' collision {ci}: {m}", l.name))
            };
            use urdf_rs::Geometry as G;
            match &c.geometry {
                G::Box { size } => hulls.push(at(crate::robot::ShapeKind::Box { size: size.0 })?),
                G::Cylinder { radius, length } => {
                    hulls.push(at(crate::robot::ShapeKind::Cylinder {
                        radius: *radius,
                        length: *length,
                    })?)
                }
                G::Capsule { radius, length } => {
                    hulls.push(at(crate::robot::ShapeKind::Capsule {
                        radius: *radius,
                        length: *length,
                    })?)
                }
                G::Sphere { radius } => {
                    hulls.push(at(crate::robot::ShapeKind::Sphere { radius: *radius })?)
                }
                G::Mesh { filename, scale } => {
                    let path = resolver.resolve(filename).map_err(|tried| {
                        format!(
                            "link '{}': mesh '{filename}' {}",
                            l.name,
                            crate::geometry::not_found_message(filename, &tried)
                        )
                    })?;
                    let s = scale.map(|s| s.0).unwrap_or([1.0; 3]);
                    let started = std::time::Instant::now();
                    let (d, triangles, cached) = decompose_file(&path, s, p)
                        .map_err(|m| format!("link '{}': '{}': {m}", l.name, path.display()))?;
                    let seconds = if cached {
                        0.0
                    } else {
                        started.elapsed().as_secs_f64()
                    };
                    let first_mesh_hull = hulls.len();
                    for (k, v) in d.pieces.iter().enumerate() {
                        let posed: Vec<[f64; 3]> = v
                            .iter()
                            .map(|q| {
                                let w = root_from_shape * Point3::from(Vector3::from(*q));
                                [w.x, w.y, w.z]
                            })
                            .collect();
                        hulls.push(
                            ConvexHull::from_points(&posed)
                                .map_err(|m| format!("link '{}' mesh piece {k}: {m}", l.name))?,
                        );
                    }
                    meshes.push((
                        first_mesh_hull..hulls.len(),
                        d.pieces.clone(),
                        path.clone(),
                        s,
                        root_from_shape,
                    ));
                    reports.push(DecompositionReport {
                        name: lname.clone(),
                        file: path,
                        triangles,
                        pieces: d.pieces.len(),
                        mesh_volume: d.mesh_volume,
                        pieces_volume: d.pieces_volume,
                        excess: d.excess(),
                        cached,
                        seconds,
                    });
                }
            }
        }
        let mut named = name_pieces(&lname, hulls);
        for (range, v, f, sc, root_from_mesh) in meshes {
            unsliver(&mut named[range.clone()], &v, p);
            sources.push((
                MeshSource {
                    file: std::fs::canonicalize(&f).unwrap_or(f),
                    scale: sc,
                    world_from_mesh: matrix(&root_from_mesh),
                    pieces: named[range].iter().map(|x| x.name.clone()).collect(),
                },
                root_from_mesh,
            ));
        }
        pieces.extend(named);
    }
    if pieces.is_empty() {
        return Err("no link has collision geometry".into());
    }
    Ok((pieces, reports, sources))
}

//! The object to grasp, read from a mesh (OBJ, STL, PLY with faces) or a point cloud
//! (PLY without faces, PCD, XYZ). A cloud without normals gets them by PCA over its
//! nearest neighbours (kiddo's k-d tree), oriented away from the cloud's centroid.

use std::num::NonZero;
use std::path::{Path, PathBuf};

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Matrix3, Vector3};

use crate::error::{Error, Result};
use crate::geometry::{ObjectMesh, read_cloud_normals, read_trimesh};

/// Neighbours used to estimate a cloud normal (the point itself included).
pub const NORMAL_NEIGHBOURS: usize = 12;

/// A point cloud with unit outward normals and a k-d tree over its points.
pub struct ObjectCloud {
    pub points: Vec<Vector3<f64>>,
    pub normals: Vec<Vector3<f64>>,
    /// True when the normals were estimated (the file had none).
    pub estimated_normals: bool,
    /// Median distance from a point to its nearest neighbour (m).
    pub spacing: f64,
    tree: ImmutableKdTree<f64, 3>,
}

impl ObjectCloud {
    /// Build from points and optional normals (unit).
    pub fn new(
        points: Vec<[f64; 3]>,
        normals: Option<Vec<[f64; 3]>>,
    ) -> Result<ObjectCloud, String> {
        if points.len() < NORMAL_NEIGHBOURS {
            return Err(format!(
                "{} points: a cloud to grasp needs at least {NORMAL_NEIGHBOURS}",
                points.len()
            ));
        }
        let tree = ImmutableKdTree::<f64, 3>::new_from_slice(&points)
            .map_err(|e| format!("cannot index the cloud: {e:?}"))?;
        let pts: Vec<Vector3<f64>> = points.iter().map(|p| Vector3::from(*p)).collect();
        let k = NonZero::new(NORMAL_NEIGHBOURS).unwrap_or(NonZero::<usize>::MIN);
        let near = |p: &[f64; 3]| -> Vec<usize> {
            tree.query(p)
                .nearest_n::<SquaredEuclidean<f64>>(k)
                .execute()
                .into_iter()
                .map(|r| r.item as usize)
                .collect()
        };
        let mut nn: Vec<f64> = points
            .iter()
            .map(|p| {
                let r = tree
                    .query(p)
                    .nearest_n::<SquaredEuclidean<f64>>(NonZero::new(2).unwrap_or(k))
                    .execute();
                r.get(1).map_or(0.0, |x| x.distance.sqrt())
            })
            .collect();
        nn.sort_by(f64::total_cmp);
        let spacing = nn[nn.len() / 2];
        let (normals, estimated) = match normals {
            Some(n) => (n.iter().map(|v| Vector3::from(*v)).collect(), false),
            None => {
                let centroid = pts.iter().sum::<Vector3<f64>>() / pts.len() as f64;
                let ns: Vec<Vector3<f64>> = points
                    .iter()
                    .enumerate()
                    .map(|(i, p)| {
                        let idx = near(p);
                        let mean =
                            idx.iter().map(|&j| pts[j]).sum::<Vector3<f64>>() / idx.len() as f64;
                        let mut cov = Matrix3::zeros();
                        for &j in &idx {
                            let d = pts[j] - mean;
                            cov += d * d.transpose();
                        }
                        let eig = cov.symmetric_eigen();
                        let (mut k_min, mut v_min) = (0, f64::INFINITY);
                        for (k, v) in eig.eigenvalues.iter().enumerate() {
                            if *v < v_min {
                                (k_min, v_min) = (k, *v);
                            }
                        }
                        let mut n: Vector3<f64> = eig.eigenvectors.column(k_min).into_owned();
                        if n.norm() < 1e-12 || !n.iter().all(|x| x.is_finite()) {
                            n = (pts[i] - centroid).normalize();
                        }
                        if n.dot(&(pts[i] - centroid)) < 0.0 {
                            n = -n;
                        }
                        n.normalize()
                    })
                    .collect();
                (ns, true)
            }
        };
        Ok(ObjectCloud {
            points: pts,
            normals,
            estimated_normals: estimated,
            spacing,
            tree,
        })
    }

    /// Indices of the points within `radius` of `centre` (m).
    pub fn within(&self, centre: &Vector3<f64>, radius: f64) -> Vec<usize> {
        self.tree
            .query(&[centre.x, centre.y, centre.z])
            .within::<SquaredEuclidean<f64>>(radius * radius)
            .unsorted()
            .execute()
            .into_iter()
            .map(|r| r.item as usize)
            .collect()
    }

    /// Indices of the `k` points nearest `centre` (m), nearest first.
    pub fn nearest(&self, centre: &Vector3<f64>, k: usize) -> Vec<usize> {
        let k = NonZero::new(k.max(1)).unwrap_or(NonZero::<usize>::MIN);
        self.tree
            .query(&[centre.x, centre.y, centre.z])
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute()
            .into_iter()
            .map(|r| r.item as usize)
            .collect()
    }

    /// Axis-aligned bounds (m).
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        crate::geometry::bounds(&self.points)
    }
}

/// What to grasp (one per run: the size difference of the variants does not matter).
#[allow(clippy::large_enum_variant)]
pub enum GraspObject {
    Mesh(ObjectMesh),
    Cloud(ObjectCloud),
}

impl GraspObject {
    /// Read an object file by extension: `.obj`, `.stl` (meshes), `.ply` (a mesh when it
    /// has faces, else a cloud), `.pcd`, `.xyz`, `.txt` (clouds). `scale` multiplies
    /// every coordinate. Errors name the file.
    pub fn load(path: &Path, scale: f64) -> Result<GraspObject> {
        let err = |m: String| Error::Invalid(format!("{}: {m}", path.display()));
        if !(scale.is_finite() && scale > 0.0) {
            return Err(err(format!("scale {scale} must be a finite number > 0")));
        }
        if !path.is_file() {
            return Err(Error::Io {
                path: PathBuf::from(path),
                cause: std::io::Error::new(std::io::ErrorKind::NotFound, "no such file"),
            });
        }
        let ext = crate::geometry::extension(path);
        let as_cloud = || -> Result<GraspObject> {
            let c = read_cloud_normals(path).map_err(err)?;
            let points = c.points.iter().map(|p| p.map(|x| x * scale)).collect();
            Ok(GraspObject::Cloud(
                ObjectCloud::new(points, c.normals).map_err(err)?,
            ))
        };
        match ext.as_str() {
            "obj" | "stl" => {
                let m = read_trimesh(path, scale).map_err(err)?;
                Ok(GraspObject::Mesh(ObjectMesh::new(&m).map_err(err)?))
            }
            "ply" => match read_trimesh(path, scale) {
                Ok(m) => Ok(GraspObject::Mesh(ObjectMesh::new(&m).map_err(err)?)),
                Err(e) if e.contains("no triangles") => as_cloud(),
                Err(e) => Err(err(e)),
            },
            "pcd" | "xyz" | "txt" => as_cloud(),
            other => Err(err(format!(
                "unknown object format '.{other}' (meshes: OBJ, STL, PLY; clouds: PLY, PCD, XYZ)"
            ))),
        }
    }

    /// "mesh (N triangles)" or "cloud (N points, normals estimated)".
    pub fn describe(&self) -> String {
        match self {
            GraspObject::Mesh(m) => format!("mesh ({} triangles)", m.triangles()),
            GraspObject::Cloud(c) => format!(
                "cloud ({} points, normals {})",
                c.points.len(),
                if c.estimated_normals {
                    "estimated"
                } else {
                    "from the file"
                }
            ),
        }
    }

    /// A hint when the object's size is far from what `max_width` (the gripper's
    /// largest opening, m) can hold: its smallest extent beyond 20 openings (likely
    /// millimetres: `scale = 0.001`) or its largest below a tenth of one (likely
    /// metres given in kilometres, or a wrong scale). `None` when it is plausible.
    pub fn size_hint(&self, max_width: f64) -> Option<String> {
        let (lo, hi) = self.aabb();
        let e = hi - lo;
        let (small, large) = (e.min(), e.max());
        if small > 20.0 * max_width {
            Some(format!(
                "the object is {:.3} x {:.3} x {:.3} m, its smallest side {small:.3} m against a gripper opening of {max_width:.3} m: is it in millimetres? (scale = 0.001)",
                e.x, e.y, e.z
            ))
        } else if large < 0.1 * max_width {
            Some(format!(
                "the object is at most {large:.5} m across against a gripper opening of {max_width:.3} m: is its scale right?"
            ))
        } else {
            None
        }
    }

    /// Axis-aligned bounds (m).
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        match self {
            GraspObject::Mesh(m) => m.aabb(),
            GraspObject::Cloud(c) => c.aabb(),
        }
    }
}

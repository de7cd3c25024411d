//! Surface features of an object's point cloud (paper section II.A, after Kopicki et
//! al. 2016): at every point a local frame (the principal directions and the outward
//! normal) and the two principal curvatures, from a quadric fitted to its neighbours.
//!
//! In the point's tangent frame (normal `n` along z), the neighbours' heights
//! `h = (p - p0) . n` are fitted by `h = a x^2 + b x y + c y^2 + d x + e y` (least
//! squares); the shape operator is `-[[2a, b], [b, 2c]]` (outward normal: a convex
//! surface bends away from it, so its curvatures are positive). Its eigenvalues are the
//! principal curvatures `k1 >= k2` (1/m), its eigenvectors the principal directions.

use nalgebra::{Matrix2, Matrix5, Rotation3, Vector3, Vector5};

use super::object::{GraspObject, ObjectCloud};
use crate::rng::Rng;

/// Neighbours of a point in its quadric fit (the point itself included).
pub const CURVATURE_NEIGHBOURS: usize = 24;

/// The surface features of a cloud.
#[derive(Debug, Clone)]
pub struct SurfaceFeatures {
    /// Point positions (object frame, m).
    pub points: Vec<Vector3<f64>>,
    /// `object_from_feature` rotations: columns the first principal direction, the
    /// second, the outward normal.
    pub frames: Vec<Rotation3<f64>>,
    /// Principal curvatures `[k1, k2]`, `k1 >= k2` (1/m; positive where convex).
    pub curvature: Vec<[f64; 2]>,
}

/// A unit vector perpendicular to `n`.
fn perpendicular(n: &Vector3<f64>) -> Vector3<f64> {
    let a = if n.x.abs() < 0.9 {
        Vector3::x()
    } else {
        Vector3::y()
    };
    n.cross(&a).normalize()
}

impl SurfaceFeatures {
    /// Features of every point of `cloud`.
    pub fn of_cloud(cloud: &ObjectCloud) -> SurfaceFeatures {
        let n_pts = cloud.points.len();
        let mut frames = Vec::with_capacity(n_pts);
        let mut curvature = Vec::with_capacity(n_pts);
        for (i, p0) in cloud.points.iter().enumerate() {
            let n = cloud.normals[i];
            let u = perpendicular(&n);
            let v = n.cross(&u);
            let near = cloud.nearest(p0, CURVATURE_NEIGHBOURS);
            let mut ata = Matrix5::<f64>::zeros();
            let mut atb = Vector5::<f64>::zeros();
            for &j in &near {
                let d = cloud.points[j] - p0;
                let (x, y, h) = (d.dot(&u), d.dot(&v), d.dot(&n));
                let row = Vector5::new(x * x, x * y, y * y, x, y);
                ata += row * row.transpose();
                atb += row * h;
            }
            // a little ridge keeps flat or degenerate neighbourhoods solvable
            let scale = ata.trace().max(1e-30);
            for k in 0..5 {
                ata[(k, k)] += 1e-9 * scale;
            }
            let coef = ata.lu().solve(&atb).unwrap_or_else(Vector5::zeros);
            let shape = -Matrix2::new(2.0 * coef[0], coef[1], coef[1], 2.0 * coef[2]);
            let eig = shape.symmetric_eigen();
            let (i1, i2) = if eig.eigenvalues[0] >= eig.eigenvalues[1] {
                (0, 1)
            } else {
                (1, 0)
            };
            let k1 = eig.eigenvalues[i1];
            let k2 = eig.eigenvalues[i2];
            let dir = eig.eigenvectors.column(i1);
            let mut e1 = (u * dir[0] + v * dir[1]).normalize();
            if !e1.iter().all(|x| x.is_finite()) {
                e1 = u;
            }
            let e2 = n.cross(&e1);
            frames.push(Rotation3::from_matrix_unchecked(
                nalgebra::Matrix3::from_columns(&[e1, e2, n]),
            ));
            curvature.push([k1, k2]);
        }
        SurfaceFeatures {
            points: cloud.points.clone(),
            frames,
            curvature,
        }
    }
}

/// The object as a cloud: a cloud as it is; a mesh sampled by area (`points` points,
/// with the faces' outward normals), seeded. `view`: keep only the points a depth
/// camera at `view` (object frame, m) sees: facing it and, for a mesh, not hidden
/// behind another part of the surface.
pub fn object_cloud(
    object: &GraspObject,
    points: usize,
    seed: u64,
    view: Option<Vector3<f64>>,
) -> Result<ObjectCloud, String> {
    let (pts, normals): (Vec<[f64; 3]>, Vec<[f64; 3]>) = match object {
        GraspObject::Cloud(c) => (
            c.points.iter().map(|p| [p.x, p.y, p.z]).collect(),
            c.normals.iter().map(|n| [n.x, n.y, n.z]).collect(),
        ),
        GraspObject::Mesh(m) => {
            let mut rng = Rng::new(seed ^ 0xC10D_5A4F);
            (0..points)
                .map(|_| {
                    let (p, n) = m.sample_surface(&mut rng);
                    ([p.x, p.y, p.z], [n.x, n.y, n.z])
                })
                .unzip()
        }
    };
    let (pts, normals) = match view {
        None => (pts, normals),
        Some(eye) => {
            let keep: Vec<bool> = pts
                .iter()
                .zip(&normals)
                .map(|(p, n)| {
                    let p = Vector3::from(*p);
                    let to_eye = eye - p;
                    if to_eye.dot(&Vector3::from(*n)) <= 0.0 {
                        return false;
                    }
                    match object {
                        // nothing of the surface between the point and the camera
                        GraspObject::Mesh(m) => {
                            let dist = to_eye.norm();
                            let dir = to_eye / dist;
                            let start = p + dir * 1e-6;
                            m.ray_hit(&start, &dir, dist).is_none()
                        }
                        GraspObject::Cloud(_) => true,
                    }
                })
                .collect();
            let n_kept = keep.iter().filter(|k| **k).count();
            if n_kept < super::object::NORMAL_NEIGHBOURS {
                return Err(format!(
                    "from the viewpoint {:?} only {n_kept} points are visible",
                    [eye.x, eye.y, eye.z]
                ));
            }
            let mut p2 = Vec::with_capacity(n_kept);
            let mut n2 = Vec::with_capacity(n_kept);
            for ((p, n), k) in pts.into_iter().zip(normals).zip(keep) {
                if k {
                    p2.push(p);
                    n2.push(n);
                }
            }
            (p2, n2)
        }
    };
    ObjectCloud::new(pts, Some(normals))
}

/// Points a mesh is sampled to before a viewpoint keeps what it sees.
pub const VIEW_POINTS: usize = 5000;

impl GraspObject {
    /// The object as a depth camera at `eye` (object frame, m) sees it: a cloud of the
    /// visible points ([`object_cloud`]; a mesh sampled to [`VIEW_POINTS`] first).
    pub fn seen_from(&self, eye: Vector3<f64>, seed: u64) -> Result<GraspObject, String> {
        object_cloud(self, VIEW_POINTS, seed, Some(eye)).map(GraspObject::Cloud)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cloud(points: Vec<[f64; 3]>, normals: Vec<[f64; 3]>) -> ObjectCloud {
        ObjectCloud::new(points, Some(normals)).unwrap()
    }

    #[test]
    fn a_sphere_has_both_curvatures_one_over_its_radius() {
        let r = 0.05;
        let mut rng = Rng::new(3);
        let (mut p, mut n) = (Vec::new(), Vec::new());
        for _ in 0..4000 {
            let v = Vector3::new(
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            );
            if v.norm() < 0.1 || v.norm() > 1.0 {
                continue;
            }
            let u = v.normalize();
            p.push((u * r).into());
            n.push(u.into());
        }
        let f = SurfaceFeatures::of_cloud(&cloud(p, n));
        let mean =
            |k: usize| f.curvature.iter().map(|c| c[k]).sum::<f64>() / f.curvature.len() as f64;
        assert!((mean(0) - 1.0 / r).abs() < 0.05 / r, "k1 {}", mean(0));
        assert!((mean(1) - 1.0 / r).abs() < 0.05 / r, "k2 {}", mean(1));
    }

    #[test]
    fn a_cylinder_curves_across_its_axis_only() {
        let r = 0.04;
        let mut rng = Rng::new(5);
        let (mut p, mut n) = (Vec::new(), Vec::new());
        for _ in 0..4000 {
            let a = rng.uniform(0.0, std::f64::consts::TAU);
            let z = rng.uniform(-0.1, 0.1);
            p.push([r * a.cos(), r * a.sin(), z]);
            n.push([a.cos(), a.sin(), 0.0]);
        }
        let f = SurfaceFeatures::of_cloud(&cloud(p, n));
        let m = f.curvature.len() as f64;
        let k1 = f.curvature.iter().map(|c| c[0]).sum::<f64>() / m;
        let k2 = f.curvature.iter().map(|c| c[1]).sum::<f64>() / m;
        assert!((k1 - 1.0 / r).abs() < 0.05 / r, "k1 {k1}");
        assert!(k2.abs() < 0.05 / r, "k2 {k2}");
        // the first principal direction runs round the cylinder (across the axis)
        let across = f
            .frames
            .iter()
            .filter(|fr| fr.matrix().column(0).z.abs() < 0.2)
            .count();
        assert!(across as f64 > 0.9 * m, "{across} of {m}");
    }
}

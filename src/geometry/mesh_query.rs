//! A grasp object's triangle mesh and the questions antipodal sampling asks of it:
//! surface samples by area, where a ray leaves the object, whether a point is inside,
//! whether a hand piece touches it, and where a closing finger first touches it.
//! parry3d's `TriMesh` (a BVH over the triangles) answers; its types stay here.

use nalgebra::Vector3;
use parry3d_f64::math::{Pose as PPose, Vector as PVec};
use parry3d_f64::query::{Ray, RayCast, ShapeCastOptions};
use parry3d_f64::shape::TriMesh as PTriMesh;

use super::{ConvexHull, TriMesh};
use crate::rng::Rng;
use crate::robot::Pose;

/// Where a ray or a moving piece meets the object: the parameter (m along a unit
/// direction), the point and the object's outward unit normal there (object frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    pub t: f64,
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
}

/// The object mesh with its BVH, its triangles wound outwards (by the sign of the
/// enclosed volume) and an area table for sampling.
pub struct ObjectMesh {
    mesh: PTriMesh,
    /// Outward unit normal per triangle (zero for a degenerate triangle).
    normals: Vec<Vector3<f64>>,
    vertices: Vec<Vector3<f64>>,
    triangles: Vec<[u32; 3]>,
    /// Running sum of triangle areas (m^2).
    area_cdf: Vec<f64>,
    /// The mesh's bounding box (a cuboid and its centre): a piece that misses it
    /// misses the mesh, so most queries end after one cheap GJK instead of one per
    /// nearby triangle.
    bounds: (parry3d_f64::shape::Cuboid, PPose),
    /// The convex hull of the vertices, the next filter: a piece that misses it misses
    /// the mesh (`None` for a flat mesh).
    hull: Option<ClimbHull>,
}

/// A convex hull whose support point is found by climbing its vertex graph from the
/// best of a few extreme vertices: a few dozen dot products instead of one per
/// vertex (a fine mesh's hull has thousands).
struct ClimbHull {
    vertices: Vec<PVec>,
    neighbours: Vec<Vec<u32>>,
    /// Starting vertices: the extremes along the 26 directions of `STARTS`.
    starts: Vec<(PVec, u32)>,
}

impl ClimbHull {
    fn new(h: &ConvexHull) -> ClimbHull {
        let vertices: Vec<PVec> = h.vertices.iter().map(pv).collect();
        let mut neighbours = vec![Vec::new(); vertices.len()];
        for t in &h.triangles {
            for (a, b) in [(t[0], t[1]), (t[1], t[2]), (t[2], t[0])] {
                for (x, y) in [(a, b), (b, a)] {
                    let list: &mut Vec<u32> = &mut neighbours[x as usize];
                    if !list.contains(&y) {
                        list.push(y);
                    }
                }
            }
        }
        let mut starts = Vec::new();
        for x in -1i32..=1 {
            for y in -1i32..=1 {
                for z in -1i32..=1 {
                    if x == 0 && y == 0 && z == 0 {
                        continue;
                    }
                    let d = PVec::new(x as f64, y as f64, z as f64).normalize();
                    let best = (0..vertices.len())
                        .max_by(|&i, &j| vertices[i].dot(d).total_cmp(&vertices[j].dot(d)))
                        .unwrap_or(0);
                    starts.push((d, best as u32));
                }
            }
        }
        ClimbHull {
            vertices,
            neighbours,
            starts,
        }
    }
}

impl parry3d_f64::shape::SupportMap for ClimbHull {
    fn local_support_point(&self, dir: PVec) -> PVec {
        let mut cur = self
            .starts
            .iter()
            .max_by(|a, b| a.0.dot(dir).total_cmp(&b.0.dot(dir)))
            .map_or(0, |s| s.1) as usize;
        let mut best = self.vertices[cur].dot(dir);
        // on a convex polytope a vertex no neighbour improves on is the support point
        loop {
            let mut next = cur;
            for &n in &self.neighbours[cur] {
                let v = self.vertices[n as usize].dot(dir);
                if v > best {
                    best = v;
                    next = n as usize;
                }
            }
            if next == cur {
                return self.vertices[cur];
            }
            cur = next;
        }
    }
}

fn pv(v: &Vector3<f64>) -> PVec {
    PVec::new(v.x, v.y, v.z)
}

fn nv(v: PVec) -> Vector3<f64> {
    Vector3::new(v.x, v.y, v.z)
}

impl ObjectMesh {
    /// Build from a mesh (object frame, m). Errors for a mesh without area.
    pub fn new(m: &TriMesh) -> Result<ObjectMesh, String> {
        let vertices: Vec<Vector3<f64>> = m.vertices.iter().map(|v| Vector3::from(*v)).collect();
        let mut volume = 0.0;
        for t in &m.triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            volume += a.dot(&b.cross(&c)) / 6.0;
        }
        let flip = volume < 0.0;
        let triangles: Vec<[u32; 3]> = m
            .triangles
            .iter()
            .map(|t| if flip { [t[0], t[2], t[1]] } else { *t })
            .collect();
        let mut normals = Vec::with_capacity(triangles.len());
        let mut area_cdf = Vec::with_capacity(triangles.len());
        let mut total = 0.0;
        for t in &triangles {
            let [a, b, c] = t.map(|i| vertices[i as usize]);
            let n = (b - a).cross(&(c - a));
            let len = n.norm();
            total += 0.5 * len;
            area_cdf.push(total);
            normals.push(if len > 1e-18 {
                n / len
            } else {
                Vector3::zeros()
            });
        }
        if total.is_nan() || total <= 1e-12 {
            return Err(format!("the mesh has no area ({total:.2e} m^2)"));
        }
        let mesh = PTriMesh::new(vertices.iter().map(pv).collect(), triangles.clone())
            .map_err(|e| format!("parry3d rejected the mesh: {e:?}"))?;
        let (mut lo, mut hi) = (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        );
        for v in &vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        let half = ((hi - lo) / 2.0).map(|x| x.max(1e-9) + 1e-9);
        let bounds = (
            parry3d_f64::shape::Cuboid::new(pv(&half)),
            PPose::from_translation(pv(&((lo + hi) / 2.0))),
        );
        Ok(ObjectMesh {
            hull: ConvexHull::from_points(&m.vertices)
                .ok()
                .map(|h| ClimbHull::new(&h)),
            bounds,
            mesh,
            normals,
            vertices,
            triangles,
            area_cdf,
        })
    }

    /// Surface area (m^2).
    pub fn area(&self) -> f64 {
        *self.area_cdf.last().unwrap_or(&0.0)
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Axis-aligned bounds (m).
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for v in &self.vertices {
            lo = lo.inf(v);
            hi = hi.sup(v);
        }
        (lo, hi)
    }

    /// A point uniform over the surface (by area) and its outward normal.
    pub fn sample_surface(&self, rng: &mut Rng) -> (Vector3<f64>, Vector3<f64>) {
        let u = rng.uniform(0.0, self.area());
        let k = self
            .area_cdf
            .partition_point(|&c| c <= u)
            .min(self.triangles.len() - 1);
        let [a, b, c] = self.triangles[k].map(|i| self.vertices[i as usize]);
        let (r1, r2) = (rng.uniform(0.0, 1.0).sqrt(), rng.uniform(0.0, 1.0));
        let p = a * (1.0 - r1) + b * (r1 * (1.0 - r2)) + c * (r1 * r2);
        (p, self.normals[k])
    }

    /// The first surface crossing of the ray `origin + t dir` (`dir` unit), `0 < t <=
    /// max`, with the crossed triangle's outward normal.
    pub fn ray_hit(
        &self,
        origin: &Vector3<f64>,
        dir: &Vector3<f64>,
        max: f64,
    ) -> Option<SurfaceHit> {
        let ray = Ray::new(pv(origin), pv(dir));
        let hit = self.mesh.cast_local_ray_and_get_normal(&ray, max, false)?;
        let n = self
            .normals
            .get(hit.subshape as usize)
            .copied()
            .unwrap_or_else(|| nv(hit.normal));
        Some(SurfaceHit {
            t: hit.time_of_impact,
            point: origin + dir * hit.time_of_impact,
            normal: n,
        })
    }

    /// Whether `p` lies inside the closed surface by the parity of crossings along the
    /// unit `dir` alone (a ray grazing an edge may miscount).
    pub fn inside_along(&self, p: &Vector3<f64>, dir: &Vector3<f64>) -> bool {
        let mut o = *p;
        let mut crossings = 0;
        while let Some(h) = self.ray_hit(&o, dir, f64::MAX) {
            crossings += 1;
            o = h.point + dir * 1e-9_f64.max(h.t * 1e-12);
            if crossings > 10_000 {
                break;
            }
        }
        crossings % 2 == 1
    }

    /// Whether `p` lies inside the closed surface: the parity of surface crossings along
    /// three fixed directions, by majority (a ray grazing an edge may miscount once).
    pub fn contains(&self, p: &Vector3<f64>) -> bool {
        const DIRS: [[f64; 3]; 3] = [
            [0.577_350_3, 0.577_350_2, 0.577_350_3],
            [-0.267_261_2, 0.534_522_5, 0.801_783_7],
            [0.6, -0.8, 0.0],
        ];
        let votes = DIRS
            .iter()
            .filter(|d| self.inside_along(p, &Vector3::from(**d).normalize()))
            .count();
        votes >= 2
    }

    /// Whether `hull` placed at `object_from_hull` touches or crosses the surface (a
    /// hull wholly inside touches nothing: ask [`ObjectMesh::contains`] of a point).
    pub fn hull_collides_surface(&self, hull: &ConvexHull, object_from_hull: &Pose) -> bool {
        let pose = super::narrow::to_parry(object_from_hull);
        let test = |at: &PPose, g: &dyn parry3d_f64::shape::Shape| {
            parry3d_f64::query::intersection_test(at, g, &pose, &hull.shape)
                .map(|r| r.intersecting)
                .unwrap_or(true)
        };
        test(&self.bounds.1, &self.bounds.0)
            && self.hull.as_ref().is_none_or(|h| {
                parry3d_f64::query::details::intersection_test_support_map_support_map(
                    &pose,
                    h,
                    &hull.shape,
                )
            })
            && test(&PPose::IDENTITY, &self.mesh)
    }

    /// Where `hull`, starting at `object_from_hull` and moving along the unit `dir`
    /// (object frame), first touches the surface within `max` m: the distance moved, the
    /// point on the object and its outward normal there. `None`: it moves freely.
    pub fn cast_hull(
        &self,
        hull: &ConvexHull,
        object_from_hull: &Pose,
        dir: &Vector3<f64>,
        max: f64,
    ) -> Option<SurfaceHit> {
        let pose = super::narrow::to_parry(object_from_hull);
        let cast = |at: &PPose, g: &dyn parry3d_f64::shape::Shape| {
            parry3d_f64::query::cast_shapes(
                at,
                PVec::ZERO,
                g,
                &pose,
                pv(dir),
                &hull.shape,
                ShapeCastOptions {
                    max_time_of_impact: max,
                    ..Default::default()
                },
            )
            .ok()
            .flatten()
        };
        cast(&self.bounds.1, &self.bounds.0)?;
        if let Some(h) = &self.hull {
            parry3d_f64::query::details::cast_shapes_support_map_support_map(
                &pose,
                pv(dir),
                h,
                &hull.shape,
                ShapeCastOptions {
                    max_time_of_impact: max,
                    ..Default::default()
                },
            )?;
        }
        let hit = cast(&PPose::IDENTITY, &self.mesh)?;
        let n = self
            .normals
            .get(hit.subshape1 as usize)
            .copied()
            .unwrap_or_else(|| nv(hit.normal1));
        Some(SurfaceHit {
            t: hit.time_of_impact,
            point: nv(hit.witness1),
            normal: n,
        })
    }
}

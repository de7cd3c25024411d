//! A grasp object's triangle mesh and the questions antipodal sampling asks of it:
//! surface samples by area, where a ray leaves the object, whether a point is inside,
//! whether a hand piece touches it, and where a closing finger first touches it.
//! parry3d's `TriMesh` (a BVH over the triangles) answers; its types stay here.

use nalgebra::Vector3;
use parry3d_f64::math::{Pose as PPose, Vector as PVec};
use parry3d_f64::query::{Ray, RayCast, ShapeCastOptions};
use parry3d_f64::shape::TriMesh as PTriMesh;

use super::{ConvexHull, TriMesh};
use crate::math::Pose;
use crate::rng::Rng;

/// Where a ray or a moving piece meets the object: the parameter (m along a unit
/// direction), the point and the object's outward unit normal there (object frame).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SurfaceHit {
    pub t: f64,
    pub point: Vector3<f64>,
    pub normal: Vector3<f64>,
}

/// A box hull moving along one of its own axes, in the object frame: the swept
/// volume is a box too, and the first contact is where its front face first meets a
/// triangle clipped to the face's rectangle, exactly.
#[derive(Clone, Copy)]
struct AlignedBox {
    centre: Vector3<f64>,
    /// Unit axes; `axes[0]` is the motion direction.
    axes: [Vector3<f64>; 3],
    /// Half-extents along `axes` (m).
    half: [f64; 3],
}

impl AlignedBox {
    /// `hull` as a box moving along `dir` (object frame), when it is one (6 planes in
    /// orthogonal opposite pairs, 8 vertices) with an axis along `dir`.
    fn of(hull: &ConvexHull, object_from_hull: &Pose, dir: &Vector3<f64>) -> Option<AlignedBox> {
        if hull.vertices.len() != 8 || hull.planes.len() != 6 {
            return None;
        }
        let rot = object_from_hull.rotation;
        let normals: Vec<Vector3<f64>> = hull
            .planes
            .iter()
            .map(|p| rot * Vector3::new(p[0], p[1], p[2]))
            .collect();
        let along = normals.iter().position(|n| n.dot(dir) > 1.0 - 1e-12)?;
        let mut axes = vec![normals[along]];
        for n in &normals {
            if axes.len() == 3 {
                break;
            }
            if axes.iter().all(|a| a.dot(n).abs() < 1e-9) {
                axes.push(*n);
            }
        }
        if axes.len() != 3
            || normals
                .iter()
                .any(|n| axes.iter().filter(|a| a.dot(n).abs() > 1.0 - 1e-9).count() != 1)
        {
            return None;
        }
        let verts: Vec<Vector3<f64>> = hull
            .vertices
            .iter()
            .map(|v| (object_from_hull * nalgebra::Point3::from(*v)).coords)
            .collect();
        let centre = verts.iter().sum::<Vector3<f64>>() / 8.0;
        let half = [0, 1, 2].map(|k| {
            verts
                .iter()
                .map(|v| axes[k].dot(&(v - centre)).abs())
                .fold(0.0, f64::max)
        });
        Some(AlignedBox {
            centre,
            axes: [axes[0], axes[1], axes[2]],
            half,
        })
    }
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
    hull: Option<super::hull::ClimbHull>,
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
        let (lo, hi) = super::bounds(&vertices);
        let half = ((hi - lo) / 2.0).map(|x| x.max(1e-9) + 1e-9);
        let bounds = (
            parry3d_f64::shape::Cuboid::new(pv(&half)),
            PPose::from_translation(pv(&((lo + hi) / 2.0))),
        );
        Ok(ObjectMesh {
            hull: ConvexHull::from_points(&m.vertices)
                .ok()
                .map(|h| h.climb.clone()),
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

    /// The vertices (m) and the outward-wound triangles.
    pub fn surface(&self) -> (&[Vector3<f64>], &[[u32; 3]]) {
        (&self.vertices, &self.triangles)
    }

    /// Number of triangles.
    pub fn triangles(&self) -> usize {
        self.triangles.len()
    }

    /// Axis-aligned bounds (m).
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        super::bounds(&self.vertices)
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

    /// The surface inside a box (`object_from_box`, half-extents `half` along its own
    /// axes, m): every triangle clipped to it, as `(area m^2, area-weighted centre,
    /// area-weighted sum of outward normals)`, object frame. Area 0: none inside.
    pub fn surface_in_box(
        &self,
        object_from_box: &Pose,
        half: &Vector3<f64>,
    ) -> (f64, Vector3<f64>, Vector3<f64>) {
        let r = object_from_box.rotation.matrix().abs();
        let reach = r * half;
        let c = object_from_box.translation.vector;
        let aabb = parry3d_f64::bounding_volume::Aabb::new(pv(&(c - reach)), pv(&(c + reach)));
        let box_from_object = object_from_box.inverse();
        let (mut area, mut centre, mut normal) = (0.0, Vector3::zeros(), Vector3::zeros());
        for i in self.mesh.bvh().intersect_aabb(&aabb) {
            let corners = self.triangles[i as usize].map(|v| {
                (box_from_object * nalgebra::Point3::from(self.vertices[v as usize])).coords
            });
            let mut partly = false;
            let mut outside = false;
            for axis in 0..3 {
                for sign in [1.0, -1.0] {
                    let out = corners
                        .iter()
                        .filter(|p| sign * p[axis] > half[axis])
                        .count();
                    outside |= out == 3;
                    partly |= out > 0;
                }
            }
            if outside {
                continue;
            }
            // wholly inside: the triangle itself; else clipped to the box
            let (a, m) = if partly {
                polygon_area(&clip_to_box(corners.to_vec(), half))
            } else {
                polygon_area(&corners)
            };
            if a <= 0.0 {
                continue;
            }
            area += a;
            centre += (object_from_box * nalgebra::Point3::from(m)).coords * a;
            normal += self.normals[i as usize] * a;
        }
        if area > 0.0 {
            centre /= area;
        }
        (area, centre, normal)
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

    /// The first contact of an [`AlignedBox`] moving up to `max` along `axes[0]`.
    fn cast_box(&self, b: &AlignedBox, max: f64) -> Option<SurfaceHit> {
        let (mut lo, mut hi) = (PVec::splat(f64::INFINITY), PVec::splat(f64::NEG_INFINITY));
        for corner in 0..8 {
            for end in [0.0, max] {
                let mut p = b.centre + b.axes[0] * end;
                for k in 0..3 {
                    let s = if corner >> k & 1 == 0 { -1.0 } else { 1.0 };
                    p += b.axes[k] * (s * b.half[k]);
                }
                lo = lo.min(pv(&p));
                hi = hi.max(pv(&p));
            }
        }
        let aabb = parry3d_f64::bounding_volume::Aabb::new(lo, hi);
        let mut best: Option<(f64, Vector3<f64>, usize)> = None;
        let mut poly: Vec<Vector3<f64>> = Vec::with_capacity(9);
        let mut next: Vec<Vector3<f64>> = Vec::with_capacity(9);
        for i in self.mesh.bvh().intersect_aabb(&aabb) {
            let i = i as usize;
            // the triangle in box coordinates, clipped to |u1| <= h1, |u2| <= h2
            poly.clear();
            poly.extend(self.triangles[i].iter().map(|&v| {
                let d = self.vertices[v as usize] - b.centre;
                Vector3::new(b.axes[0].dot(&d), b.axes[1].dot(&d), b.axes[2].dot(&d))
            }));
            for k in 1..3 {
                for s in [-1.0, 1.0] {
                    // keep s * u_k <= h_k
                    next.clear();
                    for j in 0..poly.len() {
                        let (a, c) = (poly[j], poly[(j + 1) % poly.len()]);
                        let (da, dc) = (s * a[k] - b.half[k], s * c[k] - b.half[k]);
                        if da <= 0.0 {
                            next.push(a);
                        }
                        if (da < 0.0 && dc > 0.0) || (da > 0.0 && dc < 0.0) {
                            next.push(a + (c - a) * (da / (da - dc)));
                        }
                    }
                    std::mem::swap(&mut poly, &mut next);
                    if poly.is_empty() {
                        break;
                    }
                }
                if poly.is_empty() {
                    break;
                }
            }
            // the front face is at u0 = h0; a clipped point at u0 is reached after
            // u0 - h0 (points behind the face: the box already touches)
            for p in &poly {
                let t = (p[0] - b.half[0]).max(0.0);
                if t <= max && best.is_none_or(|(bt, _, _)| t < bt) {
                    best = Some((t, *p, i));
                }
            }
        }
        let (t, u, i) = best?;
        let point = b.centre + b.axes[0] * u[0] + b.axes[1] * u[1] + b.axes[2] * u[2];
        Some(SurfaceHit {
            t,
            point,
            normal: self.normals[i],
        })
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
        if !test(&self.bounds.1, &self.bounds.0) {
            return false;
        }
        if hull.vertices.len() <= 16 {
            return test(&PPose::IDENTITY, &self.mesh);
        }
        if !self.hull.as_ref().is_none_or(|h| {
            parry3d_f64::query::details::intersection_test_support_map_support_map(
                &pose,
                h,
                &hull.climb,
            )
        }) {
            return false;
        }
        // a piece of many vertices: the triangles in its box, each by GJK with the
        // piece's climbing support map (parry's polyhedron scans every vertex)
        let (mut lo, mut hi) = (PVec::splat(f64::INFINITY), PVec::splat(f64::NEG_INFINITY));
        for v in &hull.vertices {
            let w = pose * pv(v);
            lo = lo.min(w);
            hi = hi.max(w);
        }
        let aabb = parry3d_f64::bounding_volume::Aabb::new(lo, hi);
        let hull_from_object = object_from_hull.inverse();
        self.mesh.bvh().intersect_aabb(&aabb).any(|i| {
            // in the piece's frame: a triangle wholly outside one face plane misses it,
            // one with a corner inside every plane hits it; GJK decides the rest
            let corners = self.triangles[i as usize]
                .map(|v| hull_from_object * nalgebra::Point3::from(self.vertices[v as usize]));
            let mut inside = [true; 3];
            for p in &hull.planes {
                let mut out = 0;
                for (k, c) in corners.iter().enumerate() {
                    if p[0] * c.x + p[1] * c.y + p[2] * c.z > p[3] {
                        out += 1;
                        inside[k] = false;
                    }
                }
                if out == 3 {
                    return false;
                }
            }
            if inside.iter().any(|x| *x) {
                return true;
            }
            let tri = self.mesh.triangle(i);
            parry3d_f64::query::details::intersection_test_support_map_support_map(
                &pose,
                &tri,
                &hull.climb,
            )
        })
    }

    /// Whether `hull`, moved from `object_from_hull` along the unit `dir` (object frame)
    /// by up to `len` m, touches the surface: its sweep (the hull plus the segment, a
    /// support map) by GJK against the bounds, the object's hull and the triangles in
    /// the swept box.
    pub fn sweep_collides(
        &self,
        hull: &ConvexHull,
        object_from_hull: &Pose,
        dir: &Vector3<f64>,
        len: f64,
    ) -> bool {
        use parry3d_f64::query::details::intersection_test_support_map_support_map as gjk;
        let pose = super::narrow::to_parry(object_from_hull);
        let v = object_from_hull.rotation.inverse() * (dir * len);
        let swept = Swept {
            hull: &hull.climb,
            v: pv(&v),
        };
        let bounds = self.bounds.1.inverse() * pose;
        if !gjk(&bounds, &self.bounds.0, &swept) {
            return false;
        }
        if self.hull.as_ref().is_some_and(|h| !gjk(&pose, h, &swept)) {
            return false;
        }
        // the triangles in the swept box: outside one of the hull's planes moved forward
        // by the sweep, or decided by GJK (inside them all is not inside the sweep)
        let (mut lo, mut hi) = (PVec::splat(f64::INFINITY), PVec::splat(f64::NEG_INFINITY));
        for p in &hull.vertices {
            for w in [pose * pv(p), pose * pv(&(p + v))] {
                lo = lo.min(w);
                hi = hi.max(w);
            }
        }
        let planes: Vec<[f64; 4]> = hull
            .planes
            .iter()
            .map(|p| {
                let reach = (p[0] * v.x + p[1] * v.y + p[2] * v.z).max(0.0);
                [p[0], p[1], p[2], p[3] + reach]
            })
            .collect();
        let hull_from_object = object_from_hull.inverse();
        let aabb = parry3d_f64::bounding_volume::Aabb::new(lo, hi);
        self.mesh.bvh().intersect_aabb(&aabb).any(|i| {
            let corners = self.triangles[i as usize]
                .map(|v| hull_from_object * nalgebra::Point3::from(self.vertices[v as usize]));
            let outside = planes.iter().any(|p| {
                corners
                    .iter()
                    .all(|c| p[0] * c.x + p[1] * c.y + p[2] * c.z > p[3])
            });
            !outside && gjk(&pose, &self.mesh.triangle(i), &swept)
        })
    }

    /// The distance (m) from `hull` at `object_from_hull` to the surface; 0 when they
    /// touch.
    pub fn hull_distance(&self, hull: &ConvexHull, object_from_hull: &Pose) -> f64 {
        let pose = super::narrow::to_parry(object_from_hull);
        parry3d_f64::query::distance(&pose, &hull.shape, &PPose::IDENTITY, &self.mesh)
            .map(|d| d.distance.max(0.0))
            .unwrap_or(0.0)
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
        cast_moving((&self.bounds.1, &self.bounds.0), &pose, hull, dir, max)?;
        // the piece cannot reach the surface before it reaches the object's hull: the
        // cast starts there (fewer triangles in its way)
        let start = match &self.hull {
            Some(h) => {
                let hit = parry3d_f64::query::details::cast_shapes_support_map_support_map(
                    &pose,
                    pv(dir),
                    h,
                    &hull.shape,
                    ShapeCastOptions {
                        max_time_of_impact: max,
                        ..Default::default()
                    },
                )?;
                (hit.time_of_impact - 1e-9).max(0.0)
            }
            None => 0.0,
        };
        let later = |h: SurfaceHit| SurfaceHit {
            t: h.t + start,
            ..h
        };
        if let Some(b) = AlignedBox::of(hull, object_from_hull, dir) {
            let moved = AlignedBox {
                centre: b.centre + b.axes[0] * start,
                ..b
            };
            return self.cast_box(&moved, max - start).map(later);
        }
        let mut from = *object_from_hull;
        from.translation.vector += dir * start;
        let pose = super::narrow::to_parry(&from);
        let hit = cast_moving(
            (&PPose::IDENTITY, &self.mesh),
            &pose,
            hull,
            dir,
            max - start,
        )?;
        let n = self
            .normals
            .get(hit.subshape1 as usize)
            .copied()
            .unwrap_or_else(|| nv(hit.normal1));
        Some(later(SurfaceHit {
            t: hit.time_of_impact,
            point: nv(hit.witness1),
            normal: n,
        }))
    }
}

/// A convex polygon's area (m^2) and centroid, by a fan.
fn polygon_area(poly: &[Vector3<f64>]) -> (f64, Vector3<f64>) {
    let (mut a, mut m) = (0.0, Vector3::zeros());
    for k in 1..poly.len().saturating_sub(1) {
        let t = (poly[k] - poly[0]).cross(&(poly[k + 1] - poly[0])).norm() / 2.0;
        a += t;
        m += (poly[0] + poly[k] + poly[k + 1]) * (t / 3.0);
    }
    if a > 0.0 { (a, m / a) } else { (0.0, m) }
}

/// A convex polygon (box frame) clipped to the box `|x_k| <= half_k` (Sutherland and
/// Hodgman, one plane at a time).
fn clip_to_box(mut poly: Vec<Vector3<f64>>, half: &Vector3<f64>) -> Vec<Vector3<f64>> {
    for axis in 0..3 {
        for sign in [1.0, -1.0] {
            if poly.is_empty() {
                return poly;
            }
            // inside: sign * x[axis] <= half[axis]
            let out_by = |p: &Vector3<f64>| sign * p[axis] - half[axis];
            let mut next = Vec::with_capacity(poly.len() + 1);
            for k in 0..poly.len() {
                let (a, b) = (poly[k], poly[(k + 1) % poly.len()]);
                let (da, db) = (out_by(&a), out_by(&b));
                if da <= 0.0 {
                    next.push(a);
                }
                if (da <= 0.0) != (db <= 0.0) {
                    next.push(a + (b - a) * (da / (da - db)));
                }
            }
            poly = next;
        }
    }
    poly
}

/// A hull swept along the segment `[0, v]` (hull frame): the Minkowski sum, whose
/// support point is the hull's, moved by `v` where the direction leans along it.
struct Swept<'a> {
    hull: &'a super::hull::ClimbHull,
    v: PVec,
}

impl parry3d_f64::shape::SupportMap for Swept<'_> {
    fn local_support_point(&self, dir: PVec) -> PVec {
        let p = self.hull.local_support_point(dir);
        if dir.dot(self.v) > 0.0 { p + self.v } else { p }
    }
}

/// The first time (m along `dir`, at most `max`) at which `hull`, starting at
/// `hull_pose` and moving along `dir`, touches the still shape `still` (its pose, its
/// shape); `None` when it does not within `max`.
fn cast_moving(
    still: (&PPose, &dyn parry3d_f64::shape::Shape),
    hull_pose: &PPose,
    hull: &ConvexHull,
    dir: &Vector3<f64>,
    max: f64,
) -> Option<parry3d_f64::query::ShapeCastHit> {
    parry3d_f64::query::cast_shapes(
        still.0,
        PVec::ZERO,
        still.1,
        hull_pose,
        pv(dir),
        &hull.shape,
        ShapeCastOptions {
            max_time_of_impact: max,
            ..Default::default()
        },
    )
    .ok()
    .flatten()
}

//! The exact narrow phase: a link's convex hull against an obstacle polytope
//! `{x : n_h . x <= o_h}` (GJK in parry3d, f64).
//!
//! An unbounded obstacle (a table as one plane) is clipped to a cube that holds
//! everything the robot can reach, which changes no answer about the robot.

use nalgebra::{Matrix3, Vector3};
use parry3d_f64::math::{Pose as PPose, Rotation as PRot, Vector as PVec};
use parry3d_f64::shape::ConvexPolyhedron;

use super::hull::ConvexHull;
use crate::math::Pose;

/// Obstacles with more planes than this are refused by the narrow phase (its vertex
/// enumeration is cubic in the plane count).
pub const MAX_NARROW_PLANES: usize = 512;

/// An obstacle polytope ready for GJK (world frame).
#[derive(Clone)]
pub struct ObstacleShape {
    /// `None` when nothing of the obstacle lies inside the clip cube.
    poly: Option<ConvexPolyhedron>,
    /// Its planes (world frame, clip cube included) and vertices, for the quick
    /// separating-plane tests before GJK.
    planes: Vec<[f64; 4]>,
    vertices: Vec<Vector3<f64>>,
    /// For a box (three orthogonal pairs of opposite planes), for exact point distances.
    as_box: Option<BoxFrame>,
}

/// A box: centre (m), unit axes, half sizes (m).
type BoxFrame = ([f64; 3], [[f64; 3]; 3], [f64; 3]);

/// A box's centre, unit axes and half sizes, when `planes` are three orthogonal pairs
/// of opposite planes.
fn box_of(planes: &[[f64; 4]]) -> Option<BoxFrame> {
    if planes.len() != 6 {
        return None;
    }
    let dot = |a: &[f64; 4], b: &[f64; 4]| a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
    let mut used = [false; 6];
    let mut axes = Vec::new();
    for i in 0..6 {
        if used[i] {
            continue;
        }
        let j = (i + 1..6).find(|&j| !used[j] && dot(&planes[i], &planes[j]) < -1.0 + 1e-9)?;
        used[i] = true;
        used[j] = true;
        let (a, b) = (planes[i], planes[j]);
        // n . x <= a3 and -n . x <= b3: the slab -b3 <= n . x <= a3
        let half = 0.5 * (a[3] + b[3]);
        if half < 0.0 {
            return None;
        }
        axes.push(([a[0], a[1], a[2]], 0.5 * (a[3] - b[3]), half));
    }
    for x in 0..3 {
        for y in x + 1..3 {
            let (u, v) = (axes[x].0, axes[y].0);
            if (u[0] * v[0] + u[1] * v[1] + u[2] * v[2]).abs() > 1e-9 {
                return None;
            }
        }
    }
    // centre: the point whose projection on each axis is the slab's middle
    let mut c = [0.0; 3];
    for (n, mid, _) in &axes {
        for k in 0..3 {
            c[k] += n[k] * mid;
        }
    }
    Some((
        c,
        [axes[0].0, axes[1].0, axes[2].0],
        [axes[0].2, axes[1].2, axes[2].2],
    ))
}

impl std::fmt::Debug for ObstacleShape {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ObstacleShape")
            .field("vertices", &self.poly.as_ref().map(|p| p.points().len()))
            .finish()
    }
}

impl ObstacleShape {
    /// The polytope of unit-normal `planes` (world frame), clipped to the cube of
    /// half-size `clip_half` (m) around `clip_centre`.
    pub fn from_planes(
        planes: &[[f64; 4]],
        clip_centre: Vector3<f64>,
        clip_half: f64,
    ) -> Result<ObstacleShape, String> {
        if planes.len() > MAX_NARROW_PLANES {
            return Err(format!(
                "{} planes: the narrow phase takes at most {MAX_NARROW_PLANES}",
                planes.len()
            ));
        }
        let mut all: Vec<[f64; 4]> = planes.to_vec();
        for a in 0..3 {
            let mut n = Vector3::zeros();
            n[a] = 1.0;
            all.push([n.x, n.y, n.z, clip_centre[a] + clip_half]);
            all.push([-n.x, -n.y, -n.z, -clip_centre[a] + clip_half]);
        }
        let scale = clip_centre.norm() + clip_half;
        let eps = 1e-9 * scale.max(1.0);
        let m = all.len();
        let mut verts: Vec<PVec> = Vec::new();
        for i in 0..m {
            for j in i + 1..m {
                for k in j + 1..m {
                    let (a, b, c) = (all[i], all[j], all[k]);
                    let mat = Matrix3::new(a[0], a[1], a[2], b[0], b[1], b[2], c[0], c[1], c[2]);
                    let Some(inv) = mat.try_inverse() else {
                        continue;
                    };
                    let x = inv * Vector3::new(a[3], b[3], c[3]);
                    if !x.iter().all(|v| v.is_finite()) {
                        continue;
                    }
                    if all
                        .iter()
                        .all(|h| h[0] * x.x + h[1] * x.y + h[2] * x.z <= h[3] + eps)
                    {
                        let p = PVec::new(x.x, x.y, x.z);
                        if !verts.iter().any(|q| (*q - p).length() < eps) {
                            verts.push(p);
                        }
                    }
                }
            }
        }
        let vertices: Vec<Vector3<f64>> =
            verts.iter().map(|v| Vector3::new(v.x, v.y, v.z)).collect();
        if verts.len() < 4 {
            return Ok(ObstacleShape {
                poly: None,
                planes: all,
                vertices,
                as_box: None,
            });
        }
        // a flat remainder (a zero-thickness obstacle) has no hull: nothing to hit
        Ok(ObstacleShape {
            poly: ConvexPolyhedron::from_convex_hull(&verts),
            planes: all,
            vertices,
            as_box: box_of(planes),
        })
    }
}

/// Exact quick answers before GJK, in the link frame: a vertex of one inside the other
/// is a contact; a face plane of either with the other wholly outside it separates
/// them. `None`: only GJK can tell (edge-edge cases).
fn quick_test(hull: &ConvexHull, world_from_link: &Pose, obstacle: &ObstacleShape) -> Option<bool> {
    let r = world_from_link.rotation.matrix();
    let t = world_from_link.translation.vector;
    // obstacle planes in the link frame: n' = R^T n, o' = o - n . t
    let planes: Vec<(Vector3<f64>, f64)> = obstacle
        .planes
        .iter()
        .map(|p| {
            let n = Vector3::new(p[0], p[1], p[2]);
            (r.transpose() * n, p[3] - n.dot(&t))
        })
        .collect();
    let local: Vec<Vector3<f64>> = obstacle
        .vertices
        .iter()
        .map(|v| r.transpose() * (v - t))
        .collect();
    // the clip cube's planes (last six) hold the whole robot: containment skips them
    let real = &planes[..planes.len().saturating_sub(6)];
    if hull
        .vertices
        .iter()
        .any(|v| real.iter().all(|(n, o)| n.dot(v) <= *o))
        || local.iter().any(|v| {
            hull.planes
                .iter()
                .all(|h| h[0] * v.x + h[1] * v.y + h[2] * v.z <= h[3])
        })
    {
        return Some(true);
    }
    if planes
        .iter()
        .any(|(n, o)| hull.vertices.iter().all(|v| n.dot(v) > *o))
        || hull.planes.iter().any(|h| {
            local
                .iter()
                .all(|v| h[0] * v.x + h[1] * v.y + h[2] * v.z > h[3])
        })
    {
        return Some(false);
    }
    None
}

/// A polytope's surface for drawing (world frame, m).
#[derive(Debug, Clone)]
pub struct Surface {
    pub vertices: Vec<[f64; 3]>,
    /// Outward triangles, indices into `vertices`.
    pub triangles: Vec<[u32; 3]>,
    /// The clip cube cut it (an unbounded obstacle such as a floor plane).
    pub clipped: bool,
}

impl ObstacleShape {
    /// The polytope's surface for drawing (world frame, m): its vertices and outward
    /// triangles (parry3d's quickhull over the vertices), and whether the clip cube cut
    /// it (an unbounded obstacle such as a floor plane). `None` when nothing of it lies
    /// in the cube or it is flat.
    pub fn surface(&self) -> Option<Surface> {
        self.poly.as_ref()?;
        let pv: Vec<PVec> = self
            .vertices
            .iter()
            .map(|v| PVec::new(v.x, v.y, v.z))
            .collect();
        let (verts, tris) = parry3d_f64::transformation::try_convex_hull(&pv).ok()?;
        let n_real = self.planes.len().saturating_sub(6);
        let clip = &self.planes[n_real..];
        let scale = self.vertices.iter().map(|v| v.norm()).fold(1.0, f64::max);
        let clipped = self.vertices.iter().any(|v| {
            clip.iter()
                .any(|h| (h[0] * v.x + h[1] * v.y + h[2] * v.z - h[3]).abs() < 1e-9 * scale)
        });
        Some(Surface {
            vertices: verts.iter().map(|v| [v.x, v.y, v.z]).collect(),
            triangles: tris,
            clipped,
        })
    }
}

impl ObstacleShape {
    /// The exact distance (m) from `p` (world) to the obstacle when it is a box; `None`
    /// for other shapes.
    pub fn box_distance(&self, p: [f64; 3]) -> Option<f64> {
        let (c, axes, half) = self.as_box.as_ref()?;
        let d = [p[0] - c[0], p[1] - c[1], p[2] - c[2]];
        let mut s = 0.0;
        for (n, h) in axes.iter().zip(half) {
            let e = (n[0] * d[0] + n[1] * d[1] + n[2] * d[2]).abs() - h;
            if e > 0.0 {
                s += e * e;
            }
        }
        Some(s.sqrt())
    }
}

pub(super) fn to_parry(p: &Pose) -> PPose {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
    let t = p.translation.vector;
    PPose::from_parts(
        PVec::new(t.x, t.y, t.z),
        PRot::from_xyzw(q.i, q.j, q.k, q.w),
    )
}

/// A point of a link's hull (link frame, m) that lies inside an obstacle: it proves the
/// two in contact. Found once by [`contact_witness`] and fixed to the link, it stays
/// in the hull however the link moves, so asking again whether it proves contact
/// ([`ContactWitness::holds`]) costs one point against the obstacle's planes.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ContactWitness {
    /// The point (link frame, m); in the hull by construction.
    pub link_point: Vector3<f64>,
}

impl ContactWitness {
    /// Does the witness still prove contact, the link at `world_from_link`?
    pub fn holds(&self, world_from_link: &Pose, obstacle: &ObstacleShape) -> bool {
        obstacle.poly.is_some()
            && obstacle
                .contains(&(world_from_link * nalgebra::Point3::from(self.link_point)).coords)
    }
}

/// `p` (link frame, m) lies inside or on every face plane of `hull`.
fn hull_contains(hull: &ConvexHull, p: &Vector3<f64>) -> bool {
    hull.planes
        .iter()
        .all(|h| h[0] * p.x + h[1] * p.y + h[2] * p.z <= h[3])
}

/// A point common to `hull` (the link at `world_from_link`) and the obstacle, as deep in
/// the obstacle as a few tries find (so that it lasts as the link moves): a vertex of
/// either inside the other, moved towards the obstacle's centre while it stays in the
/// hull. `None` when no vertex of either lies in the other (they may still touch edge
/// to edge).
pub fn contact_witness(
    hull: &ConvexHull,
    world_from_link: &Pose,
    obstacle: &ObstacleShape,
) -> Option<ContactWitness> {
    obstacle.poly.as_ref()?;
    let to_link = |w: &Vector3<f64>| {
        world_from_link.inverse_transform_vector(&(w - world_from_link.translation.vector))
    };
    let to_world = |l: &Vector3<f64>| (world_from_link * nalgebra::Point3::from(*l)).coords;
    let start = hull
        .vertices
        .iter()
        .find(|v| obstacle.contains(&to_world(v)))
        .copied()
        .or_else(|| {
            obstacle
                .vertices
                .iter()
                .map(to_link)
                .find(|p| hull_contains(hull, p))
        })?;
    // the obstacle's centre (of its vertices, clipped): the segment to it stays inside
    // the obstacle, so each try asks only the hull
    let n = obstacle.vertices.len() as f64;
    let centre = to_link(&(obstacle.vertices.iter().sum::<Vector3<f64>>() / n));
    let link_point = [0.5, 0.25, 0.125, 0.0625]
        .iter()
        .map(|t| start + (centre - start) * *t)
        .find(|p| hull_contains(hull, p) && obstacle.contains(&to_world(p)))
        .unwrap_or(start);
    Some(ContactWitness { link_point })
}

impl ObstacleShape {
    /// `p` (world, m) lies inside or on every one of the obstacle's own planes (the
    /// clip cube's, which hold everything the robot reaches, are not asked).
    fn contains(&self, p: &Vector3<f64>) -> bool {
        self.inside_by(p, 0.0)
    }

    /// `p` (world, m) lies at least `depth` (m) inside every one of the obstacle's own
    /// planes, and the obstacle reaches into the clip cube (so that a
    /// [`ContactWitness`] of it can hold): a point known only within `depth` of where
    /// it is lies inside for certain.
    pub fn contains_deep(&self, p: &Vector3<f64>, depth: f64) -> bool {
        self.poly.is_some() && self.inside_by(p, depth)
    }

    /// `p` lies at least `depth` (m; 0: on or inside) inside every one of the
    /// obstacle's own planes (the clip cube's are not asked).
    fn inside_by(&self, p: &Vector3<f64>, depth: f64) -> bool {
        let real = &self.planes[..self.planes.len().saturating_sub(6)];
        real.iter()
            .all(|h| h[0] * p.x + h[1] * p.y + h[2] * p.z - h[3] <= -depth)
    }
}

impl ObstacleShape {
    /// The polytope's vertices (world frame, clipped to the cube), m.
    pub fn vertices(&self) -> &[Vector3<f64>] {
        &self.vertices
    }
}

/// Does `hull` (in the link frame, the link at `world_from_link`) touch or overlap
/// the obstacle?
pub fn hull_intersects(
    hull: &ConvexHull,
    world_from_link: &Pose,
    obstacle: &ObstacleShape,
) -> bool {
    let Some(poly) = &obstacle.poly else {
        return false;
    };
    if let Some(answer) = quick_test(hull, world_from_link, obstacle) {
        return answer;
    }
    parry3d_f64::query::intersection_test(
        &to_parry(world_from_link),
        &hull.shape,
        &PPose::IDENTITY,
        poly,
    )
    .map(|r| r.intersecting)
    .unwrap_or(true)
}

/// The distance (m) between `hull` at `world_from_link` and the obstacle; 0 when they
/// touch or overlap; +inf when the obstacle is empty.
pub fn hull_distance(hull: &ConvexHull, world_from_link: &Pose, obstacle: &ObstacleShape) -> f64 {
    let Some(poly) = &obstacle.poly else {
        return f64::INFINITY;
    };
    parry3d_f64::query::distance(
        &to_parry(world_from_link),
        &hull.shape,
        &PPose::IDENTITY,
        poly,
    )
    .map(|r| r.distance.max(0.0))
    .unwrap_or(0.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A 0.2 m cube at (0.5, 0, 0.3), clipped to a 2 m cube at the origin.
    fn cube() -> ObstacleShape {
        let planes = crate::scene::box_planes(
            [0.5, 0.0, 0.3],
            [0.2, 0.2, 0.2],
            &nalgebra::Rotation3::identity(),
        );
        ObstacleShape::from_planes(&planes, Vector3::zeros(), 2.0).unwrap()
    }

    #[test]
    fn a_point_is_deep_inside_only_past_the_depth_asked() {
        let c = cube();
        let depth = 1e-4;
        // 0.05 m inside every face: deep; on a face, or 0.5 * depth inside it: not
        assert!(c.contains_deep(&Vector3::new(0.5, 0.0, 0.3), depth));
        assert!(c.contains_deep(&Vector3::new(0.55, 0.05, 0.25), depth));
        assert!(c.contains(&Vector3::new(0.6, 0.0, 0.3)));
        assert!(!c.contains_deep(&Vector3::new(0.6, 0.0, 0.3), depth));
        assert!(!c.contains_deep(&Vector3::new(0.6 - 0.5 * depth, 0.0, 0.3), depth));
        assert!(c.contains_deep(&Vector3::new(0.6 - 2.0 * depth, 0.0, 0.3), depth));
        // outside: never
        assert!(!c.contains_deep(&Vector3::new(0.7, 0.0, 0.3), 0.0));
        // an obstacle wholly outside the clip cube has no polytope: nothing holds
        let far = ObstacleShape::from_planes(
            &crate::scene::box_planes([9.0, 0.0, 0.0], [0.2; 3], &nalgebra::Rotation3::identity()),
            Vector3::zeros(),
            2.0,
        )
        .unwrap();
        assert!(!far.contains_deep(&Vector3::new(9.0, 0.0, 0.0), 0.0));
    }
}

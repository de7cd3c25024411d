//! Two convex hulls against each other (a link against another link, f64): whether
//! they touch, and how far apart they are (GJK in parry3d).

use nalgebra::Vector3;

use super::hull::ConvexHull;
use super::narrow::to_parry;
use crate::math::Pose;

/// `a_from_b` for parry: hull `b`'s pose in hull `a`'s frame.
fn a_from_b(world_from_a: &Pose, world_from_b: &Pose) -> parry3d_f64::math::Pose {
    to_parry(&(world_from_a.inverse() * world_from_b))
}

/// Hull `a` at `world_from_a` and hull `b` at `world_from_b` (each in its own link
/// frame): do they touch or overlap? GJK with the hulls' climbing support maps (a
/// few dozen dot products per support point, where a mesh's hull has hundreds of
/// vertices).
pub fn hulls_intersect(
    a: &ConvexHull,
    world_from_a: &Pose,
    b: &ConvexHull,
    world_from_b: &Pose,
) -> bool {
    parry3d_f64::query::details::intersection_test_support_map_support_map(
        &a_from_b(world_from_a, world_from_b),
        &a.shape,
        &b.shape,
    )
}

/// The distance (m) between hull `a` at `world_from_a` and hull `b` at `world_from_b`;
/// 0 when they touch or overlap (and where GJK does not converge: never a contact
/// missed).
pub fn hulls_distance(
    a: &ConvexHull,
    world_from_a: &Pose,
    b: &ConvexHull,
    world_from_b: &Pose,
) -> f64 {
    parry3d_f64::query::details::distance_support_map_support_map(
        &a_from_b(world_from_a, world_from_b),
        &a.shape,
        &b.shape,
    )
    .max(0.0)
}

/// How deep (m) hull `a` at `world_from_a` and hull `b` at `world_from_b` overlap: a
/// lower bound on the shortest translation that parts them (EPA's, whose polytope lies
/// inside their Minkowski difference), shrunk by a tenth for its tolerance. A rigid
/// motion of one that moves none of its points by as much keeps them overlapping (a
/// support function drops by no more than the motion). `None` when they do not overlap
/// (or only touch).
pub fn penetration(
    a: &ConvexHull,
    world_from_a: &Pose,
    b: &ConvexHull,
    world_from_b: &Pose,
) -> Option<f64> {
    let c = parry3d_f64::query::contact(
        &to_parry(world_from_a),
        &a.shape,
        &to_parry(world_from_b),
        &b.shape,
        0.0,
    )
    .ok()
    .flatten()?;
    (c.dist < 0.0).then_some(-0.9 * c.dist)
}

/// A ball holding every vertex of `hull` in the frame `frame_from_hull` puts it in:
/// `(centre, radius)`, m (the middle of the vertices' box, and the farthest vertex).
pub fn hull_ball(hull: &ConvexHull, frame_from_hull: &Pose) -> (Vector3<f64>, f64) {
    let pts: Vec<Vector3<f64>> = hull
        .vertices
        .iter()
        .map(|v| (frame_from_hull * nalgebra::Point3::from(*v)).coords)
        .collect();
    ball_of(&pts)
}

/// A ball holding every one of `pts`: the middle of their box and the farthest of
/// them; the origin and 0 for none.
pub fn ball_of(pts: &[Vector3<f64>]) -> (Vector3<f64>, f64) {
    if pts.is_empty() {
        return (Vector3::zeros(), 0.0);
    }
    let (lo, hi) = super::bounds(pts);
    let c = 0.5 * (lo + hi);
    let r = pts.iter().map(|p| (p - c).norm()).fold(0.0, f64::max);
    (c, r)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cube(h: f64) -> ConvexHull {
        let mut pts = Vec::new();
        for x in [-h, h] {
            for y in [-h, h] {
                for z in [-h, h] {
                    pts.push([x, y, z]);
                }
            }
        }
        ConvexHull::from_points(&pts).unwrap()
    }

    fn at(x: f64) -> Pose {
        Pose::from_parts(
            nalgebra::Translation3::new(x, 0.0, 0.0),
            nalgebra::Rotation3::identity(),
        )
    }

    #[test]
    fn two_cubes_touch_only_when_their_faces_meet() {
        let c = cube(0.05);
        // 0.1 m cubes 0.105 m apart between centres: 5 mm between the faces
        assert!(!hulls_intersect(&c, &at(0.0), &c, &at(0.105)));
        assert!((hulls_distance(&c, &at(0.0), &c, &at(0.105)) - 0.005).abs() < 1e-9);
        assert!(hulls_intersect(&c, &at(0.0), &c, &at(0.095)));
        assert_eq!(hulls_distance(&c, &at(0.0), &c, &at(0.095)), 0.0);
        let (centre, r) = hull_ball(&c, &at(1.0));
        assert!((centre - Vector3::new(1.0, 0.0, 0.0)).norm() < 1e-12);
        assert!((r - 0.05 * 3f64.sqrt()).abs() < 1e-12);
    }
}

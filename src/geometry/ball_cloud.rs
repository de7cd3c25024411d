//! A point cloud as a solid: every point a ball of one radius (world frame, m), with a
//! k-d tree (kiddo's, as the grasp clouds use) to find the points near a hull. The
//! narrow phase asks whether a link hull touches the balls, and how far it is from
//! them.

use kiddo::{ImmutableKdTree, SquaredEuclidean};
use nalgebra::{Point3, Vector3};
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::query::PointQuery;

use super::ConvexHull;
use super::hull_pair::ball_of;
use crate::math::Pose;

/// Points grown into balls of one radius.
pub struct BallCloud {
    points: Vec<[f64; 3]>,
    radius: f64,
    tree: ImmutableKdTree<f64, 3>,
}

impl std::fmt::Debug for BallCloud {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("BallCloud")
            .field("points", &self.points.len())
            .field("radius", &self.radius)
            .finish()
    }
}

impl BallCloud {
    /// `points` (m), each a ball of `radius` (m, finite and not negative).
    pub fn new(points: Vec<[f64; 3]>, radius: f64) -> Result<Self, String> {
        if points.is_empty() {
            return Err("a cloud of no points".into());
        }
        if !(radius.is_finite() && radius >= 0.0) {
            return Err(format!("ball radius {radius}: must be finite, at least 0"));
        }
        let tree = ImmutableKdTree::<f64, 3>::new_from_slice(&points)
            .map_err(|e| format!("cannot index the cloud: {e:?}"))?;
        Ok(Self {
            points,
            radius,
            tree,
        })
    }

    /// How many points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// Never: a cloud has a point at least.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Each ball's radius (m).
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// The points within `reach` of `centre`.
    fn within(&self, centre: &Vector3<f64>, reach: f64) -> impl Iterator<Item = Vector3<f64>> {
        self.tree
            .query(&[centre.x, centre.y, centre.z])
            .within::<SquaredEuclidean<f64>>(reach * reach)
            .unsorted()
            .execute()
            .into_iter()
            .map(|r| Vector3::from(self.points[r.item as usize]))
    }

    /// The point nearest `centre`.
    fn nearest(&self, centre: &Vector3<f64>) -> Vector3<f64> {
        let k = std::num::NonZero::<usize>::MIN;
        let near = self
            .tree
            .query(&[centre.x, centre.y, centre.z])
            .nearest_n::<SquaredEuclidean<f64>>(k)
            .execute();
        let i = near.first().map_or(0, |r| r.item as usize);
        Vector3::from(self.points[i])
    }

    /// Does `hull` at `world_from_hull` touch or overlap a ball?
    pub fn hull_touches(&self, hull: &ConvexHull, world_from_hull: &Pose) -> bool {
        let (centre, reach) = world_ball(hull, world_from_hull);
        let hull_from_world = world_from_hull.inverse();
        let r = self.radius;
        self.within(&centre, reach + r).any(|p| {
            let p = (hull_from_world * Point3::from(p)).coords;
            point_distance(hull, &p, r) <= r
        })
    }

    /// The distance (m) from `hull` at `world_from_hull` to the nearest ball; 0 when
    /// they touch.
    pub fn hull_distance(&self, hull: &ConvexHull, world_from_hull: &Pose) -> f64 {
        let (centre, reach) = world_ball(hull, world_from_hull);
        let hull_from_world = world_from_hull.inverse();
        let r = self.radius;
        let local = |p: Vector3<f64>| (hull_from_world * Point3::from(p)).coords;
        // the point nearest the hull's ball bounds the answer; a nearer one lies within
        // the ball grown by that bound
        let bound =
            (point_distance(hull, &local(self.nearest(&centre)), f64::INFINITY) - r).max(0.0);
        self.within(&centre, reach + bound + r)
            .map(|p| (point_distance(hull, &local(p), f64::INFINITY) - r).max(0.0))
            .fold(bound, f64::min)
    }
}

/// A ball (centre, radius; world frame) holding `hull` at `world_from_hull`.
fn world_ball(hull: &ConvexHull, world_from_hull: &Pose) -> (Vector3<f64>, f64) {
    let (c, r) = ball_of(&hull.vertices);
    ((world_from_hull * Point3::from(c)).coords, r)
}

/// The distance (m) from `p` (hull frame) to `hull`: 0 inside. Beyond `enough` it may
/// answer any distance beyond `enough` (one plane tells).
fn point_distance(hull: &ConvexHull, p: &Vector3<f64>, enough: f64) -> f64 {
    let mut most = f64::NEG_INFINITY;
    for h in &hull.planes {
        most = most.max(h[0] * p.x + h[1] * p.y + h[2] * p.z - h[3]);
    }
    if most <= 0.0 {
        return 0.0;
    }
    if most > enough {
        return most;
    }
    hull.shape
        .distance_to_local_point(PVec::new(p.x, p.y, p.z), true)
        .max(0.0)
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

    #[test]
    fn a_hull_touches_a_ball_within_its_radius_and_not_beyond() {
        let cloud = BallCloud::new(vec![[0.0, 0.0, 0.0], [1.0, 0.0, 0.0]], 0.01).unwrap();
        let hull = cube(0.05);
        let at = |x: f64, y: f64| Pose::translation(x, y, 0.0);
        // face 9 mm from the first point: touches its ball; 11 mm: clear by 1 mm
        assert!(cloud.hull_touches(&hull, &at(0.059, 0.0)));
        assert!(!cloud.hull_touches(&hull, &at(0.061, 0.0)));
        assert!((cloud.hull_distance(&hull, &at(0.061, 0.0)) - 0.001).abs() < 1e-9);
        // a corner: the distance is along the diagonal, not a plane's
        let d = cloud.hull_distance(&hull, &at(0.06, 0.06));
        assert!((d - (0.01 * 2f64.sqrt() - 0.01)).abs() < 1e-9, "{d}");
        assert!(!cloud.hull_touches(&hull, &at(0.06, 0.06)));
        // a point inside the hull
        assert!(cloud.hull_touches(&hull, &at(1.02, 0.0)));
        assert_eq!(cloud.hull_distance(&hull, &at(1.02, 0.0)), 0.0);
        // between the two points, far from both
        assert!(!cloud.hull_touches(&hull, &at(0.5, 0.0)));
        assert!((cloud.hull_distance(&hull, &at(0.5, 0.0)) - 0.44).abs() < 1e-9);
        // rotated: a cube turned 45 degrees about z reaches 0.05 sqrt 2 along x
        let turned = Pose::from_parts(
            nalgebra::Translation3::new(0.08, 0.0, 0.0),
            nalgebra::Rotation3::from_euler_angles(0.0, 0.0, std::f64::consts::FRAC_PI_4),
        );
        assert!(cloud.hull_touches(&hull, &turned));
        assert!(BallCloud::new(Vec::new(), 0.01).is_err());
        assert!(BallCloud::new(vec![[0.0; 3]], f64::NAN).is_err());
    }
}

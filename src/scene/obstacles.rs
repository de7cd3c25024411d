//! Convex obstacles as half-space sets `{x : n_h . x <= o_h}` (paper eq. 10), world frame.

use nalgebra::Vector3;

/// A validated convex obstacle: unit normals.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Name from the scene (`name#k` for the pieces of a mesh or a cloud,
    /// `name/link` for an environment's links).
    pub name: String,
    /// The scene obstacle it belongs to: `name` itself, or the mesh, cloud or
    /// environment that made this piece. Allowed contacts and live tracks may name it.
    pub group: String,
    /// `[nx, ny, nz, o]` in the world frame: inside is `n . x <= o`, `|n| = 1`.
    pub planes: Vec<[f64; 4]>,
    /// The same planes in the obstacle's own frame (a box centred on its origin).
    pub local_planes: Vec<[f64; 4]>,
    /// The obstacle's pose as the scene gives it; a tracked pose replaces it.
    pub world_from_obstacle: crate::robot::Pose,
    /// The smallest width (m) across opposite faces; infinite when unbounded.
    pub min_dimension: f64,
    /// Per body point, whether an allowed contact skips it for this obstacle (one
    /// entry per body point of the scene); `None`: none skipped.
    pub(crate) skips: Option<Vec<bool>>,
}

impl Obstacle {
    /// Per body point, whether an allowed contact skips it here; `None`: none is.
    pub fn skipped_points(&self) -> Option<&[bool]> {
        self.skips.as_deref()
    }

    /// World planes with the obstacle at `world_from_obstacle`.
    pub fn planes_at(&self, world_from_obstacle: &crate::robot::Pose) -> Vec<[f64; 4]> {
        transform_planes(&self.local_planes, world_from_obstacle)
    }
}

/// Planes `n . x <= o` in frame `b`, moved to frame `a` by `a_from_b`: `n' = R n`,
/// `o' = o + n' . t`.
pub fn transform_planes(planes: &[[f64; 4]], a_from_b: &crate::robot::Pose) -> Vec<[f64; 4]> {
    planes
        .iter()
        .map(|p| {
            let n = a_from_b.rotation * Vector3::new(p[0], p[1], p[2]);
            [n.x, n.y, n.z, p[3] + n.dot(&a_from_b.translation.vector)]
        })
        .collect()
}

/// Planes from rows `[nx, ny, nz, o]`: normals normalised; a zero normal is an error.
pub fn normalise_planes(rows: &[[f64; 4]]) -> Result<Vec<[f64; 4]>, String> {
    rows.iter()
        .enumerate()
        .map(|(i, r)| {
            if !r.iter().all(|v| v.is_finite()) {
                return Err(format!("plane {} {r:?} is not finite", i + 1));
            }
            let n = Vector3::new(r[0], r[1], r[2]);
            let len = n.norm();
            if len < 1e-12 {
                return Err(format!(
                    "plane {} has a zero normal (degenerate plane)",
                    i + 1
                ));
            }
            Ok([r[0] / len, r[1] / len, r[2] / len, r[3] / len])
        })
        .collect()
}

/// Width across pairs of opposite planes; infinite when no plane has an opposite.
/// Errors when a pair leaves nothing inside (the obstacle would be empty).
pub fn min_width_of_planes(planes: &[[f64; 4]]) -> Result<f64, String> {
    let mut w = f64::INFINITY;
    for (i, a) in planes.iter().enumerate() {
        for b in &planes[i + 1..] {
            let dot = a[0] * b[0] + a[1] * b[1] + a[2] * b[2];
            if dot < -1.0 + 1e-9 {
                let width = a[3] + b[3];
                if width < 0.0 {
                    return Err(format!(
                        "opposite planes {a:?} and {b:?} leave nothing inside"
                    ));
                }
                w = w.min(width);
            }
        }
    }
    Ok(w)
}

/// The six planes of a box (centre m, full size m, rotation) in the world frame.
pub fn box_planes(
    centre: [f64; 3],
    size: [f64; 3],
    rot: &nalgebra::Rotation3<f64>,
) -> Vec<[f64; 4]> {
    let c = Vector3::from(centre);
    let mut out = Vec::with_capacity(6);
    for (a, s) in size.iter().enumerate() {
        let u: Vector3<f64> = rot.matrix().column(a).into_owned();
        let h = 0.5 * s;
        out.push([u.x, u.y, u.z, u.dot(&c) + h]);
        out.push([-u.x, -u.y, -u.z, -u.dot(&c) + h]);
    }
    out
}

/// Most points of a hull obstacle.
pub const MAX_HULL_POINTS: usize = 100_000;

/// Planes of the convex hull of `points` (parry3d's quickhull, through
/// [`crate::geometry::ConvexHull`]) and its thickness (m). Errors for fewer than 4
/// points, repeated, collinear, coplanar or nearly flat points (thinner than
/// [`crate::geometry::MIN_HULL_THICKNESS`]), or more faces than the narrow phase takes.
pub fn hull_planes(points: &[[f64; 3]]) -> Result<(Vec<[f64; 4]>, f64), String> {
    if points.len() > MAX_HULL_POINTS {
        return Err(format!(
            "a hull takes at most {MAX_HULL_POINTS} points, got {}",
            points.len()
        ));
    }
    let hull = crate::geometry::ConvexHull::from_points(points)?;
    if hull.planes.len() > crate::geometry::MAX_NARROW_PLANES {
        return Err(format!(
            "the hull has {} faces: an obstacle takes at most {}",
            hull.planes.len(),
            crate::geometry::MAX_NARROW_PLANES
        ));
    }
    Ok((hull.planes.clone(), hull.thickness))
}

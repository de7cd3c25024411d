//! Convex obstacles as half-space sets `{x : n_h . x <= o_h}` (paper eq. 10), world frame.

use nalgebra::Vector3;

/// A validated convex obstacle: unit normals.
#[derive(Debug, Clone, PartialEq)]
pub struct Obstacle {
    /// Name from the scene.
    pub name: String,
    /// `[nx, ny, nz, o]` in the world frame: inside is `n . x <= o`, `|n| = 1`.
    pub planes: Vec<[f64; 4]>,
    /// The same planes in the obstacle's own frame (a box centred on its origin).
    pub local_planes: Vec<[f64; 4]>,
    /// The obstacle's pose as the scene gives it; a tracked pose replaces it.
    pub world_from_obstacle: crate::robot::Pose,
    /// The smallest width (m) across opposite faces; infinite when unbounded.
    pub min_dimension: f64,
}

impl Obstacle {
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

/// Planes of the convex hull of `points` (brute force over point triples; up to 64
/// points). Errors for fewer than 4 points or coplanar points.
pub fn hull_planes(points: &[[f64; 3]]) -> Result<(Vec<[f64; 4]>, f64), String> {
    if points.len() < 4 {
        return Err(format!(
            "a hull needs at least 4 points, got {}",
            points.len()
        ));
    }
    if points.len() > 64 {
        return Err(format!(
            "a hull takes at most 64 points, got {}",
            points.len()
        ));
    }
    let p: Vec<Vector3<f64>> = points.iter().map(|v| Vector3::from(*v)).collect();
    let scale = p.iter().map(|v| v.norm()).fold(1e-3, f64::max);
    let eps = 1e-9 * scale;
    let mut planes: Vec<[f64; 4]> = Vec::new();
    for i in 0..p.len() {
        for j in i + 1..p.len() {
            for k in j + 1..p.len() {
                let n = (p[j] - p[i]).cross(&(p[k] - p[i]));
                let len = n.norm();
                if len < 1e-12 * scale * scale {
                    continue;
                }
                let n = n / len;
                let o = n.dot(&p[i]);
                let (mut above, mut below) = (false, false);
                for q in &p {
                    let s = n.dot(q) - o;
                    above |= s > eps;
                    below |= s < -eps;
                }
                let plane = match (above, below) {
                    (false, true) => [n.x, n.y, n.z, o],
                    (true, false) => [-n.x, -n.y, -n.z, -o],
                    (false, false) => {
                        return Err("hull points are coplanar (a flat obstacle)".into());
                    }
                    (true, true) => continue,
                };
                let dup = planes.iter().any(|q| {
                    (0..4)
                        .all(|t| (q[t] - plane[t]).abs() < 1e-9 * if t == 3 { scale } else { 1.0 })
                });
                if !dup {
                    planes.push(plane);
                }
            }
        }
    }
    let width = planes
        .iter()
        .map(|h| {
            let n = Vector3::new(h[0], h[1], h[2]);
            let (lo, hi) = p
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), q| {
                    let s = n.dot(q);
                    (lo.min(s), hi.max(s))
                });
            hi - lo
        })
        .fold(f64::INFINITY, f64::min);
    Ok((planes, width))
}

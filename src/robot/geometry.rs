//! Collision primitives of links (from URDF) and their surface samples.

use nalgebra::{Point3, Vector3};

use crate::math::pose::Pose;

/// A collision primitive in its own frame (URDF conventions: cylinders and capsules
/// along local z, centred on the origin; boxes centred; metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum ShapeKind {
    /// Full edge lengths (m).
    Box { size: [f64; 3] },
    /// Radius and length (m), along z.
    Cylinder { radius: f64, length: f64 },
    /// Radius and length of the straight part (m), along z.
    Capsule { radius: f64, length: f64 },
    /// Radius (m).
    Sphere { radius: f64 },
}

/// A collision primitive placed on a link.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Shape {
    /// The primitive's frame in the link frame.
    pub link_from_shape: Pose,
    /// The primitive.
    pub kind: ShapeKind,
}

impl ShapeKind {
    /// Dimensions must be finite and non-negative.
    pub fn validate(&self) -> Result<(), String> {
        let dims: Vec<f64> = match *self {
            ShapeKind::Box { size } => size.to_vec(),
            ShapeKind::Cylinder { radius, length } | ShapeKind::Capsule { radius, length } => {
                vec![radius, length]
            }
            ShapeKind::Sphere { radius } => vec![radius],
        };
        if dims.iter().all(|d| d.is_finite() && *d >= 0.0) {
            Ok(())
        } else {
            Err(format!("{self:?} has a negative or non-finite dimension"))
        }
    }
}

fn linspace(a: f64, b: f64, n: usize) -> impl Iterator<Item = f64> {
    (0..n).map(move |i| {
        if n == 1 {
            0.5 * (a + b)
        } else {
            a + (b - a) * i as f64 / (n - 1) as f64
        }
    })
}

fn count(len: f64, spacing: f64) -> usize {
    ((len / spacing).ceil() as usize).max(1) + 1
}

fn ring(out: &mut Vec<Point3<f64>>, r: f64, z: f64, spacing: f64) {
    let n = ((std::f64::consts::TAU * r / spacing).ceil() as usize).max(8);
    for k in 0..n {
        let a = std::f64::consts::TAU * k as f64 / n as f64;
        out.push(Point3::new(r * a.cos(), r * a.sin(), z));
    }
}

fn disk(out: &mut Vec<Point3<f64>>, r: f64, z: f64, spacing: f64) {
    for rr in linspace(0.0, r, count(r, spacing)) {
        if rr == 0.0 {
            out.push(Point3::new(0.0, 0.0, z));
        } else {
            ring(out, rr, z, spacing);
        }
    }
}

/// Points on a sphere's surface (or a hemisphere, `sign` = +1 / -1 for z >= 0 / z <= 0; 0 for all).
fn sphere(out: &mut Vec<Point3<f64>>, r: f64, cz: f64, sign: f64, spacing: f64) {
    let n_lat = count(std::f64::consts::PI * r, spacing);
    for phi in linspace(0.0, std::f64::consts::PI, n_lat) {
        let z = r * phi.cos();
        if sign * z < 0.0 {
            continue;
        }
        let rr = r * phi.sin();
        if rr < 1e-12 {
            out.push(Point3::new(0.0, 0.0, cz + z));
        } else {
            ring(out, rr, cz + z, spacing);
        }
    }
}

impl ShapeKind {
    /// The URDF element name.
    pub fn name(&self) -> &'static str {
        match self {
            ShapeKind::Box { .. } => "box",
            ShapeKind::Cylinder { .. } => "cylinder",
            ShapeKind::Capsule { .. } => "capsule",
            ShapeKind::Sphere { .. } => "sphere",
        }
    }
}

/// Segments around round primitives in their enclosing polytopes.
const ROUND_SEGMENTS: usize = 32;

/// Segments of a capsule obstacle's polytope: with 32, its two caps and side have 544
/// faces, past what an obstacle takes ([`crate::geometry::MAX_NARROW_PLANES`]).
const OBSTACLE_CAPSULE_SEGMENTS: usize = 24;

/// Unit-sphere directions on a latitude-longitude grid (poles included), `segments`
/// around.
fn sphere_dirs(segments: usize) -> Vec<Vector3<f64>> {
    let n_lat = segments / 2;
    let mut out = vec![Vector3::z(), -Vector3::z()];
    for i in 1..n_lat {
        let phi = std::f64::consts::PI * i as f64 / n_lat as f64;
        for k in 0..segments {
            let a = std::f64::consts::TAU * k as f64 / segments as f64;
            out.push(Vector3::new(
                phi.sin() * a.cos(),
                phi.sin() * a.sin(),
                phi.cos(),
            ));
        }
    }
    out
}

impl Shape {
    /// A convex polytope (link frame) that encloses the primitive: a box exactly;
    /// round primitives by a polytope whose faces all lie outside the surface.
    pub fn enclosing_hull(&self) -> Result<crate::geometry::ConvexHull, String> {
        self.enclosing_hull_with(ROUND_SEGMENTS)
    }

    /// [`Shape::enclosing_hull`] for an obstacle: within the faces an obstacle takes
    /// (a capsule's polytope is coarser, still enclosing).
    pub fn enclosing_obstacle_hull(&self) -> Result<crate::geometry::ConvexHull, String> {
        match self.kind {
            ShapeKind::Capsule { .. } => self.enclosing_hull_with(OBSTACLE_CAPSULE_SEGMENTS),
            _ => self.enclosing_hull(),
        }
    }

    fn enclosing_hull_with(&self, segments: usize) -> Result<crate::geometry::ConvexHull, String> {
        let mut local: Vec<Vector3<f64>> = Vec::new();
        match self.kind {
            ShapeKind::Box { size } => {
                for i in 0..8 {
                    local.push(Vector3::new(
                        if i & 1 == 0 { -0.5 } else { 0.5 } * size[0],
                        if i & 2 == 0 { -0.5 } else { 0.5 } * size[1],
                        if i & 4 == 0 { -0.5 } else { 0.5 } * size[2],
                    ));
                }
            }
            ShapeKind::Cylinder { radius, length } => {
                // a circumscribed prism: its side faces touch the cylinder
                let rr = radius / (std::f64::consts::PI / segments as f64).cos();
                for k in 0..segments {
                    let a = std::f64::consts::TAU * k as f64 / segments as f64;
                    for z in [-0.5 * length, 0.5 * length] {
                        local.push(Vector3::new(rr * a.cos(), rr * a.sin(), z));
                    }
                }
            }
            ShapeKind::Sphere { radius } | ShapeKind::Capsule { radius, .. } => {
                let half = match self.kind {
                    ShapeKind::Capsule { length, .. } => 0.5 * length,
                    _ => 0.0,
                };
                // grow the unit grid until its hull's faces clear the unit sphere
                let dirs = sphere_dirs(segments);
                let pts: Vec<[f64; 3]> = dirs.iter().map(|d| [d.x, d.y, d.z]).collect();
                let unit = crate::geometry::ConvexHull::from_points(&pts)?;
                let grow = 1.0 / unit.depth(&Vector3::zeros());
                for d in &dirs {
                    let p = d * radius * grow;
                    local.push(p + Vector3::new(0.0, 0.0, half));
                    if half > 0.0 {
                        local.push(p - Vector3::new(0.0, 0.0, half));
                    }
                }
            }
        }
        let pts: Vec<[f64; 3]> = local
            .iter()
            .map(|v| {
                let p = self.link_from_shape * Point3::from(*v);
                [p.x, p.y, p.z]
            })
            .collect();
        crate::geometry::ConvexHull::from_points(&pts)
    }

    /// Points on the surface of the primitive, in the link frame, no farther than
    /// about `spacing` (m) from each other along the surface.
    pub fn surface_samples(&self, spacing: f64) -> Vec<Point3<f64>> {
        let mut out = Vec::new();
        match self.kind {
            ShapeKind::Sphere { radius } => sphere(&mut out, radius, 0.0, 0.0, spacing),
            ShapeKind::Cylinder { radius, length } => {
                let h = 0.5 * length;
                for z in linspace(-h, h, count(length, spacing)) {
                    ring(&mut out, radius, z, spacing);
                }
                disk(&mut out, radius, -h, spacing);
                disk(&mut out, radius, h, spacing);
            }
            ShapeKind::Capsule { radius, length } => {
                let h = 0.5 * length;
                for z in linspace(-h, h, count(length, spacing)) {
                    ring(&mut out, radius, z, spacing);
                }
                sphere(&mut out, radius, h, 1.0, spacing);
                let mut low = Vec::new();
                sphere(&mut low, radius, 0.0, -1.0, spacing);
                out.extend(low.into_iter().map(|p| Point3::new(p.x, p.y, p.z - h)));
            }
            ShapeKind::Box { size } => {
                let h = Vector3::from(size) * 0.5;
                for axis in 0..3 {
                    let (u, v) = ((axis + 1) % 3, (axis + 2) % 3);
                    for s in [-1.0, 1.0] {
                        for a in linspace(-h[u], h[u], count(size[u], spacing)) {
                            for b in linspace(-h[v], h[v], count(size[v], spacing)) {
                                let mut p = Point3::origin();
                                p[axis] = s * h[axis];
                                p[u] = a;
                                p[v] = b;
                                out.push(p);
                            }
                        }
                    }
                }
            }
        }
        out.into_iter().map(|p| self.link_from_shape * p).collect()
    }

    /// Sphere centres along the primitive's main axis, in the link frame, about one
    /// cross-section radius apart (the `collision` body-point rule).
    pub fn axis_centres(&self) -> Vec<Point3<f64>> {
        let (half_len, cross) = match self.kind {
            ShapeKind::Sphere { .. } => (0.0, 1.0),
            ShapeKind::Cylinder { radius, length } | ShapeKind::Capsule { radius, length } => {
                (0.5 * length, radius)
            }
            ShapeKind::Box { size } => {
                // along the longest edge; rotate so that edge is "z"
                let (i, _) = size
                    .iter()
                    .enumerate()
                    .fold((0, f64::MIN), |b, (i, &s)| if s > b.1 { (i, s) } else { b });
                let others: Vec<f64> = (0..3).filter(|&k| k != i).map(|k| size[k]).collect();
                let cross = 0.5 * (others[0].powi(2) + others[1].powi(2)).sqrt();
                let hl = 0.5 * size[i];
                let k = ((2.0 * hl / cross.max(1e-6)).ceil() as usize).max(1);
                return (0..k)
                    .map(|j| {
                        let mut p = Point3::origin();
                        p[i] = -hl + (j as f64 + 0.5) * 2.0 * hl / k as f64;
                        self.link_from_shape * p
                    })
                    .collect();
            }
        };
        let k = ((2.0 * half_len / cross.max(1e-6)).ceil() as usize).max(1);
        (0..k)
            .map(|j| {
                let z = -half_len + (j as f64 + 0.5) * 2.0 * half_len / k as f64;
                self.link_from_shape * Point3::new(0.0, 0.0, z)
            })
            .collect()
    }
}

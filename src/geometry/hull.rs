//! Convex hulls of link geometry: vertices, outward face planes and parry3d's
//! polyhedron for GJK, all in the frame the points were given in (m).

use nalgebra::Vector3;
use parry3d_f64::math::Vector as PVec;
use parry3d_f64::shape::ConvexPolyhedron;

/// Axis-aligned bounds `(lo, hi)` of points (m); +inf/-inf for none.
pub fn bounds<'a>(
    points: impl IntoIterator<Item = &'a Vector3<f64>>,
) -> (Vector3<f64>, Vector3<f64>) {
    points.into_iter().fold(
        (
            Vector3::repeat(f64::INFINITY),
            Vector3::repeat(f64::NEG_INFINITY),
        ),
        |(lo, hi), v| (lo.inf(v), hi.sup(v)),
    )
}

/// Hulls thinner than this (m) across any face pair are rejected as degenerate.
pub const MIN_HULL_THICKNESS: f64 = 1e-4;

/// A convex polytope given by its vertices (the hull of some points).
#[derive(Clone)]
pub struct ConvexHull {
    /// Hull vertices (m).
    pub vertices: Vec<Vector3<f64>>,
    /// Hull triangles (indices into `vertices`), outward wound.
    pub triangles: Vec<[u32; 3]>,
    /// Face planes `[nx, ny, nz, o]`: inside is `n . x <= o`, `|n| = 1`.
    pub planes: Vec<[f64; 4]>,
    /// The smallest width across the hull (m): the thinnest slab holding it, over face normals.
    pub thickness: f64,
    pub(crate) shape: ConvexPolyhedron,
    /// The same polytope with a hill-climbing support map (for GJK with many vertices).
    pub(crate) climb: ClimbHull,
}

/// A convex hull whose support point is found by climbing its vertex graph from the
/// best of a few extreme vertices: a few dozen dot products instead of one per
/// vertex (a fine mesh's hull has thousands).
#[derive(Clone)]
pub(crate) struct ClimbHull {
    vertices: Vec<PVec>,
    neighbours: Vec<Vec<u32>>,
    /// Starting vertices: the extremes along the 26 directions of `STARTS`.
    starts: Vec<(PVec, u32)>,
}

impl ClimbHull {
    fn new(points: &[Vector3<f64>], triangles: &[[u32; 3]]) -> ClimbHull {
        let vertices: Vec<PVec> = points.iter().map(|v| PVec::new(v.x, v.y, v.z)).collect();
        let mut neighbours = vec![Vec::new(); vertices.len()];
        for t in triangles {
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

impl std::fmt::Debug for ConvexHull {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ConvexHull")
            .field("vertices", &self.vertices.len())
            .field("planes", &self.planes.len())
            .field("thickness", &self.thickness)
            .finish()
    }
}

impl PartialEq for ConvexHull {
    fn eq(&self, other: &Self) -> bool {
        self.vertices == other.vertices && self.triangles == other.triangles
    }
}

impl ConvexHull {
    /// The convex hull of `points` (m). Errors for fewer than 4 points, non-finite
    /// values, or a hull thinner than [`MIN_HULL_THICKNESS`] (flat or collinear points).
    pub fn from_points(points: &[[f64; 3]]) -> Result<ConvexHull, String> {
        if points.len() < 4 {
            return Err(format!(
                "a hull needs at least 4 points, got {}",
                points.len()
            ));
        }
        if let Some(p) = points.iter().find(|p| !p.iter().all(|v| v.is_finite())) {
            return Err(format!("point {p:?} is not finite"));
        }
        let pv: Vec<PVec> = points.iter().map(|p| PVec::new(p[0], p[1], p[2])).collect();
        let (verts, tris) = parry3d_f64::transformation::try_convex_hull(&pv)
            .map_err(|e| format!("no convex hull (flat, collinear or repeated points?): {e:?}"))?;
        let vertices: Vec<Vector3<f64>> =
            verts.iter().map(|v| Vector3::new(v.x, v.y, v.z)).collect();
        let centroid = vertices.iter().sum::<Vector3<f64>>() / vertices.len().max(1) as f64;
        let mut planes: Vec<[f64; 4]> = Vec::new();
        let mut triangles = Vec::with_capacity(tris.len());
        for t in &tris {
            let (a, b, c) = (
                vertices[t[0] as usize],
                vertices[t[1] as usize],
                vertices[t[2] as usize],
            );
            let n = (b - a).cross(&(c - a));
            let len = n.norm();
            if len.is_nan() || len <= 1e-18 {
                continue;
            }
            let mut n = n / len;
            let mut tri = *t;
            if n.dot(&(a - centroid)) < 0.0 {
                n = -n;
                tri = [t[0], t[2], t[1]];
            }
            triangles.push(tri);
            let o = n.dot(&a);
            let dup = planes.iter().any(|q| {
                (q[0] - n.x).abs() < 1e-9
                    && (q[1] - n.y).abs() < 1e-9
                    && (q[2] - n.z).abs() < 1e-9
                    && (q[3] - o).abs() < 1e-9
            });
            if !dup {
                planes.push([n.x, n.y, n.z, o]);
            }
        }
        let thickness = planes
            .iter()
            .map(|h| {
                let n = Vector3::new(h[0], h[1], h[2]);
                let lo = vertices
                    .iter()
                    .map(|v| n.dot(v))
                    .fold(f64::INFINITY, f64::min);
                h[3] - lo
            })
            .fold(f64::INFINITY, f64::min);
        if thickness.is_nan() || thickness < MIN_HULL_THICKNESS || planes.len() < 4 {
            return Err(format!(
                "the points are (nearly) flat: the hull is {thickness:.2e} m thick, less than {MIN_HULL_THICKNESS} m"
            ));
        }
        let shape = ConvexPolyhedron::from_convex_mesh(verts, &tris)
            .ok_or_else(|| "parry3d rejected the hull".to_string())?;
        let climb = ClimbHull::new(&vertices, &triangles);
        Ok(ConvexHull {
            climb,
            vertices,
            triangles,
            planes,
            thickness,
            shape,
        })
    }

    /// Distance (m) from `p` to the hull's boundary, positive inside:
    /// `min_f (o_f - n_f . p)`. Negative values are a lower bound on how far outside.
    pub fn depth(&self, p: &Vector3<f64>) -> f64 {
        self.planes
            .iter()
            .map(|h| h[3] - (h[0] * p.x + h[1] * p.y + h[2] * p.z))
            .fold(f64::INFINITY, f64::min)
    }

    /// Axis-aligned bounds (m).
    pub fn aabb(&self) -> (Vector3<f64>, Vector3<f64>) {
        bounds(&self.vertices)
    }

    /// The mean of the vertices (inside the hull).
    pub fn centroid(&self) -> Vector3<f64> {
        self.vertices.iter().sum::<Vector3<f64>>() / self.vertices.len() as f64
    }
}

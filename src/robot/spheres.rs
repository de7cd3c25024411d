//! Body spheres fitted to link hulls: the broad phase of the collision verdict.
//!
//! For one convex hull `H = {x : n_f . x <= o_f}`, a sphere centred at `c` inside `H`
//! with radius `r` sticks out of `H` by exactly `r - depth(c)`, where
//! `depth(c) = min_f (o_f - n_f . c)` (the ball `B(c, r)` lies in `H` grown by `t` iff
//! `r <= depth(c) + t`, by support functions). The fit:
//! 1. samples the hull's surface (every face point within `eps = spacing / sqrt(3)` of a
//!    sample, vertices included) and its inside (a grid);
//! 2. picks centres from an inside grid by lazy greedy set cover, each allowed the
//!    radius `depth(c) + tolerance - eps`;
//! 3. gives each sample to the sphere that covers it with the least overshoot, shrinks
//!    every sphere to its farthest sample, and grows every radius by `eps`, so the union
//!    covers the whole surface, not only the samples.
//!
//! Every sphere then sticks out of the hull by at most `tolerance`. The fit is
//! deterministic and cached by hull content and parameters, in memory and on disk.

use std::collections::{BinaryHeap, HashMap};
use std::path::PathBuf;
use std::sync::{Mutex, OnceLock};

use nalgebra::Vector3;
use rayon::prelude::*;

use crate::geometry::ConvexHull;

/// Bumped whenever the fit changes what it computes (old cache files are ignored).
const FIT_VERSION: u64 = 2;

/// Sphere-fit tunables (metres).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SphereFitParams {
    /// Largest distance any sphere may stick out of its hull. Default 0.01 m.
    pub tolerance: f64,
    /// Surface sample spacing. Default 0.002 m (must be below `tolerance`); every
    /// radius is grown by `spacing / sqrt(3)` so the whole surface is covered.
    pub sample_spacing: f64,
    /// Spacing of the candidate centres inside the hull. Default 0.005 m (finer for
    /// thin hulls).
    pub candidate_spacing: f64,
}

impl Default for SphereFitParams {
    fn default() -> Self {
        Self {
            tolerance: 0.01,
            sample_spacing: 0.002,
            candidate_spacing: 0.005,
        }
    }
}

impl SphereFitParams {
    /// Check the tunables: finite, positive, `sample_spacing < tolerance`.
    pub fn validate(&self) -> Result<(), String> {
        let ok = |v: f64| v.is_finite() && v > 0.0;
        if !ok(self.tolerance) || self.tolerance > 1.0 {
            return Err(format!(
                "tolerance {} must be > 0 and at most 1 m",
                self.tolerance
            ));
        }
        if !ok(self.sample_spacing) || self.sample_spacing >= self.tolerance {
            return Err(format!(
                "sample spacing {} must be > 0 and below the tolerance {}",
                self.sample_spacing, self.tolerance
            ));
        }
        if !ok(self.candidate_spacing) {
            return Err(format!(
                "candidate spacing {} must be > 0",
                self.candidate_spacing
            ));
        }
        Ok(())
    }
}

/// One fitted sphere, in the frame of its hull.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FittedSphere {
    /// Centre (m).
    pub centre: [f64; 3],
    /// Radius (m).
    pub radius: f64,
}

/// The spheres of one hull and how far they stick out of it.
#[derive(Debug, Clone, PartialEq)]
pub struct HullFit {
    pub spheres: Vec<FittedSphere>,
    /// The largest distance (m) any sphere sticks out of the hull (exact).
    pub overshoot: f64,
}

/// Candidates, samples and work are capped so a huge hull cannot run away.
const MAX_SAMPLES: usize = 250_000;
const MAX_CANDIDATES: usize = 40_000;

pub(crate) fn surface_samples(hull: &ConvexHull, spacing: f64) -> Vec<Vector3<f64>> {
    let mut out = hull.vertices.clone();
    for t in &hull.triangles {
        let (a, b, c) = (
            hull.vertices[t[0] as usize],
            hull.vertices[t[1] as usize],
            hull.vertices[t[2] as usize],
        );
        let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
        let n = (longest / spacing).ceil().max(1.0) as usize;
        for i in 0..=n {
            for j in 0..=(n - i) {
                if (i == 0 && j == 0) || (i == n) || (j == n) {
                    continue; // corners are the vertices already
                }
                let (u, v) = (i as f64 / n as f64, j as f64 / n as f64);
                out.push(a + (b - a) * u + (c - a) * v);
            }
        }
    }
    out
}

fn grid_inside(hull: &ConvexHull, spacing: f64, min_depth: f64) -> Vec<Vector3<f64>> {
    let (lo, hi) = hull.aabb();
    let n = ((hi - lo) / spacing).map(|v| v.floor() as usize + 1);
    let off =
        (hi - lo - Vector3::new(n.x as f64 - 1.0, n.y as f64 - 1.0, n.z as f64 - 1.0) * spacing)
            * 0.5;
    let mut out = Vec::new();
    for i in 0..n.x {
        for j in 0..n.y {
            for k in 0..n.z {
                let p = lo + off + Vector3::new(i as f64, j as f64, k as f64) * spacing;
                if hull.depth(&p) > min_depth {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// A uniform grid over sample indices, for "samples within r of c" queries.
struct SampleGrid {
    lo: Vector3<f64>,
    cell: f64,
    dims: [usize; 3],
    cells: Vec<Vec<u32>>,
}

impl SampleGrid {
    fn new(samples: &[Vector3<f64>], cell: f64) -> Self {
        let mut lo = Vector3::repeat(f64::INFINITY);
        let mut hi = Vector3::repeat(f64::NEG_INFINITY);
        for p in samples {
            lo = lo.inf(p);
            hi = hi.sup(p);
        }
        let dims = [0, 1, 2].map(|a| (((hi[a] - lo[a]) / cell).floor() as usize + 1).min(512));
        let mut cells = vec![Vec::new(); dims[0] * dims[1] * dims[2]];
        let mut g = Self {
            lo,
            cell,
            dims,
            cells: Vec::new(),
        };
        for (i, p) in samples.iter().enumerate() {
            let c = g.cell_of(p);
            cells[(c[0] * dims[1] + c[1]) * dims[2] + c[2]].push(i as u32);
        }
        g.cells = cells;
        g
    }

    fn cell_of(&self, p: &Vector3<f64>) -> [usize; 3] {
        [0, 1, 2].map(|a| {
            (((p[a] - self.lo[a]) / self.cell).floor().max(0.0) as usize).min(self.dims[a] - 1)
        })
    }

    /// Call `f(i)` for every sample index `i` within `r` of `c` (candidates by cell).
    fn around(&self, c: &Vector3<f64>, r: f64, mut f: impl FnMut(u32)) {
        let a = self.cell_of(&(c - Vector3::repeat(r)));
        let b = self.cell_of(&(c + Vector3::repeat(r)));
        for i in a[0]..=b[0] {
            for j in a[1]..=b[1] {
                for k in a[2]..=b[2] {
                    for &s in &self.cells[(i * self.dims[1] + j) * self.dims[2] + k] {
                        f(s);
                    }
                }
            }
        }
    }
}

/// Fit spheres to one hull (not cached; see [`fit_hull_cached`]). Errors for bad
/// parameters and for a hull too large for the tolerance (more than 250,000 surface
/// samples at a spacing of 0.9 tolerance).
/// Surface samples [`surface_samples`] would make at `spacing`.
fn sample_count(hull: &ConvexHull, spacing: f64) -> f64 {
    hull.triangles
        .iter()
        .map(|t| {
            let (a, b, c) = (
                hull.vertices[t[0] as usize],
                hull.vertices[t[1] as usize],
                hull.vertices[t[2] as usize],
            );
            let longest = (b - a).norm().max((c - b).norm()).max((a - c).norm());
            let n = (longest / spacing).ceil().max(1.0);
            0.5 * (n + 1.0) * (n + 2.0)
        })
        .sum()
}

pub fn fit_hull(hull: &ConvexHull, params: &SphereFitParams) -> Result<HullFit, String> {
    params.validate()?;
    // surface sample spacing, coarser for huge hulls (it stays below the tolerance)
    let mut spacing = params.sample_spacing;
    while sample_count(hull, spacing) > MAX_SAMPLES as f64 {
        if spacing >= 0.9 * params.tolerance {
            let (lo, hi) = hull.aabb();
            return Err(format!(
                "a hull of {:.2} x {:.2} x {:.2} m needs more than {MAX_SAMPLES} surface samples at a {} m tolerance: raise body_points.tolerance",
                hi.x - lo.x,
                hi.y - lo.y,
                hi.z - lo.z,
                params.tolerance
            ));
        }
        spacing = (spacing * 1.25).min(0.9 * params.tolerance);
    }
    let eps = spacing / 3f64.sqrt();
    let reach = params.tolerance - eps;
    let mut samples = surface_samples(hull, spacing);
    let (lo, hi) = hull.aabb();
    let vol = (hi - lo).product();
    let mut g = params.candidate_spacing.min(hull.thickness / 4.0).max(1e-5);
    while vol / g.powi(3) > MAX_CANDIDATES as f64 {
        g *= 1.25;
    }
    samples.extend(grid_inside(hull, (2.0 * g).max(spacing), 0.0));
    let mut candidates = grid_inside(hull, g, 0.0);
    candidates.push(hull.centroid());
    let depth: Vec<f64> = candidates.iter().map(|c| hull.depth(c).max(0.0)).collect();
    let max_r = depth.iter().cloned().fold(0.0, f64::max) + reach;
    let grid = SampleGrid::new(&samples, (max_r / 2.0).max(spacing));

    let mut uncovered = vec![true; samples.len()];
    let mut left = samples.len();
    let count = |unc: &[bool], c: &Vector3<f64>, r: f64| -> usize {
        let mut n = 0;
        let r2 = r * r;
        grid.around(c, r, |s| {
            if unc[s as usize] && (samples[s as usize] - c).norm_squared() <= r2 {
                n += 1;
            }
        });
        n
    };
    let initial: Vec<usize> = (0..candidates.len())
        .into_par_iter()
        .map(|i| count(&uncovered, &candidates[i], depth[i] + reach))
        .collect();
    let mut heap: BinaryHeap<(usize, std::cmp::Reverse<usize>)> = initial
        .iter()
        .enumerate()
        .map(|(i, &n)| (n, std::cmp::Reverse(i)))
        .collect();
    // chosen (centre, allowed radius, depth)
    let mut chosen: Vec<(Vector3<f64>, f64, f64)> = Vec::new();
    while left > 0 {
        let pick = loop {
            let Some((n, std::cmp::Reverse(i))) = heap.pop() else {
                break None;
            };
            if n == 0 {
                break None;
            }
            let now = count(&uncovered, &candidates[i], depth[i] + reach);
            let next = heap.peek().map(|t| t.0).unwrap_or(0);
            if now >= next && now > 0 {
                break Some((candidates[i], depth[i] + reach, depth[i]));
            }
            if now > 0 {
                heap.push((now, std::cmp::Reverse(i)));
            }
        };
        // nothing inside covers what is left: a sphere on the first uncovered sample
        let (c, r, d) = pick.unwrap_or_else(|| {
            let s = uncovered.iter().position(|u| *u).unwrap_or(0);
            let d = hull.depth(&samples[s]).max(0.0);
            (samples[s], d + reach, d)
        });
        let r2 = r * r;
        grid.around(&c, r, |s| {
            let s = s as usize;
            if uncovered[s] && (samples[s] - c).norm_squared() <= r2 {
                uncovered[s] = false;
                left -= 1;
            }
        });
        chosen.push((c, r, d));
    }

    // drop spheres whose samples the others cover (smallest first)
    let mut cover_count = vec![0u32; samples.len()];
    for (c, r, _) in &chosen {
        let r2 = r * r;
        grid.around(c, *r, |s| {
            if (samples[s as usize] - c).norm_squared() <= r2 {
                cover_count[s as usize] += 1;
            }
        });
    }
    let mut order: Vec<usize> = (0..chosen.len()).collect();
    order.sort_by(|a, b| chosen[*a].1.total_cmp(&chosen[*b].1).then(a.cmp(b)));
    let mut keep = vec![true; chosen.len()];
    for k in order {
        let (c, r, _) = chosen[k];
        let r2 = r * r;
        let mut redundant = true;
        grid.around(&c, r, |s| {
            if (samples[s as usize] - c).norm_squared() <= r2 && cover_count[s as usize] < 2 {
                redundant = false;
            }
        });
        if redundant {
            keep[k] = false;
            grid.around(&c, r, |s| {
                if (samples[s as usize] - c).norm_squared() <= r2 {
                    cover_count[s as usize] -= 1;
                }
            });
        }
    }
    let chosen: Vec<(Vector3<f64>, f64, f64)> = chosen
        .into_iter()
        .zip(&keep)
        .filter(|(_, k)| **k)
        .map(|(c, _)| c)
        .collect();

    // each sample to the sphere that covers it with the least overshoot; shrink; grow by eps
    let mut need = vec![f64::NEG_INFINITY; chosen.len()];
    for p in &samples {
        let mut best: Option<(f64, usize, f64)> = None;
        for (k, (c, r, d)) in chosen.iter().enumerate() {
            let dist = (p - c).norm();
            if dist <= *r {
                let over = dist - d;
                if best.is_none_or(|b| over < b.0) {
                    best = Some((over, k, dist));
                }
            }
        }
        if let Some((_, k, dist)) = best {
            need[k] = need[k].max(dist);
        }
    }
    let mut spheres = Vec::new();
    let mut overshoot: f64 = 0.0;
    for ((c, _, _), n) in chosen.iter().zip(&need) {
        if n.is_finite() {
            let radius = n + eps;
            overshoot = overshoot.max(radius - hull.depth(c));
            spheres.push(FittedSphere {
                centre: [c.x, c.y, c.z],
                radius,
            });
        }
    }
    Ok(HullFit { spheres, overshoot })
}

/// FNV-1a over the hull's vertices and the parameters: the cache key.
fn key(hull: &ConvexHull, params: &SphereFitParams) -> u64 {
    let mut h: u64 = 0xcbf29ce484222325;
    let mut eat = |v: u64| {
        for b in v.to_le_bytes() {
            h ^= b as u64;
            h = h.wrapping_mul(0x100000001b3);
        }
    };
    eat(FIT_VERSION);
    for v in &hull.vertices {
        for x in v.iter() {
            eat(x.to_bits());
        }
    }
    eat(params.tolerance.to_bits());
    eat(params.sample_spacing.to_bits());
    eat(params.candidate_spacing.to_bits());
    h
}

/// Where fits are kept between runs: `POSTGRASP_CACHE_DIR`, else
/// `$XDG_CACHE_HOME/postgrasp`, else `$HOME/.cache/postgrasp`; `POSTGRASP_CACHE_DIR=off`
/// keeps them in memory only.
pub fn cache_dir() -> Option<PathBuf> {
    match std::env::var("POSTGRASP_CACHE_DIR") {
        Ok(v) if v == "off" => return None,
        Ok(v) if !v.is_empty() => return Some(PathBuf::from(v)),
        _ => {}
    }
    if let Ok(x) = std::env::var("XDG_CACHE_HOME")
        && !x.is_empty()
    {
        return Some(PathBuf::from(x).join("postgrasp"));
    }
    std::env::var("HOME")
        .ok()
        .filter(|h| !h.is_empty())
        .map(|h| PathBuf::from(h).join(".cache").join("postgrasp"))
}

#[derive(serde::Serialize, serde::Deserialize)]
struct CacheFile {
    version: u64,
    key: String,
    overshoot: f64,
    spheres: Vec<[f64; 4]>,
}

fn memory() -> &'static Mutex<HashMap<u64, HullFit>> {
    static M: OnceLock<Mutex<HashMap<u64, HullFit>>> = OnceLock::new();
    M.get_or_init(|| Mutex::new(HashMap::new()))
}

/// [`fit_hull`], cached by hull content and parameters (in memory, then on disk). A
/// cache that cannot be read or written is ignored: the fit is redone.
pub fn fit_hull_cached(hull: &ConvexHull, params: &SphereFitParams) -> Result<HullFit, String> {
    fit_hull_cached_or_fitted(hull, params, &|| {}).map(|(f, _)| f)
}

/// [`fit_hull_cached`], and whether the fit was made now (no cache held it);
/// `fitting` is called just before a fit is made.
pub fn fit_hull_cached_or_fitted(
    hull: &ConvexHull,
    params: &SphereFitParams,
    fitting: &dyn Fn(),
) -> Result<(HullFit, bool), String> {
    let k = key(hull, params);
    if let Ok(m) = memory().lock()
        && let Some(f) = m.get(&k)
    {
        return Ok((f.clone(), false));
    }
    let file = cache_dir().map(|d| d.join(format!("spheres-{k:016x}.json")));
    let from_disk = file.as_ref().and_then(|f| {
        let text = std::fs::read_to_string(f).ok()?;
        let c: CacheFile = serde_json::from_str(&text).ok()?;
        let valid = c.version == FIT_VERSION
            && c.key == format!("{k:016x}")
            && c.spheres.iter().flatten().all(|v| v.is_finite());
        valid.then(|| HullFit {
            spheres: c
                .spheres
                .iter()
                .map(|s| FittedSphere {
                    centre: [s[0], s[1], s[2]],
                    radius: s[3],
                })
                .collect(),
            overshoot: c.overshoot,
        })
    });
    let fitted_now = from_disk.is_none();
    let fit = match from_disk {
        Some(f) => f,
        None => {
            fitting();
            let f = fit_hull(hull, params)?;
            if let Some(path) = &file {
                let c = CacheFile {
                    version: FIT_VERSION,
                    key: format!("{k:016x}"),
                    overshoot: f.overshoot,
                    spheres: f
                        .spheres
                        .iter()
                        .map(|s| [s.centre[0], s.centre[1], s.centre[2], s.radius])
                        .collect(),
                };
                if let (Some(dir), Ok(text)) = (path.parent(), serde_json::to_string(&c)) {
                    // written whole through a temporary file; failure only costs a refit
                    let held = crate::tempfiles::TempPath::new(
                        path.with_extension(format!("tmp{}", std::process::id())),
                    );
                    let tmp = held.path();
                    let _ = std::fs::create_dir_all(dir)
                        .and_then(|_| std::fs::write(tmp, text))
                        .and_then(|_| std::fs::rename(tmp, path));
                    let _ = std::fs::remove_file(tmp);
                }
            }
            f
        }
    };
    if let Ok(mut m) = memory().lock() {
        m.insert(k, fit.clone());
    }
    Ok((fit, fitted_now))
}

//! Body points (paper eq. 8-9): points fixed on the links, each with a radius.
//!
//! A point is stored in the canonical moving frame that carries it, so its base-frame
//! position is one pose-times-point after `Chain::forward_moving`.

use nalgebra::{Point3, Vector3};

use rayon::prelude::*;

use super::kinematics::ChainData;
use super::model::Chain;
use super::spheres::{SphereFitParams, fit_hull_cached, fit_hull_cached_or_fitted};
use crate::error::{Error, Result};

/// Where the points go.
#[derive(Debug, Clone, PartialEq)]
pub enum PointRule {
    /// Spheres fitted to every collision hull of every link (chain and attached): they
    /// enclose the hull and stick out of it by at most the tolerance. The default.
    Fitted(SphereFitParams),
    /// The paper's rule: a point at every joint origin on the chain (every chain link
    /// frame) and one in the middle of every segment between consecutive origins, plus
    /// points on attached links with collision geometry (the fingers): their origin and
    /// the centre of each primitive.
    Paper,
    /// `n` evenly spaced points along each segment between consecutive chain-link
    /// origins (`n = 2` is the paper's rule), the tip origin, and the attached links as in `Paper`.
    PerSegment(usize),
    /// Points along the main axis of every collision primitive, about one
    /// cross-section radius apart: tight spheres for collision checking.
    Collision,
    /// An explicit list.
    Explicit(Vec<ExplicitPoint>),
}

/// One point of an explicit list.
#[derive(Debug, Clone, PartialEq)]
pub struct ExplicitPoint {
    /// Link name (on the chain or attached to it).
    pub link: String,
    /// Offset in the link frame (m).
    pub offset: [f64; 3],
    /// Radius (m); `None` takes the [`RadiusRule`].
    pub radius: Option<f64>,
}

/// What radius each point gets.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum RadiusRule {
    /// 0: the paper exactly.
    Zero,
    /// The same radius (m) for every point.
    Fixed(f64),
    /// Derived from the URDF collision geometry: the surface of every primitive is
    /// sampled; each sample is given to the nearest point on the same rigid body; each
    /// point's radius is the distance to its farthest sample plus the sample spacing,
    /// so the spheres enclose the link geometry.
    FromCollision,
}

/// Body-point tunables.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPointParams {
    /// Placement rule. Default: `Fitted` with the default tolerance (0.01 m).
    pub rule: PointRule,
    /// Radius rule for the other rules (`Fitted` sets its own radii). Default: `Zero`.
    pub radius: RadiusRule,
    /// Surface sample spacing for `FromCollision` (m). Default 0.005.
    pub sample_spacing: f64,
}

impl Default for BodyPointParams {
    fn default() -> Self {
        Self {
            rule: PointRule::Fitted(SphereFitParams::default()),
            radius: RadiusRule::Zero,
            sample_spacing: 0.005,
        }
    }
}

/// A body point.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPoint {
    /// Link it is fixed to.
    pub link: String,
    /// Offset in that link's frame (m).
    pub offset: [f64; 3],
    /// Radius (m), >= 0.
    pub radius: f64,
    /// The carrying moving frame (dof index), `None` on the base.
    pub moving: Option<usize>,
    /// The point in its moving frame (m).
    pub(crate) in_moving: Point3<f64>,
    /// The point lies inside one of its link's collision hulls (every fitted centre
    /// does), so the point inside an obstacle means the link touches it.
    pub inside_hull: bool,
    /// The radius of the largest ball about the point inside that hull (m; 0 outside):
    /// an obstacle within it of the point touches the link.
    pub inner_radius: f64,
}

/// How the fitted spheres of one link came out.
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinkFit {
    pub link: String,
    /// Convex collision pieces of the link.
    pub hulls: usize,
    pub spheres: usize,
    /// The largest distance (m) any of its spheres sticks out of its hull.
    pub overshoot: f64,
    /// The tolerance asked for (m).
    pub tolerance: f64,
}

/// The body points of a chain.
#[derive(Debug, Clone, PartialEq)]
pub struct BodyPointSet {
    /// The points, in a stable order (chain base to tip, then attached links).
    pub points: Vec<BodyPoint>,
    /// Links whose collision geometry no point covers (only with `FromCollision`).
    pub uncovered_links: Vec<String>,
    /// Per link, the fit achieved (only with `Fitted`).
    pub fits: Vec<LinkFit>,
}

/// What building a body-point set fitted: hulls fitted now (none of the caches held
/// them), of how many, and the seconds it took.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct FitReport {
    pub fitted: usize,
    pub hulls: usize,
    pub seconds: f64,
}

/// A progress bar for fitting spheres to `hulls` hulls, when stderr is a terminal.
fn fit_bar(hulls: usize) -> Option<indicatif::ProgressBar> {
    crate::progress::bar(
        hulls,
        "fitting spheres {bar:40} {pos}/{len} hulls {elapsed} (a first run on these meshes; kept for the next)",
    )
}

impl BodyPointSet {
    /// Build the body points of `chain`.
    pub fn new(chain: &Chain, params: &BodyPointParams) -> Result<Self> {
        Self::new_with_report(chain, params).map(|(s, _)| s)
    }

    /// [`BodyPointSet::new`], and what the sphere fit did. Where hulls must be fitted
    /// (a first run on these meshes) and stderr is a terminal, a progress bar shows it.
    pub fn new_with_report(chain: &Chain, params: &BodyPointParams) -> Result<(Self, FitReport)> {
        let started = std::time::Instant::now();
        let mut report = FitReport::default();
        let mut raw: Vec<(usize, Point3<f64>, Option<f64>)> = Vec::new(); // (link, offset in link, radius)
        let q0: Vec<f64> = chain
            .dofs
            .iter()
            .map(|d| 0.0f64.clamp(d.lower, d.upper))
            .collect();
        let mut data = chain.data();
        chain.forward(&q0, &mut data);
        let attached = |raw: &mut Vec<(usize, Point3<f64>, Option<f64>)>| {
            for (li, l) in chain.links.iter().enumerate().skip(chain.n_chain_links) {
                if l.hulls.is_empty() {
                    continue;
                }
                raw.push((li, Point3::origin(), None));
                for s in &l.shapes {
                    raw.push((li, Point3::from(s.link_from_shape.translation.vector), None));
                }
                for h in l.hulls.iter().filter(|h| !h.is_primitive()) {
                    raw.push((li, Point3::from(h.hull.centroid()), None));
                }
            }
        };
        let mut fits = Vec::new();
        match &params.rule {
            PointRule::Fitted(fp) => fits = Self::fitted(chain, fp, &mut raw, &mut report)?,
            PointRule::Paper => Self::segments(chain, &data, 2, &mut raw),
            PointRule::PerSegment(n) => {
                if *n == 0 {
                    return Err(Error::BodyPoints(
                        "points per segment must be at least 1".into(),
                    ));
                }
                Self::segments(chain, &data, *n, &mut raw)
            }
            PointRule::Collision => {
                for (li, l) in chain.links.iter().enumerate() {
                    for s in &l.shapes {
                        raw.extend(s.axis_centres().into_iter().map(|c| (li, c, None)));
                    }
                    // meshes: the centres of their fitted spheres
                    for h in l.hulls.iter().filter(|h| !h.is_primitive()) {
                        let f =
                            fit_hull_cached(&h.hull, &SphereFitParams::default()).map_err(|m| {
                                Error::BodyPoints(format!("link '{}' ({}): {m}", l.name, h.source))
                            })?;
                        raw.extend(f.spheres.iter().map(|s| (li, Point3::from(s.centre), None)));
                    }
                }
            }
            PointRule::Explicit(list) => Self::explicit(chain, list, &mut raw)?,
        }
        if matches!(params.rule, PointRule::Paper | PointRule::PerSegment(_)) {
            attached(&mut raw);
        }
        // drop exact duplicates on the same rigid body (coincident joint origins)
        let mut points: Vec<BodyPoint> = Vec::with_capacity(raw.len());
        for (li, off, r) in raw {
            let l = &chain.links[li];
            let in_moving = l.moving_from_link * off;
            if points
                .iter()
                .any(|p| p.moving == l.moving && (p.in_moving - in_moving).norm() < 1e-9)
            {
                continue;
            }
            points.push(BodyPoint {
                link: l.name.clone(),
                offset: [off.x, off.y, off.z],
                radius: r.unwrap_or(0.0),
                moving: l.moving,
                in_moving,
                inside_hull: l.hulls.iter().any(|h| h.hull.depth(&off.coords) >= 0.0),
                inner_radius: l
                    .hulls
                    .iter()
                    .map(|h| h.hull.depth(&off.coords))
                    .fold(0.0, f64::max),
            });
        }
        // grouped by carrying frame (the base, then each moving frame), so a packed batch
        // holds each frame's spheres together; the order within a frame is kept
        points.sort_by_key(|p| p.moving.map(|m| m + 1).unwrap_or(0));
        let mut set = BodyPointSet {
            points,
            uncovered_links: Vec::new(),
            fits,
        };
        report.seconds = started.elapsed().as_secs_f64();
        let explicit_r: Vec<bool> = match &params.rule {
            PointRule::Fitted(_) => vec![true; set.points.len()],
            PointRule::Explicit(list) => {
                // after de-duplication indices may shift; recompute by matching
                set.points
                    .iter()
                    .map(|p| {
                        list.iter()
                            .any(|e| e.link == p.link && e.offset == p.offset && e.radius.is_some())
                    })
                    .collect()
            }
            _ => vec![false; set.points.len()],
        };
        match params.radius {
            RadiusRule::Zero => {}
            RadiusRule::Fixed(r) => {
                if !(r.is_finite() && r >= 0.0) {
                    return Err(Error::BodyPoints(format!(
                        "radius {r} must be finite and >= 0"
                    )));
                }
                for (p, keep) in set.points.iter_mut().zip(&explicit_r) {
                    if !keep {
                        p.radius = r;
                    }
                }
            }
            RadiusRule::FromCollision => {
                let s = params.sample_spacing;
                if !(s.is_finite() && s > 0.0) {
                    return Err(Error::BodyPoints(format!(
                        "sample spacing {s} must be finite and > 0"
                    )));
                }
                set.derive_radii(chain, s, &explicit_r);
            }
        }
        Ok((set, report))
    }

    /// The spheres fitted to every hull of `chain` (`raw`: link, centre in the link,
    /// radius), with what the fit did per link; a bar where hulls are fitted now.
    fn fitted(
        chain: &Chain,
        fp: &SphereFitParams,
        raw: &mut Vec<(usize, Point3<f64>, Option<f64>)>,
        report: &mut FitReport,
    ) -> Result<Vec<LinkFit>> {
        let mut fits = Vec::new();
        fp.validate().map_err(Error::BodyPoints)?;
        let pieces: Vec<(usize, &super::model::LinkHull)> = chain
            .links
            .iter()
            .enumerate()
            .flat_map(|(li, l)| l.hulls.iter().map(move |h| (li, h)))
            .collect();
        // a bar only once some hull is fitted now (cached fits take milliseconds)
        let bar = std::sync::OnceLock::new();
        let show = || {
            bar.get_or_init(|| fit_bar(pieces.len()));
        };
        let fitted: Vec<(super::spheres::HullFit, bool)> = pieces
            .par_iter()
            .map(|(li, h)| {
                let f = fit_hull_cached_or_fitted(&h.hull, fp, &show).map_err(|m| {
                    Error::BodyPoints(format!(
                        "link '{}' ({}): {m}",
                        chain.links[*li].name, h.source
                    ))
                });
                if let Some(Some(b)) = bar.get() {
                    b.inc(1);
                }
                f
            })
            .collect::<Result<_>>()?;
        if let Some(Some(b)) = bar.get() {
            b.finish_and_clear();
        }
        report.hulls = fitted.len();
        report.fitted = fitted.iter().filter(|(_, now)| *now).count();
        let fitted: Vec<super::spheres::HullFit> = fitted.into_iter().map(|(f, _)| f).collect();
        for ((li, _), f) in pieces.iter().zip(&fitted) {
            for s in &f.spheres {
                raw.push((*li, Point3::from(s.centre), Some(s.radius)));
            }
            let name = &chain.links[*li].name;
            match fits.iter_mut().find(|x: &&mut LinkFit| &x.link == name) {
                Some(x) => {
                    x.hulls += 1;
                    x.spheres += f.spheres.len();
                    x.overshoot = x.overshoot.max(f.overshoot);
                }
                None => fits.push(LinkFit {
                    link: name.clone(),
                    hulls: 1,
                    spheres: f.spheres.len(),
                    overshoot: f.overshoot,
                    tolerance: fp.tolerance,
                }),
            }
        }
        Ok(fits)
    }

    /// The points `list` gives, each on a link of `chain`, checked.
    fn explicit(
        chain: &Chain,
        list: &[ExplicitPoint],
        raw: &mut Vec<(usize, Point3<f64>, Option<f64>)>,
    ) -> Result<()> {
        for (k, e) in list.iter().enumerate() {
            let li = chain.link_index(&e.link).ok_or_else(|| {
                Error::BodyPoints(format!(
                    "point {}: no link '{}' on or attached to the chain {} -> {}",
                    k + 1,
                    e.link,
                    chain.base,
                    chain.tip
                ))
            })?;
            if !e.offset.iter().all(|v| v.is_finite()) {
                return Err(Error::BodyPoints(format!(
                    "point {}: offset {:?} is not finite",
                    k + 1,
                    e.offset
                )));
            }
            if let Some(r) = e.radius
                && !(r.is_finite() && r >= 0.0)
            {
                return Err(Error::BodyPoints(format!(
                    "point {}: radius {r} must be finite and >= 0",
                    k + 1
                )));
            }
            raw.push((li, Point3::from(e.offset), e.radius));
        }
        Ok(())
    }

    fn segments(
        chain: &Chain,
        data: &ChainData,
        n: usize,
        raw: &mut Vec<(usize, Point3<f64>, Option<f64>)>,
    ) {
        let nl = chain.n_chain_links;
        for i in 0..nl {
            raw.push((i, Point3::origin(), None));
            if i + 1 < nl {
                let link_from_next = data.links[i].inverse() * data.links[i + 1];
                let end = Point3::from(link_from_next.translation.vector);
                if end.coords.norm() < 1e-9 {
                    continue;
                }
                for k in 1..n {
                    raw.push((i, Point3::from(end.coords * (k as f64 / n as f64)), None));
                }
            }
        }
    }

    fn derive_radii(&mut self, chain: &Chain, spacing: f64, keep: &[bool]) {
        let mut r = vec![0.0f64; self.points.len()];
        for l in &chain.links {
            if l.hulls.is_empty() {
                continue;
            }
            let group: Vec<usize> = (0..self.points.len())
                .filter(|&i| self.points[i].moving == l.moving)
                .collect();
            if group.is_empty() {
                self.uncovered_links.push(l.name.clone());
                continue;
            }
            let mesh_samples = l
                .hulls
                .iter()
                .filter(|h| !h.is_primitive())
                .flat_map(|h| super::spheres::surface_samples(&h.hull, spacing))
                .map(Point3::from);
            let samples: Vec<Point3<f64>> = l
                .shapes
                .iter()
                .flat_map(|s| s.surface_samples(spacing))
                .chain(mesh_samples)
                .collect();
            for p in samples {
                let pm = l.moving_from_link * p;
                let (best, d) = group
                    .iter()
                    .map(|&i| (i, (self.points[i].in_moving - pm).norm()))
                    .fold(
                        (usize::MAX, f64::INFINITY),
                        |b, x| if x.1 < b.1 { x } else { b },
                    );
                if d > r[best] {
                    r[best] = d;
                }
            }
        }
        for ((p, ri), k) in self.points.iter_mut().zip(r).zip(keep) {
            if !k {
                p.radius = if ri > 0.0 { ri + spacing } else { 0.0 };
            }
        }
    }

    /// The spheres in their carrying frames, for a packed batch: frame 0 is the base,
    /// frame `m + 1` moving frame `m` (`frames = dof + 1`).
    pub fn sphere_table(&self, dof: usize) -> crate::batch::SphereTable {
        let mut per_frame = vec![Vec::new(); dof + 1];
        for p in &self.points {
            per_frame[p.moving.map(|m| m + 1).unwrap_or(0)].push(crate::batch::PackedPoint {
                x: p.in_moving.x as f32,
                y: p.in_moving.y as f32,
                z: p.in_moving.z as f32,
                r: p.radius as f32,
            });
        }
        crate::batch::SphereTable::new(&per_frame)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    /// True when there are no points.
    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Base-frame positions of all points after `Chain::forward_moving`, into `out`
    /// (length = `len()`).
    pub fn positions(&self, data: &ChainData, out: &mut [Vector3<f64>]) {
        for (p, o) in self.points.iter().zip(out.iter_mut()) {
            *o = match p.moving {
                Some(i) => (data.moving[i] * p.in_moving).coords,
                None => p.in_moving.coords,
            };
        }
    }

    /// Positions in another frame: `frame_from_base * positions`, without transforming
    /// each point twice (the moving frames are moved first).
    pub fn positions_in(
        &self,
        frame_from_base: &super::Pose,
        data: &mut ChainData,
        out: &mut [Vector3<f64>],
    ) {
        for m in data.moving.iter_mut() {
            *m = frame_from_base * *m;
        }
        for (p, o) in self.points.iter().zip(out.iter_mut()) {
            *o = match p.moving {
                Some(i) => (data.moving[i] * p.in_moving).coords,
                None => (frame_from_base * p.in_moving).coords,
            };
        }
    }
}

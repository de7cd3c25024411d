//! Antipodal grasp sampling for a parallel-jaw gripper (as Dex-Net, GPD and
//! graspnetAPI do), checked by closing the gripper's own geometry on the object.
//!
//! Per contact pair: a surface point by area (mesh) or uniformly (cloud); an axis
//! inside its friction cone; the opposite contact where that axis leaves the object
//! (a BVH ray cast on a mesh; on a cloud, the nearest point on the line whose normal
//! faces out); the width within the opening; both contacts inside the friction cone.
//! Per pair, the hand's approach is rolled about the closing axis in `roll_steps`
//! steps and placed with the contacts' midpoint at the pads' midpoint. Each placement
//! must have the open hand (palm and fingers fully open) free of the object; then
//! each finger is closed along its joint until it first touches the object, and the
//! touch points' normals must lie in the friction cone of the finger's motion.
//! `quality` is the friction coefficient the grasp needs (the larger of the two
//! contacts' `tan` of the angle between the finger's push and the inward normal);
//! lower is better. Near-duplicates are dropped. Deterministic for a seed, whatever
//! the thread count.

use nalgebra::{Matrix3, Rotation3, Vector3};
use rayon::prelude::*;

use super::closing::{Mode, OPEN_MARGIN, Placement, place};
use super::gripper::Gripper;
use super::kept::{ForceClosure, Kept};
use super::object::{GraspObject, ObjectCloud};
use crate::error::{Error, Result};
use crate::rng::Rng;
use crate::robot::Pose;

/// How far along a contact axis the opposite contact is looked for, in openings: far
/// enough to say how much too wide an object is.
const SEARCH_WIDTHS: f64 = 3.0;

/// Tunables of the sampler, with defaults and units.
#[derive(Debug, Clone, PartialEq)]
pub struct AntipodalParams {
    /// Grasps wanted. Default 100.
    pub count: usize,
    /// Friction coefficient of the finger pads (the cone's half angle is `atan`).
    /// Default 0.4.
    pub friction: f64,
    /// Seed of the sampling. Default 1.
    pub seed: u64,
    /// Approach directions per contact pair, evenly spaced about the closing axis from
    /// a random phase. Default 8.
    pub roll_steps: usize,
    /// Most contact pairs tried before giving up; `None`: `200 * count`, at least
    /// 2,000.
    pub max_pairs: Option<usize>,
    /// The width must stay this far inside the opening on each side (m). Default 0.002.
    pub clearance: f64,
    /// Two grasps are the same when their TCPs are within this distance (m)... Default
    /// 0.005.
    pub duplicate_distance: f64,
    /// ...and their orientations within this angle (rad). Default 0.25.
    pub duplicate_angle: f64,
    /// Coupled fingers (a mimic joint or a linkage) close together: once the hand is
    /// re-centred on the first touches, they may still come at most this far apart
    /// (m, each pad's travel), or the first finger shoves the object. Default 0.002.
    pub max_off_centre: f64,
    /// How far the open hand backs out along its approach axis free of the object (m):
    /// the approach to the grasp. 0: not checked. Default 0.05.
    pub approach_distance: f64,
    /// Each touch must lie at least this far inside the pad's edge (m): a pose error
    /// that small keeps it on the pad. Default 0.001.
    pub pad_margin: f64,
    /// The normal at a touch is the mean of the object's normals over the surface the
    /// pad presses, to this depth beyond the pad's face (m). Default 0.001.
    pub footprint_depth: f64,
    /// Two-contact force closure (Nguyen): grasps in it first (`Prefer`, the default),
    /// only those (`Require`), or the order found (`Ignore`). Reported either way.
    pub force_closure: ForceClosure,
    /// Pose errors tried per level when measuring how much a returned grasp tolerates
    /// (`SynthesizedGrasp::tolerance`); 0: not measured. Default 0.
    pub tolerance_samples: usize,
}

impl Default for AntipodalParams {
    fn default() -> Self {
        Self {
            count: 100,
            friction: 0.4,
            seed: 1,
            roll_steps: 8,
            max_pairs: None,
            clearance: 0.002,
            duplicate_distance: 0.005,
            duplicate_angle: 0.25,
            max_off_centre: 0.002,
            approach_distance: 0.05,
            pad_margin: 0.001,
            footprint_depth: 0.001,
            force_closure: ForceClosure::Prefer,
            tolerance_samples: 0,
        }
    }
}

/// The most grasps one synthesis makes: a scene's grasp cap.
pub const MAX_COUNT: usize = 10_000_000;

impl AntipodalParams {
    /// Check every value; the message names the parameter.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.count == 0 {
            return Err("count must be at least 1".into());
        }
        if self.count > MAX_COUNT {
            return Err(format!(
                "count {}: a synthesis makes at most {MAX_COUNT} grasps (a scene's cap)",
                self.count
            ));
        }
        if !(self.friction.is_finite() && self.friction > 0.0) {
            return Err(format!(
                "friction {} must be a finite number > 0",
                self.friction
            ));
        }
        if self.roll_steps == 0 || self.roll_steps > 360 {
            return Err(format!(
                "roll_steps {} must lie in 1..=360",
                self.roll_steps
            ));
        }
        for (name, v) in [
            ("clearance", self.clearance),
            ("duplicate_distance", self.duplicate_distance),
            ("duplicate_angle", self.duplicate_angle),
            ("max_off_centre", self.max_off_centre),
            ("approach_distance", self.approach_distance),
            ("pad_margin", self.pad_margin),
            ("footprint_depth", self.footprint_depth),
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} {v} must be a finite number >= 0"));
            }
        }
        if self.approach_distance > 1.0 {
            return Err(format!(
                "approach_distance {} m: at most 1 m",
                self.approach_distance
            ));
        }
        if self.tolerance_samples > 64 {
            return Err(format!(
                "tolerance_samples {} must lie in 0..=64",
                self.tolerance_samples
            ));
        }
        if self.max_pairs == Some(0) {
            return Err("max_pairs must be at least 1".into());
        }
        Ok(())
    }

    fn pairs(&self) -> usize {
        self.max_pairs
            .unwrap_or_else(|| self.count.saturating_mul(200).max(2000))
    }
}

/// One generated grasp (object frame).
#[derive(Debug, Clone, PartialEq)]
pub struct SynthesizedGrasp {
    pub name: String,
    /// `object_from_tcp` for the robot's TCP.
    pub object_from_tcp: Pose,
    /// The opening the hand holds the object at (m): the pads' distance along the
    /// closing axis at the two touches (their mean when the touches are not centred).
    pub width: f64,
    /// The friction coefficient the grasp needs (lower is better), with the normals
    /// of the pressed surfaces.
    pub quality: f64,
    /// Where each finger first touches the object (finger 0, finger 1), object frame.
    pub contacts: [Vector3<f64>; 2],
    /// The centre of the surface each pad presses (a footprint `footprint_depth`
    /// deep), object frame.
    pub pressed: [Vector3<f64>; 2],
    /// The mean outward normal of the surface each pad presses (unit, object frame).
    pub normals: [Vector3<f64>; 2],
    /// In two-contact force closure (Nguyen): the line between the contacts lies in
    /// both friction cones.
    pub force_closure: bool,
    /// The pose error the grasp tolerates (m, rad): the largest tried translation and
    /// rotation of the hand at which every sampled error still passes the check.
    /// `None`: not measured.
    pub tolerance: Option<[f64; 2]>,
}

/// Why candidates were rejected, counted.
#[derive(Debug, Clone, Default, PartialEq, serde::Serialize)]
pub struct SynthesisStats {
    /// Contact pairs sampled.
    pub pairs: usize,
    /// Pairs whose axis never leaves the object within the opening.
    pub no_opposite: usize,
    /// Pairs wider than the opening (less the clearance).
    pub too_wide: usize,
    /// Pairs narrower than the closed hand (plus the clearance).
    #[serde(skip_serializing_if = "is_zero")]
    pub too_narrow: usize,
    /// Pairs whose opposite contact is outside its friction cone.
    pub outside_cone: usize,
    /// Hand placements where the open hand (at the grasp's width plus the open margin)
    /// penetrates the object.
    pub hand_collides: usize,
    /// Placements whose open hand hits the object backing out along its approach.
    pub approach_collides: usize,
    /// Placements where a closing finger never touches the object.
    pub finger_misses: usize,
    /// Placements whose fingers, closing together, touch the object more than
    /// `max_off_centre` apart: the first would shove it before the second touches.
    pub off_centre: usize,
    /// Placements where a finger touches with another part than its pad's face.
    pub off_pad: usize,
    /// Placements touching within `pad_margin` of a pad's edge.
    pub near_pad_edge: usize,
    /// Placements whose closed fingers touch outside the friction cone.
    pub contact_outside_cone: usize,
    /// Placements not in force closure, where it is required.
    #[serde(skip_serializing_if = "is_zero")]
    pub no_force_closure: usize,
    /// Accepted placements dropped as near-duplicates.
    pub duplicates: usize,
    /// Narrowest pair seen (m), to say why an object is too wide.
    pub narrowest: f64,
    /// Learned grasps from one viewpoint: candidates whose hand would come from the
    /// side the camera does not see (not checked).
    #[serde(skip_serializing_if = "is_zero")]
    pub unseen_side: usize,
}

fn is_zero(n: &usize) -> bool {
    *n == 0
}

/// The grasps and the counts behind them.
#[derive(Debug, Clone)]
pub struct Synthesis {
    pub grasps: Vec<SynthesizedGrasp>,
    pub stats: SynthesisStats,
}

enum PairOutcome {
    NoOpposite,
    TooNarrow,
    TooWide(f64),
    OutsideCone,
    Placements(Vec<Placement>),
}

/// The angle of the rotation between `a` and `b` (rad), robust to rounding (nalgebra's
/// `angle_to` gives NaN for nearly equal rotations).
pub(super) fn angle_between(a: &Rotation3<f64>, b: &Rotation3<f64>) -> f64 {
    let r = a.inverse() * b;
    ((r.matrix().trace() - 1.0) / 2.0).clamp(-1.0, 1.0).acos()
}

/// A unit vector perpendicular to unit `d`.
fn perpendicular(d: &Vector3<f64>) -> Vector3<f64> {
    let a = if d.x.abs() < 0.6 {
        Vector3::x()
    } else if d.y.abs() < 0.6 {
        Vector3::y()
    } else {
        Vector3::z()
    };
    d.cross(&a).normalize()
}

/// A direction uniform over the cap of half angle `half` (rad) about unit `w`.
fn in_cone(w: &Vector3<f64>, half: f64, rng: &mut Rng) -> Vector3<f64> {
    let cos_t = 1.0 - rng.uniform(0.0, 1.0) * (1.0 - half.cos());
    let sin_t = (1.0 - cos_t * cos_t).max(0.0).sqrt();
    let phi = rng.uniform(0.0, std::f64::consts::TAU);
    let e1 = perpendicular(w);
    let e2 = w.cross(&e1);
    (w * cos_t + (e1 * phi.cos() + e2 * phi.sin()) * sin_t).normalize()
}

/// `tan` of the angle between a push `m` (unit) and the inward normal `-n`; +inf when
/// the push does not press on the surface.
pub(super) fn needed_friction(m: &Vector3<f64>, n: &Vector3<f64>) -> f64 {
    let c = -m.dot(n);
    if c <= 1e-9 {
        return f64::INFINITY;
    }
    (1.0 - c * c).max(0.0).sqrt() / c
}

/// The rotation taking the gripper's closing and approach axes to `d` and `a`.
fn object_from_hand_rotation(g: &Gripper, d: &Vector3<f64>, a: &Vector3<f64>) -> Rotation3<f64> {
    let to = Matrix3::from_columns(&[*d, *a, d.cross(a)]);
    let from = Matrix3::from_columns(&[
        g.closing_axis,
        g.approach_axis,
        g.closing_axis.cross(&g.approach_axis),
    ]);
    Rotation3::from_matrix(&(to * from.transpose()))
}

/// A bar of the grasps found of `count`, for a large synthesis (200 grasps or more)
/// where stderr is a terminal.
pub(super) fn synthesis_bar(count: usize, method: &str) -> Option<indicatif::ProgressBar> {
    (count >= 200)
        .then(|| {
            crate::progress::bar(
                count,
                &format!("{method} grasps {{bar:40}} {{pos}}/{{len}} found {{elapsed}} {{msg}}"),
            )
        })
        .flatten()
}

/// Generate antipodal grasps of `object` for `gripper`. Errors name what stopped it:
/// an object too wide for the opening, or no grasp passing the checks (with counts).
pub fn synthesize(
    object: &GraspObject,
    gripper: &Gripper,
    p: &AntipodalParams,
) -> Result<Synthesis> {
    p.validate()
        .map_err(|m| Error::Invalid(format!("grasp synthesis: {m}")))?;
    let max_pairs = p.pairs();
    let threads = rayon::current_num_threads().max(1);
    let mut stats = SynthesisStats {
        narrowest: f64::INFINITY,
        ..Default::default()
    };
    let mut kept = Kept::new(p, p.count, gripper.hand_from_tcp);
    let bar = synthesis_bar(p.count, "antipodal");
    let mut start = 0;
    'outer: while start < max_pairs && !kept.full() {
        // enough pairs for what is missing at the yield seen so far (half the rolls
        // before any is seen), a few per thread at least
        let have = kept.first_len();
        let per_pair = if stats.pairs == 0 {
            p.roll_steps as f64 / 2.0
        } else {
            (have as f64 / stats.pairs as f64).max(0.02)
        };
        let want = ((p.count - have) as f64 / per_pair * 1.2).ceil() as usize;
        let chunk = want.clamp(2 * threads, 4096);
        let end = (start + chunk).min(max_pairs);
        let outcomes: Vec<PairOutcome> = (start..end)
            .into_par_iter()
            .map(|i| {
                // one stream per pair, hashed from (seed, pair)
                let h = Rng::new(Rng::new(p.seed).next_u64() ^ i as u64).next_u64();
                let mut rng = Rng::new(h);
                pair(object, gripper, p, &mut rng, &|h| kept.has(h))
            })
            .collect();
        start = end;
        if let Some(b) = &bar {
            b.set_position(kept.first_len() as u64);
            b.set_message(format!("({start} contact pairs)"));
        }
        for o in outcomes {
            stats.pairs += 1;
            match o {
                PairOutcome::NoOpposite => stats.no_opposite += 1,
                PairOutcome::TooNarrow => stats.too_narrow += 1,
                PairOutcome::TooWide(w) => {
                    stats.too_wide += 1;
                    stats.narrowest = stats.narrowest.min(w);
                }
                PairOutcome::OutsideCone => stats.outside_cone += 1,
                PairOutcome::Placements(list) => {
                    for pl in list {
                        let Some((g, rot)) = pl.passed(&mut stats) else {
                            continue;
                        };
                        stats.narrowest = stats.narrowest.min(g.width);
                        if !kept.offer(g, rot) {
                            stats.duplicates += 1;
                        }
                        if kept.full() {
                            break 'outer;
                        }
                    }
                }
            }
        }
    }
    let (mut grasps, dropped) = kept.finish("a");
    stats.duplicates += dropped;
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    if grasps.is_empty() {
        let s = &stats;
        let placed = s.hand_collides
            + s.approach_collides
            + s.finger_misses
            + s.off_centre
            + s.off_pad
            + s.near_pad_edge
            + s.contact_outside_cone
            + s.no_force_closure
            + s.duplicates;
        let why = if placed == 0 && s.no_opposite == s.pairs {
            format!(
                "no contact axis of the {} sampled crosses the object to an opposite side within {:.4} m: the object is flat or open (antipodal grasps need a closed surface, or a cloud all round it), or far too wide for the {:.4} m opening",
                s.pairs,
                SEARCH_WIDTHS * gripper.max_width,
                gripper.max_width
            )
        } else if placed == 0 && s.too_narrow > 0 && s.too_wide == 0 {
            format!(
                "the object is too thin for the gripper: of {} contact pairs {} are narrower than the closed hand's {:.4} m plus {:.4} m clearance a side",
                s.pairs, s.too_narrow, gripper.min_width, p.clearance
            )
        } else if placed == 0 && s.too_wide > 0 {
            format!(
                "the object is too wide for the gripper: the narrowest antipodal pair (both contacts inside the friction cone, mu {}) of {} sampled is {:.4} m wide, the opening {:.4} m less {:.4} m clearance a side",
                p.friction, s.pairs, s.narrowest, gripper.max_width, p.clearance
            )
        } else if placed == 0 && s.too_wide == 0 && s.no_opposite > 0 {
            format!(
                "the object is too wide for the gripper: no antipodal pair (mu {}) closes within the {:.4} m opening; of {} contact axes {} leave the object farther than {:.4} m and {} leave it outside the friction cone",
                p.friction,
                gripper.max_width,
                s.pairs,
                s.no_opposite,
                SEARCH_WIDTHS * gripper.max_width,
                s.outside_cone
            )
        } else {
            format!(
                "no grasp passed the checks: of {} contact pairs, {} had no opposite contact, {} were too wide, {} outside the friction cone (mu {}); of their placements {} hit the object with the open hand, {} on its approach, {} had a finger miss, {} touched off centre (more than {} m apart), {} off the pads, {} within {} m of a pad's edge, {} outside the cone, {} not in force closure",
                s.pairs,
                s.no_opposite,
                s.too_wide,
                s.outside_cone,
                p.friction,
                s.hand_collides,
                s.approach_collides,
                s.finger_misses,
                s.off_centre,
                p.max_off_centre,
                s.off_pad,
                s.near_pad_edge,
                p.pad_margin,
                s.contact_outside_cone,
                s.no_force_closure
            )
        };
        return Err(Error::Invalid(format!("grasp synthesis: {why}")));
    }
    measure_tolerances(object, gripper, p, &mut grasps);
    Ok(Synthesis { grasps, stats })
}

/// Every grasp's [`tolerance`], in parallel, when `p.tolerance_samples` asks for it.
pub(super) fn measure_tolerances(
    object: &GraspObject,
    g: &Gripper,
    p: &AntipodalParams,
    grasps: &mut [SynthesizedGrasp],
) {
    if p.tolerance_samples == 0 {
        return;
    }
    grasps.par_iter_mut().enumerate().for_each(|(i, x)| {
        x.tolerance = Some(tolerance(object, g, p, x, i));
    });
}

/// Translations (m) and rotations (rad) of the hand tried, smallest first, when a
/// grasp's tolerance is measured.
const TOLERANCE_STEPS: [[f64; 2]; 5] = [
    [0.00025, 0.5 * std::f64::consts::PI / 180.0],
    [0.0005, 1.0 * std::f64::consts::PI / 180.0],
    [0.001, 2.0 * std::f64::consts::PI / 180.0],
    [0.002, 4.0 * std::f64::consts::PI / 180.0],
    [0.004, 8.0 * std::f64::consts::PI / 180.0],
];

/// How much pose error grasp `i` (`grasp`) tolerates, `[m, rad]`: the largest step of
/// [`TOLERANCE_STEPS`] at which `p.tolerance_samples` errors in random directions
/// (translations of the hand; rotations about the TCP) all still pass the check, the
/// hand opened to the grasp's width plus the open margin as a robot would open it.
/// 0: the smallest step already fails.
pub(super) fn tolerance(
    object: &GraspObject,
    g: &Gripper,
    p: &AntipodalParams,
    grasp: &SynthesizedGrasp,
    i: usize,
) -> [f64; 2] {
    let open = (grasp.width + OPEN_MARGIN).min(g.max_width);
    let tcp_from_hand = g.hand_from_tcp.inverse();
    let mut rng = Rng::new(Rng::new(p.seed ^ 0x7013_2A7C).next_u64() ^ i as u64);
    let passes = |object_from_tcp: Pose| {
        matches!(
            place(
                object,
                g,
                p,
                &(object_from_tcp * tcp_from_hand),
                g.min_width - 1.0,
                Mode::Fixed(open)
            ),
            Placement::Ok(_)
        )
    };
    let mut out = [0.0; 2];
    for (kind, slot) in out.iter_mut().enumerate() {
        for step in TOLERANCE_STEPS {
            let all = (0..p.tolerance_samples).all(|_| {
                let u = in_cone(&Vector3::z(), std::f64::consts::PI, &mut rng);
                let error = if kind == 0 {
                    Pose::from_parts((u * step[0]).into(), Rotation3::identity())
                } else {
                    Pose::from_parts(Default::default(), Rotation3::new(u * step[1]))
                };
                // a translation in the object frame; a rotation about the TCP
                passes(if kind == 0 {
                    error * grasp.object_from_tcp
                } else {
                    grasp.object_from_tcp * error
                })
            });
            if !all {
                break;
            }
            *slot = step[kind];
        }
    }
    out
}

/// Sample one contact pair and try its placements.
fn pair(
    object: &GraspObject,
    g: &Gripper,
    p: &AntipodalParams,
    rng: &mut Rng,
    known: &dyn Fn(&Pose) -> bool,
) -> PairOutcome {
    let half = p.friction.atan();
    let limit = g.max_width - 2.0 * p.clearance;
    let (p1, n1) = match object {
        GraspObject::Mesh(m) => m.sample_surface(rng),
        GraspObject::Cloud(c) => {
            let i =
                ((rng.uniform(0.0, 1.0) * c.points.len() as f64) as usize).min(c.points.len() - 1);
            (c.points[i], c.normals[i])
        }
    };
    let d = in_cone(&(-n1), half, rng);
    let opposite = match object {
        GraspObject::Mesh(m) => {
            let eps = 1e-7;
            m.ray_hit(&(p1 + d * eps), &d, SEARCH_WIDTHS * g.max_width)
                .filter(|h| h.normal.dot(&d) > 0.0)
                .map(|h| (h.point, h.normal, h.t + eps))
        }
        GraspObject::Cloud(c) => cloud_opposite(c, &p1, &d, SEARCH_WIDTHS * g.max_width),
    };
    let Some((p2, n2, w)) = opposite else {
        return PairOutcome::NoOpposite;
    };
    if needed_friction(&(-d), &n2) > p.friction {
        return PairOutcome::OutsideCone;
    }
    if w > limit {
        return PairOutcome::TooWide(w);
    }
    if w < g.min_width + 2.0 * p.clearance {
        return PairOutcome::TooNarrow;
    }
    // the fingers close no further than just past the object's width
    let until = w - 2.0 * p.max_off_centre - 2e-3;
    let centre = (p1 + p2) / 2.0;
    let sign = if rng.next_u64() & 1 == 0 { 1.0 } else { -1.0 };
    let closing = d * sign;
    let u = perpendicular(&closing);
    let v = closing.cross(&u);
    let phase = rng.uniform(0.0, std::f64::consts::TAU);
    let mid = g.pad_midpoint_at(w);
    let mut out = Vec::with_capacity(p.roll_steps);
    for k in 0..p.roll_steps {
        let phi = phase + std::f64::consts::TAU * k as f64 / p.roll_steps as f64;
        let a = u * phi.cos() + v * phi.sin();
        let rot = object_from_hand_rotation(g, &closing, &a);
        let object_from_hand = Pose::from_parts((centre - rot * mid).into(), rot);
        out.push(place(
            object,
            g,
            p,
            &object_from_hand,
            until,
            Mode::Candidate(known),
        ));
    }
    PairOutcome::Placements(out)
}

/// The opposite contact on a cloud: the nearest point along the axis (within a line
/// tolerance of twice the spacing) whose normal faces along it.
fn cloud_opposite(
    c: &ObjectCloud,
    p1: &Vector3<f64>,
    d: &Vector3<f64>,
    max: f64,
) -> Option<(Vector3<f64>, Vector3<f64>, f64)> {
    let tol = (2.0 * c.spacing).max(1e-4);
    let mid = p1 + d * (max / 2.0);
    let mut best: Option<(usize, f64)> = None;
    for j in c.within(&mid, max / 2.0 + tol) {
        let r = c.points[j] - p1;
        let t = r.dot(d);
        if t <= 2.0 * tol || t > max || c.normals[j].dot(d) <= 0.0 {
            continue;
        }
        if (r - d * t).norm() > tol {
            continue;
        }
        if best.is_none_or(|(_, bt)| t < bt) {
            best = Some((j, t));
        }
    }
    best.map(|(j, t)| (c.points[j], c.normals[j], t))
}

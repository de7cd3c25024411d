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

use std::collections::HashMap;

use nalgebra::{Matrix3, Rotation3, Vector3};
use rayon::prelude::*;

use super::closing::{Placement, place};
use super::gripper::Gripper;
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
    /// The fingers close together (coupled, as a mimic joint or a linkage couples
    /// them): the first touch may come at most this far (m, each pad's travel) before
    /// the second, or the first finger shoves the object. Default 0.003.
    pub max_off_centre: f64,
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
            max_off_centre: 0.003,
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
        ] {
            if !(v.is_finite() && v >= 0.0) {
                return Err(format!("{name} {v} must be a finite number >= 0"));
            }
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
    /// The friction coefficient the grasp needs (lower is better).
    pub quality: f64,
    /// Where each finger first touches the object (finger 0, finger 1), object frame.
    pub contacts: [Vector3<f64>; 2],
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
    /// Hand placements where the open hand penetrates the object.
    pub hand_collides: usize,
    /// Placements where a closing finger never touches the object.
    pub finger_misses: usize,
    /// Placements whose fingers, closing together, touch the object more than
    /// `max_off_centre` apart: the first would shove it before the second touches.
    pub off_centre: usize,
    /// Placements whose closed fingers touch outside the friction cone.
    pub contact_outside_cone: usize,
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
    let mut grasps: Vec<SynthesizedGrasp> = Vec::new();
    let mut rotations: Vec<Rotation3<f64>> = Vec::new();
    let cell = p.duplicate_distance.max(1e-6);
    let mut grid: HashMap<[i64; 3], Vec<usize>> = HashMap::new();
    let key = |v: &Vector3<f64>| [0, 1, 2].map(|a| (v[a] / cell).floor() as i64);
    let mut start = 0;
    'outer: while start < max_pairs && grasps.len() < p.count {
        // enough pairs for what is missing at the yield seen so far (half the rolls
        // before any is seen), a few per thread at least
        let per_pair = if stats.pairs == 0 {
            p.roll_steps as f64 / 2.0
        } else {
            (grasps.len() as f64 / stats.pairs as f64).max(0.02)
        };
        let want = ((p.count - grasps.len()) as f64 / per_pair * 1.2).ceil() as usize;
        let chunk = want.clamp(2 * threads, 4096);
        let end = (start + chunk).min(max_pairs);
        let outcomes: Vec<PairOutcome> = (start..end)
            .into_par_iter()
            .map(|i| {
                // one stream per pair, hashed from (seed, pair)
                let h = Rng::new(Rng::new(p.seed).next_u64() ^ i as u64).next_u64();
                let mut rng = Rng::new(h);
                pair(object, gripper, p, &mut rng)
            })
            .collect();
        start = end;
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
                        let Some((mut g, rot)) = pl.passed(&mut stats) else {
                            continue;
                        };
                        stats.narrowest = stats.narrowest.min(g.width);
                        let t = g.object_from_tcp.translation.vector;
                        let k = key(&t);
                        let mut dup = false;
                        'find: for dx in -1..=1 {
                            for dy in -1..=1 {
                                for dz in -1..=1 {
                                    let kk = [k[0] + dx, k[1] + dy, k[2] + dz];
                                    for &j in grid.get(&kk).map_or(&[][..], |v| v) {
                                        let tj = grasps[j].object_from_tcp.translation.vector;
                                        if (tj - t).norm() <= p.duplicate_distance
                                            && angle_between(&rot, &rotations[j])
                                                <= p.duplicate_angle
                                        {
                                            dup = true;
                                            break 'find;
                                        }
                                    }
                                }
                            }
                        }
                        if dup {
                            stats.duplicates += 1;
                            continue;
                        }
                        g.name = format!("a{}", grasps.len() + 1);
                        grid.entry(k).or_default().push(grasps.len());
                        grasps.push(g);
                        rotations.push(rot);
                        if grasps.len() >= p.count {
                            break 'outer;
                        }
                    }
                }
            }
        }
    }
    if grasps.is_empty() {
        let s = &stats;
        let placed = s.hand_collides
            + s.finger_misses
            + s.off_centre
            + s.contact_outside_cone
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
                "no grasp passed the checks: of {} contact pairs, {} had no opposite contact, {} were too wide, {} outside the friction cone (mu {}); of their placements {} hit the object with the open hand, {} had a finger miss, {} touched off centre (more than {} m apart), {} touched outside the cone",
                s.pairs,
                s.no_opposite,
                s.too_wide,
                s.outside_cone,
                p.friction,
                s.hand_collides,
                s.finger_misses,
                s.off_centre,
                p.max_off_centre,
                s.contact_outside_cone
            )
        };
        return Err(Error::Invalid(format!("grasp synthesis: {why}")));
    }
    Ok(Synthesis { grasps, stats })
}

/// Sample one contact pair and try its placements.
fn pair(object: &GraspObject, g: &Gripper, p: &AntipodalParams, rng: &mut Rng) -> PairOutcome {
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
        out.push(place(object, g, p, &object_from_hand, until));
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

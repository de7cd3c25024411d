//! Closing the hand on the object: one placement checked with the hand open, the
//! fingers closed together step by step to their first touches (shape casts on a mesh,
//! moving-polytope intervals on a cloud), the touches centred and inside the friction
//! cone. Used by the antipodal and the learned generators alike.

use nalgebra::{Point3, Rotation3, Vector3};

use super::antipodal::{AntipodalParams, SynthesizedGrasp, needed_friction};
use super::gripper::Gripper;
use super::object::{GraspObject, ObjectCloud};
use crate::geometry::{ConvexHull, ObjectMesh};
use crate::robot::Pose;

/// What one placement came to.
pub(super) enum Placement {
    HandCollides,
    FingerMisses,
    OffCentre,
    ContactOutsideCone,
    Ok(Box<(SynthesizedGrasp, Rotation3<f64>)>),
}

impl Placement {
    /// The grasp and its hand rotation when the placement passed; otherwise `None`,
    /// with its failure counted in `stats`.
    pub(super) fn passed(
        self,
        stats: &mut super::SynthesisStats,
    ) -> Option<(SynthesizedGrasp, Rotation3<f64>)> {
        match self {
            Placement::HandCollides => stats.hand_collides += 1,
            Placement::FingerMisses => stats.finger_misses += 1,
            Placement::OffCentre => stats.off_centre += 1,
            Placement::ContactOutsideCone => stats.contact_outside_cone += 1,
            Placement::Ok(b) => return Some(*b),
        }
        None
    }
}

/// Check one hand placement: open hand free, both fingers closed together to their
/// first touches, the touches centred (the coupled fingers meet the object within
/// `max_off_centre` of each other), both inside the friction cone. `until`: the
/// closing stops at this opening (m): a finger not touching by then misses.
pub(super) fn place(
    object: &GraspObject,
    g: &Gripper,
    p: &AntipodalParams,
    object_from_hand: &Pose,
    until: f64,
) -> Placement {
    let touches = match object {
        GraspObject::Mesh(m) => mesh_touches(m, g, object_from_hand, until),
        GraspObject::Cloud(c) => cloud_touches(c, g, object_from_hand, until),
    };
    let touches = match touches {
        Err(pl) => return pl,
        Ok(t) => t,
    };
    let off = (g.width_at(touches[0].drive) - g.width_at(touches[1].drive)).abs() / 2.0;
    if off > p.max_off_centre {
        return Placement::OffCentre;
    }
    let mut quality: f64 = 0.0;
    for t in &touches {
        quality = quality.max(needed_friction(&t.push, &t.normal));
    }
    if quality > p.friction {
        return Placement::ContactOutsideCone;
    }
    // the opening the hand holds the object at: the pads' distance at the touches
    let width = (g.width_at(touches[0].drive) + g.width_at(touches[1].drive)) / 2.0;
    Placement::Ok(Box::new((
        SynthesizedGrasp {
            name: String::new(),
            object_from_tcp: object_from_hand * g.hand_from_tcp,
            width,
            quality,
            contacts: [touches[0].point, touches[1].point],
        },
        object_from_hand.rotation,
    )))
}

/// A finger's first touch: the drive there, the point and the object's outward
/// normal (object frame), and the direction the finger presses there (unit, object
/// frame): the pad face's inward normal, which for straight fingers is their motion.
#[derive(Debug, Clone, Copy)]
struct Touch {
    drive: f64,
    point: Vector3<f64>,
    normal: Vector3<f64>,
    push: Vector3<f64>,
}

/// The smallest fraction in [0, 1] where `hits` turns true (it is true at 1), to
/// 1/256 of the step, by bisection.
fn first_true(hits: impl Fn(f64) -> bool) -> f64 {
    let (mut lo, mut hi) = (0.0, 1.0);
    if hits(0.0) {
        return 0.0;
    }
    for _ in 0..8 {
        let m = (lo + hi) / 2.0;
        if hits(m) {
            hi = m;
        } else {
            lo = m;
        }
    }
    hi
}

/// Whether a part keeps its orientation over a closing step (it translates).
fn translates(a: &Pose, b: &Pose) -> bool {
    (a.rotation.matrix() - b.rotation.matrix()).abs().max() < 1e-9
}

/// The parts of a finger, the pad's first (it decides ties).
fn part_order(f: &super::gripper::Finger) -> impl Iterator<Item = usize> + '_ {
    std::iter::once(f.pad_part).chain((0..f.parts.len()).filter(move |&i| i != f.pad_part))
}

/// Close finger `k` from fully open, step by step, to its first touch (stopping at
/// opening `until`). `turns_into(part, hand_from_part)`: a turning part there reaches
/// the object. `cast(part, hand_from_part, dir, len, best)`: the first contact of a
/// translating part moving `len` m along unit `dir` (hand frame), as `(fraction of the
/// step, point, outward normal)` (object frame), sooner than fraction `best` if given.
fn close_finger(
    g: &Gripper,
    k: usize,
    object_from_hand: &Pose,
    until: f64,
    turns_into: impl Fn(usize, &Pose) -> bool,
    mut cast: impl FnMut(
        usize,
        &Pose,
        &Vector3<f64>,
        f64,
        Option<f64>,
    ) -> Option<(f64, Vector3<f64>, Vector3<f64>)>,
) -> std::result::Result<Touch, Placement> {
    let f = &g.fingers[k];
    for step in g.closing().windows(2) {
        let (s0, s1) = (&step[0], &step[1]);
        if s0.width < until {
            break;
        }
        let drive = |fr: f64| s0.drive + (s1.drive - s0.drive) * fr;
        let mut best: Option<(f64, Vector3<f64>, Vector3<f64>)> = None;
        let mut turned_into: Option<f64> = None;
        for pi in part_order(f) {
            let (a, b) = (&s0.parts[k][pi], &s1.parts[k][pi]);
            if !translates(a, b) {
                // a turning link (a knuckle): where in the step it reaches the object
                let reaches = |fr: f64| turns_into(pi, &g.parts_at_drive(drive(fr))[k][pi]);
                if reaches(1.0) {
                    let fr = first_true(reaches);
                    turned_into = Some(turned_into.map_or(fr, |t: f64| t.min(fr)));
                }
                continue;
            }
            let delta = b.translation.vector - a.translation.vector;
            let len = delta.norm();
            if len < 1e-12 {
                continue;
            }
            if let Some(hit) = cast(pi, a, &(delta / len), len, best.map(|b| b.0)) {
                best = Some(hit);
            }
        }
        if let Some(t) = turned_into
            && best.is_none_or(|(fr, _, _)| t < fr)
        {
            return Err(Placement::HandCollides);
        }
        if let Some((fr, point, normal)) = best {
            let drive = drive(fr);
            return Ok(Touch {
                drive,
                point,
                normal,
                push: object_from_hand.rotation * g.pad_normal_at(k, drive),
            });
        }
    }
    Err(Placement::FingerMisses)
}

fn mesh_touches(
    m: &ObjectMesh,
    g: &Gripper,
    object_from_hand: &Pose,
    until: f64,
) -> std::result::Result<[Touch; 2], Placement> {
    let path = g.closing();
    let open = &path[0].parts;
    // the object reaching the palm along the approach axis: one parity count decides
    // the common collision before the palm's exact test
    if let Some(depth) = g.palm_depth {
        let a = object_from_hand.rotation * g.approach_axis;
        let centre = object_from_hand * Point3::from(g.open_midpoint());
        let q = centre.coords - a * (depth + 1e-4);
        if m.inside_along(&q, &(-a)) {
            return Err(Placement::HandCollides);
        }
    }
    for (f, poses) in g.fingers.iter().zip(open) {
        for (part, pose) in f.parts.iter().zip(poses) {
            let pose = object_from_hand * pose;
            if part.hulls.iter().any(|h| m.hull_collides_surface(h, &pose)) {
                return Err(Placement::HandCollides);
            }
        }
    }
    for h in &g.palm {
        if m.hull_collides_surface(h, object_from_hand) {
            return Err(Placement::HandCollides);
        }
    }
    let touch = |k: usize| {
        close_finger(
            g,
            k,
            object_from_hand,
            until,
            |pi, pose| {
                let pose = object_from_hand * pose;
                g.fingers[k].parts[pi]
                    .hulls
                    .iter()
                    .any(|h| m.hull_collides_surface(h, &pose))
            },
            |pi, from, dir, len, best| {
                let dir = object_from_hand.rotation * dir;
                let pose = object_from_hand * from;
                let mut out: Option<(f64, Vector3<f64>, Vector3<f64>)> = None;
                for h in &g.fingers[k].parts[pi].hulls {
                    let bound = out.map(|o| o.0).or(best);
                    let max = bound.map_or(len, |b| b * len);
                    if let Some(hit) = m.cast_hull(h, &pose, &dir, max) {
                        let fr = hit.t / len;
                        if bound.is_none_or(|b| fr < b) {
                            out = Some((fr, hit.point, hit.normal));
                        }
                    }
                }
                out
            },
        )
    };
    let touches = [touch(0)?, touch(1)?];
    // a hand wholly inside the object touches no surface: one point per piece decides
    // (palm and fingers are connected and none crosses the surface)
    let probes = g
        .palm
        .first()
        .map(|h| object_from_hand * Point3::from(h.centroid()))
        .into_iter()
        .chain(g.fingers.iter().zip(open).filter_map(|(f, poses)| {
            let part = &f.parts[f.pad_part];
            part.hulls
                .first()
                .map(|h| object_from_hand * poses[f.pad_part] * Point3::from(h.centroid()))
        }));
    for pt in probes {
        if m.contains(&pt.coords) {
            return Err(Placement::HandCollides);
        }
    }
    Ok(touches)
}

/// A cloud point `p` (hull frame) moving by `-s * m` relative to a hull grown by
/// `margin` (m): the range of `s` over which it is inside (`lo > hi`: never).
fn inside_range(h: &ConvexHull, p: &Vector3<f64>, m: &Vector3<f64>, margin: f64) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::NEG_INFINITY, f64::INFINITY);
    for pl in &h.planes {
        let n = Vector3::new(pl[0], pl[1], pl[2]);
        let a = n.dot(m);
        let b = pl[3] + margin - n.dot(p);
        // inside: n . (p - s m) <= o + margin  <=>  -s a <= b
        if a > 1e-12 {
            lo = lo.max(-b / a);
        } else if a < -1e-12 {
            hi = hi.min(-b / a);
        } else if b < 0.0 {
            return (1.0, 0.0);
        }
        if lo > hi {
            break;
        }
    }
    (lo, hi)
}

fn cloud_touches(
    c: &ObjectCloud,
    g: &Gripper,
    object_from_hand: &Pose,
    until: f64,
) -> std::result::Result<[Touch; 2], Placement> {
    let path = g.closing();
    let open_mid = g.open_midpoint();
    // the points the hand can reach: within the hand's reach of the pad midpoint
    let reach = g.reach;
    let centre = object_from_hand * Point3::from(open_mid);
    let near = c.within(&centre.coords, reach + 1e-3);
    let hand_from_object = object_from_hand.inverse();
    let local: Vec<(usize, Vector3<f64>)> = near
        .iter()
        .map(|&j| (j, (hand_from_object * Point3::from(c.points[j])).coords))
        .collect();
    // the cloud samples a surface: the hand is grown by the point spacing so that it
    // cannot slip between samples of the surface it would touch
    let margin = c.spacing;
    let hits = |h: &ConvexHull, part_from_hand: &Pose| {
        local
            .iter()
            .any(|(_, q)| h.depth(&(part_from_hand * Point3::from(*q)).coords) >= -margin)
    };
    for h in &g.palm {
        if hits(h, &Pose::identity()) {
            return Err(Placement::HandCollides);
        }
    }
    for (f, poses) in g.fingers.iter().zip(&path[0].parts) {
        for (part, pose) in f.parts.iter().zip(poses) {
            let inv = pose.inverse();
            if part.hulls.iter().any(|h| hits(h, &inv)) {
                return Err(Placement::HandCollides);
            }
        }
    }
    let touch = |k: usize| {
        close_finger(
            g,
            k,
            object_from_hand,
            until,
            |pi, pose| {
                let inv = pose.inverse();
                g.fingers[k].parts[pi].hulls.iter().any(|h| hits(h, &inv))
            },
            |pi, from, dir, len, best| {
                let part_from_hand = from.inverse();
                let mv = part_from_hand.rotation * dir;
                let mut out: Option<(f64, usize)> = None;
                for (j, q) in &local {
                    let q = (part_from_hand * Point3::from(*q)).coords;
                    for h in &g.fingers[k].parts[pi].hulls {
                        let (lo, hi) = inside_range(h, &q, &mv, margin);
                        if lo > hi || hi < 0.0 || lo > len {
                            continue;
                        }
                        let fr = lo.max(0.0) / len;
                        if out.map(|o| o.0).or(best).is_none_or(|b| fr < b) {
                            out = Some((fr, *j));
                        }
                    }
                }
                out.map(|(fr, j)| (fr, c.points[j], c.normals[j]))
            },
        )
    };
    let touches = [touch(0)?, touch(1)?];
    Ok(touches)
}

//! Closing the hand on the object: one placement checked as a real hand meets it.
//! The fingers close to their first touches (shape casts on a mesh, moving-polytope
//! intervals on a cloud). Coupled fingers are then re-centred on the touches (the hand
//! slides along the closing axis). The open hand, at the opening the grasp is opened
//! to (width plus [`OPEN_MARGIN`]), and its approach must be free. Each touch must be
//! on the pad's face, and the surface it presses clear of the pad's edge. The normal
//! at each touch is the mean over that surface, and it must lie inside the friction
//! cone. Force closure is Nguyen's two-contact test. Used by the antipodal and the
//! learned generators alike.

use nalgebra::{Point3, Rotation3, Vector3};

use super::antipodal::{AntipodalParams, SynthesizedGrasp, needed_friction};
use super::gripper::{FingerMotion, Gripper};
use super::object::{GraspObject, ObjectCloud};
use crate::geometry::{ConvexHull, ObjectMesh};
use crate::robot::Pose;

/// How much wider than a grasp's width the hand is opened to reach it (m, both sides
/// together): the opening the generators, the scene's hand-at-grasp check and the
/// independent checker all test the open hand at.
pub const OPEN_MARGIN: f64 = 0.004;

/// A touch lies on the pad's face when it is within this of the face's plane (m).
const FACE_TOLERANCE: f64 = 2e-4;

/// What one placement came to.
pub(super) enum Placement {
    HandCollides,
    Duplicate,
    ApproachCollides,
    FingerMisses,
    OffCentre,
    OffPad,
    NearPadEdge,
    ContactOutsideCone,
    NoForceClosure,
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
            Placement::Duplicate => stats.duplicates += 1,
            Placement::ApproachCollides => stats.approach_collides += 1,
            Placement::FingerMisses => stats.finger_misses += 1,
            Placement::OffCentre => stats.off_centre += 1,
            Placement::OffPad => stats.off_pad += 1,
            Placement::NearPadEdge => stats.near_pad_edge += 1,
            Placement::ContactOutsideCone => stats.contact_outside_cone += 1,
            Placement::NoForceClosure => stats.no_force_closure += 1,
            Placement::Ok(b) => return Some(*b),
        }
        None
    }
}

/// How a placement is checked.
#[derive(Clone, Copy)]
pub(super) enum Mode<'a> {
    /// A candidate: coupled fingers are re-centred on their first touches, and the
    /// hand is opened to the width they give plus [`OPEN_MARGIN`]. A candidate the
    /// generator already has (asked once it is re-centred) is not checked further.
    Candidate(&'a dyn Fn(&Pose) -> bool),
    /// A grasp's pose with an error: the hand stays where it is, opened to this
    /// opening (m); the touches need not be centred (coupled fingers then shove the
    /// object, which is not a failure).
    Fixed(f64),
}

/// Check one hand placement (see the module's text). `until`: the closing stops at
/// this opening (m): a finger not touching by then misses.
pub(super) fn place(
    object: &GraspObject,
    g: &Gripper,
    p: &AntipodalParams,
    object_from_hand: &Pose,
    until: f64,
    mode: Mode<'_>,
) -> Placement {
    match checked(object, g, p, object_from_hand, until, mode) {
        Ok(ok) => ok,
        Err(pl) => pl,
    }
}

fn checked(
    object: &GraspObject,
    g: &Gripper,
    p: &AntipodalParams,
    object_from_hand: &Pose,
    until: f64,
    mode: Mode<'_>,
) -> std::result::Result<Placement, Placement> {
    // the palm does not move with the fingers: a palm in the object ends it early
    if palm_collides(object, g, object_from_hand) {
        return Err(Placement::HandCollides);
    }
    let recentre = g.coupled && matches!(mode, Mode::Candidate(_));
    let (object_from_hand, open, touches) = match mode {
        Mode::Fixed(open) => (
            *object_from_hand,
            open,
            touches(object, g, object_from_hand, open, until)?,
        ),
        Mode::Candidate(known) => {
            let first = touches(object, g, object_from_hand, g.max_width, until)?;
            let (w0, w1) = (g.width_at(first[0].drive), g.width_at(first[1].drive));
            // coupled fingers meet the object together once the hand is centred on
            // the touches: it slides along the closing axis by half their difference
            let shift = if recentre { (w0 - w1) / 4.0 } else { 0.0 };
            let object_from_hand = Pose::from_parts(
                (object_from_hand.translation.vector
                    + object_from_hand.rotation * (g.closing_axis * shift))
                    .into(),
                object_from_hand.rotation,
            );
            if known(&object_from_hand) {
                return Err(Placement::Duplicate);
            }
            let width = if recentre {
                (w0 + w1) / 2.0
            } else {
                w0.max(w1)
            };
            let open = (width + OPEN_MARGIN).min(g.max_width);
            let touches = match g.motion {
                // straight fingers sweep the same lines from the new place: the same
                // touches, each reached when its pad is where it touched before
                FingerMotion::Straight => {
                    let mut t = first;
                    t[0].drive = g.drive_at(w0 - 2.0 * shift);
                    t[1].drive = g.drive_at(w1 + 2.0 * shift);
                    t
                }
                FingerMotion::Arc => touches(object, g, &object_from_hand, open, until)?,
            };
            (object_from_hand, open, touches)
        }
    };
    if recentre {
        let off = (g.width_at(touches[0].drive) - g.width_at(touches[1].drive)).abs() / 2.0;
        if off > p.max_off_centre {
            return Err(Placement::OffCentre);
        }
    }
    // a cloud's touch is a point up to its spacing in front of the pad
    let slack = match object {
        GraspObject::Cloud(c) => c.spacing,
        GraspObject::Mesh(_) => 0.0,
    };
    let object_from_pads = [0, 1].map(|k| {
        let f = &g.fingers[k];
        object_from_hand * g.parts_at_drive(touches[k].drive)[k][f.pad_part]
    });
    for (k, t) in touches.iter().enumerate() {
        if !on_pad(g, k, t, &object_from_pads[k], slack) {
            return Err(Placement::OffPad);
        }
    }
    let mut patches = [(Vector3::zeros(), Vector3::zeros()); 2];
    for (k, t) in touches.iter().enumerate() {
        let (centre, normal, inside) = pressed(
            object,
            g,
            k,
            t,
            &object_from_pads[k],
            (slack, p.footprint_depth),
        );
        if inside < p.pad_margin {
            return Err(Placement::NearPadEdge);
        }
        patches[k] = (centre, normal);
    }
    hand_free(object, g, &object_from_hand, open, p.approach_distance)?;
    let quality = touches
        .iter()
        .zip(&patches)
        .map(|(t, (_, n))| needed_friction(&t.push, n))
        .fold(0.0, f64::max);
    if quality > p.friction {
        return Err(Placement::ContactOutsideCone);
    }
    let force_closure = force_closure(&patches, p.friction);
    if p.force_closure == super::ForceClosure::Require && !force_closure {
        return Err(Placement::NoForceClosure);
    }
    // the opening the hand holds the object at: the pads' distance at the touches
    let width = (g.width_at(touches[0].drive) + g.width_at(touches[1].drive)) / 2.0;
    Ok(Placement::Ok(Box::new((
        SynthesizedGrasp {
            name: String::new(),
            object_from_tcp: object_from_hand * g.hand_from_tcp,
            width,
            quality,
            contacts: [touches[0].point, touches[1].point],
            pressed: [patches[0].0, patches[1].0],
            normals: [patches[0].1, patches[1].1],
            force_closure,
            tolerance: None,
        },
        object_from_hand.rotation,
    ))))
}

/// Nguyen's two-contact force closure: the line between the contacts lies inside
/// both friction cones (about the inward normals). `patches`: `(centre, outward
/// normal)` of each contact.
pub(super) fn force_closure(patches: &[(Vector3<f64>, Vector3<f64>); 2], mu: f64) -> bool {
    let line = patches[1].0 - patches[0].0;
    let len = line.norm();
    if len < 1e-9 {
        return false;
    }
    let u = line / len;
    needed_friction(&u, &patches[0].1) <= mu && needed_friction(&(-u), &patches[1].1) <= mu
}

/// The pad's rectangle of finger `k` in its link's frame: its centre, its inward
/// normal, and its two in-plane axes with their half-lengths (along the approach,
/// across).
type Rectangle = (Vector3<f64>, Vector3<f64>, [(Vector3<f64>, f64); 2]);

fn pad_rectangle(g: &Gripper, k: usize) -> Rectangle {
    let f = &g.fingers[k];
    let open = g.closing()[0].parts[k][f.pad_part].rotation;
    let n = f.pad_normal_in_link;
    let a = open.inverse() * g.approach_axis;
    let a = (a - n * n.dot(&a)).normalize();
    let c = n.cross(&a);
    (
        f.pad_in_link,
        n,
        [(a, g.pad_size[0] / 2.0), (c, g.pad_size[1] / 2.0)],
    )
}

/// How far `d` (pad link frame, from the pad's centre) lies inside the rectangle's
/// edge (m; negative outside).
fn inside_rectangle(r: &Rectangle, d: &Vector3<f64>) -> f64 {
    r.2.iter()
        .map(|(a, h)| h - d.dot(a).abs())
        .fold(f64::INFINITY, f64::min)
}

/// The touch `t` of finger `k` (its pad link at `object_from_pad`) is on its pad's
/// face: the pad's hull, on the face's plane, inside its rectangle. `slack` (m): how far in front of the face a touch may
/// be (a cloud's spacing).
fn on_pad(g: &Gripper, k: usize, t: &Touch, object_from_pad: &Pose, slack: f64) -> bool {
    let f = &g.fingers[k];
    if t.part != f.pad_part || t.hull != f.pad_hull {
        return false;
    }
    let local = (object_from_pad.inverse() * Point3::from(t.point)).coords;
    let r = pad_rectangle(g, k);
    let d = local - r.0;
    d.dot(&r.1).abs() <= FACE_TOLERANCE + slack
        && inside_rectangle(&r, &d) >= -(FACE_TOLERANCE + slack)
}

/// The surface the pad of finger `k` (its link at `object_from_pad`) presses at touch
/// `t`: the object inside the pad's
/// rectangle up to `before + depth` (m) in front of its face (`before`: how far in
/// front a touch may be, a cloud's spacing). Returns
/// its centre and mean outward normal (object frame), and how far the centre lies
/// inside the pad's edge (m). Where nothing is inside, the touch's own point and
/// normal.
fn pressed(
    object: &GraspObject,
    g: &Gripper,
    k: usize,
    t: &Touch,
    object_from_pad: &Pose,
    (before, depth): (f64, f64),
) -> (Vector3<f64>, Vector3<f64>, f64) {
    let r = pad_rectangle(g, k);
    let (centre, n, axes) = r;
    // the box: its axes (along, across, normal) in the pad link's frame
    let rot = Rotation3::from_matrix_unchecked(nalgebra::Matrix3::from_columns(&[
        axes[0].0, axes[1].0, n,
    ]));
    // from just behind the face to `before + depth` in front of it (the object's side)
    let (lo, hi) = (-FACE_TOLERANCE, before + depth);
    let object_from_box =
        object_from_pad * Pose::from_parts((centre + n * ((lo + hi) / 2.0)).into(), rot);
    let half = Vector3::new(axes[0].1, axes[1].1, (hi - lo) / 2.0);
    let (c, nsum) = match object {
        GraspObject::Mesh(m) => {
            let (area, c, nsum) = m.surface_in_box(&object_from_box, &half);
            if area <= 0.0 {
                (t.point, t.normal)
            } else {
                (c, nsum)
            }
        }
        GraspObject::Cloud(cl) => {
            let box_from_object = object_from_box.inverse();
            let inside: Vec<usize> = cl
                .within(&object_from_box.translation.vector, half.norm())
                .into_iter()
                .filter(|&j| {
                    let q = box_from_object * Point3::from(cl.points[j]);
                    (0..3).all(|a| q[a].abs() <= half[a])
                })
                .collect();
            if inside.is_empty() {
                (t.point, t.normal)
            } else {
                let c = inside.iter().map(|&j| cl.points[j]).sum::<Vector3<f64>>()
                    / inside.len() as f64;
                (c, inside.iter().map(|&j| cl.normals[j]).sum())
            }
        }
    };
    let normal = nsum.try_normalize(1e-12).unwrap_or(t.normal);
    let local = (object_from_pad.inverse() * Point3::from(c)).coords;
    (c, normal, inside_rectangle(&r, &(local - centre)))
}

/// The palm in the object (the one part that does not move with the opening).
fn palm_collides(object: &GraspObject, g: &Gripper, object_from_hand: &Pose) -> bool {
    match object {
        GraspObject::Mesh(m) => {
            // the object reaching the palm along the approach axis: one parity count
            // decides the common collision before the palm's exact test
            if let Some(depth) = g.palm_depth {
                let a = object_from_hand.rotation * g.approach_axis;
                let centre = object_from_hand * Point3::from(g.open_midpoint());
                let q = centre.coords - a * (depth + 1e-4);
                if m.inside_along(&q, &(-a)) {
                    return true;
                }
            }
            g.palm
                .iter()
                .any(|h| m.hull_collides_surface(h, object_from_hand))
        }
        GraspObject::Cloud(c) => {
            let local = CloudLocal::new(c, g, object_from_hand, 0.0);
            g.palm.iter().any(|h| local.hits(h, &Pose::identity()))
        }
    }
}

/// Both fingers' first touches, closing from opening `from` (m) to `until`.
fn touches(
    object: &GraspObject,
    g: &Gripper,
    object_from_hand: &Pose,
    from: f64,
    until: f64,
) -> std::result::Result<[Touch; 2], Placement> {
    match object {
        GraspObject::Mesh(m) => mesh_touches(m, g, object_from_hand, from, until),
        GraspObject::Cloud(c) => cloud_touches(c, g, object_from_hand, from, until),
    }
}

/// Every hull of the hand with its fingers' parts at `parts`, with `hand_from_hull`.
fn open_hulls<'g>(g: &'g Gripper, parts: &[Vec<Pose>; 2]) -> Vec<(&'g ConvexHull, Pose)> {
    g.palm
        .iter()
        .map(|h| (h, Pose::identity()))
        .chain(g.fingers.iter().zip(parts).flat_map(|(f, poses)| {
            f.parts
                .iter()
                .zip(poses)
                .flat_map(|(part, pose)| part.hulls.iter().map(move |h| (h, *pose)))
        }))
        .collect()
}

/// The hand open to `open` (m) at `object_from_hand` and on its way there, backing out
/// `approach` m along the approach axis: free of the object.
fn hand_free(
    object: &GraspObject,
    g: &Gripper,
    object_from_hand: &Pose,
    open: f64,
    approach: f64,
) -> std::result::Result<(), Placement> {
    let parts = g.fingers_at(open);
    let hulls = open_hulls(g, &parts);
    match object {
        GraspObject::Mesh(m) => {
            for (h, hand_from_hull) in &hulls {
                if m.hull_collides_surface(h, &(object_from_hand * hand_from_hull)) {
                    return Err(Placement::HandCollides);
                }
            }
            // a hand wholly inside the object touches no surface: one point per piece
            // decides (palm and fingers are connected and none crosses the surface)
            let probes = g
                .palm
                .first()
                .map(|h| object_from_hand * Point3::from(h.centroid()))
                .into_iter()
                .chain(g.fingers.iter().zip(&parts).filter_map(|(f, poses)| {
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
            if approach > 0.0 {
                let back = -(object_from_hand.rotation * g.approach_axis);
                for (h, hand_from_hull) in &hulls {
                    let pose = object_from_hand * hand_from_hull;
                    if m.sweep_collides(h, &pose, &back, approach) {
                        return Err(Placement::ApproachCollides);
                    }
                }
            }
        }
        GraspObject::Cloud(c) => {
            let local = CloudLocal::new(c, g, object_from_hand, approach);
            for (h, hand_from_hull) in &hulls {
                if local.hits(h, &hand_from_hull.inverse()) {
                    return Err(Placement::HandCollides);
                }
            }
            if approach > 0.0 {
                for (h, hand_from_hull) in &hulls {
                    let hull_from_hand = hand_from_hull.inverse();
                    // the hull backs out by s * (-approach): a point moves by
                    // s * approach relative to it, i.e. by -s * m with m = -approach
                    let m = hull_from_hand.rotation * (-g.approach_axis);
                    if local.points.iter().any(|(_, q)| {
                        let q = (hull_from_hand * Point3::from(*q)).coords;
                        let (lo, hi) = inside_range(h, &q, &m, local.margin);
                        lo <= hi && hi >= 0.0 && lo <= approach
                    }) {
                        return Err(Placement::ApproachCollides);
                    }
                }
            }
        }
    }
    Ok(())
}

/// A finger's first touch: the drive there, the point and the object's outward
/// normal (object frame), the direction the finger presses there (unit, object
/// frame: the pad face's inward normal, which for straight fingers is their motion),
/// and the part and hull that touched.
#[derive(Debug, Clone, Copy)]
struct Touch {
    drive: f64,
    point: Vector3<f64>,
    normal: Vector3<f64>,
    push: Vector3<f64>,
    part: usize,
    hull: usize,
}

/// A closing step: the drive and opening at its start and `hand_from_part` of both
/// fingers' parts there.
struct Step {
    drive: f64,
    width: f64,
    parts: [Vec<Pose>; 2],
}

/// The closing from opening `from` (m) on: `from` itself, then the gripper's closing
/// steps narrower than it.
fn steps_from(g: &Gripper, from: f64) -> Vec<Step> {
    let drive = g.drive_at(from);
    std::iter::once(Step {
        drive,
        width: g.width_at(drive),
        parts: g.parts_at_drive(drive),
    })
    .chain(
        g.closing()
            .iter()
            .filter(|s| s.width < from - 1e-12)
            .map(|s| Step {
                drive: s.drive,
                width: s.width,
                parts: s.parts.clone(),
            }),
    )
    .collect()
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
/// A cast's first contact: the fraction of the step, the point and the outward
/// normal (object frame), and the hull of the part that touched.
type Hit = (f64, Vector3<f64>, Vector3<f64>, usize);

/// Close finger `k` from opening `from` step by step to its first touch (stopping at
/// opening `until`). `turns_into(part, hand_from_part)`: a turning part there reaches
/// the object. `cast(part, hand_from_part, dir, len, best)`: the first contact of a
/// translating part moving `len` m along unit `dir` (hand frame), sooner than
/// fraction `best` if given.
fn close_finger(
    g: &Gripper,
    k: usize,
    object_from_hand: &Pose,
    (from, until): (f64, f64),
    turns_into: impl Fn(usize, &Pose) -> bool,
    mut cast: impl FnMut(usize, &Pose, &Vector3<f64>, f64, Option<f64>) -> Option<Hit>,
) -> std::result::Result<Touch, Placement> {
    let f = &g.fingers[k];
    for step in steps_from(g, from).windows(2) {
        let (s0, s1) = (&step[0], &step[1]);
        if s0.width < until {
            break;
        }
        let drive = |fr: f64| s0.drive + (s1.drive - s0.drive) * fr;
        let mut best: Option<(Hit, usize)> = None;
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
            if let Some(hit) = cast(pi, a, &(delta / len), len, best.map(|b| b.0.0)) {
                best = Some((hit, pi));
            }
        }
        if let Some(t) = turned_into
            && best.is_none_or(|((fr, ..), _)| t < fr)
        {
            return Err(Placement::HandCollides);
        }
        if let Some(((fr, point, normal, hull), part)) = best {
            let drive = drive(fr);
            return Ok(Touch {
                drive,
                point,
                normal,
                push: object_from_hand.rotation * g.pad_normal_at(k, drive),
                part,
                hull,
            });
        }
    }
    Err(Placement::FingerMisses)
}

fn mesh_touches(
    m: &ObjectMesh,
    g: &Gripper,
    object_from_hand: &Pose,
    from: f64,
    until: f64,
) -> std::result::Result<[Touch; 2], Placement> {
    let touch = |k: usize| {
        close_finger(
            g,
            k,
            object_from_hand,
            (from, until),
            |pi, pose| {
                let pose = object_from_hand * pose;
                g.fingers[k].parts[pi]
                    .hulls
                    .iter()
                    .any(|h| m.hull_collides_surface(h, &pose))
            },
            |pi, start, dir, len, best| {
                let dir = object_from_hand.rotation * dir;
                let pose = object_from_hand * start;
                let mut out: Option<Hit> = None;
                for (hi, h) in g.fingers[k].parts[pi].hulls.iter().enumerate() {
                    let bound = out.map(|o| o.0).or(best);
                    let max = bound.map_or(len, |b| b * len);
                    if let Some(hit) = m.cast_hull(h, &pose, &dir, max) {
                        let fr = hit.t / len;
                        if bound.is_none_or(|b| fr < b) {
                            out = Some((fr, hit.point, hit.normal, hi));
                        }
                    }
                }
                out
            },
        )
    };
    Ok([touch(0)?, touch(1)?])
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

/// The cloud points the hand can reach at one placement (hand frame) and the margin
/// the hand is grown by: the cloud samples a surface, so the hand is grown by the
/// point spacing so that it cannot slip between samples of the surface it would touch.
struct CloudLocal {
    points: Vec<(usize, Vector3<f64>)>,
    margin: f64,
}

impl CloudLocal {
    /// The points within the hand's reach of the open pads' midpoint, and `extra` m
    /// more.
    fn new(c: &ObjectCloud, g: &Gripper, object_from_hand: &Pose, extra: f64) -> CloudLocal {
        let centre = object_from_hand * Point3::from(g.open_midpoint());
        let hand_from_object = object_from_hand.inverse();
        let points = c
            .within(&centre.coords, g.reach + extra + 1e-3)
            .iter()
            .map(|&j| (j, (hand_from_object * Point3::from(c.points[j])).coords))
            .collect();
        CloudLocal {
            points,
            margin: c.spacing,
        }
    }

    /// Whether a point is inside hull `h` (grown by the margin) at `part_from_hand`.
    fn hits(&self, h: &ConvexHull, part_from_hand: &Pose) -> bool {
        self.points
            .iter()
            .any(|(_, q)| h.depth(&(part_from_hand * Point3::from(*q)).coords) >= -self.margin)
    }
}

fn cloud_touches(
    c: &ObjectCloud,
    g: &Gripper,
    object_from_hand: &Pose,
    from: f64,
    until: f64,
) -> std::result::Result<[Touch; 2], Placement> {
    let local = CloudLocal::new(c, g, object_from_hand, 0.0);
    let touch = |k: usize| {
        close_finger(
            g,
            k,
            object_from_hand,
            (from, until),
            |pi, pose| {
                let inv = pose.inverse();
                g.fingers[k].parts[pi]
                    .hulls
                    .iter()
                    .any(|h| local.hits(h, &inv))
            },
            |pi, start, dir, len, best| {
                let part_from_hand = start.inverse();
                let mv = part_from_hand.rotation * dir;
                let mut out: Option<(f64, usize, usize)> = None;
                for (j, q) in &local.points {
                    let q = (part_from_hand * Point3::from(*q)).coords;
                    for (hi, h) in g.fingers[k].parts[pi].hulls.iter().enumerate() {
                        let (lo, hi_s) = inside_range(h, &q, &mv, local.margin);
                        if lo > hi_s || hi_s < 0.0 || lo > len {
                            continue;
                        }
                        let fr = lo.max(0.0) / len;
                        if out.map(|o| o.0).or(best).is_none_or(|b| fr < b) {
                            out = Some((fr, *j, hi));
                        }
                    }
                }
                out.map(|(fr, j, hi)| (fr, c.points[j], c.normals[j], hi))
            },
        )
    };
    Ok([touch(0)?, touch(1)?])
}

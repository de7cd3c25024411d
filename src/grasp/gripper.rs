//! A two-finger gripper: the hand link, its fingers and how they move with one drive
//! value, the pads, the palm and the TCP. Everything is in the hand link's frame (m).
//!
//! The fingers hang from the hand through a small tree of joints, each of them an
//! affine function of the drive (a URDF's finger joint, its mimic joints, or the two
//! boxes of a described hand). Prismatic fingers move in straight lines; revolute
//! fingers (a parallel linkage such as a 2F-85's) move their pads on arcs, and the
//! opening is a function of the drive found by tabulating it.

use nalgebra::{Point3, Rotation3, Translation3, Unit, Vector3};

use crate::geometry::ConvexHull;
use crate::robot::Pose;

/// How one joint of the hand's tree moves.
#[derive(Debug, Clone, Copy, PartialEq)]
pub(super) enum Motion {
    Fixed,
    /// About the unit axis (joint frame), by the joint value (rad).
    Revolute(Unit<Vector3<f64>>),
    /// Along the unit axis (joint frame), by the joint value (m).
    Prismatic(Unit<Vector3<f64>>),
}

/// A joint of the hand's tree: its value is `a * drive + b`.
#[derive(Debug, Clone)]
pub(super) struct HandJoint {
    pub name: String,
    /// The link it carries.
    pub child: String,
    /// The joint carrying the parent link (earlier in the list); `None`: the hand link.
    pub parent: Option<usize>,
    /// `parent_link_from_joint` at value 0.
    pub origin: Pose,
    pub motion: Motion,
    /// The joint value as an affine function of the drive: `a * drive + b`.
    pub a: f64,
    pub b: f64,
}

/// A moving link of a finger with collision geometry.
#[derive(Debug, Clone)]
pub struct FingerPart {
    /// URDF link name (or `left finger` / `right finger` for a described hand).
    pub link: String,
    /// Collision hulls, link frame.
    pub hulls: Vec<ConvexHull>,
    /// Index of the hand joint whose child this link is.
    pub(super) joint: usize,
}

/// One finger: the moving links on one side of the hand, and its pad.
#[derive(Debug, Clone)]
pub struct Finger {
    /// The link carrying the pad.
    pub link: String,
    /// The first moving joint from the hand towards the pad.
    pub joint: String,
    /// Every moving link of this side with collision geometry; `parts[pad_part]`
    /// carries the pad.
    pub parts: Vec<FingerPart>,
    pub pad_part: usize,
    /// Index in `parts[pad_part].hulls` of the hull holding the pad.
    pub pad_hull: usize,
    /// Centre of the pad face, in the pad link's frame.
    pub pad_in_link: Vector3<f64>,
    /// The pad face's inward unit normal (towards the other finger), pad link frame:
    /// the direction the pad presses.
    pub pad_normal_in_link: Vector3<f64>,
}

/// How the fingers move with the drive.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum FingerMotion {
    /// In straight lines (prismatic joints): pads translate along the closing axis.
    Straight,
    /// On arcs (revolute joints, a linkage): the pads' midpoint moves with the opening.
    Arc,
}

/// Steps the closing of arc-moving fingers is cut into: chords of the arc, within a few
/// micrometres of it for a 2F-85-sized knuckle.
const ARC_STEPS: usize = 32;
/// Drive values tabulated for the opening (width) function.
const TABLE: usize = 1024;

/// One step of the closing: the drive, the opening there, and `hand_from_part` of
/// every part of both fingers.
#[derive(Debug, Clone)]
pub struct ClosingStep {
    pub drive: f64,
    /// The pads' distance (m).
    pub width: f64,
    pub parts: [Vec<Pose>; 2],
}

/// A two-finger gripper. Immutable; share it between threads.
#[derive(Debug, Clone)]
pub struct Gripper {
    /// Where it was read from (a URDF, or a described hand's file).
    pub origin: String,
    /// The hand link: every pose here is in its frame.
    pub hand: String,
    /// The TCP link (or frame) grasps are given for.
    pub tcp: String,
    /// `hand_from_tcp`.
    pub hand_from_tcp: Pose,
    /// The joint that drives the fingers (URDF name; `opening` for a described hand).
    pub driver: String,
    /// The two fingers; finger 0 opens along `+closing_axis`.
    pub fingers: [Finger; 2],
    /// Straight or arc motion.
    pub motion: FingerMotion,
    /// The fingers are coupled (one drive: mimic joints, a linkage, a described hand)
    /// and close together; `false`: each closes on its own (two free finger joints).
    pub coupled: bool,
    /// Unit axis the fingers close along (finger 0 opens along it), hand frame.
    pub closing_axis: Vector3<f64>,
    /// Unit approach axis (palm towards the fingertips), perpendicular to the closing
    /// axis, hand frame.
    pub approach_axis: Vector3<f64>,
    /// Pad size (m): along the approach axis and across both axes.
    pub pad_size: [f64; 2],
    /// The palm: hulls of the hand link and of links fixed to it (hand frame).
    pub palm: Vec<ConvexHull>,
    /// Narrowest opening (m): the pads' distance along the closing axis, fully closed
    /// (0 or below: the pads meet).
    pub min_width: f64,
    /// Widest opening (m), fully open.
    pub max_width: f64,
    /// How far the palm is behind the pads' midpoint at full opening along the approach
    /// axis (m); `None` when the axis misses the palm.
    pub palm_depth: Option<f64>,
    /// The drive fully open and fully closed (the driver's limits).
    pub(super) drive_open: f64,
    pub(super) drive_closed: f64,
    pub(super) joints: Vec<HandJoint>,
    /// `(drive, width)` from fully closed to fully open, width increasing.
    pub(super) table: Vec<(f64, f64)>,
    /// The closing, fully open to fully closed, in steps.
    pub(super) closing: Vec<ClosingStep>,
    /// The pads' midpoint fully open (hand frame).
    pub(super) open_midpoint: Vector3<f64>,
    /// How far any point of the hand gets from `open_midpoint` over the closing (m).
    pub(super) reach: f64,
}

impl HandJoint {
    fn local(&self, drive: f64) -> Pose {
        let v = self.a * drive + self.b;
        match self.motion {
            Motion::Fixed => self.origin,
            Motion::Revolute(axis) => {
                self.origin
                    * Pose::from_parts(Default::default(), Rotation3::from_axis_angle(&axis, v))
            }
            Motion::Prismatic(axis) => {
                self.origin
                    * Pose::from_parts(
                        Translation3::from(axis.into_inner() * v),
                        Rotation3::identity(),
                    )
            }
        }
    }
}

/// `hand_from_child(j)` of every joint at `drive` (parents come first).
pub(super) fn joint_poses(joints: &[HandJoint], drive: f64) -> Vec<Pose> {
    let mut out: Vec<Pose> = Vec::with_capacity(joints.len());
    for j in joints {
        let parent = j.parent.map_or(Pose::identity(), |p| out[p]);
        out.push(parent * j.local(drive));
    }
    out
}

impl Gripper {
    /// `hand_from_part` of every part of both fingers at `drive`.
    pub(super) fn parts_at_drive(&self, drive: f64) -> [Vec<Pose>; 2] {
        let poses = joint_poses(&self.joints, drive);
        [0, 1].map(|k| {
            self.fingers[k]
                .parts
                .iter()
                .map(|p| poses[p.joint])
                .collect()
        })
    }

    /// `hand_from_link` of every link the hand's joints carry, at drive value `drive`
    /// (the driving joint's value, rad or m), with the mimic joints following it.
    pub fn link_poses(&self, drive: f64) -> Vec<(&str, Pose)> {
        self.joints
            .iter()
            .zip(joint_poses(&self.joints, drive))
            .map(|(j, p)| (j.child.as_str(), p))
            .collect()
    }

    /// Both pads' centres (hand frame) at `drive`.
    pub(super) fn pads_at_drive(&self, drive: f64) -> [Vector3<f64>; 2] {
        let poses = joint_poses(&self.joints, drive);
        [0, 1].map(|k| {
            let f = &self.fingers[k];
            (poses[f.parts[f.pad_part].joint] * Point3::from(f.pad_in_link)).coords
        })
    }

    /// Finger `k`'s pad's inward normal (hand frame) at `drive`.
    pub(super) fn pad_normal_at(&self, k: usize, drive: f64) -> Vector3<f64> {
        let f = &self.fingers[k];
        let poses = joint_poses(&self.joints, drive);
        poses[f.parts[f.pad_part].joint].rotation * f.pad_normal_in_link
    }

    /// The opening at `drive` (m): the pads' distance along the closing axis.
    pub(super) fn width_at_drive(&self, drive: f64) -> f64 {
        let [p0, p1] = self.pads_at_drive(drive);
        (p0 - p1).dot(&self.closing_axis)
    }

    /// The hand's joint values with the pads `width` apart (m), as a planner commands
    /// them: the driving joint of coupled fingers (mimic joints follow it), each
    /// finger's joint otherwise; rad or m. `None` for a hand described by its dimensions
    /// (it has no URDF joints).
    pub fn posture(&self, width: f64) -> Option<Vec<(String, f64)>> {
        let drive = self.drive_at(width);
        let names: Vec<&str> = if self.coupled {
            vec![self.driver.as_str()]
        } else {
            self.fingers.iter().map(|f| f.joint.as_str()).collect()
        };
        names
            .into_iter()
            .map(|n| {
                let j = self.joints.iter().find(|j| j.name == n)?;
                Some((n.to_string(), j.a * drive + j.b))
            })
            .collect()
    }

    /// The drive giving opening `width` (m), clamped into the range.
    pub fn drive_at(&self, width: f64) -> f64 {
        let t = &self.table;
        if width <= t[0].1 {
            return t[0].0;
        }
        if width >= t[t.len() - 1].1 {
            return t[t.len() - 1].0;
        }
        let i = t.partition_point(|&(_, w)| w < width).max(1);
        let ((d0, w0), (d1, w1)) = (t[i - 1], t[i]);
        d0 + (d1 - d0) * (width - w0) / (w1 - w0)
    }

    /// The opening (m) when the closing has reached drive value `drive`.
    pub fn width_at(&self, drive: f64) -> f64 {
        self.width_at_drive(drive)
    }

    /// `hand_from_part` of both fingers' parts with the pads `width` apart (m).
    pub fn fingers_at(&self, width: f64) -> [Vec<Pose>; 2] {
        self.parts_at_drive(self.drive_at(width))
    }

    /// Both pads' centres (hand frame) with the pads `width` apart.
    pub fn pads_at(&self, width: f64) -> [Vector3<f64>; 2] {
        self.pads_at_drive(self.drive_at(width))
    }

    /// The pads' midpoint fully open (hand frame).
    pub fn open_midpoint(&self) -> Vector3<f64> {
        self.open_midpoint
    }

    /// The pads' midpoint (hand frame) with the pads `width` apart: where the midpoint
    /// of a grasp's contacts goes. Constant for straight fingers.
    pub fn pad_midpoint_at(&self, width: f64) -> Vector3<f64> {
        let [p0, p1] = self.pads_at(width);
        (p0 + p1) / 2.0
    }

    /// Every hull of the hand with the pads `width` apart, each with `hand_from_hull`
    /// and the link it belongs to.
    pub fn hand_hulls(&self, width: f64) -> Vec<(&str, &ConvexHull, Pose)> {
        let mut out: Vec<(&str, &ConvexHull, Pose)> = self
            .palm
            .iter()
            .map(|h| (self.hand.as_str(), h, Pose::identity()))
            .collect();
        for (f, poses) in self.fingers.iter().zip(self.fingers_at(width)) {
            for (part, pose) in f.parts.iter().zip(poses) {
                out.extend(part.hulls.iter().map(|h| (part.link.as_str(), h, pose)));
            }
        }
        out
    }

    /// The closing from fully open to fully closed: drive values with both fingers'
    /// `hand_from_part`, one step for straight fingers, chords of the arc for others.
    pub fn closing(&self) -> &[ClosingStep] {
        &self.closing
    }

    /// The drive's range as `(open, closed)`.
    pub fn drive_range(&self) -> (f64, f64) {
        (self.drive_open, self.drive_closed)
    }

    /// Finish a gripper: the opening table (checked to grow with the drive one way),
    /// the widths, the closing steps and the palm depth. `self.table` and
    /// `self.closing` may be empty on entry.
    pub(super) fn finish(mut self) -> std::result::Result<Gripper, String> {
        let (lo, hi) = (self.drive_open, self.drive_closed);
        let mut table: Vec<(f64, f64)> = (0..=TABLE)
            .map(|i| {
                let d = lo + (hi - lo) * i as f64 / TABLE as f64;
                (d, self.width_at_drive(d))
            })
            .collect();
        // open to closed, the width must fall all the way
        for w in table.windows(2) {
            if w[1].1.partial_cmp(&w[0].1) != Some(std::cmp::Ordering::Less) {
                return Err(format!(
                    "the opening does not shrink steadily as '{}' goes from {} to {} (it is {:.6} m at {:.6} and {:.6} m at {:.6})",
                    self.driver, lo, hi, w[0].1, w[0].0, w[1].1, w[1].0
                ));
            }
        }
        table.reverse();
        self.min_width = table[0].1;
        self.max_width = table[table.len() - 1].1;
        if self.max_width.is_nan() || self.max_width <= 0.0 {
            return Err(format!(
                "the pads are never apart (widest opening {:.6} m)",
                self.max_width
            ));
        }
        self.table = table;
        let steps = match self.motion {
            FingerMotion::Straight => 1,
            FingerMotion::Arc => ARC_STEPS,
        };
        self.closing = (0..=steps)
            .map(|i| {
                let d = lo + (hi - lo) * i as f64 / steps as f64;
                ClosingStep {
                    drive: d,
                    width: self.width_at_drive(d),
                    parts: self.parts_at_drive(d),
                }
            })
            .collect();
        let centre = self.pad_midpoint_at(self.max_width);
        self.palm_depth = palm_depth(&self.palm, &centre, &self.approach_axis);
        self.open_midpoint = centre;
        let mut reach: f64 = 0.0;
        for step in &self.closing {
            for (f, poses) in self.fingers.iter().zip(&step.parts) {
                for (part, pose) in f.parts.iter().zip(poses) {
                    for h in &part.hulls {
                        for v in &h.vertices {
                            reach = reach.max(((pose * Point3::from(*v)).coords - centre).norm());
                        }
                    }
                }
            }
        }
        for h in &self.palm {
            for v in &h.vertices {
                reach = reach.max((v - centre).norm());
            }
        }
        self.reach = reach;
        Ok(self)
    }
}

/// Where the ray `centre - s * approach` enters the palm (the smallest `s >= 0`),
/// `None` when it misses every palm hull.
fn palm_depth(palm: &[ConvexHull], centre: &Vector3<f64>, approach: &Vector3<f64>) -> Option<f64> {
    palm.iter()
        .filter_map(|h| {
            let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
            for p in &h.planes {
                let n = Vector3::new(p[0], p[1], p[2]);
                // n . (m - s a) <= o  <=>  -s (n . a) <= o - n . m
                let (a, b) = (-n.dot(approach), p[3] - n.dot(centre));
                if a > 1e-12 {
                    hi = hi.min(b / a);
                } else if a < -1e-12 {
                    lo = lo.max(b / a);
                } else if b < 0.0 {
                    return None;
                }
            }
            (lo <= hi).then_some(lo)
        })
        .reduce(f64::min)
}

/// Vertices within this of a finger's innermost one along the closing axis form its
/// pad (m).
pub(super) const PAD_TOLERANCE: f64 = 1e-3;

/// A found pad: part, hull, centre (part frame), face vertices (hand frame).
pub(super) type FoundPad = (usize, usize, Vector3<f64>, Vec<Vector3<f64>>);

/// The pad of one side: `(part, hull, centre in the part's frame)`, the hull reaching
/// furthest inwards (`inward`, hand frame) with the parts at `poses`; and its
/// vertices on the face (hand frame).
pub(super) fn find_pad(
    parts: &[FingerPart],
    poses: &[Pose],
    inward: &Vector3<f64>,
) -> Option<FoundPad> {
    let mut best: Option<(usize, usize, f64)> = None;
    for (pi, (part, pose)) in parts.iter().zip(poses).enumerate() {
        for (hi, h) in part.hulls.iter().enumerate() {
            let reach = h
                .vertices
                .iter()
                .map(|v| (pose * Point3::from(*v)).coords.dot(inward))
                .fold(f64::NEG_INFINITY, f64::max);
            if best.is_none_or(|(_, _, r)| reach > r) {
                best = Some((pi, hi, reach));
            }
        }
    }
    let (pi, hi, reach) = best?;
    let pose = poses[pi];
    let face: Vec<Vector3<f64>> = parts[pi].hulls[hi]
        .vertices
        .iter()
        .map(|v| (pose * Point3::from(*v)).coords)
        .filter(|v| v.dot(inward) >= reach - PAD_TOLERANCE)
        .collect();
    let centre = face.iter().sum::<Vector3<f64>>() / face.len() as f64;
    let local = (pose.inverse() * Point3::from(centre)).coords;
    Some((pi, hi, local, face))
}

/// The extent of `points` along `axis` (m).
pub(super) fn extent(points: &[Vector3<f64>], axis: &Vector3<f64>) -> f64 {
    let (lo, hi) = points
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
            (lo.min(v.dot(axis)), hi.max(v.dot(axis)))
        });
    (hi - lo).max(0.0)
}

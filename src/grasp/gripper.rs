//! A parallel-jaw gripper read from the robot's URDF: the hand link, its two prismatic
//! finger joints (opening from their limits), the fingers' and the palm's collision
//! hulls, the finger pads (each finger's innermost face) and the TCP. Everything is in
//! the hand link's frame (m).

use std::path::Path;

use nalgebra::{Point3, Translation3, Vector3};

use crate::error::{Error, Result};
use crate::geometry::ConvexHull;
use crate::robot::{Chain, Pose};

/// One finger: its joint, the direction it opens along and how far.
#[derive(Debug, Clone)]
pub struct Finger {
    pub link: String,
    pub joint: String,
    /// Unit direction the finger moves when the joint value grows (opening), hand frame.
    pub opens_along: Vector3<f64>,
    /// Joint travel from closed to open (m).
    pub travel: f64,
    /// `hand_from_finger` at the closed position (joint value 0, clamped into limits).
    pub hand_from_closed: Pose,
    /// Collision hulls (finger frame).
    pub hulls: Vec<ConvexHull>,
    /// Centre of the pad (the finger's innermost face) at the closed position (hand frame).
    pub pad_centre: Vector3<f64>,
    /// Index in `hulls` of the hull holding the pad (it reaches furthest inwards).
    pub pad_hull: usize,
}

impl Finger {
    /// `hand_from_finger` with the joint at `opening` (m, 0 = closed).
    pub fn hand_from_finger(&self, opening: f64) -> Pose {
        Translation3::from(self.opens_along * opening) * self.hand_from_closed
    }
}

/// A two-finger parallel-jaw gripper.
#[derive(Debug, Clone)]
pub struct Gripper {
    /// Where it was read from.
    pub origin: String,
    pub hand: String,
    pub tcp: String,
    /// `hand_from_tcp` (the robot's TCP, the pose grasps are given for).
    pub hand_from_tcp: Pose,
    /// The two fingers; finger 0 opens along `+closing_axis`.
    pub fingers: [Finger; 2],
    /// Unit axis the fingers close along (finger 0 opens along it), hand frame.
    pub closing_axis: Vector3<f64>,
    /// Unit approach axis (palm towards the fingertips), perpendicular to the closing
    /// axis, hand frame.
    pub approach_axis: Vector3<f64>,
    /// Midpoint of the two pads' centres at the closed position (hand frame): where the
    /// grasped object's contacts' midpoint goes.
    pub pad_midpoint: Vector3<f64>,
    /// Pad size (m): along the approach axis and across both axes.
    pub pad_size: [f64; 2],
    /// The palm: hulls of the hand link and of links fixed to it (hand frame).
    pub palm: Vec<ConvexHull>,
    /// Widest opening (m): both fingers' travel.
    pub max_width: f64,
    /// How far the palm is from the pad midpoint along the approach axis, backwards
    /// (m); `None` when the axis misses the palm.
    pub palm_depth: Option<f64>,
}

/// Vertices within this of a finger's innermost one along its opening direction form
/// its pad (m).
const PAD_TOLERANCE: f64 = 1e-3;

impl Gripper {
    /// The gripper of `chain` (which must reach the TCP `chain.tip`), with the finger
    /// joints read from the URDF at `urdf`. `hand`: the link carrying the finger
    /// joints; `None` finds it (the parent of two prismatic joints whose children are
    /// attached to the chain).
    pub fn from_urdf(urdf: &Path, chain: &Chain, hand: Option<&str>) -> Result<Gripper> {
        Self::from_robot(&read_urdf(urdf)?, chain, hand)
    }

    /// The robot at `urdf` from its root link to `tcp`, and its gripper (`hand` as in
    /// [`Gripper::from_urdf`]).
    pub fn load(urdf: &Path, tcp: &str, hand: Option<&str>) -> Result<(Chain, Gripper)> {
        let robot = read_urdf(urdf)?;
        let root = robot
            .links
            .iter()
            .find(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
            .map(|l| l.name.clone())
            .ok_or_else(|| Error::NotATree {
                origin: urdf.display().to_string(),
                message: "no root link (every link is some joint's child)".into(),
            })?;
        let chain = Chain::from_urdf_file(urdf, &root, tcp)?;
        let gripper = Self::from_robot(&robot, &chain, hand)?;
        Ok((chain, gripper))
    }

    /// As [`Gripper::from_urdf`], from a parsed URDF.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        chain: &Chain,
        hand: Option<&str>,
    ) -> Result<Gripper> {
        let origin = chain.origin.clone();
        let bad = |m: String| Error::Invalid(format!("{origin}: gripper: {m}"));
        let prismatic: Vec<&urdf_rs::Joint> = robot
            .joints
            .iter()
            .filter(|j| matches!(j.joint_type, urdf_rs::JointType::Prismatic))
            .filter(|j| chain.link_index(&j.child.link).is_some())
            .filter(|j| chain.link_index(&j.parent.link).is_some())
            .filter(|j| hand.is_none_or(|h| j.parent.link == h))
            .collect();
        let hand_name = match hand {
            Some(h) => {
                if chain.link_index(h).is_none() {
                    return Err(Error::NoSuchLink {
                        origin: origin.clone(),
                        link: h.to_string(),
                        context: format!(
                            "the gripper's hand link (a link between '{}' and '{}' or fixed to it)",
                            chain.base, chain.tip
                        ),
                    });
                }
                h.to_string()
            }
            None => {
                let mut parents: Vec<&str> =
                    prismatic.iter().map(|j| j.parent.link.as_str()).collect();
                parents.sort();
                parents.dedup();
                match parents.as_slice() {
                    [one] => one.to_string(),
                    [] => {
                        return Err(bad(format!(
                            "no prismatic finger joints on the robot between '{}' and '{}' (name the hand with --hand)",
                            chain.base, chain.tip
                        )));
                    }
                    many => {
                        return Err(bad(format!(
                            "finger joints hang from several links ({}): name the hand",
                            many.join(", ")
                        )));
                    }
                }
            }
        };
        let fingers_j: Vec<&&urdf_rs::Joint> = prismatic
            .iter()
            .filter(|j| j.parent.link == hand_name)
            .collect();
        if fingers_j.len() != 2 {
            return Err(bad(format!(
                "'{hand_name}' has {} prismatic finger joints ({}); a parallel-jaw gripper has 2",
                fingers_j.len(),
                fingers_j
                    .iter()
                    .map(|j| j.name.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            )));
        }
        // poses of every link in the base frame (any q: hand, fingers and TCP are rigid)
        let q = chain.mid_configuration();
        let mut data = chain.data();
        chain.forward(&q, &mut data);
        let hi = chain.link_index(&hand_name).unwrap_or(0);
        let base_from_hand = data.links[hi];
        let hand_from = |name: &str| -> Pose {
            let i = chain.link_index(name).unwrap_or(0);
            base_from_hand.inverse() * data.links[i]
        };
        let hand_from_tcp = hand_from(&chain.tip);
        let mut fingers = Vec::new();
        for j in &fingers_j {
            let li = chain.link_index(&j.child.link).unwrap_or(0);
            let link = &chain.links[li];
            let a = Vector3::from(j.axis.xyz.0);
            if !(a.norm() > 1e-12 && a.iter().all(|x| x.is_finite())) {
                return Err(Error::ZeroAxis {
                    origin: origin.clone(),
                    joint: j.name.clone(),
                    axis: j.axis.xyz.0,
                });
            }
            let (lo, up) = (j.limit.lower, j.limit.upper);
            if !(lo.is_finite() && up.is_finite() && up > lo) {
                return Err(Error::BadLimits {
                    origin: origin.clone(),
                    joint: j.name.clone(),
                    lower: lo,
                    upper: up,
                });
            }
            let closed = 0.0f64.clamp(lo, up);
            let travel = up - closed;
            if travel <= 0.0 {
                return Err(bad(format!(
                    "finger joint '{}' cannot open (limits [{lo}, {up}] m)",
                    j.name
                )));
            }
            let hand_from_closed = hand_from(&link.name);
            let opens_along = (hand_from_closed.rotation * a).normalize();
            let hulls: Vec<ConvexHull> = link.hulls.iter().map(|h| h.hull.clone()).collect();
            if hulls.is_empty() {
                return Err(bad(format!(
                    "finger '{}' has no collision geometry: its pad cannot be found",
                    link.name
                )));
            }
            // the pad: the vertices nearest the other finger (smallest along opens_along)
            let verts: Vec<Vector3<f64>> = hulls
                .iter()
                .flat_map(|h| h.vertices.iter())
                .map(|v| (hand_from_closed * Point3::from(*v)).coords)
                .collect();
            let inner = verts
                .iter()
                .map(|v| v.dot(&opens_along))
                .fold(f64::INFINITY, f64::min);
            let pad: Vec<&Vector3<f64>> = verts
                .iter()
                .filter(|v| v.dot(&opens_along) <= inner + PAD_TOLERANCE)
                .collect();
            let pad_centre = pad.iter().copied().sum::<Vector3<f64>>() / pad.len() as f64;
            let inner_of = |h: &ConvexHull| {
                h.vertices
                    .iter()
                    .map(|v| {
                        (hand_from_closed * Point3::from(*v))
                            .coords
                            .dot(&opens_along)
                    })
                    .fold(f64::INFINITY, f64::min)
            };
            let pad_hull = (0..hulls.len())
                .min_by(|&a, &b| inner_of(&hulls[a]).total_cmp(&inner_of(&hulls[b])))
                .unwrap_or(0);
            fingers.push(Finger {
                link: link.name.clone(),
                joint: j.name.clone(),
                opens_along,
                travel,
                hand_from_closed,
                hulls,
                pad_centre,
                pad_hull,
            });
        }
        let [f0, f1]: [Finger; 2] = fingers.try_into().map_err(|_| bad("two fingers".into()))?;
        if f0.opens_along.dot(&f1.opens_along) > -0.99 {
            return Err(bad(format!(
                "fingers '{}' and '{}' do not open in opposite directions ({:?} and {:?})",
                f0.link,
                f1.link,
                f0.opens_along.as_slice(),
                f1.opens_along.as_slice()
            )));
        }
        let closing_axis = f0.opens_along;
        let pad_midpoint = (f0.pad_centre + f1.pad_centre) / 2.0;
        // the palm: the hand link's hulls and those of links fixed to it (not fingers)
        let mut palm: Vec<ConvexHull> = Vec::new();
        for (i, l) in chain.links.iter().enumerate() {
            if l.name == f0.link || l.name == f1.link || l.hulls.is_empty() {
                continue;
            }
            // the hand itself and links fixed below it (not under a finger)
            let fixed_below = l.moving == chain.links[hi].moving
                && is_below(robot, &hand_name, &l.name)
                && !is_below(robot, &f0.link, &l.name)
                && !is_below(robot, &f1.link, &l.name);
            if i != hi && !fixed_below {
                continue;
            }
            let hand_from_l = base_from_hand.inverse() * data.links[i];
            for h in &l.hulls {
                let pts: Vec<[f64; 3]> = h
                    .hull
                    .vertices
                    .iter()
                    .map(|v| (hand_from_l * Point3::from(*v)).coords.into())
                    .collect();
                palm.push(ConvexHull::from_points(&pts).map_err(&bad)?);
            }
        }
        let palm_centre = palm
            .iter()
            .map(|h| h.centroid())
            .fold(Vector3::zeros(), |a, c| a + c)
            / palm.len().max(1) as f64;
        // the TCP's z axis, as ROS grippers define it, when it is across the closing
        // axis and points from the palm to the fingertips; else palm to pads
        let z = hand_from_tcp.rotation * Vector3::z();
        let towards_tips = pad_midpoint - palm_centre;
        let mut approach = z - closing_axis * z.dot(&closing_axis);
        if z.dot(&closing_axis).abs() > 0.1
            || (!palm.is_empty() && approach.dot(&towards_tips) <= 0.0)
        {
            approach = towards_tips - closing_axis * towards_tips.dot(&closing_axis);
        }
        if approach.norm() < 1e-9 {
            return Err(bad(
                "no approach axis: the TCP's z is the closing axis".into()
            ));
        }
        let approach_axis = approach.normalize();
        // pad size: extent of finger 0's pad along the approach axis and across
        let across = closing_axis.cross(&approach_axis);
        let pad: Vec<Vector3<f64>> = f0
            .hulls
            .iter()
            .flat_map(|h| h.vertices.iter())
            .map(|v| (f0.hand_from_closed * Point3::from(*v)).coords)
            .filter(|v| v.dot(&closing_axis) <= f0.pad_centre.dot(&closing_axis) + PAD_TOLERANCE)
            .collect();
        let extent = |ax: &Vector3<f64>| {
            let (lo, hi) = pad
                .iter()
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                    (lo.min(v.dot(ax)), hi.max(v.dot(ax)))
                });
            (hi - lo).max(0.0)
        };
        let pad_size = [extent(&approach_axis), extent(&across)];
        let max_width = (f0.pad_centre - f1.pad_centre).dot(&closing_axis) + f0.travel + f1.travel;
        // entry of the ray pad_midpoint - s approach_axis into each palm hull
        let palm_depth = palm
            .iter()
            .filter_map(|h| {
                let (mut lo, mut hi) = (0.0f64, f64::INFINITY);
                for p in &h.planes {
                    let n = Vector3::new(p[0], p[1], p[2]);
                    // n . (m - s a) <= o  <=>  -s (n . a) <= o - n . m
                    let (a, b) = (-n.dot(&approach_axis), p[3] - n.dot(&pad_midpoint));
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
            .reduce(f64::min);
        Ok(Gripper {
            origin: origin.clone(),
            hand: hand_name,
            tcp: chain.tip.clone(),
            hand_from_tcp,
            fingers: [f0, f1],
            closing_axis,
            approach_axis,
            pad_midpoint,
            pad_size,
            palm,
            max_width,
            palm_depth,
        })
    }

    /// `hand_from_finger` of both fingers when the pads are `width` apart (m),
    /// symmetric about the pad midpoint.
    pub fn fingers_at(&self, width: f64) -> [Pose; 2] {
        let closed =
            (self.fingers[0].pad_centre - self.fingers[1].pad_centre).dot(&self.closing_axis);
        let each = ((width - closed) / 2.0).max(0.0);
        [
            self.fingers[0].hand_from_finger(each.min(self.fingers[0].travel)),
            self.fingers[1].hand_from_finger(each.min(self.fingers[1].travel)),
        ]
    }

    /// Every hull of the hand with the pads `width` apart, each with `hand_from_hull`
    /// and the link it belongs to.
    pub fn hand_hulls(&self, width: f64) -> Vec<(&str, &ConvexHull, Pose)> {
        let mut out: Vec<(&str, &ConvexHull, Pose)> = self
            .palm
            .iter()
            .map(|h| (self.hand.as_str(), h, Pose::identity()))
            .collect();
        for (f, p) in self.fingers.iter().zip(self.fingers_at(width)) {
            out.extend(f.hulls.iter().map(|h| (f.link.as_str(), h, p)));
        }
        out
    }
}

/// The URDF at `urdf`, parsed; errors name the file.
fn read_urdf(urdf: &Path) -> Result<urdf_rs::Robot> {
    let text = std::fs::read_to_string(urdf).map_err(|cause| Error::Io {
        path: urdf.to_path_buf(),
        cause,
    })?;
    urdf_rs::read_from_string(&text).map_err(|e| Error::MalformedUrdf {
        origin: urdf.display().to_string(),
        message: e.to_string(),
    })
}

/// Whether `link` hangs below `ancestor` in the URDF tree.
fn is_below(robot: &urdf_rs::Robot, ancestor: &str, link: &str) -> bool {
    let mut cur = link.to_string();
    for _ in 0..robot.joints.len() + 1 {
        match robot.joints.iter().find(|j| j.child.link == cur) {
            Some(j) if j.parent.link == ancestor => return true,
            Some(j) => cur = j.parent.link.clone(),
            None => return false,
        }
    }
    false
}

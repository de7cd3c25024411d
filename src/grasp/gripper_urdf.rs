//! The gripper of a URDF: the hand link, the tree of joints below it with the driving
//! finger joint and the joints that follow it (mimic joints, or a second finger joint
//! coupled by its range), the two fingers told apart by how they move, their pads and
//! the palm.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::{Point3, Unit, Vector3};

use super::gripper::Finger;
use super::gripper::{
    FingerMotion, FingerPart, Gripper, HandJoint, Motion, extent, find_pad, joint_poses,
};
use crate::error::{Error, Result};
use crate::geometry::ConvexHull;
use crate::robot::{Chain, pose_xyz_rpy};

fn movable(j: &urdf_rs::Joint) -> bool {
    matches!(
        j.joint_type,
        urdf_rs::JointType::Revolute
            | urdf_rs::JointType::Continuous
            | urdf_rs::JointType::Prismatic
    )
}

impl Gripper {
    /// The gripper of `chain` (which must reach the TCP `chain.tip`), with the finger
    /// joints read from the URDF at `urdf`. `hand`: the link carrying the finger
    /// joints; `None` finds it (the one link that moving joints off the chain hang
    /// from).
    pub fn from_urdf(urdf: &Path, chain: &Chain, hand: Option<&str>) -> Result<Gripper> {
        Self::from_robot(&crate::robot::read_urdf(urdf)?.0, chain, hand)
    }

    /// The robot at `urdf` from its root link to `tcp`, and its gripper (`hand` as in
    /// [`Gripper::from_urdf`]). The URDF is read once.
    pub fn load(urdf: &Path, tcp: &str, hand: Option<&str>) -> Result<(Chain, Gripper)> {
        let (robot, expanded_with) = crate::robot::read_urdf(urdf)?;
        let root = robot
            .links
            .iter()
            .find(|l| !robot.joints.iter().any(|j| j.child.link == l.name))
            .map(|l| l.name.clone())
            .ok_or_else(|| Error::NotATree {
                origin: urdf.display().to_string(),
                message: "no root link (every link is some joint's child)".into(),
            })?;
        let chain = Chain::from_read_urdf(
            &robot,
            urdf,
            expanded_with,
            &root,
            tcp,
            &crate::robot::UrdfOptions::default(),
        )?;
        let gripper = Self::from_robot(&robot, &chain, hand)?;
        Ok((chain, gripper))
    }

    /// As [`Gripper::from_urdf`], from a parsed URDF.
    pub fn from_robot(
        robot: &urdf_rs::Robot,
        chain: &Chain,
        hand: Option<&str>,
    ) -> Result<Gripper> {
        let t = Hand {
            origin: chain.origin.clone(),
            chain,
        };
        let hand_name = t.find_hand(robot, hand)?;
        let (mut joints, source, fixed_links) = t.hand_tree(robot, &hand_name)?;
        let (driver, (dlo, dhi), coupled) = t.couple_to_driver(&hand_name, &mut joints, &source)?;
        let at_lo = joint_poses(&joints, dlo);
        let at_hi = joint_poses(&joints, dhi);
        // which way each part moves, from the first twentieth of the range
        let at_near = joint_poses(&joints, dlo + (dhi - dlo) / 20.0);
        let (parts, palm) = t.finger_parts(
            &source,
            &fixed_links,
            &hand_name,
            [&at_lo, &at_near, &at_hi],
        )?;
        let sides = t.split_sides(&joints, &source, driver, parts, &hand_name)?;
        // which end of the drive opens: where the sides are further apart
        let gap = |poses: &[crate::robot::Pose]| {
            side_centre(&sides[0], poses) - side_centre(&sides[1], poses)
        };
        let (drive_open, drive_closed, open_poses) = if gap(&at_hi).norm() >= gap(&at_lo).norm() {
            (dhi, dlo, &at_hi)
        } else {
            (dlo, dhi, &at_lo)
        };
        let axes = t.axes(&hand_name, &sides, &palm, open_poses)?;
        let (fingers, face0) = t.fingers(&joints, sides, open_poses, &axes)?;
        let Axes {
            hand_from_tcp,
            closing_axis,
            approach_axis,
        } = axes;
        let origin = &t.origin;
        let bad = |m: String| t.bad(m);
        let [f0, f1]: [Finger; 2] = fingers.try_into().map_err(|_| bad("two fingers".into()))?;
        let across = closing_axis.cross(&approach_axis);
        let pad_size = [extent(&face0, &approach_axis), extent(&face0, &across)];
        let motion = if joints
            .iter()
            .all(|j| matches!(j.motion, Motion::Fixed | Motion::Prismatic(_)) || j.a == 0.0)
        {
            FingerMotion::Straight
        } else {
            FingerMotion::Arc
        };
        Gripper {
            origin: origin.clone(),
            hand: hand_name,
            tcp: chain.tip.clone(),
            hand_from_tcp,
            driver: source[driver].name.clone(),
            fingers: [f0, f1],
            motion,
            coupled,
            closing_axis,
            approach_axis,
            pad_size,
            palm,
            min_width: 0.0,
            max_width: 0.0,
            palm_depth: None,
            drive_open,
            drive_closed,
            joints,
            table: Vec::new(),
            closing: Vec::new(),
            open_midpoint: Vector3::zeros(),
            reach: 0.0,
        }
        .finish()
        .map_err(bad)
    }
}

/// What the reading of one URDF's gripper needs throughout: where it came from (for
/// errors) and the robot's chain to the TCP.
struct Hand<'a> {
    origin: String,
    chain: &'a Chain,
}

/// The hand's frames and axes: the TCP in the hand's frame; the closing axis (finger 0
/// towards finger 1 when open) and the approach axis (palm to fingertips), hand frame.
struct Axes {
    hand_from_tcp: crate::robot::Pose,
    closing_axis: Vector3<f64>,
    approach_axis: Vector3<f64>,
}

/// The hand's joints (parents first), the URDF joint of each, and the links fixed to
/// the hand.
type HandTree<'r> = (Vec<HandJoint>, Vec<&'r urdf_rs::Joint>, Vec<String>);

/// A moving part of the hand and which way it moves as the drive opens (hand frame).
type MovingPart = (FingerPart, Vector3<f64>);

/// The mean centre of one side's hulls (hand frame) with the hand's joints at `poses`.
fn side_centre(side: &[FingerPart], poses: &[crate::robot::Pose]) -> Vector3<f64> {
    let mut sum = Vector3::zeros();
    let mut n = 0.0;
    for p in side {
        for h in &p.hulls {
            sum += (poses[p.joint] * Point3::from(h.centroid())).coords;
            n += 1.0;
        }
    }
    sum / n
}

impl Hand<'_> {
    /// An error about this gripper.
    fn bad(&self, m: String) -> Error {
        Error::Invalid(format!("{}: gripper: {m}", self.origin))
    }

    /// Whether `l` is a link on the chain's path from base to TCP.
    fn on_path(&self, l: &str) -> bool {
        self.chain
            .link_index(l)
            .is_some_and(|i| self.chain.links[i].on_chain)
    }

    /// The hand link: `hand` when given (it must exist), else the one link that the
    /// moving joints off the chain hang from.
    fn find_hand(&self, robot: &urdf_rs::Robot, hand: Option<&str>) -> Result<String> {
        let (chain, origin) = (self.chain, &self.origin);
        let bad = |m: String| self.bad(m);
        let on_path = |l: &str| self.on_path(l);
        let attached = |l: &str| chain.link_index(l).is_some();
        let parent_joint: HashMap<&str, &urdf_rs::Joint> = robot
            .joints
            .iter()
            .map(|j| (j.child.link.as_str(), j))
            .collect();
        // a link below a moving joint off the chain
        let moves = |link: &str| {
            let mut cur = link;
            for _ in 0..=robot.joints.len() {
                match parent_joint.get(cur) {
                    Some(j) if movable(j) && !on_path(&j.child.link) => return true,
                    Some(j) => cur = j.parent.link.as_str(),
                    None => return false,
                }
            }
            false
        };
        let finger_joints: Vec<&urdf_rs::Joint> = robot
            .joints
            .iter()
            .filter(|j| movable(j) && attached(&j.child.link) && !on_path(&j.child.link))
            .collect();
        match hand {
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
                Ok(h.to_string())
            }
            None => {
                let mut parents: Vec<&str> = finger_joints
                    .iter()
                    .map(|j| j.parent.link.as_str())
                    .filter(|p| !moves(p))
                    .collect();
                parents.sort();
                parents.dedup();
                match parents.as_slice() {
                    [one] => Ok(one.to_string()),
                    [] => Err(bad(format!(
                        "no moving finger joints (prismatic or revolute) on the robot between '{}' and '{}' (name the hand with --hand)",
                        chain.base, chain.tip
                    ))),
                    many => Err(bad(format!(
                        "finger joints hang from several links ({}): name the hand",
                        many.join(", ")
                    ))),
                }
            }
        }
    }

    /// The hand's tree of joints below `hand_name`, parents first: the hand joints, the
    /// URDF joint of each, and the links fixed to the hand (the palm's).
    fn hand_tree<'r>(&self, robot: &'r urdf_rs::Robot, hand_name: &str) -> Result<HandTree<'r>> {
        let (chain, origin) = (self.chain, &self.origin);
        let bad = |m: String| self.bad(m);
        let on_path = |l: &str| self.on_path(l);
        let hand_name = hand_name.to_string();
        // the hand's tree, parents first
        let mut joints: Vec<HandJoint> = Vec::new();
        let mut via: HashMap<String, usize> = HashMap::new();
        let mut fixed_links: Vec<String> = vec![hand_name.clone()];
        let mut queue: Vec<(String, Option<usize>)> = vec![(hand_name.clone(), None)];
        let mut source: Vec<&urdf_rs::Joint> = Vec::new();
        while let Some((link, parent)) = queue.pop() {
            for j in robot.joints.iter().filter(|j| j.parent.link == link) {
                if on_path(&j.child.link) && !matches!(j.joint_type, urdf_rs::JointType::Fixed) {
                    return Err(bad(format!(
                        "joint '{}' below the hand '{hand_name}' moves the chain between '{}' and '{}': the hand must be the last moving link before the TCP",
                        j.name, chain.base, chain.tip
                    )));
                }
                let axis = Vector3::from(j.axis.xyz.0);
                let motion = match j.joint_type {
                    urdf_rs::JointType::Revolute | urdf_rs::JointType::Continuous => {
                        Motion::Revolute(unit_axis(origin, j, axis)?)
                    }
                    urdf_rs::JointType::Prismatic => Motion::Prismatic(unit_axis(origin, j, axis)?),
                    _ => Motion::Fixed,
                };
                joints.push(HandJoint {
                    name: j.name.clone(),
                    child: j.child.link.clone(),
                    parent,
                    origin: pose_xyz_rpy(j.origin.xyz.0, j.origin.rpy.0),
                    motion,
                    a: 0.0,
                    b: 0.0,
                });
                source.push(j);
                let idx = joints.len() - 1;
                via.insert(j.child.link.clone(), idx);
                if motion == Motion::Fixed && parent.is_none_or(|p| !joint_moves(&joints, p)) {
                    fixed_links.push(j.child.link.clone());
                }
                queue.push((j.child.link.clone(), Some(idx)));
            }
        }
        Ok((joints, source, fixed_links))
    }

    /// The driving finger joint and its range, and every hand joint's value as
    /// `a * drive + b` (mimic joints by their multiplier and offset, a second free
    /// finger joint across its own range), and whether the fingers are coupled (no
    /// second free finger joint).
    fn couple_to_driver(
        &self,
        hand_name: &str,
        joints: &mut [HandJoint],
        source: &[&urdf_rs::Joint],
    ) -> Result<(usize, (f64, f64), bool)> {
        let origin = &self.origin;
        let bad = |m: String| self.bad(m);
        // sort parents before children (the queue is depth-first; indices already are)
        let index: HashMap<&str, usize> = source
            .iter()
            .enumerate()
            .map(|(i, j)| (j.name.as_str(), i))
            .collect();
        let free: Vec<usize> = (0..joints.len())
            .filter(|&i| joints[i].motion != Motion::Fixed)
            .filter(|&i| {
                source[i]
                    .mimic
                    .as_ref()
                    .is_none_or(|m| !index.contains_key(m.joint.as_str()))
            })
            .collect();
        let mimicked = |i: usize| {
            source
                .iter()
                .filter(|j| j.mimic.as_ref().is_some_and(|m| m.joint == source[i].name))
                .count()
        };
        let Some(&driver) = free.iter().max_by_key(|&&i| (mimicked(i), usize::MAX - i)) else {
            return Err(bad(format!(
                "'{hand_name}' has no moving finger joint below it"
            )));
        };
        let limits = |i: usize| (source[i].limit.lower, source[i].limit.upper);
        let (dlo, dhi) = limits(driver);
        if !(dlo.is_finite() && dhi.is_finite() && dhi > dlo) {
            return Err(Error::BadLimits {
                origin: origin.clone(),
                joint: source[driver].name.clone(),
                lower: dlo,
                upper: dhi,
            });
        }
        // every joint's value as a * drive + b
        let mut affine: Vec<Option<(f64, f64)>> = vec![None; joints.len()];
        for i in 0..joints.len() {
            if joints[i].motion == Motion::Fixed {
                affine[i] = Some((0.0, 0.0));
            }
        }
        affine[driver] = Some((1.0, 0.0));
        for &i in &free {
            if i == driver {
                continue;
            }
            let (lo, hi) = limits(i);
            if !(lo.is_finite() && hi.is_finite() && hi >= lo) {
                return Err(Error::BadLimits {
                    origin: origin.clone(),
                    joint: source[i].name.clone(),
                    lower: lo,
                    upper: hi,
                });
            }
            // a second finger joint follows the driver across its own range
            let a = (hi - lo) / (dhi - dlo);
            affine[i] = Some((a, lo - a * dlo));
        }
        for _ in 0..joints.len() {
            for i in 0..joints.len() {
                if affine[i].is_some() {
                    continue;
                }
                if let Some(m) = &source[i].mimic
                    && let Some(&k) = index.get(m.joint.as_str())
                    && let Some((a, b)) = affine[k]
                {
                    let mult = m.multiplier.unwrap_or(1.0);
                    let off = m.offset.unwrap_or(0.0);
                    affine[i] = Some((mult * a, mult * b + off));
                }
            }
        }
        for (i, j) in joints.iter_mut().enumerate() {
            let Some((a, b)) = affine[i] else {
                return Err(bad(format!(
                    "joint '{}': its <mimic> chain goes round in a circle",
                    source[i].name
                )));
            };
            j.a = a;
            j.b = b;
        }
        Ok((driver, (dlo, dhi), free.len() == 1))
    }

    /// The moving parts of the hand with collision geometry, each with the way it moves
    /// at the start of the drive, and the palm (the hand's fixed hulls, hand frame).
    /// The hand joints' poses: at the closed end of the drive, near it, at the open end.
    fn finger_parts(
        &self,
        source: &[&urdf_rs::Joint],
        fixed_links: &[String],
        hand_name: &str,
        [at_lo, at_near, at_hi]: [&[crate::robot::Pose]; 3],
    ) -> Result<(Vec<MovingPart>, Vec<ConvexHull>)> {
        let chain = self.chain;
        let bad = |m: String| self.bad(m);
        // parts: moving links with geometry; the rest of the hand is the palm
        let hulls_of = |link: &str| -> Vec<ConvexHull> {
            chain
                .link_index(link)
                .map(|i| {
                    chain.links[i]
                        .hulls
                        .iter()
                        .map(|h| h.hull.clone())
                        .collect()
                })
                .unwrap_or_default()
        };
        let mut parts: Vec<MovingPart> = Vec::new();
        let mut palm: Vec<ConvexHull> = hulls_of(hand_name);
        for (i, j) in source.iter().enumerate() {
            let hulls = hulls_of(&j.child.link);
            if hulls.is_empty() {
                continue;
            }
            let centroid = |poses: &[crate::robot::Pose]| {
                hulls
                    .iter()
                    .map(|h| (poses[i] * Point3::from(h.centroid())).coords)
                    .sum::<Vector3<f64>>()
                    / hulls.len() as f64
            };
            let disp = centroid(at_near) - centroid(at_lo);
            if fixed_links.contains(&j.child.link)
                || (centroid(at_hi) - centroid(at_lo)).norm() < 1e-6
            {
                for h in &hulls {
                    let pts: Vec<[f64; 3]> = h
                        .vertices
                        .iter()
                        .map(|v| (at_lo[i] * Point3::from(*v)).coords.into())
                        .collect();
                    palm.push(ConvexHull::from_points(&pts).map_err(&bad)?);
                }
                continue;
            }
            parts.push((
                FingerPart {
                    link: j.child.link.clone(),
                    hulls,
                    joint: i,
                },
                disp,
            ));
        }
        Ok((parts, palm))
    }

    /// The parts on finger 0's side (the driver's: with the part it carries that moves
    /// furthest) and on finger 1's (moving the other way).
    fn split_sides(
        &self,
        joints: &[HandJoint],
        source: &[&urdf_rs::Joint],
        driver: usize,
        parts: Vec<MovingPart>,
        hand_name: &str,
    ) -> Result<[Vec<FingerPart>; 2]> {
        let bad = |m: String| self.bad(m);
        // finger 0 is the driver's side: the part it carries that moves furthest
        let below_driver = |mut i: usize| loop {
            if i == driver {
                return true;
            }
            match joints[i].parent {
                Some(p) => i = p,
                None => return false,
            }
        };
        let lead = parts
            .iter()
            .filter(|(p, _)| below_driver(p.joint))
            .chain(parts.iter())
            .map(|(_, d)| *d)
            .reduce(|a, b| if b.norm() > a.norm() * 1.5 { b } else { a });
        let Some(lead) = lead else {
            return Err(bad(format!(
                "no finger below '{hand_name}' has collision geometry: its pads cannot be found"
            )));
        };
        let mut sides: [Vec<FingerPart>; 2] = [Vec::new(), Vec::new()];
        for (p, d) in parts {
            sides[usize::from(d.dot(&lead) < 0.0)].push(p);
        }
        if sides[1].is_empty() {
            return Err(bad(format!(
                "every moving link below '{hand_name}' moves the same way as '{}' turns: a two-finger gripper has fingers moving towards each other",
                source[driver].name
            )));
        }
        Ok(sides)
    }

    /// The TCP in the hand's frame and the closing and approach axes, with the hand
    /// open at `open_poses`.
    fn axes(
        &self,
        hand_name: &str,
        sides: &[Vec<FingerPart>; 2],
        palm: &[ConvexHull],
        open_poses: &[crate::robot::Pose],
    ) -> Result<Axes> {
        let chain = self.chain;
        let bad = |m: String| self.bad(m);
        let gap = |poses: &[crate::robot::Pose]| {
            side_centre(&sides[0], poses) - side_centre(&sides[1], poses)
        };
        let rough = gap(open_poses).normalize();
        // the TCP's z axis, as ROS grippers define it, when it is across the closing
        // axis and points from the palm to the fingertips; else palm to fingers
        let q = chain.mid_configuration();
        let mut data = chain.data();
        chain.forward(&q, &mut data);
        let hi = chain.link_index(hand_name).unwrap_or(0);
        let base_from_hand = data.links[hi];
        let hand_from_tcp = base_from_hand.inverse() * data.links[chain.tip_index()];
        let fingers_centre =
            (side_centre(&sides[0], open_poses) + side_centre(&sides[1], open_poses)) / 2.0;
        let palm_centre = palm
            .iter()
            .map(|h| h.centroid())
            .fold(Vector3::zeros(), |a, c| a + c)
            / palm.len().max(1) as f64;
        let z = hand_from_tcp.rotation * Vector3::z();
        let towards_tips = fingers_centre - palm_centre;
        let mut approach = z - rough * z.dot(&rough);
        if z.dot(&rough).abs() > 0.1 || (!palm.is_empty() && approach.dot(&towards_tips) <= 0.0) {
            approach = towards_tips - rough * towards_tips.dot(&rough);
        }
        if approach.norm() < 1e-9 {
            return Err(bad(
                "no approach axis: the TCP's z is the closing axis".into()
            ));
        }
        let approach_axis = approach.normalize();
        let closing_axis = (rough - approach_axis * rough.dot(&approach_axis)).normalize();
        Ok(Axes {
            hand_from_tcp,
            closing_axis,
            approach_axis,
        })
    }

    /// The two fingers (each side's pad on its fingertip, the first moving joint from
    /// the hand to it), and finger 0's pad face (hand frame).
    fn fingers(
        &self,
        joints: &[HandJoint],
        sides: [Vec<FingerPart>; 2],
        open_poses: &[crate::robot::Pose],
        axes: &Axes,
    ) -> Result<(Vec<Finger>, Vec<Vector3<f64>>)> {
        let bad = |m: String| self.bad(m);
        let (closing_axis, approach_axis) = (axes.closing_axis, axes.approach_axis);
        let mut fingers = Vec::new();
        let mut face0 = Vec::new();
        for (k, parts) in sides.into_iter().enumerate() {
            let inward = if k == 0 { -closing_axis } else { closing_axis };
            // the pad is on the fingertip: the part reaching furthest along the approach
            let tip = |p: &FingerPart| {
                p.hulls
                    .iter()
                    .map(|h| (open_poses[p.joint] * Point3::from(h.centroid())).coords)
                    .map(|c| c.dot(&approach_axis))
                    .fold(f64::NEG_INFINITY, f64::max)
            };
            let Some(pi) =
                (0..parts.len()).max_by(|&a, &b| tip(&parts[a]).total_cmp(&tip(&parts[b])))
            else {
                return Err(bad("a finger has no collision geometry".into()));
            };
            let one = std::slice::from_ref(&parts[pi]);
            let Some((_, hi, centre, face)) =
                find_pad(one, &[open_poses[parts[pi].joint]], &inward)
            else {
                return Err(bad("a finger has no collision geometry".into()));
            };
            if k == 0 {
                face0 = face;
            }
            // the first moving joint from the hand to the pad
            let mut cur = Some(parts[pi].joint);
            let mut first = parts[pi].joint;
            while let Some(i) = cur {
                if joints[i].motion != Motion::Fixed {
                    first = i;
                }
                cur = joints[i].parent;
            }
            let pad_normal = open_poses[parts[pi].joint].rotation.inverse() * inward;
            fingers.push(Finger {
                link: parts[pi].link.clone(),
                joint: joints[first].name.clone(),
                parts,
                pad_part: pi,
                pad_hull: hi,
                pad_in_link: centre,
                pad_normal_in_link: pad_normal,
            });
        }
        Ok((fingers, face0))
    }
}

/// Whether joint `i` or one above it in the hand's tree moves.
fn joint_moves(joints: &[HandJoint], i: usize) -> bool {
    let mut cur = Some(i);
    while let Some(k) = cur {
        if joints[k].motion != Motion::Fixed {
            return true;
        }
        cur = joints[k].parent;
    }
    false
}

fn unit_axis(origin: &str, j: &urdf_rs::Joint, axis: Vector3<f64>) -> Result<Unit<Vector3<f64>>> {
    if !(axis.norm() > 1e-12 && axis.iter().all(|x| x.is_finite())) {
        return Err(Error::ZeroAxis {
            origin: origin.to_string(),
            joint: j.name.clone(),
            axis: j.axis.xyz.0,
        });
    }
    Ok(Unit::new_normalize(axis))
}

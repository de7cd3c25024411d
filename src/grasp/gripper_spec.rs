//! A gripper given as a `[gripper]` table: the robot's own hand (its URDF's finger
//! joints, or those of a separate gripper URDF), or a hand described by its
//! dimensions for grippers with no URDF.

use std::path::{Path, PathBuf};

use nalgebra::{Unit, Vector3};
use serde::Deserialize;

use super::gripper::{
    Finger, FingerMotion, FingerPart, Gripper, HandJoint, Motion, extent, find_pad,
};
use crate::error::{Error, Result};
use crate::geometry::ConvexHull;
use crate::robot::{Chain, Pose, pose_xyz_rpy};

/// The `[gripper]` table (scenes) or a `--gripper` file. Either a URDF's hand (`urdf`,
/// `hand`, `tcp`) or a described hand (`opening` and `finger`, with `pad`, `palm`,
/// `tcp_offset`).
#[derive(Debug, Clone, Default, Deserialize, serde::Serialize, PartialEq)]
#[serde(deny_unknown_fields)]
pub struct GripperSpec {
    /// A gripper URDF (relative to the file naming it); default: the robot's.
    pub urdf: Option<PathBuf>,
    /// The hand link carrying the finger joints (default: found from the URDF); for a
    /// described hand in a scene, the robot link the hand frame sits on (default: the
    /// chain's tip).
    pub hand: Option<String>,
    /// The TCP link of a gripper URDF (its grasps are given for it).
    pub tcp: Option<String>,
    /// Described hand: the pads' distance fully closed and fully open, `[min, max]` (m).
    pub opening: Option<[f64; 2]>,
    /// Described hand: each finger's box, `[thickness, width, length]` (m): along the
    /// closing axis, across, and along the approach from the palm's face.
    pub finger: Option<[f64; 3]>,
    /// Described hand: the pad, `[length, width]` (m), at the fingertip on the finger's
    /// inner face. Default: the whole face.
    pub pad: Option<[f64; 2]>,
    /// Described hand: palm boxes, each `[cx, cy, cz, sx, sy, sz]` (centre and size, m,
    /// hand frame). Default: one box 20 mm deep behind the palm's face, as wide as the
    /// open fingers.
    pub palm: Option<Vec<[f64; 6]>>,
    /// Described hand on its own (`postgrasp grasps`): `hand_from_tcp` as `[x, y, z]` or
    /// `[x, y, z, roll, pitch, yaw]` (m, rad). Default: the pads' centre, fully open.
    pub tcp_offset: Option<Vec<f64>>,
    /// Whether the fingers close together (one drive) or each on its own. Default: a
    /// described hand and a URDF hand whose finger joints follow one (mimic) are
    /// coupled; a URDF hand with two free finger joints is not.
    pub coupled: Option<bool>,
}

/// The hand frame of a described hand: x the closing axis (finger 0 on +x), z the
/// approach, the origin at the centre of the palm's face, fingers from z = 0 up.
impl GripperSpec {
    /// True for a hand described by its dimensions.
    pub fn is_described(&self) -> bool {
        self.opening.is_some()
            || self.finger.is_some()
            || self.pad.is_some()
            || self.palm.is_some()
            || self.tcp_offset.is_some()
    }

    /// Read a `--gripper` file: a `[gripper]` table, or its keys at the top level.
    /// `urdf` is taken relative to the file.
    pub fn from_file(path: &Path) -> Result<GripperSpec> {
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        let at = |m: String| Error::Invalid(format!("{}: {m}", path.display()));
        let value: toml::Table = toml::from_str(&text).map_err(|e| at(e.message().to_string()))?;
        let table = match value.get("gripper") {
            Some(toml::Value::Table(t)) if value.len() == 1 => t.clone(),
            Some(_) => return Err(at("[gripper] must be the file's only table".into())),
            None => value,
        };
        let mut spec: GripperSpec = toml::Value::Table(table)
            .try_into()
            .map_err(|e: toml::de::Error| at(format!("[gripper]: {}", e.message())))?;
        if let Some(u) = &spec.urdf {
            spec.urdf = Some(path.parent().unwrap_or(Path::new(".")).join(u));
        }
        Ok(spec)
    }

    /// A `[gripper]` table given as JSON (the same keys; `pg.grasps(gripper={...})`);
    /// a relative `urdf` is taken from `dir`. `origin` names it in errors.
    pub fn from_json(text: &str, dir: &Path, origin: &str) -> Result<GripperSpec> {
        let mut spec: GripperSpec = serde_json::from_str(text)
            .map_err(|e| Error::Invalid(format!("{origin}: [gripper]: {e}")))?;
        if let Some(u) = &spec.urdf {
            spec.urdf = Some(dir.join(u));
        }
        Ok(spec)
    }

    /// The gripper for grasp generation on its own (`postgrasp grasps --gripper`): a
    /// described hand, a gripper URDF, or else the hand of the robot `robot_urdf`
    /// named by the table's `hand`/`tcp` (default `default_tcp`).
    pub fn standalone(
        &self,
        robot_urdf: &Path,
        default_tcp: &str,
        origin: &str,
    ) -> Result<Gripper> {
        if self.is_described() || self.urdf.is_some() {
            self.gripper(None, origin)
        } else {
            let tcp = self.tcp.as_deref().unwrap_or(default_tcp);
            Ok(Gripper::load(robot_urdf, tcp, self.hand.as_deref())?.1)
        }
    }

    /// The described hand on its own (no robot): named `hand`, its TCP `tcp_offset`.
    pub fn described(&self, origin: &str) -> Result<Gripper> {
        let bad = |m: String| Error::Invalid(format!("{origin}: [gripper]: {m}"));
        let tcp = match &self.tcp_offset {
            None => None,
            Some(v) => {
                if !v.iter().all(|x| x.is_finite()) {
                    return Err(bad(format!("tcp_offset {v:?} must be finite")));
                }
                match v.as_slice() {
                    [x, y, z] => Some(pose_xyz_rpy([*x, *y, *z], [0.0; 3])),
                    [x, y, z, r, p, w] => Some(pose_xyz_rpy([*x, *y, *z], [*r, *p, *w])),
                    _ => {
                        return Err(bad(format!(
                            "tcp_offset: give [x, y, z] or [x, y, z, roll, pitch, yaw], got {} numbers",
                            v.len()
                        )));
                    }
                }
            }
        };
        self.build(
            origin,
            self.hand.clone().unwrap_or_else(|| "hand".into()),
            "tcp".into(),
            tcp,
        )
    }

    /// The described hand mounted on `chain`: its frame is the link `hand` (default:
    /// the tip), and the TCP is the chain's tip.
    pub fn described_on(&self, chain: &Chain) -> Result<Gripper> {
        let origin = &chain.origin;
        let bad = |m: String| Error::Invalid(format!("{origin}: [gripper]: {m}"));
        if self.tcp_offset.is_some() {
            return Err(bad(format!(
                "tcp_offset is for a hand on its own: on a robot the TCP is the chain's tip '{}' (name the link the hand sits on with hand = \"...\")",
                chain.tip
            )));
        }
        let link = self.hand.clone().unwrap_or_else(|| chain.tip.clone());
        let Some(li) = chain.link_index(&link) else {
            return Err(Error::NoSuchLink {
                origin: origin.clone(),
                link,
                context: "[gripper] hand, the link a described hand sits on".into(),
            });
        };
        let q = chain.mid_configuration();
        let mut data = chain.data();
        chain.forward(&q, &mut data);
        let hand_from_tcp = data.links[li].inverse() * data.links[chain.tip_index()];
        self.build(origin, link, chain.tip.clone(), Some(hand_from_tcp))
    }

    fn build(
        &self,
        origin: &str,
        hand: String,
        tcp: String,
        hand_from_tcp: Option<Pose>,
    ) -> Result<Gripper> {
        let bad = |m: String| Error::Invalid(format!("{origin}: [gripper]: {m}"));
        let Some([lo, hi]) = self.opening else {
            return Err(bad("a described hand needs opening = [min, max] (m)".into()));
        };
        let Some([t, w, l]) = self.finger else {
            return Err(bad(
                "a described hand needs finger = [thickness, width, length] (m)".into(),
            ));
        };
        if !(lo.is_finite() && hi.is_finite() && lo >= 0.0 && hi > lo && hi <= 1.0) {
            return Err(bad(format!(
                "opening [{lo}, {hi}]: give 0 <= min < max <= 1 (m)"
            )));
        }
        let size_ok = |v: f64| v.is_finite() && v > 0.0 && v <= 1.0;
        if ![t, w, l].into_iter().all(size_ok) {
            return Err(bad(format!(
                "finger [{t}, {w}, {l}]: each size must be in (0, 1] m"
            )));
        }
        let [pl, pw] = self.pad.unwrap_or([l, w]);
        if !(size_ok(pl) && size_ok(pw) && pl <= l + 1e-12 && pw <= w + 1e-12) {
            return Err(bad(format!(
                "pad [{pl}, {pw}]: each size must be positive and within the finger's face ({l} x {w} m)"
            )));
        }
        let boxed = |c: [f64; 3], s: [f64; 3]| -> Result<ConvexHull> {
            let mut pts = Vec::with_capacity(8);
            for i in 0..8 {
                let pick = |a: usize| {
                    c[a] + if i >> a & 1 == 1 {
                        s[a] / 2.0
                    } else {
                        -s[a] / 2.0
                    }
                };
                pts.push([pick(0), pick(1), pick(2)]);
            }
            ConvexHull::from_points(&pts).map_err(&bad)
        };
        let palm_boxes = self
            .palm
            .clone()
            .unwrap_or_else(|| vec![[0.0, 0.0, -0.01, hi + 2.0 * t, w, 0.02]]);
        let mut palm = Vec::new();
        for (k, b) in palm_boxes.iter().enumerate() {
            if !(b.iter().all(|x| x.is_finite()) && b[3..].iter().all(|&s| size_ok(s))) {
                return Err(bad(format!(
                    "palm box {}: {b:?}: give [cx, cy, cz, sx, sy, sz] with sizes in (0, 1] m",
                    k + 1
                )));
            }
            palm.push(boxed([b[0], b[1], b[2]], [b[3], b[4], b[5]])?);
        }
        let mut joints = Vec::new();
        let mut fingers = Vec::new();
        for (k, s) in [1.0f64, -1.0].into_iter().enumerate() {
            // the finger's frame on its inner face at the palm; value = (drive - min) / 2
            joints.push(HandJoint {
                name: format!("{} finger", ["left", "right"][k]),
                child: format!("{} finger", ["left", "right"][k]),
                parent: None,
                origin: pose_xyz_rpy([s * lo / 2.0, 0.0, 0.0], [0.0; 3]),
                motion: Motion::Prismatic(Unit::new_normalize(Vector3::new(s, 0.0, 0.0))),
                a: 0.5,
                b: -lo / 2.0,
            });
            let pad = boxed([s * t / 2.0, 0.0, l - pl / 2.0], [t, pw, pl])?;
            let body = boxed([s * t / 2.0, 0.0, l / 2.0], [t, w, l])?;
            fingers.push(FingerPart {
                link: format!("{} finger", ["left", "right"][k]),
                hulls: vec![pad, body],
                joint: k,
            });
        }
        let closing_axis = Vector3::x();
        let approach_axis = Vector3::z();
        let poses = [Pose::identity(); 1];
        let mut out = Vec::new();
        let mut face0 = Vec::new();
        for (k, part) in fingers.into_iter().enumerate() {
            let inward = if k == 0 { -closing_axis } else { closing_axis };
            let parts = vec![part];
            let (pi, hi_, centre, face) = find_pad(&parts, &poses, &inward)
                .ok_or_else(|| bad("a finger has no geometry".into()))?;
            if k == 0 {
                face0 = face;
            }
            out.push(Finger {
                link: parts[pi].link.clone(),
                joint: joints[k].name.clone(),
                parts,
                pad_part: pi,
                pad_hull: hi_,
                pad_in_link: centre,
                pad_normal_in_link: (Pose::identity()).rotation.inverse() * inward,
            });
        }
        let [f0, f1]: [Finger; 2] = out.try_into().map_err(|_| bad("two fingers".into()))?;
        let pad_size = [
            extent(&face0, &approach_axis),
            extent(&face0, &Vector3::y()),
        ];
        let hand_from_tcp =
            hand_from_tcp.unwrap_or_else(|| pose_xyz_rpy([0.0, 0.0, l - pl / 2.0], [0.0; 3]));
        Gripper {
            origin: origin.to_string(),
            hand,
            tcp,
            hand_from_tcp,
            driver: "opening".into(),
            fingers: [f0, f1],
            motion: FingerMotion::Straight,
            coupled: true,
            closing_axis,
            approach_axis,
            pad_size,
            palm,
            min_width: lo,
            max_width: hi,
            palm_depth: None,
            drive_open: hi,
            drive_closed: lo,
            joints,
            table: Vec::new(),
            closing: Vec::new(),
            open_midpoint: Vector3::zeros(),
            reach: 0.0,
        }
        .finish()
        .map_err(bad)
    }

    /// The gripper this table gives: a described hand, a separate gripper URDF, or the
    /// robot's own hand. `robot`: the scene's chain and its parsed URDF (`None` for
    /// `postgrasp grasps` without one).
    pub fn gripper(
        &self,
        robot: Option<(&Chain, &urdf_rs::Robot)>,
        origin: &str,
    ) -> Result<Gripper> {
        let mut g = self.gripper_as_given(robot, origin)?;
        g.coupled = self.coupled.unwrap_or(g.coupled);
        Ok(g)
    }

    fn gripper_as_given(
        &self,
        robot: Option<(&Chain, &urdf_rs::Robot)>,
        origin: &str,
    ) -> Result<Gripper> {
        if self.is_described() {
            if self.urdf.is_some() || self.tcp.is_some() {
                return Err(Error::Invalid(format!(
                    "{origin}: [gripper]: urdf and tcp are for a gripper URDF, opening/finger/pad/palm/tcp_offset for a described hand: give one kind"
                )));
            }
            return match robot {
                Some((c, _)) => self.described_on(c),
                None => self.described(origin),
            };
        }
        match (&self.urdf, robot) {
            (Some(u), None) => {
                let tcp = self.tcp.as_deref().ok_or_else(|| {
                    Error::Invalid(format!(
                        "{origin}: [gripper]: a gripper URDF needs tcp = \"<link>\" (the frame grasps are given for)"
                    ))
                })?;
                Ok(Gripper::load(u, tcp, self.hand.as_deref())?.1)
            }
            (None, Some((c, urdf))) => Gripper::from_robot(urdf, c, self.hand.as_deref()),
            (None, None) => Err(Error::Invalid(format!(
                "{origin}: [gripper]: give urdf and tcp, or describe the hand (opening, finger)"
            ))),
            (Some(_), Some((c, _))) => Err(Error::Invalid(format!(
                "{origin}: [gripper]: urdf: on a robot the gripper is the robot URDF's own hand (links below '{}'): add the gripper to the robot's URDF, or describe the hand",
                c.tip
            ))),
        }
    }
}

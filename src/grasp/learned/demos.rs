//! Demonstrations and models on disk: a demonstration file (TOML) read, a learned
//! model saved, loaded and validated.

use nalgebra::{Rotation3, Translation3};
use serde::Deserialize;

use super::{Demonstration, LearnedModel, LearnedParams, Stored, learn};
use crate::error::{Error, Result};
use crate::grasp::gripper::Gripper;
use crate::grasp::object::GraspObject;
use crate::robot::Pose;

/// A demonstration file (TOML):
///
/// ```toml
/// object = "can.obj"     # the object demonstrated on (relative to this file)
/// scale = 1.0            # optional
/// [[demonstrations]]
/// pose = { xyz = [0.0, 0.0, 0.0], quat = [0.0, 0.0, 0.0, 1.0] }   # object_from_tcp (or rpy)
/// width = 0.056          # the opening (m)
/// ```
#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DemoFile {
    object: String,
    #[serde(default = "one")]
    scale: f64,
    demonstrations: Vec<DemoSpec>,
}

pub(super) fn one() -> f64 {
    1.0
}

#[derive(Debug, Clone, Deserialize)]
#[serde(deny_unknown_fields)]
pub(super) struct DemoSpec {
    pose: crate::math::pose::PoseSpec,
    width: f64,
}

/// A demonstration file read: the object's path (resolved), its scale, the
/// demonstrations. Errors name the file and the entry.
pub fn read_demonstrations(
    path: &std::path::Path,
) -> Result<(std::path::PathBuf, f64, Vec<Demonstration>)> {
    let err = |m: String| Error::Invalid(format!("{}: {m}", path.display()));
    let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    let spec: DemoFile = toml::from_str(&text).map_err(|e| err(e.to_string()))?;
    if spec.demonstrations.is_empty() {
        return Err(err("no [[demonstrations]]".into()));
    }
    let mut out = Vec::new();
    for (i, d) in spec.demonstrations.iter().enumerate() {
        let at = |m: String| err(format!("demonstrations[{}]: {m}", i + 1));
        let p = &d.pose;
        if !p.xyz.iter().all(|v| v.is_finite()) {
            return Err(at(format!("pose.xyz {:?} is not finite", p.xyz)));
        }
        let rot = match (p.rpy, p.quat) {
            (Some(_), Some(_)) => return Err(at("pose: give rpy or quat, not both".into())),
            (Some(r), None) if r.iter().all(|v| v.is_finite()) => {
                Rotation3::from_euler_angles(r[0], r[1], r[2])
            }
            (None, Some(q)) => crate::robot::quat_rotation(q)
                .ok_or_else(|| at(format!("pose.quat {q:?} is zero or not finite")))?,
            (None, None) => Rotation3::identity(),
            (Some(r), None) => return Err(at(format!("pose.rpy {r:?} is not finite"))),
        };
        if !d.width.is_finite() {
            return Err(at(format!("width {} is not finite", d.width)));
        }
        out.push(Demonstration {
            object_from_tcp: Pose::from_parts(Translation3::new(p.xyz[0], p.xyz[1], p.xyz[2]), rot),
            width: d.width,
        });
    }
    let object = path
        .parent()
        .unwrap_or(std::path::Path::new("."))
        .join(&spec.object);
    Ok((object, spec.scale, out))
}

impl LearnedModel {
    /// Learn from a demonstration file ([`read_demonstrations`]): its object loaded, its
    /// demonstrations learned (eq. 2). Errors name the file.
    pub fn from_demo_file(
        path: &std::path::Path,
        gripper: &Gripper,
        p: &LearnedParams,
    ) -> Result<LearnedModel> {
        let (object, scale, demos) = read_demonstrations(path)?;
        let on = GraspObject::load(&object, scale)?;
        learn(&on, gripper, &demos, p)
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))
    }

    /// A model saved as JSON (`postgrasp grasps --save-model`). Errors name the file.
    pub fn load(path: &std::path::Path) -> Result<LearnedModel> {
        let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
            path: path.to_path_buf(),
            cause,
        })?;
        let m: LearnedModel = serde_json::from_str(&text).map_err(|e| {
            Error::Invalid(format!(
                "{}: not a learned grasp model: {e}",
                path.display()
            ))
        })?;
        m.validate()
            .map_err(|e| Error::Invalid(format!("{}: {e}", path.display())))?;
        Ok(m)
    }

    /// Check a model as a demonstration is checked: its version, a real opening, and
    /// contact models of finite frames (unit quaternions), curvatures and weights.
    pub fn validate(&self) -> std::result::Result<(), String> {
        if self.version != 1 {
            return Err(format!("version {}: this reads version 1", self.version));
        }
        if !(self.width.is_finite() && self.width >= 0.0 && self.width <= 10.0) {
            return Err(format!(
                "width {} m: the demonstrated opening must lie in [0, 10] m",
                self.width
            ));
        }
        if self.links.is_empty() {
            return Err("links: no contact model".into());
        }
        let frame = |what: &str, f: &Stored| -> std::result::Result<(), String> {
            if !f.iter().all(|v| v.is_finite()) {
                return Err(format!("{what}: {f:?} is not finite"));
            }
            let n = (f[3] * f[3] + f[4] * f[4] + f[5] * f[5] + f[6] * f[6]).sqrt();
            if (n - 1.0).abs() > 1e-6 {
                return Err(format!(
                    "{what}: the quaternion {:?} is not a unit one",
                    &f[3..]
                ));
            }
            Ok(())
        };
        for (i, l) in self.links.iter().enumerate() {
            frame(
                &format!("links[{i}] ('{}').hand_from_link", l.link),
                &l.hand_from_link,
            )?;
            if l.entries.is_empty() {
                return Err(format!("links[{i}] ('{}'): no entries", l.link));
            }
            for (k, e) in l.entries.iter().enumerate() {
                let at = format!("links[{i}] ('{}').entries[{k}]", l.link);
                frame(&format!("{at}.feature_from_link"), &e.feature_from_link)?;
                if !e.curvature.iter().all(|c| c.is_finite()) {
                    return Err(format!("{at}.curvature {:?} is not finite", e.curvature));
                }
                if !(e.weight.is_finite() && e.weight >= 0.0) {
                    return Err(format!("{at}.weight {} must be finite and >= 0", e.weight));
                }
            }
        }
        Ok(())
    }
}

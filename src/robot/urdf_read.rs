//! Reading URDF files: xacro detected and expanded where `xacro` is on `PATH`, the
//! text parsed with `urdf-rs`, and the whole tree validated before any chain is taken
//! from it.

use std::collections::HashMap;
use std::path::Path;

use nalgebra::Vector3;

use crate::error::{Error, Result};

/// True when `text` uses xacro: an element in the xacro namespace (`<xacro:macro>`,
/// `<xacro:include>`, ...), or a `${...}` / `$(...)` substitution in an attribute or
/// text. A generated URDF that only declares `xmlns:xacro` is not xacro.
pub fn is_xacro(text: &str) -> bool {
    let subst = |s: &str| s.contains("${") || s.contains("$(");
    match roxmltree::Document::parse(text) {
        Ok(doc) => doc.descendants().any(|n| {
            (n.is_element()
                && (n
                    .tag_name()
                    .namespace()
                    .is_some_and(|ns| ns.contains("xacro"))
                    || n.attributes().any(|a| subst(a.value()))))
                || (n.is_text() && n.text().is_some_and(subst))
        }),
        // an undeclared `xacro:` prefix is not well-formed XML, but still xacro
        Err(_) => text.contains("<xacro:"),
    }
}

/// A URDF file's text, read once. A xacro file is expanded by `xacro` on `PATH`
/// (the command is returned), and refused with how to expand it when there is none.
pub fn read_urdf_text(path: &Path) -> Result<(String, Option<String>)> {
    let io = |cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    };
    if !std::fs::metadata(path).map_err(io)?.is_file() {
        return Err(Error::MalformedUrdf {
            origin: path.display().to_string(),
            message: "not a regular file (a folder, pipe or device)".into(),
        });
    }
    let text = std::fs::read_to_string(path).map_err(io)?;
    if !is_xacro(&text) {
        return Ok((text, None));
    }
    let out = std::process::Command::new("xacro")
        .arg(path)
        .stdin(std::process::Stdio::null())
        .output();
    match out {
        Ok(o) if o.status.success() => {
            let expanded = String::from_utf8(o.stdout).map_err(|e| Error::MalformedUrdf {
                origin: path.display().to_string(),
                message: format!("xacro's output is not UTF-8: {e}"),
            })?;
            Ok((expanded, Some(format!("xacro {}", path.display()))))
        }
        Ok(o) => Err(Error::MalformedUrdf {
            origin: path.display().to_string(),
            message: format!(
                "this is a xacro file and `xacro` failed expanding it: {}",
                String::from_utf8_lossy(&o.stderr).trim()
            ),
        }),
        Err(_) => check_not_xacro(&text, &path.display().to_string()).map(|_| (text, None)),
    }
}

/// A URDF file read once and parsed (a xacro file expanded as [`read_urdf_text`]
/// does), with the xacro command that expanded it.
pub fn read_urdf(path: &Path) -> Result<(urdf_rs::Robot, Option<String>)> {
    let (text, expanded_with) = read_urdf_text(path)?;
    let robot = urdf_rs::read_from_string(&text).map_err(|e| Error::MalformedUrdf {
        origin: path.display().to_string(),
        message: e.to_string(),
    })?;
    Ok((robot, expanded_with))
}

/// A xacro file (macros, `$(find ...)`, `${...}`) is not a URDF: say so and how to
/// expand it, instead of failing on its missing links.
pub(super) fn check_not_xacro(text: &str, origin: &str) -> Result<()> {
    if is_xacro(text) {
        return Err(Error::MalformedUrdf {
            origin: origin.to_string(),
            message: "this is a xacro file (it uses xacro macros or ${...}/$(...) substitutions), not a URDF, and no `xacro` command is on PATH: expand it first (`xacro robot.urdf.xacro > robot.urdf`, or `ros2 run xacro xacro ...`)".into(),
        });
    }
    Ok(())
}

/// The whole tree, every joint: no cycle, unique joint names, moving joints with a
/// usable axis and limits, mimic joints naming a joint that exists.
pub(super) fn validate_tree(
    robot: &urdf_rs::Robot,
    origin: &str,
    parent_joint: &HashMap<&str, usize>,
) -> Result<()> {
    let o = || origin.to_string();
    let mut joint_names: HashMap<&str, usize> = HashMap::new();
    for (ji, j) in robot.joints.iter().enumerate() {
        if joint_names.insert(j.name.as_str(), ji).is_some() {
            return Err(Error::NotATree {
                origin: o(),
                message: format!("two joints are named '{}'", j.name),
            });
        }
    }
    // each link has at most one parent: a cycle is a walk up that comes back
    let mut done: std::collections::HashSet<&str> = std::collections::HashSet::new();
    for l in &robot.links {
        let mut walk: Vec<&str> = Vec::new();
        let mut cur = l.name.as_str();
        while !done.contains(cur) {
            if let Some(at) = walk.iter().position(|w| *w == cur) {
                let joints: Vec<&str> = walk[at..]
                    .iter()
                    .map(|c| robot.joints[parent_joint[c]].name.as_str())
                    .collect();
                return Err(Error::NotATree {
                    origin: o(),
                    message: format!(
                        "a cycle through links {} (joints {})",
                        walk[at..].join(" <- "),
                        joints.join(", ")
                    ),
                });
            }
            walk.push(cur);
            match parent_joint.get(cur) {
                Some(&ji) => cur = robot.joints[ji].parent.link.as_str(),
                None => break,
            }
        }
        done.extend(walk);
    }
    for j in &robot.joints {
        use urdf_rs::JointType as J;
        let (xyz, rpy) = (j.origin.xyz.0, j.origin.rpy.0);
        if !fin3(xyz) || !fin3(rpy) {
            return Err(Error::MalformedUrdf {
                origin: o(),
                message: format!("joint '{}': origin is not finite", j.name),
            });
        }
        if matches!(j.joint_type, J::Revolute | J::Continuous | J::Prismatic) {
            let a = j.axis.xyz.0;
            let n = Vector3::new(a[0], a[1], a[2]).norm();
            if !(n.is_finite() && n > 1e-12) {
                return Err(Error::ZeroAxis {
                    origin: o(),
                    joint: j.name.clone(),
                    axis: a,
                });
            }
        }
        if matches!(j.joint_type, J::Revolute | J::Prismatic) {
            let (lower, upper) = (j.limit.lower, j.limit.upper);
            if lower.is_nan() || upper.is_nan() || lower > upper {
                return Err(Error::BadLimits {
                    origin: o(),
                    joint: j.name.clone(),
                    lower,
                    upper,
                });
            }
        }
        if let Some(m) = &j.mimic {
            if !joint_names.contains_key(m.joint.as_str()) || m.joint == j.name {
                return Err(Error::MalformedUrdf {
                    origin: o(),
                    message: format!(
                        "joint '{}': <mimic joint=\"{}\"> names {}",
                        j.name,
                        m.joint,
                        if m.joint == j.name {
                            "the joint itself"
                        } else {
                            "no joint of the URDF"
                        }
                    ),
                });
            }
            let (mult, off) = (m.multiplier.unwrap_or(1.0), m.offset.unwrap_or(0.0));
            if !mult.is_finite() || !off.is_finite() {
                return Err(Error::MalformedUrdf {
                    origin: o(),
                    message: format!(
                        "joint '{}': <mimic> multiplier {mult} or offset {off} is not finite",
                        j.name
                    ),
                });
            }
        }
    }
    Ok(())
}

/// Whether all three coordinates are finite.
pub(super) fn fin3(v: [f64; 3]) -> bool {
    v.iter().all(|x| x.is_finite())
}

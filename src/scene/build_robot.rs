//! `[robot]`: the URDF (a path or `package://`), its SRDF, the chain base -> tip and
//! where the base stands.

use std::path::{Path, PathBuf};

use super::*;
use crate::error::Result;

/// What `[robot]` gives the scene.
pub(in crate::scene) struct RobotParts {
    pub urdf: PathBuf,
    pub package_paths: Vec<PathBuf>,
    pub robot: urdf_rs::Robot,
    /// The SRDF and how it was found.
    pub srdf: Option<(crate::robot::Srdf, String)>,
    pub chain: Chain,
    pub warnings: Vec<String>,
    pub world_from_base: Pose,
}

/// The robot of the scene in `dir`, checked; `resolve` turns a path of the scene into
/// a file.
pub(in crate::scene) fn robot(
    ctx: &Ctx,
    spec: &SceneSpec,
    dir: &Path,
    resolve: &dyn Fn(&str) -> PathBuf,
) -> Result<RobotParts> {
    let mut package_paths = Vec::new();
    for (i, p) in spec.robot.package_paths.iter().enumerate() {
        let d = resolve(p);
        if !d.is_dir() {
            return Err(ctx.err(
                format!("robot.package_paths[{i}]"),
                format!("no such folder '{}'", d.display()),
            ));
        }
        package_paths.push(d);
    }
    let urdf = if spec.robot.urdf.starts_with("package://") {
        // found as a mesh of the robot would be: package_paths, ROS_PACKAGE_PATH,
        // AMENT_PREFIX_PATH, then upward from the scene's folder
        crate::geometry::MeshResolver::new(dir, package_paths.clone())
            .resolve(&spec.robot.urdf)
            .map_err(|tried| {
                ctx.err(
                    "robot.urdf",
                    crate::geometry::not_found_message(&spec.robot.urdf, &tried),
                )
            })?
    } else {
        resolve(&spec.robot.urdf)
    };
    if !urdf.exists() {
        return Err(ctx.err("robot.urdf", format!("no such file '{}'", urdf.display())));
    }
    let missing_meshes = match spec.robot.missing_meshes.as_deref() {
        None | Some("error") => MissingMeshes::Error,
        Some("skip") => MissingMeshes::Skip,
        Some(m) => {
            return Err(ctx.err(
                "robot.missing_meshes",
                format!("'{m}' is not one of error, skip"),
            ));
        }
    };
    let (robot, expanded_with) = crate::robot::read_urdf(&urdf)?;
    let mut srdf_warnings = Vec::new();
    let srdf = find_srdf(
        ctx,
        &spec.robot,
        &urdf,
        &robot,
        &resolve,
        &mut srdf_warnings,
    )?;
    let (base, tip) = robot_ends(ctx, &spec.robot, srdf.as_ref().map(|s| &s.0), &robot)?;
    let chain = Chain::from_read_urdf(
        &robot,
        &urdf,
        expanded_with,
        &base,
        &tip,
        &UrdfOptions {
            package_paths: package_paths.clone(),
            missing_meshes,
            ..UrdfOptions::default()
        },
    )?;
    let mut warnings: Vec<String> = srdf_warnings;
    warnings.extend(chain.warnings.iter().map(|w| format!("robot: {w}")));
    warnings.extend(chain.skipped_meshes.iter().map(|(l, f)| {
        format!("robot: link '{l}': collision mesh '{f}' not found or unreadable; skipped")
    }));
    let world_from_base = ctx.pose("robot.base_pose", &spec.robot.base_pose)?;
    Ok(RobotParts {
        urdf,
        package_paths,
        robot,
        srdf,
        chain,
        warnings,
        world_from_base,
    })
}

/// The scene's SRDF and how it was had: the one `[robot] srdf` names (errors are the
/// scene's), or one found for the URDF (used only when it is for the same robot and
/// agrees with the URDF; otherwise a warning says why not).
pub(super) fn find_srdf(
    ctx: &Ctx,
    spec: &spec::RobotSpec,
    urdf: &Path,
    robot: &urdf_rs::Robot,
    resolve: &dyn Fn(&str) -> PathBuf,
    warnings: &mut Vec<String>,
) -> Result<Option<(crate::robot::Srdf, String)>> {
    if let Some(p) = &spec.srdf {
        let file = resolve(p);
        if !file.is_file() {
            return Err(ctx.err("robot.srdf", format!("no such file '{}'", file.display())));
        }
        let s =
            crate::robot::Srdf::load(&file).map_err(|e| ctx.err("robot.srdf", e.to_string()))?;
        s.validate(robot)
            .map_err(|e| ctx.err("robot.srdf", e.to_string()))?;
        return Ok(Some((s, "named by the scene".into())));
    }
    for file in crate::robot::srdf_candidates(urdf, &robot.name) {
        if !file.is_file() {
            continue;
        }
        let used = crate::robot::Srdf::load(&file).and_then(|s| {
            if s.robot != robot.name {
                return Err(crate::Error::Invalid(format!(
                    "it describes robot '{}', the URDF '{}'",
                    s.robot, robot.name
                )));
            }
            s.validate(robot).map(|_| s)
        });
        match used {
            Ok(s) => return Ok(Some((s, "found for the URDF".into()))),
            Err(e) => warnings.push(format!(
                "robot: the SRDF {} was found for the URDF but not used: {e}; name one with [robot] srdf",
                file.display()
            )),
        }
    }
    Ok(None)
}

/// The chain's base and tip: `[robot] base`/`tip`, or an SRDF group's where the scene
/// names `group` (an explicit base or tip wins over the group's).
pub(super) fn robot_ends(
    ctx: &Ctx,
    spec: &spec::RobotSpec,
    srdf: Option<&crate::robot::Srdf>,
    robot: &urdf_rs::Robot,
) -> Result<(String, String)> {
    let from_group = match &spec.group {
        None => None,
        Some(g) => {
            let Some(s) = srdf else {
                return Err(ctx.err(
                    "robot.group",
                    format!("'{g}' names an SRDF group, and the scene has no SRDF ([robot] srdf)"),
                ));
            };
            Some(
                s.chain_of(g, robot)
                    .map_err(|e| ctx.err("robot.group", e.to_string()))?,
            )
        }
    };
    let pick = |key: &str, given: &Option<String>, grouped: Option<&String>| -> Result<String> {
        given.clone().or_else(|| grouped.cloned()).ok_or_else(|| {
            ctx.err(
                format!("robot.{key}"),
                "missing: give base and tip, or an SRDF group",
            )
        })
    };
    Ok((
        pick("base", &spec.base, from_group.as_ref().map(|g| &g.0))?,
        pick("tip", &spec.tip, from_group.as_ref().map(|g| &g.1))?,
    ))
}

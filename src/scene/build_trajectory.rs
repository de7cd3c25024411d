//! `[trajectory]`: waypoints resampled, poses, or a CSV of poses; `world_from_object`.

use std::path::PathBuf;

use super::*;
use crate::error::Result;

/// The object's trajectory (`world_from_object` per sample), checked; `resolve` turns
/// a path of the scene into a file.
pub(in crate::scene) fn trajectory(
    ctx: &Ctx,
    t: &spec::TrajectorySpec,
    resolve: &dyn Fn(&str) -> PathBuf,
) -> Result<Vec<Pose>> {
    let given = [
        !t.waypoints.is_empty(),
        !t.poses.is_empty(),
        t.csv.is_some(),
    ];
    if given.iter().filter(|g| **g).count() != 1 {
        return Err(ctx.err(
            "trajectory",
            "give exactly one of waypoints (with samples), poses, csv",
        ));
    }
    let trajectory: Vec<Pose> = if !t.waypoints.is_empty() {
        let way: Vec<Pose> = t
            .waypoints
            .iter()
            .enumerate()
            .map(|(i, w)| ctx.pose(&format!("trajectory.waypoints[{i}]"), w))
            .collect::<Result<_>>()?;
        if way.len() < 2 {
            return Err(ctx.err("trajectory.waypoints", "need at least 2 waypoints"));
        }
        let samples = t
            .samples
            .ok_or_else(|| ctx.err("trajectory.samples", "waypoints need a sample count"))?;
        if samples < 2 {
            return Err(ctx.err(
                "trajectory.samples",
                format!("need at least 2 samples, got {samples}"),
            ));
        }
        if samples > MAX_SAMPLES {
            return Err(ctx.err(
                "trajectory.samples",
                format!("{samples} samples: a trajectory takes at most {MAX_SAMPLES}"),
            ));
        }
        let w = t.rotation_weight.unwrap_or(0.1);
        if !(w.is_finite() && (0.0..=100.0).contains(&w)) {
            return Err(ctx.err(
                "trajectory.rotation_weight",
                format!("{w} is outside [0, 100] m/rad"),
            ));
        }
        resample_waypoints(&way, samples, w)
    } else if !t.poses.is_empty() {
        if t.samples.is_some() {
            return Err(ctx.err("trajectory.samples", "samples applies to waypoints only"));
        }
        t.poses
            .iter()
            .enumerate()
            .map(|(i, w)| ctx.pose(&format!("trajectory.poses[{i}]"), w))
            .collect::<Result<_>>()?
    } else {
        let file = resolve(t.csv.as_deref().unwrap_or_default());
        let text = ctx.read_text("trajectory.csv", &file)?;
        let fctx = Ctx { file: &file };
        pose_rows(&fctx, &text, "trajectory", false)?
            .into_iter()
            .map(|(_, p, _)| p)
            .collect()
    };
    if trajectory.len() < 2 {
        return Err(ctx.err(
            "trajectory",
            format!("need at least 2 samples, got {}", trajectory.len()),
        ));
    }
    if trajectory.len() > MAX_SAMPLES {
        return Err(ctx.err(
            "trajectory",
            format!(
                "{} samples: a trajectory takes at most {MAX_SAMPLES}",
                trajectory.len()
            ),
        ));
    }
    Ok(trajectory)
}

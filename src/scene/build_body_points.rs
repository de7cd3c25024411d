//! `[body_points]`: the rule that puts spheres on the links, checked.

use super::*;
use crate::error::Result;

/// The body-point rule and radius of `[body_points]`, checked (keys named in errors).
pub(in crate::scene) fn body_point_params(
    ctx: &Ctx,
    bp: &spec::BodyPointsSpec,
) -> Result<BodyPointParams> {
    let radius = match &bp.radius {
        None => RadiusRule::Zero,
        Some(toml::Value::Float(r)) => RadiusRule::Fixed(*r),
        Some(toml::Value::Integer(r)) => RadiusRule::Fixed(*r as f64),
        Some(toml::Value::String(s)) if s == "collision" => RadiusRule::FromCollision,
        Some(v) => {
            return Err(ctx.err(
                "body_points.radius",
                format!("expected a number (m) or \"collision\", got {v}"),
            ));
        }
    };
    if let RadiusRule::Fixed(r) = radius
        && !(r.is_finite() && (0.0..=MAX_BODY_RADIUS).contains(&r))
    {
        return Err(ctx.err(
            "body_points.radius",
            format!("{r} is outside [0, {MAX_BODY_RADIUS}] m"),
        ));
    }
    if bp.tolerance.is_some() && bp.rule != "fitted" {
        return Err(ctx.err(
            "body_points.tolerance",
            format!("tolerance applies to rule \"fitted\", not \"{}\"", bp.rule),
        ));
    }
    let rule = match bp.rule.as_str() {
        "fitted" => {
            if bp.radius.is_some() {
                return Err(ctx.err(
                    "body_points.radius",
                    "rule \"fitted\" sets its own radii (give tolerance instead)",
                ));
            }
            let fp = SphereFitParams {
                tolerance: bp.tolerance.unwrap_or(0.01),
                sample_spacing: bp
                    .sample_spacing
                    .unwrap_or(SphereFitParams::default().sample_spacing),
                ..SphereFitParams::default()
            };
            fp.validate()
                .map_err(|m| ctx.err("body_points.tolerance", m))?;
            PointRule::Fitted(fp)
        }
        "paper" => PointRule::Paper,
        "collision" => PointRule::Collision,
        "per_segment" => {
            let n = bp.per_segment.ok_or_else(|| {
                ctx.err(
                    "body_points.per_segment",
                    "rule \"per_segment\" needs per_segment = N",
                )
            })?;
            if !(1..=MAX_PER_SEGMENT).contains(&n) {
                return Err(ctx.err(
                    "body_points.per_segment",
                    format!("{n}: must be between 1 and {MAX_PER_SEGMENT}"),
                ));
            }
            PointRule::PerSegment(n)
        }
        "explicit" => {
            if bp.points.is_empty() {
                return Err(ctx.err(
                    "body_points.points",
                    "rule \"explicit\" needs at least one point",
                ));
            }
            let mut list = Vec::new();
            for (i, p) in bp.points.iter().enumerate() {
                ctx.finite(&format!("body_points.points[{i}].offset"), &p.offset)?;
                if p.offset.iter().any(|v| v.abs() > 10.0) {
                    return Err(ctx.err(
                        format!("body_points.points[{i}].offset"),
                        format!("{:?}: more than 10 m from its link", p.offset),
                    ));
                }
                if let Some(r) = p.radius
                    && !(r.is_finite() && (0.0..=MAX_BODY_RADIUS).contains(&r))
                {
                    return Err(ctx.err(
                        format!("body_points.points[{i}].radius"),
                        format!("{r} is outside [0, {MAX_BODY_RADIUS}] m"),
                    ));
                }
                list.push(ExplicitPoint {
                    link: p.link.clone(),
                    offset: p.offset,
                    radius: p.radius,
                });
            }
            PointRule::Explicit(list)
        }
        other => {
            return Err(ctx.err(
                "body_points.rule",
                format!("'{other}' is not one of fitted, paper, per_segment, collision, explicit"),
            ));
        }
    };
    Ok(BodyPointParams {
        rule,
        radius,
        sample_spacing: bp.sample_spacing.unwrap_or(0.005),
    })
}

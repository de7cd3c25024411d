//! `[cost]`, `[ik]`, `[approach]`, `[retreat]`: the numbers the pipeline runs with.

use super::*;
use crate::error::Result;

/// `delta` (m), the IK parameters, the branch count and the IK seed of the first sample.
pub(in crate::scene) fn cost_and_ik(
    ctx: &Ctx,
    spec: &SceneSpec,
    chain: &Chain,
    srdf: Option<&crate::robot::Srdf>,
) -> Result<(f64, IkParams, usize, Vec<f64>)> {
    let delta = spec.cost.delta.unwrap_or(0.01);
    if !(delta.is_finite() && (DELTA_RANGE.0..=DELTA_RANGE.1).contains(&delta)) {
        return Err(ctx.err(
            "cost.delta",
            format!(
                "{delta} is outside [{}, {}] m (1/delta, the most one sample adds, stays finite in f32)",
                DELTA_RANGE.0, DELTA_RANGE.1
            ),
        ));
    }
    let ik = &spec.ik;
    let mode = match ik.mode.as_deref().unwrap_or("full") {
        "full" => IkMode::Full,
        "position" => IkMode::Position,
        "planar" => IkMode::Planar,
        m => {
            return Err(ctx.err(
                "ik.mode",
                format!("'{m}' is not one of full, position, planar"),
            ));
        }
    };
    let tol = ik.tolerance.unwrap_or(1e-6);
    if !(tol.is_finite() && tol > 0.0) {
        return Err(ctx.err("ik.tolerance", format!("{tol} must be finite and > 0")));
    }
    let step = ik.max_joint_step.unwrap_or(0.15);
    if !(step.is_finite() && step > 0.0) {
        return Err(ctx.err(
            "ik.max_joint_step",
            format!("{step} must be finite and > 0"),
        ));
    }
    let branches = ik.branches.unwrap_or(1);
    if !(1..=crate::ik::MAX_BRANCHES).contains(&branches) {
        return Err(ctx.err(
            "ik.branches",
            format!(
                "{branches}: must be between 1 and {}",
                crate::ik::MAX_BRANCHES
            ),
        ));
    }
    let ik_params = IkParams {
        mode,
        tol_position: tol,
        tol_rotation: tol,
        max_joint_step: step,
        max_restarts: ik.restarts.unwrap_or(200),
        seed: ik.rng_seed.unwrap_or(1),
        search: ik
            .search
            .unwrap_or(true)
            .then(crate::ik::SearchParams::default),
        reach_bound: ik.reach_bound.unwrap_or(true),
        ..IkParams::default()
    };
    if let Some(r) = ik.restarts
        && r > crate::ik::MAX_RESTARTS
    {
        return Err(ctx.err(
            "ik.restarts",
            format!("{r}: at most {}", crate::ik::MAX_RESTARTS),
        ));
    }
    ik_params.validate().map_err(|m| ctx.err("ik", m))?;
    let ik_seed = match &ik.seed {
        Some(spec::SeedSpec::Joints(s)) => {
            chain
                .check_q(s)
                .map_err(|e| ctx.err("ik.seed", e.to_string()))?;
            s.clone()
        }
        Some(spec::SeedSpec::Named(name)) => {
            let Some(srdf) = srdf else {
                return Err(ctx.err(
                    "ik.seed",
                    format!("'{name}' names an SRDF group_state, and the scene has no SRDF ([robot] srdf)"),
                ));
            };
            let names: Vec<&str> = chain.dofs.iter().map(|d| d.name.as_str()).collect();
            let q = srdf
                .state(name, &names)
                .map_err(|e| ctx.err("ik.seed", e.to_string()))?;
            chain
                .check_q(&q)
                .map_err(|e| ctx.err("ik.seed", e.to_string()))?;
            q
        }
        None => chain.mid_configuration(),
    };
    Ok((delta, ik_params, branches, ik_seed))
}

/// `[approach]` or `[retreat]` (`key`), checked.
pub(in crate::scene) fn linear_move(
    ctx: &Ctx,
    key: &str,
    m: &Option<spec::LinearMoveSpec>,
) -> Result<Option<LinearMove>> {
    let Some(m) = m else { return Ok(None) };
    if !(m.distance.is_finite() && m.distance > 0.0 && m.distance <= 1.0) {
        return Err(ctx.err(
            format!("{key}.distance"),
            format!("{} must be a distance in (0, 1] m", m.distance),
        ));
    }
    let samples = m
        .samples
        .unwrap_or_else(|| ((m.distance / 0.01).ceil() as usize).max(2));
    if samples == 0 || samples > MAX_LINEAR_SAMPLES {
        return Err(ctx.err(
            format!("{key}.samples"),
            format!("{samples} must lie in 1..={MAX_LINEAR_SAMPLES}"),
        ));
    }
    Ok(Some(LinearMove {
        distance: m.distance,
        samples,
    }))
}

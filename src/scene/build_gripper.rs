//! The scene's hand and grasps: listed and read grasps, grasps generated from the
//! object for the hand, the grasp filter, and the gripper that checks each grasp's
//! opening (the scene's `[gripper]`, the URDF's hand, or the SRDF's end effector).

use std::path::PathBuf;

use super::spec::SceneSpec;
use super::{Ctx, Grasp, MAX_GRASPS, ObjectSurface, build_grasps};
use crate::error::Result;
use crate::grasp::Gripper;
use crate::robot::{Chain, Srdf};

/// What [`hand_and_grasps`] gives.
pub(in crate::scene) struct HandAndGrasps {
    pub grasps: Vec<Grasp>,
    /// The gripper, where grasps have widths to check or the scene names one.
    pub gripper: Option<Gripper>,
    /// The object's surface, when grasps were generated from it.
    pub object_surface: Option<ObjectSurface>,
}

/// The scene's grasps (at least one, at most [`MAX_GRASPS`]) and its gripper; notes go
/// to `warnings`. `robot`: the scene's chain, its parsed URDF and SRDF.
pub(in crate::scene) fn hand_and_grasps(
    ctx: &Ctx,
    spec: &SceneSpec,
    resolve: &dyn Fn(&str) -> PathBuf,
    (chain, robot, srdf): (&Chain, &urdf_rs::Robot, Option<&Srdf>),
    trajectory: &[crate::robot::Pose],
    warnings: &mut Vec<String>,
) -> Result<HandAndGrasps> {
    let mut grasps = build_grasps::listed_grasps(ctx, spec, resolve, trajectory)?;
    // grasps generated from the object (antipodal sampling or learned); the hand is
    // the SRDF's end effector where the scene names none
    let srdf_hand = srdf
        .as_ref()
        .and_then(|s| s.end_effector_hand(robot))
        .filter(|h| chain.link_index(h).is_some());
    // the gripper: [gripper] (the URDF's hand or a described one), else the URDF's
    // hand named by [grasp_synthesis] hand or the SRDF's end effector, else found
    let synthesis_hand = spec.grasp_synthesis.as_ref().and_then(|g| g.hand.clone());
    // the URDF's hand for the synthesis and the width check alike
    let hand = synthesis_hand.clone().or_else(|| srdf_hand.clone());
    let hand = hand.as_deref();
    if let (Some(gs), Some(h)) = (&spec.gripper, &synthesis_hand)
        && gs.hand.as_ref().is_some_and(|g| g != h)
    {
        return Err(ctx.err(
            "gripper.hand",
            format!(
                "'{}' differs from grasp_synthesis.hand '{h}': give the hand once",
                gs.hand.as_deref().unwrap_or("")
            ),
        ));
    }
    let gripper_of = |hand: Option<&str>| -> Result<crate::grasp::Gripper> {
        match &spec.gripper {
            Some(gs) => {
                let mut gs = gs.clone();
                if gs.hand.is_none() && !gs.is_described() {
                    gs.hand = hand.map(str::to_string);
                }
                gs.gripper(Some((chain, robot)), &chain.origin)
                    .map_err(|e| ctx.err("gripper", e.to_string()))
            }
            None => crate::grasp::Gripper::from_robot(robot, chain, hand),
        }
    };
    let mut object_surface = None;
    if let Some(gs) = &spec.grasp_synthesis {
        let gripper = gripper_of(hand).map_err(|e| match &spec.gripper {
            Some(_) => e,
            None => ctx.err("grasp_synthesis.hand", e.to_string()),
        })?;
        let (g, surface, note) = build_grasps::synthesized_grasps(ctx, gs, resolve, &gripper)?;
        grasps.extend(g);
        object_surface = Some(surface);
        warnings.push(note);
    }
    // the grasp filter: approach cone and opening width, before any IK
    let filter_notes =
        build_grasps::filter_grasps(ctx, &spec.grasp_filter, trajectory, &mut grasps)?;
    warnings.extend(filter_notes.iter().cloned());
    let gripper = if grasps.iter().any(|g| g.width.is_some()) || spec.gripper.is_some() {
        match gripper_of(hand) {
            Ok(g) => Some(g),
            Err(e) if spec.gripper.is_some() => return Err(e),
            Err(e) => {
                warnings.push(format!(
                    "grasp widths: the hand is not checked open at the grasp: {e}"
                ));
                None
            }
        }
    } else {
        None
    };
    if grasps.is_empty() && !filter_notes.is_empty() {
        return Err(ctx.err(
            "grasp_filter",
            format!("no grasp is left: {}", filter_notes.join("; ")),
        ));
    }
    if grasps.is_empty() {
        return Err(ctx.err(
            "grasps",
            "no grasps: give grasps, grasp_sweeps, grasp_files or grasp_synthesis",
        ));
    }
    if grasps.len() > MAX_GRASPS {
        return Err(ctx.err(
            "grasps",
            format!(
                "{} grasps: a scene takes at most {MAX_GRASPS}",
                grasps.len()
            ),
        ));
    }
    Ok(HandAndGrasps {
        grasps,
        gripper,
        object_surface,
    })
}

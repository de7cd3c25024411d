//! Generation (eq. 4-5): link poses sampled from their query densities, the hand
//! completed by the gripper, improved by stochastic hill climbing, each checked by the
//! antipodal generator's physical test.

use nalgebra::Vector3;
use rayon::prelude::*;

use super::density::{Query, jitter, kappa_of};
use super::{LearnedModel, LearnedParams};
use crate::error::{Error, Result};
use crate::grasp::antipodal::measure_tolerances;
use crate::grasp::closing::{Mode, place};
use crate::grasp::features::{SurfaceFeatures, object_cloud};
use crate::grasp::gripper::Gripper;
use crate::grasp::kept::Kept;
use crate::grasp::object::GraspObject;
use crate::grasp::{Synthesis, SynthesisStats};
use crate::rng::Rng;
use crate::robot::Pose;

/// Most batches of `candidates` candidates climbed while fewer than `count` grasps
/// pass (the first batch alone when enough do).
const CANDIDATE_BATCHES: usize = 8;

/// Grasps of `object` generated from `model` (eq. 3-5), best first within each batch of
/// candidates, each passed by the physical check. `view`: a depth camera there (object frame) sees the object: only
/// the points it sees make the densities, and hands must come from its side (within
/// [`LearnedParams::view_cone`] of the line of sight).
pub fn generate(
    model: &LearnedModel,
    object: &GraspObject,
    gripper: &Gripper,
    p: &LearnedParams,
    view: Option<Vector3<f64>>,
) -> Result<Synthesis> {
    p.validate()
        .map_err(|m| Error::Invalid(format!("learned grasps: {m}")))?;
    if model.width > gripper.max_width {
        return Err(Error::Invalid(format!(
            "learned grasps: the model's opening {:.4} m is wider than this gripper's {:.4} m",
            model.width, gripper.max_width
        )));
    }
    let cloud = object_cloud(object, p.cloud_points, p.seed, view)
        .map_err(|m| Error::Invalid(format!("learned grasps: {m}")))?;
    let features = SurfaceFeatures::of_cloud(&cloud);
    let n = features.points.len();
    let step = (n as f64 / p.query_features as f64).max(1.0);
    let picks: Vec<usize> = (0..n.min(p.query_features))
        .map(|i| ((i as f64 * step) as usize).min(n - 1))
        .collect();
    let queries: Vec<Query> = model
        .links
        .iter()
        .map(|m| Query::new(m, &features, &picks, p))
        .collect();
    let sampled: Vec<usize> = (0..queries.len())
        .filter(|&i| !queries[i].is_empty())
        .collect();
    if sampled.is_empty() {
        return Err(Error::Invalid(
            "learned grasps: no surface feature of the object matches the model's (curvatures too different, or the model is empty)".into(),
        ));
    }
    let kappa = kappa_of(p.rotation_bandwidth);
    let score = |hand: &Pose| -> f64 {
        queries
            .iter()
            .map(|q| q.log_density(&(hand * q.hand_from_link), p, kappa))
            .sum()
    };
    // sample and climb, one stream per candidate (deterministic whatever the threads)
    let climb = |from: usize, to: usize| -> Vec<(f64, Pose)> {
        let mut climbed: Vec<(f64, Pose)> = (from..to)
            .into_par_iter()
            .map(|c| {
                let mut rng = Rng::new(Rng::new(p.seed ^ 0x1EA2_4ED5).next_u64() ^ c as u64);
                let l = sampled[(rng.next_u64() % sampled.len() as u64) as usize];
                let q = &queries[l];
                let mut hand = q.sample(&mut rng, p) * q.hand_from_link.inverse();
                let mut best = score(&hand);
                for k in 0..p.climb_steps {
                    let shrink = 1.0 - 0.8 * k as f64 / p.climb_steps.max(1) as f64;
                    let tried = jitter(
                        &hand,
                        &mut rng,
                        p.position_bandwidth * 0.5 * shrink,
                        p.rotation_bandwidth * 0.3 * shrink,
                    );
                    let s = score(&tried);
                    if s > best {
                        best = s;
                        hand = tried;
                    }
                }
                (best, hand)
            })
            .collect();
        climbed.sort_by(|a, b| b.0.total_cmp(&a.0));
        climbed
    };
    let mut stats = SynthesisStats {
        narrowest: f64::INFINITY,
        ..Default::default()
    };
    let mut kept = Kept::new(&p.check, p.count, gripper.hand_from_tcp);
    let mid = gripper.pad_midpoint_at(model.width);
    let bar = crate::grasp::antipodal::synthesis_bar(p.count, "learned");
    // batches of candidates, best first within each, while too few grasps pass
    for batch in 0..CANDIDATE_BATCHES {
        if batch > 0 && kept.enough() {
            break;
        }
        let from = batch * p.candidates;
        if let Some(b) = &bar {
            b.set_position(kept.first_len() as u64);
            b.set_message(format!("({from} candidates checked)"));
        }
        for (_, hand) in climb(from, from + p.candidates) {
            if kept.full() {
                break;
            }
            if let Some(eye) = view {
                let approach = hand.rotation * gripper.approach_axis;
                let centre = hand * nalgebra::Point3::from(mid);
                let sight = (centre.coords - eye).normalize();
                if approach.dot(&sight) < p.view_cone.cos() {
                    stats.unseen_side += 1;
                    continue;
                }
            }
            stats.pairs += 1;
            let placed = place(
                object,
                gripper,
                &p.check,
                &hand,
                gripper.min_width - 1.0,
                Mode::Candidate(&|h| kept.has(h)),
            );
            let Some((g, rot)) = placed.passed(&mut stats) else {
                continue;
            };
            stats.narrowest = stats.narrowest.min(g.width);
            if !kept.offer(g, rot) {
                stats.duplicates += 1;
            } else if let Some(b) = &bar {
                b.set_position(kept.first_len() as u64);
            }
        }
    }
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    let (mut grasps, dropped) = kept.finish("l");
    stats.duplicates += dropped;
    if grasps.is_empty() {
        let s = &stats;
        let hint = if view.is_some() {
            format!(
                "; from one viewpoint only the side the camera sees is checked ({} candidates came from the unseen side): both pads must touch a seen surface, and a flat-sided object seen from one side or corner shows no two opposite faces: give a view that sees both faces the demonstration grasps, or no view (the whole object)",
                s.unseen_side
            )
        } else {
            String::new()
        };
        return Err(Error::Invalid(format!(
            "learned grasps: none of the {} best candidates passed the check: {} hit the object with the open hand, {} on its approach, {} had a finger miss, {} touched off centre (more than {} m apart), {} off the pads, {} within {} m of a pad's edge, {} outside the friction cone (mu {}), {} not in force closure{hint}",
            s.pairs,
            s.hand_collides,
            s.approach_collides,
            s.finger_misses,
            s.off_centre,
            p.check.max_off_centre,
            s.off_pad,
            s.near_pad_edge,
            p.check.pad_margin,
            s.contact_outside_cone,
            p.check.friction,
            s.no_force_closure
        )));
    }
    measure_tolerances(object, gripper, &p.check, &mut grasps);
    Ok(Synthesis { grasps, stats })
}

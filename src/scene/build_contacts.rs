//! `[[allowed_contacts]]`: (obstacle, links) pairs that neither collide nor add cost;
//! `[[allowed_self_contacts]]`: pairs of links the self-collision check leaves out.

use super::*;
use crate::error::Result;

/// The allowed contacts, each link and obstacle checked to exist: the pairs as given
/// (an obstacle's name, or a group of pieces, and its links), and on each obstacle the
/// body points that skip it. With `carried` (the scene carries an object), obstacle
/// `"object"` names the object: those pairs are the carried object's
/// ([`super::carried`]) and only kept as given here.
pub(in crate::scene) fn allowed_contacts(
    ctx: &Ctx,
    list: &[spec::AllowedContactSpec],
    obstacles: &mut [Obstacle],
    (chain, body_points): (&Chain, &BodyPointSet),
    carried: bool,
) -> Result<Vec<(String, Vec<String>)>> {
    let mut allowed_contacts = Vec::new();
    for (i, a) in list.iter().enumerate() {
        let key = format!("allowed_contacts[{i}]");
        if carried && a.obstacle == super::carried::OBJECT_NAME {
            if obstacles
                .iter()
                .any(|o| o.name == a.obstacle || o.group == a.obstacle)
            {
                return Err(ctx.err(
                    format!("{key}.obstacle"),
                    "'object' names the carried object, and an obstacle has that name too: rename the obstacle",
                ));
            }
            allowed_contacts.push((a.obstacle.clone(), a.links.clone()));
            continue;
        }
        // an obstacle, or every piece of a mesh, cloud or environment by its name
        let pieces: Vec<usize> = (0..obstacles.len())
            .filter(|&k| obstacles[k].name == a.obstacle || obstacles[k].group == a.obstacle)
            .collect();
        pieces.first().copied().ok_or_else(|| {
            let names: Vec<&str> = obstacles.iter().map(|o| o.name.as_str()).collect();
            ctx.err(
                format!("{key}.obstacle"),
                format!(
                    "no obstacle named '{}' (obstacles: {})",
                    a.obstacle,
                    if names.is_empty() {
                        "none".into()
                    } else {
                        names.join(", ")
                    }
                ),
            )
        })?;
        if a.links.is_empty() {
            return Err(ctx.err(format!("{key}.links"), "name at least one link"));
        }
        known_links(ctx, &key, &a.links, chain)?;
        for oi in pieces {
            let skip = obstacles[oi]
                .skips
                .get_or_insert_with(|| vec![false; body_points.len()]);
            for (j, p) in body_points.points.iter().enumerate() {
                if a.links.contains(&p.link) {
                    skip[j] = true;
                }
            }
        }
        allowed_contacts.push((a.obstacle.clone(), a.links.clone()));
    }
    Ok(allowed_contacts)
}

/// The link pairs the self-collision check decides: `list` the scene's allowed self
/// contacts (each link checked to exist), `srdf` the robot's SRDF (its disabled pairs).
pub(in crate::scene) fn self_pairs(
    ctx: &Ctx,
    list: &[spec::AllowedSelfContactSpec],
    chain: &Chain,
    srdf: Option<&crate::robot::Srdf>,
) -> Result<crate::robot::SelfPairs> {
    let mut allowed: Vec<(String, String)> = Vec::new();
    for (i, a) in list.iter().enumerate() {
        let key = format!("allowed_self_contacts[{i}]");
        if a.links.len() < 2 {
            return Err(ctx.err(
                format!("{key}.links"),
                format!(
                    "name two or more links (every pair of them may touch), got {}",
                    a.links.len()
                ),
            ));
        }
        known_links(ctx, &key, &a.links, chain)?;
        for (x, p) in a.links.iter().enumerate() {
            for q in &a.links[x + 1..] {
                allowed.push((p.clone(), q.clone()));
            }
        }
    }
    let disabled: Vec<(String, String)> = srdf
        .map(|s| {
            s.disabled_collisions
                .iter()
                .map(|d| (d.link1.clone(), d.link2.clone()))
                .collect()
        })
        .unwrap_or_default();
    Ok(crate::robot::SelfPairs::new(chain, &disabled, &allowed))
}

/// Every one of `links` (under `key`) is a link on or attached to the chain.
pub(in crate::scene) fn known_links(
    ctx: &Ctx,
    key: &str,
    links: &[String],
    chain: &Chain,
) -> Result<()> {
    for (k, l) in links.iter().enumerate() {
        if chain.link_index(l).is_none() {
            return Err(ctx.err(
                format!("{key}.links[{k}]"),
                format!(
                    "no link '{l}' on or attached to the chain {} -> {}",
                    chain.base, chain.tip
                ),
            ));
        }
    }
    Ok(())
}

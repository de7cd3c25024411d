//! Which pairs of the robot's links the self-collision verdict checks, and what it
//! needs of each link: the batch frame that carries it and balls around its hulls.
//!
//! Every pair of links with collision hulls is checked, except (as MoveIt's setup
//! assistant leaves them out):
//! - adjacent links: a link and its nearest ancestor with collision geometry (links
//!   without geometry are passed through);
//! - links on one rigid body (the same moving frame): their relative pose never
//!   changes, so neither does their contact;
//! - pairs the SRDF disables (`<disable_collisions>`), and pairs the scene allows
//!   (`[[allowed_self_contacts]]`);
//! - pairs in contact at the reference configuration (every joint at 0, clamped to
//!   its limits): they would fail every grasp, so they are left out with a warning
//!   that names them, until the scene allows them.

use nalgebra::Vector3;

use super::model::Chain;
use crate::geometry::{ball_of, hull_ball, hulls_intersect};
use crate::math::Pose;

/// A link the self-collision check follows.
#[derive(Debug, Clone)]
pub struct SelfLink {
    /// Index in [`Chain::links`].
    pub link: usize,
    /// The batch frame that carries it: 0 for the base, `m + 1` for moving frame `m`.
    pub frame: usize,
    /// A ball holding all its hulls, in its carrying frame: centre (m) and radius (m).
    pub centre: Vector3<f64>,
    pub radius: f64,
    /// Per hull, a ball holding it, in the link frame: centre and radius (m).
    pub hull_balls: Vec<(Vector3<f64>, f64)>,
    /// How far (m) the ball reaches from its frame's origin: `|centre| + radius`.
    pub reach: f64,
}

/// Why a pair of links with hulls is not checked.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Exclusion {
    Adjacent,
    RigidBody,
    Srdf,
    Allowed,
    AtReference,
}

/// The link pairs the self-collision check decides, built once per scene.
#[derive(Debug, Clone, Default)]
pub struct SelfPairs {
    pub links: Vec<SelfLink>,
    /// Pairs of indices into `links`, the lower first.
    pub pairs: Vec<(u16, u16)>,
    /// The pairs left out and why, by link name (the lower chain index first).
    pub excluded: Vec<(String, String, Exclusion)>,
}

impl SelfPairs {
    /// The pairs of `chain` to check: `disabled` are the SRDF's disabled pairs,
    /// `allowed` the scene's allowed self-contacts (link names, either order).
    pub fn new(chain: &Chain, disabled: &[(String, String)], allowed: &[(String, String)]) -> Self {
        let named = |list: &[(String, String)], a: &str, b: &str| {
            list.iter()
                .any(|(x, y)| (x == a && y == b) || (x == b && y == a))
        };
        let links: Vec<SelfLink> = chain
            .links
            .iter()
            .enumerate()
            .filter(|(_, l)| !l.hulls.is_empty())
            .map(|(i, l)| {
                let in_frame: Vec<Vector3<f64>> = l
                    .hulls
                    .iter()
                    .flat_map(|h| h.hull.vertices.iter())
                    .map(|v| (l.moving_from_link * nalgebra::Point3::from(*v)).coords)
                    .collect();
                let (centre, radius) = ball_of(&in_frame);
                SelfLink {
                    link: i,
                    frame: l.moving.map_or(0, |m| m + 1),
                    reach: centre.norm() + radius,
                    centre,
                    radius,
                    hull_balls: l
                        .hulls
                        .iter()
                        .map(|h| hull_ball(&h.hull, &Pose::identity()))
                        .collect(),
                }
            })
            .collect();
        // each link's nearest ancestor with hulls
        let with_geometry = |i: usize| !chain.links[i].hulls.is_empty();
        let ancestor = |i: usize| {
            let mut p = chain.links[i].parent;
            while let Some(j) = p {
                if with_geometry(j) {
                    return Some(j);
                }
                p = chain.links[j].parent;
            }
            None
        };
        let world = reference_poses(chain);
        let mut out = SelfPairs {
            links: Vec::new(),
            pairs: Vec::new(),
            excluded: Vec::new(),
        };
        for (x, a) in links.iter().enumerate() {
            for (y, b) in links.iter().enumerate().skip(x + 1) {
                let (la, lb) = (&chain.links[a.link], &chain.links[b.link]);
                let why = if ancestor(b.link) == Some(a.link) || ancestor(a.link) == Some(b.link) {
                    Some(Exclusion::Adjacent)
                } else if la.moving == lb.moving {
                    Some(Exclusion::RigidBody)
                } else if named(allowed, &la.name, &lb.name) {
                    Some(Exclusion::Allowed)
                } else if named(disabled, &la.name, &lb.name) {
                    Some(Exclusion::Srdf)
                } else if links_touch(chain, a.link, b.link, &world) {
                    Some(Exclusion::AtReference)
                } else {
                    None
                };
                match why {
                    Some(w) => out.excluded.push((la.name.clone(), lb.name.clone(), w)),
                    None => out.pairs.push((x as u16, y as u16)),
                }
            }
        }
        out.links = links;
        out
    }

    /// Pairs left out for `why`.
    pub fn excluded_for(&self, why: Exclusion) -> impl Iterator<Item = (&str, &str)> {
        self.excluded
            .iter()
            .filter(move |e| e.2 == why)
            .map(|e| (e.0.as_str(), e.1.as_str()))
    }

    /// "11 link pairs checked; left out: 10 adjacent, 6 on one rigid body, 2 touching
    /// at the reference configuration".
    pub fn summary(&self) -> String {
        let mut out = Vec::new();
        for (why, label) in [
            (Exclusion::Adjacent, "adjacent"),
            (Exclusion::RigidBody, "on one rigid body"),
            (Exclusion::Srdf, "disabled by the SRDF"),
            (Exclusion::Allowed, "allowed by the scene"),
            (
                Exclusion::AtReference,
                "touching at the reference configuration",
            ),
        ] {
            let n = self.excluded_for(why).count();
            if n > 0 {
                out.push(format!("{n} {label}"));
            }
        }
        format!(
            "{} link pairs checked; left out: {}",
            self.pairs.len(),
            if out.is_empty() {
                "none".into()
            } else {
                out.join(", ")
            }
        )
    }

    /// The pairs checked, by link name.
    pub fn checked_names<'a>(&'a self, chain: &'a Chain) -> impl Iterator<Item = [&'a str; 2]> {
        self.pairs.iter().map(move |&(x, y)| {
            [
                chain.links[self.links[x as usize].link].name.as_str(),
                chain.links[self.links[y as usize].link].name.as_str(),
            ]
        })
    }

    /// The warning for pairs in contact at the reference configuration, if any.
    pub fn reference_warning(&self) -> Option<String> {
        let at: Vec<String> = self
            .excluded_for(Exclusion::AtReference)
            .map(|(a, b)| format!("{a} / {b}"))
            .collect();
        (!at.is_empty()).then(|| {
            format!(
                "self-collision: {} link pair(s) touch at the reference configuration (every joint at 0, clamped to its limits) and are not checked: {}; to say they may touch, list them as [[allowed_self_contacts]] links = [\"a\", \"b\"]",
                at.len(),
                at.join(", ")
            )
        })
    }
}

/// The reference configuration: every joint at 0 clamped to its limits, mimic joints
/// coupled.
pub fn reference_joints(chain: &Chain) -> Vec<f64> {
    let mut q: Vec<f64> = chain
        .dofs
        .iter()
        .map(|d| 0.0f64.clamp(d.lower.min(d.upper), d.upper.max(d.lower)))
        .collect();
    chain.couple(&mut q);
    q
}

/// `base_from_link` of every link at the reference configuration.
fn reference_poses(chain: &Chain) -> Vec<Pose> {
    let mut data = chain.data();
    chain.forward(&reference_joints(chain), &mut data);
    data.links
}

/// Do links `a` and `b` (indices into `chain.links`) touch at the poses `base_from_link`?
fn links_touch(chain: &Chain, a: usize, b: usize, base_from_link: &[Pose]) -> bool {
    chain.links[a].hulls.iter().any(|ha| {
        chain.links[b]
            .hulls
            .iter()
            .any(|hb| hulls_intersect(&ha.hull, &base_from_link[a], &hb.hull, &base_from_link[b]))
    })
}

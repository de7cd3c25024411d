//! The arm against the object it carries ([`crate::scene::CarriedObject`]): every
//! link not allowed to touch it, at every step of a row, decided on the link's hulls
//! against the object's hull (and for a mesh, then its triangles); and the object
//! against the obstacles, once per trajectory.
//!
//! Cheap where nothing is near, as the self-collision check is: per (step, link) the
//! link's ball against the object's, skipping ahead until the two can have travelled
//! the gap; then the last exact distance against their relative pose (a link that
//! moves with the object, as the wrist does while the hand holds it, stays cleared);
//! then FK in f64 and GJK.

use nalgebra::{Matrix3, Point3, Vector3};

use super::PACKED_POSE_SLACK;
use super::contact::Exact;
use super::self_contact::{Anchor, Contacts, SelfStats, Travel, first_reaching, relative, widened};
use crate::batch::PackedPose;
use crate::cost::ObjectHit;
use crate::geometry::{ConvexHull, ObstacleShape, hulls_distance, penetration};
use crate::robot::{ChainData, Pose, SelfLink};
use crate::scene::{CarriedObject, Scene};

/// The object's pose at every step of one pass's rows, and how far it has travelled.
#[derive(Debug, Clone)]
pub struct ObjectPath {
    /// `world_from_object` per step.
    pub poses: Vec<Pose>,
    /// Per step, how far (m) any point of the object can have moved since step 0.
    travel: Vec<f64>,
}

impl ObjectPath {
    /// The path of `scene`'s object along `traj` (world from object per sample);
    /// `None` when the scene carries no object.
    pub fn new(scene: &Scene, traj: &[Pose]) -> Option<Self> {
        Self::along(scene, &scene.object_path(traj))
    }

    /// The object at `poses`, one per step; `None` when the scene carries no object.
    pub fn along(scene: &Scene, poses: &[Pose]) -> Option<Self> {
        let object = scene.object.as_ref()?;
        let poses = poses.to_vec();
        let reach = object.centre.norm() + object.radius;
        let mut travel = Vec::with_capacity(poses.len());
        let mut sum = 0.0;
        for (k, p) in poses.iter().enumerate() {
            if k > 0 {
                let q = &poses[k - 1];
                let dt = (p.translation.vector - q.translation.vector).norm();
                let dr = (p.rotation.matrix() - q.rotation.matrix()).norm();
                sum += (dt + dr * reach) * (1.0 + 1e-9) + 1e-12;
            }
            travel.push(sum);
        }
        Some(Self { poses, travel })
    }

    fn parts(&self, k: usize) -> (Matrix3<f64>, Vector3<f64>) {
        let p = &self.poses[k];
        (*p.rotation.matrix(), p.translation.vector)
    }
}

/// A lower bound (m) on the distance from link `l` (its checked entry `sl`) to the
/// object at `world_from_object`, exact where their balls meet: 0 in contact, with
/// the hull in contact.
fn link_distance(
    scene: &Scene,
    object: &CarriedObject,
    sl: &SelfLink,
    data: &ChainData,
    world_from_object: &Pose,
    stats: &mut SelfStats,
) -> (f64, Option<usize>) {
    let l = &scene.chain.links[sl.link];
    let world_from_link = super::world_from_link(scene, l, data);
    let oc = (world_from_object * Point3::from(object.centre)).coords;
    let mut least = f64::INFINITY;
    for (i, (h, (c, r))) in l.hulls.iter().zip(&sl.hull_balls).enumerate() {
        let c = (world_from_link * Point3::from(*c)).coords;
        let gap = (c - oc).norm() - r - object.radius;
        let d = if gap > 0.0 {
            gap
        } else {
            stats.hull_tests += 1;
            hull_distance(object, &h.hull, &world_from_link, world_from_object)
        };
        least = least.min(d);
        if least <= 0.0 {
            return (0.0, Some(i));
        }
    }
    (least, None)
}

/// The distance (m) from `hull` at `world_from_hull` to the object at
/// `world_from_object`: to its hull, and for a mesh, where the hull is reached, to the
/// mesh itself (0 when the hull crosses its surface or lies inside a closed part).
fn hull_distance(
    object: &CarriedObject,
    hull: &ConvexHull,
    world_from_hull: &Pose,
    world_from_object: &Pose,
) -> f64 {
    let d = hulls_distance(hull, world_from_hull, &object.hull, world_from_object);
    if d > 0.0 || object.parts.is_empty() {
        return d;
    }
    let object_from_hull = world_from_object.inverse() * world_from_hull;
    if object
        .parts
        .iter()
        .any(|p| p.mesh.hull_collides_surface(hull, &object_from_hull))
    {
        return 0.0;
    }
    // crossing no surface, the hull is wholly inside or wholly outside each part
    if let Some(v) = hull.vertices.first() {
        let v = (object_from_hull * Point3::from(*v)).coords;
        if object.parts.iter().any(|p| p.closed && p.mesh.contains(&v)) {
            return 0.0;
        }
    }
    let d = object
        .parts
        .iter()
        .map(|p| p.mesh.hull_distance(hull, &object_from_hull))
        .fold(f64::INFINITY, f64::min);
    // a touch the surface test did not see is still a touch
    if d > 0.0 { d } else { 0.0 }
}

/// How deep (m) hull `hull` of link `sl` and a convex object at `world_from_object`
/// overlap ([`penetration`]), where deeper than the packed poses' slack allows for:
/// while the object then moves less than that relative to the link, they still
/// overlap. `None` for a mesh object (its hull's inside is not its own).
fn overlap(
    scene: &Scene,
    object: &CarriedObject,
    (sl, hull): (&SelfLink, usize),
    data: &ChainData,
    world_from_object: &Pose,
) -> Option<f64> {
    if !object.parts.is_empty() {
        return None;
    }
    let l = &scene.chain.links[sl.link];
    let world_from_link = super::world_from_link(scene, l, data);
    let h = &l.hulls.get(hull)?.hull;
    let depth = penetration(h, &world_from_link, &object.hull, world_from_object)?;
    (depth > 4.0 * PACKED_POSE_SLACK).then_some(depth)
}

/// Hull vertices up to which [`moved_since`] follows every vertex.
const EXACT_MOTION_VERTICES: usize = 64;

/// How far (m) any point of the object can have moved in the link's frame since
/// `anchor`, now at relative pose `rel` (object in link frame): the largest move of its
/// hull's vertices (a point's move is convex in the point, so a vertex moves most),
/// or for a hull of many vertices the bound from its ball; the packed poses' slack
/// added.
fn moved_since(anchor: &Anchor, rel: &(Matrix3<f64>, Vector3<f64>), object: &CarriedObject) -> f64 {
    let vertices = &object.hull.vertices;
    if vertices.len() > EXACT_MOTION_VERTICES {
        return anchor.moved(rel, (&object.centre, object.radius));
    }
    let (dr, dt) = (rel.0 - anchor.rotation, rel.1 - anchor.translation);
    let most = vertices
        .iter()
        .map(|v| (dr * v + dt).norm())
        .fold(0.0, f64::max);
    most + 4.0 * PACKED_POSE_SLACK
}

/// The carried object's contact with the arm over one row: `row` its packed poses
/// (`steps x frames`), `q` its joints (`steps x dof`), `path` the object's pose per
/// step, `travel` the row's frames' travel ([`Travel::new`]). `None`: no checked
/// link touches it at any step.
pub(crate) fn examine(
    scene: &Scene,
    frames: usize,
    row: &[PackedPose],
    q: &[f64],
    data: &mut ChainData,
    path: &ObjectPath,
    travel: &Travel,
) -> (Option<ObjectHit>, SelfStats) {
    let mut stats = SelfStats::default();
    let Some(object) = scene.object.as_ref() else {
        return (None, stats);
    };
    if object.checked.is_empty() || frames == 0 {
        return (None, stats);
    }
    let n_dof = scene.chain.dof();
    let steps = (row.len() / frames).min(path.poses.len());
    // the first contact: (step, link)
    let mut contact = Contacts::new(steps);
    let slack = 2.0 * PACKED_POSE_SLACK;
    for &li in &object.checked {
        let sl = &scene.self_pairs.links[li];
        let moved = |k: usize| travel.at(sl, k) + path.travel[k];
        let reach = sl.radius + object.radius + slack;
        let mut anchor: Option<Anchor> = None;
        // the object's pose in the link's frame at the last step in contact, and how
        // deep they overlapped there
        let mut deep: Option<Anchor> = None;
        let mut k = 0;
        while k < steps {
            if contact.at[k] {
                k += 1;
                continue;
            }
            let frame = &row[k * frames + sl.frame];
            if let Some(d) = &deep {
                let rel = relative(path.parts(k), widened(frame));
                if moved_since(d, &rel, object) < d.distance {
                    contact.mark(k, sl.link);
                    k += 1;
                    continue;
                }
                deep = None;
            }
            let cl = Vector3::from(frame.apply(sl.centre.into()));
            let co = (path.poses[k] * Point3::from(object.centre)).coords;
            let gap = (cl - co).norm() - reach;
            stats.ball_tests += 1;
            if gap > 0.0 {
                k = first_reaching(k + 1, steps, moved(k) + gap, moved);
                continue;
            }
            // the object in the link's frame
            let rel = relative(path.parts(k), widened(frame));
            let margin = anchor.map(|an| an.distance - moved_since(&an, &rel, object));
            if let Some(margin) = margin.filter(|m| *m > 0.0) {
                k = first_reaching(k + 1, steps, moved(k) + margin, moved);
                continue;
            }
            stats.pairs += 1;
            scene
                .chain
                .forward_moving(&q[k * n_dof..(k + 1) * n_dof], data);
            let (d, hull) = link_distance(scene, object, sl, data, &path.poses[k], &mut stats);
            if d <= 0.0 {
                contact.mark(k, sl.link);
                anchor = None;
                deep = hull
                    .and_then(|h| overlap(scene, object, (sl, h), data, &path.poses[k]))
                    .map(|distance| Anchor {
                        rotation: rel.0,
                        translation: rel.1,
                        distance,
                    });
                k += 1;
                continue;
            }
            anchor = Some(Anchor {
                rotation: rel.0,
                translation: rel.1,
                distance: d,
            });
            k = first_reaching(k + 1, steps, moved(k) + d - 2.0 * slack, moved);
        }
    }
    let hit = contact.first.map(|(k, link)| ObjectHit {
        samples: contact.samples(),
        step: k as u32,
        link: link as u32,
    });
    (hit, stats)
}

/// The carried object against the obstacles (`shapes`, world frame; `piece_mesh`: the
/// exact mesh each is a piece of) at every sample of `traj`, as
/// [`super::ObstaclesAt::object_in_collision`] says it.
pub(super) fn first_touch(
    scene: &Scene,
    object: &CarriedObject,
    traj: &[Pose],
    shapes: &[ObstacleShape],
    piece_mesh: &[Option<Exact>],
) -> Option<String> {
    // per obstacle: the samples in contact
    let mut hits: Vec<(usize, Vec<usize>)> = Vec::new();
    for (i, shape) in shapes.iter().enumerate() {
        let mesh = piece_mesh.get(i).copied().flatten();
        // a mesh object is decided on its triangles, against the obstacle as a hull
        let obstacle_hull = (!object.parts.is_empty())
            .then(|| {
                let pts: Vec<[f64; 3]> = shape.vertices().iter().map(|v| [v.x, v.y, v.z]).collect();
                ConvexHull::from_points(&pts).ok()
            })
            .flatten();
        let samples: Vec<usize> = traj
            .iter()
            .enumerate()
            .filter(|(_, w)| {
                super::contact::hull_touches(scene, &object.hull, w, shape, mesh)
                    && obstacle_hull
                        .as_ref()
                        .is_none_or(|h| mesh_touches(object, h, w))
            })
            .map(|(k, _)| k)
            .collect();
        if !samples.is_empty() {
            hits.push((i, samples));
        }
    }
    let (i, samples) = hits.iter().min_by_key(|(_, s)| s[0])?;
    let o = &scene.obstacles[*i];
    // obstacles of one mesh, cloud or environment are one to the reader
    let mut others: Vec<&str> = hits
        .iter()
        .map(|(j, _)| scene.obstacles[*j].group.as_str())
        .filter(|g| *g != o.group)
        .collect();
    others.sort();
    others.dedup();
    Some(format!(
        "carried object: the {} touches obstacle '{}'{} at trajectory sample {} ({} of {} samples{}): the trajectory itself is in collision, whatever the grasp",
        object.describe,
        o.group,
        if o.group != o.name {
            format!(" (its piece '{}')", o.name)
        } else {
            String::new()
        },
        samples[0],
        samples.len(),
        traj.len(),
        match others.len() {
            0 => String::new(),
            n => format!("; {n} other obstacle(s) too: {}", others.join(", ")),
        }
    ))
}

/// Does a mesh object at `world_from_object` touch the convex `obstacle` (world
/// frame)? Its triangles against the obstacle, or the obstacle inside a closed part.
fn mesh_touches(object: &CarriedObject, obstacle: &ConvexHull, world_from_object: &Pose) -> bool {
    let object_from_world = world_from_object.inverse();
    if object
        .parts
        .iter()
        .any(|p| p.mesh.hull_collides_surface(obstacle, &object_from_world))
    {
        return true;
    }
    obstacle.vertices.first().is_some_and(|v| {
        let v = (object_from_world * Point3::from(*v)).coords;
        object.parts.iter().any(|p| p.closed && p.mesh.contains(&v))
    })
}

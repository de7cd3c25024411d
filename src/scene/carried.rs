//! `[object]`: the object the robot carries, and which of the robot's links may touch
//! it. The trajectory moves it: at a step of a grasp's motion it is at the
//! `world_from_object` of the sample the step belongs to (the first sample through the
//! approach, the last through the retreat: it waits for the hand, and stays where it
//! was put).

use std::path::PathBuf;

use nalgebra::Vector3;

use super::exact_meshes::{MeshPart, mesh_parts};
use super::spec::{self, ObjectSpec, SceneSpec};
use super::{Ctx, ObjectSurface};
use crate::error::Result;
use crate::geometry::{ConvexHull, TriMesh, ball_of};
use crate::grasp::GraspObject;
use crate::math::Pose;
use crate::robot::{Chain, SelfPairs};

/// The name `[[allowed_contacts]]` gives the carried object as its `obstacle`.
pub const OBJECT_NAME: &str = "object";

/// The carried object (object frame, m) and the links checked against it.
#[derive(Clone)]
pub struct CarriedObject {
    /// What it is, for messages: "box 0.050 x 0.050 x 0.200 m", "mesh 'can.obj' (384
    /// triangles)".
    pub describe: String,
    /// Its convex hull: the object itself for a box, a hull or a cloud; for a mesh the
    /// first test, a contact with it then decided on the mesh's triangles.
    pub hull: ConvexHull,
    /// A ball holding the hull: centre and radius (m).
    pub centre: Vector3<f64>,
    pub radius: f64,
    /// A mesh's connected parts (none for the other shapes).
    pub parts: Vec<MeshPart>,
    /// The links that may touch it (names), and where that list came from.
    pub allowed: Vec<String>,
    pub allowed_from: String,
    /// Indices into [`SelfPairs::links`] of the links checked against it: every link
    /// with collision hulls that is not allowed.
    pub checked: Vec<usize>,
}

impl std::fmt::Debug for CarriedObject {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("CarriedObject")
            .field("describe", &self.describe)
            .field("radius", &self.radius)
            .field("parts", &self.parts.len())
            .field("allowed", &self.allowed)
            .field("checked", &self.checked.len())
            .finish()
    }
}

/// The object's shape: its hull, a mesh's triangles (object frame) and its surface for
/// drawing, from `[object]` or else the synthesis object (`synthesized`: its file and
/// surface).
type Shape = (String, ConvexHull, Option<TriMesh>, ObjectSurface);

fn hull_shape(ctx: &Ctx, key: &str, points: &[[f64; 3]], describe: String) -> Result<Shape> {
    let hull = ConvexHull::from_points(points).map_err(|m| ctx.err(key, m))?;
    let surface = (
        hull.vertices.iter().map(|v| [v.x, v.y, v.z]).collect(),
        hull.triangles.clone(),
    );
    Ok((describe, hull, None, surface))
}

/// A mesh (`triangles` not empty) or a cloud's points as the object.
fn surface_shape(ctx: &Ctx, key: &str, surface: ObjectSurface, describe: String) -> Result<Shape> {
    let hull = ConvexHull::from_points(&surface.0)
        .map_err(|m| ctx.err(key, format!("{describe}: {m}")))?;
    let mesh = (!surface.1.is_empty()).then(|| TriMesh {
        vertices: surface.0.clone(),
        triangles: surface.1.clone(),
    });
    Ok((describe, hull, mesh, surface))
}

fn read_shape(
    ctx: &Ctx,
    o: &ObjectSpec,
    resolve: &dyn Fn(&str) -> PathBuf,
    synthesized: Option<(&str, &ObjectSurface)>,
) -> Result<Option<Shape>> {
    let given = [
        o.box_.is_some(),
        o.hull.is_some(),
        o.mesh.is_some(),
        o.cloud.is_some(),
    ];
    if given.iter().filter(|g| **g).count() > 1 {
        return Err(ctx.err("object", "give one of box, hull, mesh or cloud"));
    }
    if o.scale.is_some() && o.mesh.is_none() && o.cloud.is_none() {
        return Err(ctx.err("object.scale", "scale is for a mesh or a cloud"));
    }
    if let Some(b) = &o.box_ {
        let world_from_box = super::build_obstacles::checked_box(ctx, "object", b)?;
        let h = b.size.map(|s| s / 2.0);
        let corners: Vec<[f64; 3]> = (0..8)
            .map(|i| {
                let c = Vector3::new(
                    if i & 1 == 0 { -h[0] } else { h[0] },
                    if i & 2 == 0 { -h[1] } else { h[1] },
                    if i & 4 == 0 { -h[2] } else { h[2] },
                );
                let p = world_from_box * nalgebra::Point3::from(c);
                [p.x, p.y, p.z]
            })
            .collect();
        let describe = format!(
            "box {:.3} x {:.3} x {:.3} m",
            b.size[0], b.size[1], b.size[2]
        );
        return hull_shape(ctx, "object.box", &corners, describe).map(Some);
    }
    if let Some(pts) = &o.hull {
        for (k, p) in pts.iter().enumerate() {
            ctx.finite(&format!("object.hull[{k}]"), p)?;
            crate::robot::check_coordinates(p)
                .map_err(|m| ctx.err(format!("object.hull[{k}]"), m))?;
        }
        let describe = format!("hull of {} points", pts.len());
        return hull_shape(ctx, "object.hull", pts, describe).map(Some);
    }
    for (key, file, mesh) in [
        ("object.mesh", &o.mesh, true),
        ("object.cloud", &o.cloud, false),
    ] {
        let Some(file) = file else { continue };
        let path = resolve(file);
        let object = GraspObject::load(&path, o.scale.unwrap_or(1.0))
            .map_err(|e| ctx.err(key, e.to_string()))?;
        let surface: ObjectSurface = match (&object, mesh) {
            (GraspObject::Mesh(m), true) => {
                let (v, t) = m.surface();
                (v.iter().map(|p| [p.x, p.y, p.z]).collect(), t.to_vec())
            }
            (GraspObject::Mesh(m), false) => (
                m.surface().0.iter().map(|p| [p.x, p.y, p.z]).collect(),
                Vec::new(),
            ),
            (GraspObject::Cloud(_), true) => {
                return Err(ctx.err(
                    key,
                    format!(
                        "'{}' has points but no triangles: give it as cloud = \"{file}\"",
                        path.display()
                    ),
                ));
            }
            (GraspObject::Cloud(c), false) => (
                c.points.iter().map(|p| [p.x, p.y, p.z]).collect(),
                Vec::new(),
            ),
        };
        let describe = if mesh {
            format!("mesh '{}' ({} triangles)", path.display(), surface.1.len())
        } else {
            format!(
                "cloud '{}' ({} points, as their convex hull)",
                path.display(),
                surface.0.len()
            )
        };
        return surface_shape(ctx, key, surface, describe).map(Some);
    }
    match synthesized {
        Some((file, s)) => {
            let describe = match s.1.len() {
                0 => format!("the grasp_synthesis cloud '{file}' (as its convex hull)"),
                n => format!("the grasp_synthesis mesh '{file}' ({n} triangles)"),
            };
            surface_shape(ctx, "grasp_synthesis.object", s.clone(), describe).map(Some)
        }
        None => Ok(None),
    }
}

/// What [`carried_object`] reads besides the spec.
pub(in crate::scene) struct CarriedInputs<'a> {
    /// The synthesis object's file and surface, when grasps were made from it.
    pub synthesized: Option<(&'a str, &'a ObjectSurface)>,
    pub chain: &'a Chain,
    /// The gripper's (or the SRDF end effector's) hand link.
    pub hand: Option<&'a str>,
    /// The SRDF's end-effector links.
    pub end_effector_links: &'a [String],
    pub self_pairs: &'a SelfPairs,
}

/// The carried object (`None` when the scene has none, or `check = false`) and its
/// surface for drawing; a size far from any a hand holds is a warning.
pub(in crate::scene) fn carried_object(
    ctx: &Ctx,
    spec: &SceneSpec,
    resolve: &dyn Fn(&str) -> PathBuf,
    inputs: &CarriedInputs,
    warnings: &mut Vec<String>,
) -> Result<(Option<CarriedObject>, Option<ObjectSurface>)> {
    let empty = ObjectSpec::default();
    let o = spec.object.as_ref().unwrap_or(&empty);
    let Some((describe, hull, mesh, surface)) = read_shape(ctx, o, resolve, inputs.synthesized)?
    else {
        if o.check == Some(true) {
            return Err(ctx.err(
                "object",
                "no object to check: give box, hull, mesh or cloud (or [grasp_synthesis])",
            ));
        }
        return Ok((None, None));
    };
    if o.check == Some(false) {
        return Ok((None, Some(surface)));
    }
    let (allowed, allowed_from) = allowed_links(ctx, &spec.allowed_contacts, inputs)?;
    let chain = inputs.chain;
    let checked = inputs
        .self_pairs
        .links
        .iter()
        .enumerate()
        .filter(|(_, l)| !allowed.contains(&chain.links[l.link].name))
        .map(|(i, _)| i)
        .collect();
    let (centre, radius) = ball_of(&hull.vertices);
    let (lo, hi) = crate::geometry::bounds(&hull.vertices);
    // nothing a hand carries is more than a few metres long
    let what = format!("the carried {describe}");
    warnings.extend(super::exact_meshes::size_hint(&what, (hi - lo).max(), 3.0));
    let parts = mesh.map(|m| mesh_parts(&m)).unwrap_or_default();
    Ok((
        Some(CarriedObject {
            describe,
            hull,
            centre,
            radius,
            parts,
            allowed,
            allowed_from,
            checked,
        }),
        Some(surface),
    ))
}

/// The links that may touch the object: those `[[allowed_contacts]] obstacle =
/// "object"` lists, else the hand (the gripper's or the SRDF's, else the link that
/// holds the tip) with every link below it, and the SRDF's end-effector links.
fn allowed_links(
    ctx: &Ctx,
    list: &[spec::AllowedContactSpec],
    inputs: &CarriedInputs,
) -> Result<(Vec<String>, String)> {
    let chain = inputs.chain;
    let mut named = Vec::new();
    for (i, a) in list.iter().enumerate() {
        if a.obstacle == OBJECT_NAME {
            let key = format!("allowed_contacts[{i}]");
            if a.links.is_empty() {
                return Err(ctx.err(format!("{key}.links"), "name at least one link"));
            }
            super::build_contacts::known_links(ctx, &key, &a.links, chain)?;
            named.extend(a.links.iter().cloned());
        }
    }
    if !named.is_empty() {
        named.sort();
        named.dedup();
        return Ok((named, "[[allowed_contacts]] obstacle = \"object\"".into()));
    }
    let below = |root: usize| -> Vec<usize> {
        (0..chain.links.len())
            .filter(|&i| {
                let mut p = Some(i);
                while let Some(j) = p {
                    if j == root {
                        return true;
                    }
                    p = chain.links[j].parent;
                }
                false
            })
            .collect()
    };
    // the hand, or the nearest link with geometry at or above the tip
    let hand = inputs.hand.and_then(|h| chain.link_index(h)).or_else(|| {
        let mut p = Some(chain.tip_index());
        while let Some(j) = p {
            if !chain.links[j].hulls.is_empty() {
                return Some(j);
            }
            p = chain.links[j].parent;
        }
        None
    });
    let mut links: Vec<usize> = hand.map(below).unwrap_or_default();
    let mut from = match hand {
        Some(h) => format!("the hand '{}' and the links below it", chain.links[h].name),
        None => "none".to_string(),
    };
    let ee: Vec<usize> = inputs
        .end_effector_links
        .iter()
        .filter_map(|l| chain.link_index(l))
        .flat_map(below)
        .collect();
    if !ee.is_empty() {
        from.push_str(", and the SRDF's end-effector links");
        links.extend(ee);
    }
    let mut names: Vec<String> = links.iter().map(|&i| chain.links[i].name.clone()).collect();
    names.sort();
    names.dedup();
    Ok((names, from))
}

impl super::Scene {
    /// `world_from_object` at every step of a motion along `traj` (world from object per
    /// sample): the first sample through the approach, the trajectory, the last sample
    /// through the retreat.
    pub fn object_path(&self, traj: &[Pose]) -> Vec<Pose> {
        let (Some(first), Some(last)) = (traj.first(), traj.last()) else {
            return Vec::new();
        };
        let mut out = Vec::with_capacity(self.steps(traj.len()));
        out.extend(std::iter::repeat_n(
            *first,
            self.approach.map_or(0, |a| a.samples),
        ));
        out.extend_from_slice(traj);
        out.extend(std::iter::repeat_n(
            *last,
            self.retreat.map_or(0, |r| r.samples),
        ));
        out
    }
}

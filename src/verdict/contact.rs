//! One link against one obstacle, as the narrow phase decides it: the link's hulls
//! against the obstacle's polytope, and for a piece of a mesh, then the mesh itself.

use super::obstacle_shapes;
use crate::error::{Error, Result};
use crate::geometry::{ContactWitness, ObstacleShape, contact_witness, hull_intersects};
use crate::scene::Scene;

/// Per obstacle of `scene`, where the scene put it: the exact mesh it is a piece of.
pub(super) fn scene_piece_meshes(scene: &Scene) -> Vec<Option<usize>> {
    let mut out = vec![None; scene.obstacles.len()];
    for (m, e) in scene.exact_meshes.iter().enumerate() {
        for &i in &e.pieces {
            if let Some(x) = out.get_mut(i) {
                *x = Some(m);
            }
        }
    }
    out
}

/// Per obstacle at `planes` (world frame): the exact mesh of `scene` it is a piece of,
/// where its planes are the scene's own (a piece moved by a live frame is decided on
/// the piece).
pub(super) fn piece_meshes(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Vec<Option<usize>> {
    let mut out = scene_piece_meshes(scene);
    out.resize(planes.len(), None);
    for (i, m) in out.iter_mut().enumerate() {
        if scene.obstacles.get(i).is_none_or(|o| o.planes != planes[i]) {
            *m = None;
        }
    }
    out
}

/// Does `hull` at `world_from_hull` touch obstacle `i` (`shape`)? The piece first; for a
/// piece of a mesh (`mesh`), then the mesh itself: a hull that crosses its surface, or
/// lies inside a closed one (one vertex tells, once the surface is not crossed).
pub(super) fn hull_touches(
    scene: &Scene,
    hull: &crate::geometry::ConvexHull,
    world_from_hull: &crate::robot::Pose,
    shape: &ObstacleShape,
    mesh: Option<usize>,
) -> bool {
    if !hull_intersects(hull, world_from_hull, shape) {
        return false;
    }
    let Some(e) = mesh.and_then(|m| scene.exact_meshes.get(m)) else {
        return true;
    };
    if e.parts
        .iter()
        .any(|p| p.mesh.hull_collides_surface(hull, world_from_hull))
    {
        return true;
    }
    // crossing no surface, the hull is wholly inside or wholly outside each part
    let Some(v) = hull.vertices.first() else {
        return false;
    };
    let v = (world_from_hull * nalgebra::Point3::from(*v)).coords;
    e.parts.iter().any(|p| p.closed && p.mesh.contains(&v))
}

/// Whether link `l`'s hulls (the link at `world_from_link`) touch `shape` (obstacle
/// `i`, a piece of exact mesh `mesh` or not): `Some` with a point of them inside it
/// when one is found ([`contact_witness`]; never for a mesh's piece, whose inside is
/// not the mesh's), `None` when apart.
pub(super) fn link_contact(
    scene: &Scene,
    l: &crate::robot::LinkFrame,
    world_from_link: &crate::robot::Pose,
    shape: &ObstacleShape,
    mesh: Option<usize>,
) -> Option<Option<ContactWitness>> {
    l.hulls
        .iter()
        .any(|h| hull_touches(scene, &h.hull, world_from_link, shape, mesh))
        .then(|| {
            mesh.is_none()
                .then(|| {
                    l.hulls
                        .iter()
                        .find_map(|h| contact_witness(&h.hull, world_from_link, shape))
                })
                .flatten()
        })
}

/// The scene's obstacles made ready for asking, many times over, which of them a link
/// at some pose touches (the polytopes built once; see [`link_touches`]).
pub struct LinkProbe<'a> {
    scene: &'a Scene,
    shapes: Vec<ObstacleShape>,
    meshes: Vec<Option<usize>>,
}

impl<'a> LinkProbe<'a> {
    /// The obstacles of `scene` where the scene puts them.
    pub fn new(scene: &'a Scene) -> Result<Self> {
        let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
        Ok(Self {
            scene,
            shapes: obstacle_shapes(scene, &planes)?,
            meshes: piece_meshes(scene, &planes),
        })
    }

    /// The first obstacle (its name) that link `link` touches at `world_from_link`, as
    /// [`link_touches`] decides it.
    pub fn touches(
        &self,
        link: &str,
        world_from_link: &crate::robot::Pose,
    ) -> Result<Option<String>> {
        let scene = self.scene;
        let l = scene
            .chain
            .link_index(link)
            .map(|i| &scene.chain.links[i])
            .ok_or_else(|| {
                Error::Invalid(format!("no link '{link}' on or attached to the chain"))
            })?;
        if l.hulls.is_empty() {
            return Err(Error::Invalid(format!(
                "link '{link}' has no collision hulls"
            )));
        }
        Ok(scene
            .obstacles
            .iter()
            .zip(&self.shapes)
            .enumerate()
            .find(|(i, (_, shape))| {
                link_contact(scene, l, world_from_link, shape, self.meshes[*i]).is_some()
            })
            .map(|(_, (o, _))| o.name.clone()))
    }
}

/// The first obstacle (its name) that link `link` of the robot touches, placed at
/// `world_from_link`, decided as the narrow phase decides a step: on the link's hulls
/// against each obstacle's polytope, and for a mesh's piece against the mesh itself.
/// Allowed contacts are not consulted. `None`: it touches none. An error for a link
/// not on the chain or without hulls. To ask many poses, build a [`LinkProbe`] once.
pub fn link_touches(
    scene: &Scene,
    link: &str,
    world_from_link: &crate::robot::Pose,
) -> Result<Option<String>> {
    LinkProbe::new(scene)?.touches(link, world_from_link)
}

/// The links that no joint moves (fixed to the base: the same pose for every grasp)
/// touching an obstacle at `planes` (world frame, one list per obstacle), allowed
/// contacts excepted: one sentence per (link, obstacle), decided as the narrow phase
/// decides a step. Every grasp's motion collides there, so a sweep says it once.
pub fn fixed_links_in_contact(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Result<Vec<String>> {
    let fixed: Vec<&crate::robot::LinkFrame> = scene
        .chain
        .links
        .iter()
        .filter(|l| l.moving.is_none() && !l.hulls.is_empty())
        .collect();
    if fixed.is_empty() || scene.obstacles.is_empty() {
        return Ok(Vec::new());
    }
    let shapes = super::obstacle_shapes(scene, planes)?;
    let meshes = piece_meshes(scene, planes);
    let mut out = Vec::new();
    for l in fixed {
        let world_from_link = scene.world_from_base * l.moving_from_link;
        for (i, (o, shape)) in scene.obstacles.iter().zip(&shapes).enumerate() {
            let allowed = scene.allowed_contacts.iter().any(|(name, links)| {
                (name == &o.name || name == &o.group) && links.iter().any(|x| x == &l.name)
            });
            if !allowed && link_contact(scene, l, &world_from_link, shape, meshes[i]).is_some() {
                out.push(format!(
                    "link '{}' is fixed to the base (no joint moves it: the same pose for every grasp) and touches obstacle '{}': every grasp's motion collides there; if the contact is meant, list it as [[allowed_contacts]] links = [\"{}\"] obstacle = \"{}\"",
                    l.name, o.name, l.name, o.group
                ));
            }
        }
    }
    Ok(out)
}

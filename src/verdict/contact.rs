//! One link against one obstacle, as the narrow phase decides it: the link's hulls
//! against the obstacle's polytope, and for a piece of a mesh, then the mesh itself.

use crate::geometry::{ContactWitness, ObstacleShape, contact_witness, hull_intersects};
use crate::scene::Scene;

/// What a piece of an obstacle is decided on once its polytope is touched: the exact
/// mesh it is a piece of, or the cloud (as balls) it is a box of; indices into the
/// scene's `exact_meshes` and `exact_clouds`.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(super) enum Exact {
    Mesh(usize),
    Cloud(usize),
}

/// Per obstacle of `scene`, where the scene put it: what it is a piece of.
pub(super) fn scene_piece_meshes(scene: &Scene) -> Vec<Option<Exact>> {
    let mut out = vec![None; scene.obstacles.len()];
    let meshes = scene.exact_meshes.iter().enumerate();
    let meshes = meshes.flat_map(|(m, e)| e.pieces.iter().map(move |&i| (i, Exact::Mesh(m))));
    let clouds = scene.exact_clouds.iter().enumerate();
    let clouds = clouds.flat_map(|(c, e)| e.pieces.iter().map(move |&i| (i, Exact::Cloud(c))));
    for (i, x) in meshes.chain(clouds) {
        if let Some(o) = out.get_mut(i) {
            *o = Some(x);
        }
    }
    out
}

/// Per obstacle at `planes` (world frame): the exact mesh or cloud of `scene` it is a
/// piece of, where its planes are the scene's own (a piece moved by a live frame is
/// decided on the piece).
pub(super) fn piece_meshes(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Vec<Option<Exact>> {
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
/// piece of a cloud (`exact`), then the cloud's balls; for a piece of a mesh, then the
/// mesh itself: a hull that crosses its surface, or lies inside a closed one (one
/// vertex tells, once the surface is not crossed).
pub(super) fn hull_touches(
    scene: &Scene,
    hull: &crate::geometry::ConvexHull,
    world_from_hull: &crate::robot::Pose,
    shape: &ObstacleShape,
    exact: Option<Exact>,
) -> bool {
    if !hull_intersects(hull, world_from_hull, shape) {
        return false;
    }
    let e = match exact {
        None => return true,
        Some(Exact::Cloud(c)) => {
            return scene
                .exact_clouds
                .get(c)
                .is_none_or(|c| c.balls.hull_touches(hull, world_from_hull));
        }
        Some(Exact::Mesh(m)) => match scene.exact_meshes.get(m) {
            Some(e) => e,
            None => return true,
        },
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
/// `i`, a piece of an exact mesh or cloud (`mesh`) or not): `Some` with a point of them
/// inside it when one is found ([`contact_witness`]; never for a piece, whose inside is
/// not the mesh's or the cloud's), `None` when apart.
pub(super) fn link_contact(
    scene: &Scene,
    l: &crate::robot::LinkFrame,
    world_from_link: &crate::robot::Pose,
    shape: &ObstacleShape,
    mesh: Option<Exact>,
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

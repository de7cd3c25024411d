//! The scene's obstacles placed at some planes, made ready for the exact checks that
//! do not depend on a grasp's row: the polytopes are built once and asked many times
//! (a link at some pose, the hand at each grasp, the carried object along the
//! trajectory, the links fixed to the base).

use super::contact::{Exact, hull_touches, link_contact, piece_meshes};
use super::obstacle_shapes;
use crate::error::{Error, Result};
use crate::geometry::ObstacleShape;
use crate::math::Pose;
use crate::scene::Scene;

/// Extra opening (m) the hand is checked with at a grasp beyond the grasp's width,
/// both sides together: the fingers arrive open a little wider than the object. The
/// generators test the open hand at the same opening.
pub const HAND_CLEARANCE: f64 = crate::grasp::OPEN_MARGIN;

/// The obstacles of a scene at some planes (world frame): each one's polytope, and the
/// exact mesh it is a piece of where it is where the scene put it.
pub struct ObstaclesAt<'a> {
    pub(super) scene: &'a Scene,
    pub(super) shapes: Vec<ObstacleShape>,
    pub(super) meshes: Vec<Option<Exact>>,
}

impl<'a> ObstaclesAt<'a> {
    /// `scene`'s obstacles at `planes` (world frame, one list per obstacle); an error
    /// for planes the narrow phase cannot take.
    pub fn new(scene: &'a Scene, planes: &[Vec<[f64; 4]>]) -> Result<Self> {
        Ok(Self {
            scene,
            shapes: obstacle_shapes(scene, planes)?,
            meshes: piece_meshes(scene, planes),
        })
    }

    /// The obstacles of `scene` where the scene puts them.
    pub fn of_scene(scene: &'a Scene) -> Result<Self> {
        let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
        Self::new(scene, &planes)
    }

    /// Is `link` allowed to touch obstacle `i` (by its name or its group's)?
    fn allowed(&self, i: usize, link: &str) -> bool {
        let o = &self.scene.obstacles[i];
        self.scene.allowed_contacts.iter().any(|(name, links)| {
            (name == &o.name || name == &o.group) && links.iter().any(|l| l == link)
        })
    }

    /// The first obstacle (its name) that link `link` touches at `world_from_link`, as
    /// [`link_touches`] decides it.
    pub fn touches(&self, link: &str, world_from_link: &Pose) -> Result<Option<String>> {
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

    /// The hand at grasp `g` (first sample), open to its width plus
    /// [`HAND_CLEARANCE`]: the first of its palm and finger hulls that touches an
    /// obstacle (allowed contacts excepted), as "hand at the grasp: LINK (open to W m)
    /// collides with 'NAME'", or a width beyond the gripper's opening. `None`: free, or
    /// the grasp has no width, or the scene no gripper.
    pub fn hand_at_grasp(&self, g: usize) -> Option<String> {
        let scene = self.scene;
        let gripper = scene.gripper.as_ref()?;
        let width = scene.grasps.get(g).and_then(|g| g.width)?;
        if width > gripper.max_width + 1e-9 {
            // no hand closes on what it cannot open around
            return Some(format!(
                "hand at the grasp: the grasp is {width:.4} m wide, the gripper opens to at most {:.4} m",
                gripper.max_width
            ));
        }
        let open = (width + HAND_CLEARANCE).min(gripper.max_width);
        let world_from_object = scene.trajectory.first()?;
        let world_from_hand =
            world_from_object * scene.grasps[g].object_from_grasp * gripper.hand_from_tcp.inverse();
        for (link, hull, hand_from_hull) in gripper.hand_hulls(open) {
            let world_from_hull = world_from_hand * hand_from_hull;
            for (i, (o, shape)) in scene.obstacles.iter().zip(&self.shapes).enumerate() {
                if !self.allowed(i, link)
                    && hull_touches(scene, hull, &world_from_hull, shape, self.meshes[i])
                {
                    return Some(format!(
                        "hand at the grasp: {link} (open to {open:.4} m) collides with '{}'",
                        o.name
                    ));
                }
            }
        }
        None
    }

    /// The carried object against these obstacles at every sample of `traj`: a
    /// sentence naming the first obstacle it touches and the samples, when it does
    /// (the trajectory itself is then in collision, whatever the grasp). `None`: free,
    /// or no object.
    pub fn object_in_collision(&self, traj: &[Pose]) -> Option<String> {
        let object = self.scene.object.as_ref()?;
        super::object_contact::first_touch(self.scene, object, traj, &self.shapes, &self.meshes)
    }

    /// The links that no joint moves (fixed to the base: the same pose for every grasp)
    /// touching an obstacle, allowed contacts excepted: one sentence per (link,
    /// obstacle), decided as the narrow phase decides a step. Every grasp's motion
    /// collides there, so a sweep says it once.
    pub fn fixed_links_in_contact(&self) -> Vec<String> {
        let scene = self.scene;
        let mut out = Vec::new();
        let fixed = scene.chain.links.iter();
        for l in fixed.filter(|l| l.moving.is_none() && !l.hulls.is_empty()) {
            let world_from_link = scene.world_from_base * l.moving_from_link;
            for (i, (o, shape)) in scene.obstacles.iter().zip(&self.shapes).enumerate() {
                if !self.allowed(i, &l.name)
                    && link_contact(scene, l, &world_from_link, shape, self.meshes[i]).is_some()
                {
                    out.push(format!(
                        "link '{}' is fixed to the base (no joint moves it: the same pose for every grasp) and touches obstacle '{}': every grasp's motion collides there; if the contact is meant, list it as [[allowed_contacts]] links = [\"{}\"] obstacle = \"{}\"",
                        l.name, o.name, l.name, o.group
                    ));
                }
            }
        }
        out
    }
}

/// The first obstacle (its name) that link `link` of the robot touches, placed at
/// `world_from_link`, decided as the narrow phase decides a step: on the link's hulls
/// against each obstacle's polytope, and for a mesh's piece against the mesh itself.
/// Allowed contacts are not consulted. `None`: it touches none. An error for a link
/// not on the chain or without hulls. To ask many poses, build an [`ObstaclesAt`] once.
pub fn link_touches(scene: &Scene, link: &str, world_from_link: &Pose) -> Result<Option<String>> {
    ObstaclesAt::of_scene(scene)?.touches(link, world_from_link)
}

//! The narrow phase of the collision verdict, on the CPU, for the rows the broad phase
//! flags.
//!
//! The cost backend (CPU or GPU) is the broad phase: it flags every (step, body sphere,
//! obstacle) whose sphere touches the obstacle. Here, for each row with a flag (or a
//! sphere within [`NEAR`] of an obstacle) that is its grasp's best IK branch, every
//! flagged (step, link, obstacle) is decided on the link's convex collision hulls
//! against the obstacle polytope (GJK, [`crate::geometry`]), and the row's
//! `colliding_samples` (the samples, i.e. steps, at which some link hull touches some
//! obstacle), `first_collision` and `min_clearance` are replaced by exact ones. A step is decided at its first contact
//! in (body point, obstacle) order, so that contact is the first collision. Once a row
//! is in contact, a later step first asks the [`Witness`] that proved the step before;
//! when it still holds, the step is in contact and is not scanned. `cost` (the paper's
//! `J`) is left as the backend computed it over the spheres.

mod contact;
mod object_contact;
mod placed;
mod self_contact;

pub use object_contact::ObjectPath;
pub use placed::{HAND_CLEARANCE, ObstaclesAt, link_touches};

use contact::{Exact, link_contact};

pub(crate) use object_contact::examine as object_contact_of_row;
pub use self_contact::SelfStats;
pub(crate) use self_contact::{Travel, examine as self_contact_of_row};

use crate::batch::{PackedObstacles, PackedPose, SphereTable};
use crate::cost::{CollisionIndex, RowCost};
use crate::error::{Error, Result};
use crate::geometry::{ContactWitness, ObstacleShape, hull_distance};
use crate::scene::Scene;

/// Rows whose smallest sphere clearance is below this (m) are examined even without a
/// flag, so f32 rounding in a backend cannot hide a touching sphere.
pub const NEAR: f64 = 1e-5;

/// How far (m) a point moved by a packed (f32) frame pose can lie from the same point
/// moved by FK of the row's joints in f64: the poses are within 2e-6 of FK
/// (`tests/pack.rs`; f32 rounding alone is about 1e-7 m), so for a point within a few
/// metres of its frame, 1e-4 m holds it many times over. A hull witness point deeper
/// than this inside an obstacle, by the packed pose, is inside by FK too.
pub const PACKED_POSE_SLACK: f64 = 1e-4;

/// Steps ahead that a row in contact asks for its witness's pose.
const WITNESS_AHEAD: usize = 12;

/// What the narrow phase did.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct NarrowStats {
    /// Rows examined.
    pub rows: usize,
    /// Flagged (step, link, obstacle) triples looked at.
    pub pairs: u64,
    /// Of those, decided on the hulls (quick vertex and face tests, then GJK); the rest
    /// had a sphere centre, which lies inside its hull, inside the obstacle (certain
    /// contact), or a link without hulls.
    pub hull_tests: u64,
    /// Self-collision: (step, link pair)s the link balls and the last distance could
    /// not clear, and hull pairs decided by GJK.
    pub self_ball_tests: u64,
    pub self_pairs: u64,
    pub self_hull_tests: u64,
    /// The carried object: (step, link)s whose balls were asked, those the balls and
    /// the last distance could not clear, and hull pairs decided by GJK.
    pub object_ball_tests: u64,
    pub object_pairs: u64,
    pub object_hull_tests: u64,
    /// Seconds.
    pub seconds: f64,
}

impl NarrowStats {
    /// Count one row's self-collision check.
    pub(crate) fn add_self(&mut self, s: SelfStats) {
        self.self_ball_tests += s.ball_tests;
        self.self_pairs += s.pairs;
        self.self_hull_tests += s.hull_tests;
    }

    /// Count one row's carried-object check.
    pub(crate) fn add_object(&mut self, s: SelfStats) {
        self.object_ball_tests += s.ball_tests;
        self.object_pairs += s.pairs;
        self.object_hull_tests += s.hull_tests;
    }
}

/// The obstacle polytopes for GJK, clipped to a cube around the robot base that holds
/// everything the robot can reach.
pub fn obstacle_shapes(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Result<Vec<ObstacleShape>> {
    let centre = scene.world_from_base.translation.vector;
    let half = scene.chain.reach() + 1.0;
    planes
        .iter()
        .zip(&scene.obstacles)
        .map(|(p, o)| {
            ObstacleShape::from_planes(p, centre, half)
                .map_err(|m| Error::Invalid(format!("obstacle '{}': narrow phase: {m}", o.name)))
        })
        .collect()
}

/// Does the narrow phase examine this row? A flag, or a sphere within [`NEAR`].
pub(crate) fn flagged(c: &RowCost) -> bool {
    c.colliding_samples > 0 || c.min_clearance < NEAR
}

/// What the narrow phase reads for every row of one score, built once.
pub(crate) struct Narrow<'a> {
    scene: &'a Scene,
    packed: &'a PackedObstacles,
    /// The planes exactly as the backends saw them: the packed f32 values, widened.
    wide: Vec<Vec<[f64; 4]>>,
    /// The obstacles' polytopes, and per obstacle the mesh it is a convex piece of,
    /// where the obstacle is where the scene put it (a contact with the piece is then
    /// decided on the mesh).
    obstacles: ObstaclesAt<'a>,
    point_link: Vec<usize>,
    /// Per body point: inside its hull, and its inner ball's radius (m).
    inside_hull: Vec<bool>,
    inner: Vec<f64>,
}

impl<'a> Narrow<'a> {
    /// For `scene`'s obstacles at `planes` (world frame, one list per obstacle), packed
    /// for the backends as `packed`.
    pub(crate) fn new(
        scene: &'a Scene,
        planes: &[Vec<[f64; 4]>],
        packed: &'a PackedObstacles,
    ) -> Result<Self> {
        let points = &scene.body_points.points;
        Ok(Self {
            scene,
            packed,
            wide: crate::cost::reference::widen(packed, 0).planes,
            obstacles: ObstaclesAt::new(scene, planes)?,
            point_link: points
                .iter()
                .map(|p| scene.chain.link_index(&p.link).unwrap_or(usize::MAX))
                .collect(),
            inside_hull: points.iter().map(|p| p.inside_hull).collect(),
            inner: points.iter().map(|p| p.inner_radius).collect(),
        })
    }

    /// The obstacles as this narrow phase decides them, for the checks that do not
    /// depend on a row (the carried object along the trajectory).
    pub(crate) fn obstacles(&self) -> &ObstaclesAt<'a> {
        &self.obstacles
    }

    /// The exact verdict of one row: `row` its packed poses (`steps x frames` of
    /// `table`'s frames), `q` its joints (`steps x dof`).
    pub(crate) fn examine(
        &self,
        table: &SphereTable,
        row: &[PackedPose],
        q: &[f64],
        data: &mut crate::robot::ChainData,
    ) -> RowVerdict {
        Ctx {
            scene: self.scene,
            table,
            wide: &self.wide,
            packed: self.packed,
            shapes: &self.obstacles.shapes,
            point_link: &self.point_link,
            inside_hull: &self.inside_hull,
            inner: &self.inner,
            piece_mesh: &self.obstacles.meshes,
        }
        .examine(row, q, data)
    }

    /// The arm against itself and against the carried object (`path`: its poses; none
    /// when the scene carries none), with what each check did.
    pub(crate) fn arm_contacts(
        &self,
        table: &SphereTable,
        row: &[PackedPose],
        q: &[f64],
        data: &mut crate::robot::ChainData,
        path: Option<&ObjectPath>,
    ) -> (ArmContacts, [SelfStats; 2]) {
        let frames = table.frames();
        if frames == 0 {
            return Default::default();
        }
        // the frames' travel, once for both checks
        let travel = Travel::new(row, frames, row.len() / frames);
        let (myself, s) = self_contact::examine(self.scene, frames, row, q, data, &travel);
        let (object, o) = match path {
            Some(p) => object_contact::examine(self.scene, frames, row, q, data, p, &travel),
            None => (None, SelfStats::default()),
        };
        (ArmContacts { myself, object }, [s, o])
    }
}

/// A row's contacts that do not depend on the obstacles: the arm with itself, and
/// with the object it carries.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub(crate) struct ArmContacts {
    pub myself: Option<crate::cost::SelfHit>,
    pub object: Option<crate::cost::ObjectHit>,
}

impl ArmContacts {
    /// Put them on the row's cost.
    pub(crate) fn apply(&self, c: &mut RowCost) {
        c.self_contact = self.myself;
        c.object_contact = self.object;
    }
}

impl NarrowStats {
    /// Count one row's arm checks ([`Narrow::arm_contacts`]).
    pub(crate) fn add_arm(&mut self, [s, o]: [SelfStats; 2]) {
        self.add_self(s);
        self.add_object(o);
    }
}

/// What proved a step of a colliding row in contact, tried first at its next step (a
/// contact usually lasts several steps): when it holds, that step is in contact and
/// the scan is skipped. It is exact, not a guess: it is the same test that found it.
#[derive(Debug, Clone, Copy)]
enum Witness {
    /// Body sphere `j` of frame `f` (its centre inside its link's hull) has its centre
    /// inside obstacle `i`, or the obstacle (a box) within its inner ball.
    Centre { j: usize, f: usize, i: usize },
    /// Link `li`'s hulls touch obstacle `i`; `point`: a point of one of them that last
    /// lay inside the obstacle, tried before the full test.
    Hull {
        li: usize,
        i: usize,
        point: Option<ContactWitness>,
    },
}

impl Witness {
    /// The batch frame whose pose the witness reads: the sphere's, or the one of the
    /// link's moving frame (frame `m + 1` for moving frame `m`, 0 for the base).
    fn frame(&self, scene: &Scene) -> usize {
        match *self {
            Witness::Centre { f, .. } => f,
            Witness::Hull { li, .. } => scene.chain.links[li].moving.map_or(0, |m| m + 1),
        }
    }
}

/// A step's flagged (first body point, obstacle, link, certain sphere and its frame).
type Flagged = (usize, usize, usize, Option<(usize, usize)>);

/// One row's exact verdict.
pub(crate) struct RowVerdict {
    colliding: u64,
    first: Option<CollisionIndex>,
    min_clearance: f64,
    pairs: u64,
    hull_tests: u64,
}

impl RowVerdict {
    /// Step `k` collides, body point `j` with obstacle `i` first.
    fn hit(&mut self, k: usize, j: usize, i: usize) {
        self.colliding += 1;
        self.min_clearance = 0.0;
        if self.first.is_none() {
            self.first = Some(CollisionIndex {
                step: k as u32,
                point: j as u32,
                obstacle: i as u32,
            });
        }
    }

    /// Put it in place of the row's broad-phase verdict, and count it in `stats`.
    pub(crate) fn apply(self, c: &mut RowCost, stats: &mut NarrowStats) {
        c.colliding_samples = self.colliding;
        c.first_collision = self.first;
        c.min_clearance = self.min_clearance;
        stats.rows += 1;
        stats.pairs += self.pairs;
        stats.hull_tests += self.hull_tests;
    }
}

/// A link without collision hulls: its sphere's flag stands.
fn no_hulls(scene: &Scene, li: usize) -> bool {
    scene.chain.links.get(li).is_none_or(|l| l.hulls.is_empty())
}

/// What every row's examination reads.
struct Ctx<'a> {
    scene: &'a Scene,
    table: &'a SphereTable,
    wide: &'a [Vec<[f64; 4]>],
    packed: &'a PackedObstacles,
    shapes: &'a [ObstacleShape],
    point_link: &'a [usize],
    /// Per body point: inside its hull, and its inner ball's radius (m).
    inside_hull: &'a [bool],
    inner: &'a [f64],
    piece_mesh: &'a [Option<Exact>],
}

impl Ctx<'_> {
    /// Does `w` still prove a contact at the step whose frame poses are `poses` and
    /// joints `q`? A hull witness's vertex is updated when another vertex proves it.
    fn witness_holds(
        &self,
        w: &mut Witness,
        poses: &[crate::batch::PackedPose],
        q: &[f64],
        data: &mut crate::robot::ChainData,
    ) -> bool {
        match *w {
            Witness::Centre { j, f, i } => {
                let s = &self.table.spheres[j];
                let c = poses[f].apply([s.x as f64, s.y as f64, s.z as f64]);
                let inside = self.wide[i]
                    .iter()
                    .all(|pl| pl[0] * c[0] + pl[1] * c[1] + pl[2] * c[2] - pl[3] <= 0.0);
                inside
                    || self.shapes[i]
                        .box_distance(c)
                        .is_some_and(|d| d <= self.inner[j])
            }
            Witness::Hull { li, i, point } => {
                let scene = self.scene;
                let l = &scene.chain.links[li];
                // first from the packed pose of the link's frame (no FK): a witness point
                // deeper than those poses can be off holds for certain
                if let Some(p) = point {
                    let f = w.frame(scene);
                    let c = l.moving_from_link * nalgebra::Point3::from(p.link_point);
                    let w = poses[f].apply([c.x, c.y, c.z]);
                    if self.shapes[i].contains_deep(&w.into(), PACKED_POSE_SLACK) {
                        return true;
                    }
                }
                // only the moving frames up to the link's (the same bits as all of them)
                if let Some(m) = l.moving {
                    scene.chain.forward_moving(&q[..=m], data);
                }
                let world_from_link = world_from_link(scene, l, data);
                let shape = &self.shapes[i];
                if point.is_some_and(|p| p.holds(&world_from_link, shape)) {
                    return true;
                }
                match link_contact(scene, l, &world_from_link, shape, self.piece_mesh[i]) {
                    Some(point) => {
                        *w = Witness::Hull { li, i, point };
                        true
                    }
                    None => false,
                }
            }
        }
    }

    /// Link `li` against obstacle `i` at the step of joints `q_k` (posed into `data`
    /// once a step: `posed`): the link in the world, and its contact
    /// ([`link_contact`]).
    fn hull_contact(
        &self,
        (li, i): (usize, usize),
        q_k: &[f64],
        posed: &mut bool,
        data: &mut crate::robot::ChainData,
    ) -> (crate::robot::Pose, Option<Option<ContactWitness>>) {
        if !*posed {
            self.scene.chain.forward_moving(q_k, data);
            *posed = true;
        }
        let l = &self.scene.chain.links[li];
        let world_from_link = world_from_link(self.scene, l, data);
        let contact = link_contact(
            self.scene,
            l,
            &world_from_link,
            &self.shapes[i],
            self.piece_mesh[i],
        );
        (world_from_link, contact)
    }

    fn examine(
        &self,
        row: &[PackedPose],
        q: &[f64],
        data: &mut crate::robot::ChainData,
    ) -> RowVerdict {
        let Ctx {
            scene,
            table,
            wide,
            packed,
            shapes,
            point_link,
            inside_hull,
            inner,
            piece_mesh,
        } = *self;
        let frames = table.frames();
        let steps = row.len() / frames.max(1);
        let n_dof = scene.chain.dof();
        let mut v = RowVerdict {
            colliding: 0,
            first: None,
            min_clearance: f64::INFINITY,
            pairs: 0,
            hull_tests: 0,
        };
        // per step: flagged (first point, obstacle, link, certain) over all obstacles,
        // where `certain` names a flagged sphere (and its frame) whose centre (inside
        // its hull) is inside the obstacle
        let mut flagged: Vec<Flagged> = Vec::new();
        // flagged pairs that do not touch, for the clearance of a row that stays free
        let mut near: Vec<(crate::robot::Pose, usize, usize)> = Vec::new();
        let mut undecided: Vec<[f64; 4]> = Vec::new();
        // the scan's order: a later step, which needs only one certain contact, starts
        // where the last one was found (a contact usually lasts several steps)
        let mut obstacle_order: Vec<usize> = (0..wide.len()).collect();
        let mut frame_order: Vec<usize> = (0..frames).collect();
        let mut witness: Option<Witness> = None;
        let mut bound_world: Vec<[f64; 3]> = vec![[0.0; 3]; frames];
        for k in 0..steps {
            flagged.clear();
            // once the row has its first collision, a later step needs only one contact
            let any_contact = v.first.is_some();
            if any_contact && let Some(w) = witness.as_mut() {
                // the witness's pose a few steps on, asked for now: a step that holds
                // reads one pose, and would otherwise wait for it
                let f = w.frame(scene);
                let ahead =
                    row.as_ptr().wrapping_add((k + WITNESS_AHEAD) * frames + f) as *const f32;
                crate::cost::cpu::prefetch::<1>(ahead);
                crate::cost::cpu::prefetch::<1>(ahead.wrapping_add(11));
                let q_k = &q[k * n_dof..(k + 1) * n_dof];
                if self.witness_holds(w, &row[k * frames..(k + 1) * frames], q_k, data) {
                    v.colliding += 1;
                    continue;
                }
                witness = None;
            }
            // each frame's bound centre in the world, once for every obstacle
            for (f, fr) in table.frames.iter().enumerate() {
                if fr.count > 0 {
                    let b = [fr.bound[0] as f64, fr.bound[1] as f64, fr.bound[2] as f64];
                    bound_world[f] = row[k * frames + f].apply(b);
                }
            }
            'scan: for &i in &obstacle_order {
                let obstacle = &wide[i];
                for &f in &frame_order {
                    let fr = &table.frames[f];
                    if fr.count == 0 {
                        continue;
                    }
                    let pose = &row[k * frames + f];
                    let cw = bound_world[f];
                    let reach = fr.bound[3] as f64 + crate::cost::reference::MARGIN;
                    // a plane the frame's bound clears: no sphere of it touches; planes
                    // it lies inside hold every sphere; the rest are checked per sphere,
                    // moved into the frame
                    // after the row's first collision its clearance is 0 for good: the
                    // first plane the bound clears settles the pair
                    let settled = v.colliding > 0;
                    let culled =
                        classify_planes(obstacle, (cw, reach), &pose.rows, settled, &mut undecided);
                    if culled > f64::NEG_INFINITY {
                        v.min_clearance = v.min_clearance.min(culled);
                        continue;
                    }
                    for j in fr.first as usize..(fr.first + fr.count) as usize {
                        if packed.skips(i, j) {
                            continue;
                        }
                        let s = &table.spheres[j];
                        let (x, y, z, rr) = (s.x as f64, s.y as f64, s.z as f64, s.r as f64);
                        let mut h = 0.0f64;
                        let mut top = f64::NEG_INFINITY;
                        for pl in &undecided {
                            let dh = pl[0] * x + pl[1] * y + pl[2] * z - pl[3] - rr;
                            h += dh.max(0.0);
                            top = top.max(dh);
                        }
                        if h <= 0.0 {
                            // certain: the centre (inside its hull) is inside the
                            // obstacle, or a box lies within the centre's inner ball
                            // (a piece's inside is not its mesh's: no certainty)
                            let centre_in = inside_hull[j]
                                && piece_mesh[i].is_none()
                                && (top + rr <= 0.0
                                    || shapes[i]
                                        .box_distance(pose.apply([x, y, z]))
                                        .is_some_and(|d| d <= inner[j]));
                            let li = point_link[j];
                            let sphere = centre_in.then_some((j, f));
                            match flagged.iter_mut().find(|x| x.1 == i && x.2 == li) {
                                Some(x) => x.3 = x.3.or(sphere),
                                None => flagged.push((j, i, li, sphere)),
                            }
                            if any_contact && centre_in {
                                witness = Some(Witness::Centre { j, f, i });
                                if let Some(p) = obstacle_order.iter().position(|&x| x == i) {
                                    obstacle_order[..=p].rotate_right(1);
                                }
                                if let Some(p) = frame_order.iter().position(|&x| x == f) {
                                    frame_order[..=p].rotate_right(1);
                                }
                                break 'scan;
                            }
                        } else {
                            v.min_clearance = v.min_clearance.min(top.max(0.0));
                        }
                    }
                }
            }
            if flagged.is_empty() {
                continue;
            }
            // in (point, obstacle) order: the first hit is the step's first collision,
            // and the step is decided
            flagged.sort_unstable_by_key(|x| (x.0, x.1));
            // certain contacts first decide the step without GJK; the order among them
            // still gives the first collision
            let certain_first = flagged
                .iter()
                .find(|x| x.3.is_some() || no_hulls(scene, x.2))
                .copied();
            let mut posed = false;
            let mut hit_at: Option<(usize, usize)> = None;
            // a later step with a certain contact is decided: no hull test
            let decided = any_contact && certain_first.is_some();
            let certain_witness = |c: Flagged| c.3.map(|(j, f)| Witness::Centre { j, f, i: c.1 });
            if decided {
                hit_at = certain_first.map(|c| (c.0, c.1));
                witness = certain_first.and_then(certain_witness);
            }
            for &(j, i, li, certain) in flagged.iter().filter(|_| !decided) {
                if let Some(c) = certain_first
                    && (j, i) > (c.0, c.1)
                {
                    hit_at = Some((c.0, c.1));
                    witness = certain_witness(c);
                    break;
                }
                v.pairs += 1;
                let hit = if certain.is_some() || no_hulls(scene, li) {
                    witness = certain.map(|(j, f)| Witness::Centre { j, f, i });
                    true
                } else {
                    v.hull_tests += 1;
                    let q_k = &q[k * n_dof..(k + 1) * n_dof];
                    let (world_from_link, contact) =
                        self.hull_contact((li, i), q_k, &mut posed, data);
                    if contact.is_none() && v.colliding == 0 {
                        near.push((world_from_link, li, i));
                    }
                    if let Some(point) = contact {
                        witness = Some(Witness::Hull { li, i, point });
                    }
                    contact.is_some()
                };
                if hit {
                    hit_at = Some((j, i));
                    break;
                }
            }
            if let Some((j, i)) = hit_at {
                v.hit(k, j, i);
                near.clear();
            }
        }
        if v.colliding == 0 {
            // the exact hull distance where the spheres touched but the hulls did not
            v.min_clearance = v
                .min_clearance
                .min(near_distance(scene, shapes, piece_mesh, &near));
        }
        v
    }
}

/// Each plane of `obstacle` against a frame's bound (world centre, reach): the planes it
/// lies across into `undecided`, moved into the frame (`m`: the frame's pose rows); the
/// largest excess over the planes it clears (`-inf` when none: then no sphere of the
/// frame can be clear of the obstacle by a plane). `settled`: the first plane the
/// bound clears is enough.
fn classify_planes(
    obstacle: &[[f64; 4]],
    (cw, reach): ([f64; 3], f64),
    m: &[[f32; 4]; 3],
    settled: bool,
    undecided: &mut Vec<[f64; 4]>,
) -> f64 {
    let mut culled = f64::NEG_INFINITY;
    undecided.clear();
    for pl in obstacle {
        let sh = pl[0] * cw[0] + pl[1] * cw[1] + pl[2] * cw[2] - pl[3];
        if sh >= reach {
            culled = culled.max(sh - reach);
            if settled {
                break;
            }
        } else if sh > -reach {
            let nl = [0, 1, 2]
                .map(|c| m[0][c] as f64 * pl[0] + m[1][c] as f64 * pl[1] + m[2][c] as f64 * pl[2]);
            let ol =
                pl[3] - (pl[0] * m[0][3] as f64 + pl[1] * m[1][3] as f64 + pl[2] * m[2][3] as f64);
            undecided.push([nl[0], nl[1], nl[2], ol]);
        }
    }
    culled
}

/// Link `l` in the world, from the moving frames in `data` (posed for the step).
fn world_from_link(
    scene: &Scene,
    l: &crate::robot::LinkFrame,
    data: &crate::robot::ChainData,
) -> crate::robot::Pose {
    let base_from_link = match l.moving {
        Some(m) => data.moving[m] * l.moving_from_link,
        None => l.moving_from_link,
    };
    scene.world_from_base * base_from_link
}

/// The least exact hull distance (m) of the (link in the world, link, obstacle) pairs
/// whose spheres touched but whose hulls did not (for a piece of a mesh or a cloud,
/// the distance to the mesh or the cloud's balls).
fn near_distance(
    scene: &Scene,
    shapes: &[ObstacleShape],
    piece_mesh: &[Option<Exact>],
    near: &[(crate::robot::Pose, usize, usize)],
) -> f64 {
    let mut least = f64::INFINITY;
    for (world_from_link, li, i) in near {
        let mesh = |m: usize| scene.exact_meshes.get(m);
        let cloud = |c: usize| scene.exact_clouds.get(c);
        let d = scene.chain.links[*li]
            .hulls
            .iter()
            .map(|h| match piece_mesh[*i] {
                Some(Exact::Mesh(m)) if let Some(e) = mesh(m) => e
                    .parts
                    .iter()
                    .map(|p| p.mesh.hull_distance(&h.hull, world_from_link))
                    .fold(f64::INFINITY, f64::min),
                Some(Exact::Cloud(c)) if let Some(e) = cloud(c) => {
                    e.balls.hull_distance(&h.hull, world_from_link)
                }
                _ => hull_distance(&h.hull, world_from_link, &shapes[*i]),
            })
            .fold(f64::INFINITY, f64::min);
        least = least.min(d);
    }
    least
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::cost::{CostBackend, CostParams};
    use crate::sweep::{Scoring, SweepOptions, best_rows};

    /// The part of a row's cost the narrow phase decides, bit for bit.
    fn verdict(c: &RowCost) -> (u64, Option<CollisionIndex>, u64) {
        (
            c.colliding_samples,
            c.first_collision,
            c.min_clearance.to_bits(),
        )
    }

    #[test]
    fn only_best_branches_are_narrowed_and_theirs_is_the_exact_verdict() {
        // pick_place has four IK branches a grasp and four grasps through the walls:
        // flagged rows that are not their grasp's best branch
        let path =
            std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/pick_place.toml");
        let scene = Scene::load(&path).expect("example scene");
        assert!(scene.branches > 1);
        let opts = SweepOptions {
            scoring: Scoring::Batch,
            ..Default::default()
        };
        let prepared = crate::sweep::prepare(&scene, &opts).expect("prepared");
        let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
        let packed = scene.pack_obstacles(&planes);
        let params = CostParams {
            delta: scene.delta,
            profile: false,
        };
        let broad = crate::cost::cpu::CpuBackend::new()
            .evaluate(prepared.batch.clone(), &packed, &params)
            .expect("scored");
        // every flagged row narrowed, as the narrow phase did before
        let narrow = Narrow::new(&scene, &planes, &packed).expect("narrow phase");
        let mut data = scene.chain.data();
        let mut every = broad.clone();
        let mut every_stats = NarrowStats::default();
        for (r, c) in every.iter_mut().enumerate().filter(|(_, c)| flagged(c)) {
            let batch = &prepared.batch;
            narrow
                .examine(
                    &batch.table,
                    batch.row(r),
                    prepared.row_joints(r),
                    &mut data,
                )
                .apply(c, &mut every_stats);
        }
        let mut costs = broad.clone();
        let stats = crate::sweep::refine_verdicts(&scene, &prepared, &planes, &packed, &mut costs)
            .expect("refined");
        let best = best_rows(scene.grasps.len(), &prepared.rows_index, &costs);
        assert_eq!(
            best,
            best_rows(scene.grasps.len(), &prepared.rows_index, &every)
        );
        for (g, r) in best.iter().enumerate() {
            if let Some(r) = *r {
                assert_eq!(verdict(&costs[r]), verdict(&every[r]), "grasp {g}, row {r}");
            }
        }
        assert!(
            stats.rows < every_stats.rows,
            "{} rows examined against {}",
            stats.rows,
            every_stats.rows
        );
        // a flagged row that is not its grasp's best keeps the broad phase's verdict,
        // and the comparison above would have told it from the exact one
        assert!((0..costs.len()).any(|r| !best.contains(&Some(r))
            && flagged(&broad[r])
            && verdict(&costs[r]) == verdict(&broad[r])
            && verdict(&costs[r]) != verdict(&every[r])));
    }
}

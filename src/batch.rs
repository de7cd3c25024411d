//! The packed f32 layout shared by every cost backend and by the WGSL shaders.
//!
//! Body spheres ride on frames (the robot's base and its moving joint frames). A batch
//! holds, grasp-major, the pose of every frame at every step, `[row][step][frame]` of
//! `world_from_frame` as a row-major 3x4 `[R | t]` (48 bytes, f32, metres); a "row" is
//! one (grasp, IK branch) joint trajectory. The spheres themselves, `[x, y, z, r]` in
//! their frame, are one constant [`SphereTable`], grouped by frame, each frame with a
//! bounding sphere. Obstacles are `[nx, ny, nz, o]` planes (inside: `n . x <= o`) with
//! one range each. The Rust structs mirror the WGSL structs field by field (see
//! `shaders/`), with size asserts here.

use bytemuck::{Pod, Zeroable};

/// A sphere: centre (m, in its frame; world frame once posed) and radius (m). WGSL `vec4<f32>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedPoint {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub r: f32,
}

/// `world_from_frame` as the rows of `[R | t]`. WGSL: three `vec4<f32>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedPose {
    pub rows: [[f32; 4]; 3],
}

impl PackedPose {
    /// The identity pose moved to `t`.
    pub fn translation(t: [f32; 3]) -> Self {
        Self {
            rows: [
                [1.0, 0.0, 0.0, t[0]],
                [0.0, 1.0, 0.0, t[1]],
                [0.0, 0.0, 1.0, t[2]],
            ],
        }
    }

    /// From an f64 pose.
    pub fn from_pose(p: &crate::math::Pose) -> Self {
        let r = p.rotation.matrix();
        let t = p.translation.vector;
        let row = |i: usize| {
            [
                r[(i, 0)] as f32,
                r[(i, 1)] as f32,
                r[(i, 2)] as f32,
                t[i] as f32,
            ]
        };
        Self {
            rows: [row(0), row(1), row(2)],
        }
    }

    /// `R c + t` in f64 from the f32 values (the order every backend uses).
    #[inline(always)]
    pub fn apply(&self, c: [f64; 3]) -> [f64; 3] {
        let m = &self.rows;
        let e = |i: usize| {
            m[i][0] as f64 * c[0] + m[i][1] as f64 * c[1] + m[i][2] as f64 * c[2] + m[i][3] as f64
        };
        [e(0), e(1), e(2)]
    }
}

/// The spheres of one frame, `spheres[first .. first + count]`, and a sphere `bound`
/// (centre in the frame, radius) holding all of them. WGSL `FrameSpheres`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct FrameSpheres {
    pub first: u32,
    pub count: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub bound: [f32; 4],
}

/// One half-space `n . x <= o` with `|n| = 1`. WGSL `vec4<f32>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedPlane {
    pub nx: f32,
    pub ny: f32,
    pub nz: f32,
    pub o: f32,
}

/// The planes of one obstacle: `planes[first .. first + count]`, and its allowed
/// contacts: body point `j` is skipped for this obstacle when bit `j % 32` of
/// `masks[mask + j / 32]` is set (`mask = NO_MASK`: none skipped). WGSL `vec4<u32>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct ObstacleRange {
    pub first: u32,
    pub count: u32,
    pub mask: u32,
    pub _pad: u32,
}

/// `ObstacleRange::mask` of an obstacle that every body point sees.
pub const NO_MASK: u32 = u32::MAX;

/// Frames with at most this many spheres skip the bounding-sphere decisions: each
/// sphere is tested against every plane (its clearance is then its largest excess over
/// all of them). For so few spheres the decisions cost more than they save. WGSL
/// `DIRECT_SPHERES`; every backend uses it alike.
pub const DIRECT_SPHERES: u32 = 12;

const _: () = assert!(std::mem::size_of::<PackedPoint>() == 16);
const _: () = assert!(std::mem::size_of::<PackedPose>() == 48);
const _: () = assert!(std::mem::size_of::<FrameSpheres>() == 32);
const _: () = assert!(std::mem::size_of::<PackedPlane>() == 16);
const _: () = assert!(std::mem::size_of::<ObstacleRange>() == 16);
const _: () = assert!(std::mem::size_of::<ObjectPieces>() == 16);

/// One obstacle made of pieces (a mesh's convex decomposition, a cloud's boxes, the
/// shapes of one URDF link or world-file object): the consecutive obstacle ranges
/// `first .. first + count`. It adds one term per (step, sphere),
/// `1 / (2 min_pieces h + delta)`, over its nearest piece; a one-piece object is an
/// obstacle as the paper has it. `clear_scale` is `1 / m`, `m` the most plane
/// excesses of any of its pieces that can be positive at once (a slab's two planes
/// count once): `h / m` never exceeds a sphere's distance to that piece, so it is the
/// clearance bound of an object of several pieces. WGSL `vec4<u32>` (the scale's bits).
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct ObjectPieces {
    pub first: u32,
    pub count: u32,
    pub clear_scale: f32,
    pub _pad: u32,
}

/// The body spheres in their frames, grouped by frame (sphere `j` is body point `j`).
#[derive(Debug, Clone, PartialEq, Default)]
pub struct SphereTable {
    pub spheres: Vec<PackedPoint>,
    pub frames: Vec<FrameSpheres>,
}

/// A radius (m) rounded up so that the f32 bound holds what the f64 one does.
pub fn round_up_radius(r: f64) -> f32 {
    (r * (1.0 + 1e-6) + 1e-7) as f32
}

/// A bounding sphere `[cx, cy, cz, r]` of spheres: the middle of the centres' box (f32),
/// and the farthest sphere surface from it, rounded up ([`round_up_radius`]); at the
/// origin for none.
pub fn sphere_bound(s: &[PackedPoint]) -> [f32; 4] {
    if s.is_empty() {
        return [0.0, 0.0, 0.0, round_up_radius(0.0)];
    }
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for p in s {
        for (a, v) in [p.x, p.y, p.z].iter().enumerate() {
            lo[a] = lo[a].min(*v as f64);
            hi[a] = hi[a].max(*v as f64);
        }
    }
    let c = [0, 1, 2].map(|a| (0.5 * (lo[a] + hi[a])) as f32);
    let r = s
        .iter()
        .map(|p| centre_distance(p, c) + p.r as f64)
        .fold(0.0f64, f64::max);
    [c[0], c[1], c[2], round_up_radius(r)]
}

/// The distance (m, in f64) from a sphere's centre to the point `c` of its frame.
pub fn centre_distance(p: &PackedPoint, c: [f32; 3]) -> f64 {
    let d = [
        p.x as f64 - c[0] as f64,
        p.y as f64 - c[1] as f64,
        p.z as f64 - c[2] as f64,
    ];
    (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt()
}

impl SphereTable {
    /// Spheres in frames of at most [`DIRECT_SPHERES`] spheres.
    pub fn direct_spheres(&self) -> usize {
        self.frames
            .iter()
            .filter(|f| f.count <= DIRECT_SPHERES)
            .map(|f| f.count as usize)
            .sum()
    }

    /// Frames of more than [`DIRECT_SPHERES`] spheres (whose poses a batch scored again
    /// and again keeps in the CPU kernel's order).
    pub fn clustered_frames(&self) -> usize {
        self.frames
            .iter()
            .filter(|f| f.count > DIRECT_SPHERES)
            .count()
    }

    /// From the spheres of each frame, in frame order; the bounds are computed here
    /// (centre: the middle of the centres' box; radius: the farthest sphere surface,
    /// rounded up so the f32 bound holds every f32 sphere).
    pub fn new(per_frame: &[Vec<PackedPoint>]) -> Self {
        let mut t = SphereTable::default();
        for s in per_frame {
            let first = t.spheres.len() as u32;
            t.spheres.extend_from_slice(s);
            let bound = sphere_bound(s);
            t.frames.push(FrameSpheres {
                first,
                count: s.len() as u32,
                _pad0: 0,
                _pad1: 0,
                bound,
            });
        }
        t
    }

    /// Number of spheres (body points).
    pub fn points(&self) -> usize {
        self.spheres.len()
    }

    /// Number of frames.
    pub fn frames(&self) -> usize {
        self.frames.len()
    }
}

/// A packed batch: frame poses `[row][step][frame]` and the sphere table.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// Rows (grasp, branch trajectories).
    pub rows: usize,
    /// Samples per row (K).
    pub steps: usize,
    /// The spheres, constant over rows and steps.
    pub table: SphereTable,
    /// `rows * steps * table.frames()` poses.
    pub poses: Vec<PackedPose>,
}

impl Batch {
    /// A batch of the given shape with every pose zero. The memory comes zeroed from
    /// the allocator (no pass over it), so a large batch costs one write, when packed.
    pub fn zeros(rows: usize, steps: usize, table: SphereTable) -> Self {
        let floats: Vec<f32> = vec![0.0; rows * steps * table.frames() * 12];
        Self {
            rows,
            steps,
            table,
            poses: bytemuck::allocation::cast_vec(floats),
        }
    }

    /// Spheres already in the world frame, `[row][step][point]`: one frame per point
    /// (a translation), each sphere's radius the one of its first sample (radii are
    /// constant per body point). For tests and synthetic benchmarks.
    pub fn from_world_points(
        rows: usize,
        steps: usize,
        points: usize,
        data: &[PackedPoint],
    ) -> Self {
        let radius = |j: usize| data.get(j).map(|p| p.r).unwrap_or(0.0);
        let per_frame: Vec<Vec<PackedPoint>> = (0..points)
            .map(|j| {
                vec![PackedPoint {
                    x: 0.0,
                    y: 0.0,
                    z: 0.0,
                    r: radius(j),
                }]
            })
            .collect();
        Self {
            rows,
            steps,
            table: SphereTable::new(&per_frame),
            poses: data
                .iter()
                .map(|p| PackedPose::translation([p.x, p.y, p.z]))
                .collect(),
        }
    }

    /// Body points (spheres) per step.
    pub fn points(&self) -> usize {
        self.table.points()
    }

    /// Frames per step.
    pub fn frames(&self) -> usize {
        self.table.frames()
    }

    /// Poses per row.
    pub fn row_len(&self) -> usize {
        self.steps * self.frames()
    }

    /// The poses of one row.
    pub fn row(&self, r: usize) -> &[PackedPose] {
        let n = self.row_len();
        &self.poses[r * n..(r + 1) * n]
    }

    /// Sphere `j` at step `k` of row `r`, in the world (f64 from the f32 values).
    pub fn world_sphere(&self, r: usize, k: usize, j: usize) -> ([f64; 3], f64) {
        let f = self.frame_of(j);
        let pose = &self.poses[(r * self.steps + k) * self.frames() + f];
        let s = &self.table.spheres[j];
        (pose.apply([s.x as f64, s.y as f64, s.z as f64]), s.r as f64)
    }

    /// The frame that carries sphere `j`.
    pub fn frame_of(&self, j: usize) -> usize {
        self.table
            .frames
            .iter()
            .position(|f| (j as u32) >= f.first && (j as u32) < f.first + f.count)
            .unwrap_or(0)
    }
}

/// One obstacle's planes (`[nx, ny, nz, o]`, `n . x <= o` inside) split into slabs and
/// single planes: plane `a` pairs with the first later unpaired plane `b` whose normal is
/// exactly `-n_a` and whose offsets make a slab of width `o_a + o_b >= 0` (a box's
/// opposite faces); returns the pairs `(a, b)` in order of `a`, then the planes left
/// single, in order. Every backend that takes slabs pairs them by this one rule.
pub fn opposite_pairs(planes: &[[f32; 4]]) -> (Vec<(usize, usize)>, Vec<usize>) {
    let mut used = vec![false; planes.len()];
    let (mut pairs, mut singles) = (Vec::new(), Vec::new());
    for (a, p) in planes.iter().enumerate() {
        if used[a] {
            continue;
        }
        used[a] = true;
        let twin = (a + 1..planes.len()).find(|&b| {
            let q = &planes[b];
            !used[b]
                && q[0] == -p[0]
                && q[1] == -p[1]
                && q[2] == -p[2]
                && p[3] as f64 + q[3] as f64 >= 0.0
        });
        match twin {
            Some(b) => {
                used[b] = true;
                pairs.push((a, b));
            }
            None => singles.push(a),
        }
    }
    (pairs, singles)
}

/// Packed obstacles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PackedObstacles {
    pub planes: Vec<PackedPlane>,
    pub ranges: Vec<ObstacleRange>,
    /// Skip bits of the obstacles with allowed contacts (see [`ObstacleRange`]).
    pub masks: Vec<u32>,
    /// The obstacles as objects of consecutive pieces, in order, covering every range
    /// once ([`ObjectPieces`]); [`PackedObstacles::new`] makes each range its own.
    pub objects: Vec<ObjectPieces>,
}

impl PackedObstacles {
    /// Pack plane lists (world frame, unit normals) into f32.
    pub fn new<'a>(obstacles: impl IntoIterator<Item = &'a [[f64; 4]]>) -> Self {
        let mut out = Self::default();
        for planes in obstacles {
            out.ranges.push(ObstacleRange {
                first: out.planes.len() as u32,
                count: planes.len() as u32,
                mask: NO_MASK,
                _pad: 0,
            });
            out.planes.extend(planes.iter().map(|p| PackedPlane {
                nx: p[0] as f32,
                ny: p[1] as f32,
                nz: p[2] as f32,
                o: p[3] as f32,
            }));
        }
        out.objects = (0..out.ranges.len())
            .map(|i| out.object_of_pieces(i, 1))
            .collect();
        out
    }

    /// The object of pieces `first .. first + count`.
    fn object_of_pieces(&self, first: usize, count: usize) -> ObjectPieces {
        let most = (first..first + count)
            .map(|i| {
                let planes: Vec<[f32; 4]> = self
                    .plane_list(i)
                    .iter()
                    .map(|p| [p.nx, p.ny, p.nz, p.o])
                    .collect();
                let (pairs, singles) = opposite_pairs(&planes);
                pairs.len() + singles.len()
            })
            .max()
            .unwrap_or(0)
            .max(1);
        ObjectPieces {
            first: first as u32,
            count: count as u32,
            clear_scale: 1.0 / most as f32,
            _pad: 0,
        }
    }

    /// Group the obstacles into objects: consecutive obstacles with equal `keys` (one
    /// per obstacle) are the pieces of one object, scored by its nearest piece.
    pub fn with_objects<K: PartialEq>(mut self, keys: &[K]) -> Self {
        debug_assert_eq!(keys.len(), self.len());
        let mut objects = Vec::new();
        let mut first = 0;
        for i in 1..=keys.len().min(self.len()) {
            if i == keys.len() || keys[i] != keys[first] {
                objects.push(self.object_of_pieces(first, i - first));
                first = i;
            }
        }
        self.objects = objects;
        self
    }

    /// Does some object have more than one piece?
    pub fn has_pieces(&self) -> bool {
        self.objects.iter().any(|o| o.count > 1)
    }

    /// Skip body points for obstacles: `skip[i]`, when given, holds one flag per body
    /// point (`true`: that point neither collides with obstacle `i` nor adds cost).
    pub fn with_skips(mut self, skip: &[Option<&[bool]>]) -> Self {
        for (r, s) in self.ranges.iter_mut().zip(skip) {
            let Some(s) = s else { continue };
            if !s.iter().any(|b| *b) {
                continue;
            }
            r.mask = self.masks.len() as u32;
            let words = s.len().div_ceil(32);
            self.masks.extend(std::iter::repeat_n(0u32, words));
            for (j, b) in s.iter().enumerate() {
                if *b {
                    self.masks[r.mask as usize + j / 32] |= 1 << (j % 32);
                }
            }
        }
        self
    }

    /// Is body point `j` skipped for obstacle `i`?
    pub fn skips(&self, i: usize, j: usize) -> bool {
        let m = self.ranges[i].mask;
        m != NO_MASK
            && self
                .masks
                .get(m as usize + j / 32)
                .is_some_and(|w| (w >> (j % 32)) & 1 == 1)
    }

    /// Per obstacle, one skip flag per body point (of `points`), or `None` where it
    /// skips none.
    pub fn skip_flags(&self, points: usize) -> Vec<Option<Vec<bool>>> {
        (0..self.len())
            .map(|i| {
                (self.ranges[i].mask != NO_MASK)
                    .then(|| (0..points).map(|j| self.skips(i, j)).collect())
            })
            .collect()
    }

    /// The planes of obstacle `i`.
    pub fn plane_list(&self, i: usize) -> &[PackedPlane] {
        let r = &self.ranges[i];
        &self.planes[r.first as usize..(r.first + r.count) as usize]
    }

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// True when there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
}

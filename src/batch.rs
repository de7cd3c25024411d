//! The packed f32 layout shared by every cost backend and by the WGSL shaders.
//!
//! Body points are grasp-major, `[row][step][point]` of `[x, y, z, r]` (16 bytes, world
//! frame, metres); a "row" is one (grasp, IK branch) joint trajectory. Obstacles are
//! `[nx, ny, nz, o]` planes (inside: `n . x <= o`) with one `[first, count]` range each.
//! The Rust structs mirror the WGSL structs field by field (see `shaders/`), with
//! size asserts here.

use bytemuck::{Pod, Zeroable};

/// One body point sample: position (m, world frame) and radius (m). WGSL `vec4<f32>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct PackedPoint {
    pub x: f32,
    pub y: f32,
    pub z: f32,
    pub r: f32,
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

const _: () = assert!(std::mem::size_of::<PackedPoint>() == 16);
const _: () = assert!(std::mem::size_of::<PackedPlane>() == 16);
const _: () = assert!(std::mem::size_of::<ObstacleRange>() == 16);

/// A packed batch of body-point trajectories, `[row][step][point]`.
#[derive(Debug, Clone, PartialEq)]
pub struct Batch {
    /// Rows (grasp, branch trajectories).
    pub rows: usize,
    /// Samples per row (K).
    pub steps: usize,
    /// Body points per sample (P).
    pub points: usize,
    /// `rows * steps * points` entries.
    pub data: Vec<PackedPoint>,
}

impl Batch {
    /// An all-zero batch of the given shape. The memory comes zeroed from the
    /// allocator (no pass over it), so a large batch costs one write, when packed.
    pub fn zeros(rows: usize, steps: usize, points: usize) -> Self {
        let floats: Vec<f32> = vec![0.0; rows * steps * points * 4];
        Self {
            rows,
            steps,
            points,
            data: bytemuck::allocation::cast_vec(floats),
        }
    }

    /// Entries per row.
    pub fn row_len(&self) -> usize {
        self.steps * self.points
    }

    /// The entries of one row.
    pub fn row(&self, r: usize) -> &[PackedPoint] {
        let n = self.row_len();
        &self.data[r * n..(r + 1) * n]
    }
}

/// Packed obstacles.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct PackedObstacles {
    pub planes: Vec<PackedPlane>,
    pub ranges: Vec<ObstacleRange>,
    /// Skip bits of the obstacles with allowed contacts (see [`ObstacleRange`]).
    pub masks: Vec<u32>,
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
        out
    }

    /// Skip body points for obstacles: `skip[i]`, when given, holds one flag per body
    /// point (`true`: that point neither collides with obstacle `i` nor adds cost).
    pub fn with_skips(mut self, skip: &[Option<Vec<bool>>]) -> Self {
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

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// True when there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
}

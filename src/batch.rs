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

/// The planes of one obstacle: `planes[first .. first + count]`. WGSL `vec2<u32>`.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Eq, Pod, Zeroable)]
pub struct ObstacleRange {
    pub first: u32,
    pub count: u32,
}

const _: () = assert!(std::mem::size_of::<PackedPoint>() == 16);
const _: () = assert!(std::mem::size_of::<PackedPlane>() == 16);
const _: () = assert!(std::mem::size_of::<ObstacleRange>() == 8);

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
}

impl PackedObstacles {
    /// Pack plane lists (world frame, unit normals) into f32.
    pub fn new<'a>(obstacles: impl IntoIterator<Item = &'a [[f64; 4]]>) -> Self {
        let mut out = Self::default();
        for planes in obstacles {
            out.ranges.push(ObstacleRange {
                first: out.planes.len() as u32,
                count: planes.len() as u32,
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

    /// Number of obstacles.
    pub fn len(&self) -> usize {
        self.ranges.len()
    }

    /// True when there are no obstacles.
    pub fn is_empty(&self) -> bool {
        self.ranges.is_empty()
    }
}

//! Rust mirrors of the WGSL structs in `shaders/`, field by field, with size asserts.
//! `tests/shaders.rs` parses every shader with naga and checks these sizes and the
//! field offsets against the WGSL layouts.

use bytemuck::{Pod, Zeroable};

/// WGSL `Params` (uniform), shared by both shaders.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct Params {
    pub segments: u32,
    pub steps: u32,
    pub points: u32,
    pub n_obstacles: u32,
    pub delta: f32,
    pub result_offset: u32,
    pub frames: u32,
    /// 1: `sample_cost` writes every step's cost (the profile), 0: only row totals.
    pub profile: u32,
}

/// WGSL `StepCost`: what `sample_cost` writes per (segment, step) for a profile.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct StepCost {
    pub cost: f32,
    pub colliding: u32,
    pub min_clearance: f32,
    pub first: u32,
}

/// WGSL `RowResult`: what `sample_cost` writes per segment.
#[repr(C)]
#[derive(Debug, Clone, Copy, PartialEq, Pod, Zeroable)]
pub struct RowResult {
    pub cost: f32,
    pub colliding: u32,
    pub min_clearance: f32,
    pub first_step: u32,
    pub first_index: u32,
    pub _pad0: u32,
    pub _pad1: u32,
    pub _pad2: u32,
}

const _: () = assert!(std::mem::size_of::<Params>() == 32);
const _: () = assert!(std::mem::size_of::<StepCost>() == 16);
const _: () = assert!(std::mem::size_of::<RowResult>() == 32);

/// WGSL `NONE`: no collision.
pub const NONE: u32 = u32::MAX;
/// WGSL `NO_DISTANCE`: no obstacle was evaluated (f32::MAX).
pub const NO_DISTANCE: f32 = f32::MAX;

/// The shader sources, embedded at build time.
pub const SAMPLE_COST_WGSL: &str = include_str!("../../../shaders/sample_cost.wgsl");
/// See [`SAMPLE_COST_WGSL`].
pub const TRANSPOSE_POSES_WGSL: &str = include_str!("../../../shaders/transpose_poses.wgsl");

/// The `@workgroup_size` x of a shader's `main` entry point, read with naga, so the
/// constant lives in the WGSL only.
pub fn workgroup_size(wgsl: &str) -> Result<u32, String> {
    let module = naga::front::wgsl::parse_str(wgsl).map_err(|e| e.emit_to_string(wgsl))?;
    module
        .entry_points
        .iter()
        .find(|e| e.name == "main")
        .map(|e| e.workgroup_size[0])
        .ok_or_else(|| "no entry point 'main'".to_string())
}

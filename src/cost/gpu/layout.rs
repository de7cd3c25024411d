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

/// The obstacles as `sample_cost.wgsl` reads them. Per obstacle, its slabs (opposite
/// planes paired by [`crate::batch::opposite_pairs`]) come first, two `vec4<f32>` each:
/// `[nx, ny, nz, m]` and `[w, o1, o2, 0]` for the planes `n . x <= o1` and `-n . x <=
/// o2`, `m = (o1 - o2) / 2`, `w = (o1 + o2) / 2 >= 0` (m; rounded once from f64); then
/// its single planes `[nx, ny, nz, o]`. One range `[first, slabs, singles, mask]` (in
/// vec4s; the mask as in [`crate::batch::ObstacleRange`]) per obstacle.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct GpuObstacles {
    pub planes: Vec<[f32; 4]>,
    pub ranges: Vec<[u32; 4]>,
}

impl GpuObstacles {
    /// From the packed obstacles (every plane kept: a slab holds both of its planes'
    /// offsets).
    pub fn new(o: &crate::batch::PackedObstacles) -> Self {
        let mut out = Self::default();
        for (i, r) in o.ranges.iter().enumerate() {
            let planes: &[[f32; 4]] = bytemuck::cast_slice(o.plane_list(i));
            let (pairs, singles) = crate::batch::opposite_pairs(planes);
            out.ranges.push([
                out.planes.len() as u32,
                pairs.len() as u32,
                singles.len() as u32,
                r.mask,
            ]);
            for (a, b) in pairs {
                let (p, o1, o2) = (planes[a], planes[a][3] as f64, planes[b][3] as f64);
                let (m, w) = (((o1 - o2) / 2.0) as f32, ((o1 + o2) / 2.0) as f32);
                out.planes.push([p[0], p[1], p[2], m]);
                out.planes.push([w, p[3], planes[b][3], 0.0]);
            }
            out.planes.extend(singles.iter().map(|&a| planes[a]));
        }
        out
    }
}

/// WGSL `NONE`: no collision.
pub const NONE: u32 = u32::MAX;
/// WGSL `NO_DISTANCE`: no obstacle was evaluated (f32::MAX).
pub const NO_DISTANCE: f32 = f32::MAX;

/// The shader sources, embedded at build time.
pub const SAMPLE_COST_WGSL: &str = include_str!("../../../shaders/sample_cost.wgsl");
/// See [`SAMPLE_COST_WGSL`].
pub const TRANSPOSE_POSES_WGSL: &str = include_str!("../../../shaders/transpose_poses.wgsl");

/// Loop iterations llvmpipe (Mesa's software rasteriser, under both lavapipe and its
/// GL driver) lets one shader invocation run, all its loops together
/// (`LP_MAX_TGSI_LOOP_ITERATIONS`). Past them it ends the loops silently, so a longer
/// score would come back cut short: the GPU backend refuses it there instead.
pub const LLVMPIPE_LOOP_ITERATIONS: u64 = 65_535;

/// An upper bound on the loop iterations one `sample_cost.wgsl` invocation runs: each
/// loop counted as its trips plus one (the test that ends it), every plane taken as
/// straddled, no sphere skipped. `steps`: steps one invocation takes (`ceil(segment
/// steps / WORKGROUP)`); `frame_counts`: spheres per frame.
pub fn loop_iterations_bound(steps: u64, frame_counts: &[u32], obstacles: &GpuObstacles) -> u64 {
    let n_obs = obstacles.ranges.len() as u64;
    // per (frame, obstacle) without its spheres, and per sphere
    let planes: u64 = obstacles
        .ranges
        .iter()
        .map(|r| (r[1] as u64 + 1) + (r[2] as u64 + 1))
        .sum();
    let per_step: u64 = frame_counts
        .iter()
        .map(|&n| {
            let n = n as u64;
            match n {
                0 => 1,
                _ => 1 + n_obs * (1 + 1 + n) + planes * (1 + n) + 1,
            }
        })
        .sum::<u64>()
        + 1;
    // the step loop, then the reduction's log2(64) + 1
    1 + steps * (1 + per_step) + 7
}

/// The largest uniform table (bytes) [`sample_cost_uniform_wgsl`] asks for: 64 KiB, the
/// uniform binding every desktop GPU and lavapipe allow.
pub const UNIFORM_TABLE_BYTES: u64 = 64 * 1024;

/// `sample_cost.wgsl` with the tables every invocation of a workgroup reads at the same
/// address (planes, obstacle ranges, spheres, frame spheres) in uniform buffers instead
/// of storage buffers: `vec4s` entries of 16 B each (the frame spheres, 32 B each,
/// `vec4s / 2`). A GPU serves such reads from its constant cache, broadcast, leaving
/// the load path to the poses. Each binding is the whole fixed table, `vec4s * 16` B.
pub fn sample_cost_uniform_wgsl(vec4s: u32) -> Result<String, String> {
    let frames = vec4s / 2;
    let mut src = SAMPLE_COST_WGSL.to_string();
    for (from, to) in [
        (
            "var<storage, read> planes: array<vec4<f32>>;",
            format!("var<uniform> planes: array<vec4<f32>, {vec4s}>;"),
        ),
        (
            "var<storage, read> ranges: array<vec4<u32>>;",
            format!("var<uniform> ranges: array<vec4<u32>, {vec4s}>;"),
        ),
        (
            "var<storage, read> spheres: array<vec4<f32>>;",
            format!("var<uniform> spheres: array<vec4<f32>, {vec4s}>;"),
        ),
        (
            "var<storage, read> frame_spheres: array<FrameSpheres>;",
            format!("var<uniform> frame_spheres: array<FrameSpheres, {frames}>;"),
        ),
    ] {
        if src.matches(from).count() != 1 {
            return Err(format!("sample_cost.wgsl: no single declaration `{from}`"));
        }
        src = src.replace(from, &to);
    }
    Ok(src)
}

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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::batch::PackedObstacles;

    #[test]
    fn a_boxs_faces_pair_into_slabs_and_other_planes_stay_single() {
        let rot = nalgebra::Rotation3::from_euler_angles(0.3, -0.2, 1.1);
        let cube = crate::scene::box_planes([0.4, -0.1, 0.5], [0.2, 0.3, 0.1], &rot);
        let mut mixed = cube.clone();
        mixed.insert(2, [0.0, 0.0, 1.0, 0.9]); // a lone cap
        // opposite normals but an empty slab (o1 + o2 < 0): two single planes
        let empty = vec![[1.0, 0.0, 0.0, -0.5], [-1.0, 0.0, 0.0, 0.2]];
        let o = PackedObstacles::new([cube.as_slice(), mixed.as_slice(), empty.as_slice()])
            .with_skips(&[None, Some(vec![true, false]), None]);
        let g = GpuObstacles::new(&o);
        assert_eq!(g.ranges[0], [0, 3, 0, crate::batch::NO_MASK]);
        assert_eq!(g.ranges[1], [6, 3, 1, 0]);
        assert_eq!(g.ranges[2], [13, 0, 2, crate::batch::NO_MASK]);
        assert_eq!(g.planes.len(), 15);
        // every slab gives back both planes: its offsets exactly, m + w and w - m to f32
        for (r, planes) in [(g.ranges[0], &cube), (g.ranges[1], &mixed)] {
            let mut seen = Vec::new();
            for k in 0..r[1] as usize {
                let p = g.planes[r[0] as usize + 2 * k];
                let q = g.planes[r[0] as usize + 2 * k + 1];
                assert!(q[0] >= 0.0, "a slab's half width is never negative");
                assert!((p[3] + q[0] - q[1]).abs() < 1e-6 && (q[0] - p[3] - q[2]).abs() < 1e-6);
                seen.push([p[0], p[1], p[2], q[1]]);
                seen.push([-p[0], -p[1], -p[2], q[2]]);
            }
            let first_single = r[0] as usize + 2 * r[1] as usize;
            seen.extend(&g.planes[first_single..first_single + r[2] as usize]);
            let mut want: Vec<[f32; 4]> = planes.iter().map(|p| p.map(|v| v as f32)).collect();
            let key = |p: &[f32; 4]| p.map(f32::to_bits);
            seen.sort_by_key(key);
            want.sort_by_key(key);
            assert_eq!(seen, want);
        }
        assert_eq!(g.planes[14], [-1.0, 0.0, 0.0, 0.2]);
    }

    #[test]
    fn the_loop_bound_counts_every_loop_and_its_last_test() {
        let cube = crate::scene::box_planes([0.0; 3], [0.1; 3], &nalgebra::Rotation3::identity());
        let o = GpuObstacles::new(&PackedObstacles::new([cube.as_slice(), &cube[..1]]));
        // per step: frame loop's end; frame of 0: its iteration; frame of 2 spheres: its
        // iteration, 2 obstacles x (iteration + sphere loop's end + 2 spheres), the
        // planes' loops ((3 + 1) + (0 + 1) and (0 + 1) + (1 + 1)) once per frame and
        // once per sphere, the obstacle loop's end
        let per_step = 1 + 1 + (1 + 2 * (1 + 1 + 2) + (5 + 3) * (1 + 2) + 1);
        assert_eq!(
            loop_iterations_bound(3, &[0, 2], &o),
            1 + 3 * (1 + per_step) + 7
        );
        // 400 spheres in 4 frames against 28 boxes, one step: llvmpipe cut it short
        let boxes: Vec<_> = (0..28).map(|_| cube.clone()).collect();
        let o = GpuObstacles::new(&PackedObstacles::new(boxes.iter().map(|b| b.as_slice())));
        assert!(loop_iterations_bound(1, &[100; 4], &o) > LLVMPIPE_LOOP_ITERATIONS);
        let o = GpuObstacles::new(&PackedObstacles::new(
            boxes[..26].iter().map(|b| b.as_slice()),
        ));
        assert!(loop_iterations_bound(1, &[100; 4], &o) <= LLVMPIPE_LOOP_ITERATIONS);
    }

    #[test]
    fn the_uniform_table_variant_validates_and_keeps_the_storage_ones_layout() {
        let parse = |src: &str| {
            let m = naga::front::wgsl::parse_str(src).map_err(|e| e.emit_to_string(src))?;
            naga::valid::Validator::new(
                naga::valid::ValidationFlags::all(),
                naga::valid::Capabilities::default(),
            )
            .validate(&m)
            .map_err(|e| format!("{e:?}"))?;
            Ok::<_, String>(m)
        };
        let storage = parse(SAMPLE_COST_WGSL).unwrap();
        let uniform = parse(&sample_cost_uniform_wgsl(4096).unwrap()).unwrap();
        let space = |m: &naga::Module, name: &str| {
            let v = m
                .global_variables
                .iter()
                .find(|(_, v)| v.name.as_deref() == Some(name));
            let (_, v) = v.unwrap_or_else(|| panic!("no global {name}"));
            (v.space, v.binding)
        };
        for name in ["planes", "ranges", "spheres", "frame_spheres"] {
            let (s, b) = space(&storage, name);
            let (u, c) = space(&uniform, name);
            assert!(matches!(s, naga::AddressSpace::Storage { .. }), "{name}");
            assert_eq!(u, naga::AddressSpace::Uniform, "{name}");
            assert_eq!(b, c, "{name} keeps its binding");
        }
        for name in ["poses", "masks", "step_costs", "results"] {
            assert_eq!(space(&storage, name), space(&uniform, name), "{name}");
        }
        assert_eq!(
            workgroup_size(&sample_cost_uniform_wgsl(16).unwrap()),
            Ok(64)
        );
    }
}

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
    /// The obstacles this pass evaluates, `obstacles_from .. obstacles_to` of
    /// `n_obstacles`, and its frames, `frames_from .. frames_to` of `frames`: all of
    /// them but on an adapter with a loop limit (see [`score_passes`]).
    pub obstacles_from: u32,
    pub obstacles_to: u32,
    pub frames_from: u32,
    pub frames_to: u32,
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

const _: () = assert!(std::mem::size_of::<Params>() == 48);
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
/// score would come back cut short: the GPU backend splits it into passes over its
/// frames and obstacles that stay within it ([`score_passes`]).
pub const LLVMPIPE_LOOP_ITERATIONS: u64 = 65_535;

/// A `sample_cost.wgsl` invocation's loop iterations, as `base + steps * sum of
/// per_obstacle`: what it runs without obstacles, and what each obstacle adds per step.
/// Each loop is counted as its trips plus one (the test that ends it), every plane taken
/// as straddled, no sphere skipped. `frame_counts`: spheres per frame.
struct LoopCount {
    steps: u64,
    /// Per step without obstacles.
    per_step: u64,
    /// Per obstacle, `2 + n` summed over the frames of `n > 0` spheres: its iteration,
    /// its sphere loop's end and spheres.
    per_obstacle: u64,
    /// Per plane loop trip or end, `1 + n` summed over the same frames: once per frame,
    /// once per sphere.
    per_plane: u64,
}

impl LoopCount {
    fn new(steps: u64, frame_counts: &[u32]) -> Self {
        let live = frame_counts.iter().filter(|&&n| n > 0).map(|&n| n as u64);
        let (mut per_obstacle, mut per_plane) = (0, 0);
        for n in live {
            // an obstacle: its iteration, its sphere loop's end and spheres
            per_obstacle += 1 + 1 + n;
            // a plane (or a plane loop's end): once per frame, once per sphere
            per_plane += 1 + n;
        }
        // per step: the frame loop's end, then per frame its iteration (and, with
        // spheres, the obstacle loop's end)
        let per_step = 1 + frame_counts
            .iter()
            .map(|&n| if n == 0 { 1 } else { 2 })
            .sum::<u64>();
        Self {
            steps,
            per_step,
            per_obstacle,
            per_plane,
        }
    }

    /// What one obstacle of this range (`[first, slabs, singles, mask]`) adds per step.
    fn obstacle(&self, r: &[u32; 4]) -> u64 {
        let planes = (r[1] as u64 + 1) + (r[2] as u64 + 1);
        self.per_obstacle + planes * self.per_plane
    }

    /// The whole invocation, for obstacles adding `per_step_obstacles` per step: the
    /// step loop's end, its steps (each an iteration), then the reduction's log2(64) + 1.
    fn total(&self, per_step_obstacles: u64) -> u64 {
        1 + self.steps * (1 + self.per_step + per_step_obstacles) + 7
    }
}

/// An upper bound on the loop iterations one `sample_cost.wgsl` invocation runs
/// against `ranges` (obstacles as [`GpuObstacles::ranges`]): each loop counted as its
/// trips plus one (the test that ends it), every plane taken as straddled, no sphere
/// skipped. `steps`: steps one invocation takes (`ceil(segment steps / WORKGROUP)`);
/// `frame_counts`: spheres per frame.
pub fn loop_iterations_bound(steps: u64, frame_counts: &[u32], ranges: &[[u32; 4]]) -> u64 {
    let c = LoopCount::new(steps, frame_counts);
    c.total(ranges.iter().map(|r| c.obstacle(r)).sum())
}

/// One pass of a score: the frames and the obstacles its dispatches evaluate (indices
/// into the sphere table's frames and the obstacle ranges).
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Pass {
    pub frames: std::ops::Range<u32>,
    pub obstacles: std::ops::Range<u32>,
}

/// A score no split keeps within the limit: frame `frame`'s spheres against obstacle
/// `obstacle` alone could need `bound` loop iterations per invocation.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Unsplittable {
    pub frame: usize,
    pub obstacle: usize,
    pub bound: u64,
}

/// A score split into passes, each within `limit` loop iterations per invocation
/// ([`loop_iterations_bound`]): the frames in consecutive groups, each as large as
/// still takes the obstacle of most planes alone, then each group's obstacles in
/// consecutive ranges, each as long as fits (greedy). Without a limit, one pass of
/// everything (so a hardware GPU computes as before). Passes' row results combine
/// exactly but for the order of the cost's additions, since every term is one (sphere,
/// obstacle) pair's: sums of costs and colliding pairs, the least clearance, the
/// earliest (step, sphere × obstacles + obstacle), both indexed globally.
pub fn score_passes(
    steps: u64,
    frame_counts: &[u32],
    ranges: &[[u32; 4]],
    limit: Option<u64>,
) -> std::result::Result<Vec<Pass>, Unsplittable> {
    let (n_frames, n_obs) = (frame_counts.len() as u32, ranges.len() as u32);
    let everything = Pass {
        frames: 0..n_frames,
        obstacles: 0..n_obs,
    };
    let Some(limit) = limit else {
        return Ok(vec![everything]);
    };
    // the obstacle that adds most to any frame group: the one of most plane loop trips
    // (a slab is one trip)
    let worst = ranges
        .iter()
        .enumerate()
        .rev() // the first of the most
        .max_by_key(|(_, r)| r[1] as u64 + r[2] as u64)
        .map(|(i, r)| (i, *r));
    let alone = |frames: &[u32]| {
        let c = LoopCount::new(steps, frames);
        c.total(worst.map_or(0, |(_, r)| c.obstacle(&r)))
    };
    let mut groups: Vec<std::ops::Range<u32>> = Vec::new();
    let mut from = 0usize;
    for f in 0..frame_counts.len() {
        let bound = alone(&frame_counts[f..f + 1]);
        if bound > limit {
            return Err(Unsplittable {
                frame: f,
                obstacle: worst.map_or(0, |(i, _)| i),
                bound,
            });
        }
        if alone(&frame_counts[from..f + 1]) > limit {
            groups.push(from as u32..f as u32);
            from = f;
        }
    }
    groups.push(from as u32..n_frames);
    let mut passes = Vec::new();
    for frames in groups {
        let c = LoopCount::new(
            steps,
            &frame_counts[frames.start as usize..frames.end as usize],
        );
        let (mut from, mut sum) = (0u32, 0u64);
        for (i, r) in ranges.iter().enumerate() {
            let add = c.obstacle(r);
            if i as u32 > from && c.total(sum + add) > limit {
                passes.push(Pass {
                    frames: frames.clone(),
                    obstacles: from..i as u32,
                });
                (from, sum) = (i as u32, 0);
            }
            sum += add;
        }
        passes.push(Pass {
            frames,
            obstacles: from..n_obs,
        });
    }
    Ok(passes)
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
            .with_skips(&[None, Some(&[true, false][..]), None]);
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
            loop_iterations_bound(3, &[0, 2], &o.ranges),
            1 + 3 * (1 + per_step) + 7
        );
        // 400 spheres in 4 frames against 28 boxes, one step: llvmpipe cut it short
        let boxes: Vec<_> = (0..28).map(|_| cube.clone()).collect();
        let o = GpuObstacles::new(&PackedObstacles::new(boxes.iter().map(|b| b.as_slice())));
        assert!(loop_iterations_bound(1, &[100; 4], &o.ranges) > LLVMPIPE_LOOP_ITERATIONS);
        assert!(loop_iterations_bound(1, &[100; 4], &o.ranges[..26]) <= LLVMPIPE_LOOP_ITERATIONS);
    }

    /// Every (frame, obstacle) pair in exactly one pass, each pass within the limit.
    fn check_passes(steps: u64, counts: &[u32], ranges: &[[u32; 4]], passes: &[Pass]) {
        let mut seen = vec![0u32; counts.len() * ranges.len()];
        for p in passes {
            let (f, o) = (&p.frames, &p.obstacles);
            let frames = &counts[f.start as usize..f.end as usize];
            let obstacles = &ranges[o.start as usize..o.end as usize];
            assert!(
                loop_iterations_bound(steps, frames, obstacles) <= LLVMPIPE_LOOP_ITERATIONS,
                "{p:?}"
            );
            for fi in f.clone() {
                for oi in o.clone() {
                    seen[fi as usize * ranges.len() + oi as usize] += 1;
                }
            }
        }
        assert!(seen.iter().all(|&n| n == 1), "{passes:?}");
    }

    #[test]
    fn score_passes_cover_every_frame_and_obstacle_pair_once_within_the_limit() {
        let cube = crate::scene::box_planes([0.0; 3], [0.1; 3], &nalgebra::Rotation3::identity());
        let wedge = vec![cube[0], cube[2], cube[4]]; // three single planes
        let shapes: Vec<Vec<[f64; 4]>> = (0..40)
            .map(|i| {
                if i % 3 == 0 {
                    wedge.clone()
                } else {
                    cube.clone()
                }
            })
            .collect();
        let o = GpuObstacles::new(&PackedObstacles::new(shapes.iter().map(|b| b.as_slice())));
        let limit = Some(LLVMPIPE_LOOP_ITERATIONS);
        let all = |frames: u32, obstacles: u32| Pass {
            frames: 0..frames,
            obstacles: 0..obstacles,
        };
        // no limit, or within it: one pass of everything
        assert_eq!(
            score_passes(1, &[100; 4], &o.ranges, None),
            Ok(vec![all(4, 40)])
        );
        assert_eq!(
            score_passes(1, &[10; 2], &o.ranges, limit),
            Ok(vec![all(2, 40)])
        );
        assert_eq!(score_passes(1, &[10; 2], &[], limit), Ok(vec![all(2, 0)]));
        assert_eq!(score_passes(1, &[], &o.ranges, limit), Ok(vec![all(0, 40)]));
        // the obstacles split, all frames together; greedy: the next would not fit
        for steps in [1, 2, 5] {
            let passes = score_passes(steps, &[100; 4], &o.ranges, limit).unwrap();
            assert!(passes.len() > 1, "{steps} steps: {passes:?}");
            check_passes(steps, &[100; 4], &o.ranges, &passes);
            for p in &passes {
                assert_eq!(p.frames, 0..4);
                if p.obstacles.end < 40 {
                    let more = &o.ranges[p.obstacles.start as usize..=p.obstacles.end as usize];
                    assert!(
                        loop_iterations_bound(steps, &[100; 4], more) > LLVMPIPE_LOOP_ITERATIONS
                    );
                }
            }
        }
        // one box against all frames beyond the limit: the frames split too
        let counts = [100, 0, 300, 50, 100];
        assert!(loop_iterations_bound(30, &counts, &o.ranges[1..2]) > LLVMPIPE_LOOP_ITERATIONS);
        let passes = score_passes(30, &counts, &o.ranges, limit).unwrap();
        check_passes(30, &counts, &o.ranges, &passes);
        assert!(
            passes.iter().any(|p| p.frames.len() < counts.len()),
            "{passes:?}"
        );
        // one frame against one obstacle beyond it: which, and its bound
        let counts = [10, 600, 10];
        let alone = loop_iterations_bound(30, &counts[1..2], &o.ranges[1..2]);
        assert!(alone > LLVMPIPE_LOOP_ITERATIONS);
        assert_eq!(
            score_passes(30, &counts, &o.ranges[1..], limit),
            Err(Unsplittable {
                frame: 1,
                obstacle: 0,
                bound: alone
            })
        );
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

//! `bench` (the pipeline): a seeded synthetic Panda scene built in memory, scored by
//! each backend side by side, with live re-scoring and a cost scaling table.

use std::time::Instant;

use serde::Serialize;

use super::cost::{CostBenchRow, random_cost_case, read_bytes, time_backend};
use crate::rng::Rng;
use crate::scene::spec::{
    BoxSpec, GraspSpec, ObstacleSpec, PoseSpec, RobotSpec, SceneSpec, SeedSpec, TrajectorySpec,
};

/// Sizes of the synthetic scene for `bench` (the whole pipeline).
#[derive(Debug, Clone, Serialize)]
pub struct PipelineOptions {
    pub grasps: usize,
    pub samples: usize,
    pub boxes: usize,
    pub seed: u64,
    /// The body spheres' fit tolerance (m); `None`: the scene default.
    pub tolerance: Option<f64>,
    /// Each box given as one object of this many pieces tiling it (1: plain boxes), as
    /// a decomposed mesh or a cloud's merged voxels come; the box's `J` and verdict stay
    /// the same (its nearest piece is the box's face).
    pub pieces: usize,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            grasps: 10_000,
            samples: 100,
            boxes: 10,
            seed: 7,
            tolerance: None,
            pieces: 1,
        }
    }
}

/// A seeded synthetic Panda scene: an object carried 0.3 m across the workspace while
/// turning 0.5 rad, top grasps with random yaw and tilt, `boxes` boxes around the
/// path, the default body spheres (fitted to the Panda's hulls, at `tolerance` when
/// given). `urdf`: the Panda's URDF ([`crate::robot::bundled::panda_urdf`]).
pub fn synthetic_spec(o: &PipelineOptions, urdf: &std::path::Path) -> SceneSpec {
    let mut rng = Rng::new(o.seed);
    let trajectory = TrajectorySpec::waypoints(
        vec![
            PoseSpec::xyz_rpy([0.45, -0.15, 0.25], [0.0; 3]),
            PoseSpec::xyz_rpy([0.5, 0.15, 0.35], [0.0, 0.0, 0.5]),
        ],
        o.samples,
    );
    let robot = RobotSpec::new(urdf.display().to_string(), "panda_link0", "panda_hand_tcp");
    let mut spec = SceneSpec::new(robot, trajectory);
    spec.grasps = (0..o.grasps)
        .map(|g| {
            // TCP pointing down (rotation pi about x), then yaw and a small tilt
            let yaw = rng.uniform(-1.2, 1.2);
            let tilt = rng.uniform(-0.25, 0.25);
            let r = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, yaw)
                * nalgebra::Rotation3::from_euler_angles(std::f64::consts::PI + tilt, 0.0, 0.0);
            let q = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
            let xyz = [
                rng.uniform(-0.04, 0.04),
                rng.uniform(-0.04, 0.04),
                rng.uniform(0.0, 0.04),
            ];
            GraspSpec {
                name: Some(format!("g{g}")),
                pose: PoseSpec::xyz_quat(xyz, [q.i, q.j, q.k, q.w]),
            }
        })
        .collect();
    spec.ik.seed = Some(SeedSpec::Joints(vec![
        0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785,
    ]));
    spec.sampling.check = Some(true);
    spec.body_points.tolerance = o.tolerance;
    spec.obstacles = (0..o.boxes)
        .map(|b| {
            let a = std::f64::consts::TAU * b as f64 / o.boxes.max(1) as f64;
            let (cx, cy) = (0.47 + 0.35 * a.cos(), 0.45 * a.sin());
            let cz = rng.uniform(0.05, 0.6);
            let yaw = rng.uniform(0.0, 1.5);
            let b_ = BoxSpec {
                centre: [cx, cy, cz],
                size: [0.12, 0.12, 0.3],
                rpy: [0.0, 0.0, yaw],
                quat: None,
            };
            ObstacleSpec::boxed(format!("box{b}"), b_)
        })
        .collect();
    spec
}

/// `n = a b c` as three factors, `a <= b <= c`, as near a cube as divisors allow.
fn grid(n: usize) -> [usize; 3] {
    let a = (1..=n)
        .filter(|a| n.is_multiple_of(*a) && a * a * a <= n)
        .max()
        .unwrap_or(1);
    let m = n / a;
    let b = (1..=m)
        .filter(|b| m.is_multiple_of(*b) && b * b <= m)
        .max()
        .unwrap_or(1);
    [a, b, m / b]
}

/// Every box obstacle of `scene` replaced by `pieces` boxes that tile it: its frame cut
/// on a grid (the most cuts along its longest side) at seeded jittered places, the
/// pieces named `box#k` and keeping the box's width for the sampling rule.
fn tile_boxes(scene: &mut crate::scene::Scene, pieces: usize, seed: u64) -> crate::Result<()> {
    if pieces > crate::scene::MAX_OBSTACLES / scene.obstacles.len().max(1) {
        return Err(crate::Error::Invalid(format!(
            "bench: --pieces {pieces}: {} boxes would make more than {} obstacles",
            scene.obstacles.len(),
            crate::scene::MAX_OBSTACLES
        )));
    }
    let mut rng = Rng::new(seed ^ 0x9e37);
    let mut tiled = Vec::new();
    for o in &scene.obstacles {
        // the box's half sizes in its frame, from its opposite faces
        let half: Vec<f64> = (0..3)
            .map(|a| {
                o.local_planes
                    .iter()
                    .filter(|p| p[a] > 0.5)
                    .map(|p| p[3])
                    .fold(0.0, f64::max)
            })
            .collect();
        let mut axes = [0usize, 1, 2];
        axes.sort_by(|x, y| half[*x].total_cmp(&half[*y]));
        let counts = grid(pieces);
        let mut cuts = [Vec::new(), Vec::new(), Vec::new()];
        for (rank, &a) in axes.iter().enumerate() {
            let n = counts[rank];
            let w = 2.0 * half[a] / n as f64;
            cuts[a] = (0..=n)
                .map(|i| {
                    let jitter = if i == 0 || i == n {
                        0.0
                    } else {
                        rng.uniform(-0.2, 0.2) * w
                    };
                    -half[a] + i as f64 * w + jitter
                })
                .collect();
        }
        let mut k = 0;
        for ix in 0..cuts[0].len() - 1 {
            for iy in 0..cuts[1].len() - 1 {
                for iz in 0..cuts[2].len() - 1 {
                    let lo = [cuts[0][ix], cuts[1][iy], cuts[2][iz]];
                    let hi = [cuts[0][ix + 1], cuts[1][iy + 1], cuts[2][iz + 1]];
                    let centre = [0, 1, 2].map(|a| (lo[a] + hi[a]) / 2.0);
                    let size = [0, 1, 2].map(|a| hi[a] - lo[a]);
                    let local_planes =
                        crate::scene::box_planes(centre, size, &nalgebra::Rotation3::identity());
                    tiled.push(crate::scene::Obstacle {
                        name: format!("{}#{k}", o.name),
                        group: o.group.clone(),
                        planes: crate::scene::transform_planes(
                            &local_planes,
                            &o.world_from_obstacle,
                        ),
                        local_planes,
                        world_from_obstacle: o.world_from_obstacle,
                        min_dimension: o.min_dimension,
                        skips: o.skips.clone(),
                    });
                    k += 1;
                }
            }
        }
    }
    scene.obstacles = tiled;
    Ok(())
}

/// The synthetic scene of [`synthetic_spec`] written into `dir` as `scene.toml`, for
/// tools that read files; returns its path.
pub fn write_synthetic_scene(
    dir: &std::path::Path,
    o: &PipelineOptions,
) -> std::io::Result<std::path::PathBuf> {
    let urdf = crate::robot::bundled::panda_urdf().map_err(std::io::Error::other)?;
    let text = toml::to_string(&synthetic_spec(o, &urdf)).map_err(std::io::Error::other)?;
    let path = dir.join("scene.toml");
    std::fs::write(&path, text)?;
    Ok(path)
}

/// One backend's share of `bench`: the same prepared batch scored end to end, then
/// re-scored live against one moving box.
#[derive(Debug, Clone, Serialize)]
pub struct BackendRun {
    pub backend: String,
    pub upload_s: f64,
    pub kernel_s: f64,
    pub readback_s: f64,
    /// The device's own kernel time from GPU timestamps (GPU backends whose adapter
    /// has timestamp queries), beside the host's `kernel_s`.
    pub device_kernel_s: Option<f64>,
    /// GPU backends: the passes over the frames and obstacles a score took (more than 1
    /// where the adapter's loop limit split them).
    pub score_passes: Option<u32>,
    /// The narrow phase on the flagged rows (CPU), its rows and hull tests.
    pub narrow_s: f64,
    pub narrow_rows: usize,
    pub narrow_hull_tests: u64,
    /// The self-collision check's (step, link pair)s past the link balls and the last
    /// distance, and its hull pairs decided by GJK.
    pub narrow_self_ball_tests: u64,
    pub narrow_self_pairs: u64,
    pub narrow_self_hull_tests: u64,
    pub rank_s: f64,
    /// parse + IK + pack + sampling check + upload + kernel + readback + narrow + rank.
    pub end_to_end_s: f64,
    /// Where the backend scores a one-shot sweep group by group (the fast CPU backend,
    /// [`crate::cost::CostBackend::scores_in_groups`]): that sweep end to end, as
    /// `postgrasp sweep` runs it (parse, then IK with each group scored and its flagged
    /// rows decided right after, then rank; no batch of every row's poses).
    pub sweep_in_groups_s: Option<f64>,
    pub grasps_per_s: f64,
    /// Plane evaluations (rows x samples x body points x planes) per second of
    /// `kernel_s`.
    pub plane_evaluations_per_s: f64,
    /// The same batch re-scored against every obstacle once what re-scoring keeps is
    /// built (the CPU backend's kept sphere centres in lane order; as live re-scores):
    /// the kernel on resident body points, its plane evaluations per second and the
    /// bytes it reads.
    pub rescore_kernel_s: f64,
    pub rescore_plane_evaluations_per_s: f64,
    pub rescore_read_bytes: u64,
    /// Live re-scoring against one box (frames/s) and the mean latency per frame (ms).
    pub live_hz: f64,
    pub live_latency_ms: f64,
    /// A live session on the bench scene with one of its boxes moving and the others
    /// kept (frames/s, after the first frame has scored what is kept).
    pub live_one_moving_hz: f64,
    /// Resident bytes the score of `kernel_s` reads ([`read_bytes`]; from the batch,
    /// before anything is kept for re-scoring).
    pub read_bytes: u64,
}

/// What this machine can do at most, measured by `bench` (or told with
/// `--peak-gflops` / `--bandwidth`).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct MachineLimits {
    /// f32 FMA peak on the kernel's instruction set, every thread busy (GFLOP/s).
    pub fma_peak_gflops: f64,
    /// Memory read bandwidth, every thread reading (GB/s).
    pub read_gb_per_s: f64,
    /// Measured here (false: as told).
    pub measured: bool,
}

/// Vector operations a plain kernel spends on one plane evaluation: three FMAs for
/// `n . b - o - r`, a max and an add.
pub const OPS_PER_PLANE: f64 = 5.0;

impl MachineLimits {
    /// Measure both on this machine (about half a second), filling in what is not
    /// told.
    pub fn measure(told_gflops: Option<f64>, told_gbs: Option<f64>) -> Self {
        let isa = crate::cost::cpu::Isa::detect();
        MachineLimits {
            fma_peak_gflops: told_gflops
                .unwrap_or_else(|| crate::cost::cpu::peak::fma_peak_gflops(isa)),
            read_gb_per_s: told_gbs
                .unwrap_or_else(|| crate::cost::cpu::peak::read_bandwidth_gbs(256 << 20)),
            measured: told_gflops.is_none() && told_gbs.is_none(),
        }
    }

    /// The plane evaluations per second a plain kernel would reach at the FMA peak
    /// (one FMA is one lane operation: peak / 2 lane operations per second, over
    /// [`OPS_PER_PLANE`]).
    pub fn plain_plane_peak(&self) -> f64 {
        self.fma_peak_gflops * 1e9 / 2.0 / OPS_PER_PLANE
    }
}

/// `bench` results.
#[derive(Debug, Clone, Serialize)]
pub struct PipelineReport {
    /// The CPU model and the threads rayon uses.
    pub machine: String,
    /// The instruction set the CPU paths ran on, and those this CPU has.
    pub isa: IsaReport,
    pub adapter: Option<crate::cost::gpu::AdapterSummary>,
    /// True when the adapter is software (it then runs on the same CPU cores).
    pub software_adapter: bool,
    pub grasps: usize,
    pub samples: usize,
    pub body_points: usize,
    pub boxes: usize,
    /// Pieces each box was given as (1: plain boxes), and the obstacles (pieces) in all.
    pub pieces_per_box: usize,
    pub obstacles: usize,
    pub feasible: usize,
    /// Shared stages (seconds): parse, ik, pack, sampling.
    pub shared: indexmap::IndexMap<String, f64>,
    pub ik_samples_per_s: f64,
    pub backends: Vec<BackendRun>,
    /// Cost-only scaling over grasps (1 box) and over obstacles (1,000 grasps).
    pub scaling: Vec<CostBenchRow>,
    /// The machine's FMA peak and read bandwidth, for the kernel's share of each.
    pub limits: MachineLimits,
    /// Bytes of frame poses each score reads.
    pub pose_bytes: u64,
}

/// The instruction set in use and the ones this CPU has.
#[derive(Debug, Clone, Serialize)]
pub struct IsaReport {
    /// What IK and the CPU cost kernel ran on (`avx512`, `avx2`, `portable`).
    pub used: &'static str,
    /// Every one this CPU has, widest first.
    pub available: Vec<&'static str>,
}

impl IsaReport {
    /// As [`crate::cost::cpu::Isa::detect`] stands now.
    pub fn now() -> Self {
        use crate::cost::cpu::Isa;
        IsaReport {
            used: Isa::detect().label(),
            available: Isa::all()
                .into_iter()
                .filter(|i| i.available())
                .map(Isa::label)
                .collect(),
        }
    }
}

/// The CPU model (from /proc/cpuinfo) and rayon's threads.
pub fn machine() -> String {
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|t| {
            t.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| std::env::consts::ARCH.to_string());
    format!("{model}, {} threads", rayon::current_num_threads())
}

/// Frames per second of a live session on `scene` (IK again) with its first obstacle
/// moving 1 cm a frame and the others kept: `frames` frames after a first one.
fn live_one_moving(
    scene: &crate::scene::Scene,
    b: &mut dyn crate::cost::CostBackend,
    frames: usize,
) -> crate::Result<f64> {
    let mut live = crate::live::Live::new(scene, b, &crate::sweep::SweepOptions::default())?;
    let start = scene.obstacles[0].world_from_obstacle;
    let frame = |f: usize| {
        let mut p = start;
        p.translation.vector.x += 0.01 * f as f64;
        crate::live::Frame {
            t: f as f64,
            updates: vec![(0, crate::live::ObstacleUpdate::Pose(p))],
        }
    };
    live.frame(b, &frame(0))?;
    let t = Instant::now();
    for f in 1..=frames {
        std::hint::black_box(live.frame(b, &frame(f))?);
    }
    Ok(frames as f64 / t.elapsed().as_secs_f64())
}

/// The whole pipeline on the synthetic scene, shared stages once, then each backend
/// side by side; live re-scoring against one box; and a cost scaling table.
pub fn pipeline_bench(
    o: &PipelineOptions,
    backends: &mut [&mut dyn crate::cost::CostBackend],
    scaling: bool,
    limits: MachineLimits,
) -> crate::Result<PipelineReport> {
    if o.grasps == 0 || o.samples < 2 || o.boxes == 0 {
        return Err(crate::Error::Invalid(format!(
            "bench: --grasps {} --steps {} --boxes {}: need at least 1 grasp, 2 samples and 1 box",
            o.grasps, o.samples, o.boxes
        )));
    }
    let urdf = crate::robot::bundled::panda_urdf()?;
    let spec = synthetic_spec(o, &urdf);
    let t = Instant::now();
    let mut scene =
        crate::scene::Scene::build(&spec, std::path::Path::new("synthetic bench scene"))?;
    if o.pieces > 1 {
        tile_boxes(&mut scene, o.pieces, o.seed)?;
    }
    let parse = t.elapsed().as_secs_f64();
    let prepared = crate::sweep::prepare(&scene, &crate::sweep::SweepOptions::default())?;
    let mut shared = indexmap::IndexMap::new();
    shared.insert("parse".to_string(), parse);
    for k in ["ik", "pack"] {
        shared.insert(
            k.to_string(),
            prepared.timing.get(k).copied().unwrap_or(0.0),
        );
    }
    let shared_s: f64 = shared.values().sum();
    let scene_planes: Vec<Vec<[f64; 4]>> =
        scene.obstacles.iter().map(|o| o.planes.clone()).collect();
    let packed = scene.pack_obstacles(&scene_planes);
    let planes: usize = packed.planes.len();
    let params = crate::cost::CostParams {
        delta: scene.delta,
        profile: false,
    };
    let batch = prepared.batch.clone();
    let evals = (batch.rows * batch.steps * batch.points() * planes) as f64;
    let mut runs = Vec::new();
    for b in backends.iter_mut() {
        b.load(batch.clone())?;
        let upload = b.timing().upload_s;
        b.score(&packed, &params)?; // warm-up (shader compilation, first touch)
        let mut costs = b.score(&packed, &params)?;
        let st = b.timing();
        // what that score read, before anything is kept for re-scoring
        let once_read_bytes = read_bytes(&**b, &batch);
        let t = Instant::now();
        let stats =
            crate::sweep::refine_verdicts(&scene, &prepared, &scene_planes, &packed, &mut costs)?;
        let narrow = t.elapsed().as_secs_f64();
        let t = Instant::now();
        let best = crate::sweep::best_rows(scene.grasps.len(), &prepared.rows_index, &costs);
        std::hint::black_box(crate::sweep::ranking(&best, &costs));
        let rank = t.elapsed().as_secs_f64();
        let end = shared_s + upload + st.kernel_s + st.readback_s + narrow + rank;
        // live: one box crossing the workspace, 20 frames; where the backend holds
        // scores in flight (the GPU), the next frame is submitted before this one is
        // read back and ranked
        let frames = 20;
        let box_at = |f: usize| {
            let x = 0.2 + 0.5 * f as f64 / frames as f64;
            let planes = crate::scene::box_planes(
                [x, 0.0, 0.35],
                [0.12, 0.12, 0.3],
                &nalgebra::Rotation3::identity(),
            );
            crate::batch::PackedObstacles::new([planes.as_slice()])
        };
        let rank_frame = |c: &[crate::cost::RowCost]| {
            let best = crate::sweep::best_rows(scene.grasps.len(), &prepared.rows_index, c);
            std::hint::black_box(crate::sweep::best_grasp(&best, c));
        };
        // a live session builds what re-scoring keeps once, before its first frame
        b.prepare_rescoring()?;
        let t = Instant::now();
        if b.max_in_flight() >= 2 {
            b.submit(&box_at(0), &params)?;
            for f in 0..frames {
                if f + 1 < frames {
                    b.submit(&box_at(f + 1), &params)?;
                }
                rank_frame(&b.finish()?);
            }
        } else {
            for f in 0..frames {
                rank_frame(&b.score(&box_at(f), &params)?);
            }
        }
        let live = t.elapsed().as_secs_f64() / frames as f64;
        // re-scored against every obstacle from what re-scoring keeps: the kernel on
        // resident sphere centres (the fastest of three)
        let mut rescore = f64::INFINITY;
        for _ in 0..3 {
            b.score(&packed, &params)?;
            rescore = rescore.min(b.timing().kernel_s);
        }
        let rescore_read_bytes = read_bytes(&**b, &batch);
        let live_one_moving_hz = live_one_moving(&scene, &mut **b, frames)?;
        let sweep_in_groups_s = match b.scores_in_groups() {
            Some(_) => {
                let r =
                    crate::sweep::run(&scene, &mut **b, &crate::sweep::SweepOptions::default())?;
                Some(parse + r.timing.get("total").copied().unwrap_or(0.0))
            }
            None => None,
        };
        runs.push(BackendRun {
            backend: b.name(),
            upload_s: upload,
            kernel_s: st.kernel_s,
            readback_s: st.readback_s,
            device_kernel_s: st.device_kernel_s,
            score_passes: st.score_passes,
            narrow_s: narrow,
            narrow_rows: stats.rows,
            narrow_hull_tests: stats.hull_tests,
            narrow_self_ball_tests: stats.self_ball_tests,
            narrow_self_pairs: stats.self_pairs,
            narrow_self_hull_tests: stats.self_hull_tests,
            rank_s: rank,
            end_to_end_s: end,
            sweep_in_groups_s,
            grasps_per_s: o.grasps as f64 / end,
            plane_evaluations_per_s: evals / st.kernel_s.max(1e-12),
            rescore_kernel_s: rescore,
            rescore_plane_evaluations_per_s: evals / rescore.max(1e-12),
            rescore_read_bytes,
            live_hz: 1.0 / live,
            live_latency_ms: live * 1e3,
            live_one_moving_hz,
            read_bytes: once_read_bytes,
        });
    }
    let mut rows = Vec::new();
    if scaling {
        let cases: Vec<(usize, usize)> = [1, 100, 10_000, 100_000]
            .iter()
            .map(|g| (*g, 1))
            .chain([10, 100].iter().map(|b| (1_000, *b)))
            .collect();
        for (g, boxes) in cases {
            let (batch, obstacles) =
                random_cost_case(g, o.samples, scene.body_points.len(), boxes, o.seed);
            let batch = std::sync::Arc::new(batch);
            for b in backends.iter_mut() {
                rows.push(time_backend(*b, batch.clone(), &obstacles)?);
            }
        }
    }
    Ok(PipelineReport {
        machine: machine(),
        isa: IsaReport::now(),
        adapter: None,
        software_adapter: false,
        grasps: o.grasps,
        samples: batch.steps,
        body_points: batch.points(),
        boxes: o.boxes,
        pieces_per_box: o.pieces,
        obstacles: scene.obstacles.len(),
        feasible: prepared.rows_index.len(),
        ik_samples_per_s: (o.grasps * batch.steps) as f64 / shared["ik"].max(1e-12),
        shared,
        backends: runs,
        scaling: rows,
        limits,
        pose_bytes: std::mem::size_of_val(batch.poses.as_slice()) as u64,
    })
}

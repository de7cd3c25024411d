//! Benchmarks behind `postgrasp bench`: seeded, reproducible workloads, timed here.

use std::time::Instant;

use rayon::prelude::*;
use serde::Serialize;

use crate::ik::{self, IkData, IkParams};
use crate::rng::Rng;
use crate::robot::Chain;

/// Summary of a set of timings (µs).
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub count: usize,
    pub mean_us: f64,
    pub median_us: f64,
    pub p95_us: f64,
}

fn summarize(mut t: Vec<f64>) -> Timing {
    t.sort_by(|a, b| a.total_cmp(b));
    let n = t.len().max(1);
    Timing {
        count: t.len(),
        mean_us: t.iter().sum::<f64>() / n as f64,
        median_us: t.get(t.len() / 2).copied().unwrap_or(0.0),
        p95_us: t.get((t.len() * 95) / 100).copied().unwrap_or(0.0),
    }
}

/// `bench ik` sizes.
#[derive(Debug, Clone, Serialize)]
pub struct IkBenchOptions {
    /// Random configurations (TRAC-IK's method uses 10,000).
    pub samples: usize,
    /// Trajectories of 100 samples for the one-core figure.
    pub trajectories: usize,
    /// Seed.
    pub seed: u64,
}

impl Default for IkBenchOptions {
    fn default() -> Self {
        Self {
            samples: 10_000,
            trajectories: 500,
            seed: 7,
        }
    }
}

/// `bench ik` results.
#[derive(Debug, Clone, Serialize)]
pub struct IkBenchReport {
    pub chain: String,
    pub cold_success_percent: f64,
    pub cold: Timing,
    pub cold_mean_restarts: f64,
    pub warm_success_percent: f64,
    pub warm: Timing,
    pub trajectory_samples: usize,
    pub trajectory_success_percent: f64,
    pub trajectory_one_core: Timing,
    /// One trajectory at a time, one core (the latency of one).
    pub ik_samples_per_s_one_core: f64,
    /// Eight trajectories side by side in vector lanes, one core (as the sweep tracks).
    pub ik_samples_per_s_one_core_lanes: f64,
    /// Eight at a time in lanes, every core.
    pub ik_samples_per_s_all_cores: f64,
    pub threads: usize,
    /// Hard trajectories: 60-sample Cartesian lines with large turns, solved from the
    /// middle of the limits. How many the tracker alone loses, how many of those the
    /// search over the self-motion saves, and the time per lost trajectory (one core,
    /// search included) against a tracked one.
    pub hard: HardIkReport,
    /// Single poses anywhere near the arm, many out of reach: what a reachable one,
    /// one the reach bound proves out of reach, and one out of reach that it does not
    /// prove cost (200 restarts, as a trajectory's first pose).
    pub reach: ReachReport,
}

/// `bench ik`'s poses near and out of reach (see [`IkBenchReport::reach`]).
#[derive(Debug, Clone, Serialize)]
pub struct ReachReport {
    pub poses: usize,
    pub reachable: usize,
    /// Out of reach, proved so by the closed form's bound (no restarts).
    pub proved: usize,
    /// Not solved and not proved: every restart spent.
    pub unproved: usize,
    /// Mean time (µs, one core) of a solved pose.
    pub reachable_mean_us: f64,
    /// Mean time (µs) of a proved one.
    pub proved_mean_us: f64,
    /// Mean time (µs) of an unsolved, unproved one.
    pub unproved_mean_us: f64,
    /// Mean time (µs) of the proved ones with the bound off (`reach_bound = false`).
    pub proved_without_bound_mean_us: f64,
}

/// `bench ik`'s hard trajectories (see [`IkBenchReport::hard`]).
#[derive(Debug, Clone, Serialize)]
pub struct HardIkReport {
    pub trajectories: usize,
    pub first_pose_solved: usize,
    pub tracker_lost: usize,
    pub search_found: usize,
    /// Mean time (ms, one core) of a trajectory the tracker loses, search included.
    pub lost_mean_ms: f64,
    /// The search's share of it.
    pub search_mean_ms: f64,
    /// Mean time (ms) of a trajectory the tracker follows.
    pub tracked_mean_ms: f64,
}

/// Seeded hard trajectories for `bench ik`: lines in the Panda's workspace turning up to
/// 2.5 rad about each axis.
pub fn hard_trajectories(n: usize, seed: u64) -> Vec<Vec<crate::robot::Pose>> {
    let mut rng = Rng::new(seed);
    (0..n)
        .map(|_| {
            let mut v = |lo: f64, hi: f64| rng.uniform(lo, hi);
            let a = [v(0.3, 0.6), v(-0.3, 0.3), v(0.1, 0.6)];
            let b = [v(0.3, 0.6), v(-0.3, 0.3), v(0.1, 0.6)];
            let r0 = [v(-3.0, 3.0), v(-1.0, 1.0), v(-3.0, 3.0)];
            let turn = [v(-2.5, 2.5), v(-1.5, 1.5), v(-2.5, 2.5)];
            (0..60)
                .map(|k| {
                    let t = k as f64 / 59.0;
                    crate::robot::Pose::from_parts(
                        nalgebra::Translation3::new(
                            a[0] + (b[0] - a[0]) * t,
                            a[1] + (b[1] - a[1]) * t,
                            a[2] + (b[2] - a[2]) * t,
                        ),
                        nalgebra::Rotation3::from_euler_angles(
                            r0[0] + turn[0] * t,
                            r0[1] + turn[1] * t,
                            r0[2] + turn[2] * t,
                        ),
                    )
                })
                .collect()
        })
        .collect()
}

fn hard_bench(chain: &Chain, n: usize, seed: u64, data: &mut IkData) -> HardIkReport {
    let trajs = hard_trajectories(n, seed);
    let off = IkParams {
        search: None,
        ..IkParams::default()
    };
    let sp = crate::ik::SearchParams::default();
    let mid = chain.mid_configuration();
    let (mut first, mut lost, mut found) = (0, 0, 0);
    let (mut lost_s, mut search_s, mut tracked_s, mut tracked) = (0.0, 0.0, 0.0, 0usize);
    for poses in &trajs {
        let s = Instant::now();
        let r = ik::solve(chain, &off, &poses[0], &mid, data);
        if !r.converged {
            continue;
        }
        first += 1;
        let tracked_r = ik::follow(chain, &off, poses, &r.q, data);
        let t_track = s.elapsed().as_secs_f64();
        if tracked_r.is_ok() {
            tracked += 1;
            tracked_s += t_track;
            continue;
        }
        lost += 1;
        let s2 = Instant::now();
        found += crate::ik::search_path(chain, &off, &sp, poses, &r.q, data).is_ok() as usize;
        let t_search = s2.elapsed().as_secs_f64();
        search_s += t_search;
        lost_s += t_track + t_search;
    }
    HardIkReport {
        trajectories: n,
        first_pose_solved: first,
        tracker_lost: lost,
        search_found: found,
        lost_mean_ms: 1e3 * lost_s / lost.max(1) as f64,
        search_mean_ms: 1e3 * search_s / lost.max(1) as f64,
        tracked_mean_ms: 1e3 * tracked_s / tracked.max(1) as f64,
    }
}

/// Poses with the tip uniform in a ball of 1 m about the shoulder (above the floor) at
/// random orientations, each solved from the middle of the limits with the default
/// 200 restarts, and the proved ones again with the bound off.
fn reach_bench(chain: &Chain, n: usize, seed: u64, data: &mut IkData) -> ReachReport {
    let mut rng = Rng::new(seed ^ 0x2EAC_4B0D);
    let mid = chain.mid_configuration();
    let on = IkParams::default();
    let off = IkParams {
        reach_bound: false,
        ..IkParams::default()
    };
    let (mut reachable, mut proved, mut unproved) = (0usize, 0usize, 0usize);
    let (mut t_ok, mut t_proved, mut t_unproved, mut t_off) = (0.0, 0.0, 0.0, 0.0);
    for _ in 0..n {
        let t = loop {
            let v = [
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
                rng.uniform(-1.0, 1.0),
            ];
            if v[0] * v[0] + v[1] * v[1] + v[2] * v[2] <= 1.0 && v[2] > -0.3 {
                break nalgebra::Vector3::new(v[0], v[1], 0.333 + v[2]);
            }
        };
        let axis = nalgebra::Vector3::new(
            rng.uniform(-3.1, 3.1),
            rng.uniform(-3.1, 3.1),
            rng.uniform(-3.1, 3.1),
        );
        let target = crate::robot::Pose::from_parts(
            nalgebra::Translation3::from(t),
            nalgebra::Rotation3::new(axis),
        );
        let s = Instant::now();
        let r = ik::solve(chain, &on, &target, &mid, data);
        let dt = s.elapsed().as_secs_f64() * 1e6;
        if r.converged {
            reachable += 1;
            t_ok += dt;
        } else if r.out_of_reach.is_some() {
            proved += 1;
            t_proved += dt;
            let s = Instant::now();
            std::hint::black_box(ik::solve(chain, &off, &target, &mid, data));
            t_off += s.elapsed().as_secs_f64() * 1e6;
        } else {
            unproved += 1;
            t_unproved += dt;
        }
    }
    let mean = |t: f64, k: usize| t / k.max(1) as f64;
    ReachReport {
        poses: n,
        reachable,
        proved,
        unproved,
        reachable_mean_us: mean(t_ok, reachable),
        proved_mean_us: mean(t_proved, proved),
        unproved_mean_us: mean(t_unproved, unproved),
        proved_without_bound_mean_us: mean(t_off, proved),
    }
}

fn random_q(chain: &Chain, rng: &mut Rng, shrink: f64) -> Vec<f64> {
    chain
        .dofs
        .iter()
        .map(|d| {
            let (lo, hi) = d.range();
            let m = shrink * (hi - lo);
            rng.uniform(lo + m, hi - m)
        })
        .collect()
}

/// Seeded TRAC-IK-style benchmark: cold solves from the middle of the limits (5 ms
/// budget, 1e-5 tolerance), warm solves (seed perturbed by 0.05 rad), and
/// 100-sample trajectories on one core and on all cores.
pub fn ik_bench(chain: &Chain, opts: &IkBenchOptions) -> IkBenchReport {
    let mut rng = Rng::new(opts.seed);
    let truth: Vec<Vec<f64>> = (0..opts.samples)
        .map(|_| random_q(chain, &mut rng, 0.0))
        .collect();
    let targets: Vec<_> = truth.iter().map(|q| chain.tip_pose(q)).collect();
    let mid: Vec<f64> = chain.mid_configuration();
    let mut data = IkData::new(chain);

    let cold_p = IkParams {
        tol_position: 1e-5,
        tol_rotation: 1e-5,
        time_budget: Some(0.005),
        max_restarts: usize::MAX,
        ..IkParams::default()
    };
    let mut times = Vec::with_capacity(opts.samples);
    let (mut ok, mut restarts) = (0usize, 0usize);
    for (i, t) in targets.iter().enumerate() {
        let p = IkParams {
            seed: i as u64 + 1,
            ..cold_p.clone()
        };
        let s = Instant::now();
        let r = ik::solve(chain, &p, t, &mid, &mut data);
        times.push(s.elapsed().as_secs_f64() * 1e6);
        ok += r.converged as usize;
        restarts += r.restarts;
    }
    let cold = summarize(times);

    let warm_p = IkParams {
        max_restarts: 0,
        ..IkParams::default()
    };
    let mut times = Vec::with_capacity(opts.samples);
    let mut wok = 0usize;
    for (q, t) in truth.iter().zip(&targets) {
        let seed: Vec<f64> = q.iter().map(|v| v + rng.uniform(-0.05, 0.05)).collect();
        let s = Instant::now();
        let r = ik::solve(chain, &warm_p, t, &seed, &mut data);
        times.push(s.elapsed().as_secs_f64() * 1e6);
        wok += r.converged as usize;
    }
    let warm = summarize(times);

    // 100-sample trajectories: FK of a joint-space segment of up to 0.3 rad per joint
    let k = 100;
    let make = |rng: &mut Rng| {
        let a = random_q(chain, rng, 0.1);
        let b: Vec<f64> = a.iter().map(|v| v + rng.uniform(-0.3, 0.3)).collect();
        let poses: Vec<_> = (0..k)
            .map(|s| {
                let t = s as f64 / (k - 1) as f64;
                let q: Vec<f64> = a.iter().zip(&b).map(|(x, y)| x + t * (y - x)).collect();
                chain.tip_pose(&q)
            })
            .collect();
        (a, poses)
    };
    let trajs: Vec<_> = (0..opts.trajectories).map(|_| make(&mut rng)).collect();
    let tp = IkParams::default();
    let mut times = Vec::with_capacity(trajs.len());
    let mut tok = 0usize;
    for (a, poses) in &trajs {
        let s = Instant::now();
        let r = ik::follow(chain, &tp, poses, a, &mut data);
        times.push(s.elapsed().as_secs_f64() * 1e6);
        tok += r.is_ok() as usize;
    }
    let one = summarize(times);
    // as the sweep tracks: eight trajectories side by side in vector lanes
    let lanes = |d: &mut IkData, group: &[(Vec<f64>, Vec<crate::robot::Pose>)]| {
        let targets: Vec<&[crate::robot::Pose]> = group.iter().map(|(_, t)| t.as_slice()).collect();
        let q0: Vec<&[f64]> = group.iter().map(|(a, _)| a.as_slice()).collect();
        ik::follow_lanes(chain, &tp, &targets, &q0, d, None)
            .iter()
            .filter(|r| r.is_ok())
            .count()
    };
    let s = Instant::now();
    let solved: usize = trajs
        .chunks(crate::math::real::LANES)
        .map(|g| lanes(&mut data, g))
        .sum();
    let lanes_one_s = s.elapsed().as_secs_f64();
    let threads = rayon::current_num_threads();
    let reps = 4;
    let s = Instant::now();
    let solved = solved
        + (0..reps)
            .into_par_iter()
            .flat_map_iter(|_| trajs.chunks(crate::math::real::LANES))
            .map_init(|| IkData::new(chain), lanes)
            .sum::<usize>();
    let all_s = s.elapsed().as_secs_f64();
    std::hint::black_box(solved);
    let hard = hard_bench(chain, opts.trajectories.min(400), opts.seed, &mut data);
    let reach = reach_bench(chain, opts.trajectories.min(400), opts.seed, &mut data);
    IkBenchReport {
        hard,
        reach,
        chain: format!("{} -> {} ({} dof)", chain.base, chain.tip, chain.dof()),
        cold_success_percent: 100.0 * ok as f64 / opts.samples.max(1) as f64,
        cold,
        cold_mean_restarts: restarts as f64 / opts.samples.max(1) as f64,
        warm_success_percent: 100.0 * wok as f64 / opts.samples.max(1) as f64,
        warm,
        trajectory_samples: k,
        trajectory_success_percent: 100.0 * tok as f64 / trajs.len().max(1) as f64,
        ik_samples_per_s_one_core: k as f64 / (one.mean_us * 1e-6),
        ik_samples_per_s_one_core_lanes: (trajs.len() * k) as f64 / lanes_one_s,
        trajectory_one_core: one,
        ik_samples_per_s_all_cores: (reps * trajs.len() * k) as f64 / all_s,
        threads,
    }
}

/// Sizes of the synthetic scene for `bench` (the whole pipeline).
#[derive(Debug, Clone, Serialize)]
pub struct PipelineOptions {
    pub grasps: usize,
    pub samples: usize,
    pub boxes: usize,
    pub seed: u64,
    /// The body spheres' fit tolerance (m); `None`: the scene default.
    pub tolerance: Option<f64>,
}

impl Default for PipelineOptions {
    fn default() -> Self {
        Self {
            grasps: 10_000,
            samples: 100,
            boxes: 10,
            seed: 7,
            tolerance: None,
        }
    }
}

/// Write a seeded synthetic Panda scene (scene.toml and grasps.csv) into `dir`: an
/// object carried 0.3 m across the workspace while turning 0.5 rad, top grasps with
/// random yaw and tilt, `boxes` boxes around the path, the default body spheres (fitted
/// to the Panda's hulls, at `tolerance` when given).
/// Returns the scene file's path.
pub fn write_synthetic_scene(
    dir: &std::path::Path,
    o: &PipelineOptions,
) -> std::io::Result<std::path::PathBuf> {
    let mut rng = Rng::new(o.seed);
    let urdf = crate::robot::bundled::panda_urdf().map_err(std::io::Error::other)?;
    let mut csv = String::with_capacity(o.grasps * 64);
    csv.push_str("name,x,y,z,qx,qy,qz,qw\n");
    for g in 0..o.grasps {
        // TCP pointing down (rotation pi about x), then yaw and a small tilt
        let yaw = rng.uniform(-1.2, 1.2);
        let tilt = rng.uniform(-0.25, 0.25);
        let r = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, yaw)
            * nalgebra::Rotation3::from_euler_angles(std::f64::consts::PI + tilt, 0.0, 0.0);
        let q = nalgebra::UnitQuaternion::from_rotation_matrix(&r);
        let (x, y, z) = (
            rng.uniform(-0.04, 0.04),
            rng.uniform(-0.04, 0.04),
            rng.uniform(0.0, 0.04),
        );
        csv.push_str(&format!(
            "g{g},{x:.6},{y:.6},{z:.6},{:.9},{:.9},{:.9},{:.9}\n",
            q.i, q.j, q.k, q.w
        ));
    }
    std::fs::write(dir.join("grasps.csv"), csv)?;
    let mut toml = format!(
        "[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n\
         [trajectory]\nwaypoints = [ {{ xyz = [0.45, -0.15, 0.25] }}, {{ xyz = [0.5, 0.15, 0.35], rpy = [0.0, 0.0, 0.5] }} ]\nsamples = {}\n\n\
         grasp_files = [\"grasps.csv\"]\n\n[ik]\nseed = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]\n\n[sampling]\ncheck = true\n",
        urdf.display(),
        o.samples
    );
    // grasp_files must precede the tables
    toml = format!(
        "grasp_files = [\"grasps.csv\"]\n{}",
        toml.replace("grasp_files = [\"grasps.csv\"]\n\n", "")
    );
    if let Some(t) = o.tolerance {
        toml.push_str(&format!("\n[body_points]\ntolerance = {t:?}\n"));
    }
    for b in 0..o.boxes {
        let a = std::f64::consts::TAU * b as f64 / o.boxes.max(1) as f64;
        let (cx, cy) = (0.47 + 0.35 * a.cos(), 0.45 * a.sin());
        toml.push_str(&format!(
            "\n[[obstacles]]\nname = \"box{b}\"\nbox = {{ centre = [{cx:.4}, {cy:.4}, {:.4}], size = [0.12, 0.12, 0.3], rpy = [0.0, 0.0, {:.4}] }}\n",
            rng.uniform(0.05, 0.6),
            rng.uniform(0.0, 1.5)
        ));
    }
    let path = dir.join("scene.toml");
    std::fs::write(&path, toml)?;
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
    pub adapter: Option<crate::cost::gpu::AdapterSummary>,
    /// True when the adapter is software (it then runs on the same CPU cores).
    pub software_adapter: bool,
    pub grasps: usize,
    pub samples: usize,
    pub body_points: usize,
    pub boxes: usize,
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
    let dir = TempDir::new("bench")?;
    let path = write_synthetic_scene(dir.path(), o).map_err(|cause| crate::Error::Write {
        path: dir.path().to_path_buf(),
        cause,
    })?;
    let t = Instant::now();
    let scene = crate::scene::Scene::load(&path)?;
    let parse = t.elapsed().as_secs_f64();
    drop(dir);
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
    let packed = crate::batch::PackedObstacles::new(scene_planes.iter().map(|p| p.as_slice()));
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
        adapter: None,
        software_adapter: false,
        grasps: o.grasps,
        samples: batch.steps,
        body_points: batch.points(),
        boxes: o.boxes,
        feasible: prepared.rows_index.len(),
        ik_samples_per_s: (o.grasps * batch.steps) as f64 / shared["ik"].max(1e-12),
        shared,
        backends: runs,
        scaling: rows,
        limits,
        pose_bytes: std::mem::size_of_val(batch.poses.as_slice()) as u64,
    })
}

/// One row of `bench cost`: one backend on one batch size.
#[derive(Debug, Clone, Serialize)]
pub struct CostBenchRow {
    pub backend: String,
    pub grasps: usize,
    pub samples: usize,
    pub points: usize,
    pub planes: usize,
    /// Seconds to make the batch resident for re-scoring (the GPU's upload; the CPU keeps
    /// a pointer and the centres of its small frames' spheres).
    pub upload_s: f64,
    /// Seconds of the scoring itself (for the GPU: submit to finish, on the host).
    pub kernel_s: f64,
    /// The same best score's kernels in the device's own time (GPU timestamps), where
    /// the adapter has them.
    pub device_kernel_s: Option<f64>,
    /// GPU backends: the passes over the frames and obstacles a score took (more than 1
    /// where the adapter's loop limit split them).
    pub score_passes: Option<u32>,
    /// Seconds to read the results back (GPU only).
    pub readback_s: f64,
    /// (grasp, step) samples per second over kernel + readback.
    pub samples_per_s: f64,
    /// Plane evaluations (point x plane) per second over the kernel.
    pub plane_evaluations_per_s: f64,
    /// Resident bytes read per second over the kernel (GB/s): frame poses, or what the
    /// backend keeps instead ([`crate::cost::CostBackend::read_bytes`]).
    pub gb_per_s: f64,
}

/// A seeded random frame pose in the workspace: any turn, within 0.6 m of the base in
/// x and y, 0 to 1 m up.
pub fn random_pose(rng: &mut Rng) -> crate::batch::PackedPose {
    let rot = nalgebra::Rotation3::from_euler_angles(
        rng.uniform(-3.1, 3.1),
        rng.uniform(-1.5, 1.5),
        rng.uniform(-3.1, 3.1),
    );
    let t = nalgebra::Translation3::new(
        rng.uniform(-0.6, 0.6),
        rng.uniform(-0.6, 0.6),
        rng.uniform(0.0, 1.0),
    );
    crate::batch::PackedPose::from_pose(&crate::robot::Pose::from_parts(t, rot))
}

/// The frames a random batch spreads its spheres over (like an arm's moving frames).
pub const RANDOM_FRAMES: usize = 8;

/// A seeded random posed batch: `points` spheres (radius up to 6 cm, within 0.15 m of
/// their frame's origin) over [`RANDOM_FRAMES`] frames, each frame at a random pose in
/// the workspace at each of `samples` steps of `grasps` rows; and `boxes` random boxes
/// (6 planes each).
pub fn random_cost_case(
    grasps: usize,
    samples: usize,
    points: usize,
    boxes: usize,
    seed: u64,
) -> (crate::batch::Batch, crate::batch::PackedObstacles) {
    let mut rng = Rng::new(seed);
    let frames = RANDOM_FRAMES.min(points.max(1));
    let mut per_frame = vec![Vec::new(); frames];
    for j in 0..points {
        per_frame[j * frames / points.max(1)].push(crate::batch::PackedPoint {
            x: rng.uniform(-0.15, 0.15) as f32,
            y: rng.uniform(-0.15, 0.15) as f32,
            z: rng.uniform(-0.15, 0.15) as f32,
            r: rng.uniform(0.0, 0.06) as f32,
        });
    }
    let mut batch =
        crate::batch::Batch::zeros(grasps, samples, crate::batch::SphereTable::new(&per_frame));
    for p in batch.poses.iter_mut() {
        *p = random_pose(&mut rng);
    }
    let planes: Vec<Vec<[f64; 4]>> = (0..boxes)
        .map(|_| {
            let c = [
                rng.uniform(-0.5, 0.5),
                rng.uniform(-0.5, 0.5),
                rng.uniform(0.1, 0.9),
            ];
            let rot = nalgebra::Rotation3::from_euler_angles(0.0, 0.0, rng.uniform(-3.0, 3.0));
            crate::scene::box_planes(c, [0.15, 0.15, 0.3], &rot)
        })
        .collect();
    (
        batch,
        crate::batch::PackedObstacles::new(planes.iter().map(|p| p.as_slice())),
    )
}

/// Score the same batch with `backend`: upload once, one warm-up score, then the
/// fastest of three, split as the backend times itself (upload, kernel, readback).
pub fn time_backend(
    backend: &mut dyn crate::cost::CostBackend,
    batch: std::sync::Arc<crate::batch::Batch>,
    obstacles: &crate::batch::PackedObstacles,
) -> crate::Result<CostBenchRow> {
    let params = crate::cost::CostParams::default();
    backend.load(batch.clone())?;
    // scored again and again: what a live session keeps is built (and timed) here
    backend.prepare_rescoring()?;
    let upload = backend.timing().upload_s;
    backend.score(obstacles, &params)?;
    let mut best = (f64::INFINITY, 0.0, None);
    for _ in 0..3 {
        backend.score(obstacles, &params)?;
        let t = backend.timing();
        if t.kernel_s + t.readback_s < best.0 + best.1 {
            best = (t.kernel_s, t.readback_s, t.device_kernel_s);
        }
    }
    let mut row = cost_row(
        backend.name(),
        &batch,
        read_bytes(backend, &batch),
        obstacles.planes.len(),
        upload,
        best.0,
        best.1,
    );
    row.device_kernel_s = best.2;
    row.score_passes = backend.timing().score_passes;
    Ok(row)
}

/// A `bench cost` row from its timings.
pub fn cost_row(
    backend: String,
    batch: &crate::batch::Batch,
    read_bytes: u64,
    planes: usize,
    upload: f64,
    kernel: f64,
    readback: f64,
) -> CostBenchRow {
    let evals = (batch.rows * batch.steps * batch.points() * planes) as f64;
    CostBenchRow {
        backend,
        grasps: batch.rows,
        samples: batch.steps,
        points: batch.points(),
        planes,
        upload_s: upload,
        kernel_s: kernel,
        device_kernel_s: None,
        score_passes: None,
        readback_s: readback,
        samples_per_s: (batch.rows * batch.steps) as f64 / (kernel + readback).max(1e-12),
        plane_evaluations_per_s: evals / kernel.max(1e-12),
        gb_per_s: read_bytes as f64 / kernel.max(1e-12) / 1e9,
    }
}

/// The bytes one score of `backend` reads of its resident `batch` (see
/// [`crate::cost::CostBackend::read_bytes`]).
pub fn read_bytes(backend: &dyn crate::cost::CostBackend, batch: &crate::batch::Batch) -> u64 {
    backend
        .read_bytes()
        .unwrap_or(std::mem::size_of_val(batch.poses.as_slice()) as u64)
}

/// A temporary folder under the system's, removed when dropped (errors and panics
/// included). Folders left by killed runs (their process gone) are removed on creation.
pub struct TempDir(std::path::PathBuf);

impl TempDir {
    /// `postgrasp-<what>-<pid>-<n>` under the system temporary folder.
    pub fn new(what: &str) -> crate::Result<Self> {
        static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let base = std::env::temp_dir();
        let prefix = format!("postgrasp-{what}-");
        if let Ok(entries) = std::fs::read_dir(&base) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                let pid = name
                    .strip_prefix(&prefix)
                    .and_then(|r| r.split('-').next())
                    .and_then(|p| p.parse::<u32>().ok());
                if let Some(pid) = pid
                    && pid != std::process::id()
                    && std::path::Path::new("/proc/self").exists()
                    && !std::path::Path::new(&format!("/proc/{pid}")).exists()
                {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = base.join(format!("{prefix}{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|cause| crate::Error::Write {
            path: dir.clone(),
            cause,
        })?;
        Ok(Self(dir))
    }

    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

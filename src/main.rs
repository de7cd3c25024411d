//! The `postgrasp` command line. Parsing and printing only; the work is in the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use postgrasp::cost::CostBackend;
use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::gpu::{GpuBackend, GpuOptions};
use postgrasp::ik::{self, IkMode, IkParams};
use postgrasp::report;
use postgrasp::robot::{Chain, Pose, pose_to_matrix};
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

#[derive(Parser)]
#[command(
    name = "postgrasp",
    version,
    about = "Choose robot grasps by what happens after the grasp"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

/// The chain of a URDF: file, base link, tip link.
#[derive(clap::Args)]
struct ChainArgs {
    /// URDF file.
    #[arg(long)]
    urdf: PathBuf,
    /// Base link (poses are in its frame).
    #[arg(long)]
    base: String,
    /// Tip link.
    #[arg(long)]
    tip: String,
}

impl ChainArgs {
    fn load(&self) -> Result<Chain> {
        Ok(Chain::from_urdf_file(&self.urdf, &self.base, &self.tip)?)
    }
}

#[derive(Subcommand)]
enum Command {
    /// Forward kinematics: the tip pose (or every chain frame) in the base frame.
    Fk {
        #[command(flatten)]
        chain: ChainArgs,
        /// Joint values, comma separated, base to tip (rad or m): `--q -0.5,1.2`.
        #[arg(long, allow_hyphen_values = true)]
        q: String,
        /// Print every frame on the chain, not only the tip.
        #[arg(long)]
        all: bool,
        /// Print JSON: {"tip", "matrix", "frames"} (row-major 4x4, base frame).
        #[arg(long)]
        json: bool,
    },
    /// Inverse kinematics of one tip pose (exits 0 whether or not it converged).
    Ik(IkArgs),
    /// Score every grasp of a scene and rank them (the main job).
    Sweep(SweepArgs),
    /// Re-score every grasp while obstacles move: IK once, then per frame only the
    /// obstacles change (a track CSV, or JSON lines on stdin).
    Live(LiveArgs),
    /// List the GPU adapters wgpu finds, best first, with the limits that matter.
    Adapters {
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
    /// Validate a scene without running it: the body spheres and their fit, the
    /// allowed contacts, what loading noticed.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Print a JSON summary.
        #[arg(long)]
        json: bool,
        /// Draw the body spheres over the link hulls into DIR (body_spheres.png, .svg).
        #[arg(long, value_name = "DIR")]
        plot: Option<PathBuf>,
    },
    /// Benchmarks: `bench` (the whole pipeline on a seeded synthetic scene) and
    /// `bench ik` (TRAC-IK's method on the Panda).
    Bench {
        /// What to measure: pipeline (default) or ik.
        what: Option<BenchWhat>,
        /// Grasps in the synthetic scene (pipeline).
        #[arg(long, default_value_t = 10_000)]
        grasps: usize,
        /// Trajectory samples (pipeline).
        #[arg(long, default_value_t = 100)]
        steps: usize,
        /// Box obstacles (pipeline: default 10; cost: default 1).
        #[arg(long)]
        boxes: Option<usize>,
        /// Batch sizes in grasps (cost), comma separated.
        #[arg(long, default_value = "1,100,10000,100000")]
        sizes: String,
        /// Body points per sample (cost).
        #[arg(long, default_value_t = 20)]
        points: usize,
        /// GPU adapter name filter.
        #[arg(long)]
        adapter: Option<String>,
        /// Skip the scaling table (pipeline).
        #[arg(long)]
        no_scaling: bool,
        /// Sphere-fit tolerance of the body spheres (pipeline; m; default the scene
        /// default, 0.01): fewer spheres, faster, looser.
        #[arg(long, allow_negative_numbers = true)]
        tolerance: Option<f64>,
        /// URDF file (default: the shipped Panda).
        #[arg(long, default_value = "assets/robots/panda/panda.urdf")]
        urdf: PathBuf,
        /// Base link.
        #[arg(long, default_value = "panda_link0")]
        base: String,
        /// Tip link.
        #[arg(long, default_value = "panda_hand_tcp")]
        tip: String,
        /// Random configurations (ik).
        #[arg(long, default_value_t = 10_000)]
        samples: usize,
        /// 100-sample trajectories (ik).
        #[arg(long, default_value_t = 500)]
        trajectories: usize,
        /// Seed.
        #[arg(long, default_value_t = 7)]
        seed: u64,
        /// Print JSON.
        #[arg(long)]
        json: bool,
    },
}

#[derive(Clone, Copy, clap::ValueEnum)]
enum BenchWhat {
    /// The cost alone, CPU and GPU side by side on the same random batches.
    Cost,
    /// Parse, IK, pack, cost and rank on a synthetic Panda scene.
    Pipeline,
    /// Single-pose cold and warm IK, and 100-sample trajectories.
    Ik,
}

/// Parse a comma-separated list of numbers, naming the bad element.
fn parse_list(flag: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .enumerate()
        .map(|(i, t)| {
            let t = t.trim();
            let v: f64 = t
                .parse()
                .with_context(|| format!("{flag}: element {} ('{t}') is not a number", i + 1))?;
            if !v.is_finite() {
                bail!("{flag}: element {} ('{t}') is not finite", i + 1);
            }
            Ok(v)
        })
        .collect()
}

fn print_pose(name: &str, p: &Pose) {
    let t = p.translation.vector;
    let (r, pi, y) = p.rotation.euler_angles();
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
    println!("{name}");
    println!("  xyz  [m]   {:>12.9} {:>12.9} {:>12.9}", t.x, t.y, t.z);
    println!("  rpy  [rad] {:>12.9} {:>12.9} {:>12.9}", r, pi, y);
    println!(
        "  quat (x y z w) {:.9} {:.9} {:.9} {:.9}",
        q.i, q.j, q.k, q.w
    );
    for row in pose_to_matrix(p) {
        println!(
            "  [{:>12.9} {:>12.9} {:>12.9} {:>12.9}]",
            row[0], row[1], row[2], row[3]
        );
    }
}

fn fk(chain: &ChainArgs, q: &str, all: bool, json: bool) -> Result<()> {
    let chain = chain.load()?;
    let q = parse_list("--q", q)?;
    chain.check_q(&q)?;
    let mut data = chain.data();
    chain.forward(&q, &mut data);
    let tip_pose = data.links[chain.tip_index()];
    if json {
        let frames: serde_json::Map<String, serde_json::Value> = chain
            .chain_links()
            .iter()
            .zip(&data.links)
            .map(|(l, p)| (l.name.clone(), serde_json::json!(pose_to_matrix(p))))
            .collect();
        let out = serde_json::json!({
            "tip": chain.tip,
            "matrix": pose_to_matrix(&tip_pose),
            "frames": frames,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else if all {
        for (l, p) in chain.chain_links().iter().zip(&data.links) {
            print_pose(&l.name, p);
        }
    } else {
        print_pose(&chain.tip, &tip_pose);
    }
    Ok(())
}

fn ik_cmd(a: IkArgs) -> Result<()> {
    let chain = a.chain.load()?;
    let v = parse_list("--pose", &a.pose)?;
    if v.len() != 7 {
        bail!(
            "--pose: expected 7 numbers x,y,z,qx,qy,qz,qw, got {}",
            v.len()
        );
    }
    let quat = nalgebra::Quaternion::new(v[6], v[3], v[4], v[5]);
    if quat.norm() < 1e-12 {
        bail!(
            "--pose: the quaternion ({}, {}, {}, {}) has zero length",
            v[3],
            v[4],
            v[5],
            v[6]
        );
    }
    let rot = nalgebra::UnitQuaternion::from_quaternion(quat).to_rotation_matrix();
    let target = Pose::from_parts(nalgebra::Translation3::new(v[0], v[1], v[2]), rot);
    let seed = match &a.seed {
        Some(s) => parse_list("--seed", s)?,
        None => chain.mid_configuration(),
    };
    chain.check_q(&seed).context("--seed")?;
    let mode = match a.mode.as_str() {
        "full" => IkMode::Full,
        "position" => IkMode::Position,
        "planar" => IkMode::Planar,
        m => bail!("--mode: '{m}' is not one of full, position, planar"),
    };
    if !(a.tolerance.is_finite() && a.tolerance > 0.0) {
        bail!("--tolerance: {} must be a positive number", a.tolerance);
    }
    let p = IkParams {
        mode,
        tol_position: a.tolerance,
        tol_rotation: a.tolerance,
        max_restarts: a.restarts,
        seed: a.rng_seed,
        ..IkParams::default()
    };
    let r = ik::solve_pose(&chain, &p, &target, &seed);
    if a.json {
        let out = serde_json::json!({
            "converged": r.converged,
            "q": r.q,
            "position_error": r.position_error,
            "rotation_error": r.rotation_error,
            "iterations": r.iterations,
            "restarts": r.restarts,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!("converged       {}", r.converged);
        let q: Vec<String> = r.q.iter().map(|v| format!("{v:.9}")).collect();
        println!("q               {}", q.join(","));
        println!("position error  {:.3e} m", r.position_error);
        println!("rotation error  {:.3e} rad", r.rotation_error);
        println!("iterations      {}", r.iterations);
        println!("restarts        {}", r.restarts);
    }
    Ok(())
}

#[derive(clap::Args)]
struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Target tip pose in the base frame: x,y,z,qx,qy,qz,qw (m; quaternion normalised).
    #[arg(long, allow_hyphen_values = true)]
    pose: String,
    /// Start configuration (default: the middle of the limits).
    #[arg(long, allow_hyphen_values = true)]
    seed: Option<String>,
    /// Task: full (6-DoF), position, planar (x, y, yaw).
    #[arg(long, default_value = "full")]
    mode: String,
    /// Tolerance for position (m) and rotation (rad).
    #[arg(long, default_value_t = 1e-6)]
    tolerance: f64,
    /// Random restarts allowed.
    #[arg(long, default_value_t = 200)]
    restarts: usize,
    /// Seed of the restart generator.
    #[arg(long, default_value_t = 1)]
    rng_seed: u64,
    /// Print JSON: {"converged", "q", "position_error", "rotation_error", "iterations", "restarts"}.
    #[arg(long)]
    json: bool,
}

#[allow(clippy::too_many_arguments)]
fn bench_pipeline(
    grasps: usize,
    steps: usize,
    boxes: usize,
    seed: u64,
    tolerance: Option<f64>,
    adapter: Option<String>,
    scaling: bool,
    json: bool,
) -> Result<()> {
    let opts = postgrasp::bench::PipelineOptions {
        grasps,
        samples: steps,
        boxes,
        seed,
        tolerance,
    };
    let mut cpu = CpuBackend::new();
    let mut gpu = match GpuBackend::new(&GpuOptions {
        adapter,
        ..Default::default()
    }) {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("note: {e}; CPU only");
            None
        }
    };
    let adapter = gpu.as_ref().map(|g| g.adapter().clone());
    let mut list: Vec<&mut dyn CostBackend> = vec![&mut cpu];
    if let Some(g) = gpu.as_mut() {
        list.push(g);
    }
    let mut r = postgrasp::bench::pipeline_bench(&opts, &mut list, scaling)?;
    r.software_adapter = adapter.as_ref().is_some_and(|a| a.device_type == "Cpu");
    r.adapter = adapter;
    if json {
        println!("{}", serde_json::to_string_pretty(&r)?);
        return Ok(());
    }
    println!(
        "bench: {} grasps x {} samples x {} body points x {} boxes ({} feasible rows)",
        r.grasps, r.samples, r.body_points, r.boxes, r.feasible
    );
    println!("  machine: {}", r.machine);
    if let Some(a) = &r.adapter {
        println!(
            "  adapter: {} ({}, {}){}",
            a.name,
            a.backend,
            a.device_type,
            if r.software_adapter {
                ": software, on these same CPU cores; it shows correctness, not GPU speed"
            } else {
                ""
            }
        );
    }
    let t: Vec<String> = r
        .shared
        .iter()
        .map(|(k, v)| format!("{k} {v:.3} s"))
        .collect();
    println!(
        "  shared stages: {} ({:.3e} IK samples/s)",
        t.join(", "),
        r.ik_samples_per_s
    );
    println!(
        "  {:<44} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>11} {:>9}",
        "backend",
        "upload s",
        "kernel s",
        "readbk s",
        "narrow s",
        "rank s",
        "total s",
        "grasps/s",
        "planes/s",
        "live Hz"
    );
    for b in &r.backends {
        println!(
            "  {:<44} {:>9.3} {:>9.3} {:>9.4} {:>9.3} {:>9.4} {:>9.3} {:>10.0} {:>11.3e} {:>9.1}",
            b.backend,
            b.upload_s,
            b.kernel_s,
            b.readback_s,
            b.narrow_s,
            b.rank_s,
            b.end_to_end_s,
            b.grasps_per_s,
            b.plane_evaluations_per_s,
            b.live_hz
        );
    }
    if !r.scaling.is_empty() {
        println!(
            "  scaling (cost only, {} samples x {} points per grasp):",
            r.samples, r.body_points
        );
        println!(
            "  {:<44} {:>8} {:>7} {:>10} {:>10} {:>12} {:>12}",
            "backend", "grasps", "planes", "kernel s", "readbk s", "samples/s", "planes/s"
        );
        for s in &r.scaling {
            println!(
                "  {:<44} {:>8} {:>7} {:>10.4} {:>10.4} {:>12.3e} {:>12.3e}",
                s.backend,
                s.grasps,
                s.planes,
                s.kernel_s,
                s.readback_s,
                s.samples_per_s,
                s.plane_evaluations_per_s
            );
        }
    }
    Ok(())
}

fn bench_cost(
    steps: usize,
    boxes: usize,
    sizes: &str,
    points: usize,
    adapter: Option<String>,
    seed: u64,
    json: bool,
) -> Result<()> {
    use postgrasp::bench::{random_cost_case, time_backend};
    let sizes: Vec<usize> = parse_list("--sizes", sizes)?
        .into_iter()
        .map(|v| {
            if v >= 0.0 && v.fract() == 0.0 {
                Ok(v as usize)
            } else {
                bail!("--sizes: {v} is not a whole number of grasps")
            }
        })
        .collect::<Result<_>>()?;
    let mut gpu = match GpuBackend::new(&GpuOptions {
        adapter,
        ..Default::default()
    }) {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("note: {e}; CPU only");
            None
        }
    };
    let mut cpu = CpuBackend::new();
    let mut rows = Vec::new();
    for &n in &sizes {
        let (batch, obstacles) = random_cost_case(n, steps, points, boxes, seed);
        let batch = std::sync::Arc::new(batch);
        rows.push(time_backend(&mut cpu, batch.clone(), &obstacles)?);
        if let Some(g) = gpu.as_mut() {
            rows.push(time_backend(g, batch.clone(), &obstacles)?);
        }
    }
    let software = gpu
        .as_ref()
        .is_some_and(|g| g.adapter().device_type == "Cpu");
    if json {
        let out = serde_json::json!({
            "cpu": format!("{} threads", rayon::current_num_threads()),
            "adapter": gpu.as_ref().map(|g| g.adapter().clone()),
            "software_adapter": software,
            "rows": rows,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    println!(
        "bench cost: {steps} samples x {points} points x {boxes} boxes per grasp; best of 3 after a warm-up"
    );
    if let Some(g) = &gpu {
        let a = g.adapter();
        println!("  adapter: {} ({}, {})", a.name, a.backend, a.device_type);
        if software {
            println!(
                "  note: this adapter is software (Mesa on these CPU cores): it shows correctness, not GPU speed"
            );
        }
    }
    println!(
        "  {:<44} {:>8} {:>10} {:>10} {:>10} {:>12} {:>12} {:>8}",
        "backend", "grasps", "upload s", "kernel s", "readback s", "samples/s", "planes/s", "GB/s"
    );
    for r in &rows {
        println!(
            "  {:<44} {:>8} {:>10.4} {:>10.4} {:>10.4} {:>12.3e} {:>12.3e} {:>8.2}",
            r.backend,
            r.grasps,
            r.upload_s,
            r.kernel_s,
            r.readback_s,
            r.samples_per_s,
            r.plane_evaluations_per_s,
            r.gb_per_s
        );
    }
    Ok(())
}

fn print_timing(name: &str, t: &postgrasp::bench::Timing) {
    println!(
        "  {name:<24} mean {:>9.2} µs   median {:>9.2} µs   p95 {:>9.2} µs   (n = {})",
        t.mean_us, t.median_us, t.p95_us, t.count
    );
}

#[derive(clap::Args)]
struct SweepArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Cost backend: auto (a GPU adapter if any, else the CPU, with a note), cpu, gpu.
    #[arg(long, default_value = "auto")]
    backend: String,
    /// Pick the GPU adapter whose name contains TEXT (see `postgrasp adapters`).
    #[arg(long)]
    adapter: Option<String>,
    /// Write the JSON report to FILE, or to stdout with `-` (then no table).
    #[arg(long)]
    json: Option<String>,
    /// Write one CSV row per grasp to FILE.
    #[arg(long)]
    csv: Option<PathBuf>,
    /// Show only the best N grasps in the table.
    #[arg(long)]
    top: Option<usize>,
    /// Include each grasp's joint trajectory in the JSON (chain order, base to tip).
    #[arg(long)]
    emit_joints: bool,
    /// Include each grasp's per-step cost profile in the JSON.
    #[arg(long)]
    profile: bool,
    /// No progress bar, no table (errors and warnings still go to stderr).
    #[arg(long)]
    quiet: bool,
    /// Write pictures (PNG and SVG) into DIR: cost per grasp, per-sample profiles of
    /// the best grasps, top and side views of the scene with the best and worst arm.
    #[arg(long)]
    plot: Option<PathBuf>,
}

/// The backend named on the command line; `auto` falls back to the CPU with a note.
fn make_backend(name: &str, adapter: Option<&str>) -> Result<Box<dyn CostBackend>> {
    let gpu = || {
        GpuBackend::new(&GpuOptions {
            adapter: adapter.map(str::to_string),
            ..Default::default()
        })
    };
    match name {
        "cpu" => Ok(Box::new(CpuBackend::new())),
        "gpu" => Ok(Box::new(gpu()?)),
        "auto" => match gpu() {
            Ok(g) => Ok(Box::new(g)),
            Err(e) => {
                eprintln!("note: {e}; using the CPU backend");
                Ok(Box::new(CpuBackend::new()))
            }
        },
        other => bail!("--backend: '{other}' is not one of auto, cpu, gpu"),
    }
}

#[derive(clap::Args)]
struct LiveArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Track CSV: t,obstacle,x,y,z,qx,qy,qz,qw (or t,obstacle,planes,nx,ny,nz,o,...).
    #[arg(long, conflicts_with = "stdin")]
    track: Option<PathBuf>,
    /// Read frames from stdin, one JSON object a line; answer each with one JSON line.
    #[arg(long)]
    stdin: bool,
    /// Cost backend: auto, cpu, gpu.
    #[arg(long, default_value = "auto")]
    backend: String,
    /// GPU adapter name filter.
    #[arg(long)]
    adapter: Option<String>,
    /// Write per-frame costs to a CSV: t,best,best_name,<one column per grasp>.
    #[arg(long)]
    out: Option<PathBuf>,
    /// Print one JSON document (frames, rate, latency) instead of the text lines.
    #[arg(long)]
    json: bool,
    /// Only the summary.
    #[arg(long)]
    quiet: bool,
    /// Write the cost of every grasp over time (PNG and SVG) into DIR.
    #[arg(long)]
    plot: Option<PathBuf>,
}

fn live_cmd(a: LiveArgs) -> Result<()> {
    use postgrasp::live::{Live, parse_json_frame, read_track};
    use std::io::{BufRead, Write};
    let scene = Scene::load(&a.scene)?;
    let frames = match (&a.track, a.stdin) {
        (Some(t), false) => Some(read_track(&scene, t)?),
        (None, true) => None,
        _ => bail!("give --track FILE or --stdin"),
    };
    let mut backend = make_backend(&a.backend, a.adapter.as_deref())?;
    let t = std::time::Instant::now();
    let mut live = Live::new(&scene, backend.as_mut(), &SweepOptions::default())?;
    let setup_s = t.elapsed().as_secs_f64();
    for w in &live.prepared().warnings {
        eprintln!("warning: {w}");
    }
    let Some(frames) = frames else {
        // JSON lines: answer every line, errors included, and go on
        let stdin = std::io::stdin();
        let mut out = std::io::stdout().lock();
        for (n, line) in stdin.lock().lines().enumerate() {
            let line = line?;
            if line.trim().is_empty() {
                continue;
            }
            let answer = match parse_json_frame(&scene, &line, n as f64) {
                Ok(f) => match live.frame(backend.as_mut(), &f) {
                    Ok(r) => serde_json::to_value(&r)?,
                    Err(e) => serde_json::json!({ "line": n + 1, "error": e.to_string() }),
                },
                Err(e) => serde_json::json!({ "line": n + 1, "error": e }),
            };
            writeln!(out, "{answer}")?;
            out.flush()?;
        }
        return Ok(());
    };
    let mut results = Vec::with_capacity(frames.len());
    let t_all = std::time::Instant::now();
    for f in &frames {
        results.push(live.frame(backend.as_mut(), f)?);
    }
    let total = t_all.elapsed().as_secs_f64();
    let mut lat: Vec<f64> = results.iter().map(|r| r.latency_s).collect();
    lat.sort_by(|x, y| x.total_cmp(y));
    let mean = lat.iter().sum::<f64>() / lat.len() as f64;
    let p95 = lat[(lat.len() * 95 / 100).min(lat.len() - 1)];
    let rate = results.len() as f64 / total;
    if let Some(dir) = &a.plot {
        let names: Vec<String> = scene.grasps.iter().map(|g| g.name.clone()).collect();
        for f in report::plot::live_costs(&results, &names, dir)? {
            eprintln!("wrote {}", f.display());
        }
    }
    if let Some(path) = &a.out {
        let mut csv = String::from("t,best,best_name");
        for g in &scene.grasps {
            csv.push(',');
            csv.push_str(&g.name);
        }
        csv.push('\n');
        for r in &results {
            csv.push_str(&format!(
                "{},{},{}",
                r.t,
                r.best.map(|b| b.to_string()).unwrap_or_default(),
                r.best_name.clone().unwrap_or_default()
            ));
            for c in &r.costs {
                csv.push(',');
                if let Some(c) = c {
                    csv.push_str(&format!("{c:.9e}"));
                }
            }
            csv.push('\n');
        }
        report::write_atomic(path, csv.as_bytes())?;
    }
    if a.json {
        let out = serde_json::json!({
            "scene": a.scene.display().to_string(),
            "backend": backend.name(),
            "grasps": scene.grasps.iter().map(|g| g.name.clone()).collect::<Vec<_>>(),
            "frames": results,
            "setup_s": setup_s,
            "rate_hz": rate,
            "latency_ms": {"mean": mean * 1e3, "p95": p95 * 1e3, "max": lat[lat.len() - 1] * 1e3},
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    if !a.quiet {
        println!(
            "{:>8}  {:>5}  {:<16} {:>14}  colliding grasps",
            "t [s]", "best", "name", "J best [1/m]"
        );
        for r in &results {
            let colliding = r
                .collision_free
                .iter()
                .filter(|c| **c == Some(false))
                .count();
            println!(
                "{:>8.3}  {:>5}  {:<16} {:>14.4}  {colliding}",
                r.t,
                r.best.map(|b| b.to_string()).unwrap_or_else(|| "-".into()),
                r.best_name.clone().unwrap_or_else(|| "-".into()),
                r.best.and_then(|b| r.costs[b]).unwrap_or(f64::NAN)
            );
        }
    }
    println!(
        "{} frames of {} grasps on {}: {rate:.1} frames/s, latency mean {:.3} ms, p95 {:.3} ms (IK and upload once: {setup_s:.3} s)",
        results.len(),
        scene.grasps.len(),
        backend.name(),
        mean * 1e3,
        p95 * 1e3
    );
    Ok(())
}

fn adapters_cmd(json: bool) -> Result<()> {
    let list = postgrasp::cost::gpu::list_adapters();
    if json {
        println!("{}", serde_json::to_string_pretty(&list)?);
        return Ok(());
    }
    if list.is_empty() {
        println!("no GPU adapters (on Linux: apt-get install mesa-vulkan-drivers for lavapipe)");
    }
    for (i, a) in list.iter().enumerate() {
        println!(
            "{i}: {} [{} {}] driver {}",
            a.name, a.backend, a.device_type, a.driver
        );
        println!(
            "   max storage binding {} MiB, max buffer {} MiB, {} workgroups/dim, {} invocations/workgroup",
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
    Ok(())
}

fn sweep_cmd(a: SweepArgs) -> Result<()> {
    let mut backend = make_backend(&a.backend, a.adapter.as_deref())?;
    let t = std::time::Instant::now();
    let scene = Scene::load(&a.scene)?;
    let parse_s = t.elapsed().as_secs_f64();
    let opts = SweepOptions {
        // the pictures need the profiles and the joints
        profile: a.profile || a.plot.is_some(),
        emit_joints: a.emit_joints || a.plot.is_some(),
        progress: !a.quiet,
        cpu_fallback: a.backend == "auto",
    };
    let mut report = sweep::run(&scene, backend.as_mut(), &opts)?;
    if let Some(dir) = &a.plot {
        let mut files = report::plot::cost_bars(&report, &scene, dir)?;
        if !report.ranking.is_empty() {
            files.extend(report::plot::profiles(&report, &scene, 3, dir)?);
            files.extend(report::plot::scene_views(&report, &scene, dir)?);
        }
        for f in files {
            eprintln!("wrote {}", f.display());
        }
        for g in report.grasps.iter_mut() {
            if !a.profile {
                g.profile = None;
            }
            if !a.emit_joints {
                g.joints = None;
            }
        }
    }
    report.timing.shift_insert(0, "parse".into(), parse_s);
    if let Some(t) = report.timing.get_mut("total") {
        *t += parse_s;
    }
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    // render everything before writing anything, so a failure leaves nothing half-done
    let json = serde_json::to_string_pretty(&report)?;
    if let Some(path) = &a.csv {
        report::write_atomic(path, report::csv(&report).as_bytes())?;
    }
    match a.json.as_deref() {
        Some("-") => println!("{json}"),
        Some(path) => {
            report::write_atomic(std::path::Path::new(path), json.as_bytes())?;
            if !a.quiet {
                print!("{}", report::table(&report, a.top));
            }
        }
        None => {
            if !a.quiet {
                println!(
                    "{}: {} grasps, {} samples, {} body points, {} obstacles; cost by {}",
                    a.scene.display(),
                    report.grasps.len(),
                    report.samples,
                    report.body_points,
                    report.obstacles.len(),
                    report.backend
                );
                print!("{}", report::table(&report, a.top));
            }
        }
    }
    Ok(())
}

fn check_cmd(path: &std::path::Path, json: bool, plot: Option<&std::path::Path>) -> Result<()> {
    let s = Scene::load(path)?;
    if let Some(dir) = plot {
        for f in report::plot::body_spheres(&s, dir)? {
            eprintln!("wrote {}", f.display());
        }
    }
    let smallest = s
        .obstacles
        .iter()
        .map(|o| o.min_dimension)
        .fold(f64::INFINITY, f64::min);
    if json {
        let out = serde_json::json!({
            "ok": true,
            "scene": path.display().to_string(),
            "urdf": s.urdf.display().to_string(),
            "dof": s.chain.dof(),
            "body_point_count": s.body_points.len(),
            "body_points": s.body_points.points.iter().map(|p| serde_json::json!({"link": p.link, "offset": p.offset, "radius": p.radius})).collect::<Vec<_>>(),
            "sphere_fit": s.body_points.fits,
            "allowed_contacts": s.allowed_contacts.iter().map(|(o, l)| serde_json::json!({"obstacle": o, "links": l})).collect::<Vec<_>>(),
            "warnings": s.warnings,
            "samples": s.trajectory.len(),
            "grasps": s.grasps.len(),
            "obstacles": s.obstacles.iter().map(|o| serde_json::json!({"name": o.name, "planes": o.planes.len()})).collect::<Vec<_>>(),
            "smallest_obstacle_dimension": smallest.is_finite().then_some(smallest),
            "delta": s.delta,
            "ik_branches": s.branches,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        println!(
            "{}: ok: {} ({} dof), {} body points, {} samples, {} grasps, {} obstacles, delta {}",
            path.display(),
            s.urdf.display(),
            s.chain.dof(),
            s.body_points.len(),
            s.trajectory.len(),
            s.grasps.len(),
            s.obstacles.len(),
            s.delta
        );
        for f in &s.body_points.fits {
            println!(
                "  {:<20} {:>2} hull(s) {:>4} spheres, overshoot {:.1} mm (tolerance {:.1} mm)",
                f.link,
                f.hulls,
                f.spheres,
                f.overshoot * 1e3,
                f.tolerance * 1e3
            );
        }
        for w in &s.warnings {
            eprintln!("warning: {w}");
        }
    }
    Ok(())
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Fk {
            chain,
            q,
            all,
            json,
        } => fk(&chain, &q, all, json),
        Command::Ik(a) => ik_cmd(a),
        Command::Sweep(a) => sweep_cmd(a),
        Command::Check { scene, json, plot } => check_cmd(&scene, json, plot.as_deref()),
        Command::Adapters { json } => adapters_cmd(json),
        Command::Live(a) => live_cmd(a),
        Command::Bench {
            what: None | Some(BenchWhat::Pipeline),
            grasps,
            steps,
            boxes,
            seed,
            adapter,
            no_scaling,
            tolerance,
            json,
            ..
        } => bench_pipeline(
            grasps,
            steps,
            boxes.unwrap_or(10),
            seed,
            tolerance,
            adapter,
            !no_scaling,
            json,
        ),
        Command::Bench {
            what: Some(BenchWhat::Cost),
            steps,
            boxes,
            sizes,
            points,
            adapter,
            seed,
            json,
            ..
        } => bench_cost(
            steps,
            boxes.unwrap_or(1),
            &sizes,
            points,
            adapter,
            seed,
            json,
        ),
        Command::Bench {
            what: Some(BenchWhat::Ik),
            urdf,
            base,
            tip,
            samples,
            trajectories,
            seed,
            json,
            ..
        } => {
            let chain = Chain::from_urdf_file(&urdf, &base, &tip)?;
            let opts = postgrasp::bench::IkBenchOptions {
                samples,
                trajectories,
                seed,
            };
            let r = postgrasp::bench::ik_bench(&chain, &opts);
            if json {
                println!("{}", serde_json::to_string_pretty(&r)?);
            } else {
                println!(
                    "bench ik: {} on {} thread(s), seed {seed}",
                    r.chain, r.threads
                );
                println!(
                    "  cold (from mid-limits, 5 ms budget, tol 1e-5): success {:.2} %, mean restarts {:.2}",
                    r.cold_success_percent, r.cold_mean_restarts
                );
                print_timing("cold", &r.cold);
                println!(
                    "  warm (seed ± 0.05 rad, tol 1e-6): success {:.2} %",
                    r.warm_success_percent
                );
                print_timing("warm", &r.warm);
                println!(
                    "  trajectories ({} samples, tol 1e-6): success {:.2} %",
                    r.trajectory_samples, r.trajectory_success_percent
                );
                print_timing("trajectory, one core", &r.trajectory_one_core);
                println!(
                    "  IK samples/s: one core {:.0}, all cores {:.0}",
                    r.ik_samples_per_s_one_core, r.ik_samples_per_s_all_cores
                );
            }
            Ok(())
        }
    }
}

fn main() -> ExitCode {
    if std::env::var_os("XDG_RUNTIME_DIR").is_none()
        && std::env::var_os("NODEVICE_SELECT").is_none()
    {
        // Mesa's device-select layer prints two harmless errors without XDG_RUNTIME_DIR.
        // SAFETY: first thing in main, before any thread exists.
        unsafe { std::env::set_var("NODEVICE_SELECT", "1") };
    }
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

//! `postgrasp bench`: the pipeline, the cost alone, and IK.

use std::path::PathBuf;

use anyhow::{Result, bail};
use postgrasp::bench::{PipelineOptions, RANDOM_FRAMES, random_cost_case, time_backend};
use postgrasp::cost::CostBackend;
use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::gpu::{GpuBackend, GpuOptions};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::memory::{self, MemoryEstimate};
use postgrasp::report::bench as text;
use postgrasp::robot::Chain;

use super::{MemoryArgs, count_at_least, parse_list};

#[derive(Clone, Copy, clap::ValueEnum)]
enum BenchWhat {
    /// Parse, IK, pack, cost, narrow phase and rank on a synthetic Panda scene.
    Pipeline,
    /// The cost alone, CPU and GPU side by side on the same random batches.
    Cost,
    /// Single-pose cold and warm IK, and 100-sample trajectories.
    Ik,
}

#[derive(clap::Args)]
pub struct BenchArgs {
    /// What to measure: pipeline (default), cost or ik.
    what: Option<BenchWhat>,
    /// Grasps in the synthetic scene (pipeline).
    #[arg(long, default_value_t = 10_000, allow_negative_numbers = true,
          value_parser = count_at_least("--grasps", 1))]
    grasps: usize,
    /// Trajectory samples (pipeline, cost).
    #[arg(long, default_value_t = 100, allow_negative_numbers = true,
          value_parser = count_at_least("--steps", 2))]
    steps: usize,
    /// Box obstacles (pipeline: default 10; cost: default 1).
    #[arg(long, allow_negative_numbers = true, value_parser = count_at_least("--boxes", 1))]
    boxes: Option<usize>,
    /// Pieces per box (pipeline): each box given as one object of this many boxes that
    /// tile it, scored by its nearest piece, as a decomposed mesh is.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true,
          value_parser = count_at_least("--pieces", 1))]
    pieces: usize,
    /// Batch sizes in grasps (cost), comma separated.
    #[arg(long, default_value = "1,100,10000,100000", allow_hyphen_values = true)]
    sizes: String,
    /// Body points per sample (cost).
    #[arg(long, default_value_t = 20, allow_negative_numbers = true,
          value_parser = count_at_least("--points", 1))]
    points: usize,
    /// GPU adapter: index or name (see `postgrasp adapters`); software ones included.
    #[arg(long)]
    adapter: Option<String>,
    /// CPU backends only: no GPU adapter is opened (pipeline, cost).
    #[arg(long, conflicts_with = "adapter")]
    no_gpu: bool,
    /// Also time the f64 reference backend (pipeline, cost): the one the others are
    /// tested against, several times slower.
    #[arg(long)]
    reference: bool,
    /// Skip the scaling table (pipeline).
    #[arg(long)]
    no_scaling: bool,
    /// Sphere-fit tolerance of the body spheres (pipeline; m; default the scene
    /// default, 0.01): fewer spheres, faster, looser.
    #[arg(long, allow_negative_numbers = true)]
    tolerance: Option<f64>,
    /// This machine's f32 FMA peak (pipeline; GFLOP/s, all threads) instead of
    /// measuring it.
    #[arg(long, allow_negative_numbers = true)]
    peak_gflops: Option<f64>,
    /// This machine's memory read bandwidth (pipeline; GB/s) instead of measuring it.
    #[arg(long, allow_negative_numbers = true)]
    bandwidth: Option<f64>,
    /// URDF file (ik; default: the shipped Panda).
    #[arg(long)]
    urdf: Option<PathBuf>,
    /// Base link (ik).
    #[arg(long, default_value = "panda_link0")]
    base: String,
    /// Tip link (ik).
    #[arg(long, default_value = "panda_hand_tcp")]
    tip: String,
    /// Random configurations (ik).
    #[arg(long, default_value_t = 10_000, allow_negative_numbers = true,
          value_parser = count_at_least("--samples", 1))]
    samples: usize,
    /// 100-sample trajectories (ik).
    #[arg(long, default_value_t = 500, allow_negative_numbers = true,
          value_parser = count_at_least("--trajectories", 1))]
    trajectories: usize,
    /// Seed.
    #[arg(long, default_value_t = 7)]
    seed: u64,
    /// Print JSON.
    #[arg(long)]
    json: bool,
    #[command(flatten)]
    memory: MemoryArgs,
}

/// The GPU for a bench: the one asked for, or the preferred one (software included:
/// a bench shows it beside the CPU), or none with a note.
fn bench_gpu(a: &BenchArgs) -> Option<GpuBackend> {
    if a.no_gpu {
        return None;
    }
    let adapter = a.adapter.clone();
    match GpuBackend::new(&GpuOptions {
        adapter,
        ..Default::default()
    }) {
        Ok(g) => Some(g),
        Err(e) => {
            eprintln!("note: {e}; CPU only");
            None
        }
    }
}

pub fn run(a: BenchArgs) -> Result<()> {
    let budget = memory::budget(a.memory.max_memory);
    match a.what.unwrap_or(BenchWhat::Pipeline) {
        BenchWhat::Pipeline => pipeline(&a, budget),
        BenchWhat::Cost => cost(&a, budget),
        BenchWhat::Ik => ik(&a, budget),
    }
}

fn pipeline(a: &BenchArgs, budget: u64) -> Result<()> {
    let boxes = a.boxes.unwrap_or(10);
    if let Some(t) = a.tolerance {
        postgrasp::robot::SphereFitParams {
            tolerance: t,
            ..Default::default()
        }
        .validate()
        .map_err(|m| anyhow::anyhow!("--tolerance: {m}"))?;
    }
    // the synthetic Panda: 12 frames of spheres (none direct with the fitted spheres,
    // so all 12 kept for the live frames), 7 joints; the batch is packed twice at most
    // (CPU and GPU side by side share it)
    memory::sweep_estimate(&memory::SweepSizes {
        grasps: a.grasps,
        branches: 1,
        samples: a.steps,
        frames: 12,
        direct: 0,
        clustered: 12,
        dof: 7,
        obstacles: boxes,
        ..Default::default()
    })
    .check(budget)
    .map_err(|e| anyhow::anyhow!("--grasps/--steps: {e}"))?;
    let opts = PipelineOptions {
        grasps: a.grasps,
        samples: a.steps,
        boxes,
        seed: a.seed,
        tolerance: a.tolerance,
        pieces: a.pieces,
    };
    let mut cpu = CpuBackend::new();
    let mut reference = ReferenceBackend::new();
    let mut gpu = bench_gpu(a);
    let adapter = gpu.as_ref().map(|g| g.adapter().clone());
    let mut list: Vec<&mut dyn CostBackend> = vec![&mut cpu];
    if a.reference {
        list.push(&mut reference);
    }
    if let Some(g) = gpu.as_mut() {
        list.push(g);
    }
    for (flag, v) in [
        ("--peak-gflops", a.peak_gflops),
        ("--bandwidth", a.bandwidth),
    ] {
        if let Some(v) = v
            && !(v.is_finite() && v > 0.0)
        {
            bail!("{flag}: {v} is not a positive number");
        }
    }
    let limits = postgrasp::bench::MachineLimits::measure(a.peak_gflops, a.bandwidth);
    let mut r = postgrasp::bench::pipeline_bench(&opts, &mut list, !a.no_scaling, limits)?;
    r.software_adapter = adapter.as_ref().is_some_and(|a| a.device_type == "Cpu");
    r.adapter = adapter;
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{}", text::pipeline_text(&r));
    }
    Ok(())
}

fn cost(a: &BenchArgs, budget: u64) -> Result<()> {
    let boxes = a.boxes.unwrap_or(1);
    let sizes: Vec<usize> = parse_list("--sizes", &a.sizes)?
        .into_iter()
        .enumerate()
        .map(|(i, v)| {
            if v >= 1.0 && v.fract() == 0.0 && v <= 1e12 {
                Ok(v as usize)
            } else {
                bail!(
                    "--sizes: element {} ({v}) is not a whole number of grasps >= 1",
                    i + 1
                )
            }
        })
        .collect::<Result<_>>()?;
    let largest = sizes.iter().copied().max().unwrap_or(1);
    let frames = RANDOM_FRAMES.min(a.points);
    MemoryEstimate::new(
        vec![(
            "frame poses".into(),
            largest as f64 * a.steps as f64 * frames as f64 * 48.0,
            format!(
                "{largest} grasps x {} samples x {frames} frames x 48 B",
                a.steps
            ),
        )],
        "--sizes or --steps",
    )
    .check(budget)?;
    let mut gpu = bench_gpu(a);
    let mut cpu = CpuBackend::new();
    let mut reference = ReferenceBackend::new();
    let mut rows = Vec::new();
    for &n in &sizes {
        let (batch, obstacles) = random_cost_case(n, a.steps, a.points, boxes, a.seed);
        let batch = std::sync::Arc::new(batch);
        rows.push(time_backend(&mut cpu, batch.clone(), &obstacles)?);
        if a.reference {
            rows.push(time_backend(&mut reference, batch.clone(), &obstacles)?);
        }
        if let Some(g) = gpu.as_mut() {
            rows.push(time_backend(g, batch.clone(), &obstacles)?);
        }
    }
    let adapter = gpu.as_ref().map(|g| g.adapter().clone());
    if a.json {
        let out = serde_json::json!({
            "cpu": format!("{} threads", rayon::current_num_threads()),
            "machine": postgrasp::bench::machine(),
            "isa": postgrasp::bench::IsaReport::now(),
            "software_adapter": adapter.as_ref().is_some_and(|a| a.device_type == "Cpu"),
            "adapter": adapter,
            "rows": rows,
        });
        println!("{}", serde_json::to_string_pretty(&out)?);
    } else {
        print!(
            "{}",
            text::cost_text(&rows, adapter.as_ref(), a.steps, a.points, boxes)
        );
    }
    Ok(())
}

fn ik(a: &BenchArgs, budget: u64) -> Result<()> {
    // the bundled Panda, so the bench runs from any folder
    let urdf = match &a.urdf {
        Some(u) => u.clone(),
        None => postgrasp::robot::bundled::panda_urdf()?,
    };
    let chain = Chain::from_urdf_file(&urdf, &a.base, &a.tip)?;
    // per configuration: the truth, its target pose, the solution and timings
    MemoryEstimate::new(
        vec![(
            "configurations".into(),
            a.samples as f64 * (chain.dof() as f64 * 24.0 + 200.0)
                + a.trajectories as f64 * 100.0 * (chain.dof() as f64 * 8.0 + 120.0),
            format!("{} samples, {} trajectories", a.samples, a.trajectories),
        )],
        "--samples or --trajectories",
    )
    .check(budget)?;
    let opts = postgrasp::bench::IkBenchOptions {
        samples: a.samples,
        trajectories: a.trajectories,
        seed: a.seed,
    };
    let r = postgrasp::bench::ik_bench(&chain, &opts);
    if a.json {
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        print!("{}", text::ik_text(&r, a.seed));
    }
    Ok(())
}

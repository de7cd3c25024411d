//! The command line: one file per command, parsing and printing only; the library
//! does the work and `postgrasp::report` holds every output format.

mod adapters;
mod bench;
mod check;
mod fk;
mod grasps;
mod ik;
mod live;
mod sweep;

use std::path::PathBuf;

use anyhow::{Result, bail};
use clap::{Parser, Subcommand};
use postgrasp::cost::CostBackend;
use postgrasp::robot::Chain;

#[derive(Parser)]
#[command(
    name = "postgrasp",
    version,
    about = "Choose robot grasps by what happens after the grasp"
)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Vector instruction set for IK and the CPU cost kernel: avx512, avx2 or scalar
    /// (default: the best this CPU has), so that each path can be measured on one
    /// machine.
    #[arg(long, global = true, value_name = "ISA")]
    isa: Option<String>,
}

#[derive(Subcommand)]
enum Command {
    /// Forward kinematics: the tip pose (or every chain frame) in the base frame.
    Fk(fk::FkArgs),
    /// Inverse kinematics of one tip pose (exits 0 whether or not it converged).
    Ik(ik::IkArgs),
    /// Score every grasp of a scene and rank them (the main job).
    Sweep(sweep::SweepArgs),
    /// Re-score every grasp while obstacles move: IK once, then per frame only the
    /// obstacles change (a track CSV, or JSON lines on stdin).
    Live(live::LiveArgs),
    /// List the GPU adapters wgpu finds, best first, with the limits that matter.
    Adapters(adapters::AdaptersArgs),
    /// Validate a scene without running it: the body spheres and their fit, the
    /// allowed contacts, the memory a sweep needs, what loading noticed.
    Check(check::CheckArgs),
    /// Benchmarks: `bench` (the whole pipeline on a seeded synthetic scene),
    /// `bench cost` (the cost alone, CPU and GPU side by side) and `bench ik`
    /// (TRAC-IK's method on the Panda).
    Bench(bench::BenchArgs),
    /// Antipodal grasps of an object mesh or point cloud for a parallel-jaw gripper
    /// (`object_from_tcp`, usable as a scene's grasp file).
    Grasps(grasps::GraspsArgs),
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
    /// A folder holding ROS packages for `package://` references (repeatable),
    /// searched before ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and upward from the URDF.
    #[arg(long = "package-path", value_name = "DIR")]
    package_paths: Vec<PathBuf>,
}

impl ChainArgs {
    /// The chain's kinematics: no collision mesh is looked up or read.
    fn load(&self) -> Result<Chain> {
        for d in &self.package_paths {
            if !d.is_dir() {
                bail!("--package-path: no such folder '{}'", d.display());
            }
        }
        let opts = postgrasp::robot::UrdfOptions {
            package_paths: self.package_paths.clone(),
            kinematics_only: true,
            ..Default::default()
        };
        Ok(Chain::from_urdf_file_with(
            &self.urdf, &self.base, &self.tip, &opts,
        )?)
    }
}

/// Parse a comma-separated list of numbers, naming the bad element.
fn parse_list(flag: &str, s: &str) -> Result<Vec<f64>> {
    s.split(',')
        .enumerate()
        .map(|(i, t)| {
            let t = t.trim();
            let v: f64 = t.parse().map_err(|_| {
                anyhow::anyhow!("{flag}: element {} ('{t}') is not a number", i + 1)
            })?;
            if !v.is_finite() {
                bail!("{flag}: element {} ('{t}') is not finite", i + 1);
            }
            Ok(v)
        })
        .collect()
}

/// The backend named on the command line. `auto` takes a hardware GPU adapter and
/// never a software one (lavapipe, llvmpipe: slower than the CPU backend); it falls
/// back to the CPU with a note. `gpu` takes whatever `--adapter` selects, software
/// included.
/// Say on stderr what loading `scene` did that took a while and will not be redone
/// (the sphere fit, mesh decompositions), unless `quiet`.
fn first_run_notes(scene: &postgrasp::scene::Scene, quiet: bool) {
    if !quiet {
        for n in scene.first_run_notes() {
            eprintln!("note: {n}");
        }
    }
}

fn make_backend(name: &str, adapter: Option<&str>) -> Result<Box<dyn CostBackend>> {
    let (b, note) = postgrasp::cost::backend_named(name, adapter)
        .map_err(|e| anyhow::anyhow!("--backend: {e}"))?;
    if let Some(n) = note {
        eprintln!("note: {n}");
    }
    Ok(b)
}

/// Where `--json`/`--csv` output goes: `-` is stdout.
enum Sink<'a> {
    Stdout,
    File(&'a std::path::Path),
}

impl<'a> Sink<'a> {
    fn of(s: &'a str) -> Self {
        if s == "-" {
            Sink::Stdout
        } else {
            Sink::File(std::path::Path::new(s))
        }
    }
}

/// A whole number flag; negative values are read (not mistaken for flags) and answered
/// with the real constraint.
fn count_at_least(flag: &'static str, min: i64) -> impl Fn(&str) -> Result<usize, String> + Clone {
    move |s: &str| {
        let v: i64 = s.trim().parse().map_err(|_| {
            format!("'{s}' is not a whole number ({flag} takes a whole number >= {min})")
        })?;
        if v < min {
            return Err(format!("{v} is too small: {flag} must be at least {min}"));
        }
        usize::try_from(v).map_err(|_| format!("{v} does not fit: {flag}"))
    }
}

pub fn run(cli: Cli) -> Result<()> {
    if let Some(name) = &cli.isa {
        let isa: postgrasp::cost::cpu::Isa =
            name.parse().map_err(|e| anyhow::anyhow!("--isa: {e}"))?;
        postgrasp::cost::cpu::Isa::choose(Some(isa)).map_err(|e| anyhow::anyhow!("--isa: {e}"))?;
    }
    match cli.command {
        Command::Fk(a) => fk::run(a),
        Command::Ik(a) => ik::run(a),
        Command::Sweep(a) => sweep::run(a),
        Command::Check(a) => check::run(a),
        Command::Adapters(a) => adapters::run(a),
        Command::Live(a) => live::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Grasps(a) => grasps::run(a),
    }
}

/// `--max-memory SIZE`: the memory budget of a run.
#[derive(clap::Args, Clone, Copy)]
struct MemoryArgs {
    /// Refuse a run estimated above SIZE (bytes, or with K, M, G, T: `4G`); default
    /// half of this machine's memory.
    #[arg(long, value_name = "SIZE", value_parser = postgrasp::memory::parse_size)]
    max_memory: Option<u64>,
}

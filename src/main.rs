//! The `postgrasp` command line. Parsing and printing only; the work is in the library.

use std::path::PathBuf;
use std::process::ExitCode;

use anyhow::{Context, Result, bail};
use clap::{Parser, Subcommand};
use postgrasp::robot::{Chain, Pose, pose_to_matrix};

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

#[derive(Subcommand)]
enum Command {
    /// Forward kinematics: the tip pose (or every chain frame) in the base frame.
    Fk {
        /// URDF file.
        #[arg(long)]
        urdf: PathBuf,
        /// Base link (poses are in its frame).
        #[arg(long)]
        base: String,
        /// Tip link.
        #[arg(long)]
        tip: String,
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

fn fk(urdf: &std::path::Path, base: &str, tip: &str, q: &str, all: bool, json: bool) -> Result<()> {
    let chain = Chain::from_urdf_file(urdf, base, tip)?;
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

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Fk {
            urdf,
            base,
            tip,
            q,
            all,
            json,
        } => fk(&urdf, &base, &tip, &q, all, json),
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::from(2)
        }
    }
}

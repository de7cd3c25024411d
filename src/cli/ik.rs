//! `postgrasp ik`: inverse kinematics of one tip pose.

use anyhow::{Context, Result, bail};
use postgrasp::ik::{self, IkMode, IkParams};
use postgrasp::robot::{Pose, check_coordinates, quat_rotation};

use super::{ChainArgs, count_at_least, parse_list};

#[derive(clap::Args)]
pub struct IkArgs {
    #[command(flatten)]
    chain: ChainArgs,
    /// Target tip pose in the base frame: x,y,z,qx,qy,qz,qw (m; quaternion normalised;
    /// `--wxyz` for w first, cuRobo's order).
    #[arg(long, allow_hyphen_values = true)]
    pose: String,
    /// Read the quaternion of `--pose` as w,x,y,z.
    #[arg(long)]
    wxyz: bool,
    /// Start configuration (default: the middle of the limits).
    #[arg(long, allow_hyphen_values = true)]
    seed: Option<String>,
    /// Task: full (6-DoF), position, planar (x, y, yaw).
    #[arg(long, default_value = "full")]
    mode: String,
    /// Tolerance for position (m) and rotation (rad), in (0, 0.1].
    #[arg(long, default_value_t = 1e-6, allow_negative_numbers = true)]
    tolerance: f64,
    /// Random restarts allowed (at most 100000).
    #[arg(long, default_value_t = 200, allow_negative_numbers = true,
          value_parser = count_at_least("--restarts", 0))]
    restarts: usize,
    /// Seed of the restart generator.
    #[arg(long, default_value_t = 1)]
    rng_seed: u64,
    /// Print JSON: {"converged", "q", "position_error", "rotation_error", "iterations", "restarts", "out_of_reach"}.
    #[arg(long)]
    json: bool,
}

pub fn run(a: IkArgs) -> Result<()> {
    let chain = a.chain.load()?;
    let v = parse_list("--pose", &a.pose)?;
    if v.len() != 7 {
        bail!(
            "--pose: expected 7 numbers x,y,z,qx,qy,qz,qw, got {}",
            v.len()
        );
    }
    check_coordinates(&[v[0], v[1], v[2]]).map_err(|m| anyhow::anyhow!("--pose: {m}"))?;
    let q_xyzw = if a.wxyz {
        [v[4], v[5], v[6], v[3]]
    } else {
        [v[3], v[4], v[5], v[6]]
    };
    let Some(rot) = quat_rotation(q_xyzw) else {
        bail!(
            "--pose: the quaternion ({}, {}, {}, {}) has zero length",
            v[3],
            v[4],
            v[5],
            v[6]
        );
    };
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
    let p = IkParams {
        mode,
        tol_position: a.tolerance,
        tol_rotation: a.tolerance,
        max_restarts: a.restarts,
        seed: a.rng_seed,
        ..IkParams::default()
    };
    if let Err(m) = p.validate() {
        bail!("--tolerance/--restarts: {m}");
    }
    let r = ik::solve_pose(&chain, &p, &target, &seed);
    if a.json {
        // the library's own serialisation, as Python's `pg.ik` gives it
        println!("{}", serde_json::to_string_pretty(&r)?);
    } else {
        println!("converged       {}", r.converged);
        let q: Vec<String> = r.q.iter().map(|v| format!("{v:.9}")).collect();
        println!("q               {}", q.join(","));
        println!("position error  {:.3e} m", r.position_error);
        println!("rotation error  {:.3e} rad", r.rotation_error);
        println!("iterations      {}", r.iterations);
        println!("restarts        {}", r.restarts);
        if let Some(gap) = r.out_of_reach {
            println!(
                "out of reach    proved: the wrist would be {gap:.3e} m beyond the arm's reach"
            );
        }
    }
    Ok(())
}

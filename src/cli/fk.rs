//! `postgrasp fk`: forward kinematics of one configuration.

use anyhow::{Context, Result};
use postgrasp::report::pose_text;
use postgrasp::robot::pose_to_matrix;

use super::{ChainArgs, parse_list};

#[derive(clap::Args)]
pub struct FkArgs {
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
}

pub fn run(a: FkArgs) -> Result<()> {
    let chain = a.chain.load()?;
    let q = parse_list("--q", &a.q)?;
    chain.check_q(&q).context("--q")?;
    let mut data = chain.data();
    chain.forward(&q, &mut data);
    let tip_pose = data.links[chain.tip_index()];
    if a.json {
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
    } else if a.all {
        for (l, p) in chain.chain_links().iter().zip(&data.links) {
            print!("{}", pose_text(&l.name, p));
        }
    } else {
        print!("{}", pose_text(&chain.tip, &tip_pose));
    }
    Ok(())
}

//! `postgrasp grasps`: antipodal grasps of an object mesh or point cloud.

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use postgrasp::grasp::{AntipodalParams, GraspObject, Gripper, synthesize};
use postgrasp::report;

use super::{Sink, count_at_least};

/// The bundled Panda, the default robot.
pub const PANDA_URDF: &str = concat!(
    env!("CARGO_MANIFEST_DIR"),
    "/assets/robots/panda/panda.urdf"
);

#[derive(clap::Args)]
pub struct GraspsArgs {
    /// The object: a mesh (OBJ, STL, PLY) or a point cloud (PLY, PCD, XYZ), object frame.
    object: PathBuf,
    /// Robot URDF carrying the gripper (default: the bundled Panda).
    #[arg(long, value_name = "URDF")]
    robot: Option<PathBuf>,
    /// The TCP link: grasps are `object_from_tcp` for it.
    #[arg(long, default_value = "panda_hand_tcp")]
    tcp: String,
    /// The hand link carrying the two finger joints (default: found from the URDF).
    #[arg(long, value_name = "LINK")]
    hand: Option<String>,
    /// Grasps wanted.
    #[arg(long, default_value_t = 100, allow_negative_numbers = true, value_parser = count_at_least("--count", 1))]
    count: usize,
    /// Friction coefficient of the pads.
    #[arg(long, default_value_t = 0.4, allow_negative_numbers = true)]
    friction: f64,
    /// Seed of the sampling.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// Approach directions per contact pair (rolls about the closing axis).
    #[arg(long, default_value_t = 8, allow_negative_numbers = true, value_parser = count_at_least("--roll-steps", 1))]
    roll_steps: usize,
    /// Most contact pairs tried (default 200 x count, at least 2,000).
    #[arg(long, allow_negative_numbers = true, value_parser = count_at_least("--max-pairs", 1))]
    max_pairs: Option<usize>,
    /// Multiply every object coordinate (a mesh in mm: 0.001).
    #[arg(long, default_value_t = 1.0, allow_negative_numbers = true)]
    scale: f64,
    /// Write the JSON (a scene's grasp file) to FILE, or to stdout with `-` or no value.
    #[arg(long, value_name = "FILE", num_args = 0..=1, default_missing_value = "-")]
    json: Option<String>,
    /// Write CSV (`name,x,y,z,qx,qy,qz,qw,width,quality`) to FILE, or stdout with `-`.
    #[arg(long, value_name = "FILE")]
    csv: Option<String>,
}

pub fn run(a: GraspsArgs) -> Result<()> {
    let urdf = a.robot.clone().unwrap_or_else(|| PathBuf::from(PANDA_URDF));
    let (_, gripper) = Gripper::load(&urdf, &a.tcp, a.hand.as_deref())?;
    let object = GraspObject::load(&a.object, a.scale)?;
    let params = AntipodalParams {
        count: a.count,
        friction: a.friction,
        seed: a.seed,
        roll_steps: a.roll_steps,
        max_pairs: a.max_pairs,
        ..Default::default()
    };
    let t = Instant::now();
    let s = synthesize(&object, &gripper, &params)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.object.display()))?;
    let seconds = t.elapsed().as_secs_f64();
    let name = a.object.display().to_string();
    let kind = object.describe();
    let json =
        serde_json::to_string_pretty(&report::grasps::json(&name, &kind, &gripper, &params, &s))?;
    let csv = report::grasps::csv(&s);
    let (json_sink, csv_sink) = (
        a.json.as_deref().map(Sink::of),
        a.csv.as_deref().map(Sink::of),
    );
    if matches!(json_sink, Some(Sink::Stdout)) && matches!(csv_sink, Some(Sink::Stdout)) {
        anyhow::bail!("--json - and --csv -: only one of them can go to stdout");
    }
    if let Some(Sink::File(p)) = csv_sink {
        report::write_atomic(p, csv.as_bytes())?;
    }
    if let Some(Sink::File(p)) = json_sink {
        report::write_atomic(p, json.as_bytes())?;
    }
    let summary = report::grasps::summary(&name, &kind, &gripper, &params, &s, seconds);
    if matches!(json_sink, Some(Sink::Stdout)) {
        println!("{json}");
        eprint!("{summary}");
    } else if matches!(csv_sink, Some(Sink::Stdout)) {
        print!("{csv}");
        eprint!("{summary}");
    } else {
        print!("{summary}");
    }
    Ok(())
}

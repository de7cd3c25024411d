//! `postgrasp grasps`: grasps of an object mesh or point cloud: antipodal, or learned
//! from a demonstration (the paper's method).

use std::path::PathBuf;
use std::time::Instant;

use anyhow::Result;
use postgrasp::grasp::{AntipodalParams, GraspObject, Gripper, GripperSpec, synthesize};
use postgrasp::report;

use super::{Sink, count_at_least};

/// How each placement is checked (both methods).
#[derive(clap::Args)]
struct CheckArgs {
    /// Coupled fingers, once the hand is re-centred on their touches, may still touch
    /// this far apart (m, each pad's travel).
    #[arg(
        long,
        default_value_t = 0.002,
        allow_negative_numbers = true,
        value_name = "M"
    )]
    max_off_centre: f64,
    /// The open hand must back out this far along its approach free of the object (m;
    /// 0: not checked).
    #[arg(
        long,
        default_value_t = 0.05,
        allow_negative_numbers = true,
        value_name = "M"
    )]
    approach_distance: f64,
    /// The surface each pad presses must be centred at least this far inside the pad's
    /// edge (m).
    #[arg(
        long,
        default_value_t = 0.001,
        allow_negative_numbers = true,
        value_name = "M"
    )]
    pad_margin: f64,
    /// The normal at a touch is the mean over the surface the pad presses to this depth
    /// (m).
    #[arg(
        long,
        default_value_t = 0.001,
        allow_negative_numbers = true,
        value_name = "M"
    )]
    footprint_depth: f64,
    /// Two-contact force closure: grasps in it first (prefer), only those (require), or
    /// the order found (ignore); reported either way.
    #[arg(long, default_value = "prefer", value_name = "MODE")]
    force_closure: postgrasp::grasp::ForceClosure,
    /// Measure how much pose error each grasp tolerates with this many random errors
    /// per step (0: not measured; slower).
    #[arg(
        long,
        default_value_t = 0,
        allow_negative_numbers = true,
        value_name = "N"
    )]
    tolerance_samples: usize,
}

impl CheckArgs {
    /// The check's parameters with the pads' `friction`.
    fn params(&self, friction: f64) -> AntipodalParams {
        AntipodalParams {
            friction,
            max_off_centre: self.max_off_centre,
            approach_distance: self.approach_distance,
            pad_margin: self.pad_margin,
            footprint_depth: self.footprint_depth,
            force_closure: self.force_closure,
            tolerance_samples: self.tolerance_samples,
            ..Default::default()
        }
    }
}

#[derive(clap::Args)]
pub struct GraspsArgs {
    /// The object: a mesh (OBJ, STL, PLY) or a point cloud (PLY, PCD, XYZ), object frame.
    object: PathBuf,
    /// Robot URDF carrying the gripper (default: the bundled Panda).
    #[arg(long, value_name = "URDF")]
    robot: Option<PathBuf>,
    /// The TCP link: grasps are `object_from_tcp` for it (default: panda_hand_tcp,
    /// the bundled Panda's).
    #[arg(long)]
    tcp: Option<String>,
    /// The hand link carrying the finger joints (default: found from the URDF).
    #[arg(long, value_name = "LINK")]
    hand: Option<String>,
    /// The gripper from a TOML file holding a `[gripper]` table: a gripper URDF
    /// (`urdf`, `tcp`, `hand`) or a hand described by its dimensions (`opening`,
    /// `finger`, `pad`, `palm`, `tcp_offset`), instead of --robot's hand.
    #[arg(long, value_name = "FILE", conflicts_with_all = ["robot", "hand"])]
    gripper: Option<PathBuf>,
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
    /// How grasps are made: antipodal (contact pairs in the friction cone) or learned
    /// (the paper's eq. 1-5: contact models from a demonstration, --demo or --model).
    #[arg(long, default_value = "antipodal", value_parser = ["antipodal", "learned"])]
    method: String,
    /// learned: a demonstration file (TOML: object, [[demonstrations]] pose and width).
    #[arg(long, value_name = "FILE", conflicts_with = "model")]
    demo: Option<PathBuf>,
    /// learned: a model saved by --save-model, instead of --demo.
    #[arg(long, value_name = "FILE", conflicts_with = "demo_pose")]
    model: Option<PathBuf>,
    /// learned: one demonstration on OBJECT itself, `object_from_tcp` as
    /// X,Y,Z,QX,QY,QZ,QW (m; quaternion x, y, z, w), instead of --demo.
    #[arg(
        long,
        value_name = "X,Y,Z,QX,QY,QZ,QW",
        allow_hyphen_values = true,
        conflicts_with = "demo",
        requires = "demo_width"
    )]
    demo_pose: Option<String>,
    /// learned: the opening of --demo-pose's grasp (m).
    #[arg(
        long,
        value_name = "M",
        allow_negative_numbers = true,
        requires = "demo_pose"
    )]
    demo_width: Option<f64>,
    /// learned: write the model learned from --demo (or --demo-pose) to FILE (JSON).
    #[arg(long, value_name = "FILE")]
    save_model: Option<PathBuf>,
    #[command(flatten)]
    check: CheckArgs,
    /// learned: candidates sampled and climbed before the best are checked.
    #[arg(long, default_value_t = 1000, allow_negative_numbers = true, value_parser = count_at_least("--candidates", 1))]
    candidates: usize,
    /// Use only the points a depth camera at X,Y,Z (object frame, m) sees (a mesh is
    /// sampled to 5,000 points first): a partial cloud from one viewpoint.
    #[arg(long, value_name = "X,Y,Z", allow_hyphen_values = true)]
    view: Option<String>,
}

pub fn run(a: GraspsArgs) -> Result<()> {
    // the bundled Panda, the default robot
    let urdf = match &a.robot {
        Some(r) => r.clone(),
        None => postgrasp::robot::bundled::panda_urdf()?,
    };
    let tcp = a.tcp.as_deref().unwrap_or("panda_hand_tcp");
    let loaded = match &a.gripper {
        Some(file) => GripperSpec::from_file(file)
            .and_then(|g| g.standalone(&urdf, tcp, &file.display().to_string())),
        None => Gripper::load(&urdf, tcp, a.hand.as_deref()).map(|g| g.1),
    };
    let gripper = loaded.map_err(|e| match &a.tcp {
        // say where a tip no one named came from
        None if e.to_string().contains("'panda_hand_tcp'") => anyhow::anyhow!(
            "{e}; the tip is the default --tcp (panda_hand_tcp, the bundled Panda's): name this robot's TCP link with --tcp"
        ),
        _ => e.into(),
    })?;
    let object = GraspObject::load(&a.object, a.scale)?;
    if let Some(h) = object.size_hint(gripper.max_width) {
        eprintln!("warning: {}: {h}", a.object.display());
    }
    let view = match &a.view {
        Some(v) => {
            let xyz = super::parse_list("--view", v)?;
            if xyz.len() != 3 {
                anyhow::bail!("--view: give X,Y,Z (3 numbers), got {}", xyz.len());
            }
            Some(nalgebra::Vector3::new(xyz[0], xyz[1], xyz[2]))
        }
        None => None,
    };
    if a.method != "learned"
        && (a.demo.is_some()
            || a.model.is_some()
            || a.demo_pose.is_some()
            || a.save_model.is_some())
    {
        anyhow::bail!("--demo, --demo-pose, --model and --save-model are for --method learned");
    }
    // a viewpoint: the points it sees, as a cloud (what a depth camera gives: the
    // generator and its check see nothing else)
    let object = match view {
        Some(v) => object
            .seen_from(v, a.seed)
            .map_err(|e| anyhow::anyhow!("{}: --view: {e}", a.object.display()))?,
        None => object,
    };
    if a.method == "learned" {
        return run_learned(&a, &gripper, &object, view);
    }
    let params = AntipodalParams {
        count: a.count,
        seed: a.seed,
        roll_steps: a.roll_steps,
        max_pairs: a.max_pairs,
        ..a.check.params(a.friction)
    };
    let t = Instant::now();
    let s = synthesize(&object, &gripper, &params)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.object.display()))?;
    let seconds = t.elapsed().as_secs_f64();
    let name = a.object.display().to_string();
    let kind = object.describe();
    let doc = report::grasps::json(&name, &kind, &gripper, &params, &s);
    let summary = report::grasps::summary(&name, &kind, &gripper, &params, &s, seconds);
    write_outputs(&a, doc, &s, summary)
}

/// `--method learned`: learn from --demo (or load --model), generate, check.
fn run_learned(
    a: &GraspsArgs,
    gripper: &Gripper,
    object: &GraspObject,
    view: Option<nalgebra::Vector3<f64>>,
) -> Result<()> {
    use postgrasp::grasp::{LearnedModel, LearnedParams, generate, learn};
    let params = LearnedParams {
        count: a.count,
        candidates: a.candidates,
        seed: a.seed,
        check: a.check.params(a.friction),
        ..Default::default()
    };
    let t = Instant::now();
    if a.save_model.is_some() && a.demo.is_none() && a.demo_pose.is_none() {
        anyhow::bail!("--save-model saves what --demo or --demo-pose teaches");
    }
    let model: LearnedModel = match (&a.demo, &a.model, &a.demo_pose) {
        (Some(_), None, None) | (None, None, Some(_)) => {
            let m = match (&a.demo, &a.demo_pose) {
                (Some(demo), _) => LearnedModel::from_demo_file(demo, gripper, &params)?,
                (None, Some(pose)) => {
                    let v = super::parse_list("--demo-pose", pose)?;
                    if v.len() != 7 {
                        anyhow::bail!(
                            "--demo-pose: give X,Y,Z,QX,QY,QZ,QW (7 numbers), got {}",
                            v.len()
                        );
                    }
                    let rot = postgrasp::robot::quat_rotation([v[3], v[4], v[5], v[6]])
                        .ok_or_else(|| anyhow::anyhow!("--demo-pose: the quaternion is zero"))?;
                    let demo = postgrasp::grasp::Demonstration {
                        object_from_tcp: postgrasp::robot::Pose::from_parts(
                            nalgebra::Translation3::new(v[0], v[1], v[2]),
                            rot,
                        ),
                        width: a.demo_width.unwrap_or(f64::NAN),
                    };
                    learn(object, gripper, &[demo], &params)
                        .map_err(|e| anyhow::anyhow!("{}: {e}", a.object.display()))?
                }
                _ => anyhow::bail!("give --demo FILE or --demo-pose with --demo-width"),
            };
            if let Some(path) = &a.save_model {
                report::write_atomic(path, serde_json::to_string_pretty(&m)?.as_bytes())?;
                eprintln!("wrote {}", path.display());
            }
            m
        }
        (None, Some(path), None) => LearnedModel::load(path)?,
        _ => anyhow::bail!(
            "--method learned needs --demo FILE, --demo-pose with --demo-width, or --model FILE"
        ),
    };
    // a viewpoint's cloud is already the object; the view still turns hands its way
    let s = generate(&model, object, gripper, &params, view)
        .map_err(|e| anyhow::anyhow!("{}: {e}", a.object.display()))?;
    let seconds = t.elapsed().as_secs_f64();
    let name = a.object.display().to_string();
    let kind = object.describe();
    let mut doc = report::grasps::json(&name, &kind, gripper, &params.check, &s);
    doc["method"] = serde_json::json!("learned");
    doc["params"]["count"] = serde_json::json!(params.count);
    doc["params"]["seed"] = serde_json::json!(params.seed);
    doc["params"]["candidates"] = serde_json::json!(params.candidates);
    doc["params"]["demo_width"] = serde_json::json!(model.width);
    if let Some(v) = view {
        doc["params"]["view"] = serde_json::json!([v.x, v.y, v.z]);
    }
    let st = &s.stats;
    let summary = format!(
        "{} learned grasps of {name} ({kind}) for {} (model opening {:.4} m), in {seconds:.3} s\n  of the {} best candidates checked: {} passed, {} open hand hits the object, {} a finger misses, {} touch outside the cone (mu {}), {} near-duplicates\n",
        s.grasps.len(),
        gripper.hand,
        model.width,
        st.pairs,
        s.grasps.len(),
        st.hand_collides,
        st.finger_misses,
        st.contact_outside_cone,
        params.check.friction,
        st.duplicates
    );
    write_outputs(a, doc, &s, summary)
}

fn write_outputs(
    a: &GraspsArgs,
    doc: serde_json::Value,
    s: &postgrasp::grasp::Synthesis,
    summary: String,
) -> Result<()> {
    let json = serde_json::to_string_pretty(&doc)?;
    let csv = report::grasps::csv(s);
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

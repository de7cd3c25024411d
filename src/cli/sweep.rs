//! `postgrasp sweep`: score every grasp of a scene and rank them (the main job).

use std::path::PathBuf;

use anyhow::Result;
use postgrasp::report;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

use super::{MemoryArgs, Sink, count_at_least, make_backend};

#[derive(clap::Args)]
pub struct SweepArgs {
    /// Scene file (TOML); not with --manifest.
    #[arg(required_unless_present = "manifest", conflicts_with = "manifest")]
    scene: Option<PathBuf>,
    /// Sweep every scene of a manifest (one scene path a line, relative to it), each
    /// into its own JSON under --out-dir; scenes whose output exists are skipped.
    #[arg(long, value_name = "FILE", requires = "out_dir")]
    manifest: Option<PathBuf>,
    /// With --manifest: only shard I of N (0-based), every N-th scene from the I-th.
    #[arg(
        long,
        value_name = "I/N",
        requires = "manifest",
        allow_hyphen_values = true
    )]
    shard: Option<postgrasp::shard::Shard>,
    /// With --manifest: the folder of the per-scene reports (made if missing).
    #[arg(long, value_name = "DIR", requires = "manifest")]
    out_dir: Option<PathBuf>,
    /// Cost backend: auto (a hardware GPU adapter if any, never a software one; else
    /// the CPU, with a note), cpu (f32 SIMD), reference (the f64 CPU reference the
    /// others are tested against), gpu (any adapter, software included).
    #[arg(long, default_value = "auto")]
    backend: String,
    /// Pick the GPU adapter by index or name, `NAME@BACKEND` to tell two of the same
    /// name apart (see `postgrasp adapters`).
    #[arg(long)]
    adapter: Option<String>,
    /// Write the JSON report to FILE, or to stdout with `-` (then no table).
    #[arg(long)]
    json: Option<String>,
    /// Write one CSV row per grasp to FILE, or to stdout with `-` (then no table).
    #[arg(long)]
    csv: Option<String>,
    /// Show only the best N grasps in the table.
    #[arg(long, allow_negative_numbers = true, value_parser = count_at_least("--top", 1))]
    top: Option<usize>,
    /// Include each grasp's joint trajectory in the JSON (chain order, base to tip).
    #[arg(long)]
    emit_joints: bool,
    /// Include each grasp's per-step cost profile in the JSON.
    #[arg(long)]
    profile: bool,
    /// Include each grasp's IK targets in the JSON (`base_from_tcp` per sample,
    /// x,y,z,qx,qy,qz,qw), feasible or not: for independent checks.
    #[arg(long)]
    emit_targets: bool,
    /// No progress bar and no table: only the `best:` line (errors and warnings
    /// still go to stderr).
    #[arg(long)]
    quiet: bool,
    /// Leave the wall-clock `timing` out of the JSON and the table, so that two runs
    /// can be diffed.
    #[arg(long)]
    no_timing: bool,
    /// Write pictures (PNG and SVG) into DIR: cost per grasp, per-sample profiles of
    /// the best grasps, top and side views of the scene with the best and worst arm.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// Write an interactive 3D view (one self-contained HTML file, offline) to FILE:
    /// the arm's hulls along the selected grasp's motion, obstacles, grasps, the table.
    #[arg(long, value_name = "FILE")]
    html: Option<PathBuf>,
    /// With --html: how many of the best grasps have their motion embedded at every
    /// step (the others at 9 evenly spaced steps).
    #[arg(long, value_name = "N", requires = "html", allow_negative_numbers = true,
          value_parser = count_at_least("--html-full", 1))]
    html_full: Option<usize>,
    /// Order the feasible grasps: cost (J), cost-then-score (ties, such as the zero
    /// cost of motions far from every obstacle, by the generator's score) or
    /// weighted:W (J - W * score).
    #[arg(long, default_value = "cost", value_name = "RULE")]
    rank: sweep::RankRule,
    /// Write the collision-free grasps, best first, as moveit_msgs/Grasp messages in
    /// JSON to FILE (grasp_pose of the end effector's parent link, in the base frame).
    #[arg(long, value_name = "FILE")]
    grasps_out: Option<PathBuf>,
    /// With --grasps-out: the link whose pose grasp_pose gives (default: the SRDF's
    /// end effector parent_link on the chain, else the chain's tip).
    #[arg(long, value_name = "LINK", requires = "grasps_out")]
    grasp_link: Option<String>,
    #[command(flatten)]
    memory: MemoryArgs,
}

pub fn run(a: SweepArgs) -> Result<()> {
    if let Some(m) = &a.manifest {
        return run_manifest(&a, m);
    }
    let Some(scene_path) = a.scene.clone() else {
        anyhow::bail!("give a scene, or --manifest FILE --out-dir DIR");
    };
    let t = std::time::Instant::now();
    let scene = Scene::load(&scene_path)?;
    let parse_s = t.elapsed().as_secs_f64();
    super::first_run_notes(&scene, a.quiet);
    if a.html.is_some() {
        // before the sweep: a page too large for a browser is refused now
        report::viewer::check_size(scene.grasps.len())?;
    }
    let mut backend = make_backend(&a.backend, a.adapter.as_deref())?;
    let opts = SweepOptions {
        // the pictures need the profiles and the joints; the 3D view the joints
        profile: a.profile || a.plot.is_some(),
        emit_joints: a.emit_joints || a.plot.is_some() || a.html.is_some(),
        emit_targets: a.emit_targets,
        progress: !a.quiet,
        cpu_fallback: a.backend == "auto",
        max_memory: a.memory.max_memory,
        ..Default::default()
    };
    let grasp_link = match &a.grasps_out {
        Some(_) => Some(
            report::moveit::grasp_link(&scene, a.grasp_link.as_deref())
                .map_err(anyhow::Error::msg)?,
        ),
        None => None,
    };
    let (mut report, trajectory) = sweep::run_with_trajectory(&scene, backend.as_mut(), &opts)?;
    report.rank_by(a.rank).map_err(anyhow::Error::msg)?;
    let grasps_out = match &grasp_link {
        Some(link) => Some(serde_json::to_string_pretty(
            &report::moveit::grasps_document(&report, &scene, &trajectory, link)
                .map_err(anyhow::Error::msg)?,
        )?),
        None => None,
    };
    let html = match &a.html {
        Some(_) => {
            let mut params = report::viewer::ViewerParams::default();
            if let Some(n) = a.html_full {
                params.full_trajectories = n;
            }
            Some(report::viewer::sweep_page(
                &report,
                &scene,
                &trajectory,
                &params,
            )?)
        }
        None => None,
    };
    if let Some(dir) = &a.plot {
        let mut files = report::plot::cost_bars(&report, &scene, dir)?;
        if !report.ranking.is_empty() {
            files.extend(report::plot::profiles(&report, &scene, 3, dir)?);
            files.extend(report::plot::scene_views(&report, &scene, dir)?);
        }
        for f in files {
            eprintln!("wrote {}", f.display());
        }
    }
    for g in report.grasps.iter_mut() {
        if !a.profile {
            g.profile = None;
        }
        if !a.emit_joints {
            g.joints = None;
        }
    }
    if a.no_timing {
        report.timing.clear();
    } else {
        report.timing.shift_insert(0, "parse".into(), parse_s);
        if let Some(t) = report.timing.get_mut("total") {
            *t += parse_s;
        }
    }
    for w in &report.warnings {
        eprintln!("warning: {w}");
    }
    // render everything before writing anything, so a failure leaves nothing half-done
    let json = serde_json::to_string_pretty(&report)?;
    let csv = report::csv(&report);
    let (json_sink, csv_sink) = (
        a.json.as_deref().map(Sink::of),
        a.csv.as_deref().map(Sink::of),
    );
    if matches!(json_sink, Some(Sink::Stdout)) && matches!(csv_sink, Some(Sink::Stdout)) {
        anyhow::bail!("--json - and --csv -: only one of them can go to stdout");
    }
    if let (Some(path), Some(page)) = (&a.html, &html) {
        report::write_atomic(path, page.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(Sink::File(path)) = csv_sink {
        report::write_atomic(path, csv.as_bytes())?;
    }
    if let Some(Sink::File(path)) = json_sink {
        report::write_atomic(path, json.as_bytes())?;
    }
    if let (Some(path), Some(doc)) = (&a.grasps_out, &grasps_out) {
        report::write_atomic(path, doc.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }

    if matches!(json_sink, Some(Sink::Stdout)) {
        println!("{json}");
    } else if matches!(csv_sink, Some(Sink::Stdout)) {
        print!("{csv}");
    } else if a.quiet {
        print!("{}", report::best_line(&report));
    } else {
        if json_sink.is_none() {
            println!(
                "{}: {} grasps, {} samples, {} body points, {} obstacles; cost by {}",
                scene_path.display(),
                report.grasps.len(),
                report.samples,
                report.body_points,
                report.obstacles.len(),
                report.backend
            );
        }
        print!("{}", report::table(&report, a.top));
    }
    Ok(())
}

/// `--manifest`: every scene of this shard into its own JSON (the `sweep --json`
/// document with `"scene"` added), written whole; done scenes are skipped, a failing
/// one is reported and the rest go on (exit 2 at the end if any failed).
fn run_manifest(a: &SweepArgs, manifest: &std::path::Path) -> Result<()> {
    use postgrasp::shard;
    let all = shard::read_manifest(manifest)?;
    let root = manifest.parent().unwrap_or(std::path::Path::new("."));
    // every name of the whole manifest, so that no shard writes over another's
    shard::output_names(root, &all)?;
    let mine = match a.shard {
        Some(s) => shard::select(&all, s),
        None => all.clone(),
    };
    let out_dir = a.out_dir.clone().unwrap_or_else(|| PathBuf::from("."));
    std::fs::create_dir_all(&out_dir).map_err(|cause| postgrasp::Error::Write {
        path: out_dir.clone(),
        cause,
    })?;
    let mut backend = make_backend(&a.backend, a.adapter.as_deref())?;
    let opts = SweepOptions {
        profile: a.profile,
        emit_joints: a.emit_joints,
        emit_targets: a.emit_targets,
        progress: false,
        cpu_fallback: a.backend == "auto",
        max_memory: a.memory.max_memory,
        ..Default::default()
    };
    let (mut done, mut skipped, mut failed) = (0usize, 0usize, Vec::new());
    for scene_path in &mine {
        let out = out_dir.join(shard::output_name(root, scene_path));
        if out.is_file() {
            skipped += 1;
            continue;
        }
        let result = (|| -> Result<serde_json::Value> {
            let scene = Scene::load(scene_path)?;
            let mut report = sweep::run(&scene, backend.as_mut(), &opts)?;
            if a.no_timing {
                report.timing.clear();
            }
            let mut v = serde_json::to_value(&report)?;
            if let serde_json::Value::Object(m) = &mut v {
                m.shift_insert(
                    0,
                    "scene".into(),
                    serde_json::json!(scene_path.display().to_string()),
                );
            }
            Ok(v)
        })();
        match result {
            Ok(v) => {
                report::write_atomic(&out, serde_json::to_string_pretty(&v)?.as_bytes())?;
                done += 1;
                if !a.quiet {
                    eprintln!("{} -> {}", scene_path.display(), out.display());
                }
            }
            Err(e) => {
                eprintln!("error: {}: {e:#}", scene_path.display());
                failed.push(scene_path.display().to_string());
            }
        }
    }
    let shard_text = a
        .shard
        .map(|s| format!(" (shard {}/{})", s.index, s.count))
        .unwrap_or_default();
    let summary = serde_json::json!({
        "manifest": manifest.display().to_string(),
        "scenes": all.len(),
        "this_shard": mine.len(),
        "done": done,
        "skipped": skipped,
        "failed": failed,
    });
    if a.json.is_some() {
        println!("{}", serde_json::to_string_pretty(&summary)?);
    } else {
        println!(
            "{}{shard_text}: {} scenes here of {}: {done} swept, {skipped} already done, {} failed",
            manifest.display(),
            mine.len(),
            all.len(),
            failed.len()
        );
    }
    if !failed.is_empty() {
        anyhow::bail!(
            "{} of {} scenes failed: {}",
            failed.len(),
            mine.len(),
            failed.join(", ")
        );
    }
    Ok(())
}

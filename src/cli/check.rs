//! `postgrasp check`: validate a scene without running it.

use std::path::PathBuf;

use anyhow::Result;
use postgrasp::memory::{self, human};
use postgrasp::report;
use postgrasp::scene::Scene;
use postgrasp::sweep::SweepOptions;

use super::MemoryArgs;

#[derive(clap::Args)]
pub struct CheckArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Print a JSON summary.
    #[arg(long)]
    json: bool,
    /// Draw the body spheres over the link hulls into DIR (body_spheres.png, .svg).
    #[arg(long, value_name = "DIR")]
    plot: Option<PathBuf>,
    #[command(flatten)]
    memory: MemoryArgs,
}

pub fn run(a: CheckArgs) -> Result<()> {
    let path = &a.scene;
    let s = Scene::load(path)?;
    if let Some(dir) = &a.plot {
        for f in report::plot::body_spheres(&s, dir)? {
            eprintln!("wrote {}", f.display());
        }
    }
    let smallest = s
        .obstacles
        .iter()
        .map(|o| o.min_dimension)
        .fold(f64::INFINITY, f64::min);
    let estimate = s.memory_estimate(&SweepOptions::default(), s.trajectory.len());
    let budget = memory::budget(a.memory.max_memory);
    let fits = estimate.check(budget);
    // the carried object against the obstacles, along the trajectory as given
    let placed = postgrasp::verdict::ObstaclesAt::of_scene(&s)?;
    let object_warning = placed.object_in_collision(&s.trajectory);
    let fixed_warnings = placed.fixed_links_in_contact();
    let warnings: Vec<String> = s
        .warnings
        .iter()
        .cloned()
        .chain(s.self_pairs.reference_warning())
        .chain(object_warning)
        .chain(fixed_warnings)
        .collect();
    if a.json {
        let out = serde_json::json!({
            "ok": fits.is_ok(),
            "scene": path.display().to_string(),
            "urdf": s.urdf.display().to_string(),
            "robot": {
                "urdf": s.urdf.display().to_string(),
                "expanded_with": s.chain.expanded_with,
                "base": s.chain.base,
                "tip": s.chain.tip,
                "joints": s.chain.dofs.iter().map(|d| d.name.as_str()).collect::<Vec<_>>(),
                "mimic_joints": s.chain.dofs.iter().filter_map(|d| d.mimic.map(|m| serde_json::json!({"joint": d.name, "follows": s.chain.dofs[m.source].name, "multiplier": m.multiplier, "offset": m.offset}))).collect::<Vec<_>>(),
                "meshes": s.chain.mesh_files,
                "skipped_meshes": s.chain.skipped_meshes.iter().map(|(l, f)| serde_json::json!({"link": l, "reference": f})).collect::<Vec<_>>(),
                "srdf": s.srdf.as_ref().map(|d| serde_json::json!({
                    "path": d.path.display().to_string(),
                    "found": s.srdf_found,
                    "robot": d.robot,
                    "groups": d.groups,
                    "group_states": d.group_states,
                    "end_effectors": d.end_effectors,
                    "disabled_collisions": d.disabled_collisions,
                })),
            },
            "dof": s.chain.dof(),
            "body_point_count": s.body_points.len(),
            "body_points": s.body_points.points.iter().map(|p| serde_json::json!({"link": p.link, "offset": p.offset, "radius": p.radius})).collect::<Vec<_>>(),
            "sphere_fit": s.body_points.fits,
            "allowed_contacts": s.allowed_contacts.iter().map(|(o, l)| serde_json::json!({"obstacle": o, "links": l})).collect::<Vec<_>>(),
            "self_collision": {
                "checked": s.self_pairs.checked_names(&s.chain).collect::<Vec<_>>(),
                "left_out": s.self_pairs.excluded.iter().map(|(a, b, why)| serde_json::json!({"links": [a, b], "why": why})).collect::<Vec<_>>(),
            },
            "object": s.object.as_ref().map(|o| serde_json::json!({
                "describe": o.describe,
                "allowed": o.allowed,
                "allowed_from": o.allowed_from,
                "checked": o.checked.iter().map(|&i| s.chain.links[s.self_pairs.links[i].link].name.as_str()).collect::<Vec<_>>(),
                "mesh_parts": o.parts.len(),
            })),
            "warnings": warnings,
            "first_run_notes": s.first_run_notes(),
            "samples": s.trajectory.len(),
            "grasps": s.grasps.len(),
            "obstacles": s.obstacles.iter().map(|o| serde_json::json!({"name": o.name, "group": o.group, "planes": o.planes.len()})).collect::<Vec<_>>(),
            "decompositions": s.decompositions,
            "exact_meshes": s.exact_meshes.iter().map(|e| serde_json::json!({"file": e.file.display().to_string(), "triangles": e.triangles(), "parts": e.parts.len(), "closed": e.closed(), "pieces": e.pieces.len()})).collect::<Vec<_>>(),
            "smallest_obstacle_dimension": smallest.is_finite().then_some(smallest),
            "delta": s.delta,
            "ik_branches": s.branches,
            "memory": {
                "estimate_bytes": estimate.total_bytes,
                "budget_bytes": budget,
                "parts": estimate.parts.iter().map(|p| serde_json::json!({"part": p.0, "bytes": p.1, "from": p.2})).collect::<Vec<_>>(),
            },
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
        println!("  {}", robot_line(&s.chain));
        if let Some(d) = &s.srdf {
            println!(
                "  srdf: {} ({}): {} groups, {} named states, {} end effectors, {} disabled collision pairs",
                d.path.display(),
                s.srdf_found.as_deref().unwrap_or(""),
                d.groups.len(),
                d.group_states.len(),
                d.end_effectors.len(),
                d.disabled_collisions.len()
            );
        }
        println!("  self-collision: {}", s.self_pairs.summary());
        if let Some(o) = &s.object {
            println!(
                "  carried object: {}; {} link(s) checked against it; may touch it: {} ({})",
                o.describe,
                o.checked.len(),
                if o.allowed.is_empty() {
                    "none".to_string()
                } else {
                    o.allowed.join(", ")
                },
                o.allowed_from
            );
        }
        println!(
            "  memory: a sweep needs about {} (budget {})",
            human(estimate.total_bytes),
            human(budget as f64)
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
        for d in &s.decompositions {
            println!(
                "  mesh {:<18} {} triangles -> {} convex piece(s), excess volume {}{}",
                d.name,
                d.triangles,
                d.pieces,
                d.excess
                    .map(|e| format!("{:.1} %", e * 100.0))
                    .unwrap_or_else(|| "- (mesh not closed)".into()),
                if d.cached { " (cached)" } else { "" }
            );
        }
        for w in &warnings {
            eprintln!("warning: {w}");
        }
        super::first_run_notes(&s, false);
    }
    Ok(fits?)
}

/// What was read of the robot, from where: "robot: panda_link0 -> panda_hand_tcp,
/// 7 joints; 11 collision meshes (9 upward from the URDF, 2 relative to the URDF)".
fn robot_line(chain: &postgrasp::robot::Chain) -> String {
    let mut routes: Vec<(&'static str, usize)> = Vec::new();
    for m in &chain.mesh_files {
        let label = m.route.label();
        match routes.iter_mut().find(|(l, _)| *l == label) {
            Some((_, n)) => *n += 1,
            None => routes.push((label, 1)),
        }
    }
    let by: Vec<String> = routes.iter().map(|(l, n)| format!("{n} {l}")).collect();
    let expanded = chain
        .expanded_with
        .as_ref()
        .map(|c| format!(", expanded by `{c}`"))
        .unwrap_or_default();
    format!(
        "robot: {} -> {}, {} joints{expanded}; {} collision meshes{}",
        chain.base,
        chain.tip,
        chain.dof(),
        chain.mesh_files.len(),
        if by.is_empty() {
            String::new()
        } else {
            format!(" ({})", by.join(", "))
        }
    )
}

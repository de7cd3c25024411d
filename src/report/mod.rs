//! Reports of a sweep: the ranked table, CSV, pictures, and whole-file writes.

pub mod bench;
pub mod grasps;
pub mod live;
pub mod moveit;
pub use crate::numbering;
pub mod plot;
pub mod viewer;

use std::io::Write;
use std::path::Path;

use crate::error::{Error, Result};
use crate::sweep::SweepReport;

/// Write `bytes` to `path` atomically (a temporary file renamed into place), so a
/// failed run never leaves half a file.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let dir = path
        .parent()
        .filter(|d| !d.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| "out".into());
    let tmp =
        crate::tempfiles::TempPath::new(dir.join(format!(".{name}.tmp{}", std::process::id())));
    let tmp = tmp.path();
    let io = |cause| {
        let _ = std::fs::remove_file(tmp);
        Error::Write {
            path: path.to_path_buf(),
            cause,
        }
    };
    if path.is_dir() {
        return Err(Error::Invalid(format!(
            "{}: is a folder, not a file",
            path.display()
        )));
    }
    let mut f = std::fs::File::create(tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(tmp, path).map_err(io)
}

fn fmt_opt(v: Option<f64>, prec: usize) -> String {
    match v {
        Some(x) => format!("{x:.prec$}"),
        None => "-".into(),
    }
}

/// The ranked table: feasible grasps best first (the best marked `*`), then the
/// infeasible ones with their reasons. `top` limits the ranked rows.
pub fn table(r: &SweepReport, top: Option<usize>) -> String {
    let mut s = String::new();
    s.push_str(&format!(
        "{:>5}  {:>5}  {:<16} {:>14} {:>12}  {:>4}  {:>9}  {:>11}  {:<40}  {:>6}\n",
        "rank",
        "grasp",
        "name",
        "J [1/m]",
        "J/sample",
        "free",
        "colliding",
        "clear [m]",
        "first collision (step, link, obstacle)",
        "branch"
    ));
    let n = top.unwrap_or(usize::MAX);
    for (rank, &i) in r.ranking.iter().take(n).enumerate() {
        let g = &r.grasps[i];
        let first = g
            .first_collision
            .as_ref()
            .map(|f| {
                let what = match f.kind.as_str() {
                    "self" => format!("self: {}", f.obstacle),
                    "object" => "the carried object".into(),
                    _ => f.obstacle.clone(),
                };
                match f.phase.as_str() {
                    "trajectory" => format!("{}, {}, {what}", f.phase_step, f.link),
                    p => format!("{p} {}, {}, {what}", f.phase_step, f.link),
                }
            })
            .unwrap_or_else(|| "-".into());
        s.push_str(&format!(
            "{}{:>4}  {:>5}  {:<16} {:>14.4} {:>12.4}  {:>4}  {:>9}  {:>11}  {:<40}  {:>6}\n",
            if rank == 0 { "*" } else { " " },
            rank + 1,
            numbering::number(g.index),
            g.name,
            g.cost.unwrap_or(f64::NAN),
            g.mean_cost.unwrap_or(f64::NAN),
            if g.collision_free == Some(true) {
                "yes"
            } else {
                "no"
            },
            g.colliding_samples.unwrap_or(0),
            fmt_opt(g.min_clearance, 4),
            first,
            g.branch.map(|b| b.to_string()).unwrap_or_default()
        ));
    }
    if r.ranking.len() > n {
        s.push_str(&format!(
            "  ... {} more feasible grasps\n",
            r.ranking.len() - n
        ));
    }
    let infeasible: Vec<_> = r.grasps.iter().filter(|g| !g.feasible).collect();
    if !infeasible.is_empty() {
        s.push_str(&format!("infeasible: {} grasp(s)\n", infeasible.len()));
        for g in infeasible.iter().take(n.min(20)) {
            s.push_str(&format!(
                "  {:>5}  {:<16} {}\n",
                numbering::number(g.index),
                g.name,
                g.infeasible_reason.as_deref().unwrap_or("")
            ));
        }
        if infeasible.len() > n.min(20) {
            s.push_str(&format!("  ... {} more\n", infeasible.len() - n.min(20)));
        }
    }
    s.push_str(&best_line(r));
    if !r.timing.is_empty() {
        let t: Vec<String> = r
            .timing
            .iter()
            .map(|(k, v)| format!("{k} {:.3} s", v))
            .collect();
        s.push_str(&format!("timing: {}\n", t.join(", ")));
    }
    s.push_str(
        "J = sum over samples, body spheres and obstacles of 1/(d + delta) (paper eq. 11-13): it grows with the number of samples; J/sample compares runs sampled differently\n",
    );
    s
}

/// The one line that says which grasp is best.
pub fn best_line(r: &SweepReport) -> String {
    match r.best {
        Some(b) => format!(
            "best: grasp {} '{}', J = {:.4}{}\n",
            numbering::number(b),
            r.grasps[b].name,
            r.grasps[b].cost.unwrap_or(f64::NAN),
            if r.grasps[b].collision_free == Some(true) {
                ", collision-free"
            } else {
                ", COLLIDES"
            }
        ),
        None => "best: none (no grasp is feasible)\n".into(),
    }
}

/// A CSV field: quoted (quotes doubled) when it holds a comma, a quote or a newline.
pub(crate) fn csv_field(t: &str) -> String {
    if t.contains([',', '"', '\n']) {
        format!("\"{}\"", t.replace('"', "\"\""))
    } else {
        t.to_string()
    }
}

/// One CSV row per grasp, in index order.
pub fn csv(r: &SweepReport) -> String {
    let mut s = String::from(
        "grasp,name,rank,cost,mean_cost,feasible,infeasible_reason,collision_free,colliding_samples,min_clearance,first_step,first_link,first_obstacle,branch,self_colliding_samples,first_kind,object_colliding_samples,generator_score\n",
    );
    let mut rank = vec![None; r.grasps.len()];
    for (k, &i) in r.ranking.iter().enumerate() {
        rank[i] = Some(k + 1);
    }
    let q = csv_field;
    for g in &r.grasps {
        let f = g.first_collision.as_ref();
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            numbering::number(g.index),
            q(&g.name),
            rank[g.index].map(|v| v.to_string()).unwrap_or_default(),
            g.cost.map(|v| format!("{v:.9e}")).unwrap_or_default(),
            g.mean_cost.map(|v| format!("{v:.9e}")).unwrap_or_default(),
            g.feasible,
            q(g.infeasible_reason.as_deref().unwrap_or("")),
            g.collision_free.map(|v| v.to_string()).unwrap_or_default(),
            g.colliding_samples
                .map(|v| v.to_string())
                .unwrap_or_default(),
            g.min_clearance
                .map(|v| format!("{v:.9e}"))
                .unwrap_or_default(),
            f.map(|f| f.step.to_string()).unwrap_or_default(),
            f.map(|f| q(&f.link)).unwrap_or_default(),
            f.map(|f| q(&f.obstacle)).unwrap_or_default(),
            g.branch.map(|v| v.to_string()).unwrap_or_default(),
            g.self_colliding_samples
                .map(|v| v.to_string())
                .unwrap_or_default(),
            f.map(|f| f.kind.clone()).unwrap_or_default(),
            g.object_colliding_samples
                .map(|v| v.to_string())
                .unwrap_or_default(),
            g.generator_score
                .map(|v| format!("{v:.9e}"))
                .unwrap_or_default(),
        ));
    }
    s
}

/// A pose as text: xyz, rpy, quaternion (x y z w) and the 4x4 matrix.
pub fn pose_text(name: &str, p: &crate::robot::Pose) -> String {
    let t = p.translation.vector;
    let (r, pi, y) = p.rotation.euler_angles();
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
    let mut s = format!("{name}\n");
    s += &format!("  xyz  [m]   {:>12.9} {:>12.9} {:>12.9}\n", t.x, t.y, t.z);
    s += &format!("  rpy  [rad] {:>12.9} {:>12.9} {:>12.9}\n", r, pi, y);
    s += &format!(
        "  quat (x y z w) {:.9} {:.9} {:.9} {:.9}\n",
        q.i, q.j, q.k, q.w
    );
    for row in crate::robot::pose_to_matrix(p) {
        s += &format!(
            "  [{:>12.9} {:>12.9} {:>12.9} {:>12.9}]\n",
            row[0], row[1], row[2], row[3]
        );
    }
    s
}

/// The adapter list as text, numbered as `--adapter N` selects them.
pub fn adapters_text(list: &[crate::cost::gpu::AdapterSummary]) -> String {
    let mut s = String::new();
    if list.is_empty() {
        s.push_str("no GPU adapters (the CPU backend needs none)\n");
    }
    for (i, a) in list.iter().enumerate() {
        s += &format!(
            "{i}: {} [{} {}] driver {}{}\n",
            a.name,
            a.backend,
            a.device_type,
            a.driver,
            if a.device_type == "Cpu" {
                " (software: `--backend auto` skips it; select it with --adapter)"
            } else {
                ""
            }
        );
        s += &format!(
            "   --adapter {i} or --adapter '{}@{}'; max storage binding {} MiB, max buffer {} MiB, {} workgroups/dim, {} invocations/workgroup\n",
            a.name,
            a.backend.to_lowercase(),
            a.max_storage_buffer_binding_size >> 20,
            a.max_buffer_size >> 20,
            a.max_compute_workgroups_per_dimension,
            a.max_compute_invocations_per_workgroup
        );
    }
    s
}

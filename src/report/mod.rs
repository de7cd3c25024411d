//! Reports of a sweep: the ranked table, CSV, pictures, and whole-file writes.

pub mod plot;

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
    let tmp = dir.join(format!(".{name}.tmp{}", std::process::id()));
    let io = |source| Error::Io {
        path: path.to_path_buf(),
        source,
    };
    let mut f = std::fs::File::create(&tmp).map_err(io)?;
    f.write_all(bytes).map_err(io)?;
    f.sync_all().map_err(io)?;
    drop(f);
    std::fs::rename(&tmp, path).map_err(io)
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
        "{:>5}  {:>5}  {:<16} {:>14}  {:>4}  {:>9}  {:>11}  {:<40}  {:>6}\n",
        "rank",
        "index",
        "name",
        "cost J [1/m]",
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
            .map(|f| format!("{}, {}, {}", f.step, f.link, f.obstacle))
            .unwrap_or_else(|| "-".into());
        s.push_str(&format!(
            "{}{:>4}  {:>5}  {:<16} {:>14.4}  {:>4}  {:>9}  {:>11}  {:<40}  {:>6}\n",
            if rank == 0 { "*" } else { " " },
            rank + 1,
            g.index,
            g.name,
            g.cost.unwrap_or(f64::NAN),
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
                g.index,
                g.name,
                g.infeasible_reason.as_deref().unwrap_or("")
            ));
        }
        if infeasible.len() > n.min(20) {
            s.push_str(&format!("  ... {} more\n", infeasible.len() - n.min(20)));
        }
    }
    match r.best {
        Some(b) => s.push_str(&format!(
            "best: grasp {b} '{}', J = {:.4}{}\n",
            r.grasps[b].name,
            r.grasps[b].cost.unwrap_or(f64::NAN),
            if r.grasps[b].collision_free == Some(true) {
                ", collision-free"
            } else {
                ", COLLIDES"
            }
        )),
        None => s.push_str("best: none (no grasp is feasible)\n"),
    }
    let t: Vec<String> = r
        .timing
        .iter()
        .map(|(k, v)| format!("{k} {:.3} s", v))
        .collect();
    s.push_str(&format!("timing: {}\n", t.join(", ")));
    s
}

/// One CSV row per grasp, in index order.
pub fn csv(r: &SweepReport) -> String {
    let mut s = String::from(
        "index,name,rank,cost,feasible,infeasible_reason,collision_free,colliding_samples,min_clearance,first_step,first_link,first_obstacle,branch\n",
    );
    let mut rank = vec![None; r.grasps.len()];
    for (k, &i) in r.ranking.iter().enumerate() {
        rank[i] = Some(k + 1);
    }
    let q = |t: &str| {
        if t.contains([',', '"', '\n']) {
            format!("\"{}\"", t.replace('"', "\"\""))
        } else {
            t.to_string()
        }
    };
    for g in &r.grasps {
        let f = g.first_collision.as_ref();
        s.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{},{},{},{}\n",
            g.index,
            q(&g.name),
            rank[g.index].map(|v| v.to_string()).unwrap_or_default(),
            g.cost.map(|v| format!("{v:.9e}")).unwrap_or_default(),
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
        ));
    }
    s
}

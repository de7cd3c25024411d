//! Reports of a live run: the per-frame CSV, the text lines, the latency summary.

use serde::Serialize;

use crate::live::FrameResult;
use crate::numbering::number;

/// Latency over the frames of a live run (s).
#[derive(Debug, Clone, Copy, Serialize)]
pub struct Latency {
    pub mean: f64,
    pub p95: f64,
    pub max: f64,
}

impl Latency {
    /// `None` for no frames.
    pub fn of(results: &[FrameResult]) -> Option<Self> {
        let mut lat: Vec<f64> = results.iter().map(|r| r.latency_s).collect();
        if lat.is_empty() {
            return None;
        }
        lat.sort_by(|x, y| x.total_cmp(y));
        Some(Self {
            mean: lat.iter().sum::<f64>() / lat.len() as f64,
            p95: lat[(lat.len() * 95 / 100).min(lat.len() - 1)],
            max: lat[lat.len() - 1],
        })
    }
}

/// Per-frame costs: `t,best,best_name,<one column per grasp>` (best numbered from 1).
pub fn live_csv(results: &[FrameResult], names: &[String]) -> String {
    let q = super::csv_field;
    let mut csv = String::from("t,best,best_name");
    for n in names {
        csv.push(',');
        csv.push_str(&q(n));
    }
    csv.push('\n');
    for r in results {
        csv.push_str(&format!(
            "{},{},{}",
            r.t,
            r.best.map(|b| number(b).to_string()).unwrap_or_default(),
            q(r.best_name.as_deref().unwrap_or_default())
        ));
        for c in &r.costs {
            csv.push(',');
            if let Some(c) = c {
                csv.push_str(&format!("{c:.9e}"));
            }
        }
        csv.push('\n');
    }
    csv
}

/// One text line per frame, under a header.
pub fn live_table(results: &[FrameResult]) -> String {
    let mut s = format!(
        "{:>8}  {:>5}  {:<16} {:>14}  colliding grasps\n",
        "t [s]", "best", "name", "J best [1/m]"
    );
    for r in results {
        let colliding = r
            .collision_free
            .iter()
            .filter(|c| **c == Some(false))
            .count();
        s += &format!(
            "{:>8.3}  {:>5}  {:<16} {:>14.4}  {colliding}\n",
            r.t,
            r.best
                .map(|b| number(b).to_string())
                .unwrap_or_else(|| "-".into()),
            r.best_name.clone().unwrap_or_else(|| "-".into()),
            r.best.and_then(|b| r.costs[b]).unwrap_or(f64::NAN)
        );
    }
    s
}

//! Benchmarks behind `postgrasp bench`: seeded, reproducible workloads, timed here.

mod cost;
mod ik;
mod pipeline;

pub use cost::*;
pub use ik::*;
pub use pipeline::*;

use serde::Serialize;

/// Summary of a set of timings (µs).
#[derive(Debug, Clone, Serialize)]
pub struct Timing {
    pub count: usize,
    pub mean_us: f64,
    pub median_us: f64,
    pub p95_us: f64,
}

pub(crate) fn summarize(mut t: Vec<f64>) -> Timing {
    t.sort_by(|a, b| a.total_cmp(b));
    let n = t.len().max(1);
    Timing {
        count: t.len(),
        mean_us: t.iter().sum::<f64>() / n as f64,
        median_us: t.get(t.len() / 2).copied().unwrap_or(0.0),
        p95_us: t.get((t.len() * 95) / 100).copied().unwrap_or(0.0),
    }
}

/// A temporary folder under the system's, removed when dropped (errors and panics
/// included). Folders left by killed runs (their process gone) are removed on creation.
pub struct TempDir(std::path::PathBuf);

impl TempDir {
    /// `postgrasp-<what>-<pid>-<n>` under the system temporary folder.
    pub fn new(what: &str) -> crate::Result<Self> {
        static COUNT: std::sync::atomic::AtomicUsize = std::sync::atomic::AtomicUsize::new(0);
        let base = std::env::temp_dir();
        let prefix = format!("postgrasp-{what}-");
        if let Ok(entries) = std::fs::read_dir(&base) {
            for e in entries.flatten() {
                let name = e.file_name().to_string_lossy().into_owned();
                let pid = name
                    .strip_prefix(&prefix)
                    .and_then(|r| r.split('-').next())
                    .and_then(|p| p.parse::<u32>().ok());
                if let Some(pid) = pid
                    && pid != std::process::id()
                    && std::path::Path::new("/proc/self").exists()
                    && !std::path::Path::new(&format!("/proc/{pid}")).exists()
                {
                    let _ = std::fs::remove_dir_all(e.path());
                }
            }
        }
        let n = COUNT.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
        let dir = base.join(format!("{prefix}{}-{n}", std::process::id()));
        std::fs::create_dir_all(&dir).map_err(|cause| crate::Error::Write {
            path: dir.clone(),
            cause,
        })?;
        Ok(Self(dir))
    }

    pub fn path(&self) -> &std::path::Path {
        &self.0
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

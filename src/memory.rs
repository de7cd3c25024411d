//! Memory of a run, estimated before anything large is allocated, and the budget it
//! must fit: a run that would not fit is refused with the estimate and the keys that
//! drive it, instead of aborting or swapping half-way.

use serde::Serialize;

use crate::error::{Error, Result};

/// Share of the machine's physical memory a run may use by default.
pub const DEFAULT_SHARE: f64 = 0.5;
/// The budget when the machine's memory cannot be read (bytes).
pub const FALLBACK_BUDGET: u64 = 8 << 30;

/// The budget (bytes): `max` when given, else [`DEFAULT_SHARE`] of physical memory.
pub fn budget(max: Option<u64>) -> u64 {
    max.unwrap_or_else(|| match physical_memory() {
        Some(b) => (b as f64 * DEFAULT_SHARE) as u64,
        None => FALLBACK_BUDGET,
    })
}

/// Physical memory (bytes) from `/proc/meminfo`; `None` elsewhere.
pub fn physical_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemTotal:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// Back `buf`'s fresh pages with memory now, every thread taking a share (Linux's
/// `MADV_POPULATE_WRITE`), before the threads that fill it write: the kernel then
/// populates the pages in a loop instead of taking one fault per 4 KiB page as the
/// writes reach them (384 MB here: 70 ms of faults on 2 threads against 50 ms). A
/// hint: elsewhere, or on a kernel without it, nothing happens; the contents are left
/// as they are.
pub fn populate<T: Send>(buf: &mut [T]) {
    #[cfg(target_os = "linux")]
    {
        use rayon::prelude::*;
        const PAGE: usize = 4096;
        let bytes = std::mem::size_of_val(buf);
        if bytes < (4 << 20) {
            return;
        }
        let per = (8usize << 20) / std::mem::size_of::<T>().max(1);
        buf.par_chunks_mut(per.max(1)).for_each(|c| {
            let start = c.as_mut_ptr() as usize;
            let end = start + std::mem::size_of_val(c);
            let (lo, hi) = (start.div_ceil(PAGE) * PAGE, end / PAGE * PAGE);
            if hi > lo {
                // SAFETY: [lo, hi) lies within `c`, memory this call borrows mutably;
                // MADV_POPULATE_WRITE only faults the pages in (their contents stay)
                unsafe {
                    libc::madvise(lo as *mut libc::c_void, hi - lo, libc::MADV_POPULATE_WRITE);
                }
            }
        });
    }
    #[cfg(not(target_os = "linux"))]
    let _ = buf;
}

/// Parse a size: bytes, or a number with K, M, G or T (binary: 1K = 1024 B), e.g.
/// `512M`, `4G`, `1.5G`.
pub fn parse_size(s: &str) -> std::result::Result<u64, String> {
    let t = s.trim();
    let (num, mult) = match t.chars().last().map(|c| c.to_ascii_uppercase()) {
        Some('K') => (&t[..t.len() - 1], 1u64 << 10),
        Some('M') => (&t[..t.len() - 1], 1 << 20),
        Some('G') => (&t[..t.len() - 1], 1 << 30),
        Some('T') => (&t[..t.len() - 1], 1 << 40),
        _ => (t, 1),
    };
    let v: f64 = num
        .trim()
        .parse()
        .map_err(|_| format!("'{s}' is not a size (bytes, or a number with K, M, G or T)"))?;
    if !(v.is_finite() && v > 0.0) {
        return Err(format!("'{s}': a size must be > 0"));
    }
    Ok((v * mult as f64).min(u64::MAX as f64) as u64)
}

/// Bytes as people read them.
pub fn human(b: f64) -> String {
    const U: [&str; 5] = ["B", "KiB", "MiB", "GiB", "TiB"];
    let mut v = b;
    let mut i = 0;
    while v >= 1024.0 && i + 1 < U.len() {
        v /= 1024.0;
        i += 1;
    }
    format!("{v:.1} {}", U[i])
}

/// What a run needs (bytes, estimated from the sizes alone), part by part.
#[derive(Debug, Clone, Serialize)]
pub struct MemoryEstimate {
    /// `(part, bytes, how: the sizes that drive it)`.
    pub parts: Vec<(String, f64, String)>,
    pub total_bytes: f64,
    /// The keys or flags to lower.
    pub drivers: String,
}

impl MemoryEstimate {
    pub fn new(parts: Vec<(String, f64, String)>, drivers: impl Into<String>) -> Self {
        let total_bytes = parts.iter().map(|p| p.1).sum();
        Self {
            parts,
            total_bytes,
            drivers: drivers.into(),
        }
    }

    /// `Err(TooLarge)` when the estimate exceeds `budget` bytes.
    pub fn check(&self, budget: u64) -> Result<()> {
        if self.total_bytes <= budget as f64 {
            return Ok(());
        }
        let parts: Vec<String> = self
            .parts
            .iter()
            .filter(|p| p.1 > 0.0)
            .map(|p| format!("{} {} ({})", p.0, human(p.1), p.2))
            .collect();
        Err(Error::TooLarge(format!(
            "the run needs about {} ({}), above the memory budget of {} (--max-memory to change it; the default is half of this machine's memory): lower {}",
            human(self.total_bytes),
            parts.join("; "),
            human(budget as f64),
            self.drivers
        )))
    }
}

/// The sizes a sweep's memory depends on.
#[derive(Debug, Clone, Copy, Default)]
pub struct SweepSizes {
    /// Grasps and IK branches per grasp: `grasps x branches` rows.
    pub grasps: usize,
    pub branches: usize,
    /// Samples per row (approach, trajectory and retreat).
    pub samples: usize,
    /// Frames of body spheres, spheres in direct frames, and frames of more spheres.
    pub frames: usize,
    pub direct: usize,
    pub clustered: usize,
    /// Joints of the chain.
    pub dof: usize,
    pub obstacles: usize,
    /// Per-step profiles and joint trajectories in the report.
    pub profile: bool,
    pub emit_joints: bool,
    /// Scored group by group (no batch kept).
    pub in_groups: bool,
}

/// The memory of a sweep of `grasps x branches` rows of `samples` samples: the packed
/// frame poses (48 B per frame per sample), what the CPU kernel keeps when the batch is
/// re-scored (counted always): the world centres of the `direct` spheres (those in
/// frames of at most [`crate::batch::DIRECT_SPHERES`]; 12 B per sphere per sample) and
/// the poses of the `clustered` frames (those of more; 48 B per frame per sample), the
/// joint trajectories, the per-row results, and the optional profiles and joints in
/// the report. With `in_groups` (a one-shot sweep on the fast CPU backend, scored
/// group by group: `crate::sweep::run`) no batch is kept: the poses are a scratch of
/// one group per thread instead of the three batch parts.
pub fn sweep_estimate(z: &SweepSizes) -> MemoryEstimate {
    let SweepSizes {
        grasps,
        branches,
        samples,
        frames,
        direct,
        clustered,
        dof,
        obstacles,
        profile,
        emit_joints,
        in_groups,
    } = *z;
    let rows = grasps as f64 * branches as f64;
    let k = samples as f64;
    if in_groups {
        // a thread holds one group of rows at a time; no more threads than groups
        let lanes = crate::ik::grasps_per_group(branches);
        let threads = rayon::current_num_threads().min(grasps.div_ceil(lanes)) as f64;
        let group = (lanes.min(grasps) * branches) as f64;
        let mut parts = vec![
            (
                "frame poses of a group per thread".to_string(),
                threads * group * k * frames as f64 * 48.0,
                format!(
                    "{threads} threads x {group} rows x {samples} samples x {frames} frames x 48 B"
                ),
            ),
            (
                "joint trajectories".into(),
                rows * k * dof as f64 * 8.0,
                format!(
                    "{grasps} grasps x {branches} branches x {samples} samples x {dof} joints x 8 B"
                ),
            ),
            (
                "results".into(),
                rows * (160.0 + 8.0 * obstacles as f64) + grasps as f64 * 400.0,
                "per row and grasp".into(),
            ),
        ];
        optional_parts(&mut parts, rows, grasps, k, dof, profile, emit_joints);
        return MemoryEstimate::new(
            parts,
            "trajectory.samples, the number of grasps or ik.branches",
        );
    }
    let mut parts = vec![
        (
            "frame poses".to_string(),
            rows * k * frames as f64 * 48.0,
            format!(
                "{grasps} grasps x {branches} branches x {samples} samples x {frames} frames x 48 B"
            ),
        ),
        (
            "direct sphere centres".into(),
            rows * k * direct as f64 * 12.0,
            format!(
                "x {direct} spheres in frames of at most {} x 12 B",
                crate::batch::DIRECT_SPHERES
            ),
        ),
        (
            "kept poses of clustered frames".into(),
            rows * k * clustered as f64 * 48.0,
            format!(
                "x {clustered} frames of more than {} spheres x 48 B",
                crate::batch::DIRECT_SPHERES
            ),
        ),
        (
            "joint trajectories".into(),
            rows * k * dof as f64 * 8.0,
            format!("x {dof} joints x 8 B"),
        ),
        (
            "results".into(),
            rows * (160.0 + 8.0 * obstacles as f64) + grasps as f64 * 400.0,
            "per row and grasp".into(),
        ),
    ];
    optional_parts(&mut parts, rows, grasps, k, dof, profile, emit_joints);
    MemoryEstimate::new(
        parts,
        "trajectory.samples, the number of grasps or ik.branches",
    )
}

/// The profiles and the joints in the report, when asked for.
fn optional_parts(
    parts: &mut Vec<(String, f64, String)>,
    rows: f64,
    grasps: usize,
    k: f64,
    dof: usize,
    profile: bool,
    emit_joints: bool,
) {
    if profile {
        parts.push(("profiles".into(), rows * k * 8.0 * 4.0, "--profile".into()));
    }
    if emit_joints {
        parts.push((
            "joints in the report".into(),
            grasps as f64 * k * dof as f64 * 8.0 * 4.0,
            "--emit-joints (and its JSON text)".into(),
        ));
    }
}

/// A large f32 buffer whose values start on a 64-byte line, filled in parallel chunk
/// by chunk: each chunk is first touched (zeroed, then filled) by the thread that
/// fills it, so no thread zeroes the whole buffer first. (Transparent huge pages were
/// tried: with this VM's `defrag = madvise` a fill of 240 MB took 0.06 s or, when
/// the kernel compacted memory first, 0.35-0.46 s, against 0.11-0.14 s without.)
#[derive(Debug, Default)]
pub struct LineBuffer {
    buf: Vec<f32>,
    at: usize,
    len: usize,
}

impl LineBuffer {
    /// `len` floats, chunk `i` of `chunk` floats (the last may be shorter) filled by
    /// `fill(i, chunk)` after it was zeroed. `what` names the buffer in the error when
    /// the memory cannot be had.
    pub fn par_filled(
        len: usize,
        chunk: usize,
        what: &str,
        fill: impl Fn(usize, &mut [f32]) + Sync,
    ) -> Result<Self> {
        use rayon::prelude::*;
        use std::mem::MaybeUninit;
        const PAD: usize = 16;
        let total = len
            .checked_add(PAD)
            .ok_or_else(|| Error::TooLarge(format!("{what}: {len} floats overflow")))?;
        let mut buf: Vec<f32> = Vec::new();
        buf.try_reserve_exact(total).map_err(|_| {
            Error::TooLarge(format!(
                "{what}: cannot allocate {}",
                human(total as f64 * 4.0)
            ))
        })?;
        let spare = &mut buf.spare_capacity_mut()[..total];
        let at = spare.as_ptr().align_offset(64).min(PAD);
        let (head, rest) = spare.split_at_mut(at);
        let (body, tail) = rest.split_at_mut(len);
        for v in head.iter_mut().chain(tail.iter_mut()) {
            v.write(0.0);
        }
        body.par_chunks_mut(chunk.max(1))
            .enumerate()
            .for_each(|(i, c)| {
                for v in c.iter_mut() {
                    v.write(0.0);
                }
                // SAFETY: every value of `c` was just written
                let c = unsafe { &mut *(c as *mut [MaybeUninit<f32>] as *mut [f32]) };
                fill(i, c);
            });
        // SAFETY: all `total` values were written (head, every chunk of body, tail)
        unsafe { buf.set_len(total) };
        Ok(Self { buf, at, len })
    }

    /// The values.
    pub fn as_slice(&self) -> &[f32] {
        &self.buf[self.at..self.at + self.len]
    }
}

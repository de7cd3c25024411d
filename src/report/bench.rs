//! Reports of `postgrasp bench`: the text tables of the pipeline, cost and IK benches.

use crate::bench::{CostBenchRow, IkBenchReport, PipelineReport, Timing};
use crate::cost::gpu::AdapterSummary;

/// The pipeline bench as text.
pub fn pipeline_text(r: &PipelineReport) -> String {
    let mut s = format!(
        "bench: {} grasps x {} samples x {} body points x {} boxes{} ({} feasible rows)\n",
        r.grasps,
        r.samples,
        r.body_points,
        r.boxes,
        if r.pieces_per_box > 1 {
            format!(
                " of {} pieces each ({} obstacles)",
                r.pieces_per_box, r.obstacles
            )
        } else {
            String::new()
        },
        r.feasible
    );
    s += &format!(
        "  machine: {}; instruction set {} (this CPU has {})\n",
        r.machine,
        r.isa.used,
        r.isa.available.join(", ")
    );
    if let Some(a) = &r.adapter {
        s += &format!(
            "  adapter: {} ({}, {}){}\n",
            a.name,
            a.backend,
            a.device_type,
            if r.software_adapter {
                ": software, on these same CPU cores; it shows correctness, not GPU speed"
            } else {
                ""
            }
        );
    }
    let t: Vec<String> = r
        .shared
        .iter()
        .map(|(k, v)| format!("{k} {v:.3} s"))
        .collect();
    s += &format!(
        "  shared stages: {} ({:.3e} IK samples/s)\n",
        t.join(", "),
        r.ik_samples_per_s
    );
    s += &format!(
        "  {:<44} {:>9} {:>9} {:>9} {:>9} {:>9} {:>9} {:>10} {:>11} {:>9}\n",
        "backend",
        "upload s",
        "kernel s",
        "readbk s",
        "narrow s",
        "rank s",
        "total s",
        "grasps/s",
        "planes/s",
        "live Hz"
    );
    for b in &r.backends {
        s += &format!(
            "  {:<44} {:>9.3} {:>9.3} {:>9.4} {:>9.3} {:>9.4} {:>9.3} {:>10.0} {:>11.3e} {:>9.1}\n",
            b.backend,
            b.upload_s,
            b.kernel_s,
            b.readback_s,
            b.narrow_s,
            b.rank_s,
            b.end_to_end_s,
            b.grasps_per_s,
            b.plane_evaluations_per_s,
            b.live_hz
        );
    }
    for b in &r.backends {
        s += &format!(
            "  {}: live, 1 of the {} boxes moving and the others kept: {:.1} Hz\n",
            b.backend, r.boxes, b.live_one_moving_hz
        );
    }
    for b in &r.backends {
        if let Some(t) = b.sweep_in_groups_s {
            s += &format!(
                "  {}: the sweep end to end as `postgrasp sweep` runs it, each group of grasps scored right after its IK: {:.3} s\n",
                b.backend, t
            );
        }
    }
    for b in &r.backends {
        if let Some(d) = b.device_kernel_s {
            s += &format!(
                "  {}: kernel {:.4} s in the device's own time (GPU timestamps; {:.4} s on the host){}\n",
                b.backend,
                d,
                b.kernel_s,
                passes_note(b.score_passes)
            );
        }
    }
    let l = &r.limits;
    s += &format!(
        "  machine limits ({}): f32 FMA peak {:.0} GFLOP/s, memory read {:.1} GB/s\n",
        if l.measured { "measured" } else { "as told" },
        l.fma_peak_gflops,
        l.read_gb_per_s
    );
    s += &format!(
        "  a plain kernel at the FMA peak: {:.2e} plane evaluations/s ({} operations a plane; bound decisions skip most)\n",
        l.plain_plane_peak(),
        crate::bench::OPS_PER_PLANE
    );
    for b in &r.backends {
        for (what, evals, kernel, bytes) in [
            (
                "scored once (from the batch's poses)",
                b.plane_evaluations_per_s,
                b.kernel_s,
                b.read_bytes,
            ),
            (
                "re-scored (from what re-scoring keeps, as live)",
                b.rescore_plane_evaluations_per_s,
                b.rescore_kernel_s,
                b.rescore_read_bytes,
            ),
        ] {
            let gbs = bytes as f64 / kernel.max(1e-12) / 1e9;
            s += &format!(
                "  {}, {what}: kernel {kernel:.4} s, {evals:.3e} plane evaluations/s = {:.0} % of that; resident data read at {gbs:.2} GB/s = {:.1} % of the bandwidth\n",
                b.backend,
                100.0 * evals / l.plain_plane_peak(),
                100.0 * gbs / l.read_gb_per_s
            );
        }
    }
    if !r.scaling.is_empty() {
        s += &format!(
            "  scaling (cost only, {} samples x {} points per grasp):\n",
            r.samples, r.body_points
        );
        s += &format!(
            "  {:<44} {:>8} {:>7} {:>10} {:>10} {:>12} {:>12}\n",
            "backend", "grasps", "planes", "kernel s", "readbk s", "samples/s", "planes/s"
        );
        for x in &r.scaling {
            s += &format!(
                "  {:<44} {:>8} {:>7} {:>10.4} {:>10.4} {:>12.3e} {:>12.3e}\n",
                x.backend,
                x.grasps,
                x.planes,
                x.kernel_s,
                x.readback_s,
                x.samples_per_s,
                x.plane_evaluations_per_s
            );
        }
    }
    s
}

/// The cost bench as text.
pub fn cost_text(
    rows: &[CostBenchRow],
    adapter: Option<&AdapterSummary>,
    steps: usize,
    points: usize,
    boxes: usize,
) -> String {
    let mut s = format!(
        "bench cost: {steps} samples x {points} points x {boxes} boxes per grasp; best of 3 after a warm-up\n"
    );
    if let Some(a) = adapter {
        s += &format!("  adapter: {} ({}, {})\n", a.name, a.backend, a.device_type);
        if a.device_type == "Cpu" {
            s += "  note: this adapter is software (Mesa on these CPU cores): it shows correctness, not GPU speed\n";
        }
    }
    s += &format!(
        "  {:<44} {:>8} {:>10} {:>10} {:>10} {:>12} {:>12} {:>8}\n",
        "backend", "grasps", "upload s", "kernel s", "readback s", "samples/s", "planes/s", "GB/s"
    );
    for r in rows {
        s += &format!(
            "  {:<44} {:>8} {:>10.4} {:>10.4} {:>10.4} {:>12.3e} {:>12.3e} {:>8.2}\n",
            r.backend,
            r.grasps,
            r.upload_s,
            r.kernel_s,
            r.readback_s,
            r.samples_per_s,
            r.plane_evaluations_per_s,
            r.gb_per_s
        );
    }
    for r in rows {
        if let Some(d) = r.device_kernel_s {
            s += &format!(
                "  {} at {} grasps: kernel {:.4} s in the device's own time (GPU timestamps), {:.2} GB/s of poses{}\n",
                r.backend,
                r.grasps,
                d,
                r.gb_per_s * r.kernel_s / d.max(1e-12),
                passes_note(r.score_passes)
            );
        }
    }
    s
}

/// ", in N passes ..." where a GPU score was split, else nothing.
fn passes_note(passes: Option<u32>) -> String {
    match passes {
        Some(n) if n > 1 => {
            format!(", in {n} passes over the frames and obstacles (the adapter's loop limit)")
        }
        _ => String::new(),
    }
}

fn timing_line(name: &str, t: &Timing) -> String {
    format!(
        "  {name:<24} mean {:>9.2} µs   median {:>9.2} µs   p95 {:>9.2} µs   (n = {})\n",
        t.mean_us, t.median_us, t.p95_us, t.count
    )
}

/// The IK bench as text.
pub fn ik_text(r: &IkBenchReport, seed: u64) -> String {
    let mut s = format!(
        "bench ik: {} on {} thread(s), seed {seed}\n",
        r.chain, r.threads
    );
    s += &format!(
        "  cold (from mid-limits, 5 ms budget, tol 1e-5): success {:.2} %, mean restarts {:.2}\n",
        r.cold_success_percent, r.cold_mean_restarts
    );
    s += &timing_line("cold", &r.cold);
    s += &format!(
        "  warm (seed ± 0.05 rad, tol 1e-6): success {:.2} %\n",
        r.warm_success_percent
    );
    s += &timing_line("warm", &r.warm);
    s += &format!(
        "  trajectories ({} samples, tol 1e-6): success {:.2} %\n",
        r.trajectory_samples, r.trajectory_success_percent
    );
    s += &timing_line("trajectory, one core", &r.trajectory_one_core);
    s += &format!(
        "  IK samples/s: one core {:.0} (one trajectory at a time), {:.0} (eight side by side in vector lanes); all cores, in lanes {:.0}\n",
        r.ik_samples_per_s_one_core,
        r.ik_samples_per_s_one_core_lanes,
        r.ik_samples_per_s_all_cores
    );
    let h = &r.hard;
    s += &format!(
        "  hard trajectories (60-sample lines turning up to 2.5 rad, {} of {} first poses solved): tracker lost {}, search found a path for {} of them\n",
        h.first_pose_solved, h.trajectories, h.tracker_lost, h.search_found
    );
    s += &format!(
        "  one core: a lost trajectory {:.2} ms (search {:.2} ms), a tracked one {:.3} ms\n",
        h.lost_mean_ms, h.search_mean_ms, h.tracked_mean_ms
    );
    let c = &r.reach;
    s += &format!(
        "  poses within 1 m of the shoulder ({} at random orientations, 200 restarts): {} solved, {} proved out of reach, {} failed unproved\n",
        c.poses, c.reachable, c.proved, c.unproved
    );
    s += &format!(
        "  one core: a solved pose {:.1} µs, a proved one {:.1} µs ({:.1} µs with the bound off), an unproved failure {:.1} µs\n",
        c.reachable_mean_us, c.proved_mean_us, c.proved_without_bound_mean_us, c.unproved_mean_us
    );
    s
}

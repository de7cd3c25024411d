//! `postgrasp live`: re-score every grasp while obstacles move.

use std::io::{BufRead, Write};
use std::path::PathBuf;

use anyhow::{Result, bail};
use postgrasp::live::{Live, MAX_LINE_BYTES, parse_json_frame, read_track};
use postgrasp::report::{self, live::Latency};
use postgrasp::scene::Scene;
use postgrasp::sweep::SweepOptions;

use super::{Sink, make_backend};

#[derive(clap::Args)]
pub struct LiveArgs {
    /// Scene file (TOML).
    scene: PathBuf,
    /// Track CSV: t,obstacle,x,y,z,qx,qy,qz,qw (or t,obstacle,planes,nx,ny,nz,o,...).
    #[arg(long, conflicts_with = "stdin")]
    track: Option<PathBuf>,
    /// Read frames from stdin, one JSON object a line ({"t": s, "obstacles": {...}},
    /// `t` required and not decreasing); answer each with one JSON line.
    #[arg(long)]
    stdin: bool,
    /// Cost backend: auto (a hardware GPU if any, else the CPU), cpu (f32 SIMD),
    /// reference (f64), gpu.
    #[arg(long, default_value = "auto")]
    backend: String,
    /// GPU adapter: index or name (see `postgrasp adapters`).
    #[arg(long)]
    adapter: Option<String>,
    /// Write per-frame costs to a CSV (`-`: stdout): t,best,best_name,<one column per grasp>.
    #[arg(long)]
    out: Option<String>,
    /// Print one JSON document (frames, rate, latency in s) instead of the text lines.
    #[arg(long)]
    json: bool,
    /// Leave the wall-clock fields (latency, rate, setup) out of the JSON, so that runs
    /// can be diffed.
    #[arg(long)]
    no_timing: bool,
    /// Only the summary.
    #[arg(long)]
    quiet: bool,
    /// Write the cost of every grasp over time (PNG and SVG) into DIR.
    #[arg(long)]
    plot: Option<PathBuf>,
    /// With --track: write an interactive 3D view of the recorded track (one
    /// self-contained HTML file): obstacles moving frame by frame, each frame's best grasp.
    #[arg(long, value_name = "FILE")]
    html: Option<PathBuf>,
}

/// Read one line of at most `cap` bytes into `buf`. `Ok(None)` at the end of input;
/// `Ok(Some(false))` for a line that was too long (the rest of it is skipped).
fn read_line_capped(r: &mut impl BufRead, buf: &mut Vec<u8>, cap: usize) -> Result<Option<bool>> {
    buf.clear();
    let mut too_long = false;
    loop {
        let avail = r.fill_buf()?;
        if avail.is_empty() {
            return Ok((!buf.is_empty() || too_long).then_some(!too_long));
        }
        let (take, done) = match avail.iter().position(|b| *b == b'\n') {
            Some(i) => (i + 1, true),
            None => (avail.len(), false),
        };
        if !too_long {
            if buf.len() + take > cap + 1 {
                too_long = true;
                buf.clear();
            } else {
                buf.extend_from_slice(&avail[..take]);
            }
        }
        r.consume(take);
        if done {
            return Ok(Some(!too_long));
        }
    }
}

pub fn run(a: LiveArgs) -> Result<()> {
    if a.html.is_some() && a.track.is_none() {
        bail!(
            "--html records a track: give --track FILE (frames from --stdin are answered, not recorded)"
        );
    }
    let scene = Scene::load(&a.scene)?;
    super::first_run_notes(&scene, a.quiet);
    if a.html.is_some() {
        report::viewer::check_size(scene.grasps.len())?;
    }
    let frames = match (&a.track, a.stdin) {
        (Some(t), false) => Some(read_track(&scene, t)?),
        (None, true) => None,
        _ => bail!("give --track FILE or --stdin"),
    };
    let mut backend = make_backend(&a.backend, a.adapter.as_deref())?;
    let t = std::time::Instant::now();
    let opts = SweepOptions {
        emit_joints: a.html.is_some(),
        ..SweepOptions::default()
    };
    let mut live = Live::new(&scene, backend.as_mut(), &opts)?;
    let setup_s = t.elapsed().as_secs_f64();
    let prepared = live.prepared();
    for w in prepared
        .warnings
        .iter()
        .chain(&prepared.sampling_warning(&scene, None))
    {
        eprintln!("warning: {w}");
    }
    let Some(frames) = frames else {
        // JSON lines: answer every line, errors included, and go on
        let stdin = std::io::stdin();
        let mut input = stdin.lock();
        let mut out = std::io::stdout().lock();
        let mut buf = Vec::new();
        let mut previous_t = None;
        let mut n = 0usize;
        let mut warned = false;
        while let Some(fits) = read_line_capped(&mut input, &mut buf, MAX_LINE_BYTES)? {
            n += 1;
            let answer = if !fits {
                serde_json::json!({ "line": n, "error": format!("the line is longer than {MAX_LINE_BYTES} bytes; skipped") })
            } else {
                let line = String::from_utf8_lossy(&buf);
                if line.trim().is_empty() {
                    continue;
                }
                match parse_json_frame(&scene, &line, previous_t) {
                    Ok(f) => match live.frame(backend.as_mut(), &f) {
                        Ok(r) => {
                            warn_fallback(&live, &mut warned);
                            previous_t = Some(f.t);
                            let mut v = serde_json::to_value(&r)?;
                            if a.no_timing
                                && let Some(o) = v.as_object_mut()
                            {
                                o.remove("latency_s");
                            }
                            v
                        }
                        Err(e) => serde_json::json!({ "line": n, "error": e.to_string() }),
                    },
                    Err(e) => serde_json::json!({ "line": n, "error": e }),
                }
            };
            writeln!(out, "{answer}")?;
            out.flush()?;
        }
        return Ok(());
    };
    let mut results = Vec::with_capacity(frames.len());
    let t_all = std::time::Instant::now();
    let mut warned = false;
    // a GPU holds two frames in flight: the next is on the device while this one is
    // refined and ranked
    live.track(backend.as_mut(), &frames, |live, r| {
        results.push(r);
        warn_fallback(live, &mut warned);
        Ok(())
    })?;
    let total = t_all.elapsed().as_secs_f64();
    // after a device loss the CPU backend holds the batch: it scores what follows
    let fallback = live.fallback().cloned();
    if let Some(b) = live.take_fallback_backend() {
        backend = b;
    }
    let Some(lat) = Latency::of(&results) else {
        bail!("the track holds no frames");
    };
    let rate = results.len() as f64 / total;
    let names: Vec<String> = scene.grasps.iter().map(|g| g.name.clone()).collect();
    if let Some(path) = &a.html {
        // the table's columns: the scene as placed in its file
        let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
        let at_start =
            postgrasp::sweep::score(&scene, live.prepared(), backend.as_mut(), &planes, &opts)?;
        let page = report::viewer::live_page(
            &scene,
            live.prepared(),
            &at_start,
            &frames,
            &results,
            &report::viewer::ViewerParams::default(),
        )?;
        report::write_atomic(path, page.as_bytes())?;
        eprintln!("wrote {}", path.display());
    }
    if let Some(dir) = &a.plot {
        for f in report::plot::live_costs(&results, &names, dir)? {
            eprintln!("wrote {}", f.display());
        }
    }
    let csv = a.out.as_deref().map(Sink::of);
    if let Some(Sink::File(path)) = &csv {
        report::write_atomic(path, report::live::live_csv(&results, &names).as_bytes())?;
    }
    if let Some(Sink::Stdout) = &csv {
        print!("{}", report::live::live_csv(&results, &names));
        return Ok(());
    }
    if a.json {
        let mut out = serde_json::json!({
            "scene": a.scene.display().to_string(),
            "backend": backend.name(),
            "fallback": fallback,
            "grasps": names,
            "frames": results,
        });
        if let Some(o) = out.as_object_mut() {
            if a.no_timing {
                for f in o["frames"].as_array_mut().into_iter().flatten() {
                    if let Some(f) = f.as_object_mut() {
                        f.remove("latency_s");
                    }
                }
            } else {
                o.insert("setup_s".into(), setup_s.into());
                o.insert("rate_hz".into(), rate.into());
                o.insert("latency_s".into(), serde_json::to_value(lat)?);
            }
        }
        println!("{}", serde_json::to_string_pretty(&out)?);
        return Ok(());
    }
    if !a.quiet {
        print!("{}", report::live::live_table(&results));
    }
    println!(
        "{} frames of {} grasps on {}: {rate:.1} frames/s, latency mean {:.3} ms, p95 {:.3} ms (IK and upload once: {setup_s:.3} s)",
        results.len(),
        scene.grasps.len(),
        backend.name(),
        lat.mean * 1e3,
        lat.p95 * 1e3
    );
    Ok(())
}

/// Say once, on stderr, that the GPU was lost and the CPU scores from now on.
fn warn_fallback(live: &Live, warned: &mut bool) {
    if let (false, Some(f)) = (*warned, live.fallback()) {
        eprintln!(
            "warning: live: {} lost its device ({}); frames from t = {} s on are scored on {}",
            f.from, f.reason, f.at_t, f.to
        );
        *warned = true;
    }
}

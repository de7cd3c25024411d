//! Pictures (plotters), each written as PNG and SVG: cost per grasp as bars (the
//! paper's Fig. 3b / 5d), per-step cost profiles of the best grasps, costs over time
//! in live mode (Fig. 7c), and orthographic top and side views of the scene with the
//! arm of the best and the worst grasp.

use std::path::{Path, PathBuf};

use nalgebra::{Matrix3, Vector3};
use plotters::coord::Shift;
use plotters::prelude::*;

use crate::error::{Error, Result};
use crate::live::FrameResult;
use crate::scene::Scene;
use crate::sweep::SweepReport;

const W: u32 = 1000;
const H: u32 = 600;
const FONT: &str = "sans-serif";

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // DejaVu Sans ships in assets/fonts (Bitstream Vera licence), so no system font is needed
        let _ = plotters::style::register_font(
            FONT,
            FontStyle::Normal,
            include_bytes!("../../assets/fonts/DejaVuSans.ttf"),
        );
    });
}

type DrawResult = std::result::Result<(), String>;

fn e2s<E: std::fmt::Display>(e: E) -> String {
    e.to_string()
}

/// Draw one picture (the same body for both backends) into `dir/name.png` and `.svg`.
macro_rules! both {
    ($dir:expr, $name:expr, |$root:ident| $body:block) => {
        both_impl(
            $dir,
            $name,
            (W, H),
            |$root: &DrawingArea<BitMapBackend, Shift>| -> DrawResult { $body },
            |$root: &DrawingArea<SVGBackend, Shift>| -> DrawResult { $body },
        )
    };
}

fn both_impl(
    dir: &Path,
    name: &str,
    size: (u32, u32),
    draw_png: impl Fn(&DrawingArea<BitMapBackend, Shift>) -> DrawResult,
    draw_svg: impl Fn(&DrawingArea<SVGBackend, Shift>) -> DrawResult,
) -> Result<Vec<PathBuf>> {
    register_font();
    writable_dir(dir)?;
    let png = dir.join(format!("{name}.png"));
    let svg = dir.join(format!("{name}.svg"));
    // drawn under temporary names and renamed into place: never half a picture
    // the extension stays last: the encoder goes by it
    let tmp = |p: &Path| {
        dir.join(format!(
            ".{name}.tmp{}.{}",
            std::process::id(),
            p.extension().unwrap_or_default().to_string_lossy()
        ))
    };
    let (png_held, svg_held) = (
        crate::tempfiles::TempPath::new(tmp(&png)),
        crate::tempfiles::TempPath::new(tmp(&svg)),
    );
    let (png_tmp, svg_tmp) = (png_held.path(), svg_held.path());
    let fail = |p: &Path, m: String| {
        let _ = std::fs::remove_file(png_tmp);
        let _ = std::fs::remove_file(svg_tmp);
        Error::Invalid(format!("{}: cannot draw: {m}", p.display()))
    };
    {
        let root = BitMapBackend::new(&png_tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&png, e2s(e)))?;
        draw_png(&root).map_err(|m| fail(&png, m))?;
        root.present().map_err(|e| fail(&png, e2s(e)))?;
    }
    {
        let root = SVGBackend::new(&svg_tmp, size).into_drawing_area();
        root.fill(&WHITE).map_err(|e| fail(&svg, e2s(e)))?;
        draw_svg(&root).map_err(|m| fail(&svg, m))?;
        root.present().map_err(|e| fail(&svg, e2s(e)))?;
    }
    for (t, p) in [(&png_tmp, &png), (&svg_tmp, &svg)] {
        std::fs::rename(t, p).map_err(|cause| {
            let _ = std::fs::remove_file(t);
            Error::Write {
                path: p.clone(),
                cause,
            }
        })?;
    }
    Ok(vec![png, svg])
}

/// Make `dir` (a folder for pictures) and check that files can be written in it, with
/// an error naming it when it is a file or read-only.
fn writable_dir(dir: &Path) -> Result<()> {
    if dir.exists() && !dir.is_dir() {
        return Err(Error::Invalid(format!(
            "{}: is a file, not a folder (--plot takes a folder)",
            dir.display()
        )));
    }
    std::fs::create_dir_all(dir).map_err(|cause| Error::Write {
        path: dir.to_path_buf(),
        cause,
    })?;
    let probe = dir.join(format!(".postgrasp-probe{}", std::process::id()));
    std::fs::write(&probe, b"").map_err(|cause| Error::Write {
        path: dir.to_path_buf(),
        cause,
    })?;
    let _ = std::fs::remove_file(&probe);
    Ok(())
}

/// A tick label for a cost: plain up to 10^4, then with a power of ten (`1.4e5`).
fn tick(v: &f64) -> String {
    let a = v.abs();
    if a == 0.0 {
        "0".into()
    } else if a >= 1e4 {
        format!("{v:.1e}")
    } else if a >= 10.0 {
        format!("{v:.0}")
    } else {
        format!("{v:.2}")
    }
}

/// Green shades for collision-free grasps, red for colliding ones: the same meaning
/// in every picture.
fn verdict_colour(free: bool, n: usize) -> RGBColor {
    const GREENS: [RGBColor; 3] = [
        RGBColor(0, 109, 44),
        RGBColor(49, 163, 84),
        RGBColor(116, 196, 118),
    ];
    const REDS: [RGBColor; 3] = [
        RGBColor(165, 15, 21),
        RGBColor(222, 45, 38),
        RGBColor(251, 106, 74),
    ];
    if free { GREENS[n % 3] } else { REDS[n % 3] }
}

/// Muted fills told apart in the key: obstacle `i`.
fn obstacle_colour(i: usize) -> RGBColor {
    const C: [RGBColor; 6] = [
        RGBColor(110, 110, 130),
        RGBColor(150, 120, 80),
        RGBColor(90, 130, 150),
        RGBColor(140, 100, 140),
        RGBColor(120, 140, 100),
        RGBColor(160, 140, 120),
    ];
    C[i % C.len()]
}

/// Head room above the curves (as a factor of the largest value) that keeps a legend
/// of `entries` lines in the upper right clear of them.
fn legend_headroom(entries: usize) -> f64 {
    1.1 + 0.075 * entries.min(12) as f64
}

fn scene_name(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default()
}

/// Cost per grasp as bars: green collision-free, red colliding, an empty slot with an
/// `x` for infeasible grasps; the best grasp is marked.
pub fn cost_bars(r: &SweepReport, scene: &Scene, dir: &Path) -> Result<Vec<PathBuf>> {
    let n = r.grasps.len();
    let top = r
        .grasps
        .iter()
        .filter_map(|g| g.cost)
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * 1.12;
    let title = format!(
        "Cost per grasp: {} (green free, red colliding, x infeasible)",
        scene_name(&scene.path)
    );
    // every bar labelled: its number, and its name while the names fit
    let label_of = |x: &f64| -> String {
        let i = x.round();
        if (x - i).abs() > 1e-6 || i < 0.0 || i as usize >= n {
            return String::new();
        }
        let g = &r.grasps[i as usize];
        if n <= 12 {
            format!("{} {}", crate::numbering::number(g.index), g.name)
        } else {
            crate::numbering::number(g.index).to_string()
        }
    };
    both!(dir, "cost_per_grasp", |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(&title, (FONT, 22))
            .margin(12)
            .margin_right(24)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(-0.5f64..(n as f64 - 0.5), 0.0..top)
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .x_desc(if n <= 12 {
                "grasp (number, name)"
            } else {
                "grasp number"
            })
            .y_desc("cost J [1/m]")
            .x_labels(n.min(24) + 1)
            .x_label_formatter(&label_of)
            .y_label_formatter(&tick)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .disable_x_mesh()
            .draw()
            .map_err(e2s)?;
        for g in &r.grasps {
            let x = g.index as f64;
            match g.cost {
                Some(c) => {
                    let colour = if g.collision_free == Some(true) {
                        RGBColor(46, 160, 67)
                    } else {
                        RGBColor(215, 48, 39)
                    };
                    chart
                        .draw_series(std::iter::once(Rectangle::new(
                            [(x - 0.38, 0.0), (x + 0.38, c)],
                            colour.filled(),
                        )))
                        .map_err(e2s)?;
                }
                None => {
                    chart
                        .draw_series(std::iter::once(Cross::new(
                            (x, top * 0.02),
                            6,
                            BLACK.stroke_width(2),
                        )))
                        .map_err(e2s)?;
                }
            }
        }
        if let Some(b) = r.best
            && let Some(c) = r.grasps[b].cost
        {
            chart
                .draw_series(std::iter::once(Text::new(
                    format!("best: {}", r.grasps[b].name),
                    (b as f64 - 0.4, c + top * 0.03),
                    (FONT, 15),
                )))
                .map_err(e2s)?;
        }
        Ok(())
    })
}

/// Per-step cost of the best `k` grasps (needs the sweep's `profile`).
pub fn profiles(r: &SweepReport, scene: &Scene, k: usize, dir: &Path) -> Result<Vec<PathBuf>> {
    let picks: Vec<usize> = r
        .ranking
        .iter()
        .take(k)
        .copied()
        .filter(|i| r.grasps[*i].profile.is_some())
        .collect();
    if picks.is_empty() {
        return Err(Error::Invalid(
            "no per-step cost profile to plot (run the sweep with profiles)".into(),
        ));
    }
    let steps = r.samples.max(2);
    let top = picks
        .iter()
        .flat_map(|i| r.grasps[*i].profile.iter().flatten().copied())
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * legend_headroom(picks.len());
    let title = format!(
        "Per-sample cost of the best {} grasps: {}",
        picks.len(),
        scene_name(&scene.path)
    );
    both!(dir, "cost_profiles", |root| {
        let mut chart = ChartBuilder::on(root)
            .caption(&title, (FONT, 22))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(0f64..(steps - 1) as f64, 0.0..top)
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .x_desc("trajectory sample k")
            .y_desc("cost of sample k [1/m]")
            .x_label_formatter(&|x| format!("{x:.0}"))
            .y_label_formatter(&tick)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()
            .map_err(e2s)?;
        for (n, i) in picks.iter().enumerate() {
            let g = &r.grasps[*i];
            let colour = verdict_colour(g.collision_free == Some(true), n);
            let p = g.profile.as_deref().unwrap_or(&[]);
            chart
                .draw_series(LineSeries::new(
                    p.iter().enumerate().map(|(k, c)| (k as f64, *c)),
                    colour.stroke_width(2),
                ))
                .map_err(e2s)?
                .label(format!(
                    "rank {}: grasp {} {} (J = {}, {})",
                    n + 1,
                    crate::numbering::number(g.index),
                    g.name,
                    tick(&g.cost.unwrap_or(f64::NAN)),
                    if g.collision_free == Some(true) {
                        "free"
                    } else {
                        "collides"
                    }
                ))
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .draw()
            .map_err(e2s)?;
        Ok(())
    })
}

/// Cost of every grasp over time in live mode (Fig. 7c).
pub fn live_costs(frames: &[FrameResult], names: &[String], dir: &Path) -> Result<Vec<PathBuf>> {
    if frames.is_empty() {
        return Err(Error::Invalid("no frames to plot".into()));
    }
    let t0 = frames[0].t;
    let t1 = frames[frames.len() - 1].t.max(t0 + 1e-9);
    let top = frames
        .iter()
        .flat_map(|f| f.costs.iter().flatten().copied())
        .fold(0.0f64, f64::max)
        .max(1e-9)
        * legend_headroom(names.len());
    both!(dir, "live_costs", |root| {
        let mut chart = ChartBuilder::on(root)
            .caption("Cost of every grasp while the obstacle moves", (FONT, 22))
            .margin(12)
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(t0..t1, 0.0..top)
            .map_err(e2s)?;
        chart
            .configure_mesh()
            .x_desc("time t [s]")
            .y_desc("cost J [1/m]")
            .y_label_formatter(&tick)
            .label_style((FONT, 15))
            .axis_desc_style((FONT, 17))
            .draw()
            .map_err(e2s)?;
        for (g, name) in names.iter().enumerate() {
            let colour = Palette99::pick(g).to_rgba();
            let pts: Vec<(f64, f64)> = frames
                .iter()
                .filter_map(|f| f.costs.get(g).copied().flatten().map(|c| (f.t, c)))
                .collect();
            chart
                .draw_series(LineSeries::new(pts, colour.stroke_width(2)))
                .map_err(e2s)?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
        }
        chart
            .configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font((FONT, 15))
            .draw()
            .map_err(e2s)?;
        Ok(())
    })
}

/// Vertices of `{x : n . x <= o}` clipped to an axis-aligned box (every triple of
/// planes intersected, the points inside kept).
fn polytope_vertices(planes: &[[f64; 4]], lo: Vector3<f64>, hi: Vector3<f64>) -> Vec<Vector3<f64>> {
    let mut all: Vec<[f64; 4]> = planes.to_vec();
    for a in 0..3 {
        let mut n = [0.0; 4];
        n[a] = 1.0;
        n[3] = hi[a];
        all.push(n);
        let mut m = [0.0; 4];
        m[a] = -1.0;
        m[3] = -lo[a];
        all.push(m);
    }
    let mut out = Vec::new();
    for i in 0..all.len() {
        for j in i + 1..all.len() {
            for k in j + 1..all.len() {
                let m = Matrix3::new(
                    all[i][0], all[i][1], all[i][2], all[j][0], all[j][1], all[j][2], all[k][0],
                    all[k][1], all[k][2],
                );
                let Some(inv) = m.try_inverse() else { continue };
                let p = inv * Vector3::new(all[i][3], all[j][3], all[k][3]);
                if all
                    .iter()
                    .all(|h| h[0] * p.x + h[1] * p.y + h[2] * p.z <= h[3] + 1e-9)
                {
                    out.push(p);
                }
            }
        }
    }
    out
}

/// 2-D convex hull (monotone chain), counter-clockwise.
fn hull2(mut pts: Vec<(f64, f64)>) -> Vec<(f64, f64)> {
    pts.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.total_cmp(&b.1)));
    pts.dedup_by(|a, b| (a.0 - b.0).abs() < 1e-12 && (a.1 - b.1).abs() < 1e-12);
    if pts.len() < 3 {
        return pts;
    }
    let cross = |o: (f64, f64), a: (f64, f64), b: (f64, f64)| {
        (a.0 - o.0) * (b.1 - o.1) - (a.1 - o.1) * (b.0 - o.0)
    };
    let mut lower: Vec<(f64, f64)> = Vec::new();
    for &p in &pts {
        while lower.len() >= 2 && cross(lower[lower.len() - 2], lower[lower.len() - 1], p) <= 0.0 {
            lower.pop();
        }
        lower.push(p);
    }
    let mut upper: Vec<(f64, f64)> = Vec::new();
    for &p in pts.iter().rev() {
        while upper.len() >= 2 && cross(upper[upper.len() - 2], upper[upper.len() - 1], p) <= 0.0 {
            upper.pop();
        }
        upper.push(p);
    }
    lower.pop();
    upper.pop();
    lower.extend(upper);
    lower
}

/// The arm (chain-link origins, world frame) for each joint vector.
fn arm_polylines(scene: &Scene, joints: &[Vec<f64>], picks: &[usize]) -> Vec<Vec<Vector3<f64>>> {
    let mut data = scene.chain.data();
    picks
        .iter()
        .filter_map(|&k| joints.get(k))
        .map(|q| {
            scene.chain.forward(q, &mut data);
            data.links[..scene.chain.n_chain_links]
                .iter()
                .map(|l| (scene.world_from_base * l).translation.vector)
                .collect()
        })
        .collect()
}

/// Orthographic top (x-y) and side (x-z) views: obstacles, the object path, and the arm
/// at several samples for the best (green) and the worst (red) feasible grasp. Needs
/// the report's joints (`emit_joints`).
pub fn scene_views(r: &SweepReport, scene: &Scene, dir: &Path) -> Result<Vec<PathBuf>> {
    let best = r.ranking.first().copied();
    let worst = r.ranking.last().copied();
    let samples = r.samples.max(1);
    let picks: Vec<usize> = (0..5).map(|i| i * (samples - 1) / 4).collect();
    let arms = |g: Option<usize>| -> Vec<Vec<Vector3<f64>>> {
        g.and_then(|g| r.grasps[g].joints.as_ref())
            .map(|j| arm_polylines(scene, j, &picks))
            .unwrap_or_default()
    };
    let (best_arms, worst_arms) = (
        arms(best),
        if worst == best {
            Vec::new()
        } else {
            arms(worst)
        },
    );
    let path: Vec<Vector3<f64>> = scene
        .trajectory
        .iter()
        .map(|p| p.translation.vector)
        .collect();
    // view bounds: everything drawn, padded
    let mut lo = Vector3::repeat(f64::INFINITY);
    let mut hi = Vector3::repeat(f64::NEG_INFINITY);
    for p in path
        .iter()
        .chain(best_arms.iter().flatten())
        .chain(worst_arms.iter().flatten())
    {
        lo = lo.inf(p);
        hi = hi.sup(p);
    }
    let base = scene.world_from_base.translation.vector;
    lo = lo.inf(&base);
    hi = hi.sup(&base);
    let pad = 0.25;
    lo -= Vector3::repeat(pad);
    hi += Vector3::repeat(pad);
    let obstacles: Vec<(String, Vec<Vector3<f64>>)> = scene
        .obstacles
        .iter()
        .map(|o| (o.name.clone(), polytope_vertices(&o.planes, lo, hi)))
        .collect();
    let label = |g: Option<usize>| {
        g.map(|g| {
            format!(
                "{} (J = {:.1})",
                r.grasps[g].name,
                r.grasps[g].cost.unwrap_or(f64::NAN)
            )
        })
    };
    let title = format!(
        "{}: best {} (green), worst {} (red)",
        scene_name(&scene.path),
        label(best).unwrap_or_else(|| "-".into()),
        label(worst)
            .filter(|_| worst != best)
            .unwrap_or_else(|| "-".into())
    );
    both!(dir, "scene_views", |root| {
        let root = root.titled(&title, (FONT, 20)).map_err(e2s)?;
        // the key below both views, so no label lies over a drawing
        let (views, key) = root.split_vertically(H - 90);
        let mut x = 20i32;
        let mut y = 8i32;
        let mut entry = |colour: RGBColor, text: String| -> DrawResult {
            let w = 28 + 8 * text.chars().count() as i32;
            if x + w > W as i32 - 10 {
                x = 20;
                y += 22;
            }
            key.draw(&Rectangle::new(
                [(x, y + 2), (x + 14, y + 14)],
                colour.filled(),
            ))
            .map_err(e2s)?;
            key.draw(&Text::new(text, (x + 20, y), (FONT, 14)))
                .map_err(e2s)?;
            x += w;
            Ok(())
        };
        entry(BLUE, "object path (starts at the circle)".into())?;
        entry(
            RGBColor(46, 160, 67),
            "best arm, 5 samples (fainter: earlier)".into(),
        )?;
        entry(RGBColor(215, 48, 39), "worst arm".into())?;
        for (i, (n, _)) in obstacles.iter().enumerate() {
            entry(obstacle_colour(i), format!("obstacle '{n}'"))?;
        }
        let (left, right) = views.split_horizontally(W / 2);
        for (area, (a, b), name) in [
            (left, (0usize, 1usize), "top view (x-y)"),
            (right, (0, 2), "side view (x-z)"),
        ] {
            // equal scale on both axes
            let (w, h) = (hi[a] - lo[a], hi[b] - lo[b]);
            let s = w.max(h);
            let (ca, cb) = (0.5 * (lo[a] + hi[a]), 0.5 * (lo[b] + hi[b]));
            let mut chart = ChartBuilder::on(&area)
                .caption(name, (FONT, 17))
                .margin(10)
                .x_label_area_size(40)
                .y_label_area_size(55)
                .build_cartesian_2d(
                    (ca - s / 2.0)..(ca + s / 2.0),
                    (cb - s / 2.0)..(cb + s / 2.0),
                )
                .map_err(e2s)?;
            let axes = ["x [m]", "y [m]", "z [m]"];
            chart
                .configure_mesh()
                .x_desc(axes[a])
                .y_desc(axes[b])
                .label_style((FONT, 13))
                .axis_desc_style((FONT, 15))
                .draw()
                .map_err(e2s)?;
            for (i, (_, verts)) in obstacles.iter().enumerate() {
                let poly = hull2(verts.iter().map(|v| (v[a], v[b])).collect());
                if poly.len() >= 3 {
                    chart
                        .draw_series(std::iter::once(Polygon::new(
                            poly.clone(),
                            obstacle_colour(i).mix(0.45).filled(),
                        )))
                        .map_err(e2s)?;
                }
            }
            chart
                .draw_series(LineSeries::new(
                    path.iter().map(|p| (p[a], p[b])),
                    BLUE.stroke_width(2),
                ))
                .map_err(e2s)?;
            chart
                .draw_series(std::iter::once(Circle::new(
                    (path[0][a], path[0][b]),
                    5,
                    BLUE.stroke_width(2),
                )))
                .map_err(e2s)?;
            for (arms, colour) in [
                (&worst_arms, RGBColor(215, 48, 39)),
                (&best_arms, RGBColor(46, 160, 67)),
            ] {
                for (i, arm) in arms.iter().enumerate() {
                    let alpha = 0.35 + 0.65 * i as f64 / arms.len().max(1) as f64;
                    let style = colour.mix(alpha).stroke_width(3);
                    // one path per segment: thick polylines that fold back on themselves
                    // get long miter spikes at the joins
                    let line: Vec<(f64, f64)> = arm.iter().map(|p| (p[a], p[b])).collect();
                    chart
                        .draw_series(
                            line.windows(2)
                                .map(|w| PathElement::new(vec![w[0], w[1]], style)),
                        )
                        .map_err(e2s)?;
                    chart
                        .draw_series(
                            arm.iter()
                                .map(|p| Circle::new((p[a], p[b]), 3, colour.mix(alpha).filled())),
                        )
                        .map_err(e2s)?;
                }
            }
        }
        Ok(())
    })
}

/// The body spheres over the link hulls, one panel per fitted link, each seen from the
/// side in its own frame (x right, z up; the hull's silhouette in grey, the spheres'
/// outlines in blue), with the link's sphere count and overshoot.
pub fn body_spheres(scene: &Scene, dir: &Path) -> Result<Vec<PathBuf>> {
    // (silhouettes, sphere circles ((x, z), r), label) per link
    type Panel = (Vec<Vec<(f64, f64)>>, Vec<((f64, f64), f64)>, String);
    let links: Vec<Panel> = scene
        .chain
        .links
        .iter()
        .filter(|l| !l.hulls.is_empty())
        .map(|l| {
            let outlines = l
                .hulls
                .iter()
                .map(|h| hull2(h.hull.vertices.iter().map(|v| (v.x, v.z)).collect()))
                .collect();
            let spheres = scene
                .body_points
                .points
                .iter()
                .filter(|p| p.link == l.name)
                .map(|p| ((p.offset[0], p.offset[2]), p.radius))
                .collect::<Vec<_>>();
            let label = match scene.body_points.fits.iter().find(|f| f.link == l.name) {
                Some(f) => format!(
                    "{}: {} spheres, out {:.1} mm",
                    l.name,
                    f.spheres,
                    f.overshoot * 1e3
                ),
                None => format!("{}: {} points", l.name, spheres.len()),
            };
            (outlines, spheres, label)
        })
        .collect();
    if links.is_empty() {
        return Err(Error::Invalid(
            "no link has collision geometry to draw".into(),
        ));
    }
    let cols = 4usize;
    let rows = links.len().div_ceil(cols);
    both!(dir, "body_spheres", |root| {
        let panels = root.split_evenly((rows, cols));
        for (panel, (outlines, spheres, label)) in panels.iter().zip(&links) {
            // equal scales: a square window around everything drawn
            let (mut lo, mut hi) = (
                (f64::INFINITY, f64::INFINITY),
                (f64::NEG_INFINITY, f64::NEG_INFINITY),
            );
            for ((x, z), r) in spheres {
                lo = (lo.0.min(x - r), lo.1.min(z - r));
                hi = (hi.0.max(x + r), hi.1.max(z + r));
            }
            for o in outlines {
                for (x, z) in o {
                    lo = (lo.0.min(*x), lo.1.min(*z));
                    hi = (hi.0.max(*x), hi.1.max(*z));
                }
            }
            let span = (hi.0 - lo.0).max(hi.1 - lo.1).max(1e-3) * 0.55;
            let c = (0.5 * (lo.0 + hi.0), 0.5 * (lo.1 + hi.1));
            let mut chart = ChartBuilder::on(panel)
                .caption(label, (FONT, 14))
                .margin(6)
                .x_label_area_size(22)
                .y_label_area_size(40)
                .build_cartesian_2d(c.0 - span..c.0 + span, c.1 - span..c.1 + span)
                .map_err(e2s)?;
            chart
                .configure_mesh()
                .x_labels(4)
                .y_labels(4)
                .label_style((FONT, 11))
                .draw()
                .map_err(e2s)?;
            for o in outlines {
                chart
                    .draw_series(std::iter::once(Polygon::new(
                        o.clone(),
                        RGBColor(190, 190, 190).mix(0.8).filled(),
                    )))
                    .map_err(e2s)?;
            }
            for ((x, z), r) in spheres {
                let ring: Vec<(f64, f64)> = (0..=48)
                    .map(|k| {
                        let a = std::f64::consts::TAU * k as f64 / 48.0;
                        (x + r * a.cos(), z + r * a.sin())
                    })
                    .collect();
                chart
                    .draw_series(std::iter::once(PathElement::new(
                        ring,
                        BLUE.mix(0.45).stroke_width(1),
                    )))
                    .map_err(e2s)?;
            }
        }
        Ok(())
    })
}

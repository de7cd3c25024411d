//! Grasps from a JSON list, and grasps swept over a line, a ring or a box's faces
//! (`[[grasp_sweeps]]`).

use nalgebra::{Translation3, Vector3};

use super::sampling::{frame_from_z_x, linspace};
use super::*;

/// A grasp file's row: name, pose, width and the generator's score where given.
pub(super) type ScoredRow = (Option<String>, Pose, Option<f64>, Option<f64>);

/// Grasps of a JSON file: `[{name, xyz, rpy | quat}]` or `{"grasps": [...]}` (what
/// `postgrasp grasps` writes: `width`, `score`, `quality`, `contacts`, `pressed`, `normals`,
/// `force_closure` and `tolerance` are read too).
pub(super) fn json_grasps(ctx: &Ctx, text: &str) -> Result<Vec<ScoredRow>> {
    #[derive(serde::Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Row {
        name: Option<String>,
        #[serde(default)]
        xyz: [f64; 3],
        rpy: Option<[f64; 3]>,
        quat: Option<[f64; 4]>,
        width: Option<f64>,
        score: Option<f64>,
        #[allow(dead_code)]
        quality: Option<f64>,
        #[allow(dead_code)]
        contacts: Option<Vec<[f64; 3]>>,
        #[allow(dead_code)]
        pressed: Option<Vec<[f64; 3]>>,
        #[allow(dead_code)]
        normals: Option<Vec<[f64; 3]>>,
        #[allow(dead_code)]
        force_closure: Option<bool>,
        #[allow(dead_code)]
        tolerance: Option<serde_json::Value>,
    }
    #[derive(serde::Deserialize)]
    #[serde(untagged)]
    enum File {
        List(Vec<Row>),
        Wrapped { grasps: Vec<Row> },
    }
    let f: File = serde_json::from_str(text)
        .map_err(|e| ctx.err(format!("line {}", e.line()), e.to_string()))?;
    let rows = match f {
        File::List(r) | File::Wrapped { grasps: r } => r,
    };
    rows.into_iter()
        .enumerate()
        .map(|(i, r)| {
            let p = ctx.pose(
                &format!("grasps[{i}]"),
                &PoseSpec {
                    xyz: r.xyz,
                    rpy: r.rpy,
                    quat: r.quat,
                },
            )?;
            if let Some(w) = r.width
                && !(w.is_finite() && w >= 0.0)
            {
                return Err(ctx.err(
                    format!("grasps[{i}].width"),
                    format!("{w} is not a width (a finite number >= 0, m)"),
                ));
            }
            if let Some(v) = r.score
                && !v.is_finite()
            {
                return Err(ctx.err(format!("grasps[{i}].score"), format!("{v} is not finite")));
            }
            Ok((r.name, p, r.width, r.score))
        })
        .collect()
}

pub(super) fn sweep_grasps(ctx: &Ctx, key: &str, s: &spec::GraspSweepSpec) -> Result<Vec<Grasp>> {
    let kinds = [s.line.is_some(), s.ring.is_some(), s.grid.is_some()];
    if kinds.iter().filter(|k| **k).count() != 1 {
        return Err(ctx.err(key, "give exactly one of line, ring, grid"));
    }
    let count = match (&s.line, &s.ring, &s.grid) {
        (Some(l), _, _) => l.count as u128,
        (_, Some(r), _) => r.count as u128,
        (_, _, Some(g)) => g.counts[0] as u128 * g.counts[1] as u128,
        _ => 0,
    };
    if count > MAX_GRASPS as u128 {
        return Err(ctx.err(
            key,
            format!("{count} grasps: a scene takes at most {MAX_GRASPS} (split the sweep)"),
        ));
    }
    let mut out = Vec::new();
    if let Some(l) = &s.line {
        let prefix = s.name.clone().unwrap_or_else(|| "line".into());
        ctx.finite(&format!("{key}.line.from"), &l.from)?;
        ctx.finite(&format!("{key}.line.to"), &l.to)?;
        if l.count == 0 {
            return Err(ctx.err(format!("{key}.line.count"), "must be at least 1"));
        }
        if l.orientation.xyz != [0.0; 3] {
            return Err(ctx.err(
                format!("{key}.line.orientation.xyz"),
                "orientation takes rpy or quat only",
            ));
        }
        let rot = ctx
            .pose(&format!("{key}.line.orientation"), &l.orientation)?
            .rotation;
        let (a, b) = (Vector3::from(l.from), Vector3::from(l.to));
        for (k, t) in linspace(0.0, 1.0, l.count).into_iter().enumerate() {
            let t = if l.count == 1 { 0.0 } else { t };
            out.push(Grasp {
                width: None,
                score: None,
                name: format!("{prefix}-{}", k + 1),
                object_from_grasp: Pose::from_parts(Translation3::from(a.lerp(&b, t)), rot),
            });
        }
    } else if let Some(r) = &s.ring {
        let prefix = s.name.clone().unwrap_or_else(|| "ring".into());
        ctx.finite(&format!("{key}.ring.centre"), &r.centre)?;
        let axis = Vector3::from(r.axis.unwrap_or([0.0, 0.0, 1.0]));
        ctx.finite(&format!("{key}.ring.axis"), axis.as_slice())?;
        if axis.norm() < 1e-12 {
            return Err(ctx.err(format!("{key}.ring.axis"), "zero axis"));
        }
        if !(r.radius.is_finite() && r.radius >= 0.0) || r.count == 0 {
            return Err(ctx.err(
                format!("{key}.ring"),
                "radius must be finite and >= 0, count >= 1",
            ));
        }
        if let Some(a) = &r.approach
            && a != "inward"
        {
            return Err(ctx.err(
                format!("{key}.ring.approach"),
                format!("'{a}': only \"inward\" is supported"),
            ));
        }
        let a = axis.normalize();
        let e1 = if a.x.abs() < 0.9 {
            Vector3::x()
        } else {
            Vector3::y()
        };
        let e1 = (e1 - a * a.dot(&e1)).normalize();
        let e2 = a.cross(&e1);
        let span = r.span.unwrap_or(std::f64::consts::TAU);
        let full = (span - std::f64::consts::TAU).abs() < 1e-9;
        for k in 0..r.count {
            let f = if full {
                k as f64 / r.count as f64
            } else if r.count == 1 {
                0.0
            } else {
                k as f64 / (r.count - 1) as f64
            };
            let th = r.start_angle + span * f;
            let radial = e1 * th.cos() + e2 * th.sin();
            let pos = Vector3::from(r.centre) + radial * r.radius;
            out.push(Grasp {
                width: None,
                score: None,
                name: format!("{prefix}-{}", k + 1),
                object_from_grasp: Pose::from_parts(
                    Translation3::from(pos),
                    frame_from_z_x(-radial, a),
                ),
            });
        }
    } else if let Some(g) = &s.grid {
        let prefix = s.name.clone().unwrap_or_else(|| "grid".into());
        ctx.finite(&format!("{key}.grid.size"), &g.size)?;
        if g.size.iter().any(|v| *v <= 0.0) || g.counts.contains(&0) {
            return Err(ctx.err(
                format!("{key}.grid"),
                "size edges must be > 0 and counts >= 1",
            ));
        }
        let (sign, ax) = match g.face.as_str() {
            "+x" => (1.0, 0),
            "-x" => (-1.0, 0),
            "+y" => (1.0, 1),
            "-y" => (-1.0, 1),
            "+z" => (1.0, 2),
            "-z" => (-1.0, 2),
            f => {
                return Err(ctx.err(
                    format!("{key}.grid.face"),
                    format!("'{f}' is not one of +x -x +y -y +z -z"),
                ));
            }
        };
        let (u, v) = ((ax + 1) % 3, (ax + 2) % 3);
        let mut n = Vector3::zeros();
        n[ax] = sign;
        let (mut eu, mut ev) = (Vector3::zeros(), Vector3::zeros());
        eu[u] = 1.0;
        ev[v] = 1.0;
        let hu = 0.5 * g.size[u] - g.margin;
        let hv = 0.5 * g.size[v] - g.margin;
        if hu < 0.0 || hv < 0.0 {
            return Err(ctx.err(
                format!("{key}.grid.margin"),
                "the margin leaves no room on the face",
            ));
        }
        let mut k = 0;
        for a in linspace(-hu, hu, g.counts[0]) {
            for b in linspace(-hv, hv, g.counts[1]) {
                k += 1;
                let pos = n * (0.5 * g.size[ax] + g.standoff) + eu * a + ev * b;
                out.push(Grasp {
                    width: None,
                    score: None,
                    name: format!("{prefix}-{k}"),
                    object_from_grasp: Pose::from_parts(
                        Translation3::from(pos),
                        frame_from_z_x(-n, eu),
                    ),
                });
            }
        }
    }
    Ok(out)
}

//! The interactive 3D view of a sweep or a live track: one self-contained HTML page
//! (`sweep --html`, `live --html`). The page inlines three.js (assets/web, bundled from
//! npm `three`, MIT) and the viewer's script, and embeds the scene as JSON, so it opens
//! offline from `file://`.
//!
//! What is embedded: the chain's kinematics (each dof's constant pose and kind, each
//! link's carrying frame) so the page runs the same FK as [`crate::robot::Chain::forward`],
//! every link's collision hulls, the body spheres, the obstacles' surfaces, the object
//! path, every grasp's row of the report, and joint trajectories: in full (f32, every
//! step) for the best [`ViewerParams::full_trajectories`] grasps, at
//! [`ViewerParams::keyframes`] evenly spaced steps for every other feasible grasp (the
//! page interpolates between them and says so).

use base64::Engine;
use serde_json::{Value, json};

use crate::error::{Error, Result};
use crate::geometry::ObstacleShape;
use crate::live::{Frame, FrameResult, ObstacleUpdate};
use crate::robot::{DofKind, Pose};
use crate::scene::Scene;
use crate::sweep::{Prepared, SweepReport};

/// What the page embeds. Defaults keep a 10,000-grasp sweep's page a few MB.
#[derive(Debug, Clone, Copy)]
pub struct ViewerParams {
    /// Grasps (best ranked first) whose joint trajectory is embedded at every step.
    pub full_trajectories: usize,
    /// Steps embedded for every other feasible grasp (evenly spaced, first and last
    /// included); 0 embeds none.
    pub keyframes: usize,
    /// Live pages: the most per-frame costs (frames x grasps) embedded; beyond it only
    /// each frame's best grasp and its cost.
    pub max_live_costs: usize,
}

impl Default for ViewerParams {
    fn default() -> Self {
        Self {
            full_trajectories: 20,
            keyframes: 9,
            max_live_costs: 500_000,
        }
    }
}

/// Most grasps one page takes (about 40 MB of page; a browser opens it in seconds).
pub const MAX_VIEWER_GRASPS: usize = 100_000;

/// The page refuses more grasps than [`MAX_VIEWER_GRASPS`], before anything is built.
pub fn check_size(grasps: usize) -> Result<()> {
    if grasps > MAX_VIEWER_GRASPS {
        return Err(Error::Invalid(format!(
            "the 3D view takes at most {MAX_VIEWER_GRASPS} grasps, the scene has {grasps}: view a chunk of it (pg.sweep(scene, grasps=(a, b))) or fewer grasps"
        )));
    }
    Ok(())
}

const TEMPLATE: &str = include_str!("../../assets/web/viewer.html");
const THREE: &str = include_str!("../../assets/web/three.bundle.min.js");
const APP: &str = include_str!("../../assets/web/viewer.js");

/// A length or a matrix entry for the page: 1 um is finer than anything drawn.
fn r6(x: f64) -> f64 {
    (x * 1e6).round() / 1e6
}

/// A pose as 12 numbers, row-major 3x4 `[R | t]`.
fn m12(p: &Pose) -> Vec<f64> {
    let m = crate::robot::pose_to_matrix(p);
    m[..3]
        .iter()
        .flat_map(|row| row.iter().map(|v| r6(*v)))
        .collect()
}

/// f32 little-endian, base64: how joint and cost arrays travel (NaN for none).
fn b64_f32(values: impl Iterator<Item = f64>) -> String {
    let bytes: Vec<u8> = values.flat_map(|v| (v as f32).to_le_bytes()).collect();
    base64::engine::general_purpose::STANDARD.encode(bytes)
}

fn surface_json(v: &[[f64; 3]], t: &[[u32; 3]]) -> Value {
    json!({
        "v": v.iter().flat_map(|p| p.iter().map(|x| r6(*x))).collect::<Vec<f64>>(),
        "t": t.iter().flatten().copied().collect::<Vec<u32>>(),
    })
}

/// The chain: kinematics for the page's FK, hulls, body spheres.
fn robot_json(scene: &Scene) -> Value {
    let chain = &scene.chain;
    let dofs: Vec<Value> = chain
        .dofs
        .iter()
        .map(|d| {
            json!({
                "name": d.name,
                "kind": match d.kind { DofKind::Revolute => "revolute", DofKind::Prismatic => "prismatic" },
                "lower": d.lower.is_finite().then_some(d.lower),
                "upper": d.upper.is_finite().then_some(d.upper),
                "pre": m12(&d.pre),
            })
        })
        .collect();
    let links: Vec<Value> = chain
        .links
        .iter()
        .map(|l| {
            json!({
                "name": l.name,
                "moving": l.moving,
                "moving_from_link": m12(&l.moving_from_link),
                "on_chain": l.on_chain,
                "hulls": l.hulls.iter().map(|h| {
                    let v: Vec<[f64; 3]> = h.hull.vertices.iter().map(|p| [p.x, p.y, p.z]).collect();
                    let mut s = surface_json(&v, &h.hull.triangles);
                    s["source"] = json!(h.source);
                    s
                }).collect::<Vec<Value>>(),
            })
        })
        .collect();
    let link_index = |name: &str| chain.links.iter().position(|l| l.name == name);
    let spheres: Vec<Value> = scene
        .body_points
        .points
        .iter()
        .filter_map(|p| {
            Some(json!({
                "link": link_index(&p.link)?,
                "offset": p.offset.map(r6),
                "radius": r6(p.radius),
            }))
        })
        .collect();
    json!({
        "urdf": scene.urdf.display().to_string(),
        "base": chain.base,
        "tip": chain.tip,
        "tip_index": link_index(&chain.tip),
        "world_from_base": m12(&scene.world_from_base),
        "dofs": dofs,
        "links": links,
        "spheres": spheres,
    })
}

/// The display clip cube: around the base, the arm's reach and a margin (m).
fn clip(scene: &Scene) -> (nalgebra::Vector3<f64>, f64) {
    (
        scene.world_from_base.translation.vector,
        scene.chain.reach() + 0.25,
    )
}

/// One obstacle's surface from its planes (in whatever frame they are), clipped to
/// the cube at `centre` (same frame).
fn obstacle_surface(
    name: &str,
    planes: &[[f64; 4]],
    centre: nalgebra::Vector3<f64>,
    half: f64,
) -> Result<Value> {
    let shape = ObstacleShape::from_planes(planes, centre, half)
        .map_err(|m| Error::Invalid(format!("obstacle '{name}': {m}")))?;
    Ok(match shape.surface() {
        Some(surface) => {
            let mut s = surface_json(&surface.vertices, &surface.triangles);
            s["clipped"] = json!(surface.clipped);
            s
        }
        None => json!({ "v": [], "t": [], "clipped": true }),
    })
}

/// Obstacles in the world frame (a sweep: they do not move).
fn obstacles_world(scene: &Scene, planes: &[Vec<[f64; 4]>]) -> Result<Vec<Value>> {
    let (centre, half) = clip(scene);
    scene
        .obstacles
        .iter()
        .zip(planes)
        .map(|(o, p)| {
            let mut v = obstacle_surface(&o.name, p, centre, half)?;
            v["name"] = json!(o.name);
            v["group"] = json!(o.group);
            Ok(v)
        })
        .collect()
}

/// The rows of the report as the page's table shows them.
fn grasp_rows(scene: &Scene, report: &SweepReport) -> Vec<Value> {
    let mut rank = vec![None; report.grasps.len()];
    for (k, &i) in report.ranking.iter().enumerate() {
        rank[i] = Some(k + 1);
    }
    report
        .grasps
        .iter()
        .map(|g| {
            json!({
                "number": crate::numbering::number(g.index),
                "name": g.name,
                "rank": rank[g.index],
                "cost": g.cost,
                "mean_cost": g.mean_cost,
                "feasible": g.feasible,
                "reason": g.infeasible_reason,
                "free": g.collision_free,
                "colliding": g.colliding_samples,
                "clearance": g.min_clearance,
                "first": g.first_collision.as_ref().map(|f| json!({
                    "step": f.step, "phase": f.phase, "phase_step": f.phase_step,
                    "link": f.link, "obstacle": f.obstacle, "kind": f.kind,
                })),
                "branch": g.branch,
                "object_from_tcp": m12(&scene.grasps[g.index].object_from_grasp),
                "width": scene.grasps.get(g.index).and_then(|g| g.width),
            })
        })
        .collect()
}

/// `k` evenly spaced steps of `0..steps`, first and last included.
fn keyframe_steps(steps: usize, k: usize) -> Vec<usize> {
    match (steps, k) {
        (0, _) | (_, 0) => Vec::new(),
        (1, _) | (_, 1) => vec![0],
        _ => {
            let k = k.min(steps);
            let mut v: Vec<usize> = (0..k).map(|i| i * (steps - 1) / (k - 1)).collect();
            v.dedup();
            v
        }
    }
}

/// Joint trajectories: `full` grasps at every step, the other `sampled` at `keys`.
/// `joints_of(g)` gives grasp g's steps x dof.
fn joints_json<'a>(
    dof: usize,
    steps: usize,
    full: &[usize],
    sampled: &[usize],
    keys: &[usize],
    joints_of: impl Fn(usize) -> Option<&'a [f64]>,
) -> Value {
    let mut full_map = serde_json::Map::new();
    for &g in full {
        if let Some(q) = joints_of(g).filter(|q| q.len() == steps * dof) {
            full_map.insert(g.to_string(), json!(b64_f32(q.iter().copied())));
        }
    }
    let order: Vec<usize> = sampled
        .iter()
        .copied()
        .filter(|&g| joints_of(g).is_some_and(|q| q.len() == steps * dof))
        .collect();
    let data = b64_f32(order.iter().flat_map(|&g| {
        let q = joints_of(g).unwrap_or(&[]);
        keys.iter()
            .flat_map(move |&k| q[k * dof..(k + 1) * dof].iter().copied())
    }));
    json!({
        "dof": dof,
        "full": full_map,
        "keyframes": { "steps": keys, "grasps": order, "data": data },
    })
}

fn phases(scene: &Scene, samples: usize) -> Value {
    json!({
        "approach": scene.approach.map_or(0, |a| a.samples),
        "trajectory": samples,
        "retreat": scene.retreat.map_or(0, |r| r.samples),
    })
}

fn scene_title(scene: &Scene) -> String {
    scene
        .path
        .file_name()
        .map(|n| n.to_string_lossy().into_owned())
        .unwrap_or_else(|| scene.path.display().to_string())
}

/// The carried object's surface (object frame): `[object]`, or the object the grasps were made from.
fn object_json(scene: &Scene) -> Value {
    match &scene.object_surface {
        Some((v, t)) => surface_json(v, t),
        None => Value::Null,
    }
}

fn gripper_json(scene: &Scene) -> Value {
    match &scene.gripper {
        Some(g) => json!({ "max_width": r6(g.max_width), "palm_depth": g.palm_depth.map(r6) }),
        None => json!({ "max_width": 0.08, "palm_depth": null }),
    }
}

/// Put the data and the scripts into the page.
fn assemble(data: &Value) -> Result<String> {
    let text = serde_json::to_string(data)
        .map_err(|e| Error::Invalid(format!("viewer data: {e}")))?
        // inside a <script> element: no `</script>` can end it early
        .replace('<', "\\u003c");
    let mut page = String::with_capacity(TEMPLATE.len() + THREE.len() + APP.len() + text.len());
    let (head, rest) = TEMPLATE
        .split_once("/*POSTGRASP_THREE*/")
        .ok_or_else(|| Error::Invalid("viewer template: no three.js slot".into()))?;
    let (mid, rest) = rest
        .split_once("/*POSTGRASP_DATA*/")
        .ok_or_else(|| Error::Invalid("viewer template: no data slot".into()))?;
    let (mid2, tail) = rest
        .split_once("/*POSTGRASP_APP*/")
        .ok_or_else(|| Error::Invalid("viewer template: no script slot".into()))?;
    page.push_str(head);
    page.push_str(THREE);
    page.push_str(mid);
    page.push_str(&text);
    page.push_str(mid2);
    page.push_str(APP);
    page.push_str(tail);
    Ok(page)
}

/// The page of a sweep. `trajectory` is `world_from_object` per sample as used
/// ([`Prepared::trajectory`]); the report must carry the feasible grasps' joints
/// (`SweepOptions::emit_joints`).
pub fn sweep_page(
    report: &SweepReport,
    scene: &Scene,
    trajectory: &[Pose],
    params: &ViewerParams,
) -> Result<String> {
    if report
        .grasps
        .iter()
        .any(|g| g.feasible && g.joints.is_none())
    {
        return Err(Error::Invalid(
            "the viewer needs the joints of every feasible grasp (emit_joints)".into(),
        ));
    }
    let planes: Vec<Vec<[f64; 4]>> = report.obstacles.iter().map(|o| o.planes.clone()).collect();
    let obstacles = obstacles_world(scene, &planes)?;
    assemble(&page_data(
        "sweep", scene, report, trajectory, obstacles, params,
    ))
}

/// What a sweep page and a live page share: the scene, the robot, the obstacles as
/// given, the trajectory, the report's rows and the grasps' joints (see
/// [`ViewerParams`]).
fn page_data(
    kind: &str,
    scene: &Scene,
    report: &SweepReport,
    trajectory: &[Pose],
    obstacles: Vec<Value>,
    params: &ViewerParams,
) -> Value {
    let dof = scene.chain.dof();
    let steps = scene.steps(trajectory.len());
    let flat: Vec<Option<Vec<f64>>> = report
        .grasps
        .iter()
        .map(|g| g.joints.as_ref().map(|j| j.concat()))
        .collect();
    let full: Vec<usize> = report
        .ranking
        .iter()
        .copied()
        .take(params.full_trajectories.max(1))
        .collect();
    let sampled: Vec<usize> = report.ranking.iter().copied().skip(full.len()).collect();
    let keys = keyframe_steps(steps, params.keyframes);
    json!({
        "kind": kind,
        "title": scene_title(scene),
        "scene": scene.path.display().to_string(),
        "backend": report.backend,
        "delta": report.delta,
        "steps": steps,
        "phases": phases(scene, trajectory.len()),
        "robot": robot_json(scene),
        "gripper": gripper_json(scene),
        "object": object_json(scene),
        "obstacles": obstacles,
        "trajectory": trajectory.iter().map(m12).collect::<Vec<_>>(),
        "grasps": grasp_rows(scene, report),
        "ranking": report.ranking,
        "best": report.best,
        "joints": joints_json(dof, steps, &full, &sampled, &keys, |g| flat[g].as_deref()),
        "warnings": report.warnings,
    })
}

/// The page of a live track: the obstacles as the scene places them, each frame's
/// moves (a pose, or a new surface for plane updates), each frame's best grasp and,
/// within [`ViewerParams::max_live_costs`], every grasp's cost per frame. `report` is
/// the sweep of the scene's own placement (the table's columns).
pub fn live_page(
    scene: &Scene,
    prepared: &Prepared,
    report: &SweepReport,
    frames: &[Frame],
    results: &[FrameResult],
    params: &ViewerParams,
) -> Result<String> {
    check_size(report.grasps.len())?;
    let (centre, half) = clip(scene);
    // obstacles in their own frames, posed by the page
    let obstacles: Vec<Value> = scene
        .obstacles
        .iter()
        .map(|o| {
            let local_centre = o.world_from_obstacle.inverse() * nalgebra::Point3::from(centre);
            let mut v = obstacle_surface(&o.name, &o.local_planes, local_centre.coords, half)?;
            v["name"] = json!(o.name);
            v["group"] = json!(o.group);
            v["world_from_obstacle"] = json!(m12(&o.world_from_obstacle));
            Ok(v)
        })
        .collect::<Result<_>>()?;
    let n = scene.grasps.len();
    let with_costs = frames.len().saturating_mul(n) <= params.max_live_costs;
    let mut shown_rows: Vec<usize> = Vec::new();
    let frames_json: Vec<Value> = frames
        .iter()
        .zip(results)
        .map(|(f, r)| {
            let mut moves = serde_json::Map::new();
            for (i, u) in &f.updates {
                let o = &scene.obstacles[*i];
                moves.insert(
                    i.to_string(),
                    match u {
                        ObstacleUpdate::Pose(p) => json!({ "pose": m12(p) }),
                        ObstacleUpdate::Planes(p) => json!({
                            "surface": obstacle_surface(&o.name, p, centre, half)?
                        }),
                    },
                );
            }
            if let Some(row) = r.best_row
                && !shown_rows.contains(&row)
            {
                shown_rows.push(row);
            }
            let mut v = json!({
                "t": r.t,
                "best": r.best,
                "best_cost": r.best.and_then(|b| r.costs[b]),
                "best_free": r.best.and_then(|b| r.collision_free[b]),
                "best_row": r.best_row.and_then(|row| shown_rows.iter().position(|x| *x == row)),
                "free": r.collision_free.iter().filter(|c| **c == Some(true)).count(),
                "moves": moves,
            });
            if with_costs {
                v["costs"] = json!(b64_f32(r.costs.iter().map(|c| c.unwrap_or(f64::NAN))));
                // per grasp: 1 collision-free, 0 colliding, - infeasible
                v["free_flags"] = json!(
                    r.collision_free
                        .iter()
                        .map(|c| match c {
                            Some(true) => '1',
                            Some(false) => '0',
                            None => '-',
                        })
                        .collect::<String>()
                );
            }
            Ok(v)
        })
        .collect::<Result<_>>()?;
    // joints: the rows that were best in some frame, in full
    let rows: Vec<String> = shown_rows
        .iter()
        .map(|&row| b64_f32(prepared.row_joints(row).iter().copied()))
        .collect();
    let mut data = page_data(
        "live",
        scene,
        report,
        &prepared.trajectory,
        obstacles,
        params,
    );
    data["live"] = json!({
        "frames": frames_json,
        "rows": rows,
        "row_grasps": shown_rows.iter().map(|&r| prepared.rows_index[r].0).collect::<Vec<_>>(),
        "costs_embedded": with_costs,
    });
    assemble(&data)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keyframes_cover_first_and_last() {
        assert_eq!(keyframe_steps(100, 9)[0], 0);
        assert_eq!(*keyframe_steps(100, 9).last().unwrap(), 99);
        assert_eq!(keyframe_steps(100, 9).len(), 9);
        assert_eq!(keyframe_steps(3, 9), vec![0, 1, 2]);
        assert_eq!(keyframe_steps(1, 9), vec![0]);
        assert!(keyframe_steps(10, 0).is_empty());
    }

    #[test]
    fn f32_base64_round_trips() {
        let s = b64_f32([1.5, -2.25, f64::NAN].into_iter());
        let bytes = base64::engine::general_purpose::STANDARD
            .decode(s)
            .expect("valid base64");
        let v: Vec<f32> = bytes
            .chunks(4)
            .map(|c| f32::from_le_bytes([c[0], c[1], c[2], c[3]]))
            .collect();
        assert_eq!(&v[..2], &[1.5, -2.25]);
        assert!(v[2].is_nan());
    }
}

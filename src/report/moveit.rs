//! `sweep --grasps-out FILE`: the ranked collision-free grasps as `moveit_msgs/Grasp`
//! messages written as JSON (field for field, ROS message layout), for a planner to
//! take: `grasp_pose` is the pose of the end effector's parent link (the SRDF's
//! `end_effector parent_link`, else a link given, else the chain's tip) in the robot's
//! base frame; `pre_grasp_approach` and `post_grasp_retreat` are direction + desired
//! and minimum distance; the postures are the hand's joints open to the width the
//! verdict checked (width + [`crate::grasp::OPEN_MARGIN`]) and closed to the touches.

use serde_json::{Value, json};

use crate::robot::Pose;
use crate::scene::Scene;
use crate::sweep::SweepReport;

/// The link whose pose `grasp_pose` gives: `link` when given, else the SRDF's end
/// effector on the chain, else the chain's tip. Errors when `link` is not a link of
/// the chain.
pub fn grasp_link(scene: &Scene, link: Option<&str>) -> Result<String, String> {
    let on_chain = |n: &str| scene.chain.links.iter().any(|l| l.name == n);
    if let Some(l) = link {
        if !on_chain(l) {
            let names: Vec<&str> = scene.chain.links.iter().map(|l| l.name.as_str()).collect();
            return Err(format!(
                "--grasp-link '{l}' is not a link of the chain {} -> {} (links: {})",
                scene.chain.base,
                scene.chain.tip,
                names.join(", ")
            ));
        }
        return Ok(l.to_string());
    }
    if let Some(s) = &scene.srdf
        && let Some(e) = s.end_effectors.iter().find(|e| on_chain(&e.parent_link))
    {
        return Ok(e.parent_link.clone());
    }
    Ok(scene.chain.tip.clone())
}

fn pose_msg(p: &Pose) -> Value {
    let q = nalgebra::UnitQuaternion::from_rotation_matrix(&p.rotation);
    let t = p.translation.vector;
    json!({
        "position": { "x": t.x, "y": t.y, "z": t.z },
        "orientation": { "x": q.i, "y": q.j, "z": q.k, "w": q.w },
    })
}

/// A `trajectory_msgs/JointTrajectory` of one point reached at 1 s: `joints` (name,
/// value), or none (left to the planner).
fn posture_msg(joints: Option<Vec<(String, f64)>>) -> Value {
    let Some(j) = joints else {
        return json!({ "joint_names": [], "points": [] });
    };
    let (names, values): (Vec<String>, Vec<f64>) = j.into_iter().unzip();
    json!({
        "joint_names": names,
        "points": [{
            "positions": values,
            "velocities": [],
            "accelerations": [],
            "effort": [],
            "time_from_start": { "sec": 1, "nanosec": 0 },
        }],
    })
}

/// Most turn (rad) and most change of heading (rad) within a straight stretch.
const STRAIGHT_TOLERANCE: f64 = 1e-3;

/// The object's first straight stretch: from sample 0, the samples whose pose is
/// sample 0's moved along one line without turning (within [`STRAIGHT_TOLERANCE`]):
/// the unit direction (base frame) and the length (m). A planner can take it as a
/// Cartesian move; a motion that turns or curves from its start gives the first
/// step's direction and length, one that does not move `(+z, 0)`.
fn straight_start(trajectory: &[Pose], base_from_world: &Pose) -> (nalgebra::Vector3<f64>, f64) {
    let Some(first) = trajectory.first() else {
        return (nalgebra::Vector3::z(), 0.0);
    };
    let moved =
        |p: &Pose| base_from_world.rotation * (p.translation.vector - first.translation.vector);
    let Some(d) = trajectory
        .get(1)
        .map(moved)
        .filter(|d| d.norm() > 0.0)
        .map(|d| d.normalize())
    else {
        return (nalgebra::Vector3::z(), 0.0);
    };
    let mut length = moved(&trajectory[1]).norm();
    for p in &trajectory[2..] {
        let m = moved(p);
        let turned = (first.rotation.inverse() * p.rotation).angle();
        let off = m.normalize().cross(&d).norm();
        if turned > STRAIGHT_TOLERANCE || off > STRAIGHT_TOLERANCE || m.dot(&d) < length {
            break;
        }
        length = m.norm();
    }
    (d, length)
}

fn vector3_stamped(frame: &str, v: nalgebra::Vector3<f64>) -> Value {
    json!({ "header": { "frame_id": frame }, "vector": { "x": v.x, "y": v.y, "z": v.z } })
}

/// The document: `{"format": "moveit_msgs/Grasp", "frame_id", "grasp_link", "grasps":
/// [moveit_msgs/Grasp, ...]}`, best first. `trajectory` is the sweep's
/// (`world_from_object` per sample). `grasp_quality` is `1 / (1 + J / samples)`
/// (1 for a motion that never comes within `delta` of an obstacle). The postures are
/// written where the grasp has a width and the hand has URDF joints, else left empty.
pub fn grasps_document(
    report: &SweepReport,
    scene: &Scene,
    trajectory: &[Pose],
    link: &str,
) -> Result<Value, String> {
    let k = scene
        .chain
        .links
        .iter()
        .position(|l| l.name == link)
        .ok_or_else(|| format!("'{link}' is not a link of the chain"))?;
    let base = &scene.chain.base;
    let base_from_world = scene.world_from_base.inverse();
    let mut data = scene.chain.data();
    let at: rustc_hash::FxHashMap<usize, &crate::sweep::GraspResult> =
        report.grasps.iter().map(|g| (g.index, g)).collect();
    // the motion after the grasp: the object's first straight stretch, base frame
    let retreat = straight_start(trajectory, &base_from_world);
    let mut out = Vec::new();
    for i in &report.ranking {
        let Some(g) = at.get(i) else {
            continue;
        };
        if g.collision_free != Some(true) {
            continue;
        }
        let Some(q) = &g.grasp_joints else {
            continue;
        };
        scene.chain.forward(q, &mut data);
        let base_from_link = data.links[k];
        let base_from_tcp = scene.chain.tip_pose(q);
        let link_from_tcp = base_from_link.inverse() * base_from_tcp;
        // the TCP moves along its own z onto the grasp: that axis in the link's frame
        let approach_dir = link_from_tcp.rotation * nalgebra::Vector3::z();
        let approach = scene.approach.map_or(0.0, |a| a.distance);
        let (retreat_dir, retreat) = retreat;
        let mean = g.mean_cost.unwrap_or(f64::INFINITY);
        let width = scene.grasps.get(*i).and_then(|x| x.width);
        let posture = |w: Option<f64>| match (&scene.gripper, w) {
            (Some(hand), Some(w)) => posture_msg(hand.posture(w)),
            _ => posture_msg(None),
        };
        let open = width
            .zip(scene.gripper.as_ref())
            .map(|(w, hand)| (w + crate::grasp::OPEN_MARGIN).min(hand.max_width));
        out.push(json!({
            "id": g.name,
            "pre_grasp_posture": posture(open),
            "grasp_posture": posture(width),
            "grasp_pose": { "header": { "frame_id": base }, "pose": pose_msg(&base_from_link) },
            "grasp_quality": 1.0 / (1.0 + mean),
            "pre_grasp_approach": {
                "direction": vector3_stamped(link, approach_dir),
                "desired_distance": approach,
                "min_distance": approach,
            },
            "post_grasp_retreat": {
                "direction": vector3_stamped(base, retreat_dir),
                "desired_distance": retreat,
                "min_distance": retreat,
            },
            "max_contact_force": 0.0,
            "allowed_touch_objects": [],
        }));
    }
    Ok(json!({
        "format": "moveit_msgs/Grasp",
        "frame_id": base,
        "grasp_link": link,
        "grasps": out,
    }))
}

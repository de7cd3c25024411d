//! `sweep --grasps-out FILE`: the ranked collision-free grasps as `moveit_msgs/Grasp`
//! messages written as JSON (field for field, ROS message layout), for a planner to
//! take: `grasp_pose` is the pose of the end effector's parent link (the SRDF's
//! `end_effector parent_link`, else a link given, else the chain's tip) in the robot's
//! base frame; `pre_grasp_approach` and `post_grasp_retreat` are direction + desired
//! and minimum distance.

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

fn vector3_stamped(frame: &str, v: nalgebra::Vector3<f64>) -> Value {
    json!({ "header": { "frame_id": frame }, "vector": { "x": v.x, "y": v.y, "z": v.z } })
}

/// The document: `{"format": "moveit_msgs/Grasp", "frame_id", "grasp_link", "grasps":
/// [moveit_msgs/Grasp, ...]}`, best first. `trajectory` is the sweep's
/// (`world_from_object` per sample). `grasp_quality` is `1 / (1 + J / samples)`
/// (1 for a motion that never comes within `delta` of an obstacle).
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
        // the motion after the grasp: the object's first step, in the base frame
        let (retreat_dir, retreat) = match (trajectory.first(), trajectory.get(1)) {
            (Some(a), Some(b)) => {
                let d = base_from_world.rotation * (b.translation.vector - a.translation.vector);
                let n = d.norm();
                if n > 0.0 {
                    (d / n, n)
                } else {
                    (nalgebra::Vector3::z(), 0.0)
                }
            }
            _ => (nalgebra::Vector3::z(), 0.0),
        };
        let mean = g.mean_cost.unwrap_or(f64::INFINITY);
        let no_posture = json!({ "joint_names": [], "points": [] });
        out.push(json!({
            "id": g.name,
            "pre_grasp_posture": no_posture,
            "grasp_posture": no_posture,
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

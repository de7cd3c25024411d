//! Reports of grasp synthesis: JSON (usable as a scene's `grasp_files`), CSV
//! (`name,x,y,z,qx,qy,qz,qw,width,quality`, also a grasp file) and a summary.

use nalgebra::UnitQuaternion;
use serde_json::json;

use crate::grasp::{AntipodalParams, Gripper, Synthesis};
use crate::robot::Pose;

/// `[x, y, z, w]` of a pose's rotation.
pub fn quat_xyzw(p: &Pose) -> [f64; 4] {
    let q = UnitQuaternion::from_rotation_matrix(&p.rotation);
    [q.i, q.j, q.k, q.w]
}

/// The whole result as JSON: object, gripper, parameters, counts, grasps.
pub fn json(
    object: &str,
    kind: &str,
    g: &Gripper,
    p: &AntipodalParams,
    s: &Synthesis,
) -> serde_json::Value {
    let grasps: Vec<serde_json::Value> = s
        .grasps
        .iter()
        .map(|x| {
            let t = x.object_from_tcp.translation.vector;
            json!({
                "name": x.name,
                "xyz": [t.x, t.y, t.z],
                "quat": quat_xyzw(&x.object_from_tcp),
                "width": x.width,
                "quality": x.quality,
                "contacts": x.contacts.iter().map(|c| [c.x, c.y, c.z]).collect::<Vec<_>>(),
            })
        })
        .collect();
    json!({
        "object": object,
        "kind": kind,
        "frame": "object_from_tcp",
        "gripper": {
            "urdf": g.origin,
            "hand": g.hand,
            "tcp": g.tcp,
            "driver": g.driver,
            "motion": g.motion,
            "fingers": g.fingers.iter().map(|f| json!({
                "link": f.link, "joint": f.joint,
                "parts": f.parts.iter().map(|p| p.link.as_str()).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "min_width": g.min_width,
            "max_width": g.max_width,
            "closing_axis": g.closing_axis.as_slice(),
            "approach_axis": g.approach_axis.as_slice(),
            "pad_size": g.pad_size,
        },
        "params": {
            "count": p.count,
            "friction": p.friction,
            "seed": p.seed,
            "roll_steps": p.roll_steps,
            "clearance": p.clearance,
            "max_off_centre": p.max_off_centre,
        },
        "stats": s.stats,
        "grasps": grasps,
    })
}

/// CSV with a header: `name,x,y,z,qx,qy,qz,qw,width,quality`.
pub fn csv(s: &Synthesis) -> String {
    let mut out = String::from("name,x,y,z,qx,qy,qz,qw,width,quality\n");
    for g in &s.grasps {
        let t = g.object_from_tcp.translation.vector;
        let q = quat_xyzw(&g.object_from_tcp);
        out.push_str(&format!(
            "{},{},{},{},{},{},{},{},{},{}\n",
            g.name, t.x, t.y, t.z, q[0], q[1], q[2], q[3], g.width, g.quality
        ));
    }
    out
}

/// A few lines for people: how many, from what, why the rest were dropped.
pub fn summary(
    object: &str,
    kind: &str,
    g: &Gripper,
    p: &AntipodalParams,
    s: &Synthesis,
    seconds: f64,
) -> String {
    let st = &s.stats;
    let q: Vec<f64> = s.grasps.iter().map(|x| x.quality).collect();
    let best = q.iter().copied().fold(f64::INFINITY, f64::min);
    let mut out = format!(
        "{} grasps of {object} ({kind}) for {} (opening {:.4} m, mu {}), in {seconds:.3} s\n",
        s.grasps.len(),
        g.hand,
        g.max_width,
        p.friction
    );
    out.push_str(&format!(
        "  {} contact pairs: {} without an opposite contact, {} too wide, {} outside the cone\n",
        st.pairs, st.no_opposite, st.too_wide, st.outside_cone
    ));
    out.push_str(&format!(
        "  placements dropped: {} open hand hits the object, {} a finger misses, {} touch off centre, {} touch outside the cone, {} near-duplicates\n",
        st.hand_collides, st.finger_misses, st.off_centre, st.contact_outside_cone, st.duplicates
    ));
    if !q.is_empty() {
        out.push_str(&format!("  best quality (friction needed) {best:.3}\n"));
    }
    if s.grasps.len() < p.count {
        out.push_str(&format!(
            "  note: {} of the {} grasps asked for were found within {} contact pairs\n",
            s.grasps.len(),
            p.count,
            st.pairs
        ));
    }
    out
}

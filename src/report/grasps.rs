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
            let mut row = json!({
                "name": x.name,
                "xyz": [t.x, t.y, t.z],
                "quat": quat_xyzw(&x.object_from_tcp),
                "width": x.width,
                "quality": x.quality,
                "contacts": x.contacts.iter().map(|c| [c.x, c.y, c.z]).collect::<Vec<_>>(),
                "pressed": x.pressed.iter().map(|c| [c.x, c.y, c.z]).collect::<Vec<_>>(),
                "normals": x.normals.iter().map(|n| [n.x, n.y, n.z]).collect::<Vec<_>>(),
                "force_closure": x.force_closure,
            });
            if let Some([m, rad]) = x.tolerance {
                row["tolerance"] = json!({"mm": m * 1e3, "deg": rad.to_degrees()});
            }
            row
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
            "open_margin": crate::grasp::OPEN_MARGIN,
            "approach_distance": p.approach_distance,
            "pad_margin": p.pad_margin,
            "footprint_depth": p.footprint_depth,
            "force_closure": p.force_closure,
            "tolerance_samples": p.tolerance_samples,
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
        "  placements dropped: {} open hand hits the object, {} hits it on the approach, {} a finger misses, {} touch off centre, {} touch off the pads, {} near a pad's edge, {} touch outside the cone, {} not in force closure, {} near-duplicates\n",
        st.hand_collides,
        st.approach_collides,
        st.finger_misses,
        st.off_centre,
        st.off_pad,
        st.near_pad_edge,
        st.contact_outside_cone,
        st.no_force_closure,
        st.duplicates
    ));
    if !q.is_empty() {
        let closed = s.grasps.iter().filter(|x| x.force_closure).count();
        out.push_str(&format!(
            "  best quality (friction needed) {best:.3}; {closed} of {} in force closure\n",
            s.grasps.len()
        ));
    }
    let tol: Vec<[f64; 2]> = s.grasps.iter().filter_map(|x| x.tolerance).collect();
    if !tol.is_empty() {
        let mut mm: Vec<f64> = tol.iter().map(|t| t[0] * 1e3).collect();
        let mut deg: Vec<f64> = tol.iter().map(|t| t[1].to_degrees()).collect();
        mm.sort_by(f64::total_cmp);
        deg.sort_by(f64::total_cmp);
        out.push_str(&format!(
            "  pose error tolerated (median): {:.2} mm, {:.1} deg\n",
            mm[mm.len() / 2],
            deg[deg.len() / 2]
        ));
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

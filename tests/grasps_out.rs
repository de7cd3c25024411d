//! `sweep --grasps-out`: the moveit_msgs/Grasp file carries the hand's postures (open
//! to the width the verdict checked, closed to the touches) and the motion's first
//! straight stretch as the post-grasp retreat.

mod common;

use postgrasp::scene::Scene;

fn grasps_out(scene: &str) -> serde_json::Value {
    let dir = std::env::temp_dir().join(format!("pg-grasps-out-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let out = dir.join(format!("{}.json", scene.replace('/', "_")));
    let (rc, _, err) = common::run_cli(&[
        "sweep",
        scene,
        "--backend",
        "cpu",
        "--grasps-out",
        out.to_str().unwrap(),
    ]);
    assert_eq!(rc, 0, "{err}");
    serde_json::from_str(&std::fs::read_to_string(&out).unwrap()).unwrap()
}

#[test]
fn postures_open_to_the_checked_width_and_close_to_the_touches() {
    let path = "assets/scenes/can_slot.toml";
    let scene = Scene::load(std::path::Path::new(path)).unwrap();
    let hand = scene
        .gripper
        .as_ref()
        .expect("synthesised grasps read the hand");
    let doc = grasps_out(path);
    let grasps = doc["grasps"].as_array().unwrap();
    assert!(!grasps.is_empty());
    for m in grasps {
        let id = m["id"].as_str().unwrap();
        let width = scene
            .grasps
            .iter()
            .find(|g| g.name == id)
            .and_then(|g| g.width)
            .unwrap();
        let value = |key: &str| {
            let p = &m[key];
            // the Panda's fingers: one driving joint, its mimic follows; each finger
            // moves half the opening
            assert_eq!(
                p["joint_names"],
                serde_json::json!(["panda_finger_joint1"]),
                "{id}"
            );
            let pt = &p["points"][0];
            assert_eq!(pt["time_from_start"]["sec"], 1);
            pt["positions"][0].as_f64().unwrap()
        };
        let (open, closed) = (value("pre_grasp_posture"), value("grasp_posture"));
        let checked = (width + postgrasp::grasp::OPEN_MARGIN).min(hand.max_width);
        for (value, at) in [(closed, width), (open, checked)] {
            // the hand's own closing puts the pads `at` apart there, and each finger
            // is about half of it out (the pad faces lie a few um off the joint's zero)
            assert!(
                (hand.width_at(value) - at).abs() < 1e-6,
                "{id}: {value} for {at}"
            );
            assert!((value - at / 2.0).abs() < 1e-4, "{id}: {value} for {at}");
        }
        assert!(open > closed, "{id}");
    }
}

#[test]
fn grasps_without_a_width_leave_the_postures_to_the_planner() {
    let doc = grasps_out("assets/scenes/pick_place.toml");
    for m in doc["grasps"].as_array().unwrap() {
        assert_eq!(m["grasp_posture"]["joint_names"], serde_json::json!([]));
        assert_eq!(m["pre_grasp_posture"]["points"], serde_json::json!([]));
    }
}

#[test]
fn the_retreat_is_the_motions_first_straight_stretch() {
    // pick_place's object rises from (0.45, -0.30, 0.45) towards (0.45, -0.20, 0.50),
    // then turns along y: the retreat is along that first leg, not one sample's step
    let doc = grasps_out("assets/scenes/pick_place.toml");
    let m = &doc["grasps"][0];
    let r = &m["post_grasp_retreat"];
    assert_eq!(r["direction"]["header"]["frame_id"], "panda_link0");
    let v = &r["direction"]["vector"];
    let d = [
        v["x"].as_f64().unwrap(),
        v["y"].as_f64().unwrap(),
        v["z"].as_f64().unwrap(),
    ];
    let leg: [f64; 3] = [0.0, 0.10, 0.05];
    let n = (leg[1] * leg[1] + leg[2] * leg[2]).sqrt();
    for k in 0..3 {
        assert!((d[k] - leg[k] / n).abs() < 1e-9, "{d:?}");
    }
    let dist = r["desired_distance"].as_f64().unwrap();
    // within the first leg (0.112 m) and far more than one of its 100 samples
    assert!(dist > 0.09 && dist <= n + 1e-9, "{dist}");
    assert_eq!(r["min_distance"], r["desired_distance"]);
}

//! SRDF: parsed, checked against the URDF, and each use of it in a scene: the group as
//! the chain, a named state as the IK seed, the end effector as the hand, the disabled
//! collision pairs kept for `check`.

use std::path::{Path, PathBuf};

use postgrasp::robot::Srdf;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn panda_urdf() -> PathBuf {
    root().join("assets/robots/panda/panda.urdf")
}

/// The SRDF MoveIt's setup assistant writes for the Panda (groups by chain and by
/// links, a named state, the hand as end effector, disabled pairs).
const MOVEIT_PANDA: &str = r#"<?xml version="1.0" encoding="UTF-8"?>
<robot name="panda">
  <group name="panda_arm"><chain base_link="panda_link0" tip_link="panda_link8"/></group>
  <group name="hand"><link name="panda_hand"/><link name="panda_leftfinger"/><link name="panda_rightfinger"/></group>
  <group name="arm_tcp"><chain base_link="panda_link0" tip_link="panda_hand_tcp"/></group>
  <group name="both"><group name="panda_arm"/><group name="hand"/></group>
  <group_state name="ready" group="panda_arm">
    <joint name="panda_joint1" value="0"/><joint name="panda_joint2" value="-0.785"/>
    <joint name="panda_joint3" value="0"/><joint name="panda_joint4" value="-2.356"/>
    <joint name="panda_joint5" value="0"/><joint name="panda_joint6" value="1.571"/>
    <joint name="panda_joint7" value="0.785"/>
  </group_state>
  <group_state name="half" group="panda_arm"><joint name="panda_joint1" value="0"/></group_state>
  <end_effector name="hand" parent_link="panda_link8" group="hand" parent_group="panda_arm"/>
  <virtual_joint name="virtual_joint" type="fixed" parent_frame="world" child_link="panda_link0"/>
  <disable_collisions link1="panda_link0" link2="panda_link1" reason="Adjacent"/>
  <disable_collisions link1="panda_link5" link2="panda_link7" reason="Never"/>
</robot>
"#;

fn robot() -> urdf_rs::Robot {
    postgrasp::robot::read_urdf(&panda_urdf()).unwrap().0
}

#[test]
fn parses_groups_states_end_effectors_and_disabled_pairs() {
    let s = Srdf::parse(MOVEIT_PANDA, Path::new("panda.srdf")).unwrap();
    assert_eq!(s.robot, "panda");
    assert_eq!(s.groups.len(), 4);
    assert_eq!(s.group_states[0].joints.len(), 7);
    assert_eq!(s.disabled_collisions.len(), 2);
    assert_eq!(s.disabled_collisions[1].reason.as_deref(), Some("Never"));
    let r = robot();
    s.validate(&r).unwrap();
    assert_eq!(
        s.chain_of("panda_arm", &r).unwrap(),
        ("panda_link0".to_string(), "panda_link8".to_string())
    );
    assert_eq!(s.chain_of("arm_tcp", &r).unwrap().1, "panda_hand_tcp");
    // a group of subgroups with one chain is that chain
    assert_eq!(s.chain_of("both", &r).unwrap().0, "panda_link0");
    assert_eq!(s.end_effector_hand(&r).as_deref(), Some("panda_hand"));
    let names = [
        "panda_joint1",
        "panda_joint2",
        "panda_joint3",
        "panda_joint4",
        "panda_joint5",
        "panda_joint6",
        "panda_joint7",
    ];
    assert_eq!(s.state("ready", &names).unwrap()[3], -2.356);
    let e = s.state("half", &names).unwrap_err().to_string();
    assert!(e.contains("'half'") && e.contains("panda_joint2"), "{e}");
    let e = s.state("nope", &names).unwrap_err().to_string();
    assert!(e.contains("ready, half"), "{e}");
    let e = s.chain_of("hand", &r).unwrap_err().to_string();
    assert!(
        e.contains("'hand'") && e.contains("not one serial chain"),
        "{e}"
    );
}

#[test]
fn bad_srdf_input_is_an_error_naming_the_element() {
    let r = robot();
    let bad = |text: &str| -> String {
        match Srdf::parse(text, Path::new("bad.srdf")) {
            Err(e) => e.to_string(),
            Ok(s) => s.validate(&r).unwrap_err().to_string(),
        }
    };
    let cases = [
        (
            "<robot name=\"panda\"><group name=\"a\">",
            "not readable XML",
        ),
        ("<robots/>", "<robots>"),
        (
            "<robot name=\"panda\">\n<disable_collisions link1=\"panda_link0\"/></robot>",
            "line 2: <disable_collisions> has no 'link2'",
        ),
        (
            "<robot name=\"panda\"><disable_collisions link1=\"panda_link0\" link2=\"ghost\"/></robot>",
            "link 'ghost'",
        ),
        (
            "<robot name=\"panda\"><group name=\"g\"><joint name=\"ghost_joint\"/></group></robot>",
            "joint 'ghost_joint'",
        ),
        (
            "<robot name=\"panda\"><group_state name=\"s\" group=\"nope\"/></robot>",
            "no group named 'nope'",
        ),
        (
            "<robot name=\"panda\"><group name=\"g\"/><group_state name=\"s\" group=\"g\"><joint name=\"panda_joint1\" value=\"abc\"/></group_state></robot>",
            "value 'abc'",
        ),
        (
            "<robot name=\"panda\"><group name=\"g\"/><end_effector name=\"e\" parent_link=\"ghost\" group=\"g\"/></robot>",
            "end_effector 'e' parent_link",
        ),
    ];
    for (text, want) in cases {
        let e = bad(text);
        assert!(e.contains("bad.srdf") && e.contains(want), "{text}: {e}");
    }
}

fn scene(dir: &Path, robot: &str, extra: &str) -> PathBuf {
    std::fs::create_dir_all(dir).unwrap();
    std::fs::write(dir.join("panda.srdf"), MOVEIT_PANDA).unwrap();
    let text = format!(
        "[robot]\nurdf = \"{}\"\n{robot}\n{extra}\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.5] }}, {{ xyz = [0.4, 0.02, 0.5] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0], rpy = [3.141592653589793, 0, 0] }}\n",
        panda_urdf().display()
    );
    let f = dir.join("s.toml");
    std::fs::write(&f, text).unwrap();
    f
}

#[test]
fn a_scene_takes_the_group_the_named_seed_and_the_hand_from_its_srdf() {
    let dir = std::env::temp_dir().join(format!("pg-srdf-scene-{}", std::process::id()));
    let f = scene(
        &dir,
        "srdf = \"panda.srdf\"\ngroup = \"arm_tcp\"",
        "[ik]\nseed = \"ready\"\n",
    );
    let s = postgrasp::scene::Scene::load(&f).unwrap();
    assert_eq!(s.chain.tip, "panda_hand_tcp");
    assert_eq!(s.ik_seed[1], -0.785);
    assert_eq!(s.srdf_found.as_deref(), Some("named by the scene"));
    assert_eq!(s.srdf.as_ref().unwrap().disabled_collisions.len(), 2);
    // the end effector's parent is the tip of panda_arm; an explicit tip wins
    let f = scene(
        &dir,
        "srdf = \"panda.srdf\"\ngroup = \"panda_arm\"\ntip = \"panda_hand_tcp\"",
        "",
    );
    let s = postgrasp::scene::Scene::load(&f).unwrap();
    assert_eq!(
        (s.chain.base.as_str(), s.chain.tip.as_str()),
        ("panda_link0", "panda_hand_tcp")
    );
    // errors name the key
    for (robot, extra, want) in [
        ("srdf = \"panda.srdf\"\ngroup = \"nope\"", "", "robot.group"),
        ("group = \"panda_arm\"", "", "has no SRDF"),
        (
            "base = \"panda_link0\"\ntip = \"panda_hand_tcp\"",
            "[ik]\nseed = \"ready\"\n",
            "ik.seed",
        ),
        (
            "srdf = \"missing.srdf\"\ngroup = \"panda_arm\"",
            "",
            "robot.srdf",
        ),
        ("srdf = \"panda.srdf\"", "", "robot.base"),
    ] {
        let f = scene(&dir, robot, extra);
        let e = postgrasp::scene::Scene::load(&f).unwrap_err().to_string();
        assert!(e.contains(want), "{robot} {extra}: {e}");
    }
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn grasp_synthesis_runs_with_the_srdf_end_effectors_hand() {
    let dir = std::env::temp_dir().join(format!("pg-srdf-hand-{}", std::process::id()));
    let f = scene(
        &dir,
        "srdf = \"panda.srdf\"\ngroup = \"arm_tcp\"",
        &format!(
            "[grasp_synthesis]\nobject = \"{}\"\ncount = 8\n",
            root().join("assets/objects/can.obj").display()
        ),
    );
    let s = postgrasp::scene::Scene::load(&f).unwrap();
    assert!(!s.grasps.is_empty());
    // the SRDF's hand link is what the generator read the fingers from
    let g =
        postgrasp::grasp::Gripper::from_urdf(&panda_urdf(), &s.chain, Some("panda_hand")).unwrap();
    assert_eq!(g.hand, "panda_hand");
    let _ = std::fs::remove_dir_all(&dir);
}

//! Each URDF error is named, with the link or joint; real URDF features load.

use postgrasp::Error;
use postgrasp::robot::Chain;

fn urdf(joints: &str) -> String {
    format!(
        r#"<robot name="t">
  <link name="a"/><link name="b"/><link name="c"/><link name="side"/>
  <link name="finger"><visual><geometry><mesh filename="package://nowhere/finger.stl"/></geometry></visual>
    <collision><geometry><mesh filename="package://nowhere/finger.stl"/></geometry></collision></link>
  {joints}
</robot>"#
    )
}

const GOOD: &str = r#"
  <joint name="j1" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 2"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>
  <joint name="j2" type="prismatic"><origin xyz="1 0 0"/><parent link="b"/><child link="c"/><axis xyz="1 0 0"/><limit lower="0" upper="0.5" effort="1" velocity="1"/></joint>
  <joint name="jside" type="fixed"><parent link="b"/><child link="side"/></joint>
  <joint name="jf" type="prismatic"><parent link="c"/><child link="finger"/><axis xyz="0 1 0"/><limit lower="0" upper="0.04" effort="1" velocity="1"/><mimic joint="j2"/></joint>
"#;

fn load(joints: &str, base: &str, tip: &str) -> Result<Chain, Error> {
    Chain::from_urdf_str(&urdf(joints), "inline.urdf", base, tip)
}

#[test]
fn good_chain_loads_with_branches_mimic_and_missing_meshes() {
    let c = load(GOOD, "a", "c").unwrap();
    assert_eq!(c.dof(), 2);
    assert_eq!(
        c.dofs[0].axis.into_inner(),
        nalgebra::Vector3::z(),
        "axis normalised"
    );
    assert_eq!(c.n_chain_links, 3);
    assert!(c.link_index("side").is_some() && c.link_index("finger").is_some());
    assert_eq!(c.skipped_meshes.len(), 1);
    // prismatic along x after a 1 m offset
    let t = c.tip_pose(&[0.0, 0.25]);
    assert!((t.translation.vector - nalgebra::Vector3::new(1.25, 0.0, 0.0)).norm() < 1e-15);
}

#[test]
fn no_such_base_or_tip_link() {
    let e = load(GOOD, "a", "nope").unwrap_err();
    assert!(
        matches!(&e, Error::NoSuchLink { link, .. } if link == "nope"),
        "{e}"
    );
    assert!(e.to_string().contains("inline.urdf") && e.to_string().contains("'nope'"));
    let e = load(GOOD, "zz", "c").unwrap_err();
    assert!(
        matches!(&e, Error::NoSuchLink { link, .. } if link == "zz"),
        "{e}"
    );
}

#[test]
fn joint_naming_a_missing_link() {
    let j = r#"<joint name="j1" type="fixed"><parent link="a"/><child link="ghost"/></joint>"#;
    let e = load(j, "a", "b").unwrap_err();
    assert!(
        matches!(&e, Error::NoSuchLink { link, context, .. } if link == "ghost" && context.contains("j1")),
        "{e}"
    );
}

#[test]
fn no_path_from_base_to_tip() {
    // c is a sibling branch of side, not below it
    let e = load(GOOD, "side", "c").unwrap_err();
    assert!(
        matches!(&e, Error::NoPath { base, tip, .. } if base == "side" && tip == "c"),
        "{e}"
    );
    // reversed direction: the base is below the tip
    let e = load(GOOD, "c", "a").unwrap_err();
    assert!(matches!(e, Error::NoPath { .. }));
}

#[test]
fn unsupported_floating_and_planar_joints_on_the_path() {
    for kind in ["floating", "planar"] {
        let j = format!(
            r#"<joint name="jx" type="{kind}"><parent link="a"/><child link="b"/></joint>"#
        );
        let e = load(&j, "a", "b").unwrap_err();
        assert!(
            matches!(&e, Error::UnsupportedJoint { joint, kind: k, .. } if joint == "jx" && k == kind),
            "{e}"
        );
        assert!(e.to_string().contains(kind));
    }
    // off the path a floating joint is fine
    let j = format!(
        "{GOOD}{}",
        r#"<link name="cam"/><joint name="jcam" type="floating"><parent link="a"/><child link="cam"/></joint>"#
    );
    let c = Chain::from_urdf_str(&urdf(&j), "x", "a", "c").unwrap();
    assert!(c.link_index("cam").is_some());
}

#[test]
fn zero_axis_is_named() {
    let j = r#"<joint name="jz" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#;
    let e = load(j, "a", "b").unwrap_err();
    assert!(
        matches!(&e, Error::ZeroAxis { joint, .. } if joint == "jz"),
        "{e}"
    );
}

#[test]
fn inverted_limits_are_named() {
    let j = r#"<joint name="jl" type="revolute"><parent link="a"/><child link="b"/><limit lower="1" upper="-1" effort="1" velocity="1"/></joint>"#;
    let e = load(j, "a", "b").unwrap_err();
    assert!(
        matches!(&e, Error::BadLimits { joint, .. } if joint == "jl"),
        "{e}"
    );
}

#[test]
fn malformed_files() {
    for text in [
        "<robot name=\"x\"><link name=\"a\"></robot>",
        "not xml at all",
        "<robot name=\"x\"><link name=\"a\"/><joint name=\"j\" type=\"revolute\"><parent link=\"a\"/></joint></robot>",
    ] {
        let e = Chain::from_urdf_str(text, "bad.urdf", "a", "a").unwrap_err();
        assert!(matches!(e, Error::MalformedUrdf { .. }), "{text}: {e}");
        assert!(e.to_string().starts_with("bad.urdf: malformed URDF"));
    }
    let e =
        Chain::from_urdf_file(std::path::Path::new("/no/such/file.urdf"), "a", "b").unwrap_err();
    assert!(matches!(e, Error::Io { .. }) && e.to_string().contains("/no/such/file.urdf"));
}

#[test]
fn two_parents_is_not_a_tree() {
    let j = r#"<joint name="j1" type="fixed"><parent link="a"/><child link="c"/></joint>
               <joint name="j2" type="fixed"><parent link="b"/><child link="c"/></joint>"#;
    let e = load(j, "a", "c").unwrap_err();
    assert!(matches!(e, Error::NotATree { .. }), "{e}");
}

#[test]
fn joint_count_and_nan_are_checked_at_the_boundary() {
    let c = load(GOOD, "a", "c").unwrap();
    assert!(matches!(
        c.check_q(&[0.0]),
        Err(Error::JointCount {
            expected: 2,
            got: 1,
            ..
        })
    ));
    let e = c.check_q(&[0.0, f64::NAN]).unwrap_err();
    assert!(e.to_string().contains("j2"), "{e}");
}

#[test]
fn a_generated_urdf_that_only_declares_the_xacro_namespace_is_a_urdf() {
    let text = urdf(GOOD).replace(
        "<robot name=\"t\">",
        "<!-- autogenerated by xacro from t.urdf.xacro; ${not} $(a macro) in a comment -->\n<robot name=\"t\" xmlns:xacro=\"http://www.ros.org/wiki/xacro\">",
    );
    assert!(!postgrasp::robot::is_xacro(&text));
    let c = Chain::from_urdf_str(&text, "generated.urdf", "a", "c").unwrap();
    assert_eq!(c.dof(), 2);
}

#[test]
fn real_xacro_is_refused_by_its_macros() {
    let ns = "xmlns:xacro=\"http://www.ros.org/wiki/xacro\"";
    for (what, text) in [
        (
            "a macro element",
            format!(
                "<robot name=\"t\" {ns}><xacro:macro name=\"m\"><link name=\"a\"/></xacro:macro><xacro:m/></robot>"
            ),
        ),
        (
            "a property substitution",
            format!("<robot name=\"t\" {ns}><link name=\"${{prefix}}a\"/></robot>"),
        ),
        (
            "a $(find) substitution",
            "<robot name=\"t\"><link name=\"a\"><collision><geometry><mesh filename=\"$(find pkg)/m.stl\"/></geometry></collision></link></robot>".to_string(),
        ),
        (
            "an undeclared xacro prefix",
            "<robot name=\"t\"><xacro:include filename=\"x.xacro\"/></robot>".to_string(),
        ),
    ] {
        assert!(postgrasp::robot::is_xacro(&text), "{what}");
        let e = Chain::from_urdf_str(&text, "robot.urdf.xacro", "a", "a").unwrap_err();
        assert!(
            e.to_string().contains("xacro file") && e.to_string().contains("robot.urdf.xacro"),
            "{what}: {e}"
        );
    }
}

#[test]
fn a_cycle_anywhere_in_the_tree_is_named() {
    // c -> a closes the loop a -> b -> c -> a; the chain a -> b alone is a fine path
    let j = format!(
        "{GOOD}{}",
        r#"<joint name="jback" type="fixed"><parent link="c"/><child link="a"/></joint>"#
    );
    let e = load(&j, "a", "b").unwrap_err();
    assert!(
        matches!(&e, Error::NotATree { message, .. } if message.contains("cycle") && message.contains("jback")),
        "{e}"
    );
}

#[test]
fn every_joint_is_validated_not_only_the_chains() {
    // off the path a -> b: a zero axis, inverted limits, a mimic of nothing, a
    // duplicate joint name
    let side = |joint: &str| {
        format!(
            "{GOOD}<link name=\"x\"/>{}",
            joint.replace("PARENT", "<parent link=\"side\"/><child link=\"x\"/>")
        )
    };
    let e = load(
        &side(r#"<joint name="jz" type="revolute">PARENT<axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint>"#),
        "a",
        "b",
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::ZeroAxis { joint, .. } if joint == "jz"),
        "{e}"
    );
    let e = load(
        &side(r#"<joint name="jl" type="prismatic">PARENT<limit lower="0.5" upper="0.1" effort="1" velocity="1"/></joint>"#),
        "a",
        "b",
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::BadLimits { joint, .. } if joint == "jl"),
        "{e}"
    );
    let e = load(
        &side(r#"<joint name="jm" type="revolute">PARENT<limit lower="-1" upper="1" effort="1" velocity="1"/><mimic joint="ghost"/></joint>"#),
        "a",
        "b",
    )
    .unwrap_err();
    assert!(
        e.to_string().contains("'jm'") && e.to_string().contains("ghost"),
        "{e}"
    );
    let e = load(
        &side(r#"<joint name="j1" type="fixed">PARENT</joint>"#),
        "a",
        "b",
    )
    .unwrap_err();
    assert!(
        matches!(&e, Error::NotATree { message, .. } if message.contains("two joints are named 'j1'")),
        "{e}"
    );
}

#[test]
fn a_missing_link_lists_every_link_name() {
    let many: String = (0..20)
        .map(|i| format!(r#"<link name="l{i}"/><joint name="jl{i}" type="fixed"><parent link="a"/><child link="l{i}"/></joint>"#))
        .collect();
    let e = load(&format!("{GOOD}{many}"), "a", "nope")
        .unwrap_err()
        .to_string();
    assert!(e.contains("the 25 links are") && e.contains("l19"), "{e}");
}

/// A COLLADA document: one tetrahedron with a corner at the origin and edges of 100
/// units along x, y and z, placed by a node translated by (10, 0, 0) units.
fn tetra_dae(unit: f64, up: &str) -> String {
    format!(
        r##"<?xml version="1.0" encoding="utf-8"?>
<COLLADA xmlns="http://www.collada.org/2005/11/COLLADASchema" version="1.4.1">
  <asset><unit name="u" meter="{unit}"/><up_axis>{up}</up_axis></asset>
  <library_geometries>
    <geometry id="tet" name="tet"><mesh>
      <source id="tet-pos"><float_array id="tet-pos-array" count="12">0 0 0 100 0 0 0 100 0 0 0 100</float_array>
        <technique_common><accessor source="#tet-pos-array" count="4" stride="3">
          <param name="X" type="float"/><param name="Y" type="float"/><param name="Z" type="float"/>
        </accessor></technique_common></source>
      <vertices id="tet-vtx"><input semantic="POSITION" source="#tet-pos"/></vertices>
      <triangles count="4"><input semantic="VERTEX" source="#tet-vtx" offset="0"/><p>0 2 1 0 1 3 0 3 2 1 2 3</p></triangles>
    </mesh></geometry>
  </library_geometries>
  <library_visual_scenes><visual_scene id="Scene">
    <node id="n"><translate>10 0 0</translate><instance_geometry url="#tet"/></node>
  </visual_scene></library_visual_scenes>
  <scene><instance_visual_scene url="#Scene"/></scene>
</COLLADA>"##
    )
}

#[test]
fn collada_meshes_with_their_unit_up_axis_and_urdf_scale() {
    let dir = std::env::temp_dir().join(format!("pg-dae-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        // (unit, up axis, <mesh scale>, the tip of the +x edge, the +y edge, the +z edge)
        (
            0.001,
            "Z_UP",
            "1 1 1",
            [0.11, 0.0, 0.0],
            [0.01, 0.1, 0.0],
            [0.01, 0.0, 0.1],
        ),
        (
            0.01,
            "Z_UP",
            "1 1 1",
            [1.1, 0.0, 0.0],
            [0.1, 1.0, 0.0],
            [0.1, 0.0, 1.0],
        ),
        // Y up: the document's y is the URDF's z, its z the URDF's -y
        (
            0.001,
            "Y_UP",
            "1 1 1",
            [0.11, 0.0, 0.0],
            [0.01, 0.0, 0.1],
            [0.01, -0.1, 0.0],
        ),
        // the URDF's scale on top of the unit
        (
            0.001,
            "Z_UP",
            "2 1 0.5",
            [0.22, 0.0, 0.0],
            [0.02, 0.1, 0.0],
            [0.02, 0.0, 0.05],
        ),
    ];
    for (k, (unit, up, scale, ex, ey, ez)) in cases.into_iter().enumerate() {
        let dae = dir.join(format!("tet{k}.dae"));
        std::fs::write(&dae, tetra_dae(unit, up)).unwrap();
        let text = format!(
            r#"<robot name="r"><link name="a"/><link name="b"><collision><geometry><mesh filename="{}" scale="{scale}"/></geometry></collision></link>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
            dae.display()
        );
        let urdf = dir.join(format!("r{k}.urdf"));
        std::fs::write(&urdf, text).unwrap();
        let c = Chain::from_urdf_file(&urdf, "a", "b").unwrap();
        let hull = &c.links[1].hulls[0].hull;
        // the corner at the document's origin, moved by the node's 10 units along x
        let sx = if k == 3 { 2.0 } else { 1.0 };
        let origin_corner = [10.0 * unit * sx, 0.0, 0.0];
        for want in [origin_corner, ex, ey, ez] {
            let near = hull
                .vertices
                .iter()
                .map(|v| (v - nalgebra::Vector3::from(want)).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(
                near < 1e-6,
                "case {k}: no hull vertex at {want:?} ({:?})",
                hull.vertices
            );
        }
        assert_eq!(hull.vertices.len(), 4, "case {k}");
    }
    // a COLLADA file that is not one: named, with the link
    std::fs::write(
        dir.join("bad.dae"),
        "<COLLADA><library_geometries><geometry",
    )
    .unwrap();
    std::fs::write(
        dir.join("bad.urdf"),
        format!(
            r#"<robot name="r"><link name="a"/><link name="b"><collision><geometry><mesh filename="{}"/></geometry></collision></link>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
            dir.join("bad.dae").display()
        ),
    )
    .unwrap();
    let e = Chain::from_urdf_file(&dir.join("bad.urdf"), "a", "b")
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("link 'b'") && e.contains("bad.dae") && e.contains("XML"),
        "{e}"
    );
    let _ = std::fs::remove_dir_all(&dir);
}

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

//! glTF meshes written by another tool (trimesh; `tools/make_gltf_fixtures.py`), read
//! here and compared with what trimesh reads back, in glTF's Y-up frame turned to Z up;
//! and the same Panda link as the STL it came from.

mod common;

use std::path::{Path, PathBuf};

use postgrasp::geometry::{read_mesh_vertices, read_trimesh};

fn data() -> PathBuf {
    common::root().join("tests/data/gltf")
}

fn expected() -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(data().join("expected.json")).unwrap()).unwrap()
}

/// Vertices back in glTF's frame (Y up) from postgrasp's Z up, sorted.
fn in_gltf_frame(v: &[[f64; 3]]) -> Vec<[f64; 3]> {
    let mut out: Vec<[f64; 3]> = v.iter().map(|p| [p[0], p[2], -p[1]]).collect();
    out.sort_by(|a, b| a.partial_cmp(b).unwrap());
    out
}

fn worst(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .zip(b)
        .flat_map(|(p, q)| (0..3).map(move |i| (p[i] - q[i]).abs()))
        .fold(0.0, f64::max)
}

#[test]
fn gltf_and_glb_equal_trimeshs_reading_with_the_nodes_applied() {
    let e = expected();
    for name in ["link1.glb", "scene.gltf"] {
        let m = read_trimesh(&data().join(name), 1.0).unwrap_or_else(|e| panic!("{name}: {e}"));
        let want: Vec<[f64; 3]> = serde_json::from_value(e[name]["vertices"].clone()).unwrap();
        assert_eq!(
            m.triangles.len() as u64,
            e[name]["triangles"].as_u64().unwrap(),
            "{name}"
        );
        let got = in_gltf_frame(&m.vertices);
        let d = worst(&got, &want);
        assert!(d < 1e-6, "{name}: {d}");
        // a deliberately wrong reading is caught: Y up taken as Z up
        let mut raw = m.vertices.clone();
        raw.sort_by(|a, b| a.partial_cmp(b).unwrap());
        assert!(worst(&raw, &want) > 1e-3, "{name}");
        // the URDF route reads the same points
        let v = read_mesh_vertices(&data().join(name), [1.0; 3]).unwrap();
        assert!(v.len() >= m.vertices.len());
    }
}

#[test]
fn a_glb_of_a_panda_link_is_its_stl_turned_to_z_up() {
    let Some(robots) = common::example_robot_data() else {
        return;
    };
    let stl = robots.join("panda_description/meshes/collision/link1.stl");
    let mut s: Vec<[f64; 3]> = read_mesh_vertices(&stl, [1.0; 3]).unwrap();
    s.sort_by(|a, b| a.partial_cmp(b).unwrap());
    s.dedup();
    // the STL in glTF's frame is the STL as written: the glb holds the same numbers
    let g = read_trimesh(&data().join("link1.glb"), 1.0).unwrap();
    let got = in_gltf_frame(&g.vertices);
    assert!(worst(&got, &s) < 1e-7, "{}", worst(&got, &s));
}

#[test]
fn a_urdf_link_with_a_glb_collision_mesh_is_read() {
    let dir = std::env::temp_dir().join(format!("pg-gltf-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::copy(data().join("link1.glb"), dir.join("link1.glb")).unwrap();
    std::fs::write(
        dir.join("arm.urdf"),
        r#"<robot name="a"><link name="base"/><link name="l1"><collision><geometry><mesh filename="link1.glb"/></geometry></collision></link>
<joint name="j1" type="revolute"><parent link="base"/><child link="l1"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#,
    )
    .unwrap();
    let c = postgrasp::robot::Chain::from_urdf_file(&dir.join("arm.urdf"), "base", "l1").unwrap();
    let l = &c.links[c.link_index("l1").unwrap()];
    assert_eq!(l.hulls.len(), 1);
    assert!(l.hulls[0].hull.vertices.len() > 20);
    let _ = std::fs::remove_dir_all(&dir);
}

fn error_of(path: &Path) -> String {
    read_trimesh(path, 1.0).unwrap_err()
}

#[test]
fn broken_gltf_files_are_errors_naming_what_is_wrong() {
    let dir = std::env::temp_dir().join(format!("pg-gltf-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // a truncated GLB
    let glb = std::fs::read(data().join("link1.glb")).unwrap();
    std::fs::write(dir.join("cut.glb"), &glb[..glb.len() / 2]).unwrap();
    let e = error_of(&dir.join("cut.glb"));
    assert!(e.contains("glTF"), "{e}");
    // a .gltf whose buffer file is missing
    std::fs::copy(data().join("scene.gltf"), dir.join("scene.gltf")).unwrap();
    let e = error_of(&dir.join("scene.gltf"));
    assert!(
        e.contains("buffer 0") && e.contains("gltf_buffer_0.bin"),
        "{e}"
    );
    // not JSON at all
    std::fs::write(dir.join("junk.gltf"), "solid cube\n").unwrap();
    let e = error_of(&dir.join("junk.gltf"));
    assert!(e.contains("not a readable glTF"), "{e}");
    let _ = std::fs::remove_dir_all(&dir);
}

//! World descriptions from planners: a cuRobo world YAML and a MoveIt `.scene` (both
//! of its formats) build the same obstacles, and sweep to the same report, as the same
//! world written as TOML; a world moved is caught; a bad file is refused by line.

mod common;

use std::path::{Path, PathBuf};

use postgrasp::scene::Scene;

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("postgrasp-world-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    // SAFETY: every test of this binary sets the same value before reading it
    unsafe {
        std::env::set_var(
            "POSTGRASP_CACHE_DIR",
            std::env::temp_dir().join("postgrasp-world-cache"),
        )
    };
    d
}

/// The pick-and-place example (its trajectory and grasps) with `obstacles` instead of
/// its walls, written into `d`.
fn scene(d: &Path, name: &str, obstacles: &str) -> PathBuf {
    let base =
        std::fs::read_to_string(common::root().join("assets/scenes/pick_place.toml")).unwrap();
    let head = &base[..base.find("# The slot:").unwrap()];
    let tail = &base[base.find("[cost]").unwrap()..];
    let urdf = common::root().join("assets/robots/panda/panda.urdf");
    let text = head.replace("../robots/panda/panda.urdf", &urdf.display().to_string())
        + obstacles
        + "\n"
        + tail;
    let p = d.join(name);
    std::fs::write(&p, text).unwrap();
    p
}

fn report(scene: &Scene) -> serde_json::Value {
    common::report_json(scene)
}

/// The world of the tests, as TOML: the two walls (the far one turned 0.3 rad about z),
/// a ball and a post beside the path.
const TOML_WORLD: &str = r#"
[[obstacles]]
name = "wall-near"
box = { centre = [0.345, 0.0, 0.25], size = [0.05, 0.20, 0.50], quat = [0.0, 0.0, 0.0, 1.0] }

[[obstacles]]
name = "wall-far"
box = { centre = [0.555, 0.0, 0.25], size = [0.05, 0.20, 0.50], quat = [0.0, 0.0, 0.14943813247359922, 0.98877107793604224] }

[[obstacles]]
name = "ball"
sphere = { centre = [0.45, 0.42, 0.5], radius = 0.06 }

[[obstacles]]
name = "post"
cylinder = { radius = 0.04, length = 0.6, pose = { xyz = [0.3, 0.3, 0.3], quat = [0.0, 0.0, 0.0, 1.0] } }
"#;

const CUROBO_WORLD: &str = r#"
# as cuRobo writes it: pose is x, y, z, qw, qx, qy, qz
cuboid:
  wall-near:
    dims: [0.05, 0.20, 0.50]
    pose: [0.345, 0.0, 0.25, 1.0, 0.0, 0.0, 0.0]
    color: [0.6, 0.6, 0.6, 1.0]
  wall-far:
    dims: [0.05, 0.20, 0.50]
    pose: [0.555, 0.0, 0.25, 0.98877107793604224, 0.0, 0.0, 0.14943813247359922]
sphere:
  ball:
    position: [0.45, 0.42, 0.5]
    radius: 0.06
cylinder:
  post:
    radius: 0.04
    height: 0.6
    pose: [0.3, 0.3, 0.3, 1.0, 0.0, 0.0, 0.0]
"#;

/// MoveIt's format since 1.0: object poses, then shapes in the object's frame.
const MOVEIT_SCENE: &str = "pick_place_world
* wall-near
0.345 0.0 0.25
0 0 0 1
1
box
0.05 0.20 0.50
0 0 0
0 0 0 1
0 0 0 0
0
* wall-far
0.555 0.0 0.25
0 0 0.14943813247359922 0.98877107793604224
1
box
0.05 0.20 0.50
0 0 0
0 0 0 1
0.5 0.5 0.5 1
1
handle 0 0 0.3
0 0 0 1
* ball
0.45 0.42 0.5
0 0 0 1
1
sphere
0.06
0 0 0
0 0 0 1
0 0 0 0
0
* post
0.3 0.3 0.3
0 0 0 1
1
cylinder
0.04 0.6
0 0 0
0 0 0 1
0 0 0 0
0
.
";

/// The format before MoveIt 1.0: no object poses, shapes in the world frame.
const MOVEIT_SCENE_OLD: &str = "pick_place_world
* wall-near
1
box
0.05 0.20 0.50
0.345 0.0 0.25
0 0 0 1
0 0 0 0
* wall-far
1
box
0.05 0.20 0.50
0.555 0.0 0.25
0 0 0.14943813247359922 0.98877107793604224
0 0 0 0
* ball
1
sphere
0.06
0.45 0.42 0.5
0 0 0 1
0 0 0 0
* post
1
cylinder
0.04 0.6
0.3 0.3 0.3
0 0 0 1
0 0 0 0
.
";

#[test]
fn a_curobo_world_and_a_moveit_scene_sweep_as_the_same_world_in_toml() {
    let d = dir("same");
    std::fs::write(d.join("world.yml"), CUROBO_WORLD).unwrap();
    std::fs::write(d.join("room.scene"), MOVEIT_SCENE).unwrap();
    std::fs::write(d.join("old.scene"), MOVEIT_SCENE_OLD).unwrap();
    let toml = Scene::load(&scene(&d, "toml.toml", TOML_WORLD)).unwrap();
    let want = report(&toml);
    assert_eq!(toml.obstacles.len(), 4);
    for (name, entry) in [
        ("curobo.toml", "[[obstacles]]\nworld = \"world.yml\"\n"),
        ("moveit.toml", "[[obstacles]]\nscene = \"room.scene\"\n"),
        (
            "moveit_old.toml",
            "[[obstacles]]\nscene = { file = \"old.scene\" }\n",
        ),
    ] {
        let s = Scene::load(&scene(&d, name, entry)).unwrap_or_else(|e| panic!("{name}: {e}"));
        assert_eq!(s.obstacles, toml.obstacles, "{name}: obstacles differ");
        assert_eq!(report(&s), want, "{name}: reports differ");
    }
    // the walls still decide the side grasps, as in the example
    let rows = want["grasps"].as_array().unwrap();
    assert!(rows.iter().any(|g| g["collision_free"] == false), "{want}");
    // a deliberately different world is caught: the ball moved onto the path
    std::fs::write(
        d.join("moved.yml"),
        CUROBO_WORLD.replace("[0.45, 0.42, 0.5]", "[0.45, 0.0, 0.5]"),
    )
    .unwrap();
    let moved = Scene::load(&scene(
        &d,
        "moved.toml",
        "[[obstacles]]\nworld = \"moved.yml\"\n",
    ))
    .unwrap();
    assert_ne!(report(&moved), want);
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn capsules_meshes_prefixes_offsets_and_objects_of_several_shapes() {
    let d = dir("kinds");
    std::fs::copy(
        common::root().join("assets/scenes/env/shelf.obj"),
        d.join("shelf.obj"),
    )
    .unwrap();
    std::fs::write(
        d.join("world.yml"),
        "capsule:\n  rod:\n    radius: 0.03\n    base: [0.0, 0.0, 0.1]\n    tip: [0.0, 0.0, 0.5]\n    pose: [0.3, 0.3, 0.0, 1.0, 0.0, 0.0, 0.0]\n  lying:\n    radius: 0.02\n    base: [0.0, 0.0, 0.0]\n    tip: [0.2, 0.0, 0.0]\n    pose: [0.0, -0.5, 0.1, 1.0, 0.0, 0.0, 0.0]\nmesh:\n  shelf:\n    file_path: shelf.obj\n    pose: [1.2, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0]\n    scale: [1.0, 1.0, 1.0]\n",
    )
    .unwrap();
    let toml = r#"
[[obstacles]]
name = "rod"
capsule = { radius = 0.03, length = 0.4, pose = { xyz = [0.3, 0.3, 0.3], quat = [0.0, 0.0, 0.0, 1.0] } }
[[obstacles]]
name = "shelf"
mesh = { file = "shelf.obj", pose = { xyz = [1.2, 0.0, 0.0], quat = [0.0, 0.0, 0.0, 1.0] } }
"#;
    let t = Scene::load(&scene(&d, "t.toml", toml)).unwrap();
    let w = Scene::load(&scene(
        &d,
        "w.toml",
        "[[obstacles]]\nworld = \"world.yml\"\n",
    ))
    .unwrap();
    let pick = |s: &Scene, g: &str| -> Vec<postgrasp::scene::Obstacle> {
        s.obstacles
            .iter()
            .filter(|o| o.group == g)
            .cloned()
            .collect()
    };
    assert_eq!(pick(&w, "rod"), pick(&t, "rod"));
    assert_eq!(pick(&w, "shelf"), pick(&t, "shelf"));
    assert!(
        pick(&w, "shelf").len() > 1,
        "the mesh was decomposed into pieces"
    );
    // a capsule's polytope fits what an obstacle takes, and the scene sweeps
    assert!(pick(&w, "rod")[0].planes.len() <= postgrasp::geometry::MAX_NARROW_PLANES);
    report(&w);
    // a capsule along x: its ends are inside, a point beyond them is not
    let lying = pick(&w, "lying");
    let inside = |p: [f64; 3]| {
        lying[0]
            .planes
            .iter()
            .all(|q| q[0] * p[0] + q[1] * p[1] + q[2] * p[2] <= q[3] + 1e-12)
    };
    assert!(inside([0.0, -0.5, 0.1]) && inside([0.2, -0.5, 0.1]) && inside([0.21, -0.5, 0.1]));
    assert!(!inside([0.23, -0.5, 0.1]) && !inside([0.1, -0.5, 0.13]));
    // a name prefixes the entries; a pose moves the whole file
    let p = Scene::load(&scene(
        &d,
        "p.toml",
        "[[obstacles]]\nname = \"lab\"\nworld = { file = \"world.yml\", pose = { xyz = [0.0, 0.0, 1.0] } }\n",
    ))
    .unwrap();
    let rod = pick(&p, "lab/rod");
    assert_eq!(rod.len(), 1);
    assert!((rod[0].world_from_obstacle.translation.z - 1.3).abs() < 1e-12);
    // a MoveIt object of two shapes (a box and an inline mesh): one obstacle group in
    // the object's frame, its pieces where the file puts them
    std::fs::write(
        d.join("two.scene"),
        "two\n* table\n0.5 0 0\n0 0 0.7071067811865476 0.7071067811865476\n2\nbox\n0.4 0.2 0.02\n0 0 0.2\n0 0 0 1\n0 0 0 0\nmesh\n4 4\n0 0 0\n0.1 0 0\n0 0.1 0\n0 0 0.1\n0 2 1\n0 1 3\n0 3 2\n1 2 3\n0 0 0.3\n0 0 0 1\n0 0 0 0\n0\n.\n",
    )
    .unwrap();
    let s = Scene::load(&scene(
        &d,
        "two.toml",
        "[[obstacles]]\nscene = \"two.scene\"\n",
    ))
    .unwrap();
    let table = pick(&s, "table");
    assert!(table.len() >= 2, "{table:?}");
    for o in &table {
        assert!((o.world_from_obstacle.translation.x - 0.5).abs() < 1e-12);
    }
    // the box (turned 90 degrees with the object) reaches 0.1 m along world x, 0.2 along y
    let boxed = &table[0];
    let inside = |p: [f64; 3]| {
        boxed
            .planes
            .iter()
            .all(|q| q[0] * p[0] + q[1] * p[1] + q[2] * p[2] <= q[3] + 1e-9)
    };
    assert!(inside([0.59, 0.0, 0.2]) && inside([0.5, 0.19, 0.2]));
    assert!(!inside([0.62, 0.0, 0.2]) && !inside([0.5, 0.0, 0.25]));
    // the tetrahedron's corners are covered by the mesh's pieces
    let mesh: Vec<_> = table[1..].to_vec();
    for c in [
        [0.5, 0.0, 0.3],
        [0.5, 0.1, 0.3],
        [0.4, 0.0, 0.3],
        [0.5, 0.0, 0.4],
    ] {
        assert!(
            mesh.iter().any(|o| o
                .planes
                .iter()
                .all(|q| q[0] * c[0] + q[1] * c[1] + q[2] * c[2] <= q[3] + 1e-6)),
            "corner {c:?}"
        );
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn bad_world_files_are_refused_by_line_and_entry() {
    let d = dir("bad");
    let cases: &[(&str, &str, &str, &[&str])] = &[
        (
            "a.yml",
            "world",
            "cuboid:\n  box:\n    dims: [0.1, 0.1]\n    pose: [0, 0, 0, 1, 0, 0, 0]\n",
            &["a.yml", "line 3"],
        ),
        (
            "b.yml",
            "world",
            "cuboid:\n  box:\n    dims: [0.1, 0.1, 0.1]\n    pose: [0, 0, 0, 1, 0, 0, 0]\n    mass: 2\n",
            &["b.yml", "mass"],
        ),
        (
            "c.yml",
            "world",
            "voxel:\n  scan:\n    dims: [1, 1, 1]\n",
            &["c.yml", "voxel"],
        ),
        (
            "d.yml",
            "world",
            "cuboid:\n  box:\n    dims: [0.1, -0.1, 0.1]\n    pose: [0, 0, 0, 1, 0, 0, 0]\n",
            &["box.size"],
        ),
        (
            "e.yml",
            "world",
            "cuboid:\n  box:\n    dims: [0.1, 0.1, 0.1]\n    pose: [0, 0, 0, 0, 0, 0, 0]\n",
            &["'box'", "quat"],
        ),
        (
            "f.yml",
            "world",
            "sphere:\n  s#1:\n    radius: 0.1\n    position: [0, 0, 0]\n",
            &["s#1", "'#'"],
        ),
        ("g.yml", "world", "cuboid: [1, 2]\n", &["g.yml", "cuRobo"]),
        (
            "a.scene",
            "scene",
            "s\n* box\n1\nbox\n0.1 0.1\n",
            &["a.scene", "line"],
        ),
        (
            "b.scene",
            "scene",
            "s\n* p\n1\nplane\n0 0 1 0\n0 0 0\n0 0 0 1\n0 0 0 0\n.\n",
            &["plane", "line 4"],
        ),
        (
            "c.scene",
            "scene",
            "s\n* t\n1\ntorus\n0.1\n",
            &["torus", "line 4"],
        ),
        (
            "d.scene",
            "scene",
            "s\n* t\n1\nsphere\nabc\n",
            &["'abc'", "line 5"],
        ),
        (
            "e.scene",
            "scene",
            "s\n* m\n1\nmesh\n3 1\n0 0 0\n1 0 0\n0 1 0\n0 1 7\n0 0 0\n0 0 0 1\n0 0 0 0\n.\n",
            &["triangle 0", "line 9"],
        ),
        (
            "f.scene",
            "scene",
            "s\nbox\n.\n",
            &["unknown marker 'box'", "line 2"],
        ),
        (
            "g.scene",
            "scene",
            "s\n* b\n1\nsphere\n0.1\n0 0 0\n0 0 0 1\n0 0 0 0\n",
            &["ends"],
        ),
    ];
    for (file, kind, text, want) in cases {
        std::fs::write(d.join(file), text).unwrap();
        let s = scene(
            &d,
            &format!("{file}.toml"),
            &format!("[[obstacles]]\n{kind} = \"{file}\"\n"),
        );
        let e = Scene::load(&s).map(|_| ()).expect_err(file).to_string();
        for w in *want {
            assert!(e.contains(w), "{file}: '{w}' not in: {e}");
        }
    }
    // a world file is an obstacle of its own; a missing file is named
    let s = scene(
        &d,
        "both.toml",
        "[[obstacles]]\nname = \"x\"\nworld = \"a.yml\"\nbox = { centre = [0, 0, 0], size = [1, 1, 1] }\n",
    );
    assert!(
        Scene::load(&s)
            .map(|_| ())
            .unwrap_err()
            .to_string()
            .contains("alone")
    );
    let s = scene(&d, "gone.toml", "[[obstacles]]\nscene = \"gone.scene\"\n");
    assert!(
        Scene::load(&s)
            .map(|_| ())
            .unwrap_err()
            .to_string()
            .contains("gone.scene")
    );
    // arrays in the scene (what the Python objects hand over) are checked too
    for (entry, want) in [
        (
            "name = \"m\"\ninline_mesh = { vertices = [[0, 0, 0], [1, 0, 0], [0, 1, 0]], triangles = [[0, 1, 3]] }",
            "triangles[0]",
        ),
        (
            "name = \"m\"\ninline_mesh = { vertices = [[0, 0, 0]], triangles = [] }",
            "0 triangles",
        ),
        (
            "name = \"c\"\ncloud_points = { points = [[0, 0, 0], [1e9, 0, 0]], voxel = 0.02 }",
            "points[1]",
        ),
        (
            "name = \"c\"\ncloud_points = { points = [[0, 0, 0]], voxel = -1.0 }",
            "voxel",
        ),
    ] {
        let s = scene(&d, "arrays.toml", &format!("[[obstacles]]\n{entry}\n"));
        let e = Scene::load(&s).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains(want), "{entry}: {e}");
    }
    // two entries of one name
    std::fs::write(d.join("twice.yml"), "cuboid:\n  a:\n    dims: [0.1, 0.1, 0.1]\n    pose: [2, 0, 0, 1, 0, 0, 0]\nsphere:\n  a:\n    radius: 0.1\n    position: [2, 1, 0]\n").unwrap();
    let s = scene(&d, "twice.toml", "[[obstacles]]\nworld = \"twice.yml\"\n");
    assert!(
        Scene::load(&s)
            .map(|_| ())
            .unwrap_err()
            .to_string()
            .contains("two obstacles are named 'a'")
    );
    let _ = std::fs::remove_dir_all(&d);
}

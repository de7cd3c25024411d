//! Obstacles from files: mesh decomposition (enclosure, excess, cache), point clouds
//! (voxel boxes grown by the points' balls), URDF environments, and every reader's errors.

mod common;

use std::path::{Path, PathBuf};

use postgrasp::geometry::{ConvexHull, DecompositionParams, decompose, read_cloud, read_trimesh};
use postgrasp::scene::Scene;

fn cache() {
    // one cache folder for this test binary, so the decomposition is computed once
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        let d = std::env::temp_dir().join(format!("postgrasp-imported-{}", std::process::id()));
        // SAFETY: set once, before any test of this binary reads it (all call this first)
        unsafe { std::env::set_var("POSTGRASP_CACHE_DIR", &d) };
    });
}

fn env(name: &str) -> PathBuf {
    common::root().join("assets/scenes/env").join(name)
}

fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let d = std::env::temp_dir().join(format!("postgrasp-readers-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let p = d.join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A scene of the pick-and-place example with one obstacle given as TOML.
fn scene_with(dir: &Path, obstacle: &str) -> Result<Scene, String> {
    let base =
        std::fs::read_to_string(common::root().join("assets/scenes/pick_place.toml")).unwrap();
    let head = &base[..base.find("# The slot:").unwrap()];
    let urdf = common::root().join("assets/robots/panda/panda.urdf");
    let text = head.replace("../robots/panda/panda.urdf", &urdf.display().to_string())
        + "[[obstacles]]\n"
        + obstacle
        + "\n";
    let p = dir.join(format!("scene-{}.toml", text.len()));
    std::fs::write(&p, text).unwrap();
    Scene::load(&p).map_err(|e| e.to_string())
}

#[test]
fn the_shelf_decomposition_encloses_the_mesh_surface() {
    cache();
    let mesh = read_trimesh(&env("shelf.obj"), 1.0).unwrap();
    assert_eq!(mesh.triangles.len(), 84);
    let d = decompose(&mesh, &DecompositionParams::default()).unwrap();
    assert!(d.pieces.len() >= 7, "{} pieces", d.pieces.len());
    let hulls: Vec<ConvexHull> = d
        .pieces
        .iter()
        .map(|p| ConvexHull::from_points(p).unwrap())
        .collect();
    let inside = |p: nalgebra::Vector3<f64>| hulls.iter().any(|h| h.depth(&p) >= -1e-9);
    for v in &mesh.vertices {
        assert!(
            inside(nalgebra::Vector3::from(*v)),
            "vertex {v:?} outside every piece"
        );
    }
    // the surface too: points spread over every triangle
    let mut rng = postgrasp::rng::Rng::new(5);
    for t in &mesh.triangles {
        let c = t.map(|i| nalgebra::Vector3::from(mesh.vertices[i as usize]));
        for _ in 0..50 {
            let (mut a, mut b) = (rng.uniform(0.0, 1.0), rng.uniform(0.0, 1.0));
            if a + b > 1.0 {
                (a, b) = (1.0 - a, 1.0 - b);
            }
            let p = c[0] + (c[1] - c[0]) * a + (c[2] - c[0]) * b;
            assert!(inside(p), "surface point {p:?} outside every piece");
        }
    }
    let excess = d.excess().unwrap();
    assert!(
        (-1e-9..0.15).contains(&excess),
        "excess {excess} (the goal: at most 15 %)"
    );
    // a deliberately wrong piece set (every piece shrunk by 2 mm) is caught by the same check
    let shrunk: Vec<ConvexHull> = hulls
        .iter()
        .map(|h| {
            let c = h.centroid();
            let pts: Vec<[f64; 3]> = h
                .vertices
                .iter()
                .map(|v| {
                    let d = v - c;
                    let p = c + d * (1.0 - 0.002 / d.norm().max(0.002));
                    [p.x, p.y, p.z]
                })
                .collect();
            ConvexHull::from_points(&pts).unwrap()
        })
        .collect();
    assert!(mesh.vertices.iter().any(|v| {
        !shrunk
            .iter()
            .any(|h| h.depth(&nalgebra::Vector3::from(*v)) >= -1e-9)
    }));
}

#[test]
fn a_convex_mesh_is_one_piece_and_scenes_name_and_cache_pieces() {
    cache();
    let dir =
        std::env::temp_dir().join(format!("postgrasp-imported-scenes-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    // a cube as an ASCII STL: convex, one piece named as the obstacle
    let cube = "solid c\n".to_string()
        + &[
            [[0, 0, 0], [1, 1, 0], [1, 0, 0]],
            [[0, 0, 0], [0, 1, 0], [1, 1, 0]],
            [[0, 0, 1], [1, 0, 1], [1, 1, 1]],
            [[0, 0, 1], [1, 1, 1], [0, 1, 1]],
            [[0, 0, 0], [1, 0, 0], [1, 0, 1]],
            [[0, 0, 0], [1, 0, 1], [0, 0, 1]],
            [[0, 1, 0], [1, 1, 1], [1, 1, 0]],
            [[0, 1, 0], [0, 1, 1], [1, 1, 1]],
            [[0, 0, 0], [0, 0, 1], [0, 1, 1]],
            [[0, 0, 0], [0, 1, 1], [0, 1, 0]],
            [[1, 0, 0], [1, 1, 0], [1, 1, 1]],
            [[1, 0, 0], [1, 1, 1], [1, 0, 1]],
        ]
        .iter()
        .map(|t| {
            format!(
                "facet normal 0 0 0\nouter loop\n{}endloop\nendfacet\n",
                t.iter()
                    .map(|v| format!("vertex {} {} {}\n", v[0], v[1], v[2]))
                    .collect::<String>()
            )
        })
        .collect::<String>()
        + "endsolid c\n";
    let stl = tmp("cube.stl", cube.as_bytes());
    let s = scene_with(
        &dir,
        &format!(
            "name = \"cube\"\nmesh = {{ file = \"{}\", scale = 0.1, pose = {{ xyz = [0.45, 0.6, 0.3] }} }}",
            stl.display()
        ),
    )
    .unwrap();
    assert_eq!(s.obstacles.len(), 1);
    assert_eq!(s.obstacles[0].name, "cube");
    assert_eq!(s.obstacles[0].planes.len(), 6);
    // the shelf: pieces shelf#0.., in one group, cached the second time
    let shelf = format!(
        "name = \"shelf\"\nmesh = {{ file = \"{}\", pose = {{ xyz = [0.8, 0.0, 0.0] }} }}",
        env("shelf.obj").display()
    );
    let a = scene_with(&dir, &shelf).unwrap();
    assert!(a.obstacles.len() > 1);
    assert!(
        a.obstacles
            .iter()
            .all(|o| o.group == "shelf" && o.name.starts_with("shelf#"))
    );
    let b = scene_with(&dir, &(shelf.clone() + "\n")).unwrap();
    assert!(
        b.decompositions[0].cached,
        "the second load reads the cache"
    );
    assert_eq!(a.obstacles, b.obstacles);
    // allowed contacts may name the whole group
    let allowed = shelf.clone()
        + "\n\n[[allowed_contacts]]\nlinks = [\"panda_hand\"]\nobstacle = \"shelf\"\n";
    let c = scene_with(&dir, &allowed).unwrap();
    assert!(
        c.obstacles
            .iter()
            .all(|o| o.skipped_points().is_some_and(|v| v.iter().any(|b| *b)))
    );
    // '#' is reserved for pieces
    let e = scene_with(
        &dir,
        "name = \"a#b\"\nbox = { centre = [1, 1, 1], size = [0.1, 0.1, 0.1] }",
    )
    .unwrap_err();
    assert!(e.contains("'#'"), "{e}");
}

#[test]
fn clouds_become_boxes_that_hold_every_point() {
    cache();
    let pts = read_cloud(&env("table_scan.ply")).unwrap();
    assert_eq!(pts.len(), 4200);
    let dir =
        std::env::temp_dir().join(format!("postgrasp-imported-clouds-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let s = scene_with(
        &dir,
        &format!(
            "name = \"scan\"\ncloud = {{ file = \"{}\", voxel = 0.02 }}",
            env("table_scan.ply").display()
        ),
    )
    .unwrap();
    assert!(
        s.obstacles.len() > 3 && s.obstacles.len() < 600,
        "{}",
        s.obstacles.len()
    );
    for p in &pts {
        let held = s.obstacles.iter().any(|o| {
            o.planes
                .iter()
                .all(|h| h[0] * p[0] + h[1] * p[1] + h[2] * p[2] <= h[3] + 1e-9)
        });
        assert!(held, "point {p:?} in no box");
    }
    // fewer, larger boxes at a coarser voxel
    let coarse = scene_with(
        &dir,
        &format!(
            "name = \"scan\"\ncloud = {{ file = \"{}\", voxel = 0.05 }}",
            env("table_scan.ply").display()
        ),
    )
    .unwrap();
    assert!(coarse.obstacles.len() < s.obstacles.len());
    // PCD (ASCII and binary) and XYZ give the same points
    let three = [[0.1, 0.2, 0.3], [-0.5, 0.25, 1.0], [0.0, 0.0, 0.5]];
    let ascii = "# .PCD v0.7\nVERSION 0.7\nFIELDS x y z rgb\nSIZE 4 4 4 4\nTYPE F F F F\nCOUNT 1 1 1 1\nWIDTH 3\nHEIGHT 1\nVIEWPOINT 0 0 0 1 0 0 0\nPOINTS 3\nDATA ascii\n".to_string()
        + &three.iter().map(|p| format!("{} {} {} 0\n", p[0], p[1], p[2])).collect::<String>();
    let mut binary = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 3\nHEIGHT 1\nPOINTS 3\nDATA binary\n".to_vec();
    for p in &three {
        for v in p {
            binary.extend((*v as f32).to_le_bytes());
        }
    }
    let xyz = three
        .iter()
        .map(|p| format!("{} {} {}\n", p[0], p[1], p[2]))
        .collect::<String>();
    for (name, bytes) in [
        ("a.pcd", ascii.into_bytes()),
        ("b.pcd", binary.clone()),
        ("c.xyz", xyz.into_bytes()),
    ] {
        let got = read_cloud(&tmp(name, &bytes)).unwrap();
        assert_eq!(got.len(), 3, "{name}");
        for (g, w) in got.iter().zip(&three) {
            for a in 0..3 {
                assert!((g[a] - w[a]).abs() < 1e-6, "{name}: {g:?} vs {w:?}");
            }
        }
    }
}

#[test]
fn an_environment_urdf_names_its_links() {
    cache();
    let dir = std::env::temp_dir().join(format!("postgrasp-imported-urdf-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let s = scene_with(
        &dir,
        &format!(
            "name = \"cell\"\nurdf = {{ file = \"{}\", pose = {{ xyz = [0.0, 0.0, 0.01] }} }}",
            env("workcell.urdf").display()
        ),
    )
    .unwrap();
    let names: Vec<&str> = s.obstacles.iter().map(|o| o.name.as_str()).collect();
    assert!(
        names.contains(&"cell/bench") && names.contains(&"cell/bin"),
        "{names:?}"
    );
    assert!(
        names.iter().any(|n| n.starts_with("cell/shelf#")),
        "{names:?}"
    );
    // the bench box, at the joint's origin and the scene's pose: top face at z = 0.41
    let bench = s.obstacles.iter().find(|o| o.name == "cell/bench").unwrap();
    assert!(
        bench
            .planes
            .iter()
            .any(|p| (p[2] - 1.0).abs() < 1e-9 && (p[3] - 0.41).abs() < 1e-9)
    );
    // a mesh that is not there: the link and the paths tried
    let bad = tmp(
        "bad.urdf",
        b"<robot name=\"r\"><link name=\"a\"><collision><geometry><mesh filename=\"package://nowhere/x.stl\"/></geometry></collision></link></robot>",
    );
    let e = scene_with(
        &dir,
        &format!("name = \"w\"\nurdf = {{ file = \"{}\" }}", bad.display()),
    )
    .unwrap_err();
    assert!(e.contains("link 'a'") && e.contains("nowhere/x.stl"), "{e}");
}

#[test]
fn bad_files_are_clear_errors() {
    cache();
    let dir = std::env::temp_dir().join(format!("postgrasp-imported-bad-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let mut binary_stl = vec![0u8; 80];
    binary_stl.extend(1000u32.to_le_bytes()); // says 1000 triangles, holds none
    let cases: Vec<(&str, Vec<u8>, &str, &str)> = vec![
        ("empty.obj", b"".to_vec(), "mesh", "no triangles"),
        ("index.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n".to_vec(), "mesh", "OBJ"),
        ("nan.obj", b"v 0 0 0\nv 1 0 0\nv 0 NaN 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\n".to_vec(), "mesh", ""),
        ("short.stl", binary_stl, "mesh", "STL"),
        ("bad.ply", b"ply\nformat ascii 1.0\nelement vertex 2\nproperty float x\nproperty float y\nproperty float z\nend_header\n0 0 0\n".to_vec(), "mesh", "PLY"),
        ("nan.ply", b"ply\nformat ascii 1.0\nelement vertex 1\nproperty float x\nproperty float y\nproperty float z\nend_header\nnan 0 0\n".to_vec(), "cloud", "PLY"),
        ("nan.xyz", b"0 0 0\nnan 1 1\n".to_vec(), "cloud", "not finite"),
        ("short.pcd", b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nPOINTS 5\nDATA binary\n\x00\x00".to_vec(), "cloud", "truncated"),
        ("count.pcd", b"FIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nPOINTS 3\nDATA ascii\n0 0 0\n1 1 1\n".to_vec(), "cloud", "POINTS says 3"),
        ("word.xyz", b"0 0 0\n1 one 1\n".to_vec(), "cloud", "line 2"),
        ("none.xyz", b"# nothing\n".to_vec(), "cloud", "no points"),
        ("scan.las", b"x".to_vec(), "cloud", "unknown point-cloud format"),
        ("part.dae", b"x".to_vec(), "mesh", "COLLADA"),
    ];
    for (name, bytes, kind, want) in cases {
        let f = tmp(name, &bytes);
        let toml = if kind == "mesh" {
            format!("name = \"o\"\nmesh = {{ file = \"{}\" }}", f.display())
        } else {
            format!(
                "name = \"o\"\ncloud = {{ file = \"{}\", voxel = 0.05 }}",
                f.display()
            )
        };
        let e = scene_with(&dir, &toml).expect_err(name);
        assert!(
            e.contains(&format!("obstacles[0] ('o').{kind}")),
            "{name}: {e}"
        );
        assert!(e.contains(want), "{name}: wanted '{want}' in: {e}");
    }
    // a voxel too small, a missing file, a bad scale
    let e = scene_with(
        &dir,
        &format!(
            "name = \"o\"\ncloud = {{ file = \"{}\", voxel = 0.0 }}",
            env("table_scan.ply").display()
        ),
    )
    .unwrap_err();
    assert!(e.contains("voxel"), "{e}");
    let e = scene_with(
        &dir,
        "name = \"o\"\nmesh = { file = \"/no/such/shelf.obj\" }",
    )
    .unwrap_err();
    assert!(e.contains("/no/such/shelf.obj"), "{e}");
    let e = scene_with(
        &dir,
        &format!(
            "name = \"o\"\nmesh = {{ file = \"{}\", scale = -1.0 }}",
            env("shelf.obj").display()
        ),
    )
    .unwrap_err();
    assert!(e.contains("scale"), "{e}");
}

#[test]
fn the_example_scenes_with_file_obstacles_sweep_alike_on_both_cpu_backends() {
    cache();
    for name in ["shelf_mesh.toml", "table_cloud.toml", "workcell_urdf.toml"] {
        let scene = Scene::load(&common::root().join("assets/scenes").join(name)).unwrap();
        let opts = postgrasp::sweep::SweepOptions::default();
        let r = postgrasp::sweep::run(
            &scene,
            &mut postgrasp::cost::reference::ReferenceBackend::new(),
            &opts,
        )
        .unwrap();
        let f = postgrasp::sweep::run(&scene, &mut postgrasp::cost::cpu::CpuBackend::new(), &opts)
            .unwrap();
        assert!(r.best.is_some(), "{name}: some grasp is feasible and free");
        assert_eq!(r.ranking, f.ranking, "{name}");
        for (a, b) in r.grasps.iter().zip(&f.grasps) {
            assert_eq!(a.collision_free, b.collision_free, "{name} {}", a.name);
            assert_eq!(a.first_collision, b.first_collision, "{name} {}", a.name);
        }
    }
    // the cloud scene has collisions with its boxes, named as pieces
    let scene = Scene::load(&common::root().join("assets/scenes/table_cloud.toml")).unwrap();
    let r = postgrasp::sweep::run(
        &scene,
        &mut postgrasp::cost::cpu::CpuBackend::new(),
        &Default::default(),
    )
    .unwrap();
    assert!(r.grasps.iter().any(|g| g.collision_free == Some(false)));
}

#[test]
fn the_sweep_report_names_the_mesh_each_piece_came_from() {
    cache();
    let scene = Scene::load(&common::root().join("assets/scenes/workcell_urdf.toml")).unwrap();
    let r = postgrasp::sweep::run(
        &scene,
        &mut postgrasp::cost::cpu::CpuBackend::new(),
        &Default::default(),
    )
    .unwrap();
    assert_eq!(r.mesh_sources.len(), 1);
    let m = &r.mesh_sources[0];
    assert!(m.file.is_absolute() && m.file.ends_with("shelf.obj"));
    // the shelf joint's origin: x = 0.85
    assert!((m.world_from_mesh[0][3] - 0.85).abs() < 1e-12);
    let from_mesh: Vec<&str> = r
        .obstacles
        .iter()
        .filter(|o| o.name.starts_with("workcell/shelf"))
        .map(|o| o.name.as_str())
        .collect();
    assert_eq!(m.pieces, from_mesh);
    assert!(r.obstacles.iter().all(|o| o.group == "workcell"));
    let text = serde_json::to_string(&r).unwrap();
    assert!(text.contains("\"mesh_sources\""));
}

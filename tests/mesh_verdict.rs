//! Mesh obstacles decided on the mesh: a link inside a shelf's bay, clear of the boards
//! but inside a convex piece of the decomposition, is no collision; the same link
//! through a board is. Checked against parry3d's own triangle-mesh distance.

use std::path::Path;

mod common;

use nalgebra::Vector3;
use postgrasp::geometry::{ObstacleShape, hull_intersects};
use postgrasp::robot::Pose;
use postgrasp::scene::Scene;
use postgrasp::verdict::link_touches;

/// The shipped Panda and the example bookshelf (seven boards, open towards the robot)
/// 0.75 m in front of it, decomposed coarsely (`max_pieces`): its pieces fill the bays.
fn shelf_scene(max_pieces: usize) -> (postgrasp::bench::TempDir, Scene) {
    let dir = postgrasp::bench::TempDir::new("mesh-verdict").unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = format!(
        "[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.4] }}, {{ xyz = [0.4, 0.0, 0.41] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n\n[[obstacles]]\nname = \"shelf\"\nmesh = {{ file = \"{}\", max_pieces = {max_pieces}, pose = {{ xyz = [0.75, 0.0, 0.0] }} }}\n",
        root.join("assets/robots/panda/panda.urdf").display(),
        root.join("assets/scenes/env/shelf.obj").display(),
    );
    let path = dir.path().join("shelf.toml");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).expect("scene");
    (dir, scene)
}

/// The shelf's triangles in the world, read from its file (independently of the scene).
fn shelf_triangles() -> parry3d_f64::shape::TriMesh {
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/env/shelf.obj"),
    )
    .unwrap();
    let mut v = Vec::new();
    let mut t = Vec::new();
    for line in text.lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        match f.first() {
            Some(&"v") => {
                let c: Vec<f64> = f[1..4].iter().map(|x| x.parse().unwrap()).collect();
                v.push(parry3d_f64::math::Vector::new(c[0] + 0.75, c[1], c[2]));
            }
            Some(&"f") => {
                let i: Vec<u32> = f[1..]
                    .iter()
                    .map(|x| x.split('/').next().unwrap().parse::<u32>().unwrap() - 1)
                    .collect();
                for k in 1..i.len() - 1 {
                    t.push([i[0], i[k], i[k + 1]]);
                }
            }
            _ => {}
        }
    }
    parry3d_f64::shape::TriMesh::new(v, t).unwrap()
}

/// The hand's hulls at `pose` against the shelf's triangles, by parry3d alone (m).
fn parry_distance(scene: &Scene, pose: &Pose, mesh: &parry3d_f64::shape::TriMesh) -> f64 {
    let l = &scene.chain.links[scene.chain.link_index("panda_hand").unwrap()];
    l.hulls
        .iter()
        .map(|h| {
            let pts: Vec<parry3d_f64::math::Vector> = h
                .hull
                .vertices
                .iter()
                .map(|v| {
                    let w = pose * nalgebra::Point3::from(*v);
                    parry3d_f64::math::Vector::new(w.x, w.y, w.z)
                })
                .collect();
            let poly = parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&pts).unwrap();
            parry3d_f64::query::distance(
                &parry3d_f64::math::Pose::IDENTITY,
                &poly,
                &parry3d_f64::math::Pose::IDENTITY,
                mesh,
            )
            .unwrap()
            .distance
        })
        .fold(f64::INFINITY, f64::min)
}

/// Does the hand at a pose touch some convex piece of `scene`'s obstacles?
fn hand_in_a_piece(scene: &Scene) -> impl Fn(&Pose) -> bool + '_ {
    let centre = scene.world_from_base.translation.vector;
    let shapes: Vec<ObstacleShape> = scene
        .obstacles
        .iter()
        .map(|o| ObstacleShape::from_planes(&o.planes, centre, 3.0).unwrap())
        .collect();
    let hand = &scene.chain.links[scene.chain.link_index("panda_hand").unwrap()];
    move |p: &Pose| {
        shapes
            .iter()
            .any(|s| hand.hulls.iter().any(|h| hull_intersects(&h.hull, p, s)))
    }
}

/// Over the grid `origin + step . (i, j, k)`, `(i, j, k) < counts`, every hand pose
/// inside a piece: the verdict asserted to agree with parry3d's own distance to the
/// triangles `mesh`. The first pose 5 mm clear of the mesh, the first in contact, and
/// how many poses were asked.
fn grid_against_parry(
    scene: &Scene,
    mesh: &parry3d_f64::shape::TriMesh,
    origin: [f64; 3],
    step: [f64; 3],
    counts: [usize; 3],
) -> (Option<Pose>, Option<Pose>, usize) {
    let in_a_piece = hand_in_a_piece(scene);
    let probe = postgrasp::verdict::ObstaclesAt::of_scene(scene).unwrap();
    let (mut free_in_piece, mut touching, mut asked) = (None, None, 0);
    for p in common::grid_poses(origin, step, counts) {
        if !in_a_piece(&p) {
            continue;
        }
        asked += 1;
        let d = parry_distance(scene, &p, mesh);
        let touches = probe.touches("panda_hand", &p).unwrap();
        assert_eq!(
            touches.is_some(),
            d <= 0.0,
            "at {:?}: {d} m, {touches:?}",
            p.translation
        );
        if d > 0.005 && free_in_piece.is_none() {
            free_in_piece = Some(p);
        }
        if touches.is_some() && touching.is_none() {
            touching = Some(p);
        }
    }
    (free_in_piece, touching, asked)
}

#[test]
fn a_hand_in_a_bay_inside_a_piece_is_free_and_through_a_board_is_not() {
    let (_d, scene) = shelf_scene(3);
    assert_eq!(scene.exact_meshes.len(), 1);
    // seven boards, each a closed box
    assert_eq!(scene.exact_meshes[0].parts.len(), 7);
    assert!(scene.exact_meshes[0].closed());
    let pieces = &scene.exact_meshes[0].pieces;
    assert_eq!(pieces.len(), scene.obstacles.len());
    let in_a_piece = hand_in_a_piece(&scene);
    // a grid over the shelf's box: hand poses inside a piece, some free of the boards
    // and some through them (the hand is never wholly inside a board: the boards are
    // thinner)
    let (free_in_piece, through_board, _) = grid_against_parry(
        &scene,
        &shelf_triangles(),
        [0.62, -0.4, 0.0],
        [0.02, 0.05, 0.05],
        [13, 17, 19],
    );
    let free = free_in_piece.expect("a pose inside a piece, 5 mm clear of the boards");
    assert_eq!(link_touches(&scene, "panda_hand", &free).unwrap(), None);
    let board = through_board.expect("a pose through a board");
    assert!(
        link_touches(&scene, "panda_hand", &board)
            .unwrap()
            .is_some()
    );
    // a wrong verdict is told apart: the pieces alone call the free pose a collision
    assert!(in_a_piece(&free));
    // a link that does not exist is named
    let e = link_touches(&scene, "panda_elbow", &free)
        .unwrap_err()
        .to_string();
    assert!(e.contains("panda_elbow"), "{e}");
}

/// pybullet's Kiva pod (a binary STL, Y up), its triangles read here independently:
/// stood up (x, y, z) -> (x, -z, y), scaled by `scale` and moved by `offset`.
fn pod_triangles(file: &Path, scale: f64, offset: Vector3<f64>) -> parry3d_f64::shape::TriMesh {
    let d = std::fs::read(file).unwrap();
    let n = u32::from_le_bytes(d[80..84].try_into().unwrap()) as usize;
    let mut v = Vec::with_capacity(3 * n);
    for t in 0..n {
        let rec = &d[84 + 50 * t..84 + 50 * (t + 1)];
        for c in 0..3 {
            let f = |k: usize| {
                f32::from_le_bytes(
                    rec[12 + 12 * c + 4 * k..16 + 12 * c + 4 * k]
                        .try_into()
                        .unwrap(),
                ) as f64
            };
            let (x, y, z) = (f(0), f(1), f(2));
            v.push(parry3d_f64::math::Vector::new(
                scale * x + offset.x,
                -scale * z + offset.y,
                scale * y + offset.z,
            ));
        }
    }
    let t: Vec<[u32; 3]> = (0..n as u32)
        .map(|i| [3 * i, 3 * i + 1, 3 * i + 2])
        .collect();
    parry3d_f64::shape::TriMesh::new(v, t).unwrap()
}

#[test]
fn a_hand_in_a_bay_of_pybullets_kiva_pod_is_free_and_on_a_shelf_is_not() {
    let Some(pb) = common::pybullet_data() else {
        return;
    };
    let pod = pb.join("kiva_shelf/meshes/pod_lowres.stl");
    let dir = postgrasp::bench::TempDir::new("mesh-verdict").unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = format!(
        "[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.4] }}, {{ xyz = [0.4, 0.0, 0.41] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n\n[[obstacles]]\nname = \"pod\"\nmesh = {{ file = \"{}\", scale = 0.5, max_pieces = 8, pose = {{ xyz = [0.8, 0.0, 0.0], rpy = [1.5707963267948966, 0.0, 0.0] }} }}\n",
        root.join("assets/robots/panda/panda.urdf").display(),
        pod.display(),
    );
    let path = dir.path().join("pod.toml");
    std::fs::write(&path, text).unwrap();
    let scene = Scene::load(&path).expect("scene");
    let in_a_piece = hand_in_a_piece(&scene);
    let mesh = pod_triangles(&pod, 0.5, Vector3::new(0.8, 0.0, 0.0));
    // a grid over the pod's box (0.44 x 0.44 x 1.18 m about x = 0.8)
    let (free_in_piece, on_a_shelf, asked) = grid_against_parry(
        &scene,
        &mesh,
        [0.6, -0.2, 0.0],
        [0.05, 0.05, 0.06],
        [9, 9, 20],
    );
    assert!(asked > 100, "{asked} poses inside the pod's pieces");
    let free = free_in_piece.expect("a pose in a bay, inside a piece, 5 mm clear of the pod");
    assert_eq!(link_touches(&scene, "panda_hand", &free).unwrap(), None);
    assert!(
        in_a_piece(&free),
        "the pieces alone would call it a collision"
    );
    assert!(
        on_a_shelf.is_some(),
        "a pose through the pod's walls or shelves"
    );
}

#[test]
fn a_mesh_obstacle_of_kilometres_gets_a_unit_hint() {
    let dir = postgrasp::bench::TempDir::new("mesh-verdict").unwrap();
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let text = |scale: f64| {
        format!(
            "[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.4] }}, {{ xyz = [0.4, 0.0, 0.41] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n\n[[obstacles]]\nname = \"shelf\"\nmesh = {{ file = \"{}\", scale = {scale}, pose = {{ xyz = [0.75, 0.0, 0.0] }} }}\n",
            root.join("assets/robots/panda/panda.urdf").display(),
            root.join("assets/scenes/env/shelf.obj").display(),
        )
    };
    let path = dir.path().join("shelf.toml");
    let hints = |scale: f64| {
        std::fs::write(&path, text(scale)).unwrap();
        Scene::load(&path)
            .unwrap()
            .warnings
            .into_iter()
            .filter(|w| w.contains("mesh obstacle 'shelf'"))
            .collect::<Vec<_>>()
    };
    let w = hints(100.0);
    assert!(
        w.len() == 1 && w[0].contains("m across: is it in millimetres? (scale = 0.001)"),
        "{w:?}"
    );
    assert_eq!(hints(1.0), Vec::<String>::new());
}

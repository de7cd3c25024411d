//! Point-cloud obstacles decided on their points: each point a ball of half the voxel.
//! A link inside a cloud's box but clear of every ball is no collision; a link within
//! a ball's radius of a point is. Checked against a brute-force search over every point
//! with parry3d's own point query on the link's hulls, on the example table scan and on
//! pybullet's Kiva pod sampled as a cloud.

use std::path::Path;

mod common;

use nalgebra::Point3;
use postgrasp::geometry::{ObstacleShape, hull_intersects};
use postgrasp::robot::Pose;
use postgrasp::scene::spec::{
    CloudPointsSpec, GraspSpec, ObstacleSpec, RobotSpec, SceneSpec, TrajectorySpec,
};
use postgrasp::scene::{Scene, spec::PoseSpec};
use postgrasp::verdict::{ObstaclesAt, link_touches};

/// The shipped Panda, a cloud of `points` (world frame) at `voxel`.
fn cloud_scene(points: Vec<[f64; 3]>, voxel: f64) -> Scene {
    let root = common::root();
    let urdf = root.join("assets/robots/panda/panda.urdf");
    let robot = RobotSpec::new(urdf.display().to_string(), "panda_link0", "panda_hand_tcp");
    let poses = vec![
        PoseSpec::xyz_rpy([0.4, 0.0, 0.4], [0.0; 3]),
        PoseSpec::xyz_rpy([0.4, 0.0, 0.41], [0.0; 3]),
    ];
    let mut spec = SceneSpec::new(robot, TrajectorySpec::waypoints(poses, 2));
    spec.grasps.push(GraspSpec {
        name: None,
        pose: PoseSpec::default(),
    });
    spec.obstacles.push(ObstacleSpec {
        name: "scan".into(),
        cloud_points: Some(CloudPointsSpec {
            points,
            voxel,
            pose: None,
        }),
        ..Default::default()
    });
    Scene::build(&spec, &root.join("cloud.toml")).expect("scene")
}

/// The least distance (m) from the hand's hulls at `pose` to any of `points`, by
/// parry3d alone over every point.
fn brute_distance(scene: &Scene, pose: &Pose, points: &[[f64; 3]]) -> f64 {
    use parry3d_f64::query::PointQuery;
    let l = &scene.chain.links[scene.chain.link_index("panda_hand").unwrap()];
    l.hulls
        .iter()
        .map(|h| {
            let pts: Vec<parry3d_f64::math::Vector> = h
                .hull
                .vertices
                .iter()
                .map(|v| {
                    let w = pose * Point3::from(*v);
                    parry3d_f64::math::Vector::new(w.x, w.y, w.z)
                })
                .collect();
            let poly = parry3d_f64::shape::ConvexPolyhedron::from_convex_hull(&pts).unwrap();
            points
                .iter()
                .map(|p| {
                    poly.distance_to_point(
                        &parry3d_f64::math::Pose::IDENTITY,
                        parry3d_f64::math::Vector::new(p[0], p[1], p[2]),
                        true,
                    )
                })
                .fold(f64::INFINITY, f64::min)
        })
        .fold(f64::INFINITY, f64::min)
}

/// Over a grid of hand poses, those inside one of the cloud's boxes: the verdict
/// asserted to agree with the brute-force distance against the ball radius. The first
/// pose 5 mm clear of every ball, the first touching one, and how many were asked.
fn grid_against_brute_force(
    scene: &Scene,
    points: &[[f64; 3]],
    origin: [f64; 3],
    step: f64,
    counts: [usize; 3],
) -> (Option<Pose>, Option<Pose>, usize) {
    let radius = scene.exact_clouds[0].balls.radius();
    let centre = scene.world_from_base.translation.vector;
    let shapes: Vec<ObstacleShape> = scene
        .obstacles
        .iter()
        .map(|o| ObstacleShape::from_planes(&o.planes, centre, 3.0).unwrap())
        .collect();
    let hand = &scene.chain.links[scene.chain.link_index("panda_hand").unwrap()];
    let in_a_box = |p: &Pose| {
        shapes
            .iter()
            .any(|s| hand.hulls.iter().any(|h| hull_intersects(&h.hull, p, s)))
    };
    let probe = ObstaclesAt::of_scene(scene).unwrap();
    let (mut free, mut touching, mut asked) = (None, None, 0);
    for p in common::grid_poses(origin, [step; 3], counts) {
        if !in_a_box(&p) {
            continue;
        }
        asked += 1;
        let d = brute_distance(scene, &p, points) - radius;
        // a hair either side of the radius is left to rounding
        if d.abs() < 1e-9 {
            continue;
        }
        let touches = probe.touches("panda_hand", &p).unwrap();
        assert_eq!(
            touches.is_some(),
            d < 0.0,
            "at {:?}: {d} m beyond the balls, {touches:?}",
            p.translation
        );
        if d > 0.005 && free.is_none() {
            free = Some(p);
        }
        if touches.is_some() && touching.is_none() {
            touching = Some(p);
        }
    }
    (free, touching, asked)
}

#[test]
fn a_hand_in_a_cloud_box_clear_of_its_points_is_free_and_on_them_is_not() {
    let scan =
        postgrasp::geometry::read_cloud(&common::root().join("assets/scenes/env/table_scan.ply"))
            .unwrap();
    // the scan as the example scene places it
    let points: Vec<[f64; 3]> = scan
        .iter()
        .map(|p| [p[0] + 0.45, p[1], p[2] - 0.12])
        .collect();
    let scene = cloud_scene(points.clone(), 0.02);
    assert_eq!(scene.exact_clouds.len(), 1);
    assert_eq!(scene.exact_clouds[0].pieces.len(), scene.obstacles.len());
    assert_eq!(scene.exact_clouds[0].balls.len(), 4200);
    assert!((scene.exact_clouds[0].balls.radius() - 0.01).abs() < 1e-12);
    // every point's ball lies in a box: the boxes stay a broad phase that misses none
    for p in &points {
        let held = scene.obstacles.iter().any(|o| {
            o.planes
                .iter()
                .all(|h| h[0] * p[0] + h[1] * p[1] + h[2] * p[2] + 0.01 <= h[3] + 1e-9)
        });
        assert!(held, "the ball of {p:?} in no box");
    }
    let (free, touching, asked) =
        grid_against_brute_force(&scene, &points, [0.1, -0.45, 0.2], 0.045, [16, 21, 7]);
    assert!(asked > 100, "{asked} poses in the boxes");
    let free = free.expect("a pose inside a box, 5 mm clear of every ball");
    assert_eq!(link_touches(&scene, "panda_hand", &free).unwrap(), None);
    let touching = touching.expect("a pose on the scan");
    assert_eq!(
        link_touches(&scene, "panda_hand", &touching)
            .unwrap()
            .map(|n| n.starts_with("scan")),
        Some(true)
    );
}

/// pybullet's Kiva pod (a binary STL, Y up) sampled as a cloud: its vertices and the
/// centres of its triangles, stood up and scaled by a half, 0.8 m in front.
fn pod_cloud(file: &Path) -> Vec<[f64; 3]> {
    let d = std::fs::read(file).unwrap();
    let n = u32::from_le_bytes(d[80..84].try_into().unwrap()) as usize;
    let mut out = Vec::new();
    for t in 0..n {
        let rec = &d[84 + 50 * t..84 + 50 * (t + 1)];
        let v: Vec<[f64; 3]> = (0..3)
            .map(|c| {
                let f = |k: usize| {
                    f32::from_le_bytes(
                        rec[12 + 12 * c + 4 * k..16 + 12 * c + 4 * k]
                            .try_into()
                            .unwrap(),
                    ) as f64
                };
                [0.5 * f(0) + 0.8, -0.5 * f(2), 0.5 * f(1)]
            })
            .collect();
        let centre = [0, 1, 2].map(|a| (v[0][a] + v[1][a] + v[2][a]) / 3.0);
        out.extend(v);
        out.push(centre);
    }
    out.sort_by(|a, b| a.partial_cmp(b).unwrap());
    out.dedup();
    out
}

#[test]
fn a_hand_in_a_bay_of_pybullets_kiva_pod_as_a_cloud_is_free_and_on_a_shelf_is_not() {
    let Some(pb) = common::pybullet_data() else {
        return;
    };
    let points = pod_cloud(&pb.join("kiva_shelf/meshes/pod_lowres.stl"));
    assert!(points.len() > 100, "{} points", points.len());
    let scene = cloud_scene(points.clone(), 0.05);
    let (free, touching, asked) =
        grid_against_brute_force(&scene, &points, [0.55, -0.25, 0.0], 0.07, [8, 8, 17]);
    assert!(asked > 100, "{asked} poses in the pod's boxes");
    let free = free.expect("a pose in a box, 5 mm clear of every ball");
    assert_eq!(link_touches(&scene, "panda_hand", &free).unwrap(), None);
    assert!(touching.is_some(), "a pose on the pod's points");
}

/// A top grasp carried 0.2 m along y at 0.42 m over one point at height `z` (voxel
/// 0.3 m: a ball of 0.15 m, in a box up to 0.45 m high); its verdict on the CPU
/// backend, and with the cloud decided on its box alone.
fn over_a_point(z: f64) -> (Option<bool>, Option<bool>) {
    let root = common::root();
    let urdf = root.join("assets/robots/panda/panda.urdf");
    let robot = RobotSpec::new(urdf.display().to_string(), "panda_link0", "panda_hand_tcp");
    let poses = vec![
        PoseSpec::xyz_rpy([0.45, -0.1, 0.42], [0.0; 3]),
        PoseSpec::xyz_rpy([0.45, 0.1, 0.42], [0.0; 3]),
    ];
    let mut spec = SceneSpec::new(robot, TrajectorySpec::waypoints(poses, 40));
    spec.grasps.push(GraspSpec {
        name: Some("top".into()),
        pose: PoseSpec::xyz_rpy([0.0; 3], [std::f64::consts::PI, 0.0, 0.0]),
    });
    spec.obstacles.push(ObstacleSpec {
        name: "scan".into(),
        cloud_points: Some(CloudPointsSpec {
            points: vec![[0.45, 0.0, z]],
            voxel: 0.3,
            pose: None,
        }),
        ..Default::default()
    });
    let mut scene = Scene::build(&spec, &root.join("cloud.toml")).expect("scene");
    let run = |scene: &Scene| {
        let r = postgrasp::sweep::run(
            scene,
            &mut postgrasp::cost::cpu::CpuBackend::new(),
            &Default::default(),
        )
        .unwrap();
        r.grasps[0].collision_free
    };
    let on_points = run(&scene);
    scene.exact_clouds.clear();
    (on_points, run(&scene))
}

#[test]
fn a_sweep_through_a_cloud_box_is_decided_on_the_points() {
    // the ball's top 7 cm below the fingertips: free, though the hand is in the box
    let (exact, boxed) = over_a_point(0.2);
    assert_eq!(exact, Some(true));
    // a wrong verdict is told apart: the box alone calls it a collision
    assert_eq!(boxed, Some(false));
    // the ball's top 3 cm above the fingertips: a collision either way
    assert_eq!(over_a_point(0.3), (Some(false), Some(false)));
}

//! The narrow phase's contact witnesses: a colliding row's later steps are decided by
//! the point that proved the step before (a sphere centre in the obstacle, or a point
//! of a link hull in it) before any scan. What that must not change: a row's colliding
//! samples and first collision are the samples at which some link hull touches some
//! obstacle, checked here against a brute-force scan of every link hull against every
//! obstacle at every sample.

mod common;

use common::panda;
use nalgebra::{Rotation3, Translation3, Vector3};
use postgrasp::geometry::{ObstacleShape, contact_witness, hull_intersects};
use postgrasp::scene::{Scene, box_planes};
use postgrasp::sweep::{SweepOptions, SweepReport};

/// The bench's synthetic scene, small: 40 grasps carried past 3 of its boxes, and a 4 mm plate the hand passes through mid-motion (hull contacts that no
/// sphere centre proves).
fn scene() -> Scene {
    let dir = std::env::temp_dir().join(format!("postgrasp-witness-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let o = postgrasp::bench::PipelineOptions {
        grasps: 40,
        samples: 30,
        boxes: 4,
        ..Default::default()
    };
    let path = postgrasp::bench::write_synthetic_scene(&dir, &o).unwrap();
    let text = std::fs::read_to_string(&path).unwrap();
    // without box2, which stands beside the base and touches link 1 at every sample
    let mut text: String = text
        .split("\n[[obstacles]]\n")
        .filter(|part| !part.starts_with("name = \"box2\""))
        .collect::<Vec<_>>()
        .join("\n[[obstacles]]\n");
    text.push_str(
        "\n[[obstacles]]\nname = \"plate\"\nbox = { centre = [0.475, 0.0, 0.36], size = [0.1, 0.004, 0.06] }\n",
    );
    std::fs::write(&path, text).unwrap();
    Scene::load(&path).unwrap()
}

/// Per grasp (`None` when infeasible): the samples at which some link hull touches some
/// obstacle, and the first of them, by testing every hull against every obstacle.
fn brute_force(scene: &Scene, report: &SweepReport) -> Vec<Option<(u64, Option<usize>)>> {
    let planes: Vec<Vec<[f64; 4]>> = scene.obstacles.iter().map(|o| o.planes.clone()).collect();
    let shapes = postgrasp::verdict::obstacle_shapes(scene, &planes).unwrap();
    let mut data = scene.chain.data();
    report
        .grasps
        .iter()
        .map(|g| {
            let joints = g.joints.as_ref()?;
            let mut count = 0;
            let mut first = None;
            for (k, q) in joints.iter().enumerate() {
                scene.chain.forward(q, &mut data);
                let touch = scene.chain.links.iter().enumerate().any(|(li, l)| {
                    let world_from_link = scene.world_from_base * data.links[li];
                    l.hulls.iter().any(|h| {
                        shapes
                            .iter()
                            .any(|s| hull_intersects(&h.hull, &world_from_link, s))
                    })
                });
                if touch {
                    count += 1;
                    first.get_or_insert(k);
                }
            }
            Some((count, first))
        })
        .collect()
}

/// The report's colliding samples and first collision steps against `expected`.
fn compare(report: &SweepReport, expected: &[Option<(u64, Option<usize>)>]) -> Result<(), String> {
    for (g, e) in report.grasps.iter().zip(expected) {
        let Some((count, first)) = *e else { continue };
        let got = (
            g.colliding_samples.unwrap_or(0),
            g.first_collision.as_ref().map(|f| f.step),
        );
        if got != (count, first) {
            return Err(format!(
                "grasp {} '{}': colliding samples, first step {got:?}; the hulls say {:?}",
                g.index,
                g.name,
                (count, first)
            ));
        }
    }
    Ok(())
}

#[test]
fn colliding_samples_are_the_samples_where_some_hull_touches_some_obstacle() {
    let scene = scene();
    let opts = SweepOptions {
        emit_joints: true,
        ..Default::default()
    };
    let mut cpu = postgrasp::cost::cpu::CpuBackend::new();
    let report = postgrasp::sweep::run(&scene, &mut cpu, &opts).unwrap();
    let expected = brute_force(&scene, &report);
    compare(&report, &expected).unwrap();
    // the case is not empty: rows in contact at most samples and at few, contacts that
    // begin after the first sample and end before the last, and the plate touched
    let colliding: Vec<u64> = expected.iter().flatten().map(|e| e.0).collect();
    let steps = report.grasps[0].joints.as_ref().unwrap().len() as u64;
    assert!(colliding.len() >= 30, "{} feasible", colliding.len());
    assert!(colliding.iter().any(|&c| c > steps / 2), "{colliding:?}");
    assert!(colliding.iter().any(|&c| c < steps / 4), "{colliding:?}");
    assert!(
        expected
            .iter()
            .flatten()
            .any(|e| e.1.is_some_and(|k| k > 0)),
        "{expected:?}"
    );
    assert!(
        report.grasps.iter().any(|g| g
            .first_collision
            .as_ref()
            .is_some_and(|f| f.obstacle == "plate")),
        "no first collision on the plate"
    );
    // the comparison rejects one sample miscounted and a first collision moved
    let mut wrong = expected.clone();
    let r = wrong
        .iter()
        .position(|e| e.is_some_and(|e| e.0 > 1))
        .unwrap();
    let (c, f) = wrong[r].unwrap();
    wrong[r] = Some((c - 1, f));
    assert!(compare(&report, &wrong).is_err());
    wrong[r] = Some((c, f.map(|k| k + 1)));
    assert!(compare(&report, &wrong).is_err());
}

#[test]
fn a_contact_witness_lies_in_both_and_stops_holding_once_apart() {
    let chain = panda();
    let l = chain
        .links
        .iter()
        .find(|l| l.name == "panda_link4")
        .unwrap();
    let hull = &l.hulls[0].hull;
    // a box around one hull vertex (a hull vertex lies in it), and a 1 cm box inside
    // the hull (only the box's vertices lie in the other)
    let cases = [
        (hull.vertices[0], Vector3::new(0.02, 0.02, 0.02)),
        (hull.centroid(), Vector3::new(0.01, 0.01, 0.01)),
    ];
    for (c, size) in cases {
        let planes = box_planes(
            [c.x, c.y, c.z],
            [size.x, size.y, size.z],
            &Rotation3::identity(),
        );
        let shape = ObstacleShape::from_planes(&planes, Vector3::zeros(), 3.0).unwrap();
        let at = postgrasp::robot::Pose::identity();
        assert!(hull_intersects(hull, &at, &shape));
        let w = contact_witness(hull, &at, &shape).expect("a witness");
        assert!(hull.depth(&w.link_point) >= -1e-12, "{w:?} not in the hull");
        assert!(w.holds(&at, &shape));
        // moved 1 m away: apart, and the witness says so
        let away = postgrasp::robot::Pose::from_parts(
            Translation3::new(1.0, 0.0, 0.0),
            Rotation3::identity(),
        );
        assert!(!hull_intersects(hull, &away, &shape));
        assert!(!w.holds(&away, &shape));
        assert!(contact_witness(hull, &away, &shape).is_none());
    }
}

//! Body points: the rules, and the derived spheres against the collision truth.

mod common;

use common::{f64s, panda, planar3, reference};
use nalgebra::Vector3;
use postgrasp::robot::{BodyPointParams, BodyPointSet, ExplicitPoint, PointRule, RadiusRule};

/// (truly colliding and flagged, truly colliding and missed, free and flagged, free)
fn box_counts(set: &BodyPointSet) -> (usize, usize, usize, usize) {
    let chain = panda();
    let r = reference("panda_box_collision_reference.json");
    let c = Vector3::from_vec(f64s(&r["box"]["center"]));
    let h = Vector3::from_vec(f64s(&r["box"]["half_extents"]));
    let mut data = chain.data();
    let mut pos = vec![Vector3::zeros(); set.len()];
    let (mut hit, mut missed, mut false_alarm, mut free) = (0, 0, 0, 0);
    for s in r["samples"].as_array().unwrap() {
        let q = f64s(&s["q"]);
        chain.forward_moving(&q, &mut data);
        set.positions(&data, &mut pos);
        // the sphere's centre inside the box grown by its radius (the cost's test, eq. 11-13)
        let flagged = pos
            .iter()
            .zip(&set.points)
            .any(|(p, bp)| (0..3).all(|i| (p[i] - c[i]).abs() <= h[i] + bp.radius));
        let truth = s["pb_min_dist"].as_f64().unwrap() < 0.0;
        match (truth, flagged) {
            (true, true) => hit += 1,
            (true, false) => missed += 1,
            (false, true) => {
                false_alarm += 1;
                free += 1
            }
            (false, false) => free += 1,
        }
    }
    (hit, missed, false_alarm, free)
}

#[test]
fn derived_spheres_miss_no_true_collision_on_the_panda() {
    let chain = panda();
    for rule in [
        PointRule::Collision,
        PointRule::Paper,
        PointRule::PerSegment(4),
    ] {
        let set = BodyPointSet::new(
            &chain,
            &BodyPointParams {
                rule: rule.clone(),
                radius: RadiusRule::FromCollision,
                ..Default::default()
            },
        )
        .unwrap();
        assert!(set.uncovered_links.is_empty(), "{:?}", set.uncovered_links);
        let (hit, missed, fa, free) = box_counts(&set);
        eprintln!(
            "{rule:?}: {} points, colliding {hit}/{} flagged, free flagged {fa}/{free}",
            set.len(),
            hit + missed
        );
        assert!(hit > 0);
        assert_eq!(missed, 0, "{rule:?} missed a true collision");
        if rule == PointRule::Collision {
            assert!(
                fa * 5 <= free,
                "collision rule flags too many free configurations: {fa}/{free}"
            );
        }
    }
}

#[test]
fn zero_radius_paper_points_do_miss_collisions() {
    // the check above can fail: points without radius miss link surfaces
    let paper = BodyPointParams {
        rule: PointRule::Paper,
        ..Default::default()
    };
    let set = BodyPointSet::new(&panda(), &paper).unwrap();
    let (_, missed, _, _) = box_counts(&set);
    assert!(missed > 0);
}

#[test]
fn panda_urdf_hulls_are_the_makers_hulls() {
    // every maker vertex lies on or inside its link's hull, and every hull vertex is a
    // maker vertex: the shipped geometry is the maker's, neither grown nor shrunk
    let chain = panda();
    let r = reference("panda_link_surface_points.json");
    let mut n = 0;
    for (link, v) in r["links"].as_object().unwrap() {
        let li = chain.link_index(link).unwrap_or_else(|| panic!("{link}"));
        let hulls = &chain.links[li].hulls;
        assert!(!hulls.is_empty(), "{link} has collision geometry");
        let pts: Vec<Vector3<f64>> = v["points"]
            .as_array()
            .unwrap()
            .iter()
            .map(|p| Vector3::from_vec(f64s(p)))
            .collect();
        for p in &pts {
            let ok = hulls.iter().any(|h| h.hull.depth(p) >= -2e-5);
            assert!(ok, "{link}: vertex {p:?} outside every hull");
            n += 1;
        }
        for h in hulls {
            for hv in &h.hull.vertices {
                let near = pts
                    .iter()
                    .map(|p| (p - hv).norm())
                    .fold(f64::INFINITY, f64::min);
                assert!(near < 2e-5, "{link}: hull vertex {hv:?} is no maker vertex");
            }
        }
    }
    assert!(n > 1000);
}

#[test]
fn paper_rule_places_joint_origins_and_midpoints() {
    let chain = planar3();
    let paper = BodyPointParams {
        rule: PointRule::Paper,
        ..Default::default()
    };
    let set = BodyPointSet::new(&chain, &paper).unwrap();
    // base and link1 origins coincide (no midpoint between them; both kept, they move
    // differently), then link1, mid, link2, mid, link3, mid, tool
    assert_eq!(set.len(), 8);
    let mut data = chain.data();
    chain.forward_moving(&[0.0, 0.0, 0.0], &mut data);
    let mut pos = vec![Vector3::zeros(); set.len()];
    set.positions(&data, &mut pos);
    let xs: Vec<f64> = pos.iter().map(|p| p.x).collect();
    let want = [0.0, 0.25, 0.5, 0.7, 0.9, 1.0, 1.1];
    for w in want {
        assert!(xs.iter().any(|x| (x - w).abs() < 1e-12), "{w} in {xs:?}");
    }
    assert!(set.points.iter().all(|p| p.radius == 0.0));
}

#[test]
fn per_segment_and_explicit_and_fixed_radius() {
    let chain = planar3();
    let set = BodyPointSet::new(
        &chain,
        &BodyPointParams {
            rule: PointRule::PerSegment(5),
            radius: RadiusRule::Fixed(0.02),
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(set.len(), 1 + 5 * 3 + 1); // base origin, 3 segments, tool
    assert!(set.points.iter().all(|p| p.radius == 0.02));

    let list = vec![
        ExplicitPoint {
            link: "link2".into(),
            offset: [0.1, 0.0, 0.0],
            radius: Some(0.05),
        },
        ExplicitPoint {
            link: "link3".into(),
            offset: [0.1, 0.0, 0.0],
            radius: None,
        },
    ];
    let set = BodyPointSet::new(
        &chain,
        &BodyPointParams {
            rule: PointRule::Explicit(list),
            radius: RadiusRule::FromCollision,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(set.points[0].radius, 0.05, "an explicit radius is kept");
    // link3 is a 0.2 m cylinder of radius 0.03 centred at the point: sqrt(0.1^2 + 0.03^2) + spacing
    let want = (0.1f64.powi(2) + 0.03f64.powi(2)).sqrt();
    assert!(
        (set.points[1].radius - want).abs() < 0.006,
        "{}",
        set.points[1].radius
    );
    assert_eq!(set.uncovered_links, vec!["link1".to_string()]);

    let bad = vec![ExplicitPoint {
        link: "nope".into(),
        offset: [0.0; 3],
        radius: None,
    }];
    let e = BodyPointSet::new(
        &chain,
        &BodyPointParams {
            rule: PointRule::Explicit(bad),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("'nope'"), "{e}");
    let e = BodyPointSet::new(
        &chain,
        &BodyPointParams {
            radius: RadiusRule::Fixed(f64::NAN),
            ..Default::default()
        },
    )
    .unwrap_err();
    assert!(e.to_string().contains("radius"));
}

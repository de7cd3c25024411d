//! The collision verdict against the maker's meshes: fitted spheres enclose the hulls,
//! the narrow phase agrees with pybullet / coal on 200 configurations, a 3 mm brush is
//! caught and a 3 mm clearance is not, allowed contacts, package paths.

mod common;

use common::{f64s, panda, reference, root};
use nalgebra::{Point3, Rotation3, Vector3};
use postgrasp::geometry::{ObstacleShape, hull_distance, hull_intersects};
use postgrasp::robot::{BodyPointParams, BodyPointSet, Chain, Pose};
use postgrasp::scene::box_planes;

/// The usual ready pose (0, -pi/4, 0, -3pi/4, 0, pi/2, pi/4).
const READY: [f64; 7] = [
    0.0,
    -std::f64::consts::FRAC_PI_4,
    0.0,
    -3.0 * std::f64::consts::FRAC_PI_4,
    0.0,
    std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_4,
];

/// The box collision reference, its box's planes and its polytope for GJK.
fn reference_box() -> (serde_json::Value, Vec<[f64; 4]>, ObstacleShape) {
    let r = reference("panda_box_collision_reference.json");
    let c = f64s(&r["box"]["center"]);
    let h = f64s(&r["box"]["half_extents"]);
    let planes = box_planes(
        [c[0], c[1], c[2]],
        [2.0 * h[0], 2.0 * h[1], 2.0 * h[2]],
        &Rotation3::identity(),
    );
    let shape = ObstacleShape::from_planes(&planes, Vector3::zeros(), 3.0).unwrap();
    (r, planes, shape)
}

/// `base_from_link` of every link of `chain` at `q`.
fn link_poses(chain: &Chain, q: &[f64]) -> Vec<Pose> {
    let mut data = chain.data();
    chain.forward(q, &mut data);
    data.links.clone()
}

#[test]
fn fitted_spheres_enclose_every_maker_vertex_and_stick_out_at_most_10_mm() {
    let chain = panda();
    let set = BodyPointSet::new(&chain, &BodyPointParams::default()).unwrap();
    let r = reference("panda_link_surface_points.json");
    let mut n = 0;
    for (link, v) in r["links"].as_object().unwrap() {
        let spheres: Vec<_> = set.points.iter().filter(|p| &p.link == link).collect();
        assert!(!spheres.is_empty(), "{link} has spheres");
        for p in v["points"].as_array().unwrap() {
            let p = Vector3::from_vec(f64s(p));
            let inside = spheres
                .iter()
                .any(|s| (Vector3::from(s.offset) - p).norm() <= s.radius);
            assert!(inside, "{link}: maker vertex {p:?} outside every sphere");
            n += 1;
        }
    }
    assert!(n >= 1200, "{n} vertices checked");
    for f in &set.fits {
        assert!(
            f.overshoot <= 0.010 + 1e-12,
            "{}: overshoot {}",
            f.link,
            f.overshoot
        );
    }
    assert_eq!(set.fits.len(), 11, "every link with geometry is fitted");
}

#[test]
fn fitted_overshoot_is_measured_not_assumed() {
    // the reported overshoot is the exact r - depth(c): check it against dense samples
    // of each sphere's surface, measured from the hull's planes
    let chain = panda();
    let set = BodyPointSet::new(&chain, &BodyPointParams::default()).unwrap();
    let li = chain.link_index("panda_link3").unwrap();
    let hull = &chain.links[li].hulls[0].hull;
    let mut worst: f64 = 0.0;
    for s in set.points.iter().filter(|p| p.link == "panda_link3") {
        let c = Vector3::from(s.offset);
        for k in 0..400 {
            // Fibonacci directions
            let z = 1.0 - 2.0 * (k as f64 + 0.5) / 400.0;
            let a = k as f64 * 2.399963229728653;
            let d = Vector3::new(
                (1.0 - z * z).sqrt() * a.cos(),
                (1.0 - z * z).sqrt() * a.sin(),
                z,
            );
            // distance outside the hull is at least the largest plane excess
            worst = worst.max(-hull.depth(&(c + d * s.radius)));
        }
    }
    let reported = set
        .fits
        .iter()
        .find(|f| f.link == "panda_link3")
        .unwrap()
        .overshoot;
    assert!(
        worst <= reported + 1e-9,
        "sampled {worst} > reported {reported}"
    );
    assert!(
        worst > 0.5 * reported,
        "the spheres do reach their tolerance ({worst})"
    );
}

#[test]
fn narrow_phase_matches_the_reference_distances_on_200_configurations() {
    let chain = panda();
    let (r, planes, shape) = reference_box();
    let set = BodyPointSet::new(&chain, &BodyPointParams::default()).unwrap();
    let (mut worst, mut checked, mut colliding) = (0.0f64, 0, 0);
    let mut missed = 0;
    for s in r["samples"].as_array().unwrap() {
        let q = f64s(&s["q"]);
        let truth = s["coal_hull_min_dist"].as_f64().unwrap();
        let poses = link_poses(&chain, &q);
        let mut ours = f64::INFINITY;
        let mut hit = false;
        // broad phase: which links have a sphere touching the box
        let mut flagged = std::collections::HashSet::new();
        for p in &set.points {
            let li = chain.link_index(&p.link).unwrap();
            let w = poses[li] * Point3::from(p.offset);
            let d: f64 = planes
                .iter()
                .map(|pl| (pl[0] * w.x + pl[1] * w.y + pl[2] * w.z - pl[3] - p.radius).max(0.0))
                .sum();
            if d <= 0.0 {
                flagged.insert(li);
            }
        }
        for (li, l) in chain.links.iter().enumerate() {
            for hl in &l.hulls {
                ours = ours.min(hull_distance(&hl.hull, &poses[li], &shape));
                if hull_intersects(&hl.hull, &poses[li], &shape) {
                    hit = true;
                    // a link whose hull touches must be flagged by its spheres
                    if !flagged.contains(&li) {
                        missed += 1;
                    }
                }
            }
        }
        let verdict = flagged.iter().any(|&li| {
            chain.links[li]
                .hulls
                .iter()
                .any(|hl| hull_intersects(&hl.hull, &poses[li], &shape))
        });
        assert_eq!(
            verdict, hit,
            "the narrow phase decides exactly the flagged links"
        );
        if truth > 1e-3 {
            assert!(
                !hit,
                "q {q:?}: reference clear by {truth}, we collide (a false alarm)"
            );
            worst = worst.max((ours - truth).abs());
            checked += 1;
        } else if truth < -1e-3 || s["pb_min_dist"].as_f64().unwrap() < -1e-3 {
            if !hit {
                missed += 1;
            }
            colliding += 1;
        }
    }
    assert_eq!(missed, 0, "missed collisions");
    assert!(
        colliding >= 60,
        "{colliding} colliding configurations checked"
    );
    assert!(checked >= 120, "{checked} free configurations checked");
    eprintln!(
        "hull distance vs coal: worst {worst:.2e} m over {checked} free configurations; {colliding} colliding"
    );
    assert!(worst < 2e-4, "hull distance differs from coal by {worst} m");
}

#[test]
fn narrow_phase_rejects_a_wrong_link_frame() {
    // the comparison above can fail: move one link's hull by 5 cm and distances disagree
    let chain = panda();
    let (r, _, shape) = reference_box();
    let mut worst: f64 = 0.0;
    for s in r["samples"].as_array().unwrap() {
        let q = f64s(&s["q"]);
        let truth = s["coal_hull_min_dist"].as_f64().unwrap();
        if truth <= 1e-3 {
            continue;
        }
        let mut poses = link_poses(&chain, &q);
        let li = chain.link_index("panda_hand").unwrap();
        poses[li] *= Pose::translation(0.0, 0.0, 0.05);
        let ours = chain
            .links
            .iter()
            .enumerate()
            .flat_map(|(i, l)| l.hulls.iter().map(move |hl| (i, hl)))
            .map(|(i, hl)| hull_distance(&hl.hull, &poses[i], &shape))
            .fold(f64::INFINITY, f64::min);
        worst = worst.max((ours - truth).abs());
    }
    assert!(worst > 1e-2, "a 5 cm error in one link must show ({worst})");
}

/// A scene holding the Panda still at `q` (two identical samples, IK seeded at `q`),
/// with `extra` appended.
fn still_scene(q: &[f64], extra: &str) -> String {
    let chain = panda();
    let tcp = chain.tip_pose(q);
    let t = tcp.translation.vector;
    let quat = nalgebra::UnitQuaternion::from_rotation_matrix(&tcp.rotation);
    let urdf = root().join("assets/robots/panda/panda.urdf");
    let pose = format!(
        "{{ xyz = [{}, {}, {}], quat = [{}, {}, {}, {}] }}",
        t.x, t.y, t.z, quat.i, quat.j, quat.k, quat.w
    );
    format!(
        r#"
[robot]
urdf = "{}"
base = "panda_link0"
tip = "panda_hand_tcp"

[trajectory]
poses = [{pose}, {pose}]

[[grasps]]
name = "still"
pose = {{ xyz = [0, 0, 0] }}

[ik]
seed = [{}]

[sampling]
check = false
{extra}
"#,
        urdf.display(),
        q.iter()
            .map(|v| v.to_string())
            .collect::<Vec<_>>()
            .join(", ")
    )
}

fn sweep_text(text: &str) -> postgrasp::sweep::SweepReport {
    let dir = std::env::temp_dir().join(format!("postgrasp-verdict-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let file = dir.join(format!("s{}.toml", text.len()));
    std::fs::write(&file, text).unwrap();
    let scene = postgrasp::scene::Scene::load(&file).unwrap();
    let mut cpu = postgrasp::cost::reference::ReferenceBackend::new();
    postgrasp::sweep::run(&scene, &mut cpu, &Default::default()).unwrap()
}

#[test]
fn a_3_mm_brush_is_a_collision_and_a_3_mm_gap_is_not() {
    let q = READY;
    let chain = panda();
    let poses = link_poses(&chain, &q);
    // the robot's farthest hull point along +x, and its y/z there
    let mut far = (f64::NEG_INFINITY, Vector3::zeros());
    for (li, l) in chain.links.iter().enumerate() {
        for hl in &l.hulls {
            for v in &hl.hull.vertices {
                let w = poses[li] * Point3::from(*v);
                if w.x > far.0 {
                    far = (w.x, w.coords);
                }
            }
        }
    }
    let (x, p) = far;
    for (gap, expect_free) in [(0.003, true), (-0.003, false)] {
        let extra = format!(
            "[[obstacles]]\nname = \"wall\"\nbox = {{ centre = [{}, {}, {}], size = [0.1, 0.1, 0.1] }}\n",
            x + gap + 0.05,
            p.y,
            p.z
        );
        let rep = sweep_text(&still_scene(&q, &extra));
        let g = &rep.grasps[0];
        assert!(g.feasible, "{:?}", g.infeasible_reason);
        assert_eq!(g.collision_free, Some(expect_free), "gap {gap}: {g:?}");
        let c = g.min_clearance.unwrap();
        if expect_free {
            // conservative: never more than the true 3 mm
            assert!(c <= 0.003 + 1e-6 && c > 0.0, "clearance {c}");
        } else {
            assert_eq!(c, 0.0);
            assert_eq!(g.first_collision.as_ref().unwrap().obstacle, "wall");
        }
    }
}

#[test]
fn allowed_contacts_neither_collide_nor_cost() {
    let q = READY;
    // a table whose top is at the robot's mounting height: link0 sits on it
    let table = "[[obstacles]]\nname = \"table\"\nbox = { centre = [0.3, 0.0, -0.05], size = [1.6, 1.6, 0.1] }\n";
    let touching = sweep_text(&still_scene(&q, table));
    assert_eq!(touching.grasps[0].collision_free, Some(false));
    assert_eq!(
        touching.grasps[0].first_collision.as_ref().unwrap().link,
        "panda_link0"
    );
    let allowed =
        format!("{table}\n[[allowed_contacts]]\nlinks = [\"panda_link0\"]\nobstacle = \"table\"\n");
    let free = sweep_text(&still_scene(&q, &allowed));
    assert_eq!(free.grasps[0].collision_free, Some(true));
    assert!(free.grasps[0].cost.unwrap() < touching.grasps[0].cost.unwrap());
    // and with no table at all, the cost is what the other links add: the allowed
    // link adds nothing
    let none = sweep_text(&still_scene(&q, ""));
    assert_eq!(none.grasps[0].cost, Some(0.0));
}

#[test]
fn allowed_contacts_name_what_does_not_exist() {
    let q = READY;
    let table = "[[obstacles]]\nname = \"table\"\nbox = { centre = [0.3, 0.0, -0.05], size = [1.6, 1.6, 0.1] }\n";
    for (extra, want) in [
        (
            "[[allowed_contacts]]\nlinks = [\"panda_link0\"]\nobstacle = \"tabel\"\n",
            "no obstacle named 'tabel'",
        ),
        (
            "[[allowed_contacts]]\nlinks = [\"panda_link9\"]\nobstacle = \"table\"\n",
            "no link 'panda_link9'",
        ),
    ] {
        let dir = std::env::temp_dir().join(format!("postgrasp-ac-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let file = dir.join("s.toml");
        std::fs::write(&file, still_scene(&q, &format!("{table}{extra}"))).unwrap();
        let e = postgrasp::scene::Scene::load(&file)
            .unwrap_err()
            .to_string();
        assert!(e.contains(want) && e.contains("allowed_contacts[0]"), "{e}");
    }
}

/// The maker's layout: `DIR/pkg/robots/panda_description/{urdf,meshes}` with
/// `package://pkg/robots/panda_description/meshes/collision/X.stl` references.
fn makers_layout(dir: &std::path::Path) -> std::path::PathBuf {
    let desc = dir.join("pkg/robots/panda_description");
    std::fs::create_dir_all(desc.join("meshes/collision")).unwrap();
    std::fs::create_dir_all(desc.join("urdf")).unwrap();
    for e in std::fs::read_dir(root().join("assets/robots/panda/meshes/collision")).unwrap() {
        let e = e.unwrap();
        std::fs::copy(e.path(), desc.join("meshes/collision").join(e.file_name())).unwrap();
    }
    let text = std::fs::read_to_string(root().join("assets/robots/panda/panda.urdf"))
        .unwrap()
        .replace(
            "filename=\"meshes/collision/",
            "filename=\"package://pkg/robots/panda_description/meshes/collision/",
        );
    let urdf = desc.join("urdf/panda.urdf");
    std::fs::write(&urdf, text).unwrap();
    urdf
}

#[test]
fn package_meshes_resolve_through_package_paths_and_fail_clearly() {
    let dir = std::env::temp_dir().join(format!("postgrasp-pkg-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let urdf = makers_layout(&dir);
    let opts = postgrasp::robot::UrdfOptions {
        package_paths: vec![dir.clone()],
        ..Default::default()
    };
    let c = Chain::from_urdf_file_with(&urdf, "panda_link0", "panda_hand_tcp", &opts).unwrap();
    let shipped = panda();
    for (a, b) in c.links.iter().zip(&shipped.links) {
        assert_eq!(a.hulls.len(), b.hulls.len(), "{}", a.name);
        for (x, y) in a.hulls.iter().zip(&b.hulls) {
            assert_eq!(x.hull, y.hull, "{}: same hull from the package", a.name);
        }
    }
    // the URDF inside its package: found upward from its folder with no path given
    let upward = Chain::from_urdf_file(&urdf, "panda_link0", "panda_hand_tcp").unwrap();
    assert!(
        upward
            .mesh_files
            .iter()
            .all(|m| m.route == postgrasp::geometry::Route::Upward)
    );
    // a copy away from its package with a wrong path: the error names the link, the
    // file and every place it looked
    let away = std::env::temp_dir().join(format!("postgrasp-pkg-away-{}", std::process::id()));
    std::fs::create_dir_all(&away).unwrap();
    std::fs::copy(&urdf, away.join("panda.urdf")).unwrap();
    let urdf = away.join("panda.urdf");
    let e = Chain::from_urdf_file_with(
        &urdf,
        "panda_link0",
        "panda_hand_tcp",
        &postgrasp::robot::UrdfOptions {
            package_paths: vec![dir.join("elsewhere")],
            ..Default::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("link 'panda_link0'")
            && e.contains("package://pkg/robots/panda_description/meshes/collision/link0.stl")
            && e.contains("elsewhere")
            && e.contains("upward from the URDF"),
        "{e}"
    );
    // skipping is allowed when asked for
    let skipped = Chain::from_urdf_file_with(
        &urdf,
        "panda_link0",
        "panda_hand_tcp",
        &postgrasp::robot::UrdfOptions {
            package_paths: vec![],
            missing_meshes: postgrasp::robot::MissingMeshes::Skip,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(skipped.skipped_meshes.len(), 9);
    // a scene's package_paths are relative to the scene file
    let q = READY;
    let text = still_scene(&q, "").replace(
        &format!(
            "urdf = \"{}\"",
            root().join("assets/robots/panda/panda.urdf").display()
        ),
        &format!("urdf = \"{}\"\npackage_paths = [\".\"]", urdf.display()),
    );
    let file = dir.join("scene.toml");
    std::fs::write(&file, &text).unwrap();
    let s = postgrasp::scene::Scene::load(&file).unwrap();
    assert_eq!(
        s.body_points.len(),
        BodyPointSet::new(&shipped, &BodyPointParams::default())
            .unwrap()
            .len()
    );
    // a broken STL names the file
    std::fs::write(
        dir.join("pkg/robots/panda_description/meshes/collision/link3.stl"),
        b"solid x\nfacet normal 0 0 1\nouter loop\nvertex 0 0\n",
    )
    .unwrap();
    let e = Chain::from_urdf_file_with(&urdf, "panda_link0", "panda_hand_tcp", &opts)
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("link 'panda_link3'") && e.contains("link3.stl"),
        "{e}"
    );
}

fn postgrasp_with_env(args: &[&str], var: &str, value: Option<String>) -> (i32, String, String) {
    let mut cmd = std::process::Command::new(env!("CARGO_BIN_EXE_postgrasp"));
    cmd.args(args)
        .env_remove("ROS_PACKAGE_PATH")
        .env_remove("AMENT_PREFIX_PATH");
    if let Some(v) = value {
        cmd.env(var, v);
    }
    let out = cmd.output().unwrap();
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

#[test]
fn ros_package_path_and_ament_prefix_path_are_searched_too() {
    let dir = std::env::temp_dir().join(format!("postgrasp-ros-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    let urdf = makers_layout(&dir);
    // a copy away from its package: only the environment can find its meshes
    let away = std::env::temp_dir().join(format!("postgrasp-ros-away-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&away);
    std::fs::create_dir_all(&away).unwrap();
    std::fs::copy(&urdf, away.join("panda.urdf")).unwrap();
    let text = still_scene(&READY, "").replace(
        &format!(
            "urdf = \"{}\"",
            root().join("assets/robots/panda/panda.urdf").display()
        ),
        "urdf = \"panda.urdf\"",
    );
    std::fs::write(away.join("scene.toml"), text).unwrap();
    let scene = away.join("scene.toml");
    let check = ["check", scene.to_str().unwrap(), "--json"];
    let (code, out, err) = postgrasp_with_env(
        &check,
        "ROS_PACKAGE_PATH",
        Some(format!("/nonexistent:{}", dir.display())),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["robot"]["meshes"][0]["route"], "ros_package_path");
    // AMENT_PREFIX_PATH: package NAME is <prefix>/share/NAME
    let prefix = dir.join("install");
    std::fs::create_dir_all(prefix.join("share")).unwrap();
    std::os::unix::fs::symlink(dir.join("pkg"), prefix.join("share/pkg")).unwrap();
    let (code, out, err) = postgrasp_with_env(
        &check,
        "AMENT_PREFIX_PATH",
        Some(prefix.display().to_string()),
    );
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["robot"]["meshes"][0]["route"], "ament_prefix_path");
    // neither: a sweep's check needs the meshes and says where it looked
    let (code, _, err) = postgrasp_with_env(&check, "ROS_PACKAGE_PATH", None);
    assert_eq!(code, 2);
    assert!(
        err.contains("collision mesh") && err.contains("link0.stl") && err.contains("tried"),
        "{err}"
    );
    // FK reads no mesh: it runs with no path at all
    let (code, out, err) = postgrasp_with_env(
        &[
            "fk",
            "--urdf",
            away.join("panda.urdf").to_str().unwrap(),
            "--base",
            "panda_link0",
            "--tip",
            "panda_hand_tcp",
            "--q",
            "0,-0.78,0,-2.35,0,1.57,0.78",
            "--json",
        ],
        "ROS_PACKAGE_PATH",
        None,
    );
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("\"tip\""));
}

#[test]
fn check_lists_the_body_spheres_and_their_fit_and_draws_them() {
    let dir = std::env::temp_dir().join(format!("postgrasp-check-{}", std::process::id()));
    let (code, out, err) = common::run_cli(&[
        "check",
        "assets/scenes/pick_place.toml",
        "--json",
        "--plot",
        dir.to_str().unwrap(),
    ]);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let pts = v["body_points"].as_array().unwrap();
    assert_eq!(pts.len() as u64, v["body_point_count"].as_u64().unwrap());
    assert!(pts.len() > 100);
    for p in pts {
        assert!(p["link"].is_string() && p["offset"].as_array().unwrap().len() == 3);
        assert!(p["radius"].as_f64().unwrap() > 0.0);
    }
    let fit = v["sphere_fit"].as_array().unwrap();
    assert_eq!(fit.len(), 11);
    for f in fit {
        assert!(f["overshoot"].as_f64().unwrap() <= f["tolerance"].as_f64().unwrap() + 1e-12);
    }
    let png = std::fs::read(dir.join("body_spheres.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");
}

#[test]
fn broken_collada_and_flat_meshes_are_clear_errors_and_skip_is_a_warning() {
    let dir = std::env::temp_dir().join(format!("postgrasp-dae-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let urdf = |mesh: &str| {
        format!(
            r#"<robot name="r"><link name="a"/><link name="b"><collision><geometry><mesh filename="{mesh}"/></geometry></collision></link>
<joint name="j" type="revolute"><parent link="a"/><child link="b"/><axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/></joint></robot>"#
        )
    };
    std::fs::write(dir.join("m.dae"), "<COLLADA/>").unwrap();
    std::fs::write(dir.join("dae.urdf"), urdf("m.dae")).unwrap();
    let e = Chain::from_urdf_file(&dir.join("dae.urdf"), "a", "b")
        .unwrap_err()
        .to_string();
    assert!(e.contains("link 'b'") && e.contains("COLLADA"), "{e}");
    // a flat mesh (all vertices in a plane) has no hull: an error, not a silent pass
    std::fs::write(
        dir.join("flat.obj"),
        "v 0 0 0\nv 1 0 0\nv 0 1 0\nv 1 1 0\nf 1 2 3\nf 2 4 3\n",
    )
    .unwrap();
    std::fs::write(dir.join("flat.urdf"), urdf("flat.obj")).unwrap();
    let e = Chain::from_urdf_file(&dir.join("flat.urdf"), "a", "b")
        .unwrap_err()
        .to_string();
    assert!(e.contains("flat.obj") && e.contains("flat"), "{e}");
    // a scene may ask for missing meshes to be skipped: a warning names them
    std::fs::write(dir.join("missing.urdf"), urdf("nowhere/m.stl")).unwrap();
    let scene = "[robot]\nurdf = \"missing.urdf\"\nbase = \"a\"\ntip = \"b\"\nmissing_meshes = \"skip\"\n\n[body_points]\nrule = \"paper\"\n\n[trajectory]\nposes = [{ xyz = [0, 0, 0] }, { xyz = [0, 0, 0] }]\n\n[[grasps]]\npose = { xyz = [0, 0, 0] }\n";
    std::fs::write(dir.join("s.toml"), scene).unwrap();
    let s = postgrasp::scene::Scene::load(&dir.join("s.toml")).unwrap();
    assert!(
        s.warnings
            .iter()
            .any(|w| w.contains("nowhere/m.stl") && w.contains("'b'")),
        "{:?}",
        s.warnings
    );
}

#[test]
fn box_distance_is_exact_and_only_for_boxes() {
    let rot = Rotation3::from_euler_angles(0.3, -0.2, 0.9);
    let planes = box_planes([0.5, -0.1, 0.3], [0.2, 0.4, 0.1], &rot);
    let b = ObstacleShape::from_planes(&planes, Vector3::zeros(), 3.0).unwrap();
    // a point off a corner by (0.03, 0.04, 0) in the box frame: 0.05 m away
    let local = Vector3::new(0.1 + 0.03, 0.2 + 0.04, 0.0);
    let p = Vector3::new(0.5, -0.1, 0.3) + rot * local;
    let d = b.box_distance([p.x, p.y, p.z]).unwrap();
    assert!((d - 0.05).abs() < 1e-12, "{d}");
    // inside: 0
    assert_eq!(b.box_distance([0.5, -0.1, 0.3]), Some(0.0));
    // a wedge (two planes) is no box
    let wedge = ObstacleShape::from_planes(
        &[[0.0, 0.0, 1.0, 0.0], [1.0, 0.0, 0.0, 0.0]],
        Vector3::zeros(),
        3.0,
    )
    .unwrap();
    assert_eq!(wedge.box_distance([1.0, 0.0, 1.0]), None);
}

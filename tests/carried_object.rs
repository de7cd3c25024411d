//! The carried object: every arm link not allowed to touch it, decided on the link's
//! hulls against the object at every step (a mesh on its triangles), reported as kind
//! "object"; the hand and the links below it allowed by default, `[[allowed_contacts]]
//! obstacle = "object"` overriding; the object against the obstacles as a warning.

use std::path::Path;

mod common;

use nalgebra::{Rotation3, Translation3, Vector3};
use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::geometry::hulls_distance;
use postgrasp::robot::Pose;
use postgrasp::scene::Scene;
use postgrasp::sweep::{SweepOptions, joint_path_object_contact};

/// The shipped Panda, the hand pointing down, carrying something along y;
/// `object` is the `[object]` table's body, `extra` more sections.
fn scene_text(object: &str, extra: &str) -> String {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
    format!(
        r#"[robot]
urdf = "{}"
base = "panda_link0"
tip = "panda_hand_tcp"

[trajectory]
waypoints = [
  {{ xyz = [0.45, -0.15, 0.35], rpy = [3.141592653589793, 0.0, 0.0] }},
  {{ xyz = [0.45, 0.15, 0.35], rpy = [3.141592653589793, 0.0, 0.0] }},
]
samples = 30

[[grasps]]
name = "held"
pose = {{ xyz = [0, 0, 0] }}

[object]
{object}
{extra}"#,
        urdf.display()
    )
}

/// A rod held at the TCP and running back along the hand (the TCP's -z) through the
/// wrist: the arm crosses the object it holds.
const ROD: &str = "box = { centre = [0.0, 0.0, -0.3], size = [0.03, 0.03, 0.5] }";
/// A cube between the fingers: only the hand touches it.
const CUBE: &str = "box = { centre = [0.0, 0.0, 0.0], size = [0.03, 0.03, 0.03] }";

fn load(dir: &postgrasp::bench::TempDir, text: &str) -> postgrasp::Result<Scene> {
    let path = dir.path().join("scene.toml");
    std::fs::write(&path, text).unwrap();
    Scene::load(&path)
}

/// The sweep of `text` on the reference backend (the narrow phase after the batch),
/// checked against the CPU backend's (the narrow phase group by group).
fn sweep(text: &str) -> postgrasp::sweep::SweepReport {
    let dir = postgrasp::bench::TempDir::new("carried").unwrap();
    let scene = load(&dir, text).expect("scene");
    let opts = SweepOptions::default();
    let r = postgrasp::sweep::run(&scene, &mut ReferenceBackend::new(), &opts).expect("sweep");
    let c = postgrasp::sweep::run(&scene, &mut CpuBackend::new(), &opts).expect("sweep");
    for (a, b) in r.grasps.iter().zip(&c.grasps) {
        assert_eq!(
            (
                &a.collision_free,
                &a.object_colliding_samples,
                &a.first_collision
            ),
            (
                &b.collision_free,
                &b.object_colliding_samples,
                &b.first_collision
            )
        );
    }
    r
}

#[test]
fn a_forearm_through_the_held_object_fails_the_grasp_and_a_held_cube_does_not() {
    let r = sweep(&scene_text(ROD, ""));
    let g = &r.grasps[0];
    assert!(g.feasible);
    assert_eq!(g.collision_free, Some(false), "{g:?}");
    assert_eq!(g.colliding_samples, Some(0), "no obstacle: only the object");
    let f = g.first_collision.as_ref().expect("first collision");
    assert_eq!(f.kind, "object");
    assert_eq!(f.obstacle, "object");
    assert!(f.describe().contains("carried object"), "{}", f.describe());
    assert!(
        !["panda_hand", "panda_leftfinger", "panda_rightfinger"].contains(&f.link.as_str()),
        "{f:?}"
    );
    assert_eq!(g.object_colliding_samples, Some(30), "every sample");
    let o = r.object.as_ref().expect("the report names the object");
    assert!(o.allowed.contains(&"panda_leftfinger".to_string()), "{o:?}");
    assert!(o.checked.contains(&"panda_link6".to_string()), "{o:?}");
    assert_eq!(o.world_from_object.len(), 30);

    let r = sweep(&scene_text(CUBE, ""));
    let g = &r.grasps[0];
    assert_eq!(g.collision_free, Some(true), "{g:?}");
    assert_eq!(g.object_colliding_samples, Some(0));
    // without the check the rod is drawn, not checked
    let r = sweep(&scene_text(&format!("{ROD}\ncheck = false"), ""));
    assert_eq!(r.grasps[0].collision_free, Some(true));
    assert_eq!(r.grasps[0].object_colliding_samples, None);
    assert!(r.object.is_none());
}

#[test]
fn allowed_contacts_with_the_object_replace_the_default_links() {
    let all = [
        "panda_link0",
        "panda_link1",
        "panda_link2",
        "panda_link3",
        "panda_link4",
        "panda_link5",
        "panda_link6",
        "panda_link7",
        "panda_hand",
        "panda_leftfinger",
        "panda_rightfinger",
    ];
    let allow = |links: &[&str]| {
        format!(
            "[[allowed_contacts]]\nobstacle = \"object\"\nlinks = [{}]\n",
            links
                .iter()
                .map(|l| format!("\"{l}\""))
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let r = sweep(&scene_text(ROD, &allow(&all)));
    assert_eq!(r.grasps[0].collision_free, Some(true), "{:?}", r.grasps[0]);
    let but6: Vec<&str> = all
        .iter()
        .copied()
        .filter(|l| *l != "panda_link6")
        .collect();
    let r = sweep(&scene_text(ROD, &allow(&but6)));
    let f = r.grasps[0]
        .first_collision
        .as_ref()
        .expect("link 6 is not allowed");
    assert_eq!(
        (f.kind.as_str(), f.link.as_str()),
        ("object", "panda_link6")
    );
    // the list replaces the default: the hand itself is then checked
    let but_hand: Vec<&str> = all.iter().copied().filter(|l| *l != "panda_hand").collect();
    let r = sweep(&scene_text(ROD, &allow(&but_hand)));
    let f = r.grasps[0]
        .first_collision
        .as_ref()
        .expect("the rod runs through the palm");
    assert_eq!((f.kind.as_str(), f.link.as_str()), ("object", "panda_hand"));
}

#[test]
fn the_object_against_an_obstacle_is_a_scene_warning() {
    let post = "[[obstacles]]\nname = \"post\"\nbox = { centre = [0.45, 0.0, 0.35], size = [0.02, 0.02, 0.02] }\n";
    let r = sweep(&scene_text(CUBE, post));
    let w = r
        .warnings
        .iter()
        .find(|w| w.starts_with("carried object"))
        .expect("a warning");
    assert!(
        w.contains("'post'") && w.contains("trajectory sample 1"),
        "{w}"
    );
    // moved off the path, no warning
    let r = sweep(&scene_text(
        CUBE,
        &post.replace("0.45, 0.0, 0.35", "0.45, 0.0, 0.10"),
    ));
    assert!(
        !r.warnings.iter().any(|w| w.starts_with("carried object")),
        "{:?}",
        r.warnings
    );
}

/// `n` joint vectors from `a` to `b`, both ends included (`n x dof`).
fn line(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .flat_map(|k| {
            let t = k as f64 / (n - 1) as f64;
            a.iter().zip(b).map(move |(x, y)| x + t * (y - x))
        })
        .collect()
}

/// Per step, does some checked link touch the object (its hull, at `shift` from where
/// it is)? Every link, every hull, GJK, no bounds or anchors: the brute-force twin.
fn brute_force(scene: &Scene, q: &[f64], path: &[Pose], shift: Vector3<f64>) -> Vec<bool> {
    let o = scene.object.as_ref().unwrap();
    let chain = &scene.chain;
    let mut data = chain.data();
    let moved = Translation3::from(shift);
    q.chunks(chain.dof())
        .zip(path)
        .map(|(qk, w)| {
            chain.forward(qk, &mut data);
            o.checked.iter().any(|&i| {
                let li = scene.self_pairs.links[i].link;
                chain.links[li].hulls.iter().any(|h| {
                    let world_from_link = scene.world_from_base * data.links[li];
                    hulls_distance(&h.hull, &world_from_link, &o.hull, &(moved * w)) <= 0.0
                })
            })
        })
        .collect()
}

#[test]
fn the_staged_check_equals_brute_force_and_a_shifted_object_differs() {
    let dir = postgrasp::bench::TempDir::new("carried").unwrap();
    // a 10 cm cube in the arm's way (the grasp is not used: the path is given)
    let scene = load(
        &dir,
        &scene_text(
            "box = { centre = [0.0, 0.0, 0.0], size = [0.1, 0.1, 0.1] }",
            "[[allowed_contacts]]\nobstacle = \"object\"\nlinks = [\"panda_link0\"]\n",
        ),
    )
    .unwrap();
    let (n, dof) = (240, 7);
    let q = line(
        &[-1.2, 0.3, 0.0, -1.6, 0.0, 1.9, 0.8],
        &[1.2, 0.5, 0.2, -1.4, 0.3, 2.1, 0.8],
        n,
    );
    // the cube where link 5 is half way
    let mut data = scene.chain.data();
    scene
        .chain
        .forward(&q[n / 2 * dof..(n / 2 + 1) * dof], &mut data);
    let l5 = scene.chain.link_index("panda_link5").unwrap();
    let at = Pose::from_parts(
        Translation3::from((scene.world_from_base * data.links[l5]).translation.vector),
        Rotation3::identity(),
    );
    let path = vec![at; n];
    let hit = joint_path_object_contact(&scene, &q, &path).unwrap();
    let brute = brute_force(&scene, &q, &path, Vector3::zeros());
    let count = brute.iter().filter(|c| **c).count() as u64;
    assert!(
        count > 0 && count < n as u64,
        "the arm passes the cube: {count}"
    );
    let hit = hit.expect("staged: a contact");
    assert_eq!(hit.samples, count);
    assert_eq!(Some(hit.step as usize), brute.iter().position(|c| *c));
    // the twin rejects a wrong answer: the cube 3 cm aside gives other steps
    let shifted = brute_force(&scene, &q, &path, Vector3::new(0.0, 0.03, 0.0));
    assert_ne!(brute, shifted);
    assert_ne!(
        (hit.samples, Some(hit.step as usize)),
        (
            shifted.iter().filter(|c| **c).count() as u64,
            shifted.iter().position(|c| *c)
        )
    );
    // one pose per step, or an error
    let e = joint_path_object_contact(&scene, &q, &path[1..]).unwrap_err();
    assert!(e.to_string().contains("one per step"), "{e}");
}

/// An OBJ of axis-aligned boxes `(lo, hi)`, each its own closed part.
fn boxes_obj(boxes: &[([f64; 3], [f64; 3])]) -> String {
    let mut s = String::new();
    for (b, (lo, hi)) in boxes.iter().enumerate() {
        for i in 0..8 {
            let c = |a: usize| if i >> a & 1 == 0 { lo[a] } else { hi[a] };
            s.push_str(&format!("v {} {} {}\n", c(0), c(1), c(2)));
        }
        let o = b * 8 + 1;
        for f in [
            [0, 2, 3, 1],
            [4, 5, 7, 6],
            [0, 1, 5, 4],
            [2, 6, 7, 3],
            [0, 4, 6, 2],
            [1, 3, 7, 5],
        ] {
            s.push_str(&format!("f {} {} {}\n", o + f[0], o + f[1], o + f[2]));
            s.push_str(&format!("f {} {} {}\n", o + f[0], o + f[2], o + f[3]));
        }
    }
    s
}

#[test]
fn a_mesh_object_is_decided_on_its_triangles_not_its_hull() {
    let dir = postgrasp::bench::TempDir::new("carried").unwrap();
    let probe = load(&dir, &scene_text(CUBE, "")).unwrap();
    // the base link's hulls' box (world frame: the base is at the origin)
    let l0 = probe.chain.link_index("panda_link0").unwrap();
    let (mut lo, mut hi) = ([f64::INFINITY; 3], [f64::NEG_INFINITY; 3]);
    for h in &probe.chain.links[l0].hulls {
        for v in &h.hull.vertices {
            for a in 0..3 {
                lo[a] = lo[a].min(v[a]);
                hi[a] = hi[a].max(v[a]);
            }
        }
    }
    // a U of three low boards around the base, 3 cm clear of it: the base stands in
    // its bay, inside its convex hull
    let (g, t) = (0.03, 0.02);
    let (z0, z1) = (lo[2], lo[2] + 0.05);
    let u = |gap: f64| {
        boxes_obj(&[
            (
                [lo[0] - gap - t, lo[1] - gap - t, z0],
                [hi[0] + gap, lo[1] - gap, z1],
            ),
            (
                [lo[0] - gap - t, hi[1] + gap, z0],
                [hi[0] + gap, hi[1] + gap + t, z1],
            ),
            (
                [lo[0] - gap - t, lo[1] - gap, z0],
                [lo[0] - gap, hi[1] + gap, z1],
            ),
        ])
    };
    let mesh = dir.path().join("u.obj");
    let q = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.8].repeat(2);
    let path = vec![Pose::identity(); 2];
    let contact = |text: &str| {
        let scene = load(&dir, &scene_text(text, "")).unwrap();
        joint_path_object_contact(&scene, &q, &path).unwrap()
    };
    std::fs::write(&mesh, u(g)).unwrap();
    let as_mesh = format!("mesh = \"{}\"", mesh.display());
    assert_eq!(
        contact(&as_mesh),
        None,
        "the base in the bay touches no board"
    );
    // the same points as a hull: the base is inside it
    let scene = load(&dir, &scene_text(&as_mesh, "")).unwrap();
    let verts = &scene.object_surface.as_ref().unwrap().0;
    let hull = format!(
        "hull = [{}]",
        verts
            .iter()
            .map(|v| format!("[{}, {}, {}]", v[0], v[1], v[2]))
            .collect::<Vec<_>>()
            .join(", ")
    );
    let hit = contact(&hull).expect("inside the hull");
    assert_eq!(scene.chain.links[hit.link as usize].name, "panda_link0");
    // boards cutting into the base: a contact on the mesh too
    std::fs::write(&mesh, u(-0.02)).unwrap();
    let hit = contact(&as_mesh).expect("a board through the base");
    assert_eq!(scene.chain.links[hit.link as usize].name, "panda_link0");
}

#[test]
fn bad_objects_are_refused_by_name() {
    let dir = postgrasp::bench::TempDir::new("carried").unwrap();
    let err = |object: &str, extra: &str| {
        load(&dir, &scene_text(object, extra))
            .map(|_| ())
            .unwrap_err()
            .to_string()
    };
    let e = err(&format!("{CUBE}\nmesh = \"x.obj\""), "");
    assert!(
        e.contains("object") && e.contains("one of box, hull, mesh or cloud"),
        "{e}"
    );
    let e = err(&format!("{CUBE}\nscale = 0.001"), "");
    assert!(e.contains("object.scale"), "{e}");
    let e = err(
        "box = { centre = [0.0, 0.0, 0.0], size = [0.03, -0.03, 0.03] }",
        "",
    );
    assert!(e.contains("object.box.size"), "{e}");
    let e = err("mesh = \"missing.obj\"", "");
    assert!(
        e.contains("object.mesh") && e.contains("missing.obj"),
        "{e}"
    );
    let e = err("check = true", "");
    assert!(e.contains("no object to check"), "{e}");
    let e = err(
        CUBE,
        "[[allowed_contacts]]\nobstacle = \"object\"\nlinks = [\"no_such_link\"]\n",
    );
    assert!(
        e.contains("allowed_contacts[0].links[0]") && e.contains("no_such_link"),
        "{e}"
    );
    let e = err(
        CUBE,
        "[[obstacles]]\nname = \"object\"\nbox = { centre = [1.0, 1.0, 1.0], size = [0.1, 0.1, 0.1] }\n[[allowed_contacts]]\nobstacle = \"object\"\nlinks = [\"panda_hand\"]\n",
    );
    assert!(e.contains("rename the obstacle"), "{e}");
    // without a carried object, "object" is an obstacle's name like any other
    let e = err(
        "check = false",
        "[[allowed_contacts]]\nobstacle = \"object\"\nlinks = [\"panda_hand\"]\n",
    );
    assert!(e.contains("no obstacle named 'object'"), "{e}");
}

#[test]
fn a_live_frame_that_moves_an_obstacle_onto_the_object_path_says_so() {
    use postgrasp::live::{Frame, Live, ObstacleUpdate};
    let dir = postgrasp::bench::TempDir::new("carried").unwrap();
    let post = "[[obstacles]]\nname = \"post\"\nbox = { centre = [0.0, 0.0, 0.0], size = [0.02, 0.02, 0.02] }\n";
    // the post starts far from the path
    let text = scene_text(CUBE, &post.replace("0.0, 0.0, 0.0]", "1.5, 1.5, 1.5]"));
    let scene = load(&dir, &text).unwrap();
    let mut backend = ReferenceBackend::new();
    let mut live = Live::new(&scene, &mut backend, &SweepOptions::default()).unwrap();
    let at = |x: f64, y: f64, z: f64| Frame {
        t: 0.0,
        updates: vec![(
            0,
            ObstacleUpdate::Pose(Pose::from_parts(
                Translation3::new(x, y, z),
                Rotation3::identity(),
            )),
        )],
    };
    let r = live.frame(&mut backend, &at(1.5, 1.5, 1.5)).unwrap();
    assert_eq!(r.object_contact, None);
    let r = live.frame(&mut backend, &at(0.45, 0.0, 0.35)).unwrap();
    let w = r.object_contact.expect("the post on the object's path");
    assert!(w.contains("'post'"), "{w}");
    let r = live.frame(&mut backend, &at(0.45, 0.0, 0.10)).unwrap();
    assert_eq!(r.object_contact, None, "moved away again");
}

#[test]
fn pybullets_panda_carrying_pybullets_duck() {
    let Some(pb) = common::pybullet_data() else {
        return;
    };
    let dir = postgrasp::bench::TempDir::new("carried").unwrap();
    let text = scene_text(
        &format!("mesh = \"{}\"\nscale = 0.1", pb.join("duck.obj").display()),
        "",
    )
    .replace(
        &Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("assets/robots/panda/panda.urdf")
            .display()
            .to_string(),
        &pb.join("franka_panda/panda.urdf").display().to_string(),
    )
    .replace("panda_hand_tcp", "panda_grasptarget");
    let scene = load(&dir, &text).expect("pybullet's Panda and duck");
    assert!(
        !scene.warnings.iter().any(|w| w.contains("carried")),
        "{:?}",
        scene.warnings
    );
    // the duck unscaled is 1.6 m; in millimetres' numbers it would be 1,600 m
    let huge = load(&dir, &text.replace("scale = 0.1", "scale = 1000.0")).unwrap();
    assert!(
        huge.warnings
            .iter()
            .any(|w| w.contains("duck.obj") && w.contains("is it in millimetres?")),
        "{:?}",
        huge.warnings
    );
    let o = scene.object.as_ref().unwrap();
    assert!(
        o.describe.contains("duck.obj") && !o.parts.is_empty(),
        "{o:?}"
    );
    assert!(o.allowed.contains(&"panda_leftfinger".to_string()));
    // the duck where link 5 is half way along a joint path: staged against brute force
    // on the duck's own triangles
    let (n, dof) = (160, 7);
    let q = line(
        &[-1.0, 0.2, 0.0, -1.8, 0.0, 1.9, 0.8],
        &[1.0, 0.6, 0.3, -1.3, 0.3, 2.2, 0.8],
        n,
    );
    let chain = &scene.chain;
    let mut data = chain.data();
    chain.forward(&q[n / 2 * dof..(n / 2 + 1) * dof], &mut data);
    let l5 = chain.link_index("panda_link5").unwrap();
    let centre = (o.hull.vertices.iter().sum::<Vector3<f64>>()) / o.hull.vertices.len() as f64;
    let at = Pose::from_parts(
        Translation3::from((scene.world_from_base * data.links[l5]).translation.vector - centre),
        Rotation3::identity(),
    );
    let path = vec![at; n];
    let staged = joint_path_object_contact(&scene, &q, &path).unwrap();
    let brute: Vec<bool> = q
        .chunks(dof)
        .map(|qk| {
            chain.forward(qk, &mut data);
            o.checked.iter().any(|&i| {
                let li = scene.self_pairs.links[i].link;
                let object_from_link = at.inverse() * scene.world_from_base * data.links[li];
                chain.links[li].hulls.iter().any(|h| {
                    o.parts.iter().any(|p| {
                        p.mesh.hull_collides_surface(&h.hull, &object_from_link)
                            || (p.closed
                                && p.mesh.contains(
                                    &(object_from_link
                                        * nalgebra::Point3::from(h.hull.vertices[0]))
                                    .coords,
                                ))
                    })
                })
            })
        })
        .collect();
    let count = brute.iter().filter(|c| **c).count() as u64;
    assert!(
        count > 0 && count < n as u64,
        "the arm passes the duck: {count}"
    );
    let staged = staged.expect("a contact");
    assert_eq!(staged.samples, count);
    assert_eq!(Some(staged.step as usize), brute.iter().position(|c| *c));
}

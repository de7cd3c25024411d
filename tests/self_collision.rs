//! The arm against itself: link pairs decided on their hulls at every step, adjacent,
//! rigid, SRDF-disabled and allowed pairs left out, pairs touching at the reference
//! configuration left out with a warning, and the sweep's verdict saying so.

use std::path::{Path, PathBuf};

use postgrasp::geometry::hulls_distance;
use postgrasp::robot::{ChainData, Exclusion};
use postgrasp::scene::Scene;
use postgrasp::sweep::joint_path_self_contact;

/// A Panda configuration (within its limits) at which link 6 runs into link 2.
const FOLDED: [f64; 7] = [-2.3497, -0.6574, 1.7144, -3.0458, 2.1891, 3.3007, 2.8008];
/// The same arm with the elbow open: nothing near.
const OPEN: [f64; 7] = [-2.3497, -0.6574, 1.7144, -1.2, 2.1891, 3.3007, 2.8008];

/// A scene of the shipped Panda: `robot` more `[robot]` keys, `extra` more sections.
fn panda_text(robot: &str, extra: &str) -> String {
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
    format!(
        "[robot]\nurdf = \"{}\"\n{robot}base = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.4] }}, {{ xyz = [0.4, 0.0, 0.41] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n{extra}",
        urdf.display()
    )
}

/// `text` written as `name` in `dir`, and loaded.
fn load_in(dir: &postgrasp::bench::TempDir, name: &str, text: &str) -> postgrasp::Result<Scene> {
    let path = dir.path().join(name);
    std::fs::write(&path, text).unwrap();
    Scene::load(&path)
}

fn shipped_panda(extra: &str) -> (postgrasp::bench::TempDir, Scene) {
    let dir = postgrasp::bench::TempDir::new("self-collision").unwrap();
    let scene = load_in(&dir, "scene.toml", &panda_text("", extra)).expect("scene");
    (dir, scene)
}

/// Steps from `a` to `b`, `n` of them, both ends included (steps x 7).
fn path(a: &[f64], b: &[f64], n: usize) -> Vec<f64> {
    (0..n)
        .flat_map(|k| {
            let t = k as f64 / (n - 1) as f64;
            a.iter()
                .zip(b)
                .map(move |(x, y)| x + t * (y - x))
                .collect::<Vec<_>>()
        })
        .collect()
}

/// The exact distance (m) between two links' hulls at `q`, by GJK on every hull pair.
fn link_distance(scene: &Scene, q: &[f64], a: &str, b: &str, data: &mut ChainData) -> f64 {
    let chain = &scene.chain;
    chain.forward(q, data);
    let (la, lb) = (chain.link_index(a).unwrap(), chain.link_index(b).unwrap());
    let mut d = f64::INFINITY;
    for ha in &chain.links[la].hulls {
        for hb in &chain.links[lb].hulls {
            d = d.min(hulls_distance(
                &ha.hull,
                &data.links[la],
                &hb.hull,
                &data.links[lb],
            ));
        }
    }
    d
}

/// Per step, whether some checked pair touches: every pair, every hull pair, GJK, no
/// bounds or anchors (the brute-force twin of the staged check).
fn brute_force(scene: &Scene, q: &[f64], data: &mut ChainData) -> Vec<bool> {
    let names: Vec<[String; 2]> = scene
        .self_pairs
        .checked_names(&scene.chain)
        .map(|[a, b]| [a.to_string(), b.to_string()])
        .collect();
    brute_force_pairs(scene, q, &names, data)
}

/// [`brute_force`] over the pairs `names`.
fn brute_force_pairs(
    scene: &Scene,
    q: &[f64],
    names: &[[String; 2]],
    data: &mut ChainData,
) -> Vec<bool> {
    q.chunks(scene.chain.dof())
        .map(|qk| {
            names
                .iter()
                .any(|[a, b]| link_distance(scene, qk, a, b, data) <= 0.0)
        })
        .collect()
}

fn link(scene: &Scene, i: u32) -> &str {
    &scene.chain.links[i as usize].name
}

#[test]
fn the_shipped_panda_leaves_out_adjacent_rigid_and_reference_pairs_and_checks_the_rest() {
    let (_d, scene) = shipped_panda("");
    let sp = &scene.self_pairs;
    let has = |why: Exclusion, a: &str, b: &str| {
        sp.excluded_for(why)
            .any(|(x, y)| (x == a && y == b) || (x == b && y == a))
    };
    assert!(has(Exclusion::Adjacent, "panda_link1", "panda_link2"));
    // link 8 has no geometry: the hand is adjacent to link 7 through it
    assert!(has(Exclusion::Adjacent, "panda_link7", "panda_hand"));
    assert!(has(
        Exclusion::RigidBody,
        "panda_leftfinger",
        "panda_rightfinger"
    ));
    // the wrist folded at the reference configuration: MoveIt's "Default" pairs
    assert!(has(Exclusion::AtReference, "panda_link5", "panda_hand"));
    let warning = sp.reference_warning().expect("a warning");
    assert!(
        warning.contains("panda_link5 / panda_hand") && warning.contains("allowed_self_contacts"),
        "{warning}"
    );
    let checked: Vec<[&str; 2]> = sp.checked_names(&scene.chain).collect();
    assert!(checked.contains(&["panda_link2", "panda_link6"]));
    assert!(!checked.contains(&["panda_link1", "panda_link2"]));
}

#[test]
fn a_path_into_link_2_is_flagged_and_one_that_stops_5_mm_short_is_not() {
    let (_d, scene) = shipped_panda("");
    let mut data = scene.chain.data();
    assert!(link_distance(&scene, &FOLDED, "panda_link2", "panda_link6", &mut data) == 0.0);
    assert!(link_distance(&scene, &OPEN, "panda_link2", "panda_link6", &mut data) > 0.05);
    let into = path(&OPEN, &FOLDED, 60);
    let hit = joint_path_self_contact(&scene, &into)
        .unwrap()
        .expect("flagged");
    assert_eq!(
        (link(&scene, hit.link), link(&scene, hit.other)),
        ("panda_link6", "panda_link2")
    );
    // the same count and first step as the brute-force twin
    let truth = brute_force(&scene, &into, &mut data);
    assert_eq!(hit.samples, truth.iter().filter(|&&t| t).count() as u64);
    assert_eq!(Some(hit.step as usize), truth.iter().position(|&t| t));

    // bisect the elbow to where link 6 passes link 2 5 mm clear
    let at = |t: f64| -> Vec<f64> {
        OPEN.iter()
            .zip(&FOLDED)
            .map(|(a, b)| a + t * (b - a))
            .collect()
    };
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if link_distance(&scene, &at(mid), "panda_link2", "panda_link6", &mut data) > 0.005 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let clear = at(lo);
    let d = link_distance(&scene, &clear, "panda_link2", "panda_link6", &mut data);
    assert!((d - 0.005).abs() < 1e-6, "{d}");
    let short = path(&OPEN, &clear, 60);
    assert_eq!(joint_path_self_contact(&scene, &short).unwrap(), None);
    assert!(brute_force(&scene, &short, &mut data).iter().all(|t| !t));
    // and where the hulls first touch, the path is flagged: the test tells the two apart
    let (mut lo, mut hi) = (0.0, 1.0);
    for _ in 0..60 {
        let mid = 0.5 * (lo + hi);
        if link_distance(&scene, &at(mid), "panda_link2", "panda_link6", &mut data) > 0.0 {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    let touching = path(&OPEN, &at(hi), 60);
    let hit = joint_path_self_contact(&scene, &touching)
        .unwrap()
        .expect("flagged");
    assert_eq!((hit.step, hit.samples), (59, 1));
}

#[test]
fn the_staged_check_matches_brute_force_on_random_paths_and_a_wrong_one_is_told_apart() {
    let (_d, scene) = shipped_panda("");
    let mut data = scene.chain.data();
    let dofs = &scene.chain.dofs;
    let mut seed = 0x9e3779b97f4a7c15u64;
    let mut rnd = || {
        seed ^= seed << 13;
        seed ^= seed >> 7;
        seed ^= seed << 17;
        (seed % 1_000_000) as f64 / 1e6
    };
    let mut hits = 0;
    for _ in 0..40 {
        let a: Vec<f64> = dofs
            .iter()
            .map(|d| d.lower + (d.upper - d.lower) * rnd())
            .collect();
        let b: Vec<f64> = dofs
            .iter()
            .map(|d| d.lower + (d.upper - d.lower) * rnd())
            .collect();
        let q = path(&a, &b, 50);
        let truth = brute_force(&scene, &q, &mut data);
        let n = truth.iter().filter(|&&t| t).count() as u64;
        let got = joint_path_self_contact(&scene, &q).unwrap();
        assert_eq!(got.map_or(0, |h| h.samples), n);
        assert_eq!(got.map(|h| h.step as usize), truth.iter().position(|&t| t));
        hits += (n > 0) as usize;
    }
    assert!(hits >= 3, "only {hits} of 40 random paths touch");
    // a wrong answer is told apart: counting the pairs left out at the reference
    // configuration too flags a path that starts there at every step
    let rest = postgrasp::robot::reference_joints(&scene.chain);
    let q = path(&rest, &OPEN, 20);
    let wrong: Vec<[String; 2]> = scene
        .self_pairs
        .checked_names(&scene.chain)
        .chain(
            scene
                .self_pairs
                .excluded_for(Exclusion::AtReference)
                .map(|(a, b)| [a, b]),
        )
        .map(|[a, b]| [a.to_string(), b.to_string()])
        .collect();
    let wrong_truth = brute_force_pairs(&scene, &q, &wrong, &mut data);
    let got = joint_path_self_contact(&scene, &q).unwrap();
    assert!(wrong_truth[0]);
    assert_ne!(
        got.map(|h| h.step as usize),
        wrong_truth.iter().position(|&t| t)
    );
}

#[test]
fn an_allowed_pair_or_an_srdf_disabled_one_is_not_flagged() {
    let into = path(&OPEN, &FOLDED, 60);
    let (_d, allowed) =
        shipped_panda("\n[[allowed_self_contacts]]\nlinks = [\"panda_link6\", \"panda_link2\"]\n");
    assert!(
        allowed
            .self_pairs
            .excluded_for(Exclusion::Allowed)
            .any(|p| p == ("panda_link2", "panda_link6"))
    );
    let hit = joint_path_self_contact(&allowed, &into).unwrap();
    assert!(
        hit.is_none_or(
            |h| (link(&allowed, h.link), link(&allowed, h.other)) != ("panda_link6", "panda_link2")
        ),
        "{hit:?}"
    );
    // an SRDF that disables the pair
    let (dir, _) = shipped_panda("");
    let srdf = dir.path().join("panda.srdf");
    std::fs::write(
        &srdf,
        "<?xml version=\"1.0\"?>\n<robot name=\"panda\">\n  <disable_collisions link1=\"panda_link2\" link2=\"panda_link6\" reason=\"Never\"/>\n</robot>\n",
    )
    .unwrap();
    let robot = format!("srdf = \"{}\"\n", srdf.display());
    let scene = load_in(&dir, "srdf.toml", &panda_text(&robot, "")).unwrap();
    assert!(
        scene
            .self_pairs
            .excluded_for(Exclusion::Srdf)
            .any(|p| p == ("panda_link2", "panda_link6"))
    );
    let hit = joint_path_self_contact(&scene, &into).unwrap();
    assert!(
        hit.is_none_or(
            |h| (link(&scene, h.link), link(&scene, h.other)) != ("panda_link6", "panda_link2")
        ),
        "{hit:?}"
    );
    // a link that does not exist is named
    let extra = "\n[[allowed_self_contacts]]\nlinks = [\"panda_link2\", \"panda_elbow\"]\n";
    let e = load_in(&dir, "bad.toml", &panda_text("", extra))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("allowed_self_contacts[0].links[1]") && e.contains("panda_elbow"),
        "{e}"
    );
}

/// A sweep whose object is carried by the TCP along the folding path: the verdict is
/// "self", with the two links, and not collision-free.
#[test]
fn a_sweep_along_the_folding_path_reports_the_arm_against_itself() {
    let (dir, scene) = shipped_panda("");
    let chain = &scene.chain;
    let mut data = chain.data();
    let q = path(&OPEN, &FOLDED, 40);
    let poses: Vec<String> = q
        .chunks(7)
        .map(|qk| {
            chain.forward(qk, &mut data);
            let t = &data.links[chain.tip_index()];
            let r = nalgebra::UnitQuaternion::from_rotation_matrix(&t.rotation);
            let v = t.translation.vector;
            format!(
                "{{ xyz = [{}, {}, {}], quat = [{}, {}, {}, {}] }}",
                v.x, v.y, v.z, r.i, r.j, r.k, r.w
            )
        })
        .collect();
    let urdf = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/robots/panda/panda.urdf");
    let text = format!(
        "[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[ik]\nseed = [{}]\nbranches = 1\n\n[trajectory]\nposes = [{}]\n\n[[grasps]]\nname = \"folding\"\npose = {{ xyz = [0, 0, 0] }}\n",
        urdf.display(),
        OPEN.map(|v| v.to_string()).join(", "),
        poses.join(", ")
    );
    let file: PathBuf = dir.path().join("fold.toml");
    std::fs::write(&file, text).unwrap();
    let out = dir.path().join("out.json");
    let run = std::process::Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args([
            "sweep",
            file.to_str().unwrap(),
            "--json",
            out.to_str().unwrap(),
            "--quiet",
            "--backend",
            "cpu",
            "--emit-joints",
        ])
        .output()
        .unwrap();
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let r: serde_json::Value = serde_json::from_slice(&std::fs::read(&out).unwrap()).unwrap();
    let g = &r["grasps"][0];
    assert_eq!(g["feasible"], true, "{g}");
    assert_eq!(g["collision_free"], false, "{g}");
    assert!(g["self_colliding_samples"].as_u64().unwrap() > 0, "{g}");
    let f = &g["first_collision"];
    assert_eq!(f["kind"], "self", "{f}");
    assert_eq!(f["link"], "panda_link6", "{f}");
    assert_eq!(f["other"], "panda_link2", "{f}");
    assert!(f["body_point"].is_null());
    // the joints the sweep reports touch by the brute-force twin at the first step
    let joints: Vec<f64> = g["joints"]
        .as_array()
        .unwrap()
        .iter()
        .flat_map(|s| s.as_array().unwrap().iter().map(|v| v.as_f64().unwrap()))
        .collect();
    let truth = brute_force(&scene, &joints, &mut data);
    assert_eq!(
        truth.iter().position(|&t| t),
        f["step"].as_u64().map(|s| s as usize)
    );
    assert_eq!(
        truth.iter().filter(|&&t| t).count() as u64,
        g["self_colliding_samples"].as_u64().unwrap()
    );
}

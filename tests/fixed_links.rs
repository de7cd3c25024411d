//! Links no joint moves (the Panda's base): a contact of theirs is the same for every
//! grasp, said once as a warning; the CPU kernel scores their spheres once per score
//! and still meets the reference, collisions included.

mod common;

use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

/// peg_push with a plinth around the base, the contact allowed or not, in a folder of
/// its own.
fn scene(tag: &str, allowed: bool) -> Scene {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let d = std::env::temp_dir().join(format!("pg_fixed_links_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let urdf = root.join("assets/robots/panda/panda.urdf");
    let mut text = std::fs::read_to_string(root.join("assets/scenes/peg_push.toml"))
        .unwrap()
        .replace(
            "urdf = \"../robots/panda/panda.urdf\"",
            &format!("urdf = {:?}", urdf.display().to_string()),
        );
    text += r#"
[[obstacles]]
name = "plinth"
box = { centre = [0.0, 0.0, 0.05], size = [0.3, 0.3, 0.1] }
"#;
    if allowed {
        text += "\n[[allowed_contacts]]\nlinks = [\"panda_link0\"]\nobstacle = \"plinth\"\n";
    }
    let path = d.join("plinth.toml");
    std::fs::write(&path, text).unwrap();
    Scene::load(&path).unwrap()
}

fn fixed_warnings(r: &sweep::SweepReport) -> Vec<&String> {
    r.warnings
        .iter()
        .filter(|w| w.contains("fixed to the base"))
        .collect()
}

#[test]
fn a_base_in_contact_is_said_once_and_every_grasp_collides() {
    let s = scene("contact", false);
    let mut cpu = CpuBackend::new();
    let r = sweep::run(&s, &mut cpu, &SweepOptions::default()).unwrap();
    let w = fixed_warnings(&r);
    assert_eq!(w.len(), 1, "{:?}", r.warnings);
    assert!(
        w[0].contains("'panda_link0'")
            && w[0].contains("'plinth'")
            && w[0].contains("allowed_contacts"),
        "{}",
        w[0]
    );
    assert!(r.grasps.iter().all(|g| g.collision_free == Some(false)));
    // the kernel's once-scored base terms (in collision) against the reference
    let mut reference = ReferenceBackend::new();
    let want = sweep::run(&s, &mut reference, &SweepOptions::default()).unwrap();
    for (a, b) in r.grasps.iter().zip(&want.grasps) {
        let (a, b) = (a.cost.unwrap(), b.cost.unwrap());
        assert!((a - b).abs() <= 1e-5 * b.abs() + 1e-6, "{a} vs {b}");
        assert!(a > 0.0);
    }
    assert_eq!(
        r.grasps
            .iter()
            .map(|g| g.colliding_samples)
            .collect::<Vec<_>>(),
        want.grasps
            .iter()
            .map(|g| g.colliding_samples)
            .collect::<Vec<_>>()
    );
    // `check` says it too
    let (code, out, err) = common::run_cli(&["check", s.path.to_str().unwrap(), "--json"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("fixed to the base"), "{out}");
}

#[test]
fn an_allowed_base_contact_is_not_warned_about() {
    let s = scene("allowed", true);
    let r = sweep::run(&s, &mut CpuBackend::new(), &SweepOptions::default()).unwrap();
    assert!(fixed_warnings(&r).is_empty(), "{:?}", r.warnings);
    assert!(
        r.grasps.iter().any(|g| g.collision_free == Some(true)),
        "{:?}",
        r.ranking
    );
}

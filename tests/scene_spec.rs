//! A scene built in memory from its typed spec, without TOML text: the same scene, and
//! the same sweep, as the file; a spec a file could not hold is refused by key.

mod common;

use postgrasp::scene::Scene;
use postgrasp::scene::spec::{BoxSpec, ObstacleSpec, SceneSpec};

fn pick_place() -> (std::path::PathBuf, SceneSpec) {
    let path = common::root().join("assets/scenes/pick_place.toml");
    let spec: SceneSpec = toml::from_str(&std::fs::read_to_string(&path).unwrap()).unwrap();
    (path, spec)
}

fn report(scene: &Scene) -> serde_json::Value {
    common::report_json(scene)
}

#[test]
fn a_spec_built_in_memory_sweeps_as_its_file_does() {
    let (path, spec) = pick_place();
    let from_file = Scene::load(&path).unwrap();
    let built = Scene::build(&spec, &path).unwrap();
    assert_eq!(report(&built), report(&from_file));
    // the spec changed in memory: the far wall moved away, the side grasps now pass it
    let mut moved = spec.clone();
    let far = moved
        .obstacles
        .iter_mut()
        .find(|o| o.name == "wall-far")
        .unwrap();
    far.box_.as_mut().unwrap().centre[0] += 1.0;
    let r = report(&Scene::build(&moved, &path).unwrap());
    assert_ne!(r["grasps"], report(&from_file)["grasps"]);
    // one more obstacle, added as a struct
    let mut more = spec.clone();
    more.obstacles.push(ObstacleSpec {
        name: "post".into(),
        box_: Some(BoxSpec {
            centre: [0.45, 0.0, 0.9],
            size: [0.1, 0.1, 0.1],
            rpy: [0.0; 3],
            quat: None,
        }),
        ..ObstacleSpec::default()
    });
    let s = Scene::build(&more, &path).unwrap();
    assert_eq!(s.obstacles.len(), from_file.obstacles.len() + 1);
}

#[test]
fn a_spec_a_file_could_not_hold_is_refused_by_key() {
    let (path, mut spec) = pick_place();
    spec.obstacles[0].box_.as_mut().unwrap().size = [0.05, -0.2, 0.5];
    let e = Scene::build(&spec, &path).unwrap_err().to_string();
    assert!(e.contains("obstacles[0]") && e.contains("box.size"), "{e}");
    let (path, mut spec) = pick_place();
    spec.trajectory.samples = Some(1);
    let e = Scene::build(&spec, &path).unwrap_err().to_string();
    assert!(e.contains("trajectory.samples"), "{e}");
}

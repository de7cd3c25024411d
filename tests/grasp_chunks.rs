//! A chunk of a scene's grasps (`Scene::select_grasps`, `SweepReport::renumber_from`,
//! what `pg.sweep(grasps=...)` and Ray's chunked sweeps run) reports each grasp as the
//! whole scene's sweep does, numbered as in the whole scene.

use std::path::PathBuf;

use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

fn pick_place() -> Scene {
    Scene::load(&PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes/pick_place.toml"))
        .unwrap()
}

#[test]
fn a_chunk_reports_its_grasps_as_the_whole_sweep_does() {
    let opts = SweepOptions {
        emit_joints: true,
        ..Default::default()
    };
    let whole = sweep::run(&pick_place(), &mut ReferenceBackend::new(), &opts).unwrap();
    let mut part_scene = pick_place();
    part_scene.select_grasps(2, 5).unwrap();
    let mut part = sweep::run(&part_scene, &mut ReferenceBackend::new(), &opts).unwrap();
    assert_ne!(
        part.grasps,
        whole.grasps[2..5],
        "numbered from the chunk before renumbering"
    );
    part.renumber_from(2);
    assert_eq!(part.grasps, whole.grasps[2..5]);
    let in_chunk: Vec<usize> = whole
        .ranking
        .iter()
        .copied()
        .filter(|i| (2..5).contains(i))
        .collect();
    assert_eq!(part.ranking, in_chunk);
    assert_eq!(part.best, in_chunk.first().copied());
}

#[test]
fn a_chunk_past_the_end_is_a_clear_error() {
    let mut s = pick_place();
    let e = s.select_grasps(4, 9).unwrap_err().to_string();
    assert!(
        e.contains("grasps 4..9") && e.contains("the scene has 6"),
        "{e}"
    );
    assert!(s.select_grasps(3, 2).is_err());
    assert_eq!(s.grasps.len(), 6, "nothing lost");
}

//! A one-shot sweep on the fast CPU backend scores each group of grasps right after
//! its IK (no batch of every row's poses). It must give what packing the batch, then
//! scoring it with the same backend gives, bit for bit: on scenes with unreachable
//! grasps between reachable ones, hands blocked at the grasp, allowed contacts,
//! approach and retreat, IK branches or one (whose rows the IK itself captures), and a
//! resampled trajectory.

mod common;

use std::path::PathBuf;

use common::isas;

use postgrasp::cost::CostBackend;
use postgrasp::cost::cpu::CpuBackend;
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, Scoring, SweepOptions, SweepReport};

fn dir() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
}

/// In groups however few the grasps (the example scenes have few).
fn opts() -> SweepOptions {
    SweepOptions {
        profile: true,
        emit_joints: true,
        scoring: Scoring::InGroups,
        ..Default::default()
    }
}

/// The report without its timing, as JSON (every number, verdict and reason).
fn results(r: &SweepReport) -> serde_json::Value {
    let mut v = serde_json::to_value(r).unwrap();
    v.as_object_mut().unwrap().remove("timing");
    v
}

/// Packed as a batch, then scored by `backend` against `planes`.
fn as_a_batch(
    scene: &Scene,
    backend: &mut dyn CostBackend,
    planes: &[Vec<[f64; 4]>],
) -> SweepReport {
    let prepared = sweep::prepare(scene, &opts()).unwrap();
    sweep::score(scene, &prepared, backend, planes, &opts()).unwrap()
}

fn planes_of(scene: &Scene) -> Vec<Vec<[f64; 4]>> {
    scene.obstacles.iter().map(|o| o.planes.clone()).collect()
}

/// The scene text with `branches = N` (under `[ik]`) set to `n`.
fn with_branches(text: &str, n: usize) -> String {
    let lines: Vec<String> = text
        .lines()
        .map(|l| {
            if l.trim_start().starts_with("branches") {
                format!("branches = {n}")
            } else {
                l.to_string()
            }
        })
        .collect();
    lines.join("\n")
}

#[test]
fn scored_in_groups_equals_scored_as_a_batch() {
    // can_slot: 200 synthesised grasps, 54 lost to IK or the hand between the others,
    // and resampled; shelf_mesh: unreachable grasps; table_mount: approach and retreat
    for name in [
        "can_slot.toml",
        "shelf_mesh.toml",
        "pick_place.toml",
        "table_mount.toml",
        "planar_fig3.toml",
        "workcell_urdf.toml",
    ] {
        let p = dir().join(name);
        let text = std::fs::read_to_string(&p).unwrap();
        let one = with_branches(&text, 1);
        for (what, text) in [("as given", text.clone()), ("one branch", one)] {
            let scene = Scene::from_toml(&text, &p).unwrap();
            let planes = planes_of(&scene);
            for isa in isas() {
                let mut backend = CpuBackend::with_isa(isa);
                assert_eq!(backend.scores_in_groups(), Some(backend.isa()));
                let in_groups = sweep::run(&scene, &mut backend, &opts()).unwrap();
                let batch = as_a_batch(&scene, &mut CpuBackend::with_isa(isa), &planes);
                assert!(
                    in_groups.grasps.iter().any(|g| g.feasible),
                    "{name}: nothing feasible to compare"
                );
                assert_eq!(
                    results(&in_groups),
                    results(&batch),
                    "{name} {what} {isa:?}"
                );
            }
        }
    }
}

#[test]
fn the_comparison_rejects_a_batch_scored_against_moved_obstacles() {
    // the same equality, against a batch scored with every obstacle 2 mm lower: it
    // must see the difference, or it could not see a wrong score in groups
    let scene = Scene::load(&dir().join("pick_place.toml")).unwrap();
    let in_groups = sweep::run(&scene, &mut CpuBackend::new(), &opts()).unwrap();
    let moved: Vec<Vec<[f64; 4]>> = planes_of(&scene)
        .into_iter()
        .map(|ps| {
            ps.into_iter()
                .map(|p| [p[0], p[1], p[2], p[3] - 0.002 * p[2]])
                .collect()
        })
        .collect();
    let batch = as_a_batch(&scene, &mut CpuBackend::new(), &moved);
    assert_ne!(results(&in_groups), results(&batch));
}

#[test]
fn a_resampled_sweep_in_groups_equals_one_as_a_batch() {
    // a thin sheet far away makes the smallest obstacle dimension 1 cm: 40 samples
    // break the sampling rule and the trajectory is resampled, so the first pass's
    // scores are dropped and the second pass scored in its groups
    let p = dir().join("planar_fig3.toml");
    let text = std::fs::read_to_string(&p)
        .unwrap()
        .replace("samples = 100", "samples = 40")
        + "\n[[obstacles]]\nname = \"sheet\"\nbox = { centre = [-1.5, -1.5, 0.0], size = [0.01, 0.5, 0.5] }\n[sampling]\nresample = true\n";
    let scene = Scene::from_toml(&text, &p).unwrap();
    let in_groups = sweep::run(&scene, &mut CpuBackend::new(), &opts()).unwrap();
    assert!(in_groups.samples > 40, "{}", in_groups.samples);
    assert!(in_groups.warnings[0].contains("resampled 40 ->"));
    let batch = as_a_batch(&scene, &mut CpuBackend::new(), &planes_of(&scene));
    assert_eq!(results(&in_groups), results(&batch));
}

#[test]
fn a_sweep_in_groups_reports_every_stage() {
    let scene = Scene::load(&dir().join("pick_place.toml")).unwrap();
    let r = sweep::run(&scene, &mut CpuBackend::new(), &opts()).unwrap();
    let t = &r.timing;
    let keys: Vec<&str> = t.keys().map(|k| k.as_str()).collect();
    assert_eq!(keys, ["ik", "pack", "cost", "narrow", "rank", "total"]);
    assert!(t["ik"] > 0.0 && t["cost"] > 0.0, "{t:?}");
    let stages: f64 = ["ik", "pack", "cost", "narrow", "rank"]
        .iter()
        .map(|k| t[*k])
        .sum();
    assert!(stages <= t["total"] * 1.001 + 1e-6, "{t:?}");
}

#[test]
fn the_reference_backend_is_scored_as_a_batch() {
    // the reference backend keeps the batch path: its report equals prepare + score
    let scene = Scene::load(&dir().join("peg_push.toml")).unwrap();
    assert_eq!(ReferenceBackend::new().scores_in_groups(), None);
    let a = sweep::run(&scene, &mut ReferenceBackend::new(), &opts()).unwrap();
    let b = as_a_batch(&scene, &mut ReferenceBackend::new(), &planes_of(&scene));
    assert_eq!(results(&a), results(&b));
}

#[test]
fn a_sweep_in_groups_needs_no_batch_in_its_memory_budget() {
    // can_slot: 200 grasps x 4 branches, resampled 100 -> 199 samples; the batch's
    // poses and kept values alone are tens of MB, a group per thread a few MB
    let scene = Scene::load(&dir().join("can_slot.toml")).unwrap();
    let roomy = sweep::run(&scene, &mut CpuBackend::new(), &opts()).unwrap();
    assert!(roomy.samples > scene.trajectory.len(), "{}", roomy.samples);
    let batch = scene
        .memory_estimate(&opts(), scene.trajectory.len())
        .total_bytes;
    let groups = scene
        .memory_estimate_in_groups(&opts(), roomy.samples)
        .total_bytes;
    assert!(groups < 0.5 * batch, "{groups} vs {batch}");
    let tight = SweepOptions {
        max_memory: Some(((groups + batch) / 2.0) as u64),
        ..opts()
    };
    // packed as a batch it is refused before IK, naming the budget ...
    let err = sweep::prepare(&scene, &tight).err().expect("refused");
    assert!(err.to_string().contains("memory budget"), "{err}");
    // ... scored in groups it runs (resampled too), to the same results
    let r = sweep::run(&scene, &mut CpuBackend::new(), &tight).unwrap();
    assert_eq!(results(&r), results(&roomy));
    // left to choose, a sweep whose batch would not fit is scored in groups, however
    // many threads there are; told to pack a batch, it is refused
    let auto = SweepOptions {
        scoring: Scoring::Auto,
        ..tight.clone()
    };
    assert!(sweep::scores_in_groups(&scene, &auto));
    let r = sweep::run(&scene, &mut CpuBackend::new(), &auto).unwrap();
    assert_eq!(results(&r), results(&roomy));
    let batch_only = SweepOptions {
        scoring: Scoring::Batch,
        ..tight
    };
    assert!(!sweep::scores_in_groups(&scene, &batch_only));
    let Err(err) = sweep::run(&scene, &mut CpuBackend::new(), &batch_only) else {
        panic!("a batch over the budget was not refused");
    };
    assert!(err.to_string().contains("memory budget"), "{err}");
}

#[test]
fn a_few_grasps_on_many_threads_are_scored_as_a_batch() {
    // six grasps are one group: by default they are scored as a batch, whose kernel
    // and narrow phase spread over every thread; the report is the same either way
    let scene = Scene::load(&dir().join("pick_place.toml")).unwrap();
    let auto = SweepOptions {
        scoring: Scoring::Auto,
        ..opts()
    };
    assert!(!sweep::scores_in_groups(&scene, &auto));
    assert!(sweep::scores_in_groups(&scene, &opts()));
    let a = sweep::run(&scene, &mut CpuBackend::new(), &auto).unwrap();
    let g = sweep::run(&scene, &mut CpuBackend::new(), &opts()).unwrap();
    assert_eq!(results(&a), results(&g));
}

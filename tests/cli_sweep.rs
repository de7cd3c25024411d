//! `postgrasp sweep` and `postgrasp check` as a script would use them.

mod common;
use common::run_cli as run;

#[test]
fn sweep_prints_a_ranked_table_with_the_best_marked() {
    let (rc, out, err) = run(&["sweep", "assets/scenes/planar_fig3.toml"]);
    assert_eq!(rc, 0, "{err}");
    // one numbering: the default name edge-9, the table's grasp column, the best line
    assert!(out.contains("best: grasp 9 'edge-9'"), "{out}");
    let star = out.lines().find(|l| l.starts_with('*')).unwrap();
    assert!(star.contains("edge-9"));
    let cols: Vec<&str> = star.split_whitespace().collect();
    assert_eq!(cols[2], "9", "{star}");
    let (_, top, _) = run(&["sweep", "assets/scenes/planar_fig3.toml", "--top", "3"]);
    assert!(top.contains("6 more feasible grasps"), "{top}");
}

#[test]
fn sweep_json_to_stdout_and_csv_to_a_file() {
    let dir = std::env::temp_dir().join(format!("postgrasp-cli-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("out.csv");
    let (rc, out, err) = run(&[
        "sweep",
        "assets/scenes/pick_place.toml",
        "--json",
        "-",
        "--csv",
        csv.to_str().unwrap(),
        "--emit-joints",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).expect("stdout is only JSON");
    // grasps are numbered from 1 in JSON as in the table: grasp n is grasps[n - 1]
    let best = v["best"].as_u64().unwrap() as usize;
    assert!(best >= 5, "{best}");
    assert_eq!(v["grasps"][best - 1]["index"].as_u64(), Some(best as u64));
    assert!(
        v["grasps"][best - 1]["name"]
            .as_str()
            .unwrap()
            .starts_with(&best.to_string())
    );
    assert_eq!(v["ranking"][0].as_u64(), Some(best as u64));
    assert_eq!(v["grasps"][0]["index"], 1);
    assert_eq!(v["grasps"].as_array().unwrap().len(), 6);
    assert!(v["grasps"][0]["joints"].is_array());
    for phase in ["parse", "ik", "pack", "cost", "rank", "total"] {
        assert!(v["timing"][phase].as_f64().is_some(), "{phase}");
    }
    let text = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(text.lines().count(), 7);
    assert!(text.starts_with("grasp,name,rank,cost,mean_cost"));
    assert!(
        text.lines()
            .nth(best)
            .unwrap()
            .starts_with(&format!("{best},"))
    );
    // --quiet alone still says which grasp is best
    let (rc, out, _) = run(&["sweep", "assets/scenes/pick_place.toml", "--quiet"]);
    assert_eq!(rc, 0);
    assert_eq!(out.lines().count(), 1, "{out}");
    assert!(out.starts_with(&format!("best: grasp {best} ")), "{out}");
}

#[test]
fn check_validates_without_running() {
    let (rc, out, _) = run(&["check", "assets/scenes/peg_push.toml", "--json"]);
    assert_eq!(rc, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["grasps"], 2);
    assert_eq!(v["samples"], 100);
    let dir = std::env::temp_dir().join(format!("postgrasp-check-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let bad = dir.join("bad.toml");
    std::fs::write(
        &bad,
        "[robot]\nurdf = \"nothing.urdf\"\nbase = \"a\"\ntip = \"b\"\n[trajectory]\nposes = []\n",
    )
    .unwrap();
    let (rc, out, err) = run(&["check", bad.to_str().unwrap()]);
    assert_ne!(rc, 0);
    assert!(out.is_empty());
    assert!(
        err.contains("bad.toml") && err.contains("robot.urdf"),
        "{err}"
    );
    // a failed sweep writes nothing
    let json = dir.join("never.json");
    let (rc, _, _) = run(&[
        "sweep",
        bad.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    assert_ne!(rc, 0);
    assert!(!json.exists());
    let (rc, _, err) = run(&[
        "sweep",
        "assets/scenes/peg_push.toml",
        "--backend",
        "abacus",
    ]);
    assert_ne!(rc, 0);
    assert!(err.contains("abacus"));
}

#[test]
fn a_first_run_says_it_fitted_spheres_and_a_second_does_not() {
    let dir = std::env::temp_dir().join(format!("postgrasp-first-run-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    // a tolerance no other test uses: these fits are in no cache yet
    let text = format!(
        "[robot]\nurdf = \"{}\"\nbase = \"panda_link0\"\ntip = \"panda_hand_tcp\"\n\n[body_points]\ntolerance = 0.0437\n\n[trajectory]\nposes = [{{ xyz = [0.4, 0.0, 0.4] }}, {{ xyz = [0.4, 0.0, 0.41] }}]\n\n[[grasps]]\npose = {{ xyz = [0, 0, 0] }}\n",
        root.join("assets/robots/panda/panda.urdf").display()
    );
    let scene = dir.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let check = || {
        std::process::Command::new(env!("CARGO_BIN_EXE_postgrasp"))
            .arg("check")
            .arg(&scene)
            .env("POSTGRASP_CACHE_DIR", dir.join("cache"))
            .output()
            .unwrap()
    };
    let first = check();
    assert!(first.status.success());
    let err = String::from_utf8_lossy(&first.stderr);
    assert!(
        err.contains("note: fitted spheres to") && err.contains("a first run on these meshes"),
        "{err}"
    );
    let second = check();
    let err = String::from_utf8_lossy(&second.stderr);
    assert!(!err.contains("fitted spheres"), "{err}");
    let _ = std::fs::remove_dir_all(&dir);
}

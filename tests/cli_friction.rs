//! What a new user meets (issue 10's friction list), each where a test can see it.

mod common;
use common::run_cli as run;

fn temp(tag: &str) -> std::path::PathBuf {
    let d = std::env::temp_dir().join(format!("pg-friction-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// A small scene carried past a box, with `samples` samples and the `[sampling]` table.
fn sampling_scene(d: &std::path::Path, samples: usize, box_size: f64, resample: bool) -> String {
    let text = format!(
        r#"[robot]
urdf = "{}/assets/robots/panda/panda.urdf"
base = "panda_link0"
tip = "panda_hand_tcp"

[body_points]
rule = "paper"
radius = "collision"

[trajectory]
waypoints = [ {{ xyz = [0.45, -0.2, 0.3] }}, {{ xyz = [0.45, 0.2, 0.3] }} ]
samples = {samples}

[[grasps]]
name = "top"
pose = {{ xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }}

[[obstacles]]
name = "post"
box = {{ centre = [0.2, 0.5, 0.2], size = [{box_size}, {box_size}, 0.3] }}

[sampling]
resample = {resample}
"#,
        env!("CARGO_MANIFEST_DIR")
    );
    let p = d.join(format!("s{samples}-{box_size}-{resample}.toml"));
    std::fs::write(&p, text).unwrap();
    p.display().to_string()
}

#[test]
fn auto_never_picks_a_software_adapter_but_gpu_can_be_asked_for_one() {
    let list = postgrasp::cost::gpu::list_adapters();
    let hardware = list.iter().find(|a| a.device_type != "Cpu");
    let (rc, out, err) = run(&["sweep", "assets/scenes/pick_place.toml", "--json", "-"]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let backend = v["backend"].as_str().unwrap();
    match hardware {
        // a real GPU: auto takes it
        Some(a) => assert!(backend.contains(&a.name), "{backend}"),
        // only software adapters (lavapipe, llvmpipe) or none: auto takes the CPU
        None => {
            assert!(backend.starts_with("cpu"), "{backend}");
            assert!(err.contains("using the CPU backend"), "{err}");
        }
    }
    assert!(!err.contains("XDG_RUNTIME_DIR"), "{err}");
    if list.is_empty() {
        return;
    }
    // by index, and by name@backend: two adapters of one name stay apart
    for (i, a) in list.iter().enumerate() {
        let idx = i.to_string();
        let (rc, out, err) = run(&[
            "sweep",
            "assets/scenes/pick_place.toml",
            "--backend",
            "gpu",
            "--adapter",
            &idx,
            "--json",
            "-",
        ]);
        assert_eq!(rc, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        let b = v["backend"].as_str().unwrap();
        assert!(
            b.contains(&a.name) && b.contains(&a.backend),
            "{b} vs {a:?}"
        );
        let sel = format!("{}@{}", a.name, a.backend.to_lowercase());
        let (rc, out, err) = run(&[
            "sweep",
            "assets/scenes/pick_place.toml",
            "--backend",
            "gpu",
            "--adapter",
            &sel,
            "--json",
            "-",
        ]);
        assert_eq!(rc, 0, "{err}");
        let w: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(w["backend"], v["backend"]);
    }
}

#[test]
fn sampling_warnings_say_what_was_done_and_why_it_stopped() {
    let d = temp("sampling");
    // 0.4 m in 9 samples past a 0.05 m post: 2x; without resample: a suggestion
    let (rc, _, err) = run(&[
        "sweep",
        &sampling_scene(&d, 9, 0.05, false),
        "--backend",
        "cpu",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(err.contains("or [sampling] resample = true"), "{err}");
    // with resample: done, and said so; no suggestion to set what is set
    let (rc, _, err) = run(&[
        "sweep",
        &sampling_scene(&d, 9, 0.05, true),
        "--backend",
        "cpu",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(err.contains("resampled 9 -> 17 samples"), "{err}");
    assert!(!err.contains("or [sampling] resample = true"), "{err}");
    // past the cap of 16x: not resampled, and why
    let (rc, _, err) = run(&[
        "sweep",
        &sampling_scene(&d, 9, 0.002, true),
        "--backend",
        "cpu",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(err.contains("past the cap of 16x"), "{err}");
    assert!(!err.contains("or [sampling] resample = true"), "{err}");
}

#[test]
fn mean_cost_compares_runs_sampled_differently_and_no_timing_diffs_clean() {
    let d = temp("mean");
    let (a, b) = (
        sampling_scene(&d, 100, 0.05, false),
        sampling_scene(&d, 199, 0.05, false),
    );
    let json = |p: &str| -> serde_json::Value {
        let (rc, out, err) = run(&["sweep", p, "--backend", "cpu", "--json", "-", "--no-timing"]);
        assert_eq!(rc, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    let (va, vb) = (json(&a), json(&b));
    let g = |v: &serde_json::Value, k: &str| v["grasps"][0][k].as_f64().unwrap();
    assert!((g(&va, "mean_cost") - g(&va, "cost") / 100.0).abs() < 1e-9 * g(&va, "cost"));
    // J nearly doubles with twice the samples; the mean stays within a few per cent
    assert!(g(&vb, "cost") > 1.8 * g(&va, "cost"));
    assert!((g(&vb, "mean_cost") / g(&va, "mean_cost") - 1.0).abs() < 0.05);
    // --no-timing: two runs are byte-identical
    let (_, o1, _) = run(&[
        "sweep",
        &a,
        "--backend",
        "cpu",
        "--json",
        "-",
        "--no-timing",
    ]);
    let (_, o2, _) = run(&[
        "sweep",
        &a,
        "--backend",
        "cpu",
        "--json",
        "-",
        "--no-timing",
    ]);
    assert_eq!(o1, o2);
    assert_eq!(va["timing"], serde_json::json!({}));
    // and the table explains J
    let (_, table, _) = run(&["sweep", &a, "--backend", "cpu"]);
    assert!(table.contains("J/sample") && table.contains("grows with the number of samples"));
}

#[test]
fn dash_means_stdout_for_csv_and_live_out() {
    let (rc, out, err) = run(&[
        "sweep",
        "assets/scenes/pick_place.toml",
        "--backend",
        "cpu",
        "--csv",
        "-",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(out.starts_with("grasp,name,rank,cost"), "{out}");
    assert_eq!(out.lines().count(), 7);
    assert!(
        !std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("-")
            .exists()
    );
    let (rc, out, err) = run(&[
        "live",
        "assets/scenes/fig7_live.toml",
        "--track",
        "assets/scenes/fig7_track.csv",
        "--backend",
        "cpu",
        "--out",
        "-",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(out.starts_with("t,best,best_name,"), "{out}");
}

#[test]
fn live_json_reports_latency_in_seconds_like_its_lines() {
    let (rc, out, err) = run(&[
        "live",
        "assets/scenes/fig7_live.toml",
        "--track",
        "assets/scenes/fig7_track.csv",
        "--backend",
        "cpu",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v.get("latency_ms").is_none());
    let mean = v["latency_s"]["mean"].as_f64().unwrap();
    assert!(mean > 0.0 && mean < 1.0, "{mean}");
    assert!(v["frames"][0]["latency_s"].as_f64().is_some());
    // the best of every frame is a grasp number, from 1
    let best = v["frames"][0]["best"].as_u64().unwrap() as usize;
    assert!((1..=6).contains(&best));
    assert_eq!(
        v["frames"][0]["best_name"],
        v["grasps"][best - 1],
        "best is numbered as the grasps are"
    );
}

#[test]
fn bench_ik_runs_outside_the_repository_and_bench_help_lists_cost() {
    let d = temp("bench");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args([
            "bench",
            "ik",
            "--samples",
            "20",
            "--trajectories",
            "2",
            "--json",
        ])
        .current_dir(&d)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let (_, help, _) = run(&["bench", "--help"]);
    assert!(
        help.contains("cost") && help.contains("ik") && help.contains("pipeline"),
        "{help}"
    );
}

#[test]
fn every_picture_uses_one_verdict_colour_code() {
    let d = temp("colours");
    let (rc, _, err) = run(&[
        "sweep",
        "assets/scenes/pick_place.toml",
        "--backend",
        "cpu",
        "--plot",
        d.to_str().unwrap(),
        "--quiet",
    ]);
    assert_eq!(rc, 0, "{err}");
    let svg = std::fs::read_to_string(d.join("cost_profiles.svg"))
        .unwrap()
        .to_uppercase();
    // the best (free) grasp's curve is the first green, the colliding ones red
    assert!(
        svg.contains("#006D2C"),
        "no green curve for the free best grasp"
    );
    assert!(
        ["#A50F15", "#DE2D26", "#FB6A4A"]
            .iter()
            .any(|c| svg.contains(c)),
        "no red curve for the colliding grasps"
    );
    assert!(!svg.contains("#D7301F") || svg.contains("COLLIDES"));
    let bars = std::fs::read_to_string(d.join("cost_per_grasp.svg")).unwrap();
    for name in ["1-side-x", "4-tilted", "6-top-y"] {
        assert!(bars.contains(name), "the bar chart names {name}");
    }
    // no temporary picture left beside them
    for e in std::fs::read_dir(&d).unwrap().flatten() {
        let n = e.file_name().to_string_lossy().into_owned();
        assert!(!n.starts_with('.'), "left behind: {n}");
    }
}

#[test]
fn isa_picks_the_kernel_path_and_names_it_or_says_what_the_cpu_lacks() {
    use postgrasp::cost::cpu::Isa;
    for isa in Isa::all() {
        let name = if isa == Isa::Portable {
            "scalar"
        } else {
            isa.label()
        };
        let args = [
            "--isa", name, "bench", "cost", "--sizes", "3", "--steps", "4", "--no-gpu", "--json",
        ];
        let (code, out, err) = run(&args);
        if !isa.available() {
            assert_eq!(code, 2, "{out}");
            assert!(err.contains("does not have it"), "{err}");
            continue;
        }
        assert_eq!(code, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["isa"]["used"], isa.label(), "{out}");
        let backend = v["rows"][0]["backend"]
            .as_str()
            .unwrap_or_default()
            .to_string();
        assert!(backend.contains(isa.label()), "{backend}");
    }
    let (code, _, err) = run(&["--isa", "sse9", "bench", "cost", "--no-gpu"]);
    assert_eq!(code, 2);
    assert!(
        err.contains("--isa") && err.contains("'sse9'") && err.contains("avx2"),
        "{err}"
    );
}

#[test]
fn a_tip_nobody_named_is_said_to_be_the_default_tcp() {
    let (code, _, err) = run(&[
        "grasps",
        "assets/objects/can.obj",
        "--robot",
        "assets/robots/linkage_2f/linkage_2f.urdf",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("'panda_hand_tcp'")
            && err.contains("default --tcp")
            && err.contains("gripper_tcp"),
        "{err}"
    );
    // named, it is the user's own: no word of a default
    let (code, _, err) = run(&[
        "grasps",
        "assets/objects/can.obj",
        "--robot",
        "assets/robots/linkage_2f/linkage_2f.urdf",
        "--tcp",
        "nope",
    ]);
    assert_eq!(code, 2);
    assert!(
        err.contains("'nope'") && !err.contains("default --tcp"),
        "{err}"
    );
}

//! `postgrasp ik` and `postgrasp bench ik` as a script would use them.

mod common;
use common::run_cli as run;

const PANDA: [&str; 6] = [
    "--urdf",
    "assets/robots/panda/panda.urdf",
    "--base",
    "panda_link0",
    "--tip",
    "panda_hand_tcp",
];

#[test]
fn json_solution_round_trips_through_fk() {
    let mut a = vec!["ik"];
    a.extend(PANDA);
    a.extend(["--pose", "0.45,-0.1,0.4,1,0,0,0", "--json"]);
    let (rc, out, err) = run(&a);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    for k in [
        "converged",
        "q",
        "position_error",
        "rotation_error",
        "iterations",
        "restarts",
    ] {
        assert!(v.get(k).is_some(), "{k}");
    }
    assert_eq!(v["converged"], true);
    // the document is the library's IkResult, field for field
    let r: postgrasp::ik::IkResult = serde_json::from_value(v.clone()).unwrap();
    assert_eq!(serde_json::to_value(&r).unwrap(), v);
    assert!(v.get("at_limit").is_some() && v.get("out_of_reach").is_some());
    let q: Vec<String> = v["q"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.to_string())
        .collect();
    let qs = q.join(",");
    let mut f = vec!["fk"];
    f.extend(PANDA);
    f.extend(["--q", qs.as_str(), "--json"]);
    let (rc, out, _) = run(&f);
    assert_eq!(rc, 0);
    let m: serde_json::Value = serde_json::from_str(&out).unwrap();
    let x = m["matrix"][0][3].as_f64().unwrap();
    let z = m["matrix"][2][3].as_f64().unwrap();
    assert!((x - 0.45).abs() < 1e-6 && (z - 0.4).abs() < 1e-6);
}

#[test]
fn unreachable_exits_zero_with_converged_false() {
    let mut a = vec!["ik"];
    a.extend(PANDA);
    a.extend(["--pose", "3,0,0.4,0,0,0,1", "--restarts", "3", "--json"]);
    let (rc, out, _) = run(&a);
    assert_eq!(rc, 0);
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["converged"], false);
}

#[test]
fn bad_input_is_named() {
    let cases: [(&[&str], &str); 5] = [
        (&["--pose", "0.4,0,0.4,1,0,0"], "expected 7 numbers"),
        (&["--pose", "0.4,0,0.4,0,0,0,0"], "zero length"),
        (&["--pose", "0.4,0,q,1,0,0,0"], "'q'"),
        (&["--pose", "0.4,0,0.4,1,0,0,0", "--seed", "0,0"], "--seed"),
        (
            &["--pose", "0.4,0,0.4,1,0,0,0", "--mode", "sideways"],
            "sideways",
        ),
    ];
    for (extra, needle) in cases {
        let mut a = vec!["ik"];
        a.extend(PANDA);
        a.extend_from_slice(extra);
        let (rc, out, err) = run(&a);
        assert_ne!(rc, 0, "{a:?}");
        assert!(out.is_empty());
        assert!(err.contains(needle), "{a:?}: {err}");
    }
}

#[test]
fn planar_ik_with_negative_seed() {
    let (rc, out, err) = run(&[
        "ik",
        "--urdf",
        "assets/robots/planar3/planar3.urdf",
        "--base",
        "base",
        "--tip",
        "tool",
        "--pose",
        "-0.5,0.6,0,0,0,0.3826834,0.9238795",
        "--mode",
        "planar",
        "--seed",
        "-0.1,0.2,0.1",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["converged"], true);
}

#[test]
fn bench_ik_json_small() {
    let (rc, out, err) = run(&[
        "bench",
        "ik",
        "--samples",
        "50",
        "--trajectories",
        "5",
        "--json",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert!(v["cold_success_percent"].as_f64().unwrap() > 90.0);
    assert!(v["ik_samples_per_s_all_cores"].as_f64().unwrap() > 0.0);
}

#[test]
fn bench_pipeline_json_small() {
    let (rc, out, err) = run(&[
        "bench",
        "--grasps",
        "40",
        "--steps",
        "20",
        "--boxes",
        "3",
        "--json",
        "--no-scaling",
    ]);
    assert_eq!(rc, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    assert_eq!(v["grasps"], 40);
    assert!(v["feasible"].as_u64().unwrap() >= 30);
    for phase in ["parse", "ik", "pack"] {
        assert!(v["shared"][phase].as_f64().is_some(), "{phase}");
    }
    let backends = v["backends"].as_array().unwrap();
    assert!(!backends.is_empty());
    assert!(backends[0]["backend"].as_str().unwrap().starts_with("cpu"));
    for k in [
        "upload_s",
        "kernel_s",
        "readback_s",
        "rank_s",
        "end_to_end_s",
        "grasps_per_s",
        "plane_evaluations_per_s",
        "rescore_kernel_s",
        "rescore_plane_evaluations_per_s",
        "live_hz",
    ] {
        assert!(backends[0][k].as_f64().is_some(), "{k}");
    }
    assert!(v["machine"].as_str().unwrap().contains("threads"));
    // the machine's limits, measured: plausible for any CPU (a loop the optimiser
    // folded away would claim petaflops)
    let l = &v["limits"];
    assert_eq!(l["measured"], true);
    let peak = l["fma_peak_gflops"].as_f64().unwrap();
    assert!(peak > 0.5 && peak < 1e5, "FMA peak {peak} GFLOP/s");
    let bw = l["read_gb_per_s"].as_f64().unwrap();
    assert!(bw > 0.05 && bw < 1e4, "read bandwidth {bw} GB/s");
    assert!(v["pose_bytes"].as_u64().unwrap() > 0);
}

#[test]
fn bench_pipeline_takes_the_machine_limits_when_told() {
    let (rc, out, err) = run(&[
        "bench",
        "--grasps",
        "20",
        "--steps",
        "10",
        "--boxes",
        "1",
        "--no-scaling",
        "--peak-gflops",
        "414",
        "--bandwidth",
        "25",
    ]);
    assert_eq!(rc, 0, "{err}");
    assert!(
        out.contains("machine limits (as told): f32 FMA peak 414 GFLOP/s, memory read 25.0 GB/s"),
        "{out}"
    );
    assert!(out.contains("a plain kernel at the FMA peak: "), "{out}");
    for what in ["scored once", "re-scored"] {
        assert!(out.contains(&format!("{what} (from ")), "{out}");
    }
}

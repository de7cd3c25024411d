//! `postgrasp fk` as a script would use it.

mod common;
use common::run_cli as run;

const P3: &str = "assets/robots/planar3/planar3.urdf";

#[test]
fn json_has_tip_matrix_and_frames_and_accepts_negative_lists() {
    for q in [
        ["--q", "-0.5,1.2,0"].as_slice(),
        ["--q=-0.5,1.2,0"].as_slice(),
    ] {
        let mut args = vec![
            "fk", "--urdf", P3, "--base", "base", "--tip", "tool", "--json",
        ];
        args.extend_from_slice(q);
        let (rc, out, err) = run(&args);
        assert_eq!(rc, 0, "{err}");
        let v: serde_json::Value = serde_json::from_str(&out).unwrap();
        assert_eq!(v["tip"], "tool");
        let m = v["matrix"].as_array().unwrap();
        assert_eq!(m.len(), 4);
        let (a1, a2) = (-0.5f64, 0.7f64);
        let x = 0.5 * a1.cos() + 0.4 * a2.cos() + 0.2 * a2.cos();
        assert!((m[0][3].as_f64().unwrap() - x).abs() < 1e-12);
        let frames = v["frames"].as_object().unwrap();
        let names: Vec<&String> = frames.keys().collect();
        assert_eq!(
            names,
            ["base", "link1", "link2", "link3", "tool"],
            "chain order"
        );
    }
}

#[test]
fn text_output_and_all_frames() {
    let (rc, out, _) = run(&[
        "fk", "--urdf", P3, "--base", "base", "--tip", "tool", "--q", "0,0,0", "--all",
    ]);
    assert_eq!(rc, 0);
    for n in ["base", "link1", "link2", "link3", "tool"] {
        assert!(out.lines().any(|l| l == n), "{n} in\n{out}");
    }
    assert!(out.contains("1.100000000"));
}

#[test]
fn bad_input_exits_non_zero_naming_it() {
    let cases: [(&[&str], &str); 4] = [
        (&["--q", "0,0"], "has 3 joints"),
        (&["--q", "0,abc,0"], "'abc'"),
        (&["--q", "0,nan,0"], "not finite"),
        (&["--q", "0,0,0", "--tip", "nolink"], "'nolink'"),
    ];
    for (extra, needle) in cases {
        let mut args = vec!["fk", "--urdf", P3, "--base", "base"];
        if !extra.contains(&"--tip") {
            args.extend(["--tip", "tool"]);
        }
        args.extend_from_slice(extra);
        let (rc, out, err) = run(&args);
        assert_ne!(rc, 0, "{args:?}");
        assert!(out.is_empty(), "nothing half-printed on stdout");
        assert!(err.contains(needle), "{args:?}: {err}");
    }
    let (rc, _, err) = run(&[
        "fk",
        "--urdf",
        "missing.urdf",
        "--base",
        "a",
        "--tip",
        "b",
        "--q",
        "0",
    ]);
    assert_ne!(rc, 0);
    assert!(err.contains("missing.urdf"));
}

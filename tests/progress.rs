//! Long work shows progress on a terminal and stays quiet otherwise: the binary run
//! under a pseudo-terminal (util-linux `script`) draws its bars on stderr; run with
//! stderr a pipe, it prints no bar, only its summary lines.

mod common;

use std::process::Command;

/// Run the binary with `args` under a pseudo-terminal: exit code and everything the
/// terminal received (stdout and stderr together), carriage returns as line breaks.
fn on_a_terminal(args: &[&str], env: &[(&str, &str)]) -> (i32, String) {
    let mut line = env!("CARGO_BIN_EXE_postgrasp").to_string();
    for a in args {
        line += &format!(" '{a}'");
    }
    let out = Command::new("script")
        .args(["-qec", &line, "/dev/null"])
        .envs(env.iter().copied())
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("util-linux `script` runs (Debian's bsdutils)");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).replace('\r', "\n"),
    )
}

#[test]
fn a_large_antipodal_synthesis_draws_its_bar_on_a_terminal_only() {
    // the JSON on stdout, so the summary goes to stderr beside any bar
    let args = [
        "grasps",
        "assets/objects/can.obj",
        "--count",
        "3000",
        "--json",
        "-",
    ];
    let (code, seen) = on_a_terminal(&args, &[]);
    assert_eq!(code, 0, "{seen}");
    assert!(
        seen.contains("antipodal grasps") && seen.contains("/3000 found"),
        "{seen}"
    );
    let (code, _, err) = common::run_cli(&args);
    assert_eq!(code, 0, "{err}");
    assert!(
        !err.contains("/3000 found"),
        "no bar without a terminal: {err}"
    );
    assert!(
        err.contains("3000 grasps of assets/objects/can.obj"),
        "the summary line: {err}"
    );
}

#[test]
fn a_large_learned_synthesis_draws_its_bar_and_a_small_one_none() {
    let base = [
        "grasps",
        "assets/objects/carton.obj",
        "--method",
        "learned",
        "--demo",
        "assets/demos/can_side.toml",
    ];
    let mut large = base.to_vec();
    large.extend(["--count", "250"]);
    let (code, seen) = on_a_terminal(&large, &[]);
    assert_eq!(code, 0, "{seen}");
    assert!(
        seen.contains("learned grasps") && seen.contains("/250 found"),
        "{seen}"
    );
    let mut small = base.to_vec();
    small.extend(["--count", "20"]);
    let (code, seen) = on_a_terminal(&small, &[]);
    assert_eq!(code, 0, "{seen}");
    assert!(
        !seen.contains("/20 found"),
        "a small synthesis draws no bar: {seen}"
    );
}

#[test]
fn a_first_run_shows_the_sphere_fit_and_the_decomposition_then_says_what_took_long() {
    let args = ["check", "assets/scenes/shelf_mesh.toml"];
    let off = [("POSTGRASP_CACHE_DIR", "off")];
    let (code, seen) = on_a_terminal(&args, &off);
    assert_eq!(code, 0, "{seen}");
    assert!(seen.contains("fitting spheres"), "{seen}");
    assert!(
        seen.contains("decomposing 'assets/scenes/env/shelf.obj'"),
        "{seen}"
    );
    let out = Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args(args)
        .env("POSTGRASP_CACHE_DIR", "off")
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{err}");
    assert!(
        !err.contains("fitting spheres") && !err.contains("decomposing"),
        "{err}"
    );
    assert!(err.contains("note: fitted spheres to"), "{err}");
    assert!(err.contains("decomposed into"), "{err}");
}

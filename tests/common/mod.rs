//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::PathBuf;

use postgrasp::robot::Chain;

/// The SIMD kernel's instruction sets this CPU has.
pub fn isas() -> Vec<postgrasp::cost::simd::Isa> {
    use postgrasp::cost::simd::Isa;
    [Isa::Avx512, Isa::Avx2, Isa::Portable]
        .into_iter()
        .filter(|i| i.available())
        .collect()
}

pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

pub fn reference(name: &str) -> serde_json::Value {
    let p = root().join("tests/reference").join(name);
    let text = std::fs::read_to_string(&p).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
    serde_json::from_str(&text).expect("reference JSON parses")
}

pub fn panda() -> Chain {
    Chain::from_urdf_file(
        &root().join("assets/robots/panda/panda.urdf"),
        "panda_link0",
        "panda_hand_tcp",
    )
    .expect("panda.urdf loads")
}

pub fn planar3() -> Chain {
    Chain::from_urdf_file(
        &root().join("assets/robots/planar3/planar3.urdf"),
        "base",
        "tool",
    )
    .expect("planar3.urdf loads")
}

pub fn f64s(v: &serde_json::Value) -> Vec<f64> {
    v.as_array()
        .expect("array")
        .iter()
        .map(|x| x.as_f64().expect("number"))
        .collect()
}

pub fn mat4(v: &serde_json::Value) -> [[f64; 4]; 4] {
    let mut m = [[0.0; 4]; 4];
    for (i, row) in v.as_array().expect("rows").iter().enumerate() {
        for (j, x) in f64s(row).into_iter().enumerate() {
            m[i][j] = x;
        }
    }
    m
}

/// Run the `postgrasp` binary from the crate root: (exit code, stdout, stderr).
pub fn run_cli(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args(args)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .output()
        .expect("binary runs");
    (
        out.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}
pub mod equivalence;

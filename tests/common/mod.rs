//! Shared helpers for the integration tests.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use postgrasp::robot::Chain;

/// The SIMD kernel's instruction sets this CPU has.
pub fn isas() -> Vec<postgrasp::cost::cpu::Isa> {
    use postgrasp::cost::cpu::Isa;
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
    run_cli_env(args, &[])
}

/// `run_cli` with environment variables set for the run.
pub fn run_cli_env(args: &[&str], env: &[(&str, &Path)]) -> (i32, String, String) {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args(args)
        .envs(env.iter().map(|(k, v)| (*k, *v)))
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

/// A GPU backend, or `None` after a loud skip message (a failure under
/// POSTGRASP_REQUIRE_GPU=1, as CI sets it).
pub fn gpu(opts: &postgrasp::cost::gpu::GpuOptions) -> Option<postgrasp::cost::gpu::GpuBackend> {
    match postgrasp::cost::gpu::GpuBackend::new(opts) {
        Ok(g) => Some(g),
        Err(e) => {
            if std::env::var("POSTGRASP_REQUIRE_GPU").is_ok_and(|v| v == "1") {
                panic!("POSTGRASP_REQUIRE_GPU=1 but no GPU backend: {e}");
            }
            eprintln!(
                "\n!!! SKIPPING GPU TEST: {e}\n!!! (set POSTGRASP_REQUIRE_GPU=1 to make this a failure)\n"
            );
            None
        }
    }
}

/// Write an OBJ of vertices and 0-based triangles.
pub fn write_obj(path: &Path, v: &[[f64; 3]], f: &[[usize; 3]]) {
    let mut s = String::new();
    for p in v {
        s += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    for t in f {
        s += &format!("f {} {} {}\n", t[0] + 1, t[1] + 1, t[2] + 1);
    }
    std::fs::write(path, s).unwrap();
}

/// A box of `size` (m) about the origin, as 8 vertices and 12 outward triangles.
pub fn box_mesh(size: [f64; 3]) -> (Vec<[f64; 3]>, Vec<[usize; 3]>) {
    let h = size.map(|s| s / 2.0);
    let mut v = Vec::new();
    for x in [-h[0], h[0]] {
        for y in [-h[1], h[1]] {
            for z in [-h[2], h[2]] {
                v.push([x, y, z]);
            }
        }
    }
    let f = vec![
        [0, 1, 3],
        [0, 3, 2],
        [4, 6, 7],
        [4, 7, 5],
        [0, 4, 5],
        [0, 5, 1],
        [2, 3, 7],
        [2, 7, 6],
        [0, 2, 6],
        [0, 6, 4],
        [1, 5, 7],
        [1, 7, 3],
    ];
    (v, f)
}

/// A box of `size` (m) about the origin as 6 planes `[n, offset]`, `n . x <= offset`.
pub fn box_planes(size: [f64; 3]) -> Vec<[f64; 4]> {
    let mut out = Vec::new();
    for a in 0..3 {
        let mut n = [0.0; 3];
        n[a] = 1.0;
        out.push([n[0], n[1], n[2], size[a] / 2.0]);
        out.push([-n[0], -n[1], -n[2], size[a] / 2.0]);
    }
    out
}

/// `.../share/example-robot-data/robots`, or `None` (the test says so and passes,
/// unless `POSTGRASP_REQUIRE_THIRD_PARTY=1`, as in CI).
pub fn example_robot_data() -> Option<PathBuf> {
    let found = std::env::var_os("EXAMPLE_ROBOT_DATA_ROBOTS")
        .map(PathBuf::from)
        .or_else(|| {
            let out = std::process::Command::new("python3")
                .args([
                    "-c",
                    "import sysconfig; print(sysconfig.get_paths()['purelib'])",
                ])
                .output()
                .ok()?;
            let purelib = String::from_utf8(out.stdout).ok()?;
            Some(Path::new(purelib.trim()).join("cmeel.prefix/share/example-robot-data/robots"))
        })
        .filter(|d| d.is_dir());
    if found.is_none() {
        assert!(
            std::env::var("POSTGRASP_REQUIRE_THIRD_PARTY").as_deref() != Ok("1"),
            "example-robot-data is not installed (python3 -m pip install example-robot-data==6.0.0)"
        );
        eprintln!("skipped: example-robot-data is not installed");
    }
    found
}

/// pybullet's data folder (`pybullet_data`: meshes, URDFs, pybullet's own Panda), or
/// `None` (the test says so and passes, unless `POSTGRASP_REQUIRE_THIRD_PARTY=1`).
pub fn pybullet_data() -> Option<PathBuf> {
    let found = std::env::var_os("PYBULLET_DATA")
        .map(PathBuf::from)
        .or_else(|| {
            let out = std::process::Command::new("python3")
                .args([
                    "-c",
                    "import pybullet_data; print(pybullet_data.getDataPath())",
                ])
                .output()
                .ok()?;
            Some(PathBuf::from(String::from_utf8(out.stdout).ok()?.trim()))
        })
        .filter(|d| d.join("franka_panda/panda.urdf").is_file());
    if found.is_none() {
        assert!(
            std::env::var("POSTGRASP_REQUIRE_THIRD_PARTY").as_deref() != Ok("1"),
            "pybullet_data is not installed (python3 -m pip install pybullet==3.2.7)"
        );
        eprintln!("skipped: pybullet_data is not installed");
    }
    found
}

/// Every file under `dir` (recursively) whose extension is `ext`, appended to `out`.
pub fn files_under(dir: &Path, ext: &str, out: &mut Vec<PathBuf>) {
    for e in std::fs::read_dir(dir).unwrap() {
        let p = e.unwrap().path();
        if p.is_dir() {
            files_under(&p, ext, out);
        } else if p.extension().is_some_and(|x| x == ext) {
            out.push(p);
        }
    }
}

/// The reference sweep of `scene` as its JSON document, timing left out: what two
/// routes to the same scene must agree on.
pub fn report_json(scene: &postgrasp::scene::Scene) -> serde_json::Value {
    let mut r = postgrasp::sweep::run(
        scene,
        &mut postgrasp::cost::reference::ReferenceBackend::new(),
        &postgrasp::sweep::SweepOptions::default(),
    )
    .unwrap();
    r.timing.clear();
    serde_json::to_value(&r).unwrap()
}

/// The hand poses (no rotation) at `origin + step . (i, j, k)` for every `(i, j, k) <
/// counts` (m), `k` varying fastest.
pub fn grid_poses(
    origin: [f64; 3],
    step: [f64; 3],
    counts: [usize; 3],
) -> Vec<postgrasp::robot::Pose> {
    let mut out = Vec::with_capacity(counts.iter().product());
    for i in 0..counts[0] {
        for j in 0..counts[1] {
            for k in 0..counts[2] {
                let at = [i, j, k].map(|n| n as f64);
                out.push(postgrasp::robot::Pose::from_parts(
                    nalgebra::Translation3::new(
                        origin[0] + step[0] * at[0],
                        origin[1] + step[1] * at[1],
                        origin[2] + step[2] * at[2],
                    ),
                    nalgebra::Rotation3::identity(),
                ));
            }
        }
    }
    out
}

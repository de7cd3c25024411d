//! The installed tool needs no source tree: the default robot is built into the binary,
//! and no code outside tests names the checkout.

mod common;

use std::path::Path;

#[test]
fn the_binary_runs_grasps_bench_ik_and_a_sweep_from_a_folder_with_no_checkout() {
    let dir = std::env::temp_dir().join(format!("pg-relocatable-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(dir.join("scene")).unwrap();
    let bin = dir.join("postgrasp");
    std::fs::copy(env!("CARGO_BIN_EXE_postgrasp"), &bin).unwrap();
    // a copied example: the scene, its object and a robot of its own folder
    let root = common::root();
    std::fs::copy(
        root.join("assets/objects/can.obj"),
        dir.join("scene/can.obj"),
    )
    .unwrap();
    let cache = dir.join("cache");
    let run = |args: &[&str]| {
        let out = std::process::Command::new(&bin)
            .args(args)
            .current_dir(&dir)
            .env("POSTGRASP_CACHE_DIR", &cache)
            .output()
            .unwrap();
        assert!(
            out.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
        String::from_utf8(out.stdout).unwrap()
    };
    // grasps for the bundled Panda hand
    let g: serde_json::Value = serde_json::from_str(&run(&[
        "grasps",
        "scene/can.obj",
        "--count",
        "5",
        "--json",
        "-",
    ]))
    .unwrap();
    assert_eq!(g["grasps"].as_array().unwrap().len(), 5);
    // the bundle was written to the cache, whole
    let bundled: Vec<_> = std::fs::read_dir(cache.join("bundled"))
        .unwrap()
        .map(|e| e.unwrap().path())
        .filter(|p| !p.file_name().unwrap().to_string_lossy().starts_with('.'))
        .collect();
    assert_eq!(bundled.len(), 1, "{bundled:?}");
    assert!(bundled[0].join("meshes/collision/link7.stl").is_file());
    // bench ik on the bundled Panda, small
    let b = run(&[
        "bench",
        "ik",
        "--samples",
        "200",
        "--trajectories",
        "4",
        "--json",
    ]);
    assert!(b.contains("\"cold\""), "{b}");
    // a sweep of a copied example whose robot is the bundled one, by its path
    let scene = std::fs::read_to_string(root.join("assets/scenes/pick_place.toml"))
        .unwrap()
        .replace(
            "../robots/panda/panda.urdf",
            &bundled[0].join("panda.urdf").display().to_string(),
        );
    std::fs::write(dir.join("scene/pick_place.toml"), scene).unwrap();
    let s: serde_json::Value = serde_json::from_str(&run(&[
        "sweep",
        "scene/pick_place.toml",
        "--backend",
        "cpu",
        "--json",
        "-",
        "--no-timing",
    ]))
    .unwrap();
    let want: serde_json::Value = serde_json::from_str(
        &common::run_cli(&[
            "sweep",
            "assets/scenes/pick_place.toml",
            "--backend",
            "cpu",
            "--json",
            "-",
            "--no-timing",
        ])
        .1,
    )
    .unwrap();
    assert_eq!(s["grasps"], want["grasps"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// `env!("CARGO_MANIFEST_DIR")` in the library or the CLI outside a test module.
fn checkout_paths(dir: &Path, out: &mut Vec<String>) {
    let mut files = Vec::new();
    common::files_under(dir, "rs", &mut files);
    for p in files {
        let text = std::fs::read_to_string(&p).unwrap();
        let tests_from = text.find("#[cfg(test)]").unwrap_or(text.len());
        for (i, _) in text.match_indices("CARGO_MANIFEST_DIR") {
            if i < tests_from {
                out.push(format!(
                    "{}: line {}",
                    p.display(),
                    text[..i].lines().count()
                ));
            }
        }
    }
}

#[test]
fn no_code_outside_tests_names_the_checkout() {
    let mut found = Vec::new();
    checkout_paths(&common::root().join("src"), &mut found);
    checkout_paths(&common::root().join("python/src"), &mut found);
    assert!(found.is_empty(), "{}", found.join("\n"));
    // the scan finds what it looks for
    let dir = std::env::temp_dir().join(format!("pg-checkout-scan-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    std::fs::write(
        dir.join("a.rs"),
        "const P: &str = env!(\"CARGO_MANIFEST_DIR\");\n#[cfg(test)]\nmod t { const Q: &str = env!(\"CARGO_MANIFEST_DIR\"); }\n",
    )
    .unwrap();
    let mut one = Vec::new();
    checkout_paths(&dir, &mut one);
    assert_eq!(one.len(), 1, "{one:?}");
    let _ = std::fs::remove_dir_all(&dir);
}

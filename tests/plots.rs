//! Pictures are written, as valid PNG and SVG files of non-trivial size.

use std::path::{Path, PathBuf};
use std::process::Command;

fn check_pair(dir: &Path, name: &str) {
    let png = std::fs::read(dir.join(format!("{name}.png")))
        .unwrap_or_else(|e| panic!("{name}.png: {e}"));
    assert!(
        png.starts_with(&[0x89, b'P', b'N', b'G', 0x0d, 0x0a, 0x1a, 0x0a]),
        "{name}.png signature"
    );
    assert!(png.len() > 10_000, "{name}.png is only {} bytes", png.len());
    // IHDR: 1000 x 600
    assert_eq!(u32::from_be_bytes(png[16..20].try_into().unwrap()), 1000);
    assert_eq!(u32::from_be_bytes(png[20..24].try_into().unwrap()), 600);
    let svg = std::fs::read_to_string(dir.join(format!("{name}.svg"))).unwrap();
    assert!(
        svg.contains("<svg") && svg.trim_end().ends_with("</svg>"),
        "{name}.svg is not a whole SVG"
    );
    assert!(svg.len() > 5_000, "{name}.svg is only {} bytes", svg.len());
    assert!(
        svg.contains("<text")
            && (svg.contains("[m]") || svg.contains("[1/m]") || svg.contains("[s]")),
        "{name}.svg has axis units"
    );
}

#[test]
fn sweep_and_live_write_every_picture() {
    let dir = std::env::temp_dir().join(format!("postgrasp-plots-{}", std::process::id()));
    let root = PathBuf::from(env!("CARGO_MANIFEST_DIR"));
    let out = Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args([
            "sweep",
            "assets/scenes/pick_place.toml",
            "--backend",
            "cpu",
            "--quiet",
            "--json",
            "-",
            "--plot",
        ])
        .arg(&dir)
        .current_dir(&root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // the pictures need profiles and joints; the JSON holds them only when asked
    let v: serde_json::Value = serde_json::from_str(&String::from_utf8_lossy(&out.stdout)).unwrap();
    assert!(v["grasps"][0].get("joints").is_none() && v["grasps"][0].get("profile").is_none());
    for name in ["cost_per_grasp", "cost_profiles", "scene_views"] {
        check_pair(&dir, name);
    }
    let out = Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args([
            "live",
            "assets/scenes/fig7_live.toml",
            "--track",
            "assets/scenes/fig7_track.csv",
            "--backend",
            "cpu",
            "--quiet",
            "--plot",
        ])
        .arg(&dir)
        .current_dir(&root)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    check_pair(&dir, "live_costs");
}

//! `postgrasp sweep --manifest FILE --shard I/N --out-dir DIR`: shards split the
//! manifest without overlap or loss, each output equals `sweep --json` of its scene,
//! a rerun skips finished scenes, a failing scene is named and the rest go on.

use std::path::PathBuf;
use std::process::Command;

fn exe() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_postgrasp"));
    c.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    c
}

fn scenes() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("assets/scenes")
}

#[test]
fn shards_cover_the_manifest_once_and_match_single_sweeps() {
    let d = std::env::temp_dir().join(format!("pg-manifest-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    let list = ["planar_fig3.toml", "peg_push.toml", "peg_rotate.toml"];
    let manifest = d.join("scenes.txt");
    let text: String = list
        .iter()
        .map(|s| format!("{}\n", scenes().join(s).display()))
        .collect();
    std::fs::write(&manifest, format!("# three scenes\n\n{text}")).unwrap();
    let out = d.join("out");
    for i in 0..2 {
        let r = exe()
            .args([
                "sweep",
                "--backend",
                "reference",
                "--no-timing",
                "--quiet",
                "--manifest",
            ])
            .arg(&manifest)
            .args(["--shard", &format!("{i}/2"), "--out-dir"])
            .arg(&out)
            .output()
            .unwrap();
        assert!(r.status.success(), "{}", String::from_utf8_lossy(&r.stderr));
    }
    let mut files: Vec<String> = std::fs::read_dir(&out)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    files.sort();
    assert_eq!(files.len(), 3, "{files:?}");
    // each equals a single sweep's JSON, with the scene added
    for s in list {
        let name = postgrasp::shard::output_name(&d, &scenes().join(s));
        let got: serde_json::Value =
            serde_json::from_slice(&std::fs::read(out.join(&name)).unwrap()).unwrap();
        let single = exe()
            .args([
                "sweep",
                "--backend",
                "reference",
                "--no-timing",
                "--json",
                "-",
            ])
            .arg(scenes().join(s))
            .output()
            .unwrap();
        let mut want: serde_json::Value = serde_json::from_slice(&single.stdout).unwrap();
        want.as_object_mut().unwrap().insert(
            "scene".into(),
            serde_json::json!(scenes().join(s).display().to_string()),
        );
        assert_eq!(got, want, "{s}");
    }
    // a rerun skips all three
    let r = exe()
        .args(["sweep", "--backend", "reference", "--manifest"])
        .arg(&manifest)
        .args(["--json", "-", "--out-dir"])
        .arg(&out)
        .output()
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&r.stdout).unwrap();
    assert_eq!(v["skipped"], 3);
    assert_eq!(v["done"], 0);
}

#[test]
fn a_failing_scene_is_named_and_the_others_are_swept() {
    let d = std::env::temp_dir().join(format!("pg-manifest-bad-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("broken.toml"), "[robot]\nurdf = 3\n").unwrap();
    let manifest = d.join("m.txt");
    std::fs::write(
        &manifest,
        format!(
            "broken.toml\n{}\n",
            scenes().join("planar_fig3.toml").display()
        ),
    )
    .unwrap();
    let r = exe()
        .args(["sweep", "--quiet", "--manifest"])
        .arg(&manifest)
        .arg("--out-dir")
        .arg(d.join("out"))
        .output()
        .unwrap();
    assert_eq!(r.status.code(), Some(2));
    let err = String::from_utf8_lossy(&r.stderr);
    assert!(err.contains("broken.toml"), "{err}");
    assert_eq!(std::fs::read_dir(d.join("out")).unwrap().count(), 1);
    // bad shards and manifests are refused with the reason
    for (args, want) in [
        (vec!["--shard", "2/2"], "0..2"),
        (vec!["--shard", "-1/2"], "0..2"),
        (vec!["--shard", "x"], "I/N"),
    ] {
        let r = exe()
            .args(["sweep", "--manifest"])
            .arg(&manifest)
            .args(args)
            .arg("--out-dir")
            .arg(d.join("o2"))
            .output()
            .unwrap();
        assert!(!r.status.success());
        assert!(
            String::from_utf8_lossy(&r.stderr).contains(want),
            "{}",
            String::from_utf8_lossy(&r.stderr)
        );
    }
    std::fs::write(d.join("empty.txt"), "# nothing\n").unwrap();
    let r = exe()
        .args(["sweep", "--manifest"])
        .arg(d.join("empty.txt"))
        .arg("--out-dir")
        .arg(d.join("o3"))
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&r.stderr).contains("names no scene"));
}

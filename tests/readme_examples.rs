//! The README's scene, run as written: its table row and `best:` line are what
//! `postgrasp sweep` prints; and every `postgrasp` command of the guide's shell
//! examples runs (those on the robots of `example-robot-data` where it is installed).

mod common;

use std::path::Path;

fn root() -> &'static Path {
    Path::new(env!("CARGO_MANIFEST_DIR"))
}

/// The fenced blocks of `lang` in `doc`.
fn blocks(doc: &str, lang: &str) -> Vec<String> {
    let text = std::fs::read_to_string(root().join(doc)).unwrap();
    let mut out = Vec::new();
    let mut cur: Option<String> = None;
    for line in text.lines() {
        match (&mut cur, line.trim_end()) {
            (None, l) if l == format!("```{lang}") => cur = Some(String::new()),
            (Some(_), "```") => out.push(cur.take().unwrap_or_default()),
            (Some(b), l) => {
                b.push_str(l);
                b.push('\n');
            }
            _ => {}
        }
    }
    out
}

#[test]
fn the_readme_scene_prints_what_the_readme_shows() {
    let toml = &blocks("README.md", "toml")[0];
    let shown = &blocks("README.md", "text")[0];
    // saved beside the example scenes, as the README says (here: a copy of that folder's
    // relative path, in a folder of its own)
    let d = std::env::temp_dir().join(format!("pg_readme_{}", std::process::id()));
    let scenes = d.join("scenes");
    std::fs::create_dir_all(&scenes).unwrap();
    let robots = d.join("robots");
    if !robots.exists() {
        #[cfg(unix)]
        std::os::unix::fs::symlink(root().join("assets/robots"), &robots).unwrap();
    }
    let path = scenes.join("mine.toml");
    std::fs::write(&path, toml).unwrap();
    let (code, out, err) = common::run_cli(&["sweep", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    for line in shown.lines().skip(1) {
        let want: Vec<&str> = line.split_whitespace().collect();
        assert!(
            out.lines()
                .any(|l| l.split_whitespace().collect::<Vec<_>>() == want),
            "the README shows\n{line}\nthe sweep printed\n{out}"
        );
    }
    // a scene with the wall 5 cm nearer prints something else
    let moved = toml.replace("centre = [0.345, 0, 0.25]", "centre = [0.345, 0, 0.30]");
    assert_ne!(&moved, toml);
    std::fs::write(&path, moved).unwrap();
    let (_, other, _) = common::run_cli(&["sweep", path.to_str().unwrap()]);
    let last = shown.lines().last().unwrap();
    assert!(!other.contains(last), "{other}");
}

/// Every `postgrasp ...` line of the guide's and the README's shell examples.
#[test]
fn the_guides_shell_commands_run() {
    let mut docs: Vec<String> = std::fs::read_dir(root().join("docs/guide"))
        .unwrap()
        .map(|e| format!("docs/guide/{}", e.unwrap().file_name().to_string_lossy()))
        .collect();
    docs.push("README.md".into());
    docs.sort();
    let third_party = std::env::var("POSTGRASP_REQUIRE_THIRD_PARTY").is_ok_and(|v| v == "1");
    let ament = std::process::Command::new("python3")
        .args([
            "-c",
            "import sysconfig, os; p = os.path.join(sysconfig.get_paths()['purelib'], 'cmeel.prefix'); print(p if os.path.isdir(os.path.join(p, 'share', 'example-robot-data')) else '')",
        ])
        .output()
        .ok()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    let mut ran = 0;
    for doc in &docs {
        for block in blocks(doc, "sh") {
            for line in block.lines() {
                let cmd = line.split('#').next().unwrap_or("").trim();
                let Some(rest) = cmd.strip_prefix("postgrasp ") else {
                    continue;
                };
                let args: Vec<&str> = rest.split_whitespace().collect();
                let needs_erd = args
                    .iter()
                    .any(|a| a.contains("ur5_") || a.contains("xarm7_"));
                if needs_erd && ament.is_empty() {
                    assert!(!third_party, "{doc}: `{cmd}` needs example-robot-data");
                    eprintln!("note: example-robot-data is not installed; `{cmd}` not run");
                    continue;
                }
                let env: Vec<(&str, &Path)> = if needs_erd {
                    vec![("AMENT_PREFIX_PATH", Path::new(&ament))]
                } else {
                    Vec::new()
                };
                let (code, _, err) = common::run_cli_env(&args, &env);
                assert_eq!(code, 0, "{doc}: `{cmd}`: {err}");
                ran += 1;
            }
        }
    }
    assert!(ran >= 1, "no shell example ran");
}

//! `sweep --html` and `live --html`: the 3D view as one self-contained page.
//!
//! The page's data is checked against the report here; the page itself is loaded in
//! headless Chromium (Debian's, driven by playwright-core from tools/web) through
//! tools/web/check_viewer.mjs: no console error, no network request, the counts its
//! hook reports equal the report's, a click on another grasp's row changes the
//! selection and the picture, the first collision's link and obstacle are the ones
//! highlighted, the arm it draws is the crate's FK of the report's joints (and a
//! deliberately wrong joint vector is rejected by the same comparison), a live page
//! moves its obstacle where the track says. Without Chromium or the npm tools these
//! browser tests skip, or fail when POSTGRASP_REQUIRE_BROWSER=1 (tools/test_all.sh).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn exe() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_postgrasp"));
    c.env("XDG_RUNTIME_DIR", std::env::temp_dir());
    c
}

fn temp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pg-viewer-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn run_ok(c: &mut Command) -> String {
    let out = c.output().expect("postgrasp runs");
    assert!(
        out.status.success(),
        "failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

/// The JSON the page embeds.
fn page_data(page: &Path) -> Value {
    let html = std::fs::read_to_string(page).unwrap();
    let start = html.find("id=\"postgrasp-data\"").expect("data element");
    let open = start + html[start..].find('>').unwrap() + 1;
    let close = open + html[open..].find("</script>").unwrap();
    serde_json::from_str(&html[open..close]).expect("the embedded data is JSON")
}

/// Sweep pick_place with the page and the JSON (joints included).
fn pick_place(dir: &Path, extra: &[&str]) -> (PathBuf, Value) {
    let page = dir.join("view.html");
    let json = dir.join("report.json");
    let mut c = exe();
    c.args([
        "sweep",
        "--backend",
        "cpu",
        "--quiet",
        "--emit-joints",
        "--html",
    ])
    .arg(&page)
    .arg("--json")
    .arg(&json)
    .arg(root().join("assets/scenes/pick_place.toml"))
    .args(extra);
    run_ok(&mut c);
    let report: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    (page, report)
}

/// The browser check, or `None` (skip) where Chromium or the npm tools are missing.
fn browser(page: &Path, dir: &Path, args: &[&str]) -> Option<Value> {
    let chromium =
        std::env::var("POSTGRASP_CHROMIUM").unwrap_or_else(|_| "/usr/bin/chromium".into());
    let tools = root().join("tools/web/node_modules/playwright-core");
    let node_ok = Command::new("node")
        .arg("--version")
        .output()
        .is_ok_and(|o| o.status.success());
    if !Path::new(&chromium).exists() || !tools.exists() || !node_ok {
        let why = format!(
            "no browser check: needs node, {chromium} and `npm ci --prefix tools/web` (found node {node_ok}, chromium {}, playwright-core {})",
            Path::new(&chromium).exists(),
            tools.exists()
        );
        if std::env::var("POSTGRASP_REQUIRE_BROWSER").is_ok_and(|v| v == "1") {
            panic!("POSTGRASP_REQUIRE_BROWSER=1 but {why}");
        }
        eprintln!("skipped: {why}");
        return None;
    }
    let out_json = dir.join("browser.json");
    let out = Command::new("node")
        .arg(root().join("tools/web/check_viewer.mjs"))
        .arg(page)
        .arg(&out_json)
        .arg(dir)
        .args(args)
        .env("POSTGRASP_CHROMIUM", &chromium)
        .output()
        .expect("node runs");
    assert!(
        out.status.success(),
        "the browser check failed: {}{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let r: Value = serde_json::from_slice(&std::fs::read(&out_json).unwrap()).unwrap();
    assert_eq!(r["console_errors"], serde_json::json!([]), "console errors");
    assert_eq!(r["page_errors"], serde_json::json!([]), "page errors");
    assert_eq!(
        r["requests"],
        serde_json::json!([]),
        "the page asked the network"
    );
    assert!(
        r["webgl"].is_string(),
        "no WebGL in the browser: {}",
        r["webgl"]
    );
    Some(r)
}

/// RGB pixels of a PNG screenshot.
fn pixels(path: &Path) -> (u32, u32, Vec<[u8; 3]>) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let channels = info.color_type.samples();
    let px = buf[..info.buffer_size()]
        .chunks(channels)
        .map(|c| [c[0], c[1], c[2]])
        .collect();
    (info.width, info.height, px)
}

/// A screenshot that shows a scene: many colours, and a good share of the canvas
/// away from the background.
fn assert_not_blank(path: &Path) {
    let (w, h, px) = pixels(path);
    assert!(w > 400 && h > 300, "{w}x{h}");
    let background = [0xf4u8, 0xf4, 0xf2];
    let off = px
        .iter()
        .filter(|p| p.iter().zip(&background).any(|(a, b)| a.abs_diff(*b) > 12))
        .count();
    let mut colours: Vec<[u8; 3]> = px.clone();
    colours.sort();
    colours.dedup();
    assert!(
        off as f64 > 0.08 * px.len() as f64,
        "{}: only {off} of {} pixels away from the background",
        path.display(),
        px.len()
    );
    assert!(
        colours.len() > 200,
        "{}: {} colours",
        path.display(),
        colours.len()
    );
}

fn pixels_differ(a: &Path, b: &Path) -> usize {
    let (_, _, pa) = pixels(a);
    let (_, _, pb) = pixels(b);
    pa.iter().zip(&pb).filter(|(x, y)| x != y).count()
}

/// The largest difference between the page's link poses (row-major 3x4 per link) and
/// the crate's FK of `q` (world frame).
fn pose_error(scene: &postgrasp::scene::Scene, q: &[f64], page: &Value) -> f64 {
    let mut data = scene.chain.data();
    scene.chain.forward(q, &mut data);
    let links = page.as_array().expect("link poses");
    assert_eq!(links.len(), scene.chain.links.len());
    let mut worst = 0.0f64;
    for (l, p) in data.links.iter().zip(links) {
        let m = postgrasp::robot::pose_to_matrix(&(scene.world_from_base * l));
        let got: Vec<f64> = p
            .as_array()
            .unwrap()
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect();
        for r in 0..3 {
            for c in 0..4 {
                worst = worst.max((m[r][c] - got[r * 4 + c]).abs());
            }
        }
    }
    worst
}

fn report_joints(report: &Value, number: usize, step: usize) -> Vec<f64> {
    report["grasps"][number - 1]["joints"][step]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect()
}

#[test]
fn the_page_embeds_the_report_and_needs_no_network() {
    let d = temp("data");
    let (page, report) = pick_place(&d, &[]);
    let html = std::fs::read_to_string(&page).unwrap();
    assert!(html.starts_with("<!doctype html>"));
    // three.js inlined, no script or stylesheet fetched from anywhere
    assert!(html.contains("three.js r0.187.0"));
    assert!(
        !html.contains("<script src"),
        "a script is loaded from a file or the network"
    );
    assert!(!html.contains("<link "), "a stylesheet is loaded");
    let data = page_data(&page);
    let grasps = data["grasps"].as_array().unwrap();
    assert_eq!(grasps.len(), report["grasps"].as_array().unwrap().len());
    // the page counts from 0, the report from 1
    let plus_one = |v: &Value| v.as_u64().map(|i| i + 1);
    let ranking: Vec<Option<u64>> = data["ranking"]
        .as_array()
        .unwrap()
        .iter()
        .map(plus_one)
        .collect();
    let expected: Vec<Option<u64>> = report["ranking"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64())
        .collect();
    assert_eq!(ranking, expected);
    assert_eq!(plus_one(&data["best"]), report["best"].as_u64());
    assert_eq!(
        data["obstacles"].as_array().unwrap().len(),
        report["obstacles"].as_array().unwrap().len()
    );
    for (g, r) in grasps.iter().zip(report["grasps"].as_array().unwrap()) {
        assert_eq!(g["name"], r["name"]);
        assert_eq!(g["cost"], r["cost"]);
        assert_eq!(g["free"], r["collision_free"]);
    }
    // every feasible grasp of six is among the 20 embedded in full
    assert_eq!(data["joints"]["full"].as_object().unwrap().len(), 6);
    assert_eq!(data["steps"], 100);
}

#[test]
fn the_page_opens_in_chromium_and_draws_what_the_report_says() {
    let d = temp("sweep");
    let (page, report) = pick_place(&d, &[]);
    let scene =
        postgrasp::scene::Scene::load(&root().join("assets/scenes/pick_place.toml")).unwrap();
    // grasp 2 collides (link5 against the near wall, from the first sample)
    let first = &report["grasps"][1]["first_collision"];
    assert!(
        first.is_object(),
        "grasp 2 should collide: {}",
        report["grasps"][1]
    );
    let Some(r) = browser(
        &page,
        &d,
        &["--select", "2", "--poses", "6:0,6:57,2:0,2:99"],
    ) else {
        return;
    };
    let before = &r["summary_before"];
    let links_with_hulls = scene
        .chain
        .links
        .iter()
        .filter(|l| !l.hulls.is_empty())
        .count();
    assert_eq!(before["links"], links_with_hulls);
    assert_eq!(
        before["hulls"],
        scene
            .chain
            .links
            .iter()
            .map(|l| l.hulls.len())
            .sum::<usize>()
    );
    assert_eq!(
        before["obstacles"],
        report["obstacles"].as_array().unwrap().len()
    );
    assert_eq!(before["obstacle_meshes"], before["obstacles"]);
    assert_eq!(before["grasps"], report["grasps"].as_array().unwrap().len());
    let free = report["grasps"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|g| g["collision_free"] == true)
        .count();
    assert_eq!(before["free"], free);
    assert_eq!(before["spheres"], report["body_points"]);
    // the best grasp is selected first; the click selects grasp 2
    assert_eq!(before["selected"], report["best"]);
    assert_eq!(r["summary_after"]["selected"], 2);
    let changed = pixels_differ(&d.join("before.png"), &d.join("after.png"));
    assert!(
        changed > 2000,
        "selecting another grasp changed only {changed} pixels"
    );
    assert_not_blank(&d.join("before.png"));
    assert_not_blank(&d.join("after.png"));
    // its first collision: the step, the link and the obstacle of the report
    assert_eq!(r["summary_collision"]["step"], first["step"]);
    assert_eq!(
        r["highlighted"]["links"],
        serde_json::json!([first["link"]])
    );
    assert_eq!(
        r["highlighted"]["obstacles"],
        serde_json::json!([first["obstacle"]])
    );
    // the arm drawn is the crate's FK of the report's joints (f32 on the page)
    for p in r["poses"].as_array().unwrap() {
        let (n, k) = (
            p["grasp"].as_u64().unwrap() as usize,
            p["step"].as_u64().unwrap() as usize,
        );
        let q = report_joints(&report, n, k);
        let err = pose_error(&scene, &q, &p["links"]);
        assert!(
            err < 2e-6,
            "grasp {n} step {k}: the page's arm is {err} off the crate's FK"
        );
        // the same comparison rejects an arm off by 2 mrad at the first joint
        let mut wrong = q.clone();
        wrong[0] += 2e-3;
        let off = pose_error(&scene, &wrong, &p["links"]);
        assert!(off > 1e-4, "a wrong joint vector passed: {off}");
    }
}

#[test]
fn grasps_beyond_the_full_ones_are_keyframed_and_say_so() {
    let d = temp("keys");
    let (page, report) = pick_place(&d, &["--html-full", "1"]);
    let data = page_data(&page);
    assert_eq!(data["joints"]["full"].as_object().unwrap().len(), 1);
    let keys: Vec<usize> = data["joints"]["keyframes"]["steps"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_u64().unwrap() as usize)
        .collect();
    assert_eq!((keys.len(), keys[0], *keys.last().unwrap()), (9, 0, 99));
    // grasp 1 ranks last: keyframed
    let k = keys[3];
    let Some(r) = browser(
        &page,
        &d,
        &["--select", "1", "--poses", &format!("1:{k},1:{}", k + 1)],
    ) else {
        return;
    };
    assert_eq!(r["summary_after"]["embedding"], "keyframes");
    let at_key = &r["poses"][0]["joints"];
    for (a, b) in at_key
        .as_array()
        .unwrap()
        .iter()
        .zip(report_joints(&report, 1, k))
    {
        assert!(
            (a.as_f64().unwrap() - b).abs() < 1e-6,
            "keyframe {k}: {a} vs {b}"
        );
    }
    // between keyframes: interpolated, inside the two keyframes' range
    let mid = &r["poses"][1]["joints"];
    let (lo, hi) = (
        report_joints(&report, 1, keys[3]),
        report_joints(&report, 1, keys[4]),
    );
    for (i, v) in mid.as_array().unwrap().iter().enumerate() {
        let v = v.as_f64().unwrap();
        assert!(v >= lo[i].min(hi[i]) - 1e-6 && v <= lo[i].max(hi[i]) + 1e-6);
    }
}

#[test]
fn a_live_page_moves_the_box_along_the_track() {
    let d = temp("live");
    let page = d.join("live.html");
    let json = run_ok(
        exe()
            .args([
                "live",
                "--backend",
                "cpu",
                "--json",
                "--no-timing",
                "--track",
            ])
            .arg(root().join("assets/scenes/fig7_track.csv"))
            .arg("--html")
            .arg(&page)
            .arg(root().join("assets/scenes/fig7_live.toml")),
    );
    let live: Value = serde_json::from_str(&json).unwrap();
    let frames = live["frames"].as_array().unwrap();
    let data = page_data(&page);
    assert_eq!(data["kind"], "live");
    assert_eq!(
        data["live"]["frames"].as_array().unwrap().len(),
        frames.len()
    );
    for (p, f) in data["live"]["frames"]
        .as_array()
        .unwrap()
        .iter()
        .zip(frames)
    {
        assert_eq!(p["best"].as_u64().map(|b| b + 1), f["best"].as_u64());
    }
    let f = 45;
    let Some(r) = browser(&page, &d, &["--frame", &f.to_string()]) else {
        return;
    };
    assert_eq!(r["summary_before"]["frames"], frames.len());
    assert_eq!(r["summary_frame"]["frame"], f);
    // the page follows each frame's best grasp
    assert_eq!(r["summary_frame"]["selected"], frames[f]["best"]);
    // the box is where row 46 of the track puts it
    let track = std::fs::read_to_string(root().join("assets/scenes/fig7_track.csv")).unwrap();
    let row: Vec<f64> = track
        .lines()
        .nth(1 + f)
        .unwrap()
        .split(',')
        .skip(2)
        .map(|v| v.parse().unwrap())
        .collect();
    let m = &r["obstacles_frame"][0];
    for (i, v) in row[..3].iter().enumerate() {
        assert!(
            (m[i * 4 + 3].as_f64().unwrap() - v).abs() < 1e-6,
            "box at {m} not at {row:?}"
        );
    }
    assert_ne!(r["obstacles_before"], r["obstacles_frame"]);
    assert_not_blank(&d.join("frame.png"));
}

#[test]
fn a_page_that_cannot_be_written_is_a_clear_error_and_nothing_else_is_lost() {
    let d = temp("errors");
    let json = d.join("report.json");
    let out = exe()
        .args(["sweep", "--backend", "cpu", "--quiet", "--json"])
        .arg(&json)
        .arg("--html")
        .arg(&d) // a folder
        .arg(root().join("assets/scenes/pick_place.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("is a folder"), "{err}");
    assert!(!json.exists(), "half the outputs were written");
    // live --html records a track only
    let out = exe()
        .args(["live", "--stdin", "--html", "x.html"])
        .arg(root().join("assets/scenes/fig7_live.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--track"));
    // --html-full needs a count of at least 1
    let out = exe()
        .args(["sweep", "--html", "x.html", "--html-full", "0"])
        .arg(root().join("assets/scenes/pick_place.toml"))
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--html-full"));
}

#[test]
fn a_page_of_too_many_grasps_is_refused_before_the_sweep() {
    assert!(
        postgrasp::report::viewer::check_size(postgrasp::report::viewer::MAX_VIEWER_GRASPS).is_ok()
    );
    let e = postgrasp::report::viewer::check_size(postgrasp::report::viewer::MAX_VIEWER_GRASPS + 1)
        .unwrap_err()
        .to_string();
    assert!(e.contains("at most 100000 grasps"), "{e}");
}

#[test]
fn the_grasped_object_is_drawn_when_the_scene_made_its_grasps_from_it() {
    let d = temp("object");
    let page = d.join("view.html");
    run_ok(
        exe()
            .args(["sweep", "--backend", "cpu", "--quiet", "--html"])
            .arg(&page)
            .arg(root().join("assets/scenes/learned_carton.toml")),
    );
    let data = page_data(&page);
    // the carton: 8 corners, 12 triangles, in its own frame
    assert_eq!(data["object"]["v"].as_array().unwrap().len(), 24);
    assert_eq!(data["object"]["t"].as_array().unwrap().len(), 36);
    let (plain, _) = pick_place(&temp("object-plain"), &[]);
    assert!(
        page_data(&plain)["object"].is_null(),
        "pick_place names no object"
    );
    let Some(r) = browser(&page, &d, &[]) else {
        return;
    };
    assert_eq!(r["summary_before"]["object"], true);
    assert_not_blank(&d.join("before.png"));
}

#[test]
fn a_carried_object_is_drawn_and_lit_when_the_arm_runs_into_it() {
    let d = temp("carried");
    // pick_place carrying a rod that runs up from the object through the hand and wrist
    let text = std::fs::read_to_string(root().join("assets/scenes/pick_place.toml"))
        .unwrap()
        .replace(
            "../robots/",
            &format!("{}/assets/robots/", root().display()),
        )
        + "\n[object]\nbox = { centre = [0.0, 0.0, 0.3], size = [0.02, 0.02, 0.5] }\n";
    let scene = d.join("scene.toml");
    std::fs::write(&scene, text).unwrap();
    let (page, json) = (d.join("view.html"), d.join("report.json"));
    run_ok(
        exe()
            .args([
                "sweep",
                "--backend",
                "cpu",
                "--quiet",
                "--emit-joints",
                "--html",
            ])
            .arg(&page)
            .arg("--json")
            .arg(&json)
            .arg(&scene),
    );
    let report: Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let data = page_data(&page);
    assert_eq!(
        data["object"]["v"].as_array().unwrap().len(),
        24,
        "the rod's 8 corners"
    );
    let hit = report["grasps"]
        .as_array()
        .unwrap()
        .iter()
        .find(|g| g["first_collision"]["kind"] == "object")
        .expect("some grasp runs the arm into the rod");
    let Some(r) = browser(
        &page,
        &d,
        &["--select", &hit["index"].as_u64().unwrap().to_string()],
    ) else {
        return;
    };
    assert_eq!(r["highlighted"]["object"], true, "{}", r["highlighted"]);
    assert_eq!(r["highlighted"]["obstacles"], serde_json::json!([]));
}

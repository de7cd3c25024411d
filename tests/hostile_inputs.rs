//! A battery of hostile and careless inputs (issue 10). Every case runs the real
//! binary under a 4 GB address-space limit and a 20 s deadline; each must exit 2 with
//! an `error:` line naming the key, file, flag or row — or, where a valid answer
//! exists, exit 0 with it — with no panic, no abort, no temporary files left behind
//! and no output file written by a failed run.

mod common;

use std::io::Write;
use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

const BIN: &str = env!("CARGO_BIN_EXE_postgrasp");

/// Held by the tests that compare the temporary folder before and after, and by the
/// one that leaves a folder there on purpose.
static TEMP_LOCK: std::sync::Mutex<()> = std::sync::Mutex::new(());

fn temp_lock() -> std::sync::MutexGuard<'static, ()> {
    TEMP_LOCK.lock().unwrap_or_else(|e| e.into_inner())
}

/// (exit code, stdout, stderr) of `postgrasp args` under `ulimit -v 4 GB`, killed
/// after 20 s (which fails the case).
fn run_limited(args: &[&str], stdin: Option<&[u8]>) -> (i32, String, String) {
    let mut cmd = Command::new("sh");
    cmd.arg("-c")
        .arg("ulimit -v 4194304 && exec \"$0\" \"$@\"")
        .arg(BIN)
        .args(args)
        .current_dir(common::root())
        .stdin(if stdin.is_some() {
            Stdio::piped()
        } else {
            Stdio::null()
        })
        .stdout(Stdio::piped())
        .stderr(Stdio::piped());
    let mut child = cmd.spawn().expect("spawn postgrasp");
    if let Some(bytes) = stdin {
        let mut s = child.stdin.take().unwrap();
        let bytes = bytes.to_vec();
        std::thread::spawn(move || {
            let _ = s.write_all(&bytes);
        });
    }
    let t = Instant::now();
    loop {
        if child.try_wait().unwrap().is_some() {
            break;
        }
        if t.elapsed() > Duration::from_secs(20) {
            let _ = child.kill();
            panic!("postgrasp {args:?} ran past 20 s");
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    let out = child.wait_with_output().unwrap();
    let code = out.status.code().unwrap_or(-1);
    (
        code,
        String::from_utf8_lossy(&out.stdout).into_owned(),
        String::from_utf8_lossy(&out.stderr).into_owned(),
    )
}

fn dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("pg-hostile-{}-{tag}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn urdf() -> String {
    common::root()
        .join("assets/robots/panda/panda.urdf")
        .display()
        .to_string()
}

/// A small valid scene; `patch` is (text to replace, replacement) pairs.
fn scene(d: &Path, name: &str, patch: &[(&str, &str)]) -> String {
    let mut s = format!(
        r#"[robot]
urdf = "{}"
base = "panda_link0"
tip = "panda_hand_tcp"

[body_points]
rule = "paper"
radius = "collision"

[trajectory]
waypoints = [ {{ xyz = [0.45, -0.1, 0.3] }}, {{ xyz = [0.45, 0.1, 0.3] }} ]
samples = 20

[[grasps]]
name = "top"
pose = {{ xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }}

[[obstacles]]
name = "box"
box = {{ centre = [0.2, 0.45, 0.2], size = [0.1, 0.1, 0.1] }}

[cost]
delta = 0.01

[ik]
branches = 1
"#,
        urdf()
    );
    for (a, b) in patch {
        assert!(s.contains(a), "patch target '{a}' not in the base scene");
        s = s.replace(a, b);
    }
    let p = d.join(format!("{name}.toml"));
    std::fs::write(&p, s).unwrap();
    p.display().to_string()
}

fn temp_entries() -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(std::env::temp_dir())
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with("postgrasp-"))
        .collect();
    v.sort();
    v
}

/// One case: the command must exit 2 with an `error:` line holding every `needle`.
fn refused(case: &str, args: &[&str], needles: &[&str]) {
    refused_with_stdin(case, args, None, needles)
}

fn refused_with_stdin(case: &str, args: &[&str], stdin: Option<&[u8]>, needles: &[&str]) {
    let (code, _out, err) = run_limited(args, stdin);
    assert_eq!(code, 2, "{case}: exit {code}, stderr: {err}");
    assert!(!err.contains("panicked"), "{case}: panic: {err}");
    let line = err
        .lines()
        .find(|l| l.starts_with("error:"))
        .unwrap_or_else(|| panic!("{case}: no error line: {err}"));
    for n in needles {
        assert!(line.contains(n), "{case}: '{n}' not in: {line}");
    }
    assert!(
        !line.contains("(os error"),
        "{case}: OS error printed raw: {line}"
    );
}

#[test]
#[allow(clippy::type_complexity)]
fn hostile_scenes_are_refused_naming_the_key() {
    let _guard = temp_lock();
    let d = dir("scenes");
    let before = temp_entries();
    let box_line = "box = { centre = [0.2, 0.45, 0.2], size = [0.1, 0.1, 0.1] }";
    let cases: Vec<(&str, Vec<(&str, String)>, Vec<&str>)> = vec![
        ("hull of 4 identical points", vec![(box_line, "hull = [[0.3, 0.3, 0.3], [0.3, 0.3, 0.3], [0.3, 0.3, 0.3], [0.3, 0.3, 0.3]]".into())], vec!["obstacles[0] ('box').hull"]),
        ("collinear hull", vec![(box_line, "hull = [[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0], [0.3, 0, 0], [0.4, 0, 0]]".into())], vec![".hull"]),
        ("coplanar hull", vec![(box_line, "hull = [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0.1, 0.1, 0]]".into())], vec![".hull"]),
        ("near-zero-volume hull", vec![(box_line, "hull = [[0, 0, 0], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.000001]]".into())], vec![".hull", "thick"]),
        ("hull with NaN", vec![(box_line, "hull = [[0, 0, nan], [0.1, 0, 0], [0, 0.1, 0], [0, 0, 0.1]]".into())], vec![".hull[0]"]),
        ("box of size 0", vec![("size = [0.1, 0.1, 0.1]", "size = [0.1, 0.0, 0.1]".into())], vec!["box.size"]),
        ("box of size 1e-9", vec![("size = [0.1, 0.1, 0.1]", "size = [0.1, 1e-9, 0.1]".into())], vec!["box.size", "degenerate"]),
        ("box of size NaN", vec![("size = [0.1, 0.1, 0.1]", "size = [nan, 0.1, 0.1]".into())], vec!["box.size"]),
        ("box of size 1e300", vec![("size = [0.1, 0.1, 0.1]", "size = [1e300, 0.1, 0.1]".into())], vec!["box.size"]),
        ("box centre 1e308", vec![("centre = [0.2, 0.45, 0.2]", "centre = [1e308, 0.45, 0.2]".into())], vec!["box.centre"]),
        ("delta 1e-300", vec![("delta = 0.01", "delta = 1e-300".into())], vec!["cost.delta"]),
        ("delta negative", vec![("delta = 0.01", "delta = -1.0".into())], vec!["cost.delta"]),
        ("delta infinite", vec![("delta = 0.01", "delta = inf".into())], vec!["cost.delta"]),
        ("waypoint at 1e308", vec![("xyz = [0.45, -0.1, 0.3]", "xyz = [1e308, -0.1, 0.3]".into())], vec!["trajectory.waypoints[0].xyz"]),
        ("waypoint NaN", vec![("xyz = [0.45, -0.1, 0.3]", "xyz = [nan, -0.1, 0.3]".into())], vec!["trajectory.waypoints[0].xyz"]),
        ("zero quaternion", vec![("rpy = [3.141592653589793, 0.0, 0.0]", "quat = [0.0, 0.0, 0.0, 0.0]".into())], vec!["grasps[0].pose.quat"]),
        ("rpy and quat", vec![("rpy = [3.141592653589793, 0.0, 0.0]", "rpy = [0.0, 0.0, 0.0], quat = [0.0, 0.0, 0.0, 1.0]".into())], vec!["grasps[0].pose"]),
        ("a billion samples", vec![("samples = 20", "samples = 1000000000".into())], vec!["trajectory.samples"]),
        ("one sample", vec![("samples = 20", "samples = 1".into())], vec!["trajectory.samples"]),
        ("negative samples", vec![("samples = 20", "samples = -5".into())], vec!["line"]),
        ("1e8 grasps in a line", vec![("[[obstacles]]", "[[grasp_sweeps]]\nline = { from = [0, 0, 0], to = [0.1, 0, 0], count = 100000000, orientation = { rpy = [3.14159, 0, 0] } }\n\n[[obstacles]]".into())], vec!["grasp_sweeps[0]", "at most"]),
        ("1e5 x 1e5 grid", vec![("[[obstacles]]", "[[grasp_sweeps]]\ngrid = { size = [0.1, 0.1, 0.1], face = \"+z\", counts = [100000, 100000] }\n\n[[obstacles]]".into())], vec!["grasp_sweeps[0]"]),
        ("per_segment 1e7", vec![("rule = \"paper\"", "rule = \"per_segment\"\nper_segment = 10000000".into())], vec!["body_points.per_segment"]),
        ("a million branches", vec![("branches = 1", "branches = 1000000".into())], vec!["ik.branches"]),
        ("zero branches", vec![("branches = 1", "branches = 0".into())], vec!["ik.branches"]),
        ("1e9 restarts", vec![("branches = 1", "branches = 1\nrestarts = 1000000000".into())], vec!["ik.restarts"]),
        ("negative IK tolerance", vec![("branches = 1", "branches = 1\ntolerance = -1.0".into())], vec!["ik.tolerance"]),
        ("huge IK tolerance", vec![("branches = 1", "branches = 1\ntolerance = 1e9".into())], vec!["ik"]),
        ("zero joint step", vec![("branches = 1", "branches = 1\nmax_joint_step = 0.0".into())], vec!["ik.max_joint_step"]),
        ("seed of the wrong length", vec![("branches = 1", "branches = 1\nseed = [0.0, 0.0]".into())], vec!["ik.seed"]),
        ("unknown IK mode", vec![("branches = 1", "branches = 1\nmode = \"sideways\"".into())], vec!["ik.mode"]),
        ("a plane with a zero normal", vec![(box_line, "planes = [[0.0, 0.0, 0.0, 1.0]]".into())], vec!["planes", "zero normal"]),
        ("opposite planes with nothing inside", vec![(box_line, "planes = [[1.0, 0.0, 0.0, -1.0], [-1.0, 0.0, 0.0, -1.0]]".into())], vec!["planes", "nothing inside"]),
        ("planes 1e-9 apart", vec![(box_line, "planes = [[1.0, 0.0, 0.0, 0.5], [-1.0, 0.0, 0.0, -0.499999999]]".into())], vec!["planes", "degenerate"]),
        ("no planes", vec![(box_line, "planes = []".into())], vec!["planes"]),
        ("box and planes", vec![(box_line, format!("{box_line}\nplanes = [[0.0, 0.0, 1.0, 0.0]]"))], vec!["exactly one of"]),
        ("body point radius 1e9", vec![("radius = \"collision\"", "radius = 1e9".into())], vec!["body_points.radius"]),
        ("negative body point radius", vec![("radius = \"collision\"", "radius = -0.1".into())], vec!["body_points.radius"]),
        ("explicit point 1 km from its link", vec![("rule = \"paper\"\nradius = \"collision\"", "rule = \"explicit\"\npoints = [ { link = \"panda_link4\", offset = [1000.0, 0.0, 0.0], radius = 0.05 } ]".into())], vec!["body_points.points[0].offset"]),
        ("unknown body point rule", vec![("rule = \"paper\"", "rule = \"everywhere\"".into())], vec!["body_points.rule"]),
        ("negative fit tolerance", vec![("rule = \"paper\"\nradius = \"collision\"", "rule = \"fitted\"\ntolerance = -1.0".into())], vec!["body_points.tolerance"]),
        ("unknown key", vec![("[cost]", "[cost]\ndetla = 0.1".into())], vec!["line", "detla"]),
        ("malformed TOML", vec![("[cost]", "[cost\n".into())], vec!["line"]),
        ("missing URDF", vec![("panda.urdf\"", "nothing.urdf\"".into())], vec!["robot.urdf", "nothing.urdf"]),
        ("base equal to tip", vec![("tip = \"panda_hand_tcp\"", "tip = \"panda_link0\"".into())], vec!["same link", "panda_link0"]),
        ("no such tip", vec![("tip = \"panda_hand_tcp\"", "tip = \"panda_link99\"".into())], vec!["panda_link99"]),
        ("allowed contact with no such obstacle", vec![("[cost]", "[[allowed_contacts]]\nlinks = [\"panda_link0\"]\nobstacle = \"tabel\"\n\n[cost]".into())], vec!["allowed_contacts[0].obstacle", "tabel"]),
        ("allowed contact with no such link", vec![("[cost]", "[[allowed_contacts]]\nlinks = [\"panda_link77\"]\nobstacle = \"box\"\n\n[cost]".into())], vec!["allowed_contacts[0].links[0]"]),
        ("two obstacles of one name", vec![("[cost]", format!("[[obstacles]]\nname = \"box\"\n{box_line}\n\n[cost]"))], vec!["two obstacles are named 'box'"]),
        ("no grasps", vec![("[[grasps]]\nname = \"top\"\npose = { xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }", String::new())], vec!["grasps"]),
        ("rotation weight 1e9", vec![("samples = 20", "samples = 20\nrotation_weight = 1e9".into())], vec!["trajectory.rotation_weight"]),
    ];
    // 2000 obstacles; 40 obstacles of 500 planes each (20,000 planes in all)
    let many_boxes: String = (0..2000)
        .map(|i| format!("[[obstacles]]\nname = \"b{i}\"\nbox = {{ centre = [2.0, 0.0, {}], size = [0.1, 0.1, 0.1] }}\n\n", i as f64 * 0.2))
        .collect();
    let fib = |k: usize, n: usize| -> [f64; 3] {
        let z = 1.0 - 2.0 * (k as f64 + 0.5) / n as f64;
        let r = (1.0 - z * z).sqrt();
        let a = k as f64 * 2.399963229728653;
        [r * a.cos(), r * a.sin(), z]
    };
    let many_planes: String = (0..40)
        .map(|i| {
            let rows: Vec<String> = (0..500)
                .map(|k| {
                    let n = fib(k, 500);
                    let c = [2.0, 0.0, i as f64 * 0.5];
                    let o = n[0] * c[0] + n[1] * c[1] + n[2] * c[2] + 0.1;
                    format!("[{}, {}, {}, {}]", n[0], n[1], n[2], o)
                })
                .collect();
            format!(
                "[[obstacles]]\nname = \"p{i}\"\nplanes = [{}]\n\n",
                rows.join(", ")
            )
        })
        .collect();
    let mut cases = cases;
    cases.push((
        "2000 obstacles",
        vec![("[cost]", format!("{many_boxes}[cost]"))],
        vec!["obstacles", "at most 1024"],
    ));
    cases.push((
        "20,000 planes",
        vec![("[cost]", format!("{many_planes}[cost]"))],
        vec!["obstacles", "planes in all"],
    ));
    assert!(cases.len() >= 45);
    for (case, patch, needles) in &cases {
        let name = case.replace(' ', "_");
        let patch: Vec<(&str, &str)> = patch.iter().map(|(a, b)| (*a, b.as_str())).collect();
        let p = scene(&d, &name, &patch);
        // refused by check, and by sweep without writing its outputs
        refused(case, &["check", &p], needles);
        let json = d.join(format!("{name}.json"));
        let csv = d.join(format!("{name}.csv"));
        refused(
            case,
            &[
                "sweep",
                &p,
                "--backend",
                "cpu",
                "--json",
                json.to_str().unwrap(),
                "--csv",
                csv.to_str().unwrap(),
            ],
            needles,
        );
        assert!(
            !json.exists() && !csv.exists(),
            "{case}: a failed run wrote output"
        );
    }
    assert_eq!(temp_entries(), before, "temporary files left behind");
}

#[test]
#[allow(clippy::type_complexity)]
fn hostile_files_are_refused_naming_the_file_and_row() {
    let d = dir("files");
    let write = |n: &str, text: &str| {
        let p = d.join(n);
        std::fs::write(&p, text).unwrap();
        p.display().to_string()
    };
    let grasp_patch = "[[grasps]]\nname = \"top\"\npose = { xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }";
    let letter = write(
        "letter.csv",
        "g1,0.0,0.0,0.0,1.0,0.0,0.0,0.0\ng2,0.0,x,0.0,1.0,0.0,0.0,0.0\n",
    );
    let only_letter = write("only.csv", "g1,0.0,0.0,y,1.0,0.0,0.0,0.0\n");
    let empty = write("empty.csv", "name,x,y,z,qx,qy,qz,qw\n");
    let nan = write("nan.csv", "g1,0.0,0.0,nan,1.0,0.0,0.0,0.0\n");
    let far = write(
        "far.csv",
        "0.0,0.0,1e308,1.0,0.0,0.0,0.0\n0.1,0.0,0.0,1.0,0.0,0.0,0.0\n",
    );
    let xacro = write(
        "robot.urdf.xacro",
        "<?xml version=\"1.0\"?>\n<robot xmlns:xacro=\"http://www.ros.org/wiki/xacro\" name=\"r\">\n<xacro:include filename=\"$(find x)/a.xacro\"/>\n</robot>\n",
    );
    let broken = write("broken.urdf", "<robot name=\"r\"><link name=\"a\"></robot>");
    let u = urdf();
    let gf = |f: &str| format!("grasp_files = [\"{f}\"]\n\n[robot]");
    let cases: Vec<(&str, Vec<(&str, String)>, Vec<&str>)> = vec![
        (
            "a grasp row with a letter",
            vec![(grasp_patch, String::new()), ("[robot]", gf(&letter))],
            vec!["letter.csv", "row 2", "column 3"],
        ),
        (
            "the only grasp row has a letter",
            vec![(grasp_patch, String::new()), ("[robot]", gf(&only_letter))],
            vec!["only.csv", "row 1"],
        ),
        (
            "a grasp file with a header only",
            vec![(grasp_patch, String::new()), ("[robot]", gf(&empty))],
            vec!["empty.csv", "no grasps"],
        ),
        (
            "a grasp row with NaN",
            vec![(grasp_patch, String::new()), ("[robot]", gf(&nan))],
            vec!["nan.csv", "row 1"],
        ),
        (
            "a missing grasp file",
            vec![
                (grasp_patch, String::new()),
                ("[robot]", gf("/nonexistent/g.csv")),
            ],
            vec!["grasp_files[0]", "No such file"],
        ),
        (
            "a trajectory row at 1e308",
            vec![(
                "waypoints = [ { xyz = [0.45, -0.1, 0.3] }, { xyz = [0.45, 0.1, 0.3] } ]\nsamples = 20",
                format!("csv = \"{far}\""),
            )],
            vec!["far.csv", "row 1"],
        ),
        (
            "a xacro file",
            vec![(u.as_str(), xacro.clone())],
            vec!["xacro", "expand it"],
        ),
        (
            "a broken URDF",
            vec![(u.as_str(), broken.clone())],
            vec!["broken.urdf", "malformed URDF"],
        ),
    ];
    for (case, patch, needles) in &cases {
        let name = case.replace(' ', "_");
        let patch: Vec<(&str, &str)> = patch.iter().map(|(a, b)| (*a, b.as_str())).collect();
        let p = scene(&d, &name, &patch);
        refused(case, &["check", &p], needles);
    }
    // a file that does not exist: its OS error once, in words
    let (code, _, err) = run_limited(&["check", "/nonexistent/scene.toml"], None);
    assert_eq!(code, 2);
    assert_eq!(err.matches("No such file or directory").count(), 1, "{err}");
    assert!(
        err.contains("/nonexistent/scene.toml: cannot read"),
        "{err}"
    );
}

#[test]
fn hostile_flags_are_refused_naming_the_flag() {
    let _guard = temp_lock();
    let d = dir("flags");
    let p = scene(&d, "ok", &[]);
    let u = urdf();
    let chain = [
        "--urdf",
        u.as_str(),
        "--base",
        "panda_link0",
        "--tip",
        "panda_hand_tcp",
    ];
    let ik = |extra: &[&str]| -> Vec<String> {
        let mut v: Vec<String> = ["ik"]
            .iter()
            .chain(chain.iter())
            .map(|s| s.to_string())
            .collect();
        v.extend(extra.iter().map(|s| s.to_string()));
        v
    };
    let file = d.join("a-file");
    std::fs::write(&file, "x").unwrap();
    let cases: Vec<(&str, Vec<String>, Vec<&str>)> = vec![
        (
            "IK target at 1e308",
            ik(&["--pose", "1e308,0,0.4,1,0,0,0", "--json"]),
            vec!["--pose", "1e308"],
        ),
        (
            "IK target NaN",
            ik(&["--pose", "0.4,NaN,0.4,1,0,0,0"]),
            vec!["--pose"],
        ),
        (
            "IK target of 6 numbers",
            ik(&["--pose", "0.4,0,0.4,1,0,0"]),
            vec!["--pose", "7 numbers"],
        ),
        (
            "IK zero quaternion",
            ik(&["--pose", "0.4,0,0.4,0,0,0,0"]),
            vec!["--pose", "zero length"],
        ),
        (
            "IK restarts -1",
            ik(&["--pose", "0.4,0,0.4,1,0,0,0", "--restarts", "-1"]),
            vec!["--restarts", "at least 0"],
        ),
        (
            "IK tolerance -1",
            ik(&["--pose", "0.4,0,0.4,1,0,0,0", "--tolerance", "-1"]),
            vec!["tolerance", "-1"],
        ),
        (
            "IK tolerance 0",
            ik(&["--pose", "0.4,0,0.4,1,0,0,0", "--tolerance", "0"]),
            vec!["tolerance"],
        ),
        (
            "IK restarts 1e9",
            ik(&["--pose", "0.4,0,0.4,1,0,0,0", "--restarts", "1000000000"]),
            vec!["restarts", "cap"],
        ),
        (
            "FK wrong joint count",
            ["fk"]
                .iter()
                .chain(chain.iter())
                .map(|s| s.to_string())
                .chain(["--q".into(), "0,0".into()])
                .collect(),
            vec!["joint vector"],
        ),
        (
            "FK not a number",
            ["fk"]
                .iter()
                .chain(chain.iter())
                .map(|s| s.to_string())
                .chain(["--q".into(), "0,abc,0,0,0,0,0".into()])
                .collect(),
            vec!["--q", "element 2"],
        ),
        (
            "sweep --top -1",
            vec!["sweep".into(), p.clone(), "--top".into(), "-1".into()],
            vec!["--top", "at least 1"],
        ),
        (
            "sweep --top 0",
            vec!["sweep".into(), p.clone(), "--top".into(), "0".into()],
            vec!["--top", "at least 1"],
        ),
        (
            "sweep --backend foo",
            vec!["sweep".into(), p.clone(), "--backend".into(), "foo".into()],
            vec!["--backend", "foo"],
        ),
        (
            "sweep --adapter no such",
            vec![
                "sweep".into(),
                p.clone(),
                "--backend".into(),
                "gpu".into(),
                "--adapter".into(),
                "no-such-card".into(),
            ],
            vec!["no-such-card"],
        ),
        (
            "sweep --adapter 99",
            vec![
                "sweep".into(),
                p.clone(),
                "--backend".into(),
                "gpu".into(),
                "--adapter".into(),
                "99".into(),
            ],
            vec!["--adapter 99"],
        ),
        (
            "sweep --plot onto a file",
            vec![
                "sweep".into(),
                p.clone(),
                "--backend".into(),
                "cpu".into(),
                "--plot".into(),
                file.display().to_string(),
            ],
            vec!["a-file", "not a folder"],
        ),
        (
            "sweep --json into a missing folder",
            vec![
                "sweep".into(),
                p.clone(),
                "--backend".into(),
                "cpu".into(),
                "--json".into(),
                "/nonexistent/dir/out.json".into(),
            ],
            vec!["/nonexistent/dir/out.json", "cannot write"],
        ),
        (
            "sweep --csv onto a folder",
            vec![
                "sweep".into(),
                p.clone(),
                "--backend".into(),
                "cpu".into(),
                "--csv".into(),
                d.display().to_string(),
            ],
            vec!["is a folder"],
        ),
        (
            "sweep over the memory budget",
            vec![
                "sweep".into(),
                p.clone(),
                "--backend".into(),
                "cpu".into(),
                "--max-memory".into(),
                "1K".into(),
            ],
            vec!["memory budget", "trajectory.samples"],
        ),
        (
            "--max-memory nonsense",
            vec![
                "sweep".into(),
                p.clone(),
                "--max-memory".into(),
                "lots".into(),
            ],
            vec!["--max-memory", "lots"],
        ),
        (
            "bench --grasps 0",
            vec!["bench".into(), "--grasps".into(), "0".into()],
            vec!["--grasps", "at least 1"],
        ),
        (
            "bench --steps 1",
            vec!["bench".into(), "--steps".into(), "1".into()],
            vec!["--steps", "at least 2"],
        ),
        (
            "bench --tolerance -1",
            vec![
                "bench".into(),
                "--grasps".into(),
                "10".into(),
                "--tolerance".into(),
                "-1".into(),
                "--no-scaling".into(),
            ],
            vec!["tolerance"],
        ),
        (
            "bench --bandwidth -1",
            vec![
                "bench".into(),
                "--grasps".into(),
                "10".into(),
                "--bandwidth".into(),
                "-1".into(),
                "--no-scaling".into(),
            ],
            vec!["--bandwidth", "positive"],
        ),
        (
            "bench ik --samples 0",
            vec!["bench".into(), "ik".into(), "--samples".into(), "0".into()],
            vec!["--samples", "at least 1"],
        ),
        (
            "bench ik --samples 1e9",
            vec![
                "bench".into(),
                "ik".into(),
                "--samples".into(),
                "1000000000".into(),
            ],
            vec!["memory budget", "--samples"],
        ),
        (
            "bench cost --points 0",
            vec!["bench".into(), "cost".into(), "--points".into(), "0".into()],
            vec!["--points", "at least 1"],
        ),
        (
            "bench cost --sizes 1e8",
            vec![
                "bench".into(),
                "cost".into(),
                "--sizes".into(),
                "100000000".into(),
            ],
            vec!["memory budget", "--sizes"],
        ),
        (
            "bench cost --sizes 0",
            vec!["bench".into(), "cost".into(), "--sizes".into(), "0".into()],
            vec!["--sizes", "element 1"],
        ),
        (
            "bench cost --sizes -5",
            vec!["bench".into(), "cost".into(), "--sizes".into(), "-5".into()],
            vec!["--sizes"],
        ),
        (
            "live without a source",
            vec!["live".into(), p.clone(), "--backend".into(), "cpu".into()],
            vec!["--track", "--stdin"],
        ),
        (
            "live with a missing track",
            vec![
                "live".into(),
                p.clone(),
                "--backend".into(),
                "cpu".into(),
                "--track".into(),
                "/nonexistent/t.csv".into(),
            ],
            vec!["/nonexistent/t.csv", "cannot read"],
        ),
    ];
    let before = temp_entries();
    for (case, args, needles) in &cases {
        let args: Vec<&str> = args.iter().map(|s| s.as_str()).collect();
        refused(case, &args, needles);
    }
    assert_eq!(temp_entries(), before, "temporary files left behind");
}

#[test]
fn a_killed_bench_leaves_nothing_behind() {
    use std::os::unix::process::ExitStatusExt;
    let _guard = temp_lock();
    let before = temp_entries();
    // the bench builds its scene in memory: killed mid-run, it has nothing to leave
    let mut child = Command::new(BIN)
        .args(["bench", "--grasps", "3000", "--no-scaling"])
        .current_dir(common::root())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(1500));
    child.kill().unwrap();
    assert_eq!(child.wait().unwrap().signal(), Some(9));
    assert_eq!(
        temp_entries(),
        before,
        "a killed bench left temporary files"
    );
    // a temporary folder a killed process left (the criterion benches make one) goes
    // with the next one made
    let stale = std::env::temp_dir().join("postgrasp-bench-4000000-0");
    std::fs::create_dir_all(&stale).unwrap();
    let fresh = postgrasp::bench::TempDir::new("bench").unwrap();
    assert!(!stale.exists(), "the dead process's folder is still there");
    drop(fresh);
    assert_eq!(temp_entries(), before);
}

#[test]
fn hostile_inputs_with_a_valid_answer_get_it() {
    let d = dir("valid");
    let u = urdf();
    let chain = [
        "--urdf",
        u.as_str(),
        "--base",
        "panda_link0",
        "--tip",
        "panda_hand_tcp",
    ];
    // a quaternion with huge components is a valid rotation: the same answer as unit
    let ik_json = |pose: &str| -> serde_json::Value {
        let mut args: Vec<&str> = vec!["ik"];
        args.extend(chain);
        args.extend(["--pose", pose, "--json"]);
        let (code, out, err) = run_limited(&args, None);
        assert_eq!(code, 0, "{err}");
        serde_json::from_str(&out).unwrap()
    };
    let unit = ik_json("0.4,0.1,0.5,0.7071067811865476,0.7071067811865476,0,0");
    let huge = ik_json("0.4,0.1,0.5,1e200,1e200,0,0");
    assert_eq!(unit["converged"], true);
    assert_eq!(huge["converged"], true);
    assert_eq!(unit["q"], huge["q"]);
    // live: a line far past the length cap is answered with an error and skipped
    let track = scene(&d, "live", &[]);
    let mut input = String::from("{\"t\": 0, \"obstacles\": {\"box\": {\"planes\": [");
    while input.len() < (5 << 20) {
        input.push_str("[0, 0, 1, 0.1],");
    }
    input.push_str(
        "[0, 0, 1, 0.1]]}}}\n{\"t\": 1, \"obstacles\": {\"box\": {\"xyz\": [2, 2, 2]}}}\n",
    );
    let (code, out, err) = run_limited(
        &["live", &track, "--backend", "cpu", "--stdin"],
        Some(input.as_bytes()),
    );
    assert_eq!(code, 0, "{err}");
    let lines: Vec<serde_json::Value> = out
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 2, "{out}");
    assert!(lines[0]["error"].as_str().unwrap().contains("longer than"));
    assert_eq!(lines[1]["t"], 1.0);
    // too many planes in one live update
    let mut many = String::from("{\"t\": 0, \"obstacles\": {\"box\": {\"planes\": [");
    for i in 0..600 {
        many.push_str(&format!("[0, 0, 1, {}],", 0.1 + i as f64 * 1e-3));
    }
    many.push_str("[0, 0, 1, 0.1]]}}}\n");
    let (code, out, _) = run_limited(
        &["live", &track, "--backend", "cpu", "--stdin"],
        Some(many.as_bytes()),
    );
    assert_eq!(code, 0);
    assert!(out.contains("at most 512"), "{out}");
    // a reader that closes early: a quiet end, no panic message
    let (_, _, err) = run_limited(&["check", &track, "--json"], None);
    assert!(!err.contains("panicked"));
    let status = Command::new("sh")
        .arg("-c")
        .arg(format!(
            "\"{BIN}\" check '{track}' --json | head -c 1 >/dev/null; echo ${{PIPESTATUS:-}}"
        ))
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&status.stderr);
    assert!(
        !err.contains("panicked") && !err.contains("Broken pipe"),
        "{err}"
    );
}

/// A .npy header (v1.0) of `shape` (f8, C order) with `values` after it.
fn npy(shape: &str, values: &[f64]) -> Vec<u8> {
    let mut h = format!("{{'descr': '<f8', 'fortran_order': False, 'shape': {shape}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend((h.len() as u16).to_le_bytes());
    out.extend(h.as_bytes());
    for v in values {
        out.extend(v.to_le_bytes());
    }
    out
}

#[test]
fn round_two_files_from_the_wild_are_refused_naming_what_is_wrong() {
    let d = dir("round2");
    let obj = common::root().join("assets/objects/can.obj");
    let obj = obj.to_str().unwrap();
    // point clouds: a binary PCD with COUNT 0 fields, a SIZE that wraps, a point at 1e308
    let pcd = |name: &str, size: &str, count: &str, body: &[u8]| {
        let mut b = format!(
            "VERSION 0.7\nFIELDS x y z\nSIZE {size}\nTYPE F F F\nCOUNT {count}\nWIDTH 1\nHEIGHT 1\nPOINTS 1\nDATA binary\n"
        )
        .into_bytes();
        b.extend(body);
        let p = d.join(name);
        std::fs::write(&p, b).unwrap();
        p.display().to_string()
    };
    let body: Vec<u8> = [0.1f32, 0.2, 0.3]
        .iter()
        .flat_map(|v| v.to_le_bytes())
        .collect();
    let c0 = pcd("count0.pcd", "4 4 4", "0 0 0", &body);
    refused("pcd COUNT 0", &["grasps", &c0], &["count0.pcd", "COUNT 0"]);
    let big = pcd("size.pcd", "18446744073709551615 4 4", "1 1 1", &body);
    refused("pcd SIZE wraps", &["grasps", &big], &["size.pcd", "SIZE"]);
    let far = d.join("far.xyz");
    std::fs::write(&far, "0 0 0\n1e308 0 0\n0 1 0\n0 0 1\n").unwrap();
    let far_scene = scene(
        &d,
        "far",
        &[(
            "box = { centre = [0.2, 0.45, 0.2], size = [0.1, 0.1, 0.1] }",
            &format!("cloud = {{ file = \"{}\", voxel = 0.02 }}", far.display()),
        )],
    );
    refused(
        "cloud at 1e308",
        &["sweep", &far_scene],
        &["far.xyz", "point 1"],
    );

    // an .npy whose shape overflows when multiplied; a GraspNet width below zero
    let huge = d.join("huge.npy");
    std::fs::write(&huge, npy("(1152921504606846977, 4, 4)", &[])).unwrap();
    let s = scene(
        &d,
        "huge",
        &[(
            "[robot]",
            &format!("grasp_files = [\"{}\"]\n\n[robot]", huge.display()),
        )],
    );
    refused(
        "npy shape overflow",
        &["sweep", &s],
        &["huge.npy", "too large"],
    );
    let mut row = vec![0.9, -0.05, 0.02, 0.02];
    row.extend([
        1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0, 0.0, -1.0,
    ]);
    let gn = d.join("graspnet.npy");
    std::fs::write(&gn, npy("(1, 17)", &row)).unwrap();
    let s = scene(
        &d,
        "graspnet",
        &[(
            "[robot]",
            &format!("grasp_files = [\"{}\"]\n\n[robot]", gn.display()),
        )],
    );
    refused(
        "graspnet width < 0",
        &["sweep", &s],
        &["graspnet.npy", "width"],
    );

    // a synthesis count beyond the scene's grasp cap: refused at once, not a hang
    refused(
        "--count 1e9",
        &["grasps", obj, "--count", "1000000000"],
        &["count", "10000000"],
    );

    // a URDF environment with a negative box size
    let env = d.join("env.urdf");
    std::fs::write(
        &env,
        r#"<robot name="cell"><link name="bench"><collision><geometry><box size="-0.05 0.2 0.2"/></geometry></collision></link></robot>"#,
    )
    .unwrap();
    let s = scene(
        &d,
        "env",
        &[(
            "box = { centre = [0.2, 0.45, 0.2], size = [0.1, 0.1, 0.1] }",
            &format!("urdf = {{ file = \"{}\" }}", env.display()),
        )],
    );
    refused(
        "urdf env box < 0",
        &["sweep", &s],
        &["env.urdf", "bench", "negative"],
    );

    // a learned model whose opening is negative
    let model = d.join("model.json");
    std::fs::write(
        &model,
        r#"{"version": 1, "hand": "panda_hand", "tcp": "panda_hand_tcp", "width": -0.05, "links": []}"#,
    )
    .unwrap();
    refused(
        "model opening < 0",
        &[
            "grasps",
            obj,
            "--method",
            "learned",
            "--model",
            model.to_str().unwrap(),
        ],
        &["model.json", "width -0.05"],
    );

    // a manifest whose two scenes would write one report
    std::fs::create_dir_all(d.join("x")).unwrap();
    scene(&d.join("x"), "y", &[]);
    scene(&d, "x__y", &[]);
    let m = d.join("scenes.txt");
    std::fs::write(&m, "x/y.toml\nx__y.toml\n").unwrap();
    let out = d.join("out");
    refused(
        "manifest name clash",
        &[
            "sweep",
            "--manifest",
            m.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
        ],
        &["x__y.json", "x/y.toml", "x__y.toml"],
    );
    assert!(!out.join("x__y.json").exists(), "nothing swept");

    // a mesh obstacle that is a named pipe: refused by its type, never read
    #[cfg(unix)]
    {
        let fifo = d.join("pipe.obj");
        let ok = Command::new("mkfifo")
            .arg(&fifo)
            .status()
            .is_ok_and(|s| s.success());
        if ok {
            let s = scene(
                &d,
                "fifo",
                &[(
                    "box = { centre = [0.2, 0.45, 0.2], size = [0.1, 0.1, 0.1] }",
                    &format!("mesh = {{ file = \"{}\" }}", fifo.display()),
                )],
            );
            refused(
                "mesh fifo",
                &["sweep", &s],
                &["pipe.obj", "not a regular file"],
            );
        }
    }
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn a_grasp_wider_than_the_gripper_opens_is_infeasible_with_that_reason() {
    let d = dir("wide");
    let csv = d.join("grasps.csv");
    std::fs::write(
        &csv,
        "name,x,y,z,qx,qy,qz,qw,width,quality\nnarrow,0,0,0,1,0,0,0,0.04,0.3\nwide,0,0,0,1,0,0,0,0.5,0.3\n",
    )
    .unwrap();
    let s = scene(
        &d,
        "wide",
        &[
            (
                "[robot]",
                &format!("grasp_files = [\"{}\"]\n\n[robot]", csv.display()),
            ),
            (
                "[[grasps]]\nname = \"top\"\npose = { xyz = [0.0, 0.0, 0.0], rpy = [3.141592653589793, 0.0, 0.0] }\n",
                "",
            ),
        ],
    );
    let (code, out, err) = run_limited(&["sweep", &s, "--backend", "cpu", "--json", "-"], None);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let g = |n: &str| {
        v["grasps"]
            .as_array()
            .unwrap()
            .iter()
            .find(|g| g["name"] == n)
            .unwrap()
            .clone()
    };
    assert_eq!(g("wide")["feasible"], false);
    let why = g("wide")["infeasible_reason"].as_str().unwrap().to_string();
    assert!(
        why.contains("0.5000 m wide") && why.contains("0.0800"),
        "{why}"
    );
    assert_eq!(g("narrow")["feasible"], true, "{}", g("narrow"));
    let _ = std::fs::remove_dir_all(&d);
}

#[test]
fn careless_inputs_get_a_hint_or_a_named_flag() {
    // an object in millimetres: grasps still come, with a hint on stderr
    let can = common::root().join("assets/objects/can.obj");
    let (code, _out, err) = run_limited(
        &[
            "grasps",
            can.to_str().unwrap(),
            "--scale",
            "1000",
            "--count",
            "3",
            "--json",
            "-",
        ],
        None,
    );
    assert!(code == 0 || code == 2, "{err}");
    assert!(
        err.contains("millimetres") && err.contains("scale = 0.001"),
        "{err}"
    );
    let (_, _, err) = run_limited(&["grasps", can.to_str().unwrap(), "--count", "3"], None);
    assert!(
        !err.contains("millimetres"),
        "a plausible object has no hint: {err}"
    );
    // fk with a joint vector of the wrong length names --q
    refused(
        "fk --q short",
        &[
            "fk",
            "--urdf",
            &urdf(),
            "--base",
            "panda_link0",
            "--tip",
            "panda_hand_tcp",
            "--q",
            "0.1,0.2",
        ],
        &["--q", "7 joints"],
    );
    // a robot whose meshes were all skipped: the scene says so
    let d = dir("skipped");
    std::fs::write(d.join("arm.urdf"), std::fs::read_to_string(urdf()).unwrap()).unwrap();
    let s = scene(
        &d,
        "skipped",
        &[(
            &format!("urdf = \"{}\"", urdf()),
            &format!(
                "urdf = \"{}\"\nmissing_meshes = \"skip\"",
                d.join("arm.urdf").display()
            ),
        )],
    );
    let (code, out, err) = run_limited(&["check", &s, "--json"], None);
    assert_eq!(code, 0, "{err}");
    let v: serde_json::Value = serde_json::from_str(&out).unwrap();
    let w: Vec<&str> = v["warnings"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_str().unwrap())
        .collect();
    assert!(
        w.iter()
            .any(|x| x.contains("collision meshes were skipped")),
        "{w:?}"
    );
    let _ = std::fs::remove_dir_all(&d);
}

/// A long sweep writing `out.json` where an earlier one lies, stopped by `signal`
/// (`TERM` or `INT`) while it runs: it exits 128 + the signal, the earlier file is
/// untouched and no temporary file is left.
fn interrupted_sweep(signal: &str, code: i32) {
    let d = dir(&format!("signal-{signal}"));
    let o = postgrasp::bench::PipelineOptions {
        grasps: 20_000,
        samples: 1000,
        boxes: 4,
        ..Default::default()
    };
    let scene = postgrasp::bench::write_synthetic_scene(&d, &o).unwrap();
    let out = d.join("out.json");
    std::fs::write(&out, b"{\"earlier\": true}").unwrap();
    let mut child = Command::new(BIN)
        .arg("sweep")
        .arg(&scene)
        .args(["--backend", "cpu", "--quiet", "--json"])
        .arg(&out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    std::thread::sleep(Duration::from_millis(800));
    assert!(
        child.try_wait().unwrap().is_none(),
        "the sweep ended before the signal: make it longer"
    );
    let sent = Command::new("kill")
        .args([&format!("-{signal}"), &child.id().to_string()])
        .status()
        .unwrap();
    assert!(sent.success());
    let status = child.wait().unwrap();
    assert_eq!(status.code(), Some(code), "SIG{signal}: {status:?}");
    assert_eq!(std::fs::read(&out).unwrap(), b"{\"earlier\": true}");
    let left: Vec<String> = std::fs::read_dir(&d)
        .unwrap()
        .flatten()
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.contains(".tmp"))
        .collect();
    assert!(left.is_empty(), "SIG{signal} left {left:?}");
}

#[test]
fn sigterm_and_sigint_leave_earlier_outputs_and_no_temporary_files() {
    interrupted_sweep("TERM", 143);
    interrupted_sweep("INT", 130);
}

#[test]
fn world_files_and_compressed_clouds_from_the_wild_are_refused() {
    let d = dir("worlds");
    let write = |n: &str, bytes: &[u8]| {
        let p = d.join(n);
        std::fs::write(&p, bytes).unwrap();
        p.display().to_string()
    };
    // an alias bomb hidden in fields that are read and dropped: 10^10 nodes if expanded
    let mut bomb = String::from("cuboid:\n");
    for k in 0..10 {
        let list = if k == 0 {
            "[\"x\",\"x\",\"x\",\"x\",\"x\",\"x\",\"x\",\"x\",\"x\",\"x\"]".to_string()
        } else {
            format!("[{}]", vec![format!("*a{}", k - 1); 10].join(","))
        };
        bomb.push_str(&format!(
            "  c{k}:\n    dims: [1, 1, 1]\n    pose: [0, 0, {k}, 1, 0, 0, 0]\n    color: &a{k} {list}\n"
        ));
    }
    let bomb = write("bomb.yml", bomb.as_bytes());
    let binary = write("binary.yml", &[0xff, 0xfe, 0x00, 0x12, 0x80]);
    let huge = write("huge.scene", b"s\n* m\n1\nmesh\n99999999999 1\n");
    let cut = write("cut.scene", b"s\n* b\n0.1 0 0\n0 0 0 1\n1\nbox\n0.1 0.1\n");
    let nan = write(
        "nan.scene",
        b"s\n* b\n1\nsphere\nnan\n0 0 0\n0 0 0 1\n0 0 0 0\n.\n",
    );
    // a compressed PCD whose header claims 4 GB unpacked
    let mut pcd = b"VERSION 0.7\nFIELDS x y z\nSIZE 4 4 4\nTYPE F F F\nCOUNT 1 1 1\nWIDTH 2\nHEIGHT 1\nPOINTS 2\nDATA binary_compressed\n".to_vec();
    pcd.extend(8u32.to_le_bytes());
    pcd.extend(u32::MAX.to_le_bytes());
    pcd.extend([0u8; 8]);
    let pcd = write("big.pcd", &pcd);
    let box_line = "box = { centre = [0.2, 0.45, 0.2], size = [0.1, 0.1, 0.1] }";
    let cases: Vec<(&str, String, Vec<&str>)> = vec![
        (
            "a YAML alias bomb",
            format!("world = \"{bomb}\""),
            vec!["bomb.yml", "budget"],
        ),
        (
            "a world file of binary junk",
            format!("world = \"{binary}\""),
            vec!["binary.yml", "UTF-8"],
        ),
        (
            "a scene mesh of 1e11 vertices",
            format!("scene = \"{huge}\""),
            vec!["huge.scene", "line 5", "more than"],
        ),
        (
            "a scene cut short",
            format!("scene = \"{cut}\""),
            vec!["cut.scene", "line 7", "ends"],
        ),
        (
            "a NaN sphere",
            format!("scene = \"{nan}\""),
            vec!["nan.scene", "line 5", "not finite"],
        ),
        (
            "a PCD claiming 4 GB",
            format!("cloud = {{ file = \"{pcd}\", voxel = 0.02 }}"),
            vec!["big.pcd", "unpacks to"],
        ),
    ];
    for (case, entry, needles) in &cases {
        let p = scene(&d, &case.replace(' ', "_"), &[(box_line, entry.as_str())]);
        refused(case, &["check", &p], needles);
    }
    // a world file that is a pipe is refused by its type, without blocking
    #[cfg(unix)]
    {
        let fifo = d.join("fifo.yml");
        let _ = std::fs::remove_file(&fifo);
        let made = std::process::Command::new("mkfifo").arg(&fifo).status();
        if made.is_ok_and(|s| s.success()) {
            let p = scene(
                &d,
                "fifo",
                &[(box_line, &format!("world = \"{}\"", fifo.display()))],
            );
            refused(
                "a FIFO world file",
                &["check", &p],
                &["fifo.yml", "not a regular file"],
            );
        }
    }
}

//! Live re-scoring: frame by frame equal to a fresh sweep with the obstacle moved;
//! bad track rows refused with their row; the JSON-lines loop answers every line.

mod common;

use std::io::Write;
use std::path::PathBuf;
use std::process::{Command, Stdio};

use postgrasp::cost::CostBackend;
use postgrasp::cost::gpu::{GpuBackend, GpuOptions};
use postgrasp::cost::reference::ReferenceBackend;
use postgrasp::live::{Live, ObstacleUpdate, read_track};
use postgrasp::scene::Scene;
use postgrasp::sweep::{self, SweepOptions};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn scene() -> Scene {
    Scene::load(&root().join("assets/scenes/fig7_live.toml")).unwrap()
}

/// Costs of a fresh sweep with the obstacles at the frame's state.
fn fresh(
    scene: &Scene,
    planes: &[Vec<[f64; 4]>],
    backend: &mut dyn CostBackend,
) -> Vec<Option<f64>> {
    let mut s = scene.clone();
    for (o, p) in s.obstacles.iter_mut().zip(planes) {
        o.planes = p.clone();
    }
    let r = sweep::run(&s, backend, &SweepOptions::default()).unwrap();
    r.grasps.iter().map(|g| g.cost).collect()
}

fn check(backend_live: &mut dyn CostBackend, backend_fresh: &mut dyn CostBackend, exact: bool) {
    let scene = scene();
    let frames = read_track(&scene, &root().join("assets/scenes/fig7_track.csv")).unwrap();
    assert_eq!(frames.len(), 91);
    let mut live = Live::new(&scene, backend_live, &SweepOptions::default()).unwrap();
    let mut bests = std::collections::BTreeSet::new();
    let mut colliding_frames = 0;
    for (k, f) in frames.iter().enumerate() {
        let r = live.frame(backend_live, f).unwrap();
        bests.insert(r.best);
        colliding_frames += r.collision_free.contains(&Some(false)) as usize;
        if k % 9 != 0 {
            continue;
        }
        let want = fresh(&scene, live.planes(), backend_fresh);
        for (g, (a, b)) in r.costs.iter().zip(&want).enumerate() {
            let (a, b) = (a.unwrap(), b.unwrap());
            if exact {
                assert_eq!(a.to_bits(), b.to_bits(), "frame {k} grasp {g}: {a} vs {b}");
            } else {
                assert!(
                    (a - b).abs() <= 1e-5 * b.abs() + 1e-6,
                    "frame {k} grasp {g}: {a} vs {b}"
                );
            }
        }
    }
    // the box crosses, leaves and comes back: collisions come and go, the best changes
    assert!(
        colliding_frames > 10 && colliding_frames < 80,
        "{colliding_frames}"
    );
    assert!(bests.len() >= 2, "{bests:?}");
}

#[test]
fn live_cpu_equals_fresh_sweeps_frame_by_frame() {
    check(
        &mut ReferenceBackend::new(),
        &mut ReferenceBackend::new(),
        true,
    );
}

fn gpu() -> Option<GpuBackend> {
    common::gpu(&GpuOptions::default())
}

#[test]
fn live_gpu_equals_fresh_sweeps_frame_by_frame() {
    let Some(mut a) = gpu() else { return };
    let Some(mut b) = gpu() else { return };
    // GPU live against fresh GPU sweeps (the same kernel: the same numbers) ...
    check(&mut a, &mut b, true);
    // ... and against fresh CPU sweeps, within the equivalence tolerance
    check(&mut a, &mut ReferenceBackend::new(), false);
}

#[test]
fn bad_track_rows_are_refused_with_the_row() {
    let scene = scene();
    let dir = std::env::temp_dir().join(format!("postgrasp-track-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let cases = [
        (
            "t,obstacle,x,y,z,qx,qy,qz,qw\n0,box,0,0,0,0,0,0,1\n0.1,shelf,0,0,0,0,0,0,1\n",
            "row 3",
            "'shelf'",
        ),
        (
            "0,box,0,0,0,0,0,0,1\n0.1,box,0,zero,0,0,0,0,1\n",
            "row 2",
            "column 4",
        ),
        (
            "0,box,0,0,0,0,0,0,1\n0.2,box,0,0,0,0,0,0,1\n0.1,box,0,0,0,0,0,0,1\n",
            "row 3",
            "before",
        ),
        ("0,box,0,0,0,0,0,1\n", "row 1", "7 numbers"),
        ("0,box,0,0,0,0,0,0,0\n", "row 1", "zero-length"),
        ("0,box,planes,0,0,0,1\n", "row 1", "zero normal"),
        ("0,box,planes,0,0,1\n", "row 1", "groups of 4"),
        ("0,box,nan,0,0,0,0,0,1\n", "row 1", "not finite"),
    ];
    for (i, (text, row, needle)) in cases.iter().enumerate() {
        let p = dir.join(format!("t{i}.csv"));
        std::fs::write(&p, text).unwrap();
        let e = read_track(&scene, &p).unwrap_err().to_string();
        assert!(
            e.contains(&format!("t{i}.csv")) && e.contains(row) && e.contains(needle),
            "{i}: {e}"
        );
    }
    let p = dir.join("ok.csv");
    std::fs::write(
        &p,
        "0,box,0.5,0,0.6,0,0,0,1\n0,box,planes,0,0,1,0.2\n1,box,0.4,0,0.6,0,0,0,1\n",
    )
    .unwrap();
    let f = read_track(&scene, &p).unwrap();
    assert_eq!(f.len(), 2);
    assert_eq!(f[0].updates.len(), 2);
    assert!(matches!(f[0].updates[1].1, ObstacleUpdate::Planes(_)));
}

#[test]
fn json_lines_mode_answers_every_line() {
    let mut child = Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args([
            "live",
            "assets/scenes/fig7_live.toml",
            "--stdin",
            "--backend",
            "cpu",
        ])
        .current_dir(root())
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let input = concat!(
        "{\"t\": 0.5, \"obstacles\": {\"box\": {\"xyz\": [0.45, 0.0, 0.62], \"rpy\": [0, 0, 0.3]}}}\n",
        "this is not json\n",
        "{\"t\": 1, \"obstacles\": {\"crate\": {\"xyz\": [0, 0, 0]}}}\n",
        "{\"t\": 1, \"obstacles\": {\"box\": {\"xyz\": [2.0, 2.0, 2.0]}}, \"extra\": 1}\n",
        "{\"t\": 2, \"obstacles\": {\"box\": {\"xyz\": [2.0, 2.0, 2.0], \"quat\": [0, 0, 0, 1]}}}\n",
        "{\"obstacles\": {\"box\": {\"xyz\": [2.0, 2.0, 2.0]}}}\n",
        "{\"t\": 1.5, \"obstacles\": {\"box\": {\"xyz\": [2.0, 2.0, 2.0]}}}\n",
    );
    child
        .stdin
        .take()
        .unwrap()
        .write_all(input.as_bytes())
        .unwrap();
    let out = child.wait_with_output().unwrap();
    assert!(out.status.success());
    let lines: Vec<serde_json::Value> = String::from_utf8(out.stdout)
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect();
    assert_eq!(lines.len(), 7, "one answer per line");
    // a line without t, and a t that goes back in time, are errors, not guesses
    assert!(
        lines[5]["error"].as_str().unwrap().contains("no \"t\""),
        "{}",
        lines[5]
    );
    assert!(
        lines[6]["error"]
            .as_str()
            .unwrap()
            .contains("before the previous"),
        "{}",
        lines[6]
    );
    assert_eq!(lines[6]["line"], 7);
    assert_eq!(lines[0]["t"], 0.5);
    assert_eq!(lines[0]["costs"].as_array().unwrap().len(), 6);
    assert!(lines[1]["error"].as_str().unwrap().contains("not JSON"));
    assert_eq!(lines[1]["line"], 2);
    assert!(lines[2]["error"].as_str().unwrap().contains("'crate'"));
    assert!(lines[3]["error"].as_str().unwrap().contains("'extra'"));
    assert_eq!(lines[4]["t"], 2.0);
    // the box far away: nothing collides, the costs drop
    assert!(
        lines[4]["collision_free"]
            .as_array()
            .unwrap()
            .iter()
            .all(|c| c == true)
    );
    assert!(lines[4]["costs"][0].as_f64().unwrap() < lines[0]["costs"][0].as_f64().unwrap());
}

#[test]
fn live_cli_writes_the_costs_csv_and_reports_the_rate() {
    let dir = std::env::temp_dir().join(format!("postgrasp-live-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let csv = dir.join("costs.csv");
    let out = Command::new(env!("CARGO_BIN_EXE_postgrasp"))
        .args([
            "live",
            "assets/scenes/fig7_live.toml",
            "--track",
            "assets/scenes/fig7_track.csv",
            "--backend",
            "cpu",
            "--quiet",
        ])
        .arg("--out")
        .arg(&csv)
        .current_dir(root())
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let text = String::from_utf8(out.stdout).unwrap();
    assert!(
        text.contains("frames/s") && text.contains("91 frames"),
        "{text}"
    );
    let rows = std::fs::read_to_string(&csv).unwrap();
    assert_eq!(rows.lines().count(), 92);
    assert!(rows.starts_with("t,best,best_name,1-side-x,"));
}

#[test]
fn the_best_grasp_by_a_scan_is_the_first_of_the_ranking() {
    use postgrasp::cost::RowCost;
    let row = |c: f64| RowCost {
        cost: c,
        colliding_samples: 0,
        min_clearance: 0.0,
        first_collision: None,
        profile: None,
        self_contact: None,
        object_contact: None,
    };
    let costs: Vec<RowCost> = [5.0, 2.0, 2.0, 9.0, 1.5, 1.5]
        .iter()
        .map(|c| row(*c))
        .collect();
    let cases: Vec<Vec<Option<usize>>> = vec![
        vec![Some(0), Some(1), Some(2), Some(3)],
        vec![Some(0), None, Some(2), Some(3)],
        vec![None, Some(4), Some(5), Some(1)],
        vec![None, None],
        vec![],
    ];
    for best in cases {
        let ranking = postgrasp::sweep::ranking(&best, &costs);
        assert_eq!(
            postgrasp::sweep::best_grasp(&best, &costs),
            ranking.first().copied(),
            "{best:?}"
        );
    }
    // and it is not a constant: a different cost changes the answer
    let mut other = costs.clone();
    other[3].cost = 0.1;
    let best = vec![Some(0), Some(1), Some(2), Some(3)];
    assert_eq!(postgrasp::sweep::best_grasp(&best, &other), Some(3));
}

/// A GPU lost mid-session (destroyed, as a driver reset would): the session goes on on
/// the CPU, says so, and every later frame equals a CPU-only session's, bit for bit.
#[test]
fn a_lost_gpu_hands_the_live_session_to_the_cpu() {
    let Some(mut gpu) = gpu() else { return };
    let scene = scene();
    let frames = read_track(&scene, &root().join("assets/scenes/fig7_track.csv")).unwrap();
    let mut cpu = postgrasp::cost::cpu::CpuBackend::new();
    let mut on_cpu = Live::new(&scene, &mut cpu, &SweepOptions::default()).unwrap();
    let mut live = Live::new(&scene, &mut gpu, &SweepOptions::default()).unwrap();
    let adapter = gpu.adapter().name.clone();
    for (k, f) in frames.iter().enumerate().take(30) {
        if k == 10 {
            gpu.destroy_device();
            // the lost device refuses work with a clear, typed error
            let e = gpu
                .score(
                    &postgrasp::batch::PackedObstacles::new(std::iter::empty()),
                    &Default::default(),
                )
                .unwrap_err();
            assert!(
                matches!(e, postgrasp::Error::DeviceLost { .. }) && e.to_string().contains("lost"),
                "{e}"
            );
        }
        let r = live.frame(&mut gpu, f).unwrap();
        let want = on_cpu.frame(&mut cpu, f).unwrap();
        match live.fallback() {
            None => assert!(k < 10, "frame {k}: no fallback after the loss"),
            Some(fb) => {
                assert!(k >= 10, "frame {k}: a fallback before the loss");
                assert_eq!(fb.at_t, frames[10].t);
                assert_eq!(fb.from, adapter);
                assert!(fb.to.starts_with("cpu"), "{}", fb.to);
                assert_eq!(r.costs, want.costs, "frame {k}");
                assert_eq!(r.best, want.best, "frame {k}");
            }
        }
    }
    assert!(live.take_fallback_backend().is_some());
}

/// Frames scored with two in flight on the GPU (`Live::track`: the next frame on the
/// device while this one is refined and ranked) equal frames scored one at a time, bit
/// for bit; a mix-up of which readback belongs to which frame would not.
#[test]
fn a_gpu_track_with_two_frames_in_flight_equals_frame_by_frame() {
    let Some(mut a) = gpu() else { return };
    let Some(mut b) = gpu() else { return };
    assert_eq!(a.max_in_flight(), 2);
    let scene = scene();
    let frames = read_track(&scene, &root().join("assets/scenes/fig7_track.csv")).unwrap();
    let mut one = Live::new(&scene, &mut b, &SweepOptions::default()).unwrap();
    let want: Vec<_> = frames
        .iter()
        .map(|f| one.frame(&mut b, f).unwrap())
        .collect();
    let mut live = Live::new(&scene, &mut a, &SweepOptions::default()).unwrap();
    let mut got = Vec::new();
    live.track(&mut a, &frames, |_, r| {
        got.push(r);
        Ok(())
    })
    .unwrap();
    assert_eq!(got.len(), want.len());
    for (k, (g, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(g.t, w.t, "frame {k}");
        assert_eq!(g.costs, w.costs, "frame {k}");
        assert_eq!(g.collision_free, w.collision_free, "frame {k}");
        assert_eq!(g.best, w.best, "frame {k}");
    }
    // the frames do differ (the box moves), so a shifted readback would be caught
    assert!(want.windows(2).any(|p| p[0].costs != p[1].costs));
    assert_ne!(want[1].costs, want[2].costs);
}

/// The GPU backend's scores in flight: at most two, in order, a profile alone, and a
/// plain `score` refused while any is pending; clear errors, no panic.
#[test]
fn gpu_scores_in_flight_are_bounded_and_come_back_in_order() {
    let Some(mut g) = gpu() else { return };
    let scene = scene();
    let prepared = sweep::prepare(&scene, &SweepOptions::default()).unwrap();
    g.load(prepared.batch.clone()).unwrap();
    let params = postgrasp::cost::CostParams {
        delta: scene.delta,
        profile: false,
    };
    let at = |x: f64| {
        let p = postgrasp::scene::box_planes([x, 0.0, 0.3], [0.1, 0.1, 0.3], &Default::default());
        postgrasp::batch::PackedObstacles::new([p.as_slice()])
    };
    let (o1, o2, o3) = (at(0.3), at(0.45), at(0.6));
    let want1 = g.score(&o1, &params).unwrap();
    let want2 = g.score(&o2, &params).unwrap();
    let want3 = g.score(&o3, &params).unwrap();
    assert_ne!(want1[0].cost, want2[0].cost);
    assert!(
        g.finish()
            .unwrap_err()
            .to_string()
            .contains("no score is in flight")
    );
    g.submit(&o1, &params).unwrap();
    g.submit(&o2, &params).unwrap();
    let e = g.submit(&o3, &params).unwrap_err().to_string();
    assert!(e.contains("already in flight"), "{e}");
    let e = g.score(&o3, &params).unwrap_err().to_string();
    assert!(e.contains("in flight"), "{e}");
    let got1 = g.finish().unwrap();
    g.submit(&o3, &params).unwrap();
    let got2 = g.finish().unwrap();
    let got3 = g.finish().unwrap();
    let costs = |v: &[postgrasp::cost::RowCost]| v.iter().map(|r| r.cost).collect::<Vec<_>>();
    assert_eq!(costs(&got1), costs(&want1));
    assert_eq!(costs(&got2), costs(&want2));
    assert_eq!(costs(&got3), costs(&want3));
    // a profile is scored alone
    let profiled = postgrasp::cost::CostParams {
        profile: true,
        ..params
    };
    g.submit(&o1, &params).unwrap();
    let e = g.submit(&o2, &profiled).unwrap_err().to_string();
    assert!(e.contains("profile"), "{e}");
    g.finish().unwrap();
    g.submit(&o2, &profiled).unwrap();
    assert!(g.submit(&o3, &params).is_err());
    let p = g.finish().unwrap();
    assert!(p[0].profile.is_some());
    // loading again drops whatever is in flight
    g.submit(&o1, &params).unwrap();
    g.load(prepared.batch.clone()).unwrap();
    assert!(g.finish().is_err());
    assert_eq!(costs(&g.score(&o1, &params).unwrap()), costs(&want1));
}

/// A backend that loses its GPU at its `at`-th submit, for the pipelined drill.
struct LoseAt {
    inner: GpuBackend,
    at: usize,
    submits: usize,
}

impl CostBackend for LoseAt {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn load(&mut self, batch: std::sync::Arc<postgrasp::batch::Batch>) -> postgrasp::Result<()> {
        self.inner.load(batch)
    }
    fn score(
        &mut self,
        o: &postgrasp::batch::PackedObstacles,
        p: &postgrasp::cost::CostParams,
    ) -> postgrasp::Result<Vec<postgrasp::cost::RowCost>> {
        self.inner.score(o, p)
    }
    fn max_in_flight(&self) -> usize {
        self.inner.max_in_flight()
    }
    fn submit(
        &mut self,
        o: &postgrasp::batch::PackedObstacles,
        p: &postgrasp::cost::CostParams,
    ) -> postgrasp::Result<()> {
        self.submits += 1;
        if self.submits == self.at {
            self.inner.destroy_device();
        }
        self.inner.submit(o, p)
    }
    fn finish(&mut self) -> postgrasp::Result<Vec<postgrasp::cost::RowCost>> {
        self.inner.finish()
    }
}

/// The device lost with frames in flight: those frames and the rest are scored on the
/// CPU, in order, each equal to a CPU-only session's, and the fallback says so.
#[test]
fn a_gpu_lost_with_frames_in_flight_hands_them_to_the_cpu() {
    let Some(inner) = gpu() else { return };
    let adapter = inner.adapter().name.clone();
    let mut g = LoseAt {
        inner,
        at: 12,
        submits: 0,
    };
    let scene = scene();
    let frames = read_track(&scene, &root().join("assets/scenes/fig7_track.csv")).unwrap();
    let frames = &frames[..30];
    let mut cpu = postgrasp::cost::cpu::CpuBackend::new();
    let mut on_cpu = Live::new(&scene, &mut cpu, &SweepOptions::default()).unwrap();
    let want: Vec<_> = frames
        .iter()
        .map(|f| on_cpu.frame(&mut cpu, f).unwrap())
        .collect();
    let mut live = Live::new(&scene, &mut g, &SweepOptions::default()).unwrap();
    let mut got = Vec::new();
    live.track(&mut g, frames, |l, r| {
        got.push((r, l.fallback().is_some()));
        Ok(())
    })
    .unwrap();
    assert_eq!(got.len(), frames.len());
    let fb = live.fallback().expect("the loss was noticed");
    assert_eq!(fb.from, adapter);
    assert!(fb.to.starts_with("cpu"), "{}", fb.to);
    // the frame that was on the device when it was lost is the first one redone
    let first = got.iter().position(|(_, f)| *f).unwrap();
    assert!((9..=11).contains(&first), "fallback from frame {first}");
    assert_eq!(fb.at_t, frames[first].t);
    for (k, ((r, _), w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(r.t, w.t, "frame {k}");
        if k >= first {
            assert_eq!(r.costs, w.costs, "frame {k}");
            assert_eq!(r.best, w.best, "frame {k}");
        }
    }
}

#[test]
fn a_frame_hands_on_its_best_grasps_pose() {
    let scene = scene();
    let frames = read_track(&scene, &root().join("assets/scenes/fig7_track.csv")).unwrap();
    let mut cpu = ReferenceBackend::new();
    let mut live = Live::new(&scene, &mut cpu, &SweepOptions::default()).unwrap();
    let mut seen = std::collections::BTreeSet::new();
    for f in frames.iter().step_by(15) {
        let r = live.frame(&mut cpu, f).unwrap();
        let Some(best) = r.best else { continue };
        // the fresh sweep of the moved scene puts the same grasp at the same pose
        let mut s = scene.clone();
        for (o, p) in s.obstacles.iter_mut().zip(live.planes()) {
            o.planes = p.clone();
        }
        let rep = sweep::run(&s, &mut ReferenceBackend::new(), &SweepOptions::default()).unwrap();
        assert_eq!(rep.best, Some(best));
        assert_eq!(r.best_world_from_tcp, Some(rep.grasps[best].world_from_tcp));
        seen.insert(best);
    }
    assert!(!seen.is_empty());
}

/// fig7_live with three obstacles that never move beside the tracked box (one with an
/// allowed contact), in a folder of its own.
fn scene_with_static_obstacles() -> Scene {
    let d = std::env::temp_dir().join(format!("pg_live_static_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    let urdf = root().join("assets/robots/panda/panda.urdf");
    let text = std::fs::read_to_string(root().join("assets/scenes/fig7_live.toml"))
        .unwrap()
        .replace(
            "urdf = \"../robots/panda/panda.urdf\"",
            &format!("urdf = {:?}", urdf.display().to_string()),
        );
    let extra = r#"
[[obstacles]]
name = "table"
box = { centre = [0.5, 0.0, 0.02], size = [1.2, 1.2, 0.04] }

[[obstacles]]
name = "post"
box = { centre = [0.45, 0.05, 0.78], size = [0.06, 0.06, 0.12] }

[[obstacles]]
name = "wall"
box = { centre = [0.3, -0.62, 0.5], size = [1.0, 0.04, 1.0] }

[[allowed_contacts]]
links = ["panda_link0"]
obstacle = "table"
"#;
    let path = d.join("live_static.toml");
    std::fs::write(&path, text + extra).unwrap();
    Scene::load(&path).unwrap()
}

/// Costs and verdicts of a fresh sweep with the obstacles at `planes`.
fn fresh_rows(
    scene: &Scene,
    planes: &[Vec<[f64; 4]>],
    backend: &mut dyn CostBackend,
) -> (Vec<Option<f64>>, Vec<Option<bool>>) {
    let mut s = scene.clone();
    for (o, p) in s.obstacles.iter_mut().zip(planes) {
        o.planes = p.clone();
    }
    let r = sweep::run(&s, backend, &SweepOptions::default()).unwrap();
    (
        r.grasps.iter().map(|g| g.cost).collect(),
        r.grasps.iter().map(|g| g.collision_free).collect(),
    )
}

/// A session whose other obstacles never move scores only the tracked box each frame
/// and keeps the others' terms: every frame's verdicts equal a fresh sweep's and its
/// costs agree to the order of an f64 sum, on the reference and the CPU backend; on
/// the GPU, a track with frames in flight equals frame by frame, bit for bit. A fresh
/// sweep with a kept obstacle 2 cm off is told apart (what stale kept terms would give).
#[test]
fn obstacles_that_never_move_are_scored_once_and_frames_equal_fresh_sweeps() {
    let scene = scene_with_static_obstacles();
    assert_eq!(scene.obstacles.len(), 4);
    let frames = read_track(&scene, &root().join("assets/scenes/fig7_track.csv")).unwrap();
    let close = |a: &[Option<f64>], b: &[Option<f64>], tol: f64| {
        a.iter()
            .zip(b)
            .all(|(x, y)| (x.unwrap() - y.unwrap()).abs() <= tol * y.unwrap().abs())
    };
    let backends: Vec<Box<dyn CostBackend>> = vec![
        Box::new(ReferenceBackend::new()),
        Box::new(postgrasp::cost::cpu::CpuBackend::new()),
    ];
    for mut b in backends {
        let mut live = Live::new(&scene, b.as_mut(), &SweepOptions::default()).unwrap();
        let mut colliding = 0;
        for (k, f) in frames.iter().enumerate() {
            let r = live.frame(b.as_mut(), f).unwrap();
            assert_eq!(live.kept_obstacles(), vec![1, 2, 3], "frame {k}");
            colliding += r.collision_free.contains(&Some(false)) as usize;
            if k % 15 != 0 {
                continue;
            }
            let (costs, free) = fresh_rows(&scene, live.planes(), b.as_mut());
            assert_eq!(r.collision_free, free, "{} frame {k}", b.name());
            assert!(
                close(&r.costs, &costs, 1e-12),
                "{} frame {k}: {:?} vs {costs:?}",
                b.name(),
                r.costs
            );
            if k == 45 {
                let mut off = live.planes().to_vec();
                let post = scene
                    .obstacles
                    .iter()
                    .position(|o| o.name == "post")
                    .unwrap();
                for p in off[post].iter_mut() {
                    p[3] += 0.02 * p[2];
                }
                let (moved, _) = fresh_rows(&scene, &off, b.as_mut());
                assert!(!close(&r.costs, &moved, 1e-9), "{}", b.name());
            }
        }
        assert!(colliding > 0, "{}", b.name());
    }
    let (Some(mut a), Some(mut g)) = (gpu(), gpu()) else {
        return;
    };
    let mut one = Live::new(&scene, &mut g, &SweepOptions::default()).unwrap();
    let want: Vec<_> = frames
        .iter()
        .map(|f| one.frame(&mut g, f).unwrap())
        .collect();
    let mut live = Live::new(&scene, &mut a, &SweepOptions::default()).unwrap();
    let mut got = Vec::new();
    live.track(&mut a, &frames, |_, r| {
        got.push(r);
        Ok(())
    })
    .unwrap();
    assert_eq!(got.len(), want.len());
    for (k, (x, w)) in got.iter().zip(&want).enumerate() {
        assert_eq!(x.costs, w.costs, "frame {k}");
        assert_eq!(x.collision_free, w.collision_free, "frame {k}");
    }
    let (costs, _) = fresh_rows(&scene, live.planes(), &mut a);
    assert!(close(&want.last().unwrap().costs, &costs, 1e-5));
}

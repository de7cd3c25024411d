//! Live re-scoring (the paper's Fig. 7): IK once, body points resident in the backend,
//! then every frame only the obstacles change and every grasp is scored again: against
//! the obstacles that move, the others' terms kept from when they were scored
//! ([`static_part`]).

mod static_part;

use std::path::Path;
use std::time::Instant;

use serde::Serialize;

use crate::batch::PackedObstacles;
use crate::cost::{CostBackend, CostParams};
use crate::error::{Error, Result};
use crate::robot::Pose;
use crate::scene::{Scene, normalise_planes, quat_rotation};
use crate::sweep::{self, Prepared, SweepOptions};

use static_part::{StaticPart, pack_subset};

/// A frame in flight: its time, world planes, packed obstacles and arrival.
type Pending = (f64, Vec<Vec<[f64; 4]>>, PackedObstacles, Instant);

/// `r`'s lost device as (adapter, reason), `None` where it went well; other errors
/// as they are.
fn device_lost(r: Result<()>) -> Result<Option<(String, String)>> {
    match r {
        Ok(()) => Ok(None),
        Err(Error::DeviceLost { adapter, reason }) => Ok(Some((adapter, reason))),
        Err(e) => Err(e),
    }
}

/// A new state for one obstacle.
#[derive(Debug, Clone, PartialEq)]
pub enum ObstacleUpdate {
    /// `world_from_obstacle`: the obstacle's own planes moved there.
    Pose(Pose),
    /// New world planes `[nx, ny, nz, o]` (normalised).
    Planes(Vec<[f64; 4]>),
}

/// One frame: a time (s) and updates of named obstacles (others keep their state).
#[derive(Debug, Clone, PartialEq)]
pub struct Frame {
    pub t: f64,
    pub updates: Vec<(usize, ObstacleUpdate)>,
}

/// The scores of one frame.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FrameResult {
    pub t: f64,
    /// Best grasp (lowest cost among feasible; ties by number): 0-based here, from 1
    /// in JSON.
    #[serde(with = "crate::numbering::option")]
    pub best: Option<usize>,
    pub best_name: Option<String>,
    /// Cost of every grasp (its best branch); null when infeasible.
    pub costs: Vec<Option<f64>>,
    pub collision_free: Vec<Option<bool>>,
    /// Seconds from the update to the ranked scores.
    pub latency_s: f64,
    /// The carried object against the obstacles where this frame puts them: a
    /// sentence naming the first it touches (the trajectory itself is then in
    /// collision, whatever the grasp); absent when free or no object is carried.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub object_contact: Option<String>,
    /// The batch row (grasp and branch) of `best`: its joints are
    /// [`Prepared::row_joints`]. Not in the JSON.
    #[serde(skip)]
    pub best_row: Option<usize>,
    /// The best grasp's TCP in the world at trajectory sample 0, `[x, y, z, qx, qy,
    /// qz, qw]`: FK of its joints there, for a planner.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub best_world_from_tcp: Option<[f64; 7]>,
}

/// The obstacles a track's name moves: the one of that name, or every piece of the
/// mesh, cloud or environment of that name.
fn obstacle_indices(scene: &Scene, name: &str) -> std::result::Result<Vec<usize>, String> {
    let found: Vec<usize> = (0..scene.obstacles.len())
        .filter(|&k| scene.obstacles[k].name == name || scene.obstacles[k].group == name)
        .collect();
    Some(found).filter(|f| !f.is_empty()).ok_or_else(|| {
        let names: Vec<&str> = scene.obstacles.iter().map(|o| o.name.as_str()).collect();
        format!(
            "no obstacle named '{name}' (the scene has: {})",
            names.join(", ")
        )
    })
}

fn parse_update(nums: &[f64], planes: bool) -> std::result::Result<ObstacleUpdate, String> {
    if let Some(i) = nums.iter().position(|v| !v.is_finite()) {
        return Err(format!("value {} is not finite", i + 1));
    }
    if planes {
        if nums.is_empty() || !nums.len().is_multiple_of(4) {
            return Err(format!(
                "planes need groups of 4 numbers nx,ny,nz,o, got {}",
                nums.len()
            ));
        }
        if nums.len() / 4 > crate::geometry::MAX_NARROW_PLANES {
            return Err(format!(
                "{} planes: an obstacle takes at most {}",
                nums.len() / 4,
                crate::geometry::MAX_NARROW_PLANES
            ));
        }
        let rows: Vec<[f64; 4]> = nums.chunks(4).map(|c| [c[0], c[1], c[2], c[3]]).collect();
        return normalise_planes(&rows).map(ObstacleUpdate::Planes);
    }
    if nums.len() != 7 {
        return Err(format!(
            "a pose needs 7 numbers x,y,z,qx,qy,qz,qw, got {}",
            nums.len()
        ));
    }
    crate::robot::check_coordinates(&[nums[0], nums[1], nums[2]])?;
    let rot =
        quat_rotation([nums[3], nums[4], nums[5], nums[6]]).ok_or("zero-length quaternion")?;
    Ok(ObstacleUpdate::Pose(Pose::from_parts(
        nalgebra::Translation3::new(nums[0], nums[1], nums[2]),
        rot,
    )))
}

/// Longest JSON line `live --stdin` reads (bytes): a frame of many obstacles with
/// [`crate::geometry::MAX_NARROW_PLANES`] planes each fits easily; a longer line is
/// answered with an error and skipped.
pub const MAX_LINE_BYTES: usize = 4 << 20;

/// Read a track CSV: rows `t,obstacle,x,y,z,qx,qy,qz,qw` or `t,obstacle,planes,nx,ny,nz,o,...`
/// (a header row is allowed; rows with the same `t` form one frame; `t` must not
/// decrease). Errors name the file and the row.
pub fn read_track(scene: &Scene, path: &Path) -> Result<Vec<Frame>> {
    let text = std::fs::read_to_string(path).map_err(|cause| Error::Io {
        path: path.to_path_buf(),
        cause,
    })?;
    let err = |row: usize, m: String| Error::Scene {
        file: path.to_path_buf(),
        key: format!("row {row}"),
        message: m,
    };
    let mut frames: Vec<Frame> = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let row = ln + 1;
        let line = line.trim();
        if line.is_empty() || line.starts_with('#') {
            continue;
        }
        let cells: Vec<&str> = line.split(',').map(str::trim).collect();
        let Ok(t) = cells[0].parse::<f64>() else {
            if frames.is_empty() && ln == 0 {
                continue; // header
            }
            return Err(err(row, format!("time '{}' is not a number", cells[0])));
        };
        if !t.is_finite() {
            return Err(err(row, format!("time {t} is not finite")));
        }
        if cells.len() < 3 {
            return Err(err(
                row,
                "expected t,obstacle,x,y,z,qx,qy,qz,qw or t,obstacle,planes,...".into(),
            ));
        }
        let idx = obstacle_indices(scene, cells[1]).map_err(|m| err(row, m))?;
        let planes = cells[2] == "planes";
        if planes && idx.len() > 1 {
            return Err(err(
                row,
                format!(
                    "'{}' has {} pieces: move it by a pose, not planes",
                    cells[1],
                    idx.len()
                ),
            ));
        }
        let rest = if planes { &cells[3..] } else { &cells[2..] };
        let mut nums = Vec::with_capacity(rest.len());
        for (c, v) in rest.iter().enumerate() {
            nums.push(v.parse::<f64>().map_err(|_| {
                err(
                    row,
                    format!("column {} ('{v}') is not a number", c + 3 + planes as usize),
                )
            })?);
        }
        let update = parse_update(&nums, planes).map_err(|m| err(row, m))?;
        let each = idx.iter().map(|i| (*i, update.clone()));
        match frames.last_mut() {
            Some(f) if f.t == t => f.updates.extend(each),
            Some(f) if f.t > t => {
                return Err(err(
                    row,
                    format!("time {t} is before the previous row's {}", f.t),
                ));
            }
            _ => frames.push(Frame {
                t,
                updates: each.collect(),
            }),
        }
    }
    if frames.is_empty() {
        return Err(err(0, "the track holds no frames".into()));
    }
    Ok(frames)
}

/// Parse one JSON line: `{"t": 0.1, "obstacles": {"box": {"xyz": [..], "quat": [..]},
/// "shelf": {"planes": [[nx, ny, nz, o], ...]}}}` (`rpy` may replace `quat`).
pub fn parse_json_frame(
    scene: &Scene,
    line: &str,
    previous_t: Option<f64>,
) -> std::result::Result<Frame, String> {
    let v: serde_json::Value = serde_json::from_str(line).map_err(|e| format!("not JSON: {e}"))?;
    let obj = v.as_object().ok_or("expected a JSON object")?;
    for k in obj.keys() {
        if k != "t" && k != "obstacles" {
            return Err(format!("unknown key '{k}' (expected t, obstacles)"));
        }
    }
    let t = match obj.get("t") {
        None => return Err("no \"t\" (the frame's time, s)".into()),
        Some(t) => t
            .as_f64()
            .filter(|t| t.is_finite())
            .ok_or("t must be a finite number")?,
    };
    if let Some(p) = previous_t
        && t < p
    {
        return Err(format!(
            "t = {t} s is before the previous frame's t = {p} s (t must not decrease)"
        ));
    }
    let obs = obj
        .get("obstacles")
        .and_then(|o| o.as_object())
        .ok_or("expected \"obstacles\": {name: pose or planes}")?;
    let nums =
        |v: &serde_json::Value, key: &str, n: usize| -> std::result::Result<Vec<f64>, String> {
            let a = v.as_array().ok_or(format!("{key} must be an array"))?;
            let out: Option<Vec<f64>> = a.iter().map(|x| x.as_f64()).collect();
            let out = out.ok_or(format!("{key} must hold numbers"))?;
            if n > 0 && out.len() != n {
                return Err(format!("{key} needs {n} numbers, got {}", out.len()));
            }
            Ok(out)
        };
    let mut updates = Vec::new();
    for (name, spec) in obs {
        let idx = obstacle_indices(scene, name)?;
        let spec = spec
            .as_object()
            .ok_or(format!("obstacle '{name}': expected an object"))?;
        let update = if let Some(p) = spec.get("planes") {
            let rows = p.as_array().ok_or(format!(
                "obstacle '{name}': planes must be an array of [nx, ny, nz, o]"
            ))?;
            let mut flat = Vec::new();
            for r in rows {
                flat.extend(nums(r, "a plane", 4)?);
            }
            parse_update(&flat, true)
        } else {
            let xyz = spec
                .get("xyz")
                .map(|x| nums(x, "xyz", 3))
                .transpose()?
                .unwrap_or(vec![0.0; 3]);
            let q = match (spec.get("quat"), spec.get("rpy")) {
                (Some(q), None) => nums(q, "quat", 4)?,
                (None, Some(r)) => {
                    let r = nums(r, "rpy", 3)?;
                    let u = nalgebra::UnitQuaternion::from_euler_angles(r[0], r[1], r[2]);
                    vec![u.i, u.j, u.k, u.w]
                }
                (None, None) => vec![0.0, 0.0, 0.0, 1.0],
                (Some(_), Some(_)) => {
                    return Err(format!("obstacle '{name}': give quat or rpy, not both"));
                }
            };
            parse_update(&[xyz[0], xyz[1], xyz[2], q[0], q[1], q[2], q[3]], false)
        }
        .map_err(|m| format!("obstacle '{name}': {m}"))?;
        if matches!(update, ObstacleUpdate::Planes(_)) && idx.len() > 1 {
            return Err(format!(
                "obstacle '{name}' has {} pieces: move it by a pose, not planes",
                idx.len()
            ));
        }
        updates.extend(idx.iter().map(|i| (*i, update.clone())));
    }
    Ok(Frame { t, updates })
}

/// Where a live session went on after its GPU device was lost.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Fallback {
    /// The lost adapter.
    pub from: String,
    /// The backend that scores from then on (the CPU's).
    pub to: String,
    /// Why the device was lost, as the driver said.
    pub reason: String,
    /// The time of the first frame scored on the fallback (s).
    pub at_t: f64,
}

/// A live session: the prepared sweep, the backend holding its batch, the current planes.
/// A GPU lost mid-session is replaced by the CPU backend (the batch loaded again from
/// the prepared sweep, the frame scored again): the session goes on, and says so.
pub struct Live<'a> {
    scene: &'a Scene,
    prepared: Prepared,
    planes: Vec<Vec<[f64; 4]>>,
    params: CostParams,
    fallback: Option<(Box<dyn CostBackend>, Fallback)>,
    /// Per obstacle: has a frame moved it yet?
    moved: Vec<bool>,
    /// The rows against the obstacles no frame has moved, on the backend scoring now.
    kept: Option<StaticPart>,
    /// Each scene obstacle's object ([`Scene::obstacle_objects`]) and the body points
    /// it skips ([`Scene::point_skips`]), for packing subsets.
    objects: Vec<&'a str>,
    skips: Vec<Option<&'a [bool]>>,
}

impl<'a> Live<'a> {
    /// Run IK once and make the batch resident in `backend`.
    pub fn new(
        scene: &'a Scene,
        backend: &mut dyn CostBackend,
        opts: &SweepOptions,
    ) -> Result<Self> {
        let prepared = sweep::prepare(scene, opts)?;
        backend.load(prepared.batch.clone())?;
        backend.prepare_rescoring()?;
        Ok(Self {
            scene,
            planes: scene.obstacles.iter().map(|o| o.planes.clone()).collect(),
            prepared,
            params: CostParams {
                delta: scene.delta,
                profile: false,
            },
            fallback: None,
            moved: vec![false; scene.obstacles.len()],
            kept: None,
            objects: scene.obstacle_objects(),
            skips: scene.point_skips(),
        })
    }

    /// Where the session went on after losing its GPU, if it did.
    pub fn fallback(&self) -> Option<&Fallback> {
        self.fallback.as_ref().map(|(_, f)| f)
    }

    /// The backend that scores now, once it is not the one given to [`Live::frame`]
    /// (after a device loss): taken out, for scoring past the session.
    pub fn take_fallback_backend(&mut self) -> Option<Box<dyn CostBackend>> {
        self.fallback.take().map(|(b, _)| b)
    }

    /// Score on `backend`, or on the CPU once `backend`'s device is lost.
    fn score_on(
        &mut self,
        backend: &mut dyn CostBackend,
        planes: &[Vec<[f64; 4]>],
        packed: &PackedObstacles,
        t: f64,
    ) -> Result<Vec<crate::cost::RowCost>> {
        if self.fallback.is_some() {
            return self.fallback_score(planes, packed);
        }
        match self.score_with(backend, planes, packed) {
            Err(Error::DeviceLost { adapter, reason }) => {
                self.fall_back(adapter, reason, t)?;
                self.fallback_score(planes, packed)
            }
            other => other,
        }
    }

    /// Keep the rows' results against the obstacles no frame has moved, scored on
    /// `backend`, unless they are kept already for the obstacles moved so far.
    fn ensure_kept(&mut self, backend: &mut dyn CostBackend) -> Result<()> {
        if !self.kept.as_ref().is_some_and(|k| k.holds_for(&self.moved)) {
            self.kept = None;
            self.kept = StaticPart::new(
                backend,
                &self.planes,
                (&self.skips, &self.objects),
                &self.moved,
                &self.params,
            )?;
        }
        Ok(())
    }

    /// What `backend` is asked to score for a frame whose world planes are `planes`
    /// (`packed`: all of them): only the moving obstacles, where the others are kept.
    fn to_score(&self, planes: &[Vec<[f64; 4]>], packed: &PackedObstacles) -> PackedObstacles {
        match &self.kept {
            Some(k) => pack_subset(planes, &self.skips, &self.objects, k.moving()),
            None => packed.clone(),
        }
    }

    /// Every row's result from what `backend` gave for [`Live::to_score`]'s obstacles.
    fn completed(&self, costs: Vec<crate::cost::RowCost>) -> Vec<crate::cost::RowCost> {
        match &self.kept {
            Some(k) => k.complete(costs),
            None => costs,
        }
    }

    /// Score every grasp on `backend` against the frame's `planes` (`packed`: all of
    /// them): the moving obstacles scored, the others' results kept.
    fn score_with(
        &mut self,
        backend: &mut dyn CostBackend,
        planes: &[Vec<[f64; 4]>],
        packed: &PackedObstacles,
    ) -> Result<Vec<crate::cost::RowCost>> {
        self.ensure_kept(backend)?;
        let costs = backend.score(&self.to_score(planes, packed), &self.params)?;
        Ok(self.completed(costs))
    }

    /// Hand the session to the CPU backend after `adapter` was lost (`reason`), from
    /// the frame at `at_t` on: the batch loaded from the IK already done.
    fn fall_back(&mut self, adapter: String, reason: String, at_t: f64) -> Result<()> {
        let mut cpu = crate::cost::cpu::CpuBackend::new();
        cpu.load(self.prepared.batch.clone())?;
        cpu.prepare_rescoring()?;
        let fb = Fallback {
            from: adapter,
            to: cpu.name(),
            reason,
            at_t,
        };
        self.fallback = Some((Box::new(cpu), fb));
        // what the lost device kept is scored again on the CPU
        self.kept = None;
        Ok(())
    }

    /// Score on the CPU backend that took over ([`Live::fall_back`]).
    fn fallback_score(
        &mut self,
        planes: &[Vec<[f64; 4]>],
        packed: &PackedObstacles,
    ) -> Result<Vec<crate::cost::RowCost>> {
        let Some((mut cpu, fb)) = self.fallback.take() else {
            return Err(Error::Backend("live: no CPU fallback".into()));
        };
        let r = self.score_with(cpu.as_mut(), planes, packed);
        self.fallback = Some((cpu, fb));
        r
    }

    /// The obstacles (scene indices) whose results are kept and not scored again: those
    /// no frame has moved, once some other obstacle has moved.
    pub fn kept_obstacles(&self) -> Vec<usize> {
        match &self.kept {
            Some(k) => (0..self.moved.len())
                .filter(|i| !k.moving().contains(i))
                .collect(),
            None => Vec::new(),
        }
    }

    /// The prepared sweep (IK results, batch).
    pub fn prepared(&self) -> &Prepared {
        &self.prepared
    }

    /// Current world planes of every obstacle.
    pub fn planes(&self) -> &[Vec<[f64; 4]>] {
        &self.planes
    }

    /// Apply a frame's updates to the session's planes; the obstacles packed.
    fn apply(&mut self, frame: &Frame) -> PackedObstacles {
        for (i, u) in &frame.updates {
            self.moved[*i] = true;
            self.planes[*i] = match u {
                ObstacleUpdate::Pose(p) => self.scene.obstacles[*i].planes_at(p),
                ObstacleUpdate::Planes(p) => p.clone(),
            };
        }
        self.scene.pack_obstacles(&self.planes)
    }

    /// A frame's result from its scores: the narrow phase on the flagged rows (against
    /// the frame's own `planes`), then the ranking. `t0`: when its update came.
    fn result(
        &self,
        t: f64,
        planes: &[Vec<[f64; 4]>],
        packed: &PackedObstacles,
        mut costs: Vec<crate::cost::RowCost>,
        t0: Instant,
    ) -> Result<FrameResult> {
        // each grasp's best branch (the narrow phase never changes which it is)
        let (scene, prepared) = (self.scene, &self.prepared);
        let best_rows = sweep::best_rows(scene.grasps.len(), &prepared.rows_index, &costs);
        let examined: Vec<usize> = best_rows.iter().flatten().copied().collect();
        // one narrow phase for those rows and the carried object, built only when one
        // of them asks
        let object_contact = if scene.object.is_some() || !examined.is_empty() {
            let narrow = crate::verdict::Narrow::new(scene, planes, packed)?;
            sweep::refine_on(&narrow, scene, prepared, &examined, &mut costs);
            narrow.obstacles().object_in_collision(&prepared.trajectory)
        } else {
            None
        };
        let best = sweep::best_grasp(&best_rows, &costs);
        let best_row = best.and_then(|b| best_rows[b]);
        let best_world_from_tcp = best_row
            .and_then(|r| self.prepared.at_grasp(self.scene, r))
            .map(|(_, w)| sweep::pose7(&w));
        Ok(FrameResult {
            t,
            best,
            best_name: best.map(|b| self.scene.grasps[b].name.clone()),
            costs: best_rows.iter().map(|r| r.map(|r| costs[r].cost)).collect(),
            collision_free: best_rows
                .iter()
                .map(|r| r.map(|r| costs[r].collision_free()))
                .collect(),
            latency_s: t0.elapsed().as_secs_f64(),
            object_contact,
            best_row,
            best_world_from_tcp,
        })
    }

    /// Apply a frame's updates, score every grasp, rank.
    pub fn frame(&mut self, backend: &mut dyn CostBackend, frame: &Frame) -> Result<FrameResult> {
        let t0 = Instant::now();
        let packed = self.apply(frame);
        let costs = if self.prepared.batch.rows == 0 {
            Vec::new()
        } else {
            let planes = self.planes.clone();
            self.score_on(backend, &planes, &packed, frame.t)?
        };
        self.result(frame.t, &self.planes, &packed, costs, t0)
    }

    /// Read back the oldest scores in flight until `keep` are left, each frame's result
    /// handed to `each`; the adapter and the reason where the device was lost.
    fn read_back(
        &mut self,
        backend: &mut dyn CostBackend,
        pending: &mut std::collections::VecDeque<Pending>,
        keep: usize,
        each: &mut impl FnMut(&Self, FrameResult) -> Result<()>,
    ) -> Result<Option<(String, String)>> {
        while pending.len() > keep {
            let costs = match backend.finish() {
                Ok(c) => c,
                Err(Error::DeviceLost { adapter, reason }) => return Ok(Some((adapter, reason))),
                Err(e) => return Err(e),
            };
            let (t, planes, packed, t0) = pending.pop_front().expect("one is pending");
            let r = self.result(t, &planes, &packed, self.completed(costs), t0)?;
            each(self, r)?;
        }
        Ok(None)
    }

    /// Every frame of a known track, in order, each result handed to `each` as it is
    /// ready. Where `backend` holds scores in flight ([`CostBackend::max_in_flight`],
    /// the GPU's two), the next frame is submitted before the one before it is read
    /// back, refined and ranked, so the host's part of a frame overlaps the device's
    /// part of the next; the results are those of [`Live::frame`], frame for frame. A
    /// device lost mid-track hands the frames in flight, and the rest, to the CPU.
    pub fn track(
        &mut self,
        backend: &mut dyn CostBackend,
        frames: &[Frame],
        mut each: impl FnMut(&Self, FrameResult) -> Result<()>,
    ) -> Result<()> {
        let depth = backend.max_in_flight();
        let mut pending: std::collections::VecDeque<Pending> = Default::default();
        for (i, f) in frames.iter().enumerate() {
            if depth < 2 || self.fallback.is_some() || self.prepared.batch.rows == 0 {
                let r = self.frame(backend, f)?;
                each(self, r)?;
                continue;
            }
            let t0 = Instant::now();
            // a frame moving an obstacle no frame moved before changes what is kept:
            // the frames in flight are read back first
            let new_mover = f.updates.iter().any(|(o, _)| !self.moved[*o]);
            let mut lost = if new_mover {
                self.read_back(backend, &mut pending, 0, &mut each)?
            } else {
                None
            };
            let packed = self.apply(f);
            if lost.is_none() && new_mover {
                lost = device_lost(self.ensure_kept(backend))?;
            }
            if lost.is_none() {
                let asked = self.to_score(&self.planes, &packed);
                lost = device_lost(backend.submit(&asked, &self.params))?;
            }
            pending.push_back((f.t, self.planes.clone(), packed, t0));
            let last = i + 1 == frames.len();
            // read back what is due: all but the newest, or everything at the end
            if lost.is_none() {
                let keep = if last { 0 } else { depth - 1 };
                lost = self.read_back(backend, &mut pending, keep, &mut each)?;
            }
            if let Some((adapter, reason)) = lost {
                // the frames in flight again, on the CPU, in order
                let at_t = pending.front().map(|p| p.0).unwrap_or(f.t);
                self.fall_back(adapter, reason, at_t)?;
                for (t, planes, packed, t0) in std::mem::take(&mut pending) {
                    let costs = self.fallback_score(&planes, &packed)?;
                    let r = self.result(t, &planes, &packed, costs, t0)?;
                    each(self, r)?;
                }
            }
        }
        Ok(())
    }
}

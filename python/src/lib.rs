//! The Python module `postgrasp._postgrasp`: a thin layer over the library. Paths and
//! NumPy arrays in; JSON documents (parsed on the Python side) and arrays out; the
//! GIL released while Rust works; every library error a `ValueError` with its message.

use std::path::PathBuf;

use numpy::{PyArray1, PyArray3, PyArrayMethods};
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

fn value_error(e: impl std::fmt::Display) -> PyErr {
    PyValueError::new_err(e.to_string())
}

/// The scene of a file, or, with `spec` (a `SceneSpec` as JSON, built in Python), the
/// scene that spec describes, `scene` naming it in errors.
fn scene_of(
    scene: &std::path::Path,
    spec: Option<&str>,
) -> Result<postgrasp::scene::Scene, String> {
    match spec {
        None => postgrasp::scene::Scene::load(scene).map_err(|e| e.to_string()),
        Some(json) => {
            let spec: postgrasp::scene::spec::SceneSpec =
                serde_json::from_str(json).map_err(|e| format!("{}: {e}", scene.display()))?;
            postgrasp::scene::Scene::build(&spec, scene).map_err(|e| e.to_string())
        }
    }
}

/// `sweep --json` of a scene file (or of `spec`, see [`scene_of`]), as a JSON string.
#[pyfunction]
#[pyo3(signature = (scene, backend = "cpu", emit_joints = false, profile = false, no_timing = false, grasps = None, spec = None))]
#[allow(clippy::too_many_arguments)]
fn sweep_json(
    py: Python<'_>,
    scene: PathBuf,
    backend: &str,
    emit_joints: bool,
    profile: bool,
    no_timing: bool,
    grasps: Option<(usize, usize)>,
    spec: Option<String>,
) -> PyResult<String> {
    let backend = backend.to_string();
    py.detach(move || -> Result<String, String> {
        let mut s = scene_of(&scene, spec.as_deref())?;
        if let Some((start, end)) = grasps {
            s.select_grasps(start, end).map_err(|e| e.to_string())?;
        }
        let (mut b, _note) =
            postgrasp::cost::backend_named(&backend, None).map_err(|e| e.to_string())?;
        let opts = postgrasp::sweep::SweepOptions {
            emit_joints,
            profile,
            cpu_fallback: backend == "auto",
            ..Default::default()
        };
        let mut r = postgrasp::sweep::run(&s, b.as_mut(), &opts).map_err(|e| e.to_string())?;
        if no_timing {
            r.timing.clear();
        }
        if let Some((start, _)) = grasps {
            r.renumber_from(start);
        }
        serde_json::to_string(&r).map_err(|e| e.to_string())
    })
    .map_err(value_error)
}

/// How many grasps a scene file has (after its grasp files and generators).
#[pyfunction]
fn grasp_count(py: Python<'_>, scene: PathBuf) -> PyResult<usize> {
    py.detach(move || postgrasp::scene::Scene::load(&scene).map(|s| s.grasps.len()))
        .map_err(value_error)
}

/// Antipodal grasps of an object file: `(poses (N, 4, 4) object_from_tcp, width (N,),
/// quality (N,), contacts (N, 2, 3), the `postgrasp grasps --json` document)`.
#[pyfunction]
#[pyo3(signature = (object, count = 100, friction = 0.4, seed = 1, roll_steps = 8, scale = 1.0, robot = None, tcp = "panda_hand_tcp", hand = None, method = "antipodal", demo = None, model = None, view = None, gripper_file = None, gripper_json = None))]
#[allow(clippy::too_many_arguments, clippy::type_complexity)]
fn grasps<'py>(
    py: Python<'py>,
    object: PathBuf,
    count: usize,
    friction: f64,
    seed: u64,
    roll_steps: usize,
    scale: f64,
    robot: Option<PathBuf>,
    tcp: &str,
    hand: Option<String>,
    method: &str,
    demo: Option<PathBuf>,
    model: Option<PathBuf>,
    view: Option<[f64; 3]>,
    gripper_file: Option<PathBuf>,
    gripper_json: Option<String>,
) -> PyResult<(
    Bound<'py, PyArray3<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray1<f64>>,
    Bound<'py, PyArray3<f64>>,
    String,
)> {
    let tcp = tcp.to_string();
    let (poses, width, quality, contacts, doc) = py
        .detach(move || -> Result<_, String> {
            use postgrasp::grasp::GripperSpec;
            // the bundled Panda, the default robot
            let urdf = match robot {
                Some(r) => r,
                None => postgrasp::robot::bundled::panda_urdf().map_err(|e| e.to_string())?,
            };
            use postgrasp::grasp::{
                AntipodalParams, GraspObject, Gripper, LearnedModel, LearnedParams, generate,
                synthesize,
            };
            let spec = match (&gripper_file, &gripper_json) {
                (Some(f), _) => Some((GripperSpec::from_file(f), f.display().to_string())),
                (None, Some(j)) => Some((
                    GripperSpec::from_json(j, std::path::Path::new("."), "gripper"),
                    "gripper".to_string(),
                )),
                (None, None) => None,
            };
            let g = match spec {
                Some((spec, origin)) => spec
                    .and_then(|s| s.standalone(&urdf, &tcp, &origin))
                    .map_err(|e| e.to_string())?,
                None => {
                    Gripper::load(&urdf, &tcp, hand.as_deref())
                        .map_err(|e| e.to_string())?
                        .1
                }
            };
            let o = GraspObject::load(&object, scale).map_err(|e| e.to_string())?;
            let eye = view.map(nalgebra::Vector3::from);
            // a viewpoint: the points it sees, as the cloud everything works on
            let o = match eye {
                Some(e) => o
                    .seen_from(e, seed)
                    .map_err(|m| format!("{}: view: {m}", object.display()))?,
                None => o,
            };
            let p = AntipodalParams {
                count,
                friction,
                seed,
                roll_steps,
                ..Default::default()
            };
            let s = match (method, &demo, &model) {
                ("antipodal", None, None) => synthesize(&o, &g, &p),
                ("antipodal", _, _) => {
                    return Err("demo and model are for method=\"learned\"".into());
                }
                ("learned", d, m) => {
                    let lp = LearnedParams {
                        count,
                        seed,
                        check: p.clone(),
                        ..Default::default()
                    };
                    let model: LearnedModel = match (d, m) {
                        (Some(d), None) => {
                            LearnedModel::from_demo_file(d, &g, &lp).map_err(|e| e.to_string())?
                        }
                        (None, Some(m)) => LearnedModel::load(m).map_err(|e| e.to_string())?,
                        _ => {
                            return Err(
                                "method=\"learned\" needs demo or model (one of them)".into()
                            );
                        }
                    };
                    generate(&model, &o, &g, &lp, eye)
                }
                (other, _, _) => {
                    return Err(format!(
                        "method '{other}': give \"antipodal\" or \"learned\""
                    ));
                }
            }
            .map_err(|e| format!("{}: {e}", object.display()))?;
            let mut poses = Vec::with_capacity(s.grasps.len() * 16);
            let mut contacts = Vec::with_capacity(s.grasps.len() * 6);
            for x in &s.grasps {
                let m = postgrasp::robot::pose_to_matrix(&x.object_from_tcp);
                poses.extend(m.iter().flatten());
                for c in &x.contacts {
                    contacts.extend([c.x, c.y, c.z]);
                }
            }
            let width: Vec<f64> = s.grasps.iter().map(|x| x.width).collect();
            let quality: Vec<f64> = s.grasps.iter().map(|x| x.quality).collect();
            let mut doc = postgrasp::report::grasps::json(
                &object.display().to_string(),
                &o.describe(),
                &g,
                &p,
                &s,
            );
            if method == "learned" {
                doc["method"] = serde_json::json!("learned");
            }
            Ok((poses, width, quality, contacts, doc.to_string()))
        })
        .map_err(value_error)?;
    let n = width.len();
    Ok((
        PyArray1::from_vec(py, poses).reshape([n, 4, 4])?,
        PyArray1::from_vec(py, width),
        PyArray1::from_vec(py, quality),
        PyArray1::from_vec(py, contacts).reshape([n, 2, 3])?,
        doc,
    ))
}

/// The chain `base` -> `tip` of a URDF for FK and IK: no collision mesh is read.
fn kinematic_chain(
    urdf: &std::path::Path,
    base: &str,
    tip: &str,
) -> PyResult<postgrasp::robot::Chain> {
    let opts = postgrasp::robot::UrdfOptions {
        kinematics_only: true,
        ..Default::default()
    };
    postgrasp::robot::Chain::from_urdf_file_with(urdf, base, tip, &opts).map_err(value_error)
}

/// The tip pose `(4, 4)` of `q` for the chain `base` -> `tip` of a URDF (base frame).
#[pyfunction]
fn fk<'py>(
    py: Python<'py>,
    urdf: PathBuf,
    base: &str,
    tip: &str,
    q: Vec<f64>,
) -> PyResult<Bound<'py, numpy::PyArray2<f64>>> {
    let chain = kinematic_chain(&urdf, base, tip)?;
    chain.check_q(&q).map_err(value_error)?;
    let m = postgrasp::robot::pose_to_matrix(&chain.tip_pose(&q));
    PyArray1::from_vec(py, m.iter().flatten().copied().collect()).reshape([4, 4])
}

/// One IK solve of a tip pose `x, y, z, qx, qy, qz, qw` (base frame) for the chain
/// `base` -> `tip`: the `postgrasp ik --json` document as a JSON string.
#[pyfunction]
#[pyo3(signature = (urdf, base, tip, pose, seed = None, mode = "full", tolerance = 1e-6, restarts = 200, rng_seed = 1))]
#[allow(clippy::too_many_arguments)]
fn ik_json(
    py: Python<'_>,
    urdf: PathBuf,
    base: &str,
    tip: &str,
    pose: Vec<f64>,
    seed: Option<Vec<f64>>,
    mode: &str,
    tolerance: f64,
    restarts: usize,
    rng_seed: u64,
) -> PyResult<String> {
    use postgrasp::ik::{IkMode, IkParams};
    let chain = kinematic_chain(&urdf, base, tip)?;
    if pose.len() != 7 {
        return Err(value_error(format!(
            "pose: expected x, y, z, qx, qy, qz, qw, got {} numbers",
            pose.len()
        )));
    }
    postgrasp::robot::check_coordinates(&[pose[0], pose[1], pose[2]])
        .map_err(|m| value_error(format!("pose: {m}")))?;
    let rot = postgrasp::robot::quat_rotation([pose[3], pose[4], pose[5], pose[6]])
        .ok_or_else(|| value_error("pose: the quaternion has zero length"))?;
    let target = postgrasp::robot::Pose::from_parts(
        nalgebra::Translation3::new(pose[0], pose[1], pose[2]),
        rot,
    );
    let seed = seed.unwrap_or_else(|| chain.mid_configuration());
    chain
        .check_q(&seed)
        .map_err(|e| value_error(format!("seed: {e}")))?;
    let mode = match mode {
        "full" => IkMode::Full,
        "position" => IkMode::Position,
        "planar" => IkMode::Planar,
        m => {
            return Err(value_error(format!(
                "mode '{m}' is not one of full, position, planar"
            )));
        }
    };
    let p = IkParams {
        mode,
        tol_position: tolerance,
        tol_rotation: tolerance,
        max_restarts: restarts,
        seed: rng_seed,
        ..IkParams::default()
    };
    p.validate().map_err(value_error)?;
    let r = py.detach(|| postgrasp::ik::solve_pose(&chain, &p, &target, &seed));
    // the library's own serialisation, as `postgrasp ik --json` prints it
    serde_json::to_string(&r).map_err(value_error)
}

/// Live re-scoring of a scene: IK once, the batch resident in the backend, then per
/// frame only the obstacles change (the `live --stdin` frame format).
#[pyclass(unsendable)]
struct Live {
    // `live` borrows `scene`: it is declared first so it is dropped first, and the
    // scene is boxed so its address never changes
    live: postgrasp::live::Live<'static>,
    backend: Box<dyn postgrasp::cost::CostBackend>,
    last_t: Option<f64>,
    scene: Box<postgrasp::scene::Scene>,
}

#[pymethods]
impl Live {
    #[new]
    #[pyo3(signature = (scene, backend = "cpu", spec = None))]
    fn new(scene: PathBuf, backend: &str, spec: Option<String>) -> PyResult<Self> {
        let scene = Box::new(scene_of(&scene, spec.as_deref()).map_err(value_error)?);
        let (mut b, _) = postgrasp::cost::backend_named(backend, None).map_err(value_error)?;
        // SAFETY: the scene lives on the heap for as long as `self`, is never moved or
        // mutated, and `live` (which holds the reference) is dropped before it
        let scene_ref: &'static postgrasp::scene::Scene =
            unsafe { &*(scene.as_ref() as *const postgrasp::scene::Scene) };
        let opts = postgrasp::sweep::SweepOptions::default();
        let live = postgrasp::live::Live::new(scene_ref, b.as_mut(), &opts).map_err(value_error)?;
        Ok(Live {
            live,
            backend: b,
            last_t: None,
            scene,
        })
    }

    /// Score one frame, a JSON object as `live --stdin` reads it: `{"t": 0.1,
    /// "obstacles": {"box": {"xyz": [...], "quat": [...]}}}`. Returns the frame's
    /// result as JSON (`t`, `best` from 1, `best_name`, `costs`, `collision_free`,
    /// `latency_s`, and `object_contact` when the carried object touches an obstacle).
    fn score_json(&mut self, frame: &str) -> PyResult<String> {
        let f = postgrasp::live::parse_json_frame(&self.scene, frame, self.last_t)
            .map_err(value_error)?;
        let r = self
            .live
            .frame(self.backend.as_mut(), &f)
            .map_err(value_error)?;
        self.last_t = Some(f.t);
        serde_json::to_string(&r).map_err(value_error)
    }

    /// Grasp names, in scene order.
    fn names(&self) -> Vec<String> {
        self.scene.grasps.iter().map(|g| g.name.clone()).collect()
    }
}

#[pymodule(name = "_postgrasp")]
mod module {
    #[pymodule_export]
    use super::{Live, fk, grasp_count, grasps, ik_json, sweep_json};
}

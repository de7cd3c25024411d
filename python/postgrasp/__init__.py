"""postgrasp: choose robot grasps by what happens after the grasp.

A thin layer over the Rust library (the same names and units as the CLI):

    import postgrasp as pg
    report = pg.sweep("scene.toml", backend="cpu")   # the `sweep --json` document
    g = pg.grasps("mug.obj", count=300)              # antipodal grasps, as arrays
    T = pg.fk("panda.urdf", "panda_link0", "panda_hand_tcp", q)

Errors are ValueError with the library's message (file, key, row or link named).
"""
import json
from dataclasses import dataclass

import numpy as np

from . import _postgrasp

__all__ = ["sweep", "grasp_count", "grasps", "fk", "ik", "Grasps", "Live", "Robot", "box", "planes", "mesh", "cloud",
           "hull", "sphere", "cylinder", "capsule", "world", "environment", "score", "Result", "wxyz_to_xyzw",
           "contact_graspnet", "pose_matrix"]


def sweep(scene, backend="cpu", emit_joints=False, profile=False, no_timing=False, grasps=None):
    """Score and rank every grasp of a scene file: the `postgrasp sweep --json`
    document as Python objects (dicts, lists, floats). `backend`: cpu, reference, gpu,
    auto. `grasps=(start, stop)` (0-based, stop excluded) sweeps only those grasps of
    the scene, numbered as in the whole scene (a chunk; see
    `postgrasp.distributed.sweep_many`). The GIL is released while it runs."""
    if grasps is not None:
        start, stop = (int(grasps[0]), int(grasps[1]))
        if start < 0 or stop < start:
            raise ValueError(f"grasps {grasps!r}: give (start, stop) with 0 <= start <= stop")
        grasps = (start, stop)
    return json.loads(_postgrasp.sweep_json(str(scene), backend, emit_joints, profile, no_timing, grasps))


def grasp_count(scene):
    """How many grasps a scene file has (its lists, files and generators together)."""
    return _postgrasp.grasp_count(str(scene))


class Live:
    """Live re-scoring: IK once, then `score(obstacles, t)` per frame with only the
    obstacles changed. Returns `(costs (N,) nan where infeasible, best (0-based or
    None), the frame document)`. One thread at a time.

    From a scene file, `Live("scene.toml")`: `obstacles` is {name: {"xyz": [...],
    "quat": [x, y, z, w]} or {"rpy": [...]} or {"planes": [[nx, ny, nz, o], ...]}}.

    From arrays, `Live(robot, trajectory (K, 4, 4), grasps (N, 4, 4), obstacles)` as
    `pg.score` takes them: `score()` then also takes a list of obstacles in the same
    order (`pg.box` with the same size at a new centre and rpy, `pg.planes` with new
    planes, `pg.mesh` at a new pose)."""

    def __init__(self, scene, trajectory=None, grasps=None, obstacles=(), delta=0.01, backend="cpu",
                 branches=None, allowed_contacts=(), allowed_self_contacts=(), approach=None, retreat=None,
                 object=None):
        self._obstacles = None
        if isinstance(scene, Robot):
            if trajectory is None or grasps is None:
                raise ValueError("Live(robot, trajectory, grasps, obstacles): give the trajectory and the grasps")
            self._obstacles = [dict(o, name=_obstacle_name(o, i)) for i, o in enumerate(_obstacle_list(obstacles))]
            extra = {"allowed_contacts": allowed_contacts, "allowed_self_contacts": allowed_self_contacts,
                     "approach": approach, "retreat": retreat, "object": object}
            spec = _scene_spec(scene, trajectory, grasps, self._obstacles, delta, branches, extra)
            self._live = _postgrasp.Live("pg.Live", backend, spec)
        else:
            if trajectory is not None or grasps is not None:
                raise ValueError("Live(scene_file) takes no trajectory or grasps: they are in the file")
            self._live = _postgrasp.Live(str(scene), backend)
        self.names = self._live.names()
        self._t = 0.0

    def score(self, obstacles, t=None):
        if isinstance(obstacles, (list, tuple)):
            obstacles = self._updates(obstacles)
        self._t = self._t + 1.0 if t is None else float(t)
        r = json.loads(self._live.score_json(json.dumps({"t": self._t, "obstacles": obstacles})))
        costs = np.array([np.nan if c is None else c for c in r["costs"]])
        return costs, (None if r["best"] is None else r["best"] - 1), r

    def _updates(self, obstacles):
        """A list of obstacles (the construction's order) as the frame's updates."""
        if self._obstacles is None:
            raise ValueError("a list of obstacles updates a Live made from arrays; from a scene file give "
                             "{name: pose or planes}")
        obstacles = _obstacle_list(obstacles)
        if len(obstacles) != len(self._obstacles):
            raise ValueError(f"{len(obstacles)} obstacles for the {len(self._obstacles)} this Live was made with")
        out = {}
        for i, (new, old) in enumerate(zip(obstacles, self._obstacles)):
            if new["kind"] != old["kind"]:
                raise ValueError(f"obstacles[{i}]: a {new['kind']} for the {old['kind']} '{old['name']}'")
            name = old["name"]
            if new["kind"] == "box":
                if not np.allclose(new["size"], old["size"], rtol=0, atol=1e-12):
                    raise ValueError(f"obstacles[{i}] '{name}': size {new['size']} is not the box's "
                                     f"{old['size']}: a frame moves an obstacle (pg.planes changes its shape)")
                # a box's frame is its centre, axes along the rpy
                out[name] = {"xyz": new["centre"], "rpy": new["rpy"]}
            elif new["kind"] == "planes":
                out[name] = {"planes": new["planes"]}
            elif new["kind"] == "sphere":
                out[name] = {"xyz": new["centre"]}
            elif "pose" in new and new["kind"] not in ("world", "scene"):
                T = np.eye(4) if new["pose"] is None else np.asarray(new["pose"])
                x, y, z, qx, qy, qz, qw = _row(T)
                out[name] = {"xyz": [x, y, z], "quat": [qx, qy, qz, qw]}
            else:
                raise ValueError(f"obstacles[{i}] '{name}': a {new['kind']} is not moved by a frame "
                                 "(give pg.planes, or a dict of poses by name)")
        return out


@dataclass
class Grasps:
    """Antipodal grasps of an object (object frame): `poses` (N, 4, 4) object_from_tcp,
    `width` (N,) m, `quality` (N,) the friction each needs, `contacts` (N, 2, 3) m,
    `document` the `postgrasp grasps --json` document."""

    poses: np.ndarray
    width: np.ndarray
    quality: np.ndarray
    contacts: np.ndarray
    document: dict


def grasps(object, count=100, friction=0.4, seed=1, roll_steps=8, scale=1.0, robot=None,
           tcp="panda_hand_tcp", hand=None, method="antipodal", demo=None, model=None, view=None,
           gripper=None):
    """Grasps of a mesh (OBJ, STL, PLY) or a point cloud (PLY, PCD, XYZ) for the robot's
    parallel-jaw gripper (default the bundled Panda): antipodal, or `method="learned"`
    from a demonstration file (`demo`) or a saved model (`model`), as `postgrasp grasps
    --method learned`. `view=(x, y, z)`: only the points a camera there sees.
    `gripper`: another hand, as `postgrasp grasps --gripper`: a TOML file with a
    `[gripper]` table, or that table as a dict (a gripper URDF: `urdf`, `tcp`, `hand`;
    or a hand with no URDF: `opening`, `finger`, `pad`, `palm`, `tcp_offset`)."""
    if view is not None:
        view = [float(v) for v in view]
        if len(view) != 3:
            raise ValueError(f"view: give (x, y, z), got {len(view)} numbers")
    gripper_file = gripper_json = None
    if isinstance(gripper, dict):
        spec = dict(gripper)
        if "urdf" in spec:
            spec["urdf"] = os.path.abspath(str(spec["urdf"]))
        gripper_json = json.dumps(spec)
    elif gripper is not None:
        gripper_file = str(gripper)
    p, w, q, c, doc = _postgrasp.grasps(str(object), count, friction, seed, roll_steps, scale,
                                         None if robot is None else str(robot), tcp, hand, method,
                                         None if demo is None else str(demo),
                                         None if model is None else str(model), view,
                                         gripper_file, gripper_json)
    return Grasps(p, w, q, c, json.loads(doc))


def fk(urdf, base, tip, q):
    """The tip pose (4, 4) of joint vector `q` (rad or m) in the base frame."""
    return _postgrasp.fk(str(urdf), base, tip, [float(v) for v in np.asarray(q, dtype=float).ravel()])


def ik(urdf, base, tip, pose, seed=None, mode="full", tolerance=1e-6, restarts=200, rng_seed=1):
    """Solve one tip pose, (4, 4) base_from_tip, as `postgrasp ik`: the document
    {"converged", "q", "position_error", "rotation_error", "iterations", "restarts",
    "at_limit", "out_of_reach"}, with `q` an array; `out_of_reach` the wrist's gap (m) where the
    arm's reach bound (the Panda's, or a planar 3-joint arm's in planar mode) proves the
    pose out of reach, else None. `mode`: full, position, planar."""
    T = _poses("pose", pose)[0]
    s = None if seed is None else [float(v) for v in np.asarray(seed, dtype=float).ravel()]
    r = json.loads(_postgrasp.ik_json(str(urdf), base, tip, _row(T), s, mode, float(tolerance),
                                      int(restarts), int(rng_seed)))
    r["q"] = np.asarray(r["q"])
    return r


# ---------------------------------------------------------------------------
# The array API: robot, trajectory (K, 4, 4), grasps (N, 4, 4), obstacles. It hands
# the library the scene's typed spec in memory (no files) and runs the same sweep, so
# every check and message is the library's.

import math
import os


def _poses(name, a, n=None):
    a = _host(a, name)
    if a.ndim == 2 and a.shape == (4, 4):
        a = a[None]
    if a.ndim != 3 or a.shape[1:] != (4, 4):
        raise ValueError(f"{name}: expected (N, 4, 4) poses, got shape {a.shape}")
    if n is not None and len(a) < n:
        raise ValueError(f"{name}: need at least {n}, got {len(a)}")
    if not np.all(np.isfinite(a)):
        bad = int(np.argwhere(~np.isfinite(a))[0][0])
        raise ValueError(f"{name}[{bad}] is not finite")
    # a pose's rotation must be one (orthonormal, right-handed; float32 rounding allowed)
    R = a[:, :3, :3]
    off = np.abs(R @ np.swapaxes(R, 1, 2) - np.eye(3)).max(axis=(1, 2))
    bad = np.flatnonzero((off > 1e-5) | (np.linalg.det(R) < 0))
    if len(bad):
        raise ValueError(f"{name}[{int(bad[0])}]: the upper-left 3x3 is not a rotation "
                         f"(|R R^T - I| = {off[bad[0]]:.2e}, det = {np.linalg.det(R[bad[0]]):.3f})")
    return a


def _quat_xyzw(R):
    """The unit quaternion (x, y, z, w) of a rotation matrix (Shepperd's method), as
    Python floats."""
    return [float(v) for v in _quat_of(np.asarray(R, dtype=float))]


def _quat_of(R):
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1.0) * 2
        return [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, 0.25 * s]
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1.0 + R[i, i] - R[j, j] - R[k, k]) * 2
    q = [0.0, 0.0, 0.0, 0.0]
    q[i] = 0.25 * s
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    q[3] = (R[k, j] - R[j, k]) / s
    return q


def wxyz_to_xyzw(q):
    """A quaternion (or (N, 4) quaternions) in cuRobo's w, x, y, z order as x, y, z, w."""
    q = np.asarray(q, dtype=float)
    return np.concatenate([q[..., 1:], q[..., :1]], axis=-1)


def _row(T):
    return [float(v) for v in [*T[:3, 3], *_quat_xyzw(T[:3, :3])]]


class Robot:
    """A robot: its URDF, the chain base -> tip (the TCP) or an SRDF `group`, and
    `world_from_base` (4, 4). `package_paths`: folders holding the ROS packages its
    `package://` meshes name (searched before ROS_PACKAGE_PATH, AMENT_PREFIX_PATH and
    upward from the URDF); `urdf` itself may be `package://NAME/rest`, found the same
    way. `srdf`: the SRDF (default: one found beside the URDF)."""

    def __init__(self, urdf, base=None, tip=None, world_from_base=None, package_paths=(), srdf=None,
                 group=None):
        if str(urdf).startswith("package://"):
            # found as the scene finds it: package_paths, ROS_PACKAGE_PATH, AMENT_PREFIX_PATH
            self.urdf = str(urdf)
        else:
            self.urdf = os.path.abspath(str(urdf))
            if not os.path.isfile(self.urdf):
                raise ValueError(f"Robot: no such URDF file '{self.urdf}'")
        if group is None and (base is None or tip is None):
            raise ValueError("Robot: give base and tip, or an SRDF group")
        self.base, self.tip, self.group = base, tip, group
        self.package_paths = [os.path.abspath(str(p)) for p in package_paths]
        for p in self.package_paths:
            if not os.path.isdir(p):
                raise ValueError(f"Robot: package_paths: no such folder '{p}'")
        self.srdf = None if srdf is None else os.path.abspath(str(srdf))
        if self.srdf is not None and not os.path.isfile(self.srdf):
            raise ValueError(f"Robot: no such SRDF file '{self.srdf}'")
        self.world_from_base = _poses("world_from_base", np.eye(4) if world_from_base is None else world_from_base)[0]



def box(centre, size, rpy=(0.0, 0.0, 0.0), name=None):
    """A box obstacle: centre (m, world), full size (m), roll-pitch-yaw (rad)."""
    return {"kind": "box", "centre": [float(v) for v in centre], "size": [float(v) for v in size],
            "rpy": [float(v) for v in rpy], "name": name}


def planes(P, name=None):
    """An obstacle as (M, 4) planes [nx, ny, nz, o], inside n . x <= o (world frame)."""
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[1] != 4:
        raise ValueError(f"planes: expected (M, 4), got shape {P.shape}")
    return {"kind": "planes", "planes": P.tolist(), "name": name}


def _host(a, what):
    """An array-like as a NumPy float array on the host: NumPy arrays, lists, anything
    with `__array__`, and tensors (DLPack; a GPU tensor is copied to the host first)."""
    if isinstance(a, np.ndarray):
        return np.asarray(a, dtype=float)
    if hasattr(a, "__dlpack_device__"):
        if a.__dlpack_device__()[0] != 1:  # not the CPU: copy it over (torch .cpu(), cupy .get())
            for m in ("cpu", "get"):
                if callable(getattr(a, m, None)):
                    a = getattr(a, m)()
                    break
            else:
                raise ValueError(f"{what}: an array on a device this package cannot copy to the host")
        if callable(getattr(a, "detach", None)):
            a = a.detach()
        try:
            return np.asarray(np.from_dlpack(a), dtype=float)
        except (TypeError, RuntimeError, BufferError):
            pass
    try:
        return np.asarray(a, dtype=float)
    except (TypeError, ValueError) as e:
        raise ValueError(f"{what}: not an array of numbers ({e})") from None


def _points(a, what):
    P = _host(a, what)
    if P.ndim != 2 or P.shape[1] != 3:
        raise ValueError(f"{what}: expected (M, 3) points, got shape {P.shape}")
    if not np.all(np.isfinite(P)):
        raise ValueError(f"{what}[{int(np.argwhere(~np.isfinite(P))[0][0])}] is not finite")
    return P


def mesh(source, faces=None, pose=None, name=None, scale=1.0):
    """A mesh obstacle, decomposed into convex pieces: a file (OBJ, STL, PLY, DAE, glTF),
    `(vertices (V, 3), faces (F, 3))` arrays, or anything with `.vertices` and `.faces`
    (a trimesh.Trimesh), `.vertices` and `.triangles` (an Open3D TriangleMesh), or
    `.vertex.positions` and `.triangle.indices` (an Open3D tensor TriangleMesh).
    `pose` (4, 4) world_from_mesh."""
    pose = None if pose is None else _poses("mesh pose", pose)[0]
    if faces is None:
        if hasattr(source, "vertices") and hasattr(source, "faces"):
            source, faces = source.vertices, source.faces
        elif hasattr(source, "vertices") and hasattr(source, "triangles"):
            source, faces = source.vertices, source.triangles
        elif hasattr(source, "vertex") and hasattr(source, "triangle"):
            source, faces = source.vertex.positions, source.triangle.indices
    if faces is None:
        return {"kind": "mesh", "file": os.path.abspath(str(source)), "pose": pose, "scale": float(scale),
                "name": name}
    V = _points(source, "mesh vertices")
    F = np.asarray(_host(faces, "mesh faces"))
    if F.ndim != 2 or F.shape[1] != 3 or len(F) == 0 or np.any(F != np.round(F)) or F.min() < 0:
        raise ValueError(f"mesh faces: expected (F, 3) vertex indices from 0, got shape {F.shape}")
    if F.max() >= len(V):
        raise ValueError(f"mesh faces: index {int(F.max())} names a vertex beyond the {len(V)} given")
    return {"kind": "inline_mesh", "vertices": V.tolist(), "triangles": F.astype(np.int64).tolist(), "pose": pose,
            "scale": float(scale), "name": name}


def cloud(source, voxel, pose=None, name=None):
    """A point-cloud obstacle: its points, each a ball of radius `voxel / 2` (m), boxed
    for the broad phase by the voxels that hold a point. `source`: a file (PLY, PCD, XYZ), (M, 3) points (NumPy, a tensor), or anything
    with `.points` (an Open3D PointCloud) or `.point.positions` (an Open3D tensor
    PointCloud)."""
    pose = None if pose is None else _poses("cloud pose", pose)[0]
    if isinstance(source, (str, os.PathLike)):
        return {"kind": "cloud", "file": os.path.abspath(str(source)), "voxel": float(voxel), "pose": pose,
                "name": name}
    if hasattr(source, "points") and not isinstance(source, np.ndarray):
        source = source.points
    elif hasattr(source, "point") and not isinstance(source, np.ndarray):
        source = source.point.positions
    return {"kind": "cloud_points", "points": _points(source, "cloud points").tolist(), "voxel": float(voxel),
            "pose": pose, "name": name}


def hull(points, name=None):
    """The convex hull of (M, 3) points (world frame, m) as an obstacle."""
    return {"kind": "hull", "points": _points(points, "hull points").tolist(), "name": name}


def sphere(centre, radius, name=None):
    """A sphere (world frame, m), as an enclosing polytope."""
    return {"kind": "sphere", "centre": [float(v) for v in centre], "radius": float(radius), "name": name}


def cylinder(radius, length, pose=None, name=None):
    """A cylinder along its pose's z, centred on it (m), as an enclosing prism."""
    return {"kind": "cylinder", "radius": float(radius), "length": float(length),
            "pose": None if pose is None else _poses("cylinder pose", pose)[0], "name": name}


def capsule(radius, length, pose=None, name=None):
    """A capsule along its pose's z, centred on it; `length` the straight part (m)."""
    return {"kind": "capsule", "radius": float(radius), "length": float(length),
            "pose": None if pose is None else _poses("capsule pose", pose)[0], "name": name}


def world(path, pose=None, name=None):
    """A planner's world file: a cuRobo world YAML (.yml, .yaml) or a MoveIt .scene; one
    obstacle per entry, named as in the file (`name` prefixes them)."""
    kind = "scene" if str(path).endswith(".scene") else "world"
    return {"kind": kind, "file": os.path.abspath(str(path)),
            "pose": None if pose is None else _poses("world pose", pose)[0], "name": name}


def environment(path, pose=None, name=None):
    """A URDF environment: every link's collision geometry at the zero configuration."""
    return {"kind": "urdf", "file": os.path.abspath(str(path)),
            "pose": None if pose is None else _poses("environment pose", pose)[0], "name": name}


def contact_graspnet(path, allow_pickle=False):
    """Contact-GraspNet's `predictions_*.npz` (dicts of arrays per segment, pickled) as
    plain arrays: `{"pred_grasps_cam": (N, 4, 4), "scores": (N,), "segment": (N,),
    "gripper_openings": (N,) where present}`. A pickle can run code: this reads one only
    when you pass `allow_pickle=True` for a file you trust."""
    if not allow_pickle:
        raise ValueError(f"{path}: Contact-GraspNet's predictions are pickled dicts, and a pickle can run code; "
                         "pass allow_pickle=True for a file you trust (or run "
                         "`python3 -m postgrasp.convert contact-graspnet IN.npz OUT.npz`)")
    with np.load(str(path), allow_pickle=True) as z:
        if "pred_grasps_cam" not in z.files:
            raise ValueError(f"{path}: no 'pred_grasps_cam' (it holds: {', '.join(z.files)})")
        parts = {k: z[k].item() if z[k].dtype == object else z[k] for k in z.files}
    grasps = parts["pred_grasps_cam"]
    if not isinstance(grasps, dict):
        grasps = {0: grasps}
    out = {"pred_grasps_cam": [], "scores": [], "segment": [], "gripper_openings": []}
    for seg in sorted(grasps, key=lambda k: float(k)):
        g = np.asarray(grasps[seg], dtype=float).reshape(-1, 4, 4)
        out["pred_grasps_cam"].append(g)
        out["segment"].append(np.full(len(g), float(seg)))
        for key in ("scores", "gripper_openings"):
            v = parts.get(key)
            if isinstance(v, dict) and seg in v:
                a = np.asarray(v[seg], dtype=float).reshape(-1)
                if len(a) != len(g):
                    raise ValueError(f"{path}: segment {seg}: {len(a)} {key} for {len(g)} grasps")
                out[key].append(a)
    res = {"pred_grasps_cam": np.concatenate(out["pred_grasps_cam"]), "segment": np.concatenate(out["segment"])}
    for key in ("scores", "gripper_openings"):
        if len(out[key]) == len(out["pred_grasps_cam"]) and out[key]:
            res[key] = np.concatenate(out[key])
    return res


@dataclass
class Result:
    """Per grasp (N,): `cost` (inf where infeasible), `feasible`, `collision_free`
    (False where infeasible), `min_clearance` (m, nan where none), `reasons` (None or
    why infeasible); `best` (0-based, None if none), `ranking` (0-based, best first),
    `joints` (N, K, dof), nan where infeasible, when asked; `poses` (N, 4, 4) each
    grasp's world_from_tcp at trajectory sample 0 (FK of its joints there where
    feasible) and `best_pose` the best's (None if none), for a planner; `report` the
    whole document."""

    cost: np.ndarray
    feasible: np.ndarray
    collision_free: np.ndarray
    min_clearance: np.ndarray
    reasons: list
    best: object
    ranking: list
    joints: object
    report: dict
    poses: np.ndarray = None
    best_pose: object = None


def _obstacle_list(obstacles):
    obstacles = list(obstacles)
    for i, o in enumerate(obstacles):
        if not isinstance(o, dict) or "kind" not in o:
            raise ValueError(f"obstacles[{i}]: make it with pg.box, pg.planes, pg.mesh, pg.cloud, pg.hull, "
                             "pg.sphere, pg.cylinder, pg.capsule, pg.world or pg.environment")
    return obstacles


def _obstacle_spec(o, i):
    """One obstacle as the spec's `[[obstacles]]` entry."""
    k = o["kind"]
    pose = (lambda: None if o.get("pose") is None else _pose_spec(o["pose"]))
    x = {}
    if o.get("name") or k not in ("world", "scene"):
        x["name"] = _obstacle_name(o, i)
    if k == "box":
        x["box"] = {"centre": o["centre"], "size": o["size"], "rpy": o["rpy"]}
    elif k == "planes":
        x["planes"] = o["planes"]
    elif k == "hull":
        x["hull"] = o["points"]
    elif k == "sphere":
        x["sphere"] = {"centre": o["centre"], "radius": o["radius"]}
    elif k in ("cylinder", "capsule"):
        x[k] = {"radius": o["radius"], "length": o["length"], "pose": pose()}
    elif k == "mesh":
        x["mesh"] = {"file": o["file"], "scale": o["scale"], "pose": pose()}
    elif k == "inline_mesh":
        x["inline_mesh"] = {"vertices": o["vertices"], "triangles": o["triangles"], "scale": o["scale"],
                            "pose": pose()}
    elif k == "cloud":
        x["cloud"] = {"file": o["file"], "voxel": o["voxel"], "pose": pose()}
    elif k == "cloud_points":
        x["cloud_points"] = {"points": o["points"], "voxel": o["voxel"], "pose": pose()}
    elif k == "urdf":
        x["urdf"] = {"file": o["file"], "pose": pose()}
    elif k in ("world", "scene"):
        x[k] = {"file": o["file"], "pose": pose()}
    else:
        raise ValueError(f"obstacles[{i}]: unknown kind {k!r}")
    for v in x.values():
        if isinstance(v, dict) and v.get("pose", 0) is None:
            del v["pose"]
    return x


def _obstacle_name(o, i):
    return o.get("name") or f"obstacle-{i + 1}"


def _quats_xyzw(R):
    """`_quat_of` of every rotation of (N, 3, 3) `R` at once: the same formulas, branch
    for branch, so the same values."""
    n = len(R)
    q = np.empty((n, 4))
    t = np.trace(R, axis1=1, axis2=2)
    pos = t > 0
    if pos.any():
        r = R[pos]
        s = np.sqrt(t[pos] + 1.0) * 2
        q[pos, 0] = (r[:, 2, 1] - r[:, 1, 2]) / s
        q[pos, 1] = (r[:, 0, 2] - r[:, 2, 0]) / s
        q[pos, 2] = (r[:, 1, 0] - r[:, 0, 1]) / s
        q[pos, 3] = 0.25 * s
    for i in range(3):
        m = ~pos & (np.argmax(np.diagonal(R, axis1=1, axis2=2), axis=1) == i)
        if not m.any():
            continue
        j, k = (i + 1) % 3, (i + 2) % 3
        r = R[m]
        s = np.sqrt(1.0 + r[:, i, i] - r[:, j, j] - r[:, k, k]) * 2
        q[m, i] = 0.25 * s
        q[m, j] = (r[:, j, i] + r[:, i, j]) / s
        q[m, k] = (r[:, k, i] + r[:, i, k]) / s
        q[m, 3] = (r[:, k, j] - r[:, j, k]) / s
    return q


def _pose_specs(T):
    """(N, 4, 4) poses as the spec's `{xyz, quat}` (x, y, z, w)."""
    T = np.asarray(T, dtype=float)
    xyz = T[:, :3, 3].tolist()
    quat = _quats_xyzw(T[:, :3, :3]).tolist()
    return [{"xyz": a, "quat": b} for a, b in zip(xyz, quat)]


def _pose_spec(T):
    return _pose_specs(np.asarray(T, dtype=float)[None])[0]


def _scene_spec(robot, trajectory, grasps, obstacles, delta, branches, extra=None):
    """The scene as the library's typed spec (`SceneSpec`, the TOML's shape), handed to
    it in memory: every check and message is then the library's."""
    T = _poses("trajectory", trajectory, 2)
    G = _poses("grasps", grasps, 1)
    if not (isinstance(delta, (int, float)) and math.isfinite(delta) and delta > 0):
        raise ValueError(f"delta {delta!r} must be a finite number > 0")
    r = {"urdf": robot.urdf, "base_pose": _pose_spec(robot.world_from_base)}
    for key in ("base", "tip", "group", "srdf"):
        if getattr(robot, key) is not None:
            r[key] = getattr(robot, key)
    if robot.package_paths:
        r["package_paths"] = list(robot.package_paths)
    spec = {
        "robot": r,
        "trajectory": {"poses": _pose_specs(T)},
        "grasps": [{"name": f"g{i + 1}", "pose": p} for i, p in enumerate(_pose_specs(G))],
        "cost": {"delta": float(delta)},
        "obstacles": [],
    }
    if branches is not None:
        spec["ik"] = {"branches": int(branches)}
    for i, o in enumerate(_obstacle_list(obstacles)):
        spec["obstacles"].append(_obstacle_spec(o, i))
    extra = extra or {}
    for key, links, what in (("allowed_contacts", "obstacle", "(links, obstacle name)"),
                             ("allowed_self_contacts", None, "(link, link, ...)")):
        rows = []
        for j, c in enumerate(extra.get(key) or ()):
            if links:
                if len(c) != 2:
                    raise ValueError(f"{key}[{j}]: give {what}")
                ls, ob = c
                rows.append({"links": [str(x) for x in ([ls] if isinstance(ls, str) else ls)], "obstacle": str(ob)})
            else:
                rows.append({"links": [str(x) for x in c]})
        if rows:
            spec[key] = rows
    for key in ("approach", "retreat"):
        v = extra.get(key)
        if v is None:
            continue
        if isinstance(v, (int, float)):
            v = {"distance": float(v)}
        spec[key] = {k2: (float(x) if k2 == "distance" else int(x)) for k2, x in dict(v).items()}
    obj = extra.get("object")
    if obj is not None:
        spec["object"] = _object_spec(obj)
    return json.dumps(spec)


def _object_spec(o):
    """The carried object (`pg.box`, `pg.hull`, `pg.mesh` of a file or of arrays), in the
    object frame, as the spec's `[object]`."""
    if not isinstance(o, dict) or o.get("kind") not in ("box", "hull", "mesh", "inline_mesh"):
        raise ValueError("object: give pg.box, pg.hull or pg.mesh (the object frame)")
    if o["kind"] == "box":
        return {"box": {"centre": o["centre"], "size": o["size"], "rpy": o["rpy"]}}
    if o["kind"] == "hull":
        return {"hull": o["points"]}
    if o.get("pose") is not None:
        raise ValueError("object: a carried mesh is in the object frame; give no pose")
    if o["kind"] == "mesh":
        return {"mesh": o["file"], "scale": o["scale"]}
    # arrays: an OBJ in a temporary folder kept for this process
    import tempfile
    d = _object_dir.setdefault("dir", tempfile.mkdtemp(prefix="postgrasp-object-"))
    path = os.path.join(d, f"object-{len(os.listdir(d))}.obj")
    with open(path, "w") as f:
        for v in o["vertices"]:
            f.write(f"v {float(v[0])!r} {float(v[1])!r} {float(v[2])!r}\n")
        for t in o["triangles"]:
            f.write(f"f {t[0] + 1} {t[1] + 1} {t[2] + 1}\n")
    return {"mesh": path, "scale": o["scale"]}


_object_dir = {}


# what names a scene built from arrays in errors
_ARRAYS = "pg.score"


def score(robot, trajectory, grasps, obstacles=(), delta=0.01, backend="auto", emit_joints=False,
          branches=None, allowed_contacts=(), allowed_self_contacts=(), approach=None, retreat=None,
          object=None):
    """Score grasps (N, 4, 4) object_from_tcp along a trajectory (K, 4, 4)
    world_from_object among obstacles (`box`, `planes`, `mesh`, `cloud`, `hull`,
    `sphere`, `cylinder`, `capsule`, `world`, `environment`), as `postgrasp sweep` does.
    Arrays may be NumPy, lists or tensors (copied to the host); float32 is widened.
    `allowed_contacts`: [(links, obstacle name)]; `allowed_self_contacts`: [(link,
    link, ...)]; `approach` / `retreat`: a distance (m) or {"distance", "samples"};
    `object`: the carried object (`box`, `hull` or `mesh`, object frame)."""
    G = _poses("grasps", grasps, 1)
    extra = {"allowed_contacts": allowed_contacts, "allowed_self_contacts": allowed_self_contacts,
             "approach": approach, "retreat": retreat, "object": object}
    spec = _scene_spec(robot, trajectory, G, obstacles, delta, branches, extra)
    r = json.loads(_postgrasp.sweep_json(_ARRAYS, backend, emit_joints, False, False, None, spec))
    n = len(G)
    gs = sorted(r["grasps"], key=lambda g: g["index"])
    cost = np.array([g["cost"] if g["feasible"] and g["cost"] is not None else np.inf for g in gs])
    joints = None
    if emit_joints:
        dof = next((len(g["joints"][0]) for g in gs if g.get("joints")), 0)
        joints = np.full((n, r["samples"], dof), np.nan)
        for i, g in enumerate(gs):
            if g.get("joints"):
                joints[i] = np.asarray(g["joints"])
    return Result(
        cost=cost,
        feasible=np.array([bool(g["feasible"]) for g in gs]),
        collision_free=np.array([bool(g["collision_free"]) for g in gs]),
        min_clearance=np.array([np.nan if g["min_clearance"] is None else g["min_clearance"] for g in gs]),
        reasons=[g["infeasible_reason"] for g in gs],
        best=None if r["best"] is None else r["best"] - 1,
        ranking=[i - 1 for i in r["ranking"]],
        joints=joints,
        report=r,
        poses=np.stack([pose_matrix(g["world_from_tcp"]) for g in gs]),
        best_pose=None if r["best"] is None else pose_matrix(gs[r["best"] - 1]["world_from_tcp"]),
    )


def pose_matrix(v):
    """`[x, y, z, qx, qy, qz, qw]` (the report's pose layout) as a (4, 4) matrix."""
    x, y, z, qx, qy, qz, qw = (float(a) for a in v)
    n = math.sqrt(qx * qx + qy * qy + qz * qz + qw * qw)
    qx, qy, qz, qw = qx / n, qy / n, qz / n, qw / n
    T = np.eye(4)
    T[:3, :3] = [[1 - 2 * (qy * qy + qz * qz), 2 * (qx * qy - qz * qw), 2 * (qx * qz + qy * qw)],
                 [2 * (qx * qy + qz * qw), 1 - 2 * (qx * qx + qz * qz), 2 * (qy * qz - qx * qw)],
                 [2 * (qx * qz - qy * qw), 2 * (qy * qz + qx * qw), 1 - 2 * (qx * qx + qy * qy)]]
    T[:3, 3] = [x, y, z]
    return T

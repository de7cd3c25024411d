"""Python objects instead of files: a trimesh mesh, a NumPy cloud, a DLPack array
(array-api-strict), every obstacle kind, allowed contacts, approach and retreat and the
carried object, each against the same scene from files; Contact-GraspNet's pickled
predictions read only when asked."""
import json
import math
import pathlib
import subprocess
import sys

import numpy as np
import pytest

import postgrasp as pg

trimesh = pytest.importorskip("trimesh")
xp = pytest.importorskip("array_api_strict")

ROOT = pathlib.Path(__file__).resolve().parents[2]
PANDA = ROOT / "assets" / "robots" / "panda" / "panda.urdf"
CLI = ROOT / "target" / "release" / "postgrasp"


def pose(xyz, rpy=(0.0, 0.0, 0.0)):
    r, p, y = rpy
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    T = np.eye(4)
    T[:3, :3] = [[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                 [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                 [-sp, cp * sr, cp * cr]]
    T[:3, 3] = xyz
    return T


TRAJ = np.array([pose([0.45, -0.1 + 0.2 * k / 19, 0.45]) for k in range(20)])
GRASPS = np.array([pose([0, 0, 0.05], [math.pi, 0, 0]), pose([0, 0, 0.05], [math.pi, 0, math.pi / 2]),
                   pose([0, 0, 0.0], [0, math.pi / 2, 0]), pose([0, 0, 0.0], [-math.pi / 2, 0, 0])])
ROBOT = pg.Robot(PANDA, "panda_link0", "panda_hand_tcp")


def same(a, b):
    assert a.ranking == b.ranking
    assert np.array_equal(a.feasible, b.feasible) and np.array_equal(a.collision_free, b.collision_free)
    f = np.isfinite(a.cost)
    assert np.array_equal(f, np.isfinite(b.cost))
    assert np.allclose(a.cost[f], b.cost[f], rtol=1e-12, atol=0)


def score(obstacles, **kw):
    return pg.score(ROBOT, TRAJ, GRASPS, obstacles, backend="reference", **kw)


def test_a_trimesh_and_a_numpy_cloud_score_as_their_files(tmp_path):
    wall = trimesh.creation.box(extents=[0.04, 0.3, 0.3])
    wall.apply_translation([0.35, 0.0, 0.35])
    wall.export(tmp_path / "wall.obj")
    a = score([pg.mesh(wall, name="wall")])
    b = score([pg.mesh(tmp_path / "wall.obj", name="wall")])
    same(a, b)
    assert not a.collision_free.all() and a.collision_free.any()
    # the arrays as arrays, and the cloud of the wall's surface
    same(a, score([pg.mesh(wall.vertices, wall.faces, name="wall")]))
    pts, _ = trimesh.sample.sample_surface(wall, 3000, seed=3)
    np.savetxt(tmp_path / "wall.xyz", pts)
    c = score([pg.cloud(pts, voxel=0.02, name="scan")])
    same(c, score([pg.cloud(tmp_path / "wall.xyz", voxel=0.02, name="scan")]))
    # something with .points, as an Open3D cloud has
    class Scan:
        points = pts
    same(c, score([pg.cloud(Scan(), voxel=0.02, name="scan")]))
    # a wrong mesh is caught: the wall moved 5 cm
    moved = wall.copy()
    moved.apply_translation([0.05, 0, 0])
    with pytest.raises(AssertionError):
        same(a, score([pg.mesh(moved, name="wall")]))


def test_the_result_hands_on_each_grasps_pose():
    walls = [pg.box([0.35, 0.0, 0.35], [0.04, 0.3, 0.3], name="wall")]
    a = pg.score(ROBOT, TRAJ, GRASPS, walls, backend="reference", emit_joints=True)
    assert a.poses.shape == (len(GRASPS), 4, 4)
    for i in range(len(GRASPS)):
        target = TRAJ[0] @ GRASPS[i]
        tol = 1e-5 if a.feasible[i] else 1e-12
        assert np.abs(a.poses[i] - target).max() < tol
        if a.feasible[i]:
            fk = pg.fk(PANDA, "panda_link0", "panda_hand_tcp", a.joints[i, 0])
            assert np.abs(a.poses[i] - fk).max() < 1e-9
    assert np.array_equal(a.best_pose, a.poses[a.best])


def test_dlpack_arrays_are_copied_to_the_host():
    T, G = xp.asarray(TRAJ), xp.asarray(GRASPS)
    assert not isinstance(T, np.ndarray) and hasattr(T, "__dlpack__")
    walls = [pg.box([0.35, 0.0, 0.35], [0.04, 0.3, 0.3], name="wall")]
    a = pg.score(ROBOT, T, G, walls, backend="reference")
    same(a, score(walls))
    pts = np.random.default_rng(1).uniform([0.33, -0.15, 0.2], [0.37, 0.15, 0.5], (2000, 3))
    same(score([pg.cloud(xp.asarray(pts), 0.02, name="c")]), score([pg.cloud(pts, 0.02, name="c")]))
    with pytest.raises(ValueError, match="points"):
        pg.cloud(xp.asarray(np.zeros((4, 2))), 0.02)


WORLD = """cuboid:
  wall:
    dims: [0.04, 0.3, 0.3]
    pose: [0.35, 0.0, 0.35, 1.0, 0.0, 0.0, 0.0]
sphere:
  ball:
    position: [0.45, 0.2, 0.6]
    radius: 0.05
cylinder:
  post:
    radius: 0.03
    height: 0.5
    pose: [0.6, -0.2, 0.25, 1.0, 0.0, 0.0, 0.0]
"""


def test_every_obstacle_kind_and_the_scene_options(tmp_path):
    (tmp_path / "world.yml").write_text(WORLD)
    kinds = [pg.box([0.35, 0.0, 0.35], [0.04, 0.3, 0.3], name="wall"),
             pg.sphere([0.45, 0.2, 0.6], 0.05, name="ball"),
             pg.cylinder(0.03, 0.5, pose([0.6, -0.2, 0.25]), name="post")]
    a = score([pg.world(tmp_path / "world.yml")])
    same(a, score(kinds))
    # the same scene options as a TOML file, swept from the file
    opts = dict(allowed_contacts=[(["panda_hand", "panda_leftfinger", "panda_rightfinger"], "wall")],
                approach={"distance": 0.08, "samples": 4}, retreat=0.05,
                object=pg.box([0, 0, 0], [0.05, 0.05, 0.2]))
    b = score(kinds + [pg.capsule(0.02, 0.2, pose([0.3, 0.3, 0.3]), name="rod"),
                       pg.hull([[0.7, 0.3, 0.0], [0.8, 0.3, 0.0], [0.7, 0.4, 0.0], [0.7, 0.3, 0.1]], name="wedge")],
              **opts)
    rows = []
    for g in GRASPS:
        q = pg._quat_xyzw(g[:3, :3])
        rows.append(f"{{ xyz = {g[:3, 3].tolist()!r}, quat = {q!r} }}")
    traj = ", ".join(f"{{ xyz = {T[:3, 3].tolist()!r}, quat = {pg._quat_xyzw(T[:3, :3])!r} }}" for T in TRAJ)
    toml = "\n".join([
        "[robot]", f'urdf = "{PANDA}"', 'base = "panda_link0"', 'tip = "panda_hand_tcp"',
        "[trajectory]", f"poses = [{traj}]",
        *[f'[[grasps]]\nname = "g{i + 1}"\npose = {r}' for i, r in enumerate(rows)],
        '[[obstacles]]\nworld = "world.yml"',
        '[[obstacles]]\nname = "rod"\ncapsule = { radius = 0.02, length = 0.2, pose = { xyz = [0.3, 0.3, 0.3] } }',
        '[[obstacles]]\nname = "wedge"\nhull = [[0.7, 0.3, 0.0], [0.8, 0.3, 0.0], [0.7, 0.4, 0.0], [0.7, 0.3, 0.1]]',
        '[[allowed_contacts]]\nlinks = ["panda_hand", "panda_leftfinger", "panda_rightfinger"]\nobstacle = "wall"',
        "[approach]\ndistance = 0.08\nsamples = 4", "[retreat]\ndistance = 0.05",
        "[object]\nbox = { centre = [0, 0, 0], size = [0.05, 0.05, 0.2] }", ""])
    (tmp_path / "scene.toml").write_text(toml)
    r = pg.sweep(tmp_path / "scene.toml", backend="reference")
    costs = [g["cost"] if g["feasible"] else None for g in sorted(r["grasps"], key=lambda g: g["index"])]
    assert [None if not np.isfinite(c) else c for c in b.cost] == costs
    assert [i - 1 for i in r["ranking"]] == b.ranking
    assert b.report["object"] is not None and b.report["samples"] > len(TRAJ)
    # the options change the answer (the approach and the carried object are checked)
    assert not np.array_equal(np.isfinite(b.cost), np.isfinite(a.cost)) or not np.allclose(b.cost, a.cost)


def test_contact_graspnet_predictions_need_allow_pickle(tmp_path):
    rng = np.random.default_rng(5)
    g0 = np.stack([pose(rng.normal(size=3) * 0.1, rng.normal(size=3)) for _ in range(3)])
    g1 = np.stack([pose(rng.normal(size=3) * 0.1, rng.normal(size=3)) for _ in range(2)])
    # as Contact-GraspNet saves them: dicts keyed by segment id
    np.savez(tmp_path / "predictions_scene.npz", pred_grasps_cam={1: g0, 4: g1},
             scores={1: np.array([0.9, 0.8, 0.7]), 4: np.array([0.6, 0.5])},
             contact_pts={1: np.zeros((3, 3)), 4: np.zeros((2, 3))})
    with pytest.raises(ValueError, match="allow_pickle=True"):
        pg.contact_graspnet(tmp_path / "predictions_scene.npz")
    a = pg.contact_graspnet(tmp_path / "predictions_scene.npz", allow_pickle=True)
    assert a["pred_grasps_cam"].shape == (5, 4, 4)
    assert np.allclose(a["pred_grasps_cam"][3:], g1) and a["segment"].tolist() == [1, 1, 1, 4, 4]
    assert a["scores"].tolist() == [0.9, 0.8, 0.7, 0.6, 0.5]
    # the converter, and the CLI reading what it wrote, scores included
    out = tmp_path / "grasps.npz"
    subprocess.run([sys.executable, "-m", "postgrasp.convert", "contact-graspnet",
                    str(tmp_path / "predictions_scene.npz"), str(out)], check=True, capture_output=True)
    with np.load(out) as z:
        assert np.array_equal(z["pred_grasps_cam"], a["pred_grasps_cam"])
    # the CLI refuses the pickled file with the converter's name
    scene = (ROOT / "assets" / "scenes" / "pick_place.toml").read_text()
    head = scene[:scene.index("# 1: from")].replace("../robots/panda/panda.urdf", str(PANDA))
    for f, want in [("predictions_scene.npz", "pickled"), ("grasps.npz", None)]:
        extra = (f'grasp_files = [{{ file = "{tmp_path / f}", key = "pred_grasps_cam", scores = "scores" }}]\n')
        (tmp_path / "s.toml").write_text(extra + head)
        p = subprocess.run([str(CLI), "sweep", str(tmp_path / "s.toml"), "--json", "-", "--backend", "reference"],
                           capture_output=True, text=True)
        if want:
            assert p.returncode != 0 and want in p.stderr, p.stderr
        else:
            assert p.returncode == 0, p.stderr
            r = json.loads(p.stdout)
            assert [g["generator_score"] for g in r["grasps"]] == [0.9, 0.8, 0.7, 0.6, 0.5]

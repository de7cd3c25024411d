"""The array API (`pg.Robot`, `pg.score`) against the TOML path on the same scene,
shapes checked at the boundary, float32 widened, cuRobo's quaternion order."""
import math
import pathlib

import numpy as np
import pytest

import postgrasp as pg

ROOT = pathlib.Path(__file__).resolve().parents[2]
PANDA = ROOT / "assets" / "robots" / "panda" / "panda.urdf"


def quat_matrix(q):
    x, y, z, w = np.asarray(q, dtype=float) / np.linalg.norm(q)
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


def pose(xyz, q):
    T = np.eye(4)
    T[:3, :3] = quat_matrix(q)
    T[:3, 3] = xyz
    return T


# the object carried 0.2 m along y at 0.45 m; five grasps from the top and the side
TRAJ = [pose([0.45, -0.1 + 0.2 * k / 19, 0.45], [0, 0, 0, 1]) for k in range(20)]
C, S = math.cos(math.pi / 4), math.sin(math.pi / 4)
GRASPS = [
    pose([0, 0, 0.05], [1, 0, 0, 0]),
    pose([0, 0, 0.05], [C, S, 0, 0]),
    pose([0, 0, 0.0], [0, S, 0, C]),
    pose([0, 0, 0.0], [S, 0, 0, C]),
    pose([0, 0, 0.03], [0.9, 0.1, 0.3, 0.2]),
]
WALL = dict(centre=[0.35, 0.0, 0.35], size=[0.04, 0.3, 0.3])


def toml_scene(tmp_path):
    def row(T):
        q = pg._quat_xyzw(T[:3, :3])
        return f"{{ xyz = {T[:3, 3].tolist()!r}, quat = {q!r} }}"

    lines = ["[robot]", f"urdf = \"{PANDA}\"", "base = \"panda_link0\"", "tip = \"panda_hand_tcp\"", "",
             "[trajectory]", "poses = [" + ", ".join(row(T) for T in TRAJ) + "]", ""]
    for i, g in enumerate(GRASPS):
        lines += ["[[grasps]]", f"name = \"g{i + 1}\"", f"pose = {row(g)}", ""]
    lines += ["[[obstacles]]", "name = \"wall\"", f"box = {{ centre = {WALL['centre']!r}, size = {WALL['size']!r} }}", ""]
    p = tmp_path / "scene.toml"
    p.write_text("\n".join(lines))
    return p


def test_score_equals_the_toml_path(tmp_path):
    robot = pg.Robot(PANDA, "panda_link0", "panda_hand_tcp")
    res = pg.score(robot, np.array(TRAJ), np.array(GRASPS), [pg.box(**WALL, name="wall")],
                   backend="cpu", emit_joints=True)
    want = pg.sweep(toml_scene(tmp_path), backend="cpu")
    assert res.cost.shape == (5,) and res.feasible.shape == (5,)
    for i, g in enumerate(want["grasps"]):
        assert res.feasible[i] == g["feasible"]
        if g["feasible"]:
            assert res.cost[i] == pytest.approx(g["cost"], rel=1e-9)
            assert res.collision_free[i] == g["collision_free"]
        else:
            assert math.isinf(res.cost[i]) and res.reasons[i]
    assert res.best == want["best"] - 1
    assert res.joints.shape == (5, 20, 7)
    # a moved wall gives other costs: the comparison can fail
    moved = pg.score(robot, np.array(TRAJ), np.array(GRASPS),
                     [pg.box([0.30, 0.0, 0.35], WALL["size"])], backend="cpu")
    assert not np.allclose(moved.cost[res.feasible], res.cost[res.feasible])


def test_float32_is_widened_and_bad_shapes_are_named():
    robot = pg.Robot(PANDA, "panda_link0", "panda_hand_tcp")
    a = pg.score(robot, np.array(TRAJ, dtype=np.float32), np.array(GRASPS, dtype=np.float32), backend="cpu")
    assert a.cost.shape == (5,)
    with pytest.raises(ValueError, match=r"grasps: expected \(N, 4, 4\)"):
        pg.score(robot, np.array(TRAJ), np.zeros((5, 3, 3)))
    with pytest.raises(ValueError, match="trajectory: need at least 2"):
        pg.score(robot, np.array(TRAJ[:1]), np.array(GRASPS))
    bad = np.array(GRASPS)
    bad[2, 0, 3] = np.nan
    with pytest.raises(ValueError, match=r"grasps\[2\] is not finite"):
        pg.score(robot, np.array(TRAJ), bad)
    with pytest.raises(ValueError, match="delta"):
        pg.score(robot, np.array(TRAJ), np.array(GRASPS), delta=0.0)
    with pytest.raises(ValueError, match="no_such_link"):
        pg.score(pg.Robot(PANDA, "panda_link0", "no_such_link"), np.array(TRAJ), np.array(GRASPS))


def test_curobo_quaternions():
    assert np.allclose(pg.wxyz_to_xyzw([1.0, 0.0, 0.0, 0.0]), [0, 0, 0, 1])
    assert np.allclose(pg.wxyz_to_xyzw([[0.5, 0.1, 0.2, 0.3]]), [[0.1, 0.2, 0.3, 0.5]])


def test_live_equals_fresh_sweeps_of_the_moved_scene(tmp_path):
    scene = ROOT / "assets" / "scenes" / "fig7_live.toml"
    live = pg.Live(scene, backend="cpu")
    first = pg.sweep(scene, backend="cpu")
    costs, best, _ = live.score({}, t=0.0)
    want = np.array([g["cost"] if g["feasible"] else np.nan for g in first["grasps"]])
    assert np.allclose(costs, want, rtol=1e-12, equal_nan=True)
    assert best == first["best"] - 1
    # the tracked box moved onto the object's path: the scores change
    moved, _, doc = live.score({"box": {"xyz": [0.45, 0.1, 0.6], "quat": [0, 0, 0, 1]}}, t=1.0)
    assert doc["t"] == 1.0
    assert not np.allclose(moved, costs, equal_nan=True)
    with pytest.raises(ValueError, match="no obstacle named"):
        live.score({"no-such": {"xyz": [0, 0, 0]}}, t=2.0)


def test_live_from_arrays_equals_score_of_each_placement():
    robot = pg.Robot(PANDA, "panda_link0", "panda_hand_tcp")
    T, G = np.array(TRAJ), np.array(GRASPS)
    wall = pg.box(**WALL, name="wall")
    live = pg.Live(robot, T, G, [wall], backend="cpu")
    assert live.names == ["g1", "g2", "g3", "g4", "g5"]
    costs, best, _ = live.score([wall])
    ref = pg.score(robot, T, G, [wall], backend="cpu")
    want = np.where(ref.feasible, ref.cost, np.nan)
    assert np.allclose(costs, want, rtol=1e-12, equal_nan=True)
    assert best == ref.best
    # the wall moved and turned: the same as a fresh score with it there
    moved = pg.box(centre=[0.42, 0.05, 0.4], size=WALL["size"], rpy=[0.0, 0.0, 0.3])
    got, best2, _ = live.score([moved])
    ref2 = pg.score(robot, T, G, [pg.box(moved["centre"], moved["size"], moved["rpy"], name="wall")],
                    backend="cpu")
    want2 = np.where(ref2.feasible, ref2.cost, np.nan)
    assert np.allclose(got, want2, rtol=1e-9, equal_nan=True)
    assert not np.allclose(got, want, equal_nan=True)  # it did move: the rejecting case
    assert best2 == ref2.best
    # planes for a box, another size, a wrong count: clear errors
    with pytest.raises(ValueError, match="a planes for the box"):
        live.score([pg.planes([[0, 0, 1, 0.0]])])
    with pytest.raises(ValueError, match="size"):
        live.score([pg.box(WALL["centre"], [0.1, 0.1, 0.1])])
    with pytest.raises(ValueError, match="1 this Live"):
        live.score([wall, wall])
    with pytest.raises(ValueError, match="trajectory and the grasps"):
        pg.Live(robot, T)


def test_the_array_api_writes_no_files_and_its_quaternions_are_the_scalar_ones(tmp_path, monkeypatch):
    # no scene is written: the spec goes to the library in memory
    monkeypatch.chdir(tmp_path)
    monkeypatch.setenv("TMPDIR", str(tmp_path / "no-such-folder"))
    robot = pg.Robot(PANDA, "panda_link0", "panda_hand_tcp")
    res = pg.score(robot, np.array(TRAJ), np.array(GRASPS), [pg.box(**WALL)], backend="cpu")
    assert res.feasible.any() and list(tmp_path.iterdir()) == []
    # the vectorised quaternions are the scalar formula's, bit for bit, on every branch
    rng = np.random.default_rng(5)
    Rs = [np.linalg.qr(rng.normal(size=(3, 3)))[0] for _ in range(300)]
    Rs = [R if np.linalg.det(R) > 0 else -R for R in Rs]
    Rs += [np.diag([1.0, -1, -1]), np.diag([-1.0, 1, -1]), np.diag([-1.0, -1, 1]), np.eye(3)]
    Rs = np.array(Rs)
    want = np.array([pg._quat_of(R) for R in Rs])
    assert np.array_equal(pg._quats_xyzw(Rs), want)
    assert not np.array_equal(pg._quats_xyzw(Rs[:, ::-1]), want)
    # a bad grasp is named by the library, as in a scene
    bad = np.array(GRASPS)
    bad[2, :3, :3] *= 0.0
    with pytest.raises(ValueError, match="grasps"):
        pg.score(robot, np.array(TRAJ), bad, [pg.box(**WALL)], backend="cpu")


def test_a_scene_that_carries_an_object_reports_the_arm_running_into_it(tmp_path):
    # grasp 1 holds the object from the top (TCP z down); a rod running up from it
    # passes through the hand and the wrist
    scene = toml_scene(tmp_path)
    scene.write_text(scene.read_text()
                     + "\n[object]\nbox = { centre = [0.0, 0.0, 0.35], size = [0.02, 0.02, 0.5] }\n")
    r = pg.sweep(scene, backend="cpu")
    assert r["object"]["describe"].startswith("box")
    assert "panda_leftfinger" in r["object"]["allowed"]
    g1 = r["grasps"][0]
    assert g1["feasible"] and g1["collision_free"] is False
    assert g1["object_colliding_samples"] > 0
    assert g1["first_collision"]["kind"] == "object"

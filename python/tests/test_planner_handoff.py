"""The chosen grasp handed to a planner: the report's poses against Pinocchio's FK of
the report's joints (the PyPI package pin), and `--grasps-out`'s moveit_msgs/Grasp
file read back by examples/publish_grasps.py in its dry-run mode."""
import json
import os
import pathlib
import subprocess
import sys

import numpy as np
import pytest

pin = pytest.importorskip("pinocchio") if os.environ.get("POSTGRASP_REQUIRE_THIRD_PARTY") != "1" else __import__("pinocchio")

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "postgrasp"
PANDA = ROOT / "assets" / "robots" / "panda" / "panda.urdf"
SCENE = ROOT / "assets" / "scenes" / "pick_place.toml"


def _pose(v):
    """[x, y, z, qx, qy, qz, qw] as a 4 x 4 matrix."""
    return pin.XYZQUATToSE3(np.array(v)).homogeneous


def _fk(model, data, joints, frame):
    q = pin.neutral(model)
    for k, v in enumerate(joints):
        q[model.joints[k + 1].idx_q] = v
    pin.framesForwardKinematics(model, data, q)
    return data.oMf[model.getFrameId(frame, pin.BODY)].homogeneous


def test_the_reported_pose_is_fk_of_the_reported_joints(tmp_path):
    out = tmp_path / "grasps.json"
    r = json.loads(subprocess.run(
        [str(CLI), "sweep", str(SCENE), "--backend", "reference", "--json", "-", "--no-timing",
         "--grasps-out", str(out), "--grasp-link", "panda_link8"],
        check=True, capture_output=True, text=True).stdout)
    model = pin.buildModelFromUrdf(str(PANDA))
    data = model.createData()
    world_from_base = np.array(r["robot"]["world_from_base"])
    rows = [g for g in r["grasps"] if g["feasible"]]
    assert len(rows) >= 2
    for g in rows:
        got = world_from_base @ _fk(model, data, g["grasp_joints"], "panda_hand_tcp")
        want = _pose(g["world_from_tcp"])
        assert np.abs(got - want).max() < 1e-9, g["name"]
    # a deliberately wrong pairing is caught: one grasp's pose, another's joints
    a, b = rows[0], rows[-1]
    other = world_from_base @ _fk(model, data, b["grasp_joints"], "panda_hand_tcp")
    assert np.abs(other - _pose(a["world_from_tcp"])).max() > 1e-3

    # the planner's file: the collision-free grasps in ranking order, grasp_pose the
    # pose of panda_link8 in the base frame at the same joints
    doc = json.loads(out.read_text())
    assert doc["format"] == "moveit_msgs/Grasp" and doc["grasp_link"] == "panda_link8"
    by_number = {g["index"]: g for g in r["grasps"]}
    free = [by_number[i]["name"] for i in r["ranking"] if by_number[i]["collision_free"]]
    assert [m["id"] for m in doc["grasps"]] == free and free
    by_name = {g["name"]: g for g in r["grasps"]}
    for m in doc["grasps"]:
        p = m["grasp_pose"]
        assert p["header"]["frame_id"] == "panda_link0"
        o, t = p["pose"]["orientation"], p["pose"]["position"]
        got = pin.XYZQUATToSE3(np.array([t["x"], t["y"], t["z"], o["x"], o["y"], o["z"], o["w"]])).homogeneous
        want = _fk(model, data, by_name[m["id"]]["grasp_joints"], "panda_link8")
        assert np.abs(got - want).max() < 1e-9, m["id"]
        assert 0.0 < m["grasp_quality"] <= 1.0
    dry = subprocess.run([sys.executable, str(ROOT / "examples" / "publish_grasps.py"), str(out), "--dry-run"],
                         check=True, capture_output=True, text=True).stdout
    assert f"{len(free)} grasps checked" in dry


def test_a_link_off_the_chain_is_refused(tmp_path):
    p = subprocess.run([str(CLI), "sweep", str(SCENE), "--grasps-out", str(tmp_path / "g.json"),
                        "--grasp-link", "panda_leftfinger_x"], capture_output=True, text=True)
    assert p.returncode != 0 and "panda_leftfinger_x" in p.stderr and "not a link of the chain" in p.stderr
    assert not (tmp_path / "g.json").exists()

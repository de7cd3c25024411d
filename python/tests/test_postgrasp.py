"""The Python package against the CLI: the same documents, errors as ValueError,
sweeps from several threads at once."""
import json
import os
import pathlib
import sysconfig
import subprocess
from concurrent.futures import ThreadPoolExecutor

import numpy as np
import pytest

import postgrasp as pg

ROOT = pathlib.Path(__file__).resolve().parents[2]
CLI = ROOT / "target" / "release" / "postgrasp"
SCENES = sorted((ROOT / "assets" / "scenes").glob("*.toml"))
# scenes whose robot is read from example-robot-data, through AMENT_PREFIX_PATH as
# their comments say (pip installs the package under cmeel.prefix)
_CMEEL = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix"
if (_CMEEL / "share" / "example-robot-data").is_dir():
    os.environ["AMENT_PREFIX_PATH"] = str(_CMEEL)
else:
    SCENES = [s for s in SCENES if "package://example-robot-data" not in s.read_text()]
PANDA = ROOT / "assets" / "robots" / "panda" / "panda.urdf"


def cli_json(*args):
    out = subprocess.run([str(CLI), *map(str, args)], check=True, capture_output=True, text=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("scene", SCENES, ids=lambda p: p.name)
def test_sweep_equals_the_cli_json(scene):
    want = cli_json("sweep", scene, "--backend", "cpu", "--no-timing", "--json", "-")
    got = pg.sweep(scene, backend="cpu", no_timing=True)
    assert got == want


def test_a_changed_document_is_told_apart():
    # the rejecting case of the comparison above
    scene = ROOT / "assets" / "scenes" / "pick_place.toml"
    got = pg.sweep(scene, no_timing=True)
    got["grasps"][0]["cost"] += 1e-9
    assert got != cli_json("sweep", scene, "--no-timing", "--backend", "cpu", "--json", "-")


def test_errors_are_value_errors_with_the_message(tmp_path):
    with pytest.raises(ValueError, match="cannot read"):
        pg.sweep(tmp_path / "missing.toml")
    bad = tmp_path / "bad.toml"
    bad.write_text("[robot]\nurdf = 3\n")
    with pytest.raises(ValueError, match="bad.toml"):
        pg.sweep(bad)
    with pytest.raises(ValueError, match="not one of"):
        pg.sweep(ROOT / "assets" / "scenes" / "pick_place.toml", backend="quantum")
    with pytest.raises(ValueError, match="friction"):
        pg.grasps(ROOT / "assets" / "objects" / "can.obj", friction=-1.0)
    with pytest.raises(ValueError, match="panda_link0"):
        pg.fk(PANDA, "panda_link0", "panda_hand_tcp", [0.0, 1.0])


def test_sweeps_from_several_threads_agree():
    scene = ROOT / "assets" / "scenes" / "peg_push.toml"
    one = pg.sweep(scene, no_timing=True)
    with ThreadPoolExecutor(4) as ex:
        many = list(ex.map(lambda _: pg.sweep(scene, no_timing=True), range(4)))
    assert all(m == one for m in many)


def test_grasps_as_arrays_equal_the_cli_document(tmp_path):
    can = ROOT / "assets" / "objects" / "can.obj"
    g = pg.grasps(can, count=30, seed=3)
    assert g.poses.shape == (30, 4, 4) and g.width.shape == (30,) and g.contacts.shape == (30, 2, 3)
    assert np.allclose(g.poses[:, 3], [0, 0, 0, 1])
    want = cli_json("grasps", can, "--count", "30", "--seed", "3", "--json", "-")
    assert [x["name"] for x in g.document["grasps"]] == [x["name"] for x in want["grasps"]]
    for row, x in zip(g.poses, want["grasps"]):
        assert np.allclose(row[:3, 3], x["xyz"], atol=0, rtol=0)
    assert np.array_equal(g.width, [x["width"] for x in want["grasps"]])


def test_grasps_with_another_gripper_equal_the_cli(tmp_path):
    can = ROOT / "assets" / "objects" / "can.obj"
    linkage = ROOT / "assets" / "robots" / "linkage_2f" / "linkage_2f.urdf"
    spec = tmp_path / "linkage.toml"
    spec.write_text(f'[gripper]\nurdf = "{linkage}"\ntcp = "gripper_tcp"\n')
    want = cli_json("grasps", can, "--count", "12", "--gripper", spec, "--json", "-")
    for g in (pg.grasps(can, count=12, gripper=spec),
              pg.grasps(can, count=12, gripper={"urdf": linkage, "tcp": "gripper_tcp"})):
        assert g.poses.shape == (12, 4, 4)
        assert np.array_equal(g.width, [x["width"] for x in want["grasps"]])
        for row, x in zip(g.poses, want["grasps"]):
            assert np.allclose(row[:3, 3], x["xyz"], atol=0, rtol=0)
    # a hand with no URDF, described; its opening bounds every width
    d = pg.grasps(can, count=12, gripper={"opening": [0.0, 0.09], "finger": [0.01, 0.02, 0.05]})
    assert len(d.width) == 12 and np.all(d.width <= 0.09)
    assert not np.array_equal(d.poses, g.poses)
    with pytest.raises(ValueError, match="fingre"):
        pg.grasps(can, gripper={"opening": [0.0, 0.09], "fingre": 1})
    with pytest.raises(ValueError, match="opening"):
        pg.grasps(can, gripper={"opening": [0.1, 0.05], "finger": [0.01, 0.02, 0.05]})


def test_fk_equals_the_cli():
    q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.8, 0.7]
    want = cli_json("fk", "--urdf", PANDA, "--base", "panda_link0", "--tip", "panda_hand_tcp",
                    "--q", ",".join(map(str, q)), "--json")
    assert np.array_equal(pg.fk(PANDA, "panda_link0", "panda_hand_tcp", q), np.array(want["matrix"]))


def test_ik_equals_the_cli():
    q = [0.1, -0.5, 0.2, -2.0, 0.3, 1.8, 0.7]
    T = pg.fk(PANDA, "panda_link0", "panda_hand_tcp", q)
    r = pg.ik(PANDA, "panda_link0", "panda_hand_tcp", T)
    assert r["converged"] and r["position_error"] < 1e-6
    # the CLI solves the same pose, given as x, y, z, qx, qy, qz, qw
    row = pg._row(T)
    want = cli_json("ik", "--urdf", PANDA, "--base", "panda_link0", "--tip", "panda_hand_tcp",
                    "--pose", ",".join(repr(v) for v in row), "--json")
    assert np.array_equal(r["q"], np.array(want["q"]))
    assert r["iterations"] == want["iterations"]
    # the solution reaches the pose
    assert np.allclose(pg.fk(PANDA, "panda_link0", "panda_hand_tcp", r["q"]), T, atol=1e-6)
    with pytest.raises(ValueError, match="mode"):
        pg.ik(PANDA, "panda_link0", "panda_hand_tcp", T, mode="sideways")
    with pytest.raises(ValueError, match="seed"):
        pg.ik(PANDA, "panda_link0", "panda_hand_tcp", T, seed=[0.0])


def test_learned_grasps_equal_the_cli():
    demo = ROOT / "assets" / "demos" / "can_side.toml"
    carton = ROOT / "assets" / "objects" / "carton.obj"
    g = pg.grasps(carton, count=10, method="learned", demo=demo)
    assert g.poses.shape == (10, 4, 4) and g.document["method"] == "learned"
    cli = cli_json("grasps", carton, "--method", "learned", "--count", "10", "--demo", demo, "--json", "-")
    assert [x["xyz"] for x in g.document["grasps"]] == [x["xyz"] for x in cli["grasps"]]
    with pytest.raises(ValueError, match="needs demo or model"):
        pg.grasps(carton, method="learned")
    with pytest.raises(ValueError, match="view"):
        pg.grasps(carton, view=(1.0, 2.0))

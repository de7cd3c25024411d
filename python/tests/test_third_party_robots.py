"""IK on robots postgrasp does not ship, verified by Pinocchio on their own URDFs
(the PyPI packages example-robot-data and pin, installed by tools/test_all.sh)."""
import os
import sysconfig

import numpy as np
import pytest

import postgrasp as pg

pin = pytest.importorskip("pinocchio") if os.environ.get("POSTGRASP_REQUIRE_THIRD_PARTY") != "1" else __import__("pinocchio")

ROBOTS = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "share", "example-robot-data", "robots")
ARMS = [
    ("ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    ("xarm_description/urdf/xarm7.urdf", "link_base", "link_eef"),
]


def _frame(model, name):
    return model.getFrameId(name, pin.BODY)


@pytest.mark.parametrize("rel,base,tip", ARMS)
def test_ik_solutions_verify_with_pinocchio(rel, base, tip):
    urdf = os.path.join(ROBOTS, rel)
    model = pin.buildModelFromUrdf(urdf)
    data = model.createData()
    rng = np.random.default_rng(11)
    n, verified = 50, 0
    for _ in range(n):
        q = pin.randomConfiguration(model)
        pin.framesForwardKinematics(model, data, q)
        target = (data.oMf[_frame(model, base)].inverse() * data.oMf[_frame(model, tip)]).homogeneous
        r = pg.ik(urdf, base, tip, target, rng_seed=int(rng.integers(1, 1 << 30)))
        if not r["converged"]:
            continue
        # Pinocchio's FK of postgrasp's answer, in the same joint order (the chain's
        # joints are every moving joint of these arms)
        q2 = pin.neutral(model)
        for k, v in enumerate(r["q"]):
            q2[model.joints[k + 1].idx_q] = v
        pin.framesForwardKinematics(model, data, q2)
        got = (data.oMf[_frame(model, base)].inverse() * data.oMf[_frame(model, tip)]).homogeneous
        dp = np.linalg.norm(got[:3, 3] - target[:3, 3])
        dr = np.linalg.norm(pin.log3(got[:3, :3].T @ target[:3, :3]))
        inside = all(model.lowerPositionLimit[model.joints[k + 1].idx_q] - 1e-9 <= v
                     <= model.upperPositionLimit[model.joints[k + 1].idx_q] + 1e-9
                     for k, v in enumerate(r["q"]))
        if dp < 1e-5 and dr < 1e-5 and inside:
            verified += 1
    assert verified >= 0.98 * n, f"{rel}: {verified} of {n} IK solutions verify with Pinocchio"


def test_a_missing_mesh_does_not_stop_fk():
    # FK reads no mesh: a URDF copied away from its package still answers
    import shutil
    import tempfile
    d = tempfile.mkdtemp()
    urdf = shutil.copy(os.path.join(ROBOTS, ARMS[0][0]), d)
    T = pg.fk(urdf, "base_link", "tool0", [0.1, -0.5, 0.3, 0.0, 0.2, 0.0])
    assert T.shape == (4, 4)


def test_a_robot_named_by_package_url_scores_as_the_same_file():
    share = os.path.dirname(os.path.dirname(ROBOTS))
    rel, base, tip = ARMS[0]
    by_file = pg.Robot(os.path.join(ROBOTS, rel), base, tip)
    by_package = pg.Robot("package://example-robot-data/robots/" + rel, base, tip, package_paths=[share])
    q = np.array([0.3, -1.2, 1.4, -1.7, -1.57, 0.2])
    T = pg.fk(by_file.urdf, base, tip, q)
    traj = np.stack([T, T @ np.array([[1, 0, 0, 0], [0, 1, 0, 0.02], [0, 0, 1, 0], [0, 0, 0, 1.0]])])
    grasps = np.eye(4)[None]
    obstacles = [pg.box([T[0, 3], T[1, 3] + 0.3, T[2, 3]], [0.05, 0.05, 0.05])]
    a = pg.score(by_file, traj, grasps, obstacles, backend="cpu")
    b = pg.score(by_package, traj, grasps, obstacles, backend="cpu")
    assert a.feasible[0] and np.array_equal(a.cost, b.cost)
    with pytest.raises(ValueError, match="no_such_description"):
        pg.score(pg.Robot("package://no_such_description/arm.urdf", base, tip), traj, grasps, obstacles,
                 backend="cpu")

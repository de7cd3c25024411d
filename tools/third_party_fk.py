#!/usr/bin/env python3
"""Reference FK for robots postgrasp does not ship, computed with Pinocchio.

Reads the unedited URDFs of the PyPI package `example-robot-data` and writes, for
each robot, seeded joint vectors inside the limits and the pose of the tip link in
the base link's frame (4x4), as Pinocchio computes them. `tests/third_party_robots.rs`
checks postgrasp's FK against this file on the same URDFs.

    python3 -m pip install pin==4.1.0 example-robot-data==6.0.0
    python3 tools/third_party_fk.py > tests/data/third_party_fk.json
"""
import json
import os
import sys
import sysconfig

import numpy as np
import pinocchio as pin

ROBOTS = [
    # name, URDF below example-robot-data/robots, base link, tip link
    ("panda", "panda_description/urdf/panda.urdf", "panda_link0", "panda_hand"),
    ("ur5", "ur_description/urdf/ur5_robot.urdf", "base_link", "tool0"),
    ("kinova", "kinova_description/robots/kinova.urdf", "base", "j2s6s200_end_effector"),
    ("xarm7", "xarm_description/urdf/xarm7.urdf", "link_base", "link_eef"),
    ("z1", "z1_description/urdf/z1.urdf", "link00", "gripperStator"),
]
SAMPLES = 40


def robots_dir():
    share = os.path.join(sysconfig.get_paths()["purelib"], "cmeel.prefix", "share")
    return os.path.join(share, "example-robot-data", "robots")


def chain_joints(model, base, tip):
    """Names of the moving joints on the path base -> tip, base first."""
    fb, ft = model.getFrameId(base, pin.BODY), model.getFrameId(tip, pin.BODY)
    jb, jt = model.frames[fb].parentJoint, model.frames[ft].parentJoint
    path = []
    j = jt
    while j != jb and j != 0:
        path.append(j)
        j = model.parents[j]
    return [model.names[j] for j in reversed(path)]


def main():
    rng = np.random.default_rng(7)
    out = {"generator": f"pinocchio {pin.__version__}", "package": "example-robot-data 6.0.0", "robots": []}
    for name, rel, base, tip in ROBOTS:
        model = pin.buildModelFromUrdf(os.path.join(robots_dir(), rel))
        data = model.createData()
        joints = chain_joints(model, base, tip)
        samples = []
        for _ in range(SAMPLES):
            q = pin.neutral(model)
            chain_q = []
            for jn in joints:
                jid = model.getJointId(jn)
                jm = model.joints[jid]
                lo = model.lowerPositionLimit[jm.idx_q]
                hi = model.upperPositionLimit[jm.idx_q]
                if jm.nq == 2 or not (np.isfinite(lo) and np.isfinite(hi)) or hi - lo > 2 * np.pi:
                    lo, hi = -np.pi, np.pi
                v = float(rng.uniform(lo, hi))
                if jm.nq == 2:
                    q[jm.idx_q], q[jm.idx_q + 1] = np.cos(v), np.sin(v)
                else:
                    q[jm.idx_q] = v
                chain_q.append(v)
            pin.framesForwardKinematics(model, data, q)
            base_from_tip = data.oMf[model.getFrameId(base, pin.BODY)].inverse() * data.oMf[model.getFrameId(tip, pin.BODY)]
            samples.append({"q": chain_q, "base_from_tip": base_from_tip.homogeneous.tolist()})
        out["robots"].append({"name": name, "urdf": rel, "base": base, "tip": tip, "joints": joints,
                              "samples": samples})
    json.dump(out, sys.stdout, indent=1)
    sys.stdout.write("\n")


if __name__ == "__main__":
    main()

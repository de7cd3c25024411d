#!/usr/bin/env python3
"""Reference tip poses of an arm with mimic joints on its chain, from Pinocchio.

Pinocchio (4.x, `mimic=True`) folds each `<mimic>` joint into the joint it follows, so
its configuration holds the free joints only. Writes `tests/data/mimic_chain_fk.json`:
for random free-joint values, the tip pose `base_from_tip` (4x4, row-major).

    python3 tools/mimic_chain_fk.py
"""
import json
import pathlib

import numpy as np
import pinocchio as pin

root = pathlib.Path(__file__).resolve().parents[1]
urdf = root / "tests/data/mimic_chain.urdf"
# Pinocchio follows no mimic of a mimic: j7 follows j3 (0.5 * j3 - 0.1), and j3 follows
# j2 (-0.8 * j2 + 0.3), so it is given j7 = -0.4 * j2 + 0.05, the same by definition
text = urdf.read_text().replace('<mimic joint="j3" multiplier="0.5" offset="-0.1"/>',
                                '<mimic joint="j2" multiplier="-0.4" offset="0.05"/>')
assert "-0.4" in text
model = pin.buildModelFromXML(text, mimic=True)
data = model.createData()
tip = model.getFrameId("tip")
rng = np.random.default_rng(7)
samples = []
free = [n for n in model.names[1:] if model.joints[model.getJointId(n)].shortname() != "JointModelMimic"]
for _ in range(40):
    # within limits where the followers stay within theirs (j2 in [-1.8, 1.8]: j3 = -0.8 j2 + 0.3)
    q = np.array([rng.uniform(-1.5, 1.5) for _ in range(model.nq)])
    pin.framesForwardKinematics(model, data, q)
    samples.append({"q_free": q.tolist(), "matrix": data.oMf[tip].homogeneous.tolist()})
out = {"generator": f"pinocchio {pin.__version__}, mimic=True", "urdf": urdf.name,
       "free_joints": free, "nq": int(model.nq), "samples": samples}
(root / "tests/data/mimic_chain_fk.json").write_text(json.dumps(out, indent=1) + "\n")
print(f"{len(samples)} samples, nq = {model.nq}, free joints {free}")

#!/usr/bin/env python3
"""Reference poses of a mimic-joint gripper's links, computed with Pinocchio.

Pinocchio (4.x, `mimic=True`) folds each `<mimic>` joint into the joint it follows, so
the model has one configuration variable, the driving joint. For drive values across
its range this writes every link's pose in the root link's frame (4x4).
`tests/grippers.rs` checks postgrasp's hand model against it.

    python3 -m pip install pin==4.1.0
    python3 tools/linkage_fk.py [URDF] > tests/data/linkage_2f_fk.json
"""
import json
import pathlib
import sys

import numpy as np
import pinocchio as pin

ROOT = pathlib.Path(__file__).resolve().parent.parent
urdf = sys.argv[1] if len(sys.argv) > 1 else str(ROOT / "assets/robots/linkage_2f/linkage_2f.urdf")
model = pin.buildModelFromUrdf(urdf, mimic=True)
data = model.createData()
assert model.nq == 1, f"expected one configuration variable, got {model.nq}"
lo, hi = float(model.lowerPositionLimit[0]), float(model.upperPositionLimit[0])
out = {"generator": f"pinocchio {pin.__version__}, mimic=True", "urdf": pathlib.Path(urdf).name,
       "driver": model.names[1], "samples": []}
for drive in np.linspace(lo, hi, 9):
    pin.framesForwardKinematics(model, data, np.array([drive]))
    links = {}
    for i, f in enumerate(model.frames):
        if f.type == pin.FrameType.BODY:
            links[f.name] = data.oMf[i].homogeneous.tolist()
    out["samples"].append({"drive": float(drive), "links": links})
json.dump(out, sys.stdout, indent=1)
print()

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

__all__ = ["sweep", "grasps", "fk", "Grasps"]


def sweep(scene, backend="cpu", emit_joints=False, profile=False, no_timing=False):
    """Score and rank every grasp of a scene file: the `postgrasp sweep --json`
    document as Python objects (dicts, lists, floats). `backend`: cpu, reference, gpu,
    auto. The GIL is released while it runs."""
    return json.loads(_postgrasp.sweep_json(str(scene), backend, emit_joints, profile, no_timing))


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
           tcp="panda_hand_tcp", hand=None):
    """Antipodal grasps of a mesh (OBJ, STL, PLY) or a point cloud (PLY, PCD, XYZ) for
    the robot's parallel-jaw gripper (default the bundled Panda)."""
    p, w, q, c, doc = _postgrasp.grasps(str(object), count, friction, seed, roll_steps, scale,
                                         None if robot is None else str(robot), tcp, hand)
    return Grasps(p, w, q, c, json.loads(doc))


def fk(urdf, base, tip, q):
    """The tip pose (4, 4) of joint vector `q` (rad or m) in the base frame."""
    return _postgrasp.fk(str(urdf), base, tip, [float(v) for v in np.asarray(q, dtype=float).ravel()])

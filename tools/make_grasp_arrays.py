#!/usr/bin/env python3
"""Writes the NumPy grasp fixtures of tests/reference/grasps/ with numpy itself, as
grasp generators write them: (N, 4, 4) poses (.npy; Contact-GraspNet-like .npz with a
named key), GraspNet (N, 17) arrays, and broken files for the error tests."""
import os, sys
import numpy as np

out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "tests", "reference", "grasps")
os.makedirs(out, exist_ok=True)

def rot(axis, a):
    axis = np.asarray(axis, float); axis /= np.linalg.norm(axis)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K

def pose(R, t):
    T = np.eye(4); T[:3, :3] = R; T[:3, 3] = t
    return T

# three grasps: from the top (TCP z down), from -x (z along +x), tilted
poses = np.stack([
    pose(rot([1, 0, 0], np.pi), [0.0, 0.0, 0.08]),
    pose(rot([0, 1, 0], np.pi / 2), [-0.05, 0.0, 0.0]),
    pose(rot([0, 1, 0], 2.0), [-0.04, 0.0, 0.03]),
])
np.save(os.path.join(out, "poses.npy"), poses)
np.savez(os.path.join(out, "cgn.npz"), pred_grasps_cam=poses.astype(np.float32), scores=np.array([0.9, 0.8, 0.7]))

# GraspNet: [score, width, height, depth, R (row-major), t, object_id]
rows = []
for k, (w, R, t) in enumerate([
    (0.02, rot([1, 0, 0], 0.0), [0.0, 0.0, 0.05]),
    (0.05, rot([0, 0, 1], 0.5), [0.01, 0.0, 0.05]),
    (0.09, rot([0, 1, 0], 1.0), [0.0, 0.02, 0.05]),
    (0.12, rot([1, 1, 0], 2.0), [0.0, 0.0, 0.06]),
]):
    rows.append([0.5 + 0.1 * k, w, 0.02, 0.03, *R.reshape(-1), *t, 7])
np.savez(os.path.join(out, "graspnet.npz"), grasps=np.array(rows, dtype=np.float32))

np.save(os.path.join(out, "bad_shape.npy"), np.zeros((2, 3, 3)))
nan = poses.copy(); nan[1, 0, 3] = np.nan
np.save(os.path.join(out, "nan.npy"), nan)
skew = poses.copy(); skew[0, :3, :3] *= 1.5
np.save(os.path.join(out, "not_rotation.npy"), skew)
np.save(os.path.join(out, "pickled.npy"), np.array([{"a": 1}], dtype=object), allow_pickle=True)
np.save(os.path.join(out, "ints.npy"), np.zeros((1, 4, 4), dtype=np.int32))
with open(os.path.join(out, "poses.npy"), "rb") as f:
    data = f.read()
with open(os.path.join(out, "truncated.npy"), "wb") as f:
    f.write(data[: len(data) - 40])
print("wrote", out)

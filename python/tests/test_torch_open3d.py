"""Objects as users hold them in the libraries they use: torch tensors (float64 and
float32, one that requires grad) and Open3D's point clouds and triangle meshes (the
legacy and the tensor API), each scored as the same scene from NumPy arrays, and a
moved one caught. With POSTGRASP_REQUIRE_TORCH_OPEN3D=1 (tools/test_all.sh) a
missing library fails these tests instead of skipping them."""
import os

import numpy as np
import pytest

import postgrasp as pg
from test_objects import GRASPS, ROBOT, TRAJ, same, score


def need(name):
    if os.environ.get("POSTGRASP_REQUIRE_TORCH_OPEN3D") == "1":
        return __import__(name)
    return pytest.importorskip(name)


WALL = [pg.box([0.35, 0.0, 0.35], [0.04, 0.3, 0.3], name="wall")]
PTS = np.random.default_rng(7).uniform([0.33, -0.15, 0.2], [0.37, 0.15, 0.5], (3000, 3))


def test_torch_tensors_score_as_numpy_arrays():
    torch = need("torch")
    T = torch.from_numpy(TRAJ)
    G = torch.tensor(GRASPS, dtype=torch.float32, requires_grad=True)
    a = pg.score(ROBOT, T, G, WALL, backend="reference")
    # float32 is widened: the same as the NumPy float32 arrays
    same(a, pg.score(ROBOT, TRAJ, GRASPS.astype(np.float32), WALL, backend="reference"))
    assert a.collision_free.any() and not a.collision_free.all()
    cloud = pg.cloud(torch.from_numpy(PTS), 0.02, name="scan")
    same(score([cloud]), score([pg.cloud(PTS, 0.02, name="scan")]))
    # a tensor of the wrong data is caught: the scan moved 10 cm
    moved = pg.cloud(torch.from_numpy(PTS + [0.0, 0.0, 0.1]), 0.02, name="scan")
    with pytest.raises(AssertionError):
        same(score([moved]), score([cloud]))
    with pytest.raises(ValueError, match="points"):
        pg.cloud(torch.zeros((4, 2)), 0.02)


def test_open3d_clouds_and_meshes_score_as_numpy_arrays():
    o3d = need("open3d")
    legacy = o3d.geometry.PointCloud()
    legacy.points = o3d.utility.Vector3dVector(PTS)
    want = score([pg.cloud(PTS, 0.02, name="scan")])
    same(score([pg.cloud(legacy, 0.02, name="scan")]), want)
    tensor = o3d.t.geometry.PointCloud(o3d.core.Tensor(PTS))
    same(score([pg.cloud(tensor, 0.02, name="scan")]), want)
    box = o3d.geometry.TriangleMesh.create_box(0.04, 0.3, 0.3)
    box.translate([0.33, -0.15, 0.2])
    V, F = np.asarray(box.vertices), np.asarray(box.triangles)
    want = score([pg.mesh(V, F, name="wall")])
    assert want.collision_free.any() and not want.collision_free.all()
    same(score([pg.mesh(box, name="wall")]), want)
    same(score([pg.mesh(o3d.t.geometry.TriangleMesh.from_legacy(box), name="wall")]), want)
    # a wrong mesh is caught: the box moved 5 cm
    box.translate([0.05, 0.0, 0.0])
    with pytest.raises(AssertionError):
        same(score([pg.mesh(box, name="wall")]), want)

#!/usr/bin/env python3
"""glTF test files written by a third-party writer (trimesh), with what trimesh's own
reader makes of them, for `tests/gltf.rs`.

- `link1.glb`: example-robot-data's Panda `collision/link1.stl` (BSD; Franka's mesh),
  exported by trimesh as binary glTF.
- `scene.gltf` + `gltf_buffer_*.bin`: a trimesh scene of two meshes under node transforms (a
  turned, moved box, and an icosphere below a second node), an external buffer.
- `expected.json`: for each, the vertices trimesh reads back with the nodes applied
  (glTF's frame, Y up), sorted, and the triangle count.

    python3 -m pip install trimesh example-robot-data
    python3 tools/make_gltf_fixtures.py
"""
import json
import pathlib
import sysconfig

import numpy as np
import trimesh

root = pathlib.Path(__file__).resolve().parents[1]
out = root / "tests/data/gltf"
out.mkdir(parents=True, exist_ok=True)
erd = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots"

link1 = trimesh.load(erd / "panda_description/meshes/collision/link1.stl", force="mesh")
link1.export(out / "link1.glb")

scene = trimesh.Scene()
box = trimesh.creation.box(extents=[0.1, 0.2, 0.3])
T = trimesh.transformations.euler_matrix(0.3, -0.5, 1.1)
T[:3, 3] = [0.5, -0.2, 0.1]
scene.add_geometry(box, node_name="box", geom_name="box", transform=T)
ball = trimesh.creation.icosphere(subdivisions=1, radius=0.05)
U = trimesh.transformations.rotation_matrix(0.7, [0, 0, 1])
U[:3, 3] = [0.0, 0.3, 0.0]
scene.graph.update(frame_to="mid", frame_from=scene.graph.base_frame, matrix=U)
V = np.eye(4)
V[:3, 3] = [0.1, 0.0, -0.2]
scene.add_geometry(ball, node_name="ball", geom_name="ball", parent_node_name="mid", transform=V)
files = scene.export(file_type="gltf")
for name, data in files.items():
    # the document as scene.gltf; its buffers keep the names it gives them
    (out / ("scene.gltf" if name.endswith(".gltf") else name)).write_bytes(data)

expected = {"generator": f"trimesh {trimesh.__version__}", "frame": "glTF (Y up)"}
for name in ["link1.glb", "scene.gltf"]:
    back = trimesh.load(out / name, force="scene")
    m = back.to_geometry()
    v = np.asarray(m.vertices)
    v = v[np.lexsort(v.T[::-1])]
    expected[name] = {"vertices": v.tolist(), "triangles": int(len(m.faces))}
(out / "expected.json").write_text(json.dumps(expected) + "\n")
print({k: (len(v["vertices"]), v["triangles"]) for k, v in expected.items() if isinstance(v, dict)})

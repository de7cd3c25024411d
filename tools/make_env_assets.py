#!/usr/bin/env python3
"""Writes the example environment assets under assets/scenes/env/ (the project's own
geometry, same licence as the project): a bookshelf mesh (OBJ), a table-top point
cloud (PLY, seeded), and an environment URDF that uses both kinds of geometry."""
import math, os, random, struct, sys

out = sys.argv[1] if len(sys.argv) > 1 else os.path.join(os.path.dirname(__file__), "..", "assets", "scenes", "env")
os.makedirs(out, exist_ok=True)

def box(c, s):
    """8 vertices and 12 outward triangles of an axis-aligned box."""
    v = [(c[0] + (i & 1 and 0.5 or -0.5) * s[0], c[1] + (i & 2 and 0.5 or -0.5) * s[1],
          c[2] + (i & 4 and 0.5 or -0.5) * s[2]) for i in range(8)]
    f = [(0, 2, 3), (0, 3, 1), (4, 5, 7), (4, 7, 6), (0, 1, 5), (0, 5, 4),
         (2, 6, 7), (2, 7, 3), (0, 4, 6), (0, 6, 2), (1, 3, 7), (1, 7, 5)]
    return v, f

# a bookshelf in its own frame: open towards -x, 0.30 deep, 0.80 wide, 0.90 tall
parts = []
t = 0.02
for z in (0.0, 0.30, 0.60, 0.90):
    parts.append(box((0.0, 0.0, z + t / 2), (0.30, 0.80, t)))
for y in (-0.40 + t / 2, 0.40 - t / 2):
    parts.append(box((0.0, y, 0.46), (0.30, t, 0.92)))
parts.append(box((0.15 - t / 2, 0.0, 0.46), (t, 0.80, 0.92)))
with open(os.path.join(out, "shelf.obj"), "w") as fh:
    fh.write("# postgrasp example bookshelf: seven boxes, metres, open towards -x\n")
    base = 1
    for v, f in parts:
        for p in v:
            fh.write("v %.6f %.6f %.6f\n" % p)
        for a, b, c in f:
            fh.write("f %d %d %d\n" % (a + base, b + base, c + base))
        base += len(v)

# a table top (0.6 x 0.8 at z = 0.40) with two objects, sampled as a depth camera would
rng = random.Random(3)
pts = []
def sample_box_top_and_sides(c, s, n):
    for _ in range(n):
        face = rng.randrange(5)
        u, w = rng.uniform(-0.5, 0.5), rng.uniform(-0.5, 0.5)
        if face == 0:
            p = (c[0] + u * s[0], c[1] + w * s[1], c[2] + s[2] / 2)
        elif face == 1:
            p = (c[0] - s[0] / 2, c[1] + u * s[1], c[2] + w * s[2])
        elif face == 2:
            p = (c[0] + s[0] / 2, c[1] + u * s[1], c[2] + w * s[2])
        elif face == 3:
            p = (c[0] + u * s[0], c[1] - s[1] / 2, c[2] + w * s[2])
        else:
            p = (c[0] + u * s[0], c[1] + s[1] / 2, c[2] + w * s[2])
        pts.append(p)
sample_box_top_and_sides((0.0, 0.0, 0.39), (0.6, 0.8, 0.02), 3000)
sample_box_top_and_sides((0.05, -0.15, 0.46), (0.10, 0.10, 0.12), 600)
sample_box_top_and_sides((-0.10, 0.20, 0.50), (0.08, 0.16, 0.20), 600)
with open(os.path.join(out, "table_scan.ply"), "w") as fh:
    fh.write("ply\nformat ascii 1.0\ncomment postgrasp example table-top scan (seeded)\n")
    fh.write("element vertex %d\nproperty float x\nproperty float y\nproperty float z\nend_header\n" % len(pts))
    for p in pts:
        fh.write("%.5f %.5f %.5f\n" % p)

with open(os.path.join(out, "workcell.urdf"), "w") as fh:
    fh.write("""<?xml version="1.0"?>
<!-- postgrasp example environment: a bench, a bin (cylinder) and the bookshelf mesh -->
<robot name="workcell">
  <link name="world"/>
  <link name="bench">
    <collision><origin xyz="0 0 0.2"/><geometry><box size="0.5 1.2 0.4"/></geometry></collision>
  </link>
  <link name="bin">
    <collision><origin xyz="0 0 0.15"/><geometry><cylinder radius="0.12" length="0.3"/></geometry></collision>
  </link>
  <link name="shelf">
    <collision><geometry><mesh filename="shelf.obj"/></geometry></collision>
  </link>
  <joint name="bench_joint" type="fixed"><parent link="world"/><child link="bench"/><origin xyz="0 -0.9 0"/></joint>
  <joint name="bin_joint" type="fixed"><parent link="world"/><child link="bin"/><origin xyz="-0.4 0.7 0"/></joint>
  <joint name="shelf_joint" type="fixed"><parent link="world"/><child link="shelf"/><origin xyz="0.85 0 0" rpy="0 0 0"/></joint>
</robot>
""")
print("wrote", out)

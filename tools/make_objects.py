#!/usr/bin/env python3
"""Writes the shipped grasp objects under assets/objects/ (object frame at the centre,
metres): can.obj, a drink can (radius 33 mm, height 122 mm, 96 sides, closed)."""
import math, pathlib

def cylinder(r, h, n):
    v, f = [], []
    for i in range(n):
        a = 2 * math.pi * i / n
        v += [(r * math.cos(a), r * math.sin(a), -h / 2), (r * math.cos(a), r * math.sin(a), h / 2)]
    v += [(0, 0, -h / 2), (0, 0, h / 2)]
    b, t = 2 * n, 2 * n + 1
    for i in range(n):
        j = (i + 1) % n
        f += [(2 * i, 2 * j, 2 * j + 1), (2 * i, 2 * j + 1, 2 * i + 1), (b, 2 * j, 2 * i), (t, 2 * i + 1, 2 * j + 1)]
    return v, f

def write_obj(path, v, f, comment):
    with open(path, "w") as out:
        out.write(f"# {comment}\n")
        for p in v:
            out.write("v %.6f %.6f %.6f\n" % p)
        for a, b, c in f:
            out.write(f"f {a + 1} {b + 1} {c + 1}\n")

root = pathlib.Path(__file__).resolve().parent.parent / "assets" / "objects"
root.mkdir(parents=True, exist_ok=True)
write_obj(root / "can.obj", *cylinder(0.033, 0.122, 96), "a drink can, radius 33 mm, height 122 mm (tools/make_objects.py)")
print("wrote", root / "can.obj")

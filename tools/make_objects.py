#!/usr/bin/env python3
"""Writes the shipped grasp objects under assets/objects/ (object frame at the centre,
metres): can.obj, a drink can (radius 33 mm, height 122 mm, 96 sides, closed);
carton.obj, a juice carton (50 x 70 x 140 mm box)."""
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

def box(sx, sy, sz):
    h = (sx / 2, sy / 2, sz / 2)
    v = [tuple(h[k] if i >> k & 1 else -h[k] for k in range(3)) for i in range(8)]
    f = []
    for a, b, c, d in [(0, 2, 3, 1), (4, 5, 7, 6), (0, 1, 5, 4), (2, 6, 7, 3), (0, 4, 6, 2), (1, 3, 7, 5)]:
        f += [(a, b, c), (a, c, d)]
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
write_obj(root / "carton.obj", *box(0.05, 0.07, 0.14), "a juice carton, 50 x 70 x 140 mm (tools/make_objects.py)")
print("wrote", root / "carton.obj")

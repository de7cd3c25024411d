#!/usr/bin/env python3
"""Write seeded random Panda scenes postgrasp has never seen: a table the robot stands on
(an allowed contact of panda_link0), 1-6 boxes (shelves, bin walls, slot walls, pillars)
near an object's path, and 8-30 grasps of the object (top and side, random offsets and
yaw). For checking the collision verdict with tools/replay_meshes.py.

    python3 tools/gen_scenes.py OUT_DIR [--count 20] [--seed 1] [--urdf URDF --package-path DIR] [--meshes]

With --meshes every scene also holds a concave bookshelf mesh (assets/scenes/env/shelf.obj)
near the path, at a random pose; its shelf scenes use it instead of box boards. Replay
them with tools/replay_meshes.py, which checks the exact mesh.

With --objects every scene also carries an object: a box of random size (some long enough
to reach back along the hand to the wrist) or an OBJ mesh (--object-mesh FILE, scaled to
8-30 cm), checked against the arm; replay_meshes.py checks it too.
"""

import argparse
import math
import os
import random


def box(name, c, s, yaw=0.0):
    return (f'[[obstacles]]\nname = "{name}"\nbox = {{ centre = [{c[0]:.4f}, {c[1]:.4f}, {c[2]:.4f}], '
            f'size = [{s[0]:.4f}, {s[1]:.4f}, {s[2]:.4f}], rpy = [0.0, 0.0, {yaw:.4f}] }}\n')


def obj_extent(path):
    """The largest extent of an OBJ's vertices (its own units)."""
    lo, hi = [math.inf] * 3, [-math.inf] * 3
    with open(path) as f:
        for line in f:
            if line.startswith("v "):
                v = [float(x) for x in line.split()[1:4]]
                lo = [min(a, b) for a, b in zip(lo, v)]
                hi = [max(a, b) for a, b in zip(hi, v)]
    return max(h - l for l, h in zip(lo, hi))


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--count", type=int, default=20)
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--urdf", default=os.path.join(os.path.dirname(os.path.abspath(__file__)),
                                                   "..", "assets", "robots", "panda", "panda.urdf"))
    ap.add_argument("--package-path", help="a folder holding the URDF's package (package_paths)")
    ap.add_argument("--tip", default="panda_hand_tcp", help="the TCP link (pybullet's Panda: panda_grasptarget)")
    ap.add_argument("--meshes", action="store_true", help="add a concave shelf mesh to every scene")
    ap.add_argument("--shelf-mesh", help="the concave mesh of --meshes (default assets/scenes/env/shelf.obj)")
    ap.add_argument("--shelf-rpy", type=float, nargs=3, default=[0.0, 0.0, 0.0], metavar=("R", "P", "Y"),
                    help="the shelf mesh's own rotation first (a Y-up mesh: 1.5708 0 0)")
    ap.add_argument("--shelf-scale", type=float, default=1.0)
    ap.add_argument("--objects", action="store_true", help="give every scene a carried object")
    ap.add_argument("--object-mesh", action="append", default=[],
                    help="a mesh the carried object may be (repeatable; else boxes only)")
    a = ap.parse_args()
    pkg = f'package_paths = ["{os.path.abspath(a.package_path)}"]\n' if a.package_path else ""
    rng = random.Random(a.seed)
    os.makedirs(a.out, exist_ok=True)
    kinds = ["pick_place", "shelf", "bin", "slot", "push"]
    for n in range(a.count):
        kind = kinds[n % len(kinds)]
        y0, y1 = rng.uniform(-0.35, -0.15), rng.uniform(0.15, 0.35)
        x = rng.uniform(0.4, 0.6)
        z0, z1 = rng.uniform(0.15, 0.35), rng.uniform(0.15, 0.4)
        lift = rng.uniform(0.05, 0.2)
        way = [(x, y0, z0), (x, y0 * 0.6, z0 + lift), (x, y1 * 0.6, z1 + lift), (x, y1, z1)]
        if kind == "push":
            way = [(x - 0.1, 0.0, z0), (x + 0.1, 0.0, z0)]
        obs = []
        nb = rng.randint(1, 6)
        shelf_mesh = a.shelf_mesh or os.path.join(os.path.dirname(os.path.abspath(__file__)), "..", "assets", "scenes", "env", "shelf.obj")
        if a.meshes:
            if kind == "shelf":
                # the path runs into a compartment: the shelf's open side faces the robot
                mx, my, mz = x + rng.uniform(0.2, 0.35), rng.uniform(-0.15, 0.15), min(z0, z1) - rng.uniform(0.32, 0.45)
            else:
                mx, my, mz = rng.uniform(0.5, 0.85), rng.uniform(-0.5, 0.5), rng.uniform(-0.1, 0.1)
            yaw = math.atan2(my, mx) + rng.uniform(-0.4, 0.4)
            r0, p0, y0 = a.shelf_rpy
            obs.append(f'[[obstacles]]\nname = "bookshelf"\nmesh = {{ file = "{os.path.abspath(shelf_mesh)}", '
                       f'scale = {a.shelf_scale}, '
                       f'pose = {{ xyz = [{mx:.4f}, {my:.4f}, {mz:.4f}], rpy = [{r0:.4f}, {p0:.4f}, {y0 + yaw:.4f}] }} }}\n')
        for b in range(nb):
            if kind == "shelf" and a.meshes:
                continue
            if kind == "shelf":
                obs.append(box(f"shelf{b}", (x + rng.uniform(0.12, 0.3), rng.uniform(-0.3, 0.3),
                                             rng.uniform(0.1, 0.6)), (0.25, 0.4, 0.02)))
            elif kind == "bin":
                side = rng.choice([-1, 1])
                obs.append(box(f"wall{b}", (x + side * rng.uniform(0.08, 0.2), rng.uniform(-0.2, 0.2),
                                            rng.uniform(0.05, 0.2)), (0.02, rng.uniform(0.1, 0.4),
                                                                      rng.uniform(0.1, 0.35))))
            elif kind == "slot":
                side = 1 if b % 2 else -1
                obs.append(box(f"slot{b}", (x + side * rng.uniform(0.08, 0.14), rng.uniform(-0.1, 0.1),
                                            rng.uniform(0.1, 0.25)), (0.04, 0.2, rng.uniform(0.2, 0.5))))
            else:
                obs.append(box(f"box{b}", (rng.uniform(0.2, 0.8), rng.uniform(-0.5, 0.5),
                                           rng.uniform(0.05, 0.6)),
                               (rng.uniform(0.05, 0.2), rng.uniform(0.05, 0.2), rng.uniform(0.05, 0.4)),
                               rng.uniform(-1.5, 1.5)))
        grasps = []
        for g in range(rng.randint(8, 30)):
            top = rng.random() < 0.6
            yaw = rng.uniform(-math.pi, math.pi)
            off = [rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.02, 0.04)]
            if top:
                rpy = (math.pi + rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), yaw)
            else:
                rpy = (rng.uniform(-0.2, 0.2), math.pi / 2 + rng.uniform(-0.5, 0.5), yaw)
            grasps.append(f'[[grasps]]\nname = "g{g + 1}"\npose = {{ xyz = [{off[0]:.4f}, {off[1]:.4f}, '
                          f'{off[2]:.4f}], rpy = [{rpy[0]:.4f}, {rpy[1]:.4f}, {rpy[2]:.4f}] }}\n')
        carried = ""
        if a.objects:
            if a.object_mesh and rng.random() < 0.5:
                m = rng.choice(a.object_mesh)
                # scaled so that its largest extent is 8-30 cm
                scale = rng.uniform(0.08, 0.3) / obj_extent(m)
                carried = (f'[object]\nmesh = "{os.path.abspath(m)}"\n'
                           f'scale = {scale:.5f}\n')
            else:
                size = (rng.uniform(0.03, 0.07), rng.uniform(0.03, 0.07), rng.uniform(0.05, 0.4))
                c = (rng.uniform(-0.03, 0.03), rng.uniform(-0.03, 0.03), rng.uniform(-0.1, 0.1))
                carried = (f'[object]\nbox = {{ centre = [{c[0]:.4f}, {c[1]:.4f}, {c[2]:.4f}], '
                           f'size = [{size[0]:.4f}, {size[1]:.4f}, {size[2]:.4f}], '
                           f'rpy = [{rng.uniform(-0.3, 0.3):.4f}, {rng.uniform(-0.3, 0.3):.4f}, 0.0] }}\n')
        text = (f'# generated by tools/gen_scenes.py --seed {a.seed}: {kind}\n'
                f'[robot]\nurdf = "{os.path.abspath(a.urdf)}"\nbase = "panda_link0"\ntip = "{a.tip}"\n{pkg}\n'
                '[trajectory]\nwaypoints = [' + ", ".join(f"{{ xyz = [{p[0]:.4f}, {p[1]:.4f}, {p[2]:.4f}] }}" for p in way)
                + ']\nsamples = 80\n\n' + "\n".join(grasps) + "\n"
                + box("table", (0.4, 0.0, -0.05), (2.0, 2.0, 0.1))
                + "\n".join(obs)
                + '\n[[allowed_contacts]]\nlinks = ["panda_link0"]\nobstacle = "table"\n\n'
                  '[ik]\nbranches = 2\nseed = [0.0, -0.3, 0.0, -2.2, 0.0, 2.0, 0.785]\n\n[sampling]\nresample = true\n'
                + carried)
        with open(os.path.join(a.out, f"scene{n:02d}_{kind}.toml"), "w") as f:
            f.write(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())

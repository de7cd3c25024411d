#!/usr/bin/env python3
"""Write seeded random scenes for any arm, postgrasp has never seen: a trajectory of
four waypoints in front of the robot (0.25-0.6 m out, 0.05-0.5 m up, often close
enough to fold the arm), 16 grasps of random orientation at the object's origin, and
one post; with --objects, a carried box of random size at the grasp. For checking the
verdict (obstacles, the arm against itself and against the object) with
tools/replay_meshes.py.

    python3 tools/gen_arm_scenes.py OUT_DIR --urdf package://example-robot-data/robots/ur_description/urdf/ur5_robot.urdf \
        --base base_link --tip tool0 [--count 10] [--seed 5]
"""

import argparse
import math
import os
import random


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("out")
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--base", required=True)
    ap.add_argument("--tip", required=True)
    ap.add_argument("--count", type=int, default=10)
    ap.add_argument("--seed", type=int, default=5)
    ap.add_argument("--objects", action="store_true", help="give every scene a carried box")
    a = ap.parse_args()
    rng = random.Random(a.seed)
    os.makedirs(a.out, exist_ok=True)
    for n in range(a.count):
        waypoints = []
        for _ in range(4):
            r, t, z = rng.uniform(0.25, 0.6), rng.uniform(-1.2, 1.2), rng.uniform(0.05, 0.5)
            yaw = rng.uniform(-1, 1)
            waypoints.append(f"  {{ xyz = [{r * math.cos(t):.3f}, {r * math.sin(t):.3f}, {z:.3f}], rpy = [0, 0, {yaw:.3f}] }}")
        grasps = []
        for g in range(16):
            rpy = (rng.uniform(-math.pi, math.pi), rng.uniform(0.5, math.pi), rng.uniform(-math.pi, math.pi))
            grasps.append(f'[[grasps]]\nname = "g{g}"\npose = {{ xyz = [0, 0, 0], rpy = [{rpy[0]:.3f}, {rpy[1]:.3f}, {rpy[2]:.3f}] }}\n')
        post = (f'[[obstacles]]\nname = "post"\nbox = {{ centre = [{rng.uniform(0.3, 0.6):.3f}, '
                f'{rng.uniform(-0.4, 0.4):.3f}, 0.2], size = [0.05, 0.05, 0.4] }}\n')
        carried = ""
        if a.objects:
            size = (rng.uniform(0.03, 0.08), rng.uniform(0.03, 0.08), rng.uniform(0.05, 0.25))
            carried = (f'\n[object]\nbox = {{ centre = [0.0, 0.0, {rng.uniform(0.0, 0.12):.3f}], '
                       f'size = [{size[0]:.3f}, {size[1]:.3f}, {size[2]:.3f}] }}\n')
        text = (f'[robot]\nurdf = "{a.urdf}"\nbase = "{a.base}"\ntip = "{a.tip}"\n\n'
                f'[trajectory]\nwaypoints = [\n' + ",\n".join(waypoints) + "\n]\nsamples = 100\n\n"
                + "\n".join(grasps) + "\n" + post + carried)
        with open(os.path.join(a.out, f"arm{n:02d}.toml"), "w") as f:
            f.write(text)


if __name__ == "__main__":
    main()

"""Converters for generator files postgrasp does not read as they are.

    python3 -m postgrasp.convert contact-graspnet predictions_scene.npz grasps.npz

Contact-GraspNet's `predictions_*.npz` holds pickled dicts (one array per segment); a
pickle can run code, so the CLI does not open it. This converter does, for a file you
trust, and writes plain arrays: `pred_grasps_cam` (N, 4, 4), `scores` (N,), `segment`
(N,) and, where present, `gripper_openings` (N,). Read them with

    grasp_files = [{ file = "grasps.npz", key = "pred_grasps_cam", scores = "scores",
                     widths = "gripper_openings", coordinates = "camera", world_from_camera = {..},
                     frame = { xyz = [0, 0, 0.1034], rpy = [0, 0, 1.5708] } }]
"""
import argparse
import sys

import numpy as np

from . import contact_graspnet


def main(argv=None):
    ap = argparse.ArgumentParser(prog="python3 -m postgrasp.convert", description=__doc__.splitlines()[0])
    sub = ap.add_subparsers(dest="what", required=True)
    c = sub.add_parser("contact-graspnet", help="Contact-GraspNet predictions (pickled) to plain arrays")
    c.add_argument("input")
    c.add_argument("output")
    a = ap.parse_args(argv)
    try:
        arrays = contact_graspnet(a.input, allow_pickle=True)
    except (OSError, ValueError, KeyError) as e:
        print(f"error: {e}", file=sys.stderr)
        return 1
    if not a.output.endswith(".npz"):
        print(f"error: {a.output}: give an .npz output", file=sys.stderr)
        return 1
    # whole or not at all: written beside it, then renamed into place
    import os
    tmp = a.output[:-4] + f".tmp{os.getpid()}.npz"
    try:
        np.savez(tmp, **arrays)
        os.replace(tmp, a.output)
    finally:
        if os.path.exists(tmp):
            os.remove(tmp)
    n = len(arrays["pred_grasps_cam"])
    print(f"wrote {a.output}: {n} grasps of {len(set(arrays['segment'].tolist()))} segments "
          f"({', '.join(sorted(arrays))})")
    return 0


if __name__ == "__main__":
    sys.exit(main())

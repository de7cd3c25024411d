#!/usr/bin/env python3
"""Check postgrasp's IK verdicts independently of its IK.

For every grasp of `postgrasp sweep SCENE --emit-targets --emit-joints --json OUT` output:
- called feasible: the emitted joint path is re-checked with Pinocchio on the URDF
  (every sample's TCP within --pose-tol of its target, inside the limits, every joint
  step within --max-step);
- called infeasible (after sample 0): an independent search looks for a continuous
  path. Every IK solution of every sample along the Panda's self-motion comes from a
  closed-form IK with q7 as the free parameter (the geometry of He & Liu, "Analytical
  Inverse Kinematics for Franka Emika Panda", ICCMA 2021; all four branches, q7 on a
  grid of --q7-step rad), then a layered graph search for a path whose consecutive
  samples move every joint by at most --max-step. A path found is re-checked with
  Pinocchio and counted as a false "infeasible".

    python3 tools/check_infeasible.py --urdf assets/robots/panda/panda.urdf OUT.json ...

Needs numpy and Pinocchio (`pip install pin`). The closed form is for the Panda's
geometry and the TCP `panda_hand_tcp` (flange + 0.1034 m + the hand's 0.107 m, turned
-pi/4); the script checks that against Pinocchio's FK of the URDF before it trusts it.
"""

import argparse
import json
import math
import sys
import time

import numpy as np

D1, D3, D5, D7E, A4, A7 = 0.333, 0.316, 0.384, 0.2104, 0.0825, 0.088
Q_MIN = np.array([-2.8973, -1.7628, -2.8973, -3.0718, -2.8973, -0.0175, -2.8973])
Q_MAX = np.array([2.8973, 1.7628, 2.8973, -0.0698, 2.8973, 3.7525, 2.8973])
# the 2-4-6 triangle of the elbow
L24 = math.hypot(A4, D3)
L46 = math.hypot(A4, D5)
TH_H46 = math.atan2(D5, A4)
TH_342 = math.atan2(D3, A4)
TH_46H = math.atan2(A4, D5)


def dh(theta, alpha, a, d):
    """Craig's modified DH transform, vectorised over theta."""
    theta = np.asarray(theta, dtype=float)
    ct, st = np.cos(theta), np.sin(theta)
    ca, sa = math.cos(alpha), math.sin(alpha)
    m = np.zeros(theta.shape + (4, 4))
    m[..., 0, 0], m[..., 0, 1], m[..., 0, 3] = ct, -st, a
    m[..., 1, 0], m[..., 1, 1], m[..., 1, 2], m[..., 1, 3] = st * ca, ct * ca, -sa, -d * sa
    m[..., 2, 0], m[..., 2, 1], m[..., 2, 2], m[..., 2, 3] = st * sa, ct * sa, ca, d * ca
    m[..., 3, 3] = 1.0
    return m


def fk(q):
    """TCP pose of the Panda's DH model, q of shape (..., 7)."""
    h = math.pi / 2
    params = [(0, 0, D1), (-h, 0, 0), (h, 0, D3), (h, A4, 0), (-h, -A4, D5), (h, 0, 0), (h, A7, 0)]
    t = None
    for i, (al, a, d) in enumerate(params):
        m = dh(q[..., i], al, a, d)
        t = m if t is None else t @ m
    return t @ dh(np.full(q.shape[:-1], -math.pi / 4), 0, 0, D7E)


def ik_all(pose, q7):
    """Every closed-form solution for `pose` (4x4, TCP in the base frame) at each q7:
    shape (len(q7), 8, 7), NaN where a branch does not exist."""
    q7 = np.asarray(q7, dtype=float)
    n = len(q7)
    out = np.full((n, 8, 7), np.nan)
    r_ee = pose[:3, :3]
    z_ee = r_ee[:, 2]
    p7 = pose[:3, 3] - D7E * z_ee
    x6 = (r_ee @ np.stack([np.cos(q7 - math.pi / 4), -np.sin(q7 - math.pi / 4), np.zeros(n)])).T
    x6 /= np.linalg.norm(x6, axis=1, keepdims=True)
    p6 = p7[None, :] - A7 * x6
    p2 = np.array([0.0, 0.0, D1])
    v26 = p6 - p2
    ll26 = np.sum(v26 * v26, axis=1)
    l26 = np.sqrt(ll26)
    with np.errstate(invalid="ignore", divide="ignore"):
        tri246 = np.arccos((L24 ** 2 + L46 ** 2 - ll26) / (2 * L24 * L46))
        tri462 = np.arccos((ll26 + L46 ** 2 - L24 ** 2) / (2 * l26 * L46))
        z6 = np.cross(np.broadcast_to(z_ee, x6.shape), x6)
        z6 /= np.linalg.norm(z6, axis=1, keepdims=True)
        y6 = np.cross(z6, x6)
        r6 = np.stack([x6, y6, z6], axis=2)  # columns
        v6_62 = np.einsum("nji,nj->ni", r6, -v26)
        phi6 = np.arctan2(v6_62[:, 1], v6_62[:, 0])
        # the elbow bent either side of the shoulder-wrist line: He & Liu's closed form
        # covers q4 below about -0.47; the near-straight elbow beyond is its mirror
        for elbow in (0, 1):
            th246 = tri246 if elbow == 0 else 2 * math.pi - tri246
            th462 = tri462 if elbow == 0 else -tri462
            q4 = th246 + TH_H46 + TH_342 - 2 * math.pi
            th26h = TH_46H + th462
            d26 = -l26 * np.cos(th26h)
            th6 = np.arcsin(d26 / np.hypot(v6_62[:, 0], v6_62[:, 1]))
            for case6 in (0, 1):
                q6 = (math.pi - th6 - phi6) if case6 == 0 else (th6 - phi6)
                q6 = np.where(q6 <= Q_MIN[5], q6 + 2 * math.pi, q6)
                q6 = np.where(q6 >= Q_MAX[5], q6 - 2 * math.pi, q6)
                thp26 = 1.5 * math.pi - th462 - th246 - TH_342
                thp = math.pi - thp26 - th26h
                lp6 = l26 * np.sin(thp26) / np.sin(thp)
                z5 = np.einsum("nij,nj->ni", r6, np.stack([np.sin(q6), np.cos(q6), np.zeros(n)], axis=1))
                v2p = p6 - lp6[:, None] * z5 - p2
                l2p = np.linalg.norm(v2p, axis=1)
                q1a = np.arctan2(v2p[:, 1], v2p[:, 0])
                q2a = np.arccos(v2p[:, 2] / l2p)
                for case1 in (0, 1):
                    if case1 == 0:
                        q1, q2 = q1a, q2a
                    else:
                        q1 = np.where(q1a < 0, q1a + math.pi, q1a - math.pi)
                        q2 = -q2a
                    z3 = v2p / l2p[:, None]
                    y3 = -np.cross(v26, v2p)
                    y3 /= np.linalg.norm(y3, axis=1, keepdims=True)
                    x3 = np.cross(y3, z3)
                    c1, s1 = np.cos(q1), np.sin(q1)
                    c2, s2 = np.cos(q2), np.sin(q2)
                    # R2 = Rz(q1) * [[c2, -s2, 0], [0, 0, 1], [-s2, -c2, 0]]
                    r2 = np.zeros((n, 3, 3))
                    r2[:, 0, 0], r2[:, 0, 1], r2[:, 0, 2] = c1 * c2, -c1 * s2, -s1
                    r2[:, 1, 0], r2[:, 1, 1], r2[:, 1, 2] = s1 * c2, -s1 * s2, c1
                    r2[:, 2, 0], r2[:, 2, 1], r2[:, 2, 2] = -s2, -c2, 0.0
                    x23 = np.einsum("nji,nj->ni", r2, x3)
                    q3 = np.arctan2(x23[:, 2], x23[:, 0])
                    c6, s6 = np.cos(q6), np.sin(q6)
                    m6 = np.zeros((n, 3, 3))
                    m6[:, 0, 0], m6[:, 0, 1] = c6, -s6
                    m6[:, 1, 2] = -1.0
                    m6[:, 2, 0], m6[:, 2, 1] = s6, c6
                    r5 = np.einsum("nij,nkj->nik", r6, m6)  # r6 @ m6^T
                    v = p2 + D3 * z3 + A4 * x3 - p6 + D5 * z5
                    v5 = np.einsum("nji,nj->ni", r5, v)
                    q5 = -np.arctan2(v5[:, 1], v5[:, 0])
                    sol = np.stack([q1, q2, q3, q4, q5, q6, q7], axis=1)
                    out[:, 4 * elbow + 2 * case6 + case1, :] = sol
    # keep what is finite, inside the limits and really reaches the pose
    flat = out.reshape(-1, 7)
    ok = np.all(np.isfinite(flat), axis=1)
    ok &= np.all((flat >= Q_MIN) & (flat <= Q_MAX), axis=1)
    safe = np.where(np.isfinite(flat), flat, 0.0)
    reached = fk(safe)
    err = np.max(np.abs(reached[:, :3, :] - pose[None, :3, :]), axis=(1, 2))
    ok &= err < 1e-7
    flat[~ok] = np.nan
    return flat.reshape(n, 8, 7)


def pose_of(t):
    x, y, z, qx, qy, qz, qw = t
    m = np.eye(4)
    m[:3, :3] = quat_matrix(qx, qy, qz, qw)
    m[:3, 3] = (x, y, z)
    return m


def quat_matrix(x, y, z, w):
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def find_path(targets, q7_grid, max_step):
    """A layered search over every solution of every sample; the path or None, and the
    last sample reached."""
    window = int(math.floor(max_step / (q7_grid[1] - q7_grid[0])))
    offs = np.arange(-window, window + 1)
    g = len(q7_grid)
    prev = ik_all(pose_of(targets[0]), q7_grid)  # (g, 8, 7)
    reach = np.all(np.isfinite(prev), axis=2)  # (g, 8)
    layers = [prev]
    parents = []
    for k in range(1, len(targets)):
        cur = ik_all(pose_of(targets[k]), q7_grid)
        si, sb = np.nonzero(reach)  # reached sources
        di = si[:, None] + offs[None, :]  # (r, w) destination q7 indices
        valid = (di >= 0) & (di < g)
        dic = np.clip(di, 0, g - 1)
        dst = cur[dic]  # (r, w, 8, 7)
        src = prev[si, sb][:, None, None, :]  # (r, 1, 1, 7)
        with np.errstate(invalid="ignore"):
            ok = np.max(np.abs(dst - src), axis=3) <= max_step  # (r, w, 8); NaN -> False
        ok &= valid[:, :, None]
        r_idx, w_idx, b_idx = np.nonzero(ok)
        new = np.zeros((g, 8), dtype=bool)
        parent = np.full((g, 8, 2), -1, dtype=int)
        if len(r_idx):
            d_i = dic[r_idx, w_idx]
            parent[d_i, b_idx, 0] = si[r_idx]
            parent[d_i, b_idx, 1] = sb[r_idx]
            new[d_i, b_idx] = True
        parents.append(parent)
        layers.append(cur)
        reach, prev = new, cur
        if not reach.any():
            return None, k - 1
    i, b = np.argwhere(reach)[0]
    path = [layers[-1][i, b]]
    for k in range(len(layers) - 1, 0, -1):
        i, b = parents[k - 1][i, b]
        path.append(layers[k - 1][i, b])
    return np.array(path[::-1]), len(layers) - 1


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("reports", nargs="+")
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--tip", default="panda_hand_tcp")
    ap.add_argument("--max-step", type=float, default=0.15)
    ap.add_argument("--q7-step", type=float, default=0.01)
    ap.add_argument("--pose-tol", type=float, default=1e-5)
    a = ap.parse_args()
    import pinocchio as pin

    model = pin.buildModelFromUrdf(a.urdf)
    data = model.createData()
    tip = model.getFrameId(a.tip)
    arm = [model.getJointId(f"panda_joint{i}") for i in range(1, 8)]
    rng = np.random.default_rng(1)

    def pin_fk(q7):
        q = pin.neutral(model)
        for j, v in zip(arm, q7):
            q[model.joints[j].idx_q] = v
        pin.framesForwardKinematics(model, data, q)
        return data.oMf[tip].homogeneous

    # the closed form must be the URDF's kinematics
    for _ in range(50):
        q = rng.uniform(Q_MIN, Q_MAX)
        if np.max(np.abs(fk(q) - pin_fk(q))) > 1e-9:
            sys.exit("the closed-form FK does not match the URDF's panda_hand_tcp")
    q7_grid = np.arange(Q_MIN[6], Q_MAX[6] + 1e-12, a.q7_step)

    def verify(path, targets):
        for k, (q, t) in enumerate(zip(path, targets)):
            if np.any(q < Q_MIN - 1e-12) or np.any(q > Q_MAX + 1e-12):
                return f"sample {k}: outside the limits"
            m = pin_fk(q)
            want = pose_of(t)
            if np.linalg.norm(m[:3, 3] - want[:3, 3]) > a.pose_tol:
                return f"sample {k}: position error"
            r = m[:3, :3].T @ want[:3, :3]
            ang = math.acos(max(-1.0, min(1.0, (np.trace(r) - 1) / 2)))
            if ang > a.pose_tol:
                return f"sample {k}: rotation error {ang:.2e}"
            if k > 0 and np.max(np.abs(q - path[k - 1])) > a.max_step + 1e-9:
                return f"sample {k}: step {np.max(np.abs(q - path[k - 1])):.4f}"
        return None

    totals = dict(feasible=0, feasible_bad=0, infeasible=0, at_first=0, checked=0, false_infeasible=0)
    for f in a.reports:
        rep = json.load(open(f))
        for g in rep["grasps"]:
            targets = g.get("targets")
            if targets is None:
                sys.exit(f"{f}: no targets (run the sweep with --emit-targets)")
            if g["feasible"]:
                totals["feasible"] += 1
                bad = verify(np.array(g["joints"]), targets)
                if bad:
                    totals["feasible_bad"] += 1
                    print(f"{f}: grasp {g['index']} '{g['name']}': emitted path fails: {bad}")
                continue
            totals["infeasible"] += 1
            reason = g["infeasible_reason"] or ""
            if "sample 0:" in reason:
                totals["at_first"] += 1
            totals["checked"] += 1
            path, last = find_path(targets, q7_grid, a.max_step)
            if path is not None:
                bad = verify(path, targets)
                if bad:
                    print(f"{f}: grasp {g['index']}: the checker's path fails Pinocchio: {bad}")
                    continue
                totals["false_infeasible"] += 1
                # the smallest bound that still has a path: is it marginal?
                lo, hi = 0.0, a.max_step
                for _ in range(6):
                    mid = 0.5 * (lo + hi)
                    if find_path(targets, q7_grid, mid)[0] is not None:
                        hi = mid
                    else:
                        lo = mid
                print(f"{f}: grasp {g['index']} '{g['name']}' called infeasible ({reason}) "
                      f"but a path exists (with steps up to {hi:.3f} at the least)")
    print(json.dumps(totals))


if __name__ == "__main__":
    main()

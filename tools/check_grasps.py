#!/usr/bin/env python3
"""Independent check of `postgrasp grasps`: closes the Panda hand on every grasp.

Nothing here is shared with postgrasp's sampler: the hand is read from the URDF with
ElementTree (the hand mesh's hull and the finger boxes; example-robot-data's Panda when
installed), the object from its OBJ file, and coal (hpp-fcl) or pybullet answers the
geometry (`--engine`). Per grasp, the rules a real Panda hand meets:

  1. open: the hand opened to the grasp's width plus 4 mm (`--margin`; the width the
     hand will be opened to) must not touch the object;
  2. approach: so opened, it must back out along its approach 5 cm (`--approach`) free;
  3. touch: each finger, closed by conservative advancement (moved by its distance to
     the object each time, to 20 um), must touch before it closes fully;
  4. centred: the fingers are coupled (one drive), so their touches must come within
     2 mm (`--centre`) of each other, else the first shoves the object;
  5. pad: each first touch is on the pad, the finger's inner face (the box reaching
     furthest inwards, its inner plane, inside its rectangle), not an edge or the mount;
  6. cone: the normal at each touch, the mean of the object's outward normals over the
     area the pad presses (the surface inside the pad's rectangle within 1 mm of its
     plane, `--depth`, from 300,000 samples by area), lies in the friction cone of the
     finger's push: tan(angle) <= mu.

A grasp passes when all six hold. Force closure (Nguyen's two-contact test: the line
between the pressed patches' centres inside both friction cones) is counted among the
passing grasps.

Usage:
  tools/check_grasps.py OBJECT.obj GRASPS.json [--mu 0.4] [--engine pybullet] [--deeper M]
  tools/check_grasps.py --suite DIR [--count 200] [--clouds] [--view X,Y,Z]
      makes unseen objects (3 of revolution, 3 smooth random blobs, 3 faceted random
      solids of a few hundred triangles), runs `postgrasp grasps` on each
      (target/release/postgrasp) and checks every grasp against the mesh
  tools/check_grasps.py --suite DIR --objects A.obj B.obj ... [--fit 0.06]
      the same on other meshes, each scaled so that its second-smallest extent is 6 cm

Prints per object the share passing each rule, all of them, and force closure among
those passing; exits 1 when any object is under `--least` (95 %) or has fewer than 50
distinct grasps. Needs numpy and coal (pip install coal) or pybullet.
"""

import argparse, json, math, pathlib, subprocess, sys, xml.etree.ElementTree as ET

import numpy as np

ROOT = pathlib.Path(__file__).resolve().parent.parent
URDF = ROOT / "assets/robots/panda/panda.urdf"


def rpy_matrix(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def tf(R=None, t=None):
    T = np.eye(4)
    if R is not None:
        T[:3, :3] = R
    if t is not None:
        T[:3, 3] = t
    return T


def read_obj(path):
    v, f = [], []
    for line in open(path):
        w = line.split()
        if not w:
            continue
        if w[0] == "v":
            v.append([float(x) for x in w[1:4]])
        elif w[0] == "f":
            idx = [int(x.split("/")[0]) - 1 for x in w[1:]]
            for k in range(1, len(idx) - 1):
                f.append((idx[0], idx[k], idx[k + 1]))
    return np.array(v), f


def read_stl_vertices(path):
    data = open(path, "rb").read()
    if data[:5] == b"solid" and b"facet" in data[:300]:
        pts = [[float(x) for x in l.split()[1:4]] for l in data.decode().splitlines() if l.strip().startswith("vertex")]
        return np.array(pts)
    n = int.from_bytes(data[80:84], "little")
    arr = np.frombuffer(data[84:84 + 50 * n], dtype=np.dtype([("n", "<f4", 3), ("v", "<f4", (3, 3)), ("a", "<u2")]))
    return arr["v"].reshape(-1, 3).astype(float)


def closest_on_triangle(p, a, b, c):
    """The point of triangle abc nearest p (Ericson, Real-Time Collision Detection)."""
    ab, ac, ap = b - a, c - a, p - a
    d1, d2 = ab @ ap, ac @ ap
    if d1 <= 0 and d2 <= 0:
        return a
    bp = p - b
    d3, d4 = ab @ bp, ac @ bp
    if d3 >= 0 and d4 <= d3:
        return b
    vc = d1 * d4 - d3 * d2
    if vc <= 0 and d1 >= 0 and d3 <= 0:
        return a + ab * (d1 / (d1 - d3))
    cp = p - c
    d5, d6 = ab @ cp, ac @ cp
    if d6 >= 0 and d5 <= d6:
        return c
    vb = d5 * d2 - d1 * d6
    if vb <= 0 and d2 >= 0 and d6 <= 0:
        return a + ac * (d2 / (d2 - d6))
    va = d3 * d6 - d5 * d4
    if va <= 0 and (d4 - d3) >= 0 and (d5 - d6) >= 0:
        return b + (c - b) * ((d4 - d3) / ((d4 - d3) + (d5 - d6)))
    den = 1.0 / (va + vb + vc)
    return a + ab * (vb * den) + ac * (vc * den)


class Surface:
    """Face normals, outward (by the sign of the enclosed volume), and a nearest-face
    query."""

    def __init__(self, v, f):
        self.v = np.asarray(v, dtype=float)
        self.f = np.asarray(f, dtype=int)
        a, b, c = (self.v[self.f[:, k]] for k in range(3))
        n = np.cross(b - a, c - a)
        vol = np.einsum("ij,ij->i", a, np.cross(b, c)).sum() / 6
        if vol < 0:
            n = -n
        self.n = n / np.maximum(np.linalg.norm(n, axis=1, keepdims=True), 1e-300)
        self.centroid = (a + b + c) / 3
        self.size = np.maximum(np.linalg.norm(a - self.centroid, axis=1),
                               np.maximum(np.linalg.norm(b - self.centroid, axis=1), np.linalg.norm(c - self.centroid, axis=1)))

    def normals_at(self, p, within=1e-4):
        """Normals of the triangles within `within` of the point nearest p."""
        cand = np.nonzero(np.linalg.norm(self.centroid - p, axis=1) <= self.size + 0.005)[0]
        if len(cand) == 0:
            cand = np.arange(len(self.f))
        d = np.array([np.linalg.norm(p - closest_on_triangle(p, *self.v[self.f[i]])) for i in cand])
        return self.n[cand[d <= d.min() + within]]


def coal_mesh(v, f):
    import coal
    m = coal.BVHModelOBBRSS()
    m.beginModel(len(f), len(v))
    for p in v:
        m.addVertex(np.array(p))
    for a, b, c in f:
        m.addTriangle(v[a], v[b], v[c])
    m.endModel()
    return m


def coal_tf(T):
    import coal
    return coal.Transform3s(T[:3, :3].copy(), T[:3, 3].copy())


def resolve(urdf, filename):
    """A URDF mesh filename as a path: relative to the URDF, or package://PKG/REST found
    in a folder above the URDF named PKG (or holding PKG)."""
    if not filename.startswith("package://"):
        return urdf.parent / filename
    pkg, rest = filename[len("package://"):].split("/", 1)
    for up in urdf.resolve().parents:
        for base in (up, up / pkg):
            if base.name == pkg and (base / rest).exists():
                return base / rest
    raise SystemExit(f"{urdf}: cannot find {filename}")


class Hand:
    """The Panda hand from a URDF (ElementTree): the palm's mesh vertices (hand frame),
    each finger's joint, axis, range and collision boxes, its pad (the box reaching
    furthest inwards; its inner face, finger frame) and `hand_from_tcp`."""

    def __init__(self, urdf):
        urdf = pathlib.Path(urdf)
        root = ET.parse(urdf).getroot()
        links = {l.get("name"): l for l in root.findall("link")}
        joints = {j.get("name"): j for j in root.findall("joint")}

        def origin(e):
            o = e.find("origin")
            xyz = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            return tf(rpy_matrix(*rpy), xyz)

        self.palm = read_stl_vertices(resolve(urdf, links["panda_hand"].find("collision/geometry/mesh").get("filename")))
        self.fingers = []
        for jn in ["panda_finger_joint1", "panda_finger_joint2"]:
            j = joints[jn]
            boxes = []
            for c in links[j.find("child").get("link")].findall("collision"):
                size = [float(x) for x in c.find("geometry/box").get("size").split()]
                boxes.append((origin(c), np.array(size)))
            axis = np.array([float(x) for x in j.find("axis").get("xyz").split()])
            # the pad: the box face reaching furthest towards the other finger (-axis)
            def inner(b):
                T, s = b
                corners = np.array([[sx, sy, sz] for sx in (-.5, .5) for sy in (-.5, .5) for sz in (-.5, .5)]) * s
                return max(float(-(T[:3, :3] @ c + T[:3, 3]) @ axis) for c in corners)
            pad = max(range(len(boxes)), key=lambda i: inner(boxes[i]))
            T, s = boxes[pad]
            # the pad face in the finger frame: the plane at -inner along -axis, its
            # rectangle spanned by the box's other two axes
            face = -inner(boxes[pad])  # coordinate along axis
            u = [k for k in range(3) if abs(T[:3, k] @ axis) < 0.5]
            self.fingers.append(dict(
                hand_from_joint=origin(j), axis=axis, upper=float(j.find("limit").get("upper")), boxes=boxes,
                pad=pad, face=face, pad_axes=[T[:3, k] for k in u], pad_half=[s[k] / 2 for k in u], pad_centre=T[:3, 3]))
        self.hand_from_tcp = origin(joints["panda_hand_tcp_joint"])
        self.max_width = 2 * self.fingers[0]["upper"]


class CoalEngine:
    """Distances from hand pieces to the object mesh by coal (hpp-fcl)."""

    def __init__(self, v, f, hand):
        import coal
        self.coal = coal
        self.obj = coal_mesh(v, f)
        pv = coal.StdVec_Vec3s()
        for p in hand.palm:
            pv.append(np.asarray(p, dtype=float))
        self.palm = coal.Convex.convexHull(pv, False, None)
        self.boxes = [[coal.Box(*s) for _, s in fg["boxes"]] for fg in hand.fingers]
        self.I = coal.Transform3s()

    def distance(self, piece, T):
        """(distance m, point on the object) from `piece` ("palm" or (finger, box)) at
        object_from_piece T; distance 0 when they touch or overlap."""
        coal = self.coal
        geom = self.palm if piece == "palm" else self.boxes[piece[0]][piece[1]]
        req, res = coal.CollisionRequest(), coal.CollisionResult()
        req.enable_contact = True
        if coal.collide(self.obj, self.I, geom, coal_tf(T), req, res):
            return 0.0, np.array(res.getContact(0).pos)
        dreq, dres = coal.DistanceRequest(), coal.DistanceResult()
        d = coal.distance(self.obj, self.I, geom, coal_tf(T), dreq, dres)
        return max(float(d), 0.0), np.array(dres.getNearestPoint1())


class BulletEngine:
    """The same distances by pybullet (Bullet's GJK against the concave triangle mesh,
    collision margins set to 0)."""

    def __init__(self, v, f, hand):
        import pybullet as p
        self.p = p
        self.cid = p.connect(p.DIRECT)
        shape = p.createCollisionShape(p.GEOM_MESH, vertices=np.asarray(v).tolist(), indices=np.asarray(f).ravel().tolist(),
                                       flags=p.GEOM_FORCE_CONCAVE_TRIMESH, physicsClientId=self.cid)
        self.obj = p.createMultiBody(0, shape, physicsClientId=self.cid)
        palm = p.createCollisionShape(p.GEOM_MESH, vertices=np.asarray(hand.palm).tolist(), physicsClientId=self.cid)
        self.palm = p.createMultiBody(0, palm, basePosition=[10, 0, 0], physicsClientId=self.cid)
        self.boxes = [[p.createMultiBody(0, p.createCollisionShape(p.GEOM_BOX, halfExtents=(s / 2).tolist(), physicsClientId=self.cid),
                                         basePosition=[10, 0, 0], physicsClientId=self.cid) for _, s in fg["boxes"]]
                      for fg in hand.fingers]
        for b in [self.obj, self.palm] + [b for bs in self.boxes for b in bs]:
            p.changeDynamics(b, -1, collisionMargin=0.0, physicsClientId=self.cid)

    def distance(self, piece, T):
        p = self.p
        body = self.palm if piece == "palm" else self.boxes[piece[0]][piece[1]]
        w = math.sqrt(max(0.0, 1 + np.trace(T[:3, :3]))) / 2
        q = quat_of(T[:3, :3])
        p.resetBasePositionAndOrientation(body, T[:3, 3].tolist(), q, physicsClientId=self.cid)
        pts = p.getClosestPoints(body, self.obj, 0.05, physicsClientId=self.cid)
        if not pts:
            return 0.05, None
        best = min(pts, key=lambda r: r[8])
        return max(float(best[8]), 0.0), np.array(best[6])


def quat_of(R):
    """(x, y, z, w) of a rotation matrix."""
    t = np.trace(R)
    if t > 0:
        s = math.sqrt(t + 1) * 2
        return [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    i = int(np.argmax(np.diag(R)))
    j, k = (i + 1) % 3, (i + 2) % 3
    s = math.sqrt(1 + R[i, i] - R[j, j] - R[k, k]) * 2
    q = [0.0, 0.0, 0.0, (R[k, j] - R[j, k]) / s]
    q[i] = s / 4
    q[j] = (R[j, i] + R[i, j]) / s
    q[k] = (R[k, i] + R[i, k]) / s
    return q


def quat_matrix(x, y, z, w):
    return np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                     [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                     [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])


class Samples:
    """The object's surface as dense samples by area, each with its face's outward
    normal: the pressed footprint of a pad is read from them."""

    def __init__(self, surface, n=300_000, seed=3):
        rng = np.random.default_rng(seed)
        v, f = surface.v, surface.f
        a, b, c = v[f[:, 0]], v[f[:, 1]], v[f[:, 2]]
        area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
        k = rng.choice(len(f), size=n, p=area / area.sum())
        r1, r2 = np.sqrt(rng.random(n))[:, None], rng.random(n)[:, None]
        self.p = a[k] * (1 - r1) + b[k] * (r1 * (1 - r2)) + c[k] * (r1 * r2)
        self.n = surface.n[k]


def advance(engine, pieces, pose_at, s_max, tiny=2e-5, floor=1e-4):
    """Conservative advancement: the least s in [0, s_max] where a piece of `pieces`
    (piece -> object_from_piece(s)) touches the object, moving by the least distance
    each time (exact for a translation, which moves no point further than s); None when
    none touches by s_max. Returns (s, piece, point on the object)."""
    s = 0.0
    for _ in range(2000):
        best = None
        for pc in pieces:
            d, pt = engine.distance(pc, pose_at(pc, s))
            if best is None or d < best[0]:
                best = (d, pc, pt)
        if best[0] <= tiny:
            return s, best[1], best[2]
        if s >= s_max:
            return None
        s = min(s_max, s + max(best[0] - tiny / 2, floor if best[0] > floor else best[0] - tiny / 2))
    return None


def check_grasp(g, hand, engine, surface, samples, a):
    """Every rule for one grasp; returns a dict of booleans and the force closure."""
    R = quat_matrix(*g["quat"])
    object_from_hand = tf(R, g["xyz"]) @ tf(None, [0, 0, a.deeper]) @ np.linalg.inv(hand.hand_from_tcp)
    width = g.get("width")
    # the opening the hand is opened to: the grasp's width plus the margin (or fully)
    q_open = min(hand.max_width, (width + a.margin) if width is not None and not a.full_open else hand.max_width) / 2
    approach = R @ (np.linalg.inv(hand.hand_from_tcp)[:3, :3] @ np.array([0, 0, 1.0]))

    def finger_pose(k, q):
        fg = hand.fingers[k]
        return object_from_hand @ fg["hand_from_joint"] @ tf(None, fg["axis"] * q)

    pieces = ["palm"] + [(k, b) for k in range(2) for b in range(len(hand.fingers[k]["boxes"]))]

    def open_pose(pc, s):
        back = tf(None, -approach * s)
        if pc == "palm":
            return back @ object_from_hand
        k, b = pc
        return back @ finger_pose(k, q_open) @ hand.fingers[k]["boxes"][b][0]

    out = dict(open_free=False, approach_free=False, both_touch=False, centred=False, pad_only=False, in_cone=False,
               ok=False, force_closure=False)
    out["open_free"] = all(engine.distance(pc, open_pose(pc, 0.0))[0] > 2e-5 for pc in pieces)
    if not out["open_free"]:
        return out
    out["approach_free"] = a.approach <= 0 or advance(engine, pieces, open_pose, a.approach) is None
    touches = []
    for k in range(2):
        fg = hand.fingers[k]
        boxes = [(k, b) for b in range(len(fg["boxes"]))]
        hit = advance(engine, boxes, lambda pc, s: finger_pose(k, q_open - s) @ fg["boxes"][pc[1]][0], q_open)
        touches.append(None if hit is None else (q_open - hit[0], hit[1][1], hit[2]))
    out["both_touch"] = all(t is not None for t in touches)
    if not out["both_touch"]:
        return out
    out["centred"] = not a.coupled or abs(touches[0][0] - touches[1][0]) <= a.centre
    pad_ok, normals, centres, cone = [], [], [], []
    for k, (q, box, pt) in enumerate(touches):
        fg = hand.fingers[k]
        finger_from_object = np.linalg.inv(finger_pose(k, q))
        local = finger_from_object[:3, :3] @ pt + finger_from_object[:3, 3]
        # on the pad's face: the pad box, the point on its inner plane, inside its rectangle
        along = float(local @ fg["axis"])
        inplane = [float((local - fg["pad_centre"]) @ ax) for ax in fg["pad_axes"]]
        on_face = (box == fg["pad"] and abs(along - fg["face"]) <= 2e-4
                   and all(abs(x) <= h + 1e-4 for x, h in zip(inplane, fg["pad_half"])))
        pad_ok.append(on_face)
        push = -(object_from_hand[:3, :3] @ (fg["hand_from_joint"][:3, :3] @ fg["axis"]))
        # the pressed footprint: object surface inside the pad's rectangle, within
        # `depth` of the pad plane on the object's side
        P = samples.p @ finger_from_object[:3, :3].T + finger_from_object[:3, 3]
        al = P @ fg["axis"]
        sel = (al <= fg["face"] + 1e-5) & (al >= fg["face"] - a.depth)
        for ax, h in zip(fg["pad_axes"], fg["pad_half"]):
            sel &= np.abs((P - fg["pad_centre"]) @ ax) <= h
        if sel.sum() >= 3:
            n = samples.n[sel].mean(axis=0)
            n /= np.linalg.norm(n)
            c = samples.p[sel].mean(axis=0)
        else:
            ns = surface.normals_at(pt)
            n = max(ns, key=lambda m: float(-push @ m))
            c = pt
        normals.append(n)
        centres.append(c)
        cc = float(-push @ n)
        cone.append(cc > 0 and math.sqrt(max(0.0, 1 - cc * cc)) / cc <= a.mu * (1 + a.tol))
    out["pad_only"] = all(pad_ok)
    out["in_cone"] = all(cone)
    out["ok"] = all(out[k] for k in ("open_free", "approach_free", "both_touch", "centred", "pad_only", "in_cone"))
    # Nguyen's two-contact test: the line between the pressed patches' centres inside
    # both friction cones (about the inward normals)
    half = math.atan(a.mu)
    line = centres[1] - centres[0]
    if np.linalg.norm(line) > 1e-9:
        line /= np.linalg.norm(line)
        fc = (math.acos(np.clip(float(line @ -normals[0]), -1, 1)) <= half
              and math.acos(np.clip(float(-line @ -normals[1]), -1, 1)) <= half)
        out["force_closure"] = bool(fc)
    return out


RULES = ("open_free", "approach_free", "both_touch", "centred", "pad_only", "in_cone", "ok", "force_closure")


def check_file(obj_path, grasps_path, a):
    v, f = read_obj(obj_path)
    hand = Hand(a.urdf)
    engine = (BulletEngine if a.engine == "pybullet" else CoalEngine)(v, f, hand)
    surface = Surface(v, f)
    samples = Samples(surface)
    grasps = json.load(open(grasps_path))["grasps"]
    stats = dict(grasps=len(grasps), **{k: 0 for k in RULES})
    keys = set()
    for g in grasps:
        R = quat_matrix(*g["quat"])
        keys.add(tuple(np.round(np.array(g["xyz"]) / 0.005).astype(int)) + tuple(np.round(R.flatten() / 0.2).astype(int)))
        r = check_grasp(g, hand, engine, surface, samples, a)
        for k in RULES:
            stats[k] += bool(r[k]) if k != "force_closure" else bool(r["ok"] and r["force_closure"])
    stats["distinct"] = len(keys)
    return stats


def lathe(profile, n=64):
    """A closed solid of revolution about z from (r, z) pairs, bottom to top."""
    v, f = [], []
    for r, z in profile:
        for i in range(n):
            a = 2 * math.pi * i / n
            v.append((r * math.cos(a), r * math.sin(a), z))
    m = len(profile)
    for k in range(m - 1):
        for i in range(n):
            j = (i + 1) % n
            a, b, c, d = k * n + i, k * n + j, (k + 1) * n + i, (k + 1) * n + j
            f += [(a, b, d), (a, d, c)]
    v.append((0, 0, profile[0][1]))
    v.append((0, 0, profile[-1][1]))
    bot, top = len(v) - 2, len(v) - 1
    for i in range(n):
        j = (i + 1) % n
        f.append((bot, j, i))
        f.append((top, (m - 1) * n + i, (m - 1) * n + j))
    return v, f


def blob(seed, scale, n=48):
    rng = np.random.default_rng(seed)
    coef = rng.normal(0, 0.08, size=(4, 3))
    v, f = [(0, 0, 1)], []
    for i in range(1, n):
        th = math.pi * i / n
        for j in range(2 * n):
            ph = math.pi * j / n
            v.append((math.sin(th) * math.cos(ph), math.sin(th) * math.sin(ph), math.cos(th)))
    v.append((0, 0, -1))
    m = 2 * n
    idx = lambda i, j: 1 + (i - 1) * m + (j % m)
    for j in range(m):
        f.append((0, idx(1, j), idx(1, j + 1)))
    for i in range(1, n - 1):
        for j in range(m):
            a, b, c, d = idx(i, j), idx(i, j + 1), idx(i + 1, j), idx(i + 1, j + 1)
            f += [(a, c, d), (a, d, b)]
    last = len(v) - 1
    for j in range(m):
        f.append((last, idx(n - 1, j + 1), idx(n - 1, j)))
    out = []
    for x, y, z in v:
        r = 1 + sum(coef[k, 0] * math.sin((k + 1) * x + coef[k, 1] * 10) * math.cos((k + 1) * y + coef[k, 2] * 10) for k in range(4))
        out.append((x * r * scale[0], y * r * scale[1], z * r * scale[2]))
    return out, f


def write_obj(path, v, f):
    with open(path, "w") as o:
        for p in v:
            o.write("v %.6f %.6f %.6f\n" % tuple(p))
        for a, b, c in f:
            o.write(f"f {a + 1} {b + 1} {c + 1}\n")


def faceted(seed, scale, n=9):
    """A coarse random solid: a lumpy sphere of a few hundred flat triangles, each
    vertex pushed in or out at random (faceted, with sharp edges and vertices)."""
    rng = np.random.default_rng(seed)
    v, f = blob(seed, (1, 1, 1), n)
    v = [np.array(p) * (1 + rng.uniform(-0.18, 0.18)) for p in v]
    return [tuple(p * np.array(scale)) for p in v], f


def fitted(path, extent):
    """An OBJ mesh scaled so that its second-smallest extent is `extent` (m), centred."""
    v, f = read_obj(path)
    v = v - (v.min(axis=0) + v.max(axis=0)) / 2
    ext = np.sort(v.max(axis=0) - v.min(axis=0))
    return v * (extent / ext[1]), f


def suite(d, a):
    d = pathlib.Path(d)
    d.mkdir(parents=True, exist_ok=True)
    objects = {}
    if not a.objects:
        objects = {
            # household shapes by revolution: a bottle (body and neck), a cup (tapered), a vase
            "bottle": lathe([(0.033, -0.1), (0.035, 0.02), (0.03, 0.05), (0.013, 0.08), (0.013, 0.11)]),
            "cup": lathe([(0.03, -0.045), (0.037, 0.045)]),
            "vase": lathe([(0.025, -0.08), (0.038, -0.03), (0.03, 0.02), (0.018, 0.06), (0.024, 0.08)]),
            # random bumpy shapes
            "blob1": blob(11, (0.03, 0.035, 0.05)),
            "blob2": blob(12, (0.025, 0.045, 0.03)),
            "blob3": blob(13, (0.035, 0.03, 0.06)),
            # faceted random solids of a few hundred triangles: contacts on edges and vertices
            "facet1": faceted(21, (0.03, 0.04, 0.05)),
            "facet2": faceted(22, (0.035, 0.03, 0.045)),
            "facet3": faceted(23, (0.028, 0.05, 0.035)),
        }
    for path in a.objects:
        p = pathlib.Path(path)
        name = p.stem if p.stem not in objects else p.parent.name + "_" + p.stem
        objects[name] = fitted(p, a.fit)
    exe = ROOT / "target/release/postgrasp"
    bad = False
    rng = np.random.default_rng(5)
    print(f"{'object':16} {'grasps':>6} {'distinct':>8} " + " ".join(f"{k:>8}" for k in RULES[:-2]) + f" {'all':>6} {'closure':>7}")
    totals = dict(grasps=0, ok=0, force_closure=0)
    for name, (v, f) in objects.items():
        obj = d / f"{name}.obj"
        write_obj(obj, v, f)
        runs = [(name, obj, [])]
        if a.clouds:
            # the same object as a cloud without normals: 6,000 points by area
            va, fa = np.asarray(v, dtype=float), np.asarray(f)
            p0, p1, p2 = va[fa[:, 0]], va[fa[:, 1]], va[fa[:, 2]]
            area = np.linalg.norm(np.cross(p1 - p0, p2 - p0), axis=1)
            k = rng.choice(len(fa), size=6000, p=area / area.sum())
            r1, r2 = np.sqrt(rng.random(6000))[:, None], rng.random(6000)[:, None]
            pts = p0[k] * (1 - r1) + p1[k] * (r1 * (1 - r2)) + p2[k] * (r1 * r2)
            cloud = d / f"{name}.xyz"
            np.savetxt(cloud, pts, fmt="%.6f")
            runs.append((name + " (cloud)", cloud, []))
        if a.view:
            runs.append((name + " (view)", obj, ["--view", a.view]))
        for label, src, more in runs:
            out = d / (label.replace(" ", "_").replace("(", "").replace(")", "") + ".json")
            r = subprocess.run([str(exe), "grasps", str(src), "--count", str(a.count), "--friction", str(a.mu),
                                "--json", str(out), *a.extra.split(), *more], stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
            if r.returncode != 0:
                print(f"{label:16} postgrasp grasps failed: {r.stderr.strip()}")
                bad = True
                continue
            s = check_file(obj, out, a)
            n = max(s["grasps"], 1)
            share = s["ok"] / n
            totals["grasps"] += s["grasps"]
            totals["ok"] += s["ok"]
            totals["force_closure"] += s["force_closure"]
            print(f"{label:16} {s['grasps']:>6} {s['distinct']:>8} " + " ".join(f"{s[k] / n:>8.1%}" for k in RULES[:-2])
                  + f" {share:>6.1%} {s['force_closure'] / max(s['ok'], 1):>7.1%}")
            bad |= share < a.least or s["distinct"] < 50
    n = max(totals["grasps"], 1)
    print(f"{'all':16} {totals['grasps']:>6} {'':>8} " + " ".join(f"{'':>8}" for _ in RULES[:-2])
          + f" {totals['ok'] / n:>6.1%} {totals['force_closure'] / max(totals['ok'], 1):>7.1%}")
    if a.deeper:
        print(f"(every hand pushed {a.deeper} m along its approach: these are wrong grasps the check must reject)")
    return 1 if bad else 0


def default_urdf():
    """example-robot-data's Panda (the maker's hand mesh and finger boxes) when it is
    installed, else the shipped one."""
    try:
        import sysconfig
        p = pathlib.Path(sysconfig.get_paths()["purelib"]) / "cmeel.prefix/share/example-robot-data/robots/panda_description/urdf/panda.urdf"
        if p.exists():
            return p
    except Exception:
        pass
    return URDF


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("object", nargs="?")
    ap.add_argument("grasps", nargs="?")
    ap.add_argument("--suite", help="make the unseen objects (or take --objects) in DIR, generate grasps and check them")
    ap.add_argument("--objects", nargs="*", default=[], help="--suite: these OBJ meshes instead, scaled to --fit")
    ap.add_argument("--fit", type=float, default=0.06, help="--objects: the second-smallest extent (m)")
    ap.add_argument("--clouds", action="store_true", help="--suite: also each object as a 6,000-point cloud")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--extra", default="", help="more arguments for `postgrasp grasps` in --suite, e.g. "
                    "'--method learned --demo assets/demos/can_side.toml'")
    ap.add_argument("--view", help="--suite: also each mesh seen from X,Y,Z only (`grasps --view`)")
    ap.add_argument("--engine", choices=["coal", "pybullet"], default="coal")
    ap.add_argument("--urdf", default=None, help="the Panda URDF (default: example-robot-data's when installed)")
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--tol", type=float, default=0.0)
    ap.add_argument("--margin", type=float, default=0.004, help="the hand opens to the grasp's width plus this (m)")
    ap.add_argument("--full-open", action="store_true", help="check the open hand fully open instead (the old rule)")
    ap.add_argument("--approach", type=float, default=0.05, help="the open hand must back out this far (m) free")
    ap.add_argument("--centre", type=float, default=0.002, help="coupled fingers: the touches at most this far apart (m)")
    ap.add_argument("--independent", dest="coupled", action="store_false", help="fingers close on their own (no centring)")
    ap.add_argument("--depth", type=float, default=0.001, help="the pressed footprint's depth (m)")
    ap.add_argument("--least", type=float, default=0.95, help="--suite: exit 1 when an object passes less")
    ap.add_argument("--deeper", type=float, default=0.0,
                    help="push every hand this far along its approach (m): wrong grasps, to see the check reject them")
    a = ap.parse_args()
    a.urdf = pathlib.Path(a.urdf) if a.urdf else default_urdf()
    if a.suite:
        sys.exit(suite(a.suite, a))
    if not (a.object and a.grasps):
        ap.error("give OBJECT and GRASPS, or --suite DIR")
    print(json.dumps(check_file(a.object, a.grasps, a)))


if __name__ == "__main__":
    main()

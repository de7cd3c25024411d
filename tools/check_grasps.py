#!/usr/bin/env python3
"""Independent check of `postgrasp grasps`: closes a simulated Panda hand on every grasp.

Nothing here is shared with postgrasp's sampler: the hand is read from the URDF with
ElementTree (the hand mesh's hull and the finger boxes), the object from its OBJ file,
and coal (hpp-fcl) answers the geometry. Per grasp:

  1. the open hand (fingers at 0.04 m each) must not touch the object;
  2. each finger is closed on its own in 0.1 mm steps until coal reports a contact
     (it must touch before it closes fully);
  3. at each first contact (coal's contact point) the object's outward normal must lie
     inside the friction cone of the finger's push: tan(angle) <= mu (times 1 + tol).
     The normal is the face normal of the triangle nearest the point (numpy, the mesh
     oriented by its volume); at an edge or a vertex (triangles within 0.1 mm) any
     normal of the fan will do, so the one nearest the push is taken. (coal's own
     contact normal is arbitrary for edge contacts at 0.1 mm penetration.)

Usage:
  tools/check_grasps.py OBJECT.obj GRASPS.json [--mu 0.4] [--tol 0] [--deeper 0.03]
  tools/check_grasps.py --suite DIR [--count 200] [--deeper M]   # makes unseen objects
      (3 of revolution, 3 random blobs), runs `postgrasp grasps` on each mesh and on a
      6,000-point cloud of it without normals (target/release/postgrasp), and checks
      every grasp against the mesh

Prints per object: grasps, distinct, open hand free, both fingers touching, normals in
the cone, all three; exits 1 when any object is under 95 % or has fewer than 50 grasps.
Needs numpy and coal (pip install coal).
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


def hand_model():
    """Palm (hand mesh vertices, hand frame), fingers (boxes, finger frame), joints."""
    root = ET.parse(URDF).getroot()
    links = {l.get("name"): l for l in root.findall("link")}
    joints = {j.get("name"): j for j in root.findall("joint")}

    def origin(e):
        o = e.find("origin")
        xyz = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        return tf(rpy_matrix(*rpy), xyz)

    palm_file = links["panda_hand"].find("collision/geometry/mesh").get("filename")
    palm = read_stl_vertices(URDF.parent / palm_file)
    fingers = []
    for jn in ["panda_finger_joint1", "panda_finger_joint2"]:
        j = joints[jn]
        boxes = []
        for c in links[j.find("child").get("link")].findall("collision"):
            size = [float(x) for x in c.find("geometry/box").get("size").split()]
            boxes.append((origin(c), size))
        axis = np.array([float(x) for x in j.find("axis").get("xyz").split()])
        fingers.append({"hand_from_joint": origin(j), "axis": axis,
                        "upper": float(j.find("limit").get("upper")), "boxes": boxes})
    hand_from_tcp = origin(joints["panda_hand_tcp_joint"])
    return palm, fingers, hand_from_tcp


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


def check_file(obj_path, grasps_path, mu, tol, deeper=0.0):
    import coal
    v, f = read_obj(obj_path)
    obj = coal_mesh(v, f)
    surface = Surface(v, f)
    palm_pts, fingers, hand_from_tcp = hand_model()
    pv = coal.StdVec_Vec3s()
    for p in palm_pts:
        pv.append(np.asarray(p, dtype=float))
    palm = coal.Convex.convexHull(pv, False, None)
    boxes = [[coal.Box(*size) for _, size in fg["boxes"]] for fg in fingers]
    grasps = json.load(open(grasps_path))["grasps"]
    I = coal.Transform3s()

    def hits(geom, T):
        req, res = coal.CollisionRequest(), coal.CollisionResult()
        req.enable_contact = True
        n = coal.collide(obj, I, geom, coal_tf(T), req, res)
        return res if n else None

    stats = dict(grasps=len(grasps), open_free=0, both_touch=0, in_cone=0, ok=0)
    keys = set()
    for g in grasps:
        x, y, z, w = g["quat"]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        # deeper > 0: the hand pushed along its approach (a deliberately wrong grasp)
        object_from_hand = tf(R, g["xyz"]) @ tf(None, [0, 0, deeper]) @ np.linalg.inv(hand_from_tcp)
        keys.add(tuple(np.round(np.array(g["xyz"]) / 0.005).astype(int)) + tuple(np.round(R.flatten() / 0.2).astype(int)))

        def finger_pose(k, q):
            fg = fingers[k]
            return object_from_hand @ fg["hand_from_joint"] @ tf(None, fg["axis"] * q)

        open_free = hits(palm, object_from_hand) is None and all(
            hits(b, finger_pose(k, fingers[k]["upper"]) @ T) is None
            for k in range(2) for (T, _), b in zip(fingers[k]["boxes"], boxes[k]))
        touch, cone = [], []
        for k in range(2):
            fg = fingers[k]
            push = -(object_from_hand[:3, :3] @ (fg["hand_from_joint"][:3, :3] @ fg["axis"]))
            found = None
            q = fg["upper"]
            while q >= -1e-9 and found is None:
                for (T, _), b in zip(fg["boxes"], boxes[k]):
                    r = hits(b, finger_pose(k, q) @ T)
                    if r is not None:
                        found = r
                        break
                q -= 1e-4
            touch.append(found is not None)
            if found is not None:
                pos = np.array(found.getContact(0).pos)
                c = max(float(-push @ n) for n in surface.normals_at(pos))  # push against the outward normal
                ok = c > 0 and math.sqrt(max(0.0, 1 - c * c)) / c <= mu * (1 + tol)
                cone.append(ok)
            else:
                cone.append(False)
        both = all(touch)
        stats["open_free"] += open_free
        stats["both_touch"] += both
        stats["in_cone"] += both and all(cone)
        stats["ok"] += open_free and both and all(cone)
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


def suite(d, count, mu, tol, deeper, extra=(), view=None):
    d = pathlib.Path(d)
    d.mkdir(parents=True, exist_ok=True)
    objects = {
        # household shapes by revolution: a bottle (body and neck), a cup (tapered), a vase
        "bottle": lathe([(0.033, -0.1), (0.035, 0.02), (0.03, 0.05), (0.013, 0.08), (0.013, 0.11)]),
        "cup": lathe([(0.03, -0.045), (0.037, 0.045)]),
        "vase": lathe([(0.025, -0.08), (0.038, -0.03), (0.03, 0.02), (0.018, 0.06), (0.024, 0.08)]),
        # random bumpy shapes
        "blob1": blob(11, (0.03, 0.035, 0.05)),
        "blob2": blob(12, (0.025, 0.045, 0.03)),
        "blob3": blob(13, (0.035, 0.03, 0.06)),
    }
    exe = ROOT / "target/release/postgrasp"
    bad = False
    rng = np.random.default_rng(5)
    print(f"{'object':15} {'grasps':>6} {'distinct':>8} {'open free':>9} {'touch':>6} {'cone':>6} {'all':>6}")
    for name, (v, f) in objects.items():
        obj = d / f"{name}.obj"
        write_obj(obj, v, f)
        # the same object as a cloud without normals: 6,000 points by area
        va, fa = np.asarray(v, dtype=float), np.asarray(f)
        a, b, c = va[fa[:, 0]], va[fa[:, 1]], va[fa[:, 2]]
        area = np.linalg.norm(np.cross(b - a, c - a), axis=1)
        k = rng.choice(len(fa), size=6000, p=area / area.sum())
        r1, r2 = np.sqrt(rng.random(6000))[:, None], rng.random(6000)[:, None]
        pts = a[k] * (1 - r1) + b[k] * (r1 * (1 - r2)) + c[k] * (r1 * r2)
        cloud = d / f"{name}.xyz"
        np.savetxt(cloud, pts, fmt="%.6f")
        runs = [(name, obj, []), (name + " (cloud)", cloud, [])]
        if view:
            runs.append((name + " (view)", obj, ["--view", view]))
        for label, src, more in runs:
            out = d / (src.name + label.replace(" ", "_").replace("(", "").replace(")", "") + ".json")
            subprocess.run([str(exe), "grasps", str(src), "--count", str(count), "--friction", str(mu), "--json", str(out),
                            *extra, *more], check=True, stdout=subprocess.DEVNULL)
            s = check_file(obj, out, mu, tol, deeper)
            n = max(s["grasps"], 1)
            share = s["ok"] / n
            print(f"{label:15} {s['grasps']:>6} {s['distinct']:>8} {s['open_free'] / n:>9.1%} {s['both_touch'] / n:>6.1%} "
                  f"{s['in_cone'] / n:>6.1%} {share:>6.1%}")
            bad |= share < 0.95 or s["distinct"] < 50
    if deeper:
        print(f"(every hand pushed {deeper} m along its approach: these are wrong grasps the check must reject)")
    return 1 if bad else 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("object", nargs="?")
    ap.add_argument("grasps", nargs="?")
    ap.add_argument("--suite")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--extra", default="", help="more arguments for `postgrasp grasps` in --suite, e.g. "
                    "'--method learned --demo assets/demos/can_side.toml'")
    ap.add_argument("--view", help="--suite: also each mesh seen from X,Y,Z only (`grasps --view`)")
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--tol", type=float, default=0.0)
    ap.add_argument("--deeper", type=float, default=0.0,
                    help="push every hand this far along its approach (m): wrong grasps, to see the check reject them")
    a = ap.parse_args()
    if a.suite:
        sys.exit(suite(a.suite, a.count, a.mu, a.tol, a.deeper, a.extra.split(), a.view))
    if not (a.object and a.grasps):
        ap.error("give OBJECT and GRASPS, or --suite DIR")
    s = check_file(a.object, a.grasps, a.mu, a.tol, a.deeper)
    print(json.dumps(s))


if __name__ == "__main__":
    main()

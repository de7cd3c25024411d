#!/usr/bin/env python3
"""Independent check of `postgrasp grasps` for a gripper whose fingers are a linkage
driven through mimic joints (the shipped 2F-85-like `linkage_2f`, or any such URDF).

Nothing here is shared with postgrasp: the URDF is read with ElementTree and posed by
its own forward kinematics (numpy, mimic joints applied), its collision boxes become
coal boxes, the object its OBJ mesh. Per grasp:

  1. the hand, fully open, must not touch the object;
  2. the fingers close together (the driving joint in 0.005 rad steps, then bisected
     to 1e-5 rad): each side's first contact is found; both must touch before the hand
     is closed, and with the fingertip (the link carrying the pad), not a knuckle;
  3. the touches must be centred: the first finger may travel at most `--off` (m)
     further than the second before the second touches (else it shoves the object);
  4. at each contact (coal's contact point) the object's outward normal must lie in
     the friction cone about the pad's press (its face's inward normal, turned with the
     fingertip link): tan(angle) <= mu. The
     normal is the nearest triangle's; at an edge or vertex any of the fan is taken
     (the one nearest the squeeze), as tools/check_grasps.py does.

Usage:
  tools/check_grasps_linkage.py OBJECT.obj GRASPS.json [--urdf U] [--tcp LINK]
  tools/check_grasps_linkage.py --suite DIR [--count 200] [--deeper M]
      makes unseen objects, runs `postgrasp grasps --robot URDF --tcp LINK` on each and
      checks every grasp; exits 1 when any object is under 95 % or has under 50 grasps.
Needs numpy and coal.
"""
import argparse, json, math, pathlib, subprocess, sys, xml.etree.ElementTree as ET

import numpy as np

sys.path.insert(0, str(pathlib.Path(__file__).resolve().parent))
from check_grasps import Surface, blob, coal_mesh, coal_tf, lathe, read_obj, rpy_matrix, tf, write_obj  # noqa: E402

ROOT = pathlib.Path(__file__).resolve().parent.parent
URDF = ROOT / "assets/robots/linkage_2f/linkage_2f.urdf"


def axis_angle(axis, q):
    a = np.asarray(axis, float) / np.linalg.norm(axis)
    K = np.array([[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]])
    return np.eye(3) + math.sin(q) * K + (1 - math.cos(q)) * K @ K


class Hand:
    """The URDF's tree below its root, posed by the driving joint's value."""

    def __init__(self, urdf, tcp):
        root = ET.parse(urdf).getroot()
        self.links = {l.get("name"): l for l in root.findall("link")}
        self.joints = [j for j in root.findall("joint")]
        children = {j.find("child").get("link") for j in self.joints}
        self.root = next(n for n in self.links if n not in children)
        mimics = [j.find("mimic").get("joint") for j in self.joints if j.find("mimic") is not None]
        self.driver = max(set(mimics), key=mimics.count)
        dj = next(j for j in self.joints if j.get("name") == self.driver)
        lim = dj.find("limit")
        self.lo, self.hi = float(lim.get("lower")), float(lim.get("upper"))
        self.parent = {j.find("child").get("link"): j for j in self.joints}
        self.boxes = {}
        for name, l in self.links.items():
            out = []
            for c in l.findall("collision"):
                b = c.find("geometry/box")
                if b is None:
                    continue
                out.append((self.origin(c), [float(x) for x in b.get("size").split()]))
            self.boxes[name] = out
        self.tcp = tcp
        self.hand_from_tcp = self.pose(tcp, self.lo)

    @staticmethod
    def origin(e):
        o = e.find("origin")
        xyz = [float(x) for x in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
        rpy = [float(x) for x in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
        return tf(rpy_matrix(*rpy), xyz)

    def value(self, j, q):
        m = j.find("mimic")
        if j.get("name") == self.driver:
            return q
        if m is not None and m.get("joint") == self.driver:
            return float(m.get("multiplier", "1")) * q + float(m.get("offset", "0"))
        return 0.0

    def pose(self, link, q):
        T = np.eye(4)
        while link in self.parent:
            j = self.parent[link]
            M = self.origin(j)
            kind = j.get("type")
            if kind in ("revolute", "continuous"):
                M = M @ tf(axis_angle([float(x) for x in j.find("axis").get("xyz").split()], self.value(j, q)))
            elif kind == "prismatic":
                M = M @ tf(None, np.array([float(x) for x in j.find("axis").get("xyz").split()]) * self.value(j, q))
            T = M @ T
            link = j.find("parent").get("link")
        return T

    def side_links(self):
        """Links under each of the root's moving subtrees, split by the side they lie."""
        out = {}
        for name in self.links:
            if not self.boxes[name] or name == self.root:
                continue
            x = self.pose(name, self.lo)[:3, 3][0] + sum(T[0, 3] for T, _ in self.boxes[name])
            out.setdefault(0 if x > 0 else 1, []).append(name)
        return out


def check_file(obj_path, grasps_path, hand, mu, off, deeper=0.0):
    import coal
    v, f = read_obj(obj_path)
    obj = coal_mesh(v, f)
    surface = Surface(v, f)
    I = coal.Transform3s()
    sides = hand.side_links()
    tips = {k: max(names, key=lambda n: hand.pose(n, hand.lo)[2, 3]) for k, names in sides.items()}
    shapes = {n: [(T, coal.Box(*s)) for T, s in hand.boxes[n]] for n in hand.boxes}

    def contact(link, object_from_hand, q):
        for T, b in shapes[link]:
            req, res = coal.CollisionRequest(), coal.CollisionResult()
            req.enable_contact = True
            if coal.collide(obj, I, b, coal_tf(object_from_hand @ hand.pose(link, q) @ T), req, res):
                return np.array(res.getContact(0).pos)
        return None

    def side_hit(k, object_from_hand, q):
        for n in sides[k]:
            p = contact(n, object_from_hand, q)
            if p is not None:
                return n, p
        return None

    grasps = json.load(open(grasps_path))["grasps"]
    stats = dict(grasps=len(grasps), open_free=0, both_touch=0, on_pad=0, centred=0, in_cone=0, ok=0)
    for g in grasps:
        x, y, z, w = g["quat"]
        R = np.array([[1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
                      [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
                      [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)]])
        object_from_hand = tf(R, g["xyz"]) @ tf(None, [0, 0, deeper]) @ np.linalg.inv(hand.hand_from_tcp)
        palm = contact(hand.root, object_from_hand, hand.lo) if shapes[hand.root] else None
        open_free = palm is None and all(side_hit(k, object_from_hand, hand.lo) is None for k in sides)
        firsts = {}
        step = 0.005
        for k in sides:
            q = hand.lo
            while q <= hand.hi and side_hit(k, object_from_hand, q) is None:
                q += step
            if q > hand.hi:
                continue
            a, b = max(hand.lo, q - step), q
            for _ in range(9):
                m = (a + b) / 2
                if side_hit(k, object_from_hand, m) is None:
                    a = m
                else:
                    b = m
            firsts[k] = (b, *side_hit(k, object_from_hand, b))
        both = len(firsts) == 2
        on_pad = both and all(firsts[k][1] == tips[k] for k in firsts)
        centred = cone = False
        if both:
            pad = lambda k, q: hand.pose(tips[k], q)[:3, 3]
            # the pads' travel along the closing axis between the two first touches
            qa, qb = sorted([firsts[0][0], firsts[1][0]])
            travel = abs(pad(0, qb)[0] - pad(0, qa)[0])
            centred = travel <= off
            # each pad presses along its face's inward normal: the fingertip link's
            # rotation applied to its open-hand inward direction (-x left, +x right)
            ok = []
            for k in (0, 1):
                q, _, p = firsts[k]
                inward = np.array([-1.0 if k == 0 else 1.0, 0, 0])
                Rq = hand.pose(tips[k], q)[:3, :3] @ hand.pose(tips[k], hand.lo)[:3, :3].T
                push = object_from_hand[:3, :3] @ (Rq @ inward)
                c = max(float(-push @ n) for n in surface.normals_at(p))
                ok.append(c > 0 and math.sqrt(max(0.0, 1 - c * c)) / c <= mu)
            cone = all(ok)
        stats["open_free"] += open_free
        stats["both_touch"] += both
        stats["on_pad"] += on_pad
        stats["centred"] += both and centred
        stats["in_cone"] += both and cone
        stats["ok"] += open_free and on_pad and centred and cone
    return stats


def suite(d, urdf, tcp, count, mu, off, deeper):
    d = pathlib.Path(d)
    d.mkdir(parents=True, exist_ok=True)
    hand = Hand(urdf, tcp)
    objects = {
        "bottle": lathe([(0.030, -0.1), (0.032, 0.02), (0.027, 0.05), (0.013, 0.08), (0.013, 0.11)]),
        "cup": lathe([(0.028, -0.045), (0.034, 0.045)]),
        "vase": lathe([(0.022, -0.08), (0.034, -0.03), (0.027, 0.02), (0.016, 0.06), (0.021, 0.08)]),
        "blob21": blob(21, (0.03, 0.035, 0.05)),
        "blob22": blob(22, (0.025, 0.04, 0.03)),
        "blob23": blob(23, (0.033, 0.028, 0.06)),
    }
    exe = ROOT / "target/release/postgrasp"
    bad = False
    print(f"{'object':10} {'grasps':>6} {'open free':>9} {'touch':>6} {'on pad':>6} {'centred':>7} {'cone':>6} {'all':>6}")
    total = [0, 0]
    for name, (v, f) in objects.items():
        obj = d / f"{name}.obj"
        write_obj(obj, v, f)
        out = d / f"{name}.json"
        subprocess.run([str(exe), "grasps", str(obj), "--robot", str(urdf), "--tcp", tcp, "--count", str(count),
                        "--friction", str(mu), "--json", str(out)], check=True, stdout=subprocess.DEVNULL)
        s = check_file(obj, out, hand, mu, off + 1e-4, deeper)
        n = max(s["grasps"], 1)
        total[0] += s["ok"]
        total[1] += s["grasps"]
        print(f"{name:10} {s['grasps']:>6} {s['open_free'] / n:>9.1%} {s['both_touch'] / n:>6.1%} {s['on_pad'] / n:>6.1%} "
              f"{s['centred'] / n:>7.1%} {s['in_cone'] / n:>6.1%} {s['ok'] / n:>6.1%}")
        bad |= s["ok"] / n < 0.95 or s["grasps"] < 50
    print(f"all: {total[0]} of {total[1]} pass ({total[0] / max(total[1], 1):.1%})")
    if deeper:
        print(f"(every hand pushed {deeper} m along its approach: these are wrong grasps the check must reject)")
    return 1 if bad else 0


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("object", nargs="?")
    ap.add_argument("grasps", nargs="?")
    ap.add_argument("--suite")
    ap.add_argument("--urdf", default=str(URDF))
    ap.add_argument("--tcp", default="gripper_tcp")
    ap.add_argument("--count", type=int, default=200)
    ap.add_argument("--mu", type=float, default=0.4)
    ap.add_argument("--off", type=float, default=0.003, help="most pad travel between the two first touches (m)")
    ap.add_argument("--deeper", type=float, default=0.0,
                    help="push every hand this far along its approach (m): wrong grasps the check must reject")
    a = ap.parse_args()
    if a.suite:
        sys.exit(suite(a.suite, a.urdf, a.tcp, a.count, a.mu, a.off, a.deeper))
    if not (a.object and a.grasps):
        ap.error("give OBJECT and GRASPS, or --suite DIR")
    print(json.dumps(check_file(a.object, a.grasps, Hand(a.urdf, a.tcp), a.mu, a.off + 1e-4, a.deeper)))


if __name__ == "__main__":
    main()

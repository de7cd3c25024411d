#!/usr/bin/env python3
"""Replay postgrasp's joint trajectories on the maker's collision meshes, independently.

For every feasible grasp of a `postgrasp sweep --json - --emit-joints` report, every
sample's joint vector is posed with Pinocchio on the maker's URDF (example-robot-data's
panda.urdf, meshes resolved from its package folder), and each link's collision mesh
(as its convex hull, which is what the maker's collision checking uses) is measured with
coal against every obstacle exactly as postgrasp used it (the report's world planes,
clipped to a 10 m cube). Allowed contacts from the scene are skipped. The arm against
itself: every link pair the report names as checked (`self_pairs`) is measured the same
way, hull against hull. The carried object (the report's `object`): every link it names
as checked is measured against it at each step's `world_from_object`, a convex object as
its hull, a mesh as its triangles.

Prints, per report: grasps, how many postgrasp calls free and how many of those collide
on the meshes (misses), how many are free on the meshes and how many of those postgrasp
rejects (false alarms); a mesh contact deeper than --slack (default 1 mm, the
reference's uncertainty) counts as a collision, a gap wider than --slack as free.

    pip install pin coal example-robot-data   # or unpack its wheel
    postgrasp sweep scene.toml --json report.json --emit-joints
    python3 tools/replay_meshes.py --urdf .../panda_description/urdf/panda.urdf \
        --package-dir .../share report.json [report2.json ...] [--json]
"""

import argparse
import itertools
import json
import sys

import numpy as np


def polytope_vertices(planes, centre, half=5.0):
    """Vertices of {x : n.x <= o} clipped to a cube (every plane triple intersected)."""
    rows = [list(p) for p in planes]
    for a in range(3):
        n = [0.0, 0.0, 0.0]
        n[a] = 1.0
        rows.append(n + [centre[a] + half])
        rows.append([-v for v in n] + [-centre[a] + half])
    rows = np.array(rows, dtype=float)
    out = []
    for i, j, k in itertools.combinations(range(len(rows)), 3):
        m = rows[[i, j, k], :3]
        if abs(np.linalg.det(m)) < 1e-12:
            continue
        x = np.linalg.solve(m, rows[[i, j, k], 3])
        if np.all(rows[:, :3] @ x <= rows[:, 3] + 1e-9):
            if not any(np.linalg.norm(x - y) < 1e-9 for y in out):
                out.append(x)
    return np.array(out)


def convex_of(points):
    import coal

    v = coal.StdVec_Vec3s()
    for p in points:
        v.append(np.asarray(p, dtype=float))
    return coal.Convex.convexHull(v, False, None)


def read_mesh(path):
    """Vertices and triangles of an OBJ (v/f lines, polygons fanned) or an STL (binary
    or ASCII), in the file's units."""
    import struct
    verts, tris = [], []
    if path.lower().endswith(".obj"):
        with open(path) as f:
            for line in f:
                w = line.split()
                if not w:
                    continue
                if w[0] == "v":
                    verts.append([float(x) for x in w[1:4]])
                elif w[0] == "f":
                    idx = [int(t.split("/")[0]) for t in w[1:]]
                    idx = [i - 1 if i > 0 else len(verts) + i for i in idx]
                    for k in range(1, len(idx) - 1):
                        tris.append([idx[0], idx[k], idx[k + 1]])
    elif path.lower().endswith(".stl"):
        data = open(path, "rb").read()
        n = struct.unpack("<I", data[80:84])[0] if len(data) >= 84 else 0
        if len(data) == 84 + 50 * n:
            for t in range(n):
                vals = struct.unpack("<12f", data[84 + 50 * t: 84 + 50 * t + 48])
                for k in range(3):
                    verts.append(list(vals[3 + 3 * k: 6 + 3 * k]))
                tris.append([3 * t, 3 * t + 1, 3 * t + 2])
        else:
            for line in data.decode(errors="replace").splitlines():
                w = line.split()
                if w and w[0] == "vertex":
                    verts.append([float(x) for x in w[1:4]])
            tris = [[3 * t, 3 * t + 1, 3 * t + 2] for t in range(len(verts) // 3)]
    else:
        raise SystemExit(f"{path}: only OBJ and STL meshes are replayed")
    return np.array(verts, dtype=float), tris


def mesh_bvh(m):
    """The exact mesh of a mesh source, posed in the world, as coal's BVH."""
    import coal
    v, tris = read_mesh(m["file"])
    v = v * np.array(m["scale"], dtype=float)
    T = np.array(m["world_from_mesh"], dtype=float)
    v = v @ T[:3, :3].T + T[:3, 3]
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(tris), len(v))
    for p in v:
        bvh.addVertex(np.array(p))
    for t in tris:
        bvh.addTriangle(v[t[0]], v[t[1]], v[t[2]])
    bvh.endModel()
    return bvh


def object_geometry(o):
    """The report's carried object as coal geometry (object frame)."""
    import coal
    v = np.array(o["vertices"], dtype=float)
    if o["convex"] or not o["triangles"]:
        return convex_of(v)
    bvh = coal.BVHModelOBBRSS()
    bvh.beginModel(len(o["triangles"]), len(v))
    for p in v:
        bvh.addVertex(np.array(p))
    for t in o["triangles"]:
        bvh.addTriangle(v[t[0]], v[t[1]], v[t[2]])
    bvh.endModel()
    return bvh


def signed_distance(ga, ta, gb, tb):
    """coal's distance, or minus the contact depth when they touch."""
    import coal
    req = coal.DistanceRequest()
    res = coal.DistanceResult()
    d = coal.distance(ga, ta, gb, tb, req, res)
    if d <= 0.0:
        creq = coal.CollisionRequest()
        creq.enable_contact = True
        cres = coal.CollisionResult()
        if coal.collide(ga, ta, gb, tb, creq, cres):
            depth = max((c.penetration_depth for c in cres.getContacts()), default=0.0)
            d = -abs(depth) if depth else -1e-9
        else:
            d = 1e-9
    return d


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("reports", nargs="+")
    ap.add_argument("--urdf", required=True)
    ap.add_argument("--package-dir", required=True)
    ap.add_argument("--slack", type=float, default=1e-3)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()

    import coal
    import pinocchio as pin

    model, cmodel = pin.buildModelsFromUrdf(
        a.urdf, a.package_dir, geometry_types=pin.GeometryType.COLLISION
    )
    data = model.createData()
    cdata = pin.GeometryData(cmodel)
    # each collision object as its convex hull (in its own frame)
    hulls = []
    for g in cmodel.geometryObjects:
        geom = g.geometry
        if isinstance(geom, coal.BVHModelBase):
            geom.buildConvexHull(True, "Qt")
            geom = geom.convex
        link = model.frames[g.parentFrame].name
        hulls.append((link, geom))
    names = [model.names[i] for i in range(1, model.njoints)]
    arm = [i for i, n in enumerate(names) if "finger" not in n]

    total = {"grasps": 0, "pg_free": 0, "misses": 0, "mesh_free": 0, "false_alarms": 0,
             "deepest_miss": 0.0}
    rows = []
    for path in a.reports:
        with open(path) as f:
            rep = json.load(f)
        wfb = np.array(rep["robot"]["world_from_base"], dtype=float)
        base = pin.SE3(wfb[:3, :3], wfb[:3, 3])
        allowed = {(c["obstacle"], l) for c in rep.get("allowed_contacts", []) for l in c["links"]}
        # pieces decomposed from a mesh are replayed as that exact (concave) mesh
        exact = {}
        for m in rep.get("mesh_sources", []):
            exact[m["file"] + repr(m["world_from_mesh"])] = m
        replaced = {p for m in exact.values() for p in m["pieces"]}
        obstacles = []
        for o in rep["obstacles"]:
            if o["name"] in replaced:
                continue
            verts = polytope_vertices(o["planes"], wfb[:3, 3])
            group = o.get("group", o["name"])
            obstacles.append(((o["name"], group), convex_of(verts) if len(verts) >= 4 else None, False))
        for m in exact.values():
            group = m["pieces"][0].split("#")[0] if m["pieces"] else m["file"]
            obstacles.append(((group, group.split("/")[0]), mesh_bvh(m), True))
        carried = rep.get("object")
        object_geom = object_geometry(carried) if carried else None
        if carried:
            # the object against the obstacles: postgrasp warns when it touches one
            deepest = np.inf
            for w in carried["world_from_object"]:
                w = np.array(w, dtype=float)
                to = coal.Transform3s(w[:3, :3], w[:3, 3])
                for _, conv, _ in obstacles:
                    if conv is not None:
                        deepest = min(deepest, signed_distance(object_geom, to, conv, coal.Transform3s()))
            warned = any(x.startswith("carried object") for x in rep.get("warnings", []))
            total["object_scenes"] = total.get("object_scenes", 0) + 1
            if (deepest < -a.slack and not warned) or (deepest > a.slack and warned):
                total["object_warning_disagreements"] = total.get("object_warning_disagreements", 0) + 1
        for g in rep["grasps"]:
            if not g["feasible"]:
                continue
            total["grasps"] += 1
            dmin = np.inf
            for step, q7 in enumerate(g["joints"]):
                q = pin.neutral(model)
                for k, i in enumerate(arm):
                    j = model.joints[i + 1]
                    if j.nq == 2:
                        # a continuous joint: (cos, sin) in Pinocchio's configuration
                        q[j.idx_q], q[j.idx_q + 1] = np.cos(q7[k]), np.sin(q7[k])
                    else:
                        q[j.idx_q] = q7[k]
                pin.forwardKinematics(model, data, q)
                pin.updateGeometryPlacements(model, data, cmodel, cdata)
                for (link, geom), placement in zip(hulls, cdata.oMg):
                    world = base * placement
                    for (name, group), conv, is_mesh in obstacles:
                        if conv is None or (name, link) in allowed or (group, link) in allowed:
                            continue
                        tf = coal.Transform3s(world.rotation, world.translation)
                        if is_mesh:
                            # a mesh: contact depth when they touch (coal's distance is 0 then)
                            creq = coal.CollisionRequest()
                            creq.enable_contact = True
                            cres = coal.CollisionResult()
                            if coal.collide(geom, tf, conv, coal.Transform3s(), creq, cres):
                                depth = max((c.penetration_depth for c in cres.getContacts()), default=0.0)
                                dmin = min(dmin, -abs(depth) if depth else -1e-9)
                                continue
                        req = coal.DistanceRequest()
                        res = coal.DistanceResult()
                        d = coal.distance(geom, tf, conv, coal.Transform3s(), req, res)
                        dmin = min(dmin, d)
                # the arm against itself: the pairs postgrasp checks, hull against hull
                placed = {}
                for (link, geom), placement in zip(hulls, cdata.oMg):
                    world = base * placement
                    placed.setdefault(link, []).append(
                        (geom, coal.Transform3s(world.rotation, world.translation)))
                for la, lb in rep.get("self_pairs", []):
                    for ga, ta in placed.get(la, []):
                        for gb, tb in placed.get(lb, []):
                            dmin = min(dmin, signed_distance(ga, ta, gb, tb))
                # the carried object against every link it names as checked
                if carried:
                    w = np.array(carried["world_from_object"][step], dtype=float)
                    to = coal.Transform3s(w[:3, :3], w[:3, 3])
                    for link in carried["checked"]:
                        for ga, ta in placed.get(link, []):
                            dmin = min(dmin, signed_distance(ga, ta, object_geom, to))
            pg_free = bool(g["collision_free"])
            if pg_free:
                total["pg_free"] += 1
                if dmin < -a.slack or (dmin <= 0.0 and a.slack == 0.0):
                    total["misses"] += 1
                    total["deepest_miss"] = max(total["deepest_miss"], -dmin)
            if dmin > a.slack:
                total["mesh_free"] += 1
                if not pg_free:
                    total["false_alarms"] += 1
            rows.append({"report": path, "grasp": g["name"], "postgrasp_free": pg_free,
                         "mesh_min_distance": dmin})
    if a.json:
        json.dump({"total": total, "grasps": rows}, sys.stdout, indent=1)
        print()
    else:
        print(f"{total['grasps']} feasible grasps; postgrasp free {total['pg_free']}, "
              f"of which collide on the meshes: {total['misses']} "
              f"(deepest {1e3 * total['deepest_miss']:.1f} mm); free on the meshes "
              f"{total['mesh_free']}, of which postgrasp rejects: {total['false_alarms']}")
        if "object_scenes" in total:
            print(f"carried object against the obstacles: {total['object_scenes']} scenes, postgrasp's "
                  f"warning disagrees with the meshes in {total.get('object_warning_disagreements', 0)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())

#!/usr/bin/env python3
"""Publish the grasps `postgrasp sweep --grasps-out FILE` wrote, as moveit_msgs/Grasp
messages on a topic (ROS 2, rclpy), best first.

    python3 examples/publish_grasps.py grasps.json [--topic /postgrasp/grasps]
    python3 examples/publish_grasps.py grasps.json --dry-run   # no ROS: check and print
"""
import argparse
import json
import math
import sys

FIELDS = ["id", "pre_grasp_posture", "grasp_posture", "grasp_pose", "grasp_quality",
          "pre_grasp_approach", "post_grasp_retreat", "max_contact_force",
          "allowed_touch_objects"]


def check(doc):
    """The document's grasps, each checked to hold every moveit_msgs/Grasp field."""
    if doc.get("format") != "moveit_msgs/Grasp":
        raise SystemExit("not a postgrasp --grasps-out file (format is not moveit_msgs/Grasp)")
    for k, g in enumerate(doc["grasps"]):
        missing = [f for f in FIELDS if f not in g]
        if missing:
            raise SystemExit(f"grasp {k}: missing {', '.join(missing)}")
        for key in ("pre_grasp_posture", "grasp_posture"):
            p = g[key]
            if any(len(pt["positions"]) != len(p["joint_names"]) for pt in p["points"]):
                raise SystemExit(f"grasp {k}: {key} has positions that do not match its joints")
        q = g["grasp_pose"]["pose"]["orientation"]
        n = math.sqrt(sum(q[a] ** 2 for a in "xyzw"))
        if abs(n - 1.0) > 1e-9:
            raise SystemExit(f"grasp {k}: orientation is not a unit quaternion ({n})")
    return doc["grasps"]


def posture(traj, d):
    """Fill a trajectory_msgs/JointTrajectory from its dict (ROS only)."""
    from trajectory_msgs.msg import JointTrajectoryPoint
    traj.joint_names = list(d["joint_names"])
    for p in d["points"]:
        pt = JointTrajectoryPoint()
        pt.positions = [float(v) for v in p["positions"]]
        pt.time_from_start.sec = int(p["time_from_start"]["sec"])
        pt.time_from_start.nanosec = int(p["time_from_start"]["nanosec"])
        traj.points.append(pt)


def fill(msg, d):
    """Set a ROS message's fields from a dict of the same layout, recursively."""
    for key, value in d.items():
        if isinstance(value, dict):
            fill(getattr(msg, key), value)
        else:
            setattr(msg, key, value)
    return msg


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("file")
    ap.add_argument("--topic", default="/postgrasp/grasps")
    ap.add_argument("--dry-run", action="store_true", help="check and print; no ROS")
    a = ap.parse_args()
    with open(a.file) as f:
        grasps = check(json.load(f))
    if a.dry_run:
        for g in grasps:
            p = g["grasp_pose"]["pose"]["position"]
            hand = g["grasp_posture"]
            closed = ", ".join(f"{n} {v:.4f}" for n, v in zip(hand["joint_names"], hand["points"][0]["positions"])) \
                if hand["points"] else "hand left to the planner"
            print(f"{g['id']}: {g['grasp_pose']['header']['frame_id']} "
                  f"({p['x']:.4f}, {p['y']:.4f}, {p['z']:.4f}) quality {g['grasp_quality']:.4f}; {closed}")
        print(f"{len(grasps)} grasps checked (dry run: nothing published)")
        return 0
    import rclpy  # noqa: E402  (ROS only when publishing)
    from moveit_msgs.msg import Grasp
    from rclpy.qos import DurabilityPolicy, QoSProfile
    rclpy.init()
    node = rclpy.create_node("postgrasp_grasps")
    qos = QoSProfile(depth=max(1, len(grasps)), durability=DurabilityPolicy.TRANSIENT_LOCAL)
    pub = node.create_publisher(Grasp, a.topic, qos)
    for g in grasps:
        msg = Grasp()
        for key in ("pre_grasp_posture", "grasp_posture"):  # empty: left to the planner
            posture(getattr(msg, key), g.pop(key))
        pub.publish(fill(msg, g))
    print(f"published {len(grasps)} grasps on {a.topic}")
    rclpy.spin_once(node, timeout_sec=1.0)
    node.destroy_node()
    rclpy.shutdown()
    return 0


if __name__ == "__main__":
    sys.exit(main())

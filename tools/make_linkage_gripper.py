#!/usr/bin/env python3
"""Writes assets/robots/linkage_2f/linkage_2f.urdf: a two-finger parallel-linkage
gripper modelled on the published figures of a Robotiq 2F-85 (85 mm stroke, 22 mm
wide pads, the finger joint turning 0 to 0.8 rad). Collision geometry is boxes written
here, not the maker's meshes.

Each finger is a four-bar parallelogram: an outer knuckle (turned by the driving
`finger_joint`) and an inner knuckle (a mimic of it) both carry the fingertip, whose
joint mimics the knuckle with multiplier -1, so that the pad keeps its orientation and
moves on an arc. The right finger's joints mimic the left one's.

Usage: tools/make_linkage_gripper.py [OUT.urdf]
"""
import math, pathlib, sys

ROOT = pathlib.Path(__file__).resolve().parent.parent
OUT = ROOT / "assets/robots/linkage_2f/linkage_2f.urdf"

STROKE = 0.085       # pad-to-pad opening at finger_joint = 0 (m)
CLOSED_AT = 0.8      # finger_joint at which the pads meet (rad)
KNUCKLE = 0.05715    # knuckle length, pivot to fingertip joint (m)
PIVOT = (0.0306, 0.061)       # outer knuckle pivot: x from the centre, z above the mount
INNER_PIVOT = (0.0127, 0.0693)  # inner knuckle pivot
PAD = (0.007, 0.022, 0.038)   # pad thickness (closing), width (across), length (approach)
PAD_LIFT = 0.004     # pad bottom above the fingertip joint (m)
PALM = (0.085, 0.075, 0.055)  # palm box, from the mount up (m)
TCP_Z = 0.13         # TCP above the mount, between the pads (m)

# the knuckle's open angle from the approach axis, so that the opening goes from
# STROKE at 0 to 0 at CLOSED_AT: L (sin b - sin(b - c)) = STROKE / 2
c = CLOSED_AT
BETA = 0.5 * c + math.acos(STROKE / 2 / (2 * KNUCKLE * math.sin(c / 2)))
INSET = PIVOT[0] + KNUCKLE * math.sin(BETA - c)  # pad face inside the fingertip joint


def box(xyz, size):
    return (f'    <collision><origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}"/>'
            f'<geometry><box size="{size[0]:.6f} {size[1]:.6f} {size[2]:.6f}"/></geometry></collision>\n')


def link(name, boxes=()):
    body = "".join(box(*b) for b in boxes)
    inertial = ('    <inertial><mass value="0.05"/><inertia ixx="1e-5" ixy="0" ixz="0" iyy="1e-5" '
                'iyz="0" izz="1e-5"/></inertial>\n')
    return f'  <link name="{name}">\n{inertial}{body}  </link>\n'


def joint(name, parent, child, xyz, pitch, axis, lower, upper, mimic=None):
    m = f'\n    <mimic joint="{mimic[0]}" multiplier="{mimic[1]}" offset="0"/>' if mimic else ""
    return (f'  <joint name="{name}" type="revolute">\n'
            f'    <parent link="{parent}"/><child link="{child}"/>\n'
            f'    <origin xyz="{xyz[0]:.6f} {xyz[1]:.6f} {xyz[2]:.6f}" rpy="0 {pitch:.9f} 0"/>\n'
            f'    <axis xyz="0 {axis} 0"/>\n'
            f'    <limit lower="{lower}" upper="{upper}" effort="60" velocity="2"/>{m}\n  </joint>\n')


def side(s, name):
    """One finger; s = +1 (left, +x) or -1 (right)."""
    k = 0.01  # knuckle bar thickness (m)
    knuckle = [((0, 0, KNUCKLE / 2), (k, PAD[1], KNUCKLE))]
    px = -s * (INSET - PAD[0] / 2)
    tip = [((px, 0, PAD_LIFT + PAD[2] / 2), PAD),
           ((-s * (INSET - PAD[0]) / 2, 0, 0), (INSET - PAD[0], PAD[1], 0.012))]
    drive = None if s > 0 else ("finger_joint", 1)
    outer = "finger_joint" if s > 0 else f"{name}_outer_knuckle_joint"
    out = link(f"{name}_outer_knuckle", knuckle)
    out += link(f"{name}_inner_knuckle", knuckle)
    out += link(f"{name}_inner_finger", tip)
    # left turns about -y, right about +y: both close for growing finger_joint
    out += joint(outer, "gripper_base", f"{name}_outer_knuckle", (s * PIVOT[0], 0, PIVOT[1]),
                 s * BETA, -s, 0, CLOSED_AT, drive)
    out += joint(f"{name}_inner_knuckle_joint", "gripper_base", f"{name}_inner_knuckle",
                 (s * INNER_PIVOT[0], 0, INNER_PIVOT[1]), s * BETA, -s, 0, CLOSED_AT, ("finger_joint", 1))
    out += joint(f"{name}_inner_finger_joint", f"{name}_outer_knuckle", f"{name}_inner_finger",
                 (0, 0, KNUCKLE), -s * BETA, -s, -CLOSED_AT, 0, ("finger_joint", -1))
    return out


def main():
    out = pathlib.Path(sys.argv[1]) if len(sys.argv) > 1 else OUT
    text = '<?xml version="1.0"?>\n'
    text += ("<!-- A 2F-85-like parallel-linkage gripper, written for postgrasp by "
             "tools/make_linkage_gripper.py (CC0-1.0). -->\n")
    text += '<robot name="linkage_2f">\n'
    text += link("gripper_base", [((0, 0, PALM[2] / 2), PALM)])
    text += link("gripper_tcp")
    text += ('  <joint name="gripper_tcp_joint" type="fixed">\n    <parent link="gripper_base"/>'
             f'<child link="gripper_tcp"/>\n    <origin xyz="0 0 {TCP_Z}" rpy="0 0 0"/>\n  </joint>\n')
    text += side(1, "left") + side(-1, "right")
    text += "</robot>\n"
    out.write_text(text)
    print(f"wrote {out}: knuckle open angle {BETA:.4f} rad, pad inset {INSET:.5f} m")


if __name__ == "__main__":
    main()

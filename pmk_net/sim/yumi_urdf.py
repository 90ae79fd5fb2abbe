"""Writes ``assets/yumi.urdf``: our own ABB YuMi (IRB 14000) from its public figures.

Primitive shapes only. Base frame: x forward, y left, z up (ROS). Each arm is a 7-axis chain
(shoulder yaw-pitch-roll, elbow pitch, wrist roll-pitch-roll) with the datasheet's axis ranges,
mounted pitched 45 degrees down so the axis-2 range covers the table; its tool point
``yumi_<side>_tcp`` lies between the fingertips, about 0.56 m (the datasheet reach) from the
shoulder when stretched. Fingers are prismatic, 0-25 mm each. The left wrist carries
``yumi_left_camera`` (optical frame along the tool axis, OpenCV convention).

Run ``python tools/make_assets.py`` after changing a figure here.
"""

from __future__ import annotations

import math
from pathlib import Path

__all__ = ["AXIS_LIMITS_DEG", "FINGER_TRAVEL", "urdf", "write"]

#: datasheet axis ranges, joints 1..7 (SCENARIO.md)
AXIS_LIMITS_DEG = [(-168.5, 168.5), (-143.5, 43.5), (-168.5, 168.5), (-123.5, 80.0),
                   (-290.0, 290.0), (-88.0, 138.0), (-229.0, 229.0)]
FINGER_TRAVEL = 0.025
UPPER, FORE, WRIST = 0.245, 0.225, 0.03
GRIPPER_BODY, FINGER_LEN = 0.04, 0.035
SHOULDER_Y, SHOULDER_Z = 0.17, 0.22
#: tool point: between the finger pads, 10 mm short of their tips
TCP = WRIST + GRIPPER_BODY + FINGER_LEN - 0.01
# (axis, offset from the previous joint along the arm's x)
_CHAIN = [("0 0 1", 0.0), ("0 1 0", 0.0), ("1 0 0", 0.0), ("0 1 0", UPPER),
          ("1 0 0", 0.0), ("0 1 0", FORE), ("1 0 0", 0.0)]
_LINKS = [(0.03, 0.0, 0.09), (0.03, 0.0, 0.09), (0.035, UPPER, 0.06), (0.03, 0.0, 0.07),
          (0.03, FORE, 0.055), (0.025, 0.0, 0.05), (0.02, WRIST, 0.04)]
_MASSES = [0.8, 0.8, 0.6, 0.5, 0.4, 0.3, 0.2]


def _inertial(mass: float, size: float = 0.05) -> str:
    i = mass * size * size / 6
    return (f'<inertial><mass value="{mass}"/><inertia ixx="{i:.6f}" iyy="{i:.6f}" izz="{i:.6f}" '
            f'ixy="0" ixz="0" iyz="0"/></inertial>')


def _cyl_x(radius: float, length: float, colour: str) -> str:
    """A cylinder along the link's x axis from 0 to ``length`` (a joint housing when length 0)."""
    if length <= 0:
        geo = f'<origin xyz="0 0 0" rpy="0 0 0"/><geometry><sphere radius="{radius}"/></geometry>'
    else:
        geo = (f'<origin xyz="{length / 2} 0 0" rpy="0 {math.pi / 2:.6f} 0"/>'
               f'<geometry><cylinder radius="{radius}" length="{length}"/></geometry>')
    return (f'<visual>{geo}<material name="{colour}"/></visual>'
            f'<collision>{geo}</collision>')


def _box(xyz: str, size: str, colour: str, collide: bool = True) -> str:
    geo = f'<origin xyz="{xyz}" rpy="0 0 0"/><geometry><box size="{size}"/></geometry>'
    col = f"<collision>{geo}</collision>" if collide else ""
    return f'<visual>{geo}<material name="{colour}"/></visual>{col}'


def _arm(side: str, y: float, yaw: float) -> list[str]:
    p = f"yumi_{side}"
    out = [f'<joint name="{p}_mount" type="fixed"><parent link="yumi_body"/><child link="{p}_base"/>'
           f'<origin xyz="0.05 {y} {SHOULDER_Z}" rpy="0 {math.pi / 4:.6f} {yaw}"/></joint>',
           f'<link name="{p}_base">{_inertial(0.1)}</link>']
    parent = f"{p}_base"
    for k, ((axis, offset), (lo, hi)) in enumerate(zip(_CHAIN, AXIS_LIMITS_DEG), start=1):
        radius, length, _ = _LINKS[k - 1]
        link = f"{p}_link_{k}"
        out.append(f'<joint name="{p}_joint_{k}" type="revolute"><parent link="{parent}"/>'
                   f'<child link="{link}"/><origin xyz="{offset} 0 0" rpy="0 0 0"/>'
                   f'<axis xyz="{axis}"/><limit lower="{math.radians(lo):.6f}" '
                   f'upper="{math.radians(hi):.6f}" effort="40" velocity="3.0"/>'
                   f'<dynamics damping="0.5"/></joint>')
        colour = "grey" if k % 2 else "white"
        out.append(f'<link name="{link}">{_inertial(_MASSES[k - 1])}{_cyl_x(radius, length, colour)}</link>')
        parent = link
    out += _gripper(p, parent)
    return out


def _gripper(p: str, parent: str) -> list[str]:
    x0 = WRIST
    out = [f'<joint name="{p}_gripper_joint" type="fixed"><parent link="{parent}"/>'
           f'<child link="{p}_gripper"/><origin xyz="{x0} 0 0" rpy="0 0 0"/></joint>',
           f'<link name="{p}_gripper">{_inertial(0.2)}'
           f'{_box(f"{GRIPPER_BODY / 2} 0 0", f"{GRIPPER_BODY} 0.07 0.03", "grey")}</link>']
    for finger, sign in (("l", 1), ("r", -1)):
        name = f"{p}_finger_{finger}"
        out.append(f'<joint name="{name}_joint" type="prismatic"><parent link="{p}_gripper"/>'
                   f'<child link="{name}"/><origin xyz="{GRIPPER_BODY} 0 0" rpy="0 0 0"/>'
                   f'<axis xyz="0 {sign} 0"/><limit lower="0" upper="{FINGER_TRAVEL}" effort="20" '
                   f'velocity="0.1"/><dynamics damping="1.0"/></joint>')
        # the pad's inner face is at y = 0 when closed: the opening is the sum of both travels
        out.append(f'<link name="{name}">{_inertial(0.02, 0.02)}'
                   f'{_box(f"{FINGER_LEN / 2} {sign * 0.004} 0", f"{FINGER_LEN} 0.008 0.032", "black")}'
                   f'</link>')
    out.append(f'<joint name="{p}_tcp_joint" type="fixed"><parent link="{p}_gripper"/>'
               f'<child link="{p}_tcp"/><origin xyz="{TCP - WRIST} 0 0" rpy="0 0 0"/></joint>'
               f'<link name="{p}_tcp">{_inertial(0.001, 0.01)}</link>')
    return out


def _camera() -> list[str]:
    # on the left wrist's last link, above the gripper, looking along the tool axis (x):
    # OpenCV optical frame z = link x, x = link -y, y = link -z
    return ['<joint name="yumi_left_camera_joint" type="fixed"><parent link="yumi_left_link_7"/>'
            '<child link="yumi_left_camera"/><origin xyz="0.02 0 0.04" '
            f'rpy="{-math.pi / 2:.6f} 0 {-math.pi / 2:.6f}"/></joint>',
            f'<link name="yumi_left_camera">{_inertial(0.05, 0.02)}'
            f'{_box("0 0 -0.01", "0.03 0.02 0.02", "black", collide=False)}</link>']


def urdf() -> str:
    head = ['<?xml version="1.0"?>', '<robot name="yumi">',
            '<material name="grey"><color rgba="0.55 0.55 0.58 1"/></material>',
            '<material name="white"><color rgba="0.92 0.92 0.92 1"/></material>',
            '<material name="black"><color rgba="0.1 0.1 0.1 1"/></material>',
            '<link name="yumi_body">' + _inertial(15.0, 0.3)
            + _box("-0.05 0 0.13", "0.2 0.3 0.26", "grey") + _box("-0.02 0 0.285", "0.14 0.16 0.05", "white")
            + "</link>"]
    body = _arm("right", -SHOULDER_Y, -0.35) + _arm("left", SHOULDER_Y, 0.35) + _camera()
    return "\n".join(head + body + ["</robot>", ""])


def write(path: Path | None = None) -> Path:
    path = path or Path(__file__).resolve().parent / "assets" / "yumi.urdf"
    path.write_text(urdf(), encoding="utf-8")
    return path

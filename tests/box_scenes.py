"""A layout of the shipped lab's furniture and fixed camera with one box and one drink in it,
as a scene file's text: for tests that generate where the box and the drink stand."""

from __future__ import annotations

import random

import numpy as np

from pmk_net.geometry import rotation_z

__all__ = ["CAMERA", "WALL", "BOX", "TABLE_TOP", "scene_text"]

CAMERA = {"position": (0.0, 0.37, 1.665), "look_at": (0.0, 0.38, 0.765), "width": 640,
          "height": 480, "fov": 45.0}
WALL, BOX, TABLE_TOP = 0.01, 0.30, 0.765


def scene_text(world: str, box: tuple[float, float, float], drink: tuple[str, float, float],
               drink_id: str = "drink01") -> str:
    """The shipped lab's furniture and cameras, a box at ``box`` (x, y, yaw) and a drink
    ``drink_id`` of class ``drink[0]`` at (u, v) in the box's frame, on its floor."""
    bx, by, byaw = box
    cls, u, v = drink
    dx, dy = np.array([bx, by]) + rotation_z(byaw)[:2, :2] @ [u, v]
    cam = CAMERA
    return f"""
[world]
name = "{world}"

[[object]]
id = "mainTable"
class = "MainTable"
tag = 6
position = [0.0, 0.3825, 0.0]

[[object]]
id = "box01"
class = "Box"
tag = 3
position = [{bx}, {by}, {TABLE_TOP}]
yaw = {byaw}

[[object]]
id = "{drink_id}"
class = "{cls}"
tag = 8
position = [{dx}, {dy}, {TABLE_TOP + WALL}]
yaw = {random.Random(int(1e6 * bx)).uniform(-3, 3)}

[[robot]]
id = "yumi"
class = "YuMi"
position = [0.0, 0.0, 0.765]
yaw = 1.5707963267948966

[[camera]]
id = "fixed-camera"
position = {list(cam["position"])}
look_at = {list(cam["look_at"])}
width = {cam["width"]}
height = {cam["height"]}
fov = {cam["fov"]}

[customer]
position = [2.0, 2.0, 0.0]
"""

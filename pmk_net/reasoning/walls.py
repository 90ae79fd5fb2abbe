"""An open box's own frame, from what PMK knows of it: the axis-aligned bound of its perceived
pose (pmk:aabb*, or the pose and size) and its yaw. Reasoning about a hand over a turned box's
walls happens there (reach.clear_of_walls): the bound of a box turned 14-22 degrees puts its
walls 3-4.5 cm further from what stands at its inner corner than they are.

>>> f = turn_about(0.0, 0.0, math.pi / 2)
>>> tuple(round(v, 6) + 0.0 for v in f(1.0, 0.0))
(0.0, 1.0)
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["box_frame", "turn_about"]


def box_frame(box: np.ndarray, yaw: float) -> tuple[np.ndarray, float]:
    """The open box whose axis-aligned bound is ``box`` and which is turned ``yaw``, in its own
    frame: (its box there, centred where the bound is, the angle (rad) that frame is turned by).
    A box turned by a multiple of a quarter is its bound; a turned one is smaller than its bound
    (seeds 2 and 6 after three pushes, 14-22 deg: the bound put the walls 3-4.5 cm further from the
    glass than they were, and PMK named both arms, whose fingers then met the wall's rim).

    >>> b, t = box_frame(np.array([-0.1923, -0.1923, 0.0, 0.1923, 0.1923, 0.15]), math.radians(20.0))
    >>> [round(float(v), 3) for v in b], round(math.degrees(t))
    ([-0.15, -0.15, 0.0, 0.15, 0.15, 0.15], 20)
    """
    t = (yaw + math.pi / 4) % (math.pi / 2) - math.pi / 4   # a box is symmetric under a quarter turn of its frame
    c, s_ = abs(math.cos(t)), abs(math.sin(t))
    ex, ey = float(box[3] - box[0]) / 2, float(box[4] - box[1]) / 2
    if abs(c * c - s_ * s_) < 1e-6:
        hx = hy = (ex + ey) / 2 / (c + s_)
    else:
        hx, hy = (c * ex - s_ * ey) / (c * c - s_ * s_), (c * ey - s_ * ex) / (c * c - s_ * s_)
    cx, cy = float(box[0] + box[3]) / 2, float(box[1] + box[4]) / 2
    return np.array([cx - hx, cy - hy, box[2], cx + hx, cy + hy, box[5]], dtype=float), t


def turn_about(cx: float, cy: float, t: float):
    """The map turning a point (x, y) by ``t`` (rad, anticlockwise) about (``cx``, ``cy``)."""
    c, s_ = math.cos(t), math.sin(t)
    return lambda x, y: (cx + c * (x - cx) - s_ * (y - cy), cy + s_ * (x - cx) + c * (y - cy))

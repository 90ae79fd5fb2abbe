"""Axis-aligned bounding boxes and the Table 1 relations on them, vectorised with numpy.

A box row is ``[min_x, min_y, min_z, max_x, max_y, max_z]`` in the world frame. Position is
the centre of the bottom face; yaw turns the footprint about z.

>>> import numpy as np
>>> table = boxes_from_pose([[0, 0, 0]], [0.0], [[1.0, 1.0, 0.7]], [False])
>>> cup = boxes_from_pose([[0.1, 0, 0.7]], [0.3], [[0.08, 0.08, 0.1]], [True])
>>> bool(relation_matrices(cup, table, Tolerances())["on"][0, 0])
True
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = ["Tolerances", "RELATIONS", "boxes_from_pose", "relation_matrices", "relation_pairs",
           "footprint_overlap"]

RELATIONS = ("on", "inside", "left", "right")


@dataclass(frozen=True)
class Tolerances:
    """Slack of the spatial rules, in metres.

    ``within``: how far a's x/y range may stick out of b's and still lie within it;
    ``contact``: how far a's bottom may be from b's top (on), or a's x extent may reach into
    b's (left/right), and still count as touching/separated; ``overlap``: how much two ranges
    must overlap to overlap (more than this, so that touching faces do not).
    """

    within: float = 0.01
    contact: float = 0.01
    overlap: float = 0.01


def _as(name: str, value, shape: tuple) -> np.ndarray:
    arr = np.asarray(value, dtype=float)
    if arr.shape[1:] != shape[1:] or (shape[0] >= 0 and arr.shape[0] != shape[0]):
        raise ValueError(f"expected {name} of shape {shape}, got {arr.shape}")
    return arr


def boxes_from_pose(position, yaw, size, round_, ) -> np.ndarray:
    """World AABBs of n objects: position (n, 3), yaw (n,), size (n, 3), round_ (n,) bool.

    A round object (a cylinder: width = depth = diameter) keeps its footprint under yaw.
    """
    pos = _as("position", position, (-1, 3))
    n = pos.shape[0]
    yaw = _as("yaw", yaw, (n,))
    size = _as("size", size, (n, 3))
    round_ = np.asarray(round_, dtype=bool).reshape(n)
    c, s = np.abs(np.cos(yaw)), np.abs(np.sin(yaw))
    w, d = size[:, 0] / 2.0, size[:, 1] / 2.0
    hx = np.where(round_, w, c * w + s * d)
    hy = np.where(round_, d, s * w + c * d)
    out = np.empty((n, 6))
    out[:, 0], out[:, 3] = pos[:, 0] - hx, pos[:, 0] + hx
    out[:, 1], out[:, 4] = pos[:, 1] - hy, pos[:, 1] + hy
    out[:, 2], out[:, 5] = pos[:, 2], pos[:, 2] + size[:, 2]
    return out


def _overlap(a: np.ndarray, b: np.ndarray, axis: int, tol: float) -> np.ndarray:
    amin, amax = a[:, axis][:, None], a[:, axis + 3][:, None]
    bmin, bmax = b[:, axis][None, :], b[:, axis + 3][None, :]
    return (amin < bmax - tol) & (bmin < amax - tol)


def _within(a: np.ndarray, b: np.ndarray, axis: int, tol: float) -> np.ndarray:
    return ((a[:, axis][:, None] >= b[:, axis][None, :] - tol)
            & (a[:, axis + 3][:, None] <= b[:, axis + 3][None, :] + tol))


def relation_matrices(a, b, tol: Tolerances, same: np.ndarray | None = None) -> dict:
    """Boolean (len(a), len(b)) matrices ``on``, ``inside``, ``left``, ``right``: a REL b.

    ``same[i, j]`` marks pairs that are one object (never related to itself).
    """
    a, b = _as("boxes a", a, (-1, 6)), _as("boxes b", b, (-1, 6))
    within_xy = _within(a, b, 0, tol.within) & _within(a, b, 1, tol.within)
    contiguous_z = np.abs(a[:, 2][:, None] - b[:, 5][None, :]) <= tol.contact
    over_y, over_z = _overlap(a, b, 1, tol.overlap), _overlap(a, b, 2, tol.overlap)
    right = (a[:, 0][:, None] >= b[:, 3][None, :] - tol.contact) & over_y & over_z
    left = (a[:, 3][:, None] <= b[:, 0][None, :] + tol.contact) & over_y & over_z
    out = {"on": within_xy & contiguous_z, "inside": within_xy & over_z,
           "left": left, "right": right}
    if same is not None:
        for m in out.values():
            m &= ~same
    return out


def _meeting(a: np.ndarray, b: np.ndarray, slack: float, same, block: int = 1 << 22):
    """Index pairs whose y ranges meet (within ``slack``), a block of rows at a time so that
    memory stays bounded however many objects there are."""
    rows = max(1, block // max(1, len(b)))
    out_i, out_j = [], []
    for start in range(0, len(a), rows):
        sl = slice(start, start + rows)
        meet = ((a[sl, 1][:, None] <= b[:, 4][None, :] + slack)
                & (b[:, 1][None, :] <= a[sl, 4][:, None] + slack))
        if same is not None:
            meet &= ~same[sl]
        i, j = np.nonzero(meet)
        out_i.append(i + start)
        out_j.append(j)
    if not out_i:
        return np.empty(0, dtype=np.intp), np.empty(0, dtype=np.intp)
    return np.concatenate(out_i), np.concatenate(out_j)


def relation_pairs(a, b, tol: Tolerances, same: np.ndarray | None = None) -> dict:
    """The same relations as :func:`relation_matrices`, as index pairs ``(i, j)`` per relation.

    Every relation needs the y ranges to meet (within ``tol.within``), so only the pairs that
    pass that one (n × m) test are looked at further: much less work in a spread-out scene.

    >>> boxes = np.array([[0, 0, 0, 1, 1, 1], [0, 0, 1, 1, 1, 2.0]])
    >>> i, j = relation_pairs(boxes, boxes, Tolerances(), np.eye(2, dtype=bool))["on"]
    >>> i.tolist(), j.tolist()
    ([1], [0])
    """
    a, b = _as("boxes a", a, (-1, 6)), _as("boxes b", b, (-1, 6))
    ii, jj = _meeting(a, b, tol.within, same)
    A, B = a[ii], b[jj]
    within = ((A[:, 0] >= B[:, 0] - tol.within) & (A[:, 3] <= B[:, 3] + tol.within)
              & (A[:, 1] >= B[:, 1] - tol.within) & (A[:, 4] <= B[:, 4] + tol.within))
    over_y = (A[:, 1] < B[:, 4] - tol.overlap) & (B[:, 1] < A[:, 4] - tol.overlap)
    over_z = (A[:, 2] < B[:, 5] - tol.overlap) & (B[:, 2] < A[:, 5] - tol.overlap)
    side = over_y & over_z
    masks = {"on": within & (np.abs(A[:, 2] - B[:, 5]) <= tol.contact),
             "inside": within & over_z,
             "left": side & (A[:, 3] <= B[:, 0] + tol.contact),
             "right": side & (A[:, 0] >= B[:, 3] - tol.contact)}
    return {rel: (ii[m], jj[m]) for rel, m in masks.items()}


def footprint_overlap(a, rect) -> np.ndarray:
    """Area of overlap of each box's x/y footprint with rect ``[min_x, min_y, max_x, max_y]``."""
    a = _as("boxes", a, (-1, 6))
    dx = np.minimum(a[:, 3], rect[2]) - np.maximum(a[:, 0], rect[0])
    dy = np.minimum(a[:, 4], rect[3]) - np.maximum(a[:, 1], rect[1])
    return np.clip(dx, 0, None) * np.clip(dy, 0, None)

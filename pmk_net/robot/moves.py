"""The moves an executor asks of the world around a step's own action, built from the hand's own
state (its tool point and rotation, as the robot senses them): pure records of
``pmk_net.wire.actions``, tried in the order given. The world's free moves and its joint-space
"home" avoid no obstacle, so these keep the hand's orientation and travel high.

>>> rot = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]]
>>> [m.position for m in to_rest("right", [0.3, 0.1, 0.9], [0.2, -0.2, 1.0], rot)]
[(0.3, 0.1, 1.15), (0.2, -0.2, 1.15)]
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import Sequence

from pmk_net.wire.actions import Grasp, Move

__all__ = ["keeping", "to_rest", "raised", "retracted", "clear_height", "carries", "tucks", "presentations", "turned_grasps"]

Rotation = Sequence[Sequence[float]]


def keeping(rot: Rotation) -> dict[str, tuple[float, ...]]:
    """A move's ``approach`` and ``closing`` that keep the hand as ``rot`` (its tool rotation) has it."""
    return {"approach": tuple(r[0] for r in rot), "closing": tuple(r[1] for r in rot)}


def to_rest(name: str | None, here: Sequence[float], rest: Sequence[float], rot: Rotation) -> list[Move]:
    """Up from ``here``, then over to above ``rest`` (where the tool rested at the start)."""
    high = max(here[2], rest[2]) + 0.15
    return [Move(arm=name, position=p, **keeping(rot)) for p in ([here[0], here[1], high], [rest[0], rest[1], high])]


def raised(name: str | None, here: Sequence[float], rot: Rotation, by: float = 0.15) -> Move:
    return Move(arm=name, position=[here[0], here[1], here[2] + by], **keeping(rot))


def retracted(name: str | None, here: Sequence[float], base: Sequence[float], rot: Rotation,
              by: float = 0.15, keep: float = 0.6) -> Move:
    """Up by ``by`` and drawn back toward the base ``(x, y, ...)``, to ``keep`` of the way out:
    the world's joint-space home from there sweeps nothing the hand just put down."""
    x, y = base[0] + keep * (here[0] - base[0]), base[1] + keep * (here[1] - base[1])
    return Move(arm=name, position=[x, y, here[2] + by], **keeping(rot))


def clear_height(start: Sequence[float], end: Sequence[float], boxes: Sequence[tuple[Sequence[float], Sequence[float]]],
                 hang: float, radius: float, margin: float = 0.03) -> float | None:
    """The lowest tool height at which an object held ``hang`` below the tool, ``radius`` round,
    travels in a straight line from ``start`` to ``end`` (x, y) over every box ``(lo, hi)`` whose
    footprint comes within ``radius + margin`` of that line: ``margin`` above the highest of
    them; None when none does.

    >>> clear_height((0.0, 0.0), (1.0, 0.0), [((0.4, 0.05, 0.0), (0.5, 0.15, 0.2)),   # beside the way
    ...                                        ((0.4, 0.5, 0.0), (0.5, 0.6, 0.9))], 0.08, 0.04)  # far off it
    0.31
    """
    (ax, ay), (bx, by) = start[:2], end[:2]
    top = None
    for lo, hi in boxes:
        # the segment's nearest approach to the box's footprint, by sampling it finely
        n = max(2, int(math.hypot(bx - ax, by - ay) / 0.005))
        near = min(math.hypot(max(lo[0] - x, 0.0, x - hi[0]), max(lo[1] - y, 0.0, y - hi[1]))
                   for x, y in ((ax + (bx - ax) * k / n, ay + (by - ay) * k / n) for k in range(n + 1)))
        if near <= radius + margin:
            top = hi[2] if top is None else max(top, hi[2])
    return None if top is None else round(top + hang + margin, 6)


def carries(name: str | None, tcp: Sequence[float], to: Sequence[float], rot: Rotation,
            clear: float | None = None) -> list[tuple[Move, Move]]:
    """Straight up and straight over to above ``to``, at the highest travel first: a detour via
    home swings a held object over the table. A hand already high above ``to`` (a carry that
    ran on after its agent died) may also travel at its own height. With ``clear`` (the lowest
    travel that passes over what stands along the way, :func:`clear_height`), the travels at or
    above it come first, ``clear`` itself when none is, then the others as before."""
    out = []
    highs = [max(to[2], tcp[2]) + lift for lift in (0.12, 0.08, 0.05)]
    if tcp[2] >= to[2] + 0.05:
        highs.append(tcp[2])
    if clear is not None:
        over = [h for h in highs if h >= clear]
        highs = (over or [clear]) + [h for h in highs if h < clear]
    for high in highs:  # the highest travel the arm reaches at both ends
        out.append((Move(arm=name, detour=False, position=[tcp[0], tcp[1], high], **keeping(rot)),
                    Move(arm=name, detour=False, position=[to[0], to[1], high], **keeping(rot))))
    return out


def tucks(name: str | None, base: Sequence[float], tcp: Sequence[float], rot: Rotation) -> list[Move]:
    """A held object drawn in close above the base ``(x, y, yaw)``, a little higher than it is."""
    x, y, yaw = base
    return [Move(arm=name, position=[x + reach * math.cos(yaw), y + reach * math.sin(yaw), tcp[2] + 0.08],
                 **keeping(rot)) for reach in (0.35, 0.45)]


def presentations(name: str | None, base: Sequence[float], rot: Rotation) -> list[Move]:
    """A drink held out in front of the base, high enough for the head to see its tag (a
    sagging arm carries it below the head's tilt range)."""
    x, y, yaw = base
    return [Move(arm=name, position=[x + reach * math.cos(yaw), y + reach * math.sin(yaw), z], **keeping(rot))
            for reach, z in ((0.5, 0.85), (0.45, 0.8), (0.55, 0.85), (0.5, 0.75))]


def turned_grasps(action: Grasp, base: Sequence[float], at: Sequence[float]) -> list[Grasp]:
    """``action`` from other headings around the line from the base to the object at ``at``:
    a lateral grasp's approach, a top grasp's closing."""
    ahead = math.atan2(at[1] - base[1], at[0] - base[0])
    out = []
    for turn in (0, 30, -30, 60, -60):
        h = ahead + math.radians(turn)
        out.append(replace(action, approach=(math.cos(h), math.sin(h), 0.0)) if action.mode == "lateral" else
                   replace(action, closing=(-math.sin(h), math.cos(h), 0.0)))
    return out

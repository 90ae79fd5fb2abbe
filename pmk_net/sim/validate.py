"""Physical sanity of a scene's poses: nothing floats, nothing intersects. Pure.

An object must rest on the floor (z = 0), on the top of another object under its centre, or on
the floor of an open box around it; two objects may overlap only when one stands in an open
box's cavity. What this pure check cannot see (a robot's arm at its home pose, an object tipping
over its support's edge) :class:`pmk_net.sim.world.World` checks when it is built.

>>> from types import SimpleNamespace as O
>>> table = O(id="t", shape="box", wall=0.01, position=(0, 0, 0), size=(1, 1, 0.7),
...           aabb=lambda: ((-.5, -.5, 0), (.5, .5, .7)))
>>> cup = O(id="c", shape="cylinder", wall=0.01, position=(0, 0, 0.7), size=(.1, .1, .1),
...         aabb=lambda: ((-.05, -.05, .7), (.05, .05, .8)))
>>> check_poses("x.toml", [table, cup])
"""

from __future__ import annotations

from typing import Any, Sequence

from pmk_net.errors import SceneError

__all__ = ["check_poses", "entry_name", "TOLERANCE"]

#: metres a bottom may sit off its support, or two objects may touch, without an error
TOLERANCE = 0.005


def entry_name(i: int, obj: Any) -> str:
    """How an error names the ``i``-th ``[[object]]`` entry of a scene file."""
    return f"object[{i}] ({obj.id!r})"


_entry = entry_name


def _inside_cavity(a: Any, box: Any) -> bool:
    """``a`` stands within the walls of open box ``box``, on or above its floor."""
    (lo, hi), (alo, ahi) = box.aabb(), a.aabb()
    t = box.wall - TOLERANCE
    return (box.shape == "openBox" and alo[0] >= lo[0] + t and ahi[0] <= hi[0] - t
            and alo[1] >= lo[1] + t and ahi[1] <= hi[1] - t and alo[2] >= lo[2] + box.wall - TOLERANCE)


def _supports(b: Any, a: Any) -> bool:
    (lo, hi) = b.aabb()
    x, y, z = a.position
    if not (lo[0] <= x <= hi[0] and lo[1] <= y <= hi[1]):
        return False
    if b.shape == "openBox":
        return _inside_cavity(a, b) and abs(z - (lo[2] + b.wall)) <= TOLERANCE
    return abs(z - hi[2]) <= TOLERANCE


def _overlap(a: Any, b: Any) -> float:
    """Depth of interpenetration of two AABBs (<= 0 when they are apart or touch)."""
    (alo, ahi), (blo, bhi) = a.aabb(), b.aabb()
    return min(min(ahi[k], bhi[k]) - max(alo[k], blo[k]) for k in range(3))


def _clash(file: str, objects: Sequence[Any], i: int, j: int, depth: float) -> SceneError:
    """The error for entries ``i`` and ``j`` intersecting: it names the one that can move (a
    fixed table stays where it is), else the later entry, and says how to stand it clear."""
    a, b = objects[i], objects[j]
    fixed_a, fixed_b = getattr(a, "static", False), getattr(b, "static", False)
    if fixed_a == fixed_b or (fixed_a and not fixed_b):
        i, j, a, b = j, i, b, a
    (alo, ahi), (blo, bhi) = a.aabb(), b.aabb()
    rise = bhi[2] - alo[2]
    if b.shape == "openBox":
        how = (f"inside {b.id!r} it must stand within the walls, on the floor at z = "
               f"{blo[2] + b.wall:.3f}; else {depth:.3f} m or more clear of it")
    elif blo[2] <= alo[2] < bhi[2]:
        how = (f"its bottom at z = {alo[2]:.3f} is {rise:.3f} m below the top of {b.id!r} "
               f"(z = {bhi[2]:.3f}): stand it there, or clear of it in x/y")
    else:
        how = f"move it {depth:.3f} m or more clear of {b.id!r}"
    return SceneError(file, _entry(i, a), f"a pose clear of {b.id!r} ({_entry(j, b)}), but the two "
                      f"intersect {depth:.3f} m deep: {how}")


def check_poses(file: str, objects: Sequence[Any]) -> None:
    """Raise :class:`SceneError` for the first object that floats or intersects another."""
    for i, a in enumerate(objects):
        if a.position[2] < -TOLERANCE:
            raise SceneError(file, _entry(i, a), f"a pose above the floor, got z = {a.position[2]:.3f}")
        for j in range(i + 1, len(objects)):
            b = objects[j]
            depth = _overlap(a, b)
            if depth > TOLERANCE and not (_inside_cavity(a, b) or _inside_cavity(b, a)):
                raise _clash(file, objects, i, j, depth)
    for i, a in enumerate(objects):
        if abs(a.position[2]) <= TOLERANCE:
            continue
        if not any(_supports(b, a) for b in objects if b is not a):
            raise SceneError(file, _entry(i, a), f"a pose resting on the floor or on another object, but its "
                             f"bottom at z = {a.position[2]:.3f} stands on nothing (floating)")

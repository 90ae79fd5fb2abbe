"""From a plan step and what PMK knows to the world's action, and what perception must show after.

Pure geometry on perceived poses (``Pose``: bottom-face centre and world AABB, as perception
asserts them) and PMK answers (grasp parts, push regions, region centres); nothing here reads
the simulator. The world's actions are the records of ``pmk_net.wire.actions``.

>>> can = Pose(position=(0.0, 0.43, 0.89), lo=(-0.0275, 0.4025, 0.89), hi=(0.0275, 0.4575, 1.04))
>>> table = Pose(position=(0.0, 0.33, 0.765), lo=(-0.15, 0.1275, 0.765), hi=(0.15, 0.5325, 0.89))
>>> push = push_plan(can, table, region_centre=(0.0, 0.43), region_half=0.05, height=0.05)
>>> round(push.distance, 2), push.moved_out(0.0, 0.43, 0.05, can)
(0.09, True)
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Sequence

from rdflib import Literal, URIRef

from pmk_net.errors import BadArguments, MissingFact
from pmk_net.vocab import PMK, RDF, RDFS, individual, short
from pmk_net.wire import actions as act

__all__ = ["Pose", "Push", "push_plan", "push_plans", "grasp_part", "grasp_action", "place_action",
           "push_action", "station", "route", "PUSH_MARGIN", "unreached_facts", "NO_POSE"]

#: what the world's reason says when an arm has no pose for a grasp or a place (sim/actions.py)
NO_POSE = ("no grasp pose", "the place pose")

#: how far beyond the region's edge an obstacle is pushed (the detection error is ~mm)
PUSH_MARGIN = 0.015


@dataclass(frozen=True)
class Pose:
    position: tuple[float, float, float]
    lo: tuple[float, float, float]
    hi: tuple[float, float, float]
    yaw: float = 0.0

    @property
    def radius(self) -> float:
        return max(self.hi[0] - self.lo[0], self.hi[1] - self.lo[1]) / 2

    @property
    def top(self) -> float:
        return self.hi[2]


@dataclass(frozen=True)
class Push:
    contact: tuple[float, float, float]
    direction: tuple[float, float]
    distance: float

    def end(self, start: Pose) -> tuple[float, float]:
        return (start.position[0] + self.direction[0] * self.distance,
                start.position[1] + self.direction[1] * self.distance)

    def moved_out(self, cx: float, cy: float, half: float, start: Pose) -> bool:
        """Whether the pushed footprint ends clear of the square region at (cx, cy)."""
        x, y = self.end(start)
        r = start.radius
        return abs(x - cx) >= half + r - 1e-6 or abs(y - cy) >= half + r - 1e-6


def _directions(n: int = 8) -> list[tuple[float, float]]:
    return [(math.cos(2 * math.pi * k / n), math.sin(2 * math.pi * k / n)) for k in range(n)]


def push_plan(obj: Pose, surface: Pose, *, region_centre: Sequence[float], region_half: float,
              height: float, others: Sequence[Pose] = (), toward: Sequence[float] | None = None) -> Push:
    """The shortest push that takes ``obj`` out of the region and keeps it on ``surface``."""
    return push_plans(obj, surface, region_centre=region_centre, region_half=region_half,
                      height=height, others=others, toward=toward)[0]


def push_plans(obj: Pose, surface: Pose, *, region_centre: Sequence[float], region_half: float,
               height: float, others: Sequence[Pose] = (), toward: Sequence[float] | None = None,
               keep_clear: Sequence[tuple[Sequence[float], Sequence[float], float]] = ()) -> list[Push]:
    """Every push that takes ``obj`` out of the region and keeps it on ``surface``, best first.

    Candidate directions are the 8 compass ones; a push must leave the object's footprint on the
    surface and clear of ``others``. A push that leaves it within ``w`` of a way ``(a, b, w)`` of
    ``keep_clear`` (the next carry's, from the target to the region: the case scene's can pushed
    beside ST1 was met by the glass carried there) comes after those that do not. Then shorter
    first; ties prefer the direction nearest ``toward``.
    """
    found: list[tuple[bool, float, float, Push]] = []
    r = obj.radius
    for dx, dy in _directions():
        dist = _exit_distance(obj.position, (dx, dy), region_centre, region_half + r + PUSH_MARGIN)
        end = (obj.position[0] + dx * dist, obj.position[1] + dy * dist)
        if not (surface.lo[0] + r <= end[0] <= surface.hi[0] - r
                and surface.lo[1] + r <= end[1] <= surface.hi[1] - r):
            continue
        if any(_crosses(obj.position, end, r, o) for o in others):  # the whole sweep, not the end
            continue
        pref = 0.0 if toward is None else -(dx * (toward[0] - obj.position[0])
                                            + dy * (toward[1] - obj.position[1]))
        contact = (obj.position[0] - dx * r, obj.position[1] - dy * r, obj.position[2] + height)
        in_way = any(_to_segment(end, a, b) < r + w for a, b, w in keep_clear)
        found.append((in_way, round(dist, 4), round(pref, 6), Push(contact, (dx, dy), dist)))
    if not found:
        raise MissingFact("the obstacle", "push that clears the region and keeps it on its surface")
    return [p for *_, p in sorted(found, key=lambda c: c[:3])]


def _to_segment(p: Sequence[float], a: Sequence[float], b: Sequence[float]) -> float:
    """How far the point ``p`` (x, y) is from the segment ``a``–``b``."""
    ax, ay, bx, by = a[0], a[1], b[0], b[1]
    vx, vy = bx - ax, by - ay
    d2 = vx * vx + vy * vy
    t = 0.0 if d2 == 0.0 else max(0.0, min(1.0, ((p[0] - ax) * vx + (p[1] - ay) * vy) / d2))
    return math.hypot(p[0] - ax - t * vx, p[1] - ay - t * vy)


def _exit_distance(p: Sequence[float], d: tuple[float, float], c: Sequence[float], half: float) -> float:
    """Distance along d until the point p leaves the square of half-side ``half`` around c."""
    outs = []
    for axis in (0, 1):
        if abs(d[axis]) > 1e-9:
            edge = c[axis] + math.copysign(half, d[axis])
            outs.append(max(0.0, (edge - p[axis]) / d[axis]))
    return min(outs)


def _overlaps(xy: tuple[float, float], r: float, o: Pose) -> bool:
    return (o.lo[0] - r < xy[0] < o.hi[0] + r and o.lo[1] - r < xy[1] < o.hi[1] + r)


def grasp_part(constraints: dict, approach: str) -> dict:
    """The grasp part of an artifact (manipulation-constraints answer) for ``approach``."""
    for part in constraints.get("grasp_parts") or []:
        if approach in (part.get("approach") or []):
            return part
    raise MissingFact(str(constraints.get("artifact", "the artifact")), f"{approach} grasp part")


def grasp_action(arm: str | None, obj: Pose, part: dict, approach: str, lift: float = 0.12) -> act.Grasp:
    """A grasp of ``part`` (its height above the base, its width) of the perceived object."""
    h, w = part.get("height"), part.get("width")
    if h is None or w is None:
        raise MissingFact(str(part.get("part")), "graspHeight and graspWidth")
    x, y, z = obj.position
    if approach == "top":
        # the fingers close on the wall of the rim, on the side facing the arm's base
        z = obj.position[2] + h - min(0.02, h / 2)
    else:
        z = z + h
    return act.Grasp(arm=arm or None, mode=approach, position=(x, y, z), width=float(w), lift=lift)


def place_action(arm: str | None, centre: Sequence[float], surface_top: float, part: dict,
                 approach: str) -> act.Place:
    """Release the held object so that it stands at ``centre`` on the surface."""
    h = float(part.get("height") or 0.0)
    z = surface_top + (h - min(0.02, h / 2) if approach == "top" else h) + 0.006
    return act.Place(arm=arm or None, position=(float(centre[0]), float(centre[1]), z))


def push_action(arm: str | None, push: Push) -> act.Push:
    return act.Push(arm=arm or None, contact=push.contact, direction=push.direction,
                    distance=round(push.distance + 0.005, 4))


def station(target: Sequence[float], surface: Pose, *, reach: tuple[float, float],
            clearance: float, start: Sequence[float], obstacles: Sequence[Pose] = (),
            side_offset: float = 0.0, avoid: Sequence[Sequence[float]] = ()) -> tuple[float, float, float]:
    """A base pose ``(x, y, yaw)`` facing ``target`` from outside ``surface``, in arm's reach.

    ``reach`` is the (min, max) forward distance the arm handles; ``clearance`` the base's
    radius; ``side_offset`` where the arm sits left (+) or right (−) of the base's axis. Of the
    four sides of the surface, those free of ``obstacles`` and with a straight drive from
    ``start`` clear of them come first, then the nearest; a side within 5 cm of a pose in
    ``avoid`` (one from which the arm found no pose) only when no other is left.
    """
    if not reach[0] < reach[1]:
        raise BadArguments(f"reach must be (min, max) with min < max, got {reach}")
    want = (reach[0] + reach[1]) / 2
    found = []
    tx, ty = target[0], target[1]
    for axis, sign in ((0, -1), (0, 1), (1, -1), (1, 1)):
        edge = surface.lo[axis] if sign < 0 else surface.hi[axis]
        forward = max(abs(edge - (tx, ty)[axis]) + clearance, want)
        if forward > reach[1]:
            continue
        n = [0.0, 0.0]
        n[axis] = float(sign)
        yaw = math.atan2(-n[1], -n[0])
        # shift sideways so the target lies on the arm's side of the base
        side = (-math.sin(yaw), math.cos(yaw))
        bx = tx + n[0] * forward - side[0] * side_offset
        by = ty + n[1] * forward - side[1] * side_offset
        if any(_overlaps((bx, by), clearance, o) for o in (surface, *obstacles)):
            continue
        blocked = any(_crosses(start, (bx, by), clearance, o) for o in (surface, *obstacles))
        tried = any(math.hypot(bx - a[0], by - a[1]) < 0.05 for a in avoid)
        found.append((tried, blocked, math.hypot(bx - start[0], by - start[1]), (bx, by, yaw)))
    if not found:
        raise MissingFact("the surface", "side a mobile base can stand at within the arm's reach")
    return min(found)[3]


def _crosses(a: Sequence[float], b: Sequence[float], r: float, o: Pose, n: int = 40) -> bool:
    """Whether a base of radius ``r`` driving straight from a to b touches the box ``o``."""
    return any(_overlaps((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n), r, o)
               for k in range(n + 1))


def route(start: Sequence[float], goal: Sequence[float], clearance: float,
          obstacles: Sequence[Pose] = (), margin: float = 0.08) -> list[tuple[float, float]]:
    """Waypoints ``[..., goal]`` for a base of radius ``clearance`` from ``start`` to ``goal``
    that drive straight between them clear of ``obstacles`` (boxes seen from above): straight
    when that is clear, else the shortest way round by the corners of the boxes grown by
    ``clearance + margin``. A box that holds ``start`` or ``goal`` within ``clearance`` (a base
    already at its station) does not count for the legs leaving or reaching that point. No
    clear way at all: ``[goal]`` (the straight drive, which stops if it bumps).

    >>> table = Pose(position=(0.0, 0.0, 0.4), lo=(-0.5, -0.3, 0.0), hi=(0.5, 0.3, 0.8))
    >>> route((-1.0, 0.0), (1.0, 0.0), 0.3, [table])
    [(-0.88, -0.68), (0.88, -0.68), (1.0, 0.0)]
    >>> route((-1.0, 1.0), (1.0, 1.0), 0.3, [table])
    [(1.0, 1.0)]
    """
    s, g = (float(start[0]), float(start[1])), (float(goal[0]), float(goal[1]))
    grow = clearance + margin
    nodes = [s, g] + [(round(x, 4), round(y, 4)) for o in obstacles
                      for x in (o.lo[0] - grow, o.hi[0] + grow) for y in (o.lo[1] - grow, o.hi[1] + grow)
                      if not any(_overlaps((x, y), clearance, q) for q in obstacles)]

    def gap(p, o: Pose) -> float:
        return math.hypot(max(o.lo[0] - p[0], 0.0, p[0] - o.hi[0]), max(o.lo[1] - p[1], 0.0, p[1] - o.hi[1]))

    def clear(a, b) -> bool:   # sampled every centimetre
        n = max(2, int(math.dist(a, b) / 0.01))
        near = [o for o in obstacles if not any(gap(e, o) < clearance for e in (a, b) if e in (s, g))]
        return all(gap((a[0] + (b[0] - a[0]) * k / n, a[1] + (b[1] - a[1]) * k / n), o) > clearance
                   for o in near for k in range(n + 1))

    if clear(s, g):
        return [g]
    best, prev, todo = {0: 0.0}, {}, {0}
    while todo:
        i = min(todo, key=best.__getitem__)
        todo.discard(i)
        if i == 1:
            break
        for j in range(1, len(nodes)):
            d = best[i] + math.dist(nodes[i], nodes[j])
            if j != i and d < best.get(j, math.inf) and clear(nodes[i], nodes[j]):
                best[j], prev[j] = d, i
                todo.add(j)
    if 1 not in prev:
        return [g]
    out, k = [], 1
    while k != 0:
        out.append(nodes[k])
        k = prev[k]
    return out[::-1]


def unreached_facts(world: str, arm: str, kind: str, point: Sequence[float], why: str) -> list[tuple]:
    """The knowledge that ``arm`` found no ``kind`` pose at ``point`` (world frame) although PMK
    said it reaches: a ``pmk:UnreachedPose`` that overrules the arm's map near the point.

    >>> t = unreached_facts("lab", "https://w3id.org/pmk-net/ioclab#YuMi_LeftArm", "lateral",
    ...                     (-0.2091, 0.16, 0.854), "no grasp pose")
    >>> short(t[0][0]), len(t)
    ('unreached-YuMi_LeftArm-lateral--209_160_854', 7)
    """
    mm = "_".join(str(int(round(float(c) * 1000))) for c in point)
    node = URIRef(individual(world, f"unreached-{short(arm)}-{kind}-{mm}"))
    return [(node, RDF.type, PMK.UnreachedPose), (node, PMK.unreachedBy, URIRef(arm)),
            (node, PMK.reachKind, Literal(kind)),
            *[(node, p, Literal(round(float(c), 4))) for p, c in zip((PMK.pointX, PMK.pointY, PMK.pointZ), point)],
            (node, RDFS.comment, Literal(f"execution: {why}"))]

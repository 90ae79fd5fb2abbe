"""The two case-study scenes of SCENARIO.md as fact graphs, built from their geometry, and
the independent geometry the reasoning tests compare against (no test lives here).

Frames follow ontology/ioclab.ttl: world x to the YuMi's right, y away from it across the
mainTable, z up; the YuMi stands at the origin at yaw +pi/2 (its base x forward = world +y).
"""

from __future__ import annotations

import math
from pathlib import Path

from rdflib import Graph, Literal, URIRef

from pmk_net.reasoning import Context
from pmk_net.vocab import IOC, PMK, RDF, individual

WORLD = "ioclab"
ONTOLOGY_DIR = Path(__file__).resolve().parents[2] / "ontology"


def ontology() -> Graph:
    """The release (load_ontology), or its layers parsed one by one while one is missing."""
    try:
        from pmk_net.knowledge.ontology import load_ontology
        return load_ontology()
    except Exception:  # the release is still being written: read the layers that exist
        g = Graph()
        for name in ("ieee1872-stub.ttl", "pmk.ttl", "ioclab.ttl"):
            g.parse(ONTOLOGY_DIR / name, format="turtle")
        return g


ONTO = ontology()


def w(ident: str) -> URIRef:
    return URIRef(individual(WORLD, ident))


# Objects: id, class, position (centre of the bottom face), yaw
COMMON = [
    ("maintable01", "MainTable", (0.0, 0.415, 0.0), 0.0),
    ("box01", "Box", (0.295, 0.30, 0.765), 0.0),
    ("smalltable01", "SmallTable", (-0.01, 0.40, 0.765), 0.0),
    ("servingtable01", "ServingTable", (-0.70, 0.30, 0.0), 0.0),
]
# the YuMi is bolted on the mainTable (0.765 high), as in the shipped scenes
ROBOTS = [("yumi", "YuMi", (0.0, 0.0, 0.765), math.pi / 2), ("tiago", "TIAGo", (-1.30, 0.30, 0.0), 0.0)]
# the smallTable's drinks region is at its centre + (0, 0.10): (-0.01, 0.50); its top is 0.89
CASE1 = COMMON + [("wineglass01", "WineGlass", (0.295, 0.30, 0.775), 0.0),
                  ("can01", "Can", (-0.01, 0.50, 0.89), 0.3)]
CASE2 = COMMON + [("cup01", "Cup", (0.295, 0.30, 0.775), 0.7),
                  ("wineglass01", "WineGlass", (-0.01, 0.50, 0.89), 0.0)]


def facts_of(objects, robots=ROBOTS, extra=()) -> Graph:
    g = Graph()
    for ident, cls, (x, y, z), yaw in list(objects) + list(robots):
        s = w(ident)
        g.add((s, RDF.type, IOC[cls]))
        for p, v in ((PMK.positionX, x), (PMK.positionY, y), (PMK.positionZ, z), (PMK.yaw, yaw)):
            g.add((s, p, Literal(float(v))))
    for t in extra:
        g.add(t)
    return g


def context(objects=CASE1, robots=ROBOTS, extra=(), history=None) -> Context:
    return Context(WORLD, ONTO, facts_of(objects, robots, extra), history)


# ---------------------------------------------------------------- independent geometry

def num(x, p):
    """A value read with plain rdflib: the individual's class in the ontology states it."""
    v = ONTO.value(x, p)
    return None if v is None else float(v)


def size_of(cls: str) -> tuple[float, float, float, bool]:
    c = IOC[cls]
    diam = num(c, PMK.diameter)
    width = num(c, PMK.width) or diam
    depth = num(c, PMK.depth) or diam
    return width, depth, num(c, PMK.height), diam is not None


def box_of(cls: str, pos, yaw: float) -> tuple:
    """(min x, min y, min z, max x, max y, max z): corners of the footprint rotated by yaw."""
    wd, dp, h, round_ = size_of(cls)
    if round_:
        hx, hy = wd / 2, dp / 2
    else:
        corners = [(sx * wd / 2, sy * dp / 2) for sx in (-1, 1) for sy in (-1, 1)]
        rot = [(cx * math.cos(yaw) - cy * math.sin(yaw), cx * math.sin(yaw) + cy * math.cos(yaw))
               for cx, cy in corners]
        hx, hy = max(abs(r[0]) for r in rot), max(abs(r[1]) for r in rot)
    return (pos[0] - hx, pos[1] - hy, pos[2], pos[0] + hx, pos[1] + hy, pos[2] + h)


def base_frame(robot_pose, point) -> tuple[float, float]:
    (rx, ry, _), yaw = robot_pose
    dx, dy = point[0] - rx, point[1] - ry
    return dx * math.cos(-yaw) - dy * math.sin(-yaw), dx * math.sin(-yaw) + dy * math.cos(-yaw)


def arm_reaches(arm: URIRef, robot_pose, point) -> bool:
    """Figure 11 from the ontology's numbers: a workspace region holds it and it is in reach."""
    bx, by = base_frame(robot_pose, point)
    mx, my = num(arm, PMK.mountX) or 0.0, num(arm, PMK.mountY) or 0.0
    if math.hypot(bx - mx, by - my) > num(arm, PMK.reach):
        return False
    for region in ONTO.objects(arm, PMK.hasWorkspaceRegion):
        if (num(region, PMK.minX) <= bx <= num(region, PMK.maxX)
                and num(region, PMK.minY) <= by <= num(region, PMK.maxY)):
            return True
    return False


def map_reaches(arm: URIRef, robot_pose, point, kind: str) -> bool:
    """The arm's reachability map read plainly (numpy, not pmk_net): the point in the base
    frame, the grid's eight corners around it weighted trilinearly, at least half reached."""
    import json

    import numpy as np

    side = str(ONTO.value(arm, PMK.armSide))
    with np.load(ONTOLOGY_DIR / str(ONTO.value(arm, PMK.reachabilityMap))) as data:
        about = json.loads(str(data["about"]))
        shape = tuple(about["grid"]["shape"])
        grid = np.unpackbits(data[f"{side}/{kind}"])[: int(np.prod(shape))].reshape(shape)
    bx, by = base_frame(robot_pose, point)
    b = (bx, by, point[2] - robot_pose[0][2])
    origin, step = about["grid"]["origin"][side], about["grid"]["step"]
    f = [(b[a] - origin[a]) / step[a] for a in range(3)]
    if any(v < 0 or v > shape[a] - 1 for a, v in enumerate(f)):
        return False
    total = 0.0
    for corner in np.ndindex(2, 2, 2):
        idx, weight = [], 1.0
        for a in range(3):
            i = min(int(f[a]), shape[a] - 2) + corner[a]
            t = f[a] - min(int(f[a]), shape[a] - 2)
            weight *= t if corner[a] else 1 - t
            idx.append(i)
        total += weight * grid[tuple(idx)]
    return total >= 0.5


def region_centre(surface_cls: str, pos, yaw: float, region: URIRef) -> tuple[float, float, float]:
    ox, oy = num(region, PMK.offsetX) or 0.0, num(region, PMK.offsetY) or 0.0
    top = pos[2] + size_of(surface_cls)[2]
    return (pos[0] + ox * math.cos(yaw) - oy * math.sin(yaw),
            pos[1] + ox * math.sin(yaw) + oy * math.cos(yaw), top)


def robot_pose(ident: str):
    (_, _, pos, yaw), = [r for r in ROBOTS if r[0] == ident]
    return pos, yaw

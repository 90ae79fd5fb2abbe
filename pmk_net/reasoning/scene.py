"""The located things of a world as numpy arrays: one AABB per artifact with a pose.

Reads the facts in bulk (one pass per property) so that 1000 objects cost milliseconds;
class-level sizes are resolved once per set of asserted classes.

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import PMK, RDF
>>> g, x = Graph(), URIRef("https://w3id.org/pmk-net/world/w/crate1")
>>> for p, v in [(PMK.positionX, 1.0), (PMK.positionY, 0.0), (PMK.positionZ, 0.5),
...              (PMK.width, 0.2), (PMK.depth, 0.4), (PMK.height, 0.1)]:
...     _ = g.add((x, p, Literal(v)))
>>> locate(Kb(g, Graph())).boxes.round(2).tolist()
[[0.9, -0.2, 0.5, 1.1, 0.2, 0.6]]
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
from rdflib import Literal, URIRef

from pmk_net.reasoning.geometry import boxes_from_pose
from pmk_net.reasoning.kb import Kb, to_float
from pmk_net.vocab import PMK, RDF, short

__all__ = ["Located", "locate", "size_of", "AABB_PROPS", "POSE_PROPS"]

POSE_PROPS = (PMK.positionX, PMK.positionY, PMK.positionZ)
AABB_PROPS = (PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ, PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ)
SIZE_PROPS = (PMK.width, PMK.depth, PMK.height, PMK.diameter)
_NOT_LOCATED_CLASSES = (PMK.Actor, PMK.Robot, PMK.RobotComponent, PMK.Sensor,
                        PMK.MeasuringDevice, PMK.Region)


@dataclass
class Located:
    """Artifacts with a box: ``iris[i]`` has ``boxes[i]``, computed from ``how[i]``."""

    iris: list[URIRef] = field(default_factory=list)
    boxes: np.ndarray = field(default_factory=lambda: np.empty((0, 6)))
    how: list[str] = field(default_factory=list)
    skipped: dict[URIRef, str] = field(default_factory=dict)

    def index(self) -> dict[URIRef, int]:
        return {iri: i for i, iri in enumerate(self.iris)}


def _column(kb: Kb, prop: URIRef) -> dict:
    out = {}
    for s, _, o in kb.facts.triples((None, prop, None)):
        if isinstance(o, Literal):
            out[s] = o
    return out


def _types_column(kb: Kb) -> dict:
    out: dict = {}
    for s, _, o in kb.facts.triples((None, RDF.type, None)):
        out.setdefault(s, []).append(str(o))
    return {s: tuple(sorted(v)) for s, v in out.items()}


def _class_sizes(kb: Kb, x: URIRef, cache: dict, key: tuple | None = None) -> tuple:
    key = key if key is not None else tuple(sorted(map(str, kb.types(x))))
    if key not in cache:
        cache[key] = tuple(to_float(kb.class_value(x, p)) for p in SIZE_PROPS)
    return cache[key]


def size_of(kb: Kb, x, own: list[dict], cache: dict,
             key: tuple | None = None) -> tuple[list[float], bool] | str:
    """``([width, depth, height], round)`` of ``x`` from its own values (``own``: one map
    individual -> value for each of SIZE_PROPS) or else its classes'; a sentence saying what is
    missing when neither states it (a cylinder's diameter stands for its width and depth)."""
    mine = [to_float(col.get(x)) for col in own]
    if any(v is None for v in mine):
        inherited = _class_sizes(kb, x, cache, key)
        mine = [m if m is not None else c for m, c in zip(mine, inherited)]
    w, d, h, diam = mine
    # a cylinder's footprint does not grow under yaw: width = depth = diameter (or unstated)
    round_ = diam is not None and w in (None, diam) and d in (None, diam)
    w = w if w is not None else diam
    d = d if d is not None else diam
    missing = [name for name, v in (("pmk:width", w), ("pmk:depth", d), ("pmk:height", h))
               if v is None]
    if missing:
        return ("no " + ", ".join(missing) + " (nor pmk:diameter) on it or its classes")
    return [w, d, h], round_


def _excluded(kb: Kb, x, cache: dict, key: tuple) -> bool:
    if key not in cache:
        cache[key] = any(kb.is_a(x, c) for c in _NOT_LOCATED_CLASSES)
    return cache[key]


def locate(kb: Kb, only: set | None = None) -> Located:
    """The boxes of every located artifact of the facts (or of those in ``only``)."""
    pose = [_column(kb, p) for p in POSE_PROPS]
    aabb = [_column(kb, p) for p in AABB_PROPS]
    yaw = _column(kb, PMK.yaw)
    own_size = [_column(kb, p) for p in SIZE_PROPS]
    subjects = set(pose[0]) | set(pose[1]) | set(pose[2]) | set().union(*map(set, aabb))
    if only is not None:
        subjects &= set(only)
    types = _types_column(kb)
    out, excl_cache, size_cache = Located(), {}, {}
    rows_pose, rows_yaw, rows_size, rows_round, pose_iris = [], [], [], [], []
    aabb_rows = []
    for x in sorted(subjects, key=str):
        key = types.get(x, ())
        if only is None and _excluded(kb, x, excl_cache, key):
            continue
        box = [to_float(col.get(x)) for col in aabb]
        if all(v is not None for v in box):
            aabb_rows.append((x, box))
            continue
        p = [to_float(col.get(x)) for col in pose]
        if any(v is None for v in p):
            names = [short(n) for n, v in zip(POSE_PROPS, p) if v is None]
            out.skipped[x] = "no pmk:" + ", pmk:".join(names) + " (and no complete pmk:aabb*)"
            continue
        size = size_of(kb, x, own_size, size_cache, key)
        if isinstance(size, str):
            out.skipped[x] = size
            continue
        pose_iris.append(x)
        rows_pose.append(p)
        rows_yaw.append(to_float(yaw.get(x)) or 0.0)
        rows_size.append(size[0])
        rows_round.append(size[1])
    boxes = [boxes_from_pose(np.array(rows_pose).reshape(-1, 3), np.array(rows_yaw),
                             np.array(rows_size).reshape(-1, 3), np.array(rows_round, bool))]
    if aabb_rows:
        boxes.append(np.array([b for _, b in aabb_rows]))
    out.iris = pose_iris + [x for x, _ in aabb_rows]
    out.how = ["pose"] * len(pose_iris) + ["aabb"] * len(aabb_rows)
    out.boxes = np.vstack(boxes) if out.iris else np.empty((0, 6))
    return out

"""What a replica believes, as things to draw: every located artifact (its box or cylinder at
its believed pose, who asserted it, when it was last seen), the placement regions (free or
occupied, by the reasoning's own rule), the spatial relations (the ``spatial`` predicate), the
robots' bases and the customer. Built only from knowledge: a replica's merged view and the
ontology, never the simulator.

    b = beliefs(replica, ontology)
    [t.name for t in b.things]      # ['box01', 'can01', 'mainTable', 'wineglass01', ...]
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

from rdflib import URIRef

from pmk_net.errors import PmkError
from pmk_net.reasoning import Context, answer
from pmk_net.reasoning.geometry import Tolerances
from pmk_net.reasoning.kb import Kb, to_float
from pmk_net.reasoning.regions import occupants, placed_regions
from pmk_net.reasoning.scene import POSE_PROPS, locate
from pmk_net.vocab import IOC, PMK, short

__all__ = ["Thing", "Region", "Relation", "Base", "Beliefs", "beliefs", "robots", "ROUND_SHAPES"]

#: shapes drawn as cylinders (pmk:shape of the class)
ROUND_SHAPES = ("cylinder", "stemmedGlass", "cup")


@dataclass(frozen=True)
class Thing:
    """A located artifact: ``centre`` of its box, ``size`` (x, y, z extents in its own frame,
    turned by ``yaw`` about z), ``writer`` the agent whose assertion of its position won."""

    iri: str
    name: str
    cls: str
    round: bool
    centre: tuple[float, float, float]
    size: tuple[float, float, float]
    yaw: float
    writer: str | None
    seen_ns: int | None
    held_by: str | None = None


@dataclass(frozen=True)
class Region:
    iri: str
    name: str
    surface: str
    centre: tuple[float, float, float]  # on the surface's top
    size: tuple[float, float]
    occupied_by: tuple[str, ...]

    @property
    def free(self) -> bool:
        return not self.occupied_by


@dataclass(frozen=True)
class Relation:
    subject: str
    relation: str
    object: str


@dataclass(frozen=True)
class Base:
    """A robot's base as it asserted it (pmk:positionX/Y/Z, pmk:yaw of itself)."""

    iri: str
    name: str
    position: tuple[float, float, float]
    yaw: float


@dataclass(frozen=True)
class Beliefs:
    things: tuple[Thing, ...] = ()
    regions: tuple[Region, ...] = ()
    relations: tuple[Relation, ...] = ()
    robots: tuple[Base, ...] = ()
    customer: tuple[float, float, float] | None = None
    problems: tuple[str, ...] = field(default=(), compare=False)

    def thing(self, name: str) -> Thing | None:
        return next((t for t in self.things if t.name == name), None)


def _writers_of(replica: Any, facts: Any) -> dict[URIRef, str]:
    """Subject -> the writer whose pmk:positionX is the merged view's (the sorting-first writer
    when several hold the same value, as the merged view breaks ties)."""
    winning = {s: o for s, _, o in facts.triples((None, PMK.positionX, None))}
    out: dict[URIRef, str] = {}
    for writer in sorted(replica.vv()):
        for s, p, o in replica.triples(writer):
            if p == PMK.positionX and winning.get(s) == o and s not in out:
                out[s] = writer
    return out


def _own_box(kb: Kb, s: URIRef) -> tuple[tuple[float, float, float], tuple[float, float, float], float, bool] | None:
    """(centre, size, yaw, round) from the believed pose and the class's size, or None."""
    pos = [kb.number(s, p) for p in POSE_PROPS]
    w, d, h, diam = (kb.number(s, p) for p in (PMK.width, PMK.depth, PMK.height, PMK.diameter))
    shape = kb.text(s, PMK.shape) or "box"
    round_ = shape in ROUND_SHAPES or (diam is not None and w is None)
    w, d = (w if w is not None else diam), (d if d is not None else diam)
    if any(v is None for v in pos) or None in (w, d, h):
        return None
    yaw = kb.number(s, PMK.yaw) or 0.0
    if round_:
        w = d = max(w, d)
    return (pos[0], pos[1], pos[2] + h / 2), (w, d, h), (0.0 if round_ else yaw), round_


def beliefs(replica: Any, ontology: Any, *, world: str | None = None) -> Beliefs:
    """The beliefs of ``replica`` (anything with ``merged.graph``, ``vv()`` and
    ``triples(writer)``, e.g. :class:`pmk_net.knowledge.replica.Replica`)."""
    facts = replica.merged.graph
    world = world or getattr(replica, "world", None)
    kb = Kb(facts, ontology, world)
    loc = locate(kb)
    writers = _writers_of(replica, facts)
    held = {o: short(g) for g, _, o in facts.triples((None, PMK.holds, None))}
    things = []
    for s, box in zip(loc.iris, loc.boxes.tolist()):
        own = _own_box(kb, s)
        if own is None:  # only an AABB: draw it as it is
            lo, hi = box[:3], box[3:]
            own = (tuple((a + b) / 2 for a, b in zip(lo, hi)), tuple(b - a for a, b in zip(lo, hi)), 0.0, False)
        seen = to_float(facts.value(s, PMK.lastSeenNs))
        cls = next(iter(kb.types(s)), None)
        things.append(Thing(iri=str(s), name=short(s), cls=short(cls) if cls is not None else "",
                            round=own[3], centre=own[0], size=own[1], yaw=own[2], writer=writers.get(s),
                            seen_ns=int(seen) if seen is not None else None, held_by=held.get(s)))
    problems: list[str] = []
    regions = []
    try:
        placed, _ = placed_regions(kb, loc)
        for pr in placed:
            b = pr.box
            regions.append(Region(iri=str(pr.region), name=pr.label or short(pr.region), surface=short(pr.surface),
                                  centre=((b[0] + b[3]) / 2, (b[1] + b[4]) / 2, float(b[2])),
                                  size=(float(b[3] - b[0]), float(b[4] - b[1])),
                                  occupied_by=tuple(short(o) for o in occupants(pr, loc, Tolerances()))))
    except PmkError as exc:
        problems.append(f"placement regions: {exc}")
    relations = []
    ctx = Context(world=world or "", ontology=ontology, facts=facts)
    try:
        for a in answer(ctx, "spatial", {}).answers:
            relations.append(Relation(short(a["subject"]), a["relation"], short(a["object"])))
    except PmkError as exc:
        problems.append(f"spatial: {exc}")
    return Beliefs(things=tuple(sorted(things, key=lambda t: t.name)), regions=tuple(regions),
                   relations=tuple(relations), robots=robots(kb), customer=_customer(kb),
                   problems=tuple(problems))


def robots(kb: Kb) -> tuple[Base, ...]:
    out = []
    for r in kb.instances(PMK.Robot):
        pos = [kb.number(r, p) for p in POSE_PROPS]
        if pos[0] is None or pos[1] is None:
            continue
        yaw = kb.number(r, PMK.yaw) or 0.0
        out.append(Base(str(r), short(r), (pos[0], pos[1], pos[2] or 0.0), yaw if math.isfinite(yaw) else 0.0))
    return tuple(out)


def _customer(kb: Kb) -> tuple[float, float, float] | None:
    for c in kb.instances(IOC.Customer):
        pos = [to_float(kb.facts.value(c, p)) for p in POSE_PROPS]
        if pos[0] is not None and pos[1] is not None:
            return pos[0], pos[1], pos[2] or 0.0
    return None

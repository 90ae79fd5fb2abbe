"""What a replica believes, as things to draw: every located artifact (its box or cylinder at
its believed pose, who asserted it, when it was last seen), the placement regions (free or
occupied, by the reasoning's own rule), the spatial relations (the ``spatial`` predicate), the
robots' bases, their arms' tool points and their cameras (where the robots stated them), and
the customer. Built only from knowledge: a replica's merged view and the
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

__all__ = ["Thing", "Region", "Relation", "Base", "Tool", "Eye", "Beliefs", "beliefs", "robots", "tools", "eyes",
           "ROUND_SHAPES", "TOOL_PROPS", "EYE_PROPS"]

#: an arm's tool pose as its robot states it (pmk_net/robot/stating.py): world frame
TOOL_PROPS = (PMK.toolX, PMK.toolY, PMK.toolZ, PMK.toolQX, PMK.toolQY, PMK.toolQZ, PMK.toolQW)
#: where a camera took its last frame (issue 12): optical centre, optical axis, image x axis
EYE_PROPS = (PMK.eyeX, PMK.eyeY, PMK.eyeZ, PMK.viewX, PMK.viewY, PMK.viewZ,
             PMK.imageRightX, PMK.imageRightY, PMK.imageRightZ)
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
class Tool:
    """An arm's tool point as its robot stated it: ``frame`` is its frame's name, ``robot`` the
    base it hangs from (None: the world; no robot with this arm stated its base)."""

    arm: str
    frame: str
    robot: str | None
    position: tuple[float, float, float]
    quat: tuple[float, float, float, float]  # x, y, z, w, world frame
    holds: str | None = None


@dataclass(frozen=True)
class Eye:
    """A camera where it took its last frame: ``R`` the camera's axes in the world (columns:
    image right, image down, optical axis, as OpenCV's camera frame), ``robot`` the base it is
    mounted under (None: the world)."""

    camera: str
    frame: str
    robot: str | None
    position: tuple[float, float, float]
    R: tuple[tuple[float, float, float], ...]


@dataclass(frozen=True)
class Beliefs:
    things: tuple[Thing, ...] = ()
    regions: tuple[Region, ...] = ()
    relations: tuple[Relation, ...] = ()
    robots: tuple[Base, ...] = ()
    tools: tuple[Tool, ...] = ()
    eyes: tuple[Eye, ...] = ()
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
                   relations=tuple(relations), robots=robots(kb), tools=tools(kb, problems), eyes=eyes(kb, problems),
                   customer=_customer(kb), problems=tuple(problems))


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


def _owner(kb: Kb, bases: dict[URIRef, str], part: Any) -> str | None:
    """The robot (by name) whose base a part hangs from: the robot is it, is of its class, or
    has it as an arm (by its class, as the ontology states arms)."""
    for r, name in bases.items():
        if part == r or part in kb.lineage(r) or part in kb.values(r, PMK.hasArm):
            return name
    return None


def _numbers(kb: Kb, s: Any, props: tuple, problems: list[str], what: str) -> list[float] | None:
    vals = [to_float(kb.facts.value(s, p)) for p in props]
    if all(v is None for v in vals):
        return None
    if any(v is None or not math.isfinite(v) for v in vals):
        problems.append(f"{what} of {short(s)}: expected {len(props)} finite numbers, got {vals}")
        return None
    return vals


def tools(kb: Kb, problems: list[str] | None = None) -> tuple[Tool, ...]:
    """Every arm's stated tool point (a malformed one is skipped and named in ``problems``)."""
    problems = [] if problems is None else problems
    bases = {URIRef(b.iri): b.name for b in robots(kb)}
    out = []
    for arm in sorted(set(kb.facts.subjects(PMK.toolX, None)), key=str):
        v = _numbers(kb, arm, TOOL_PROPS, problems, "tool point")
        if v is None:
            continue
        n = math.sqrt(sum(q * q for q in v[3:]))
        if not 0.5 < n < 1.5:
            problems.append(f"tool point of {short(arm)}: its quaternion's norm is {n:.3g}, not 1")
            continue
        robot = _owner(kb, bases, arm)
        gripper = kb.value(arm, PMK.hasGripper)
        held = kb.facts.value(gripper, PMK.holds) if gripper is not None else None
        out.append(Tool(arm=str(arm), frame=f"{robot}/{short(arm)}" if robot else short(arm), robot=robot,
                        position=(v[0], v[1], v[2]), quat=tuple(q / n for q in v[3:]),  # type: ignore[arg-type]
                        holds=short(held) if held is not None else None))
    return tuple(out)


def eyes(kb: Kb, problems: list[str] | None = None) -> tuple[Eye, ...]:
    """Every camera that stated where it took its last frame (pmk:eyeX/Y/Z, viewX/Y/Z,
    imageRightX/Y/Z); its axes made orthonormal (a malformed one is named in ``problems``)."""
    problems = [] if problems is None else problems
    bases = {URIRef(b.iri): b.name for b in robots(kb)}
    out = []
    for cam in sorted(set(kb.facts.subjects(PMK.eyeX, None)), key=str):
        v = _numbers(kb, cam, EYE_PROPS, problems, "camera pose")
        if v is None:
            continue
        z, x = v[3:6], v[6:9]
        nz = math.sqrt(sum(a * a for a in z))
        x = [a - sum(p * q for p, q in zip(x, z)) / (nz * nz or 1.0) * b for a, b in zip(x, z)]
        nx = math.sqrt(sum(a * a for a in x))
        if nz < 1e-6 or nx < 1e-6:
            problems.append(f"camera pose of {short(cam)}: its optical axis and image x axis are not two directions")
            continue
        z, x = [a / nz for a in z], [a / nx for a in x]
        y = [z[1] * x[2] - z[2] * x[1], z[2] * x[0] - z[0] * x[2], z[0] * x[1] - z[1] * x[0]]
        mount = kb.value(cam, PMK.mountedOn)
        robot = _owner(kb, bases, mount) if mount is not None else None
        out.append(Eye(camera=str(cam), frame=short(cam), robot=robot, position=(v[0], v[1], v[2]),
                       R=tuple((x[i], y[i], z[i]) for i in range(3))))
    return tuple(out)

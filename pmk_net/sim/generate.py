"""Random variations of the two case scenes (issue 12): ``pmk scene random``.

A variation keeps what a lab bolts down (the mainTable, the YuMi on its rear edge, the smallTable
on it, the fixed camera above) and moves what a lab would: the box to the YuMi's right or left
and anywhere along its side of the mainTable, the drink anywhere in the box (a cup turned any
way), a blocker on the smallTable's drinks region or none (the other drink, a can, or a cup),
another placement region taken or not, the servingTable along the YuMi's left, the TIAGo's start
and the customer's place. Sizes and regions come from the ontology's class facts, never from a
copy here.

:func:`vary` is pure (a seed and an attempt number in, a :class:`Variation` out); :func:`generate`
emits only scenes the world itself accepts: the scene file's checks (``sim/validate.py``: nothing
floats, nothing intersects) and the world's when it is built (clear of the robots' home poses,
every object at rest upright after the settle). A candidate that fails is replaced by the next
attempt of the same seed, so a seed always names the same scene.

>>> v = vary(7, "serve-wine")
>>> v == vary(7, "serve-wine"), v.target.cls, v.box.cls
(True, 'WineGlass', 'Box')
>>> parse_scene(v.toml(), "seed7.toml").object(v.target.id).position == v.target.position
True
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass, field
from typing import Sequence

from rdflib import Graph

from pmk_net.errors import SceneError
from pmk_net.sim.facts import ClassFacts, default_ontology_graph
from pmk_net.sim.scene import Scene, parse_scene
from pmk_net.vocab import PMK, short

__all__ = ["TASKS", "Placed", "Variation", "vary", "generate", "Layout", "ATTEMPTS"]

#: task -> (target class, the class of the blocker of the case scene)
TASKS = {"serve-wine": ("WineGlass", "Can"), "serve-coffee": ("Cup", "WineGlass")}
#: candidates tried for one seed before it is given up
ATTEMPTS = 40
#: tags of the case scenes' classes; a second object of a class takes the next free tag
_TAGS = {"MainTable": 6, "ServingTable": 7, "SmallTable": 4, "Box": 3, "WineGlass": 8, "Can": 5, "Cup": 9}
#: the YuMi's shoulders in the world (its base at the origin, facing +y; ontology pmk:mountX/Y)
_YUMI = (0.0, 0.0, 0.765, math.pi / 2)
#: how far (m) the left shoulder may be from the servingTable's drinks region (it is 0.534 in the
#: shipped scene; the arm's reach is 0.559 at the shoulder's height)
_SV_REACH = 0.545
#: a margin (m) kept between an object and a wall, a region's edge or another object
_GAP = 0.006


@dataclass(frozen=True)
class Placed:
    """One object of a variation: ``position`` is its bottom face's centre (as in scene files)."""

    id: str
    cls: str
    tag: int
    position: tuple[float, float, float]
    yaw: float = 0.0
    note: str = ""

    def __post_init__(self) -> None:  # as the file says it, to the 0.1 mm
        object.__setattr__(self, "position", tuple(round(float(c), 4) for c in self.position))
        object.__setattr__(self, "yaw", round(float(self.yaw), 4))


@dataclass(frozen=True)
class Variation:
    seed: int
    task: str
    attempt: int
    objects: tuple[Placed, ...]
    tiago: tuple[float, float, float]
    customer: tuple[float, float]
    box_side: str
    blocker: str | None = None
    occupied: str | None = None
    notes: tuple[str, ...] = field(default=())

    @property
    def target(self) -> Placed:
        cls = TASKS[self.task][0]
        return next(o for o in self.objects if o.cls == cls)

    @property
    def box(self) -> Placed:
        return next(o for o in self.objects if o.cls == "Box")

    def toml(self) -> str:
        """The scene file of this variation, in the shipped files' style."""
        head = [f"# pmk scene random --seed {self.seed} --task {self.task} (attempt {self.attempt}):",
                "# a variation of the case scene (pmk_net/sim/generate.py). World frame as in ioclab.toml:",
                "# z up, origin below the YuMi base, x to the YuMi's right, y away from it.",
                *[f"#   {n}" for n in self.notes], "", "[world]", 'name = "ioclab"', ""]
        body = []
        for o in self.objects:
            body += ["[[object]]", f'id = "{o.id}"', f'class = "{o.cls}"', f"tag = {o.tag}",
                     "position = [" + ", ".join(_num(c) for c in o.position) + "]"
                     + (f"   # {o.note}" if o.note else "")]
            if o.yaw:
                body.append(f"yaw = {_num(o.yaw)}")
            body.append("")
        tx, ty, tyaw = self.tiago
        body += ["[[robot]]", 'id = "yumi"', 'class = "YuMi"', "position = [0.0, 0.0, 0.765]",
                 f"yaw = {math.pi / 2!r}", "", "[[robot]]", 'id = "tiago"', 'class = "TIAGo"',
                 f"position = [{_num(tx)}, {_num(ty)}, 0.0]", f"yaw = {_num(tyaw)}", "",
                 "[[camera]]", 'id = "fixed-camera"', "position = [0.0, 0.37, 1.665]",
                 "look_at = [0.0, 0.38, 0.765]", "width = 640", "height = 480", "fov = 45.0", "",
                 "[customer]", f"position = [{_num(self.customer[0])}, {_num(self.customer[1])}, 0.0]", ""]
        return "\n".join(head + body)


def _num(v: float) -> str:
    return repr(round(float(v), 4))


@dataclass(frozen=True)
class Region:
    label: str
    surface: str
    centre: tuple[float, float]
    half: tuple[float, float]
    tagged: bool


class Layout:
    """What the ontology says of the lab's classes: sizes, and the placement regions' offsets."""

    def __init__(self, graph: Graph) -> None:
        self.facts = ClassFacts(graph)

    def size(self, cls: str) -> tuple[float, float, float]:
        f = self.facts
        dia = f.value(cls, PMK.diameter)
        w, d, h = f.value(cls, PMK.width, dia), f.value(cls, PMK.depth, dia), f.value(cls, PMK.height)
        if None in (w, d, h):
            raise SceneError("<generator>", f"class {cls}", "a width, depth and height in the ontology")
        return float(w), float(d), float(h)

    def wall(self, cls: str) -> float:
        return float(self.facts.value(cls, PMK.wallThickness, 0.01))

    def regions(self, surface_cls: str, at: tuple[float, float]) -> list[Region]:
        """The class's placement regions on a surface of that class standing at ``at`` (yaw 0)."""
        out = []
        for r in self.facts.objects(surface_cls, PMK.hasPlacementRegion):
            v = lambda p, d=0.0: float(self.facts.node_value(r, p, d))  # noqa: E731
            label = self.facts.node_value(r, PMK.regionLabel) or short(r)
            tagged = (r, PMK.forClass, None) in self.facts.graph
            out.append(Region(str(label), surface_cls, (at[0] + v(PMK.offsetX), at[1] + v(PMK.offsetY)),
                              (v(PMK.width) / 2, v(PMK.depth) / 2), tagged))
        return sorted(out, key=lambda r: r.label)


def _footprint(cls: str, size: Sequence[float]) -> float:
    """The radius of an object's footprint about its axis (a cup's handle reaches past its wall)."""
    return (size[0] / 2 + 0.0175) if cls == "Cup" else max(size[0], size[1]) / 2


def _rect_gap(p: tuple[float, float], lo: tuple[float, float], hi: tuple[float, float]) -> float:
    """Horizontal distance from point ``p`` to the rectangle [lo, hi] (0 inside it)."""
    dx = max(lo[0] - p[0], 0.0, p[0] - hi[0])
    dy = max(lo[1] - p[1], 0.0, p[1] - hi[1])
    return math.hypot(dx, dy)


def _table_rect(at: tuple[float, float], size: Sequence[float]) -> tuple[tuple[float, float], tuple[float, float]]:
    return (at[0] - size[0] / 2, at[1] - size[1] / 2), (at[0] + size[0] / 2, at[1] + size[1] / 2)


def vary(seed: int, task: str, attempt: int = 0, layout: Layout | None = None) -> Variation:
    """One candidate variation of ``task``'s case scene; pure, the same for the same arguments."""
    if task not in TASKS:
        raise SceneError("<generator>", "task", f"one of {', '.join(TASKS)}, got {task!r}")
    lay = layout or Layout(default_ontology_graph())
    rng = random.Random(f"{task}/{seed}/{attempt}")
    target_cls, case_blocker = TASKS[task]
    main, small, serving, box = (lay.size(c) for c in ("MainTable", "SmallTable", "ServingTable", "Box"))
    main_at, small_at = (0.0, main[1] / 2), (0.0, 0.33)
    top, small_top = main[2], main[2] + small[2]
    tags = _TAGS
    notes: list[str] = []
    objects = [Placed("mainTable", "MainTable", tags["MainTable"], (*main_at, 0.0)),
               Placed("smallTable", "SmallTable", tags["SmallTable"], (*small_at, top))]
    # the box: on the YuMi's right (+x) or left, beside the smallTable, anywhere along the table
    side = rng.choice((1, -1))
    bx = side * (small[0] / 2 + box[0] / 2 + rng.uniform(0.003, 0.01))
    by = rng.uniform(0.25, 0.43)
    objects.append(Placed("box01", "Box", tags["Box"], (bx, by, top), note="on the mainTable"))
    where = "right" if side > 0 else "left"
    notes.append(f"box01 on the YuMi's {where} at ({bx:.3f}, {by:.3f})")
    # the drink anywhere in the box, clear of its walls (a cup turned any way)
    size = lay.size(target_cls)
    room = box[0] / 2 - lay.wall("Box") - _footprint(target_cls, size) - _GAP
    dx, dy = rng.uniform(-room, room), rng.uniform(-room, room)
    yaw = rng.uniform(-math.pi, math.pi) if target_cls == "Cup" else 0.0
    drink_id = f"{target_cls.lower()}01"
    objects.append(Placed(drink_id, target_cls, tags[target_cls], (bx + dx, by + dy, top + lay.wall("Box")),
                          yaw=yaw, note="inside box01, on its floor"))
    notes.append(f"{drink_id} in box01, {dx * 100:+.1f} cm across and {dy * 100:+.1f} cm along from its centre"
                 + (f", handle towards {math.degrees(yaw - math.pi / 2):.0f} deg" if yaw else ""))
    ids = {o.id for o in objects}

    def another(cls: str) -> tuple[str, int]:
        """A fresh id and tag for one more object of ``cls`` (its class's tag while free)."""
        n = 1
        while f"{cls.lower()}{n:02d}" in ids:
            n += 1
        used = {o.tag for o in objects}
        tag = _TAGS[cls] if _TAGS[cls] not in used else min(t for t in range(10, 32) if t not in used)
        ids.add(f"{cls.lower()}{n:02d}")
        return f"{cls.lower()}{n:02d}", tag

    small_regions = lay.regions("SmallTable", small_at)
    main_regions = lay.regions("MainTable", main_at)
    drinks = next(r for r in small_regions if r.tagged)
    # a blocker on the smallTable's drinks region, or none; the case scene's, a can or a cup
    blocker = None
    if rng.random() < 0.75:
        choices = [case_blocker, case_blocker, *[c for c in ("Can", "Cup") if c not in (target_cls, case_blocker)]]
        cls = rng.choice(choices)
        ident, tag = another(cls)
        jit = drinks.half[0] - _footprint(cls, lay.size(cls)) + 0.01
        jit = max(0.0, min(jit, 0.015))
        p = (drinks.centre[0] + rng.uniform(-jit, jit), drinks.centre[1] + rng.uniform(-jit, jit), small_top)
        objects.append(Placed(ident, cls, tag, p, yaw=rng.uniform(-math.pi, math.pi) if cls == "Cup" else 0.0,
                              note=f"on the smallTable's drinks region ({drinks.label})"))
        blocker = ident
        notes.append(f"blocker {ident} ({cls}) on {drinks.label}")
    else:
        notes.append(f"no blocker: {drinks.label} is free")
    # another placement region taken (one the box does not cover), or none
    occupied = None
    box_lo, box_hi = (bx - box[0] / 2, by - box[1] / 2), (bx + box[0] / 2, by + box[1] / 2)
    free = [r for r in main_regions + small_regions if not r.tagged
            and _rect_gap(r.centre, box_lo, box_hi) > max(r.half) + 0.04]
    if free and rng.random() < 0.5:
        region = rng.choice(free)
        cls = rng.choice([c for c in ("Can", "Cup", "WineGlass") if c != target_cls])
        ident, tag = another(cls)
        z = small_top if region.surface == "SmallTable" else top
        objects.append(Placed(ident, cls, tag, (*region.centre, z),
                              yaw=rng.uniform(-math.pi, math.pi) if cls == "Cup" else 0.0,
                              note=f"takes the region {region.label}"))
        occupied = region.label
        notes.append(f"{ident} ({cls}) takes {region.label}")
    # the servingTable along the YuMi's left, where its left arm can set the drink down on the
    # drinks region, held as the task holds it (the arm's sampled-IK map: a lab sets its
    # serving table within the robot's reach)
    shoulder = (-0.0725, 0.05355)
    main_lo, _ = _table_rect(main_at, main)
    sv_region = lay.regions("ServingTable", (0.0, 0.0))[0]
    for _ in range(200):
        sx = rng.uniform(main_lo[0] - serving[0] / 2 - 0.06, main_lo[0] - serving[0] / 2 - 0.025)
        sy = rng.uniform(0.0, 0.40)
        c = (sx + sv_region.centre[0], sy + sv_region.centre[1])
        if math.dist(c, shoulder) <= _SV_REACH and _left_sets_down(target_cls, c, serving[2], size[2]):
            break
    objects.insert(1, Placed("servingTable", "ServingTable", tags["ServingTable"], (sx, sy, 0.0),
                             note="along the YuMi's left"))
    notes.append(f"servingTable at ({sx:.3f}, {sy:.3f}): its {sv_region.label} "
                 f"{math.dist(c, shoulder):.3f} m from the left shoulder")
    # the TIAGo and the customer on the open floor, clear of the tables
    rects = [_table_rect(main_at, main), _table_rect((sx, sy), serving)]
    for _ in range(400):
        t = (rng.uniform(-2.2, -1.2), rng.uniform(0.8, 1.9))
        cu = (rng.uniform(-2.6, -1.0), rng.uniform(1.5, 2.8))
        if (min(_rect_gap(t, lo, hi) for lo, hi in rects) > 0.75
                and min(_rect_gap(cu, lo, hi) for lo, hi in rects) > 1.0 and math.dist(t, cu) > 0.8):
            break
    tyaw = rng.uniform(-math.pi, math.pi)
    notes.append(f"tiago starts at ({t[0]:.2f}, {t[1]:.2f}), yaw {math.degrees(tyaw):.0f} deg; "
                 f"the customer at ({cu[0]:.2f}, {cu[1]:.2f})")
    return Variation(seed=seed, task=task, attempt=attempt, objects=tuple(objects), tiago=(*t, tyaw),
                     customer=cu, box_side=where, blocker=blocker, occupied=occupied, notes=tuple(notes))


def _left_sets_down(cls: str, at: tuple[float, float], top: float, drink_height: float) -> bool:
    """Whether the YuMi's left arm (base at the origin, 0.765 up, facing +y) has a pose to set
    a drink of ``cls`` down at ``at`` on a surface ``top`` high: a cup held by its rim (the top
    map, the tool 2 cm below the rim, released 6 mm up), else by its stem (the place map at
    reasoning.reach.PLACE_HEIGHT)."""
    from pmk_net.reasoning.reach import PLACE_HEIGHT
    from pmk_net.reasoning.reachmap import load_map

    kind, height = ("top", drink_height - 0.02 + 0.006) if cls == "Cup" else ("place", PLACE_HEIGHT)
    return load_map("yumi-reach.npz", "left", kind).reaches((at[1], -at[0], top + height - 0.765))


def _inside(v: Variation, lay: Layout) -> None:
    """The drink's whole footprint (a cup's handle too) within the box's walls: the scene check
    sees boxes, not a handle."""
    box, drink = v.box, v.target
    size = lay.size(drink.cls)
    room = lay.size("Box")[0] / 2 - lay.wall("Box")
    r = _footprint(drink.cls, size)
    for k in range(2):
        if abs(drink.position[k] - box.position[k]) + r > room:
            raise SceneError(f"seed {v.seed}", drink.id, f"a footprint inside {box.id}'s walls")


def generate(seed: int, task: str, *, ontology: Graph | None = None, world: bool = True,
             attempts: int = ATTEMPTS) -> tuple[Variation, Scene]:
    """The first candidate of ``seed`` that the scene checks (and, with ``world``, the world's
    own checks when it is built) accept; raises :class:`SceneError` when none of ``attempts`` is."""
    graph = ontology if ontology is not None else default_ontology_graph()
    lay = Layout(graph)
    why: list[str] = []
    for attempt in range(attempts):
        v = vary(seed, task, attempt, lay)
        try:
            _inside(v, lay)
            scene = parse_scene(v.toml(), f"seed-{seed}-{task}.toml", ontology=graph)
            if world:
                _settles(scene)
            return v, scene
        except SceneError as exc:
            why.append(str(exc))
    raise SceneError(f"seed {seed}", task, f"a valid scene within {attempts} attempts; the last: {why[-1]}")


def _settles(scene: Scene) -> None:
    """Build the world (its clear-of-robots and settle checks raise SceneError) and close it."""
    from pmk_net.sim.world import World

    World(scene).close()

"""Active perception: looking until what the plan needs is seen, or the workspace is covered.

A robot first takes a frame with its fixed cameras (each frame also asserts where its camera
was). When what it wants is not among what they saw, it asks PMK's ``perception`` predicate
which sensor covers the place it expects it at, and points its look camera (YuMi's wrist camera
once that arm is free, TIAGo's head by pan and tilt) there; then, outward, at every place the
workspace offers — the placement regions of the perceived surfaces, the perceived containers,
the surfaces themselves — each view fused through the same tracker, until it is seen. Each
look goes into ``Executor.looked`` (the transcript says where it looked); only then is
something "not found".

What a drink stands on can be in doubt though PMK relates it to a surface (:func:`support_doubt`):
its base nearer the floor of a known container that no camera has perceived than the surface's
top (generated serve-wine seed 19: the glass on the box's floor, 1 cm over the mainTable, the
box's tag cut off at the fixed camera's frame edge and behind the glass's top tag from the wrist
camera's look, counted as on the mainTable), or only just within the contact tolerance. Then the
robot looks at it from its other sides and from higher (:func:`sides`), then where the
container's tag may be (:func:`rims`), then over the workspace, until the doubt is gone
(:func:`settle`). What no look finds an object standing on, it names when its catalogue holds an
unperceived object of the right height (:func:`unseen_supports`).
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Callable, Iterable, Sequence

from rdflib import Graph, URIRef

from pmk_net.errors import MissingFact, PmkError
from pmk_net.knowledge.lineage import ancestors
from pmk_net.planning.execute import Pose
from pmk_net.reasoning.geometry import Tolerances
from pmk_net.robot.knowing import all_poses, pose_of
from pmk_net.vocab import PMK, short
from pmk_net.wire import actions as act

if TYPE_CHECKING:
    from pmk_net.robot.execution import Executor

__all__ = ["see", "find", "workspace_targets", "covering_fixed", "support_doubt", "unseen_containers",
           "sides", "rims", "settle", "unseen_supports", "CONTACT", "JUST"]

log = logging.getLogger(__name__)

Point = tuple[float, float, float]
#: a look aims this far above a surface point: where a standing object's tag is
AIM_ABOVE = 0.08
#: the spacing of the looks over a wide surface
GRID = 0.25
#: a search look's eye, (back toward the robot, up) from the target, when the world finds none
EYES = ((0.3, 0.3), (0.35, 0.35), (0.4, 0.3))
#: a search look asks for frames this many times the camera's own size
SEARCH_SCALE = 2
#: looks at points closer than this to one already looked at are skipped
SAME_VIEW = 0.06
#: PMK's contact tolerance of "on" (m): a base this near a top stands on it
CONTACT = Tolerances().contact
#: a gap of more than this share of the contact tolerance is "only just" within it
JUST = 0.75
#: the looks at a drink from its other sides: (turn from the robot's side, rad; back, up; m)
SIDES = ((0.0, 0.2, 0.4), (math.pi / 2, 0.2, 0.4), (-math.pi / 2, 0.2, 0.4), (0.0, 0.05, 0.5),
         (math.pi / 4, 0.3, 0.5), (-math.pi / 4, 0.3, 0.5), (math.pi, 0.2, 0.4))


def _fmt(p: Iterable[float]) -> str:
    return "(" + ", ".join(f"{float(v):.2f}" for v in p) + ")"


def see(x: "Executor", where: Point | None = None, want: str | None = None) -> dict:
    """Look with the fixed cameras; when ``want`` is not among what they saw (or they see
    nothing of ``where``), point the look camera at ``where`` if its arm is free."""
    seen = x.eyes.look_all(list(x.body.fixed_cameras)) if x.body.fixed_cameras else {}
    if where is not None and x.body.look_camera and (want is None or want not in seen):
        seen.update(_point(x, where))
    return seen


def _eyes(x: "Executor", where: Point) -> list[Point | None]:
    """Where the look camera may look from: the world's own choice first, then points back
    toward the robot and above, steeper the nearer (a top tag seen edge-on is not found)."""
    bx, by = x.body.base[0], x.body.base[1]
    dx, dy = bx - where[0], by - where[1]
    n = math.hypot(dx, dy) or 1.0
    return [None] + [(where[0] + dx / n * back, where[1] + dy / n * back, where[2] + up)
                     for back, up in EYES]


def _point(x: "Executor", where: Point, scale: int = 1, eye: Point | None = None) -> dict:
    """One look of the look camera at ``where`` (nothing when its arm holds something), from
    ``eye`` when given (a look from another side), else from the eyes :func:`_eyes` offers."""
    cam = x.body.look_camera
    if not cam or x.body.look_arm in x.held:
        return {}
    target = tuple(float(v) for v in where)
    res = None
    eyes: list[Point | None] = [eye] if eye is not None else _eyes(x, where) if x.body.look_arm else [None]
    for from_ in eyes:
        res = x.world.act(x.body.robot, act.Look(camera=cam, target=target, eye=from_))
        if res.ok or "no wrist pose" not in res.reason:
            break
    side = "" if eye is None else f" from {_fmt(eye)}"
    if res is None or not res.ok:
        _note(x, f"{cam} could not look at {_fmt(where)}{side}: {res.reason if res else 'no camera'}")
        return {}
    seen = x.eyes.look(cam, scale=scale)
    _note(x, f"{cam} looked at {_fmt(where)}{side}: saw "
             + (", ".join(short(i) for i in sorted(seen)) or "no tag"))
    return seen


def _note(x: "Executor", line: str) -> None:
    """Where the robot looked, for its transcript."""
    x.looked.append(line)
    x.say(f"  look: {line}")


def covering_fixed(x: "Executor", args: dict) -> list[str]:
    """The robot's fixed cameras that PMK says cover ``args`` (artifact= or region=) now."""
    sensors = {iri: cam for cam, iri in x.eyes.cameras.items() if cam in x.body.fixed_cameras}
    try:
        answers = x.eyes.covering(args)
    except PmkError as exc:
        log.info("perception %s: %s", args, exc)
        return []
    return [sensors[a["sensor"]] for a in answers if a.get("covers") and a["sensor"] in sensors]


def workspace_targets(x: "Executor", near: Point | None = None) -> list[Point]:
    """Where a look camera may find a standing object, in this order: into each perceived
    container or small stand, over each occupied placement region, then over every surface
    in a grid; in each group nearest to ``near`` (or to the robot) first."""
    small: list[Point] = []
    regions: list[Point] = []
    grid: list[Point] = []
    try:
        occupied = x.k.ask("occupied-placement-region", {}).answers
    except PmkError:
        occupied = []
    for r in occupied:
        c = r.get("centre")
        if c and len(c) == 3:
            regions.append((float(c[0]), float(c[1]), float(c[2]) + AIM_ABOVE))
    for pose in all_poses(x.k).values():
        w, d = pose.hi[0] - pose.lo[0], pose.hi[1] - pose.lo[1]
        if max(w, d) < 0.12:  # a drink: nothing stands on it
            continue
        if max(w, d) <= 0.5:
            small.append(((pose.lo[0] + pose.hi[0]) / 2, (pose.lo[1] + pose.hi[1]) / 2,
                          pose.hi[2] + AIM_ABOVE / 2))
            continue
        nx, ny = max(1, round((w - 0.1) / GRID)), max(1, round((d - 0.1) / GRID))
        grid += [(pose.lo[0] + w * (i + 0.5) / nx, pose.lo[1] + d * (j + 0.5) / ny,
                  pose.hi[2] + AIM_ABOVE / 2) for i in range(nx) for j in range(ny)]
    origin = near or (x.body.base[0], x.body.base[1], x.body.base_z)
    return [p for group in (small, regions, grid)
            for p in sorted(group, key=lambda q: math.dist(q[:2], origin[:2]))]


def find(x: "Executor", want: Callable[[dict], bool], *, near: Point | None = None,
         what: str = "it", region: str | None = None, height: float = 0.0,
         around: Sequence[Point] = (), views: Sequence[tuple[Point, Point | None]] = (),
         workspace: bool = True) -> dict:
    """Look until ``want(seen)`` holds: the fixed cameras; PMK's answer to which camera covers
    ``region`` (or the place ``near``); the look camera at ``near``, then each of ``views``
    (target, eye), then at each of ``around``, then over the workspace (unless not
    ``workspace``). Returns everything seen, fused (the closest view of each individual)."""
    seen = see(x)
    if want(seen):
        return seen
    fixed = x.body.fixed_cameras
    if region is not None:
        cover = covering_fixed(x, {"region": region, "height": height})
        _note(x, f"{what} not seen; PMK: perception(region={short(region)}) is covered now by "
                 + (", ".join(cover) or "none of my fixed cameras"))
    elif fixed:
        _note(x, f"{', '.join(fixed)} did not see {what}")
    looked: list[Point] = []
    eyed: list[tuple[Point, Point]] = []
    plan: list[tuple[Point, Point | None]] = [(near, None)] if near is not None else []
    plan += list(views) + [(t, None) for t in list(around) + (workspace_targets(x, near) if workspace else [])]
    for target, eye in plan:
        if x.body.look_arm in x.held or not x.body.look_camera:
            break
        if eye is None and any(math.dist(target, p) < SAME_VIEW for p in looked):
            continue
        if eye is not None and any(math.dist(target, p) < SAME_VIEW and math.dist(eye, e) < SAME_VIEW
                                   for p, e in eyed):
            continue
        if eye is None:
            looked.append(target)
        else:
            eyed.append((target, eye))
        for iri, obs in _point(x, target, SEARCH_SCALE, eye).items():
            if iri not in seen or obs.distance < seen[iri].distance:
                seen[iri] = obs
        if want(seen):
            return seen
    if x.body.look_arm in x.held:
        _note(x, f"{x.body.look_camera} cannot look: its arm holds "
                 f"{short(x.held[x.body.look_arm]) or 'something'}")
    _note(x, f"{what} not found after {len(looked) + len(eyed)} looks of "
             f"{x.body.look_camera or 'no look camera'}")
    return seen


def support_doubt(drink: Pose, supports: Sequence[tuple[str, Pose]],
                  unseen: Sequence[tuple[str, tuple[float, float, float], float]],
                  tol: float = CONTACT) -> str | None:
    """Why what ``drink`` stands on is in doubt, or None. ``supports``: (iri, pose) of each
    surface PMK says it is on; ``unseen``: (iri, (width, depth, height), floor thickness) of each
    container the robot knows of (the catalogue) that no camera has perceived. In doubt: its
    base nearer the floor of such a container standing on the surface than the surface's top
    (it may stand in that container; the drink fits inside it, the container on the surface),
    or only just within the contact tolerance (more than ``JUST`` of it) of the surface's top.

    >>> table = Pose(position=(0, 0, 0), lo=(-0.45, 0.0, 0.0), hi=(0.45, 0.77, 0.767))
    >>> glass = Pose(position=(0, 0.4, 0.775), lo=(-0.025, 0.375, 0.775), hi=(0.025, 0.425, 0.975))
    >>> support_doubt(glass, [("t", table)], [("box", (0.3, 0.3, 0.15), 0.01)])
    "its base 0.775 is 8 mm over t's top 0.767: nearer the floor of box (not perceived), 10 mm thick, than the top"
    >>> support_doubt(glass, [("t", table)], []) is None   # 8 mm: within 0.75 of 10 mm
    False
    >>> support_doubt(glass, [("t", table)], [("tray", (0.04, 0.04, 0.02), 0.01)]) is None  # too small
    False
    >>> on = Pose(position=(0, 0.4, 0.768), lo=(-0.025, 0.375, 0.768), hi=(0.025, 0.425, 0.968))
    >>> support_doubt(on, [("t", table)], [("box", (0.3, 0.3, 0.15), 0.01)]) is None
    True
    """
    base = drink.lo[2]
    wide = max(drink.hi[0] - drink.lo[0], drink.hi[1] - drink.lo[1])
    for s, sp in supports:
        top, gap = sp.hi[2], drink.lo[2] - sp.hi[2]
        room = max(sp.hi[0] - sp.lo[0], sp.hi[1] - sp.lo[1])
        for c, (w, d, _), floor, *_ in unseen:
            fits = wide <= min(w, d) - 2 * floor + tol and max(w, d) <= room + tol
            if fits and abs(base - (top + floor)) < abs(gap):
                return (f"its base {base:.3f} is {gap * 1000:.0f} mm over {short(s)}'s top {top:.3f}: "
                        f"nearer the floor of {short(c)} (not perceived), {floor * 1000:.0f} mm thick, "
                        "than the top")
        if JUST * tol < abs(gap) <= tol:
            return (f"its base {base:.3f} is {gap * 1000:+.0f} mm from {short(s)}'s top {top:.3f}: only "
                    f"just within the contact tolerance ({tol * 1000:.0f} mm)")
    return None


def unseen_containers(x: "Executor", ontology: Graph, but: str = "") -> list[tuple[str, tuple, float]]:
    """The containers the robot knows of (its catalogue: open boxes, their floor thickness
    the ontology's ``pmk:wallThickness`` of their class) that have no perceived pose."""
    out = []
    for t in _unperceived(x):
        if t.shape != "openBox" or t.iri == but:
            continue
        floor = next((float(v) for c in ancestors(ontology, URIRef(t.class_iri))
                      if (v := ontology.value(c, PMK.wallThickness)) is not None), 0.0)
        out.append((t.iri, tuple(t.size), floor, tuple(t.tag_offset)))
    return out


def unseen_supports(x: "Executor", pose: Pose) -> list[str]:
    """The objects of the robot's catalogue that no camera has perceived whose top (their height:
    what stands on the floor) is at ``pose``'s base, within the contact tolerance: what it may
    stand on, unseen. Each is a transcript line (generated serve-wine seed 32: the mainTable's tag
    behind the box from the fixed camera and from every eye the wrist camera's arm reaches)."""
    out = []
    for t in _unperceived(x):
        if abs(t.size[2] - pose.lo[2]) <= CONTACT:
            out.append(t.iri)
            _note(x, f"{short(t.iri)} may hold it (its top {t.size[2]:.3f} at the base {pose.lo[2]:.3f}), "
                     "but no camera has seen its tag")
    return out


def _unperceived(x: "Executor") -> Iterable:
    """The objects of the robot's catalogue that have no perceived pose."""
    for t in getattr(x.eyes, "objects", ()):
        try:
            pose_of(x.k, t.iri)
        except MissingFact:
            yield t


def rims(x: "Executor", where: Point, containers: Sequence[tuple], n: int = 6) -> list[Point]:
    """Where the tag of a container around ``where`` (its floor there) may be: a ring at the tag's
    distance from the container's centre (``tag_offset``, any turn of it), at the tag's height;
    the robot's side first."""
    bx, by = x.body.base[0], x.body.base[1]
    toward = math.atan2(by - where[1], bx - where[0])
    out: list[Point] = []
    for _, _, floor, (tx, ty, tz) in containers:
        r = math.hypot(tx, ty)
        for k in sorted(range(n), key=lambda k: min(k, n - k)):
            a = toward + 2 * math.pi * k / n
            out.append((where[0] + r * math.cos(a), where[1] + r * math.sin(a), where[2] - floor + tz))
    return out


def sides(x: "Executor", where: Point) -> list[tuple[Point, Point | None]]:
    """Looks at ``where`` from its other sides and from higher (``SIDES``: the robot's side
    first, then across, then the far side): (target, eye). A head camera has one eye."""
    if not x.body.look_arm:
        return [(where, None)]
    bx, by = x.body.base[0], x.body.base[1]
    toward = math.atan2(by - where[1], bx - where[0])
    return [(where, (where[0] + back * math.cos(toward + turn), where[1] + back * math.sin(toward + turn),
                     where[2] + up)) for turn, back, up in SIDES]


def settle(x: "Executor", o: str, pose: Pose, why: str, doubt: Callable[[], str | None], *,
           containers: Sequence[tuple] = ()) -> str | None:
    """Look at ``o`` from its other sides and higher, and when a container may hold it (the
    ``unseen_containers``) where that container's tag may be (:func:`rims`), then over the
    workspace, until ``doubt()`` is None; PMK says first which sensors cover ``o`` now. The
    doubt left (None when resolved)."""
    try:
        cover = [a["sensor"] for a in x.eyes.covering({"artifact": o}) if a.get("covers")]
    except PmkError as exc:
        cover = [f"none ({exc})"]
    _note(x, f"what {short(o)} stands on is in doubt ({why}); PMK: perception(artifact={short(o)}) "
             f"is covered now by {', '.join(short(c) for c in cover) or 'no sensor'}: looking from other sides")
    where = ((pose.lo[0] + pose.hi[0]) / 2, (pose.lo[1] + pose.hi[1]) / 2, pose.lo[2])
    find(x, lambda seen: doubt() is None, what=f"what {short(o)} stands on", views=sides(x, where),
         around=rims(x, where, containers), workspace=bool(containers))
    left = doubt()
    _note(x, f"what {short(o)} stands on: " + ("resolved" if left is None else f"still in doubt ({left})"))
    return left

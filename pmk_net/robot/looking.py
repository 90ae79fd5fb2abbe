"""Active perception: looking until what the plan needs is seen, or the workspace is covered.

A robot first takes a frame with its fixed cameras (each frame also asserts where its camera
was). When what it wants is not among what they saw, it asks PMK's ``perception`` predicate
which sensor covers the place it expects it at, and points its look camera (YuMi's wrist camera
once that arm is free, TIAGo's head by pan and tilt) there; then, outward, at every place the
workspace offers — the placement regions of the perceived surfaces, the perceived containers,
the surfaces themselves — each view fused through the same tracker, until it is seen. Each
look goes into ``Executor.looked`` (the transcript says where it looked); only then is
something "not found".
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Callable, Iterable, Sequence

from pmk_net.errors import PmkError
from pmk_net.robot.knowing import all_poses
from pmk_net.vocab import short
from pmk_net.wire import actions as act

if TYPE_CHECKING:
    from pmk_net.robot.execution import Executor

__all__ = ["see", "find", "workspace_targets", "covering_fixed"]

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


def _point(x: "Executor", where: Point, scale: int = 1) -> dict:
    """One look of the look camera at ``where`` (nothing when its arm holds something)."""
    cam = x.body.look_camera
    if not cam or x.body.look_arm in x.held:
        return {}
    target = tuple(float(v) for v in where)
    res = None
    for eye in _eyes(x, where) if x.body.look_arm else [None]:
        res = x.world.act(x.body.robot, act.Look(camera=cam, target=target, eye=eye))
        if res.ok or "no wrist pose" not in res.reason:
            break
    if res is None or not res.ok:
        _note(x, f"{cam} could not look at {_fmt(where)}: {res.reason if res else 'no camera'}")
        return {}
    seen = x.eyes.look(cam, scale=scale)
    _note(x, f"{cam} looked at {_fmt(where)}: saw "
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
         around: Sequence[Point] = ()) -> dict:
    """Look until ``want(seen)`` holds: the fixed cameras; PMK's answer to which camera covers
    ``region`` (or the place ``near``); the look camera at ``near``, then at each of ``around``,
    then over the workspace. Returns everything seen, fused (the closest view of each individual)."""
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
    for target in ([near] if near is not None else []) + list(around) + workspace_targets(x, near):
        if x.body.look_arm in x.held or not x.body.look_camera:
            break
        if any(math.dist(target, p) < SAME_VIEW for p in looked):
            continue
        looked.append(target)
        for iri, obs in _point(x, target, SEARCH_SCALE).items():
            if iri not in seen or obs.distance < seen[iri].distance:
                seen[iri] = obs
        if want(seen):
            return seen
    if x.body.look_arm in x.held:
        _note(x, f"{x.body.look_camera} cannot look: its arm holds "
                 f"{short(x.held[x.body.look_arm]) or 'something'}")
    _note(x, f"{what} not found after {len(looked)} looks of "
             f"{x.body.look_camera or 'no look camera'}")
    return seen

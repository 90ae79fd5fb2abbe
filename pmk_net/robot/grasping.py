"""How a robot agent takes an object: the world's grasp first, then other ways before a replan.

While the arm cannot get there (the world refuses before the fingers touch anything), the same
grasp from other headings around the line from the base to the object (a lateral grasp's
approach, a top grasp's closing: another rim point of a cup, whichever way its handle points).
When the fingers closed on nothing, the object may have been nudged: take the hand away, look
again, aim at where it is seen now, and try another side of it — a rim point or an approach at
least :data:`AWAY` from the side that missed — at most :data:`LOOKS` times, each said in the
transcript, before the step fails and the mission replans (which, for a mobile base whose arm
found no pose, drives to another side of the surface).
"""

from __future__ import annotations

import math
from dataclasses import replace
from typing import TYPE_CHECKING, Sequence

from pmk_net.planning import execute as ex
from pmk_net.robot import moves
from pmk_net.vocab import short
from pmk_net.wire import actions as act

if TYPE_CHECKING:
    from pmk_net.planning.model import Step
    from pmk_net.robot.execution import Executor

__all__ = ["take", "LOOKS", "MISSED", "AWAY", "BLOCKED", "missed_side", "sides", "around", "away_from", "unreached"]

#: looks again after a grasp that closed on nothing, before the step fails
LOOKS = 2
#: the world's reason when the fingers met nothing (sim/actions.py)
MISSED = "closed on nothing"
#: another try goes to a side at least this far round the object from the one that missed (rad)
AWAY = math.radians(45)
#: the world's reason when the arm's way in met something it did not let through (sim/motion.py)
BLOCKED = "blocked on its way"


def unreached(res: act.ActionResult, action: act.Grasp) -> tuple[str, tuple] | None:
    """(kind, tool point) of a grasp whose arm could not get to the object — the world found no
    grasp pose, or the arm's way in was blocked — for PMK to record (``pmk:UnreachedPose``) so
    that the replan tries another arm or way; ``None`` for any other outcome. A blocked way was
    not recorded before, and the replan took the same arm and grasp three times (competence
    seeds 25 and 26 serve-coffee).

    >>> g = act.Grasp(arm="left", mode="top", position=(0.1, 0.4, 0.9), width=0.005)
    >>> r = lambda why: act.ActionResult(ok=False, reason=why, action="grasp", robot="yumi")
    >>> unreached(r("the left arm was blocked on its way (tracking error 0.950)"), g)
    ('top', (0.1, 0.4, 0.9))
    >>> unreached(r("the fingers closed on nothing (missed grasp)"), g) is None
    True
    """
    if res.ok or not any(w in res.reason for w in (ex.NO_POSE[0], BLOCKED)):
        return None
    return action.mode, tuple(action.position)


def _angle(a: float, b: float) -> float:
    """The angle between two headings, in [0, pi]."""
    return abs((a - b + math.pi) % (2 * math.pi) - math.pi)


def missed_side(action: act.Grasp, res: act.ActionResult, at: Sequence[float],
                base: Sequence[float]) -> float:
    """The heading (rad, from the object's axis) of the side the grasp took: where the hand
    stood for a top grasp (the rim point it pressed on, as the arm reported its tool); the side
    a lateral one came in from (against its approach, or from the base when it had none).

    >>> g = act.Grasp(arm="arm", mode="top", position=(1.0, 0.0, 0.8), width=0.005)
    >>> r = act.ActionResult(ok=False, reason="", action="grasp", robot="r", tcp_position=[0.95, 0.0, 0.85])
    >>> round(math.degrees(missed_side(g, r, (1.0, 0.0, 0.76), (0.0, 0.0, 0.0))))
    180
    """
    tcp = res.tcp_position
    if action.mode == "top" and tcp and math.hypot(tcp[0] - at[0], tcp[1] - at[1]) > 0.005:
        return math.atan2(tcp[1] - at[1], tcp[0] - at[0])
    if action.approach is not None:
        return math.atan2(-action.approach[1], -action.approach[0])
    return math.atan2(base[1] - at[1], base[0] - at[0])


def sides(g: act.Grasp, base: Sequence[float], at: Sequence[float]) -> list[float]:
    """The headings (rad, from the object's axis) of the sides ``g`` may take: a top grasp's
    rim point on its closing's line, the end nearer the base (the world's first choice, unless a
    handle is there), both ends when they are about as near (within :data:`TIE`); the side a
    lateral grasp comes in from (against its approach); without either, the side facing the base.

    >>> g = act.Grasp(arm="arm", mode="top", position=(1.0, 0.0, 0.8), width=0.005, closing=(0.0, 1.0, 0.0))
    >>> [round(math.degrees(s)) for s in sides(g, (1.0, 2.0, 0.0), (1.0, 0.0, 0.8))]
    [90]
    """
    toward = math.atan2(base[1] - at[1], base[0] - at[0])
    if g.mode == "top" and g.closing is not None:
        c = math.atan2(g.closing[1], g.closing[0])
        near, far = sorted((c, c + math.pi), key=lambda e: _angle(e, toward))
        return [near, far] if _angle(far, toward) - _angle(near, toward) < TIE else [near]
    if g.mode != "top" and g.approach is not None:
        return [math.atan2(-g.approach[1], -g.approach[0])]
    return [toward]


#: a top grasp's two rim points about as near the base as this (rad): either may be taken
TIE = math.radians(20)


def around(action: act.Grasp, base: Sequence[float], at: Sequence[float]) -> list[act.Grasp]:
    """``action`` from the turned headings (``moves.turned_grasps``); a top grasp also closing
    along the line to the base, which takes the rim point facing it: the sides nearer the base
    every 30 degrees."""
    turned = moves.turned_grasps(action, base, at)
    if action.mode == "top":
        ahead = math.atan2(at[1] - base[1], at[0] - base[0])
        turned.append(replace(action, closing=(math.cos(ahead), math.sin(ahead), 0.0)))
    return turned


def away_from(grasps: list[act.Grasp], missed: list[float], base: Sequence[float],
              at: Sequence[float]) -> list[act.Grasp]:
    """Those of ``grasps`` (in their order) whose every side is at least :data:`AWAY` from each
    side in ``missed``."""
    return [g for g in grasps if all(_angle(s, m) >= AWAY for s in sides(g, base, at) for m in missed)]


def _reach(res: act.ActionResult) -> bool:
    """The world refused before anything was touched: another heading may do."""
    return not res.ok and any(w in res.reason for w in ("reach", ex.NO_POSE[0]))


def _try(x: "Executor", step: "Step", grasps: list[act.Grasp]) -> tuple[act.ActionResult, act.Grasp]:
    """Each grasp in turn while the arm cannot get there."""
    res, g = None, grasps[0]
    for g in grasps:
        res = x.perform(step, g)
        if not _reach(res):
            break
    assert res is not None
    return res, g


def _deg(a: float) -> str:
    d = round(math.degrees(a)) % 360
    return f"{d - 360 if d > 180 else d} deg"


def take(x: "Executor", step: "Step", action: act.Grasp, obj: ex.Pose, part: dict,
         approach: str) -> tuple[act.ActionResult, act.Grasp]:
    """The grasp's result, and the grasp that gave it (aimed again after a look)."""
    base = x.body.base
    res, used = _try(x, step, [action] + moves.turned_grasps(action, base, obj.position))
    o = step.artifact or ""
    missed: list[float] = []
    for look in range(1, LOOKS + 1):
        if res.ok or MISSED not in res.reason:
            break
        missed.append(missed_side(used, res, obj.position, base))
        x.stow(step.arm or "")  # the open hand, still by the object, would hide it from the cameras
        seen = x.see(obj.position, want=o).get(o)
        if seen is None:
            x.say(f"    the fingers closed on nothing (the side at {_deg(missed[-1])}) and no camera sees "
                  f"{short(o)} now")
            break
        moved = math.dist(seen.position, obj.position)
        obj = ex.Pose(position=seen.position, lo=seen.aabb_min, hi=seen.aabb_max, yaw=seen.yaw)
        action = ex.grasp_action(action.arm, obj, part, approach, lift=action.lift)
        # the sides round the object, in the base's order, those away from every missed side
        others = away_from(around(action, base, obj.position), missed, base, obj.position)
        where = (f"    the fingers closed on nothing (the side at {_deg(missed[-1])}); {short(o)} seen again "
                 f"at ({obj.position[0]:.3f}, {obj.position[1]:.3f}, {obj.position[2]:.3f}), "
                 f"{moved * 100:.1f} cm from where it was seen before")
        if not others:
            x.say(f"{where}; no other side of it is {math.degrees(AWAY):.0f} deg from the missed ones "
                  f"({', '.join(_deg(m) for m in missed)})")
            break
        what = "rim point" if action.mode == "top" else "approach"
        x.say(f"{where}: grasping there, the {what} at {_deg(sides(others[0], base, obj.position)[0])} "
              f"({look}/{LOOKS}; then {len(others) - 1} other sides while out of reach)")
        res, used = _try(x, step, others)
    if not res.ok and missed:
        res = replace(res, reason=f"{res.reason} (after {len(missed)} look(s) again and another side each)")
    return res, used

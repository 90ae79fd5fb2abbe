"""How a robot agent takes an object: the world's grasp first, then other ways before a replan.

While the arm cannot get there (the world refuses before the fingers touch anything), the same
grasp from other headings around the line from the base to the object (a lateral grasp's
approach, a top grasp's closing: another rim point of a cup, whichever way its handle points).
When the fingers closed on nothing, the object may have been nudged: take the hand away, look
again, aim at where it is seen now, and try the headings again, at most :data:`LOOKS` times, before the step fails
and the mission replans.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from pmk_net.planning import execute as ex
from pmk_net.robot import moves
from pmk_net.vocab import short
from pmk_net.wire import actions as act

if TYPE_CHECKING:
    from pmk_net.planning.model import Step
    from pmk_net.robot.execution import Executor

__all__ = ["take", "LOOKS", "MISSED"]

#: looks again after a grasp that closed on nothing, before the step fails
LOOKS = 2
#: the world's reason when the fingers met nothing (sim/actions.py)
MISSED = "closed on nothing"


def _headings(x: "Executor", step: "Step", action: act.Grasp, at) -> act.ActionResult:
    res = x.perform(step, action)
    for turned in moves.turned_grasps(action, x.body.base, at):
        if res.ok or not any(w in res.reason for w in ("reach", ex.NO_POSE[0])):
            return res
        res = x.perform(step, turned)
    return res


def take(x: "Executor", step: "Step", action: act.Grasp, obj: ex.Pose, part: dict,
         approach: str) -> tuple[act.ActionResult, act.Grasp]:
    """The grasp's result, and the grasp that gave it (aimed again after a look)."""
    res = _headings(x, step, action, obj.position)
    o = step.artifact or ""
    for look in range(1, LOOKS + 1):
        if res.ok or MISSED not in res.reason:
            break
        x.stow(step.arm or "")  # the open hand, still by the object, would hide it from the cameras
        seen = x.see(obj.position, want=o).get(o)
        if seen is None:
            x.say(f"    the fingers closed on nothing and no camera sees {short(o)} now")
            break
        obj = ex.Pose(position=seen.position, lo=seen.aabb_min, hi=seen.aabb_max, yaw=seen.yaw)
        x.say(f"    the fingers closed on nothing; {short(o)} seen again at ({obj.position[0]:.3f}, "
              f"{obj.position[1]:.3f}, {obj.position[2]:.3f}): grasping there, from another heading ({look}/{LOOKS})")
        action = ex.grasp_action(action.arm, obj, part, approach, lift=action.lift)
        turns = moves.turned_grasps(action, x.body.base, obj.position)
        res = _headings(x, step, turns[look % len(turns)], obj.position)
    return res, action

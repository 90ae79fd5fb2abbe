"""What an action reports: the robot's own view of its outcome (pmk_net.wire.actions.ActionResult),
with the arm's tool point and whether its hand holds something."""

from __future__ import annotations

from typing import Any

from pmk_net.sim.robots import Arm, Robot
from pmk_net.wire.actions import Action, ActionResult

__all__ = ["result"]


def result(ok: bool, reason: str, action: Action, robot: Robot, arm: Arm | None = None,
           **extra: Any) -> ActionResult:
    if arm is not None:
        tp, _ = robot.tcp_pose(arm)
        extra.update(arm=arm.name, tcp_position=tp.tolist(), holding=arm.held is not None)
    return ActionResult(ok=ok, reason=reason or ("done" if ok else "failed"), action=action.TYPE, robot=robot.id,
                        **extra)

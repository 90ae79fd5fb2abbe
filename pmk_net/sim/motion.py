"""Motion primitives with physics: joint moves, straight tool lines, fingers, contacts.

Position control, interpolated in joint space and stepped by the world; every primitive
reports whether the robot got where it was sent (its own joint tracking), never where an
object went.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from pmk_net.sim.kinematics import IKResult
from pmk_net.sim.robots import Arm, Robot

if TYPE_CHECKING:
    from pmk_net.sim.world import World

__all__ = ["move_joints", "move_tool", "line", "set_fingers", "finger_contacts", "tool_rotation",
           "robot_contacts", "transit", "TRACK_TOL"]

#: joint tracking error (rad or m) below which a move counts as arrived
TRACK_TOL = 0.03
_SPEED = 1.2  # rad/s of the fastest joint
_CHUNK = 4    # physics steps per command update


def move_joints(world: "World", robot: Robot, joints: Sequence[int], target: Sequence[float], *,
                speed: float = _SPEED, settle: int = 24) -> float:
    """Drive ``joints`` to ``target`` along a smooth joint-space path; the final tracking error."""
    c = robot.client
    start = np.array([c.getJointState(robot.body, j)[0] for j in joints])
    goal = np.array(target, dtype=float)
    delta = float(np.max(np.abs(goal - start))) if len(joints) else 0.0
    n = int(np.clip(delta / speed * 240 / _CHUNK, 4, 120))
    for k in range(1, n + 1):
        s = k / n
        s = s * s * (3 - 2 * s)  # smoothstep: no jerk at either end
        robot.command(joints, (start + s * (goal - start)).tolist())
        world.step(_CHUNK)
    robot.command(joints, goal.tolist())
    world.step(settle)
    return robot.tracking_error(joints, goal.tolist())


def tool_rotation(approach: Sequence[float], closing: Sequence[float]) -> np.ndarray:
    """Tool frame with x along ``approach`` and y (the fingers' axis) as near ``closing`` as can be."""
    x = np.asarray(approach, dtype=float)
    x = x / np.linalg.norm(x)
    y = np.asarray(closing, dtype=float)
    y = y - (y @ x) * x
    if np.linalg.norm(y) < 1e-6:
        y = np.cross([0.0, 0.0, 1.0], x) if abs(x[2]) < 0.9 else np.cross([1.0, 0.0, 0.0], x)
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def move_tool(world: "World", robot: Robot, arm: Arm, position: Sequence[float], rotation: np.ndarray | None,
              *, restarts: int = 4) -> tuple[bool, str, IKResult]:
    """Free joint-space move of the tool to a pose; (ok, reason, ik)."""
    ik = robot.kin_solve(arm, position, rotation, restarts=restarts)
    if not ik.ok:
        return False, (f"pose out of reach of the {arm.name} arm (IK misses by "
                       f"{ik.position_error * 1000:.1f} mm, {np.degrees(ik.rotation_error):.1f} deg)"), ik
    err = move_joints(world, robot, arm.joints, ik.q)
    if err > TRACK_TOL:
        return False, f"the {arm.name} arm was blocked on its way (tracking error {err:.3f})", ik
    return True, "", ik


def transit(world: "World", robot: Robot, arm: Arm, position: Sequence[float], rotation: np.ndarray | None,
            *, clearance: float = 0.10) -> tuple[bool, str]:
    """Up, across and down: a table-top transit that keeps the tool above what it passes over."""
    now, R_now = robot.tcp_pose(arm)
    goal = np.asarray(position, dtype=float)
    z_safe = max(now[2], goal[2]) + clearance
    up = np.array([now[0], now[1], z_safe])
    over = np.array([goal[0], goal[1], z_safe])
    if robot.kin_solve(arm, up, R_now, restarts=0).ok and robot.kin_solve(arm, over, rotation, restarts=2).ok:
        ok, why = line(world, robot, arm, up, R_now, pieces=2, tolerate_block=True)
        ok, why, _ = move_tool(world, robot, arm, over, rotation)
        if ok:
            return line(world, robot, arm, goal, rotation, pieces=3)
        return False, why
    ok, why, _ = move_tool(world, robot, arm, goal, rotation)
    return ok, why


def line(world: "World", robot: Robot, arm: Arm, goal: Sequence[float], rotation: np.ndarray | None, *,
         pieces: int = 4, speed: float = 0.6, tolerate_block: bool = False) -> tuple[bool, str]:
    """Move the tool in a straight line to ``goal`` through ``pieces`` IK waypoints."""
    start, _ = robot.tcp_pose(arm)
    goal = np.asarray(goal, dtype=float)
    for k in range(1, pieces + 1):
        p = start + (goal - start) * k / pieces
        ik = robot.kin_solve(arm, p, rotation, restarts=0)
        if not ik.ok:
            return False, (f"straight path leaves the {arm.name} arm's reach "
                           f"({ik.position_error * 1000:.1f} mm off)")
        err = move_joints(world, robot, arm.joints, ik.q, speed=speed, settle=4)
        if err > TRACK_TOL and not tolerate_block:
            return False, f"the {arm.name} arm was blocked (tracking error {err:.3f})"
    return True, ""


def set_fingers(world: "World", robot: Robot, arm: Arm, values: Sequence[float], steps: int = 48,
                force_scale: float = 1.0) -> None:
    robot.command(arm.fingers, list(values), force_scale=force_scale)
    world.step(steps)


def finger_contacts(robot: Robot, arm: Arm) -> dict[int, set[int]]:
    """Body -> the finger links touching it (the robot's own tactile sense)."""
    out: dict[int, set[int]] = {}
    for link in arm.finger_links:
        for pt in robot.client.getContactPoints(bodyA=robot.body, linkIndexA=link):
            if pt[2] != robot.body:
                out.setdefault(pt[2], set()).add(link)
    return out


def robot_contacts(robot: Robot, ignore: set[int]) -> set[int]:
    """Bodies other than ``ignore`` that any link of the robot touches."""
    return {pt[2] for pt in robot.client.getContactPoints(bodyA=robot.body)
            if pt[2] != robot.body and pt[2] not in ignore}

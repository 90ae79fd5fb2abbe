"""The ``look`` action: point a camera at a target — the YuMi's wrist camera by moving its arm (by
a way checked clear, :mod:`pmk_net.sim.sweep`), the TIAGo's head camera by panning and tilting."""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np

from pmk_net.errors import BadArguments
from pmk_net.geometry import look_at
from pmk_net.sim import motion, sweep
from pmk_net.sim.grasping import shoulder, unit
from pmk_net.sim.results import result
from pmk_net.sim.robots import Arm, Robot
from pmk_net.wire.actions import ActionResult, Look

if TYPE_CHECKING:
    from pmk_net.sim.world import World

__all__ = ["look", "LOOK_SEARCH"]

#: the samples of a way round (sweep.rrt_connect) a look may spend, on its first eye only: none —
#: with 400 a look among the boxes took up to a minute (the slip demo's support search: 21
#: looks), and a look refused is only a view less; with 0 the slip demo took 96 s (64 s before
#: looks were checked at all)
LOOK_SEARCH = 0


def look(world: "World", robot: Robot, a: Look) -> ActionResult:
    camera = a.camera or next(iter(robot.cameras), None)
    if camera not in robot.cameras:
        raise BadArguments(f"action 'look': robot {robot.id} has no camera {camera!r} "
                           f"(cameras: {', '.join(robot.cameras)})")
    target = np.array(a.target)
    if robot.model.look_arm is None:
        return _look_head(world, robot, a, camera, target)
    arm = robot.arm(robot.model.look_arm)
    link = robot.l(robot.cameras[camera].link)
    eyes = [np.array(a.eye)] if a.eye is not None else _eye_candidates(robot, arm, target)
    why, solved = "", []
    for eye in eyes:
        R = look_at(eye, target, up=(0, 0, 1) if abs(unit(target - eye, "sight")[2]) < 0.95 else (0, 1, 0))[:3, :3]
        ik = robot.kin_solve(arm, eye, R, link=link)
        if not ik.ok:
            why = f"no wrist pose sees {target.round(3).tolist()} (IK misses by {ik.position_error * 1000:.0f} mm)"
            continue
        solved.append(ik.q)
    # a look moves a whole arm: by a way checked clear of everything (generated serve-wine seed
    # 20: the wrist camera's look beside the box, in one joint-space move, swept the box with the
    # glass off the table) — to any eye straight or over a lifted point, else to the first by a
    # sampled way round (LOOK_SEARCH), else none
    for q, budget in [(q, 0) for q in solved] + ([(q, LOOK_SEARCH) for q in solved[:1]] if LOOK_SEARCH else []):
        legs = sweep.way(world, robot, arm, q, budget=budget)
        if legs is None:
            why = f"no clear way for the {arm.name} arm to a pose that sees {target.round(3).tolist()}"
            continue
        err = motion.follow(world, robot, arm, legs)
        return result(err < motion.TRACK_TOL, "" if err < motion.TRACK_TOL else "blocked", a, robot, arm,
                      camera=camera)
    return result(False, why, a, robot, arm, camera=camera)


def _eye_candidates(robot: Robot, arm: Arm, target: np.ndarray) -> list[np.ndarray]:
    toward = shoulder(robot, arm) - target
    toward[2] = 0.0
    toward = unit(toward, "direction to the arm")
    return [target + toward * back + np.array([0, 0, up]) for back, up in
            ((0.15, 0.35), (0.25, 0.3), (0.1, 0.45), (0.3, 0.2), (0.05, 0.3))]


def _look_head(world: "World", robot: Robot, a: Look, camera: str, target: np.ndarray) -> ActionResult:
    """Pan and tilt the head so the camera's optical axis passes through ``target``."""
    head = robot.arm(None).extra["head"]
    link = robot.l(robot.cameras[camera].link)
    kin = robot.kin
    pos, orn = robot.base_pose()
    kin.set_base(pos, orn)
    q = robot.q()
    for _ in range(60):
        kin.set_joints(q)
        p, R = kin.link_pose(link)
        d = unit(target - p, "line of sight")
        err = np.cross(R[:, 2], d)
        if np.linalg.norm(err) < 1e-3:
            break
        _, ang = kin.jacobian(link, q)
        J = ang[:, [kin.movable.index(j) for j in head]]
        step = J.T @ np.linalg.solve(J @ J.T + 1e-3 * np.eye(3), err)
        for k, j in enumerate(head):
            q[j] = float(np.clip(q[j] + step[k], *kin.limits[j]))
    ok = float(np.linalg.norm(err)) < 0.02
    motion.move_joints(world, robot, head, [q[j] for j in head])
    return result(ok, "" if ok else "the target is beyond the head's pan/tilt range", a, robot, camera=camera)

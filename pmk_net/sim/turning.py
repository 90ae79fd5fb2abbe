"""Turning an open box in place with two hands at once: a couple (issue 12, "Turning the box").

A push on the outside of a wall near its end turns a free box about its centre *and* slides it
away (docs/planning.md, "Turning the box"); a pin (one arm's closed fingers pressed down on the
box's floor while the other pushes) does not hold it in this world: the press spreads to the
floor's corners, whose friction about the pin outweighs the fingertips' grip (bench/turn.py
--way pivot). Here both arms push at once, equal and opposite, near opposite ends (two opposite
walls' outsides, or one wall's outside and inside: planning.turn.couples), and both hands follow
their contacts' arcs about the box's centre, so the slides cancel and the box turns in place.
The agent says where (the centre, the contacts and directions, from what it perceived); the
world does how: each hand's way is planned on the kinematic twin first (its heading about the
vertical chosen, the arc as far as it solves), and nothing moves when no pair has a way.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np

from pmk_net.sim import motion
from pmk_net.sim.robots import Arm, Robot

if TYPE_CHECKING:
    from pmk_net.sim.world import World

__all__ = ["couple_turn", "Turned", "PUSH_SPEED", "ARC_STEP"]

#: the push's pace (as the world's single-arm push: at 0.4 things pushed tipped)
PUSH_SPEED = 0.15
#: the couple's arc is cut into pieces of this many radians, each one IK waypoint of both hands
ARC_STEP = 0.035
#: how far short of its face each hand's fingers stop (m); 0.004 was tried (two position-controlled
#: hands on a rigid box squeeze it, and block): the glass fell on seeds 2 and 6, so none
PLAY = 0.0
#: the hand's headings about the vertical tried, from closing across the push (rad)
HEADINGS = (0.0, 0.5, -0.5, 1.0, -1.0)
#: the YuMi's finger links' box about the tool point, half open (measured): half its width across
#: the closing axis, and how far out along it (m)
FINGER_HALF_WIDTH, FINGER_OUT = 0.017, 0.0246
#: the largest joint change (rad) between two waypoints of the arc
JUMP = 0.5
#: joint tracking error (rad) at which a hand counts as blocked on the arc
BLOCKED = 0.05
#: how high above its run-up each hand comes first (m): from 0.10 the right arm's way there moved
#: seed 2's box 3.3 cm; from 0.16 its line down met the smallTable's edge
ABOVE = 0.12
#: how far before its contact each hand starts (m)
RUN_UP = 0.03


def _both(world: "World", robot: Robot, arms: list[Arm], qs: list, speed: float) -> float:
    """Drive both arms' joints to ``qs`` together (position control); the worst tracking error."""
    joints = [j for arm in arms for j in arm.joints]
    goal = np.concatenate([np.asarray(q, dtype=float) for q in qs])
    c = robot.client
    start = np.array([c.getJointState(robot.body, j)[0] for j in joints])
    n = int(np.clip(float(np.max(np.abs(goal - start))) / speed * 240 / 4, 2, 120))
    for k in range(1, n + 1):
        robot.command(joints, (start + (goal - start) * k / n).tolist())
        world.step(4)
    robot.command(joints, goal.tolist())
    world.step(4)
    return robot.tracking_error(joints, goal.tolist())


def _solve_both(robot: Robot, arms: list[Arm], points: list, rotations: list) -> list | str:
    """Both arms' joints for their tool poses from where they are, or the name of an arm with none."""
    qs = []
    for arm, p, R in zip(arms, points, rotations):
        ik = robot.kin_solve(arm, p, R, restarts=0, iters=motion.WAYPOINT_ITERS)
        if not ik.ok:
            ik = robot.kin_solve(arm, p, R, restarts=0)
        if not ik.ok:
            # another branch, if it is near enough to move to while pushing
            now = np.array([robot.q()[j] for j in arm.joints])
            far = robot.kin_solve(arm, p, R, restarts=4)
            if far.ok and float(np.max(np.abs(np.array(far.q) - now))) < JUMP:
                ik = far
        if not ik.ok and not (ik.position_error < 0.004 and ik.rotation_error < 0.05):
            return arm.name
        qs.append(ik.q)
    return qs


def _reach(off: float) -> float:
    """How far the half-open fingers reach ahead of the tool point along a push, the hand turned
    ``off`` about the vertical from closing across the push."""
    return FINGER_HALF_WIDTH * abs(np.cos(off)) + FINGER_OUT * abs(np.sin(off))


def _plan(world: "World", robot: Robot, arm: Arm, face: np.ndarray, d: np.ndarray, c: np.ndarray,
          angle: float, steps: int) -> tuple | None:
    """The way of one hand of the couple that goes furthest along its arc, planned on the
    kinematic twin: (solved arc steps, above, R, start, the joints at the contact and along the
    arc). The hand's heading about the vertical and whether it turns with the box are chosen."""
    best = None
    pos, orn = robot.base_pose()
    for off in HEADINGS:
        closing = _rz(off) @ np.cross([0.0, 0.0, 1.0], d)
        R = motion.tool_rotation((0, 0, -1), closing)
        contact = face - d * (_reach(off) + PLAY)
        start = contact - d * RUN_UP
        above = start + [0.0, 0.0, ABOVE]
        q_above = motion.approach_config(robot, arm, above, R, [start, contact], world=world)
        if q_above is None:
            continue
        for turn_hand in (False, True):
            robot.kin.set_base(pos, orn)
            q = robot.q()
            q.update(zip(arm.joints, q_above))
            path: list = []
            way = [(start, R), (contact, R)] + [
                (c + _rz(angle * k / steps) @ (contact - c), _rz(angle * k / steps) @ R if turn_hand else R)
                for k in range(1, steps + 1)]
            for p, Rk in way:
                ik = robot.kin.solve(arm.tcp, arm.joints, p, Rk, q, restarts=0, elbow=arm.elbow,
                                     iters=motion.WAYPOINT_ITERS)
                before = np.array([q[j] for j in arm.joints])
                if (not ik.ok and not (ik.position_error < 0.004 and ik.rotation_error < 0.05)) or \
                        float(np.max(np.abs(np.array(ik.q) - before))) > JUMP:
                    break
                q.update(zip(arm.joints, ik.q))
                path.append(ik.q)
            solved = len(path) - 2
            if solved >= 0 and (best is None or solved > best[0]):
                best = (solved, above, R, start, path[1:])
            if best is not None and best[0] == steps:
                return best
    return best


@dataclass(frozen=True)
class Turned:
    """What a couple did: ``ok`` when the hands went the whole angle; ``degrees`` they went
    through; ``pushes`` the (arm, contact, direction) of each hand; ``reason`` when not ok."""
    ok: bool
    reason: str
    degrees: float = 0.0
    pushes: tuple = ()


def couple_turn(world: "World", robot: Robot, pairs: list, centre, angle: float, height: float,
                arms: tuple[str, str] = ("right", "left")) -> Turned:
    """Turn a box about ``centre`` by ``angle`` (rad, + anticlockwise) with two hands at once.
    ``pairs`` are the candidate couples (planning.turn.couples: two (contact (x, y) on a wall's
    face, direction (dx, dy)) each), the tool points at ``height``. Every pair, with either arm
    on either push, is planned on the kinematic twin; the one whose arcs go furthest is done: each
    hand above its run-up and down to it, then both on to their contacts and along their arcs
    about ``centre`` together, then back off and up. Nothing moves when no pair has a way."""
    c = np.array([centre[0], centre[1], height])
    steps = max(1, int(np.ceil(abs(angle) / ARC_STEP)))
    best, why = None, "no couple was offered"
    for pair in pairs:
        for sides in (arms, arms[::-1]):
            plans = []
            for side, (p, d) in zip(sides, pair):
                arm = robot.arm(side)
                d = np.array([d[0], d[1], 0.0]) / np.hypot(d[0], d[1])
                plan = _plan(world, robot, arm, np.array([p[0], p[1], height]), d, c, angle, steps)
                if plan is None or plan[0] == 0:
                    why = (f"no {arm.name}-arm pose leads to the push at {np.round(p, 3).tolist()} along "
                           f"{np.round(d[:2], 2).tolist()}" if plan is None else
                           f"the {arm.name} arm's arc from {np.round(p, 3).tolist()} leaves its reach at once")
                    break
                plans.append((arm, plan, d))
            if len(plans) == 2:
                n = min(plan[0] for _, plan, _ in plans)
                if best is None or n > best[0]:
                    best = (n, plans, tuple((side, tuple(p), tuple(d)) for side, (p, d) in zip(sides, pair)))
            if best is not None and best[0] == steps:
                break
        if best is not None and best[0] == steps:
            break
    if best is None:
        return Turned(False, why)
    n, plans, chosen = best
    arms_ = [arm for arm, _, _ in plans]
    for arm, (_, above, R, start, _), _ in plans:
        motion.set_fingers(world, robot, arm, [0.015] * len(arm.fingers), steps=12)
        ok, why = motion.approach(world, robot, arm, above, R, [start])
        if ok:
            ok, why = motion.line(world, robot, arm, start, R, pieces=2)
        if not ok:
            _leave(world, robot, arms_, [d for _, _, d in plans])
            return Turned(False, why, 0.0, chosen)
    went, why = 0.0, ""
    for k in range(0, n + 1):
        err = _both(world, robot, arms_, [plan[4][k] for _, plan, _ in plans], PUSH_SPEED)
        if err > BLOCKED:
            why = f"the hands were blocked after {np.degrees(went):.0f} deg (tracking error {err:.3f})"
            break
        went = angle * k / steps
    if not why and n < steps:
        why = f"the turn's arc leaves the arms' reach after {np.degrees(went):.0f} deg"
    _leave(world, robot, arms_, [_rz(went) @ d for _, _, d in plans])
    return Turned(not why, why, float(np.degrees(went)), chosen)


def _rz(t: float) -> np.ndarray:
    c, s = np.cos(t), np.sin(t)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def _leave(world: "World", robot: Robot, arms: list[Arm], dirs: list) -> None:
    """Both hands back off their pushes together, then rise."""
    for lift in (False, True):
        pts, rots = [], []
        for arm, d in zip(arms, dirs):
            p, R = robot.tcp_pose(arm)
            pts.append(p + ([0, 0, 0.12] if lift else -d * RUN_UP))
            rots.append(R)
        qs = _solve_both(robot, arms, pts, rots)
        if not isinstance(qs, str):
            _both(world, robot, arms, qs, 0.6)

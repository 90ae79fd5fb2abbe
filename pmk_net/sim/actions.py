"""The actions a robot executes in the world. The agent says *where* (from what it perceived);
the world does *how*, with physics, and reports the robot's own view of the outcome.

An action is a record of ``pmk_net.wire.actions`` (or its map, parsed through it): ``move``,
``home``, ``gripper``, ``look``, ``push``, ``grasp``, ``place``, ``handover``, ``drive``, their
fields in that module's table. Every call returns an :class:`~pmk_net.wire.actions.ActionResult`
(``ok``, ``reason``, ``action``, ``robot``, ``arm``, ``tcp_position``, ``holding``,
``sim_seconds``; ``drive`` adds ``base`` and, when it stops, ``bumped``);
malformed input raises :class:`BadArguments` before anything moves. TIAGo's ``grasp`` presses its
finger wall to the object (``pmk_net.sim.grasping``) instead of closing its fingers.
"""

from __future__ import annotations

import json
import logging
import math
import time
from dataclasses import replace
from typing import TYPE_CHECKING, Any, Callable, Mapping

import numpy as np

from pmk_net.errors import BadArguments
from pmk_net.geometry import rotation_z
from pmk_net.sim import motion, placing, sweep
from pmk_net.sim.looks import look as _look
from pmk_net.sim.results import result as _result
from pmk_net.sim.grasping import choose_grasp, claw_approach, grasp_frames, held_point, rim_points, unit
from pmk_net.sim.robots import FINGER_WALL, Arm, Robot
from pmk_net.wire.actions import (
    Action, ActionResult, Drive, Grasp, Gripper, Handover, Home, Look, Move, Place, Push, action_from_dict,
)

if TYPE_CHECKING:
    from pmk_net.sim.world import World

__all__ = ["execute", "ACTIONS"]

Result = ActionResult


# -- simple moves --------------------------------------------------------------------------------
def _move(world: "World", robot: Robot, a: Move) -> Result:
    arm = robot.arm(a.arm)
    p = np.array(a.position)
    R = None
    if a.approach is not None:
        R = motion.tool_rotation(unit(np.array(a.approach), "approach"),
                                 a.closing if a.closing is not None else (0, 0, 1))
    ok, why = motion.transit(world, robot, arm, p, R, detour=a.detour)
    return _result(ok, why, a, robot, arm)


def _home(world: "World", robot: Robot, a: Home) -> Result:
    arm = robot.arm(a.arm)
    if a.checked:
        return _home_checked(world, robot, arm, a)
    err = motion.go_home(world, robot, arm)
    ok = err < motion.TRACK_TOL
    return _result(ok, "" if ok else f"blocked on the way home (tracking error {err:.3f})", a, robot, arm)


def _home_checked(world: "World", robot: Robot, arm: Arm, a: Home) -> Result:
    """Home only by a joint-space way checked clear of everything (:func:`sweep.way`: straight or
    over a lifted point; its way round is off, as for looks), else refused with nothing moved: a
    hand left over what it has just set down, where no straight tool line takes it to its rest,
    hid the object's top tag from every camera (generated serve-coffee seed 15)."""
    legs = sweep.way(world, robot, arm, arm.home, budget=0)
    if legs is None:
        return _result(False, f"no clear way home for the {arm.name} arm", a, robot, arm)
    err = motion.follow(world, robot, arm, legs)
    ok = err < motion.TRACK_TOL
    return _result(ok, "" if ok else f"blocked on the way home (tracking error {err:.3f})", a, robot, arm)


def _gripper(world: "World", robot: Robot, a: Gripper) -> Result:
    arm = robot.arm(a.arm)
    if a.open:
        _release(robot, arm)
    motion.set_fingers(world, robot, arm, arm.finger_open if a.open else arm.finger_closed)
    return _result(True, "", a, robot, arm)


# -- grasping ------------------------------------------------------------------------------------
def _release(robot: Robot, arm: Arm) -> None:
    if arm.held is not None:
        robot.client.removeConstraint(arm.held[0])
        _body_collisions(robot, arm, arm.held[1], enable=True)
        arm.held = None
    arm.extra.pop("aim", None)


def _body_collisions(robot: Robot, arm: Arm, body: int, enable: bool) -> None:
    """A held object must not jam against the robot's own arm and body (the fingers still touch)."""
    for link in range(-1, robot.client.getNumJoints(robot.body)):
        if link not in arm.finger_links:
            robot.client.setCollisionFilterPair(robot.body, body, link, -1, int(enable))


def _attach(robot: Robot, arm: Arm, body: int) -> None:
    c = robot.client
    tcp = c.getLinkState(robot.body, arm.tcp, computeForwardKinematics=True)
    obj_pos, obj_orn = c.getBasePositionAndOrientation(body)
    inv_pos, inv_orn = c.invertTransform(tcp[4], tcp[5])
    rel_pos, rel_orn = c.multiplyTransforms(inv_pos, inv_orn, obj_pos, obj_orn)
    cid = c.createConstraint(robot.body, arm.tcp, body, -1, c.JOINT_FIXED, [0, 0, 0], rel_pos, [0, 0, 0],
                             parentFrameOrientation=rel_orn)
    c.changeConstraint(cid, maxForce=200)
    arm.held = (cid, body)
    _body_collisions(robot, arm, body, enable=False)


def _grasped_body(world: "World", robot: Robot, arm: Arm) -> int | None:
    """The movable body the fingers really touch: as many hand links as the model needs (both
    YuMi fingers; any one of TIAGo's, which holds with its palm and fingers)."""
    need = robot.model.grip_contacts
    touching = motion.finger_contacts(robot, arm)
    static = {world.floor} | {b for oid, b in world.bodies.items() if world.scene.object(oid).static}
    for body, links in sorted(touching.items(), key=lambda kv: -len(kv[1])):
        if body not in static and len(links) >= need:
            return body
    return None


def _grasp(world: "World", robot: Robot, a: Grasp) -> Result:
    arm = robot.arm(a.arm)
    g = np.array(a.position)
    lift = a.lift
    slip = a.slip or arm.slip
    if arm.held is not None:
        return _result(False, "the gripper already holds something", a, robot, arm)
    top = a.mode == "top"
    aimed = g
    width = a.width
    closing = unit(np.array(a.closing), "closing") if top and a.closing is not None else None
    # a top grasp of a cup: each rim point clear of the handle in turn, the fingers closing
    # radially there (a closing across the rim at another point knocked the cup, seen)
    tries = rim_points(world, robot, arm, g, closing) if top else [(g, None)]
    plan = None
    # TIAGo's claw: the frames whose way in keeps the hand off the cup, the tables and the other
    # robots first; failing those, the first frame without such a way, as before
    claw = top and robot.model.hand == FINGER_WALL
    for again in (False, True):
        if again:
            if robot.tracking_error(arm.joints, arm.home) <= 0.05:
                break
            motion.go_home(world, robot, arm)  # the solutions found depend on where the arm starts
        fallback: list[tuple] = []
        for rim, radial in tries:
            ai = replace(a, closing=radial.tolist()) if radial is not None else a
            unclear: list[tuple] = []
            plan = choose_grasp(world, robot, arm, grasp_frames(robot, arm, ai, rim), rim, top, lift, width,
                                unclear=unclear if claw else None)
            if plan is None and unclear and not fallback:
                fallback = [unclear[0], rim, ai]
            if plan is not None:
                g, a = (rim if top else held_point(robot, plan[0], rim)), ai
                break
        if plan is None and fallback:
            plan, g, a = fallback
        if plan is not None:
            break
    if plan is None:
        return _result(False, f"no grasp pose at {g.round(3).tolist()} is within the {arm.name} arm's reach",
                       a, robot, arm)
    R, pre, above, then = plan
    motion.set_fingers(world, robot, arm, _opening(arm, width + 0.02), steps=24)
    if top and robot.model.hand == FINGER_WALL:
        ok, why = claw_approach(world, robot, arm, above, R, then, g)
    else:  # by the way choose_grasp checked clear (sim/sweep), else as before
        ok, why = sweep.approach_by(world, robot, arm, above, R,
                                    lambda q: motion.move_joints(world, robot, arm.joints, q)) or \
            motion.approach(world, robot, arm, above, R, then)
    for p in ((pre, then[1]) if ok else ()):
        ok, why = motion.line(world, robot, arm, p, R)
        if not ok:
            break
    if not ok:
        return _result(False, why, a, robot, arm)
    if robot.model.hand == FINGER_WALL:
        # the Hey5's knuckles, driven into an object, throw it (seen at any force): TIAGo holds
        # by pressing its finger wall against the object, and holds only what that touches
        world.step(12)
    else:
        motion.set_fingers(world, robot, arm, arm.finger_closed, steps=60)
    body = _grasped_body(world, robot, arm)
    if body is None:
        motion.set_fingers(world, robot, arm, arm.finger_open, steps=24)
        return _result(False, "the fingers closed on nothing (missed grasp)", a, robot, arm)
    # fault injection: the object slides out of the fingers as the arm lifts
    if slip:
        _finger_collisions(robot, arm, body, enable=False)
    else:
        _attach(robot, arm, body)
    ok, why = motion.line(world, robot, arm, robot.tcp_pose(arm)[0] + np.array([0, 0, lift]), R,
                          tolerate_block=True)
    if slip:
        _finger_collisions(robot, arm, body, enable=True)
        world.step(4)  # contact points come back with the next steps
    mass = robot.client.getDynamicsInfo(body, -1)[0]
    if arm.held is not None and mass > arm.payload:
        _release(robot, arm)
        return _result(False, f"the load exceeds the arm's payload ({mass:.2f} kg > {arm.payload} kg)",
                       a, robot, arm)
    if _grasped_body(world, robot, arm) != body:
        _release(robot, arm)
        motion.set_fingers(world, robot, arm, arm.finger_open, steps=24)
        return _result(False, "the object slipped from the fingers while lifting", a, robot, arm)
    # where the agent aimed, in the tool's frame: a place puts that point where it is asked
    arm.extra["aim"] = (R.T @ (aimed - g)).tolist()
    return _result(True, "" if ok else why, a, robot, arm)


def _finger_collisions(robot: Robot, arm: Arm, body: int, enable: bool) -> None:
    for link in arm.finger_links:
        robot.client.setCollisionFilterPair(robot.body, body, link, -1, int(enable))


def _opening(arm: Arm, width: float) -> list[float]:
    if arm.finger_open == [0.0] * len(arm.finger_open):
        return arm.finger_open
    each = min(max(width / 2, 0.0), arm.finger_open[0])
    return [each] * len(arm.fingers) if width > 0 else arm.finger_open


def _place(world: "World", robot: Robot, a: Place) -> Result:
    arm = robot.arm(a.arm)
    p = np.array(a.position)
    retreat = a.retreat
    if arm.held is None:
        return _result(False, "nothing is held to place", a, robot, arm)
    tcp_held, R_held = robot.tcp_pose(arm)
    # the held object's top above the tool point: where it will stand, the hand must rise past
    over = float(world.client.getAABB(arm.held[1], -1)[1][2]) - float(tcp_held[2])
    # the held object may turn about the vertical on the way: it still stands as it was held
    aim = np.array(arm.extra.get("aim", (0.0, 0.0, 0.0)))
    target = p
    chosen = None
    # first a pose from which the hand also backs out and rises clear of what it set down in
    # straight lines: from one at a joint's limit no straight way out solves, and the moves after
    # it swept the glass off the table in joint space (generated serve-wine seed 13); failing
    # that, any pose that reaches the place, as before
    for way_out in (True, False):
        for t in (0.0, 0.4, -0.4, 0.8, -0.8, 1.2, -1.2):
            R = rotation_z(t) @ R_held
            p = target - R @ aim
            above = p + np.array([0, 0, 0.10])
            then = [p, *placing.way_out(p, R, retreat, p[2] + over)] if way_out else [p]
            if motion.approach_config(robot, arm, above, R, then, tries=1, world=world) is not None:
                chosen = (R, p, above, then)
                break
        if chosen is not None:
            break
    if chosen is None:
        return _result(False, f"the place pose {target.round(3).tolist()} is out of the {arm.name} arm's reach",
                       a, robot, arm)
    R, p, above, then = chosen
    ok, why = motion.approach(world, robot, arm, above, R, then)
    if ok:
        ok, why = motion.line(world, robot, arm, p, R, tolerate_block=True)
    if not ok:
        return _result(False, why, a, robot, arm)
    body = arm.held[1]
    _release(robot, arm)
    motion.set_fingers(world, robot, arm, arm.finger_open, steps=36)
    placing.leave(world, robot, arm, R, retreat, p[2] + over, body)
    still = motion.finger_contacts(robot, arm)
    ok = not any(b not in (world.floor,) for b in still)
    return _result(ok, "" if ok else "the object stayed stuck to the fingers", a, robot, arm)


def _handover(world: "World", robot: Robot, a: Handover) -> Result:
    """Right arm places on a surface, goes home; left arm grasps from there."""
    if not robot.model.hands_over:
        raise BadArguments("action 'handover' needs a two-armed robot")
    placed = _place(world, robot, Place(arm=a.from_arm, position=a.position))
    if not placed.ok:
        return replace(placed, action=a.TYPE, step="place")
    _home(world, robot, Home(arm=a.from_arm))
    took = _grasp(world, robot, replace(a.grasp, arm=a.to_arm))
    return replace(took, action=a.TYPE, step="grasp")


# -- pushing -------------------------------------------------------------------------------------
#: the push's pace (rad/s of the fastest joint, motion.line): at 0.4 the left arm's push of a can
#: off ST1 tipped it over and rolled it 30 cm off the smallTable (generated serve-coffee seed 27,
#: "after the push no camera sees can01"); at 0.15 it slides, standing, to where the push ends
PUSH_SPEED = 0.15


def _push(world: "World", robot: Robot, a: Push) -> Result:
    arm = robot.arm(a.arm)
    contact = np.array(a.contact)
    d = unit(np.array([a.direction[0], a.direction[1], 0.0]), "direction")
    dist = a.distance
    if arm.held is not None:
        return _result(False, "cannot push while holding an object", a, robot, arm)
    # fingers down, half open: the object sits in the fork between the fingertips
    R = motion.tool_rotation((0, 0, -1), np.cross([0, 0, 1], d))
    start = contact - d * 0.05
    if motion.approach_config(robot, arm, start + [0, 0, 0.10], R, [start, contact + d * dist]) is None:
        return _result(False, f"the push from {start.round(3).tolist()} along {d[:2].round(2).tolist()} is out "
                       f"of the {arm.name} arm's reach", a, robot, arm)
    motion.set_fingers(world, robot, arm, _opening(arm, 0.03), steps=12)
    ok, why = motion.approach(world, robot, arm, start + [0, 0, 0.10], R, [start, contact + d * dist])
    if ok:
        ok, why = motion.line(world, robot, arm, start, R, pieces=2)
    if not ok:
        return _result(False, why, a, robot, arm)
    felt: set[int] = set()
    end = contact + d * dist
    pieces = max(2, int(dist / 0.02))
    p0 = robot.tcp_pose(arm)[0]
    for k in range(1, pieces + 1):
        ok, why = motion.line(world, robot, arm, p0 + (end - p0) * k / pieces, R, pieces=1, speed=PUSH_SPEED,
                              tolerate_block=True)
        felt |= set(motion.finger_contacts(robot, arm))
        if not ok:
            break
    # back off first (the fingers may rest on what they pushed), then up
    motion.line(world, robot, arm, robot.tcp_pose(arm)[0] - np.r_[d[:2], 0.0] * 0.04, R, pieces=1,
                tolerate_block=True)
    motion.line(world, robot, arm, robot.tcp_pose(arm)[0] + [0, 0, 0.12], R, pieces=2, tolerate_block=True)
    felt -= {world.floor}
    if not ok:
        return _result(False, why, a, robot, arm)
    if not felt:
        return _result(False, "the fingers met nothing along the push", a, robot, arm)
    return _result(True, "", a, robot, arm)


# -- the mobile base -----------------------------------------------------------------------------
def _drive(world: "World", robot: Robot, a: Drive) -> Result:
    """Turn, drive straight, turn (a differential base), stopping on a collision."""
    if not robot.model.mobile:
        raise BadArguments(f"action 'drive': robot {robot.id} has no mobile base")
    gx, gy, gyaw = a.pose
    pos, yaw = robot.base_frame()
    x, y = pos[0], pos[1]
    heading = math.atan2(gy - y, gx - x) if math.hypot(gx - x, gy - y) > 0.02 else yaw
    ignore = {world.floor} | ({robot.arm(None).held[1]} if robot.arm(None).held else set())
    for kind, target in (("turn", heading), ("line", (gx, gy)), ("turn", gyaw)):
        ok, hit, x, y, yaw = _base_segment(world, robot, kind, target, x, y, yaw, ignore)
        if not ok:
            return _result(False, f"the base bumped into something at ({x:.2f}, {y:.2f}) and stopped", a, robot,
                           base=[float(x), float(y), float(yaw)], bumped=hit)
    return _result(True, "", a, robot, base=[float(x), float(y), float(yaw)])


def _base_segment(world: "World", robot: Robot, kind: str, target: Any, x: float, y: float, yaw: float,
                  ignore: set[int]) -> tuple[bool, list[str], float, float, float]:
    if kind == "turn":
        dyaw = (target - yaw + math.pi) % (2 * math.pi) - math.pi
        n = max(1, int(abs(dyaw) / 0.05))
        poses = [(x, y, yaw + dyaw * k / n) for k in range(1, n + 1)]
    else:
        dx, dy = target[0] - x, target[1] - y
        n = max(1, int(math.hypot(dx, dy) / 0.02))
        poses = [(x + dx * k / n, y + dy * k / n, yaw) for k in range(1, n + 1)]
    for px, py, pyaw in poses:
        robot.set_base_frame(px, py, pyaw)
        world.step(2)
        hit = motion.robot_contacts(robot, ignore)
        if hit:
            names = sorted(oid for oid, b in world.bodies.items() if b in hit) or [str(b) for b in hit]
            robot.set_base_frame(x, y, yaw)
            world.step(2)
            return False, names, x, y, yaw
        x, y, yaw = px, py, pyaw
    return True, [], x, y, yaw


log = logging.getLogger(__name__)

ACTIONS: dict[type[Action], Callable[["World", Robot, Any], Result]] = {
    Move: _move, Home: _home, Gripper: _gripper, Look: _look, Push: _push, Grasp: _grasp,
    Place: _place, Handover: _handover, Drive: _drive,
}


def execute(world: "World", robot: Robot, action: Action | Mapping[str, Any]) -> Result:
    """Run ``action`` (a record, or its map: parsed first, so a bad one moves nothing)."""
    action = action_from_dict(action)
    robot.hold_all()
    t0, wall = world.sim_time, time.perf_counter()
    result = ACTIONS[type(action)](world, robot, action)
    result = replace(result, sim_seconds=round(world.sim_time - t0, 3))
    # every action as sent, in order: the world steps only here, so these lines replay a run in
    # one process (PMK_LOG_LEVEL=10), step for step
    log.debug("act %s %s -> %s %s", robot.id, json.dumps(action.to_dict()), result.ok, result.reason)
    return result

"""Motion primitives with physics: joint moves, straight tool lines, fingers, contacts.

Position control, interpolated in joint space and stepped by the world; every primitive
reports whether the robot got where it was sent (its own joint tracking), never where an
object went.
"""

from __future__ import annotations

import logging
from typing import TYPE_CHECKING, Any, Sequence

import numpy as np

from pmk_net.geometry import quat_to_matrix
from pmk_net.sim.kinematics import IKResult
from pmk_net.sim.robots import Arm, Robot

if TYPE_CHECKING:
    from pmk_net.sim.world import World

__all__ = ["move_joints", "move_tool", "line", "set_fingers", "finger_contacts", "tool_rotation",
           "robot_contacts", "transit", "transit_is_straight", "go_home", "home_pose", "path_hits", "move_clear", "lines_feasible", "approach", "approach_config", "config_hits", "TRACK_TOL"]

log = logging.getLogger(__name__)
#: IK iterations for a waypoint warm-started from its neighbour: those that solve take < 20
WAYPOINT_ITERS = 50
#: joint tracking error (rad or m) below which a move counts as arrived
TRACK_TOL = 0.03
_SPEED = 1.8  # rad/s of the fastest joint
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


def arm_points(robot: Robot, arm: Arm, q: dict[int, float]) -> np.ndarray:
    """Points along the arm's links at ``q`` (twin forward kinematics), 2 cm apart, out to the
    fingertips."""
    kin = robot.kin
    kin.set_joints(q)
    joints = [kin.link_pose(j)[0] for j in arm.joints]
    tcp, R = kin.link_pose(arm.tcp)
    joints += [tcp, tcp + R[:, 0] * arm.extra.get("tip", 0.01)]
    pts = []
    for a, b in zip(joints[1:], joints[2:]):
        n = max(1, int(np.linalg.norm(b - a) / 0.02))
        pts += [a + (b - a) * k / n for k in range(n + 1)]
    return np.array(pts)


def _boxes(world: "World", arm: Arm, margin: float) -> list[tuple[str, np.ndarray, np.ndarray]]:
    """World-frame boxes of every object but the held one; an open box as its floor and walls."""
    held = {arm.held[1]} if arm.held else set()
    boxes = []
    for oid, body in world.bodies.items():
        obj = world.scene.object(oid)
        if body in held or (obj.static and arm.extra.get("spare_furniture")):
            continue
        if obj.shape == "openBox":
            pos, orn = world.client.getBasePositionAndOrientation(body)
            for lo, hi in _wall_boxes(obj, np.array(pos), quat_to_matrix(orn)):
                boxes.append((oid, lo - margin, hi + margin))
            continue
        lo, hi = world.client.getAABB(body, -1)
        boxes.append((oid, np.array(lo) - margin, np.array(hi) + margin))
    return boxes


def _wall_boxes(obj: Any, centre: np.ndarray, R: np.ndarray) -> list[tuple[np.ndarray, np.ndarray]]:
    w, d, h = obj.size
    t = obj.wall
    parts = [((0, 0, -h / 2 + t / 2), (w, d, t)), ((w / 2 - t / 2, 0, 0), (t, d, h)),
             ((-w / 2 + t / 2, 0, 0), (t, d, h)), ((0, d / 2 - t / 2, 0), (w, t, h)),
             ((0, -d / 2 + t / 2, 0), (w, t, h))]
    out = []
    for c, size in parts:
        corners = np.array([[sx * size[0] / 2, sy * size[1] / 2, sz * size[2] / 2]
                            for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) + np.array(c)
        world_pts = corners @ R.T + centre
        out.append((world_pts.min(axis=0), world_pts.max(axis=0)))
    return out


def path_hits(world: "World", robot: Robot, arm: Arm, target: Sequence[float], *, margin: float | None = None,
              samples: int = 10, start: Sequence[float] | None = None) -> list[str]:
    """Objects whose boxes (grown by ``margin``) the arm would sweep through on a straight joint-space
    move to ``target`` (from ``start``, default where it is): the world's own geometry, used to
    execute, never to know."""
    boxes = _boxes(world, arm, arm.extra.get("radius", 0.03) if margin is None else margin)
    pos, orn = robot.base_pose()
    robot.kin.set_base(pos, orn)
    q0 = robot.q()
    begin = np.array([q0[j] for j in arm.joints] if start is None else start, dtype=float)
    goal = np.asarray(target, dtype=float)
    hits: set[str] = set()
    # what the arm already touches where it starts it may leave: only new contacts count
    pts = arm_points(robot, arm, {**q0, **dict(zip(arm.joints, begin))})
    boxes = [(oid, lo, hi) for oid, lo, hi in boxes if not np.any(np.all((pts >= lo) & (pts <= hi), axis=1))]
    for k in range(1, samples + 1):
        q = {**q0, **dict(zip(arm.joints, begin + (goal - begin) * k / samples))}
        pts = arm_points(robot, arm, q)
        for oid, lo, hi in boxes:
            if np.any(np.all((pts >= lo) & (pts <= hi), axis=1)):
                hits.add(oid)
    return sorted(hits)


def config_hits(world: "World", robot: Robot, arm: Arm, q: Sequence[float], margin: float = 0.02,
                spare: Sequence[float] | None = None) -> list[str]:
    """Objects whose boxes the arm is inside at joints ``q`` (but a box holding point ``spare``:
    what is being grasped)."""
    pts = arm_points(robot, arm, {**robot.q(), **dict(zip(arm.joints, q))})
    out = set()
    for oid, lo, hi in _boxes(world, arm, margin):
        if spare is not None and np.all(np.asarray(spare) >= lo) and np.all(np.asarray(spare) <= hi):
            continue
        if np.any(np.all((pts >= lo) & (pts <= hi), axis=1)):
            out.add(oid)
    return sorted(out)


def follow(world: "World", robot: Robot, arm: Arm, legs: Sequence[Sequence[float]]) -> float:
    """Move the arm through the configurations ``legs`` in turn (a way sim/sweep checked clear),
    stopping at the first it is held back on: that leg's tracking error, or the last one's."""
    err = 0.0
    for leg in legs:
        err = move_joints(world, robot, arm.joints, leg)
        if err >= TRACK_TOL:
            break
    return err


def move_clear(world: "World", robot: Robot, arm: Arm, target: Sequence[float]) -> float:
    """A joint-space move that detours over the top when the straight one would sweep through things."""
    if path_hits(world, robot, arm, target):
        now, R_now = robot.tcp_pose(arm)
        kin = robot.kin
        kin.set_joints({**robot.q(), **dict(zip(arm.joints, target))})
        goal_p, goal_R = kin.link_pose(arm.tcp)
        for lift in (0.12, 0.2, 0.3):
            via = (now + goal_p) / 2 + np.array([0.0, 0.0, lift + abs(now[2] - goal_p[2]) / 2])
            for R in (R_now, goal_R, None):
                ik = robot.kin_solve(arm, via, R, restarts=3)
                if (ik.ok and not path_hits(world, robot, arm, ik.q)
                        and not path_hits(world, robot, arm, target, start=ik.q)):
                    move_joints(world, robot, arm.joints, ik.q)
                    return move_joints(world, robot, arm.joints, target)
        # two waypoints: straight up from here, then high above the goal
        for lift in (0.2, 0.3):
            a = robot.kin_solve(arm, now + np.array([0.0, 0.0, lift]), None, restarts=3)
            b = robot.kin_solve(arm, goal_p + np.array([0.0, 0.0, lift]), goal_R, restarts=3)
            if (a.ok and b.ok and not path_hits(world, robot, arm, a.q)
                    and not path_hits(world, robot, arm, b.q, start=a.q)
                    and not path_hits(world, robot, arm, target, start=b.q)):
                move_joints(world, robot, arm.joints, a.q)
                move_joints(world, robot, arm.joints, b.q)
                return move_joints(world, robot, arm.joints, target)
        log.info("no clear way found for the %s arm of %s: moving straight", arm.name, robot.id)
    return move_joints(world, robot, arm.joints, target)


def move_tool(world: "World", robot: Robot, arm: Arm, position: Sequence[float], rotation: np.ndarray | None,
              *, restarts: int = 4) -> tuple[bool, str, IKResult]:
    """Free joint-space move of the tool to a pose; (ok, reason, ik)."""
    ik = robot.kin_solve(arm, position, rotation, restarts=restarts)
    if not ik.ok:
        return False, (f"pose out of reach of the {arm.name} arm (IK misses by "
                       f"{ik.position_error * 1000:.1f} mm, {np.degrees(ik.rotation_error):.1f} deg)"), ik
    err = move_clear(world, robot, arm, ik.q)
    if err > TRACK_TOL:
        return False, f"the {arm.name} arm was blocked on its way (tracking error {err:.3f})", ik
    return True, "", ik


def transit(world: "World", robot: Robot, arm: Arm, position: Sequence[float], rotation: np.ndarray | None,
            *, clearance: float = 0.05, then: Sequence[Sequence[float]] = (), detour: bool = True) -> tuple[bool, str]:
    """Up, across and down in straight tool lines: a table-top transit that keeps the tool above
    what it passes over (joint-space sweeps knocked boxes over, seen). ``then``: the points the
    tool goes on to in straight lines afterwards, which the chosen way must leave reachable."""
    now, R_now = robot.tcp_pose(arm)
    goal = np.asarray(position, dtype=float)
    R_goal = R_now if rotation is None else rotation
    top = max(now[2], goal[2])
    for z_safe in (top + clearance, top, top + 2.5 * clearance, top + 4 * clearance):
        if _across(world, robot, arm, now, R_now, goal, R_goal, z_safe, then):
            return line(world, robot, arm, goal, R_goal, pieces=3)
    if not detour:
        # the detours below swing a held object through whatever is near (seen: a cup knocked
        # askew in the hand on the way home over the table); the caller chooses another way
        return False, f"no straight way to {np.round(goal, 3).tolist()} for the {arm.name} arm"
    # a straight transit is out of reach: via the home pose, whose way out is known to be clear
    if go_home(world, robot, arm) < TRACK_TOL:
        now, R_now = robot.tcp_pose(arm)
        top = max(now[2], goal[2])
        for z_safe in (top, top + 2.5 * clearance, top + 4 * clearance):
            if _across(world, robot, arm, now, R_now, goal, R_goal, z_safe, then):
                return line(world, robot, arm, goal, R_goal, pieces=3)
    # last resort, a joint-space move: high above the goal, then straight down
    high = goal + np.array([0.0, 0.0, 3 * clearance])
    if robot.kin_solve(arm, high, rotation).ok:
        ok, why, _ = move_tool(world, robot, arm, high, rotation)
        return line(world, robot, arm, goal, R_goal, pieces=3) if ok else (ok, why)
    ok, why, _ = move_tool(world, robot, arm, goal, rotation)
    return ok, why


def home_pose(robot: Robot, arm: Arm) -> tuple[np.ndarray, np.ndarray]:
    """The tool pose of the arm's home configuration (forward kinematics on the twin)."""
    pos, orn = robot.base_pose()
    robot.kin.set_base(pos, orn)
    robot.kin.set_joints({**robot.q(), **dict(zip(arm.joints, arm.home))})
    return robot.kin.link_pose(arm.tcp)


def go_home(world: "World", robot: Robot, arm: Arm) -> float:
    """Home in straight lines (up, across, down) when they solve, else up and in joint space."""
    p, R = home_pose(robot, arm)
    now, R_now = robot.tcp_pose(arm)
    top = max(now[2], p[2])
    if not any(_across(world, robot, arm, now, R_now, p, R, z) for z in (top + 0.05, top, top + 0.15)):
        up = now + np.array([0.0, 0.0, 0.12])
        if robot.kin_solve(arm, up, R_now, restarts=0).ok:
            line(world, robot, arm, up, R_now, pieces=2, tolerate_block=True)
    return move_clear(world, robot, arm, arm.home)


def lines_feasible(robot: Robot, arm: Arm, start: Sequence[float], start_q: Sequence[float],
                   R: np.ndarray, points: Sequence[Sequence[float]]) -> bool:
    """Whether straight tool lines through ``points`` at a fixed ``R`` solve from ``start_q``."""
    plan = [(np.asarray(p, dtype=float), R, R, 3) for p in points]
    return _plan_feasible(robot, arm, np.asarray(start, dtype=float), R, plan, start_q=start_q)


def approach_config(robot: Robot, arm: Arm, above: Sequence[float], R: np.ndarray,
                    then: Sequence[Sequence[float]], tries: int = 3,
                    world: "World | None" = None) -> tuple[float, ...] | None:
    """Joints that put the tool at ``above`` from which straight lines through ``then`` solve."""
    for seed in range(tries):
        ik = robot.kin_solve(arm, above, R, restarts=3, seed=seed)
        if ik.ok and lines_feasible(robot, arm, above, ik.q, R, then) and not (
                world is not None and config_hits(world, robot, arm, ik.q)):
            return ik.q
    return None


def approach(world: "World", robot: Robot, arm: Arm, above: Sequence[float], R: np.ndarray,
             then: Sequence[Sequence[float]]) -> tuple[bool, str]:
    """Get the tool to ``above`` in a configuration from which the straight lines through
    ``then`` are within reach: a joint-space move that detours over obstacles."""
    q = approach_config(robot, arm, above, R, then, world=world)
    if q is None:
        return False, f"no {arm.name}-arm pose above {np.round(above, 3).tolist()} leads straight on to the goal"
    err = move_clear(world, robot, arm, q)
    if err > TRACK_TOL:
        return False, f"the {arm.name} arm was blocked on its way (tracking error {err:.3f})"
    return True, ""


def transit_is_straight(robot: Robot, arm: Arm, position: Sequence[float], rotation: np.ndarray,
                        clearance: float = 0.05, then: Sequence[Sequence[float]] = ()) -> bool:
    """Whether :func:`transit` to this pose can go in straight lines from where the arm is now."""
    now, R_now = robot.tcp_pose(arm)
    goal = np.asarray(position, dtype=float)
    top = max(now[2], goal[2])
    for z_safe in (top + clearance, top + 3 * clearance):
        if any(_plan_feasible(robot, arm, now, R_now, plan)
               for plan in _plans(now, R_now, goal, rotation, z_safe, then)):
            return True
    return False


def _plans(now: np.ndarray, R_now: np.ndarray, goal: np.ndarray, R_goal: np.ndarray, z_safe: float,
           then: Sequence[Sequence[float]] = ()) -> list[list[tuple[np.ndarray, np.ndarray, np.ndarray, int]]]:
    """Up, across turning on the way; up, turn, across; up, across, turn; each then down to the
    goal and on through ``then``."""
    up = np.array([now[0], now[1], z_safe])
    over = np.array([goal[0], goal[1], z_safe])
    n = max(3, int(np.linalg.norm(over - up) / 0.04) + 1)
    tail = [(goal, R_goal, R_goal, 3)] + [(np.asarray(p, dtype=float), R_goal, R_goal, 3) for p in then]
    return [[(up, R_now, R_now, 2), (over, R_now, R_goal, n), *tail],
            [(up, R_now, R_now, 2), (up, R_now, R_goal, 4), (over, R_goal, R_goal, n), *tail],
            [(up, R_now, R_now, 2), (over, R_now, R_now, n), (over, R_now, R_goal, 4), *tail]]


def _across(world: "World", robot: Robot, arm: Arm, now: np.ndarray, R_now: np.ndarray, goal: np.ndarray,
            R_goal: np.ndarray, z_safe: float, then: Sequence[Sequence[float]] = ()) -> bool:
    """Up to ``z_safe``, across to above ``goal`` (turning on the way, first or last); False, with
    nothing moved, when no such plan solves on the kinematic twin."""
    for plan in _plans(now, R_now, goal, R_goal, z_safe, then):
        if _plan_feasible(robot, arm, now, R_now, plan):
            for target, R_from, R_to, pieces in plan[:-1 - len(then)]:
                line(world, robot, arm, target, R_to, pieces=pieces, rotate_from=R_from, tolerate_block=True)
            return True
    return False


def _plan_feasible(robot: Robot, arm: Arm, start: np.ndarray, R_start: np.ndarray,
                   plan: list[tuple[np.ndarray, np.ndarray, np.ndarray, int]],
                   start_q: Sequence[float] | None = None) -> bool:
    q = robot.q()
    if start_q is not None:
        q.update(zip(arm.joints, start_q))
    kin = robot.kin
    pos, orn = robot.base_pose()
    kin.set_base(pos, orn)
    p0 = start
    for target, R_from, R_to, pieces in plan:
        for k in range(1, pieces + 1):
            p = p0 + (target - p0) * k / pieces
            ik = kin.solve(arm.tcp, arm.joints, p, _slerp(R_from, R_to, k / pieces), q, restarts=0,
                           elbow=arm.elbow, iters=WAYPOINT_ITERS)
            if not ik.ok and not (ik.position_error < 0.004 and ik.rotation_error < 0.05):
                return False
            q.update(zip(arm.joints, ik.q))
        p0 = target
    return True


def _slerp(Ra: np.ndarray, Rb: np.ndarray, s: float) -> np.ndarray:
    from pmk_net.sim.kinematics import rotation_error

    w = rotation_error(Rb, Ra) * s
    angle = float(np.linalg.norm(w))
    if angle < 1e-9:
        return Ra
    k = w / angle
    K = np.array([[0, -k[2], k[1]], [k[2], 0, -k[0]], [-k[1], k[0], 0]])
    return (np.eye(3) + np.sin(angle) * K + (1 - np.cos(angle)) * K @ K) @ Ra


def line(world: "World", robot: Robot, arm: Arm, goal: Sequence[float], rotation: np.ndarray | None, *,
         pieces: int = 4, speed: float = 0.6, tolerate_block: bool = False,
         rotate_from: np.ndarray | None = None) -> tuple[bool, str]:
    """Move the tool in a straight line to ``goal`` through ``pieces`` IK waypoints (turning from
    ``rotate_from`` to ``rotation`` on the way when given)."""
    start, _ = robot.tcp_pose(arm)
    goal = np.asarray(goal, dtype=float)
    for k in range(1, pieces + 1):
        p = start + (goal - start) * k / pieces
        R = rotation if rotate_from is None or rotation is None else _slerp(rotate_from, rotation, k / pieces)
        ik = robot.kin_solve(arm, p, R, restarts=0, iters=WAYPOINT_ITERS)
        if not ik.ok:
            ik = robot.kin_solve(arm, p, R, restarts=0)
        # a few millimetres off a waypoint is still a straight enough line
        if not ik.ok and not (ik.position_error < 0.004 and ik.rotation_error < 0.05):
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

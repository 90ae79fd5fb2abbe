"""Where a grasp goes: tool frames for lateral and top grasps, the YuMi's cup-rim point, TIAGo's
palm pocket, and the checks that the whole approach is reachable and sweeps through nothing.

The world's own geometry is used here only to execute (the "how" of an action), never to know.
"""

from __future__ import annotations

import logging
import math
from typing import TYPE_CHECKING, Any

import numpy as np

from pmk_net.errors import BadArguments
from pmk_net.geometry import quat_to_matrix
from pmk_net.sim import motion, sweep
from pmk_net.sim.robots import FINGER_WALL, Arm, Robot
from pmk_net.wire.actions import Grasp

if TYPE_CHECKING:
    from pmk_net.sim.world import World

log = logging.getLogger(__name__)


def unit(v: np.ndarray, what: str) -> np.ndarray:
    n = float(np.linalg.norm(v))
    if n < 1e-9:
        raise BadArguments(f"{what} must be a non-zero direction")
    return v / n


def shoulder(robot: Robot, arm: Arm) -> np.ndarray:
    s = robot.client.getLinkState(robot.body, arm.joints[1], computeForwardKinematics=True)
    return np.array(s[4])


def _horizontal_from(robot: Robot, arm: Arm, point: np.ndarray) -> np.ndarray:
    d = point - shoulder(robot, arm)
    d[2] = 0.0
    return unit(d, "the direction from the arm to the point")


def grasp_frames(robot: Robot, arm: Arm, a: Grasp, g: np.ndarray) -> list[np.ndarray]:
    mode = a.mode
    wall = robot.model.hand == FINGER_WALL
    if mode == "top" and wall:
        return _claw_frames(robot, arm, a, g)
    if mode == "top":
        closing = np.array(a.closing) if a.closing is not None else _horizontal_from(robot, arm, g)
        return [motion.tool_rotation((0, 0, -1), closing), motion.tool_rotation((0, 0, -1), -closing)]
    if wall:
        return _palm_frames(robot, arm, a, g)
    if a.approach is not None:
        apps = [unit(np.array(a.approach), "approach")]
    else:  # from the arm's shoulder first, then turned either way (clear of box walls, say)
        base = _horizontal_from(robot, arm, g)
        apps = [_rot_z(base, t) for t in (0.0, 0.5, -0.5)]
    frames = []
    # each heading level, then tilted down when the level one is out of reach; the steep tilt
    # only after every heading's gentler ones (first it took seed 4's glass, which a turned
    # level hold had taken before, and the glass fell when set down)
    for pitches in (PITCHES[:-1], PITCHES[-1:]):
        for app in apps:
            for pitch in pitches:
                d = app.copy()
                d[2] = 0.0
                d = unit(d, "approach") * math.cos(pitch) + np.array([0, 0, -math.sin(pitch)])
                for up in (1, -1):
                    frames.append(motion.tool_rotation(d, np.cross([0, 0, up], d)))
    return frames


#: a lateral grasp's tilts of the approach below level (rad), tried in order: level, a little
#: down when level is out of reach, and steeply down (57 degrees), which brings the wrist and
#: forearm over the walls of a box the drink stands in (seeds 1, 3, 5 of the generated serve-wine
#: layouts: no level or 0.35-rad pose kept the arm out of the box's walls; bench/competence.py)
PITCHES = (0.0, 0.35, 1.0)
#: a hold that steep sits this much lower on the grasp part: at the part's own height the
#: gripper's body, 6 cm up the approach, runs into what overhangs the part (a wineglass's bowl
#: 3 cm above its stem's grasp point: the glass was tipped 10 degrees and fell when set down)
STEEP_DROP = 0.04


def held_point(robot: Robot, R: np.ndarray, g: np.ndarray) -> np.ndarray:
    """Where a two-finger hand's tool point goes for a lateral grasp aimed at ``g`` with
    rotation ``R``: ``g``, or :data:`STEEP_DROP` lower for a steep approach."""
    if robot.model.hand != FINGER_WALL and -0.95 < R[2, 0] < -0.7:
        return g - np.array([0.0, 0.0, STEEP_DROP])
    return g


#: TIAGo's Hey5 hand, measured in its grasping frame from its links' boxes: the fingers form a
#: wall at y = -0.014 (8 mm thick) from x = 0 to 0.06, spread over z = -0.07..0.064, thumb at
#: z = +0.1; the first knuckles curl the tips 37 mm towards +y.
HAND_WALL_Y, HAND_POCKET_X, THUMB_REACH = -0.006, 0.03, 0.11
#: TIAGo's top (claw) grasp of a rim: the fingers hang down outside the wall with the rim this
#: far along them from the grasping frame, and come in from this far out before they press
CLAW_RIM_X, CLAW_GAP = 0.02, 0.015


def _target(world: "World", g: np.ndarray) -> tuple[Any, np.ndarray] | None:
    """The movable object whose box holds ``g`` and its body's centre (the world's geometry, for
    "how")."""
    found = _target_body(world, g)
    return None if found is None else found[:2]


def _target_body(world: "World", g: np.ndarray) -> tuple[Any, np.ndarray, int] | None:
    for oid, body in world.bodies.items():
        obj = world.scene.object(oid)
        if obj.static:
            continue
        lo, hi = (np.array(v) for v in world.client.getAABB(body, -1))
        if np.all(g >= lo - 1e-3) and np.all(g <= hi + 1e-3):
            return obj, np.array(world.client.getBasePositionAndOrientation(body)[0]), body
    return None


#: how far the hand keeps from the object it takes, but where its finger wall presses (m)
HAND_CLEAR = 0.004


def hand_touches(robot: Robot, arm: Arm, q: tuple[float, ...], body: int, links: list[int],
                 margin: float = HAND_CLEAR) -> list[int]:
    """Which of ``links`` come within ``margin`` of ``body`` with the arm at joints ``q``: the
    simulator's own collision shapes (the joints are set for the query and put back)."""
    hits = _touching(robot, arm, [q], [body], set(links), margin)
    return [k for k in links if k in hits]


def _touching(robot: Robot, arm: Arm, configs: list[tuple[float, ...]], bodies: list[int], links: set[int],
              margin: float = HAND_CLEAR) -> set[int]:
    """The links of ``links`` within ``margin`` of any of ``bodies`` at the first of ``configs``
    where there are any (the joints put back after)."""
    c = robot.client
    saved = [c.getJointState(robot.body, j)[:2] for j in arm.joints]
    try:
        for q in configs:
            for j, v in zip(arm.joints, q):
                c.resetJointState(robot.body, j, v)
            for b in bodies:
                near = {p[3] for p in c.getClosestPoints(robot.body, b, margin)} & links
                if near:
                    return near
        return set()
    finally:
        for j, (v, w) in zip(arm.joints, saved):
            c.resetJointState(robot.body, j, v, w)


def _sweep_touches(robot: Robot, arm: Arm, start: np.ndarray, goal: np.ndarray, bodies: list[int],
                   samples: int = 40) -> bool:
    """Whether the hand comes near any of ``bodies`` on the straight joint-space move start -> goal."""
    configs = [tuple(start + (goal - start) * k / samples) for k in range(1, samples + 1)]
    return bool(_touching(robot, arm, configs, bodies, set(arm.finger_links)))


#: heights over where the hand starts, over the midpoint and over the approach's first point,
#: through which a claw's way in may pass
CLAW_LIFTS = (0.1, 0.2)


def _furniture(world: "World", robot: Robot, body: int) -> list[int]:
    # the object, the furniture and the other robots: the arm's own check spares TIAGo's
    # tables, and the palm came down on the servingTable's top on the way (then the arm swung
    # into the cup); from SV1's side by the YuMi the hand ran into the YuMi's left arm (seen)
    return ([body] + [b for oid, b in world.bodies.items() if world.scene.object(oid).static]
            + [r.body for r in world.robots.values() if r is not robot])


def _via(robot: Robot, arm: Arm, p: np.ndarray, near: tuple[float, ...]) -> tuple[float, ...] | None:
    """Joints that put the tool at ``p``, the hand any way round (held as the grasp holds it,
    none was in reach near the base), solved from ``near``."""
    pos, orn = robot.base_pose()
    robot.kin.set_base(pos, orn)
    ik = robot.kin.solve(arm.tcp, arm.joints, p, None, {**robot.q(), **dict(zip(arm.joints, near))},
                         restarts=0, elbow=arm.elbow)
    return ik.q if ik.ok else None


def claw_way(world: "World", robot: Robot, arm: Arm, q: tuple[float, ...], above: np.ndarray,
             g: np.ndarray) -> list[tuple[float, ...]] | None:
    """The joint configurations a claw grasp's approach goes through to ``q`` (the tool at
    ``above``), each leg a straight joint-space move on which no hand link comes within
    :data:`HAND_CLEAR` of the object, the furniture or another robot (the simulator's own shapes): straight,
    or through a point lifted over where the hand starts, over the midpoint or over ``above``.
    ``None``: none found. The straight joint move swung the hand in an arc down onto the
    servingTable, and the arm, held back there, swung into the cup, whose handle the thumb hit
    (seed 4 of the generated serve-coffee layouts: the cup thrown off the table)."""
    found = _target_body(world, g)
    if found is None:
        return [q]
    bodies = _furniture(world, robot, found[2])
    now = tuple(robot.q()[j] for j in arm.joints)
    key = (robot.body, now, tuple(np.round(q, 4)), tuple(np.round(above, 4)), tuple(np.round(found[1], 4)))
    if key in _WAYS:
        return _WAYS[key]

    def clear(a: tuple[float, ...], b: tuple[float, ...]) -> bool:
        return not _sweep_touches(robot, arm, np.array(a), np.array(b), bodies)

    way = None
    if clear(now, q):
        way = [q]
    else:
        start = np.asarray(robot.tcp_pose(arm)[0], dtype=float)
        ups = [np.array([0.0, 0.0, h]) for h in CLAW_LIFTS]
        # the hand as it is, lifted; then as the grasp will turn it, near where it starts (the
        # wrist turns high over the robot's side); then over the approach's first point
        mids = [p for u in ups for p in (start + u, (start + above) / 2 + u)]
        for p, near in ([(p, now) for p in mids] + [(p, q) for p in mids]
                        + [(np.asarray(above) + u, q) for u in ups]):
            v = _via(robot, arm, p, near)
            if v is not None and clear(now, v) and clear(v, q):
                way = [v, q]
                break
    if len(_WAYS) > 64:
        _WAYS.clear()
    _WAYS[key] = way
    return way


#: claw_way's answers, for the grasp that executes the frame it chose (the same joints)
_WAYS: dict[tuple, list[tuple[float, ...]] | None] = {}


def claw_approach(world: "World", robot: Robot, arm: Arm, above: np.ndarray, R: np.ndarray,
                  then: list[np.ndarray], g: np.ndarray) -> tuple[bool, str]:
    """Get TIAGo's hand to ``above`` for a claw grasp along :func:`claw_way` (when there is
    none, as before: ``motion.move_clear``'s detour over the arm's boxes)."""
    q = motion.approach_config(robot, arm, above, R, then, tries=3, world=world)
    if q is None:
        return False, f"no {arm.name}-arm pose above {np.round(above, 3).tolist()} leads straight on to the goal"
    way = claw_way(world, robot, arm, q, above, g)
    found = _target_body(world, g)
    for cfg in way or [q]:
        # the arm's own check (points along its links in boxes grown 8 cm) counts the object
        # itself, and its detour over it came down beside the cup too: a clear leg goes straight
        if way is not None and found is not None and \
                set(motion.path_hits(world, robot, arm, cfg)) <= {found[0].id}:
            err = motion.move_joints(world, robot, arm.joints, cfg)
        else:
            err = motion.move_clear(world, robot, arm, cfg)
        if err > motion.TRACK_TOL:
            return False, f"the {arm.name} arm was blocked on its way (tracking error {err:.3f})"
    return True, ""


def claw_clear(robot: Robot, arm: Arm, configs: list[tuple[float, ...]], body: int) -> bool:
    """A claw grasp's way keeps the hand off the object but for its finger wall at the end: on
    the way down beside the rim (the first three configurations: above, halfway, the pre-grasp)
    no hand link comes near it, and pressed in, the thumb and palm stay clear (a cup's handle
    stands out 2.4 cm from the wall; on the thumb's side the thumb came down on it)."""
    hand = list(arm.finger_links)
    wall = set(arm.extra.get("wall_links", hand))
    if any(hand_touches(robot, arm, q, body, hand) for q in configs[:3]):
        return False
    off = [k for k in hand if k not in wall]
    return not any(hand_touches(robot, arm, q, body, off) for q in configs[3:5])


def _palm_point(world: "World", R: np.ndarray, g: np.ndarray, width: float) -> np.ndarray:
    """The grasping frame's position for TIAGo: the object's axis in front of the finger wall,
    halfway along the fingers, at a height the fingers cover and the thumb clears."""
    found = _target(world, g)
    axis, r = g.copy(), width / 2
    if found is not None:
        obj, centre = found
        r = max(obj.size[0], obj.size[1]) / 2 if obj.shape != "cup" else obj.size[0] / 2
        bottom, height = centre[2] - obj.size[2] / 2, obj.size[2]
        axis = np.array([centre[0], centre[1], bottom + max(0.6 * height, THUMB_REACH if R[2, 2] < 0 else 0.075)])
    local = np.array([HAND_POCKET_X, HAND_WALL_Y + r - 0.002, 0.0])  # pressed 2 mm into it
    return axis - R @ local


def _palm_frames(robot: Robot, arm: Arm, a: Grasp, g: np.ndarray) -> list[np.ndarray]:
    """TIAGo: the fingers' wall (normal along the tool's y) faces the object, level and across
    it, so that curling them wraps it; the thumb down first (the frames that held in tests)."""
    base = unit(np.array(a.approach), "approach") if a.approach is not None else _horizontal_from(robot, arm, g)
    frames = []
    for up in (-1.0, 1.0):
        for t in (0.0, 0.4, -0.4, 0.8, -0.8):
            d = unit(_rot_z(np.array([base[0], base[1], 0.0]), t), "approach")
            z = np.array([0.0, 0.0, up])
            frames.append(np.column_stack([np.cross(d, z), d, z]))
    return frames


def _claw_frames(robot: Robot, arm: Arm, a: Grasp, g: np.ndarray) -> list[np.ndarray]:
    """TIAGo's top grasp of a rim: the fingers point down (tool x), the finger wall's normal
    (tool y) horizontal towards the object's axis, pressed against the outside of its wall near
    the top. The side first: where the agent aims (``closing`` points from the axis to the rim
    point), then turned either way."""
    out = unit(np.array(a.closing), "closing") if a.closing is not None else -_horizontal_from(robot, arm, g)
    frames = []
    for t in (0.0, 0.5, -0.5, 1.0, -1.0):
        n = -_rot_z(np.array([out[0], out[1], 0.0]), t)
        n = unit(n, "closing")
        down = np.array([0.0, 0.0, -1.0])
        frames.append(np.column_stack([down, n, np.cross(down, n)]))
    return frames


def _claw_point(world: "World", R: np.ndarray, g: np.ndarray) -> np.ndarray | None:
    """The grasping frame's position for :func:`_claw_frames`: the wall pressed 2 mm into the
    object's side, the rim ``CLAW_RIM_X`` along the fingers."""
    found = _target(world, g)
    if found is None:
        return None
    obj, centre = found
    r = obj.size[0] / 2 if obj.shape == "cup" else max(obj.size[0], obj.size[1]) / 2
    rim = np.array([centre[0], centre[1], centre[2] + obj.size[2] / 2])
    return rim - R @ np.array([CLAW_RIM_X, HAND_WALL_Y + r - 0.002, 0.0])


def _rot_z(v: np.ndarray, t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def choose_grasp(world: "World", robot: Robot, arm: Arm, frames: list[np.ndarray], g: np.ndarray, top: bool,
                  lift: float, width: float = 0.0, unclear: list | None = None
                  ) -> tuple[np.ndarray, np.ndarray, np.ndarray, list[np.ndarray]] | None:
    """The first grasp frame reachable through its whole approach (above, pre-grasp, grasp,
    lift) whose arm sweeps through no other object's box. With ``unclear`` given, TIAGo's claw
    also needs a way in that keeps its hand off the object, the furniture and the other robots
    (:func:`claw_way`); the plans of the frames that have none are added to ``unclear``."""
    wall = robot.model.hand == FINGER_WALL
    for R in frames:
        tcp, approach, back, rise = g, R[:, 0], 0.08, (0.0 if top else 0.18)
        if wall and top:  # down beside the rim, then in against the wall
            claw = _claw_point(world, R, g)
            if claw is None:
                return None
            tcp, approach, back, rise = claw, R[:, 1], CLAW_GAP, 0.18
        elif wall:
            tcp, approach = _palm_point(world, R, g, width), R[:, 1]
        elif not top:
            tcp = held_point(robot, R, g)
        pre = tcp - approach * back
        above = pre + np.array([0, 0, rise])
        then = [pre, tcp, tcp + np.array([0.0, 0.0, lift])]
        q = motion.approach_config(robot, arm, above, R, then, tries=3, world=world)
        if q is None:
            continue
        configs = _chain(robot, arm, q, R, above, then)
        if _approach_hits(world, robot, arm, configs, g):
            continue
        if wall and top and (found := _target_body(world, g)) and not claw_clear(robot, arm, configs, found[2]):
            continue
        if wall and top and unclear is not None and claw_way(world, robot, arm, q, above, g) is None:
            unclear.append((R, pre, above, then))
            continue
        # a two-finger hand's joint-space way to ``above``, checked densely with the real shapes
        # (sim/sweep; kept for the grasp to take): a frame with none is passed over before
        # anything moves, so that no pose left means "no grasp pose" and PMK records it (the
        # left arm's approach to a cup in the box swung into the box or the other arm, "blocked
        # on its way" at a tracking error of 0.95 rad three times: generated serve-coffee 25, 26)
        if not wall and sweep.grasp_way(world, robot, arm, q, R, above) is None:
            continue
        return R, pre, above, then
    return None



def _chain(robot: Robot, arm: Arm, q: tuple[float, ...], R: np.ndarray, start: np.ndarray,
           points: list[np.ndarray]) -> list[tuple[float, ...]]:
    """The joints along straight lines from ``start`` (where ``q`` puts the tool) through
    ``points``, solved in order as the lines will go: each end and midpoint."""
    out, cur = [q], robot.q()
    cur.update(zip(arm.joints, q))
    pos, orn = robot.base_pose()
    robot.kin.set_base(pos, orn)
    prev = np.asarray(start, dtype=float)
    for p in points:
        for target in ((prev + p) / 2, p):
            ik = robot.kin.solve(arm.tcp, arm.joints, target, R, cur, restarts=0, elbow=arm.elbow,
                                 iters=motion.WAYPOINT_ITERS)
            cur.update(zip(arm.joints, ik.q))
            out.append(ik.q)
        prev = np.asarray(p, dtype=float)
    return out


def _approach_hits(world: "World", robot: Robot, arm: Arm, configs: list[tuple[float, ...]], g: np.ndarray) -> bool:
    """Whether the arm, at the approach's configurations, is inside any object's box but the one
    being grasped (the box containing ``g``; an open box counts by its walls)."""
    return any(motion.config_hits(world, robot, arm, q, margin=0.01, spare=g) for q in configs)


def rim_points(world: "World", robot: Robot, arm: Arm, g: np.ndarray,
                closing: np.ndarray | None = None) -> list[tuple[np.ndarray, np.ndarray | None]]:
    """A top grasp aimed at a cup's axis closes on its wall: the points of the rim clear of the
    handle, nearest the arm first, each with the radial direction the fingers close along (the
    world's "how", from the cup's own geometry). With ``closing`` given, the rim points on that
    line only. Anything but a cup: ``[(g, None)]``."""
    for oid, body in world.bodies.items():
        obj = world.scene.object(oid)
        if obj.shape != "cup":
            continue
        pos, orn = world.client.getBasePositionAndOrientation(body)
        centre = np.array(pos)
        if np.linalg.norm(centre[:2] - g[:2]) >= obj.size[0] / 4:
            continue
        toward = -_horizontal_from(robot, arm, centre)
        handle = quat_to_matrix(orn) @ np.array([0.0, -1.0, 0.0])  # pmk_net.sim.bodies puts it at -y
        r = obj.size[0] / 2 - min(obj.wall, 0.006) / 2
        if closing is not None:
            c = np.array([closing[0], closing[1], 0.0])
            c = unit(c, "closing")
            dirs = sorted((c, -c), key=lambda d: -float(d @ toward))
        else:
            dirs = [_rot_z(toward, t) for t in (0.0, 0.6, -0.6, 1.2, -1.2, 1.8, -1.8)]
        out = [(np.array([centre[0] + d[0] * r, centre[1] + d[1] * r, g[2]]), d) for d in dirs
               if d[:2] @ handle[:2] < math.cos(0.9)]  # the fingers stay clear of the handle
        if out:
            return out
    return [(g, None)]

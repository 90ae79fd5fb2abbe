"""After a place: the open hand's way out, clear of what it has just set down.

Out the way it came in and up past the object's top, in straight tool lines
(:func:`way_out`); where those do not solve from the place pose (a joint at its limit), one
joint-space move to a pose above the object whose path keeps every point of the arm out of the
object's box (:func:`clear_of`). The general joint-space moves of :mod:`pmk_net.sim.motion` spare
the boxes the arm already stands in or beside, so the object a hand has just let go of is not
among what they avoid: after a place on generated serve-wine seeds 13 and 17 the world's detour
via home threw the glass off the smallTable, and no camera saw it where it had been put.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Sequence

import numpy as np

from pmk_net.sim import motion

if TYPE_CHECKING:
    from pmk_net.sim.robots import Arm, Robot
    from pmk_net.sim.world import World

__all__ = ["CLEAR_ABOVE", "MARGIN", "way_out", "leave", "clear_of"]

#: the open hand rises to this far above the top of what it set down (m)
CLEAR_ABOVE = 0.05
#: a joint-space way out keeps the arm's points this far outside the object's box (m), or as far
#: as they start from it
MARGIN = 0.02


def way_out(at: Sequence[float], R: np.ndarray, retreat: float, top: float) -> list[np.ndarray]:
    """Where the open hand goes after a place at ``at``: out the way it came in (a steep lateral
    hold too: straight up, its open fingers would run up the stem into the bowl and tip the glass
    over; a top grasp's is straight up anyway), then up, past ``top`` of what it set down.

    >>> R = np.array([[1.0, 0, 0], [0, 1.0, 0], [0, 0, 1.0]])   # approach +x, level
    >>> [p.round(3).tolist() for p in way_out([0.0, 0.4, 0.98], R, 0.08, top=1.09)]
    [[-0.08, 0.4, 0.98], [-0.08, 0.4, 1.14]]
    """
    at = np.asarray(at, dtype=float)
    back = at - R[:, 0] * retreat if R[2, 0] > -0.95 else at.copy()
    return [back, back + np.array([0.0, 0.0, max(0.08, top + CLEAR_ABOVE - back[2])])]


def leave(world: "World", robot: "Robot", arm: "Arm", R: np.ndarray, retreat: float, top: float,
          body: int) -> bool:
    """Take the open hand from the object ``body`` it has just let go of to above its ``top``;
    False when no way was found (the hand stays where the straight lines left it)."""
    for point in way_out(robot.tcp_pose(arm)[0], R, retreat, top):
        ok, _ = motion.line(world, robot, arm, point, R, pieces=2, tolerate_block=True)
        if not ok:
            break
    now = robot.tcp_pose(arm)[0]
    lo, hi = (np.array(v, dtype=float) for v in world.client.getAABB(body, -1))
    if now[2] >= top + CLEAR_ABOVE - 0.01:
        _home(world, robot, arm, lo, hi)
        return True
    back = -R[:, 0].copy()
    back[2] = 0.0
    back = back / np.linalg.norm(back) if np.linalg.norm(back) > 1e-3 else back * 0.0
    for d in (0.0, 0.05, 0.1):
        goal = now + back * d
        goal[2] = top + CLEAR_ABOVE
        for rotation in (R, None):
            ik = robot.kin_solve(arm, goal, rotation, restarts=3)
            if ik.ok and clear_of(robot, arm, ik.q, lo, hi) and not motion.path_hits(world, robot, arm, ik.q):
                motion.move_joints(world, robot, arm.joints, ik.q)
                _home(world, robot, arm, lo, hi)
                return True
    return False


def _home(world: "World", robot: "Robot", arm: "Arm", lo: np.ndarray, hi: np.ndarray) -> None:
    """From above what was set down, to the arm's home when the way there keeps out of its box
    (the world's own moves home go straight when they find no clear way: generated serve-wine
    seed 24 threw the glass to the floor from 5 cm above it); else the hand stays up there."""
    if clear_of(robot, arm, arm.home, lo, hi) and not motion.path_hits(world, robot, arm, arm.home):
        motion.move_joints(world, robot, arm.joints, arm.home)


def clear_of(robot: "Robot", arm: "Arm", target: Sequence[float], lo: np.ndarray, hi: np.ndarray,
             samples: int = 30) -> bool:
    """Whether the straight joint-space move to ``target`` keeps the arm's points (fingertips
    included) outside the box ``lo``–``hi`` grown by :data:`MARGIN` (less, down to nothing, when
    they start closer than that)."""
    q0 = robot.q()
    pos, orn = robot.base_pose()
    robot.kin.set_base(pos, orn)
    begin = np.array([q0[j] for j in arm.joints], dtype=float)
    goal = np.asarray(target, dtype=float)

    def inside(pts: np.ndarray, m: float) -> bool:
        return bool(np.any(np.all((pts >= lo - m) & (pts <= hi + m), axis=1)))

    margin = MARGIN
    start = motion.arm_points(robot, arm, q0)
    while margin > 0 and inside(start, margin):
        margin = round(margin - 0.005, 3)
    if inside(start, max(margin, 0.0)):
        return False
    for k in range(1, samples + 1):
        q = {**q0, **dict(zip(arm.joints, begin + (goal - begin) * k / samples))}
        if inside(motion.arm_points(robot, arm, q), max(margin, 0.0)):
            return False
    return True

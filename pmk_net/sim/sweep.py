"""Whether an arm's joint-space move is clear, checked densely with the simulator's own collision
shapes, and a way round when the straight move is not (issue 12, "blocked on its way").

The straight joint move between two configurations is sampled so finely that no point of the
arm (out to its fingertips and the object it holds) moves more than :data:`STEP` between two
samples — thinner than the thinnest wall it could sweep through (a box's walls are 1 cm) — and
at each sample the arm's links and the held object are asked, through pybullet's
``getClosestPoints``, whether they come within :data:`MARGIN` of any other body of the world or
of the robot's other arms. The step is bounded from the kinematic chain: a revolute joint turned
by ``dq`` moves a point at distance ``r`` from its axis by at most ``r * |dq|``, and ``r`` is at
most the chain's length from that joint out (a sum of fixed link offsets, the same in every
configuration). A contact the arm already has where it starts is allowed only until it ends.

When the straight move is not clear, :func:`way` tries a point lifted over the start, the midpoint
or the goal (as ``motion.move_clear`` did with its point-in-box check), and then a small
RRT-connect in the arm's joint space (pybullet has no planner; the few-hundred-node search below,
its every edge checked as above, is enough for an arm among a few boxes), shortened after.

The world's geometry is used here only to execute ("how"), never to know.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass
from typing import TYPE_CHECKING, Sequence

import numpy as np

from pmk_net.sim.robots import Arm, Robot

if TYPE_CHECKING:
    from pmk_net.sim.world import World

__all__ = ["Hit", "STEP", "MARGIN", "samples", "chain_reach", "moving_links", "hits", "configs_hit", "way", "rrt_connect",
           "line_configs", "held_by", "lines_clear", "grasp_way", "approach_by"]

#: the most any point of the arm moves between two checked configurations (m): below a box's
#: 1 cm wall, so that no sample sequence steps over one
STEP = 0.008
#: how near another body a link may come before it counts as a hit (m)
MARGIN = 0.003


@dataclass(frozen=True)
class Hit:
    """One contact found on a sampled move: the arm's link (or ``held``), what it met, where."""

    link: str
    what: str
    distance: float
    at: float  # fraction of the move, 0..1

    def __str__(self) -> str:
        return f"{self.link} meets {self.what} {self.at:.0%} of the way ({self.distance * 1000:+.1f} mm)"


def moving_links(robot: Robot, arm: Arm) -> list[int]:
    """The links the arm's joints move: every link below its first joint."""
    c = robot.client
    n = c.getNumJoints(robot.body)
    below = {arm.joints[0]}
    for j in range(n):
        if c.getJointInfo(robot.body, j)[16] in below:
            below.add(j)
    return sorted(below)


def chain_reach(robot: Robot, arm: Arm) -> list[float]:
    """For each of the arm's joints, a bound on how far from its origin any point moved by it can
    be: the chain's length out to the tool, plus the fingertips and whatever is held."""
    c = robot.client
    pts = [np.array(c.getLinkState(robot.body, j, computeForwardKinematics=True)[4]) for j in arm.joints]
    pts.append(np.array(c.getLinkState(robot.body, arm.tcp, computeForwardKinematics=True)[4]))
    tail = 0.08 + arm.extra.get("tip", 0.01)  # the hand's body and fingers beyond the tool point
    if arm.held is not None:
        lo, hi = c.getAABB(arm.held[1], -1)
        tail += float(np.linalg.norm(np.subtract(hi, lo)))
    seg = [float(np.linalg.norm(b - a)) for a, b in zip(pts, pts[1:])]
    return [sum(seg[k:]) + tail for k in range(len(arm.joints))]


def samples(reach: Sequence[float], start: Sequence[float], goal: Sequence[float], step: float = STEP) -> int:
    """How many equal joint steps from ``start`` to ``goal`` keep every point's move under ``step``.

    >>> samples([0.5, 0.3], [0.0, 0.0], [0.1, -0.1], step=0.01)
    8
    """
    d = float(sum(r * abs(b - a) for r, a, b in zip(reach, start, goal)))
    return max(1, math.ceil(d / step))


def _others(world: "World", robot: Robot, arm: Arm) -> list[tuple[int, str, list[int] | None]]:
    """(body, name, links of it to ask or None for all) of what the arm must keep off."""
    out: list[tuple[int, str, list[int] | None]] = [(world.floor, "the floor", None)]
    held = arm.held[1] if arm.held else None
    out += [(b, oid, None) for oid, b in world.bodies.items() if b != held]
    out += [(r.body, r.id, None) for r in world.robots.values() if r is not robot]
    for other in robot.arms.values():
        if other is not arm and other.joints:
            out.append((robot.body, f"{robot.id}'s {other.name} arm", moving_links(robot, other)))
    return out


class _Probe:
    """Sets the live robot's arm to configurations for queries and puts everything back."""

    def __init__(self, world: "World", robot: Robot, arm: Arm, spare: Sequence[int] = (),
                 fingers: Sequence[float] | None = None, strict: bool = False) -> None:
        self.c, self.robot, self.arm = robot.client, robot, arm
        self.fingers = [(j, self.c.getJointState(robot.body, j)[:2]) for j in arm.fingers] if fingers else []
        for j, v in zip(arm.fingers, fingers or ()):
            self.c.resetJointState(robot.body, j, float(v))
        self.links = moving_links(robot, arm)
        self.names = {j: self.c.getJointInfo(robot.body, j)[12].decode() for j in self.links}
        self.others = _others(world, robot, arm)
        # what is spared is spared its fingers only: the rest of the hand keeps off it too
        self.spare, self.fingers_only = set(spare), set(arm.finger_links) if strict else None
        self.saved = [self.c.getJointState(robot.body, j)[:2] for j in arm.joints]
        self.held = None
        if arm.held is not None:
            body = arm.held[1]
            tcp = self.c.getLinkState(robot.body, arm.tcp, computeForwardKinematics=True)
            pos, orn = self.c.getBasePositionAndOrientation(body)
            inv = self.c.invertTransform(tcp[4], tcp[5])
            self.held = (body, pos, orn, self.c.getBaseVelocity(body), self.c.multiplyTransforms(*inv, pos, orn))

    def set(self, q: Sequence[float]) -> None:
        for j, v in zip(self.arm.joints, q):
            self.c.resetJointState(self.robot.body, j, float(v))
        if self.held is not None:
            tcp = self.c.getLinkState(self.robot.body, self.arm.tcp, computeForwardKinematics=True)
            pos, orn = self.c.multiplyTransforms(tcp[4], tcp[5], *self.held[4])
            self.c.resetBasePositionAndOrientation(self.held[0], pos, orn)

    def contacts(self) -> dict[tuple[str, str], float]:
        """(link, what) -> the nearest distance, for every pair within :data:`MARGIN`."""
        out: dict[tuple[str, str], float] = {}
        mine = set(self.links)
        for body, name, links in self.others:
            for p in self.c.getClosestPoints(self.robot.body, body, MARGIN):
                # the other arm only where the two would overlap: its shapes are the robot's own,
                # with no perception error between them
                # what is taken: the hand closes on it (strict: its fingers only)
                if body in self.spare and (self.fingers_only is None or p[3] in self.fingers_only):
                    continue
                if p[3] in mine and (links is None or (p[4] in links and p[8] < 0.0)):
                    key = (self.names[p[3]], name)
                    out[key] = min(out.get(key, 1.0), p[8])
            if self.held is not None and body != self.robot.body and body not in self.spare:
                for p in self.c.getClosestPoints(self.held[0], body, MARGIN):
                    key = ("held", name)
                    out[key] = min(out.get(key, 1.0), p[8])
        return out

    def restore(self) -> None:
        for j, (v, w) in self.fingers:
            self.c.resetJointState(self.robot.body, j, v, w)
        for j, (v, w) in zip(self.arm.joints, self.saved):
            self.c.resetJointState(self.robot.body, j, v, w)
        if self.held is not None:
            body, pos, orn, vel, _ = self.held
            self.c.resetBasePositionAndOrientation(body, pos, orn)
            self.c.resetBaseVelocity(body, *vel)


def _path_hits(probe: _Probe, reach: list[float], path: Sequence[Sequence[float]],
               first: bool = True) -> list[Hit]:
    """The hits along the straight legs of ``path``, the first found (or every one, ``first=False``)."""
    allowed = None
    out: list[Hit] = []
    legs = list(zip(path, path[1:]))
    for n_leg, (a, b) in enumerate(legs):
        a, b = np.asarray(a, dtype=float), np.asarray(b, dtype=float)
        n = samples(reach, a, b)
        for k in range(0 if allowed is None else 1, n + 1):
            probe.set(a + (b - a) * k / n)
            now = probe.contacts()
            if allowed is None:  # where it starts: what it touches there it may leave, not meet again
                allowed = set(now)
            allowed &= set(now)
            new = [Hit(link, what, d, (n_leg + k / n) / len(legs)) for (link, what), d in now.items()
                   if (link, what) not in allowed]
            if new:
                out += new
                if first:
                    return out
    return out


def hits(world: "World", robot: Robot, arm: Arm, path: Sequence[Sequence[float]], *,
         spare: Sequence[int] = (), first: bool = True, fingers: Sequence[float] | None = None,
         strict: bool = False) -> list[Hit]:
    """What the arm (and what it holds) meets moving straight in joint space through the
    configurations of ``path`` (the first is where it starts), ``spare`` bodies aside for the
    hand (what it closes on; ``strict``: for the fingers only); nothing
    moves (the joints are set for the queries and put back)."""
    probe = _Probe(world, robot, arm, spare, fingers, strict)
    try:
        return _path_hits(probe, chain_reach(robot, arm), path, first)
    finally:
        probe.restore()


def configs_hit(world: "World", robot: Robot, arm: Arm, q: Sequence[float], spare: Sequence[int] = ()) -> list[str]:
    """What the arm meets standing at ``q`` (no allowance for where it is now)."""
    probe = _Probe(world, robot, arm, spare)
    try:
        probe.set(q)
        return sorted({f"{link} meets {what}" for (link, what) in probe.contacts()})
    finally:
        probe.restore()


def way(world: "World", robot: Robot, arm: Arm, goal: Sequence[float], *, spare: Sequence[int] = (),
        budget: int = 400, seed: int = 0, fingers: Sequence[float] | None = None) -> list[tuple[float, ...]] | None:
    """The configurations a clear move from where the arm is to ``goal`` goes through (the last
    is ``goal``): straight, through one lifted point, or found by :func:`rrt_connect`; ``None``
    when there is none (the goal itself in collision, or no way found in ``budget`` nodes)."""
    probe = _Probe(world, robot, arm, spare, fingers)
    try:
        reach = chain_reach(robot, arm)
        now = tuple(float(v) for v, _ in probe.saved)
        goal = tuple(float(v) for v in goal)
        if not _path_hits(probe, reach, [now, goal]):
            return [goal]
        probe.set(goal)
        if probe.contacts():
            return None
        for v in _lifted(robot, arm, now, goal):
            if not _path_hits(probe, reach, [now, v, goal]):
                return [v, goal]
        path = rrt_connect(now, goal, [robot.kin.limits[j] for j in arm.joints],
                           lambda a, b: not _path_hits(probe, reach, [a, b]), budget=budget, seed=seed)
        return None if path is None else path[1:]
    finally:
        probe.restore()


def _lifted(robot: Robot, arm: Arm, now: tuple[float, ...], goal: tuple[float, ...]) -> list[tuple[float, ...]]:
    """Configurations with the tool lifted over where it starts, the midpoint, or the goal."""
    kin = robot.kin
    pos, orn = robot.base_pose()
    kin.set_base(pos, orn)
    q = robot.q()
    kin.set_joints({**q, **dict(zip(arm.joints, now))})
    p0, R0 = kin.link_pose(arm.tcp)
    kin.set_joints({**q, **dict(zip(arm.joints, goal))})
    p1, R1 = kin.link_pose(arm.tcp)
    out = []
    for lift in (0.12, 0.2, 0.3):
        up = np.array([0.0, 0.0, lift])
        for p, R, near in (((p0 + p1) / 2 + up, R0, now), ((p0 + p1) / 2 + up, R1, goal),
                           (p0 + up, R0, now), (p1 + up, R1, goal)):
            ik = kin.solve(arm.tcp, arm.joints, p, R, {**q, **dict(zip(arm.joints, near))}, restarts=0,
                           elbow=arm.elbow, iters=60)
            if ik.ok:
                out.append(tuple(float(v) for v in ik.q))
    return out


def rrt_connect(start: Sequence[float], goal: Sequence[float], limits: Sequence[tuple[float, float]],
                clear, *, budget: int = 400, step: float = 0.35, seed: int = 0) -> list[tuple[float, ...]] | None:
    """A path start -> goal of configurations within ``limits`` whose every straight leg
    ``clear(a, b)`` accepts (RRT-connect, Kuffner & LaValle 2000, then shortened), or ``None``
    after ``budget`` samples.

    >>> free = lambda a, b: not any(abs(a[0] + (b[0] - a[0]) * k / 20) < 0.1 and
    ...                             abs(a[1] + (b[1] - a[1]) * k / 20) < 0.8 for k in range(21))
    >>> path = rrt_connect((-1, 0), (1, 0), [(-2, 2), (-2, 2)], free, budget=2000)
    >>> path[0], path[-1], all(free(a, b) for a, b in zip(path, path[1:]))
    ((-1.0, 0.0), (1.0, 0.0), True)
    """
    rng = random.Random(seed)
    lo = np.array([a for a, _ in limits], dtype=float)
    hi = np.array([b for _, b in limits], dtype=float)
    trees = ([np.asarray(start, dtype=float)], [None]), ([np.asarray(goal, dtype=float)], [None])

    def extend(tree, target):
        nodes, parents = tree
        near = min(range(len(nodes)), key=lambda i: float(np.linalg.norm(nodes[i] - target)))
        d = target - nodes[near]
        dist = float(np.linalg.norm(d))
        new = target if dist <= step else nodes[near] + d * (step / dist)
        if not clear(tuple(nodes[near]), tuple(new)):
            return None
        nodes.append(new)
        parents.append(near)
        return len(nodes) - 1

    def branch(tree, i):
        nodes, parents = tree
        out = []
        while i is not None:
            out.append(tuple(float(v) for v in nodes[i]))
            i = parents[i]
        return out

    a, b = trees
    for k in range(budget):
        target = np.array([rng.uniform(l, h) for l, h in zip(lo, hi)])
        i = extend(a, target)
        if i is not None:
            # the other tree grows straight towards the new node until it meets it or is stopped
            while True:
                j = extend(b, a[0][i])
                if j is None:
                    break
                if np.allclose(b[0][j], a[0][i]):
                    first, second = (a, b) if a is trees[0] else (b, a)
                    fi, si = (i, j) if a is trees[0] else (j, i)
                    path = branch(first, fi)[::-1] + branch(second, si)[1:]
                    return _shorten(path, clear, rng)
        a, b = b, a
    return None


def _shorten(path: list[tuple[float, ...]], clear, rng: random.Random, tries: int = 30) -> list[tuple[float, ...]]:
    """Random shortcuts: a leg straight from one node to a later one replaces what lies between."""
    for _ in range(tries):
        if len(path) <= 2:
            break
        i, j = sorted(rng.sample(range(len(path)), 2))
        if j - i > 1 and clear(path[i], path[j]):
            path = path[:i + 1] + path[j:]
    return path


def line_configs(robot: Robot, arm: Arm, q: Sequence[float], R: np.ndarray, start: Sequence[float],
                 points: Sequence[Sequence[float]], pieces: int = 4) -> list[tuple[float, ...]]:
    """The joints along straight tool lines from ``start`` (where ``q`` puts the tool) through
    ``points``, solved in order at ``pieces`` waypoints a line, as ``motion.line`` moves them."""
    kin = robot.kin
    pos, orn = robot.base_pose()
    kin.set_base(pos, orn)
    cur = {**robot.q(), **dict(zip(arm.joints, q))}
    out = [tuple(float(v) for v in q)]
    prev = np.asarray(start, dtype=float)
    for p in points:
        p = np.asarray(p, dtype=float)
        for k in range(1, pieces + 1):
            ik = kin.solve(arm.tcp, arm.joints, prev + (p - prev) * k / pieces, R, cur, restarts=0,
                           elbow=arm.elbow, iters=50)
            cur.update(zip(arm.joints, ik.q))
            out.append(tuple(float(v) for v in ik.q))
        prev = p
    return out


def held_by(world: "World", g: Sequence[float]) -> int | None:
    """The movable body a grasp at ``g`` takes: the smallest whose box holds ``g`` (a drink in a
    box is inside the box's bound too, and the box must not be spared)."""
    best, size = None, math.inf
    for oid, body in world.bodies.items():
        if world.scene.object(oid).static:
            continue
        lo, hi = (np.array(v) for v in world.client.getAABB(body, -1))
        if np.all(np.asarray(g) >= lo - 1e-3) and np.all(np.asarray(g) <= hi + 1e-3) and np.prod(hi - lo) < size:
            best, size = body, float(np.prod(hi - lo))
    return best


#: the ways :func:`grasp_way` found, for the grasp that executes the frame it chose
_PLANNED: dict[tuple, list[tuple[float, ...]]] = {}


def _key(robot: Robot, arm: Arm, above: Sequence[float], R: np.ndarray) -> tuple:
    return (robot.body, arm.name, tuple(np.round(above, 4)), tuple(np.round(R, 3).ravel()))


def lines_clear(world: "World", robot: Robot, arm: Arm, q: Sequence[float], R: np.ndarray,
                above: Sequence[float], lines: Sequence[Sequence[float]], target: int | None,
                strict: bool = False) -> bool:
    """Whether a grasp's straight tool lines from ``above`` (the arm at ``q``) on through ``lines``
    meet nothing, the fingers as wide as they open, the object taken (``target``) spared the hand
    (``strict``: the fingers only)."""
    cfgs = line_configs(robot, arm, q, R, above, lines)
    return not hits(world, robot, arm, cfgs, spare=[] if target is None else [target], fingers=arm.finger_open,
                    strict=strict)


def grasp_way(world: "World", robot: Robot, arm: Arm, q: Sequence[float], R: np.ndarray,
              above: Sequence[float]) -> list[tuple[float, ...]] | None:
    """A clear joint-space approach to ``q`` (the tool at ``above``, the fingers open) by
    :func:`way`, kept for :func:`approach_by`; ``None``: there is none."""
    found = way(world, robot, arm, q, fingers=arm.finger_open)
    if found is not None:
        if len(_PLANNED) > 64:
            _PLANNED.clear()
        _PLANNED[_key(robot, arm, above, R)] = found
    return found


def approach_by(world: "World", robot: Robot, arm: Arm, above: Sequence[float], R: np.ndarray,
                move) -> tuple[bool, str] | None:
    """Move along the way :func:`grasp_way` kept for this pose (``move(q)`` returns the tracking
    error of each leg); ``None`` when none was kept."""
    legs = _PLANNED.pop(_key(robot, arm, above, R), None)
    if legs is None:
        return None
    for k, q in enumerate(legs, 1):
        err = move(q)
        if err > 0.03:
            return False, (f"the {arm.name} arm was blocked on its way (leg {k}/{len(legs)} of a way "
                           f"checked clear, tracking error {err:.3f})")
    return True, ""

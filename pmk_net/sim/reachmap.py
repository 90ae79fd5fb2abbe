"""The YuMi's reachability map: where a grasp or place pose exists for each arm, by sampled IK.

For every point of a grid in the robot's base frame, and each way of taking or putting down an
object (``lateral``: the world's lateral grasp, ``top``: its grasp from above, ``place``: a
held object set down), the point counts as reached when the world's own recipe finds a pose
there (``pmk_net.sim.grasping`` and ``actions._place``): the same tool frames in the same order
(from the shoulder, turned either way, level or tilted down), the same approach (above, the
pre-grasp, the grasp, the lift) with straight tool lines through it, the same damped least
squares from the arm's rest pose with the same restarts — without objects: collisions are the
world's business at execution, reach is the arm's. The map is computed for the right arm and
mirrored for the left (the YuMi's arms are mirror images: ``robots.YUMI_HOME``).

``tools/make_reach.py`` writes it to ``ontology/yumi-reach.npz``; the reasoning reads it
(``pmk_net/reasoning/reachmap.py``) and never imports this module. Pinocchio (``pin``) does the
kinematics when it is installed, else :class:`pmk_net.sim.kinematics.Chain` (the same numbers,
3-5× slower; ``bench/ik.py``).
"""

from __future__ import annotations

import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Sequence

import numpy as np

from pmk_net.sim.kinematics import Chain, IKResult, rotation_error
from pmk_net.sim.robots import YUMI_HOME, YUMI_URDF

__all__ = ["KINDS", "Grid", "ArmSolver", "reached", "sample", "write_map", "GRID", "LIFT", "HOPELESS"]

#: a solve still this far off (m) after this many iterations gives up, in the sweep only: the
#: same verdicts on 48 random points as solving on, ~5x faster where nothing reaches
HOPELESS = (20, 0.03)

KINDS = ("lateral", "top", "place")
#: what the agents ask of a grasp (pmk_net.planning.execute.grasp_action)
LIFT = 0.12
_PRE, _RISE, _ABOVE_PLACE = 0.08, 0.18, 0.10   # sim/grasping.choose_grasp, actions._place


@dataclass(frozen=True)
class Grid:
    """Points ``origin + step * (i, j, k)`` for ``i < shape[0]`` …, in the robot's base frame."""

    origin: tuple[float, float, float]
    step: tuple[float, float, float]
    shape: tuple[int, int, int]

    def points(self) -> np.ndarray:
        axes = [self.origin[a] + self.step[a] * np.arange(self.shape[a]) for a in range(3)]
        return np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1)


#: the right arm's grid: forward -0.04..0.62, sideways -0.65..0.31 (3 cm), 0.04..0.24 above the
#: base (4 cm): the tool heights of every grasp and place on the tables the YuMi stands at.
#: About 4,500 points lie within reach of the shoulder; at ~0.3 s a point and kind (Pinocchio)
#: a finer grid would take hours to make
GRID = Grid(origin=(-0.04, -0.65, 0.04), step=(0.03, 0.03, 0.04), shape=(23, 33, 6))


class ArmSolver:
    """Forward kinematics, Jacobians and the world's DLS (``Kinematics.solve``, with the
    elbow lifted in the first half of the iterations) for one YuMi arm, in its base frame."""

    def __init__(self, side: str = "right", backend: str = "auto") -> None:
        self.side = side
        text = Path(YUMI_URDF).read_text()
        self.chain = Chain(text, f"yumi_{side}_tcp")
        self.lo, self.hi = self.chain.lo, self.chain.hi
        self.home = np.array(YUMI_HOME[side])
        self.backend = backend
        self._pin = None
        if backend in ("auto", "pin"):
            try:
                import pinocchio as pin
            except ImportError:
                if backend == "pin":
                    raise
            else:
                model = pin.buildModelFromUrdf(str(YUMI_URDF))
                ids = [model.getJointId(n) for n in self.chain.joints]
                self._pin = (pin, model, model.createData(), model.getFrameId(f"yumi_{side}_tcp"),
                             model.getFrameId(f"yumi_{side}_link_4"),
                             [model.joints[i].idx_q for i in ids], [model.joints[i].idx_v for i in ids],
                             pin.neutral(model))
        self.backend = "pinocchio" if self._pin else "numpy"
        #: (iteration, metres): a solve still this far off then gives up (None: never, as the world)
        self.hopeless: tuple[int, float] | None = None
        self.shoulder = self.chain.frames(self.home)[0][1][:3, 3]

    def tip(self, q: np.ndarray, elbow: bool) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray, np.ndarray | None]:
        if self._pin is None:
            p, R, Jl, Ja = self.chain.jacobian(q)
            return p, R, Jl, Ja, (self.chain.point_jacobian(q, 3)[2] if elbow else None)
        pin, model, data, tcp, link4, iq, iv, q0 = self._pin
        full = q0.copy()
        full[iq] = q
        pin.computeJointJacobians(model, data, full)
        pin.updateFramePlacements(model, data)
        J = pin.getFrameJacobian(model, data, tcp, pin.LOCAL_WORLD_ALIGNED)[:, iv]
        up = pin.getFrameJacobian(model, data, link4, pin.LOCAL_WORLD_ALIGNED)[2, iv] if elbow else None
        M = data.oMf[tcp]
        return M.translation.copy(), M.rotation.copy(), J[:3], J[3:], up

    def _dls(self, target: np.ndarray, rotation: np.ndarray, q0: np.ndarray, iters: int,
             elbow: bool) -> IKResult:
        q = np.clip(q0, self.lo, self.hi)
        ep = er = np.inf
        for it in range(1, iters + 1):
            if self.hopeless is not None and it == self.hopeless[0] and ep > self.hopeless[1]:
                break  # still centimetres off: this start will not get there (saves the sweep time)
            late = it > iters // 2
            lam2 = (0.01 if late else 0.05) ** 2
            p, R, Jl, Ja, up = self.tip(q, elbow and not late)
            e_pos, e_rot = target - p, rotation_error(rotation, R)
            ep, er = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if ep < 1e-3 and er < 0.02:
                return IKResult(tuple(q), True, ep, er, it)
            J = np.vstack([Jl, 0.3 * Ja])
            JJ = J.T @ np.linalg.inv(J @ J.T + lam2 * np.eye(6))
            step = JJ @ np.concatenate([e_pos, 0.3 * e_rot])
            if up is not None:
                step += 0.05 * (np.eye(len(q)) - JJ @ J) @ up
            q = np.clip(q + min(1.0, 0.4 / max(1e-9, float(np.max(np.abs(step))))) * step, self.lo, self.hi)
        return IKResult(tuple(q), False, ep, er, iters)

    def solve(self, target: Sequence[float], rotation: np.ndarray, q0: Sequence[float], *,
              restarts: int = 3, seed: int = 0, iters: int = 150, hint: Sequence[float] | None = None,
              fresh_only: bool = False) -> IKResult:
        """``Kinematics.solve`` for this arm: ``q0``, the zero pose, then seeded random starts
        (``hint`` first, when given: a neighbour's solution)."""
        rng = np.random.default_rng(seed)
        starts = [np.asarray(q0, dtype=float)] + ([np.clip(np.zeros(7), self.lo, self.hi)] if restarts else [])
        if hint is not None:
            starts.insert(0, np.asarray(hint, dtype=float))
        if fresh_only:
            starts = []
        starts += [rng.uniform(np.maximum(self.lo, -2.5), np.minimum(self.hi, 2.5)) for _ in range(restarts)]
        best = None
        for start in starts:
            res = self._dls(np.asarray(target, dtype=float), rotation, start, iters, elbow=True)
            if best is None or (res.ok and not best.ok) or (res.ok == best.ok and res.position_error
                                                            + 0.05 * res.rotation_error < best.position_error
                                                            + 0.05 * best.rotation_error):
                best = res
            if best.ok:
                break
        assert best is not None
        return best

    def lines(self, start: np.ndarray, q: Sequence[float], R: np.ndarray, points: Sequence[np.ndarray]) -> bool:
        """``motion.lines_feasible``: three warm-started waypoints a line, a near miss allowed."""
        p0, q = start, np.asarray(q, dtype=float)
        for target in points:
            for k in (1, 2, 3):
                ik = self.solve(p0 + (target - p0) * k / 3, R, q, restarts=0, iters=50)
                if not ik.ok and not (ik.position_error < 0.004 and ik.rotation_error < 0.05):
                    return False
                q = np.asarray(ik.q)
            p0 = target
        return True

    def approach(self, above: np.ndarray, R: np.ndarray, then: Sequence[np.ndarray], tries: int = 1,
                 hint: list | None = None) -> bool:
        """``motion.approach_config`` without objects: a pose above, and straight lines on.
        ``hint`` (a one-item list) carries a solution from one call to the next. The world tries
        three times, but its later tries only add random starts: one try with a neighbour's
        solution first gave the same verdicts on 48 random points, 2-5x faster."""
        for seed in range(tries):
            # the world's later tries repeat its first two starts (where the arm is, the zero
            # pose) before their own random ones: the same verdicts without the repeats
            if seed == 0:
                ik = self.solve(above, R, self.home, restarts=3, seed=seed, hint=hint[0] if hint else None)
            else:
                ik = self.solve(above, R, self.home, restarts=3, seed=seed, fresh_only=True)
            if ik.ok and self.lines(above, ik.q, R, then):
                if hint is not None:
                    hint[0] = ik.q
                return True
        return False


def _rot_z(v: np.ndarray, t: float) -> np.ndarray:
    c, s = math.cos(t), math.sin(t)
    return np.array([c * v[0] - s * v[1], s * v[0] + c * v[1], v[2]])


def _tool(approach: np.ndarray, closing: np.ndarray) -> np.ndarray:
    """``motion.tool_rotation``."""
    x = approach / np.linalg.norm(approach)
    y = closing - (closing @ x) * x
    if np.linalg.norm(y) < 1e-6:
        y = np.cross([0.0, 0.0, 1.0], x) if abs(x[2]) < 0.9 else np.cross([1.0, 0.0, 0.0], x)
    y = y / np.linalg.norm(y)
    return np.column_stack([x, y, np.cross(x, y)])


def _lateral_frames(base: np.ndarray, turns: Sequence[float]) -> list[np.ndarray]:
    frames = []
    for t in turns:
        app = _rot_z(base, t)
        for pitch in (0.0, 0.35):
            d = app / np.linalg.norm(app[:2]) * math.cos(pitch) + np.array([0, 0, -math.sin(pitch)])
            d[2] = -math.sin(pitch)
            for up in (1, -1):
                frames.append(_tool(d, np.cross([0, 0, up], d)))
    return frames


def position_reached(solver: ArmSolver, g: np.ndarray) -> bool:
    """Whether the tool point can be at ``g`` at all, in any orientation (a cheap necessary
    condition: where it fails, no frame of any kind will do)."""
    rng = np.random.default_rng(0)
    for q in [solver.home, np.zeros(7)] + [rng.uniform(np.maximum(solver.lo, -2.5), np.minimum(solver.hi, 2.5))
                                           for _ in range(3)]:
        q = np.clip(q, solver.lo, solver.hi)
        for _ in range(60):
            p, _, Jl, _, _ = solver.tip(q, False)
            e = g - p
            if np.linalg.norm(e) < 2e-3:
                return True
            step = Jl.T @ np.linalg.solve(Jl @ Jl.T + 1e-4 * np.eye(3), e)
            q = np.clip(q + min(1.0, 0.4 / max(1e-9, float(np.max(np.abs(step))))) * step, solver.lo, solver.hi)
    return False


def reached(solver: ArmSolver, kind: str, g: Sequence[float], hints: dict | None = None) -> bool:
    """Whether the world's recipe for ``kind`` finds a pose for the tool point ``g`` (base frame).
    ``hints`` keeps each frame's last solution, for the next point of a sweep."""
    hints = {} if hints is None else hints
    if not position_reached(solver, np.asarray(g, dtype=float)):
        return False
    g = np.asarray(g, dtype=float)
    toward = g - solver.shoulder
    toward[2] = 0.0
    if np.linalg.norm(toward) < 1e-6:
        return False
    toward /= np.linalg.norm(toward)
    lift = g + np.array([0.0, 0.0, LIFT])
    if kind == "lateral":
        # the world's own frames (from the shoulder, turned either way), then those of the
        # agent's retries while the arm cannot get there: headings around the line from the
        # robot's base (robot/moves.turned_grasps: 0, ±30°, ±60°)
        ahead = np.array([g[0], g[1], 0.0]) / max(1e-9, float(np.hypot(g[0], g[1])))
        frames = _lateral_frames(toward, (0.0, 0.5, -0.5)) + _lateral_frames(
            ahead, tuple(math.radians(t) for t in (0, 30, -30, 60, -60)))
        for n, R in enumerate(frames):
            pre = g - R[:, 0] * _PRE
            if solver.approach(pre + np.array([0, 0, _RISE]), R, [pre, g, lift], hint=hints.setdefault(n, [None])):
                return True
        return False
    if kind == "top":
        down = np.array([0.0, 0.0, -1.0])
        pre = g + np.array([0.0, 0.0, _PRE])
        return any(solver.approach(pre, _tool(down, c), [pre, g, lift], hint=hints.setdefault(n, [None]))
                   for n, c in enumerate((toward, -toward)))
    if kind == "place":
        for n, R in enumerate(_lateral_frames(toward, (0.0, 0.4, -0.4, 0.8, -0.8, 1.2, -1.2))):
            if solver.approach(g + np.array([0, 0, _ABOVE_PLACE]), R, [g], hint=hints.setdefault(n, [None])):
                return True
        return False
    raise ValueError(f"kind one of {', '.join(KINDS)}, got {kind!r}")


def sample(solver: ArmSolver, kind: str, grid: Grid = GRID, *, limit: float = 0.60,
           levels: Sequence[int] | None = None) -> np.ndarray:
    """The map of one kind over ``grid`` (or its z ``levels`` only, the rest left False):
    points further than ``limit`` from the shoulder are out of reach without a solve (the arm
    is 0.565 m from shoulder to tool point)."""
    pts = grid.points()
    out = np.zeros(grid.shape, dtype=bool)
    for k in (range(grid.shape[2]) if levels is None else levels):
        hints: dict = {}
        for i in range(grid.shape[0]):
            for j in range(grid.shape[1]):
                p = pts[i, j, k]
                if np.linalg.norm(p - solver.shoulder) <= limit:
                    out[i, j, k] = reached(solver, kind, p, hints)
    return out


def write_map(path: str | Path, maps: dict[str, np.ndarray], grid: Grid = GRID, backend: str = "") -> Path:
    """Both arms' maps to one ``.npz``: the right arm's as sampled, the left arm's mirrored."""
    path = Path(path)
    data: dict[str, np.ndarray] = {}
    left_origin = (grid.origin[0], -(grid.origin[1] + grid.step[1] * (grid.shape[1] - 1)), grid.origin[2])
    for kind, m in maps.items():
        data[f"right/{kind}"] = np.packbits(m.reshape(-1))
        data[f"left/{kind}"] = np.packbits(m[:, ::-1, :].reshape(-1))
    about = {"grid": {"shape": list(grid.shape), "step": list(grid.step),
                      "origin": {"right": list(grid.origin), "left": list(left_origin)}},
             "frame": "the YuMi's base frame: x forward, y left, z up, origin at the base",
             "kinds": list(maps), "made_by": "tools/make_reach.py (pmk_net/sim/reachmap.py)",
             "kinematics": backend, "date": time.strftime("%Y-%m-%d")}
    np.savez_compressed(path, about=np.array(json.dumps(about)), **data)
    return path

"""Inverse kinematics that respects joint limits: damped least squares on pybullet's Jacobian.

pybullet's own ``calculateInverseKinematics`` ignores limits and misses by centimetres
(NOTES.md); reachability decisions rely on this solver instead. Each robot gets a kinematic
twin in its own DIRECT client, so solving never disturbs the simulated robot.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence


import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from pmk_net.errors import SimulationError
from pmk_net.geometry import quat_to_matrix, quat_to_matrix_unchecked

__all__ = ["IKResult", "Kinematics", "Chain", "rotation_error"]


@dataclass(frozen=True)
class IKResult:
    q: tuple[float, ...]
    ok: bool
    position_error: float
    rotation_error: float
    iterations: int


def rotation_error(R_target: np.ndarray, R_now: np.ndarray) -> np.ndarray:
    """Axis-angle vector (world frame) of the rotation from ``R_now`` to ``R_target``."""
    R = R_target @ R_now.T
    angle = float(np.arccos(np.clip((np.trace(R) - 1.0) / 2.0, -1.0, 1.0)))
    if angle < 1e-9:
        return np.zeros(3)
    axis = np.array([R[2, 1] - R[1, 2], R[0, 2] - R[2, 0], R[1, 0] - R[0, 1]])
    n = np.linalg.norm(axis)
    if n < 1e-9:  # angle near pi: take the axis from the symmetric part
        w, v = np.linalg.eigh((R + np.eye(3)) / 2.0)
        axis = v[:, int(np.argmax(w))]
        n = 1.0
    return axis / n * angle


class Kinematics:
    """A kinematic twin of one robot: forward kinematics and limit-respecting IK by name."""

    def __init__(self, urdf: str, *, flags: int = 0, search_path: str | None = None) -> None:
        self.client = BulletClient(connection_mode=pybullet.DIRECT)
        if search_path:
            self.client.setAdditionalSearchPath(search_path)
        self.body = self.client.loadURDF(urdf, useFixedBase=True, flags=flags)
        self._base_R = np.eye(3)
        c = self.client
        self.joint_index: dict[str, int] = {}
        self.link_index: dict[str, int] = {}
        self.limits: dict[int, tuple[float, float]] = {}
        self.movable: list[int] = []
        for j in range(c.getNumJoints(self.body)):
            info = c.getJointInfo(self.body, j)
            self.joint_index[info[1].decode()] = j
            self.link_index[info[12].decode()] = j
            if info[2] != pybullet.JOINT_FIXED:
                self.movable.append(j)
                lo, hi = float(info[8]), float(info[9])
                self.limits[j] = (lo, hi) if lo < hi else (-np.pi, np.pi)
        # the client's functions, bound once: BulletClient wraps each attribute on every access
        self._reset, self._link_state, self._jacobian = (c.resetJointState, c.getLinkState,
                                                         c.calculateJacobian)

    def close(self) -> None:
        self.client.disconnect()

    def set_base(self, position: Sequence[float], orientation: Sequence[float]) -> None:
        self.client.resetBasePositionAndOrientation(self.body, list(position), list(orientation))
        self._base_R = quat_to_matrix(orientation)

    def jacobian(self, link: int, q: dict[int, float]) -> tuple[np.ndarray, np.ndarray]:
        """World-frame linear and angular Jacobians (3 x movable) of ``link`` at ``q``.

        pybullet gives them in the base frame of a fixed-base body (measured): rotate them out.
        """
        qs = [q[j] for j in self.movable]
        zero = [0.0] * len(qs)
        lin, ang = self._jacobian(self.body, link, [0, 0, 0], qs, zero, zero)
        return self._base_R @ np.asarray(lin), self._base_R @ np.asarray(ang)

    def set_joints(self, q: dict[int, float]) -> None:
        for j, v in q.items():
            self._reset(self.body, j, float(v))

    def link_pose(self, link: int) -> tuple[np.ndarray, np.ndarray]:
        """World position and rotation matrix of ``link`` at the twin's current joints."""
        s = self._link_state(self.body, link, computeForwardKinematics=True)
        return np.array(s[4]), quat_to_matrix_unchecked(s[5])

    def solve(self, link: int, joints: Sequence[int], position: Sequence[float],
              rotation: np.ndarray | None, q0: dict[int, float], *, tol_pos: float = 1e-3,
              tol_rot: float = 0.02, iters: int = 150, restarts: int = 4,
              seed: int = 0, elbow: int | None = None) -> IKResult:
        """Joint values of ``joints`` that put ``link`` at ``position`` (and ``rotation``).

        The other movable joints stay as in ``q0``. Starts from ``q0``, then from a few random
        configurations within the limits; returns the best attempt with ``ok`` set when it is
        within tolerance. With ``elbow`` (a link), the arm's redundancy lifts that link: elbows
        up keep forearms out of boxes and off tables.
        """
        for j in joints:
            if j not in self.limits:
                raise SimulationError(f"joint {j} of the kinematic twin is not movable")
        target = np.asarray(position, dtype=float)
        rng = np.random.default_rng(seed)
        best: IKResult | None = None
        # the zero pose is a good second guess: the arms' joint ranges are centred near it
        starts = [dict(q0)] + ([{**q0, **{j: float(np.clip(0.0, *self.limits[j])) for j in joints}}]
                               if restarts else [])
        for _ in range(restarts):
            q = dict(q0)
            for j in joints:
                lo, hi = self.limits[j]
                q[j] = float(rng.uniform(max(lo, -2.5), min(hi, 2.5)))
            starts.append(q)
        for start in starts:
            res = self._dls(link, list(joints), target, rotation, start, tol_pos, tol_rot, iters, elbow)
            if best is None or (res.ok and not best.ok) or (
                    res.ok == best.ok and res.position_error + 0.05 * res.rotation_error
                    < best.position_error + 0.05 * best.rotation_error):
                best = res
            if best.ok:
                break
        assert best is not None
        return best

    def _dls(self, link: int, joints: list[int], target: np.ndarray, rotation: np.ndarray | None,
             q0: dict[int, float], tol_pos: float, tol_rot: float, iters: int,
             elbow: int | None = None) -> IKResult:
        q = {j: float(np.clip(q0.get(j, 0.0), *self.limits[j])) for j in self.movable}
        cols = [self.movable.index(j) for j in joints]
        ep = er = np.inf
        # only ``joints`` move during the solve: the twin's other joints are set once (resetting
        # every movable joint each iteration was half of the solver's pybullet calls)
        self.set_joints(q)
        reset, body = self._reset, self.body
        bounds = [self.limits[j] for j in joints]
        for it in range(1, iters + 1):
            # first half: damped, with the elbow bias; then little damping to converge precisely
            late = it > iters // 2
            lam2 = (0.01 if late else 0.05) ** 2
            if it > 1:
                for j in joints:
                    reset(body, j, q[j])
            pos, R = self.link_pose(link)
            e_pos = target - pos
            e_rot = rotation_error(rotation, R) if rotation is not None else np.zeros(3)
            ep, er = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if ep < tol_pos and (rotation is None or er < tol_rot):
                return IKResult(tuple(q[j] for j in joints), True, ep, er, it)
            lin, ang = self.jacobian(link, q)
            J = lin[:, cols]
            e = e_pos
            if rotation is not None:
                J = np.vstack([J, 0.3 * ang[:, cols]])
                e = np.concatenate([e_pos, 0.3 * e_rot])
            JJ = J.T @ np.linalg.inv(J @ J.T + lam2 * np.eye(J.shape[0]))
            step = JJ @ e
            if elbow is not None and not late:
                # gradient of the elbow's height, projected into the task's null space
                up = self.jacobian(elbow, q)[0][2, cols]
                step += 0.05 * (np.eye(len(cols)) - JJ @ J) @ up
            scale = min(1.0, 0.4 / max(1e-9, float(np.max(np.abs(step)))))
            for k, j in enumerate(joints):
                lo, hi = bounds[k]
                q[j] = min(max(q[j] + scale * float(step[k]), lo), hi)  # np.clip's value, without its cost
        return IKResult(tuple(q[j] for j in joints), False, ep, er, iters)


def _rpy(r: float, p: float, y: float) -> np.ndarray:
    cr, sr, cp, sp, cy, sy = np.cos(r), np.sin(r), np.cos(p), np.sin(p), np.cos(y), np.sin(y)
    return np.array([[cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
                     [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
                     [-sp, cp * sr, cp * cr]])


def _axis_angle(axis: np.ndarray, q: float) -> np.ndarray:
    x, y, z = axis
    c, s, v = np.cos(q), np.sin(q), 1 - np.cos(q)
    return np.array([[c + x * x * v, x * y * v - z * s, x * z * v + y * s],
                     [y * x * v + z * s, c + y * y * v, y * z * v - x * s],
                     [z * x * v - y * s, z * y * v + x * s, c + z * z * v]])


class Chain:
    """One serial chain of a URDF, from its root link to ``tip``, in pure numpy: forward
    kinematics, the world-aligned Jacobian and the same damped least squares as
    :meth:`Kinematics.solve` (measured in ``bench/ik.py`` against pybullet's twin and Pinocchio).
    Fixed joints fold into the next origin; ``joints`` are the revolute ones in order."""

    def __init__(self, urdf_text: str, tip: str) -> None:
        import xml.etree.ElementTree as ET

        root = ET.fromstring(urdf_text)
        by_child = {j.find("child").get("link"): j for j in root.iter("joint")}
        chain = []
        link = tip
        while link in by_child:
            chain.append(by_child[link])
            link = by_child[link].find("parent").get("link")
        self.origins: list[np.ndarray] = []    # fixed transform before each revolute joint
        self.axes: list[np.ndarray] = []
        self.joints: list[str] = []
        self.limits: list[tuple[float, float]] = []
        T = np.eye(4)
        for j in reversed(chain):
            o = j.find("origin")
            xyz = [float(v) for v in (o.get("xyz", "0 0 0") if o is not None else "0 0 0").split()]
            rpy = [float(v) for v in (o.get("rpy", "0 0 0") if o is not None else "0 0 0").split()]
            step = np.eye(4)
            step[:3, :3], step[:3, 3] = _rpy(*rpy), xyz
            T = T @ step
            if j.get("type") in ("revolute", "continuous"):
                lim = j.find("limit")
                self.origins.append(T)
                self.axes.append(np.array([float(v) for v in j.find("axis").get("xyz").split()]))
                self.joints.append(j.get("name"))
                self.limits.append((float(lim.get("lower")), float(lim.get("upper"))) if lim is not None
                                   else (-np.pi, np.pi))
                T = np.eye(4)
        self.tip_offset = T
        self.lo = np.array([lo for lo, _ in self.limits])
        self.hi = np.array([hi for _, hi in self.limits])

    def frames(self, q: Sequence[float]) -> tuple[list[np.ndarray], np.ndarray]:
        """Each revolute joint's frame (after its origin, before its rotation) and the tip's."""
        T, out = np.eye(4), []
        for origin, axis, v in zip(self.origins, self.axes, q):
            T = T @ origin
            out.append(T)
            R = np.eye(4)
            R[:3, :3] = _axis_angle(axis, v)
            T = T @ R
        return out, T @ self.tip_offset

    def fk(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray]:
        """The tip's position and rotation in the chain's root frame."""
        _, tip = self.frames(q)
        return tip[:3, 3], tip[:3, :3]

    def jacobian(self, q: Sequence[float]) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(position, rotation, linear Jacobian, angular Jacobian) of the tip, root-frame aligned."""
        frames, tip = self.frames(q)
        p = tip[:3, 3]
        z = np.array([F[:3, :3] @ a for F, a in zip(frames, self.axes)])
        o = np.array([F[:3, 3] for F in frames])
        return p, tip[:3, :3], np.cross(z, p - o).T, z.T

    def point_jacobian(self, q: Sequence[float], k: int) -> np.ndarray:
        """Linear Jacobian (3 x joints) of the origin of joint ``k``'s link (an elbow)."""
        frames, _ = self.frames(q)
        p = frames[k][:3, 3]
        J = np.zeros((3, len(frames)))
        for i in range(k):
            J[:, i] = np.cross(frames[i][:3, :3] @ self.axes[i], p - frames[i][:3, 3])
        return J

    def solve(self, position: Sequence[float], rotation: np.ndarray | None, q0: Sequence[float], *,
              iters: int = 150, tol_pos: float = 1e-3, tol_rot: float = 0.02) -> IKResult:
        """Damped least squares from ``q0`` within the limits (the algorithm of Kinematics._dls)."""
        target = np.asarray(position, dtype=float)
        q = np.clip(np.asarray(q0, dtype=float), self.lo, self.hi)
        ep = er = np.inf
        for it in range(1, iters + 1):
            lam2 = (0.01 if it > iters // 2 else 0.05) ** 2
            p, R, Jl, Ja = self.jacobian(q)
            e_pos = target - p
            e_rot = rotation_error(rotation, R) if rotation is not None else np.zeros(3)
            ep, er = float(np.linalg.norm(e_pos)), float(np.linalg.norm(e_rot))
            if ep < tol_pos and (rotation is None or er < tol_rot):
                return IKResult(tuple(q), True, ep, er, it)
            J, e = Jl, e_pos
            if rotation is not None:
                J, e = np.vstack([Jl, 0.3 * Ja]), np.concatenate([e_pos, 0.3 * e_rot])
            step = J.T @ np.linalg.solve(J @ J.T + lam2 * np.eye(J.shape[0]), e)
            q = np.clip(q + min(1.0, 0.4 / max(1e-9, float(np.max(np.abs(step))))) * step, self.lo, self.hi)
        return IKResult(tuple(q), False, ep, er, iters)

"""A pybullet world built from a scene: one ``BulletClient``, no global state.

The world owns physics stepping. Agents see it only through cameras (:meth:`World.frame`), their
own robot's state (:meth:`World.robot_state`) and the outcome of actions (:meth:`World.act`);
:meth:`World.ground_truth` is for tests and benchmarks only.
"""

from __future__ import annotations

import logging
import math
import time
from typing import Any, Mapping

import numpy as np
import pybullet
from pybullet_utils.bullet_client import BulletClient

from pmk_net.errors import SceneError, SimulationError
from pmk_net.geometry import Frame, look_at, quat_to_matrix, yaw_of
from pmk_net.sim import actions
from pmk_net.sim.bodies import build_object
from pmk_net.sim.camera import enable_egl, link_camera2world, render
from pmk_net.sim.robots import PARALLEL, Robot, make_robot
from pmk_net.sim.scene import Scene, SceneCamera
from pmk_net.sim.validate import TOLERANCE, entry_name
from pmk_net.vocab import individual
from pmk_net.wire.actions import Action, ActionResult

__all__ = ["World", "TIME_STEP", "SETTLE_STEPS", "REST_TILT", "REST_SHIFT"]

log = logging.getLogger(__name__)
TIME_STEP = 1.0 / 240.0
SETTLE_STEPS = 120
#: after the settle, an object tilted more than this (radians) or further than REST_SHIFT (m)
#: from its scene pose did not stand where the file says: a scene error, not a silent start
REST_TILT = math.radians(3.0)
REST_SHIFT = 2 * TOLERANCE


class World:
    """The simulated lab of one scene. ``gui=True`` opens pybullet's window."""

    def __init__(self, scene: Scene, *, gui: bool = False, renderer: str = "tiny") -> None:
        self.scene = scene
        self.renderer = renderer
        self.client = BulletClient(connection_mode=pybullet.GUI if gui else pybullet.DIRECT)
        c = self.client
        if renderer == "egl":
            enable_egl(c)
        c.setGravity(0, 0, -9.81)
        c.setTimeStep(TIME_STEP)
        c.setPhysicsEngineParameter(numSolverIterations=60)
        self.steps = 0
        self._floor()
        self.bodies: dict[str, int] = {o.id: build_object(c, o) for o in scene.objects}
        self.robots: dict[str, Robot] = {r.id: make_robot(c, r) for r in scene.robots}
        for robot in self.robots.values():
            # the bases are fixed or moved kinematically: floor contacts only cost time (TIAGo's
            # mesh wheels and casters on the floor made every step 20x slower, measured)
            for link in range(-1, c.getNumJoints(robot.body)):
                c.setCollisionFilterPair(robot.body, self.floor, link, -1, 0)
            self._spare_furniture(robot)
        self.fixed_cameras: dict[str, SceneCamera] = {cam.id: cam for cam in scene.cameras}
        try:
            self._check_clear_of_robots()
            self.step(SETTLE_STEPS)  # let everything settle on its support
            self._check_at_rest()
        except SceneError:
            self.close()
            raise

    def _floor(self) -> None:
        c = self.client
        col = c.createCollisionShape(pybullet.GEOM_BOX, halfExtents=[10, 10, 0.05])
        vis = c.createVisualShape(pybullet.GEOM_BOX, halfExtents=[10, 10, 0.05], rgbaColor=[0.82, 0.8, 0.76, 1])
        self.floor = c.createMultiBody(0, col, vis, [0, 0, -0.05])
        c.changeDynamics(self.floor, -1, lateralFriction=0.8)

    def _check_clear_of_robots(self) -> None:
        """A movable object a robot's home pose reaches into would be shoved at the first step;
        the scene check cannot see robots (it is pure), so the world says it, by entry."""
        c = self.client
        c.performCollisionDetection()
        for i, obj in enumerate(self.scene.objects):
            if obj.static:
                continue
            for rid, robot in self.robots.items():
                hits = [p for p in c.getContactPoints(self.bodies[obj.id], robot.body) if p[8] < -TOLERANCE]
                if hits:
                    deepest = min(hits, key=lambda p: p[8])
                    link = next((n for n, k in robot.link.items() if k == deepest[4]), "base")
                    raise SceneError(self.scene.file, entry_name(i, obj),
                                     f"a pose clear of robot {rid!r}, but its link {link!r} at the home "
                                     f"pose reaches {-deepest[8]:.3f} m into it")

    def _check_at_rest(self) -> None:
        """Every movable object stands upright where the file says once settled."""
        for i, obj in enumerate(self.scene.objects):
            if obj.static:
                continue
            pos, orn = self.client.getBasePositionAndOrientation(self.bodies[obj.id])
            R = quat_to_matrix(orn)
            bottom = np.array(pos) - R[:, 2] * obj.size[2] / 2
            tilt = math.acos(max(-1.0, min(1.0, float(R[2, 2]))))
            shift = float(np.linalg.norm(bottom - np.array(obj.position)))
            if tilt > REST_TILT or shift > REST_SHIFT:
                raise SceneError(self.scene.file, entry_name(i, obj),
                                 f"a pose it rests at, but after {SETTLE_STEPS} settle steps it is tilted "
                                 f"{math.degrees(tilt):.1f} deg and {shift * 1000:.0f} mm from the file's "
                                 "pose (does it hang over its support's edge?)")

    def _spare_furniture(self, robot: Robot) -> None:
        """A simplification, documented in docs/architecture.md: TIAGo's arm links (not its hand)
        pass through fixed furniture. Without a full motion planner its 7-axis arm, reaching
        over a table edge from a mobile base, swept its elbow through the table top (seen)."""
        if not robot.model.spare_furniture:
            return
        fixed = [b for oid, b in self.bodies.items() if self.scene.object(oid).static]
        for name, link in robot.link.items():
            if name.startswith(robot.model.spare_furniture):
                for body in fixed:
                    self.client.setCollisionFilterPair(robot.body, body, link, -1, 0)

    def close(self) -> None:
        for robot in self.robots.values():
            robot.kin.close()
        self.client.disconnect()

    def __enter__(self) -> "World":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    # -- stepping ------------------------------------------------------------------------------
    def step(self, n: int = 1) -> None:
        for _ in range(n):
            self.client.stepSimulation()
        self.steps += n

    @property
    def sim_time(self) -> float:
        return self.steps * TIME_STEP

    # -- robots --------------------------------------------------------------------------------
    def robot(self, ident: str) -> Robot:
        try:
            return self.robots[ident]
        except KeyError:
            raise SimulationError(f"no robot {ident!r} in this world (robots: {', '.join(self.robots)})") from None

    def robot_state(self, ident: str) -> dict[str, Any]:
        """What the robot knows of itself: base pose, joints by name, tool poses, grippers."""
        r = self.robot(ident)
        pos, yaw = r.base_frame()
        q = r.q()
        names = {j: n for n, j in r.joint.items()}
        arms = {}
        for name, arm in r.arms.items():
            tp, tR = r.tcp_pose(arm)
            opening = float(sum(q[f] for f in arm.fingers)) if r.model.hand == PARALLEL else None
            arms[name] = {"tcp_position": tp.tolist(), "tcp_rotation": tR.tolist(),
                          "gripper_opening": opening, "holding": arm.held is not None}
        return {"robot": ident, "class": r.cls, "base_position": pos, "base_yaw": yaw,
                "joints": {names[j]: v for j, v in q.items()}, "arms": arms,
                "cameras": {cid: self.camera2world(cid).tolist() for cid in r.cameras},
                "sim_time": self.sim_time}

    def act(self, ident: str, action: Action | Mapping[str, Any]) -> ActionResult:
        """Execute one action (a record of ``pmk_net.wire.actions``, or its map) with physics."""
        robot = self.robot(ident)
        return actions.execute(self, robot, action)

    # -- cameras -------------------------------------------------------------------------------
    def camera_ids(self) -> list[str]:
        return list(self.fixed_cameras) + [cid for r in self.robots.values() for cid in r.cameras]

    def _mount(self, camera: str) -> tuple[Robot | None, Any]:
        if camera in self.fixed_cameras:
            return None, self.fixed_cameras[camera]
        for r in self.robots.values():
            if camera in r.cameras:
                return r, r.cameras[camera]
        raise SimulationError(f"no camera {camera!r} (cameras: {', '.join(self.camera_ids())})")

    def camera2world(self, camera: str) -> np.ndarray:
        """The camera's pose from its mounting and, when on a robot, the robot's joint state."""
        robot, mount = self._mount(camera)
        if robot is None:
            eye, target = np.array(mount.position), np.array(mount.look_at)
            sight = (target - eye) / np.linalg.norm(target - eye)
            up = (0.0, 1.0, 0.0) if abs(sight[2]) > 0.9 else (0.0, 0.0, 1.0)
            return look_at(eye, target, up=up)
        return link_camera2world(self.client, robot.body, robot.l(mount.link), np.array(mount.camera2link))

    def frame(self, camera: str, *, width: int | None = None, height: int | None = None) -> Frame:
        """Render one image of ``camera`` (its own size unless ``width``/``height`` are given)."""
        _, mount = self._mount(camera)
        w, h = width or mount.width, height or mount.height
        if not (16 <= w <= 1920 and 16 <= h <= 1440):
            raise SimulationError(f"frame size: expected 16..1920 x 16..1440 pixels, got {w}x{h}")
        return render(self.client, self.camera2world(camera), width=w, height=h, fov_y_deg=mount.fov,
                      camera=individual(self.scene.world, camera), near=0.02, far=max(5.0, mount.far),
                      renderer=self.renderer, time_ns=time.time_ns())  # type: ignore[arg-type]

    # -- ground truth (tests and benchmarks only) ----------------------------------------------
    def ground_truth(self) -> dict[str, Any]:
        """Every object's true pose and box, from the simulator. Never on an agent's path."""
        c = self.client
        objects = {}
        for obj in self.scene.objects:
            body = self.bodies[obj.id]
            pos, orn = c.getBasePositionAndOrientation(body)
            R = quat_to_matrix(orn)
            bottom = np.array(pos) - R @ np.array([0.0, 0.0, obj.size[2] / 2])
            lo, hi = c.getAABB(body, -1)
            objects[obj.id] = {"class": obj.cls, "tag": obj.tag, "position": bottom.tolist(),
                               "rotation": R.tolist(), "yaw": yaw_of(R), "aabb": [list(lo), list(hi)],
                               "up": R[:, 2].tolist()}
        robots = {}
        for rid, r in self.robots.items():
            pos, yaw = r.base_frame()
            robots[rid] = {"position": pos, "yaw": yaw}
        return {"objects": objects, "robots": robots, "customer": list(self.scene.customer),
                "sim_time": self.sim_time}

    def body_of(self, ident: str) -> int:
        try:
            return self.bodies[ident]
        except KeyError:
            raise SimulationError(f"no object {ident!r} in this world") from None

"""Whether the world itself finds a grasp or place pose for a YuMi arm at a point: the answer
the reachability tests compare PMK's with (the world's own IK and grasp recipe, on the real
pybullet twin, with nothing on the table but the table: reach is the arm's, collisions the
world's business at execution). No test lives here."""

from __future__ import annotations

import dataclasses
import functools
import math

import numpy as np

from pmk_net.geometry import rotation_z

SCENE = """
[world]
name = "reach"
[[object]]
id = "mainTable"
class = "MainTable"
tag = 6
position = [0.0, 0.3825, 0.0]
[[robot]]
id = "yumi"
class = "YuMi"
position = [0.0, 0.0, 0.765]
yaw = 1.5707963267948966
[customer]
position = [-1.8, 2.2, 0.0]
"""


@functools.lru_cache(maxsize=1)
def world():
    from pmk_net.sim.scene import parse_scene
    from pmk_net.sim.world import World

    return World(parse_scene(SCENE, "reach.toml"))


def world_reaches(side: str, kind: str, point) -> bool:
    """The world's verdict for the YuMi's ``side`` arm: a ``lateral`` or ``top`` grasp with its
    tool point at ``point`` (world frame), or a ``place`` of an object held by a lateral grasp."""
    from pmk_net.sim import motion
    from pmk_net.sim.grasping import choose_grasp, grasp_frames
    from pmk_net.wire.actions import Grasp

    w = world()
    robot = w.robot("yumi")
    arm = robot.arm(side)
    robot.reset({**robot.q(), **dict(zip(arm.joints, arm.home))})
    g = np.array(point, dtype=float)
    if kind in ("lateral", "top"):
        a = Grasp(arm=side, mode=kind, position=tuple(g), width=0.008, lift=0.12)
        tries = [a]
        if kind == "lateral":  # the agent's retries from other headings (robot/moves.turned_grasps)
            ahead = math.atan2(g[1] - 0.0, g[0] - 0.0)
            tries += [dataclasses.replace(a, approach=(math.cos(ahead + math.radians(t)),
                                                       math.sin(ahead + math.radians(t)), 0.0))
                      for t in (0, 30, -30, 60, -60)]
        return any(choose_grasp(w, robot, arm, grasp_frames(robot, arm, t, g), g, kind == "top", 0.12, 0.008)
                   is not None for t in tries)
    held = grasp_frames(robot, arm, Grasp(arm=side, mode="lateral", position=tuple(g), width=0.008, lift=0.12), g)
    for R_held in held:
        for t in (0.0, 0.4, -0.4, 0.8, -0.8, 1.2, -1.2):
            R = rotation_z(t) @ R_held
            if motion.approach_config(robot, arm, g + np.array([0, 0, 0.10]), R, [g], tries=1, world=w) is not None:
                return True
    return False


def base_point(world_point, base=(0.0, 0.0, 0.765), yaw=math.pi / 2):
    """A world point in the YuMi's base frame (x forward, y left)."""
    dx, dy, dz = (world_point[k] - base[k] for k in range(3))
    c, s = math.cos(yaw), math.sin(yaw)
    return c * dx + s * dy, -s * dx + c * dy, dz


def lifted_upright(world, glass_id: str, side: str, g) -> int | None:
    """Which of the world's grasps from the agent's headings (robot/moves.turned_grasps, as
    robot/grasping.take tries them) first lifts the glass upright by 5 cm, each from both arms
    at home: its index, or None; the world's state is restored afterwards."""
    from pmk_net.robot.moves import turned_grasps
    from pmk_net.sim.actions import execute
    from pmk_net.wire.actions import Grasp, Home

    robot = world.robot("yumi")
    base = world.scene.robots[0].position
    first = Grasp(arm=side, mode="lateral", position=tuple(g), width=0.008, lift=0.12)
    state = world.client.saveState()
    body = world.bodies[glass_id]
    try:
        for k, a in enumerate([first] + turned_grasps(first, base, g)):
            world.client.restoreState(state)
            for s in ("left", "right"):
                execute(world, robot, Home(arm=s))
            z0 = world.client.getBasePositionAndOrientation(body)[0][2]
            res = execute(world, robot, a)
            p, q = world.client.getBasePositionAndOrientation(body)
            up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
            if res.ok and p[2] > z0 + 0.05 and up[2] > math.cos(math.radians(10)):
                return k
        return None
    finally:
        world.client.restoreState(state)

"""Turning the box by one arm's hold of a wall's rim, measured in one process (issue 12,
docs/planning.md "Turning the box": the lift, session 8).

For a generated serve-wine seed, the real pybullet world of the layout is built; one arm takes a
top grasp of the middle of one of the box's walls at its rim (the fingers either side of the
1 cm wall, closing across it), lifts the box by ``--lift`` and moves the hand along the arc about
the box's centre in steps of 5 deg, the tool turned with it, to ``--turn`` deg; then it sets the
box down and lets go. It prints the box's turn, slide and tilt and the glass's tilt (the
simulator's poses: this is a probe of the world's physics, not of what an agent knows).

    flock /tmp/pmk-heavy.lock .venv/bin/python bench/lift.py --seed 2 --arm left --wall +y --turn 90
"""

from __future__ import annotations

import argparse
import math
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pmk_net.geometry import rotation_z  # noqa: E402
from pmk_net.sim import motion  # noqa: E402
from pmk_net.sim.generate import generate  # noqa: E402
from pmk_net.wire.actions import Grasp, Gripper  # noqa: E402

WALLS = {"-x": (-1.0, 0.0), "+x": (1.0, 0.0), "-y": (0.0, -1.0), "+y": (0.0, 1.0)}


def pose(world, oid: str) -> tuple[np.ndarray, float, float]:
    """Position, yaw (rad) and tilt from upright (deg) of the body of ``oid``."""
    p, q = world.client.getBasePositionAndOrientation(world.bodies[oid])
    R = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)
    return np.array(p), math.atan2(R[1, 0], R[0, 0]), math.degrees(math.acos(min(1.0, R[2, 2])))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seed", type=int, default=2)
    ap.add_argument("--arm", choices=("left", "right"), default="left")
    ap.add_argument("--wall", choices=sorted(WALLS), default="+y", help="the wall held, in the box's frame")
    ap.add_argument("--turn", type=float, default=90.0, help="deg about the box's centre")
    ap.add_argument("--lift", type=float, default=0.02, help="m")
    ap.add_argument("--speed", type=float, default=0.3, help="the joints' pace on the way (rad/s)")
    ns = ap.parse_args()
    from pmk_net.sim.world import World

    _, scene = generate(ns.seed, "serve-wine", world=False)
    box = next(o for o in scene.objects if o.cls == "Box")
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    world = World(scene)
    c0, yaw0, _ = pose(world, box.id)
    d = WALLS[ns.wall]
    dx, dy = math.cos(yaw0) * d[0] - math.sin(yaw0) * d[1], math.sin(yaw0) * d[0] + math.cos(yaw0) * d[1]
    r = box.size[0] / 2 - box.wall / 2
    rim = (c0[0] + dx * r, c0[1] + dy * r, box.position[2] + box.size[2] - 0.02)
    got = world.act("yumi", Grasp(arm=ns.arm, mode="top", position=rim, width=0.012, lift=min(ns.lift, 0.01),
                                  closing=(dx, dy, 0.0)))
    print(f"seed {ns.seed}: {ns.arm} arm's top grasp of the {ns.wall} wall's rim at {np.round(rim, 3).tolist()}: "
          f"{'held' if got.ok else got.reason}")
    if not got.ok:
        return
    robot = world.robots["yumi"]
    arm = robot.arm(ns.arm)
    p0, R0 = robot.tcp_pose(arm)
    if ns.lift > 0.01:  # the rest of the lift slowly: a quick lift of 15 cm tipped the glass
        motion.line(world, robot, arm, p0 + np.array([0.0, 0.0, ns.lift - 0.01]), R0, pieces=12, speed=ns.speed,
                    tolerate_block=True)
        p0, R0 = robot.tcp_pose(arm)
        print(f"  lifted: glass tilt {pose(world, glass.id)[2]:.1f} deg")
    turn = math.radians(ns.turn)
    n = max(2, round(abs(ns.turn) / 5))
    for k in range(1, n + 1):
        Rz = rotation_z(turn * k / n)
        xy = c0[:2] + Rz[:2, :2] @ (p0[:2] - c0[:2])
        ok, why = motion.line(world, robot, arm, (xy[0], xy[1], p0[2]), Rz @ R0, pieces=1, speed=ns.speed,
                              tolerate_block=True)
        c, yaw, tilt = pose(world, box.id)
        hand, Rh = robot.tcp_pose(arm)
        hand_yaw = math.degrees(math.atan2((Rh @ R0.T)[1, 0], (Rh @ R0.T)[0, 0]))
        print(f"  hand {math.degrees(turn * k / n):+5.0f} deg: box {math.degrees(yaw - yaw0):+6.1f} deg, "
              f"slid {np.linalg.norm(c[:2] - c0[:2]) * 100:4.1f} cm, tilt {tilt:4.1f} deg, glass tilt "
              f"{pose(world, glass.id)[2]:4.1f} deg, hand {np.linalg.norm(hand[:2] - xy) * 1000:4.0f} mm off the arc, "
              f"turned {hand_yaw:+6.1f} deg")
        if not ok:
            print(f"  stopped: {why}")
            break
    p1, R1 = robot.tcp_pose(arm)
    motion.line(world, robot, arm, p1 - np.array([0.0, 0.0, ns.lift]), R1, pieces=12, speed=ns.speed,
                tolerate_block=True)
    world.act("yumi", Gripper(arm=ns.arm, open=True))
    motion.line(world, robot, arm, robot.tcp_pose(arm)[0] + np.array([0.0, 0.0, 0.08]), R1, pieces=2,
                speed=0.3, tolerate_block=True)
    world.step(120)
    c, yaw, tilt = pose(world, box.id)
    print(f"set down: box turned {math.degrees(yaw - yaw0):+.1f} deg, slid {np.linalg.norm(c[:2] - c0[:2]) * 100:.1f} cm; "
          f"glass tilt {pose(world, glass.id)[2]:.1f} deg")


if __name__ == "__main__":
    main()

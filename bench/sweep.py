"""What the dense check of a grasp's way costs (issue 12, ``pmk_net/sim/sweep.py``).

On generated serve-wine layouts (the glass in the box), for the frame the world's grasp chooses:
the baseline is the waypoint check it replaces, in the same process (``motion.config_hits`` at
the approach's and lines' configurations, points along the links in the objects' boxes); then
the dense check of the same lines (``sweep.hits``: every 8 mm of motion, the simulator's shapes)
and the joint-space approach from home (``sweep.way``); and ``choose_grasp`` whole. Best of 3.

    flock /tmp/pmk-heavy.lock .venv/bin/python bench/sweep.py [--seeds 21,22,1]
"""

from __future__ import annotations

import argparse
import platform
import time

import numpy as np


def _best(f, n: int = 3) -> float:
    out = []
    for _ in range(n):
        t = time.perf_counter()
        f()
        out.append(time.perf_counter() - t)
    return min(out)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", default="21,22,1")
    args = ap.parse_args()
    from pmk_net.planning import execute as ex
    from pmk_net.sim import motion, sweep
    from pmk_net.sim.generate import generate
    from pmk_net.sim.grasping import choose_grasp, grasp_frames
    from pmk_net.sim.world import World

    print(f"# bench/sweep.py — {time.strftime('%Y-%m-%d %H:%M')} — {platform.machine()}, "
          f"Python {platform.python_version()}")
    for seed in (int(s) for s in args.seeds.split(",")):
        _, scene = generate(seed, "serve-wine", world=False)
        glass = next(o for o in scene.objects if o.cls == "WineGlass")
        box = next(o for o in scene.objects if o.cls == "Box")
        world = World(scene)
        try:
            c, robot = world.client, world.robot("yumi")
            side = "left" if box.position[0] < 0 else "right"
            arm, body = robot.arm(side), world.bodies[glass.id]
            lo, hi = c.getAABB(body, -1)
            pos = c.getBasePositionAndOrientation(body)[0]
            grasp = ex.grasp_action(side, ex.Pose(position=(pos[0], pos[1], lo[2]), lo=tuple(lo), hi=tuple(hi)),
                                    {"height": 0.08, "width": 0.008}, "lateral")
            g = np.array(grasp.position)
            frames = grasp_frames(robot, arm, grasp, g)
            t_choose = _best(lambda: choose_grasp(world, robot, arm, frames, g, False, 0.12, 0.008), 1)
            plan = choose_grasp(world, robot, arm, frames, g, False, 0.12, 0.008)
            if plan is None:
                print(f"seed {seed:3d} {side:5s}: no grasp pose (choose_grasp {t_choose:.2f} s)")
                continue
            R, pre, above, then = plan
            q = motion.approach_config(robot, arm, above, R, then, tries=3, world=world)
            lines = sweep.line_configs(robot, arm, q, R, above, then[:2])
            base = _best(lambda: [motion.config_hits(world, robot, arm, cfg, margin=0.01, spare=g) for cfg in lines])
            dense = _best(lambda: sweep.hits(world, robot, arm, lines, spare=[body], fingers=arm.finger_open))
            appr = _best(lambda: sweep.way(world, robot, arm, q, fingers=arm.finger_open))
            n = sum(sweep.samples(sweep.chain_reach(robot, arm), a, b) for a, b in zip(lines, lines[1:]))
            print(f"seed {seed:3d} {side:5s}: waypoints (baseline) {base * 1000:7.1f} ms | dense lines {dense * 1000:7.1f} ms"
                  f" = {dense / base:5.1f} x ({n} samples) | approach way {appr * 1000:7.1f} ms"
                  f" | choose_grasp {t_choose:5.2f} s")
        finally:
            world.close()


if __name__ == "__main__":
    main()

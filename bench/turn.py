"""Turning the box in place, measured in one process (issue 12, docs/planning.md "Turning the box").

For each generated serve-wine seed whose glass PMK says no arm takes (the drink at the box's
inner corner), the real pybullet world of the layout is built and the box is turned the way PMK
asks by one of the ways below, the simulator's poses re-read between pushes (as an agent would
re-perceive them); after each push it prints the angle turned, the box's slide, the glass's tilt,
and whether PMK, re-asked from the turned pose, names an arm. When it does, the world's grasp of
that arm (the agent's headings) is tried on a saved state: lifted upright or not.

    .venv/bin/python bench/turn.py --seeds 2,6 --way couple --no-grasp   # both arms at once (sim.turning)
    .venv/bin/python bench/turn.py --seeds 2 --way pivot --pushes 4      # one arm pins, the other pushes
    .venv/bin/python bench/turn.py --seeds 2 --way push                  # the one-wall pushes before

Runs longer than a minute: hold the heavy-run lock (flock /tmp/pmk-heavy.lock ...).
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import re
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from pmk_net.knowledge.ontology import load_ontology  # noqa: E402
from pmk_net.planning.turn import couples, pin_points, turn_pushes  # noqa: E402
from pmk_net.reasoning import Context, answer  # noqa: E402
from pmk_net.sim.generate import generate  # noqa: E402
from tests.reach_truth import lifted_upright  # noqa: E402
from tests.scene_facts import truth_facts  # noqa: E402
from pmk_net.sim import motion  # noqa: E402
from pmk_net.sim.turning import PUSH_SPEED  # noqa: E402

STEM = 0.08
#: where a couple's fingers meet the walls, above the box's bottom (m)
HEIGHT = 0.135
VERBOSE = False
#: the angle one couple turns the box by (rad)
STEP = math.radians(20)


def _lifted_text(world, glass_id, side, g) -> str:
    k = lifted_upright(world, glass_id, side, g)
    return "not lifted" if k is None else f"lifted (heading {k})"


def pose(world, oid):
    p, q = world.client.getBasePositionAndOrientation(world.bodies[oid])
    up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    return np.array(p), world.client.getEulerFromQuaternion(q)[2], math.degrees(math.acos(min(1.0, float(up[2]))))


def as_scene(scene, world, box, glass):
    """``scene`` with the box and glass where the simulator has them now (standing)."""
    c, yaw, _ = pose(world, box.id)
    g, _, _ = pose(world, glass.id)
    objects = tuple(dataclasses.replace(o, position=(float(c[0]), float(c[1]), o.position[2]), yaw=float(yaw))
                    if o.id == box.id else
                    dataclasses.replace(o, position=(float(g[0]), float(g[1]), o.position[2]))
                    if o.id == glass.id else o for o in scene.objects)
    return dataclasses.replace(scene, objects=objects)


def ask(onto, scene, glass):
    got = answer(Context(world=scene.world, ontology=onto, facts=truth_facts(scene)),
                 "robot-reachability-grasping", {"artifact": glass.id, "robot": "yumi"})
    m = re.search(r"turned ([+-]\d+) deg about its centre", " ".join(got.explanation))
    return [a["side"] for a in got.answers], (math.radians(float(m.group(1))) if m else None)



#: the pivot's probe (way "pivot"): how far below the floor's top the pin's fingertips are
#: commanded (m), so its motors press; its pace down and up (rad/s)
PRESS, PIN_SPEED = 0.012, 0.3


def _down(arm) -> np.ndarray:
    """Fingers pointing down, closing along x."""
    return motion.tool_rotation((0, 0, -1), (1, 0, 0))


def _tip(arm) -> float:
    return float(arm.extra.get("tip", 0.01))


def pin_and_push(world, robot, pin_arm, pin: np.ndarray, push_arm,
                 contact: np.ndarray, direction: np.ndarray, distance: float,
                 box_body: int) -> tuple[bool, str]:
    """Pin the box at ``pin`` (a point on its floor's top) with ``pin_arm``'s closed fingers and
    push it at ``contact`` along ``direction`` by ``distance`` with ``push_arm``; (ok, reason).
    Nothing moves when either arm has no pose for its part."""
    Rp = _down(pin_arm)
    tip = np.array([0.0, 0.0, _tip(pin_arm)])
    touch = pin + tip                      # tool point with the fingertips on the floor
    above = touch + [0.0, 0.0, 0.12]
    if motion.approach_config(robot, pin_arm, above, Rp, [touch + [0, 0, 0.01], touch - [0, 0, PRESS]],
                              world=world) is None:
        return False, f"no pose of the {pin_arm.name} arm pins the box at {np.round(pin, 3).tolist()}"
    d = np.array([direction[0], direction[1], 0.0])
    d = d / np.linalg.norm(d)
    Rs = motion.tool_rotation((0, 0, -1), np.cross([0, 0, 1], d))
    start = contact - d * 0.05
    end = contact + d * distance
    if motion.approach_config(robot, push_arm, start + [0, 0, 0.10], Rs, [start, end]) is None:
        return False, (f"the push from {np.round(start, 3).tolist()} along {np.round(d[:2], 2).tolist()} is out "
                       f"of the {push_arm.name} arm's reach")
    # the pin: fingers closed, down onto the floor, then pressed
    motion.set_fingers(world, robot, pin_arm, pin_arm.finger_closed, steps=12)
    ok, why = motion.approach(world, robot, pin_arm, above, Rp, [touch, touch - [0, 0, PRESS]])
    if ok:
        ok, why = motion.line(world, robot, pin_arm, touch + [0, 0, 0.01], Rp, pieces=3)
    if not ok:
        return False, why
    motion.line(world, robot, pin_arm, touch - [0, 0, PRESS], Rp, pieces=2, speed=PIN_SPEED, tolerate_block=True)
    if box_body not in motion.finger_contacts(robot, pin_arm):
        _lift(world, robot, pin_arm, Rp)
        return False, f"the {pin_arm.name} arm's fingers did not meet the box's floor at {np.round(pin, 3).tolist()}"
    # the push, the pin's motors still commanded below the floor
    motion.set_fingers(world, robot, push_arm, [0.015] * len(push_arm.fingers), steps=12)
    ok, why = motion.approach(world, robot, push_arm, start + [0, 0, 0.10], Rs, [start, end])
    if ok:
        ok, why = motion.line(world, robot, push_arm, start, Rs, pieces=2)
    felt: set[int] = set()
    if ok:
        pieces = max(2, int(distance / 0.01))
        p0 = robot.tcp_pose(push_arm)[0]
        for k in range(1, pieces + 1):
            ok, why = motion.line(world, robot, push_arm, p0 + (end - p0) * k / pieces, Rs, pieces=1,
                                  speed=PUSH_SPEED, tolerate_block=True)
            felt |= set(motion.finger_contacts(robot, push_arm))
            if not ok:
                break
        motion.line(world, robot, push_arm, robot.tcp_pose(push_arm)[0] - d * 0.04, Rs, pieces=1,
                    tolerate_block=True)
        motion.line(world, robot, push_arm, robot.tcp_pose(push_arm)[0] + [0, 0, 0.12], Rs, pieces=2,
                    tolerate_block=True)
    _lift(world, robot, pin_arm, Rp)
    if not ok:
        return False, why
    if box_body not in felt:
        return False, "the pushing fingers met nothing along the push"
    return True, ""


def _lift(world, robot, arm, R: np.ndarray) -> None:
    motion.line(world, robot, arm, robot.tcp_pose(arm)[0] + [0, 0, 0.12], R, pieces=3, speed=PIN_SPEED,
                tolerate_block=True)


def one_push(world, robot, way, box, glass, goal_left, base):
    """One push of ``way``; (arms, reason)."""
    from pmk_net.sim.actions import execute
    from pmk_net.wire.actions import Home, Push

    half, wall = box.size[0] / 2, box.wall
    c, yaw, _ = pose(world, box.id)
    g = pose(world, glass.id)[0]
    pushes = turn_pushes(c[:2], yaw, half, wall, goal_left, base, [g[:2]])
    why = "no push"
    if way == "couple":
        from pmk_net.sim.turning import couple_turn
        step = math.copysign(min(abs(goal_left), STEP), goal_left)
        t = couple_turn(world, robot, couples(c[:2], yaw, half, wall, goal_left, base, g[:2]), c[:2], step,
                        box.position[2] + HEIGHT)
        for s in ("left", "right"):
            execute(world, robot, Home(arm=s))
        if t.degrees == 0:
            return None, t.reason
        return ("couple " + ", ".join(f"{a} at ({p[0]:.3f}, {p[1]:.3f}) along ({d[0]:+.2f}, {d[1]:+.2f})"
                                      for a, p, d in t.pushes)
                + f"; hands {t.degrees:+.0f} deg{'' if t.ok else ' (' + t.reason + ')'}"), ""
    for contact, d in pushes:
        at = (contact[0], contact[1], box.position[2] + 0.115)
        if way == "push":
            for side in ("left", "right"):
                r = execute(world, robot, Push(arm=side, contact=at, direction=d, distance=0.06))
                if r.ok:
                    return side, ""
                why = r.reason
            continue
        for pin in pin_points(c[:2], yaw, half, wall, g[:2]):
            for pin_side, push_side in (("left", "right"), ("right", "left")):
                ok, why = pin_and_push(world, robot, robot.arm(pin_side),
                                       np.array([pin[0], pin[1], box.position[2] + wall]),
                                       robot.arm(push_side), np.array(at), np.array(d), 0.04,
                                       world.bodies[box.id])
                for s in ("left", "right"):
                    execute(world, robot, Home(arm=s))
                if ok:
                    return f"pin {pin_side} at ({pin[0]:.3f}, {pin[1]:.3f}), push {push_side}", ""
    return None, why


def run(seed, way, pushes, onto, grasp):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-wine", world=False, ontology=onto)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    box = next(o for o in scene.objects if o.cls == "Box")
    arms, goal = ask(onto, scene, glass)
    print(f"seed {seed}: PMK names {arms or 'no arm'}; turn asked "
          f"{'none' if goal is None else f'{math.degrees(goal):+.0f} deg'}", flush=True)
    if arms or goal is None:
        return
    world = World(scene)
    t0 = time.perf_counter()
    try:
        robot = world.robot("yumi")
        base = scene.robots[0].position
        c0, yaw0, _ = pose(world, box.id)
        last = c0
        turned = 0.0
        for k in range(1, pushes + 1):
            by, why = one_push(world, robot, way, box, glass, goal - turned, base)
            world.step(120)
            c, yaw, tilt = pose(world, box.id)
            g, _, gtilt = pose(world, glass.id)
            turned = (yaw - yaw0 + math.pi) % (2 * math.pi) - math.pi
            now = as_scene(scene, world, box, glass)
            said, _ = ask(onto, now, glass) if gtilt < 10 else ([], None)
            print(f"  push {k}: {by or 'none: ' + why}; turned {math.degrees(turned):+.1f} deg, slid "
                  f"{100 * np.linalg.norm(c[:2] - last[:2]):.1f} cm this push, "
                  f"{100 * np.linalg.norm(c[:2] - c0[:2]):.1f} cm in all; box tilt {tilt:.1f}, glass tilt "
                  f"{gtilt:.1f} deg; PMK names {said or 'no arm'} ({time.perf_counter() - t0:.0f} s)", flush=True)
            last = c
            if by is None or gtilt > 10:
                break
            if said:
                if grasp:
                    gp = np.array([g[0], g[1], box.position[2] + box.wall + STEM])
                    for side in said:
                        print(f"    world grasp, {side} arm: {_lifted_text(world, glass.id, side, gp)}", flush=True)
                break
    finally:
        world.close()


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--seeds", default="2,6,9")
    ap.add_argument("--way", choices=("couple", "pivot", "push"), default="pivot")
    ap.add_argument("--pushes", type=int, default=10)
    ap.add_argument("--no-grasp", action="store_true")
    ap.add_argument("--height", type=float, default=HEIGHT, help="a couple's contact height above the box's bottom")
    ap.add_argument("--step", type=float, default=math.degrees(STEP), help="the angle of one couple (deg)")
    args = ap.parse_args(argv)
    globals().update(HEIGHT=args.height, STEP=math.radians(args.step))
    onto = load_ontology()
    for seed in (int(s) for s in args.seeds.split(",")):
        run(seed, args.way, args.pushes, onto, not args.no_grasp)


if __name__ == "__main__":
    main()

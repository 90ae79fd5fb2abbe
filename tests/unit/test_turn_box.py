"""Issue 12, "move the container": the part that works. For generated serve-wine seed 2 PMK says
no arm takes the glass clear of its box's walls, and that a quarter turn of the box would let an
arm (reach.container_move). Here the YuMi's free arms turn the box that way by pushes on the
outside of its walls (planning.turn.turn_pushes, the world's ``push``; the arm stays where the push left it:
sent home, its next push from there found no IK), on the real
pybullet world of the layout: the box must turn the way PMK asked, by at least 10 degrees in
three pushes, and the glass must still stand in it (both read from the simulator's state, in the
test only). The pushes are planned here from the simulator's box pose, as an agent would from
the perceived one; the full quarter turn, the re-perception and the pick are not yet a plan
step (docs/planning.md "Turning the box")."""

from __future__ import annotations

import dataclasses
import math
import re

import numpy as np
import pytest

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.turn import turn_pushes
from pmk_net.reasoning import Context, answer
from pmk_net.sim.actions import execute
from pmk_net.sim.generate import generate
from pmk_net.wire.actions import Push
from tests.scene_facts import truth_facts

pytestmark = pytest.mark.slow


def _pose(world, oid):
    p, q = world.client.getBasePositionAndOrientation(world.bodies[oid])
    up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    return np.array(p), world.client.getEulerFromQuaternion(q)[2], math.degrees(math.acos(min(1.0, float(up[2]))))


@pytest.mark.parametrize("seed", [2, 6])
def test_free_arms_turn_the_box_the_way_pmk_asks_and_the_glass_still_stands_in_it(seed):
    from pmk_net.sim.world import World

    onto = load_ontology()
    _, scene = generate(seed, "serve-wine", world=False, ontology=onto)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    box = next(o for o in scene.objects if o.cls == "Box")
    ctx = Context(world=scene.world, ontology=onto, facts=truth_facts(scene))
    got = answer(ctx, "robot-reachability-grasping", {"artifact": glass.id, "robot": "yumi"})
    assert not got.answers, "an arm takes the glass: the layout no longer shows the case"
    m = re.search(r"turned ([+-]\d+) deg about its centre", got.explanation[-1])
    assert m, got.explanation[-1]
    goal = math.radians(float(m.group(1)))
    half, wall = box.size[0] / 2, 0.01
    world = World(scene)
    try:
        robot = world.robot("yumi")
        base = scene.robots[0].position
        _, yaw0, _ = _pose(world, box.id)
        done = 0
        for _ in range(3):
            c, yaw, _ = _pose(world, box.id)
            left = goal - (yaw - yaw0)
            for contact, d in turn_pushes(c[:2], yaw, half, wall, left, base, [_pose(world, glass.id)[0][:2]]):
                push = Push(arm="left", contact=(contact[0], contact[1], box.position[2] + 0.115), direction=d,
                            distance=0.06)
                arm = next((a for a in ("left", "right") if execute(world, robot, dataclasses.replace(push, arm=a)).ok), None)
                if arm is not None:
                    done += 1
                    break
        world.step(240)
        c, yaw, tilt = _pose(world, box.id)
        g, _, gtilt = _pose(world, glass.id)
    finally:
        world.close()
    assert done == 3, f"only {done} of 3 pushes could be made"
    turned = math.degrees((yaw - yaw0 + math.pi) % (2 * math.pi) - math.pi)
    assert math.copysign(1, turned) == math.copysign(1, goal) and abs(turned) >= 10, turned
    assert tilt < 3 and gtilt < 4, (tilt, gtilt)
    rel = np.array([[math.cos(yaw), math.sin(yaw)], [-math.sin(yaw), math.cos(yaw)]]) @ (g[:2] - c[:2])
    assert np.all(np.abs(rel) < half - wall) and g[2] > c[2] - 0.02, (rel, g, c)

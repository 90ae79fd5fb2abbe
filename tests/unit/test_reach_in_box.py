"""Issue 12's drink at a box's inner corner (the competence batch's serve-wine seeds 2 and 6):
the reach map (the arm alone) says an arm reaches the glass, and the world's grasp, which keeps
the arm out of the box's walls, finds no pose (or its first approach knocks the glass over).
robot-reachability-grasping now also asks that the hand clear the container's perceived walls
(reasoning.reach.clear_of_walls), so PMK says no before the grasp.

Checked on the generated layouts against the world's own grasp recipe on the real pybullet
world of the layout, box and all (sim/grasping.choose_grasp with the agent's retry headings):
for each arm the map alone claims, PMK's answer is the world's. On main PMK claimed seed 2's
right arm, for which the world finds no grasp pose; seed 3 is the other way round: a glass
away from the walls that the left arm's steep approach takes, which PMK must still claim."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest
from rdflib import URIRef

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.reasoning import Context, answer
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.reach import reaches, robot_arms
from pmk_net.sim.generate import generate
from pmk_net.vocab import IOC, individual
from tests.scene_facts import truth_facts

pytestmark = pytest.mark.slow

STEM = 0.08   # ioc:WineGlass_Stem's grasp height


def _world_grasps(world, side: str, g: np.ndarray) -> bool:
    from pmk_net.sim.grasping import choose_grasp, grasp_frames
    from pmk_net.wire.actions import Grasp

    robot = world.robot("yumi")
    arm = robot.arm(side)
    robot.reset({**robot.q(), **dict(zip(arm.joints, arm.home))})
    a = Grasp(arm=side, mode="lateral", position=tuple(g), width=0.008, lift=0.12)
    ahead = math.atan2(g[1], g[0])   # the base at the origin: robot/moves.turned_grasps
    tries = [a] + [dataclasses.replace(a, approach=(math.cos(ahead + math.radians(t)), math.sin(ahead + math.radians(t)), 0.0))
                   for t in (0, 30, -30, 60, -60)]
    return any(choose_grasp(world, robot, arm, grasp_frames(robot, arm, t, g), g, False, 0.12, 0.008) is not None
               for t in tries)


@pytest.mark.parametrize("seed", [2, 3])
def test_pmk_says_an_arm_reaches_a_drink_in_a_box_exactly_when_the_world_grasps_it_there(seed):
    from pmk_net.sim.world import World

    onto = load_ontology()
    _, scene = generate(seed, "serve-wine", world=False, ontology=onto)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    assert glass.position[2] > next(o for o in scene.objects if o.cls == "Box").position[2]
    g = np.array([glass.position[0], glass.position[1], glass.position[2] + STEM])
    ctx = Context(world=scene.world, ontology=onto, facts=truth_facts(scene))
    said = {a["side"] for a in answer(ctx, "robot-reachability-grasping",
                                      {"artifact": glass.id, "robot": "yumi"}).answers}
    kb = Kb(ctx.facts, onto, scene.world)   # the map alone: what PMK said before the walls counted
    claimed = {ra.side for ra in robot_arms(kb, URIRef(individual(scene.world, "yumi")))
               if reaches(kb, ra, g, "lateral")[0]}
    assert claimed, "the map claims no arm: this layout does not show the case"
    world = World(scene)
    try:
        truth = {side for side in sorted(claimed) if _world_grasps(world, side, g)}
    finally:
        world.close()
    assert said == truth, (seed, said, truth, claimed)


"""Open failure cause (1) of issue 12's competence batch: a drink standing in the box, away from
its walls, that no arm's hand reached level or tilted 0.35 rad without the arm meeting a wall
(seed 1 of the generated serve-wine layouts: "no grasp pose … within the left arm's reach").
The world now also tries a steep approach (sim/grasping.PITCHES), lower on the stem so that the
gripper clears the bowl (STEEP_DROP), and a place backs out the way the hand came in.

On the real pybullet world of the generated layout: the left arm takes the glass out of the box,
carries it as the agents do (robot/moves.carries) and sets it down on the servingTable's drinks
region; the glass must stand upright inside that region, whose rectangle comes from the
ontology's class facts (sim/generate.Layout), not from the code under test. Before the change
the grasp found no pose; with the steep approach at the stem's own height the glass was tipped
10 degrees by the gripper and lay on its side after the place (both seen on this seed)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmk_net.robot.moves import carries
from pmk_net.sim.actions import execute
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate
from pmk_net.wire.actions import Grasp, Place

pytestmark = pytest.mark.slow


def _tilt(world, body) -> float:
    _, q = world.client.getBasePositionAndOrientation(body)
    up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    return math.degrees(math.acos(min(1.0, float(up[2]))))


@pytest.mark.parametrize("seed", [1])
def test_a_glass_in_the_box_is_taken_out_over_the_walls_and_set_down_standing(seed):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-wine", world=False)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    box = next(o for o in scene.objects if o.cls == "Box")
    serving = scene.object("servingTable")
    assert glass.position[2] > box.position[2], "the generated glass stands in the box"
    world = World(scene)
    try:
        robot, body = world.robot("yumi"), world.bodies[glass.id]
        stem = (glass.position[0], glass.position[1], glass.position[2] + 0.08)   # ioc:WineGlass_Stem
        took = execute(world, robot, Grasp(arm="left", mode="lateral", position=stem, width=0.008, lift=0.12))
        assert took.ok, took.reason
        assert _tilt(world, body) < 4.0, "the gripper tipped the glass as it closed"
        region = Layout(default_ontology_graph()).regions("ServingTable", (0.0, 0.0))[0]
        top = world.client.getAABB(world.bodies["servingTable"], -1)[1][2]
        centre = (serving.position[0] + region.centre[0], serving.position[1] + region.centre[1])
        to = [centre[0], centre[1], top + 0.086]        # reasoning.reach.PLACE_HEIGHT: the stem's hold
        tcp, rot = robot.tcp_pose(robot.arm("left"))
        for up, over in carries("left", tcp.tolist(), to, rot.tolist()):
            if execute(world, robot, up).ok and execute(world, robot, over).ok:
                break
        else:
            pytest.fail("no carry over to the servingTable")
        put = execute(world, robot, Place(arm="left", position=tuple(to)))
        assert put.ok, put.reason
        world.step(240)
        pos, _ = world.client.getBasePositionAndOrientation(body)
        assert _tilt(world, body) < 4.0, "the glass does not stand"
        assert all(abs(pos[k] - centre[k]) <= region.half[k] for k in range(2)), (pos, centre, region.half)
    finally:
        world.close()

"""A hand that has just set a drink down leaves the cameras' view of it (issue 12, "a drink just
placed is not seen again"; generated serve-coffee seed 15, 2026-12-18): the right arm's place of
the cup on ST1 left the hand 8 cm over the cup's top, where no straight tool line took it back to
its rest ("after the place, the right arm stays out of the way at [0.006, 0.393, 1.067]"); the
cup stood upright in ST1, but the hand hid its top tag from the fixed camera and from every look
of the wrist camera, and the task stopped: "after placing, no camera sees cup01".

On the real pybullet world of generated layouts: the layout's cup stands at ST1's centre (ST1
from the ontology's class facts around the smallTable), the right hand is put over it as that
place left it, and the executor takes it away as after a place (robot/steps.leave). The fixed
camera's rendered frame must then detect the cup's tag where the cup stands, and the cup must not
have moved. On the code before, the hand stayed over the cup and the frame had no cup in it."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmk_net.perception import Sensor, TagDetector, TaggedObject, observe
from pmk_net.planning.model import Step
from pmk_net.robot import steps
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate
from pmk_net.vocab import IOC
from pmk_net.wire.actions import Move

from tests.executors import yumi_executor

pytestmark = pytest.mark.slow

FIXED = "fixed-camera"



@pytest.mark.parametrize("seed", [15])
def test_the_hand_that_placed_a_cup_leaves_the_fixed_cameras_view_of_it(seed):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-coffee", world=False)
    cup = next(o for o in scene.objects if o.cls == "Cup")
    graph = default_ontology_graph()
    st1 = next(r for r in Layout(graph).regions("SmallTable", scene.object("smallTable").position[:2])
               if r.label == "ST1")
    world = World(scene)
    try:
        c, body = world.client, world.bodies[cup.id]
        x = yumi_executor(world)
        for o in scene.objects:  # what else stands on the smallTable goes (the plan pushed it aside)
            if not o.static and o.id != cup.id and math.dist(o.position[:2], st1.centre[:2]) < 0.12:
                c.resetBasePositionAndOrientation(world.bodies[o.id], [2.0, 2.0, 0.2], [0, 0, 0, 1])
        lo, hi = c.getAABB(body, -1)
        top = float(c.getAABB(world.bodies["smallTable"], -1)[1][2])
        c.resetBasePositionAndOrientation(body, [st1.centre[0], st1.centre[1], top + (hi[2] - lo[2]) / 2 + 0.001],
                                          c.getBasePositionAndOrientation(body)[1])
        world.step(120)
        where, _ = c.getBasePositionAndOrientation(body)
        cup_top = c.getAABB(body, -1)[1][2]
        tags = [TaggedObject.of(o) for o in scene.catalogue().objects]
        fixed = Sensor.from_graph(graph, str(IOC.FixedCamera))

        def seen():
            return {o.iri.rsplit("/", 1)[1]: o for o in observe(world.frame(FIXED), TagDetector(), tags,
                                                                  fixed).observations}
        assert cup.id in seen(), f"seed {seed}: the fixed camera does not see the cup on ST1 to begin with"
        # the hand as the place left it: fingers down, 8 cm over the cup's top, a little toward the robot
        over = (where[0] + 0.006, where[1] - 0.037, cup_top + 0.08)
        moved = world.act("yumi", Move(arm="right", position=over, approach=(0.0, 0.0, -1.0)))
        assert moved.ok, f"seed {seed}: the hand could not be put over the cup: {moved.reason}"
        assert cup.id not in seen(), f"seed {seed}: the hand over the cup does not hide it: no case to test"
        steps.leave(x, Step(action="place", robot="yumi", arm=str(IOC.YuMi_RightArm)), top=cup_top)
        world.step(60)
        now, _ = c.getBasePositionAndOrientation(body)
        assert math.dist(now, where) < 0.005, \
            f"seed {seed}: the hand's way out moved the cup from {np.round(where, 3).tolist()} to {np.round(now, 3).tolist()}"
        got = seen().get(cup.id)
        hand = world.robot_state("yumi")["arms"]["right"]["tcp_position"]
        assert got is not None and math.dist(got.position[:2], now[:2]) < 0.02, \
            f"seed {seed}: the fixed camera still does not see the cup at {np.round(now, 3).tolist()} " \
            f"(the hand at {np.round(hand, 3).tolist()})"
    finally:
        world.close()

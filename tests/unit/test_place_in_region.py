"""Issue 12's "place elsewhere in the region" (the competence batch's serve-coffee seed 2): the
right arm holds the cup by its rim, as the agent's grasp took it out of the box; the map says
the arm reaches the hand-over region ST1's centre, the world's place with that hold finds no
pose there, and ST2, the other hand-over region, is taken by the can. On main the correction
took ST1 off the arm's placements and no plan was left.

On the real pybullet world of the generated layout: the world refuses ST1's centre; with that
refusal recorded as execution records it (a pmk:UnreachedPose), PMK still answers ST1 for the
right arm at other points of it, clear of what stays on the smallTable; the world's own place
accepts one of the first of them, and the cup stands upright inside ST1, whose rectangle comes
from the ontology's class facts (sim/generate.Layout), not from the code under test."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmk_net.knowledge.ontology import load_ontology
from pmk_net.planning.execute import place_action, unreached_facts
from pmk_net.reasoning import Context, answer
from pmk_net.robot.moves import carries, turned_grasps
from pmk_net.sim.actions import execute
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate
from pmk_net.vocab import IOC, PMK
from pmk_net.wire.actions import Grasp
from tests.scene_facts import truth_facts

pytestmark = pytest.mark.slow

RIM = {"height": float(default_ontology_graph().value(IOC.Cup_Rim, PMK.graspHeight)), "width": 0.005}


def _st1(ctx, extra=()):
    for t in extra:
        ctx.facts.add(t)
    got = answer(ctx, "robot-reachability-placement", {"arm": str(IOC.YuMi_RightArm), "robot": "yumi",
                                                         "artifact": "cup01"}).answers
    return next((a for a in got if a["region"] == str(IOC.SmallTable_DrinksRegion)), None)


@pytest.mark.parametrize("seed", [2])
def test_a_place_refused_at_the_regions_centre_goes_to_another_point_of_it(seed):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-coffee", world=False)
    cup = next(o for o in scene.objects if o.cls == "Cup")
    small = scene.object("smallTable")
    region = next(r for r in Layout(default_ontology_graph()).regions("SmallTable", small.position[:2])
                  if r.label == "ST1")
    world = World(scene)
    try:
        robot = world.robot("yumi")
        top = world.client.getAABB(world.bodies["smallTable"], -1)[1][2]
        rim = (cup.position[0], cup.position[1], cup.position[2] + RIM["height"] - 0.02)
        first = Grasp(arm="right", mode="top", position=rim, width=RIM["width"], lift=0.12)
        took = None
        for a in [first] + turned_grasps(first, (0.0, 0.0), cup.position):   # as robot/grasping.take
            took = execute(world, robot, a)
            if took.ok:
                break
        assert took is not None and took.ok, took
        ctx = Context(world=scene.world, ontology=load_ontology(), facts=truth_facts(scene))
        before = _st1(ctx)
        assert before is not None, "PMK: the right arm does not place in ST1 at all"
        centre = (region.centre[0], region.centre[1], top)
        put = place_action("right", centre, top, RIM, "top")
        tcp, rot = robot.tcp_pose(robot.arm("right"))
        for up, over in carries("right", tcp.tolist(), list(put.position), rot.tolist()):
            if execute(world, robot, up).ok and execute(world, robot, over).ok:
                break
        refused = execute(world, robot, put)
        assert not refused.ok and "the place pose" in refused.reason, \
            f"the world placed at ST1's centre: this layout no longer shows the case ({refused})"
        after = _st1(ctx, unreached_facts(scene.world, str(IOC.YuMi_RightArm), "top", put.position, refused.reason))
        assert after is not None, "PMK dropped ST1 for the right arm after one refused point"
        pts = after["points"]
        assert all(math.dist(p[:2], centre[:2]) > 0.02 for p in pts), pts
        for n, p in enumerate(pts[:4]):
            res = execute(world, robot, place_action("right", p, p[2], RIM, "top"))
            if res.ok or "the place pose" not in res.reason:
                break
        assert res.ok, (n, p, res.reason)
        world.step(240)
        pos, q = world.client.getBasePositionAndOrientation(world.bodies[cup.id])
        up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
        assert math.degrees(math.acos(min(1.0, float(up[2])))) < 4.0, "the cup does not stand"
        assert all(abs(pos[k] - region.centre[k]) <= region.half[k] for k in range(2)), (pos, region)
        assert abs(pos[2] - cup.size[2] / 2 - top) < 0.01 or abs(pos[2] - top) < 0.01, pos
    finally:
        world.close()

"""Issue 12's "the drink lost after the place on ST1" (session 4: serve-wine seeds 13, 15, 17, 20,
24 and serve-coffee 19 — the box on the YuMi's right, the right arm takes the drink out and sets it
down on ST1, then "after placing, no camera sees it at SmallTable_DrinksRegion").

Measured on seed 13 (the demo's world actions, logged, replayed in one process): the place set
the glass down standing on ST1; the right arm's world place left its joint 6 at its limit, 8 cm
from the glass at the height of its bowl, where no straight tool line solves; the executor's move
to the arm's rest then fell back on the world's detour via home, a joint-space move whose sweep
check ignores what the hand already stands next to, and it threw the glass off the smallTable
(0.79 m up, on its side). The cameras saw nothing at ST1 because nothing stood there.

On the real pybullet world of generated layouts with the box on the YuMi's right: the right arm
takes the glass out of the box as the agent does, carries it (robot/moves.carries), sets it down
at ST1's centre and takes the hand away as the executor does after a place (robot/steps.leave,
the real ``Executor.home``); the glass must still stand upright inside ST1, whose rectangle
comes from the ontology's class facts (sim/generate.Layout), and the fixed camera's rendered frame
or the wrist camera's, looking where it was put, must detect its tag there. On main's code the
glass of seed 13 ends on its side off the table.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmk_net.perception import Sensor, TagDetector, TaggedObject, observe
from pmk_net.planning.execute import Pose, grasp_action, place_action
from pmk_net.planning.model import Step
from pmk_net.robot import looking, steps
from pmk_net.robot.moves import carries, turned_grasps
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate
from pmk_net.vocab import IOC, PMK
from pmk_net.wire.actions import Look

from tests.executors import yumi_executor

pytestmark = pytest.mark.slow

STEM = float(default_ontology_graph().value(IOC.WineGlass_Stem, PMK.graspHeight))
WRIST, FIXED = "yumi-wrist-camera", "fixed-camera"


def _tilt(world, body) -> float:
    _, q = world.client.getBasePositionAndOrientation(body)
    up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    return math.degrees(math.acos(min(1.0, float(up[2]))))



# seed 17 (the same case, 22 s) passes too and fails on main; left out for the suite's time budget
@pytest.mark.parametrize("seed", [13])
def test_a_drink_set_down_on_st1_still_stands_there_and_is_seen(seed):
    from pmk_net.sim.world import World

    variation, scene = generate(seed, "serve-wine", world=False)
    box = next(o for o in scene.objects if o.cls == "Box")
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    assert box.position[0] > 0.1, f"seed {seed}: the box is not on the YuMi's right ({variation.notes[0]})"
    small = scene.object("smallTable")
    st1 = next(r for r in Layout(default_ontology_graph()).regions("SmallTable", small.position[:2])
               if r.label == "ST1")
    world = World(scene)
    try:
        c, robot, body = world.client, world.robot("yumi"), world.bodies[glass.id]
        x = yumi_executor(world)   # where each arm rests: as at the agent's start
        for o in scene.objects:  # a blocker on ST1: the plan pushes it off first; here it goes
            if not o.static and o.id != glass.id and abs(o.position[0] - st1.centre[0]) < st1.half[0] + 0.05 \
                    and abs(o.position[1] - st1.centre[1]) < st1.half[1] + 0.05:
                c.resetBasePositionAndOrientation(world.bodies[o.id], [2.0, 2.0, 0.2], [0, 0, 0, 1])
        # where the agent aims: what the fixed camera sees (the box), then the wrist camera looking
        # into it (robot/looking.workspace_targets), each frame rendered and its tags detected
        graph = default_ontology_graph()
        tags = [TaggedObject.of(o) for o in scene.catalogue().objects]
        cams = {FIXED: Sensor.from_graph(graph, str(IOC.FixedCamera)),
                WRIST: Sensor.from_graph(graph, str(IOC.AttachedCamera))}

        def seen(cam):
            return {o.iri.rsplit("/", 1)[1]: o for o in observe(world.frame(cam), TagDetector(), tags,
                                                                  cams[cam]).observations}
        first = seen(FIXED)
        b, table = first["box01"], first["smallTable"]
        into = ((b.aabb_min[0] + b.aabb_max[0]) / 2, (b.aabb_min[1] + b.aabb_max[1]) / 2,
                b.aabb_max[2] + looking.AIM_ABOVE / 2)
        assert world.act("yumi", Look(camera=WRIST, target=into)).ok
        g = seen(WRIST)[glass.id]
        grasp = grasp_action("right", Pose(position=tuple(g.position), lo=tuple(g.aabb_min), hi=tuple(g.aabb_max)),
                             {"height": STEM, "width": 0.008}, "lateral")
        for a in [grasp] + turned_grasps(grasp, (0.0, 0.0), g.position):   # as robot/grasping.take
            took = world.act("yumi", a)
            if took.ok or "reach" not in took.reason:
                break
        assert took.ok, f"seed {seed}: the right arm did not take the glass: {took.reason}"
        # ST1 where the agent knows it: from the smallTable it perceived
        aim_st1 = next(r for r in Layout(graph).regions("SmallTable", table.position[:2]) if r.label == "ST1")
        put = place_action("right", aim_st1.centre, table.aabb_max[2], {"height": STEM}, "lateral")
        tcp, rot = robot.tcp_pose(robot.arm("right"))
        for up, over in carries("right", tcp.tolist(), list(put.position), rot.tolist()):
            if world.act("yumi", up).ok and world.act("yumi", over).ok:
                break
        placed = world.act("yumi", put)
        assert placed.ok, f"seed {seed}: the place at ST1's centre failed: {placed.reason}"
        # the open hand is out of the glass's way before anything else moves: above its top, or
        # gone (home) by a way that kept out of it
        glass_top = c.getAABB(body, -1)[1][2]
        away = math.dist(placed.tcp_position[:2], c.getBasePositionAndOrientation(body)[0][:2])
        assert placed.tcp_position[2] > glass_top + 0.03 or away > 0.2, \
            f"seed {seed}: the place left the hand at {np.round(placed.tcp_position, 3).tolist()}, " \
            f"beside the glass (its top at {glass_top:.3f} m)"
        steps.leave(x, Step(action="place", robot="yumi", arm=str(IOC.YuMi_RightArm)),
                    top=table.aabb_max[2] + g.aabb_max[2] - g.aabb_min[2])
        world.step(120)
        top = c.getAABB(world.bodies["smallTable"], -1)[1][2]
        pos, _ = c.getBasePositionAndOrientation(body)
        assert _tilt(world, body) < 5.0 and abs(pos[2] - glass.size[2] / 2 - top) < 0.01, \
            f"seed {seed}: the glass no longer stands on the smallTable after the hand left: at " \
            f"{np.round(pos, 3).tolist()}, tilted {_tilt(world, body):.0f} deg"
        assert all(abs(pos[k] - st1.centre[k]) <= st1.half[k] for k in range(2)), (pos, st1)
        # what the agent's cameras make of it: the fixed camera, then the wrist camera aimed at
        # where the glass was put (robot/looking: AIM_ABOVE over the place's own target)
        after = {FIXED: seen(FIXED).get(glass.id)}
        assert world.act("yumi", Look(camera=WRIST, target=(put.position[0], put.position[1],
                                                            table.aabb_max[2] + looking.AIM_ABOVE))).ok
        after[WRIST] = seen(WRIST).get(glass.id)
        near = {cam: o for cam, o in after.items() if o is not None and math.dist(o.position[:2], pos[:2]) < 0.02}
        assert near, f"seed {seed}: no camera sees the glass standing at {np.round(pos, 3).tolist()}: {after}"
    finally:
        world.close()


def test_a_joint_space_way_out_that_would_pass_through_the_object_is_refused():
    """sim/placing.clear_of on the real YuMi twin: a move that ends with the hand in the glass's
    box is refused; one that ends 25 cm above it, from a start beside it, is not."""
    from pmk_net.sim import placing
    from pmk_net.sim.world import World

    _, scene = generate(13, "serve-wine", world=False)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    world = World(scene)
    try:
        robot = world.robot("yumi")
        arm = robot.arm("right")
        lo, hi = (np.array(v) for v in world.client.getAABB(world.bodies[glass.id], -1))
        centre = (lo + hi) / 2
        into = robot.kin_solve(arm, centre, None, restarts=4)
        over = robot.kin_solve(arm, centre + np.array([0.0, -0.05, 0.25 + (hi[2] - centre[2])]), None, restarts=4)
        assert into.ok and over.ok, (into, over)
        assert not placing.clear_of(robot, arm, into.q, lo, hi)
        assert placing.clear_of(robot, arm, over.q, lo, hi)
    finally:
        world.close()


def test_the_examples_in_the_place_helpers_docstrings_run():
    import doctest

    from pmk_net.sim import placing

    for module in (steps, placing):
        result = doctest.testmod(module, optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
        assert result.attempted and result.failed == 0, (module.__name__, result)

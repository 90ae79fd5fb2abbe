"""A carry that cannot travel over what stands on its way as the grasp left the hand turns the hand
about the vertical before it goes lower (issue 12 (b), session 8; robot/steps.travel).

Measured in `pmk demo serve-wine` (the case scene), replayed in one process from the world's
``act`` lines: the plan's push left the can 10 cm beside ST1, on the glass's straight way there;
the carry's travel over it (``moves.clear_height``: the can's top, the glass hanging 8 cm under
the hand, 3 cm to spare) found no straight way with the hand as the grasp had it, the carry went
on 5 cm lower, the glass's foot met the can's top and knocked it over, and the glass was set down
on its side against it ("after placing, no camera sees wineglass01"). The hand turned 0.8 rad
about the vertical travelled over at the clear height; a turned drink still stands.

On the real pybullet world: the layout's glass is taken by the right arm as the agent aims it
(at its true pose), an object of the layout (the can) is stood on the smallTable across the
glass's straight way to ST1 (ST1 from the ontology's class facts), 10 cm short of ST1's centre;
the carry's travel height comes from the world's boxes as the agent computes it from its own.
The carry must get the hand over ST1 at that height or higher, the glass still held and
upright, the can where it stood; the glass is then set down upright in ST1. On the code before,
the carry went lower and the can was knocked over."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pmk_net.planning.execute import Pose, grasp_action, place_action
from pmk_net.robot import steps
from pmk_net.robot.moves import clear_height, turned_grasps
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout
from pmk_net.sim.scene import load_scene
from pmk_net.vocab import IOC, PMK

from tests.executors import yumi_executor

pytestmark = pytest.mark.slow

CASE = Path(__file__).resolve().parents[2] / "scenes" / "ioclab.toml"
#: how far short of ST1's centre the object stands on the way (m): where the demo's push left the can
SHORT = 0.10


def _tilt(c, body) -> float:
    _, q = c.getBasePositionAndOrientation(body)
    up = np.array(c.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    return math.degrees(math.acos(min(1.0, float(up[2]))))


def _box(c, body) -> Pose:
    lo, hi = c.getAABB(body, -1)
    return Pose(position=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]), lo=tuple(lo), hi=tuple(hi))


def test_the_carry_turns_the_hand_to_pass_over_what_stands_on_its_way():
    from pmk_net.sim.world import World

    graph = default_ontology_graph()
    stem = float(graph.value(IOC.WineGlass_Stem, PMK.graspHeight))
    scene = load_scene(CASE)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    blocker = next(o for o in scene.objects if o.cls == "Can")
    small = scene.object("smallTable")
    st1 = next(r for r in Layout(graph).regions("SmallTable", small.position[:2]) if r.label == "ST1")
    world = World(scene)
    try:
        c, robot = world.client, world.robot("yumi")
        arm, body, can = robot.arm("right"), world.bodies[glass.id], world.bodies[blocker.id]
        table_top = float(c.getAABB(world.bodies["smallTable"], -1)[1][2])
        # the can across the glass's straight way to ST1, SHORT of ST1's centre, standing
        at = np.array(c.getBasePositionAndOrientation(body)[0][:2])
        toward = (at - np.array(st1.centre[:2])) / np.linalg.norm(at - np.array(st1.centre[:2]))
        spot = np.array(st1.centre[:2]) + toward * SHORT
        lo, hi = c.getAABB(can, -1)
        c.resetBasePositionAndOrientation(can, [spot[0], spot[1], table_top + (hi[2] - lo[2]) / 2 + 0.001],
                                          [0, 0, 0, 1])
        world.step(60)
        can_at = np.array(c.getBasePositionAndOrientation(can)[0])
        assert _tilt(c, can) < 2.0, "the can does not stand where it was put"
        pose = _box(c, body)
        grasp = grasp_action("right", pose, {"height": stem, "width": 0.008}, "lateral")
        for a in [grasp] + turned_grasps(grasp, (0.0, 0.0), pose.position):   # as robot/grasping.take
            took = world.act("yumi", a)
            if took.ok or "reach" not in took.reason:
                break
        assert took.ok, f"the right arm did not take the glass: {took.reason}"
        x = yumi_executor(world)
        state = x.arm_state("right")
        tcp, rot = state["tcp_position"], state["tcp_rotation"]
        put = place_action("right", st1.centre, table_top, {"height": stem}, "lateral")
        boxes = [(_box(c, b).lo, _box(c, b).hi) for oid, b in world.bodies.items() if oid != glass.id]
        clear = clear_height(tcp, list(put.position), boxes, stem, pose.radius)
        assert clear is not None and clear > float(c.getAABB(can, -1)[1][2]) + stem, \
            f"the travel height {clear} does not take the glass over the can: no case to test"
        got = steps.travel(x, "right", tcp, rot, list(put.position), clear)
        hand = np.array(robot.tcp_pose(arm)[0])
        moved = float(np.linalg.norm(np.array(c.getBasePositionAndOrientation(can)[0]) - can_at))
        assert moved < 0.01 and _tilt(c, can) < 5.0, \
            f"the carry moved the can {moved * 100:.1f} cm (tilted {_tilt(c, can):.0f} deg); the hand at {hand.round(3).tolist()}"
        assert got, f"no carry to above ST1 (travel height {clear:.3f} m); the hand at {hand.round(3).tolist()}"
        assert math.dist(hand[:2], put.position[:2]) < 0.01 and hand[2] >= clear - 0.005, \
            f"the hand at {hand.round(3).tolist()}, not over ST1 at {clear:.3f} m or higher"
        assert arm.held is not None and _tilt(c, body) < 10.0, "the glass was not carried upright in the hand"
        placed = world.act("yumi", put)
        world.step(120)
        pos = c.getBasePositionAndOrientation(body)[0]
        assert placed.ok, f"the place at ST1's centre failed: {placed.reason}"
        assert _tilt(c, body) < 5.0 and all(abs(pos[k] - st1.centre[k]) <= st1.half[k] for k in range(2)), \
            f"the glass does not stand in ST1: at {np.round(pos, 3).tolist()}, tilted {_tilt(c, body):.0f} deg"
    finally:
        world.close()

"""The shipped case scene's glass, taken from the box by the right arm, carried and set down on
ST1 in one process — what branch h12c's dense grasp way (sim/sweep) broke in ``pmk demo
serve-wine`` (reverted from main in e2ca9ea; re-applied and taken out again on branch h12d).

Measured in one process (branch h12d): aimed at the glass's true pose, h12c's ``choose_grasp``
found no approach pose for the aimed hold in the tilted frame it tried first and went on to the
same frame's hold 2 cm lower (``LOWER``), which solved in another IK branch of the right arm
(joint 1 at +0.73 rad instead of -1.62): the lift worked, the carry's straight lines up and over to
ST1 did not ("no straight way"), and the place from the low carry was blocked, the glass held.
Main's grasp carries it (this test passes on main and fails on h12c as it was merged). Left open
(docs/STATUS.md): aimed 2 mm off, as the demo's cameras see it, even main's aimed hold may solve in
such a branch; and where the carries work, the glass's way over ST1 passes through the can that
the plan's push left beside it (this test takes the can away, as test_place_then_look does).

On the real pybullet world of the case scene: the right arm's grasp aimed at the glass's stem
where it stands, sent as robot/grasping.take sends it, the carries of robot/moves and the place
at ST1's centre. The glass must stand upright in ST1 — its rectangle from the ontology's class
facts (sim/generate.Layout) around the smallTable's true position — and the hand must hold
nothing and touch nothing.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pmk_net.planning.execute import Pose, grasp_action, place_action
from pmk_net.robot.moves import carries, turned_grasps
from pmk_net.sim import motion
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout
from pmk_net.sim.scene import load_scene
from pmk_net.vocab import IOC, PMK

pytestmark = pytest.mark.slow

SCENE = Path(__file__).resolve().parents[2] / "scenes" / "ioclab.toml"


def _tilt(world, body) -> float:
    _, q = world.client.getBasePositionAndOrientation(body)
    up = np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[:, 2]
    return math.degrees(math.acos(min(1.0, float(up[2]))))


def _case():
    """The shipped case scene: the stem's grasp height, the scene, its glass, and ST1 as the
    ontology's class facts place it around the smallTable."""
    graph = default_ontology_graph()
    scene = load_scene(SCENE)
    small = scene.object("smallTable")
    return (float(graph.value(IOC.WineGlass_Stem, PMK.graspHeight)), scene,
            next(o for o in scene.objects if o.cls == "WineGlass"),
            next(r for r in Layout(graph).regions("SmallTable", small.position[:2]) if r.label == "ST1"))


def _take(world, pose: Pose, stem: float) -> None:
    """The right arm's lateral grasp of the glass's stem at ``pose``, then other headings while
    the arm cannot get there, as robot/grasping.take sends them."""
    grasp = grasp_action("right", pose, {"height": stem, "width": 0.008}, "lateral")
    for a in [grasp] + turned_grasps(grasp, (0.0, 0.0), pose.position):
        took = world.act("yumi", a)
        if took.ok or "reach" not in took.reason:
            break
    assert took.ok, f"the right arm did not take the glass: {took.reason}"


def test_the_case_glass_taken_from_the_box_is_carried_and_set_down_on_st1():
    from pmk_net.sim.world import World

    stem, scene, glass, st1 = _case()
    world = World(scene)
    try:
        c, robot, body = world.client, world.robot("yumi"), world.bodies[glass.id]
        arm = robot.arm("right")
        # the demo's plan pushes the can off ST1 first; here it goes
        for o in scene.objects:
            if not o.static and o.id != glass.id and all(abs(o.position[k] - st1.centre[k]) < st1.half[k] + 0.05
                                                          for k in range(2)):
                c.resetBasePositionAndOrientation(world.bodies[o.id], [2.0, 2.0, 0.2], [0, 0, 0, 1])
        # aimed at the glass where it stands (a well-perceived aim: the world's own pose)
        lo, hi = c.getAABB(body, -1)
        at = c.getBasePositionAndOrientation(body)[0]
        pose = Pose(position=(at[0], at[1], lo[2]), lo=tuple(lo), hi=tuple(hi))
        _take(world, pose, stem)
        table_top = c.getAABB(world.bodies["smallTable"], -1)[1][2]
        put = place_action("right", st1.centre, table_top, {"height": stem}, "lateral")
        tcp, rot = robot.tcp_pose(arm)
        tried = []
        for up, over in carries("right", tcp.tolist(), list(put.position), rot.tolist()):   # as the agent
            tried.append((world.act("yumi", up).reason, world.act("yumi", over).reason))
            if tried[-1] == ("done", "done"):
                break
        assert tried[-1] == ("done", "done"), f"no carry to above ST1 from the grasp's pose: {tried}"
        placed = world.act("yumi", put)
        assert placed.ok, f"the place at ST1's centre failed: {placed.reason}"
        world.step(120)
        pos, _ = c.getBasePositionAndOrientation(body)
        assert _tilt(world, body) < 5.0 and abs(c.getAABB(body, -1)[0][2] - table_top) < 0.01, \
            f"the glass does not stand on the smallTable: at {np.round(pos, 3).tolist()}, tilted {_tilt(world, body):.0f} deg"
        assert all(abs(pos[k] - st1.centre[k]) <= st1.half[k] for k in range(2)), (pos, st1)
        assert arm.held is None and not motion.finger_contacts(robot, arm), "the hand still holds or touches the glass"
    finally:
        world.close()


def test_the_carry_to_st1_passes_over_the_can_the_push_left_beside_it():
    """As the demo runs: the can is pushed off ST1 first (planning.execute.push_plans, each push
    by either arm, best first, as robot/steps.push: out of the glass's way to ST1 before into
    it), and then the right arm's carry of the glass to ST1 passes over whatever stands along its
    way (robot/steps.carry: moves.clear_height from the boxes the agent perceives; here the
    simulator's). Before, the left arm pushed the can 10 cm to ST1's right, into that way, and the
    glass, hanging 8 cm below the hand, met it and dragged it over ST1 on its side
    (test_serve_faults[31337], docs/STATUS.md)."""
    from pmk_net.planning import execute as ex
    from pmk_net.robot.moves import clear_height
    from pmk_net.robot.steps import CARRY_MARGIN
    from pmk_net.sim.world import World

    stem, scene, glass, st1 = _case()
    can_id = next(o.id for o in scene.objects if o.cls == "Can")
    world = World(scene)
    try:
        c, robot, body = world.client, world.robot("yumi"), world.bodies[glass.id]
        arm = robot.arm("right")

        def box(oid):
            lo, hi = c.getAABB(world.bodies[oid], -1)
            return Pose(position=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]), lo=tuple(lo), hi=tuple(hi))

        others = [box(o.id) for o in scene.objects if not o.static and o.id not in (can_id,)]
        drink = box(glass.id)   # the push keeps the can out of the glass's way to ST1, as robot/steps.push
        pushes = ex.push_plans(box(can_id), box("smallTable"), region_centre=st1.centre, region_half=st1.half[0],
                               height=0.05, others=others, toward=(0.0, 0.0),
                               keep_clear=[(drink.position[:2], st1.centre[:2], drink.radius + CARRY_MARGIN)])
        for push, side in ((p, a) for p in pushes for a in ("left", "right")):   # as robot/steps.push
            pushed = world.act("yumi", ex.push_action(side, push))
            if pushed.ok or "reach" not in pushed.reason:
                break
        assert pushed.ok, f"the push of the can failed: {pushed.reason}"
        world.act("yumi", {"type": "home", "arm": side})
        world.step(120)
        can_at = c.getBasePositionAndOrientation(world.bodies[can_id])[0]
        assert can_at[2] > c.getAABB(world.bodies["smallTable"], -1)[1][2], "the push left the can on the smallTable"
        pose = box(glass.id)
        _take(world, pose, stem)
        table_top = c.getAABB(world.bodies["smallTable"], -1)[1][2]
        put = place_action("right", st1.centre, table_top, {"height": stem}, "lateral")
        tcp, rot = robot.tcp_pose(arm)
        boxes = [(box(o.id).lo, box(o.id).hi) for o in scene.objects if o.id != glass.id]
        clear = clear_height(tcp.tolist(), list(put.position), boxes, stem, pose.radius)
        assert clear is not None, "the way to ST1 passes over the smallTable at least"
        for up, over in carries("right", tcp.tolist(), list(put.position), rot.tolist(), clear=clear):
            if world.act("yumi", up).ok and world.act("yumi", over).ok:
                break
        placed = world.act("yumi", put)
        world.step(120)
        moved = math.dist(can_at, c.getBasePositionAndOrientation(world.bodies[can_id])[0])
        assert moved < 0.01, f"the carry or the place moved the can {moved * 100:.1f} cm"
        assert placed.ok, f"the place at ST1's centre failed: {placed.reason}"
        pos, _ = c.getBasePositionAndOrientation(body)
        assert _tilt(world, body) < 5.0 and all(abs(pos[k] - st1.centre[k]) <= st1.half[k] for k in range(2)), \
            f"the glass does not stand in ST1: at {np.round(pos, 3).tolist()}, tilted {_tilt(world, body):.0f} deg"
    finally:
        world.close()

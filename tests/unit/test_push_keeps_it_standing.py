"""A push slides what it pushes, standing, to where the push ends (generated serve-coffee seed 27:
the left arm's push of the can off ST1, at the pace pushes had, tipped it over and rolled it 30 cm
off the smallTable onto the mainTable, lying on its side with its tag facing sideways, and no
camera saw it again: "after the push no camera sees can01"). On the real pybullet world of the
generated layout: the push the agent plans (planning.execute.push_plans, with the YuMi's left
arm as the plan has it, the first its arm reaches) from the can's box as the simulator has it and
as a camera might see it (1.5 cm off); the can must end upright, on the smallTable, within 3 cm
of where the push's line ends."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmk_net.planning import execute as ex
from pmk_net.planning.execute import Pose
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("seed,error", [(27, (0.0, 0.0)), (27, (-0.015, 0.0))])
def test_a_pushed_can_slides_standing_to_where_the_push_ends(seed, error):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-coffee", world=False)
    can_id = next(o.id for o in scene.objects if o.cls == "Can")
    small = scene.object("smallTable")
    st1 = next(r for r in Layout(default_ontology_graph()).regions("SmallTable", small.position[:2]) if r.label == "ST1")
    world = World(scene)
    try:
        c = world.client

        def box(oid, e=(0.0, 0.0)):
            lo, hi = c.getAABB(world.bodies[oid], -1)
            lo, hi = (lo[0] + e[0], lo[1] + e[1], lo[2]), (hi[0] + e[0], hi[1] + e[1], hi[2])
            return Pose(position=((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2]), lo=lo, hi=hi)

        can, table = box(can_id, error), box("smallTable")
        assert abs(can.position[0] - st1.centre[0]) < st1.half[0] + 0.03, f"seed {seed}: no can on ST1"
        others = [box(o.id) for o in scene.objects if not o.static and o.id != can_id]
        pushes = ex.push_plans(can, table, region_centre=st1.centre, region_half=st1.half[0], height=0.05,
                               others=others, toward=(0.0, 0.0))
        for push in pushes:
            res = world.act("yumi", ex.push_action("left", push))
            if res.ok or "reach" not in res.reason:
                break
        assert res.ok, f"seed {seed}: the push failed: {res.reason}"
        world.step(240)
        pos, q = c.getBasePositionAndOrientation(world.bodies[can_id])
        up = float(np.array(c.getMatrixFromQuaternion(q)).reshape(3, 3)[2, 2])
        end = push.end(can)  # where the line ends, from the can as it was seen
        true_end = (end[0] - error[0], end[1] - error[1])
        assert up > 0.95, f"seed {seed}: the can was knocked over (up {up:.2f}) at {np.round(pos, 3).tolist()}"
        assert table.lo[0] <= pos[0] <= table.hi[0] and table.lo[1] <= pos[1] <= table.hi[1], \
            f"seed {seed}: the can left the smallTable: {np.round(pos, 3).tolist()}"
        assert math.dist(pos[:2], true_end) < 0.03, \
            f"seed {seed}: the can ended at {np.round(pos[:2], 3).tolist()}, the push's line at {np.round(true_end, 3).tolist()}"
    finally:
        world.close()

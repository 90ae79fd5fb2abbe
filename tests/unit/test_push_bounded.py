"""A push that cannot finish ends within its bound with a clear error (issue 12, "a push that
never ended", serve-wine seed 9).

On the real pybullet world of a generated layout whose smallTable's drinks region holds a
blocker: the blocker is held where it stands (a fixed constraint to the world, as if glued), and
the push the agent would send (``planning.execute.push_plans`` from its true pose, the arms
tried in turn while out of reach) is executed. It must fail, say that it was held back, take no
more simulated time than its approach and :func:`push_time`, and leave the object where it was.
Before, the world pressed on through every piece of the push with its blocks tolerated and
reported the push done (the fingers had felt the object). The same push with the object free
moves it out of the region: the bound does not stop a push that goes."""

from __future__ import annotations

import numpy as np
import pytest

from pmk_net.planning import execute as ex
from pmk_net.sim.actions import execute, push_time
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate

pytestmark = pytest.mark.slow


def _pose(world, oid) -> ex.Pose:
    c, b = world.client, world.bodies[oid]
    lo, hi = c.getAABB(b, -1)
    p, _ = c.getBasePositionAndOrientation(b)
    return ex.Pose(position=(p[0], p[1], lo[2]), lo=tuple(lo), hi=tuple(hi))


def _push(world, robot, obj, table, scene):
    region = next(r for r in Layout(default_ontology_graph()).regions("SmallTable", table.position[:2])
                  if r.label == "ST1")
    others = [_pose(world, o.id) for o in scene.objects if not o.static and o.id != obj and o.cls != "Box"]
    pushes = ex.push_plans(_pose(world, obj), _pose(world, table.id), region_centre=region.centre,
                           region_half=region.half[0], height=0.05, others=others, toward=(0.0, 0.0))
    for arm in robot.arms:
        for p in pushes:
            res = execute(world, robot, ex.push_action(arm, p))
            if res.ok or "reach" not in res.reason:
                return res, p, region
    pytest.skip("no arm reaches a push of the blocker on this layout")


@pytest.mark.parametrize("seed", [9])
def test_a_push_against_what_does_not_give_way_ends_within_its_bound_and_says_so(seed):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-wine", world=False)
    table = scene.object("smallTable")
    region = next(r for r in Layout(default_ontology_graph()).regions("SmallTable", table.position[:2])
                  if r.label == "ST1")
    blocker = next(o for o in scene.objects if not o.static and o.cls != "Box"
                   and all(abs(o.position[k] - region.centre[k]) <= region.half[k] for k in range(2)))
    world = World(scene)
    try:
        c, robot, body = world.client, world.robot("yumi"), world.bodies[blocker.id]
        before = np.array(c.getBasePositionAndOrientation(body)[0])
        glue = c.createConstraint(body, -1, -1, -1, c.JOINT_FIXED, [0, 0, 0], [0, 0, 0], before.tolist())
        c.changeConstraint(glue, maxForce=5000)
        t0 = world.sim_time
        res, push, _ = _push(world, robot, blocker.id, table, scene)
        assert not res.ok, f"a push against a glued {blocker.cls} reported done"
        assert "held back" in res.reason, res.reason
        approach = 6.0   # the joint-space approach, the fingers set and the line down (s, generous)
        assert world.sim_time - t0 <= approach + push_time(push.distance + 0.05) + 4.0, res.reason
        moved = float(np.linalg.norm(np.array(c.getBasePositionAndOrientation(body)[0]) - before))
        assert moved < 0.01, f"the glued {blocker.cls} moved {moved:.3f} m"

        # the same push, the object free: it goes, and the bound lets it
        c.removeConstraint(glue)
        world.step(24)
        res, push, region = _push(world, robot, blocker.id, table, scene)
        pos = c.getBasePositionAndOrientation(body)[0]
        r = (blocker_size := c.getAABB(body, -1))[1][0] - blocker_size[0][0]
        assert res.ok, res.reason
        assert any(abs(pos[k] - region.centre[k]) >= region.half[k] + r / 2 - 0.005 for k in range(2)), pos
    finally:
        world.close()

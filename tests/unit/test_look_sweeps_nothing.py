"""A look moves a whole arm, and must not sweep what stands on the tables (generated serve-wine
seed 20: the YuMi's support search looked beside the box for the table under it, and the wrist
camera's look at the box's right side, one straight joint-space move, threw the box with the
glass off the mainTable; the knowledge still had them in place, and the plan's push then met
nothing). On the real pybullet world of the generated layout: the looks the support search makes
(``Mission.ground``'s points beside the box, from its box as the simulator has it) and the
task's first looks over the tables; no movable object may move, and each look is done or
refused with its reason."""

from __future__ import annotations

import math

import pytest

from pmk_net.planning.execute import Pose
from pmk_net.robot.mission import beside
from pmk_net.sim.generate import generate
from pmk_net.wire.actions import Look

pytestmark = pytest.mark.slow


@pytest.mark.parametrize("seed", [20])
def test_the_support_searchs_looks_move_nothing_on_the_tables(seed):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-wine", world=False)
    world = World(scene)
    try:
        c = world.client
        movable = {o.id: world.bodies[o.id] for o in scene.objects if not o.static}
        box = next(o.id for o in scene.objects if o.cls == "Box")
        lo, hi = c.getAABB(world.bodies[box], -1)
        near = ((lo[0] + hi[0]) / 2, (lo[1] + hi[1]) / 2, lo[2])  # where an object stands: its foot
        # as looking.find goes: the object itself, then beside each of its sides
        looks = [(-0.38, 0.32, 0.77), (-0.56, 0.32, 0.77), (-0.75, 0.32, 0.77), near,
                 *beside(Pose(position=near, lo=tuple(lo), hi=tuple(hi))),
                 (near[0], near[1], hi[2] + 0.05)]
        start = {i: c.getBasePositionAndOrientation(b)[0] for i, b in movable.items()}
        done = 0
        for t in looks:
            res = world.act("yumi", Look(camera="yumi-wrist-camera", target=t))
            world.step(120)
            assert res.ok or res.reason, f"a refused look says why ({t})"
            done += res.ok
            moved = {i: round(math.dist(start[i], c.getBasePositionAndOrientation(b)[0]), 3)
                     for i, b in movable.items()}
            assert max(moved.values()) < 0.005, f"seed {seed}: the look at {t} ({res.reason or 'done'}) moved {moved}"
        assert done >= len(looks) // 2, "most looks are still made"
    finally:
        world.close()

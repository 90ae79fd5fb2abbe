"""Issue 12, "blocked on its way" and "the fingers closed on nothing, twice": a grasp's way in
checked densely (``sim/sweep``), not at its waypoints only.

On the real pybullet world of a generated serve-wine layout whose glass stands in the box on the
YuMi's left (seed 21): the left arm's lateral grasp as the agent sends it. The frame the world
took before — its approach configuration and the straight lines in passed the waypoint check
(points along the links inside the objects' boxes, ``motion.config_hits``) — sweeps the forearm
through box01's wall between two waypoints: the dense check finds it, the waypoint check does
not. Executed, the grasp must lift the glass upright with no link of the arm but the fingers
touching anything on the way (the simulator's own contact points, stepped), or refuse before
anything moves. On main the grasp was "blocked (tracking error 0.036)": the forearm pressed on
box01's wall.

Seed 22 (the box on the right, the right arm): aimed where the wrist camera saw the glass in the
competence run (8.7 mm short in x, 16.5 mm too high: the hold by the bowl). On main the forearm
met box01 and the fingers the bowl's underside; the glass slid off them ("closed on nothing"),
and after a look again nothing saw it. Now the dense check spares the glass the fingers only (the
hand keeps off its bowl), and the hold goes lower on the stem (``sim/grasping.LOWER``)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from pmk_net.planning import execute as ex
from pmk_net.robot.moves import turned_grasps
from pmk_net.sim import grasping, motion, sweep
from pmk_net.sim.actions import execute
from pmk_net.sim.generate import generate
from pmk_net.sim.grasping import choose_grasp, grasp_frames

pytestmark = pytest.mark.slow

STEM = {"height": 0.08, "width": 0.008}   # ioc:WineGlass_Stem (ontology/ioclab.ttl)


def _up(world, body) -> float:
    _, q = world.client.getBasePositionAndOrientation(body)
    return float(np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[2, 2])


@pytest.mark.parametrize("seed, arm_name, error", [(21, "left", (0.0, 0.0, 0.0)), (22, "right", (-0.0087, 0.0, 0.0165))])
def test_a_grasp_in_the_box_goes_a_way_clear_of_the_walls_that_the_waypoint_check_did_not_see(
        seed, arm_name, error, monkeypatch):
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-wine", world=False)
    glass = next(o for o in scene.objects if o.cls == "WineGlass")
    world = World(scene)
    try:
        c, robot = world.client, world.robot("yumi")
        arm, body = robot.arm(arm_name), world.bodies[glass.id]
        lo, hi = c.getAABB(body, -1)
        start = np.array(c.getBasePositionAndOrientation(body)[0])
        aim = np.array([start[0], start[1], lo[2]]) + np.array(error)
        pose = ex.Pose(position=tuple(aim), lo=tuple(np.add(lo, error)), hi=tuple(np.add(hi, error)))
        grasp = ex.grasp_action(arm_name, pose, STEM, "lateral")
        g = np.array(grasp.position)

        # the frame a waypoint-only world takes: the dense check off, the hold where aimed
        with monkeypatch.context() as m:
            m.setattr(sweep, "lines_clear", lambda *a, **k: True)
            m.setattr(sweep, "grasp_way", lambda world, robot, arm, q, *a: [q])
            m.setattr(grasping, "LOWER", ())
            R, pre, above, then = choose_grasp(world, robot, arm, grasp_frames(robot, arm, grasp, g), g,
                                               False, 0.12, 0.008)
        q = motion.approach_config(robot, arm, above, R, then, tries=3, world=world)
        lines = sweep.line_configs(robot, arm, q, R, above, then[:2])
        assert not any(motion.config_hits(world, robot, arm, cfg, margin=0.01, spare=g) for cfg in lines), \
            "the waypoint check itself refuses this frame: the layout no longer shows the case"
        swept = sweep.hits(world, robot, arm, lines, spare=[body], fingers=arm.finger_open)
        assert any(h.what == "box01" for h in swept), f"the dense check passes the frame the waypoint check took: {swept}"

        # executed as the agent sends it: every contact of the arm but its fingers, at every step
        touched: dict[tuple[str, str], float] = {}
        names = {b: oid for oid, b in world.bodies.items()}
        fingers = set(arm.finger_links)
        step = world.step

        def watched(n=1):
            step(n)
            for p in c.getContactPoints(bodyA=robot.body):
                if p[2] != robot.body and p[3] not in fingers and p[3] in sweep.moving_links(robot, arm):
                    key = (c.getJointInfo(robot.body, p[3])[12].decode(), names.get(p[2], str(p[2])))
                    touched[key] = min(touched.get(key, 0.0), p[8])

        monkeypatch.setattr(world, "step", watched)
        for gr in [grasp] + turned_grasps(grasp, (0.0, 0.0), pose.position):
            res = execute(world, robot, gr)
            if res.ok or "reach" not in res.reason:
                break
        monkeypatch.setattr(world, "step", step)
        assert not touched, f"the arm met {touched} on its way ({res.reason})"
        moved = float(np.linalg.norm(np.array(c.getBasePositionAndOrientation(body)[0])[:2] - start[:2]))
        if not res.ok:
            assert "no grasp pose" in res.reason, res.reason
            assert moved < 0.005, f"refused, yet the glass moved {moved:.3f} m"
        else:
            assert c.getAABB(body, -1)[0][2] > lo[2] + 0.08, "reported taken, the glass not lifted"
            assert _up(world, body) > math.cos(math.radians(8)), "the glass tipped in the hand"
    finally:
        world.close()

"""The TIAGo's top grasp of a cup standing on the servingTable, whichever way its handle points
(issue 12's "other two" failures: seeds 4, 5, 6 of the generated serve-coffee layouts, where the
claw closed on nothing and the cup was knocked off the table, over on it, or pushed away).

The cause, measured in one process: the straight joint-space move from the arm's home to the
claw's first pose swung the hand down onto the servingTable's top; held back there, the arm
swung into the cup and the thumb hit its handle (the arm's own sweep check spares TIAGo's
tables and sees only points along its links). The world now keeps the hand's real shapes off
the cup and the furniture on the way in (``sim/grasping.claw_way``) and the thumb and palm off
the cup when pressed (``claw_clear``).

On the real pybullet world of a generated layout: cups put on the servingTable's drinks region at
random, the handle turned at random — half of them within 60 degrees of the robot, the hard
side — the TIAGo at the station the agents compute (``planning.execute.station``, from the
geometry), its head turned to the cup, the cup's pose from the rendered frame's tag (OpenCV),
the grasp as the agent sends it from that pose (``planning.execute.grasp_action``, then the
turned headings while out of reach). Each cup must be lifted upright from where it stood: checked on the
simulator's own state, not on the grasp's report."""

from __future__ import annotations

import math
import random

import numpy as np
import pytest

from pmk_net.perception import Sensor, TagDetector, TaggedObject, observe
from pmk_net.planning import execute as ex
from pmk_net.robot.moves import turned_grasps
from pmk_net.sim.actions import execute
from pmk_net.sim.facts import default_ontology_graph
from pmk_net.sim.generate import Layout, generate
from pmk_net.vocab import IOC
from pmk_net.wire.actions import Gripper, Look

pytestmark = pytest.mark.slow

RIM = {"height": 0.095, "width": 0.005}      # ioc:Cup_Rim (ontology/ioclab.ttl)
HEAD = "tiago-head-camera"
TIAGO = {"reach": (0.30, 0.80), "clearance": 0.35, "side_offset": -0.15}   # agents/tiago, TIAGo_FrontRegion


def _pose(world, oid) -> ex.Pose:
    lo, hi = world.client.getAABB(world.bodies[oid], -1)
    pos, _ = world.client.getBasePositionAndOrientation(world.bodies[oid])
    return ex.Pose(position=tuple(pos), lo=tuple(lo), hi=tuple(hi))


def _up(world, body) -> float:
    _, q = world.client.getBasePositionAndOrientation(body)
    return float(np.array(world.client.getMatrixFromQuaternion(q)).reshape(3, 3)[2, 2])


def _stand(world, body, x, y, yaw, top) -> None:
    c = world.client
    pos, _ = c.getBasePositionAndOrientation(body)
    lo, _ = c.getAABB(body, -1)
    c.resetBasePositionAndOrientation(body, [x, y, top + (pos[2] - lo[2]) + 0.001], c.getQuaternionFromEuler([0, 0, yaw]))
    c.resetBaseVelocity(body, [0, 0, 0], [0, 0, 0])
    world.step(60)


@pytest.mark.parametrize("seed", [4])
def test_the_tiago_lifts_a_cup_on_the_servingtable_whichever_way_its_handle_points(seed):
    from pmk_net.sim import motion
    from pmk_net.sim.world import World

    _, scene = generate(seed, "serve-coffee", world=False)
    world = World(scene)
    try:
        c, tiago = world.client, world.robot("tiago")
        arm = tiago.arm("arm")
        cup, table = world.bodies["cup01"], _pose(world, "servingTable")
        furniture = [_pose(world, o.id) for o in scene.objects if o.static and o.id != "servingTable"]
        region = Layout(default_ontology_graph()).regions("ServingTable", (0.0, 0.0))[0]
        start = scene.robot("tiago").position
        tags = [TaggedObject.of(o) for o in scene.catalogue().objects]
        sensor = Sensor.from_graph(default_ontology_graph(), str(IOC.TIAGo_HeadCamera))
        rng = random.Random(seed)
        failures = []
        for k in range(3):
            x = table.position[0] + region.centre[0] + rng.uniform(-1, 1) * (region.half[0] - 0.02)
            y = table.position[1] + region.centre[1] + rng.uniform(-1, 1) * (region.half[1] - 0.02)
            st = ex.station((x, y, table.top), table, start=start[:2], obstacles=furniture, **TIAGO)
            to_robot = math.atan2(st[1] - y, st[0] - x)
            # the handle (the cup's -y, pmk_net.sim.bodies) towards the robot, give or take 60 deg, or anywhere
            handle = to_robot + math.radians(rng.uniform(-60, 60)) if k % 2 == 0 else rng.uniform(-math.pi, math.pi)
            yaw = handle + math.pi / 2
            motion.go_home(world, tiago, arm)
            tiago.set_base_frame(*st)
            _stand(world, cup, x, y, yaw, table.top)
            # where the agent aims: the cup as the head camera sees it (rendered, tag detected)
            assert execute(world, tiago, Look(camera=HEAD, target=(x, y, table.top))).ok
            obs = next((o for o in observe(world.frame(HEAD), TagDetector(), tags, sensor).observations
                        if o.iri.endswith("/cup01")), None)
            assert obs is not None, f"the head camera does not see the cup at ({x:.3f}, {y:.3f})"
            bottom = ex.Pose(position=tuple(obs.position), lo=tuple(obs.aabb_min), hi=tuple(obs.aabb_max))
            grasp = ex.grasp_action("arm", bottom, RIM, "top")
            for g in [grasp] + turned_grasps(grasp, st, bottom.position):
                res = execute(world, tiago, g)
                if res.ok or "reach" not in res.reason:
                    break
            pos, _ = c.getBasePositionAndOrientation(cup)
            case = (f"cup at ({x:.3f}, {y:.3f}), handle {math.degrees(handle - to_robot):+.0f} deg from the robot, "
                    f"station {np.round(st, 2).tolist()}: {res.reason}")
            lifted = c.getAABB(cup, -1)[0][2] > table.top + 0.08
            if not (res.ok and lifted and _up(world, cup) > math.cos(math.radians(10))
                    and math.hypot(pos[0] - x, pos[1] - y) < 0.03):
                failures.append(case + f"; the cup at {np.round(pos, 3).tolist()}, up {_up(world, cup):.2f}")
            execute(world, tiago, Gripper(arm="arm", open=True))
        assert not failures, "\n".join(failures)
    finally:
        world.close()

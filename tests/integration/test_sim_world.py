"""The simulated lab in-process: real pybullet physics and rendering, checked against geometry
computed here from the scene and the ontology (ground truth only for scoring)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest

from pmk_net.errors import BadArguments, SimulationError
from pmk_net.sim import motion
from pmk_net.sim.scene import load_scene
from pmk_net.sim.tags import tab_box
from pmk_net.sim.world import World
from pmk_net.wire.actions import Drive, Grasp, Handover, Home, Place, Push

SCENES = Path(__file__).resolve().parents[2] / "scenes"


@pytest.fixture(scope="module")
def lab():
    with World(load_scene(SCENES / "ioclab.toml")) as world:
        yield world


def _fresh(name: str = "ioclab.toml") -> World:
    return World(load_scene(SCENES / name))


@pytest.mark.parametrize("name", ["ioclab.toml", "ioclab-coffee.toml", "test-kitchen.toml"])
def test_world_builds_every_scene_at_rest_where_the_scene_says(name: str) -> None:
    scene = load_scene(SCENES / name)
    with World(scene) as world:
        truth = world.ground_truth()["objects"]
        assert set(truth) == {o.id for o in scene.objects}
        for obj in scene.objects:
            got = truth[obj.id]
            # settled within 3 mm of the scene's pose, upright, box as wide as the class says
            assert np.allclose(got["position"], obj.position, atol=0.003), obj.id
            assert got["up"][2] > 0.999, obj.id
            lo, hi = np.array(got["aabb"])
            want_lo, want_hi = np.array(obj.aabb())  # the scene's box: class sizes turned by its yaw
            assert hi[2] - lo[2] == pytest.approx(obj.size[2], abs=0.002), obj.id
            # a cup's handle and the lip under a box's rim tag stick out along their y
            lip = tab_box(obj.size, obj.tag_offset, obj.tag_normal, obj.tag_size) is not None
            axes = 1 if obj.shape == "cup" or lip else 2
            assert hi[:axes] - lo[:axes] == pytest.approx(want_hi[:axes] - want_lo[:axes], abs=0.01), obj.id
        assert set(world.robots) == {r.id for r in scene.robots}


def test_cameras_render_frames_with_poses_from_mountings(lab: World) -> None:
    for cam in lab.camera_ids():
        frame = lab.frame(cam, width=160, height=120)
        assert frame.rgb.shape == (120, 160, 3) and frame.rgb.std() > 5
        assert frame.camera.endswith("/" + cam)
    fixed = lab.scene.cameras[0]
    T = lab.camera2world(fixed.id)
    sight = np.subtract(fixed.look_at, fixed.position)
    assert np.allclose(T[:3, 3], fixed.position)
    assert np.allclose(T[:3, 2], sight / np.linalg.norm(sight), atol=1e-6)
    # the wrist camera moves with the arm: its pose is the link's forward kinematics
    before = lab.camera2world("yumi-wrist-camera")
    state = lab.robot_state("yumi")
    assert np.allclose(state["cameras"]["yumi-wrist-camera"], before)


def test_ik_reaches_targets_within_tolerance_and_respects_limits(lab: World) -> None:
    robot = lab.robot("yumi")
    kin = robot.kin
    rng = np.random.default_rng(7)
    reached = 0
    for side in ("right", "left"):
        arm = robot.arm(side)
        for _ in range(10):
            q = {j: float(rng.uniform(*kin.limits[j])) for j in arm.joints}
            kin.set_joints({**robot.q(), **q})
            target, R = kin.link_pose(arm.tcp)
            ik = robot.kin_solve(arm, target, R)
            for j, v in zip(arm.joints, ik.q):
                lo, hi = kin.limits[j]
                assert lo - 1e-9 <= v <= hi + 1e-9
            if ik.ok:
                kin.set_joints(dict(zip(arm.joints, ik.q)))
                got, gR = kin.link_pose(arm.tcp)
                assert np.linalg.norm(got - target) < 1e-3
                assert np.degrees(np.arccos(np.clip((np.trace(gR.T @ R) - 1) / 2, -1, 1))) < 1.5
                reached += 1
    assert reached >= 18
    # beyond the datasheet reach (0.559 m from the shoulder) nothing is reachable
    arm = robot.arm("right")
    shoulder = np.array(lab.client.getLinkState(robot.body, arm.joints[1])[4])
    far = shoulder + np.array([0.0, 0.7, -0.1])
    assert not robot.kin_solve(arm, far, None).ok


def test_right_arm_reaches_the_glass_in_the_box_left_arm_does_not(lab: World) -> None:
    robot = lab.robot("yumi")
    glass = lab.scene.object("wineglass01")
    stem = np.array(glass.position) + [0, 0, 0.08]
    R = motion.tool_rotation((0, 1, 0), (1, 0, 0))
    assert robot.kin_solve(robot.arm("right"), stem, R).ok
    assert not robot.kin_solve(robot.arm("left"), stem, R).ok


def test_a_push_moves_the_can_along_its_direction() -> None:
    with _fresh() as world:
        can = world.scene.object("can01")
        start = np.array(world.ground_truth()["objects"]["can01"]["position"])
        r = can.size[0] / 2
        d = np.array([-1.0, 0.0])
        contact = start + [-d[0] * r, -d[1] * r, 0.05]
        res = world.act("yumi", Push(arm="right", contact=contact, direction=d, distance=0.08))
        assert res.ok, res
        end = world.ground_truth()["objects"]["can01"]
        moved = np.array(end["position"]) - start
        assert moved[0] < -0.05 and abs(moved[1]) < 0.02
        assert end["up"][2] > 0.99  # pushed below its centre of mass, it stays upright


def test_lateral_grasp_lifts_the_glass_and_place_puts_it_down() -> None:
    with _fresh() as world:
        glass = world.scene.object("wineglass01")
        start = np.array(world.ground_truth()["objects"]["wineglass01"]["position"])
        res = world.act("yumi", Grasp(arm="right", mode="lateral", position=start + [0, 0, 0.08], width=0.008,
                                      lift=0.2))
        assert res.ok and res.holding, res
        held = np.array(world.ground_truth()["objects"]["wineglass01"]["position"])
        assert held[2] - start[2] > 0.15
        assert world.robot_state("yumi")["arms"]["right"]["holding"]
        # down onto the smallTable's free half, standing
        table = world.scene.object("smallTable")
        spot = np.array(table.position) + [0.0, -0.10, table.size[2]]
        res = world.act("yumi", Place(arm="right", position=spot + [0, 0, 0.086]))
        assert res.ok and not res.holding, res
        end = world.ground_truth()["objects"]["wineglass01"]
        assert np.allclose(end["position"][:2], spot[:2], atol=0.02) and end["up"][2] > 0.99
        assert end["position"][2] == pytest.approx(spot[2], abs=0.005)
        assert glass.id == "wineglass01"


def test_a_forced_slip_fails_visibly() -> None:
    with _fresh() as world:
        start = np.array(world.ground_truth()["objects"]["wineglass01"]["position"])
        res = world.act("yumi", Grasp(arm="right", mode="lateral", position=start + [0, 0, 0.08], width=0.008,
                                      slip=True))
        assert not res.ok and not res.holding
        assert "slip" in res.reason
        assert world.ground_truth()["objects"]["wineglass01"]["position"][2] < start[2] + 0.05


def test_a_grasp_of_empty_air_misses() -> None:
    with _fresh() as world:
        res = world.act("yumi", Grasp(arm="right", mode="top", position=(0.3, 0.3, 0.86)))
        assert not res.ok and "nothing" in res.reason


def test_tiago_drives_to_a_pose_and_stops_at_obstacles() -> None:
    with _fresh() as world:
        tiago = world.scene.robot("tiago")
        goal = [tiago.position[0] + 0.4, tiago.position[1] - 0.3, 0.5]
        res = world.act("tiago", Drive(pose=goal))
        assert res.ok, res
        base = world.ground_truth()["robots"]["tiago"]
        assert np.allclose(base["position"][:2], goal[:2], atol=0.01)
        assert math.isclose(base["yaw"], goal[2], abs_tol=0.01)
        # straight through the servingTable: it bumps, stops, and says so
        table = world.scene.object("servingTable")
        res = world.act("tiago", Drive(pose=(table.position[0], table.position[1], 0.0)))
        assert not res.ok and "servingTable" in res.bumped


def test_bad_actions_are_refused_before_anything_moves(lab: World) -> None:
    before = lab.robot("yumi").q()
    for action in ({"type": "fly"}, {"type": "push", "arm": "right"}, {"type": "grasp", "position": [0, 0]},
                   {"type": "grasp", "arm": "right", "position": [0.3, 0.3, 0.9], "mode": "sideways"},
                   {"type": "drive", "pose": [0, 0, 0]}, "nonsense"):
        with pytest.raises(BadArguments):
            lab.act("yumi", action)  # type: ignore[arg-type]
    with pytest.raises(SimulationError):
        lab.act("nobody", Home())
    with pytest.raises(SimulationError):
        lab.frame("no-such-camera")
    after = lab.robot("yumi").q()
    assert all(abs(before[j] - after[j]) < 1e-6 for j in before)


def _top_grasp_of_the_cup(world: World, arm: str, lift: float) -> tuple:
    """The YuMi's top grasp aimed at the cup's axis, 2 cm below the rim, as a planner reads the
    ontology's rim grasp: (the cup's scene entry, where it stood, the result)."""
    cup = world.scene.object("cup01")
    start = np.array(world.ground_truth()["objects"]["cup01"]["position"])
    res = world.act("yumi", Grasp(arm=arm, mode="top", width=0.005, lift=lift,
                                  position=start + [0, 0, cup.size[2] - 0.02]))
    return cup, start, res


def test_top_grasp_takes_the_cup_by_its_rim_and_place_stands_it_where_asked() -> None:
    with _fresh("ioclab-coffee.toml") as world:
        cup, start, res = _top_grasp_of_the_cup(world, "right", 0.15)
        assert res.ok and res.holding, res
        table = world.scene.object("smallTable")
        spot = np.array(table.position) + [0.0, -0.10, table.size[2]]
        res = world.act("yumi", Place(arm="right", position=spot + [0, 0, cup.size[2] - 0.02 + 0.006]))
        assert res.ok, res
        end = world.ground_truth()["objects"]["cup01"]
        assert np.allclose(end["position"][:2], spot[:2], atol=0.01) and end["up"][2] > 0.99


@pytest.mark.slow
def test_case_one_push_grasp_and_hand_over_through_the_small_table() -> None:
    """The wine case's physical steps, driven with poses computed here from the scene (standing in
    for perception): the can pushed off the drinks region, the glass from the box to the left arm."""
    with _fresh() as world:
        truth = lambda oid: np.array(world.ground_truth()["objects"][oid]["position"])  # noqa: E731
        can, table = world.scene.object("can01"), world.scene.object("smallTable")
        region = np.array(table.position) + [0.0, 0.10, table.size[2]]  # ST1 of ontology/ioclab.ttl
        start = truth("can01")
        res = world.act("yumi", Push(arm="right", direction=(-1, 0), distance=0.09,
                                     contact=start + [can.size[0] / 2, 0, 0.05]))
        assert res.ok, res
        assert abs(truth("can01")[0] - region[0]) > 0.05 + can.size[0] / 2 - 0.01
        glass = truth("wineglass01")
        res = world.act("yumi", Grasp(arm="right", mode="lateral", width=0.008, position=glass + [0, 0, 0.08]))
        assert res.ok, res
        res = world.act("yumi", Handover(position=region + [0, 0, 0.086],
                                         grasp=Grasp(mode="lateral", position=region + [0, 0, 0.08], width=0.008,
                                                     lift=0.1)))
        assert res.ok and res.arm == "left" and res.holding, res
        state = world.robot_state("yumi")["arms"]
        assert state["left"]["holding"] and not state["right"]["holding"]
        held = truth("wineglass01")
        assert np.allclose(held[:2], region[:2], atol=0.02) and held[2] > region[2] + 0.05


@pytest.mark.slow
def test_tiago_picks_the_glass_from_the_serving_table_and_carries_it() -> None:
    import dataclasses

    scene = load_scene(SCENES / "ioclab.toml")
    table = scene.object("servingTable")
    spot = (table.position[0] + 0.15, table.position[1], table.size[2])  # SV1 of ontology/ioclab.ttl
    objects = tuple(dataclasses.replace(o, position=spot) if o.id == "wineglass01" else o for o in scene.objects)
    with World(dataclasses.replace(scene, objects=objects)) as world:
        edge = table.position[0] - table.size[0] / 2
        assert world.act("tiago", Drive(pose=(edge - 0.32, spot[1] + 0.03, 0.0))).ok
        res = world.act("tiago", Grasp(mode="lateral", width=0.008, lift=0.1,
                                       position=(spot[0], spot[1], spot[2] + 0.08)))
        assert res.ok and res.holding, res
        glass = world.ground_truth()["objects"]["wineglass01"]
        assert glass["position"][2] > spot[2] + 0.05 and glass["up"][2] > 0.95
        cx, cy, _ = scene.customer
        assert world.act("tiago", Drive(pose=(cx, cy - 0.9, math.pi / 2))).ok
        carried = np.array(world.ground_truth()["objects"]["wineglass01"]["position"])
        assert np.linalg.norm(carried[:2] - [cx, cy]) < 0.9 and world.robot_state("tiago")["arms"]["arm"]["holding"]


@pytest.mark.slow
@pytest.mark.parametrize("dx, dy, yaw", [(0.15, 0.0, 0.0), (0.10, 0.08, 1.6), (0.20, -0.06, -2.4)])
def test_tiago_takes_the_cup_by_its_rim_whichever_way_the_handle_points(dx: float, dy: float, yaw: float) -> None:
    """The Hey5 hand's top grasp: fingers down outside the wall, pressed against it near the rim;
    the cup rises with the hand, upright, and is not shoved across the table on the way."""
    import dataclasses

    scene = load_scene(SCENES / "ioclab-coffee.toml")
    table = scene.object("servingTable")
    spot = (table.position[0] + dx, table.position[1] + dy, table.size[2])
    objects = tuple(dataclasses.replace(o, position=spot, yaw=yaw) if o.id == "cup01" else o
                    for o in scene.objects)
    with World(dataclasses.replace(scene, objects=objects)) as world:
        cup = world.scene.object("cup01")
        start = np.array(world.ground_truth()["objects"]["cup01"]["position"])
        edge = table.position[0] - table.size[0] / 2
        assert world.act("tiago", Drive(pose=(edge - 0.32, spot[1] + 0.03, 0.0))).ok
        res = world.act("tiago", Grasp(mode="top", width=cup.size[0], lift=0.1,
                                       position=(spot[0], spot[1], spot[2] + cup.size[2] - 0.02)))
        assert res.ok and res.holding, res
        held = world.ground_truth()["objects"]["cup01"]
        assert held["position"][2] > start[2] + 0.07, held
        assert np.linalg.norm(np.array(held["position"][:2]) - start[:2]) < 0.015, (held, start)
        assert held["up"][2] > 0.95, held


@pytest.mark.slow
def test_a_top_grasp_takes_the_cup_at_whichever_rim_point_the_arm_reaches() -> None:
    """On the kitchen scene's turned smallTable the rim point nearest the left arm is out of its
    reach; another point clear of the handle is not, and the cup rises upright."""
    with _fresh("test-kitchen.toml") as world:
        _, start, res = _top_grasp_of_the_cup(world, "left", 0.12)
        assert res.ok and res.holding, res
        held = world.ground_truth()["objects"]["cup01"]
        assert held["position"][2] > start[2] + 0.08 and held["up"][2] > 0.95, held
        assert np.linalg.norm(np.array(held["position"][:2]) - start[:2]) < 0.015, held

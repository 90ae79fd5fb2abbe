"""Reachability from a map of sampled IK (reasoning/reach.py, reasoning/reachmap.py): the
answers follow the arm's map in its robot's base frame, whatever the robot's pose; a recorded
pmk:UnreachedPose overrules the map near its point and nowhere else; a broken map is a clear
error. The map here is made by the test (reachable where the base-frame x is below 0.25), so
every verdict is computed independently from the geometry."""

from __future__ import annotations

import math

import pytest
from rdflib import Graph, Literal

from pmk_net.errors import MissingFact
from pmk_net.planning.execute import unreached_facts
from pmk_net.reasoning import Context, answer
from pmk_net.reasoning.reach import NEAR
from pmk_net.sim.reachmap import Grid, write_map
from pmk_net.vocab import IOC, PMK
from test_reasoning_scene import CASE1, ONTO, WORLD, box_of, facts_of, w

GRID = Grid(origin=(-0.2, -0.8, -0.1), step=(0.02, 0.02, 0.05), shape=(51, 81, 9))
LIMIT = 0.25      # the test's map: an arm reaches where the point's base-frame x is below this


def made_map(tmp_path) -> str:
    x = GRID.points()[..., 0]
    m = x < LIMIT
    return str(write_map(tmp_path / "test-reach.npz", {"lateral": m, "top": m, "place": m}, GRID, "test"))


def ontology_with(path: str) -> Graph:
    g = Graph()
    for t in ONTO:
        if t[1] != PMK.reachabilityMap:
            g.add(t)
    for arm in (IOC.YuMi_RightArm, IOC.YuMi_LeftArm):
        g.add((arm, PMK.reachabilityMap, Literal(path)))
    return g


def base_x(point, pose):
    (rx, ry, _), yaw = pose
    return math.cos(yaw) * (point[0] - rx) + math.sin(yaw) * (point[1] - ry)


@pytest.mark.parametrize("yumi", [((0.0, 0.0, 0.765), math.pi / 2), ((0.1, 0.25, 0.765), math.pi / 2 + 0.6),
                                  ((-0.2, 0.5, 0.765), -math.pi / 2)])
def test_grasping_follows_the_map_in_the_robots_base_frame(tmp_path, yumi):
    onto = ontology_with(made_map(tmp_path))
    robots = [("yumi", "YuMi", *yumi)]
    ctx = Context(WORLD, onto, facts_of(CASE1, robots))
    (_, cls, pos, yaw), = [o for o in CASE1 if o[0] == "wineglass01"]
    b = box_of(cls, pos, yaw)
    stem = ((b[0] + b[3]) / 2, (b[1] + b[4]) / 2, b[2] + 0.08)       # ioc:WineGlass_Stem, graspHeight
    got = answer(ctx, "robot-reachability-grasping", {"artifact": "wineglass01"})
    assert abs(base_x(stem, yumi) - LIMIT) > 0.03      # each pose decides one way (two do, one not)
    expect = {str(a) for a in (IOC.YuMi_RightArm, IOC.YuMi_LeftArm)} if base_x(stem, yumi) < LIMIT else set()
    assert {a["arm"] for a in got.answers} == expect, got.explanation
    assert any("sampled-IK map" in line for line in got.explanation)


def test_an_unreached_pose_overrules_the_map_near_its_point_only(tmp_path):
    onto = ontology_with(made_map(tmp_path))
    robots = [("yumi", "YuMi", (0.0, 0.0, 0.765), math.pi / 2)]
    glass = ("wineglass01", "WineGlass", (0.05, 0.20, 0.765), 0.0)   # base x 0.20: reached
    other = ("cup01", "Cup", (0.05 + 0.06, 0.20, 0.765), 0.0)
    objects = [o for o in CASE1 if o[0] not in ("wineglass01",)] + [glass, other]
    stem = (0.05, 0.20, 0.765 + 0.08)
    fix = unreached_facts(WORLD, str(IOC.YuMi_RightArm), "lateral", stem, "no grasp pose (test)")
    before = answer(Context(WORLD, onto, facts_of(objects, robots)), "robot-reachability-grasping",
                    {"artifact": "wineglass01"})
    after = answer(Context(WORLD, onto, facts_of(objects, robots, fix)), "robot-reachability-grasping",
                   {"artifact": "wineglass01"})
    assert {a["arm"] for a in before.answers} == {str(IOC.YuMi_RightArm), str(IOC.YuMi_LeftArm)}
    assert {a["arm"] for a in after.answers} == {str(IOC.YuMi_LeftArm)}
    assert any("pmk:UnreachedPose" in line and "YuMi_RightArm" in line for line in after.explanation)
    # a top grasp is another way of handling, and the cup 6 cm away another point: unaffected
    cup = answer(Context(WORLD, onto, facts_of(objects, robots, fix)), "robot-reachability-grasping",
                 {"artifact": "cup01"})
    assert str(IOC.YuMi_RightArm) in {a["arm"] for a in cup.answers}


def test_placement_follows_the_map_and_ignores_hand_declared_regions(tmp_path):
    onto = ontology_with(made_map(tmp_path))
    robots = [("yumi", "YuMi", (0.0, 0.0, 0.765), math.pi / 2)]
    got = answer(Context(WORLD, onto, facts_of(CASE1, robots)), "robot-reachability-placement",
                 {"arm": str(IOC.YuMi_LeftArm)})
    assert got.answers
    for a in got.answers:
        assert base_x(a["centre"], robots[0][2:]) < LIMIT + 0.02, a
    far = [a for a in answer(Context(WORLD, onto, facts_of(CASE1, robots)), "placement-region",
                             {"artifact": "wineglass01"}).answers if base_x(a["centre"], robots[0][2:]) > LIMIT + 0.02]
    assert far and not {a["region"] for a in far} & {a["region"] for a in got.answers}


def test_a_missing_map_file_is_a_clear_error(tmp_path):
    onto = ontology_with(str(tmp_path / "nowhere.npz"))
    ctx = Context(WORLD, onto, facts_of(CASE1, [("yumi", "YuMi", (0.0, 0.0, 0.765), math.pi / 2)]))
    with pytest.raises(MissingFact, match="nowhere.npz"):
        answer(ctx, "robot-reachability-grasping", {"artifact": "wineglass01"})


def test_a_place_the_world_refused_is_off_the_list_for_that_hold_only(tmp_path):
    """A cup held by its rim is set down with the top map at its rim height; the correction the
    agent records for it (kind "top", the tool point it was refused) takes that point off the
    arm's points of the region for a cup — the region stays only by other points of it, none
    within reach.NEAR of the refused one — and not for a glass held by its stem."""
    onto = ontology_with(made_map(tmp_path))
    robots = [("yumi", "YuMi", (0.0, 0.0, 0.765), math.pi / 2)]
    objects = CASE1 + [("cup01", "Cup", (0.20, 0.10, 0.765), 0.0)]
    ask = lambda extra, art: {a["region"]: (a["centre"], a["points"]) for a in answer(  # noqa: E731
        Context(WORLD, onto, facts_of(objects, robots, extra)), "robot-reachability-placement",
        {"arm": str(IOC.YuMi_LeftArm), "artifact": art}).answers}
    before = ask((), "cup01")
    region, (c, pts) = next((r, v) for r, v in sorted(before.items()) if v[1][0][:2] == v[0][:2])
    cup_h = float(ONTO.value(IOC.Cup_Rim, PMK.graspHeight))
    tool = (c[0] + 0.002, c[1] - 0.001, c[2] + cup_h - 0.02 + 0.006)   # where the world refused it
    fix = unreached_facts(WORLD, str(IOC.YuMi_LeftArm), "top", tool, "the place pose … is out of reach")
    after = ask(fix, "cup01")
    assert set(after) <= set(before) and set(before) - {region} <= set(after)
    left = after.get(region, (c, []))[1]
    assert all(math.hypot(p[0] - tool[0], p[1] - tool[1]) > NEAR for p in left), left
    assert len(left) == len(pts) - 1, (pts, left)   # only the centre went: the others are > NEAR from it
    assert ask(fix, "wineglass01")[region][1][0][:2] == c[:2]

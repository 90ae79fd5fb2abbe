"""Each predicate on the two case-study scenes: the paper's answers, computed from geometry."""

from __future__ import annotations

import itertools
import math

import pytest
from rdflib import Literal

from pmk_net.reasoning import answer
from pmk_net.vocab import IOC, PMK
from test_reasoning_scene import (CASE1, CASE2, ONTO, arm_reaches, box_of, context, map_reaches, num,
                                  region_centre, robot_pose, w)

RIGHT, LEFT = IOC.YuMi_RightArm, IOC.YuMi_LeftArm


def triples(ans):
    return {(a["subject"], a["relation"], a["object"]) for a in ans.answers}


def stands_between(C, A, B, tol):
    """C holds A's footprint and its bottom lies from B's top down to A's bottom (± tol)."""
    return (all(A[k] >= C[k] - tol and A[k + 3] <= C[k + 3] + tol for k in (0, 1))
            and B[5] - tol <= C[2] <= A[2] + tol)


def expected_relations(objects, tol=0.01):
    """Table 1 written out plainly, pair by pair; "on" only for the nearest support (nothing
    standing between: docs/reasoning.md), so a glass in the box is not on the table too."""
    boxes = {w(i): box_of(c, p, y) for i, c, p, y in objects}
    out = set()
    for (a, A), (b, B) in itertools.permutations(boxes.items(), 2):
        within = all(A[k] >= B[k] - tol and A[k + 3] <= B[k + 3] + tol for k in (0, 1))
        over = [A[k] < B[k + 3] - tol and B[k] < A[k + 3] - tol for k in range(3)]
        between = any(stands_between(C, A, B, tol) for c, C in boxes.items() if c not in (a, b))
        if within and abs(A[2] - B[5]) <= tol and not between:
            out.add((str(a), "on", str(b)))
        if within and over[2]:
            out.add((str(a), "inside", str(b)))
        if over[1] and over[2] and A[0] >= B[3] - tol:
            out.add((str(a), "right", str(b)))
        if over[1] and over[2] and A[3] <= B[0] + tol:
            out.add((str(a), "left", str(b)))
    return out


@pytest.mark.parametrize("objects", [CASE1, CASE2], ids=["wine", "coffee"])
def test_spatial_situation_is_table_1_on_the_scene(objects):
    got = answer(context(objects), "spatial", {})
    assert triples(got) == expected_relations(objects)
    assert got.explanation


def test_case1_spatial_facts_of_the_paper():
    rel = triples(answer(context(CASE1), "spatial", {}))
    assert (str(w("wineglass01")), "inside", str(w("box01"))) in rel
    assert (str(w("box01")), "on", str(w("maintable01"))) in rel
    assert (str(w("can01")), "on", str(w("smalltable01"))) in rel
    assert (str(w("smalltable01")), "left", str(w("box01"))) in rel


@pytest.mark.parametrize("floor", [0.0, 0.004, 0.0095])
def test_a_glass_in_the_box_is_inside_it_and_on_nothing(floor):
    # perception puts the glass's bottom anywhere near the box's 1 cm floor, so within the
    # contact tolerance of the table top: Table 1 alone would say it is on the mainTable too
    objects = [o if o[0] != "wineglass01" else (o[0], o[1], (*o[2][:2], 0.765 + floor), o[3])
               for o in CASE1]
    got = answer(context(objects), "spatial", {})
    rel = triples(got)
    assert rel == expected_relations(objects)
    assert (str(w("wineglass01")), "inside", str(w("box01"))) in rel
    assert not {t for t in rel if t[0] == str(w("wineglass01")) and t[1] == "on"}
    assert (str(w("box01")), "on", str(w("maintable01"))) in rel
    assert any("wineglass01 not on maintable01: box01 stands between" in line
               for line in got.explanation), got.explanation
    # asked for that one pair, the answer is the same: the box between is found among all boxes
    one = answer(context(objects), "spatial", {"subject": "wineglass01", "object": "maintable01"})
    assert not triples(one)


def test_spatial_filters_by_subject_relation_and_object():
    ctx = context(CASE1)
    one = answer(ctx, "spatial", {"subject": "wineglass01", "relation": "inside"})
    assert triples(one) == {t for t in expected_relations(CASE1)
                            if t[0] == str(w("wineglass01")) and t[1] == "inside"}
    assert any("inside" in line for line in one.explanation)
    both = answer(ctx, "spatial", {"subject": "box01", "object": "maintable01"})
    assert triples(both) == {(str(w("box01")), "on", str(w("maintable01")))}


def test_case1_the_can_occupies_the_glass_region_on_the_small_table():
    ctx = context(CASE1)
    regions = answer(ctx, "placement-region", {"artifact": "wineglass01"}).answers
    drinks = [r for r in regions if r["region"] == str(IOC.SmallTable_DrinksRegion)]
    assert drinks and drinks[0]["occupied_by"] == [str(w("can01"))]
    assert drinks[0]["surface"] == str(w("smalltable01"))
    # the region's centre from the smallTable's pose and the region's offset
    centre = region_centre("SmallTable", (-0.01, 0.40, 0.765), 0.0, IOC.SmallTable_DrinksRegion)
    assert drinks[0]["centre"] == pytest.approx(list(centre))
    # only regions tagged for wineglasses or untagged ones; never on a drink
    for r in regions:
        tags = r["tagged_for"]
        assert not tags or str(IOC.WineGlass) in tags
    occ = answer(ctx, "occupied-placement-region", {}).answers
    assert {(r["region"], tuple(r["occupied_by"])) for r in occ} >= {
        (str(IOC.SmallTable_DrinksRegion), (str(w("can01")),))}
    assert all(r["occupied_by"] for r in occ)


def test_occupied_region_named_and_free():
    ctx = context(CASE2)
    one = answer(ctx, "occupied-placement-region", {"region": str(IOC.SmallTable_FreeRegion)})
    assert [a["occupied_by"] for a in one.answers] == [[]]
    drinks = answer(ctx, "occupied-placement-region",
                    {"region": str(IOC.SmallTable_DrinksRegion)}).answers
    assert drinks[0]["occupied_by"] == [str(w("wineglass01"))]


def grasp_ways(cls: str, b) -> list[tuple[str, list]]:
    """Where the tool goes for each grasp part of the class: lateral on the axis at the part's
    height; top on the rim (8 points around), 2 cm below the top (planning/execute.py)."""
    out = []
    for part in ONTO.objects(IOC[cls], PMK.hasGraspPart):
        h, ways = num(part, PMK.graspHeight), {str(a) for a in ONTO.objects(part, PMK.approach)}
        cx, cy = (b[0] + b[3]) / 2, (b[1] + b[4]) / 2
        if "top" in ways:
            r = min(b[3] - b[0], b[4] - b[1]) / 2 - num(part, PMK.graspWidth) / 2
            z = b[2] + h - min(0.02, h / 2)
            out.append(("top", [(cx + r * math.cos(k * math.pi / 4), cy + r * math.sin(k * math.pi / 4), z)
                                for k in range(8)]))
        if "lateral" in ways:
            out.append(("lateral", [(cx, cy, b[2] + h)]))
    return out


@pytest.mark.parametrize("objects,target", [(CASE1, "wineglass01"), (CASE2, "cup01"),
                                            (CASE1, "can01"), (CASE2, "wineglass01")])
def test_reachability_grasping_follows_the_arms_maps(objects, target):
    """The YuMi's arms by their sampled-IK map at the grasp points; TIAGo (no map) by its
    workspace geometry."""
    got = answer(context(objects), "robot-reachability-grasping", {"artifact": target})
    (_, cls, pos, yaw), = [o for o in objects if o[0] == target]
    b = box_of(cls, pos, yaw)
    ways = grasp_ways(cls, b)
    expect = {(str(w("yumi")), str(arm)) for arm in (RIGHT, LEFT)
              if any(map_reaches(arm, robot_pose("yumi"), p, kind) for kind, pts in ways for p in pts)}
    point = ((b[0] + b[3]) / 2, (b[1] + b[4]) / 2)
    expect |= {(str(w("tiago")), str(IOC.TIAGo_Arm))
               for _ in [0] if arm_reaches(IOC.TIAGo_Arm, robot_pose("tiago"), point)}
    assert {(a["robot"], a["arm"]) for a in got.answers} == expect
    assert len(got.explanation) >= 3


def test_the_glass_in_the_box_is_reached_by_the_right_arm_as_the_world_finds():
    """At the shipped scene's (0.305, 0.42) and at this fixture's (0.295, 0.30), 0.3 m from the
    shoulder: the world's own recipe (tests/reach_truth.py) reaches both, the second only from
    another heading than the shoulder's, as the agent retries (measured 2026-12-17)."""
    shipped = [o for o in CASE1 if o[0] not in ("box01", "wineglass01")] + [
        ("box01", "Box", (0.305, 0.34, 0.765), 0.0), ("wineglass01", "WineGlass", (0.305, 0.42, 0.775), 0.0)]
    for objects in (shipped, CASE1):
        arms = {a["arm"] for a in answer(context(objects), "robot-reachability-grasping",
                                         {"artifact": "wineglass01"}).answers}
        assert str(RIGHT) in arms


def _placements(ctx, arm):
    return answer(ctx, "robot-reachability-placement", {"arm": str(arm), "robot": "yumi"})


PLACE_HEIGHT = 0.086   # the tool above the surface when a stem grasped 0.08 up is released 6 mm up


@pytest.mark.parametrize("arm", [RIGHT, LEFT])
def test_reachability_placement_follows_the_arms_map(arm):
    """A region is the arm's to place in when the map says the arm reaches its centre or a
    point further out in it (half-way or most of the way to its edges; nothing given to place,
    no footprint to keep clear), and the points it answers, the centre first, are those."""
    ctx = context(CASE1)
    answers = _placements(ctx, arm).answers
    got = {(a["region"], a["surface"]) for a in answers}
    expect, centres = set(), {}
    for ident, cls, pos, yaw in CASE1:
        for region in ONTO.objects(IOC[cls], PMK.hasPlacementRegion):
            c = region_centre(cls, pos, yaw, region)
            hx, hy = (float(ONTO.value(region, q)) / 2 for q in (PMK.width, PMK.depth))
            pts = [(c[0] + fx * hx, c[1] + fy * hy) for fx in (0, .5, -.5, .8, -.8) for fy in (0, .5, -.5, .8, -.8)]
            if any(map_reaches(arm, robot_pose("yumi"), (x, y, c[2] + PLACE_HEIGHT), "place") for x, y in pts):
                expect.add((str(region), str(w(ident))))
            centres[str(region)] = (c, map_reaches(arm, robot_pose("yumi"), (c[0], c[1], c[2] + PLACE_HEIGHT), "place"))
    assert got == expect
    assert any(centres[a["region"]][1] for a in answers), "no centre reached: the test shows little"
    for a in answers:
        c, at_centre = centres[a["region"]]
        assert (a["points"][0][:2] == pytest.approx(list(c[:2]), abs=1e-4)) == at_centre, a
        assert all(map_reaches(arm, robot_pose("yumi"), (p[0], p[1], p[2] + PLACE_HEIGHT), "place")
                   for p in a["points"]), a


def test_case1_left_arm_places_on_the_serving_table_right_on_the_small_table():
    ctx = context(CASE1)
    left = {a["region"] for a in _placements(ctx, LEFT).answers}
    right = {a["region"] for a in _placements(ctx, RIGHT).answers}
    assert str(IOC.ServingTable_DrinksRegion) in left
    assert str(IOC.ServingTable_DrinksRegion) not in right
    assert str(IOC.SmallTable_DrinksRegion) in left & right   # the hand-over place


def test_placement_arm_by_local_name():
    got = answer(context(CASE1), "robot-reachability-placement", {"arm": "YuMi_LeftArm"})
    assert str(IOC.ServingTable_DrinksRegion) in {a["region"] for a in got.answers}


def _feasible(ctx, artifact, robot="yumi"):
    got = answer(ctx, "feasible", {"artifact": artifact, "robot": robot})
    return {a["action"]: a for a in got.answers}, got


def test_case1_the_can_is_not_pickable_too_wide_and_too_heavy_but_pushable():
    acts, got = _feasible(context(CASE1), "can01")
    aperture = num(IOC.YuMi_RightGripper, PMK.maxAperture)
    payload = num(RIGHT, PMK.payload)
    width = num(IOC.Can_Body, PMK.graspWidth)
    mass, mu = num(IOC.Can, PMK.mass), num(IOC.Can, PMK.frictionCoefficient)
    assert width > aperture and mass > payload      # the scene is what the paper says
    assert acts["pick"]["feasible"] is False
    reasons = " ".join(acts["pick"]["reasons"])
    assert f"{width:.3f} m >" in reasons and f"{mass:.3f} kg >" in reasons
    force = num(IOC.YuMi_RightGripper, PMK.maxForce)
    assert (mu * mass * 9.80665 <= force) is acts["push"]["feasible"] is True
    assert any("manipulation region" in r for r in acts["push"]["reasons"])
    assert got.explanation


def test_case1_the_glass_is_pickable_laterally():
    acts, _ = _feasible(context(CASE1), "wineglass01")
    assert acts["pick"]["feasible"] and acts["pick"]["approaches"] == ["lateral"]
    assert set(acts["pick"]["arms"]) == {str(RIGHT), str(LEFT)}


def test_case2_cup_graspable_from_the_top_only():
    acts, _ = _feasible(context(CASE2), "cup01")
    assert acts["pick"]["feasible"] and acts["pick"]["approaches"] == ["top"]
    mc = answer(context(CASE2), "manipulation-constraints", {"artifact": "cup01"}).answers[0]
    assert {a for p in mc["grasp_parts"] for a in p["approach"]} == {"top"}


def test_a_full_cup_is_pushable_not_graspable():
    full = [(w("cup01"), PMK.hasState, PMK.Full)]
    acts, _ = _feasible(context(CASE2, extra=full), "cup01")
    assert acts["pick"]["feasible"] is False
    assert any("needs state" in r for r in acts["pick"]["reasons"])
    assert acts["push"]["feasible"] is True


def test_case2_the_glass_in_the_way_can_be_picked_and_placed_elsewhere():
    ctx = context(CASE2)
    regions = answer(ctx, "placement-region", {"artifact": "cup01"}).answers
    drinks = [r for r in regions if r["region"] == str(IOC.SmallTable_DrinksRegion)][0]
    assert drinks["occupied_by"] == [str(w("wineglass01"))]
    acts, _ = _feasible(ctx, "wineglass01")
    assert acts["pick"]["feasible"]
    free = [r for r in answer(ctx, "placement-region", {"artifact": "wineglass01"}).answers
            if r["free"]]
    reach = {a["region"] for arm in (RIGHT, LEFT) for a in _placements(ctx, arm).answers}
    assert any(r["region"] in reach for r in free)


def test_manipulation_constraints_of_the_can():
    got = answer(context(CASE1), "manipulation-constraints", {"artifact": "can01"})
    mc = got.answers[0]
    assert mc["material"] == str(ONTO.value(IOC.Can, PMK.hasMaterial))
    assert mc["mass"] == num(IOC.Can, PMK.mass)
    assert mc["friction"] == num(IOC.Can, PMK.frictionCoefficient)
    assert mc["damping"] == num(IOC.Can, PMK.dampingCoefficient)
    assert mc["restitution"] == num(IOC.Can, PMK.restitutionCoefficient)
    assert [r["region"] for r in mc["manipulation_regions"]] == [str(IOC.Can_PushRegion)]
    # the push region lies below the centre of mass (half the height)
    assert mc["manipulation_regions"][0]["height"] < num(IOC.Can, PMK.height) / 2
    assert any("from ioc:Can" in line for line in got.explanation)


def test_an_individual_value_overrides_its_class():
    heavy = [(w("wineglass01"), PMK.mass, Literal(0.9))]
    acts, _ = _feasible(context(CASE1, extra=heavy), "wineglass01")
    assert acts["pick"]["feasible"] is False
    mc = answer(context(CASE1, extra=heavy), "manipulation-constraints",
                {"artifact": "wineglass01"})
    assert mc.answers[0]["mass"] == 0.9 and "mass 0.9 from wineglass01" in mc.explanation


def test_perception_sensors_and_the_fixed_camera_node():
    ctx = context(CASE1)
    got = answer(ctx, "perception", {"property": str(IOC.Location)})
    by = {a["sensor"]: a for a in got.answers}
    fixed = by[str(IOC.FixedCamera)]
    assert fixed["process"] == [str(IOC.FixedCameraNode)]
    assert fixed["algorithm"] == str(IOC.ArucoTagDetection)
    assert set(fixed["observes"]) >= {str(IOC.Location), str(IOC.Identity)}
    assert fixed["range"] == [num(IOC.FixedCamera, PMK.minRange), num(IOC.FixedCamera, PMK.maxRange)]
    area = answer(ctx, "perception", {"region": str(IOC.ServingTable)}).answers
    assert [a["sensor"] for a in area] == [str(IOC.AttachedCamera)]


def test_perception_stand_in_for_a_failed_sensor():
    failed = [(IOC.FixedCamera, PMK.sensorStatus, Literal("failed"))]
    got = answer(context(CASE1, extra=failed), "perception", {"sensor": str(IOC.FixedCamera)})
    d = got.answers[0]
    assert d["status"] == "failed"
    group = set(ONTO.objects(IOC.FixedCamera, PMK.memberOf))
    expect = {str(s) for s in ONTO.subjects(PMK.memberOf, None) if s != IOC.FixedCamera
              and set(ONTO.objects(s, PMK.memberOf)) & group}
    assert set(d["stand_in"]) == expect and expect
    assert "stand-in" in got.explanation[0]

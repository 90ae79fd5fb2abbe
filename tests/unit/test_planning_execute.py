"""The execution geometry of pmk_net.planning.execute, checked against geometry computed here."""

from __future__ import annotations

import math

import pytest
from hypothesis import given, settings, strategies as st

from pmk_net.errors import BadArguments, MissingFact
from pmk_net.planning.execute import Pose, grasp_action, place_action, push_plans, station


def box(cx: float, cy: float, hx: float, hy: float, z0: float = 0.0, z1: float = 0.1) -> Pose:
    return Pose(position=(cx, cy, z0), lo=(cx - hx, cy - hy, z0), hi=(cx + hx, cy + hy, z1))


TABLE = box(0.0, 0.0, 0.15, 0.20, 0.765, 0.89)


@settings(max_examples=60, deadline=None)
@given(x=st.floats(-0.06, 0.06), y=st.floats(-0.08, 0.08), r=st.floats(0.01, 0.03))
def test_every_push_clears_the_region_and_stays_on_the_surface(x: float, y: float, r: float) -> None:
    obj = box(x, y, r, r, 0.89, 1.0)
    half = 0.05
    for p in push_plans(obj, TABLE, region_centre=(x, y), region_half=half, height=0.05):
        ex, ey = obj.position[0] + p.direction[0] * p.distance, obj.position[1] + p.direction[1] * p.distance
        assert max(abs(ex - x), abs(ey - y)) >= half + r  # footprint clear of the region
        assert TABLE.lo[0] + r <= ex <= TABLE.hi[0] - r and TABLE.lo[1] + r <= ey <= TABLE.hi[1] - r
        # the contact is on the object's near side, at the push height
        assert math.isclose(math.dist(p.contact[:2], obj.position[:2]), r, abs_tol=1e-9)
        assert math.isclose(p.contact[2], obj.position[2] + 0.05)


def test_pushes_are_shortest_first_and_avoid_neighbours() -> None:
    obj = box(0.0, 0.1, 0.0275, 0.0275, 0.89, 1.04)
    plans = push_plans(obj, TABLE, region_centre=(0.0, 0.1), region_half=0.05, height=0.05)
    dists = [p.distance for p in plans]
    assert dists == sorted(dists)
    neighbour = box(0.09, 0.1, 0.03, 0.03, 0.89, 1.0)
    blocked = push_plans(obj, TABLE, region_centre=(0.0, 0.1), region_half=0.05, height=0.05,
                         others=[neighbour])
    assert all(p.direction[0] < 0.5 for p in blocked)  # nothing pushed into the neighbour


def test_no_push_when_the_surface_is_too_small() -> None:
    tiny = box(0.0, 0.0, 0.05, 0.05, 0.765, 0.89)
    with pytest.raises(MissingFact, match="push that clears the region"):
        push_plans(box(0.0, 0.0, 0.0275, 0.0275, 0.89, 1.0), tiny, region_centre=(0.0, 0.0),
                   region_half=0.05, height=0.05)


def test_grasp_and_place_heights_come_from_the_grasp_part() -> None:
    glass = box(0.3, 0.4, 0.025, 0.025, 0.775, 0.975)
    stem = {"part": "stem", "height": 0.08, "width": 0.008, "approach": ["lateral"]}
    g = grasp_action("right", glass, stem, "lateral")
    assert g.position == (0.3, 0.4, pytest.approx(0.855)) and g.width == 0.008 and g.arm == "right"
    p = place_action("left", (-0.58, 0.22, 0.76), 0.76, stem, "lateral")
    assert p.position[2] == pytest.approx(0.76 + 0.08 + 0.006)  # the stem where it was held


def test_a_station_faces_the_target_within_reach_and_clear_of_furniture() -> None:
    table = box(-0.73, 0.22, 0.25, 0.35, 0.0, 0.76)
    other = box(0.0, 0.38, 0.4475, 0.3825, 0.0, 0.765)
    target = (-0.58, 0.22, 0.76)
    x, y, yaw = station(target, table, reach=(0.3, 0.8), clearance=0.35, start=(-1.6, 1.2),
                        obstacles=[other])
    fwd = (target[0] - x) * math.cos(yaw) + (target[1] - y) * math.sin(yaw)
    side = -(target[0] - x) * math.sin(yaw) + (target[1] - y) * math.cos(yaw)
    assert 0.3 <= fwd <= 0.8 and abs(side) < 1e-9
    for b in (table, other):
        assert not (b.lo[0] - 0.35 < x < b.hi[0] + 0.35 and b.lo[1] - 0.35 < y < b.hi[1] + 0.35)
    with pytest.raises(BadArguments):
        station(target, table, reach=(0.8, 0.3), clearance=0.35, start=(0, 0))


def test_a_station_the_arm_could_not_work_from_is_avoided_while_another_side_is_left() -> None:
    table = box(-0.73, 0.22, 0.25, 0.35, 0.0, 0.76)
    target = (-0.58, 0.22, 0.76)
    first = station(target, table, reach=(0.3, 0.8), clearance=0.35, start=(-1.6, 1.2))
    second = station(target, table, reach=(0.3, 0.8), clearance=0.35, start=(-1.6, 1.2), avoid=[first])
    assert math.hypot(second[0] - first[0], second[1] - first[1]) > 0.2
    fwd = (target[0] - second[0]) * math.cos(second[2]) + (target[1] - second[1]) * math.sin(second[2])
    assert 0.3 <= fwd <= 0.8
    for b in (table,):   # still outside the table by the base's radius
        assert not (b.lo[0] - 0.35 < second[0] < b.hi[0] + 0.35 and b.lo[1] - 0.35 < second[1] < b.hi[1] + 0.35)


@settings(max_examples=80, deadline=None)
@given(x=st.floats(-0.06, 0.06), y=st.floats(-0.08, 0.08),
       a=st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)), b=st.tuples(st.floats(-0.4, 0.4), st.floats(-0.4, 0.4)),
       w=st.floats(0.0, 0.1))
def test_pushes_into_the_carrys_way_come_last(x, y, a, b, w) -> None:
    """The same pushes, those leaving the object clear of the way (a, b, w) first (the case
    scene's can pushed beside ST1, into the glass's way there)."""
    obj = box(x, y, 0.0275, 0.0275, 0.89, 1.04)
    plain = push_plans(obj, TABLE, region_centre=(x, y), region_half=0.05, height=0.05)
    kept = push_plans(obj, TABLE, region_centre=(x, y), region_half=0.05, height=0.05, keep_clear=[(a, b, w)])
    assert sorted(map(repr, plain)) == sorted(map(repr, kept))

    def gap(p) -> float:  # the end's distance to the segment (sampled finely: within 1 mm), less r + w
        ex, ey = x + p.direction[0] * p.distance, y + p.direction[1] * p.distance
        return min(math.hypot(ex - (a[0] + (b[0] - a[0]) * k / 600), ey - (a[1] + (b[1] - a[1]) * k / 600))
                   for k in range(601)) - (0.0275 + w)
    flags = [g < 0 for g in map(gap, kept) if abs(g) > 0.002]   # those on the edge either way
    assert flags == sorted(flags), "a push into the way before one clear of it"

"""planning/execute.route: a mobile base's drive goes round the furniture it knows of (open
failure cause (3) of issue 12's competence batch: the TIAGo's straight drive to another side of a
surface bumped the servingTable or the mainTable). Random tables on the floor; every leg of the
route, sampled densely, keeps the base's radius from every table, measured here as the distance
from a point to a rectangle (not the module's own overlap test); the route ends at the goal; it
is straight when the straight drive is clear (by the base's radius grown to a square's corner)."""

from __future__ import annotations

import math

from hypothesis import assume, given, settings
from hypothesis import strategies as st

from pmk_net.planning.execute import Pose, route

R = 0.3   # the TIAGo's base radius (ontology: pmk:baseClearance of the TIAGo is of this order)


def _gap(p, o: Pose) -> float:
    dx = max(o.lo[0] - p[0], 0.0, p[0] - o.hi[0])
    dy = max(o.lo[1] - p[1], 0.0, p[1] - o.hi[1])
    return math.hypot(dx, dy)


def _path_gap(points, o: Pose) -> float:
    out = math.inf
    for a, b in zip(points, points[1:]):
        for k in range(201):
            t = k / 200
            out = min(out, _gap((a[0] + (b[0] - a[0]) * t, a[1] + (b[1] - a[1]) * t), o))
    return out


table = st.builds(lambda x, y, w, d: Pose(position=(x, y, 0.4), lo=(x - w / 2, y - d / 2, 0.0),
                                          hi=(x + w / 2, y + d / 2, 0.8)),
                  st.floats(-1.5, 1.5), st.floats(-1.5, 1.5), st.floats(0.3, 1.2), st.floats(0.3, 0.9))
point = st.tuples(st.floats(-3.0, 3.0), st.floats(-3.0, 3.0))


@settings(max_examples=150, deadline=None)
@given(st.lists(table, min_size=1, max_size=3), point, point)
def test_a_route_keeps_the_base_clear_of_every_table_and_ends_at_the_goal(tables, start, goal):
    assume(all(_gap(p, o) > R + 0.01 for p in (start, goal) for o in tables))
    legs = route(start, goal, R, tables)
    assert legs[-1] == (float(goal[0]), float(goal[1]))
    path = [tuple(start), *legs]
    straight = min(_path_gap([tuple(start), tuple(goal)], o) for o in tables)
    if straight > R * math.sqrt(2) + 0.01:   # clearly clear (the slack of an earlier square test)
        assert legs == [legs[-1]], "the straight drive was clear"
    elif len(legs) > 1:   # a way round was found: every leg clear of every table
        assert min(_path_gap(path, o) for o in tables) > R - 1e-6, legs
    # no way round is only possible when the tables wall the goal or the start in
    if len(legs) == 1 and straight <= R + 1e-6:
        assert len(tables) > 1


def test_the_base_beside_a_table_drives_round_it_to_the_far_side():
    main = Pose(position=(0.0, 0.38, 0.4), lo=(-0.6, 0.0, 0.0), hi=(0.6, 0.77, 0.765))
    legs = route((-1.0, 0.4), (1.0, 0.4), R, [main])
    assert len(legs) == 3 and _path_gap([(-1.0, 0.4), *legs], main) > R

"""reasoning.walls and reach.clear_of_walls on a turned box (issue 12, "turning the box"). The
box's own frame is recovered from its axis-aligned bound and its yaw, as perception asserts them
(perception's box_aabb of the pose and the class size), for any size and yaw; and whether the
hand clears the walls does not depend on the frame it is asked in: the same layout — robot,
box and drink — turned as a whole about the box's centre gets the same verdict from
clear_of_walls with the box's yaw as the layout with the box square to the axes (computed here
by turning the points, not by box_frame)."""

from __future__ import annotations

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st
from rdflib import Graph, URIRef

from pmk_net.geometry import box_aabb
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.reach import RobotArm, clear_of_walls
from pmk_net.reasoning.walls import box_frame


@settings(max_examples=200, deadline=None)
@given(w=st.floats(0.05, 0.6), d=st.floats(0.05, 0.6), yaw=st.floats(-math.pi, math.pi),
       x=st.floats(-1, 1), y=st.floats(-1, 1))
def test_a_turned_boxs_own_frame_comes_back_from_its_bound_and_yaw(w, d, yaw, x, y):
    lo, hi = box_aabb(np.array([x, y, 0.7]), yaw, w, d, 0.15)
    local, t = box_frame(np.r_[lo, hi], yaw)
    half = sorted([(local[3] - local[0]) / 2, (local[4] - local[1]) / 2])
    assert abs(t) <= math.pi / 4 + 1e-9 and abs(math.remainder(yaw - t, math.pi / 2)) < 1e-9
    if abs(abs(t) - math.pi / 4) > 0.02:   # at 45 degrees a bound no longer tells width from depth
        assert np.allclose(half, sorted([w / 2, d / 2]), atol=1e-6), (half, w, d)
    assert np.allclose([(local[0] + local[3]) / 2, (local[1] + local[4]) / 2], [x, y])


def _turn(p, c, t):
    ct, st_ = math.cos(t), math.sin(t)
    return (c[0] + ct * (p[0] - c[0]) - st_ * (p[1] - c[1]), c[1] + st_ * (p[0] - c[0]) + ct * (p[1] - c[1]))


@settings(max_examples=150, deadline=None)
@given(yaw=st.floats(-0.7, 0.7), u=st.floats(-0.12, 0.12), v=st.floats(-0.12, 0.12),
       bx=st.floats(-0.45, 0.45), by=st.floats(0.2, 0.5))
def test_the_hand_over_a_turned_box_gets_the_verdict_of_the_same_layout_square_to_the_axes(yaw, u, v, bx, by):
    half, wall, bottom = 0.15, 0.01, 0.765
    square = np.array([bx - half, by - half, bottom, bx + half, by + half, bottom + 0.15])
    point = (bx + u, by + v, bottom + 0.09)
    kb = Kb(Graph(), Graph())
    robot = RobotArm(URIRef("urn:r"), URIRef("urn:a"), "left", (0.0, 0.0, 0.765, math.pi / 2))
    want = clear_of_walls(robot, kb, point, square, wall)
    # the whole layout turned by yaw about the box's centre: the robot, its heading, the drink
    c = (bx, by)
    rx, ry = _turn(robot.pose[:2], c, yaw)
    moved = RobotArm(robot.robot, robot.arm, robot.side, (rx, ry, 0.765, robot.pose[3] + yaw))
    lo, hi = box_aabb(np.array([bx, by, bottom]), yaw, 2 * half, 2 * half, 0.15)
    got = clear_of_walls(moved, kb, (*_turn(point, c, yaw), point[2]), np.r_[lo, hi], wall, yaw)
    assert (got is None) == (want is None), (yaw, u, v, want, got)
    if got is not None:
        assert abs(math.remainder(got[0] - want[0] - yaw, 2 * math.pi)) < 1e-6 and got[1] == want[1]

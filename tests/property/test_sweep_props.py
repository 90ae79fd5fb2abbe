"""sim/sweep: the dense check of a joint-space move against an independent geometry.

A planar two-link arm of thin rods (pybullet, its own URDF written here) moves straight in joint
space between random configurations past a random wall (a box as thin as the YuMi's box walls
or thicker). The reference is computed here without pybullet: the rods as segments by planar
forward kinematics at 2,000 configurations along the move, each tested against the wall's
rectangle (the slab method, and a segment-to-rectangle distance). Where the rods' centre lines
pass through the wall shrunk by 3 mm, :func:`sweep.hits` must find a hit; where they keep more
than their half-width, the margin and 2 mm from it all the way, it must find none. Between the
two either answer is right. A check at the move's ends only (the waypoints) misses the first
kind: the sweep through a wall between two clear ends (a fixed example below, checked against
the same reference, so that the case is known to be exercised in every run and every worker).

Stand-ins: the world, the robot and the arm here are plain objects carrying what sweep reads
(bodies, links, limits) — one algorithm in a unit test, as the house rules allow.
"""

from __future__ import annotations

import math
from types import SimpleNamespace

import numpy as np
import pybullet
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pybullet_utils.bullet_client import BulletClient

from pmk_net.sim import sweep
from pmk_net.sim.robots import Arm

L1, L2, HALF, Z = 0.30, 0.25, 0.005, 0.1   # link lengths, the rods' half-width, the plane's height

URDF = f"""<?xml version="1.0"?>
<robot name="rods">
  <link name="base"><inertial><mass value="0"/><inertia ixx="0" ixy="0" ixz="0" iyy="0" iyz="0" izz="0"/></inertial></link>
  <link name="rod1">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin xyz="{L1 / 2} 0 0"/><geometry><box size="{L1} {2 * HALF} {2 * HALF}"/></geometry></collision>
  </link>
  <link name="rod2">
    <inertial><mass value="0.1"/><inertia ixx="1e-4" ixy="0" ixz="0" iyy="1e-4" iyz="0" izz="1e-4"/></inertial>
    <collision><origin xyz="{L2 / 2} 0 0"/><geometry><box size="{L2} {2 * HALF} {2 * HALF}"/></geometry></collision>
  </link>
  <link name="tip"><inertial><mass value="0.01"/><inertia ixx="1e-6" ixy="0" ixz="0" iyy="1e-6" iyz="0" izz="1e-6"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="base"/><child link="rod1"/><origin xyz="0 0 {Z}"/>
    <axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" effort="10" velocity="1"/></joint>
  <joint name="j2" type="revolute"><parent link="rod1"/><child link="rod2"/><origin xyz="{L1} 0 0"/>
    <axis xyz="0 0 1"/><limit lower="-3.1" upper="3.1" effort="10" velocity="1"/></joint>
  <joint name="tcp" type="fixed"><parent link="rod2"/><child link="tip"/><origin xyz="{L2} 0 0"/></joint>
</robot>
"""


@pytest.fixture(scope="module")
def rig(tmp_path_factory):
    path = tmp_path_factory.mktemp("rods") / "rods.urdf"
    path.write_text(URDF, encoding="utf-8")
    c = BulletClient(connection_mode=pybullet.DIRECT)
    body = c.loadURDF(str(path), [0, 0, 0], useFixedBase=True)
    shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=[0.5, 0.5, 0.5])
    wall = c.createMultiBody(0, shape, basePosition=[5, 5, 5])
    floor = c.createMultiBody(0, c.createCollisionShape(c.GEOM_BOX, halfExtents=[0.01, 0.01, 0.01]),
                              basePosition=[0, 0, -5])
    arm = Arm(name="arm", joints=[0, 1], tcp=2, fingers=[], finger_links=[], finger_open=[], finger_closed=[],
              home=[0.0, 0.0], payload=1.0, extra={"tip": 0.0})
    robot = SimpleNamespace(client=c, body=body, arms={"arm": arm}, id="rods",
                            kin=SimpleNamespace(limits={0: (-3.1, 3.1), 1: (-3.1, 3.1)}))
    world = SimpleNamespace(floor=floor, bodies={"wall": wall}, robots={})
    yield SimpleNamespace(c=c, body=body, wall=wall, arm=arm, robot=robot, world=world, tmp=path.parent)
    c.disconnect()


def _segments(q):
    """The rods' segments (a, b) at configurations ``q`` (shape (n, 2)): two arrays (n, 2, 2)."""
    q = np.atleast_2d(q)
    b = L1 * np.stack([np.cos(q[:, 0]), np.sin(q[:, 0])], axis=1)
    e = b + L2 * np.stack([np.cos(q[:, 0] + q[:, 1]), np.sin(q[:, 0] + q[:, 1])], axis=1)
    return np.stack([np.zeros_like(b), b], axis=1), np.stack([b, e], axis=1)


def _crosses(seg, lo, hi):
    """Whether each segment meets the rectangle [lo, hi] (the slab method)."""
    a, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    t0, t1 = np.zeros(len(a)), np.ones(len(a))
    for k in range(2):
        flat = np.abs(d[:, k]) < 1e-12
        with np.errstate(divide="ignore", invalid="ignore", over="ignore"):
            u, v = (lo[k] - a[:, k]) / d[:, k], (hi[k] - a[:, k]) / d[:, k]
        t0 = np.where(flat, np.where((lo[k] <= a[:, k]) & (a[:, k] <= hi[k]), t0, 2.0), np.maximum(t0, np.minimum(u, v)))
        t1 = np.where(flat, t1, np.minimum(t1, np.maximum(u, v)))
    return t0 <= t1


def _point_rect(p, lo, hi):
    return np.hypot(np.maximum.reduce([lo[0] - p[:, 0], np.zeros(len(p)), p[:, 0] - hi[0]]),
                    np.maximum.reduce([lo[1] - p[:, 1], np.zeros(len(p)), p[:, 1] - hi[1]]))


def _point_seg(c, seg):
    a, d = seg[:, 0], seg[:, 1] - seg[:, 0]
    t = np.clip(((c - a) * d).sum(axis=1) / np.maximum((d * d).sum(axis=1), 1e-12), 0, 1)
    return np.linalg.norm(c - (a + t[:, None] * d), axis=1)


def _gap(seg, lo, hi):
    """Each segment's distance to the rectangle (0 where it meets it)."""
    corners = [np.array([x, y]) for x in (lo[0], hi[0]) for y in (lo[1], hi[1])]
    far = np.minimum.reduce([_point_rect(seg[:, 0], lo, hi), _point_rect(seg[:, 1], lo, hi)]
                            + [_point_seg(c, seg) for c in corners])
    return np.where(_crosses(seg, lo, hi), 0.0, far)


def _reference(q0, q1, lo, hi, n=4000):
    """(the centre lines pass through the wall shrunk by 3 mm somewhere, the least gap to it),
    at ``n`` configurations along the move (under 1 mm apart at the tip for these moves)."""
    q = q0 + (q1 - q0) * np.linspace(0, 1, n + 1)[:, None]
    segs = _segments(q)
    deep = any(bool(_crosses(s, lo + 0.003, hi - 0.003).any()) for s in segs)
    return deep, float(min(_gap(s, lo, hi).min() for s in segs))


def _end_gap(q, lo, hi) -> float:
    return float(min(_gap(s, lo, hi)[0] for s in _segments(q)))


angle = st.floats(-3.0, 3.0)


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(q0=st.tuples(angle, angle), q1=st.tuples(angle, angle), cx=st.floats(-0.5, 0.5), cy=st.floats(-0.5, 0.5),
       thin=st.floats(0.008, 0.03), long=st.floats(0.05, 0.3), across=st.booleans())
def test_the_dense_check_finds_every_sweep_through_a_wall_and_no_hit_where_it_keeps_clear(
        rig, q0, q1, cx, cy, thin, long, across):
    q0, q1 = np.array(q0), np.array(q1)
    half = np.array([thin / 2, long / 2]) if across else np.array([long / 2, thin / 2])
    lo, hi = np.array([cx, cy]) - half, np.array([cx, cy]) + half
    assume(np.hypot(cx, cy) > 0.06)  # not on the first joint's axis
    c = rig.c
    c.removeBody(rig.wall)
    shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=[half[0], half[1], 0.05])
    rig.wall = c.createMultiBody(0, shape, basePosition=[cx, cy, Z])
    rig.world.bodies["wall"] = rig.wall
    for j, v in zip(rig.arm.joints, q0):
        c.resetJointState(rig.body, j, float(v))
    start_gap = _end_gap(q0, lo, hi)
    assume(start_gap > HALF + sweep.MARGIN + 0.002)   # it starts clear: a contact there is allowed
    deep, least = _reference(q0, q1, lo, hi)
    found = sweep.hits(rig.world, rig.robot, rig.arm, [tuple(q0), tuple(q1)])
    if deep:
        assert found, f"the rods sweep through the wall {lo.round(3)}..{hi.round(3)} and the dense check saw nothing"
    elif least > HALF + sweep.MARGIN + 0.002:
        assert not found, f"no part comes within {least:.4f} m of the wall, yet: {found}"
    # where it is left standing: the same geometry for the next example
    for j, v in zip(rig.arm.joints, q0):
        c.resetJointState(rig.body, j, float(v))


def _place_wall(rig, lo, hi):
    c = rig.c
    c.removeBody(rig.wall)
    half = (np.asarray(hi) - np.asarray(lo)) / 2
    shape = c.createCollisionShape(c.GEOM_BOX, halfExtents=[half[0], half[1], 0.05])
    rig.wall = c.createMultiBody(0, shape, basePosition=[*((np.asarray(lo) + np.asarray(hi)) / 2), Z])
    rig.world.bodies["wall"] = rig.wall


def test_a_sweep_through_a_wall_between_two_clear_ends_is_found_and_the_ends_alone_pass_it(rig):
    """The straight arm swung from -0.6 to +0.6 rad past a 1 cm wall across its way at 0.35-0.45 m
    out: the reference has the rods through the wall and both ends clear of it; the dense check
    finds the hit, each end checked alone finds none (what a waypoint check would pass). Its
    own example: the property's random moves may or may not draw one in a given worker."""
    lo, hi = np.array([0.35, -0.005]), np.array([0.45, 0.005])
    q0, q1 = np.array([-0.6, 0.0]), np.array([0.6, 0.0])
    deep, _ = _reference(q0, q1, lo, hi)
    clear = HALF + sweep.MARGIN + 0.002
    assert deep and _end_gap(q0, lo, hi) > clear and _end_gap(q1, lo, hi) > clear
    _place_wall(rig, lo, hi)
    for j, v in zip(rig.arm.joints, q0):
        rig.c.resetJointState(rig.body, j, float(v))
    found = sweep.hits(rig.world, rig.robot, rig.arm, [tuple(q0), tuple(q1)])
    assert any(h.what == "wall" for h in found), found
    for end in (q0, q1):
        assert not sweep.configs_hit(rig.world, rig.robot, rig.arm, tuple(end)), end

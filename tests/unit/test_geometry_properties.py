"""Hypothesis properties of pmk_net.geometry."""

import math

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from pmk_net.geometry import (
    apply, invert, look_at, matrix_to_quat, quat_to_matrix, rotation_angle, transform,
)

floats = st.floats(-5, 5, allow_nan=False)
vec = st.tuples(floats, floats, floats)
quat = st.tuples(*[st.floats(-1, 1, allow_nan=False)] * 4).filter(
    lambda q: sum(v * v for v in q) > 1e-3)


@settings(max_examples=200, deadline=None)
@given(q=quat, t=vec, p=vec)
def test_invert_undoes_apply(q, t, p):
    T = transform(quat_to_matrix(q), t)
    assert np.allclose(apply(invert(T), apply(T, p)), p, atol=1e-9)


@settings(max_examples=200, deadline=None)
@given(q=quat)
def test_quaternion_matrix_round_trip(q):
    R = quat_to_matrix(q)
    assert rotation_angle(R, quat_to_matrix(matrix_to_quat(R))) < 1e-6


@settings(max_examples=200, deadline=None)
@given(eye=vec, target=vec)
def test_look_at_sees_target_on_axis(eye, target):
    e, g = np.array(eye), np.array(target)
    d = g - e
    if np.linalg.norm(d) < 1e-3 or np.linalg.norm(np.cross(d / np.linalg.norm(d), [0, 0, 1])) < 1e-3:
        return
    p = apply(invert(look_at(e, g)), g)
    assert math.hypot(p[0], p[1]) < 1e-9 * max(1, p[2]) + 1e-9 and p[2] > 0

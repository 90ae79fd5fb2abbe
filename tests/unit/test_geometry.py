"""pmk_net.geometry: transforms, intrinsics, frames and boxes, checked against direct maths."""

import itertools
import math

import numpy as np
import pytest

from pmk_net.errors import GeometryError
from pmk_net.geometry import (
    Frame, Intrinsics, apply, box_aabb, check_transform, cylinder_aabb, invert, look_at,
    matrix_to_quat, pose_to_transform, quat_to_matrix, rotation_angle, rotation_z, transform,
    yaw_of,
)

CAM = "https://w3id.org/pmk-net/world/t/cam"


def _frame(**kw):
    args = dict(rgb=np.zeros((4, 6, 3), np.uint8), K=np.eye(3), camera2world=np.eye(4),
                camera=CAM, time_ns=5)
    args.update(kw)
    return Frame(**args)


def test_invert_composes_to_identity():
    T = transform(rotation_z(0.7), [0.3, -1.2, 2.0])
    assert np.allclose(invert(T) @ T, np.eye(4))
    assert np.allclose(T @ invert(T), np.eye(4))


def test_apply_one_and_many_points():
    T = transform(rotation_z(math.pi / 2), [1.0, 0.0, 0.0])
    assert np.allclose(apply(T, [1, 0, 0]), [1, 1, 0])
    assert np.allclose(apply(T, [[1, 0, 0], [0, 1, 0]]), [[1, 1, 0], [0, 0, 0]])


@pytest.mark.parametrize("bad, msg", [
    (np.eye(3), r"expected shape \(4, 4\), got \(3, 3\)"),
    (np.diag([1, 1, -1, 1.0]), "rotation"),
    (np.vstack([np.eye(4)[:3], [0, 0, 1, 1]]), "last row"),
    (np.full((4, 4), np.nan), "finite"),
])
def test_check_transform_rejects_with_reason(bad, msg):
    with pytest.raises(GeometryError, match=msg):
        check_transform("camera2world", bad)


def test_quaternion_round_trip_and_pybullet_order():
    rng = np.random.default_rng(3)
    for _ in range(50):
        q = rng.normal(size=4)
        q /= np.linalg.norm(q)
        R = quat_to_matrix(q)
        assert np.allclose(R.T @ R, np.eye(3), atol=1e-12)
        q2 = matrix_to_quat(R)
        assert np.allclose(q2, q if q[3] >= 0 else -q, atol=1e-9)
    # pybullet order is (x, y, z, w): a half turn about z
    assert np.allclose(quat_to_matrix([0, 0, 1, 0]), rotation_z(math.pi))
    with pytest.raises(GeometryError, match="non-zero"):
        quat_to_matrix([0, 0, 0, 0])


def test_yaw_and_rotation_angle():
    for yaw in np.linspace(-3.1, 3.1, 13):
        assert yaw_of(rotation_z(yaw)) == pytest.approx(yaw)
    assert rotation_angle(rotation_z(0.2), rotation_z(-0.3)) == pytest.approx(0.5)


def test_look_at_points_the_optical_axis_at_the_target():
    eye, target = np.array([0.4, -0.8, 1.1]), np.array([0.1, 0.2, 0.0])
    T = look_at(eye, target)
    z = (target - eye) / np.linalg.norm(target - eye)
    assert np.allclose(T[:3, 2], z)
    assert np.allclose(T[:3, 3], eye)
    # the target is on the optical axis, in front of the camera
    p = apply(invert(T), target)
    assert np.allclose(p[:2], 0, atol=1e-12) and p[2] > 0
    # image "down" (+y) points to lower world z
    assert T[2, 1] < 0
    with pytest.raises(GeometryError, match="parallel"):
        look_at([0, 0, 1], [0, 0, 0])


def test_intrinsics_project_matches_pinhole_formula():
    K = Intrinsics(fx=500, fy=400, cx=320, cy=240, width=640, height=480)
    uv = K.project([[0.1, -0.2, 2.0]])
    assert np.allclose(uv, [[320 + 500 * 0.05, 240 - 400 * 0.1]])
    with pytest.raises(GeometryError, match="in front"):
        K.project([[0, 0, -1.0]])
    with pytest.raises(GeometryError, match="positive focal"):
        Intrinsics(fx=0, fy=1, cx=0, cy=0, width=1, height=1)


def test_frame_validates_loudly():
    f = _frame()
    assert (f.width, f.height) == (6, 4)
    assert np.allclose(f.world2camera, np.eye(4))
    with pytest.raises(GeometryError, match="uint8"):
        _frame(rgb=np.zeros((4, 6, 3), np.float32))
    with pytest.raises(GeometryError, match=r"expected shape \(N, N, 3\), got \(4, 6\)"):
        _frame(rgb=np.zeros((4, 6), np.uint8))
    with pytest.raises(GeometryError, match=r"frame K: expected shape \(3, 3\)"):
        _frame(K=np.eye(4))
    with pytest.raises(GeometryError, match="camera2world"):
        _frame(camera2world=np.eye(3))
    with pytest.raises(GeometryError, match="depth"):
        _frame(depth=np.zeros((3, 3)))
    with pytest.raises(GeometryError, match="does not match"):
        _frame(width=7)
    with pytest.raises(GeometryError, match="IRI"):
        _frame(camera="")
    with pytest.raises(GeometryError, match="time_ns"):
        _frame(time_ns=-1)


def test_box_aabb_contains_exactly_the_rotated_corners():
    rng = np.random.default_rng(7)
    for _ in range(30):
        p, yaw = rng.uniform(-1, 1, 3), rng.uniform(-math.pi, math.pi)
        w, d, h = rng.uniform(0.01, 0.5, 3)
        corners = [p + rotation_z(yaw) @ np.array([sx * w / 2, sy * d / 2, z])
                   for sx, sy, z in itertools.product((-1, 1), (-1, 1), (0, h))]
        lo, hi = box_aabb(p, yaw, w, d, h)
        assert np.allclose(lo, np.min(corners, axis=0))
        assert np.allclose(hi, np.max(corners, axis=0))


def test_cylinder_aabb_is_yaw_free():
    lo, hi = cylinder_aabb([1.0, 2.0, 0.5], 0.08, 0.2)
    assert np.allclose(lo, [0.96, 1.96, 0.5]) and np.allclose(hi, [1.04, 2.04, 0.7])


def test_pose_to_transform_uses_position_and_quaternion():
    T = pose_to_transform([1, 2, 3], [0, 0, math.sin(0.3), math.cos(0.3)])
    assert np.allclose(T[:3, :3], rotation_z(0.6)) and np.allclose(T[:3, 3], [1, 2, 3])

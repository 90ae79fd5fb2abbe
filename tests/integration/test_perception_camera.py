"""The pybullet camera model: view and projection matrices against pybullet's own, and the
intrinsics (with each renderer's principal point) against where rendered corners really land."""

from __future__ import annotations

import numpy as np
import pybullet
import pytest
from pybullet_utils.bullet_client import BulletClient

from pmk_net.errors import SimulationError
from pmk_net.geometry import invert, look_at, rotation_z, transform
from pmk_net.perception import TagDetector
from pmk_net.perception.detect import reprojection
from pmk_net.sim.camera import (
    enable_egl, gl_projection_matrix, gl_view_matrix, intrinsics_from_projection, render,
)
from pmk_net.sim.tags import TAG_LIFT, tag_file, tag_visual, tagged_body


def test_view_matrix_matches_pybullets_look_at():
    eye, target = [0.4, -0.7, 1.3], [0.05, 0.1, 0.7]
    ours = np.array(gl_view_matrix(look_at(eye, target)))
    theirs = np.array(pybullet.computeViewMatrix(eye, target, [0, 0, 1]))
    assert np.allclose(ours, theirs, atol=1e-6)


def test_projection_matrix_matches_pybullet():
    ours = gl_projection_matrix(45.0, 640, 480, 0.1, 3.0)
    theirs = pybullet.computeProjectionMatrixFOV(45.0, 640 / 480, 0.1, 3.0)
    assert np.allclose(ours, theirs, atol=1e-6)


def test_intrinsics_follow_the_gl_projection():
    P = np.array(gl_projection_matrix(60.0, 320, 240, 0.1, 3.0)).reshape(4, 4, order="F")
    K = intrinsics_from_projection(P.flatten(order="F"), 320, 240, "egl")
    p = np.array([0.05, -0.03, 0.8])  # an OpenCV camera-frame point
    clip = P @ np.array([p[0], -p[1], -p[2], 1.0])  # GL camera frame: y up, looking down -z
    ndc = clip[:2] / clip[3]
    # GL: pixel edges at 0..W; OpenCV: pixel centres at integers
    u, v = (ndc[0] + 1) / 2 * 320 - 0.5, (1 - ndc[1]) / 2 * 240 - 0.5
    assert np.allclose(K.project([p])[0], [u, v], atol=1e-9)


def test_bad_camera_settings_raise():
    c = BulletClient(pybullet.DIRECT)
    try:
        with pytest.raises(SimulationError, match="enable_egl"):
            render(c, np.eye(4), width=8, height=8, fov_y_deg=45, camera="urn:c", renderer="egl")
        with pytest.raises(SimulationError, match="unknown renderer"):
            render(c, np.eye(4), width=8, height=8, fov_y_deg=45, camera="urn:c",
                   renderer="vulkan")
        with pytest.raises(SimulationError, match="supersample"):
            render(c, np.eye(4), width=8, height=8, fov_y_deg=45, camera="urn:c", supersample=9)
        with pytest.raises(SimulationError, match="fov"):
            gl_projection_matrix(0, 8, 8, 0.1, 1)
        with pytest.raises(SimulationError, match="no tag asset"):
            tag_file(999)
        with pytest.raises(SimulationError, match="positive size"):
            tag_visual(c, 3, 0.0)
        tagged_body(c, shape="box", size=(0.1, 0.1, 0.1), position=(0, 0, 0), yaw=0.0,
                    tag_id=3, tag_size=0.05)
        with pytest.raises(SimulationError, match="before any body"):
            enable_egl(c)
    finally:
        c.disconnect()
    c = BulletClient(pybullet.DIRECT)
    try:
        enable_egl(c)
        with pytest.raises(SimulationError, match="at most 1024x768"):
            render(c, np.eye(4), width=1280, height=960, fov_y_deg=45, camera="urn:c",
                   renderer="egl")
    finally:
        c.disconnect()


@pytest.mark.slow
@pytest.mark.parametrize("renderer", ["tiny", "egl"])
@pytest.mark.parametrize("size", [(320, 240), (640, 480)])
def test_rendered_corners_land_where_the_intrinsics_project_them(renderer, size):
    """Nine tags at random yaws seen from four places: the detected corners agree with the
    projection of the true corners through K to a small fraction of a pixel on average
    (a principal point off by half a pixel would show as a 0.5 px mean)."""
    c = BulletClient(pybullet.DIRECT)
    try:
        if renderer == "egl":
            enable_egl(c)
        rng = np.random.default_rng(1)
        truth = {}
        for tid in range(9):
            pos, yaw = [(tid % 3 - 1) * 0.12, (tid // 3 - 1) * 0.12, 0.0], rng.uniform(-3, 3)
            tagged_body(c, shape="box", size=(0.08, 0.08, 0.05), position=pos, yaw=yaw,
                        tag_id=tid, tag_size=0.05, rgba=(0.8, 0.7, 0.1, 1))
            truth[tid] = transform(rotation_z(yaw), np.add(pos, [0, 0, 0.05 + TAG_LIFT]))
        diffs = []
        for k in range(4):
            cam = look_at([0.05 * k, -0.3 + 0.05 * k, 0.5], [0.0, 0.0, 0.05])
            frame = render(c, cam, width=size[0], height=size[1], fov_y_deg=45, camera="urn:c",
                           renderer=renderer, near=0.1)
            for det in TagDetector().detect(frame.rgb):
                proj = reprojection(invert(frame.camera2world) @ truth[det.tag_id], frame.K, 0.05)
                diffs.append(det.corners - proj)
        d = np.concatenate(diffs)
        assert len(d) >= 4 * 9 * 3  # most tags seen in most views
        assert np.all(np.abs(d.mean(axis=0)) < 0.12), d.mean(axis=0)
        assert np.median(np.abs(d)) < 0.3
    finally:
        c.disconnect()

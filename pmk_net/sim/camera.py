"""Render a pybullet camera into a :class:`pmk_net.geometry.Frame`.

A camera is given by its OpenCV pose ``camera2world`` (x right, y down, z forward), a vertical
field of view and an image size. The GL view matrix is ``diag(1, -1, -1, 1) @ world2camera``
(GL cameras look down -z with y up), and the intrinsics come from the projection matrix with
each renderer's measured principal point (../shared/NOTES.md): TinyRenderer (W/2, H/2 - 1),
EGL (W/2 - 0.5, H/2 - 0.5). EGL must be enabled with :func:`enable_egl` before any body is
loaded.

``client`` is a ``pybullet_utils.bullet_client.BulletClient`` or a physics client id (int).
"""

from __future__ import annotations

import functools
import math
import pkgutil
import time
import weakref
from typing import Any, Literal

import numpy as np
import pybullet

from pmk_net.errors import SimulationError
from pmk_net.geometry import Frame, Intrinsics, check_transform, invert, pose_to_transform

__all__ = ["RENDERERS", "EGL_MAX_SIZE", "bullet", "enable_egl", "egl_enabled", "gl_view_matrix",
           "gl_projection_matrix", "intrinsics_from_projection", "render",
           "link_camera2world"]

Renderer = Literal["tiny", "egl"]
RENDERERS: tuple[str, ...] = ("tiny", "egl")
#: principal point offsets from (W/2, H/2), measured per renderer
_PRINCIPAL_OFFSET = {"tiny": (0.0, -1.0), "egl": (-0.5, -0.5)}
_GL_FLIP = np.diag([1.0, -1.0, -1.0, 1.0])
_egl_plugins: dict[int, tuple[int, Any]] = {}
#: the EGL plugin's largest frame; bigger ones silently fall back to TinyRenderer (measured)
EGL_MAX_SIZE = (1024, 768)


class _ById:
    """The pybullet module with ``physicsClientId`` bound, so both client kinds look alike."""

    def __init__(self, cid: int) -> None:
        self._cid = cid

    def __getattr__(self, name: str) -> Any:
        fn = getattr(pybullet, name)
        return functools.partial(fn, physicsClientId=self._cid) if callable(fn) else fn


def bullet(client: Any) -> Any:
    """An object whose methods are pybullet's, bound to ``client``."""
    if isinstance(client, int):
        return _ById(client)
    if hasattr(client, "getCameraImage"):
        return client
    raise SimulationError(f"expected a BulletClient or a physics client id, got "
                          f"{type(client).__name__}")


def _client_id(client: Any) -> int:
    return client if isinstance(client, int) else int(getattr(client, "_client"))


def enable_egl(client: Any) -> int:
    """Load the EGL renderer plugin into ``client`` (before any body: NOTES.md); its id.

    Raises SimulationError when the plugin is missing or does not start.
    """
    api = bullet(client)
    if api.getNumBodies() > 0 and not egl_enabled(client):
        raise SimulationError("EGL must be enabled before any body is loaded "
                              f"(this client already holds {api.getNumBodies()})")
    loader = pkgutil.get_loader("eglRenderer")
    if loader is None:
        raise SimulationError("pybullet's eglRenderer plugin is not installed")
    # loading is idempotent per client; never skip it on a remembered id: pybullet reuses the
    # ids of disconnected clients, and a client without the plugin silently renders with
    # TinyRenderer (measured: corners then sit half a pixel off the EGL principal point)
    plugin = api.loadPlugin(loader.get_filename(), "_eglRendererPlugin")
    if plugin < 0:
        raise SimulationError("pybullet's EGL renderer plugin failed to load")
    ref = None if isinstance(client, int) else weakref.ref(client)
    _egl_plugins[_client_id(client)] = (plugin, ref)
    return plugin


def egl_enabled(client: Any) -> bool:
    entry = _egl_plugins.get(_client_id(client))
    if entry is None:
        return False
    ref = entry[1]
    return ref is None or ref() is client


def gl_view_matrix(camera2world: np.ndarray) -> list[float]:
    """pybullet's view matrix (16 floats, column-major) for an OpenCV camera pose.

    >>> from pmk_net.geometry import look_at
    >>> v = gl_view_matrix(look_at([0, 0, 1], [0, 0, 0], up=[0, 1, 0]))
    >>> [round(x, 6) + 0.0 for x in v[12:]]
    [0.0, 0.0, -1.0, 1.0]
    """
    view = _GL_FLIP @ invert(check_transform("camera2world", camera2world))
    return view.flatten(order="F").tolist()


def gl_projection_matrix(fov_y_deg: float, width: int, height: int, near: float,
                         far: float) -> list[float]:
    """A symmetric perspective projection (16 floats, column-major), as pybullet builds it."""
    if not (0 < fov_y_deg < 180 and 0 < near < far and width > 0 and height > 0):
        raise SimulationError(f"camera: expected 0 < fov < 180, 0 < near < far and a positive "
                              f"size, got fov {fov_y_deg}, near {near}, far {far}, "
                              f"{width}x{height}")
    f = 1.0 / math.tan(math.radians(fov_y_deg) / 2.0)
    P = np.zeros((4, 4))
    P[0, 0], P[1, 1] = f * height / width, f
    P[2, 2], P[2, 3] = (far + near) / (near - far), 2.0 * far * near / (near - far)
    P[3, 2] = -1.0
    return P.flatten(order="F").tolist()


def intrinsics_from_projection(projection: list[float], width: int, height: int,
                               renderer: str) -> Intrinsics:
    """Pinhole intrinsics (pixels, OpenCV convention) of a GL projection for ``renderer``.

    >>> K = intrinsics_from_projection(gl_projection_matrix(90, 64, 48, 0.1, 10), 64, 48, "egl")
    >>> [round(v, 6) for v in (K.fx, K.fy, K.cx, K.cy)]
    [24.0, 24.0, 31.5, 23.5]
    """
    if renderer not in _PRINCIPAL_OFFSET:
        raise SimulationError(f"unknown renderer {renderer!r} (expected one of {RENDERERS})")
    P = np.asarray(projection, dtype=float).reshape(4, 4, order="F")
    dx, dy = _PRINCIPAL_OFFSET[renderer]
    return Intrinsics(fx=P[0, 0] * width / 2.0, fy=P[1, 1] * height / 2.0,
                      cx=(1.0 - P[0, 2]) * width / 2.0 + dx,
                      cy=(1.0 + P[1, 2]) * height / 2.0 + dy, width=width, height=height)


def render(client: Any, camera2world: np.ndarray, *, width: int, height: int, fov_y_deg: float,
           camera: str, near: float = 0.02, far: float = 5.0, renderer: Renderer = "tiny",
           with_depth: bool = False, time_ns: int | None = None, supersample: int = 1) -> Frame:
    """Render the camera at ``camera2world`` and return the frame (its K, pose and time).

    ``supersample`` > 1 renders that many times larger and averages pixel blocks down, as a
    real sensor integrates light over each pixel: neither renderer anti-aliases, so without it
    an edge parallel to the image axes snaps to whole pixels (up to 0.5 px of corner error).
    """
    if not isinstance(supersample, int) or not 1 <= supersample <= 4:
        raise SimulationError(f"supersample: expected an int from 1 to 4, got {supersample!r}")
    if supersample > 1:
        big = render(client, camera2world, width=width * supersample,
                     height=height * supersample, fov_y_deg=fov_y_deg, camera=camera, near=near,
                     far=far, renderer=renderer, with_depth=with_depth, time_ns=time_ns)
        return _downsample(big, supersample)
    if renderer == "egl" and not egl_enabled(client):
        raise SimulationError("renderer 'egl' asked for, but enable_egl(client) was not "
                              "called before the bodies were loaded")
    if renderer not in _PRINCIPAL_OFFSET:
        raise SimulationError(f"unknown renderer {renderer!r} (expected one of {RENDERERS})")
    if renderer == "egl" and (width > EGL_MAX_SIZE[0] or height > EGL_MAX_SIZE[1]):
        raise SimulationError(f"EGL renders at most {EGL_MAX_SIZE[0]}x{EGL_MAX_SIZE[1]}, asked "
                              f"for {width}x{height} (beyond that pybullet silently falls back "
                              f"to TinyRenderer)")
    stamp = time.time_ns() if time_ns is None else time_ns
    proj = gl_projection_matrix(fov_y_deg, width, height, near, far)
    flags = 0 if with_depth else pybullet.ER_NO_SEGMENTATION_MASK
    _, _, rgba, depth, _ = bullet(client).getCameraImage(
        width, height, viewMatrix=gl_view_matrix(camera2world), projectionMatrix=proj,
        renderer=pybullet.ER_TINY_RENDERER if renderer == "tiny"
        else pybullet.ER_BULLET_HARDWARE_OPENGL, flags=flags)
    rgb = np.ascontiguousarray(np.asarray(rgba, dtype=np.uint8).reshape(height, width, 4)[:, :, :3])
    metres = None
    if with_depth:
        d = np.asarray(depth, dtype=np.float32).reshape(height, width)
        metres = (far * near / (far - (far - near) * d)).astype(np.float32)
    K = intrinsics_from_projection(proj, width, height, renderer).K
    return Frame(rgb=rgb, depth=metres, K=K, camera2world=camera2world, camera=camera,
                 time_ns=stamp)


def _downsample(big: Frame, s: int) -> Frame:
    """Average s x s pixel blocks; small pixel u covers big pixels s*u .. s*u + s - 1."""
    h, w = big.height // s, big.width // s
    blocks = big.rgb.reshape(h, s, w, s, 3).astype(np.float32).mean(axis=(1, 3))
    K = big.K.copy()
    K[0, 0], K[1, 1] = K[0, 0] / s, K[1, 1] / s
    K[0, 2], K[1, 2] = (K[0, 2] - (s - 1) / 2) / s, (K[1, 2] - (s - 1) / 2) / s
    depth = None if big.depth is None else big.depth.reshape(h, s, w, s).mean(axis=(1, 3))
    return Frame(rgb=np.round(blocks).astype(np.uint8), depth=depth, K=K,
                 camera2world=big.camera2world, camera=big.camera, time_ns=big.time_ns)


def link_camera2world(client: Any, body: int, link: int,
                      camera2link: np.ndarray) -> np.ndarray:
    """The pose of a camera mounted on a robot link, from the robot's joint state
    (proprioception: the link's forward kinematics, not an object's ground truth)."""
    api = bullet(client)
    if link < 0:
        pos, orn = api.getBasePositionAndOrientation(body)
    else:
        state = api.getLinkState(body, link, computeForwardKinematics=True)
        pos, orn = state[4], state[5]
    return pose_to_transform(pos, orn) @ check_transform("camera2link", camera2link)

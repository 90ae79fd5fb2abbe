"""Rigid transforms, camera intrinsics and the camera ``Frame`` shared by sim and perception.

Pure numpy. Transforms are 4x4 homogeneous matrices named ``a2b`` when they map coordinates
in frame ``a`` to frame ``b`` (``camera2world @ p_camera == p_world``). Camera frames follow
OpenCV: x right, y down, z forward along the optical axis. Every function validates its
inputs loudly, naming what it expected.

>>> T = transform(rotation_z(np.pi / 2), [1.0, 0.0, 0.0])
>>> apply(T, [1.0, 0.0, 0.0]).round(6).tolist()
[1.0, 1.0, 0.0]
>>> bool(np.allclose(invert(T) @ T, np.eye(4)))
True
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Sequence

import numpy as np

from pmk_net.errors import GeometryError

__all__ = [
    "check_array", "check_transform", "transform", "invert", "apply", "rotation_z",
    "yaw_of", "rotation_angle", "quat_to_matrix", "quat_to_matrix_unchecked", "matrix_to_quat",
    "pose_to_transform",
    "look_at", "Intrinsics", "Frame", "box_aabb", "cylinder_aabb", "tag_mount",
]

ArrayLike = Sequence[float] | np.ndarray


def check_array(name: str, value: object, shape: tuple[int | None, ...],
                dtype: type | None = None) -> np.ndarray:
    """Return ``value`` as an array of ``shape`` (None: any size), else raise GeometryError.

    >>> check_array("t", [1, 2, 3], (3,)).shape
    (3,)
    >>> check_array("t", [1, 2], (3,))
    Traceback (most recent call last):
    ...
    pmk_net.errors.GeometryError: t: expected shape (3,), got (2,)
    """
    try:
        arr = np.asarray(value, dtype=dtype if dtype is not None else float)
    except (TypeError, ValueError) as exc:
        raise GeometryError(f"{name}: expected a numeric array of shape {shape}, got "
                            f"{type(value).__name__} ({exc})") from None
    if arr.ndim != len(shape) or any(s is not None and s != a for s, a in zip(shape, arr.shape)):
        shown = tuple("N" if s is None else s for s in shape)
        raise GeometryError(f"{name}: expected shape {shown}, got {arr.shape}".replace("'", ""))
    if dtype is None and not np.all(np.isfinite(arr)):
        raise GeometryError(f"{name}: expected finite numbers, got {arr.tolist()}")
    return arr


def check_transform(name: str, value: object) -> np.ndarray:
    """Return ``value`` as a 4x4 rigid transform, else raise GeometryError.

    >>> check_transform("camera2world", np.eye(4)).shape
    (4, 4)
    """
    T = check_array(name, value, (4, 4))
    R = T[:3, :3]
    if not np.allclose(T[3], [0, 0, 0, 1], atol=1e-9):
        raise GeometryError(f"{name}: expected last row [0, 0, 0, 1], got {T[3].tolist()}")
    if not np.allclose(R.T @ R, np.eye(3), atol=1e-5) or np.linalg.det(R) < 0:
        raise GeometryError(f"{name}: expected a rotation (orthonormal, det +1) in the upper "
                            f"3x3 block, got det {np.linalg.det(R):.6g}")
    return T


def transform(R: ArrayLike, t: ArrayLike) -> np.ndarray:
    """The 4x4 transform with rotation ``R`` (3x3) and translation ``t`` (3).

    >>> transform(np.eye(3), [1, 2, 3])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    T = np.eye(4)
    T[:3, :3] = check_array("R", R, (3, 3))
    T[:3, 3] = check_array("t", t, (3,))
    return T


def invert(T: ArrayLike) -> np.ndarray:
    """The inverse of a rigid transform (``world2camera = invert(camera2world)``).

    >>> invert(transform(np.eye(3), [1, 0, 0]))[:3, 3].tolist()
    [-1.0, 0.0, 0.0]
    """
    T = check_transform("T", T)
    R, t = T[:3, :3], T[:3, 3]
    return transform(R.T, -R.T @ t)


def apply(T: ArrayLike, points: ArrayLike) -> np.ndarray:
    """Map one point (3,) or many (N, 3) through transform ``T``.

    >>> apply(np.eye(4), [[1, 2, 3]]).tolist()
    [[1.0, 2.0, 3.0]]
    """
    T = check_transform("T", T)
    pts = np.asarray(points, dtype=float)
    if pts.shape == (3,):
        return T[:3, :3] @ pts + T[:3, 3]
    pts = check_array("points", pts, (None, 3))
    return pts @ T[:3, :3].T + T[:3, 3]


def rotation_z(yaw: float) -> np.ndarray:
    """The rotation by ``yaw`` radians about z.

    >>> rotation_z(0.0).tolist() == np.eye(3).tolist()
    True
    """
    c, s = math.cos(yaw), math.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])


def yaw_of(R: ArrayLike) -> float:
    """The heading of a rotation's x axis in the world xy plane, in (-pi, pi].

    >>> round(yaw_of(rotation_z(0.5)), 9)
    0.5
    """
    R = check_array("R", R, (3, 3))
    return math.atan2(R[1, 0], R[0, 0])


def tag_mount(normal: ArrayLike) -> np.ndarray:
    """The rotation of a tag stuck on a face with outward ``normal`` (object frame): its z is
    the normal; on a side face its y points up (the tag reads upright from in front) and its
    x is ``up x normal``; on a top or bottom face its x runs along the object's x.

    >>> tag_mount([0, 0, 1]).tolist() == np.eye(3).tolist()
    True
    >>> tag_mount([0, -1, 0]).round(6).tolist()  # the front face: x along x, y up
    [[1.0, 0.0, 0.0], [0.0, 0.0, -1.0], [0.0, 1.0, 0.0]]
    """
    n = check_array("normal", normal, (3,))
    length = float(np.linalg.norm(n))
    if not length > 1e-9:
        raise GeometryError(f"normal: expected a non-zero vector, got {n.tolist()}")
    z = n / length
    if abs(z[2]) > 0.9:  # a top or bottom face: x along the object's x
        x = np.array([1.0, 0.0, 0.0]) - z[0] * z
    else:
        x = np.cross([0.0, 0.0, 1.0], z)
    x /= np.linalg.norm(x)
    R = np.column_stack([x, np.cross(z, x), z])
    return R + 0.0  # no -0.0 entries


def rotation_angle(Ra: ArrayLike, Rb: ArrayLike) -> float:
    """The angle, in radians, of the rotation taking ``Ra`` to ``Rb``.

    >>> round(rotation_angle(rotation_z(0.1), rotation_z(0.4)), 9)
    0.3
    """
    Ra, Rb = check_array("Ra", Ra, (3, 3)), check_array("Rb", Rb, (3, 3))
    c = (np.trace(Ra.T @ Rb) - 1.0) / 2.0
    return math.acos(max(-1.0, min(1.0, c)))


def quat_to_matrix(q: ArrayLike) -> np.ndarray:
    """The rotation of a unit quaternion given as (x, y, z, w), pybullet's order.

    >>> np.allclose(quat_to_matrix([0, 0, math.sin(0.25), math.cos(0.25)]), rotation_z(0.5))
    True
    """
    x, y, z, w = check_array("quaternion", q, (4,))
    if math.sqrt(x * x + y * y + z * z + w * w) < 1e-12:
        raise GeometryError("quaternion: expected a non-zero (x, y, z, w), got zeros")
    return quat_to_matrix_unchecked((x, y, z, w))


def quat_to_matrix_unchecked(q: Sequence[float]) -> np.ndarray:
    """:func:`quat_to_matrix` without its argument checks: for quaternions that a simulator or
    a solver made, known to be four finite numbers, not zero (the checks were a fifth of an IK
    solve). The same arithmetic, so the same bits."""
    x, y, z, w = q
    n = math.sqrt(x * x + y * y + z * z + w * w)
    x, y, z, w = x / n, y / n, z / n, w / n
    return np.array([
        [1 - 2 * (y * y + z * z), 2 * (x * y - z * w), 2 * (x * z + y * w)],
        [2 * (x * y + z * w), 1 - 2 * (x * x + z * z), 2 * (y * z - x * w)],
        [2 * (x * z - y * w), 2 * (y * z + x * w), 1 - 2 * (x * x + y * y)],
    ])


def matrix_to_quat(R: ArrayLike) -> np.ndarray:
    """The unit quaternion (x, y, z, w) of a rotation matrix, with w >= 0.

    >>> matrix_to_quat(np.eye(3)).tolist()
    [0.0, 0.0, 0.0, 1.0]
    """
    R = check_array("R", R, (3, 3))
    # Shepperd's method: pick the largest diagonal term so the square root stays well away from 0
    tr = np.trace(R)
    cands = [tr, R[0, 0], R[1, 1], R[2, 2]]
    i = int(np.argmax(cands))
    if i == 0:
        s = 2.0 * math.sqrt(1.0 + tr)
        q = [(R[2, 1] - R[1, 2]) / s, (R[0, 2] - R[2, 0]) / s, (R[1, 0] - R[0, 1]) / s, s / 4]
    elif i == 1:
        s = 2.0 * math.sqrt(1.0 + R[0, 0] - R[1, 1] - R[2, 2])
        q = [s / 4, (R[0, 1] + R[1, 0]) / s, (R[0, 2] + R[2, 0]) / s, (R[2, 1] - R[1, 2]) / s]
    elif i == 2:
        s = 2.0 * math.sqrt(1.0 + R[1, 1] - R[0, 0] - R[2, 2])
        q = [(R[0, 1] + R[1, 0]) / s, s / 4, (R[1, 2] + R[2, 1]) / s, (R[0, 2] - R[2, 0]) / s]
    else:
        s = 2.0 * math.sqrt(1.0 + R[2, 2] - R[0, 0] - R[1, 1])
        q = [(R[0, 2] + R[2, 0]) / s, (R[1, 2] + R[2, 1]) / s, s / 4, (R[1, 0] - R[0, 1]) / s]
    q = np.array(q)
    q /= np.linalg.norm(q)
    return -q if q[3] < 0 else q


def pose_to_transform(position: ArrayLike, quaternion: ArrayLike) -> np.ndarray:
    """The 4x4 transform of a pybullet pose (position, quaternion x y z w).

    >>> pose_to_transform([1, 2, 3], [0, 0, 0, 1])[:3, 3].tolist()
    [1.0, 2.0, 3.0]
    """
    return transform(quat_to_matrix(quaternion), position)


def look_at(eye: ArrayLike, target: ArrayLike, up: ArrayLike = (0.0, 0.0, 1.0)) -> np.ndarray:
    """``camera2world`` of an OpenCV camera at ``eye`` looking at ``target`` (image up ~ ``up``).

    >>> T = look_at([0, 0, 1], [0, 0, 0], up=[0, 1, 0])
    >>> (T[:3, 2].round(6) + 0.0).tolist(), (T[:3, 1].round(6) + 0.0).tolist()
    ([0.0, 0.0, -1.0], [0.0, -1.0, 0.0])
    """
    eye, target = check_array("eye", eye, (3,)), check_array("target", target, (3,))
    up = check_array("up", up, (3,))
    z = target - eye
    if np.linalg.norm(z) < 1e-9:
        raise GeometryError("look_at: expected distinct eye and target, got the same point")
    z = z / np.linalg.norm(z)
    x = np.cross(z, up)
    if np.linalg.norm(x) < 1e-9:
        raise GeometryError("look_at: expected an up vector not parallel to the line of sight")
    x = x / np.linalg.norm(x)
    return transform(np.column_stack([x, np.cross(z, x), z]), eye)


@dataclass(frozen=True, kw_only=True)
class Intrinsics:
    """A pinhole camera: focal lengths and principal point in pixels, image size.

    >>> Intrinsics(fx=100, fy=100, cx=32, cy=24, width=64, height=48).K[0].tolist()
    [100.0, 0.0, 32.0]
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def __post_init__(self) -> None:
        for name in ("fx", "fy", "cx", "cy"):
            object.__setattr__(self, name, float(getattr(self, name)))
        if not (self.fx > 0 and self.fy > 0 and math.isfinite(self.fx) and math.isfinite(self.fy)):
            raise GeometryError(f"intrinsics: expected positive focal lengths, got "
                                f"fx={self.fx}, fy={self.fy}")
        if self.width <= 0 or self.height <= 0:
            raise GeometryError(f"intrinsics: expected a positive image size, got "
                                f"{self.width}x{self.height}")

    @property
    def K(self) -> np.ndarray:
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_K(cls, K: ArrayLike, width: int, height: int) -> "Intrinsics":
        K = check_array("K", K, (3, 3))
        return cls(fx=K[0, 0], fy=K[1, 1], cx=K[0, 2], cy=K[1, 2], width=width, height=height)

    def project(self, points_camera: ArrayLike) -> np.ndarray:
        """Pixel coordinates (N, 2) of camera-frame points (N, 3) in front of the camera.

        >>> Intrinsics(fx=100, fy=100, cx=32, cy=24, width=64, height=48).project([[0.1, 0, 1]]).tolist()
        [[42.0, 24.0]]
        """
        pts = check_array("points_camera", points_camera, (None, 3))
        if np.any(pts[:, 2] <= 0):
            raise GeometryError("points_camera: expected points in front of the camera (z > 0)")
        uv = pts[:, :2] / pts[:, 2:3]
        return np.column_stack([self.fx * uv[:, 0] + self.cx, self.fy * uv[:, 1] + self.cy])


@dataclass(frozen=True, kw_only=True, eq=False)
class Frame:
    """One camera image with what is needed to interpret it in the world frame.

    ``rgb`` is uint8 (H, W, 3); ``depth`` metres (H, W) or None; ``K`` 3x3; ``camera2world``
    the OpenCV camera frame's pose in the world at ``time_ns``; ``camera`` the sensor's IRI.

    >>> f = Frame(rgb=np.zeros((4, 6, 3), np.uint8), K=np.eye(3), camera2world=np.eye(4),
    ...           camera="https://w3id.org/pmk-net/world/w/cam", time_ns=1)
    >>> (f.width, f.height)
    (6, 4)
    """

    rgb: np.ndarray
    K: np.ndarray
    camera2world: np.ndarray
    camera: str
    time_ns: int
    depth: np.ndarray | None = None
    width: int = field(default=0)
    height: int = field(default=0)

    def __post_init__(self) -> None:
        rgb = self.rgb
        if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8:
            raise GeometryError(f"frame rgb: expected a uint8 array, got "
                                f"{getattr(rgb, 'dtype', type(rgb).__name__)}")
        check_array("frame rgb", rgb, (None, None, 3), dtype=np.uint8)
        h, w = rgb.shape[:2]
        if (self.width or w) != w or (self.height or h) != h:
            raise GeometryError(f"frame: width x height {self.width}x{self.height} does not "
                                f"match the image, {w}x{h}")
        object.__setattr__(self, "width", w)
        object.__setattr__(self, "height", h)
        object.__setattr__(self, "K", check_array("frame K", self.K, (3, 3)))
        object.__setattr__(self, "camera2world",
                           check_transform("frame camera2world", self.camera2world))
        if self.depth is not None:
            depth = check_array("frame depth", self.depth, (h, w), dtype=np.float32)
            object.__setattr__(self, "depth", depth)
        if not isinstance(self.camera, str) or not self.camera:
            raise GeometryError(f"frame camera: expected the sensor's IRI, got {self.camera!r}")
        if not isinstance(self.time_ns, int) or self.time_ns < 0:
            raise GeometryError(f"frame time_ns: expected a non-negative int, got "
                                f"{self.time_ns!r}")

    @property
    def intrinsics(self) -> Intrinsics:
        return Intrinsics.from_K(self.K, self.width, self.height)

    @property
    def world2camera(self) -> np.ndarray:
        return invert(self.camera2world)


def box_aabb(position: ArrayLike, yaw: float, width: float, depth: float,
             height: float) -> tuple[np.ndarray, np.ndarray]:
    """World AABB (min, max) of an upright box: ``position`` is its bottom-face centre.

    >>> lo, hi = box_aabb([0, 0, 0], 0.0, 0.2, 0.1, 0.3)
    >>> lo.tolist(), hi.tolist()
    ([-0.1, -0.05, 0.0], [0.1, 0.05, 0.3])
    """
    p = check_array("position", position, (3,))
    c, s = abs(math.cos(yaw)), abs(math.sin(yaw))
    hx = (c * width + s * depth) / 2.0
    hy = (s * width + c * depth) / 2.0
    half = np.array([hx, hy, 0.0])
    return p - half, p + half + np.array([0.0, 0.0, height])


def cylinder_aabb(position: ArrayLike, diameter: float,
                  height: float) -> tuple[np.ndarray, np.ndarray]:
    """World AABB (min, max) of an upright cylinder standing on ``position``.

    >>> cylinder_aabb([1, 0, 0], 0.1, 0.2)[1].tolist()
    [1.05, 0.05, 0.2]
    """
    p = check_array("position", position, (3,))
    r = diameter / 2.0
    return p - np.array([r, r, 0.0]), p + np.array([r, r, height])

"""Fiducial tags in an image: detection (OpenCV ArucoDetector, AprilTag 36h11) and tag pose.

The fixes measured in ../shared/NOTES.md are applied here: APRILTAG corner refinement with its
half-pixel offset removed, a SUBPIX pass for tags too small for it, IPPE_SQUARE with an IPPE
fallback when it returns NaN, and the choice between the two planar solutions by the face
normal the caller expects (a tag on a top face points up; one on a side wall of an upright
object points level, whatever the object's yaw); a pose whose normal is still off is rejected
rather than believed.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping

import cv2
import numpy as np

from pmk_net.errors import PerceptionError
from pmk_net.geometry import Frame, apply, rotation_z, transform
from pmk_net.perception.family import CELL_PX, FAMILY, FAMILY_CELLS, tag_dictionary, tag_image

__all__ = ["Detection", "TagPose", "Rejection",
           "TagDetector"]

#: APRILTAG refinement reports corners this far right of and below the true ones (NOTES.md
#: says 0.5; against projected ground truth in both renderers it measured 0.42-0.45)
APRILTAG_OFFSET_PX = 0.43


@dataclass(frozen=True, eq=False)
class Detection:
    """A decoded tag: id and its four corners (4, 2) in pixels, OpenCV's order
    (the marker's top-left, top-right, bottom-right, bottom-left)."""

    tag_id: int
    corners: np.ndarray
    refine: str

    @property
    def side_px(self) -> float:
        c = self.corners
        return float(np.mean(np.linalg.norm(c - np.roll(c, -1, axis=0), axis=1)))


@dataclass(frozen=True, eq=False)
class TagPose:
    """A tag's pose: ``tag2camera`` and, through the frame, ``tag2world``."""

    detection: Detection
    tag2camera: np.ndarray
    tag2world: np.ndarray
    reprojection_px: float

    @property
    def distance(self) -> float:
        return float(np.linalg.norm(self.tag2camera[:3, 3]))


@dataclass(frozen=True)
class Rejection:
    """A tag that was seen but yields no fact, and why."""

    tag_id: int
    reason: str


class TagDetector:
    """Finds tags in images and estimates their poses.

    ``min_side_px``: smaller tags are rejected (their poses flip and wander);
    ``max_normal_deg``: the largest angle allowed between the tag's normal and the expected one;
    ``max_reprojection_px``, ``max_reprojection_rel``: a pose whose corners reproject (RMS)
    worse than both this many pixels and this fraction of the tag's side is rejected — a corner
    pulled off by a partly hidden border gave 0.5-0.7 px (3-4 % of the side) and centimetres
    of error, clean tags 0.02-0.15 px at 640x480 and up to 0.6 px (1.2 %) at 1280x960
    (TinyRenderer);
    ``align``: refine the corners by aligning the tag's known pattern to the image (ECC on a
    homography over every pixel of the tag). Off by default: on the IOC-Lab bench it cut the
    corner error's tail (p90 0.30 -> 0.13 px, TinyRenderer) and the yaw error 3-10x, but
    raised the position p50 of oblique 1 m views from 0.1-0.7 mm to 1-2 mm;
    ``upright``: refine the pose with its normal fixed to the expected one (x, y, z and yaw
    only) — tags lie flat on the top faces of upright objects, and fixing the tilt removes most
    of the depth error of small tags.
    """

    def __init__(self, *, min_side_px: float = 12.0, max_normal_deg: float = 25.0,
                 apriltag_min_px: float = 20.0, upscale_below_px: float = 40.0,
                 max_reprojection_px: float = 0.35, max_reprojection_rel: float = 0.015,
                 upright: bool = True, align: bool = False) -> None:
        if min_side_px <= 0 or not 0 < max_normal_deg <= 180:
            raise PerceptionError(f"detector: expected min_side_px > 0 and 0 < max_normal_deg "
                                  f"<= 180, got {min_side_px}, {max_normal_deg}")
        self.min_side_px = min_side_px
        self.max_normal_rad = math.radians(max_normal_deg)
        self.apriltag_min_px = apriltag_min_px
        self.upright = upright
        self.upscale_below_px = upscale_below_px
        self.max_reprojection_px = max_reprojection_px
        self.max_reprojection_rel = max_reprojection_rel
        self.align = align
        self._april = self._detector(cv2.aruco.CORNER_REFINE_APRILTAG)
        self._subpix = self._detector(cv2.aruco.CORNER_REFINE_SUBPIX)

    @staticmethod
    def _detector(method: int) -> cv2.aruco.ArucoDetector:
        params = cv2.aruco.DetectorParameters()
        params.cornerRefinementMethod = method
        return cv2.aruco.ArucoDetector(tag_dictionary(), params)

    def detect(self, image: np.ndarray) -> list[Detection]:
        """Every decodable tag in an RGB (H, W, 3) or grey (H, W) uint8 image, by id."""
        grey = _grey(image)
        found: dict[int, Detection] = {}
        corners, ids, _ = self._april.detectMarkers(grey)
        for c, i in zip(corners, _ids(ids)):
            d = Detection(i, c.reshape(4, 2).astype(float) - APRILTAG_OFFSET_PX, "apriltag")
            if d.side_px >= self.apriltag_min_px:
                found[i] = d
        # APRILTAG refinement drops or misplaces small tags: SUBPIX finds them
        corners, ids, _ = self._subpix.detectMarkers(grey)
        for c, i in zip(corners, _ids(ids)):
            if i not in found:
                found[i] = Detection(i, c.reshape(4, 2).astype(float), "subpix")
        # and APRILTAG on an upscaled patch refines small ones best (0.05-0.2 px measured)
        for i, d in found.items():
            if d.side_px < self.upscale_below_px:
                found[i] = self._upscaled(grey, d) or d
        if self.align:
            found = {i: _aligned(grey, d) or d for i, d in found.items()}
        return [found[i] for i in sorted(found)]

    def _upscaled(self, grey: np.ndarray, det: Detection) -> Detection | None:
        scale = max(2, math.ceil(2.0 * self.upscale_below_px / max(det.side_px, 1.0)))
        margin = det.side_px
        x0, y0 = np.maximum(np.floor(det.corners.min(axis=0) - margin).astype(int), 0)
        x1, y1 = np.ceil(det.corners.max(axis=0) + margin).astype(int) + 1
        patch = grey[y0:y1, x0:x1]
        big = cv2.resize(patch, None, fx=scale, fy=scale, interpolation=cv2.INTER_CUBIC)
        corners, ids, _ = self._april.detectMarkers(big)
        for c, i in zip(corners, _ids(ids)):
            if i == det.tag_id:
                # pixel centres: big (u + 0.5) * scale - 0.5 <- patch u
                pts = (c.reshape(4, 2).astype(float) - APRILTAG_OFFSET_PX + 0.5) / scale - 0.5
                return Detection(i, pts + [x0, y0], "apriltag-upscaled")
        return None

    def pose(self, frame: Frame, det: Detection, tag_size: float,
             expected_normal: np.ndarray | None = None, *,
             mount: np.ndarray | None = None) -> TagPose | Rejection:
        """The pose of one detected tag of side ``tag_size`` metres, or why there is none.

        ``mount`` is the tag's rotation in the frame of the upright object that carries it
        (``pmk_net.geometry.tag_mount`` of the face normal the ontology gives): the object's
        yaw is unknown, so a pose is plausible when its normal makes the mount normal's angle
        with the vertical, and ``upright`` refines only the object's x, y, z and yaw.
        Without ``mount``, ``expected_normal`` (world frame, default +z) is the normal itself.
        Either picks the right one of the two planar solutions and rejects a pose that
        matches neither.
        """
        if not tag_size > 0:
            raise PerceptionError(f"tag {det.tag_id}: expected a positive tag size, got "
                                  f"{tag_size!r}")
        if det.side_px < self.min_side_px:
            return Rejection(det.tag_id, f"too small: {det.side_px:.1f} px across "
                                         f"(minimum {self.min_side_px:g})")
        if mount is not None:
            mount = np.asarray(mount, float).reshape(3, 3)
            normal = mount[:, 2]
        else:
            normal = np.array([0.0, 0.0, 1.0]) if expected_normal is None else \
                np.asarray(expected_normal, float) / np.linalg.norm(expected_normal)
        candidates = _solve(det.corners, frame.K, tag_size)
        if not candidates:
            return Rejection(det.tag_id, "no finite pose from solvePnP")
        best = None
        for tag2camera, err in candidates:
            tag2world = frame.camera2world @ tag2camera
            z = tag2world[:3, 2]
            angle = _tilt_difference(z, normal) if mount is not None else _angle(z, normal)
            if best is None or angle < best[0]:
                best = (angle, tag2camera, tag2world, err)
        angle, tag2camera, tag2world, err = best
        if angle > self.max_normal_rad:
            return Rejection(det.tag_id, f"implausible pose: normal {math.degrees(angle):.0f}° "
                                         f"from the expected one")
        if tag2camera[2, 3] <= 0:
            return Rejection(det.tag_id, "implausible pose: behind the camera")
        if self.upright:
            if mount is not None:
                tag2world, err = refine_upright(det.corners, frame, tag_size, tag2world,
                                                mount=mount)
            else:
                tag2world, err = refine_upright(det.corners, frame, tag_size, tag2world, normal)
            tag2camera = frame.world2camera @ tag2world
        limit = max(self.max_reprojection_px, self.max_reprojection_rel * det.side_px)
        if not err <= limit:
            return Rejection(det.tag_id, f"implausible pose: corners reproject {err:.2f} px off "
                                         f"(maximum {limit:.2f})")
        return TagPose(det, tag2camera, tag2world, err)

    def poses(self, frame: Frame, tag_sizes: Mapping[int, float],
              expected_normals: Mapping[int, np.ndarray] | None = None, *,
              mounts: Mapping[int, np.ndarray] | None = None,
              ) -> tuple[list[TagPose], list[Rejection]]:
        """Detect and estimate every tag of ``frame`` whose id has a size in ``tag_sizes``
        (``mounts``: a tag's rotation on its upright object, as :meth:`pose` takes it)."""
        found, rejected = [], []
        for det in self.detect(frame.rgb):
            if det.tag_id not in tag_sizes:
                rejected.append(Rejection(det.tag_id, "not in the catalogue"))
                continue
            normal = (expected_normals or {}).get(det.tag_id)
            result = self.pose(frame, det, tag_sizes[det.tag_id], normal,
                               mount=(mounts or {}).get(det.tag_id))
            (found if isinstance(result, TagPose) else rejected).append(result)
        return found, rejected


def object_points(tag_size: float) -> np.ndarray:
    """The tag's corners in its own frame (z out of the face), in OpenCV's corner order."""
    h = tag_size / 2.0
    return np.array([[-h, h, 0.0], [h, h, 0.0], [h, -h, 0.0], [-h, -h, 0.0]])


def _solve(corners: np.ndarray, K: np.ndarray, tag_size: float) -> list[tuple[np.ndarray, float]]:
    obj = object_points(tag_size)
    img = corners.reshape(4, 1, 2).astype(np.float64)
    out = []
    for flag in (cv2.SOLVEPNP_IPPE_SQUARE, cv2.SOLVEPNP_IPPE):
        try:
            n, rvecs, tvecs, errs = cv2.solvePnPGeneric(obj, img, K, None, flags=flag)
        except cv2.error:
            continue
        errs = np.asarray(errs).reshape(-1) if errs is not None else np.zeros(n)
        for rvec, tvec, e in zip(rvecs, tvecs, errs):
            if np.all(np.isfinite(rvec)) and np.all(np.isfinite(tvec)):
                R, _ = cv2.Rodrigues(rvec)
                out.append((transform(R, tvec.reshape(3)), float(e)))
        if out:  # IPPE only when IPPE_SQUARE gave nothing finite (fronto-parallel NaN)
            return out
    return out


def _aligned(grey: np.ndarray, det: Detection) -> Detection | None:
    """``det`` with its corners from the homography that best maps the tag's own pattern onto
    the image (cv2.findTransformECC), or None when that does not converge nearby."""
    tpl = tag_image(det.tag_id).astype(np.float32)
    a, b = CELL_PX - 0.5, tpl.shape[0] - CELL_PX - 0.5  # the black square's corners
    src = np.array([[a, a], [b, a], [b, b], [a, b]], np.float32)
    H0 = cv2.getPerspectiveTransform(src, det.corners.astype(np.float32))
    # work on a patch around the tag: ECC over the whole frame would cost 10x more
    margin = det.side_px
    x0, y0 = np.maximum(np.floor(det.corners.min(axis=0) - margin).astype(int), 0)
    x1, y1 = np.ceil(det.corners.max(axis=0) + margin).astype(int) + 1
    patch = grey[y0:y1, x0:x1].astype(np.float32)
    shift = np.array([[1, 0, -x0], [0, 1, -y0], [0, 0, 1]], np.float32)
    try:
        _, H = cv2.findTransformECC(tpl, patch, (shift @ H0).astype(np.float32),
                                    cv2.MOTION_HOMOGRAPHY, _ECC_STOP, None, 1)
    except cv2.error:
        return None
    pts = cv2.perspectiveTransform(src.reshape(-1, 1, 2), H).reshape(4, 2).astype(float)
    pts += [x0, y0]
    if not np.all(np.isfinite(pts)) or np.abs(pts - det.corners).max() > 1.0:
        return None
    return Detection(det.tag_id, pts, det.refine + "+aligned")


_ECC_STOP = (cv2.TERM_CRITERIA_EPS | cv2.TERM_CRITERIA_COUNT, 100, 1e-6)


def _normal_frame(normal: np.ndarray) -> np.ndarray:
    """A rotation taking +z to ``normal`` (the identity for +z)."""
    z = normal / np.linalg.norm(normal)
    if z[2] > 1 - 1e-12:
        return np.eye(3)
    ref = np.array([1.0, 0.0, 0.0]) if abs(z[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    x = ref - np.dot(ref, z) * z
    x /= np.linalg.norm(x)
    return np.column_stack([x, np.cross(z, x), z])


def refine_upright(corners: np.ndarray, frame: Frame, tag_size: float, tag2world: np.ndarray,
                   normal: np.ndarray | None = None, iterations: int = 8, *,
                   mount: np.ndarray | None = None) -> tuple[np.ndarray, float]:
    """Gauss-Newton on (x, y, z, yaw) with the tag's normal held at ``normal`` (world), or,
    given ``mount``, with the tag's rotation ``rotation_z(yaw) @ mount``: the yaw of the
    upright object that carries it. Returns ``tag2world`` and the RMS reprojection error in
    pixels."""
    if mount is not None:
        pre, post = np.eye(3), np.asarray(mount, float)
    elif normal is not None:
        pre, post = _normal_frame(np.asarray(normal, float)), np.eye(3)
    else:
        raise PerceptionError("refine_upright: expected a normal or a mount")
    local = pre.T @ tag2world[:3, :3] @ post.T
    params = np.array([*tag2world[:3, 3], math.atan2(local[1, 0], local[0, 0])])
    world2camera = frame.world2camera

    def residual(q: np.ndarray) -> np.ndarray:
        T = transform(pre @ rotation_z(q[3]) @ post, q[:3])
        return (reprojection(world2camera @ T, frame.K, tag_size) - corners).reshape(-1)

    steps = np.array([1e-5, 1e-5, 1e-5, 1e-5])
    for _ in range(iterations):
        r = residual(params)
        J = np.column_stack([(residual(params + np.eye(4)[k] * steps[k]) - r) / steps[k]
                             for k in range(4)])
        delta, *_ = np.linalg.lstsq(J, -r, rcond=None)
        params = params + delta
        if np.max(np.abs(delta[:3])) < 1e-7 and abs(delta[3]) < 1e-7:
            break
    r = residual(params)
    return (transform(pre @ rotation_z(params[3]) @ post, params[:3]),
            float(np.sqrt(np.mean(r ** 2))))


def reprojection(tag2camera: np.ndarray, K: np.ndarray, tag_size: float) -> np.ndarray:
    """The corners (4, 2) in pixels that a tag at ``tag2camera`` projects to."""
    pts = apply(tag2camera, object_points(tag_size))
    uv = pts[:, :2] / pts[:, 2:3]
    return uv @ K[:2, :2].T + K[:2, 2]


def _angle(a: np.ndarray, b: np.ndarray) -> float:
    c = float(np.dot(a, b) / (np.linalg.norm(a) * np.linalg.norm(b)))
    return math.acos(max(-1.0, min(1.0, c)))


def _tilt_difference(a: np.ndarray, b: np.ndarray) -> float:
    """How far apart two directions' angles with the vertical are (what yaw cannot change)."""
    tilt = lambda v: math.acos(max(-1.0, min(1.0, float(v[2] / np.linalg.norm(v)))))  # noqa: E731
    return abs(tilt(a) - tilt(b))


def _ids(ids: np.ndarray | None) -> list[int]:
    return [] if ids is None else [int(i) for i in np.asarray(ids).reshape(-1)]


def _grey(image: np.ndarray) -> np.ndarray:
    if not isinstance(image, np.ndarray) or image.dtype != np.uint8:
        raise PerceptionError(f"image: expected a uint8 array, got "
                              f"{getattr(image, 'dtype', type(image).__name__)}")
    if image.ndim == 2:
        return image
    if image.ndim == 3 and image.shape[2] in (3, 4):
        return cv2.cvtColor(image[:, :, :3], cv2.COLOR_RGB2GRAY)
    raise PerceptionError(f"image: expected shape (H, W), (H, W, 3) or (H, W, 4), got "
                          f"{image.shape}")

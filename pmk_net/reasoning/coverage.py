"""Which camera covers a point of the world now: the frustum of its pinhole (the ontology's
field of view and image size, the pose it last took a frame from), its range, and occlusion
by the known boxes (paper 5.4, "perception knowledge from geometry").

Pure numpy. A camera's pose is what its agent asserted with its last frame (``pmk:eyeX/Y/Z``,
``pmk:viewX/Y/Z``, ``pmk:imageRightX/Y/Z``): a fixed camera's calibration, a moving one's
forward kinematics. An occluder is an oriented box (centre, yaw, half extents); an open box
counts by its floor and walls, so what stands in it is seen over its walls.

>>> cam = View(sensor="c", eye=np.array([0.0, 0.0, 1.0]), view=np.array([0.0, 0.0, -1.0]),
...            right=np.array([1.0, 0.0, 0.0]), fov_y=60.0, width=320, height=240,
...            min_range=0.1, max_range=1.5)
>>> see(cam, np.array([[0.0, 0.0, 0.0]]), [])
(True, 'in view at 1.00 m')
>>> see(cam, np.array([[0.0, 0.0, 0.0]]), [Occluder(np.array([0.0, 0.0, 0.5]), 0.0,
...     np.array([0.1, 0.1, 0.05]), "lid")])
(False, 'hidden by lid')
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from pmk_net.reasoning.kb import Kb, to_float
from pmk_net.vocab import PMK

__all__ = ["View", "Occluder", "view_of", "see", "project", "occluders", "segment_hits_box",
           "MARGIN_PX", "EYE_PROPS"]

#: a point must project this far inside the image border to count as seen (a tag around it)
MARGIN_PX = 8.0
EYE_PROPS = ((PMK.eyeX, PMK.eyeY, PMK.eyeZ), (PMK.viewX, PMK.viewY, PMK.viewZ),
             (PMK.imageRightX, PMK.imageRightY, PMK.imageRightZ))


@dataclass(frozen=True)
class View:
    """A camera where it last took a frame."""

    sensor: str
    eye: np.ndarray
    view: np.ndarray
    right: np.ndarray
    fov_y: float
    width: int
    height: int
    min_range: float
    max_range: float

    @property
    def down(self) -> np.ndarray:
        return np.cross(self.view, self.right)

    @property
    def focal(self) -> float:
        return (self.height / 2.0) / math.tan(math.radians(self.fov_y) / 2.0)


@dataclass(frozen=True)
class Occluder:
    """An oriented box: ``centre`` (world), ``yaw`` about z, ``half`` extents in its frame."""

    centre: np.ndarray
    yaw: float
    half: np.ndarray
    owner: str


def view_of(kb: Kb, sensor) -> View | str:
    """The camera ``sensor`` as PMK knows it now, or a sentence saying what is missing."""
    vecs = []
    for props in EYE_PROPS:
        v = [kb.number(sensor, p) for p in props]
        if any(x is None for x in v):
            return "its pose is not known (no frame of it yet: pmk:eyeX/Y/Z, pmk:viewX/Y/Z)"
        vecs.append(np.array(v, float))
    fov = kb.number(sensor, PMK.fieldOfView)
    w, h = kb.number(sensor, PMK.imageWidth), kb.number(sensor, PMK.imageHeight)
    lo, hi = kb.number(sensor, PMK.minRange), kb.number(sensor, PMK.maxRange)
    missing = [n for n, v in (("pmk:fieldOfView", fov), ("pmk:imageWidth", w),
                              ("pmk:imageHeight", h), ("pmk:maxRange", hi)) if v is None]
    if missing:
        return "the ontology gives no " + ", ".join(missing)
    eye, view, right = vecs
    view = view / np.linalg.norm(view)
    right = right - np.dot(right, view) * view
    right = right / np.linalg.norm(right)
    return View(str(sensor), eye, view, right, float(fov), int(w), int(h), float(lo or 0.0),
                float(hi))


def project(cam: View, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Pixel coordinates (n, 2) of world points and their depth along the optical axis (n,)."""
    rel = np.asarray(points, float).reshape(-1, 3) - cam.eye
    z = rel @ cam.view
    x, y = rel @ cam.right, rel @ cam.down
    with np.errstate(divide="ignore", invalid="ignore"):
        u = cam.focal * x / z + cam.width / 2.0
        v = cam.focal * y / z + cam.height / 2.0
    return np.column_stack([u, v]), z


def segment_hits_box(a: np.ndarray, b: np.ndarray, box: Occluder, shrink: float = 0.0) -> bool:
    """Whether the segment a-b passes through ``box`` (slab test in the box's own frame)."""
    c, s = math.cos(box.yaw), math.sin(box.yaw)
    R = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box
    p, d = R @ (a - box.centre), R @ (b - a)
    half = box.half - shrink
    t0, t1 = 0.0, 1.0
    for k in range(3):
        if abs(d[k]) < 1e-12:
            if abs(p[k]) > half[k]:
                return False
            continue
        lo, hi = (-half[k] - p[k]) / d[k], (half[k] - p[k]) / d[k]
        if lo > hi:
            lo, hi = hi, lo
        t0, t1 = max(t0, lo), min(t1, hi)
        if t0 > t1:
            return False
    return True


def see(cam: View, points: np.ndarray, blocking: list[Occluder],
        margin_px: float = MARGIN_PX) -> tuple[bool, str]:
    """Whether ``cam`` sees every one of ``points``: in front, inside the image by
    ``margin_px``, in range, and on a line of sight through none of ``blocking``."""
    pts = np.asarray(points, float).reshape(-1, 3)
    uv, z = project(cam, pts)
    dist = np.linalg.norm(pts - cam.eye, axis=1)
    for k, p in enumerate(pts):
        if not z[k] > 0:
            return False, "behind the camera"
        u, v = uv[k]
        if not (margin_px <= u <= cam.width - margin_px and margin_px <= v <= cam.height - margin_px):
            return False, f"outside its view (pixel {u:.0f}, {v:.0f} of {cam.width}x{cam.height})"
        if not cam.min_range <= dist[k] <= cam.max_range:
            return False, (f"out of range ({dist[k]:.2f} m; range {cam.min_range:g}-"
                           f"{cam.max_range:g} m)")
        for box in blocking:
            # stop short of the point itself: a tag lies on its own object's face
            end = p + (cam.eye - p) * min(1.0, 0.005 / max(dist[k], 1e-9))
            if segment_hits_box(cam.eye, end, box, shrink=0.001):
                return False, f"hidden by {box.owner}"
    return True, f"in view at {float(dist.max()):.2f} m"


def occluders(kb: Kb, iris, boxes: np.ndarray, name) -> list[Occluder]:
    """The known boxes as occluders: an artifact with a pose by its yaw and size, an open box
    by its floor and four walls, one with only an AABB as that box."""
    out: list[Occluder] = []
    for iri, box in zip(iris, boxes):
        lo, hi = np.asarray(box[:3], float), np.asarray(box[3:], float)
        x, y, z = (kb.number(iri, p) for p in (PMK.positionX, PMK.positionY, PMK.positionZ))
        size = [kb.number(iri, p) for p in (PMK.width, PMK.depth, PMK.height)]
        shape = kb.text(iri, PMK.shape)
        who = name(iri)
        if None in (x, y, z) or None in size or shape in ("cylinder", "stemmedGlass", "cup"):
            out.append(Occluder((lo + hi) / 2, 0.0, (hi - lo) / 2, who))
            continue
        yaw = kb.number(iri, PMK.yaw) or 0.0
        w, d, h = (float(v) for v in size)
        centre = np.array([x, y, z + h / 2])
        if shape != "openBox":
            out.append(Occluder(centre, yaw, np.array([w / 2, d / 2, h / 2]), who))
            continue
        t = to_float(kb.value(iri, PMK.wallThickness)) or 0.01
        c, s = math.cos(yaw), math.sin(yaw)
        for (ox, oy, oz), half in (((0, 0, -h / 2 + t / 2), (w / 2, d / 2, t / 2)),
                                   ((w / 2 - t / 2, 0, 0), (t / 2, d / 2, h / 2)),
                                   ((-w / 2 + t / 2, 0, 0), (t / 2, d / 2, h / 2)),
                                   ((0, d / 2 - t / 2, 0), (w / 2, t / 2, h / 2)),
                                   ((0, -d / 2 + t / 2, 0), (w / 2, t / 2, h / 2))):
            at = centre + np.array([c * ox - s * oy, s * ox + c * oy, oz])
            out.append(Occluder(at, yaw, np.array(half, float), who))
    return out

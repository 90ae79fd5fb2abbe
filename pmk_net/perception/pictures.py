"""Pictures for people: a camera frame with its detections drawn, and a top view of a scene.

>>> import numpy as np
>>> from pmk_net.geometry import Frame
>>> f = Frame(rgb=np.zeros((48, 64, 3), np.uint8), K=np.eye(3), camera2world=np.eye(4),
...           camera="urn:x:cam", time_ns=0)
>>> draw_detections(f, Perception([], [], [])).shape
(48, 64, 3)
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Any, Iterable, Mapping, Sequence

import cv2
import numpy as np

from pmk_net.errors import PerceptionError
from pmk_net.geometry import Frame
from pmk_net.perception.detect import TagDetector
from pmk_net.perception.observe import (
    POSE_PREDICATES, Observation, Perception, Sensor, TaggedObject, observe,
)
from pmk_net.vocab import PMK, RDF, short

__all__ = ["draw_detections", "save_png", "encode_jpeg", "top_view", "footprints", "camera_picture"]

_GREEN, _RED, _BLUE, _YELLOW = (0, 220, 0), (230, 40, 40), (40, 90, 255), (250, 220, 0)


def draw_detections(frame: Frame, perception: Perception,
                    names: Mapping[int, str] | None = None) -> np.ndarray:
    """The frame's RGB with each tag's outline, id, axes and object name drawn on it;
    rejected tags are listed in red at the bottom."""
    img = np.ascontiguousarray(frame.rgb.copy())
    scale = max(0.35, frame.width / 900)
    for tp in perception.poses:
        det = tp.detection
        pts = np.round(det.corners).astype(np.int32).reshape(-1, 1, 2)
        cv2.polylines(img, [pts], True, _GREEN, 1, cv2.LINE_AA)
        cv2.circle(img, tuple(int(v) for v in np.round(det.corners[0])), 2, _RED, -1)
        _axes(img, frame, tp.tag2camera, det.side_px)
        label = f"{det.tag_id}" + (f" {names[det.tag_id]}" if names and det.tag_id in names
                                   else "")
        at = (int(det.corners[:, 0].min()), int(det.corners[:, 1].min()) - 4)
        _text(img, label, at, scale, _YELLOW)
    for k, rej in enumerate(perception.rejected):
        _text(img, f"tag {rej.tag_id}: {rej.reason}",
              (4, frame.height - 6 - int(16 * scale * 1.6) * k), scale, _RED)
    return img


def _axes(img: np.ndarray, frame: Frame, tag2camera: np.ndarray, side_px: float) -> None:
    """The tag's x (red), y (green), z (blue) axes, one tag side long, when all are in view."""
    length = float(np.linalg.norm(tag2camera[:3, 3])) * side_px / frame.K[0, 0]
    pts = np.vstack([np.zeros(3), np.eye(3) * length]) @ tag2camera[:3, :3].T + tag2camera[:3, 3]
    if np.any(pts[:, 2] <= 0):
        return
    uv = pts[:, :2] / pts[:, 2:] @ frame.K[:2, :2].T + frame.K[:2, 2]
    if np.any(uv < 0) or np.any(uv[:, 0] >= frame.width) or np.any(uv[:, 1] >= frame.height):
        return
    o = tuple(int(v) for v in np.round(uv[0]))
    for k, colour in enumerate((_RED, _GREEN, _BLUE), start=1):
        cv2.line(img, o, tuple(int(v) for v in np.round(uv[k])), colour, 1, cv2.LINE_AA)


def _text(img: np.ndarray, text: str, at: tuple[int, int], scale: float,
          colour: tuple[int, int, int]) -> None:
    # a dark box behind the text keeps it legible on any background
    (w, h), base = cv2.getTextSize(text, cv2.FONT_HERSHEY_SIMPLEX, scale, 1)
    x, y = max(at[0], 0), max(at[1], h + 2)
    cv2.rectangle(img, (x - 1, y - h - 2), (x + w + 1, y + base), (0, 0, 0), -1)
    cv2.putText(img, text, (x, y), cv2.FONT_HERSHEY_SIMPLEX, scale, colour, 1, cv2.LINE_AA)


def save_png(path: str | Path, rgb: np.ndarray) -> Path:
    """Write an RGB uint8 image as PNG (creating the folder); the path written."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3:
        raise PerceptionError(f"save_png: expected an RGB uint8 (H, W, 3) image, got "
                              f"{getattr(rgb, 'shape', type(rgb).__name__)}")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if not cv2.imwrite(str(path), cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR)):
        raise PerceptionError(f"save_png: OpenCV could not write {path}")
    return path


def encode_jpeg(rgb: np.ndarray, quality: int = 80) -> bytes:
    """An RGB uint8 image as JPEG bytes (what a viewer shows of a perceived frame)."""
    if not isinstance(rgb, np.ndarray) or rgb.dtype != np.uint8 or rgb.ndim != 3:
        raise PerceptionError(f"encode_jpeg: expected an RGB uint8 (H, W, 3) image, got "
                              f"{getattr(rgb, 'shape', type(rgb).__name__)}")
    ok, buf = cv2.imencode(".jpg", cv2.cvtColor(rgb, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(quality)])
    if not ok:
        raise PerceptionError("encode_jpeg: OpenCV could not encode the image")
    return buf.tobytes()


def top_view(path: str | Path, observations: Iterable[Observation],
             relations: Sequence[tuple[str, str, str]] = (),
             names: Mapping[str, str] | None = None, title: str = "perceived scene",
             truth: Iterable[tuple[str, Sequence[float], Sequence[float]]] = ()) -> Path:
    """A top view (x right, y up, metres) of perceived footprints (AABBs, heading arrows) and
    the given relations ``(subject, relation, object)``; ``truth`` (name, min, max) boxes are
    drawn dashed for comparison. Writes a PNG and returns its path."""
    import matplotlib
    matplotlib.use("Agg")
    from matplotlib import pyplot as plt
    from matplotlib.patches import Rectangle

    obs = list(observations)
    name = (lambda iri: (names or {}).get(iri, short(iri)))
    fig, (ax, side) = plt.subplots(1, 2, figsize=(10, 6), gridspec_kw={"width_ratios": [3, 1]})
    for o in sorted(obs, key=lambda o: o.aabb_max[2] - o.aabb_min[2], reverse=True):
        (x0, y0, _), (x1, y1, z1) = o.aabb_min, o.aabb_max
        ax.add_patch(Rectangle((x0, y0), x1 - x0, y1 - y0, alpha=0.35, ec="k", lw=1,
                               fc=plt.cm.tab10(o.tag % 10)))
        x, y, _ = o.position
        r = 0.4 * min(x1 - x0, y1 - y0)
        ax.annotate("", (x + r * math.cos(o.yaw), y + r * math.sin(o.yaw)), (x, y),
                    arrowprops={"arrowstyle": "->", "lw": 1})
        ax.text(x, y, f"{name(o.iri)}\nz {z1:.3f}", fontsize=7, ha="center", va="top")
    for label, lo, hi in truth:
        ax.add_patch(Rectangle((lo[0], lo[1]), hi[0] - lo[0], hi[1] - lo[1], fill=False,
                               ls="--", ec="grey", lw=0.8))
    ax.set_aspect("equal")
    ax.autoscale_view()
    ax.margins(0.1)
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_title(title)
    ax.grid(True, lw=0.3)
    side.axis("off")
    lines = [f"{name(s)} {rel} {name(o)}" for s, rel, o in relations] or ["(no relations)"]
    side.text(0, 1, "relations\n\n" + "\n".join(lines), va="top", fontsize=8, family="monospace")
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return path


def camera_picture(path: str | Path, frame: Frame, objects: Sequence[TaggedObject],
                   sensor: Sensor, detector: TagDetector | None = None) -> Path:
    """Perceive ``frame`` and write it with its detections drawn (object names from the
    catalogue); the path written."""
    result = observe(frame, detector or TagDetector(), objects, sensor)
    names = {o.tag: short(o.iri) for o in objects}
    return save_png(path, draw_detections(frame, result, names))


def footprints(graph: Any) -> list[Observation]:
    """What a knowledge graph (a replica's merged view, an agent's graph) says was perceived:
    every subject with a pose and a box, as Observations for :func:`top_view`."""
    out = []
    for s in set(graph.subjects(PMK.aabbMinX, None)):
        vals = [graph.value(s, p) for p in POSE_PREDICATES]
        if any(v is None for v in vals):
            continue
        v = [float(x.toPython()) for x in vals]
        tag, cls = graph.value(s, PMK.tagId), graph.value(s, RDF.type)
        seen, by = graph.value(s, PMK.lastSeenNs), graph.value(s, PMK.perceivedBy)
        out.append(Observation(
            iri=str(s), class_iri=str(cls or ""), tag=int(tag.toPython()) if tag is not None
            else -1, position=tuple(v[0:3]), yaw=v[3], aabb_min=tuple(v[4:7]),
            aabb_max=tuple(v[7:10]), sensor=str(by or ""), algorithm="",
            time_ns=int(seen.toPython()) if seen is not None else 0, distance=0.0, side_px=0.0))
    return sorted(out, key=lambda o: o.iri)

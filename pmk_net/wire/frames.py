"""A frame an agent perceived, as it publishes it on ``frames/<agent>`` (docs/protocol.md, an
extension of PROTOCOL.md): the image (JPEG), the camera's pose and intrinsics at capture time,
and what the agent's perception made of it (tag outlines, the individuals they name, rejects).

It is not knowledge: no replica subscribes to it. It lets a viewer show what each robot saw.

>>> f = PerceivedFrame(agent="yumi", camera="fixed_camera", sensor="urn:x:cam", mount="world",
...                    time_ns=5, width=4, height=2, K=(1, 0, 2, 0, 1, 1, 0, 0, 1),
...                    camera2world=tuple(float(i % 5 == 0) for i in range(16)), data=b"\\xff\\xd8",
...                    tags=(TagOutline(tag=3, corners=((0, 0), (1, 0), (1, 1), (0, 1)), iri="urn:x:can"),))
>>> PerceivedFrame.from_msgpack(f.to_msgpack()) == f
True
>>> PerceivedFrame.from_msgpack(f.to_msgpack()).tags[0].corners[2]
(1.0, 1.0)
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Any, Mapping

from pmk_net.errors import ProtocolError
from pmk_net.vocab import NAME_RE, PROTOCOL_VERSION
from pmk_net.wire.codec import pack, unpack

__all__ = ["PerceivedFrame", "TagOutline", "Rejected", "FORMATS", "MAX_FRAME_PAYLOAD"]

#: image encodings a frame may carry (Foxglove's CompressedImage formats)
FORMATS = ("jpeg", "png")
#: a 640x480 JPEG is ~40 KB; a frame larger than this is refused rather than held
MAX_FRAME_PAYLOAD = 16 * 1024 * 1024
_CAMERA_RE = re.compile(r"[A-Za-z0-9_-]+\Z")


def _get(msg: Mapping[str, Any], name: str, kind: type | tuple[type, ...], what: str) -> Any:
    value = msg.get(name)
    if not isinstance(value, kind) or isinstance(value, bool):
        raise ProtocolError(f"frame field '{name}' must be {what}, got {type(value).__name__}")
    return value


def _numbers(value: Any, name: str, n: int) -> tuple[float, ...]:
    if not isinstance(value, (list, tuple)) or len(value) != n or not all(
            isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value):
        raise ProtocolError(f"frame field '{name}' must be {n} finite numbers")
    return tuple(float(v) for v in value)


@dataclass(frozen=True, kw_only=True)
class TagOutline:
    """A tag perception kept: its id, its four corners in pixels (OpenCV's order), and the
    individual it names."""

    tag: int
    corners: tuple[tuple[float, float], ...]
    iri: str | None = None

    def to_wire(self) -> dict[str, Any]:
        out: dict[str, Any] = {"tag": self.tag, "corners": [float(v) for c in self.corners for v in c]}
        if self.iri is not None:
            out["iri"] = self.iri
        return out

    @classmethod
    def from_wire(cls, m: Any) -> "TagOutline":
        if not isinstance(m, dict):
            raise ProtocolError("frame field 'tags' must hold maps")
        flat = _numbers(m.get("corners"), "tags.corners", 8)
        iri = m.get("iri")
        if iri is not None and not isinstance(iri, str):
            raise ProtocolError("frame field 'tags.iri' must be a string")
        tag = _get(m, "tag", int, "a tag id")
        return cls(tag=tag, corners=tuple(zip(flat[0::2], flat[1::2])), iri=iri)

    def __post_init__(self) -> None:
        object.__setattr__(self, "corners", tuple((float(u), float(v)) for u, v in self.corners))


@dataclass(frozen=True, kw_only=True)
class Rejected:
    """A tag that was seen but gave no fact, and why (e.g. out of the sensor's range)."""

    tag: int
    reason: str


@dataclass(frozen=True, kw_only=True)
class PerceivedFrame:
    """``camera2world`` is the OpenCV optical frame's pose (row-major 4x4), ``K`` row-major 3x3;
    ``mount`` names the frame the camera moves with: ``world`` (fixed) or the robot's name."""

    agent: str
    camera: str
    sensor: str
    mount: str
    time_ns: int
    width: int
    height: int
    K: tuple[float, ...]
    camera2world: tuple[float, ...]
    data: bytes
    format: str = "jpeg"
    tags: tuple[TagOutline, ...] = ()
    rejected: tuple[Rejected, ...] = ()

    def __post_init__(self) -> None:
        if not NAME_RE.match(self.agent) or not _CAMERA_RE.match(self.camera):
            raise ProtocolError(f"frame of {self.agent!r}: bad agent or camera name {self.camera!r}")
        if self.format not in FORMATS:
            raise ProtocolError(f"frame format {self.format!r} is not one of {', '.join(FORMATS)}")
        object.__setattr__(self, "K", _numbers(self.K, "K", 9))
        object.__setattr__(self, "camera2world", _numbers(self.camera2world, "camera2world", 16))

    def to_msgpack(self) -> bytes:
        return pack({"v": PROTOCOL_VERSION, "agent": self.agent, "camera": self.camera,
                     "sensor": self.sensor, "mount": self.mount, "time_ns": self.time_ns,
                     "width": self.width, "height": self.height, "K": list(self.K),
                     "camera2world": list(self.camera2world), "format": self.format, "data": self.data,
                     "tags": [t.to_wire() for t in self.tags],
                     "rejected": [{"tag": r.tag, "reason": r.reason} for r in self.rejected]})

    @classmethod
    def from_msgpack(cls, payload: bytes) -> "PerceivedFrame":
        msg = unpack(payload, limit=MAX_FRAME_PAYLOAD)
        size = [_get(msg, k, int, "a whole number of pixels") for k in ("width", "height")]
        if min(size) < 1:
            raise ProtocolError(f"frame size must be positive, got {size[0]}x{size[1]}")
        time_ns = _get(msg, "time_ns", int, "a time in ns")
        if time_ns < 0:
            raise ProtocolError("frame field 'time_ns' must be >= 0")
        data = _get(msg, "data", bytes, "the image's bytes")
        if not data:
            raise ProtocolError("frame field 'data' is empty")
        rejected = msg.get("rejected") or []
        if not isinstance(rejected, list) or not all(isinstance(r, dict) for r in rejected):
            raise ProtocolError("frame field 'rejected' must be a list of maps")
        tags = msg.get("tags") or []
        if not isinstance(tags, list):
            raise ProtocolError("frame field 'tags' must be a list")
        return cls(agent=_get(msg, "agent", str, "an agent name"), camera=_get(msg, "camera", str, "a camera id"),
                   sensor=_get(msg, "sensor", str, "the sensor's IRI"), mount=_get(msg, "mount", str, "a frame name"),
                   time_ns=time_ns, width=size[0], height=size[1], K=msg.get("K"),
                   camera2world=msg.get("camera2world"), format=_get(msg, "format", str, "an image format"),
                   data=data, tags=tuple(TagOutline.from_wire(t) for t in tags),
                   rejected=tuple(Rejected(tag=_get(r, "tag", int, "a tag id"),
                                           reason=_get(r, "reason", str, "a reason")) for r in rejected))

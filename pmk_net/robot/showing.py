"""Showing what a robot saw: each perceived frame, JPEG with its detections, on the agent's
``frames/<agent>`` key (docs/protocol.md) — encoded only while someone listens.

``Eyes.on_frame`` is :meth:`FrameShow.__call__`; a failure here never reaches perception.
"""

from __future__ import annotations

import logging
from typing import Any

from pmk_net.geometry import Frame
from pmk_net.perception import Perception, TaggedObject
from pmk_net.perception.pictures import encode_jpeg
from pmk_net.vocab import short
from pmk_net.wire.frames import PerceivedFrame, Rejected, TagOutline

__all__ = ["FrameShow", "frame_record"]

log = logging.getLogger(__name__)


def frame_record(agent: str, frame: Frame, seen: Perception, objects: list[TaggedObject],
                 mount: str, quality: int = 80) -> PerceivedFrame:
    """The record of one perceived frame: what the camera saw and what perception kept of it."""
    names = {o.tag: o.iri for o in objects}
    tags = tuple(TagOutline(tag=tp.detection.tag_id, corners=tuple(map(tuple, tp.detection.corners.tolist())),
                            iri=names.get(tp.detection.tag_id)) for tp in seen.poses)
    return PerceivedFrame(
        agent=agent, camera=short(frame.camera), sensor=frame.camera, mount=mount, time_ns=frame.time_ns,
        width=frame.width, height=frame.height, K=tuple(frame.K.ravel().tolist()),
        camera2world=tuple(frame.camera2world.ravel().tolist()), data=encode_jpeg(frame.rgb, quality),
        tags=tags, rejected=tuple(Rejected(tag=r.tag_id, reason=r.reason) for r in seen.rejected))


class FrameShow:
    """``FrameShow(publisher, agent, objects, fixed_sensors)``: the publisher is a
    :class:`pmk_net.transport.frames.FramePublisher` (``wanted()``, ``put(bytes)``)."""

    def __init__(self, publisher: Any, agent: str, objects: list[TaggedObject], fixed_sensors: set[str]) -> None:
        self.publisher, self.agent, self.objects = publisher, agent, objects
        self.fixed = set(fixed_sensors)
        self.shown = 0

    def __call__(self, frame: Frame, seen: Perception) -> None:
        try:
            if not self.publisher.wanted():
                return
            mount = "world" if frame.camera in self.fixed else self.agent
            self.publisher.put(frame_record(self.agent, frame, seen, self.objects, mount).to_msgpack())
            self.shown += 1
        except Exception:  # showing is optional: the robot goes on perceiving whatever happens here
            log.exception("%s: could not publish a frame of %s", self.agent, frame.camera)

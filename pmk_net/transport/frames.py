"""Publishing the frames an agent perceived on ``frames/<agent>`` (docs/protocol.md).

A frame is encoded only when someone listens (a viewer, ``pmk record --frames``): the
publisher's matching status says so. Frames may be dropped under load (congestion control
DROP): a robot never waits for a viewer.
"""

from __future__ import annotations

from typing import Any

import zenoh

from pmk_net.transport import keys

__all__ = ["FramePublisher"]


class FramePublisher:
    """``FramePublisher(session, world, agent)``; :meth:`wanted` before encoding, :meth:`put`."""

    def __init__(self, session: zenoh.Session, world: str, agent: str) -> None:
        self._pub: Any = session.declare_publisher(
            keys.frames(world, agent), congestion_control=zenoh.CongestionControl.DROP,
            reliability=zenoh.Reliability.BEST_EFFORT)

    def wanted(self) -> bool:
        """Whether any subscriber listens on this agent's frames key."""
        return self._pub is not None and bool(self._pub.matching_status.matching)

    def put(self, payload: bytes) -> None:
        if self._pub is not None:
            self._pub.put(payload)

    def close(self) -> None:
        if self._pub is not None:
            try:
                self._pub.undeclare()
            except zenoh.ZError:  # already gone with its session
                pass
            self._pub = None

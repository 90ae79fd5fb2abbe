"""A viewer's zenoh side (``pmk view``): everything of a world, the agents' frames included,
handed to ``deliver`` (which only enqueues); a writer's deltas fetched from the log on request
(what the viewer missed before it joined); the simulator's ground truth, when a world serves it.

A viewer is no agent: it holds no token, publishes nothing and serves no queryable.
"""

from __future__ import annotations

from typing import Any

import zenoh

from pmk_net.errors import PmkError
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.link import open_session, settle
from pmk_net.transport.simlink import SimClient
from pmk_net.transport.tap import Deliver, Tap
from pmk_net.wire import Delta
from pmk_net.wire.messages import LogReply

__all__ = ["Watch"]


class Watch:
    """``with Watch(world, opts, deliver) as w: w.log("yumi", 1, 40); w.truth()``."""

    def __init__(self, world: str, opts: ZenohOptions, deliver: Deliver) -> None:
        self.world, self.opts, self._deliver = world, opts, deliver
        self.session: zenoh.Session | None = None
        self._tap: Tap | None = None
        self._sim: SimClient | None = None

    def __enter__(self) -> "Watch":
        self.session = open_session(self.opts)
        try:
            self._tap = Tap(self.world, self.opts, self._deliver, session=self.session, frames=True)
            self._sim = SimClient(self.world, session=self.session)
            settle(self.session)
        except BaseException:
            self.close()
            raise
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._tap is not None:
            self._tap.close()
            self._tap = None
        if self.session is not None:
            self.session.close()
            self.session = None

    def log(self, writer: str, start: int, end: int, timeout: float = 3.0) -> list[Delta]:
        """Blocking: ``writer``'s deltas start..end from every holder (duplicates and replies
        that do not decode are left out)."""
        if self.session is None:
            return []
        selector = keys.log(self.world, writer) + f"?from={start};to={end}"
        out: dict[int, Delta] = {}
        for reply in self.session.get(selector, consolidation=zenoh.ConsolidationMode.NONE, timeout=timeout):
            if reply.ok is None:
                continue
            try:
                for d in LogReply.from_msgpack(reply.ok.payload.to_bytes()).deltas:
                    out.setdefault(d.seq, d)
            except PmkError:
                continue
        return [out[s] for s in sorted(out)]

    def truth(self, wait: float = 0.5) -> dict[str, Any] | None:
        """The world's ground truth (for comparison only), or None when no world answers."""
        if self._sim is None or not self._sim.wait_ready(wait):
            return None
        try:
            return self._sim.ground_truth()
        except PmkError:
            return None

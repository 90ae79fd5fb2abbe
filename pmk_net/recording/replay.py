"""Replay: put a recording's messages back on their keys, at recorded speed, scaled, or as fast
as the publisher allows; liveliness records become liveliness tokens again.

The publisher is anything with ``put(key, payload)``, ``alive(agent)`` and ``gone(agent)`` —
:class:`pmk_net.transport.tap.TapPublisher` on a live world.
"""

from __future__ import annotations

import time
from dataclasses import dataclass, field
from typing import Callable, Iterable, Protocol

from pmk_net.errors import ProtocolError
from pmk_net.recording.format import LIVELINESS, Entry, unpack_liveliness

__all__ = ["replay", "ReplayStats", "Publisher"]


class Publisher(Protocol):
    def put(self, key: str, payload: bytes) -> None: ...
    def alive(self, agent: str) -> None: ...
    def gone(self, agent: str) -> None: ...


@dataclass
class ReplayStats:
    published: int = 0
    skipped: int = 0
    tokens: dict[str, int] = field(default_factory=dict)
    wall_s: float = 0.0
    recorded_s: float = 0.0


def replay(entries: Iterable[Entry], publisher: Publisher, *, speed: float | None = 1.0,
           kinds: frozenset[str] | None = None, clock: Callable[[], float] = time.monotonic,
           sleep: Callable[[float], None] = time.sleep) -> ReplayStats:
    """Publish ``entries`` (in receive-time order); ``speed=None`` means as fast as possible,
    ``speed=2`` twice the recorded pace. ``kinds`` limits what is replayed (e.g. ``{"delta"}``)."""
    if speed is not None and not speed > 0:
        raise ValueError(f"replay speed must be > 0, got {speed}")
    stats, first, t0 = ReplayStats(), None, clock()
    last = None
    for e in entries:
        if kinds is not None and e.kind not in kinds:
            stats.skipped += 1
            continue
        first = e.log_time if first is None else first
        last = e.log_time
        if speed is not None:
            delay = t0 + (e.log_time - first) / 1e9 / speed - clock()
            if delay > 0:
                sleep(delay)
        _publish(e, publisher, stats)
    stats.wall_s = clock() - t0
    stats.recorded_s = ((last or 0) - (first or 0)) / 1e9
    return stats


def _publish(e: Entry, publisher: Publisher, stats: ReplayStats) -> None:
    if e.kind == LIVELINESS:
        try:
            rec = unpack_liveliness(e.payload)
        except ProtocolError:
            stats.skipped += 1
            return
        (publisher.alive if rec["alive"] else publisher.gone)(str(rec["agent"]))
        stats.tokens[str(rec["agent"])] = stats.tokens.get(str(rec["agent"]), 0) + 1
    else:
        publisher.put(e.key, e.payload)
    stats.published += 1

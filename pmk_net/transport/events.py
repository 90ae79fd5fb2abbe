"""The typed events a :class:`~pmk_net.transport.link.Link` puts on an agent's inbox.

Zenoh callbacks build one of these and enqueue it; nothing else happens on zenoh's threads.
The payloads stay raw bytes: decoding and validation happen on the agent's loop thread.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

__all__ = ["Sample", "Presence", "Request", "Fetched", "LinkChange", "Missed"]


@dataclass(frozen=True)
class Sample:
    """A put on ``delta/<agent>`` or ``digest/<agent>``; ``agent`` is the one named by the key."""

    kind: str  # "delta" | "digest": what the key says
    agent: str | None
    key: str
    payload: bytes
    received_ns: int = 0
    #: the subscription that caught it, when that is not the key's own kind (zenoh delivered a
    #: digest to the delta subscriber or the other way round); None when they agree
    caught_as: str | None = None


@dataclass(frozen=True)
class Presence:
    """A liveliness token of ``agents/<agent>`` appeared (alive) or vanished."""

    agent: str | None
    key: str
    alive: bool


@dataclass
class Request:
    """A query on one of this agent's queryables; answer it once, then :meth:`close` it."""

    kind: str  # "log" | "snapshot" | "query"
    key: str  # the key expression asked, possibly with wildcards
    agent: str | None  # the writer (log) or the asked agent (query); None for a wildcard
    predicate: str | None
    payload: bytes | None
    params: dict[str, str]
    _reply: Callable[[str, bytes], None] = field(repr=False, default=lambda k, b: None)
    _reply_err: Callable[[bytes], None] = field(repr=False, default=lambda b: None)
    _close: Callable[[], None] = field(repr=False, default=lambda: None)
    closed: bool = False

    def reply(self, key: str, payload: bytes) -> None:
        self._reply(key, payload)

    def reply_err(self, payload: bytes) -> None:
        self._reply_err(payload)

    def close(self) -> None:
        """Release the query so that the asker stops waiting for this replier (NOTES.md)."""
        if not self.closed:
            self.closed = True
            self._close()


@dataclass(frozen=True)
class Fetched:
    """The replies of a ``get`` the link ran for the agent (a log range or snapshots).

    ``ok`` holds (replier key, payload) of good replies, ``errors`` the payloads of reply_err.
    """

    kind: str  # "log" | "snapshot"
    target: str
    ok: list[tuple[str, bytes]]
    errors: list[bytes]
    context: Any = None


@dataclass(frozen=True)
class LinkChange:
    """A zenoh session (``kind``: router, client or peer) linked to this one, or gone from it."""

    zid: str
    kind: str
    up: bool


@dataclass(frozen=True)
class Missed:
    """Deltas zenoh's recovery could not get back (no longer in their publisher's cache):
    the digests show the gap, and ``log/`` or a snapshot repairs it."""

    count: int

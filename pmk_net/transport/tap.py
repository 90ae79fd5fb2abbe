"""The zenoh side of recording and replay: a tap on everything of a world, and a publisher
that puts recorded payloads back (the only zenoh code of ``pmk_net.recording``).

The tap's callbacks run on zenoh's threads, so they only hand ``(key, payload, receive_ns,
kind)`` to the caller's ``deliver`` (which must only enqueue; STYLE.md). ``kind`` is
``"put"``, ``"delete"``, ``"alive"`` or ``"gone"`` (the last two: liveliness tokens of
``pmk/<world>/agents/*`` appearing and disappearing).
"""

from __future__ import annotations

import threading
import time
from typing import Callable

import zenoh

from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.link import delta_subscriber, undeclare_all

__all__ = ["Tap", "TapPublisher", "Deliver"]

Deliver = Callable[[str, bytes, int, str], None]


class Tap:
    """Subscribe to ``pmk/<world>/**`` and to the world's liveliness tokens (the agents'
    camera frames only with ``frames=True``).

    ``with Tap(world, opts, deliver): ...`` — everything seen is handed to ``deliver``.
    """

    def __init__(self, world: str, opts: ZenohOptions, deliver: Deliver, *,
                 session: zenoh.Session | None = None, frames: bool = False) -> None:
        self.world = world
        self._deliver = deliver
        #: camera frames (keys.frames) are passed on only when asked for: they are not knowledge
        self._skip = None if frames else keys.frames_all(world).rstrip("*")
        self._own = session is None
        #: deltas zenoh's recovery reported lost to this tap (fallen out of their publisher's cache)
        self.missed = 0
        self._subs: tuple = ()
        self._live = None
        self.session = zenoh.open(zenoh_config(opts)) if session is None else session
        try:
            # deltas a stall or a partition kept from the tap are recovered from their advanced
            # publishers' caches, as an agent's are (transport/link.py)
            self._subs = delta_subscriber(self.session, keys.world_all(world), self._on_sample, self._on_miss,
                                          opts.recovery)
            self._live = self.session.liveliness().declare_subscriber(
                keys.agents_all(world), self._on_token, history=True)
        except BaseException:
            self.close()
            raise

    def _on_sample(self, sample: zenoh.Sample) -> None:
        key = str(sample.key_expr)
        if self._skip is not None and key.startswith(self._skip):
            return
        kind = "put" if sample.kind == zenoh.SampleKind.PUT else "delete"
        self._deliver(key, sample.payload.to_bytes(), time.time_ns(), kind)

    def _on_token(self, sample: zenoh.Sample) -> None:
        kind = "alive" if sample.kind == zenoh.SampleKind.PUT else "gone"
        self._deliver(str(sample.key_expr), b"", time.time_ns(), kind)

    def _on_miss(self, n: int) -> None:
        self.missed += n  # an int's += under the GIL; read only for reporting

    def fetch_log(self, writer: str, start: int, end: int, timeout: float, deliver: Deliver) -> None:
        """Ask every holder of ``writer``'s graph for its deltas start..end, without waiting:
        each reply is handed to ``deliver`` as ``(key, payload, receive_ns, "log")``, and the
        end of the get as ``(key, b"", receive_ns, "log-done")``."""
        key = keys.log(self.world, writer)

        def on_reply(reply: zenoh.Reply) -> None:
            if reply.ok is not None:
                deliver(str(reply.ok.key_expr), reply.ok.payload.to_bytes(), time.time_ns(), "log")

        def on_done() -> None:
            deliver(key, b"", time.time_ns(), "log-done")

        self.session.get(f"{key}?from={start};to={end}", zenoh.handlers.Callback(on_reply, on_done, indirect=False),
                         consolidation=zenoh.ConsolidationMode.NONE, timeout=timeout)

    def close(self) -> None:
        undeclare_all([*self._subs, self._live])
        self._subs, self._live = (), None
        if self._own and self.session is not None:
            self.session.close()
            self.session = None  # type: ignore[assignment]

    def __enter__(self) -> "Tap":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class TapPublisher:
    """Put payloads on knowledge keys, reliably and with congestion control BLOCK (deltas must
    not be dropped, NOTES.md), and hold liveliness tokens for agents that are replayed."""

    def __init__(self, world: str, opts: ZenohOptions, *, session: zenoh.Session | None = None) -> None:
        self.world = world
        self._own = session is None
        self.session = zenoh.open(zenoh_config(opts)) if session is None else session
        self._pubs: dict[str, zenoh.Publisher] = {}
        self._tokens: dict[str, zenoh.LivelinessToken] = {}

    def _publisher(self, key: str) -> zenoh.Publisher:
        pub = self._pubs.get(key)
        if pub is None:
            info = keys.parse(key)
            if info is None or info.world != self.world:
                raise ValueError(f"{key!r} is not a knowledge key of world {self.world!r}")
            pub = self._pubs[key] = self.session.declare_publisher(
                key, congestion_control=zenoh.CongestionControl.BLOCK,
                reliability=zenoh.Reliability.RELIABLE)
        return pub

    def put(self, key: str, payload: bytes) -> None:
        self._publisher(key).put(payload)

    def matching(self, key: str) -> bool:
        """Whether some subscriber listens on ``key`` (to wait for a recorder or an agent)."""
        return bool(self._publisher(key).matching_status.matching)

    def wait_matching(self, key: str, timeout: float = 10.0) -> bool:
        """Wait until some subscriber listens on ``key``; False after ``timeout`` seconds."""
        pub = self._publisher(key)
        seen = threading.Event()
        listener = pub.declare_matching_listener(lambda status: status.matching and seen.set())
        try:
            if pub.matching_status.matching:
                return True
            return seen.wait(timeout)
        finally:
            listener.undeclare()

    def alive(self, agent: str) -> None:
        key = keys.agent_token(self.world, agent)
        if key not in self._tokens:
            self._tokens[key] = self.session.liveliness().declare_token(key)

    def gone(self, agent: str) -> None:
        token = self._tokens.pop(keys.agent_token(self.world, agent), None)
        if token is not None:
            token.undeclare()

    def close(self) -> None:
        for token in self._tokens.values():
            token.undeclare()
        for pub in self._pubs.values():
            pub.undeclare()
        self._tokens.clear()
        self._pubs.clear()
        if self._own and self.session is not None:
            self.session.close()
            self.session = None  # type: ignore[assignment]

    def __enter__(self) -> "TapPublisher":
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

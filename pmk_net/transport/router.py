"""A host's zenoh router, opened from Python (``mode: "router"`` is what ``zenohd`` does; there
is no ``zenohd`` on PyPI, and a router needs no plugin here).

Agents, the recorder, the world process and query clients of a host are clients of its router;
routers connect to each other (or to a base station's router) and relay for their clients.
A client whose link closed (a stall, a partition, a restarted router) re-dials its router by
itself, and the router accepts it again: docs/deployment.md.

    with Router(ZenohOptions(mode="router", listen=("tcp/0.0.0.0:7447",),
                             connect=("tcp/198.18.0.1:7447",))) as r:
        print(r.endpoints, r.zid)

An endpoint with port 0 is given a free port first, so that the router can say where it
listens (zenoh-python does not report a listener's port).
"""

from __future__ import annotations

import logging
import socket
import threading
from dataclasses import replace
from typing import Any

import zenoh

from pmk_net.errors import TransportError
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.link import open_session

__all__ = ["Router", "concrete_endpoint"]

log = logging.getLogger(__name__)


def concrete_endpoint(endpoint: str) -> str:
    """``tcp/HOST:0`` with a free port of HOST in place of 0; any other endpoint unchanged.

    >>> concrete_endpoint("tcp/127.0.0.1:7447")
    'tcp/127.0.0.1:7447'
    >>> concrete_endpoint("tcp/127.0.0.1:0") != "tcp/127.0.0.1:0"
    True
    """
    proto, _, rest = endpoint.partition("/")
    host, sep, port = rest.rpartition(":")
    if proto not in ("tcp", "udp") or not sep or port != "0":
        return endpoint
    with socket.socket(socket.AF_INET6 if ":" in host.strip("[]") else socket.AF_INET) as s:
        try:
            s.bind((host.strip("[]"), 0))
        except OSError as exc:
            raise TransportError(f"cannot listen on {endpoint}", str(exc)) from None
        return f"{proto}/{host}:{s.getsockname()[1]}"


class Router:
    """Open with ``with`` (or :meth:`open`), :meth:`close` always. ``opts.mode`` must be router."""

    def __init__(self, opts: ZenohOptions) -> None:
        if opts.mode != "router":
            raise ValueError(f"a Router needs zenoh mode 'router', got {opts.mode!r}")
        self.opts = replace(opts, listen=tuple(concrete_endpoint(e) for e in opts.listen))
        self.session: zenoh.Session | None = None
        self._listener: Any = None
        self._lock = threading.Lock()
        #: zid -> "client" | "router" | "peer", of every session linked to this router now
        self.linked: dict[str, str] = {}

    @property
    def endpoints(self) -> tuple[str, ...]:
        return self.opts.listen

    @property
    def zid(self) -> str:
        return str(self.session.info.zid()) if self.session else ""

    def open(self) -> "Router":
        self.session = open_session(self.opts)
        self._listener = self.session.info.declare_transport_events_listener(self._on_transport, history=True)
        return self

    def _on_transport(self, event: Any) -> None:
        zid, kind = str(event.transport.zid), str(event.transport.whatami).lower()
        up = event.kind == zenoh.SampleKind.PUT
        with self._lock:
            if up:
                self.linked[zid] = kind
            else:
                self.linked.pop(zid, None)
        log.info("%s %s %s", kind, zid, "linked" if up else "gone")

    def sessions(self, kind: str | None = None) -> list[str]:
        """The zids linked to this router now (only clients, routers or peers if ``kind``)."""
        with self._lock:
            return sorted(z for z, k in self.linked.items() if kind is None or k == kind)

    def close(self) -> None:
        if self._listener is not None:
            try:
                self._listener.undeclare()
            except zenoh.ZError:  # gone with its session
                pass
            self._listener = None
        if self.session is not None:
            self.session.close()
            self.session = None

    def __enter__(self) -> "Router":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

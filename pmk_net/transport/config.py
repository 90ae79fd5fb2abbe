"""Zenoh configuration: one set of options for every command and process.

The default is a peer on loopback: multicast scouting off, gossip on, explicit endpoints on
127.0.0.1 (NOTES.md: zenoh's defaults leave the machine). ``--config FILE`` loads a JSON5 file
first; the flags then override it.
"""

from __future__ import annotations

import json
import socket
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

__all__ = ["ZenohOptions", "zenoh_config", "DEFAULT_LEASE_MS", "CONNECT_RETRY", "BLOCK_WAIT_BEFORE_CLOSE_US", "free_port",
           "loopback_endpoint"]

DEFAULT_LEASE_MS = 1000
#: microseconds a BLOCK put may wait on a live but slow peer before zenoh closes their link
BLOCK_WAIT_BEFORE_CLOSE_US = 60_000_000
#: how a peer re-dials its connect endpoints after a link to one dropped
CONNECT_RETRY = {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}
MODES = ("peer", "client", "router")


@dataclass(frozen=True, kw_only=True)
class ZenohOptions:
    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    lease_ms: int = DEFAULT_LEASE_MS
    #: extra JSON5 insertions, key path -> value (used for access control and tests)
    extra: tuple[tuple[str, object], ...] = field(default=())

    def __post_init__(self) -> None:
        if self.mode not in MODES:
            raise ValueError(f"zenoh mode {self.mode!r} is not one of {', '.join(MODES)}")
        for endpoint in (*self.listen, *self.connect):
            if "/" not in endpoint:
                raise ValueError(f"zenoh endpoint {endpoint!r} is not of the form tcp/HOST:PORT")

    def to_args(self) -> list[str]:
        """The same options as command-line flags, to start a child process with them."""
        args = ["--mode", self.mode]
        for e in self.listen:
            args += ["--listen", e]
        for e in self.connect:
            args += ["--connect", e]
        if self.config_file:
            args += ["--config", self.config_file]
        return args


def zenoh_config(opts: ZenohOptions) -> zenoh.Config:
    if opts.config_file:
        path = Path(opts.config_file)
        if not path.is_file():
            raise FileNotFoundError(f"zenoh config file {path} does not exist")
        cfg = zenoh.Config.from_file(str(path))
    else:
        cfg = zenoh.Config()
        cfg.insert_json5("scouting/multicast/enabled", "false")
        cfg.insert_json5("scouting/gossip/enabled", "true")
        cfg.insert_json5("timestamping/enabled", json.dumps({"router": True, "peer": True, "client": True}))
        cfg.insert_json5("transport/link/tx/lease", str(opts.lease_ms))
        # a BLOCK put waits this long for a slow peer's queue before zenoh closes the link
        # (default 5 s). Gossip never re-dials a peer it already knew, so a closed link stayed
        # closed: under load, agents lost each other for good (docs/reliability.md). A dead
        # peer's link is closed by the lease anyway; a slow one now gets back-pressure.
        cfg.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close",
                         str(BLOCK_WAIT_BEFORE_CLOSE_US))
        if opts.mode != "client":  # a client keeps failing at open() when nothing listens
            # a peer whose link to a connect endpoint dropped (a lease expired while both
            # lived) dials it again, forever, every 0.25-1 s (zenoh's peer default: 1-4 s)
            cfg.insert_json5("connect/timeout_ms", "-1")
            cfg.insert_json5("connect/exit_on_failure", "false")
            cfg.insert_json5("connect/retry", json.dumps(CONNECT_RETRY))
    cfg.insert_json5("mode", json.dumps(opts.mode))
    listen = list(opts.listen)
    if not listen and not opts.config_file and opts.mode != "client":
        listen = ["tcp/127.0.0.1:0"]
    if listen:
        cfg.insert_json5("listen/endpoints", json.dumps(listen))
    if opts.connect:
        cfg.insert_json5("connect/endpoints", json.dumps(list(opts.connect)))
    for key, value in opts.extra:
        cfg.insert_json5(key, json.dumps(value))
    return cfg


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now (for a seed peer or a test)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def loopback_endpoint(port: int | None = None) -> str:
    """``tcp/127.0.0.1:PORT``, on a free port unless one is given."""
    return f"tcp/127.0.0.1:{port or free_port()}"

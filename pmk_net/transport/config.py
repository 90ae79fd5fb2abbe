"""Zenoh configuration: one set of options for every command and process.

The deployment (docs/deployment.md) is one router per host: agents, the recorder and query
clients are ``client`` sessions of their host's router, and routers connect to each other. A
client's only link is to its router, which re-accepts it whenever it comes back, so a link
that a stall or a partition closed is re-made by construction (a peer mesh re-dials only its
connect endpoints, never a link gossip made: docs/reliability.md). Peers still work, for tests
and single-host runs.

Whatever the mode: multicast scouting off and explicit endpoints (NOTES.md: zenoh's defaults
leave the machine); a listener on 127.0.0.1 unless told otherwise. ``--config FILE`` loads a
JSON5 file instead of these defaults (it is the whole configuration); the flags then override
it.

>>> cfg = zenoh_config(ZenohOptions(mode="client", connect=(DEFAULT_ROUTER,)))
>>> cfg.get_json("connect/endpoints"), cfg.get_json("connect/exit_on_failure")
('["tcp/127.0.0.1:7447"]', 'true')
>>> zenoh_config(ZenohOptions(mode="router")).get_json("listen/endpoints")
'["tcp/127.0.0.1:0"]'
"""

from __future__ import annotations

import json
import socket
from dataclasses import dataclass, field
from pathlib import Path

import zenoh

__all__ = ["ZenohOptions", "zenoh_config", "DEFAULT_LEASE_MS", "CONNECT_RETRY", "BLOCK_WAIT_BEFORE_CLOSE_US",
           "ROUTER_WAIT_BEFORE_CLOSE_US", "CLIENT_CONNECT_TIMEOUT_MS", "DEFAULT_ROUTER_PORT", "DEFAULT_ROUTER",
           "MODES", "file_mode", "free_port", "loopback_endpoint"]

DEFAULT_LEASE_MS = 1000
#: the port a host's router listens on, and where a client looks for it by default
DEFAULT_ROUTER_PORT = 7447
DEFAULT_ROUTER = f"tcp/127.0.0.1:{DEFAULT_ROUTER_PORT}"
#: microseconds a BLOCK put of a client or peer may wait on a live but slow link before zenoh
#: closes it: its one link is to its own host's router, which is never slow for long
BLOCK_WAIT_BEFORE_CLOSE_US = 60_000_000
#: the same for a router, zenoh's default: one slow client or Wi-Fi link must not hold every
#: writer's deltas back for long; the closed link's client re-dials and recovers what it missed
ROUTER_WAIT_BEFORE_CLOSE_US = 5_000_000
#: how a router or peer re-dials a connect endpoint whose link dropped, and a client its router
CONNECT_RETRY = {"period_init_ms": 250, "period_max_ms": 1000, "period_increase_factor": 2}
#: how long a client's open() waits for its router before it fails with a clear error
CLIENT_CONNECT_TIMEOUT_MS = 5_000
MODES = ("peer", "client", "router")


@dataclass(frozen=True, kw_only=True)
class ZenohOptions:
    mode: str = "peer"
    listen: tuple[str, ...] = ()
    connect: tuple[str, ...] = ()
    config_file: str | None = None
    lease_ms: int = DEFAULT_LEASE_MS
    #: a client's wait for its router at open(), in ms (afterwards it re-dials forever)
    connect_timeout_ms: int = CLIENT_CONNECT_TIMEOUT_MS
    #: deltas through zenoh's advanced publisher and subscriber (cache, miss detection and
    #: recovery, docs/deployment.md); off only to measure what they bring (bench/stalls.py)
    recovery: bool = True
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


def _defaults(cfg: zenoh.Config, opts: ZenohOptions) -> None:
    cfg.insert_json5("scouting/multicast/enabled", "false")
    # peers mesh through a seed by gossip; a router's and a client's links are only the ones
    # they are told (connect endpoints, re-dialled forever): a gossiped link is dialled once
    cfg.insert_json5("scouting/gossip/enabled", json.dumps(opts.mode == "peer"))
    cfg.insert_json5("timestamping/enabled", json.dumps({"router": True, "peer": True, "client": True}))
    cfg.insert_json5("transport/link/tx/lease", str(opts.lease_ms))
    # a BLOCK put waits this long for a slow link's queue before zenoh closes the link
    # (default 5 s): a client or peer waits long (back-pressure, not a closed link), a router
    # zenoh's 5 s (docs/reliability.md, docs/deployment.md)
    wait = ROUTER_WAIT_BEFORE_CLOSE_US if opts.mode == "router" else BLOCK_WAIT_BEFORE_CLOSE_US
    cfg.insert_json5("transport/link/tx/queue/congestion_control/block/wait_before_close", str(wait))
    cfg.insert_json5("connect/retry", json.dumps(CONNECT_RETRY))
    if opts.mode == "client":
        # open() fails clearly when no router answers in time; a client that lost its router
        # later re-dials it forever, whatever these say (measured: docs/deployment.md)
        cfg.insert_json5("connect/timeout_ms", str(opts.connect_timeout_ms))
        cfg.insert_json5("connect/exit_on_failure", "true")
    else:
        # open() returns at once and the endpoints are dialled in the background, forever
        cfg.insert_json5("connect/timeout_ms", "-1")
        cfg.insert_json5("connect/exit_on_failure", "false")


def zenoh_config(opts: ZenohOptions) -> zenoh.Config:
    if opts.config_file:
        path = Path(opts.config_file)
        if not path.is_file():
            raise FileNotFoundError(f"zenoh config file {path} does not exist")
        try:
            cfg = zenoh.Config.from_file(str(path))
        except zenoh.ZError as exc:
            raise ValueError(f"zenoh config file {path}: {exc}") from None
    else:
        cfg = zenoh.Config()
        _defaults(cfg, opts)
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


def file_mode(path: str) -> str | None:
    """The mode a zenoh JSON5 config file names, or None when it names none."""
    if not Path(path).is_file():
        raise FileNotFoundError(f"zenoh config file {path} does not exist")
    try:
        mode = json.loads(zenoh.Config.from_file(str(path)).get_json("mode"))
    except zenoh.ZError as exc:
        raise ValueError(f"zenoh config file {path}: {exc}") from None
    return mode if mode in MODES else None


def free_port() -> int:
    """A TCP port on 127.0.0.1 that nothing listens on now (for a seed peer or a test)."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def loopback_endpoint(port: int | None = None) -> str:
    """``tcp/127.0.0.1:PORT``, on a free port unless one is given."""
    return f"tcp/127.0.0.1:{port or free_port()}"

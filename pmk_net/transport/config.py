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

__all__ = ["ZenohOptions", "zenoh_config", "DEFAULT_LEASE_MS", "free_port", "loopback_endpoint"]

DEFAULT_LEASE_MS = 1000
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

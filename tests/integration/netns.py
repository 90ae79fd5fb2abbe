"""Several hosts on one machine: network namespaces joined by veth pairs to a bridge that lives
in a namespace of its own (NOTES.md, "Several hosts on one machine").

    with Hosts(["yumi", "tiago", "ops"]) as hosts:
        hosts.addr["ops"]            # '198.18.0.3'
        hosts.run("yumi")            # ['ip', 'netns', 'exec', 'pmk13-…-yumi']: a prefix for argv
        hosts.cut("tiago")           # its veth's bridge end down: a partition
        hosts.mend("tiago")

Addresses are from 198.18.0.0/15 (reserved for network tests), one /24 on the bridge; no
namespace has a default route, so nothing can leave. Every namespace is named
``pmk13-<pid>-<n>-<host>``: :func:`clean_stale` removes those of processes that are gone (a run
killed before its cleanup), and :meth:`Hosts.close` removes this run's, even after a failure.
The processes started in a namespace must be ended before it is removed (the caller's job).
"""

from __future__ import annotations

import itertools
import os
import shutil
import subprocess
from typing import Iterable

PREFIX = "pmk13-"
NET = "198.18.0"
_count = itertools.count()


def _ip(*args: str, check: bool = True) -> subprocess.CompletedProcess:
    return subprocess.run(["ip", *args], capture_output=True, text=True, check=check, timeout=20)


def unavailable() -> str | None:
    """Why namespaces cannot be made here, or None when they can."""
    if shutil.which("ip") is None:
        return "iproute2's ip is not installed"
    if os.geteuid() != 0:
        return "network namespaces need root (ip netns add)"
    probe = f"{PREFIX}{os.getpid()}-probe"
    made = _ip("netns", "add", probe, check=False)
    if made.returncode != 0:
        return f"ip netns add fails here: {made.stderr.strip()}"
    _ip("netns", "del", probe, check=False)
    return None


def clean_stale() -> list[str]:
    """Remove the namespaces of earlier runs whose process is gone; the names removed."""
    listed = _ip("netns", "list", check=False).stdout.split("\n")
    gone = []
    for line in listed:
        name = line.split(" ")[0]
        if not name.startswith(PREFIX):
            continue
        pid = name[len(PREFIX):].split("-", 1)[0]
        if pid.isdigit() and not os.path.exists(f"/proc/{pid}"):
            _ip("netns", "del", name, check=False)
            gone.append(name)
    return gone


class Hosts:
    def __init__(self, names: Iterable[str]) -> None:
        self.names = list(names)
        if not 1 <= len(self.names) <= 250:
            raise ValueError(f"between 1 and 250 hosts, not {len(self.names)}")
        tag = f"{PREFIX}{os.getpid()}-{next(_count)}"
        self.bridge = f"{tag}-br"
        self.ns = {h: f"{tag}-{h}" for h in self.names}
        self.addr = {h: f"{NET}.{i + 1}" for i, h in enumerate(self.names)}
        self._veth = {h: f"v{i}" for i, h in enumerate(self.names)}
        self._made: list[str] = []

    def open(self) -> "Hosts":
        clean_stale()
        try:
            self._add(self.bridge)
            _ip("-n", self.bridge, "link", "add", "br0", "type", "bridge")
            _ip("-n", self.bridge, "link", "set", "br0", "up")
            for h in self.names:
                ns, veth = self.ns[h], self._veth[h]
                self._add(ns)
                _ip("-n", ns, "link", "set", "lo", "up")
                _ip("-n", self.bridge, "link", "add", veth, "type", "veth", "peer", "name", "eth0", "netns", ns)
                _ip("-n", self.bridge, "link", "set", veth, "master", "br0")
                _ip("-n", self.bridge, "link", "set", veth, "up")
                _ip("-n", ns, "addr", "add", f"{self.addr[h]}/24", "dev", "eth0")
                _ip("-n", ns, "link", "set", "eth0", "up")
                routes = _ip("-n", ns, "route", "show").stdout
                assert "default" not in routes, f"{ns} has a route out: {routes}"
        except BaseException:
            self.close()
            raise
        return self

    def _add(self, ns: str) -> None:
        _ip("netns", "add", ns)
        self._made.append(ns)

    def run(self, host: str) -> list[str]:
        """The argv prefix that runs a command on ``host``."""
        return ["ip", "netns", "exec", self.ns[host]]

    def endpoint(self, host: str, port: int = 7447) -> str:
        return f"tcp/{self.addr[host]}:{port}"

    def cut(self, host: str) -> None:
        """Take ``host``'s link to the bridge down (both ends lose carrier)."""
        _ip("-n", self.bridge, "link", "set", self._veth[host], "down")

    def mend(self, host: str) -> None:
        _ip("-n", self.bridge, "link", "set", self._veth[host], "up")

    def close(self) -> None:
        """Remove every namespace this made (their veths go with them)."""
        for ns in reversed(self._made):
            _ip("netns", "del", ns, check=False)
        self._made.clear()

    def __enter__(self) -> "Hosts":
        return self.open()

    def __exit__(self, *exc: object) -> None:
        self.close()

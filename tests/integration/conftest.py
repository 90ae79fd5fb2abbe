"""Shared fixtures of the integration tests: real zenoh on 127.0.0.1, agents in real processes.

Topology (NOTES.md): the test process holds one seed peer on a free port; every agent listens
on ``tcp/127.0.0.1:0`` and connects to the seed; gossip meshes them. Each test gets its own
world name, so tests sharing the seed never see each other's knowledge.
"""

from __future__ import annotations

import itertools
import json
import os
import queue
import subprocess
import sys
import threading
import time
from pathlib import Path
from typing import Any, Iterator

import pytest
from pmk_net.transport.config import free_port

DRIVER = Path(__file__).with_name("agent_driver.py")
_worlds = itertools.count()



def query_all(client: Any, agent: str, predicate: str, args: dict | None = None, *, expect: int = 1,
              timeout: float = 30.0) -> list:
    """Ask until ``expect`` agents answered: a session that just joined may not yet be linked
    to every peer (gossip connects it within milliseconds, but a get sent before that reaches
    only the peers already linked)."""
    deadline = time.monotonic() + timeout
    while True:
        # a get ends when every known replier answered, so a long timeout costs nothing when
        # all goes well; it covers a first SPARQL query on a loaded machine (rdflib builds its
        # parser then)
        replies = client.query(agent, predicate, args, timeout=15.0)
        if len(replies) >= expect or time.monotonic() > deadline:
            return replies


class DriverProc:
    """An agent in a subprocess (tests/integration/agent_driver.py), commanded by JSON lines."""

    def __init__(self, name: str, world: str, connect: str | None, *extra: str) -> None:
        self.name = name
        where = ["--connect", connect] if connect else []
        self.proc = subprocess.Popen(
            [sys.executable, str(DRIVER), name, "--world", world, *where, *extra],
            stdin=subprocess.PIPE, stdout=subprocess.PIPE, stderr=None, text=True, bufsize=1,
            env={**os.environ, "PYTHONUNBUFFERED": "1"})
        self._lines: queue.Queue[str | None] = queue.Queue()
        self._reader = threading.Thread(target=self._read, daemon=True)
        self._reader.start()
        self.ready = self.next(timeout=30)
        assert self.ready.get("ready"), self.ready

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._lines.put(line)
        self._lines.put(None)

    def next(self, timeout: float) -> dict[str, Any]:
        try:
            line = self._lines.get(timeout=timeout)
        except queue.Empty:
            raise TimeoutError(f"agent {self.name} gave no answer within {timeout} s") from None
        if line is None:
            raise RuntimeError(f"agent {self.name} exited (code {self.proc.poll()})")
        return json.loads(line)

    def send(self, op: str, **fields: Any) -> None:
        """Send a command without waiting (several agents can then work at once); read the
        answer with :meth:`result`."""
        self.proc.stdin.write(json.dumps({"op": op, **fields}) + "\n")
        self.proc.stdin.flush()

    def result(self, timeout: float = 30) -> dict[str, Any]:
        out = self.next(timeout)
        assert out.get("ok"), out
        return out

    def cmd(self, op: str, timeout: float = 30, **fields: Any) -> dict[str, Any]:
        self.send(op, **fields)
        return self.result(timeout)

    def kill(self) -> None:
        self.proc.kill()
        self.proc.wait(10)

    def close(self) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.stdin.write('{"op": "quit"}\n')
                self.proc.stdin.flush()
                self.proc.wait(15)
            except (BrokenPipeError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(10)
        for stream in (self.proc.stdin, self.proc.stdout):
            try:
                stream.close()
            except OSError:
                pass


@pytest.fixture(scope="session")
def seed_endpoint() -> Iterator[str]:
    """A zenoh peer in the test process that every agent and client connects to."""
    import zenoh

    from pmk_net.transport.config import ZenohOptions, zenoh_config

    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))):
        yield endpoint


@pytest.fixture
def world() -> str:
    return f"t{os.getpid()}-{next(_worlds)}"


@pytest.fixture
def spawn(world: str, seed_endpoint: str) -> Iterator[Any]:
    """``spawn("yumi")`` starts an agent process in this test's world; all are closed after."""
    procs: list[DriverProc] = []

    def start(name: str, *extra: str) -> DriverProc:
        p = DriverProc(name, world, seed_endpoint, *extra)
        procs.append(p)
        return p

    yield start
    for p in procs:
        p.close()


@pytest.fixture
def client(world: str, seed_endpoint: str) -> Iterator[Any]:
    """A pmk_net Client of this test's world (a zenoh session in the test process)."""
    from pmk_net.transport.client import Client
    from pmk_net.transport.config import ZenohOptions

    with Client(world, ZenohOptions(connect=(seed_endpoint,))) as c:
        yield c

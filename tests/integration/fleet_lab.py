"""Helpers of the fleet tests (issue 13): routers, agents and a plain watcher as real processes,
each optionally inside a network namespace (``prefix=["ip", "netns", "exec", NS]``).

Every process speaks JSON lines: the agent driver (agent_driver.py), the plain watcher
(plain_watcher.py, nothing of pmk_net) and ``pmk router`` (one ready line).
"""

from __future__ import annotations

import json
import os
import queue
import signal
import subprocess
import sys
import threading
import time
from contextlib import contextmanager
from pathlib import Path
from typing import Any, Callable, Iterator, Sequence

HERE = Path(__file__).parent
DRIVER = HERE / "agent_driver.py"
WATCHER = HERE / "plain_watcher.py"
#: what every writer of these tests writes: delta i+1 of writer w is (PREFIX w/i, pmk:mass, i)
PREFIX = "http://example.org/w/"


class JsonProc:
    """A child process that answers JSON lines; its stderr goes to the test's."""

    def __init__(self, name: str, argv: Sequence[str], *, stdin: bool = True) -> None:
        self.name, self.argv = name, list(argv)
        self.proc = subprocess.Popen(self.argv, stdin=subprocess.PIPE if stdin else subprocess.DEVNULL,
                                     stdout=subprocess.PIPE, stderr=None, text=True, bufsize=1,
                                     env={**os.environ, "PYTHONUNBUFFERED": "1", "PMK_LOG_TAG": name})
        self._lines: queue.Queue[str | None] = queue.Queue()
        threading.Thread(target=self._read, daemon=True).start()

    def _read(self) -> None:
        for line in self.proc.stdout:
            self._lines.put(line)
        self._lines.put(None)

    def line(self, test: Callable[[str], bool], timeout: float) -> str:
        """The next line that ``test`` accepts (the others are skipped)."""
        deadline = time.monotonic() + timeout
        while True:
            try:
                line = self._lines.get(timeout=max(0.01, deadline - time.monotonic()))
            except queue.Empty:
                raise TimeoutError(f"{self.name} said nothing of use within {timeout} s") from None
            if line is None:
                raise RuntimeError(f"{self.name} exited (code {self.proc.poll()})")
            if test(line):
                return line

    def next(self, timeout: float) -> dict[str, Any]:
        """The next JSON line (lines that are not JSON, such as pybullet's banner, are skipped)."""
        return json.loads(self.line(lambda l: l.startswith("{"), timeout))

    def send(self, op: str, **fields: Any) -> None:
        self.proc.stdin.write(json.dumps({"op": op, **fields}) + "\n")
        self.proc.stdin.flush()

    def cmd(self, op: str, timeout: float = 60, **fields: Any) -> dict[str, Any]:
        self.send(op, **fields)
        out = self.next(timeout)
        assert out.get("ok"), (self.name, op, out)
        return out

    def signal(self, sig: int) -> None:
        os.kill(self.proc.pid, sig)

    def close(self, quit_op: bool = True) -> None:
        if self.proc.poll() is None:
            try:
                self.proc.send_signal(signal.SIGCONT)  # a test that failed mid-stall
                if quit_op and self.proc.stdin is not None:
                    self.send("quit")
                else:
                    self.proc.send_signal(signal.SIGTERM)
                self.proc.wait(15)
            except (BrokenPipeError, OSError, subprocess.TimeoutExpired):
                self.proc.kill()
                self.proc.wait(10)
        for stream in (self.proc.stdin, self.proc.stdout):
            try:
                if stream is not None:
                    stream.close()
            except OSError:
                pass


def pmk(*args: str) -> list[str]:
    return [sys.executable, "-m", "pmk_net.cli", *args]


class Fleet:
    """The processes of one test; :meth:`close` ends them all (routers last)."""

    def __init__(self, world: str) -> None:
        self.world = world
        self.procs: list[JsonProc] = []

    def router(self, name: str, listen: str, connect: Sequence[str] = (), prefix: Sequence[str] = ()) -> JsonProc:
        argv = [*prefix, *pmk("router", "--world", self.world, "--listen", listen,
                              *[a for c in connect for a in ("--connect", c)])]
        p = JsonProc(name, argv, stdin=False)
        p.ready = p.next(30)
        assert p.ready.get("ready"), p.ready
        self.procs.append(p)
        return p

    def agent(self, name: str, connect: str, prefix: Sequence[str] = (), *extra: str) -> JsonProc:
        p = JsonProc(name, [*prefix, sys.executable, str(DRIVER), name, "--world", self.world,
                            "--mode", "client", "--connect", connect, *extra])
        self.procs.append(p)
        p.ready = p.next(60)
        assert p.ready.get("ready"), p.ready
        return p

    def watcher(self, connect: str, prefix: Sequence[str] = ()) -> JsonProc:
        p = JsonProc("watcher", [*prefix, sys.executable, str(WATCHER), connect, self.world])
        self.procs.append(p)
        assert p.next(30).get("ready")
        return p

    def recorder(self, connect: str, output: Path, prefix: Sequence[str] = ()) -> JsonProc:
        p = JsonProc("record", [*prefix, *pmk("record", "--world", self.world, "--connect", connect,
                                               "-o", str(output))], stdin=False)
        self.procs.append(p)
        p.line(lambda l: l.startswith("recording world"), 60)
        return p

    def restart(self, old: JsonProc) -> JsonProc:
        """The same command again (a router after kill -9: same name, same endpoints)."""
        self.procs.remove(old)
        old.close(quit_op=False)
        p = JsonProc(old.name, old.argv, stdin=False)
        p.ready = p.next(30)
        self.procs.append(p)
        return p

    def close(self) -> None:
        routers = [p for p in self.procs if p.proc.stdin is None]
        for p in [p for p in self.procs if p not in routers] + routers:
            p.close(quit_op=p.proc.stdin is not None)


@contextmanager
def fleet(world: str) -> Iterator[Fleet]:
    f = Fleet(world)
    try:
        yield f
    finally:
        f.close()


@contextmanager
def stopped(*procs: JsonProc) -> Iterator[None]:
    """SIGSTOP the processes; SIGCONT them on leaving, whatever happened."""
    for p in procs:
        p.signal(signal.SIGSTOP)
    try:
        yield
    finally:
        for p in procs:
            p.signal(signal.SIGCONT)


def start_writing(agents: Sequence[JsonProc], rate: float) -> None:
    for a in agents:
        a.cmd("write_start", rate=rate, prefix=PREFIX)


def stop_writing(agents: Sequence[JsonProc]) -> dict[str, int]:
    """Stop every writer; the seq each reached."""
    for a in agents:
        a.send("write_stop")
    return {a.name: a.next(60)["seq"] for a in agents}


def check_applied_once(agents: Sequence[JsonProc], final: dict[str, int]) -> list[dict]:
    """Every agent's state; each applied every writer's deltas exactly once since it joined
    (the observer's counts, agent_driver.py), and holds exactly ``final``."""
    states = [a.cmd("state") for a in agents]
    for a, st in zip(agents, states):
        assert st["vv"] == final, (a.name, st["vv"], final)
        assert st["twice"] == 0, (a.name, "applied a delta twice", st["twice"])
        joined = a.ready.get("vv", {})
        for w, n in final.items():
            assert st["applied"].get(w, 0) == n - joined.get(w, 0), (a.name, w, st["applied"], final, joined)
    return states


def recorded_seqs(mcap: Path) -> dict[str, list[int]]:
    """Writer -> the seqs of its deltas in a recording, in the order recorded (repeats kept)."""
    import msgpack
    from mcap.reader import make_reader

    out: dict[str, list[int]] = {}
    with open(mcap, "rb") as f:
        for _schema, channel, message in make_reader(f).iter_messages():
            parts = channel.topic.split("/")
            if len(parts) == 4 and parts[2] == "delta":
                out.setdefault(parts[3], []).append(msgpack.unpackb(message.data, raw=False)["seq"])
    return out

"""What the multi-process bench scripts share (bench/fleet.py, bench/load.py): a child's JSON
lines, a parent's handle on a child, the pacing of an offered load, percentiles.

A child prints one JSON object a line on stdout and waits for the parent's word on stdin
between phases ("go", then "bye"), so every process starts and stops each phase together.
"""

from __future__ import annotations

import json
import subprocess
import sys
import time
from typing import Callable, Iterable

__all__ = ["Child", "emit", "paced", "pct"]


def emit(file=None, **fields) -> None:
    """One JSON line to the parent (or to ``file``)."""
    print(json.dumps(fields, default=str), file=file or sys.stdout, flush=True)


def pct(xs: Iterable[float], q: float) -> float:
    """The ``q`` quantile (nearest rank) of ``xs``; NaN when there are none."""
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


def paced(rate: float, seconds: float, step: Callable[[int], object]) -> int:
    """Call ``step(i)`` at ``rate`` per second for ``seconds``; catch up if late, never burst
    ahead. Returns how many calls were made."""
    t0, n = time.monotonic(), int(rate * seconds)
    for i in range(n):
        wait = t0 + i / rate - time.monotonic()
        if wait > 0:
            time.sleep(wait)  # pacing the offered load is the point of the benchmark
        step(i)
    return n


class Child:
    """A child process the parent reads JSON lines from and says words to."""

    def __init__(self, argv: list[str]) -> None:
        self.p = subprocess.Popen(argv, stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, bufsize=1)

    def read(self) -> dict:
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError(f"child exited with {self.p.wait()}")
        return json.loads(line)

    def say(self, text: str = "go") -> None:
        self.p.stdin.write(text + "\n")
        self.p.stdin.flush()

    def end(self, word: str | None = "bye", wait: float = 20) -> bool:
        """Say ``word`` (unless None: said already) and wait ``wait`` seconds; kill the child if
        it is still there. True if it left by itself."""
        left = True
        try:
            if word is not None:
                self.say(word)
            self.p.wait(wait)
        except (OSError, subprocess.TimeoutExpired):
            left = False
            self.p.kill()
            self.p.wait()
        for s in (self.p.stdin, self.p.stdout):
            try:
                s.close()
            except OSError:  # a child killed with our last line still unread
                pass
        return left


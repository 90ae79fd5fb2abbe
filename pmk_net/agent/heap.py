"""Keep the cyclic collector's full passes short while an agent runs in this process.

A full pass walks every tracked container holding the GIL. Over an agent's capped log and fact
history (about 0.9 M tracked objects at the default caps: rdflib terms, triples, intervals) one
took 1.6-2.2 s under load, and zenoh's callbacks waited for it (docs/reliability.md, "Load and
memory"). What an agent holds lives until a cap evicts it and is then freed by reference
counting, not by the collector. So, while an agent runs: every ``FREEZE_PERIOD`` s the young
generations are collected and everything that survived is moved to the permanent generation
(``gc.freeze``), which full passes do not walk; reference counting still frees a frozen object.
The price: a reference cycle that becomes garbage after it was frozen is not collected until
the last agent of the process stops (then everything is unfrozen).

>>> import gc
>>> hold(); gc.get_freeze_count() > 0
True
>>> release(); gc.get_freeze_count()
0
"""

from __future__ import annotations

import gc
import threading
import time

__all__ = ["hold", "tick", "release", "FREEZE_PERIOD"]

#: seconds between freezes: what full passes still walk is at most this long's survivors
FREEZE_PERIOD = 5.0

_lock = threading.Lock()
_holders = 0
_last = 0.0


def _freeze() -> None:
    global _last
    gc.collect(1)  # young cycles die here, not frozen
    gc.freeze()
    _last = time.monotonic()


def hold() -> None:
    """An agent has loaded and joined: freeze what is loaded (a garbage cycle already old
    enough to be in generation 2 waits for :func:`release`)."""
    global _holders
    with _lock:
        _holders += 1
        _freeze()


def tick(now: float | None = None) -> bool:
    """Freeze the survivors if ``FREEZE_PERIOD`` has passed (called from an agent's loop)."""
    with _lock:
        if not _holders or (now if now is not None else time.monotonic()) - _last < FREEZE_PERIOD:
            return False
        _freeze()
        return True


def release() -> None:
    """An agent stopped; the last one gives everything back to the collector."""
    global _holders
    with _lock:
        _holders = max(0, _holders - 1)
        if not _holders:
            gc.unfreeze()

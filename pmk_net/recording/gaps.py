"""What a recording lacks of each writer's deltas, so the recorder can ask the writers' logs.

Zenoh's advanced subscriber recovers most of what a stall or a partition kept from the tap, from
each publisher's cache; but it learns of a lost tail only from a later sample or heartbeat of
the same publisher, and a recorder stopped soon after its router came back may close before
that. The recorder therefore keeps its own account: each writer's seqs recorded since the
first it saw, and the highest seq the world announced for it (its deltas, and every agent's
digest ``vv``). What lies between is asked of ``log/<writer>`` (PROTOCOL.md §6), as a replica
repairs itself, first after a grace period that leaves zenoh's recovery its chance, and once
more, without grace, when the recording stops.

Pure bookkeeping, no zenoh here: :class:`Gaps` says which ranges to ask for; the recorder asks.
"""

from __future__ import annotations

from dataclasses import dataclass, field

__all__ = ["Gaps", "MAX_RANGE"]

#: at most this many seqs in one log request (a reply comes in chunks anyway, PROTOCOL.md §6)
MAX_RANGE = 2_000


@dataclass
class _Writer:
    floor: int  # every seq <= floor is recorded (or came before the recording began)
    above: set[int] = field(default_factory=set)  # recorded seqs > floor + 1
    announced: int = 0  # the highest seq anyone said this writer wrote
    since: float | None = None  # when the writer was first seen incomplete, or None

    def complete(self) -> bool:
        return self.floor >= self.announced


class Gaps:
    """``recorded(w, seq, t)`` and ``announced(w, seq, t)`` as messages arrive; ``due(t)`` the
    ranges to ask for now. A writer's history before the first delta recorded of it is not
    asked for (the recording starts where the recorder joined)."""

    def __init__(self, grace: float = 2.0) -> None:
        self.grace = grace
        self._w: dict[str, _Writer] = {}
        self.asked = 0  # seqs asked for, over the recording

    def recorded(self, writer: str, seq: int, now: float) -> bool:
        """Note ``writer``'s delta ``seq`` recorded; False when it was recorded already."""
        w = self._w.get(writer)
        if w is None:
            w = self._w[writer] = _Writer(floor=seq - 1)
        if seq <= w.floor or seq in w.above:
            return False
        if seq == w.floor + 1:
            w.floor = seq
            while w.floor + 1 in w.above:
                w.floor += 1
                w.above.discard(w.floor)
        else:
            w.above.add(seq)
        self._note(w, seq, now)
        return True

    def announced(self, writer: str, seq: int, now: float) -> None:
        """Someone says ``writer`` wrote up to ``seq`` (a digest's vv entry)."""
        w = self._w.get(writer)
        if w is None:
            return  # a writer never recorded: where its recording would begin is unknown
        self._note(w, seq, now)

    def _note(self, w: _Writer, seq: int, now: float) -> None:
        w.announced = max(w.announced, seq)
        if w.complete():
            w.since = None
        elif w.since is None:
            w.since = now

    def missing(self, writer: str) -> list[tuple[int, int]]:
        """``writer``'s missing seqs as inclusive ranges, in order."""
        w = self._w.get(writer)
        if w is None or w.complete():
            return []
        out, start = [], w.floor + 1
        for s in sorted(w.above):
            if s > start:
                out.append((start, s - 1))
            start = s + 1
        if start <= w.announced:
            out.append((start, w.announced))
        return out

    def due(self, now: float, *, final: bool = False) -> list[tuple[str, int, int]]:
        """The ranges to ask for now: of each writer incomplete for ``grace`` seconds (any
        incomplete writer when ``final``), each range at most :data:`MAX_RANGE` long. A writer
        asked for waits another ``grace`` before it is asked again."""
        out = []
        for name, w in sorted(self._w.items()):
            if w.since is None or (not final and now - w.since < self.grace):
                continue
            for lo, hi in self.missing(name):
                for a in range(lo, hi + 1, MAX_RANGE):
                    b = min(hi, a + MAX_RANGE - 1)
                    out.append((name, a, b))
                    self.asked += b - a + 1
            w.since = now
        return out

    def total_missing(self) -> int:
        return sum(b - a + 1 for name in self._w for a, b in self.missing(name))

    def incomplete(self) -> dict[str, int]:
        """Writer -> the number of its seqs still missing (only writers that lack some)."""
        out = {}
        for name in self._w:
            n = sum(b - a + 1 for a, b in self.missing(name))
            if n:
                out[name] = n
        return out

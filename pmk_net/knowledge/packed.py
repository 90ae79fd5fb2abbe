"""A map of packed triples (:func:`~pmk_net.knowledge.terms.pack`) to int64 values, kept as
sorted columns: what a replica holds one entry a triple of (a writer graph's assertion times,
the history's open intervals) in 20 bytes an entry instead of a dict entry and an int object
(~90 B).

The bulk is in blocks of at most ``BLOCK`` entries, each three packed columns sorted by
(s << BITS | p, o) — ``sp`` (array('q')), ``o`` (array('I')), the value (array('q')) — found
with ``bisect``. A removal marks its entry gone in place (a tombstone); a value changes in
place; a key not in the columns goes to a small dict (the overlay). When the overlay grows
past ``OVERLAY`` entries, :meth:`compact` moves it into the blocks a few blocks at a time
(numpy sorts each merged block; a block past ``BLOCK`` splits), dropping their tombstones,
for at most ``BUDGET_S`` a step: a step runs again after ``STEP`` more new keys, so the work is
spread over the writes that made it and no write holds the caller long.

A map made ``prefixed`` (the merged store's two indexes, :mod:`.idstore`) also answers
:meth:`prefix`: the keys whose first id, or first two ids, are given — a run of the sorted
columns, and the overlay's by a sorted list of its keys. :meth:`insert_columns` takes
many new keys at once (a bulk load): few go through the overlay, many rebuild the columns.

>>> m = PackedMap()
>>> m[5 << 29 | 7] = 10; m[3] = 11; _ = m.compact(None); m[9] = 12; del m[3]
>>> sorted(m.items()), len(m), m.get(3), (5 << 29 | 7) in m, m.blocks()
([(9, 12), (2684354567, 10)], 2, None, True, 1)
>>> from pmk_net.knowledge.terms import pack
>>> ix = PackedMap(prefixed=True); ix[pack(1, 2, 3)] = 0; ix[pack(1, 4, 5)] = 0; ix[pack(2, 2, 3)] = 0
>>> _ = ix.compact(None); ix[pack(1, 2, 9)] = 0
>>> sorted(ix.prefix(1)) == [pack(1, 2, 3), pack(1, 2, 9), pack(1, 4, 5)], ix.prefix(1, 4) == [pack(1, 4, 5)]
(True, True)
"""

from __future__ import annotations

import time
from array import array
from bisect import bisect_left, bisect_right, insort
from typing import Any, Iterable, Iterator

import numpy as np

from pmk_net.knowledge.terms import BITS, MASK

__all__ = ["PackedMap", "GONE", "BLOCK", "OVERLAY"]

_TWO = 2 * BITS

#: a tombstone's value (no time or count is this)
GONE = -(1 << 63)
BLOCK = 4096
OVERLAY = 2048
STEP = 256
BUDGET_S = 0.002
_NO = object()


def _column(kind: str, values: Any) -> array:
    a = array(kind)
    a.frombytes(values.tobytes())
    return a


class _Block:
    __slots__ = ("sp", "o", "v")

    def __init__(self, sp: array, o: array, v: array) -> None:
        self.sp, self.o, self.v = sp, o, v

    def first(self) -> int:
        return (self.sp[0] << BITS) | self.o[0]


class PackedMap:
    """A ``dict`` of packed triples (non-negative, < 2**87) to int64 values (not ``GONE``), in
    columns (module docstring). Not thread-safe; :meth:`copy` is cheap (C-level copies)."""

    def __init__(self, items: Iterable[tuple[int, int]] = (), prefixed: bool = False) -> None:
        self._blocks: list[_Block] = []
        self._firsts: list[int] = []  # each block's first key (live or not): where a key belongs
        self._live = 0  # live entries in the blocks
        self._over: dict[int, int] = {}
        self._next = OVERLAY  # overlay size at which the next compaction step runs
        self.compactions = 0
        self.longest_step_s = 0.0
        #: the overlay's keys in order, if :meth:`prefix` is asked (a few thousand at most: an
        #: insertion's move of the list is a C memmove)
        self._sorted: list[int] | None = [] if prefixed else None
        self.update(items)

    # --- lookups ----------------------------------------------------------------------------
    def _find(self, k: int) -> tuple[_Block | None, int]:
        firsts = self._firsts
        if not firsts:
            return None, -1
        bi = bisect_right(firsts, k) - 1
        if bi < 0:
            return None, -1
        b = self._blocks[bi]
        sp, sps = k >> BITS, b.sp
        lo = bisect_left(sps, sp)
        n = len(sps)
        if lo == n or sps[lo] != sp:
            return None, -1
        o, os_ = k & MASK, b.o
        if os_[lo] == o:  # one value of (s, p), or the first: most lookups end here
            return b, lo
        if lo + 1 == n or sps[lo + 1] != sp:
            return None, -1
        hi = bisect_right(sps, sp, lo + 1)
        j = bisect_left(os_, o, lo + 1, hi)
        if j < hi and os_[j] == o:
            return b, j
        return None, -1

    def get(self, k: int, default: Any = None) -> Any:
        v = self._over.get(k)
        if v is not None:
            return v
        b, j = self._find(k)
        if b is None:
            return default
        v = b.v[j]
        return default if v == GONE else v

    def __getitem__(self, k: int) -> int:
        v = self.get(k, _NO)
        if v is _NO:
            raise KeyError(k)
        return v

    def __contains__(self, k: object) -> bool:
        return type(k) is int and self.get(k) is not None

    def _runs(self, a: int, b: int | None) -> tuple[list[tuple[_Block, int, int]], list[int]]:
        """Where the keys of prefix ``a`` (``a, b``) are: (block, start, end) runs of the columns
        (tombstones included), and the overlay's keys."""
        if self._sorted is None:
            raise TypeError("a prefix search needs a PackedMap made prefixed=True (its overlay in order)")
        lo = (a << _TWO) if b is None else (a << _TWO) | (b << BITS)
        lo_sp = lo >> BITS
        hi_sp = lo_sp + (1 << BITS if b is None else 1)
        runs: list[tuple[_Block, int, int]] = []
        firsts = self._firsts
        if firsts:
            blocks, bi = self._blocks, max(bisect_right(firsts, lo) - 1, 0)
            while bi < len(blocks):
                blk = blocks[bi]
                sps = blk.sp
                j = bisect_left(sps, lo_sp)
                e = bisect_left(sps, hi_sp, j)
                if j < e:
                    runs.append((blk, j, e))
                if e < len(sps):
                    break
                bi += 1
        srt, over = self._sorted, []
        if srt:
            j = bisect_left(srt, lo)
            if j < len(srt) and srt[j] < (hi_sp << BITS):
                over = srt[j:bisect_left(srt, hi_sp << BITS, j)]
        return runs, over

    def prefix(self, a: int, b: int | None = None) -> list[int]:
        """The keys present whose first id is ``a`` (and second ``b``, if given): a run of the
        columns, then the overlay's (a map made ``prefixed`` only)."""
        runs, out = self._runs(a, b)
        for blk, j, e in runs:
            out = [(x << BITS) | y for x, y, v in zip(blk.sp[j:e], blk.o[j:e], blk.v[j:e]) if v != GONE] + out
        return out

    def pairs(self, a: int) -> list[tuple[int, int]]:
        """(second id, third id) of the keys present whose first id is ``a``, without making the
        keys (what a store's pattern of one term reads)."""
        runs, over = self._runs(a, None)
        out = [((k >> BITS) & MASK, k & MASK) for k in over]
        for blk, j, e in runs:
            out += [(x & MASK, y) for x, y, v in zip(blk.sp[j:e], blk.o[j:e], blk.v[j:e]) if v != GONE]
        return out

    def thirds(self, a: int, b: int) -> list[int]:
        """The third ids of the keys present whose first two ids are ``a, b``."""
        runs, over = self._runs(a, b)
        out = [k & MASK for k in over]
        for blk, j, e in runs:
            out += [y for y, v in zip(blk.o[j:e], blk.v[j:e]) if v != GONE]
        return out

    def __len__(self) -> int:
        return self._live + len(self._over)

    def __bool__(self) -> bool:
        return len(self) > 0

    # --- changes ----------------------------------------------------------------------------
    def _new(self, k: int, v: int) -> None:
        """``k``, in neither the columns nor the overlay, goes to the overlay."""
        self._over[k] = v
        if self._sorted is not None:
            insort(self._sorted, k)
        if len(self._over) >= self._next:
            self.compact(BUDGET_S)

    def __setitem__(self, k: int, v: int) -> None:
        over = self._over
        if k in over:
            over[k] = v
            return
        b, j = self._find(k)
        if b is not None:
            if b.v[j] == GONE:
                self._live += 1
            b.v[j] = v
            return
        self._new(k, v)

    def put(self, k: int, v: int) -> int | None:
        """``self[k] = v``, one search: the value it had, None if it had none."""
        over = self._over
        have = over.get(k)
        if have is not None:
            over[k] = v
            return have
        b, j = self._find(k)
        if b is not None:
            have = b.v[j]
            b.v[j] = v
            if have != GONE:
                return have
            self._live += 1
            return None
        self._new(k, v)
        return None

    def setdefault(self, k: int, v: int) -> int:
        """One search: the value of ``k``, set to ``v`` if it had none."""
        over = self._over
        have = over.get(k)
        if have is not None:
            return have
        b, j = self._find(k)
        if b is not None:
            have = b.v[j]
            if have != GONE:
                return have
            b.v[j] = v
            self._live += 1
            return v
        self._new(k, v)
        return v

    def add_new(self, k: int, v: int) -> None:
        """``self[k] = v`` for a ``k`` the caller knows has no value here: no search (a
        tombstone of it in the columns is dropped when its block is merged)."""
        self._new(k, v)

    def insert(self, k: int, v: int) -> bool:
        """Set ``k`` to ``v`` if it had no value (True), else change nothing (False); one search."""
        if k in self._over:
            return False
        b, j = self._find(k)
        if b is not None:
            if b.v[j] != GONE:
                return False
            b.v[j] = v
            self._live += 1
            return True
        self._new(k, v)
        return True

    def pop(self, k: int, default: Any = _NO) -> Any:
        v = self._over.pop(k, None)
        if v is not None:
            srt = self._sorted
            if srt is not None:
                del srt[bisect_left(srt, k)]
            return v
        b, j = self._find(k)
        if b is not None and b.v[j] != GONE:
            v = b.v[j]
            b.v[j] = GONE
            self._live -= 1
            return v
        if default is _NO:
            raise KeyError(k)
        return default

    def __delitem__(self, k: int) -> None:
        self.pop(k)

    def update(self, items: Iterable[tuple[int, int]] | dict) -> None:
        """Set many: a whole graph at once (a bulk load) goes straight into the blocks."""
        if isinstance(items, dict):
            if not len(self) and len(items) >= OVERLAY:  # a whole graph into an empty map: by columns
                self.insert_columns(np.array([k >> BITS for k in items], dtype=np.int64),
                                    np.array([k & MASK for k in items], dtype=np.uint32),
                                    np.fromiter(items.values(), dtype=np.int64, count=len(items)))
                return
            items = items.items()
        over, plain = self._over, self._sorted is None
        for k, v in items:
            if k in over or self._firsts or not plain:
                self[k] = v
            else:
                over[k] = v
        if len(self._over) >= self._next:
            self.compact(None)

    def insert_columns(self, sp: Any, o: Any, v: Any) -> None:
        """Add the keys ``sp << BITS | o`` (numpy int64 and uint32 arrays), none of them here yet,
        with the values ``v`` (int64): a few through the overlay, many (a quarter of the map or
        more, and past ``OVERLAY``) by sorting the whole map's columns again at once."""
        n = len(v)
        if n < OVERLAY or n < len(self) // 4:
            for a, b, x in zip(sp.tolist(), o.tolist(), v.tolist()):
                self[(a << BITS) | b] = x
            return
        parts = [(np.asarray(sp, dtype=np.int64), np.asarray(o, dtype=np.uint32), np.asarray(v, dtype=np.int64))]
        for blk in self._blocks:
            bv = np.frombuffer(blk.v, dtype=np.int64)
            keep = bv != GONE
            parts.append((np.frombuffer(blk.sp, dtype=np.int64)[keep], np.frombuffer(blk.o, dtype=np.uint32)[keep],
                          bv[keep]))
        if self._over:
            ks = list(self._over)
            parts.append((np.array([k >> BITS for k in ks], dtype=np.int64),
                          np.array([k & MASK for k in ks], dtype=np.uint32),
                          np.array(list(self._over.values()), dtype=np.int64)))
        asp, ao, av = (np.concatenate([p[i] for p in parts]) for i in range(3))
        order = np.lexsort((ao, asp))
        self._blocks, self._firsts, self._live = [], [], 0
        self._over.clear()
        if self._sorted is not None:
            self._sorted.clear()
        self._next = OVERLAY
        self._store(0, asp[order], ao[order], av[order])

    # --- reading all --------------------------------------------------------------------------
    def items(self) -> Iterator[tuple[int, int]]:
        for b in list(self._blocks):
            for sp, o, v in zip(b.sp, b.o, b.v):
                if v != GONE:
                    yield (sp << BITS) | o, v
        yield from list(self._over.items())

    def __iter__(self) -> Iterator[int]:
        return (k for k, _ in self.items())

    def keys(self) -> Iterator[int]:
        return iter(self)

    def values(self) -> Iterator[int]:
        return (v for _, v in self.items())

    def __eq__(self, other: object) -> bool:
        if isinstance(other, (PackedMap, dict)):
            return len(self) == len(other) and dict(self.items()) == dict(other.items())
        return NotImplemented

    def __repr__(self) -> str:
        return f"PackedMap({len(self)} entries, {len(self._blocks)} blocks, {len(self._over)} in the overlay)"

    def copy(self) -> "PackedMap":
        """An equal map that this one's later changes do not touch (array and dict copies)."""
        out = PackedMap(prefixed=self._sorted is not None)
        if self._sorted is not None:
            out._sorted = list(self._sorted)
        out._blocks = [_Block(array("q", b.sp), array("I", b.o), array("q", b.v)) for b in self._blocks]
        out._firsts, out._live, out._over = list(self._firsts), self._live, dict(self._over)
        return out

    def blocks(self) -> int:
        return len(self._blocks)

    # --- compaction ------------------------------------------------------------------------------
    def compact(self, budget_s: float | None = BUDGET_S) -> bool:
        """Move the overlay into the blocks, block by block, for at most ``budget_s`` (None: all
        of it); True when the overlay is empty."""
        t0 = time.perf_counter()
        over = self._over
        if over:
            srt = self._sorted
            keys = sorted(over) if srt is None else srt
            firsts, i, n = self._firsts, 0, len(keys)
            while i < n:
                bi = max(bisect_right(firsts, keys[i]) - 1, 0)
                j = bisect_left(keys, firsts[bi + 1], i) if bi + 1 < len(firsts) else n
                group = keys[i:j]
                self._merge(bi, group, [over.pop(k) for k in group])
                i = j
                if budget_s is not None and time.perf_counter() - t0 > budget_s:
                    break
            if srt is not None:
                del srt[:i]
        self.compactions += 1
        self._next = len(over) + (STEP if over else OVERLAY)
        self.longest_step_s = max(self.longest_step_s, time.perf_counter() - t0)
        return not over

    def _merge(self, bi: int, keys: list[int], values: list[int]) -> None:
        """Block ``bi`` takes ``keys`` (sorted, none in it) and drops its tombstones."""
        gsp = np.array([k >> BITS for k in keys], dtype=np.int64)
        go = np.array([k & MASK for k in keys], dtype=np.uint32)
        gv = np.array(values, dtype=np.int64)
        if self._blocks:
            b = self._blocks[bi]
            bv = np.frombuffer(b.v, dtype=np.int64)
            keep = bv != GONE
            self._live -= int(keep.sum())
            sp = np.concatenate([np.frombuffer(b.sp, dtype=np.int64)[keep], gsp])
            o = np.concatenate([np.frombuffer(b.o, dtype=np.uint32)[keep], go])
            v = np.concatenate([bv[keep], gv])
            order = np.lexsort((o, sp))
            sp, o, v = sp[order], o[order], v[order]
            del self._blocks[bi], self._firsts[bi]
        else:
            sp, o, v = gsp, go, gv
        self._store(bi, sp, o, v)

    def _store(self, bi: int, sp: Any, o: Any, v: Any) -> None:
        """Sorted columns become blocks from index ``bi`` on (past BLOCK: equal parts)."""
        self._live += len(v)
        if not len(v):
            return
        size = -(-len(v) // -(-len(v) // BLOCK))
        for n, a in enumerate(range(0, len(v), size)):
            blk = _Block(_column("q", sp[a:a + size]), _column("I", o[a:a + size]), _column("q", v[a:a + size]))
            self._blocks.insert(bi + n, blk)
            self._firsts.insert(bi + n, blk.first())

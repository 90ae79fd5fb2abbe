"""The recorder: everything of a world, tapped from zenoh, written to MCAP by one thread.

Zenoh's callbacks only enqueue (STYLE.md); the thread that calls :meth:`Recorder.run` owns the
MCAP writer, so no lock guards it. What the tap missed of a writer's deltas (zenoh's recovery
had no later sample to reveal it, or it fell out of the publisher's cache) is asked of the
writers' logs, as a replica repairs itself (:mod:`pmk_net.recording.gaps`): during the run
after a grace period, and once more when the recording stops, for at most ``drain`` seconds.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from pmk_net.errors import PmkError
from pmk_net.recording.checkpoint import Checkpointer
from pmk_net.recording.gaps import Gaps
from pmk_net.recording.mcapio import RecordingWriter
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.wire.codec import pack, unpack
from pmk_net.wire.messages import MAX_SNAPSHOT_PAYLOAD, Delta

__all__ = ["Recorder", "RecorderStats"]

log = logging.getLogger(__name__)
#: the writer wakes this often and takes whatever queued meanwhile: one wake-up per batch
#: rather than per message (a wake-up per message cost ~0.1 ms of CPU each, measured)
_BATCH = 0.02
#: seconds of receive time between two checkpoints (docs/recording.md, "Checkpoints")
CHECKPOINT_EVERY = 30.0
#: how often the recorder looks for deltas it lacks, and how long a gap waits for zenoh's own
#: recovery (heartbeats every second, transport/link.py) before the recorder asks the log
GAP_CHECK_S = 1.0
GAP_GRACE_S = 2.0
#: seconds a get on log/<writer> may take
LOG_TIMEOUT_S = 3.0


@dataclass
class RecorderStats:
    started_ns: int = 0
    stopped_ns: int = 0
    received: int = 0
    written: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)
    #: deltas the tap missed and the writers' logs supplied
    backfilled: int = 0
    #: writer -> deltas still missing when the recording stopped (the logs had them not)
    missing: dict[str, int] = field(default_factory=dict)
    #: log replies refused (not msgpack, not a log reply, a delta of another writer)
    refused: int = 0

    def as_metadata(self) -> dict[str, str]:
        out = {"started_ns": str(self.started_ns), "stopped_ns": str(self.stopped_ns),
               "received": str(self.received), "written": str(self.written),
               "backfilled": str(self.backfilled), "refused": str(self.refused)}
        out.update({f"missing.{w}": str(n) for w, n in sorted(self.missing.items())})
        out.update({f"kind.{k}": str(v) for k, v in sorted(self.by_kind.items())})
        return out


class Recorder:
    """``Recorder(world, opts, "logs/run.mcap").run(stop_event)`` records until the event is set."""

    def __init__(self, world: str, opts: ZenohOptions, output: str | os.PathLike[str], *,
                 flush_every: int = 100, flush_interval: float = 0.5, frames: bool = False,
                 checkpoint_every: float | None = CHECKPOINT_EVERY, drain: float = LOG_TIMEOUT_S,
                 backfill: bool = True) -> None:
        self.world, self.opts, self.output = world, opts, output
        self.frames = frames  # also the agents' camera frames (keys.frames), not only knowledge
        self.flush_every, self.flush_interval = flush_every, flush_interval
        self.checkpoint_every = checkpoint_every
        self.stats = RecorderStats()
        self._inbox: queue.SimpleQueue[tuple[str, bytes, int, str]] = queue.SimpleQueue()
        self.drain = drain  # seconds the stop waits for the logs' last replies
        self.gaps = Gaps(GAP_GRACE_S) if backfill else None
        self._asking = 0  # log gets not yet done (the tap's callback counts them down)

    def _deliver(self, key: str, payload: bytes, receive_ns: int, kind: str) -> None:
        self._inbox.put((key, payload, receive_ns, kind))

    def run(self, stop: threading.Event, ready: Callable[[], None] | None = None) -> RecorderStats:
        from pmk_net.transport.tap import Tap  # zenoh loads only when a recording starts

        checkpoints = Checkpointer(self.world, self.checkpoint_every) if self.checkpoint_every else None
        writer = RecordingWriter(self.output, world=self.world, flush_every=self.flush_every,
                                 flush_interval=self.flush_interval, checkpoints=checkpoints)
        self.stats.started_ns = time.time_ns()
        try:
            with Tap(self.world, self.opts, self._deliver, frames=self.frames) as tap:
                if ready is not None:
                    ready()
                next_check = time.monotonic() + GAP_CHECK_S
                while not stop.wait(_BATCH):
                    self._drain(writer)
                    writer.tick()
                    if self.gaps is not None and time.monotonic() >= next_check:
                        self._ask(tap, final=False)
                        next_check = time.monotonic() + GAP_CHECK_S
                self._drain(writer)
                if self.gaps is not None:
                    self._finish_gaps(tap, writer)
            self._drain(writer)  # what arrived before the tap closed
            if self.gaps is not None:
                self.stats.missing = self.gaps.incomplete()
                if self.stats.missing:
                    log.warning("the recording lacks deltas that no log had: %s", self.stats.missing)
        finally:
            self.stats.stopped_ns = time.time_ns()
            writer.finish(self.stats.as_metadata())
        return self.stats

    def _ask(self, tap, final: bool) -> None:
        for writer, start, end in self.gaps.due(time.monotonic(), final=final):
            self._asking += 1
            tap.fetch_log(writer, start, end, LOG_TIMEOUT_S, self._deliver)

    def _finish_gaps(self, tap, writer: RecordingWriter) -> None:
        """At the stop: ask for everything still missing, and write the replies as they come,
        for at most ``drain`` seconds."""
        self._ask(tap, final=True)
        deadline = time.monotonic() + self.drain
        while self._asking > 0 and self.gaps.total_missing() and time.monotonic() < deadline:
            try:
                self._write(writer, self._inbox.get(timeout=_BATCH))
            except queue.Empty:
                pass

    def _drain(self, writer: RecordingWriter) -> None:
        while True:
            try:
                self._write(writer, self._inbox.get_nowait())
            except queue.Empty:
                return

    def _write(self, writer: RecordingWriter, item: tuple[str, bytes, int, str]) -> None:
        key, payload, receive_ns, kind = item
        if kind in ("log", "log-done"):
            self._backfill(writer, key, payload, receive_ns, kind)
            return
        self.stats.received += 1
        if self.gaps is not None and kind == "put":
            self._account(key, payload)
        self._record(writer, key, payload, receive_ns, kind)

    def _record(self, writer: RecordingWriter, key: str, payload: bytes, receive_ns: int, kind: str) -> bool:
        """Write one message and count it; False when the writer kept nothing of it."""
        before = writer.count
        writer.write(key, payload, receive_ns, kind)
        if writer.count == before:
            return False
        self.stats.written += 1
        k = key.split("/", 3)[2] if key.count("/") >= 3 else "other"
        self.stats.by_kind[k] = self.stats.by_kind.get(k, 0) + 1
        return True

    def _account(self, key: str, payload: bytes) -> None:
        """Note a tapped delta's seq, or a digest's vv, in the gaps' account."""
        info = keys.parse(key)
        if info is None or info.kind not in ("delta", "digest"):
            return
        try:
            msg = unpack(payload)
        except PmkError:
            return  # recorded as it came; a replica refuses it, and so will a replay
        now = time.monotonic()
        if info.kind == "delta":
            seq = msg.get("seq")
            if type(seq) is int and seq >= 1 and msg.get("agent") == info.agent:
                self.gaps.recorded(info.agent, seq, now)
        else:
            vv = msg.get("vv")
            if isinstance(vv, dict):
                for w, seq in vv.items():
                    if isinstance(w, str) and type(seq) is int and seq >= 1:
                        self.gaps.announced(w, seq, now)

    def _backfill(self, writer: RecordingWriter, key: str, payload: bytes, receive_ns: int, kind: str) -> None:
        """A log reply for a gap: each delta the recording lacks is written on its writer's
        delta key, as the writer sent it; anything else is refused and counted."""
        if kind == "log-done":
            self._asking -= 1
            return
        info = keys.parse(key)
        if info is None or info.kind != "log":
            self.stats.refused += 1
            return
        try:
            deltas = unpack(payload, limit=MAX_SNAPSHOT_PAYLOAD).get("deltas")
            if not isinstance(deltas, list):
                raise PmkError("a log reply without a list of deltas")
            checked = [(Delta.from_wire(d), d) for d in deltas if isinstance(d, dict)]
        except (PmkError, ValueError) as exc:
            self.stats.refused += 1
            log.warning("a log reply on %s refused: %s", key, exc)
            return
        for d, raw in checked:
            if d.agent != info.agent:
                self.stats.refused += 1
                continue
            if self.gaps.recorded(d.agent, d.seq, time.monotonic()) and \
                    self._record(writer, keys.delta(self.world, d.agent), pack(raw), receive_ns, "put"):
                self.stats.backfilled += 1

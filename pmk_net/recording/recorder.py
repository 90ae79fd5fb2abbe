"""The recorder: everything of a world, tapped from zenoh, written to MCAP by one thread.

Zenoh's callbacks only enqueue (STYLE.md); the thread that calls :meth:`Recorder.run` owns the
MCAP writer, so no lock guards it.
"""

from __future__ import annotations

import logging
import os
import queue
import threading
import time
from dataclasses import dataclass, field
from typing import Callable

from pmk_net.recording.checkpoint import Checkpointer
from pmk_net.recording.mcapio import RecordingWriter
from pmk_net.transport.config import ZenohOptions

__all__ = ["Recorder", "RecorderStats"]

log = logging.getLogger(__name__)
#: the writer wakes this often and takes whatever queued meanwhile: one wake-up per batch
#: rather than per message (a wake-up per message cost ~0.1 ms of CPU each, measured)
_BATCH = 0.02
#: seconds of receive time between two checkpoints (docs/recording.md, "Checkpoints")
CHECKPOINT_EVERY = 30.0


@dataclass
class RecorderStats:
    started_ns: int = 0
    stopped_ns: int = 0
    received: int = 0
    written: int = 0
    by_kind: dict[str, int] = field(default_factory=dict)

    def as_metadata(self) -> dict[str, str]:
        out = {"started_ns": str(self.started_ns), "stopped_ns": str(self.stopped_ns),
               "received": str(self.received), "written": str(self.written)}
        out.update({f"kind.{k}": str(v) for k, v in sorted(self.by_kind.items())})
        return out


class Recorder:
    """``Recorder(world, opts, "logs/run.mcap").run(stop_event)`` records until the event is set."""

    def __init__(self, world: str, opts: ZenohOptions, output: str | os.PathLike[str], *,
                 flush_every: int = 100, flush_interval: float = 0.5, frames: bool = False,
                 checkpoint_every: float | None = CHECKPOINT_EVERY) -> None:
        self.world, self.opts, self.output = world, opts, output
        self.frames = frames  # also the agents' camera frames (keys.frames), not only knowledge
        self.flush_every, self.flush_interval = flush_every, flush_interval
        self.checkpoint_every = checkpoint_every
        self.stats = RecorderStats()
        self._inbox: queue.SimpleQueue[tuple[str, bytes, int, str]] = queue.SimpleQueue()

    def _deliver(self, key: str, payload: bytes, receive_ns: int, kind: str) -> None:
        self._inbox.put((key, payload, receive_ns, kind))

    def run(self, stop: threading.Event, ready: Callable[[], None] | None = None) -> RecorderStats:
        from pmk_net.transport.tap import Tap  # zenoh loads only when a recording starts

        checkpoints = Checkpointer(self.world, self.checkpoint_every) if self.checkpoint_every else None
        writer = RecordingWriter(self.output, world=self.world, flush_every=self.flush_every,
                                 flush_interval=self.flush_interval, checkpoints=checkpoints)
        self.stats.started_ns = time.time_ns()
        try:
            with Tap(self.world, self.opts, self._deliver, frames=self.frames):
                if ready is not None:
                    ready()
                while not stop.wait(_BATCH):
                    self._drain(writer)
                    writer.tick()
            self._drain(writer)  # what arrived before the tap closed
        finally:
            self.stats.stopped_ns = time.time_ns()
            writer.finish(self.stats.as_metadata())
        return self.stats

    def _drain(self, writer: RecordingWriter) -> None:
        while True:
            try:
                self._write(writer, self._inbox.get_nowait())
            except queue.Empty:
                return

    def _write(self, writer: RecordingWriter, item: tuple[str, bytes, int, str]) -> None:
        key, payload, receive_ns, kind = item
        self.stats.received += 1
        before = writer.count
        writer.write(key, payload, receive_ns, kind)
        if writer.count > before:
            self.stats.written += 1
            k = key.split("/", 3)[2] if key.count("/") >= 3 else "other"
            self.stats.by_kind[k] = self.stats.by_kind.get(k, 0) + 1

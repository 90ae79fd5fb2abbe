"""Writing and reading pmk recordings (chunked, zstd) — including files whose writer died.

A writer killed before ``finish()`` leaves no summary; the seeking reader rejects such a file,
but reading it record by record recovers every chunk that was flushed (NOTES.md). So pmk
always reads sequentially and stops quietly at a torn tail, saying so in :class:`ReadReport`.
"""

from __future__ import annotations

import os
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import IO, Iterator

from mcap.records import Channel, Footer, Message, Metadata
from mcap.stream_reader import StreamReader
from mcap.writer import CompressionType, Writer

import pmk_net
from pmk_net.errors import PmkError
from pmk_net.recording.format import (
    LIVELINESS, MESSAGE_ENCODING, PROFILE, PROTOCOL, Entry, channel_metadata, pack_liveliness,
)
from pmk_net.transport import keys

__all__ = ["RecordingWriter", "ReadReport", "read_entries", "read_all", "recover", "RecordingError"]

LIBRARY = f"pmk_net {pmk_net.__version__}"


class RecordingError(PmkError, ValueError):
    """A file that is not a pmk recording, or that cannot be read at all."""

    def __init__(self, path: object, reason: str) -> None:
        self.path, self.reason = path, reason
        super().__init__(f"{path}: {reason}")


class RecordingWriter:
    """Append messages to an MCAP file, one channel per key; a chunk is closed and flushed to
    the OS every ``flush_every`` messages or ``flush_interval`` seconds, so a killed writer
    loses at most the chunk it had open."""

    def __init__(self, output: str | os.PathLike[str] | IO[bytes], *, world: str,
                 flush_every: int = 100, flush_interval: float = 0.5,
                 metadata: dict[str, str] | None = None) -> None:
        self._file = open(output, "wb") if isinstance(output, (str, os.PathLike)) else output
        self._own = isinstance(output, (str, os.PathLike))
        self._writer = Writer(self._file, compression=CompressionType.ZSTD)
        self._writer.start(profile=PROFILE, library=LIBRARY)
        self._writer.add_metadata("pmk", {"protocol": PROTOCOL, "world": world,
                                          "started_ns": str(time.time_ns()), **(metadata or {})})
        self._channels: dict[str, int] = {}
        self._seqs: dict[int, int] = {}
        self.world = world
        self.flush_every, self.flush_interval = flush_every, flush_interval
        self._unflushed = 0
        self._last_flush = time.monotonic()
        self.count = 0
        self._writer.flush()

    def _channel(self, key: str) -> int:
        cid = self._channels.get(key)
        if cid is None:
            cid = self._channels[key] = self._writer.register_channel(
                topic=key, message_encoding=MESSAGE_ENCODING, schema_id=0,
                metadata=channel_metadata(key))
        return cid

    def write(self, key: str, payload: bytes, receive_ns: int, kind: str = "put") -> None:
        """Record one tapped message (``kind`` as the tap gives it: put, alive, gone)."""
        if kind in ("alive", "gone"):
            info = keys.parse(key)
            if info is None or info.kind != LIVELINESS or info.agent is None:
                return
            payload = pack_liveliness(info.agent, kind == "alive", receive_ns)
        elif kind != "put":
            return  # a zenoh DELETE carries no knowledge
        self._add(key, payload, receive_ns)

    def append(self, entry: Entry) -> None:
        """Copy one message of another recording (keeps its receive time)."""
        self._add(entry.key, entry.payload, entry.log_time)

    def _add(self, key: str, payload: bytes, log_time: int) -> None:
        cid = self._channel(key)
        seq = self._seqs[cid] = self._seqs.get(cid, 0) + 1
        self._writer.add_message(channel_id=cid, log_time=log_time, data=payload,
                                 publish_time=log_time, sequence=seq)
        self.count += 1
        self._unflushed += 1
        if self._unflushed >= self.flush_every:
            self.flush()

    def tick(self) -> None:
        """Flush if the open chunk is older than ``flush_interval`` (call when idle)."""
        if self._unflushed and time.monotonic() - self._last_flush >= self.flush_interval:
            self.flush()

    def flush(self) -> None:
        self._writer.flush()
        self._unflushed = 0
        self._last_flush = time.monotonic()

    def finish(self, stats: dict[str, str] | None = None) -> None:
        if stats:
            self._writer.add_metadata("pmk-stats", stats)
        self._writer.finish()
        if self._own:
            self._file.close()


@dataclass
class ReadReport:
    """What reading a file found besides its messages."""

    path: str
    messages: int = 0
    complete: bool = False  # the file ended with a footer (its writer finished)
    error: str | None = None  # why reading stopped early, for a torn file
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)
    channels: dict[int, Channel] = field(default_factory=dict)


def read_entries(path: str | os.PathLike[str], report: ReadReport | None = None) -> Iterator[Entry]:
    """Every message of a recording in file order; a torn tail ends the iteration (the reason
    goes to ``report.error``) instead of raising."""
    report = report if report is not None else ReadReport(str(path))
    try:
        stream = open(path, "rb")
    except OSError as exc:
        raise RecordingError(path, f"cannot open ({exc.strerror})") from None
    with stream:
        records = StreamReader(stream).records
        first = True
        while True:
            try:
                record = next(records)
            except StopIteration:
                return
            except Exception as exc:  # mcap, struct and zstandard each raise their own types
                reason = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
                if first:
                    raise RecordingError(path, f"not an MCAP file ({reason})") from None
                report.error = reason
                return
            first = False
            if isinstance(record, Message):
                channel = report.channels.get(record.channel_id)
                if channel is None:
                    continue
                report.messages += 1
                yield _entry(channel, record)
            elif isinstance(record, Channel):
                report.channels[record.id] = record
            elif isinstance(record, Metadata):
                report.metadata[record.name] = dict(record.metadata)
            elif isinstance(record, Footer):
                report.complete = True


def _entry(channel: Channel, message: Message) -> Entry:
    meta = channel.metadata
    return Entry(log_time=message.log_time, key=channel.topic, kind=meta.get("kind", "other"),
                 agent=meta.get("agent") or None, predicate=meta.get("predicate"),
                 payload=message.data)


def read_all(path: str | os.PathLike[str]) -> tuple[list[Entry], ReadReport]:
    """All messages, sorted by receive time (stable, so one key's order is kept)."""
    report = ReadReport(str(path))
    entries = list(read_entries(path, report))
    entries.sort(key=lambda e: e.log_time)
    return entries, report


def recover(path: str | os.PathLike[str], output: str | os.PathLike[str]) -> ReadReport:
    """Rewrite what can be read of ``path`` (e.g. cut by a killed recorder) as a complete file."""
    if Path(path).resolve() == Path(output).resolve():
        raise RecordingError(output, "recover needs an output file other than its input")
    entries, report = read_all(path)
    meta = report.metadata.get("pmk", {})
    infos = (keys.parse(e.key) for e in entries)
    world = meta.get("world") or next((i.world for i in infos if i is not None), "unknown")
    extra = {k: v for k, v in meta.items() if k not in ("protocol", "world", "started_ns")}
    extra["recovered_from"] = str(path)
    writer = RecordingWriter(output, world=world, flush_every=10_000, metadata=extra)
    for e in entries:
        writer.append(e)
    writer.finish({"recovered_messages": str(len(entries)), "torn": str(report.error or "")})
    return report

"""Writing and reading pmk recordings (chunked, zstd) — including files whose writer died.

A writer killed before ``finish()`` leaves no summary; the seeking reader rejects such a file,
but reading it record by record recovers every chunk that was flushed (NOTES.md). So pmk
always reads sequentially and stops quietly at a torn tail, saying so in :class:`ReadReport`.
The loop over records is pmk's own (the record types are mcap's): the generic reader parses
every message index and builds an object per message, several times the cost of the rest.
"""

from __future__ import annotations

import os
import struct
import time
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path
from typing import IO, Any, Iterator

import zstandard
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Channel, Chunk, Message, Metadata
from mcap.writer import MCAP0_MAGIC
from mcap.writer import CompressionType, Writer

import pmk_net
from pmk_net.errors import PmkError
from pmk_net.recording.format import (
    LIVELINESS, MESSAGE_ENCODING, PROFILE, PROTOCOL, Entry, channel_metadata, pack_liveliness,
)
from pmk_net.transport import keys

__all__ = ["RecordingWriter", "ReadReport", "read_entries", "read_all", "recover", "RecordingError",
           "chunk_entries"]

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
                 metadata: dict[str, str] | None = None, checkpoints: Any = None) -> None:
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
        #: a :class:`~pmk_net.recording.checkpoint.Checkpointer` fed every delta, or None
        self.checkpoints = checkpoints
        self._kinds: dict[str, tuple[str, str | None]] = {}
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
        if self.checkpoints is not None:
            self._checkpoint(key, payload, log_time)
        if self._unflushed >= self.flush_every:
            self.flush()

    def _checkpoint(self, key: str, payload: bytes, log_time: int) -> None:
        kind = self._kinds.get(key)
        if kind is None:
            meta = channel_metadata(key)
            kind = self._kinds[key] = (meta.get("kind", "other"), meta.get("agent") or None)
        if kind[0] == "delta":
            self.checkpoints.take(kind[1], payload, log_time)
        if self.checkpoints.due(log_time):
            self.flush()  # the messages it covers go in chunks before it: a rebuild skips them
            at, name, media_type, data = self.checkpoints.attachment({c: k for k, c in self._channels.items()})
            self._writer.add_attachment(create_time=at, log_time=at, name=name, media_type=media_type, data=data)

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
        data = Path(path).read_bytes()
    except OSError as exc:
        raise RecordingError(path, f"cannot open ({exc.strerror})") from None
    if not data.startswith(MCAP0_MAGIC):
        raise RecordingError(path, "not an MCAP file (no MCAP magic at its start)")
    off, end = len(MCAP0_MAGIC), len(data)
    while off < end:
        if off + 9 > end:
            report.error = "the file ends inside a record header"
            return
        opcode, length = _HEAD.unpack_from(data, off)
        body, off = off + 9, off + 9 + length
        if off > end:
            report.error = f"the file ends inside a record (opcode 0x{opcode:02x}, {length} bytes)"
            return
        try:
            found = _record(opcode, memoryview(data)[body:off], report)
        except Exception as exc:  # mcap, struct and zstandard each raise their own types
            report.error = f"{type(exc).__name__}: {exc}" if str(exc) else type(exc).__name__
            return
        if found:
            report.messages += len(found)
            yield from found
        if report.complete:
            return


def _record(opcode: int, body: memoryview, report: ReadReport) -> list[Entry]:
    """The messages in one top-level record; channels and metadata go to ``report``."""
    if opcode == Opcode.CHUNK:
        return list(_chunk_messages(Chunk.read(ReadDataStream(BytesIO(body))), report))
    if opcode == Opcode.MESSAGE:
        m = Message.read(ReadDataStream(BytesIO(body)), len(body))
        channel = report.channels.get(m.channel_id)
        return [_entry(channel, m.log_time, m.data)] if channel is not None else []
    if opcode == Opcode.CHANNEL:
        ch = Channel.read(ReadDataStream(BytesIO(body)))
        report.channels[ch.id] = ch
    elif opcode == Opcode.METADATA:
        meta = Metadata.read(ReadDataStream(BytesIO(body)))
        report.metadata[meta.name] = dict(meta.metadata)
    elif opcode == Opcode.FOOTER:
        report.complete = True
    return []


_MESSAGE, _CHANNEL = 0x05, 0x04
_HEAD = struct.Struct("<BQ")
_MSG = struct.Struct("<HIQQ")


def chunk_entries(chunk: Chunk, report: ReadReport) -> Iterator[Entry]:
    """The messages of one chunk (channels it defines go to ``report.channels``)."""
    return _chunk_messages(chunk, report)


def _chunk_messages(chunk: Chunk, report: ReadReport) -> Iterator[Entry]:
    """The messages of one chunk; a tight loop over its records, since a run is mostly small
    messages and the generic record reader costs several times the work pmk does per message."""
    data = zstandard.decompress(chunk.data, chunk.uncompressed_size) if chunk.compression == "zstd" \
        else chunk.data if not chunk.compression else None
    if data is None:
        raise RecordingError(report.path, f"chunk compression {chunk.compression!r} is not supported")
    off, end, channels = 0, len(data), report.channels
    while off < end:
        opcode, length = _HEAD.unpack_from(data, off)
        body = off + 9
        off = body + length
        if off > end:
            raise EOFError("a record runs past the end of its chunk")
        if opcode == _MESSAGE:
            cid, _seq, log_time, _pub = _MSG.unpack_from(data, body)
            channel = channels.get(cid)
            if channel is not None:
                yield _entry(channel, log_time, data[body + 22:off])
        elif opcode == _CHANNEL:
            ch = Channel.read(ReadDataStream(BytesIO(data[body:off])))
            channels[ch.id] = ch


def _entry(channel: Channel, log_time: int, payload: bytes) -> Entry:
    meta = channel.metadata
    return Entry(log_time=log_time, key=channel.topic, kind=meta.get("kind", "other"),
                 agent=meta.get("agent") or None, predicate=meta.get("predicate"), payload=payload)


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

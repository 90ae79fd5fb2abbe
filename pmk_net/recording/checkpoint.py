"""Checkpoints: every writer's graph at a moment of a recording, so that the state at time T is
rebuilt from the last checkpoint before T instead of from the first delta (docs/recording.md).

The writer (:class:`Checkpointer`, fed by :class:`~pmk_net.recording.mcapio.RecordingWriter`)
keeps each writer's graph as a replica applies it — seq order, the first of a seq kept,
deltas after a gap held — and every ``every_s`` seconds of receive time closes its chunk and
writes an MCAP attachment ``pmk-checkpoint``: the graphs with their assertion times, the held
deltas, and the channel table, so nothing before it needs to be read again. Files without
checkpoints (older recordings) are rebuilt from the start, as before.

:func:`scan` reads only the top-level records (chunk headers, attachments), never a chunk's
messages; :func:`state_near` then decodes only the chunks after the chosen checkpoint.
"""

from __future__ import annotations

import os
import struct
from dataclasses import dataclass, field
from io import BytesIO
from pathlib import Path

import msgpack
from mcap.data_stream import ReadDataStream
from mcap.opcode import Opcode
from mcap.records import Attachment, Channel, Chunk
from mcap.writer import MCAP0_MAGIC

from pmk_net.errors import PmkError
from pmk_net.recording.format import channel_metadata
from pmk_net.recording.mcapio import ReadReport, RecordingError, chunk_entries
from pmk_net.recording.rebuild import State, WriterGraph, build_from
from pmk_net.recording.wiredelta import Key, WireDecoder, WireDelta, wire_triple
from pmk_net.vocab import PROTOCOL_VERSION, graph_iri

__all__ = ["Checkpointer", "CHECKPOINT", "Scan", "scan", "state_near", "MARGIN_NS"]

CHECKPOINT = "pmk-checkpoint"
MEDIA_TYPE = "application/msgpack"
#: chunks that start this long after T are not read (receive times run nearly in file order)
MARGIN_NS = 5_000_000_000
_HEAD = struct.Struct("<BQ")
_CHUNK_TIMES = struct.Struct("<QQ")


@dataclass
class _Graph:
    seq: int = 0
    triples: dict[Key, int] = field(default_factory=dict)
    held: dict[int, tuple[WireDelta, bytes]] = field(default_factory=dict)


class Checkpointer:
    """Each writer's graph as the recorder writes its deltas; :meth:`encode` is a checkpoint."""

    def __init__(self, world: str, every_s: float) -> None:
        self.world, self.every_ns = world, int(every_s * 1e9)
        self.decoder = WireDecoder()
        self.graphs: dict[str, _Graph] = {}
        self.last_ns: int | None = None  # receive time of the last checkpoint (or first message)
        self.latest_ns = 0
        self.rejected = 0
        self._graph_iris: dict[str, str] = {}

    def take(self, agent: str | None, payload: bytes, log_time: int) -> None:
        """One recorded delta, validated as ``Recording.load`` validates it."""
        self.latest_ns = max(self.latest_ns, log_time)
        if self.last_ns is None:
            self.last_ns = log_time
        try:
            d = self.decoder.delta(payload)
        except PmkError:
            self.rejected += 1
            return
        if d.agent != agent or d.graph != self._graph_iri(d.agent):
            self.rejected += 1
            return
        g = self.graphs.setdefault(d.agent, _Graph())
        if d.seq <= g.seq or d.seq in g.held:
            return
        if d.seq > g.seq + 1:
            g.held[d.seq] = (d, payload)
            return
        _apply(g, d)
        while g.seq + 1 in g.held:
            _apply(g, g.held.pop(g.seq + 1)[0])

    def _graph_iri(self, agent: str) -> str:
        g = self._graph_iris.get(agent)
        if g is None:
            g = graph_iri(self.world, agent)
            if len(self._graph_iris) < 10_000:
                self._graph_iris[agent] = g
        return g

    def due(self, log_time: int) -> bool:
        return self.last_ns is not None and log_time - self.last_ns >= self.every_ns

    def attachment(self, channels: dict[int, str]) -> tuple[int, str, str, bytes]:
        """(receive time, name, media type, bytes) of a checkpoint now; resets the period."""
        at, data = self.encode(channels)
        return at, CHECKPOINT, MEDIA_TYPE, data

    def encode(self, channels: dict[int, str]) -> tuple[int, bytes]:
        """(receive time it stands for, the checkpoint's bytes); resets the period."""
        at = self.last_ns = self.latest_ns
        writers = {}
        for w, g in sorted(self.graphs.items()):
            writers[w] = {"seq": g.seq, "triples": [wire_triple(k) for k in g.triples],
                          "times": list(g.triples.values()), "held": [p for _, p in sorted(g.held.values(),
                                                                                          key=lambda x: x[0].seq)]}
        body = {"v": PROTOCOL_VERSION, "world": self.world, "at": at, "writers": writers,
                "channels": {str(cid): key for cid, key in channels.items()}}
        return at, msgpack.packb(body, use_bin_type=True)


def _apply(g: _Graph, d: WireDelta) -> None:
    for k in d.remove:
        g.triples.pop(k, None)
    for k in d.add:
        g.triples[k] = d.time_ns
    g.seq = d.seq


@dataclass
class Scan:
    """What the top-level records of a file say: chunk positions and times, checkpoints."""

    path: str
    data: bytes
    chunks: list[tuple[int, int, int, int]] = field(default_factory=list)  # (offset, end, start_ns, end_ns)
    checkpoints: list[tuple[int, int, int, int]] = field(default_factory=list)  # (at_ns, offset, end, chunks before)
    start: int = 0
    end: int = 0
    metadata: dict[str, dict[str, str]] = field(default_factory=dict)


def scan(path: str | os.PathLike[str]) -> Scan:
    """Chunk headers and checkpoints of a recording, without decompressing any chunk."""
    try:
        data = Path(path).read_bytes()
    except OSError as exc:
        raise RecordingError(path, f"cannot open ({exc.strerror})") from None
    if not data.startswith(MCAP0_MAGIC):
        raise RecordingError(path, "not an MCAP file (no MCAP magic at its start)")
    out = Scan(str(path), data)
    off, end, first, last = len(MCAP0_MAGIC), len(data), None, 0
    while off + 9 <= end:
        opcode, length = _HEAD.unpack_from(data, off)
        body, nxt = off + 9, off + 9 + length
        if nxt > end:
            break  # a torn tail: what came before stands
        if opcode == Opcode.CHUNK and length >= 16:
            t0, t1 = _CHUNK_TIMES.unpack_from(data, body)
            out.chunks.append((body, nxt, t0, t1))
            first = t0 if first is None else min(first, t0)
            last = max(last, t1)
        elif opcode == Opcode.ATTACHMENT:
            a = Attachment.read(ReadDataStream(BytesIO(memoryview(data)[body:nxt])))
            if a.name == CHECKPOINT:
                out.checkpoints.append((a.log_time, body, nxt, len(out.chunks)))
        elif opcode == Opcode.FOOTER:
            break
        off = nxt
    out.start, out.end = first or 0, last
    return out


def state_near(sc: Scan, t: int) -> tuple[State, dict[str, int]] | None:
    """The state at receive time ``t`` from the last checkpoint at or before it (None when there
    is none), and what it took: messages decoded, chunks skipped."""
    usable = [c for c in sc.checkpoints if c[0] <= t]
    if not usable:
        return None
    at, body, nxt, before = usable[-1]
    a = Attachment.read(ReadDataStream(BytesIO(memoryview(sc.data)[body:nxt])))
    cp = msgpack.unpackb(a.data, raw=False)
    decoder = WireDecoder()
    base, offered = {}, {}
    for w, g in cp["writers"].items():
        keys = decoder.keys(g["triples"], "checkpoint")
        base[w] = WriterGraph(seq=g["seq"], triples=dict(zip(keys, g["times"])))
        offered[w] = [decoder.delta(p) for p in g["held"]]
    report = ReadReport(sc.path)
    report.channels = {int(cid): Channel(id=int(cid), schema_id=0, topic=key, message_encoding="msgpack",
                                         metadata=channel_metadata(key)) for cid, key in cp["channels"].items()}
    decoded = 0
    for off, end, t0, _t1 in sc.chunks[before:]:
        if t0 > t + MARGIN_NS:
            break
        chunk = Chunk.read(ReadDataStream(BytesIO(memoryview(sc.data)[off:end])))
        for e in chunk_entries(chunk, report):
            decoded += 1
            if e.kind == "delta" and e.log_time <= t:
                try:
                    d = decoder.delta(e.payload)
                except PmkError:
                    continue
                if d.agent == e.agent and d.graph == graph_iri(cp["world"], d.agent):
                    offered.setdefault(d.agent, []).append(d)
    state = build_from(cp["world"], t, base, offered, decoder)
    return state, {"checkpoint_ns": at, "decoded": decoded, "chunks_skipped": before,
                   "chunks": len(sc.chunks)}

"""Export a recording's messages one for one as JSON-encoded MCAP with JSON schemas
(``pmk inspect --triples-json``): for anyone who wants the triples themselves in any MCAP tool
(msgpack is not decoded by Foxglove). Terms become N-Triples strings, triples
``{"s", "p", "o"}`` maps; a message that does not decode goes to the ``rejected`` channel with
its reason. The scene, images and plots are ``pmk inspect --foxglove`` (recording/foxglove.py)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from mcap.writer import CompressionType, Writer

from pmk_net.errors import PmkError
from pmk_net.recording.format import LIVELINESS, Entry, as_json, channel_metadata, unpack_liveliness
from pmk_net.recording.load import Recording
from pmk_net.recording.wiredelta import WireDecoder
from pmk_net.transport import keys
from pmk_net.wire.codec import canonical_term
from pmk_net.wire.messages import AnswerRecord, Digest

__all__ = ["export", "SCHEMAS", "REJECTED_TOPIC"]

REJECTED_TOPIC = "rejected"
_NS = {"type": "integer", "minimum": 0}
_NAME = {"type": "string", "pattern": "^[a-z0-9][a-z0-9_-]*$"}
_TRIPLES = {"type": "array", "items": {"type": "object", "required": ["s", "p", "o"],
                                       "additionalProperties": False,
                                       "properties": {k: {"type": "string"} for k in "spo"}}}
_OBJ = {"type": "object"}

SCHEMAS: dict[str, dict[str, Any]] = {
    "delta": {"title": "pmk.Delta", "type": "object", "additionalProperties": False,
              "required": ["agent", "seq", "time_ns", "graph", "add", "remove"],
              "properties": {"agent": _NAME, "seq": {"type": "integer", "minimum": 1}, "time_ns": _NS,
                             "graph": {"type": "string"}, "add": _TRIPLES, "remove": _TRIPLES,
                             "source": {"type": "object", "additionalProperties": {"type": "string"}}}},
    "digest": {"title": "pmk.Digest", "type": "object", "additionalProperties": False,
               "required": ["agent", "time_ns", "ontology", "vv", "hashes"],
               "properties": {"agent": _NAME, "time_ns": _NS, "ontology": {"type": "string"},
                              "vv": {"type": "object", "additionalProperties": {"type": "integer", "minimum": 0}},
                              "hashes": {"type": "object", "additionalProperties":
                                         {"type": "string", "pattern": "^[0-9a-f]{64}$"}}}},
    "answers": {"title": "pmk.AnswerRecord", "type": "object", "additionalProperties": False,
                "required": ["agent", "predicate", "args", "time_ns", "duration_ns"],
                "properties": {"agent": _NAME, "predicate": {"type": "string"}, "args": _OBJ,
                               "time_ns": _NS, "duration_ns": _NS, "reply": _OBJ, "error": _OBJ}},
    LIVELINESS: {"title": "pmk.Liveliness", "type": "object", "additionalProperties": False,
                 "required": ["agent", "alive", "time_ns"],
                 "properties": {"agent": _NAME, "alive": {"type": "boolean"}, "time_ns": _NS}},
    "rejected": {"title": "pmk.Rejected", "type": "object", "additionalProperties": False,
                 "required": ["key", "reason", "size"],
                 "properties": {"key": {"type": "string"}, "reason": {"type": "string"},
                                "size": {"type": "integer", "minimum": 0}}},
}


def _triples(ts) -> list[dict[str, str]]:
    return [{"s": canonical_term(s), "p": canonical_term(p), "o": canonical_term(o)} for s, p, o in ts]


def to_json(e: Entry, decoder: WireDecoder) -> tuple[str, dict[str, Any]]:
    """(schema kind, JSON message) of one recorded message; PmkError when it does not decode."""
    if e.kind == "delta":
        d = decoder.to_delta(decoder.delta(e.payload))
        msg = {"agent": d.agent, "seq": d.seq, "time_ns": d.time_ns, "graph": d.graph,
               "add": _triples(d.add), "remove": _triples(d.remove)}
        if d.source is not None:
            msg["source"] = d.source.to_wire()
        return "delta", msg
    if e.kind == "digest":
        g = Digest.from_msgpack(e.payload)
        return "digest", {"agent": g.agent, "time_ns": g.time_ns, "ontology": g.ontology,
                          "vv": g.vv, "hashes": g.hashes}
    if e.kind == "answers":
        a = AnswerRecord.from_msgpack(e.payload)
        msg = {"agent": a.agent, "predicate": a.predicate, "args": as_json(a.args),
               "time_ns": a.time_ns, "duration_ns": a.duration_ns}
        for name in ("reply", "error"):
            value = getattr(a, name)
            if isinstance(value, dict):
                msg[name] = as_json(value)
        return "answers", msg
    if e.kind == LIVELINESS:
        r = unpack_liveliness(e.payload)
        return LIVELINESS, {"agent": r["agent"], "alive": r["alive"], "time_ns": r["time_ns"]}
    raise PmkError(f"no JSON form for a message of kind {e.kind!r}")


def export(rec: Recording, path: str | Path) -> int:
    """Write ``rec`` to ``path`` as JSON MCAP; returns the number of messages written."""
    decoder = WireDecoder()
    with open(path, "wb") as f:
        w = Writer(f, compression=CompressionType.ZSTD)
        w.start(profile="", library="pmk_net triples-json export")
        schema_ids = {k: w.register_schema(s["title"], "jsonschema", json.dumps(s).encode())
                      for k, s in SCHEMAS.items()}
        channels: dict[str, int] = {}

        def channel(topic: str, kind: str, meta: dict[str, str]) -> int:
            if topic not in channels:
                channels[topic] = w.register_channel(topic, "json", schema_ids[kind], meta)
            return channels[topic]

        n = 0
        for e in rec.entries:
            if e.kind == keys.FRAMES:
                continue  # camera images are no triples: --foxglove shows them
            try:
                kind, msg = to_json(e, decoder)
                cid = channel(e.key, kind, channel_metadata(e.key))
            except PmkError as exc:
                kind, msg = "rejected", {"key": e.key, "reason": str(exc), "size": len(e.payload)}
                cid = channel(REJECTED_TOPIC, kind, {})
            w.add_message(cid, log_time=e.log_time, publish_time=e.log_time,
                          data=json.dumps(msg, allow_nan=False).encode())
            n += 1
        w.finish()
    return n

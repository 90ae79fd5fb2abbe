"""How pmk lays knowledge traffic out in MCAP (docs/recording.md).

One channel per zenoh key, topic = the key, message encoding ``msgpack``, no schema; the
channel's metadata names the protocol and what the key is. Liveliness changes of
``agents/<agent>`` get a channel of that key holding small msgpack records.

>>> meta = channel_metadata(keys.delta("lab", "yumi"))
>>> (meta["protocol"] == PROTOCOL, meta["kind"], meta["agent"])
(True, 'delta', 'yumi')
>>> liveliness_record("yumi", True, 5) == unpack_liveliness(pack_liveliness("yumi", True, 5))
True
"""

from __future__ import annotations

import base64
import math
from typing import Any, NamedTuple

import msgpack

from pmk_net.errors import ProtocolError
from pmk_net.transport import keys
from pmk_net.vocab import NAME_RE, PROTOCOL_VERSION

__all__ = [
    "PROFILE", "PROTOCOL", "MESSAGE_ENCODING", "Entry", "channel_metadata", "liveliness_record",
    "pack_liveliness", "unpack_liveliness", "LIVELINESS", "as_json",
]

PROFILE = "pmk"
PROTOCOL = "/".join((keys.ROOT, str(PROTOCOL_VERSION)))
MESSAGE_ENCODING = "msgpack"
#: the kind of channel that holds liveliness records
LIVELINESS = "agents"


class Entry(NamedTuple):
    """One recorded message: when the recorder received it, on which key, and its bytes."""

    log_time: int
    key: str
    kind: str  # delta, digest, answers, agents, ... (keys.KeyInfo.kind) or "other"
    agent: str | None
    predicate: str | None
    payload: bytes


def channel_metadata(key: str) -> dict[str, str]:
    """What a channel's metadata says about its key (MCAP metadata values are strings)."""
    info = keys.parse(key)
    meta = {"protocol": PROTOCOL, "key": key}
    if info is None:
        meta["kind"] = "other"
        return meta
    meta.update(world=info.world, kind=info.kind, agent=info.agent or "")
    if info.predicate:
        meta["predicate"] = info.predicate
    return meta


def liveliness_record(agent: str, alive: bool, time_ns: int) -> dict[str, object]:
    return {"v": PROTOCOL_VERSION, "agent": agent, "alive": alive, "time_ns": time_ns}


def pack_liveliness(agent: str, alive: bool, time_ns: int) -> bytes:
    return msgpack.packb(liveliness_record(agent, alive, time_ns), use_bin_type=True)


def unpack_liveliness(payload: bytes) -> dict[str, object]:
    """The liveliness record in ``payload``; :class:`ProtocolError` when it is not one."""
    try:
        rec = msgpack.unpackb(payload, raw=False)
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise ProtocolError(f"liveliness record is not msgpack ({type(exc).__name__})") from None
    if not isinstance(rec, dict) or rec.get("v") != PROTOCOL_VERSION:
        raise ProtocolError("liveliness record must be a map with \"v\": 1")
    if not isinstance(rec.get("agent"), str) or not NAME_RE.match(rec["agent"]) \
            or not isinstance(rec.get("alive"), bool) or not isinstance(rec.get("time_ns"), int):
        raise ProtocolError("liveliness record needs agent (name), alive (bool), time_ns (int)")
    return rec


def as_json(value: Any, *, binary: str = "base64") -> Any:
    """A msgpack value as JSON can carry it: map keys as strings, tuples as lists, non-finite
    floats as their ``repr``, IRIs as plain strings, bytes as ``binary`` ("base64" or "hex").

    >>> as_json({1: (b"\\x01", float("nan"))}, binary="hex")
    {'1': ['01', 'nan']}
    """
    if binary not in ("base64", "hex"):
        raise ValueError(f'binary must be "base64" or "hex", not {binary!r}')
    return _as_json(value, binary == "hex")


def _as_json(value: Any, hex_: bool) -> Any:
    if isinstance(value, dict):
        return {str(k): _as_json(v, hex_) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_as_json(v, hex_) for v in value]
    if isinstance(value, (bytes, bytearray)):
        return bytes(value).hex() if hex_ else base64.b64encode(bytes(value)).decode()
    if isinstance(value, float) and not math.isfinite(value):
        return repr(value)
    if isinstance(value, str):
        return str(value)  # an rdflib term (a str subclass) as the plain string
    return value

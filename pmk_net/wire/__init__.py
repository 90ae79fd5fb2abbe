"""The pmk/1 wire format (PROTOCOL.md): pure msgpack codecs, no zenoh."""

from pmk_net.wire.codec import (
    Term, Triple, canonical_line, decode_term, decode_triple, encode_term, encode_triple,
    hex256, pack, triple_hash, unpack,
)
from pmk_net.wire.messages import (
    AnswerRecord, Delta, Digest, KeyedDelta, KeyedSnapshot, LogReply, QueryError, QueryReply, QueryRequest, Snapshot, Source,
)

__all__ = [
    "AnswerRecord", "Delta", "Digest", "KeyedDelta", "KeyedSnapshot", "LogReply", "QueryError", "QueryReply", "QueryRequest",
    "Snapshot", "Source", "Term", "Triple", "canonical_line", "decode_term", "decode_triple",
    "encode_term", "encode_triple", "hex256", "pack", "triple_hash", "unpack",
]

"""An independent reading of PROTOCOL.md §3 and §6, written from the text alone and working on
msgpack values, never on pmk_net's terms: tests hold pmk_net's hashes to it."""

from __future__ import annotations

import hashlib
import math

XSD = "http://www.w3.org/2001/XMLSchema#"


def _q(lex: str) -> str:
    out = []
    for ch in lex:
        out.append({"\\": "\\\\", '"': '\\"', "\n": "\\n", "\r": "\\r"}.get(ch, ch))
    return '"' + "".join(out) + '"'


def term_line(value) -> str:
    if isinstance(value, str):
        return "<" + value + ">"
    if value is True or value is False:
        return _q("true" if value else "false") + "^^<" + XSD + "boolean>"
    if isinstance(value, int):
        return _q(str(value)) + "^^<" + XSD + "integer>"
    if isinstance(value, float):
        if math.isnan(value):
            lex = "NaN"
        elif math.isinf(value):
            lex = "INF" if value > 0 else "-INF"
        else:
            lex = repr(value)
        return _q(lex) + "^^<" + XSD + "double>"
    if len(value) == 1:
        return _q(value[0])
    if len(value) == 2:
        if value[1] == XSD + "string":
            return _q(value[0])
        return _q(value[0]) + "^^<" + value[1] + ">"
    return _q(value[0]) + "@" + value[2]


def line(triple) -> str:
    s, p, o = triple
    return f"{term_line(s)} {term_line(p)} {term_line(o)} ."


def graph_hash(triples) -> str:
    """§6: sum mod 2^256 of the SHA-256 of each distinct triple's line, as 64 hex digits."""
    lines = {line(t) for t in triples}
    total = sum(int(hashlib.sha256(l.encode("utf-8")).hexdigest(), 16) for l in lines) % (1 << 256)
    return f"{total:064x}"

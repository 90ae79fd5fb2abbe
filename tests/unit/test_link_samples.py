"""A sample is read by its key, whichever subscription caught it (transport/link.py).

Under the overload of bench/fleet.py at N = 40, agents were handed digests by their delta
subscription and deltas by their digest one, and refused them as malformed. The callback is
exercised alone here, with a stand-in of zenoh's sample (its key and payload are all it reads);
the payloads are real encodings of generated deltas and digests.
"""

from __future__ import annotations

from dataclasses import dataclass

from hypothesis import given, settings, strategies as st
from rdflib import Literal, URIRef

from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.events import Sample
from pmk_net.transport.link import Link
from pmk_net.vocab import graph_iri
from pmk_net.wire import Delta, Digest

WORLD = "lab"


@dataclass
class _Payload:
    raw: bytes

    def to_bytes(self) -> bytes:
        return self.raw


@dataclass
class _ZenohSample:
    key_expr: str
    payload: _Payload


def _caught(subscription: str, key: str, raw: bytes) -> Sample:
    got: list[object] = []
    link = Link(WORLD, "me", ZenohOptions(), got.append)
    link._on_sample(subscription)(_ZenohSample(key, _Payload(raw)))
    assert len(got) == 1 and isinstance(got[0], Sample)
    return got[0]


names = st.from_regex(r"[a-z][a-z0-9]{0,8}", fullmatch=True)


@settings(max_examples=60, deadline=None)
@given(agent=names, seq=st.integers(1, 10**6), x=st.floats(-10, 10, allow_nan=False),
       kind=st.sampled_from(["delta", "digest"]), caught_by=st.sampled_from(["delta", "digest"]))
def test_a_sample_means_what_its_key_says(agent, seq, x, kind, caught_by) -> None:
    if kind == "delta":
        t = (URIRef(f"http://x/{agent}"), URIRef("http://x/p"), Literal(x))
        raw = Delta(agent=agent, seq=seq, time_ns=seq, graph=graph_iri(WORLD, agent), add=(t,)).to_msgpack()
        key = keys.delta(WORLD, agent)
    else:
        raw = Digest(agent=agent, time_ns=seq, ontology="0" * 64, vv={agent: seq},
                     hashes={agent: "0" * 64}).to_msgpack()
        key = keys.digest(WORLD, agent)
    s = _caught(caught_by, key, raw)
    assert (s.kind, s.agent, s.key, s.payload) == (kind, agent, key, raw)
    assert s.caught_as == (None if caught_by == kind else caught_by)
    decoded = Delta.from_msgpack(s.payload) if s.kind == "delta" else Digest.from_msgpack(s.payload)
    assert decoded.agent == agent


def test_a_key_that_is_no_knowledge_key_keeps_the_subscriptions_kind() -> None:
    s = _caught("digest", "pmk/lab/weird", b"\x80")
    assert (s.kind, s.agent, s.caught_as) == ("digest", "weird", None)

"""Bad payloads on every key and queryable (PROTOCOL.md §7): each gets the protocol's error,
changes nothing, is counted by reason, and the agent keeps running."""

from __future__ import annotations

import time

import msgpack
import zenoh
from rdflib import Literal, URIRef

from conftest import query_all
from pmk_net.transport import keys
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire import Delta


def _pack(obj) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


def _delta(world: str, agent: str, seq: int, **over) -> dict:
    d = Delta(agent=agent, seq=seq, time_ns=time.time_ns(), graph=graph_iri(world, agent),
              add=((URIRef(individual(world, "box1")), PMK.mass, Literal(1.5)),)).to_wire()
    d.update(over)
    return d


def _get(session, selector: str, payload: bytes | None = None) -> list:
    return list(session.get(selector, payload=payload, consolidation=zenoh.ConsolidationMode.NONE, timeout=15))


def _error_of(replies: list) -> dict:
    """The one agent's error reply; identical replies count once (a fresh mesh once answered a
    query twice, see Client.query)."""
    errors = {r.err.payload.to_bytes() for r in replies if r.err is not None}
    assert len(errors) == 1 and all(r.err is not None for r in replies), replies
    return msgpack.unpackb(errors.pop(), raw=False)


def _stats(client, agent: str) -> dict:
    replies = query_all(client, agent, "stats")
    assert len(replies) == 1 and replies[0].reply is not None
    return replies[0].reply.answers[0]


def _wait_rejected(client, agent: str, expected: dict[str, int], timeout: float = 10) -> dict:
    deadline = time.monotonic() + timeout
    while True:
        st = _stats(client, agent)
        if all(st["rejected"].get(k, 0) >= n for k, n in expected.items()) or time.monotonic() > deadline:
            return st


def test_bad_payloads_are_rejected_counted_and_survived(spawn, client, world):
    victim, friend = spawn("victim"), spawn("friend")
    z = client.session
    before = _stats(client, "victim")  # also proves a route to the victim exists
    put = lambda key, payload: z.put(key, payload, congestion_control=zenoh.CongestionControl.BLOCK)
    dk = keys.delta(world, "mallory")
    put(dk, b"\xc1 not msgpack")
    put(dk, _pack([1, 2, 3]))
    put(dk, _pack(_delta(world, "mallory", 1, v=2)))
    put(dk, _pack(_delta(world, "friend", 1)))  # another writer's delta on mallory's key
    put(dk, _pack(_delta(world, "mallory", 1, graph=graph_iri(world, "friend"))))
    put(dk, _pack(_delta(world, "mallory", 1, add=[["_:b0", str(PMK.mass), 1.0]])))
    put(dk, _pack(_delta(world, "mallory", 1, add=[[individual(world, "x"), str(PMK.mass), {"no": 1}]])))
    put(dk, _pack(_delta(world, "mallory", 10**9)))
    put(keys.delta(world, "victim"), _pack(_delta(world, "victim", 1)))  # impersonation
    put(dk, _pack(_delta(world, "mallory", 1, source={"note": "x" * (9 << 20)})))  # over the 8 MiB limit
    put(keys.digest(world, "mallory"), _pack({"v": 1, "agent": "mallory"}))
    put(keys.digest(world, "mallory"), _pack({"v": 1, "agent": "eve", "time_ns": 1, "ontology": "0" * 64,
                                              "vv": {}, "hashes": {}}))
    token = z.liveliness().declare_token(f"pmk/{world}/agents/Not_A_Name")
    expected = {"delta/protocol_error": 3, "delta/unsupported_version": 1, "delta/wrong_writer": 2,
                "delta/bad_term": 2, "delta/impersonation": 1, "delta/payload_too_large": 1, "digest/protocol_error": 1,
                "digest/wrong_writer": 1, "agents/bad_name": 1}
    st = _wait_rejected(client, "victim", expected)
    for reason, n in expected.items():
        assert st["rejected"].get(reason, 0) == n + before["rejected"].get(reason, 0), (reason, st["rejected"])
    assert "mallory" not in st["vv"] and st["vv"] == before["vv"] and st["hashes"] == before["hashes"]
    token.undeclare()

    # queryables: the §5 error codes
    q = keys.query(world, "victim", "sparql")
    assert _error_of(_get(z, q, b"\x92garbage"))["error"] == "bad_request"
    assert _error_of(_get(z, q, _pack({"v": 7, "args": {}})))["error"] == "bad_request"
    assert _error_of(_get(z, q, _pack({"v": 1, "args": {"query": "DELETE WHERE { ?s ?p ?o }"}})))["error"] == "bad_request"
    assert _error_of(_get(z, q, _pack({"v": 1, "args": {}})))["error"] == "bad_request"
    err = _error_of(_get(z, keys.query(world, "victim", "no-such")))
    assert err["error"] == "unknown_predicate" and err["agent"] == "victim"
    err = _error_of(_get(z, keys.query(world, "victim", "placement-region") + "?artifact=nothing-here"))
    assert err["error"] == "unknown_individual" and "nothing-here" in err["message"]
    assert _error_of(_get(z, keys.query(world, "victim", "*")))["error"] == "bad_request"
    assert _error_of(_get(z, keys.snapshot(world, "victim"), b"\x00\x01"))["error"] == "bad_request"
    friend_seq = friend.cmd("assert", add=[[individual(world, "cup2"), str(PMK.mass), 0.2]])["seq"]
    victim.cmd("wait", vv={"friend": friend_seq})
    for sel in ("?from=abc", "?from=0", "?from=3;to=2"):
        replies = _get(z, keys.log(world, "friend") + sel)  # both hold friend's graph: both refuse
        errors = [msgpack.unpackb(r.err.payload.to_bytes(), raw=False) for r in replies if r.err is not None]
        assert len(errors) == len(replies) >= 2 and {e["error"] for e in errors} == {"bad_request"}, sel
        assert {e["agent"] for e in errors} == {"victim", "friend"}

    # a digest that holds friend's graph at the same seq with another hash is a divergence
    put(keys.digest(world, "mallory"), _pack({"v": 1, "agent": "mallory", "time_ns": 1, "ontology": "0" * 64,
                                              "vv": {"friend": friend_seq}, "hashes": {"friend": "f" * 64}}))
    assert _wait_rejected(client, "victim", {"digest/hash_mismatch": 1})["rejected"]["digest/hash_mismatch"] == 1

    # still running: the friend's fact arrived and is answered; the counters say what happened
    replies = client.query("victim", "sparql", {"query": f"ASK {{ <{individual(world, 'cup2')}> ?p ?o }}"}, timeout=15)
    assert replies[0].reply.answers == [{"boolean": True}]
    st = _stats(client, "victim")
    assert st["rejected"].get("query/protocol_error", 0) + st["rejected"].get("query/unsupported_version", 0) >= 2
    assert st["rejected"].get("snapshot/protocol_error", 0) == 1
    assert st["rejected"].get("log/bad_arguments", 0) == 3
    assert st["counters"]["queries.error.unknown_predicate"] >= 1

"""A client written from PROTOCOL.md alone — plain zenoh and msgpack, nothing from pmk_net —
joins a world as a writer of its own, asks a predicate, reads the answer record and checks a
digest hash it computed itself (§3–§6)."""

from __future__ import annotations

import hashlib
import json
import queue
import time

import msgpack
import zenoh

WORLD_BASE = "https://w3id.org/pmk-net/world/"
XSD = "http://www.w3.org/2001/XMLSchema#"


def _session(seed: str) -> zenoh.Session:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"peer"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("listen/endpoints", json.dumps(["tcp/127.0.0.1:0"]))
    cfg.insert_json5("connect/endpoints", json.dumps([seed]))
    return zenoh.open(cfg)


def _quote(lex: str) -> str:
    return '"' + lex.replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n").replace("\r", "\\r") + '"'


def _canonical(term) -> str:
    if isinstance(term, str):
        return f"<{term}>"
    if isinstance(term, bool):
        return f'"{str(term).lower()}"^^<{XSD}boolean>'
    if isinstance(term, int):
        return f'"{term}"^^<{XSD}integer>'
    if isinstance(term, float):
        return f'"{term!r}"^^<{XSD}double>'
    if len(term) == 1:
        return _quote(term[0])
    if len(term) == 3:
        return f"{_quote(term[0])}@{term[2]}"
    return f"{_quote(term[0])}^^<{term[1]}>"


def _graph_hash(triples) -> str:
    total = 0
    for s, p, o in triples:
        line = f"{_canonical(s)} {_canonical(p)} {_canonical(o)} ."
        total += int.from_bytes(hashlib.sha256(line.encode("utf-8")).digest(), "big")
    return format(total % (1 << 256), "064x")


def _ask(session, key: str, args: dict, timeout: float = 15.0) -> list:
    payload = msgpack.packb({"v": 1, "args": args}, use_bin_type=True)
    return list(session.get(key, payload=payload, consolidation=zenoh.ConsolidationMode.NONE, timeout=timeout))


def test_plain_client_writes_asks_and_checks_the_digest(spawn, world, seed_endpoint):
    agent = spawn("keeper")
    me = "outsider"
    base = f"{WORLD_BASE}{world}/"
    s_iri, label, note = base + "mug3", "http://www.w3.org/2000/01/rdf-schema#label", base + "note"
    triples = [[s_iri, "https://w3id.org/pmk-net/pmk#mass", 0.3],
               [s_iri, label, ["a \"blue\"\nmug", None, "en"]],
               [s_iri, note, ["plain\\text"]],
               [s_iri, base + "count", 3],
               [s_iri, base + "fragile", True],
               [s_iri, base + "made", ["2026-01-02", XSD + "date"]]]
    digests, records = queue.Queue(), queue.Queue()
    with _session(seed_endpoint) as z:
        z.declare_subscriber(f"pmk/{world}/digest/keeper", lambda smp: digests.put(smp.payload.to_bytes()))
        z.declare_subscriber(f"pmk/{world}/answers/keeper/sparql", lambda smp: records.put(smp.payload.to_bytes()))
        # a route to the agent exists once it answers; then publish the delta (reliable, BLOCK)
        deadline = time.monotonic() + 30
        while not _ask(z, f"pmk/{world}/query/keeper/sparql", {"query": "ASK { ?s ?p ?o }"}):
            assert time.monotonic() < deadline, "the agent never answered"
        delta = {"v": 1, "agent": me, "seq": 1, "time_ns": time.time_ns(), "graph": f"{base}graph/{me}",
                 "add": triples, "remove": [], "source": {"note": "written by hand"}}
        z.put(f"pmk/{world}/delta/{me}", msgpack.packb(delta, use_bin_type=True),
              congestion_control=zenoh.CongestionControl.BLOCK)
        # the agent's digest soon holds our graph with the hash we compute ourselves
        expected = _graph_hash(triples)
        while True:
            d = msgpack.unpackb(digests.get(timeout=10), raw=False)
            assert d["v"] == 1 and d["agent"] == "keeper"
            if d["vv"].get(me) == 1:
                break
        assert d["hashes"][me] == expected
        # ask a predicate over our fact and read the answer, in the protocol's encoding
        query = f"SELECT ?l WHERE {{ <{s_iri}> <{label}> ?l }}"
        replies = _ask(z, f"pmk/{world}/query/keeper/sparql", {"query": query})
        # one answer (identical duplicates tolerated: a fresh mesh once answered a query twice)
        assert replies and all(r.ok is not None for r in replies)
        assert len({r.ok.payload.to_bytes() for r in replies}) == 1
        assert str(replies[0].ok.key_expr) == f"pmk/{world}/query/keeper/sparql"
        reply = msgpack.unpackb(replies[0].ok.payload.to_bytes(), raw=False)
        assert reply["v"] == 1 and reply["predicate"] == "sparql" and reply["agent"] == "keeper"
        assert reply["vv"][me] == 1
        assert reply["answers"] == [{"l": ["a \"blue\"\nmug", None, "en"]}]
        # the answer record of that query was put on answers/keeper/sparql
        while True:
            rec = msgpack.unpackb(records.get(timeout=5), raw=False)
            if rec["args"].get("query") == query:
                break
        assert rec["agent"] == "keeper" and rec["reply"]["answers"] == reply["answers"]
        assert rec["duration_ns"] >= 0 and rec["time_ns"] > 0
        # the agent serves our writer's log from its replica
        logged = list(z.get(f"pmk/{world}/log/{me}?from=1;to=1", consolidation=zenoh.ConsolidationMode.NONE, timeout=5))
        ok = [msgpack.unpackb(r.ok.payload.to_bytes(), raw=False) for r in logged if r.ok is not None]
        assert [d["seq"] for rep in ok for d in rep["deltas"]] == [1]
        assert ok[0]["deltas"][0]["add"] == triples
        # a gap: we publish seq 3 only; the agent holds it and fetches seq 2 from log/outsider,
        # which we serve ourselves, as any replica holding our graph would
        later = [[s_iri, base + "count", 4]], [[s_iri, base + "count", 3]]
        d2 = {**delta, "seq": 2, "time_ns": time.time_ns(), "add": later[0], "remove": later[1]}
        d3 = {**delta, "seq": 3, "time_ns": time.time_ns() + 1, "add": [[s_iri, base + "lid", True]], "remove": []}
        asked = queue.Queue()

        def serve_log(q):
            with q:
                asked.put(dict(q.parameters))
                q.reply(f"pmk/{world}/log/{me}", msgpack.packb({"v": 1, "agent": me, "deltas": [d2]}, use_bin_type=True))

        z.declare_queryable(f"pmk/{world}/log/{me}", serve_log)
        z.put(f"pmk/{world}/delta/{me}", msgpack.packb(d3, use_bin_type=True),
              congestion_control=zenoh.CongestionControl.BLOCK)
        assert asked.get(timeout=10) == {"from": "2", "to": "2"}
        final = [t for t in triples if t != later[1][0]] + later[0] + d3["add"]
        while True:
            d = msgpack.unpackb(digests.get(timeout=10), raw=False)
            if d["vv"].get(me) == 3:
                break
        assert d["hashes"][me] == _graph_hash(final)
        # an error reply is §5's map
        bad = _ask(z, f"pmk/{world}/query/keeper/no-such-predicate", {})
        assert bad and all(r.err is not None for r in bad)
        err = msgpack.unpackb(bad[0].err.payload.to_bytes(), raw=False)
        assert err["v"] == 1 and err["error"] == "unknown_predicate" and err["message"]

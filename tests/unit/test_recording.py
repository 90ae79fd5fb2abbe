"""Recording on disk: the MCAP layout, torn files and their recovery, the rebuild against a
replica fed the same deltas, rejected messages, summary, replay pacing, exports."""

from __future__ import annotations

import json
import random
import shutil

import jsonschema
import msgpack
import pytest
from mcap.reader import make_reader
from rdflib import Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.errors import BadArguments, ProtocolError
from pmk_net.knowledge.replica import Replica
from pmk_net.recording import inspect as ops
from pmk_net.recording.triples_json import export
from pmk_net.recording.format import PROTOCOL, channel_metadata, pack_liveliness, unpack_liveliness
from pmk_net.recording.load import Recording
from pmk_net.recording.wiredelta import WireDecoder
from pmk_net.recording.mcapio import RecordingError, RecordingWriter, read_all, recover
from pmk_net.recording.rebuild import state_at, state_at_vv
from pmk_net.recording.replay import replay
from pmk_net.recording.summary import summarise
from pmk_net.recording.timeline import draw
from pmk_net.transport import keys
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire import AnswerRecord, Delta

W = "rtest"


def _deltas(agent: str, n: int, seed: int) -> list[Delta]:
    rng, r = random.Random(seed), Replica(W, agent, functional=[PMK.positionX])
    objs = [URIRef(individual(W, f"{agent}{i}")) for i in range(5)]
    out = []
    for i in range(n):
        o = rng.choice(objs)
        old = [t for t in r.triples(agent) if t[0] == o]
        add = [(o, PMK.positionX, Literal(repr(rng.random()), datatype=XSD.double)),
               (o, PMK.colour, Literal(rng.choice(["red", "blue"])))]
        out.append(r.commit(add=add, remove=old[: rng.randint(0, len(old))], time_ns=1_000 + i))
    return out


def _write(path, items, *, finish=True, flush_every=100):
    """items: (log_time, key, payload, kind)."""
    w = RecordingWriter(path, world=W, flush_every=flush_every)
    for t, key, payload, kind in items:
        w.write(key, payload, t, kind)
    if finish:
        w.finish()
    return w


def _run(n=60):
    """Two writers' deltas interleaved, with a duplicate and two of a's deltas swapped."""
    a, b = _deltas("a", n, 1), _deltas("b", n, 2)
    items, t = [], 10_000
    for da, db in zip(a, b):
        for d in (da, db):
            t += 1000
            items.append((t, keys.delta(W, d.agent), d.to_msgpack(), "put"))
    items.insert(5, items[3])  # a duplicate delivery
    (t10, k10, p10, _), (t12, k12, p12, _) = items[10], items[12]
    items[10], items[12] = (t10, k12, p12, "put"), (t12, k10, p10, "put")  # delivered out of order
    return a, b, items


def test_channels_are_per_key_msgpack_schemaless_and_mcap_reads_them(tmp_path):
    a, b, items = _run(20)
    items.append((10**6, keys.agent_token(W, "a"), b"", "alive"))
    path = tmp_path / "r.mcap"
    _write(path, items)
    with open(path, "rb") as f:
        reader = make_reader(f)
        assert reader.get_header().profile == "pmk"
        got = [(c.topic, c.message_encoding, c.schema_id, c.metadata, m.data) for s, c, m in reader.iter_messages()]
    assert len(got) == len(items)
    assert {t for t, *_ in got} == {keys.delta(W, "a"), keys.delta(W, "b"), keys.agent_token(W, "a")}
    assert all(enc == "msgpack" and sid == 0 and meta["protocol"] == PROTOCOL for _, enc, sid, meta, _ in got)
    live = [unpack_liveliness(d) for t, *_, d in got if t == keys.agent_token(W, "a")]
    assert live == [{"v": 1, "agent": "a", "alive": True, "time_ns": 10**6}]
    assert channel_metadata(keys.answers(W, "a", "spatial"))["predicate"] == "spatial"


def test_a_writer_killed_before_finish_loses_only_the_open_chunk(tmp_path):
    _, _, items = _run(130)  # 261 messages
    path, cut = tmp_path / "live.mcap", tmp_path / "cut.mcap"
    w = _write(path, items, finish=False, flush_every=100)
    shutil.copy(path, cut)  # what a kill -9 leaves: two flushed chunks, one open
    w.finish()
    with open(cut, "rb") as f, pytest.raises(Exception):
        list(make_reader(f).iter_messages())  # the summary-reading reader gives up
    entries, report = read_all(cut)
    assert len(entries) == 200 and not report.complete
    assert [e.payload for e in entries] == [p for _, _, p, _ in sorted(items, key=lambda i: i[0])][:200]
    fixed = tmp_path / "fixed.mcap"
    recover(cut, fixed)
    with open(fixed, "rb") as f:
        assert sum(1 for _ in make_reader(f).iter_messages()) == 200
    # a tail torn inside a chunk record
    data = path.read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: len(data) // 2])
    entries, report = read_all(torn)
    assert 0 < len(entries) < len(items) and report.error


def test_a_file_that_is_not_mcap_is_a_clear_error(tmp_path):
    bad = tmp_path / "x.mcap"
    bad.write_bytes(b"hello, not mcap")
    with pytest.raises(RecordingError, match="not an MCAP file"):
        read_all(bad)
    with pytest.raises(RecordingError, match="cannot open"):
        read_all(tmp_path / "missing.mcap")
    with pytest.raises(RecordingError, match="other than its input"):
        recover(bad, bad)


def _replica_of(items, until):
    """What a replica that received the same payloads up to ``until`` holds (independent path)."""
    r = Replica(W, "observer")
    for t, key, payload, kind in sorted(items, key=lambda i: i[0]):
        if t <= until and kind == "put" and keys.parse(key).kind == "delta":
            try:
                d = Delta.from_msgpack(payload)
            except ProtocolError:
                continue
            if d.agent == keys.parse(key).agent:  # §4: only the writer's own key
                r.offer(d)
    return r


def test_rebuild_at_any_time_equals_a_replica_fed_the_same_deltas(tmp_path):
    a, b, items = _run(60)
    path = tmp_path / "r.mcap"
    _write(path, items)
    rec = Recording.load(path)
    for t in sorted({i[0] for i in items})[::7] + [rec.end]:
        state, r = state_at(rec, t), _replica_of(items, t)
        assert state.vv() == r.vv() and state.hashes() == r.hashes()
        assert state.triples("a") == r.triples("a") and state.triples("b") == r.triples("b")
    assert state_at(rec, rec.end).vv() == {"a": 60, "b": 60}
    vv = {"a": 17, "b": 40}
    assert state_at_vv(rec, vv).hashes() == {"a": _hash_after(a, 17), "b": _hash_after(b, 40)}
    with pytest.raises(LookupError, match="lacks delta 61"):
        state_at_vv(rec, {"a": 61})


def _hash_after(deltas, n):
    r = Replica(W, "x")
    for d in deltas[:n]:
        r.offer(d)
    return r.hashes()[deltas[0].agent]


def test_a_gap_holds_later_deltas_as_a_replica_would(tmp_path):
    a = _deltas("a", 10, 3)
    items = [(1000 + i, keys.delta(W, "a"), d.to_msgpack(), "put") for i, d in enumerate(a) if d.seq != 4]
    _write(tmp_path / "g.mcap", items)
    rec = Recording.load(tmp_path / "g.mcap")
    state = state_at(rec, rec.end)
    assert state.vv() == {"a": 3} and state.writers["a"].held == 6
    assert summarise(rec)["writers"]["a"]["gaps"] == [(4, 4)]


def test_rejected_messages_are_counted_with_reasons_and_change_nothing(tmp_path):
    a = _deltas("a", 3, 4)
    forged = Delta(agent="b", seq=1, time_ns=5, graph=graph_iri(W, "b"), add=a[0].add)
    blank = msgpack.packb({**a[1].to_wire(), "seq": 9, "add": [["_:b0", str(PMK.colour), ["x"]]]})
    items = [(1, keys.delta(W, "a"), a[0].to_msgpack(), "put"),
             (2, keys.delta(W, "a"), forged.to_msgpack(), "put"),     # b's delta on a's key
             (3, keys.delta(W, "a"), b"\xc1garbage", "put"),
             (4, keys.delta(W, "a"), msgpack.packb({**a[1].to_wire(), "v": 2}), "put"),
             (5, keys.delta(W, "a"), blank, "put"),
             (6, keys.digest(W, "a"), b"\x00", "put"),
             (7, keys.agent_token(W, "a"), b"", "gone"),
             (8, keys.delta(W, "a"), a[1].to_msgpack(), "put")]
    _write(tmp_path / "bad.mcap", items)
    rec = Recording.load(tmp_path / "bad.mcap")
    reasons = [r.reason for r in rec.rejected]
    assert len(reasons) == 5
    assert any("on the key of a" in x for x in reasons) and any("blank node" in x for x in reasons)
    assert any("unsupported protocol version 2" in x for x in reasons)
    assert state_at(rec, rec.end).hashes() == _replica_of(items, 99).hashes()
    assert summarise(rec)["rejected"] == 5 and rec.membership[0].alive is False


def test_wire_keys_are_equal_exactly_when_the_rdf_triples_are():
    dec = WireDecoder()
    s, p = "http://a/s", "http://a/p"
    xsd = str(XSD)
    forms = [1, 1.0, True, -0.0, 0.0, ["1", xsd + "integer"], ["1.0", xsd + "double"], ["x"],
             ["x", xsd + "string"], ["x", None, "en"], "http://a/o", ["true", xsd + "boolean"]]
    keys_ = [dec.keys([[s, p, o]], "add")[0] for o in forms]
    for k1, o1 in zip(keys_, forms):
        for k2, o2 in zip(keys_, forms):
            same = dec.triple(k1) == dec.triple(k2)
            assert (k1 == k2) == same, (o1, o2)
    assert [dec.triple(k)[2].datatype for k in keys_[:3]] == [XSD.integer, XSD.double, XSD.boolean]
    d = _deltas("a", 2, 5)[1]
    assert dec.to_delta(dec.delta(d.to_msgpack())) == Delta.from_msgpack(d.to_msgpack())


def test_parse_at_and_diff(tmp_path):
    a, b, items = _run(10)
    _write(tmp_path / "r.mcap", items)
    rec = Recording.load(tmp_path / "r.mcap")
    assert ops.parse_at("end", rec) == rec.end and ops.parse_at("start", rec) == rec.start
    assert ops.parse_at("0.000005", rec) == rec.start + 5000
    assert ops.parse_at("end-0.000002", rec) == rec.end - 2000
    assert ops.parse_at(f"{rec.end}ns", rec) == rec.end
    with pytest.raises(BadArguments, match="cannot read the time"):
        ops.parse_at("tomorrow", rec)
    mid = rec.start + (rec.end - rec.start) // 2
    d = ops.diff(state_at(rec, mid), state_at(rec, rec.end))
    s1, s2 = state_at(rec, mid), state_at(rec, rec.end)
    for w in ("a", "b"):
        assert set(d.added.get(w, ())) == s2.triples(w) - s1.triples(w)
        assert set(d.removed.get(w, ())) == s1.triples(w) - s2.triples(w)
    assert not ops.diff(s2, s2)
    with pytest.raises(BadArguments, match="key=value"):
        ops.parse_args(["artifact"])


class _Log:
    def __init__(self):
        self.calls = []

    def put(self, key, payload):
        self.calls.append(("put", key))

    def alive(self, agent):
        self.calls.append(("alive", agent))

    def gone(self, agent):
        self.calls.append(("gone", agent))


def test_replay_keeps_the_recorded_pace_scaled(tmp_path):
    _, _, items = _run(8)
    items += [(items[-1][0] + 10**9, keys.agent_token(W, "a"), b"", "alive"),
              (items[-1][0] + 2 * 10**9, keys.agent_token(W, "a"), b"", "gone")]
    _write(tmp_path / "r.mcap", items)
    entries, _ = read_all(tmp_path / "r.mcap")
    now = [0.0]
    slept = []

    def sleep(s):
        slept.append(s)
        now[0] += s

    log = _Log()
    stats = replay(entries, log, speed=4.0, clock=lambda: now[0], sleep=sleep)
    span = (entries[-1].log_time - entries[0].log_time) / 1e9
    assert sum(slept) == pytest.approx(span / 4, rel=1e-6)
    assert log.calls[-2:] == [("alive", "a"), ("gone", "a")] and stats.published == len(entries)
    slept.clear()
    replay(entries, _Log(), speed=None, clock=lambda: now[0], sleep=sleep)
    assert slept == []
    only = _Log()
    replay(entries, only, speed=None, kinds=frozenset({"agents"}))
    assert [c[0] for c in only.calls] == ["alive", "gone"]
    with pytest.raises(ValueError, match="speed"):
        replay(entries, _Log(), speed=0)


def test_foxglove_export_validates_against_its_schemas(tmp_path):
    a, b, items = _run(10)
    rec_ = AnswerRecord(agent="a", predicate="sparql", args={"query": "ASK {}"}, time_ns=5, duration_ns=7,
                        reply={"v": 1, "answers": [{"x": float("nan"), "b": b"\x01"}]})
    items += [(10**7, keys.answers(W, "a", "sparql"), rec_.to_msgpack(), "put"),
              (10**7 + 1, keys.delta(W, "b"), b"junk", "put"),
              (10**7 + 2, keys.agent_token(W, "b"), b"", "alive")]
    _write(tmp_path / "r.mcap", items)
    rec = Recording.load(tmp_path / "r.mcap")
    out = tmp_path / "fox.mcap"
    assert export(rec, out) == len(items)
    kinds = set()
    with open(out, "rb") as f:
        for schema, channel, message in make_reader(f).iter_messages():
            assert channel.message_encoding == "json" and schema.encoding == "jsonschema"
            jsonschema.validate(json.loads(message.data), json.loads(schema.data))
            kinds.add(schema.name)
    assert kinds == {"pmk.Delta", "pmk.AnswerRecord", "pmk.Rejected", "pmk.Liveliness"}
    with pytest.raises(jsonschema.ValidationError):
        jsonschema.validate({"agent": "a", "seq": 0}, json.loads(json.dumps(
            __import__("pmk_net.recording.triples_json", fromlist=["SCHEMAS"]).SCHEMAS["delta"])))


def test_timeline_is_a_picture(tmp_path):
    _, _, items = _run(30)
    items.append((items[0][0] - 1, keys.agent_token(W, "a"), b"", "alive"))
    _write(tmp_path / "r.mcap", items)
    png = tmp_path / "t.png"
    draw(Recording.load(tmp_path / "r.mcap"), png)
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000


def test_a_predicate_asked_of_a_rebuilt_state_sees_the_newest_functional_value(tmp_path):
    o = URIRef(individual(W, "wineglass01"))
    ra, rb = Replica(W, "a"), Replica(W, "b")
    d1 = ra.commit(add=[(o, PMK.positionX, Literal("0.1", datatype=XSD.double))], time_ns=100)
    d2 = rb.commit(add=[(o, PMK.positionX, Literal("0.7", datatype=XSD.double))], time_ns=200)
    items = [(1, keys.delta(W, "a"), d1.to_msgpack(), "put"), (2, keys.delta(W, "b"), d2.to_msgpack(), "put")]
    _write(tmp_path / "q.mcap", items)
    rec = Recording.load(tmp_path / "q.mcap")
    q = {"query": f"SELECT ?x WHERE {{ <{o}> <{PMK.positionX}> ?x }}"}
    at_1 = ops.ask(state_at(rec, 1), "sparql", q)
    at_end = ops.ask(state_at(rec, rec.end), "sparql", q)
    values = lambda res: sorted(str(next(iter(row.values()))) for row in res["answers"])
    assert values(at_1) == ["0.1"] and values(at_end) == ["0.7"]
    assert at_end["vv"] == {"a": 1, "b": 1}


@pytest.mark.parametrize("module", ["format", "wiredelta", "summary"])
def test_recording_docstring_examples_run(module):
    import doctest
    import importlib
    result = doctest.testmod(importlib.import_module(f"pmk_net.recording.{module}"))
    assert result.failed == 0 and result.attempted > 0


def test_two_agents_knowledge_differs_by_what_their_digests_had(tmp_path):
    from pmk_net.wire import Digest
    a, b, items = _run(10)
    full = _replica_of(items, 10**9)
    t = items[-1][0]
    dig = lambda agent, vv: Digest(agent=agent, time_ns=t, ontology="0" * 64, vv=vv,
                                   hashes={}).to_msgpack()
    items += [(t + 1, keys.digest(W, "a"), dig("a", {"a": 10, "b": 4}), "put"),
              (t + 2, keys.digest(W, "b"), dig("b", {"a": 7, "b": 10}), "put")]
    _write(tmp_path / "k.mcap", items)
    rec = Recording.load(tmp_path / "k.mcap")
    ka, kb = ops.knowledge_of(rec, "a", rec.end), ops.knowledge_of(rec, "b", rec.end)
    assert ka.vv() == {"a": 10, "b": 4} and kb.vv() == {"a": 7, "b": 10}
    d = ops.diff(ka, kb)
    for w, (na, nb) in {"a": (10, 7), "b": (4, 10)}.items():
        deltas = a if w == "a" else b
        graph_at = lambda n: set(_replica_at(deltas, n).triples(w))
        assert set(d.added.get(w, ())) == graph_at(nb) - graph_at(na)
        assert set(d.removed.get(w, ())) == graph_at(na) - graph_at(nb)
    assert full.vv() == {"a": 10, "b": 10}
    with pytest.raises(BadArguments, match="published no digest"):
        ops.knowledge_of(rec, "a", rec.start)


def _replica_at(deltas, n):
    r = Replica(W, "x")
    for d in deltas[:n]:
        r.offer(d)
    return r


def test_an_agents_knowledge_holds_its_own_deltas_sent_after_its_last_digest(tmp_path):
    """An agent applies its own deltas before it sends them: what it held at ``t`` is the others'
    graphs at its last digest's vv and its own graph to its last delta by ``t`` (a demo that ends
    between a robot's last step and its next digest still shows that step in its knowledge)."""
    from pmk_net.wire import Digest
    _, _, items = _run(10)
    t = items[-1][0]
    dig = lambda agent, vv: Digest(agent=agent, time_ns=t, ontology="0" * 64, vv=vv,
                                   hashes={}).to_msgpack()
    # both digests lag: a's says a 6, b 4; b's says a 7, b 3 — and every delta was sent by t
    items += [(t + 1, keys.digest(W, "a"), dig("a", {"a": 6, "b": 4}), "put"),
              (t + 2, keys.digest(W, "b"), dig("b", {"a": 7, "b": 3}), "put")]
    _write(tmp_path / "own.mcap", items)
    rec = Recording.load(tmp_path / "own.mcap")
    ka, kb = ops.knowledge_of(rec, "a", rec.end), ops.knowledge_of(rec, "b", rec.end)
    assert ka.vv() == {"a": 10, "b": 4} and kb.vv() == {"a": 7, "b": 10}

"""Checkpoints in recordings (issue 16): the state at any time rebuilt from the last checkpoint
equals the state rebuilt from the first delta, and the hashes the writers computed themselves;
held deltas, torn files and files without checkpoints keep working."""

from __future__ import annotations

import random

import pytest
from rdflib import Literal, URIRef

from pmk_net.recording import inspect as ops
from pmk_net.recording.checkpoint import Checkpointer, scan, state_near
from pmk_net.recording.load import Recording
from pmk_net.recording.mcapio import RecordingWriter
from pmk_net.recording.rebuild import state_at
from pmk_net.recording.synthetic import write_run
from pmk_net.transport import keys
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire import Delta

W = "cp"


@pytest.fixture(scope="module")
def run(tmp_path_factory):
    path = tmp_path_factory.mktemp("cp") / "run.mcap"
    final = write_run(str(path), W, seconds=75, rate=120, writers=("a", "b", "c"), objects=20,
                      checkpoint_every=10, seed=7)
    return path, final


def test_a_rebuild_from_a_checkpoint_equals_the_rebuild_from_the_start(run):
    path, final = run
    sc, rec = scan(path), Recording.load(path)
    assert len(sc.checkpoints) == 7 and (sc.start, sc.end) == (rec.start, rec.end)
    rng = random.Random(3)
    times = [c[0] for c in sc.checkpoints] + [rng.randint(sc.start, sc.end) for _ in range(8)] + [sc.end]
    compared = 0
    for t in times:
        got = state_near(sc, t)
        if got is None:
            assert t < sc.checkpoints[0][0]
            continue
        state, info = got
        full = state_at(rec, t)
        assert state.vv() == full.vv() and state.hashes() == full.hashes(), t
        assert info["chunks_skipped"] > 0
        compared += 1
    assert compared >= 8
    assert state_near(sc, sc.end)[0].hashes() == final  # the writers' own sums (§6)


def test_every_recorded_digest_agrees_with_the_checkpoint_rebuild(run):
    path, _ = run
    sc, rec = scan(path), Recording.load(path)
    for log_time, digest in rec.digests[::25]:
        got = state_near(sc, log_time)
        if got is not None and got[0].vv() == digest.vv:
            assert got[0].hashes() == digest.hashes


def test_a_query_from_a_checkpoint_answers_as_the_full_rebuild(run):
    path, _ = run
    rec = Recording.load(path)
    q = {"query": "SELECT ?x ?v WHERE { ?x <%s> ?v } ORDER BY ?x" % PMK.positionX}
    for at in ("end", "40", "end-3"):
        fast, t, start = ops.ask_from_checkpoint(path, at, "sparql", q)
        slow = ops.ask(state_at(rec, ops.parse_at(at, rec)), "sparql", q)
        assert t == ops.parse_at(at, rec) and start == rec.start
        assert fast["answers"] == slow["answers"] and fast["vv"] == slow["vv"] and len(fast["answers"]) == 60
    assert ops.ask_from_checkpoint(path, "1", "sparql", q) is None  # before the first checkpoint


def _delta(seq: int, t: int, value: float) -> bytes:
    glass = URIRef(individual(W, "glass"))
    return Delta(agent="a", seq=seq, time_ns=t, graph=graph_iri(W, "a"),
                 add=((glass, PMK.mass, Literal(value)), (glass, URIRef(f"http://x/seq{seq}"), Literal(seq)))
                 ).to_msgpack()


def test_held_deltas_cross_a_checkpoint_and_a_torn_tail_keeps_what_came_before(tmp_path):
    path = tmp_path / "held.mcap"
    w = RecordingWriter(str(path), world=W, checkpoints=Checkpointer(W, 1.0))
    s = 10**18
    for i, seq in enumerate([1, 2, 4, 5, 3, 6, 7]):  # 4 and 5 wait for 3, which comes after a checkpoint
        w.write(keys.delta(W, "a"), _delta(seq, s + i, float(seq)), s + i * 600_000_000)
    w.write(keys.delta(W, "a"), b"\x81\xa1v\x02", s + 9 * 600_000_000)  # rejected: v 2
    w.finish()
    sc, rec = scan(path), Recording.load(path)
    assert len(sc.checkpoints) >= 2
    for t in [c[0] for c in sc.checkpoints] + [rec.end]:
        got = state_near(sc, t)
        assert got is not None and got[0].hashes() == state_at(rec, t).hashes()
        assert got[0].writers["a"].held == state_at(rec, t).writers["a"].held
    assert state_near(sc, rec.end)[0].vv() == {"a": 7}
    data = path.read_bytes()
    torn = tmp_path / "torn.mcap"
    torn.write_bytes(data[: sc.checkpoints[-1][2] + 40])  # cut inside the chunk after the last checkpoint
    tsc = scan(torn)
    assert len(tsc.checkpoints) == len(sc.checkpoints)
    t = tsc.checkpoints[-1][0]
    assert state_near(tsc, t)[0].hashes() == state_at(rec, t).hashes()


def test_a_recording_without_checkpoints_is_read_whole_as_before(tmp_path):
    path = tmp_path / "old.mcap"
    w = RecordingWriter(str(path), world=W)
    w.write(keys.delta(W, "a"), _delta(1, 5, 1.0), 10**18)
    w.finish()
    assert scan(path).checkpoints == []
    assert ops.ask_from_checkpoint(path, "end", "sparql", {"query": "ASK { ?s ?p ?o }"}) is None

"""The recorder asks the writers' logs for what its tap missed (pmk_net.recording.gaps).

A writer here is a plain zenoh session of the test: it puts its deltas with a plain ``put`` (no
advanced publisher, so zenoh recovers nothing for the recorder) and leaves some out on purpose;
its log queryable (PROTOCOL.md §6) serves all of them. ``pmk record`` runs in its own process.
The recording must end with every seq from the first recorded to the highest announced (by a
later delta or by a digest's vv), each once; hostile log replies are refused and counted, and
the recorder keeps recording.
"""

from __future__ import annotations

import signal
import threading
import time

import msgpack
import zenoh
from mcap.reader import make_reader
from rdflib import Literal, URIRef

from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.vocab import PMK, graph_iri, individual
from pmk_net.wire.messages import Delta, LogReply

from test_recording_live import RecorderProc


def delta(world: str, writer: str, seq: int) -> Delta:
    thing = URIRef(individual(world, f"can{seq:02d}"))
    return Delta(agent=writer, seq=seq, time_ns=time.time_ns(), graph=graph_iri(world, writer),
                 add=((thing, URIRef(str(PMK.positionX)), Literal(0.01 * seq)),))


def recording(path) -> tuple[dict[str, list[int]], dict[str, str]]:
    seqs: dict[str, list[int]] = {}
    with open(path, "rb") as f:
        reader = make_reader(f)
        for _schema, channel, message in reader.iter_messages():
            parts = channel.topic.split("/")
            if len(parts) == 4 and parts[2] == "delta":
                seqs.setdefault(parts[3], []).append(msgpack.unpackb(message.data)["seq"])
        f.seek(0)
        stats = next((m.metadata for m in make_reader(f).iter_metadata() if m.name == "pmk-stats"), {})
    return seqs, stats


class Writer:
    """A writer of one graph with a log queryable that also records what it was asked."""

    def __init__(self, z: zenoh.Session, world: str, name: str, reply=None) -> None:
        self.z, self.world, self.name = z, world, name
        self.log = {s: delta(world, name, s) for s in range(1, 30)}
        self.asked: list[tuple[int, int]] = []
        self.asked_event = threading.Event()
        self._reply = reply
        self.q = z.declare_queryable(keys.log(world, name), self._on_query)

    def _on_query(self, query: zenoh.Query) -> None:
        params = dict(query.parameters)
        lo, hi = int(params["from"]), int(params["to"])
        self.asked.append((lo, hi))
        self.asked_event.set()
        payload = (self._reply(lo, hi) if self._reply else
                   LogReply(agent=self.name, deltas=tuple(self.log[s] for s in range(lo, hi + 1))).to_msgpack())
        query.reply(keys.log(self.world, self.name), payload)

    def put(self, seq: int) -> None:
        self.z.put(keys.delta(self.world, self.name), self.log[seq].to_msgpack())


def test_the_recorder_asks_the_logs_for_what_its_tap_missed_and_refuses_what_is_not_a_delta(
        world, seed_endpoint, tmp_path):
    out = tmp_path / "gaps.mcap"
    with zenoh.open(zenoh_config(ZenohOptions(connect=(seed_endpoint,)))) as z:
        w = Writer(z, world, "w")
        # a hostile holder of x's log: garbage, then a delta of another writer, on x's log key
        x = Writer(z, world, "x", reply=lambda lo, hi: b"\xc1 not msgpack" if lo == 2 else
                   LogReply(agent="x", deltas=(delta(world, "w", 28),)).to_msgpack())
        recorder = RecorderProc(world, seed_endpoint, out)
        try:
            time.sleep(0.5)  # the recorder's tap and the writers' queryables meet through the seed
            for s in (1, 2, 3, 7):  # 4-6 left out: a later delta reveals them
                w.put(s)
            x.put(1)
            z.put(keys.digest(world, "w"), msgpack.packb({"v": 1, "agent": "w", "time_ns": time.time_ns(),
                                                          "vv": {"x": 3, "ghost": 9}}))
            # during the run, after the grace zenoh's recovery is given, the recorder asks
            assert w.asked_event.wait(10), "the recorder never asked w's log for 4-6"
            assert w.asked[0] == (4, 6), w.asked
            assert x.asked_event.wait(10) and x.asked[0] == (2, 3), x.asked
            # a tail only a digest announces, then the stop at once: the final ask has no grace
            z.put(keys.digest(world, "w"), msgpack.packb({"v": 1, "agent": "w", "time_ns": time.time_ns(),
                                                          "vv": {"w": 9}}))
            time.sleep(0.3)
            assert recorder.stop(signal.SIGINT) == 0
        finally:
            if recorder.proc.poll() is None:
                recorder.stop(signal.SIGKILL)
        assert (8, 9) in w.asked, w.asked
    seqs, stats = recording(out)
    assert sorted(seqs["w"]) == list(range(1, 10)), seqs
    assert seqs.get("x") == [1], "nothing of x's hostile log replies may be recorded"
    assert "ghost" not in seqs
    assert int(stats["backfilled"]) == 5
    assert int(stats["refused"]) >= 2, stats
    assert stats.get("missing.x") == "2", "x's 2-3 were never supplied: the recording says so"

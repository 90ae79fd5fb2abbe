"""Hostile input on every key and queryable of PROTOCOL.md §2, sent to live agents over real
zenoh (issue 8): 10,000 malformed or hostile payloads, drawn by Hypothesis, in batches.

After each batch, for each of the two agent processes: it still runs, its replica is what it
was (vv, §6 hashes, triples, nothing held), and every payload it was sent shows in its counters
(``deltas.received``, ``rejected``, ``deltas.duplicate``, ``queries.received``, ``log.served``,
``snapshot.served``). Every query got exactly one reply, and every error reply is a §5 code.
Puts on ``answers/…`` and on keys outside §2 reach no agent's subscriber: for them the test
shows no change and no crash (nothing exists to count them).
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from collections import Counter
from typing import Any, Iterator

import msgpack
import pytest
import zenoh
from hypothesis import HealthCheck, Phase, given, settings, strategies as st

from pmk_net.reasoning import PREDICATES
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.link import settle
from pmk_net.vocab import IOC, PMK, RDF, graph_iri, individual
from pmk_net.wire.messages import ERROR_CODES
from tests.integration.conftest import DriverProc, free_port

pytestmark = pytest.mark.slow

WORLD = f"fz{os.getpid()}"
AGENTS = ("victim", "friend")
TOTAL = int(os.environ.get("PMK_FUZZ_TOTAL", 10_000))
BATCH = 100
XSD = "http://www.w3.org/2001/XMLSchema#"
HOSTILE_PREDICATES = ("no-such", "Stats", "a_b", "spatial-", "x" * 200)
BLOCK = zenoh.CongestionControl.BLOCK


def _pack(obj: Any) -> bytes:
    return msgpack.packb(obj, use_bin_type=True)


# --- strategies ----------------------------------------------------------------------------
msgpack_values = st.recursive(
    st.none() | st.booleans() | st.integers(-(1 << 63), (1 << 64) - 1) | st.floats() | st.text(max_size=30)
    | st.binary(max_size=30),
    lambda inner: st.lists(inner, max_size=4) | st.dictionaries(st.text(max_size=8), inner, max_size=4),
    max_leaves=12)
bad_terms = st.sampled_from([
    "_:b0", "relative/iri", "", "http://a b", "<http://x>", "http://x/\"q", {"no": 1}, [], [1], [None],
    ["x", 5], ["x", None, "not a tag!"], ["x", None], ["abc", XSD + "integer"], ["1.5.5", XSD + "double"],
    ["maybe", XSD + "boolean"], ["x", "_:dt"], [["nested"]], b"\x00bytes", None,
])
bad_versions = st.sampled_from([0, 2, -1, 1.0, True, "1", None, [1], {"v": 1}, (1 << 64) - 1])
bad_uints = st.sampled_from([0, -1, -(1 << 63), "7", 1.5, True, None, [3]])


def _base_delta(writer: str, seq: int) -> dict[str, Any]:
    subject = individual(WORLD, "fuzzed")
    return {"v": 1, "agent": writer, "seq": seq, "time_ns": time.time_ns(), "graph": graph_iri(WORLD, writer),
            "add": [[subject, str(PMK.mass), 1.25]], "remove": []}


@st.composite
def bad_deltas(draw) -> tuple[str, bytes, str]:
    """(key's agent, payload, how it is bad): never a delta a receiver may apply."""
    key_agent = draw(st.sampled_from(["mallory", *AGENTS]))
    d = _base_delta(key_agent, draw(st.integers(1, 50)))
    how = draw(st.sampled_from(["bytes", "value", "version", "missing", "agent", "graph", "term", "triple",
                                "seq", "time", "source", "trailing", "truncated", "replay"]))
    if how == "bytes":
        return key_agent, draw(st.binary(max_size=200)), how
    if how == "value":
        return key_agent, _pack(draw(msgpack_values)), how
    if how == "version":
        d["v"] = draw(bad_versions)
    elif how == "missing":
        del d[draw(st.sampled_from(["v", "agent", "seq", "time_ns", "graph"]))]
    elif how == "agent":
        d["agent"] = draw(st.sampled_from([a for a in ("mallory", *AGENTS) if a != key_agent] + ["Bad", "", 7]))
    elif how == "graph":
        d["graph"] = draw(st.sampled_from([graph_iri(WORLD, "eve"), individual(WORLD, "x"), "not an iri", 3,
                                           graph_iri("elsewhere", key_agent)]))
    elif how == "term":
        where = draw(st.sampled_from([(0, "add"), (1, "add"), (2, "add"), (0, "remove"), (2, "remove")]))
        triple = list(d["add"][0])
        triple[where[0]] = draw(bad_terms) if where[0] == 2 else draw(bad_terms | st.integers(-(1 << 63), (1 << 64) - 1) | st.floats())
        d[where[1]] = [triple] if where[1] == "remove" else [d["add"][0], triple]
    elif how == "triple":
        d[draw(st.sampled_from(["add", "remove"]))] = draw(st.sampled_from(
            [[[individual(WORLD, "x"), str(PMK.mass)]], [[1, 2, 3, 4]], "triples", {"s": "p"}, [None]]))
    elif how == "seq":
        d["seq"] = draw(bad_uints | st.sampled_from([10**7, (1 << 64) - 1]))
    elif how == "time":
        d["time_ns"] = draw(bad_uints.filter(lambda x: x != 0))
    elif how == "source":
        d["source"] = draw(st.sampled_from([[], "camera", {"sensor": "_:cam"}, {"algorithm": "rel/x"},
                                            {"note": 5}, {"sensor": 3}]))
    elif how == "replay":
        # a writer's own key, a seq it already wrote, other content: the writer counts an
        # impersonation; every other replica already has that seq (a duplicate)
        if key_agent == "mallory":
            key_agent = draw(st.sampled_from(AGENTS))
        d = _base_delta(key_agent, draw(st.integers(1, 3)))
    payload = _pack(d)
    if how == "trailing":
        payload += draw(st.binary(min_size=1, max_size=8))
    elif how == "truncated":
        payload = payload[:draw(st.integers(0, len(payload) - 1))]
    return key_agent, payload, how


def _base_digest(agent: str) -> dict[str, Any]:
    return {"v": 1, "agent": agent, "time_ns": time.time_ns(), "ontology": "0" * 64, "vv": {"mallory": 1},
            "hashes": {"mallory": "a" * 64}}


@st.composite
def bad_digests(draw) -> tuple[str, bytes]:
    key_agent = draw(st.sampled_from(["mallory", "eve"]))
    d = _base_digest(key_agent)
    how = draw(st.sampled_from(["bytes", "value", "version", "missing", "agent", "vv", "hashes", "time"]))
    if how == "bytes":
        return key_agent, draw(st.binary(max_size=100))
    if how == "value":
        return key_agent, _pack(draw(msgpack_values))
    if how == "version":
        d["v"] = draw(bad_versions)
    elif how == "missing":
        del d[draw(st.sampled_from(["v", "agent", "time_ns", "ontology", "hashes"]))]
    elif how == "agent":
        d["agent"] = draw(st.sampled_from(["victim", "friend", "eve" if key_agent == "mallory" else "mallory", "X", 1]))
    elif how == "vv":
        d["vv"] = draw(st.sampled_from([[1], {"Bad": 1}, {"mallory": -1}, {"mallory": "1"}, {"mallory": True}, 5]))
    elif how == "hashes":
        d["hashes"] = draw(st.sampled_from([{"mallory": "A" * 64}, {"mallory": "a" * 63}, {"mallory": 5}, []]))
    elif how == "time":
        d["time_ns"] = draw(bad_uints.filter(lambda x: x != 0))
    return key_agent, _pack(d)


arg_values = msgpack_values | st.sampled_from([
    "wineglass01", individual(WORLD, "glass"), "../../etc/passwd", "x" * 30000, "on", "inside", "DROP",
    "INSERT DATA { <http://a> <http://b> <http://c> }", "SELECT * WHERE { SERVICE <http://127.0.0.1:9/> { ?s ?p ?o } }",
    "ASK { ?s ?p ?o }", "LOAD <http://127.0.0.1:9/x>", "SELECT * FROM <http://127.0.0.1:9/> WHERE { ?s ?p ?o }",
])
arg_names = st.sampled_from(["artifact", "subject", "relation", "object", "region", "arm", "action", "sensor",
                             "property", "query", "limit", "individual", "since", "until"]) | st.text(max_size=10)
param_text = st.text(alphabet="abcdefghijklmnopqrstuvwxyz0123456789_-.:/%+", max_size=20)


@st.composite
def bad_requests(draw) -> tuple[str, bytes | None]:
    """(selector parameters, payload) of a hostile get."""
    how = draw(st.sampled_from(["none", "bytes", "value", "version", "args", "params", "both"]))
    params = ""
    payload: bytes | None = None
    if how in ("params", "both"):
        params = ";".join(f"{k}={v}" for k, v in draw(st.lists(st.tuples(arg_names.filter(
            lambda s: s and all(c.isalnum() or c in "_-" for c in s)), param_text), max_size=3)))
    if how == "bytes":
        payload = draw(st.binary(min_size=1, max_size=100))
    elif how == "value":
        payload = _pack(draw(msgpack_values))
    elif how == "version":
        payload = _pack({"v": draw(bad_versions), "args": {}})
    elif how in ("args", "both"):
        payload = _pack({"v": 1, "args": draw(st.dictionaries(arg_names, arg_values, max_size=3)
                                              | st.sampled_from([[], "args", 5]))})
    return params, payload


@st.composite
def hostile(draw) -> tuple:
    kind = draw(st.sampled_from(["delta"] * 8 + ["digest"] * 4 + ["query"] * 5 + ["log", "log", "snapshot",
                                                                                  "answers", "other"]))
    if kind == "delta":
        return ("delta", *draw(bad_deltas()))
    if kind == "digest":
        return ("digest", *draw(bad_digests()))
    if kind == "query":
        predicate = draw(st.sampled_from(sorted({*PREDICATES, "stats", *HOSTILE_PREDICATES})))
        return ("query", draw(st.sampled_from(AGENTS)), predicate, *draw(bad_requests()))
    if kind == "log":
        return ("log", draw(st.sampled_from([*AGENTS, "Bad", "a_B"])), *draw(bad_requests()))
    if kind == "snapshot":
        return ("snapshot", draw(st.sampled_from(AGENTS)), *draw(bad_requests()))
    if kind == "answers":
        return ("answers", draw(st.sampled_from(AGENTS)), draw(st.binary(max_size=64)))
    return ("other", draw(st.sampled_from(["delta/a/b", "digest", "query/victim", "agents"])),
            draw(st.binary(max_size=64)))


# --- the live world -----------------------------------------------------------------------------
class World:
    def __init__(self, session: zenoh.Session, endpoint: str, agents: dict[str, DriverProc]) -> None:
        self.z, self.endpoint, self.agents = session, endpoint, agents
        self.sent: Counter[str] = Counter()
        self.baseline = {n: self.replica(n) for n in agents}

    def state(self, name: str) -> dict[str, Any]:
        return self.agents[name].cmd("state")

    def replica(self, name: str) -> tuple:
        s = self.state(name)
        return s["vv"], s["hashes"], s["stats"]["counters"].get("deltas.applied", 0)


def _facts(name: str) -> list[list[Any]]:
    thing = individual(WORLD, f"{name}-glass")
    return [[thing, str(RDF.type), str(IOC.WineGlass)], [thing, str(PMK.positionX), 0.5],
            [thing, str(PMK.positionY), -0.25], [thing, str(PMK.positionZ), 0.8],
            [thing, str(PMK.mass), 0.15]]


@pytest.fixture(scope="module")
def live() -> Iterator[World]:
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    with zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))) as z:
        procs = {}
        try:
            for name in AGENTS:
                procs[name] = DriverProc(name, WORLD, endpoint)
            for name, p in procs.items():
                for fact in _facts(name):  # five deltas each, so that replays have seqs to name
                    p.cmd("assert", add=[fact])
            for p in procs.values():
                p.cmd("wait", vv={"victim": 5, "friend": 5})
            settle(z)
            yield World(z, endpoint, procs)
        finally:
            for p in procs.values():
                p.close()


def _sums(stats: dict[str, Any]) -> Counter[str]:
    c, r = stats["counters"], stats["rejected"]
    out: Counter[str] = Counter()
    for key in ("deltas.received", "deltas.duplicate", "deltas.applied", "deltas.held", "queries.received",
                "log.served", "snapshot.served"):
        out[key] = c.get(key, 0)
    for key, n in r.items():
        out["rejected." + key.split("/", 1)[0]] += n
    return out


def _send(w: World, item: tuple, expect: dict[str, Counter[str]], gets: list) -> None:
    kind = item[0]
    if kind == "delta":
        _, key_agent, payload, how = item
        w.z.put(keys.delta(WORLD, key_agent), payload, congestion_control=BLOCK)
        for name in AGENTS:
            expect[name]["deltas.received"] += 1
            expect[name]["rejected.delta+deltas.duplicate"] += 1
    elif kind == "digest":
        _, key_agent, payload = item
        w.z.put(keys.digest(WORLD, key_agent), payload, congestion_control=BLOCK)
        for name in AGENTS:
            expect[name]["rejected.digest"] += 1
    elif kind == "query":
        _, agent, predicate, params, payload = item
        key = keys.query(WORLD, agent, "*").rsplit("/", 1)[0] + "/" + predicate  # hostile names too
        gets.append((item, agent, w.z.get(key + (f"?{params}" if params else ""), payload=payload, timeout=10,
                                    consolidation=zenoh.ConsolidationMode.NONE)))
        expect[agent]["queries.received"] += 1
    elif kind in ("log", "snapshot"):
        _, target, params, payload = item
        base = keys.log(WORLD, "*") if kind == "log" else keys.snapshot(WORLD, "*")
        key = base[:-1] + target
        gets.append((item, None if kind == "log" else target, w.z.get(key + (f"?{params}" if params else ""),
                                                                payload=payload, timeout=10,
                                                                consolidation=zenoh.ConsolidationMode.NONE)))
        for name in (AGENTS if kind == "log" else (target,)):
            expect[name][f"{kind}.served+rejected.{kind}"] += 1
    elif kind == "answers":
        w.z.put(keys.answers(WORLD, item[1], "spatial"), item[2])
    else:
        w.z.put(keys.world_all(WORLD)[:-2] + item[1], item[2])
    w.sent[kind] += 1


def _reached(now: Counter[str], before: Counter[str], want: Counter[str]) -> bool:
    def delta(key: str) -> int:
        return sum(now[k] - before[k] for k in key.split("+"))
    return all(delta(k) >= n for k, n in want.items())


def _check_batch(w: World, before: dict[str, Counter[str]], expect: dict[str, Counter[str]]) -> None:
    deadline = time.monotonic() + 30
    while True:
        now = {n: _sums(w.state(n)["stats"]) for n in AGENTS}
        if all(_reached(now[n], before[n], expect[n]) for n in AGENTS) or time.monotonic() > deadline:
            break
        time.sleep(0.02)  # the counters have no change event across processes; poll the driver
    for n in AGENTS:
        got = {k: sum(now[n][p] - before[n][p] for p in k.split("+")) for k in expect[n]}
        assert got == dict(expect[n]), (n, got, dict(expect[n]))
        assert now[n]["deltas.applied"] == before[n]["deltas.applied"], n
        assert now[n]["deltas.held"] == before[n]["deltas.held"], n
        assert w.replica(n) == w.baseline[n], f"{n}'s replica changed"


def _check_replies(gets: list) -> None:
    for item, agent, replies in gets:
        got = list(replies)
        # a query or snapshot of one agent: one reply; a log: one from each holder
        assert len(got) == (1 if agent is not None else len(AGENTS)), (item, got)
        for r in got:
            if r.err is not None:
                err = msgpack.unpackb(r.err.payload.to_bytes(), raw=False)
                assert err["v"] == 1 and err["error"] in ERROR_CODES and isinstance(err["message"], str), err


class Batch:
    """Payloads sent since the last check, what each agent must count for them, and the gets."""

    def __init__(self, w: World) -> None:
        self.w = w
        self.before = {n: _sums(w.state(n)["stats"]) for n in AGENTS}
        self.expect: dict[str, Counter[str]] = {n: Counter() for n in AGENTS}
        self.gets: list = []
        self.items: list[tuple] = []

    def send(self, item: tuple) -> None:
        self.items.append(item)
        _send(self.w, item, self.expect, self.gets)

    def check(self) -> None:
        try:
            _check_replies(self.gets)
            _check_batch(self.w, self.before, self.expect)
        except AssertionError as exc:
            now = {n: _sums(self.w.state(n)["stats"]) for n in AGENTS}
            diff = {n: {k: now[n][k] - self.before[n][k] for k in now[n]} for n in AGENTS}
            raise AssertionError(f"{exc}\nafter {sum(self.w.sent.values())} sent; counted {diff}, expected "
                                 f"{self.expect}\nin a batch of: {self.items!r}") from None


def test_ten_thousand_hostile_payloads_change_nothing_and_are_counted(live):
    w = live
    current = [Batch(w)]

    # one payload per example keeps Hypothesis's draws small; the costly checks run per batch
    @settings(max_examples=TOTAL, deadline=None, phases=[Phase.generate], database=None,
              suppress_health_check=list(HealthCheck))
    @given(hostile())
    def one(item: tuple) -> None:
        current[0].send(item)
        if len(current[0].items) >= BATCH:
            current[0].check()
            current[0] = Batch(w)

    t0 = time.monotonic()
    one()
    current[0].check()
    elapsed = time.monotonic() - t0
    total = sum(w.sent.values())
    print(f"\nfuzz: {total} payloads in {elapsed:.1f} s: {dict(sorted(w.sent.items()))}")
    assert total >= TOTAL, w.sent
    # the same counters, as `pmk world --stats` shows them to an operator
    out = subprocess.run([sys.executable, "-m", "pmk_net.cli", "world", "--world", WORLD, "--connect", w.endpoint,
                          "--stats", "--json"], capture_output=True, text=True, timeout=60, check=True)
    shown = json.loads(out.stdout)["stats"]
    for n in AGENTS:
        mine = w.state(n)["stats"]
        assert shown[n]["rejected"] == mine["rejected"] and shown[n]["vv"] == w.baseline[n][0], n
        assert mine["rejected_total"] >= w.sent["delta"] // 2, (n, mine["rejected"])
        print(f"{n}: rejected {mine['rejected_total']}: {mine['rejected']}")

"""Transport benchmark: pmk_net agents against raw zenoh, in the same run, on 127.0.0.1.

    python bench/transport.py [--n 2000] [--catchup 10000,100000]

Two processes: this one (agent A, a raw publisher, a query client) and a child (agent B, a raw
subscriber, a raw queryable). Measures

- one-way latency: raw ``put`` → subscriber callback, against ``assert_facts`` in A → the delta
  applied in B's replica (B's observer);
- query round trip: raw ``get`` of a queryable that replies a fixed payload, against a PMK
  query (``sparql`` ASK and ``stats``) answered from B's replica;
- late-joiner catch-up: a new agent joining a world whose writer holds 10k / 100k triples,
  against a raw ``get`` of a payload as large as the snapshot.

Clocks: both processes read CLOCK_REALTIME on the same machine; sends are spaced so that the
figures are latencies, not queueing.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import queue
import subprocess
import sys
import threading
import time

import zenoh
from rdflib import Literal, URIRef

from pmk_net.agent.runtime import Agent
from pmk_net.knowledge.replica import Replica
from pmk_net.transport.client import Client
from pmk_net.transport.config import ZenohOptions, free_port as _free_port, zenoh_config
from pmk_net.transport.link import delta_publisher, delta_subscriber, settle, undeclare_all
from pmk_net.vocab import PMK, individual
from pmk_net.wire import KeyedDelta, KeyedSnapshot

WORLD = "bench"
RAW_KEY = "bench/raw/latency"
RAW_Q = "bench/raw/query"
ADV_KEY = "bench/raw/advanced"
BENCH_T = URIRef("https://w3id.org/pmk-net/pmk#benchSentNs")
BENCH_KEY = str(BENCH_T)



SENDER_NS: list[int] = []  # --split: each assert_facts call -> its put, in A


def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


# --- the child: agent B, raw subscriber, raw queryable ------------------------------------
def child(connect: str, n: int, split: bool = False, query_process: bool = True) -> None:
    raw_lat, hop_lat, pmk_lat, adv_lat = [], [], [], []
    arrived: list[tuple[int, bytes]] = []  # --split: each delta's sample at a raw subscriber of its key
    applied: dict[int, int] = {}  # --split: seq -> when B's observer saw it applied
    done_raw, done_pmk = threading.Event(), threading.Event()
    hops: queue.SimpleQueue = queue.SimpleQueue()

    def on_raw(sample: zenoh.Sample) -> None:
        sent = int.from_bytes(sample.payload.to_bytes()[:8], "big")
        raw_lat.append(time.time_ns() - sent)
        hops.put(sent)  # the same sample, handed to a loop thread as the agent runtime does

    def hop_loop() -> None:
        while len(hop_lat) < n:
            sent = hops.get()
            hop_lat.append(time.time_ns() - sent)
        done_raw.set()

    threading.Thread(target=hop_loop, daemon=True).start()

    def on_adv(sample: zenoh.Sample) -> None:  # zenoh's advanced pub/sub, as the deltas use it
        adv_lat.append(time.time_ns() - int.from_bytes(sample.payload.to_bytes()[:8], "big"))

    def on_query(q: zenoh.Query) -> None:
        with q:
            q.reply(RAW_Q, b"x" * 200)

    opts = ZenohOptions(connect=(connect,))
    with zenoh.open(zenoh_config(opts)) as z, Agent(WORLD, "bee", opts, query_process=query_process) as bee:
        z.declare_subscriber(RAW_KEY, zenoh.handlers.Callback(on_raw, indirect=False))
        z.declare_queryable(RAW_Q, zenoh.handlers.Callback(on_query, indirect=False))
        adv = delta_subscriber(z, ADV_KEY, on_adv)

        def on_delta(delta) -> None:
            now = time.time_ns()
            # a received delta is a KeyedDelta (issue 16): its send time read from the key
            # ("\x03" + the integer's digits) — the observer's own reading, no rdflib term made
            for s, p, o in getattr(delta, "add_keys", ()):
                if p == BENCH_KEY:
                    pmk_lat.append(now - int(o[1:]))
                    applied[delta.seq] = now
            if len(pmk_lat) >= n:
                done_pmk.set()

        bee.observe(on_delta)
        if split:
            # each delta's stamps in B: in the agent's own zenoh callback (Sample.received_ns), when
            # its loop takes it up, and applied (the observer). (Before 2026-12-18 a second, raw
            # subscriber timed the arrival; its callback ran after the agent's and often after
            # the apply, while B's loop held the GIL: the sender's side read too long.)
            handle = bee.receiver.delta

            def timed(sample) -> None:
                arrived.append((sample.received_ns, time.time_ns(), sample.payload))
                handle(sample)

            bee.receiver.delta = timed
        print(json.dumps({"ready": True}), flush=True)
        done_raw.wait(120)
        done_pmk.wait(120)
        to_b, in_b, to_loop = [], [], []
        for t, taken, payload in arrived:  # sent (the probe's value) -> B's callback -> B's loop -> applied
            d = KeyedDelta.from_msgpack(payload)
            sent = [int(o[1:]) for _, p, o in d.add_keys if p == BENCH_KEY]
            if sent and d.seq in applied:
                to_b.append(t - sent[0])
                in_b.append(applied[d.seq] - t)
                to_loop.append(taken - t)
        print(json.dumps({"raw": raw_lat, "hop": hop_lat, "pmk": pmk_lat, "adv": adv_lat, "to_b": to_b, "in_b": in_b,
                          "to_loop": to_loop}), flush=True)
        sys.stdin.readline()  # stay up for the query round trips until the parent is done
        undeclare_all(adv)


# --- the parent ------------------------------------------------------------------------------
def latency(n: int, z: zenoh.Session, ant: Agent, gap_s: float) -> None:
    pub = z.declare_publisher(RAW_KEY, congestion_control=zenoh.CongestionControl.BLOCK,
                              reliability=zenoh.Reliability.RELIABLE)
    pad = b"p" * 192
    for _ in range(n):
        pub.put(time.time_ns().to_bytes(8, "big") + pad)
        time.sleep(gap_s)  # spacing: measure latency, not a queue
    adv = delta_publisher(z, ADV_KEY)  # the deltas' publisher: advanced, with its cache and heartbeats
    time.sleep(0.5)  # its subscriber's discovery
    for _ in range(n):
        adv.put(time.time_ns().to_bytes(8, "big") + pad)
        time.sleep(gap_s)
    adv.undeclare()
    subj = URIRef(individual(WORLD, "probe"))
    put, before_put = getattr(ant, "sender", None), []
    if put is not None:  # the sender's own part: assert_facts called -> the put begins (A's Python)
        real = put.put
        put.put = lambda raw: (before_put.append(time.time_ns()), real(raw))
    for _ in range(n):
        t0 = time.time_ns()
        ant.assert_facts(add=[(subj, BENCH_T, Literal(t0))], remove=[])
        if before_put:
            SENDER_NS.append(before_put[-1] - t0)
        time.sleep(gap_s)
    if put is not None:
        put.put = real


def round_trips(n: int, z: zenoh.Session, c: Client) -> dict[str, list[float]]:
    out: dict[str, list[float]] = {"raw get": [], "sparql ASK": [], "stats": []}
    ask = {"query": "ASK { ?s ?p ?o }"}
    for _ in range(n):
        t0 = time.perf_counter_ns()
        assert len(list(z.get(RAW_Q, consolidation=zenoh.ConsolidationMode.NONE, timeout=5))) == 1
        out["raw get"].append(time.perf_counter_ns() - t0)
        t0 = time.perf_counter_ns()
        assert c.query("bee", "sparql", ask)[0].reply is not None
        out["sparql ASK"].append(time.perf_counter_ns() - t0)
        t0 = time.perf_counter_ns()
        assert c.query("bee", "stats")[0].reply is not None
        out["stats"].append(time.perf_counter_ns() - t0)
    return out


def catch_up(triples: int, opts: ZenohOptions, z: zenoh.Session) -> dict[str, float]:
    """A writer with ``triples`` triples (in deltas of 100), then a late joiner."""
    world = f"catchup{triples}"
    with Agent(world, "writer", opts) as w:
        for start in range(0, triples, 100):
            w.assert_facts(add=[(URIRef(individual(world, f"o{i}")), PMK.mass, Literal(float(i)))
                                for i in range(start, min(triples, start + 100))])
        target = w.digest()
        snap = w.call(lambda: w.replica.snapshot().to_msgpack())
        payload = b"s" * len(snap)
        q = z.declare_queryable("bench/raw/snapshot", zenoh.handlers.Callback(
            lambda query: (query.reply("bench/raw/snapshot", payload), query.drop()), indirect=False))
        t0 = time.perf_counter()
        got = list(z.get("bench/raw/snapshot", consolidation=zenoh.ConsolidationMode.NONE, timeout=60))
        raw = time.perf_counter() - t0
        assert len(got[0].ok.payload.to_bytes()) == len(payload)
        q.undeclare()
        t0 = time.perf_counter()
        local = Replica(world, "local")
        local.load_snapshot(KeyedSnapshot.from_msgpack(snap))  # the agent's path (issue 16)
        decode_load = time.perf_counter() - t0
        assert local.hashes() == target.hashes
        import pyoxigraph as ox  # the goal's baseline: a bulk load of the same triples' N-Triples
        text = "".join(f"{s.n3()} {p.n3()} {o.n3()} .\n" for s, p, o in local.triples("writer"))
        t0 = time.perf_counter()
        ox.Store().bulk_load(text, ox.RdfFormat.N_TRIPLES)
        bulk = time.perf_counter() - t0
        t0 = time.perf_counter()  # an agent's own start, in a world where no one answers (its fixed cost)
        with Agent(f"{world}empty", "late", opts, join_timeout=60, join_wait=0.0):
            start = time.perf_counter() - t0
        t0 = time.perf_counter()
        with Agent(world, "late", opts, join_timeout=60) as late:
            late.wait_for(lambda r: r.vv() == target.vv, timeout=300)
            took = time.perf_counter() - t0
            assert late.digest().hashes == target.hashes
    return {"triples": triples, "deltas": target.vv["writer"], "snapshot_bytes": len(snap),
            "late_joiner_s": took, "raw_get_same_bytes_s": raw, "local_decode_load_s": decode_load,
            "oxigraph_bulk_load_s": bulk, "start_empty_s": start}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--role", default="parent")
    ap.add_argument("--connect", default="")
    ap.add_argument("--n", type=int, default=2000)
    ap.add_argument("--gap-ms", type=float, default=1.0)
    ap.add_argument("--catchup", default="10000,100000")
    ap.add_argument("--split", action="store_true",
                    help="also time each delta at a raw subscriber of its key in B: sender side / receiver side")
    ap.add_argument("--no-query-process", action="store_true",
                    help="agents without their SPARQL query process (what its feed costs a delta; no round trips)")
    ns = ap.parse_args()
    if ns.role == "child":
        child(ns.connect, ns.n, ns.split, not ns.no_query_process)
        return
    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    opts = ZenohOptions(connect=(endpoint,))
    with zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))) as z:
        proc = subprocess.Popen([sys.executable, __file__, "--role", "child", "--connect", endpoint, "--n", str(ns.n)]
                                + (["--split"] if ns.split else [])
                                + (["--no-query-process"] if ns.no_query_process else []),
                                stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
        try:
            assert json.loads(proc.stdout.readline())["ready"]
            with Agent(WORLD, "ant", opts, query_process=not ns.no_query_process) as ant, Client(WORLD, opts) as c:
                settle(z)
                latency(ns.n, z, ant, ns.gap_ms / 1000)
                lat = json.loads(proc.stdout.readline())
                rts = round_trips(0 if ns.no_query_process else min(ns.n, 1000), z, c)
            proc.stdin.write("\n")
            proc.stdin.flush()
            proc.wait(30)
        finally:
            if proc.poll() is None:
                proc.kill()
        catch = [catch_up(int(t), opts, z) for t in ns.catchup.split(",") if t]
    report(lat, rts, catch, ns)


def report(lat: dict, rts: dict, catch: list[dict], ns: argparse.Namespace) -> None:
    us = lambda ns_: ns_ / 1000
    print(f"# transport benchmark — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, "
          f"{platform.node()}, {os.cpu_count()} CPUs, {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}, zenoh {getattr(zenoh, '__version__', '1.x')}")
    print(f"\none-way, {ns.n} messages spaced {ns.gap_ms} ms, µs        p50      p99   ratio p50/p99")
    raw50, raw99 = _pct(lat["raw"], 0.5), _pct(lat["raw"], 0.99)
    p50, p99 = _pct(lat["pmk"], 0.5), _pct(lat["pmk"], 0.99)
    print(f"raw zenoh put -> callback                   {us(raw50):8.1f} {us(raw99):8.1f}")
    a50, a99 = _pct(lat["adv"], 0.5), _pct(lat["adv"], 0.99)
    print(f"advanced put -> callback (as deltas use it) {us(a50):8.1f} {us(a99):8.1f}   "
          f"{a50 / raw50:.2f}x / {a99 / raw99:.2f}x  ({len(lat['adv'])} of {ns.n})")
    h50, h99 = _pct(lat["hop"], 0.5), _pct(lat["hop"], 0.99)
    print(f"raw put -> callback -> queue -> loop thread {us(h50):8.1f} {us(h99):8.1f}   "
          f"{h50 / raw50:.2f}x / {h99 / raw99:.2f}x")
    print(f"assert_facts in A -> applied in B           {us(p50):8.1f} {us(p99):8.1f}   "
          f"{p50 / raw50:.2f}x / {p99 / raw99:.2f}x")
    if SENDER_NS:
        a, b = _pct(SENDER_NS, 0.5), _pct(SENDER_NS, 0.99)
        print(f"  of which A's assert_facts -> its put        {us(a):8.1f} {us(b):8.1f}   {a / raw50:.2f}x / {b / raw99:.2f}x")
    if lat.get("to_b"):
        for label, xs in (("  of which A -> B's delta callback      ", lat["to_b"]),
                          ("  of which B's callback -> applied in B ", lat["in_b"]),
                          ("    of which B's callback -> B's loop   ", lat["to_loop"])):
            a, b = _pct(xs, 0.5), _pct(xs, 0.99)
            print(f"{label}     {us(a):8.1f} {us(b):8.1f}   {a / raw50:.2f}x / {b / raw99:.2f}x")
    print(f"\nquery round trip, {len(rts['raw get'])} each, µs             p50      p99   ratio p50/p99")
    r50, r99 = _pct(rts["raw get"], 0.5), _pct(rts["raw get"], 0.99)
    for name, xs in rts.items() if rts["raw get"] else ():
        a, b = _pct(xs, 0.5), _pct(xs, 0.99)
        print(f"{name:<43} {us(a):8.1f} {us(b):8.1f}   {a / r50:.2f}x / {b / r99:.2f}x")
    print("\nlate joiner     deltas  snapshot MB  catch-up s | raw get of as many bytes s  ratio"
          " | decode+load in-process s  ratio | pyoxigraph bulk_load s  catch-up ratio  in-process ratio")
    for c in catch:
        print(f"{c['triples']:>7} triples {c['deltas']:>6}  {c['snapshot_bytes'] / 1e6:11.2f}  "
              f"{c['late_joiner_s']:10.2f} | {c['raw_get_same_bytes_s']:26.3f}  "
              f"{c['late_joiner_s'] / c['raw_get_same_bytes_s']:4.0f}x | {c['local_decode_load_s']:24.2f}  "
              f"{c['late_joiner_s'] / c['local_decode_load_s']:.2f}x | {c['oxigraph_bulk_load_s']:21.3f}  "
              f"{c['late_joiner_s'] / c['oxigraph_bulk_load_s']:13.1f}x  "
              f"{c['local_decode_load_s'] / c['oxigraph_bulk_load_s']:15.1f}x")
        print(f"{'':>15} an agent's start in an empty world (no snapshot to load): {c['start_empty_s']:.2f} s")


if __name__ == "__main__":
    main()

"""Replica costs: applying deltas and loading snapshots of 10k and 100k triples, each against
the same work on a bare rdflib Graph (and on an oxrdflib-backed Graph when installed), in one run.

    .venv/bin/python bench/replica.py [--sizes 10000 100000]
"""

from __future__ import annotations

import argparse
import platform
import time

from rdflib import Graph, Literal, URIRef
from rdflib.namespace import XSD

from pmk_net.knowledge import Replica
from pmk_net.vocab import PMK
from pmk_net.wire import Delta, Snapshot

PROPS = [PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw, PMK.mass, PMK.width, PMK.depth,
         PMK.height, PMK.tagId, PMK.colour]


def make_deltas(n_triples: int, per_delta: int = 10) -> list[Delta]:
    w = Replica("bench", "writer", functional=PROPS[:4])
    out = []
    for i in range(0, n_triples, per_delta):
        s = URIRef(f"https://w3id.org/pmk-net/world/bench/obj{i // per_delta}")
        add = [(s, PROPS[k], Literal(repr(i + k * 0.5), datatype=XSD.double)) for k in range(per_delta)]
        out.append(w.commit(add=add))
    return out


def timed(fn) -> float:
    t = time.perf_counter()
    fn()
    return time.perf_counter() - t


def bench(n: int) -> list[tuple[str, float, str]]:
    deltas = make_deltas(n)
    payloads = [d.to_msgpack() for d in deltas]
    rows = []

    def replica_apply():
        r = Replica("bench", "reader", functional=PROPS[:4])
        for d in deltas:
            r.offer(d)
        bench.reader = r

    def graph_apply(store="default"):
        def run():
            g = Graph(store=store)
            for d in deltas:
                for t in d.add:
                    g.add(t)
        return run

    def decode_apply():
        r = Replica("bench", "reader", functional=PROPS[:4])
        for p in payloads:
            r.offer(Delta.from_msgpack(p))

    base = timed(graph_apply())
    per = lambda s: f"{s / len(deltas) * 1e6:8.1f} µs/delta"
    rows.append(("rdflib Graph.add (baseline)", base, per(base)))
    t = timed(replica_apply)
    rows.append(("Replica.offer", t, per(t)))
    t = timed(decode_apply)
    rows.append(("decode + Replica.offer", t, per(t)))
    try:
        import oxrdflib  # noqa: F401
        t = timed(graph_apply("Oxigraph"))
        rows.append(("oxrdflib Graph.add", t, per(t)))
    except ImportError:
        pass

    snap_bytes = bench.reader.snapshot().to_msgpack()

    def snapshot_load():
        Replica("bench", "joiner", functional=PROPS[:4]).load_snapshot(Snapshot.from_msgpack(snap_bytes))

    def graph_load():
        g = Graph()
        g.addN((s, p, o, g) for d in deltas for (s, p, o) in d.add)

    base_load = timed(graph_load)
    rows.append(("rdflib Graph.addN all (baseline)", base_load, f"{n / base_load:9.0f} triples/s"))
    t = timed(snapshot_load)
    rows.append((f"snapshot decode + load ({len(snap_bytes) / 1e6:.1f} MB)", t, f"{n / t:9.0f} triples/s"))
    return [(name, secs, extra, secs / base if "µs" in extra else secs / base_load) for name, secs, extra in rows]


def pose_updates(n: int, objects: int = 50) -> list[tuple[list, list]]:
    """(add, remove) of ``n`` pose updates: each moves one of ``objects`` objects (4 functional
    properties, new values every time) and retracts its previous pose, as a tracker does."""
    last: dict[int, list] = {}
    out = []
    for i in range(n):
        s = URIRef(f"https://w3id.org/pmk-net/world/bench/obj{i % objects}")
        add = [(s, PROPS[k], Literal(i * 1e-3 + k)) for k in range(4)]
        out.append((add, last.get(i % objects, [])))
        last[i % objects] = add
    return out


def delta_path(n: int) -> list[tuple[str, float, str, float]]:
    """Both ends of the delta path in one process, no threads or zenoh: the writer's replica
    commits and encodes, the reader's decodes and applies; against bare rdflib on both ends."""
    from pmk_net.agent.runtime import _as_sent

    updates = pose_updates(n)

    def bare():
        gw, gr = Graph(), Graph()
        for add, remove in updates:
            for g in (gw, gr):
                for t in remove:
                    g.remove(t)
                for t in add:
                    g.add(t)

    def pmk():
        w = Replica("bench", "writer", functional=PROPS[:4])
        r = Replica("bench", "reader", functional=PROPS[:4])
        for add, remove in updates:
            (a, aw), (rm, rw) = _as_sent(add), _as_sent(remove)
            d = w.commit(a, rm)
            r.offer(Delta.from_msgpack(d.to_msgpack((aw, rw))))

    base, t = timed(bare), timed(pmk)
    per = lambda s: f"{s / n * 1e6:8.1f} µs/delta"
    return [("rdflib remove + add, both ends (baseline)", base, per(base), 1.0),
            ("check, commit, encode | decode, offer", t, per(t), t / base)]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--sizes", type=int, nargs="+", default=[10_000, 100_000])
    args = ap.parse_args()
    print(f"# bench/replica.py — {time.strftime('%Y-%m-%d')} — {platform.processor() or platform.machine()}, "
          f"Python {platform.python_version()}")
    for n in args.sizes:
        print(f"\n## {n} triples ({n // 10} deltas of 10 triples)")
        print(f"{'work':45} {'seconds':>8}  {'rate':>20}  {'× baseline':>10}")
        for name, secs, extra, ratio in bench(n):
            print(f"{name:45} {secs:8.3f}  {extra:>20}  {ratio:10.2f}")
    n = 5000
    print(f"\n## the delta path in one process: {n} pose updates (4 functional triples added, 4 removed)")
    print(f"{'work':45} {'seconds':>8}  {'rate':>20}  {'× baseline':>10}")
    for name, secs, extra, ratio in delta_path(n):
        print(f"{name:45} {secs:8.3f}  {extra:>20}  {ratio:10.2f}")


if __name__ == "__main__":
    main()

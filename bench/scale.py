"""Knowledge at scale (issue 16): each figure beside its baseline, measured in the same run.

    python bench/scale.py [--sizes 10000,100000] [--hour logs/scale-hour.mcap] [--memory 100000,1000000]

Sections (each prints its baseline first):

- stores: the merged view's candidates on the same triples and the same work — rdflib's
  ``CountedMemory`` (the store before the third round), ``IdStore`` (the replica's now,
  through rdflib's Graph API), pyoxigraph (from Python, terms converted both ways), and
  interned-term indexes of our own (ids in nested dicts) — load, 10-triple deltas, one-subject
  lookups, the spatial join's fact read, SPARQL; baseline: pyoxigraph's ``bulk_load`` of the
  same N-Triples;
- memory: bytes per triple of a whole Replica (writer graphs, merged view, history) and of the
  query process's pyoxigraph copy, each in a fresh process (RSS);
- apply (``--only apply``): a pose update committed and applied at replicas of the largest
  size, against msgpack's decode of its payload;
- late joiner in-process: snapshot decode + ``load_snapshot`` against pyoxigraph's bulk load;
- rebuild: a synthetic one-hour recording, raw MCAP read (the mcap library) against the
  checkpoint rebuild and the first answer of ``pmk inspect --at T query``;
- temporal at the 200,000-interval history cap; the answer of a fact and of a relation;
- the loop under query load: an agent answering hostile SPARQL and temporal queries while a
  peer writes 200 deltas/s: its longest hold of the loop, p99, and ``stats`` latency (zenoh on
  127.0.0.1), against a raw zenoh get round trip;
- the predicates off the loop: spatial, perception and reach over ``--objects`` generated
  objects on the merged view and on a view as of a moment (quiet, and with objects moved
  meanwhile); then the loop's holds while those queries run back to back and a peer writes
  200 deltas/s, with the predicates answered on the loop (the agent's job threads switched off:
  the code before) and off it — with Python's default GIL switch interval (5 ms) and the
  agent's (1 ms) — in the same agent, beside a raw zenoh get and ``stats``.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import random
import subprocess
import sys
import threading
import time

from rdflib import Graph, Literal, URIRef

from pmk_net.knowledge.idstore import IdStore
from pmk_net.knowledge.store import CountedMemory
from pmk_net.vocab import IOC, PMK, RDF, individual

W = "scale"
PROPS = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw, PMK.mass, PMK.width, PMK.depth, PMK.height)


def facts(n: int, first: int = 0) -> list[tuple]:
    """``n`` triples: objects with a type, eight numbers and a state (10 triples each), from
    the ``first``-th triple of the whole sequence on."""
    out = []
    for i in range(first // 10, (first + n) // 10):
        o = URIRef(individual(W, f"o{i}"))
        out.append((o, RDF.type, PMK.Artifact))
        out.append((o, PMK.hasState, Literal("ok")))
        out += [(o, p, Literal(i + k / 8)) for k, p in enumerate(PROPS)]
    return out


def best(fn, repeat: int = 3) -> float:
    times = []
    for _ in range(repeat):
        t0 = time.perf_counter()
        fn()
        times.append(time.perf_counter() - t0)
    return min(times)


def ntriples(triples: list[tuple]) -> str:
    return "".join(f"{s.n3()} {p.n3()} {o.n3()} .\n" for s, p, o in triples)


# --- the candidates ---------------------------------------------------------------------
class RdflibStore:
    name = "rdflib CountedMemory (before)"
    store = CountedMemory

    def __init__(self) -> None:
        self.g = Graph(store=self.store())
        self._add, self._remove = self.g.store.add, self.g.store.remove

    def load(self, triples):
        for t in triples:
            self._add(t, self.g)

    def delta(self, remove, add):
        for t in remove:
            self._remove(t, self.g)
        for t in add:
            self._add(t, self.g)

    def subject(self, s):
        return list(self.g.predicate_objects(s))

    def column(self, p):
        return {s: o for s, _, o in self.g.triples((None, p, None))}

    def sparql(self, q):
        return len(list(self.g.query(q)))


class IdGraph(RdflibStore):
    name = "IdStore via rdflib Graph (now)"
    store = IdStore


class OxStore:
    name = "pyoxigraph, from Python"

    def __init__(self) -> None:
        import pyoxigraph as ox
        self.ox, self.st, self._nodes = ox, ox.Store(), {}

    def _t(self, term):
        ox = self.ox
        if isinstance(term, URIRef):
            n = self._nodes.get(term)
            if n is None:
                n = self._nodes[term] = ox.NamedNode(str(term))
            return n
        return ox.Literal(str(term), datatype=ox.NamedNode(str(term.datatype))) if term.datatype \
            else ox.Literal(str(term))

    def _back(self, term):
        ox = self.ox
        if isinstance(term, ox.NamedNode):
            return URIRef(term.value)
        return Literal(term.value, datatype=URIRef(term.datatype.value))

    def quad(self, t):
        return self.ox.Quad(self._t(t[0]), self._t(t[1]), self._t(t[2]))

    def load(self, triples):
        self.st.extend([self.quad(t) for t in triples])

    def delta(self, remove, add):
        for t in remove:
            self.st.remove(self.quad(t))
        for t in add:
            self.st.add(self.quad(t))

    def subject(self, s):
        return [(self._back(q.predicate), self._back(q.object)) for q in self.st.quads_for_pattern(self._t(s), None, None)]

    def column(self, p):
        return {self._back(q.subject): self._back(q.object) for q in self.st.quads_for_pattern(None, self._t(p), None)}

    def sparql(self, q):
        return len(list(self.st.query(q)))


class InternedStore:
    name = "interned ids, our own indexes"

    def __init__(self) -> None:
        self.ids: dict = {}
        self.terms: list = []
        self.spo: dict = {}
        self.pos: dict = {}

    def _id(self, t):
        i = self.ids.get(t)
        if i is None:
            i = self.ids[t] = len(self.terms)
            self.terms.append(t)
        return i

    def load(self, triples):
        for t in triples:
            self._add(t)

    def _add(self, t):
        s, p, o = self._id(t[0]), self._id(t[1]), self._id(t[2])
        self.spo.setdefault(s, {}).setdefault(p, set()).add(o)
        self.pos.setdefault(p, {}).setdefault(o, set()).add(s)

    def delta(self, remove, add):
        for t in remove:
            s, p, o = self.ids[t[0]], self.ids[t[1]], self.ids[t[2]]
            self.spo[s][p].discard(o)
            self.pos[p][o].discard(s)
        for t in add:
            self._add(t)

    def subject(self, s):
        terms = self.terms
        return [(terms[p], terms[o]) for p, os_ in self.spo.get(self.ids.get(s), {}).items() for o in os_]

    def column(self, p):
        terms = self.terms
        return {terms[s]: terms[o] for o, ss in self.pos.get(self.ids.get(p), {}).items() for s in ss}

    def sparql(self, q):
        return None  # no SPARQL engine of our own


CANDIDATES = (RdflibStore, IdGraph, OxStore, InternedStore)
SPARQL = ("SELECT ?s ?x ?y WHERE { ?s <%s> ?x . ?s <%s> ?y . FILTER(?x > ?y) }"
          % (PMK.positionX, PMK.mass))


def stores(n: int) -> None:
    import pyoxigraph as ox
    triples = facts(n)
    text = ntriples(triples)
    base = best(lambda: ox.Store().bulk_load(text, ox.RdfFormat.N_TRIPLES))
    print(f"\n## stores, {n} triples — baseline: pyoxigraph bulk_load of the same N-Triples "
          f"{base * 1000:.0f} ms ({n / base / 1000:.0f}k triples/s)")
    print(f"{'candidate':32} {'load ms':>9} {'× bulk':>7} {'delta µs':>9} {'lookup µs':>10} "
          f"{'join ms':>8} {'SPARQL ms':>10}")
    rng = random.Random(1)
    subjects = [triples[10 * rng.randrange(n // 10)][0] for _ in range(500)]
    for cls in CANDIDATES:
        st = cls()
        load = best(lambda: cls().load(triples), 1)
        st.load(triples)
        deltas = []
        for k in range(200):
            o = triples[10 * rng.randrange(n // 10)][0]
            old = [(o, p, v) for p, v in st.subject(o) if p in PROPS[:4]]
            deltas.append((old, [(o, p, Literal(rng.random())) for p in PROPS[:4]]))
        t0 = time.perf_counter()
        for remove, add in deltas:
            st.delta(remove, add)
        delta = (time.perf_counter() - t0) / len(deltas)
        lookup = best(lambda: [st.subject(s) for s in subjects]) / len(subjects)
        join = best(lambda: [st.column(p) for p in PROPS[:3]])
        q = st.sparql(SPARQL)
        sq = best(lambda: st.sparql(SPARQL), 1) if q is not None else None
        print(f"{cls.name:32} {load * 1000:9.0f} {load / base:7.1f} {delta * 1e6:9.1f} {lookup * 1e6:10.1f} "
              f"{join * 1000:8.1f} {'—' if sq is None else f'{sq * 1000:10.0f}':>10}")


# --- memory, each in a fresh process --------------------------------------------------------
def _rss() -> int:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE")


def memory_child(kind: str, n: int) -> None:
    """RSS growth while building ``kind`` over ``n`` triples. A Replica's count includes its
    terms and triples (they are its own); a store's does not (the input, made first, is still
    alive when RSS is read again)."""
    import gc
    extra: dict = {}
    if kind in ("replica", "replica-nolog", "where"):  # its terms and triples are the replica's own: counted
        from pmk_net.knowledge.ontology import functional_properties, load_ontology
        from pmk_net.knowledge.replica import Replica
        keep = Replica(W, "m", functional=functional_properties(load_ontology()),
                       max_log=1_000_000 if kind == "replica" else 1)
        gc.collect()
        if kind == "where":
            import tracemalloc
            tracemalloc.start(1)
            was = tracemalloc.take_snapshot()
        before, t0 = _rss(), time.perf_counter()
        for i in range(0, n, 1000):  # made a delta at a time: the terms alive after are the replica's
            d = keep.commit(add=facts(1000, i))
            keep.logged_as(d.seq, d.to_msgpack())  # as an agent keeps its own deltas: their wire bytes
        extra["build_s"] = time.perf_counter() - t0
        del d
        # the packed columns' compaction (knowledge/packed.py; absent before session 7)
        maps = [ws.triples for ws in keep.writers.values()] + [keep.history._open]
        maps.append(keep.merged.store.pos)  # the store's indexes (packed since session 8, dicts before)
        maps = [m for m in maps if hasattr(m, "compactions")]
        steps = [m.longest_step_s for m in maps if hasattr(m, "longest_step_s")]
        if steps:
            extra["step_ms"] = max(steps) * 1000
            extra["compactions"] = sum(m.compactions for m in maps)
        if kind == "where":
            gc.collect()
            diff = tracemalloc.take_snapshot().compare_to(was, "lineno")
            extra["where"] = [(f"{st.traceback[0].filename.rsplit('/', 2)[-1]}:{st.traceback[0].lineno}",
                               st.size_diff / n) for st in diff[:16]]
            extra["traced"] = sum(st.size_diff for st in diff)
    elif kind == "oxigraph":
        triples = facts(n)
        from pmk_net.knowledge.oxstore import FactStore
        from pmk_net.wire.codec import encode_triple
        ops = [[1, *encode_triple(t)] for t in triples]
        gc.collect()
        before = _rss()
        keep = FactStore()
        for i in range(0, n, 5000):
            keep.change(ops[i:i + 5000])
    else:
        triples = facts(n)
        gc.collect()
        before = _rss()
        keep = {c.name: c for c in CANDIDATES}[kind]()
        keep.load(triples)
    gc.collect()
    print(json.dumps({"bytes": _rss() - before, "n": n, **extra}))
    del keep


MEMORY_KINDS = ("replica", "replica-nolog", "oxigraph", RdflibStore.name, IdGraph.name, InternedStore.name)


def memory(sizes: list[int], kinds: tuple[str, ...] = MEMORY_KINDS) -> None:
    print("\n## memory — bytes per triple (RSS growth of a fresh process while it builds the store; the "
          "input triples, made before and alive after, are not counted)")
    for n in sizes:
        for kind in kinds:
            out = subprocess.run([sys.executable, __file__, "--memory-child", kind, str(n)], capture_output=True,
                                 text=True, timeout=1800)
            got = json.loads(out.stdout.strip().splitlines()[-1]) if out.returncode == 0 else None
            label = {"replica": "Replica (writer graph + merged view + history + log)",
                     "replica-nolog": "Replica without its log (max_log 1)",
                     "where": "Replica without its log, under tracemalloc (RSS)",
                     "oxigraph": "query process copy (pyoxigraph FactStore)"}.get(kind, kind)
            if not got:
                print(f"{n:>8} {label:52} failed: {out.stderr[-200:]}")
                continue
            more = f"  built in {got['build_s']:.1f} s" if "build_s" in got else ""
            if "step_ms" in got:
                more += f", {got['compactions']} compaction steps, longest {got['step_ms']:.1f} ms"
            print(f"{n:>8} {label:52} {got['bytes'] / n:8.0f} B{more}")
            if "where" in got:
                print(f"{'':8} tracemalloc: {got['traced'] / n:.0f} B a triple traced; where (B a triple, file:line):")
                for line, b in got["where"]:
                    print(f"{'':10} {b:7.1f}  {line}")


# --- a delta's apply at a big replica -----------------------------------------------------------
def apply_cost(n: int, m: int = 3000) -> None:
    """A pose update (4 values replaced) committed at a writer and offered, keyed, to a reader,
    both holding ``n`` triples: p50 of each, against msgpack's decode of the same payload."""
    import statistics
    import msgpack
    from pmk_net.knowledge.ontology import functional_properties, load_ontology
    from pmk_net.knowledge.replica import Replica
    from pmk_net.wire import KeyedDelta
    func = functional_properties(load_ontology())
    a, b = Replica(W, "a", functional=func), Replica(W, "b", functional=func)
    for i in range(0, n, 1000):
        d = a.commit(add=facts(1000, i))
        b.offer(KeyedDelta.from_msgpack(d.to_msgpack()))
    sent, commits = [], []
    for j in range(m):
        o = URIRef(individual(W, f"o{(j * 7919) % (n // 10)}"))
        old = [t for t in a.merged.graph.triples((o, None, None)) if t[1] in PROPS[:4]]
        new = [(o, p, Literal(j + k / 16 + 0.001)) for k, p in enumerate(PROPS[:4])]
        t0 = time.perf_counter()
        d = a.commit(add=new, remove=old)
        commits.append(time.perf_counter() - t0)
        sent.append(d.to_msgpack())
    offers, raws = [], []
    for raw in sent:
        t0 = time.perf_counter()
        msgpack.unpackb(raw)
        t1 = time.perf_counter()
        b.offer(KeyedDelta.from_msgpack(raw), raw)
        offers.append(time.perf_counter() - t1)
        raws.append(t1 - t0)
    assert a.hashes() == b.hashes()
    base = statistics.median(raws)
    print(f"\n## a pose update (4 values replaced) at replicas of {n} triples, p50 of {m}")
    print(f"msgpack.unpackb of its payload (baseline)                {base * 1e6:8.1f} us  1.00x")
    for label, xs in (("commit at the writer (Replica.commit)", commits),
                      ("keyed decode + offer at the reader", offers)):
        x = statistics.median(xs)
        print(f"{label:56} {x * 1e6:8.1f} us  {x / base:.1f}x")


# --- late joiner, in-process ------------------------------------------------------------------
def late_joiner(n: int) -> None:
    import pyoxigraph as ox
    from pmk_net.knowledge.ontology import functional_properties, load_ontology
    from pmk_net.knowledge.replica import Replica
    from pmk_net.wire import KeyedSnapshot, Snapshot
    func = functional_properties(load_ontology())
    writer = Replica(W, "writer", functional=func)
    triples = facts(n)
    for i in range(0, n, 1000):
        writer.commit(add=triples[i:i + 1000])
    text = ntriples(triples)
    base = best(lambda: ox.Store().bulk_load(text, ox.RdfFormat.N_TRIPLES))
    enc = best(lambda: writer.snapshot().to_msgpack(), 1)
    snap = writer.snapshot().to_msgpack()
    dec = best(lambda: Snapshot.from_msgpack(snap), 1)
    s = Snapshot.from_msgpack(snap)

    def load():
        Replica(W, "late", functional=func).load_snapshot(s)

    ld = best(load, 1)
    kdec = best(lambda: KeyedSnapshot.from_msgpack(snap))  # best of 3, as the baseline
    ks = KeyedSnapshot.from_msgpack(snap)

    def kload():
        r = Replica(W, "late", functional=func)
        r.load_snapshot(ks)
        return r

    kld = best(kload)
    assert kload().hashes() == writer.hashes()
    from pmk_net.knowledge.merged import MergedView
    bulk = MergedView.load  # the same load with the merged view taking the triples one by one (before)

    def one_by_one(self, w, new, now, graph=None):
        if graph is None:  # (the code before session 7)
            return self.apply(w, [], list(new.items()), now)
        self.graphs[w] = graph  # the writer graph, which holds them already
        return self.apply(w, [], list(new.items()), now, held=True)

    MergedView.load = one_by_one
    try:
        one = best(kload)
    finally:
        MergedView.load = bulk
    print(f"\n## late joiner in-process, {n} triples ({len(snap) / 1e6:.1f} MB snapshot)")
    print(f"pyoxigraph bulk_load of the same N-Triples (baseline) {base * 1000:8.0f} ms  1.00x")
    print(f"snapshot encode at the holder                           {enc * 1000:8.0f} ms  {enc / base:.2f}x")
    print(f"snapshot decode at the joiner                           {dec * 1000:8.0f} ms  {dec / base:.2f}x")
    print(f"Replica.load_snapshot                                   {ld * 1000:8.0f} ms  {ld / base:.2f}x")
    print(f"decode + load (rdflib terms)                            {(dec + ld) * 1000:8.0f} ms  {(dec + ld) / base:.2f}x")
    print(f"keyed decode at the joiner (KeyedSnapshot)              {kdec * 1000:8.0f} ms  {kdec / base:.2f}x")
    print(f"Replica.load_snapshot of the keyed one                  {kld * 1000:8.0f} ms  {kld / base:.2f}x")
    print(f"keyed decode + load (the agent's path)                  {(kdec + kld) * 1000:8.0f} ms  {(kdec + kld) / base:.2f}x")
    print(f"  load with the merged view one triple at a time (before) {one * 1000:8.0f} ms  {one / base:.2f}x")


# --- rebuild of a long recording ---------------------------------------------------------------
def rebuild(path: str, seconds: float) -> None:
    from mcap.reader import make_reader

    from pmk_net.recording import inspect as ops
    from pmk_net.recording.checkpoint import scan, state_near
    from pmk_net.recording.mcapio import read_entries
    from pmk_net.recording.synthetic import write_run
    if not os.path.exists(path):
        os.makedirs(os.path.dirname(path) or ".", exist_ok=True)
        t0 = time.perf_counter()
        write_run(path, W, seconds=seconds, rate=200, writers=("a", "b", "c", "d"), objects=100)
        print(f"\n(wrote {path}: {seconds:.0f} s at 200 deltas/s in {time.perf_counter() - t0:.0f} s)")
    size = os.path.getsize(path)

    def raw():
        with open(path, "rb") as f:
            return sum(1 for _ in make_reader(f).iter_messages())

    t0 = time.perf_counter()
    msgs = raw()
    t_raw = time.perf_counter() - t0
    t0 = time.perf_counter()
    mine = sum(1 for _ in read_entries(path))
    t_own = time.perf_counter() - t0
    print(f"\n## rebuild of a {seconds / 3600:.2f} h recording ({msgs} messages, {size / 1e6:.0f} MB)")
    print(f"raw mcap read (mcap library, every message)     {t_raw:7.2f} s  {msgs / t_raw:9.0f} msg/s  1.00x")
    print(f"pmk's own sequential read                       {t_own:7.2f} s  {mine / t_own:9.0f} msg/s  {t_raw / t_own:.2f}x")
    for at in ("end", "1800", "end-1"):
        t0 = time.perf_counter()
        sc = scan(path)
        t = ops.parse_at(at, sc)
        state, info = state_near(sc, t)
        t_state = time.perf_counter() - t0
        covered = sum(1 for c in sc.chunks if c[2] <= t) / max(1, len(sc.chunks)) * msgs
        t0 = time.perf_counter()
        got = ops.ask_from_checkpoint(path, at, "sparql", {"query": "SELECT (COUNT(*) AS ?n) WHERE { ?s ?p ?o }"})
        t_answer = time.perf_counter() - t0
        rate = covered / t_state
        print(f"state at --at {at:6} from its checkpoint          {t_state:7.2f} s  {rate:9.0f} msg/s  "
              f"{rate / (msgs / t_raw):.2f}x  (decoded {info['decoded']} messages; vv {sum(state.vv().values())})")
        print(f"  first answer of inspect --at {at} query sparql  {t_answer:7.2f} s  ({got[0]['answers']})")


# --- temporal at the history cap ------------------------------------------------------------------
def temporal(cap: int = 200_000) -> None:
    from pmk_net.knowledge.history import FactHistory
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.reasoning import Context, answer
    onto = load_ontology()
    h, g = FactHistory(cap), Graph()
    objs = [URIRef(individual(W, f"o{i}")) for i in range(50)]
    for o in objs:
        g.add((o, RDF.type, IOC.Cup))
    t, k, vals = 0, 0, {}
    while len(h) < cap + 50 * 3:
        o = objs[k % 50]
        k += 1
        for p in PROPS[:3]:
            old = vals.get((o, p))
            if old is not None:
                h.ended((o, p, old), t)
            vals[(o, p)] = v = Literal(random.random())
            h.began((o, p, v), t)
        t += 1_000_000
    h.began((objs[2], PMK.hasState, Literal("ok")), 0)
    ctx = Context(W, onto, g, h)
    fact = {"a": {"subject": "o1", "predicate": "pmk:positionX"}, "b": {"subject": "o2", "predicate": "pmk:hasState"}}
    pairs = {"a": {"subject": "o1", "predicate": "pmk:positionX"}, "b": {"subject": "o2", "predicate": "pmk:positionX"},
             "relation": "before"}
    rel = {"a": {"subject": "o1", "relation": "on", "object": "o2"}, "b": {"subject": "o3", "predicate": "pmk:positionX"}}
    snap = best(h.snapshot)
    t_fact = best(lambda: answer(ctx, "temporal", fact), 3)
    n_pairs = len(answer(ctx, "temporal", pairs).answers)
    t_pairs = best(lambda: answer(ctx, "temporal", pairs), 1)
    t_rel = best(lambda: answer(ctx, "temporal", rel), 1)
    print(f"\n## temporal at the history cap ({len(h)} intervals) — goal 50 ms")
    print(f"history snapshot (the copy taken on the loop)   {snap * 1000:8.1f} ms")
    print(f"temporal of a pose fact and a state fact        {t_fact * 1000:8.1f} ms")
    print(f"temporal of two pose facts, all pairs           {t_pairs * 1000:8.1f} ms  ({n_pairs} answers)")
    print(f"temporal of a relation (on, replayed poses)     {t_rel * 1000:8.1f} ms  (off the loop, on a job thread)")


# --- the loop under query load (real zenoh on 127.0.0.1) -----------------------------------------
def sample(z, seconds: float, stats_key: str, timeout: float) -> tuple[list[float], list[float], list]:
    """For ``seconds``, every 50 ms: a raw zenoh get of ``scale/raw`` (the baseline) and a get of
    ``stats_key``, each timed (ms); with the last ``stats`` reply. A ``stats`` with no answer
    stops the bench."""
    stats_ms, raw_ms, got = [], [], []
    t_end = time.monotonic() + seconds
    while time.monotonic() < t_end:
        t0 = time.perf_counter()
        list(z.get("scale/raw", timeout=5))
        raw_ms.append((time.perf_counter() - t0) * 1000)
        t0 = time.perf_counter()
        got = list(z.get(stats_key, timeout=timeout))
        stats_ms.append((time.perf_counter() - t0) * 1000)
        assert got and got[0].ok is not None, f"no answer from {stats_key} within {timeout} s"
        time.sleep(0.05)
    return raw_ms, stats_ms, got


def loop_load(seconds: float) -> None:
    import msgpack
    import zenoh

    from pmk_net.agent.runtime import Agent
    from pmk_net.transport import keys
    from pmk_net.transport.config import ZenohOptions, free_port, zenoh_config
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    opts = ZenohOptions(connect=(endpoint,))
    with zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))) as z, \
            Agent(W, "victim", opts) as victim, Agent(W, "writer", opts) as writer:
        q = z.declare_queryable("scale/raw", zenoh.handlers.Callback(
            lambda query: (query.reply("scale/raw", b"x" * 300), query.drop()), indirect=False))
        for i in range(0, 1750, 50):
            writer.assert_facts(add=facts(1750)[i:i + 50])
        victim.wait_for(lambda r: r.seq("writer") >= 35, 30)
        stop = threading.Event()

        def write():
            k = 0
            while not stop.is_set():
                writer.assert_facts(add=[(URIRef(individual(W, "probe")), PMK.mass, Literal(float(k)))],
                                    remove=[(URIRef(individual(W, "probe")), PMK.mass, Literal(float(k - 1)))])
                k += 1
                time.sleep(0.005)

        def hostile():
            while not stop.is_set():
                list(z.get(keys.query(W, "victim", "sparql"), timeout=10, payload=msgpack.packb(
                    {"v": 1, "args": {"query": "SELECT (COUNT(*) AS ?n) WHERE { ?a ?b ?c . ?d ?e ?f . ?g ?h ?i }",
                                      "budget_ms": 1000}})))

        threads = [threading.Thread(target=f, daemon=True) for f in (write, hostile)]
        for th in threads:
            th.start()
        raw_ms, stats_ms, victim_stats = sample(z, seconds, keys.query(W, "victim", "stats"), 10)
        stop.set()
        loop = victim.statistics()
        st = msgpack.unpackb(victim_stats[0].ok.payload.to_bytes(), raw=False)["answers"][0]
        q.undeclare()
    pct = lambda xs, f: sorted(xs)[min(len(xs) - 1, int(f * len(xs)))]
    print(f"\n## the loop under query load, {seconds:.0f} s: hostile SPARQL (budget 1 s) back to back, "
          f"a peer writing ~200 deltas/s")
    print(f"raw zenoh get round trip (baseline)   p50 {pct(raw_ms, .5):7.2f} ms  p99 {pct(raw_ms, .99):7.2f} ms")
    print(f"stats round trip meanwhile            p50 {pct(stats_ms, .5):7.2f} ms  p99 {pct(stats_ms, .99):7.2f} ms  "
          f"({pct(stats_ms, .5) / pct(raw_ms, .5):.1f}x raw p50)")
    print(f"the victim's loop: {st['loop']}; query process restarts {st['sparql']['restarts']}; "
          f"timeouts {st['counters'].get('queries.error.timeout', 0)}; deltas applied {st['vv']}")
    del loop


# --- the predicates off the loop (issue 16, second round) ----------------------------------------
CLASSES = (IOC.Box, IOC.WineGlass, IOC.Can, IOC.Cup, IOC.SmallTable)


def layout(n: int, seed: int = 7) -> list[tuple]:
    """n objects in a 4 m square, about half standing on another one, and the two robots."""
    from pmk_net.knowledge.ontology import load_ontology
    onto, rng, out, placed = load_ontology(), random.Random(seed), [], []
    for i in range(n):
        cls = rng.choice(CLASSES)
        h = float(onto.value(cls, PMK.height))
        if placed and rng.random() < 0.5:
            ux, uy, uz, uh = rng.choice(placed)
            x, y, z = ux + rng.uniform(-0.05, 0.05), uy + rng.uniform(-0.05, 0.05), uz + uh
        else:
            x, y, z = rng.uniform(0, 4), rng.uniform(0, 4), 0.0
        placed.append((x, y, z, h))
        s = URIRef(individual(W, f"o{i}"))
        out.append((s, RDF.type, cls))
        out += [(s, p, Literal(float(v))) for p, v in zip(PROPS[:4], (x, y, z, rng.uniform(-3, 3)))]
    for name, cls, x in (("yumi", IOC.YuMi, 1.0), ("tiago", IOC.TIAGo, 3.0)):
        s = URIRef(individual(W, name))
        out.append((s, RDF.type, cls))
        out += [(s, p, Literal(v)) for p, v in zip(PROPS[:4], (x, -0.5, 0.0, 1.5708))]
    return out


PREDICATE_LOAD = (("spatial", {}), ("perception", {}), ("robot-reachability-grasping", {"artifact": "o1"}),
                  ("spatial", {"subject": "o3"}), ("robot-reachability-placement", {"arm": "ioc:YuMi_LeftArm"}))


def view_cost(n: int) -> None:
    """The same predicates on the merged view itself and on a view as of a moment (no copy made),
    quiet and after 10 % of the objects moved meanwhile."""
    from pmk_net.agent.loading import load_knowledge_base
    from pmk_net.knowledge import Replica
    from pmk_net.reasoning import Context, answer
    onto, _, functional = load_knowledge_base()
    r = Replica(W, "a", functional=functional)
    r.commit(add=layout(n))
    ask = lambda g: [answer(Context(W, onto, g), p, dict(a)) for p, a in PREDICATE_LOAD]
    ask(r.merged.graph)
    live = best(lambda: ask(r.merged.graph))
    r.merged.as_of().close()
    t0 = time.perf_counter()
    for _ in range(100):
        r.merged.as_of().close()
    quiet_open = (time.perf_counter() - t0) / 100
    view = r.merged.as_of()
    quiet = best(lambda: ask(view.graph))
    rng = random.Random(3)
    for i in rng.sample(range(n), n // 10):
        s = URIRef(individual(W, f"o{i}"))
        old = [(s, p, o) for _, p, o in r.merged.graph.triples((s, PMK.positionZ, None))]
        r.commit(add=[(s, PMK.positionZ, Literal(rng.uniform(0, 1)))], remove=old)
    moved = best(lambda: ask(view.graph))
    assert [a.answers for a in ask(view.graph)] != [a.answers for a in ask(r.merged.graph)]
    view.close()
    print(f"\n## the predicates over {n} objects ({', '.join(p for p, _ in PREDICATE_LOAD)}), one round")
    print(f"on the merged view itself (before: on the loop)   {live * 1000:8.1f} ms  1.00x")
    print(f"on a view as of a moment, quiet                   {quiet * 1000:8.1f} ms  {quiet / live:.2f}x  "
          f"(opened in {quiet_open * 1e6:.0f} µs)")
    print(f"  ... after {n // 10} objects moved meanwhile          {moved * 1000:8.1f} ms  {moved / live:.2f}x")


def predicate_load(seconds: float, n: int) -> None:
    """The loop's holds while spatial/perception/reach queries over n objects run back to back
    and a peer writes ~200 deltas/s: with the predicates on the loop (job threads off: the code
    before) and off it, in the same agent, beside a raw zenoh get."""
    import msgpack
    import zenoh

    from pmk_net.agent.runtime import Agent
    from pmk_net.agent.worker import LoopClock
    from pmk_net.transport import keys
    from pmk_net.transport.config import ZenohOptions, free_port, zenoh_config
    endpoint = f"tcp/127.0.0.1:{free_port()}"
    opts = ZenohOptions(connect=(endpoint,))
    with zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))) as z, \
            Agent(W, "victim", opts) as victim, Agent(W, "writer", opts) as writer:
        q = z.declare_queryable("scale/raw", zenoh.handlers.Callback(
            lambda query: (query.reply("scale/raw", b"x" * 300), query.drop()), indirect=False))
        scene = layout(n)
        for i in range(0, len(scene), 500):
            writer.assert_facts(add=scene[i:i + 500])
        seq = writer.vv()["writer"]
        victim.wait_for(lambda r: r.seq("writer") >= seq, 60)
        jobs = victim.jobs
        print(f"\n## the loop under predicate load, {seconds:.0f} s each: {', '.join(p for p, _ in PREDICATE_LOAD)} "
              f"over {n} objects back to back, a peer writing ~200 deltas/s")
        modes = (("on the loop (before)", 0.005), ("off the loop, GIL switch 5 ms", 0.005),
                 ("off the loop, 1 ms (now)", 0.001))
        for mode, switch in modes:
            sys.setswitchinterval(switch)  # Python's default, then the agent's (runtime.LOOP_SWITCH_S)
            victim.call(lambda: setattr(victim.answerer, "jobs", None if "before" in mode else jobs))
            stop, done, took = threading.Event(), [0], []

            def write():
                k, probe = 0, URIRef(individual(W, "probe"))
                while not stop.is_set():
                    writer.assert_facts(add=[(probe, PMK.mass, Literal(float(k)))],
                                        remove=[(probe, PMK.mass, Literal(float(k - 1)))])
                    k += 1
                    time.sleep(0.005)

            def load():
                while not stop.is_set():
                    for p, a in PREDICATE_LOAD:
                        t0 = time.perf_counter()
                        got = list(z.get(keys.query(W, "victim", p), timeout=30,
                                         payload=msgpack.packb({"v": 1, "args": a})))
                        assert got and got[0].ok is not None, (p, got)
                        took.append(time.perf_counter() - t0)
                        done[0] += 1

            clock = LoopClock()
            victim.call(lambda: setattr(victim, "loop_clock", clock))
            threads = [threading.Thread(target=f, daemon=True) for f in (write, load)]
            for th in threads:
                th.start()
            raw_ms, stats_ms, _ = sample(z, seconds, keys.query(W, "victim", "stats"), 30)
            stop.set()
            for th in threads:
                th.join(60)
            loop = victim.call(clock.to_wire)
            pct = lambda xs, f: sorted(xs)[min(len(xs) - 1, int(f * len(xs)))]
            print(f"{mode:29} loop p50 {loop['p50_ms']:6.2f} ms  p99 {loop['p99_ms']:7.2f} ms  max "
                  f"{loop['max_ms']:7.1f} ms over {loop['events']} events; stats p50 {pct(stats_ms, .5):6.2f} ms "
                  f"p99 {pct(stats_ms, .99):7.2f} ms; raw get p50 {pct(raw_ms, .5):5.2f} ms p99 {pct(raw_ms, .99):5.2f} ms; "
                  f"{done[0]} queries, p50 {pct(took, .5) * 1000:.0f} ms")
        victim.call(lambda: setattr(victim.answerer, "jobs", jobs))
        q.undeclare()


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--sizes", default="10000,100000")
    ap.add_argument("--memory", default="100000,1000000")
    ap.add_argument("--hour", default="logs/scale-hour.mcap")
    ap.add_argument("--seconds", type=float, default=3600)
    ap.add_argument("--load-seconds", type=float, default=20)
    ap.add_argument("--only", default="stores,memory,late,rebuild,temporal,loop,predicates")
    ap.add_argument("--objects", type=int, default=1000)
    ap.add_argument("--switch-interval", type=float, help="sys.setswitchinterval for this process (s)")
    ap.add_argument("--memory-child", nargs=2)
    ap.add_argument("--memory-kinds", default=",".join(MEMORY_KINDS), help="which of the memory section's rows")
    ns = ap.parse_args()
    if ns.memory_child:
        memory_child(ns.memory_child[0], int(ns.memory_child[1]))
        return
    only = set(ns.only.split(","))
    if ns.switch_interval:
        sys.setswitchinterval(ns.switch_interval)
    print(f"# bench/scale.py — {time.strftime('%Y-%m-%d %H:%M UTC', time.gmtime())}, {platform.machine()}, "
          f"{os.cpu_count()} CPUs, Python {platform.python_version()}, load {os.getloadavg()[0]:.1f}, "
          f"switch interval {sys.getswitchinterval() * 1000:g} ms")
    sizes = [int(x) for x in ns.sizes.split(",") if x]
    if "stores" in only:
        for n in sizes:
            stores(n)
    if "memory" in only:
        memory([int(x) for x in ns.memory.split(",") if x], tuple(ns.memory_kinds.split(",")))
    if "apply" in only:
        apply_cost(max(sizes))
    if "late" in only:
        late_joiner(max(sizes))
    if "rebuild" in only:
        rebuild(ns.hour, ns.seconds)
    if "temporal" in only:
        temporal()
    if "loop" in only:
        loop_load(ns.load_seconds)
    if "predicates" in only:
        view_cost(ns.objects)
        predicate_load(ns.load_seconds, ns.objects)


if __name__ == "__main__":
    main()

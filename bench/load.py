"""Load benchmark (issue 8): N agent processes, each writing R deltas/s for S seconds, on 127.0.0.1.

    python bench/load.py [--agents 5] [--rate 200] [--seconds 60] [--raw-seconds 10]
    python bench/load.py --seconds 180 --max-log 1000 --max-history 5000 --plot logs/load_rss.png

Each delta is what a tracker writes for one moving object: the old pose removed, the new one
added (3 triples out, 3 in), for one of ``--objects`` objects per writer, so the knowledge stays
the same size while the traffic flows: any growth of memory is the system's own. In the same
run, the same processes first do the same at the same rate with raw zenoh puts of the same
encoded size (the baseline). Reported, per phase:

- loss: every process must end with every writer's last seq (agents: equal §6 digests too);
  for the agents, how many deltas had to be repaired from ``log/`` (``sync.log_fetches``);
- one-way latency: the writer's ``time_ns`` to the moment the reader applied it (p50, p99);
- achieved rate against the offered one;
- memory: each agent process's RSS (``/proc/<pid>/status``) every ``--sample`` s, printed every
  10 s beside what each agent holds (log entries, fact-history intervals, inbox backlog, Python
  heap blocks); a verdict compares the RSS slope over the last third of the writing with the
  first third; ``--plot`` draws RSS over time per agent. ``--max-log`` / ``--max-history`` set
  the agents' caps (defaults: the runtime's ``LOG_KEEP`` and ``FactHistory``'s), so that a run
  of a few minutes goes past them.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import threading
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import Child, emit, paced, pct  # noqa: E402  (bench/harness.py)
from pmk_net.transport.config import DEFAULT_LEASE_MS, free_port as _free_port  # noqa: E402

WORLD = "loadbench"
RAW_KEY = "bench/load/raw/"
#: the verdict: the last third's RSS slope at most this share of the first third's ...
FLAT_SHARE = 0.10
#: ... or at most this many MB a minute (a run whose caps are reached at once starts flat)
FLAT_MB_PER_MIN = 0.5


def _rss_kb(pid: int) -> int:
    try:
        for line in Path(f"/proc/{pid}/status").read_text().splitlines():
            if line.startswith("VmRSS:"):
                return int(line.split()[1])
    except OSError:  # the process is gone
        pass
    return 0


# --- child ----------------------------------------------------------------------------------
def _pose(world: str, name: str, i: int, objects: int = 4):
    from rdflib import Literal, URIRef

    from pmk_net.vocab import PMK, individual

    thing = URIRef(individual(world, f"{name}-obj{i % objects}"))
    return [(thing, p, Literal(float(f"{v:.4f}"))) for p, v in
            ((PMK.positionX, 0.1 + i * 1e-4), (PMK.positionY, -0.2 - i * 1e-4), (PMK.positionZ, 0.8))]


class Reservoir:
    """A uniform sample of at most ``size`` values in memory allocated up front: the benchmark's
    own bookkeeping must not be what grows in a memory run.

    >>> r = Reservoir(10)
    >>> for i in range(1000): r.add(float(i))
    >>> (r.seen, len(r.values()), all(0 <= v < 1000 for v in r.values()))
    (1000, 10, True)
    """

    def __init__(self, size: int = 20_000) -> None:
        import random
        from array import array

        self._a, self.seen, self._rand = array("d", bytes(8 * size)), 0, random.Random(0)

    def add(self, v: float) -> None:
        if self.seen < len(self._a):
            self._a[self.seen] = v
        else:
            j = self._rand.randrange(self.seen + 1)
            if j < len(self._a):
                self._a[j] = v
        self.seen += 1

    def values(self) -> list[float]:
        return list(self._a[:min(self.seen, len(self._a))])


class GcPauses:
    """Count and time the cyclic collector's passes (they hold the GIL: zenoh's callbacks wait)."""

    def __init__(self) -> None:
        import gc

        self.n2, self.max2_ms, self.total2_ms, self.total_ms, self._t0 = 0, 0.0, 0.0, 0.0, 0.0
        self.over_1s, self.cpu2_ms, self._c0 = 0, 0.0, 0.0
        gc.callbacks.append(self._on_gc)

    def _on_gc(self, phase: str, info: dict) -> None:
        if phase == "start":
            self._t0, self._c0 = time.perf_counter(), time.thread_time()
            return
        ms = (time.perf_counter() - self._t0) * 1000
        if info["generation"] == 2:  # CPU time too: on a shared machine wall time is mostly waiting
            self.cpu2_ms += (time.thread_time() - self._c0) * 1000
        self.total_ms += ms
        if info["generation"] == 2:
            self.n2, self.max2_ms, self.total2_ms = self.n2 + 1, max(self.max2_ms, ms), self.total2_ms + ms
            self.over_1s += ms > 1000

    def to_dict(self) -> dict:
        import gc

        return {"gc_full": self.n2, "gc_full_max_ms": round(self.max2_ms, 1), "gc_full_total_ms": round(self.total2_ms),
                "gc_full_over_1s": self.over_1s, "gc_full_cpu_ms": round(self.cpu2_ms), "gc_total_ms": round(self.total_ms), "gc_frozen": gc.get_freeze_count()}


GC = GcPauses()


def _holdings(agent) -> dict:
    """What the agent holds, read from another thread: only len() of containers the loop
    mutates (atomic under the GIL), so that a starved loop does not delay the sample."""
    r = agent.replica
    writers = list(r.writers.values())
    h, c = r.history, agent.stats.counters
    return {"log": sum(len(w.log) for w in writers), "held": sum(len(w.held) for w in writers),
            "triples": sum(len(w.triples) for w in writers), "merged": len(r.merged.graph),
            "history_closed": len(h._order), "history_open": len(h._open),
            "inbox": agent._inbox.qsize(), "py_blocks": sys.getallocatedblocks(),
            "mismatches": len(agent.receiver.mismatches), "members": len(agent.membership.members),
            "log_fetches": c.get("sync.log_fetches", 0), "log_served": c.get("log.served", 0),
            "snapshots_served": c.get("snapshot.served", 0), **GC.to_dict()}


def _sample_holdings(agent, path: str, period: float, stop: threading.Event) -> None:
    t0 = time.monotonic()
    with open(path, "w") as f:
        while not stop.wait(period):
            try:
                row = {"t": round(time.monotonic() - t0, 2), **_holdings(agent)}
            except RuntimeError:  # a dict grew while read: the next sample will do
                continue
            f.write(json.dumps(row) + "\n")
            f.flush()


def _frozen_garbage() -> int:
    """Unreachable objects a full pass finds once the frozen heap is given back (what freezing
    kept from the collector; pmk_net/agent/heap.py). Ends the freeze: call it last."""
    import gc

    gc.unfreeze()
    return gc.collect()


def child_agent(ns: argparse.Namespace) -> None:
    from pmk_net.agent.runtime import Agent, AgentTimeout
    from pmk_net.transport.config import ZenohOptions

    if ns.gc_full_every:
        import gc

        gc.set_threshold(*gc.get_threshold()[:2], ns.gc_full_every)
    lat = Reservoir()
    names = [f"a{i}" for i in range(ns.agents)]

    def observe(delta) -> None:
        if delta.agent != ns.name and delta.seq % 5 == 0:
            lat.add((time.time_ns() - delta.time_ns) / 1e6)

    with Agent(WORLD, ns.name, ZenohOptions(connect=(ns.connect,), lease_ms=ns.lease_ms), max_log=ns.max_log,
               max_history=ns.max_history) as agent:
        agent.observe(observe)
        agent.wait_members(lambda m: set(names) <= set(m.alive()), 60)
        emit(ready=True, pid=os.getpid())
        sys.stdin.readline()  # "go": every process starts writing at once
        stop = threading.Event()
        if ns.holdings:
            threading.Thread(target=_sample_holdings, args=(agent, ns.holdings, ns.sample, stop),
                             daemon=True).start()
        last: dict[int, list] = {}

        def step(i: int) -> None:
            k = i % ns.objects
            new = _pose(WORLD, ns.name, i, ns.objects)
            agent.assert_facts(add=new, remove=last.get(k, ()))
            last[k] = new

        t0 = time.monotonic()
        n = paced(ns.rate, ns.seconds, step)
        emit(wrote=n, seconds=time.monotonic() - t0)
        # wait from the moment the slowest writer is done (the parent says when), not from our
        # own end: a starved writer may still be writing long after this one finished
        want = json.loads(sys.stdin.readline())
        t1 = time.monotonic()
        try:
            agent.wait_for(lambda r: all(r.seq(w) >= s for w, s in want.items()), ns.settle_timeout)
        except AgentTimeout:  # reported as loss, with what the replica still waits for
            emit(stuck=agent.call(lambda: {"agent": ns.name, "vv": agent.replica.vv(), "gaps": agent.replica.gaps(),
                                             "zenoh_peers": len(list(agent.link.session.info.peers_zid())),
                                             "alive": agent.membership.alive(),
                                             "peer_digests": {p: (d.vv, d.time_ns) for p, d in agent.peers.items()},
                                             "held": {w: len(s.held) for w, s in agent.replica.writers.items()},
                                             "behind": dict(agent.sync.behind),
                                             "inflight": dict(agent.sync.inflight)}), file=sys.stderr)
        settle_s = time.monotonic() - t1
        stop.set()
        d = agent.digest()
        st = agent.statistics()
        held = agent.call(lambda: _holdings(agent))
        held["frozen_garbage"] = agent.call(_frozen_garbage)
        emit(done=True, vv=d.vv, hashes=d.hashes, settle_s=settle_s, counters=st["counters"],
              rejected=st["rejected"], lat_p50=pct(lat.values(), 0.5), lat_p99=pct(lat.values(), 0.99),
              lat_n=lat.seen, holdings=held)
        sys.stdin.readline()  # stay in the world until every process is done


def child_raw(ns: argparse.Namespace) -> None:
    import zenoh

    from pmk_net.transport.config import ZenohOptions, zenoh_config
    from pmk_net.transport.link import settle
    from pmk_net.wire import Delta
    from pmk_net.vocab import graph_iri

    names = [f"a{i}" for i in range(ns.agents)]
    got = {w: 0 for w in names}
    lat: list[float] = []
    done = threading.Event()
    n = int(ns.rate * ns.seconds)

    def on_sample(s) -> None:
        w = str(s.key_expr).rsplit("/", 1)[-1]
        raw = s.payload.to_bytes()
        sent = int.from_bytes(raw[:8], "big")
        got[w] += 1
        if got[w] % 5 == 0:
            lat.append((time.time_ns() - sent) / 1e6)
        if all(got[x] >= n for x in names if x != ns.name):
            done.set()

    size = len(Delta(agent=ns.name, seq=1, time_ns=time.time_ns(), graph=graph_iri(WORLD, ns.name),
                     add=tuple(_pose(WORLD, ns.name, 1)), remove=tuple(_pose(WORLD, ns.name, 0))).to_msgpack())
    with zenoh.open(zenoh_config(ZenohOptions(connect=(ns.connect,)))) as z:
        sub = z.declare_subscriber(RAW_KEY + "*", on_sample, allowed_origin=zenoh.Locality.REMOTE)
        pub = z.declare_publisher(RAW_KEY + ns.name, congestion_control=zenoh.CongestionControl.BLOCK,
                                  reliability=zenoh.Reliability.RELIABLE)
        while settle(z) < ns.agents:  # the seed and every other process
            time.sleep(0.05)
        emit(ready=True, pid=os.getpid())
        sys.stdin.readline()
        pad = b"\0" * max(0, size - 8)
        t0 = time.monotonic()
        paced(ns.rate, ns.seconds, lambda i: pub.put(time.time_ns().to_bytes(8, "big") + pad))
        emit(wrote=n, seconds=time.monotonic() - t0)
        sys.stdin.readline()  # every writer is done
        t1 = time.monotonic()
        done.wait(120)
        emit(done=True, vv={**got, ns.name: n}, hashes={}, settle_s=time.monotonic() - t1, counters={},
              rejected={}, lat_p50=pct(lat, 0.5), lat_p99=pct(lat, 0.99), lat_n=len(lat), size=size)
        sys.stdin.readline()
        sub.undeclare()
        pub.undeclare()


# --- parent -------------------------------------------------------------------------------------
def _child_args(kind: str, ns: argparse.Namespace, endpoint: str, seconds: float, name: str, tmp: Path) -> list[str]:
    args = ["child", kind, "--agents", str(ns.agents), "--rate", str(ns.rate), "--seconds", str(seconds),
            "--connect", endpoint, "--name", name, "--objects", str(ns.objects), "--sample", str(ns.sample),
            "--lease-ms", str(ns.lease_ms)]
    args += ["--gc-full-every", str(ns.gc_full_every)] if ns.gc_full_every else []
    if kind == "agent":
        args += ["--holdings", str(tmp / f"holdings-{name}.jsonl")]
        args += ["--max-log", str(ns.max_log)] if ns.max_log else []
        args += ["--max-history", str(ns.max_history)] if ns.max_history else []
    return args


def _print_progress(t: float, rss: list[list[tuple[float, int]]]) -> None:
    mb = " ".join(f"{r[-1][1] / 1024:6.1f}" for r in rss if r)
    print(f"  t={t:5.0f} s  RSS MB per agent: {mb}", flush=True)


def run_phase(kind: str, ns: argparse.Namespace, endpoint: str, seconds: float, tmp: Path) -> dict:
    procs = [Child([sys.executable, __file__, *_child_args(kind, ns, endpoint, seconds, f"a{i}", tmp)]) for i in range(ns.agents)]
    pids = [pr.read()["pid"] for pr in procs]
    rss: list[list[tuple[float, int]]] = [[] for _ in procs]  # (seconds since go, kB)
    stop = threading.Event()
    t0 = time.monotonic()

    def sample() -> None:
        next_print = 0.0
        while not stop.is_set():
            t = time.monotonic() - t0
            for i, pid in enumerate(pids):
                rss[i].append((t, _rss_kb(pid)))
            if kind == "agent" and t >= next_print:
                _print_progress(t, rss)
                next_print += 10.0
            stop.wait(ns.sample)

    sampler = threading.Thread(target=sample, daemon=True)
    for pr in procs:
        pr.say()
    t0 = time.monotonic()
    sampler.start()
    wrote = [pr.read() for pr in procs]
    write_end = time.monotonic() - t0  # the slowest writer is done
    finals = json.dumps({f"a{i}": w["wrote"] for i, w in enumerate(wrote)})
    for pr in procs:
        pr.say(finals)
    done = [pr.read() for pr in procs]
    stop.set()
    sampler.join()
    for pr in procs:
        pr.say("quit")
    for pr in procs:
        if not pr.end(None, wait=60):  # a child stuck closing its session: its figures are in
            print(f"  child {pr.p.pid} did not exit 60 s after quit; killed", flush=True)
    holdings = [_read_jsonl(tmp / f"holdings-a{i}.jsonl") for i in range(ns.agents)] if kind == "agent" else []
    return {"wrote": wrote, "done": done, "rss": rss, "write_end": write_end, "holdings": holdings}


def _read_jsonl(path: Path) -> list[dict]:
    return [json.loads(x) for x in path.read_text().splitlines() if x.strip()] if path.exists() else []


def slope_mb_per_min(points: list[tuple[float, int]]) -> float:
    """Least-squares slope of (seconds, kB) points, in MB a minute.

    >>> round(slope_mb_per_min([(0, 0), (60, 1024), (120, 2048)]), 3)
    1.0
    """
    if len(points) < 2:
        return float("nan")
    n = len(points)
    mt = sum(t for t, _ in points) / n
    mk = sum(k for _, k in points) / n
    var = sum((t - mt) ** 2 for t, _ in points)
    return sum((t - mt) * (k - mk) for t, k in points) / var * 60 / 1024 if var else float("nan")


def memory_verdict(rss: list[list[tuple[float, int]]], write_end: float) -> dict:
    """Per agent, the RSS slope over the first and the last third of the writing; bounded when
    the last is at most FLAT_SHARE of the first, or at most FLAT_MB_PER_MIN."""
    first, last = [], []
    for r in rss:
        pts = [p for p in r if p[0] <= write_end]
        k = len(pts) // 3
        first.append(slope_mb_per_min(pts[:k]))
        last.append(slope_mb_per_min(pts[-k:]))
    flat = [None if b != b else b <= max(FLAT_SHARE * a, FLAT_MB_PER_MIN) for a, b in zip(first, last)]
    return {"slope_first_third_mb_per_min": [round(x, 2) for x in first],
            "slope_last_third_mb_per_min": [round(x, 2) for x in last],
            "last_over_first": [round(b / a, 3) if a > 0 else None for a, b in zip(first, last)],
            "bounded": None if None in flat else all(flat), "bounded_per_agent": flat}


def plot_rss(path: Path, res: dict, ns: argparse.Namespace) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (ax, bx) = plt.subplots(2, 1, figsize=(9, 7), sharex=True, height_ratios=(2, 1))
    for i, r in enumerate(res["rss"]):
        ax.plot([t for t, _ in r], [k / 1024 for _, k in r], label=f"a{i}")
    cx = bx.twinx()
    for i, h in enumerate(res["holdings"]):
        line, = bx.plot([x["t"] for x in h], [x["py_blocks"] / 1e6 for x in h], label=f"a{i}")
        cx.plot([x["t"] for x in h], [x["inbox"] for x in h], ls=":", lw=0.8, color=line.get_color())
    cx.set_ylabel("inbox backlog (dotted), events")
    for a in (ax, bx):
        a.axvline(res["write_end"], color="grey", ls="--", lw=0.8)
        a.grid(alpha=0.3)
    caps = f"max_log {ns.max_log or 'default'}, max_history {ns.max_history or 'default'}, lease {ns.lease_ms} ms"
    caps += f", gc threshold 2 {ns.gc_full_every}" if ns.gc_full_every else ""
    ax.set_title(f"bench/load.py: {ns.agents} agents x {ns.rate:g} deltas/s, {ns.seconds:g} s\n({caps})", fontsize=10)
    ax.set_ylabel("RSS (MB)")
    ax.legend(loc="lower right", fontsize=8)
    bx.set_xlabel("seconds since writing began (dashed: the slowest writer done)")
    bx.set_ylabel("Python heap blocks (M)")
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def report(kind: str, ns: argparse.Namespace, res: dict, seconds: float) -> dict:
    done, rss = res["done"], res["rss"]
    finals = {f"a{i}": w["wrote"] for i, w in enumerate(res["wrote"])}
    no_loss = all(d["vv"] == finals for d in done)
    equal = all(d["hashes"] == done[0]["hashes"] for d in done)
    offered = ns.agents * ns.rate
    achieved = sum(w["wrote"] / w["seconds"] for w in res["wrote"])
    fetches = sum(d["counters"].get("sync.log_fetches", 0) for d in done)
    out = {"kind": kind, "no_loss": no_loss, "digests_equal": equal, "offered_per_s": offered,
           "achieved_per_s": round(achieved, 1), "settle_s_max": round(max(d["settle_s"] for d in done), 3),
           "lat_p50_ms": round(pct([d["lat_p50"] for d in done], 0.5), 3),
           "lat_p99_ms": round(max(d["lat_p99"] for d in done), 3), "log_fetches": fetches,
           "rejected": sum(sum(d["rejected"].values()) for d in done)}
    kb = [[k for _, k in r] for r in rss if r]
    out["rss_mb_start"] = round(sum(r[0] for r in kb) / len(kb) / 1024, 1)
    out["rss_mb_end"] = round(sum(r[-1] for r in kb) / len(kb) / 1024, 1)
    out["rss_mb_peak"] = round(max(max(r) for r in kb) / 1024, 1)
    # the mean RSS of the processes every 10 s: where growth stops
    n, step = min(len(r) for r in kb), max(1, round(10 / ns.sample))
    out["rss_mb_every_10s"] = [round(sum(r[i] for r in kb) / len(kb) / 1024, 1) for i in range(0, n, step)]
    if kind != "raw zenoh":
        out["write_end_s"] = round(res["write_end"], 1)
        out["memory"] = memory_verdict(rss, res["write_end"])
        out["holdings_end"] = [d.get("holdings") for d in done]
    return out


def main() -> None:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd")
    ch = sub.add_parser("child")
    ch.add_argument("kind", choices=["agent", "raw"])
    for p in (ap, ch):
        p.add_argument("--agents", type=int, default=5)
        p.add_argument("--rate", type=float, default=200)
        p.add_argument("--seconds", type=float, default=60)
        p.add_argument("--objects", type=int, default=4, help="objects whose poses each writer updates")
        p.add_argument("--sample", type=float, default=2.0, help="seconds between memory samples")
        p.add_argument("--max-log", type=int, default=None, help="the agents' log cap (default LOG_KEEP)")
        p.add_argument("--max-history", type=int, default=None, help="the fact-history cap (default 200,000)")
        p.add_argument("--lease-ms", type=int, default=DEFAULT_LEASE_MS, help="the agents' zenoh lease")
        p.add_argument("--gc-full-every", type=int, default=None,
                       help="the agents' gc threshold 2 (gen-1 passes per full pass; Python's is 10): an experiment")
    ap.add_argument("--raw-seconds", type=float, default=10)
    ap.add_argument("--plot", type=Path, default=None, help="write RSS over time per agent here (PNG)")
    ap.add_argument("--json", type=Path, default=None, help="write the samples and reports here")
    ch.add_argument("--name")
    ch.add_argument("--settle-timeout", type=float, default=60)
    ch.add_argument("--connect")
    ch.add_argument("--holdings", default=None)
    ns = ap.parse_args()
    if ns.cmd == "child":
        (child_agent if ns.kind == "agent" else child_raw)(ns)
        return

    import tempfile

    import zenoh

    from pmk_net.transport.config import ZenohOptions, zenoh_config

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    print(f"load: {ns.agents} processes x {ns.rate:g} deltas/s over {ns.objects} objects each; raw zenoh "
          f"{ns.raw_seconds:g} s, then agents {ns.seconds:g} s (max_log {ns.max_log or 'default'}, max_history "
          f"{ns.max_history or 'default'}, lease {ns.lease_ms} ms, gc threshold 2 {ns.gc_full_every or 'default'}); {os.cpu_count()} CPUs, load avg {os.getloadavg()[0]:.1f}", flush=True)
    with tempfile.TemporaryDirectory() as tmp, zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))):
        raw_res = run_phase("raw", ns, endpoint, ns.raw_seconds, Path(tmp))
        raw = report("raw zenoh", ns, raw_res, ns.raw_seconds)
        res = run_phase("agent", ns, endpoint, ns.seconds, Path(tmp))
        agents = report("pmk_net agents", ns, res, ns.seconds)
    for r in (raw, agents):
        print(json.dumps(r))
    print_holdings(res["holdings"])
    for i, h in enumerate(agents["holdings_end"]):
        if h:
            print(f"  a{i} full GC passes {h['gc_full']}, longest {h['gc_full_max_ms']:.0f} ms, total "
                  f"{h['gc_full_total_ms']} ms (CPU {h['gc_full_cpu_ms']} ms), over 1 s {h['gc_full_over_1s']}; all passes {h['gc_total_ms']} ms; "
                  f"frozen {h['gc_frozen']}, garbage found on unfreezing {h.get('frozen_garbage')}")
    print(f"ratios agents/raw: latency p50 {agents['lat_p50_ms'] / raw['lat_p50_ms']:.1f}x, "
          f"p99 {agents['lat_p99_ms'] / raw['lat_p99_ms']:.1f}x; RSS end {agents['rss_mb_end'] / raw['rss_mb_end']:.1f}x")
    m = agents["memory"]
    print(f"memory: RSS slope first third {m['slope_first_third_mb_per_min']} MB/min, last third "
          f"{m['slope_last_third_mb_per_min']} MB/min -> { {True: 'BOUNDED', False: 'STILL GROWING', None: 'TOO SHORT TO TELL'}[m['bounded']]} "
          f"(last <= {FLAT_SHARE:.0%} of first, or <= {FLAT_MB_PER_MIN} MB/min)")
    if ns.plot:
        plot_rss(ns.plot, res, ns)
        print(f"plot: {ns.plot}")
    if ns.json:
        ns.json.write_text(json.dumps({"raw": raw, "agents": agents, "rss": res["rss"],
                                       "holdings": res["holdings"], "write_end": res["write_end"]}))
    ok = agents["no_loss"] and agents["digests_equal"] and raw["no_loss"]
    print("RESULT:", "no loss, digests equal" if ok else "LOSS OR DIVERGENCE")
    sys.exit(0 if ok else 1)


def print_holdings(holdings: list[list[dict]]) -> None:
    """What agent a0 held every 30 s: the containers the caps bound, and those no cap does."""
    rows = holdings[0] if holdings else []
    if not rows:
        return
    print("a0 holds:   t  log  history(closed/open)  held  inbox  Python blocks  full GCs (longest ms)")
    step = max(1, len(rows) // 12)
    for x in rows[::step] + ([rows[-1]] if (len(rows) - 1) % step else []):
        print(f"  {x['t']:8.0f} {x['log']:6d} {x['history_closed']:8d}/{x['history_open']:<4d} {x['held']:6d} "
              f"{x['inbox']:6d} {x['py_blocks']:10d}  {x.get('gc_full', 0):4d} ({x.get('gc_full_max_ms', 0):.0f})")


if __name__ == "__main__":
    main()

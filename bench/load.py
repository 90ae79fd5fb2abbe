"""Load benchmark (issue 8): N agent processes, each writing R deltas/s for S seconds, on 127.0.0.1.

    python bench/load.py [--agents 5] [--rate 200] [--seconds 60] [--raw-seconds 10]

Each delta is what a tracker writes for one moving object: the old pose removed, the new one
added (3 triples out, 3 in), so the knowledge stays the same size while the traffic flows. In
the same run, the same processes first do the same at the same rate with raw zenoh puts of
the same encoded size (the baseline). Reported, per phase:

- loss: every process must end with every writer's last seq (agents: equal §6 digests too);
  for the agents, how many deltas had to be repaired from ``log/`` (``sync.log_fetches``);
- one-way latency: the writer's ``time_ns`` to the moment the reader applied it (p50, p99);
- achieved rate against the offered one;
- memory: each agent process's RSS sampled every 2 s — start, end, peak, and the growth per
  1000 deltas held in the replicas' logs (the log keeps every delta, up to ``max_log``).
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import threading
import time
from pathlib import Path
from pmk_net.transport.config import free_port as _free_port

WORLD = "loadbench"
RAW_KEY = "bench/load/raw/"



def _pct(xs: list[float], q: float) -> float:
    xs = sorted(xs)
    return xs[min(len(xs) - 1, int(q * len(xs)))] if xs else float("nan")


def _rss_kb(pid: int) -> int:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1])
    return 0


# --- child ----------------------------------------------------------------------------------
def _emit(file=None, **fields) -> None:
    print(json.dumps(fields, default=str), file=file or sys.stdout, flush=True)


def _paced(rate: float, seconds: float, step) -> int:
    """Call ``step(i)`` at ``rate`` per second for ``seconds``; catch up if late, never burst ahead."""
    t0, n = time.monotonic(), int(rate * seconds)
    for i in range(n):
        wait = t0 + i / rate - time.monotonic()
        if wait > 0:
            time.sleep(wait)  # pacing the offered load is the point of the benchmark
        step(i)
    return n


def _pose(world: str, name: str, i: int):
    from rdflib import Literal, URIRef

    from pmk_net.vocab import PMK, individual

    thing = URIRef(individual(world, f"{name}-obj{i % 4}"))
    return [(thing, p, Literal(float(f"{v:.4f}"))) for p, v in
            ((PMK.positionX, 0.1 + i * 1e-4), (PMK.positionY, -0.2 - i * 1e-4), (PMK.positionZ, 0.8))]


def child_agent(ns: argparse.Namespace) -> None:
    from pmk_net.agent.runtime import Agent, AgentTimeout
    from pmk_net.transport.config import ZenohOptions

    lat: list[float] = []
    names = [f"a{i}" for i in range(ns.agents)]

    def observe(delta) -> None:
        if delta.agent != ns.name and delta.seq % 5 == 0:
            lat.append((time.time_ns() - delta.time_ns) / 1e6)

    with Agent(WORLD, ns.name, ZenohOptions(connect=(ns.connect,))) as agent:
        agent.observe(observe)
        agent.wait_members(lambda m: set(names) <= set(m.alive()), 60)
        _emit(ready=True, pid=os.getpid())
        sys.stdin.readline()  # "go": every process starts writing at once
        last: dict[int, list] = {}

        def step(i: int) -> None:
            new = _pose(WORLD, ns.name, i)
            agent.assert_facts(add=new, remove=last.get(i % 4, ()))
            last[i % 4] = new

        t0 = time.monotonic()
        n = _paced(ns.rate, ns.seconds, step)
        _emit(wrote=n, seconds=time.monotonic() - t0)
        # wait from the moment the slowest writer is done (the parent says when), not from our
        # own end: a starved writer may still be writing long after this one finished
        want = json.loads(sys.stdin.readline())
        t1 = time.monotonic()
        try:
            agent.wait_for(lambda r: all(r.seq(w) >= s for w, s in want.items()), ns.settle_timeout)
        except AgentTimeout:  # reported as loss, with what the replica still waits for
            _emit(stuck=agent.call(lambda: {"agent": ns.name, "vv": agent.replica.vv(), "gaps": agent.replica.gaps(),
                                             "zenoh_peers": len(list(agent.link.session.info.peers_zid())),
                                             "alive": agent.membership.alive(),
                                             "peer_digests": {p: (d.vv, d.time_ns) for p, d in agent.peers.items()},
                                             "held": {w: len(s.held) for w, s in agent.replica.writers.items()},
                                             "behind": dict(agent.sync.behind),
                                             "inflight": dict(agent.sync.inflight)}), file=sys.stderr)
        settle_s = time.monotonic() - t1
        d = agent.digest()
        st = agent.statistics()
        _emit(done=True, vv=d.vv, hashes=d.hashes, settle_s=settle_s, counters=st["counters"],
              rejected=st["rejected"], lat_p50=_pct(lat, 0.5), lat_p99=_pct(lat, 0.99), lat_n=len(lat))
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
        _emit(ready=True, pid=os.getpid())
        sys.stdin.readline()
        pad = b"\0" * max(0, size - 8)
        t0 = time.monotonic()
        _paced(ns.rate, ns.seconds, lambda i: pub.put(time.time_ns().to_bytes(8, "big") + pad))
        _emit(wrote=n, seconds=time.monotonic() - t0)
        sys.stdin.readline()  # every writer is done
        t1 = time.monotonic()
        done.wait(120)
        _emit(done=True, vv={**got, ns.name: n}, hashes={}, settle_s=time.monotonic() - t1, counters={},
              rejected={}, lat_p50=_pct(lat, 0.5), lat_p99=_pct(lat, 0.99), lat_n=len(lat), size=size)
        sys.stdin.readline()
        sub.undeclare()
        pub.undeclare()


# --- parent -------------------------------------------------------------------------------------
class Proc:
    def __init__(self, args: list[str]) -> None:
        self.p = subprocess.Popen([sys.executable, __file__, *args], stdin=subprocess.PIPE,
                                  stdout=subprocess.PIPE, text=True, bufsize=1)

    def read(self) -> dict:
        line = self.p.stdout.readline()
        if not line:
            raise RuntimeError(f"child exited with {self.p.wait()}")
        return json.loads(line)

    def say(self, text: str = "go") -> None:
        self.p.stdin.write(text + "\n")
        self.p.stdin.flush()


def run_phase(kind: str, ns: argparse.Namespace, endpoint: str, seconds: float) -> dict:
    args = ["child", kind, "--agents", str(ns.agents), "--rate", str(ns.rate), "--seconds", str(seconds),
            "--connect", endpoint]
    procs = [Proc([*args, "--name", f"a{i}"]) for i in range(ns.agents)]
    pids = [pr.read()["pid"] for pr in procs]
    rss: list[list[int]] = [[] for _ in procs]
    stop = threading.Event()

    def sample() -> None:
        while not stop.is_set():
            for i, pid in enumerate(pids):
                rss[i].append(_rss_kb(pid))
            stop.wait(2.0)

    sampler = threading.Thread(target=sample, daemon=True)
    for pr in procs:
        pr.say()
    sampler.start()
    wrote = [pr.read() for pr in procs]
    finals = json.dumps({f"a{i}": w["wrote"] for i, w in enumerate(wrote)})
    for pr in procs:
        pr.say(finals)
    done = [pr.read() for pr in procs]
    stop.set()
    sampler.join()
    for pr in procs:
        pr.say("quit")
    for pr in procs:
        pr.p.wait(60)
    return {"wrote": wrote, "done": done, "rss": rss}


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
           "lat_p50_ms": round(_pct([d["lat_p50"] for d in done], 0.5), 3),
           "lat_p99_ms": round(max(d["lat_p99"] for d in done), 3), "log_fetches": fetches,
           "rejected": sum(sum(d["rejected"].values()) for d in done)}
    starts, ends, peaks = [r[0] for r in rss if r], [r[-1] for r in rss if r], [max(r) for r in rss if r]
    out["rss_mb_start"] = round(sum(starts) / len(starts) / 1024, 1)
    out["rss_mb_end"] = round(sum(ends) / len(ends) / 1024, 1)
    out["rss_mb_peak"] = round(max(peaks) / 1024, 1)
    held = ns.agents * ns.rate * seconds  # deltas every replica's logs hold at the end
    out["rss_kb_per_1000_deltas"] = round((out["rss_mb_end"] - out["rss_mb_start"]) * 1024 / (held / 1000), 1)
    half = [r[len(r) // 2] for r in rss if r]
    out["rss_mb_mid"] = round(sum(half) / len(half) / 1024, 1)
    # the mean RSS of the processes every 10 s (samples are 2 s apart): where growth stops
    n = min(len(r) for r in rss)
    out["rss_mb_every_10s"] = [round(sum(r[i] for r in rss) / len(rss) / 1024, 1) for i in range(0, n, 5)]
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
    ap.add_argument("--raw-seconds", type=float, default=10)
    ch.add_argument("--name")
    ch.add_argument("--settle-timeout", type=float, default=60)
    ch.add_argument("--connect")
    ns = ap.parse_args()
    if ns.cmd == "child":
        (child_agent if ns.kind == "agent" else child_raw)(ns)
        return

    import zenoh

    from pmk_net.transport.config import ZenohOptions, zenoh_config

    endpoint = f"tcp/127.0.0.1:{_free_port()}"
    print(f"load: {ns.agents} processes x {ns.rate:g} deltas/s; raw zenoh {ns.raw_seconds:g} s, then agents "
          f"{ns.seconds:g} s; {os.cpu_count()} CPUs", flush=True)
    with zenoh.open(zenoh_config(ZenohOptions(listen=(endpoint,)))):
        raw = report("raw zenoh", ns, run_phase("raw", ns, endpoint, ns.raw_seconds), ns.raw_seconds)
        agents = report("pmk_net agents", ns, run_phase("agent", ns, endpoint, ns.seconds), ns.seconds)
    for r in (raw, agents):
        print(json.dumps(r))
    print(f"ratios agents/raw: latency p50 {agents['lat_p50_ms'] / raw['lat_p50_ms']:.1f}x, "
          f"p99 {agents['lat_p99_ms'] / raw['lat_p99_ms']:.1f}x; RSS end {agents['rss_mb_end'] / raw['rss_mb_end']:.1f}x")
    ok = agents["no_loss"] and agents["digests_equal"] and raw["no_loss"]
    print("RESULT:", "no loss, digests equal" if ok else "LOSS OR DIVERGENCE")
    sys.exit(0 if ok else 1)


if __name__ == "__main__":
    main()

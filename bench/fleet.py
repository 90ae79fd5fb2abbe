"""Fleet benchmark (issue 13): N agents spread over four hosts (network namespaces), each host
with its own router, every agent a client of its host's router; each writes R deltas/s for S s.

    sudo python bench/fleet.py [--agents 2,5,10,20,40] [--rate 50] [--seconds 60] [--raw-seconds 10]
                               [--plot docs/fleet.png] [--json logs/fleet.json] [--no-recovery]

Hosts h0..h3 are joined by veth pairs to a bridge in a namespace of its own (198.18.0.0/24, no
route out; tests/integration/netns.py); h0's router is the base station, the others link to
it. Each delta is a tracker's pose update of one of four objects (3 triples out, 3 in). For
every N, in the same topology, first N raw zenoh clients publish the same number of puts of
the same size (the baseline), then N agents. Printed for each:

- the time to equal digests (every replica at every writer's last seq, every §6 hash equal)
  after the slowest writer stopped, and after the S s of writing should have ended (a starved
  writer ends late);
- delta latency, p50 and p99: the writer's ``time_ns`` to the moment a replica applied it (the
  namespaces share the machine's clock);
- CPU and bytes per agent per second of writing: the user+system time of the agent's process
  and of its query process (issue 16: a pyoxigraph copy of the view, fed every change); the bytes
  sent on the hosts' bridge links (between routers) and on their loopback (between each
  client and its router), over N; and the digest's size, which grows with N (a seq and a
  64-digit hash per writer), put once a second and delivered to N - 1 replicas;
- loss, which must be none (every replica reaches every writer's last seq), and what zenoh's
  recovery could not get back (``recovery.missed``) and the log fetches.

Needs root (ip netns). Nothing leaves the namespaces. Ratios are agents over raw zenoh, same run.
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

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "integration"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from harness import Child, emit, paced, pct  # noqa: E402  (bench/harness.py)

WORLD = "fleetbench"
RAW_KEY = "bench/fleet/raw/"
ROUTER = "tcp/127.0.0.1:7447"
OBJECTS = 4
#: seconds the parent waits, once every raw client has declared, for the routers to route them all
RAW_SETTLE = 3.0
TICK = os.sysconf("SC_CLK_TCK")


def _cpu_s(pid: int = 0) -> float:
    """User + system CPU seconds of a process (this one by default)."""
    try:
        fields = Path(f"/proc/{pid or os.getpid()}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return float("nan")
    return (int(fields[11]) + int(fields[12])) / TICK


def _tree_cpu_s(root: int) -> float:
    """User + system CPU seconds of ``root`` and every live process below it (an agent's query
    process is a child of its agent)."""
    parent: dict[int, int] = {}
    for d in Path("/proc").iterdir():
        if d.name.isdigit():
            try:
                parent[int(d.name)] = int((d / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                pass  # gone meanwhile
    tree, grew = {root}, True
    while grew:
        more = {p for p, pp in parent.items() if pp in tree} - tree
        tree |= more
        grew = bool(more)
    return sum(c for c in map(_cpu_s, tree) if c == c)


def _pose(name: str, i: int):
    from rdflib import Literal, URIRef

    from pmk_net.vocab import PMK, individual

    thing = URIRef(individual(WORLD, f"{name}-obj{i % OBJECTS}"))
    return [(thing, p, Literal(float(f"{v:.4f}"))) for p, v in
            ((PMK.positionX, 0.1 + i * 1e-4), (PMK.positionY, -0.2 - i * 1e-4), (PMK.positionZ, 0.8))]


# --- children (run inside a host's namespace) --------------------------------------------------------
def child_agent(ns: argparse.Namespace) -> None:
    from pmk_net.agent.runtime import Agent, AgentTimeout
    from pmk_net.transport.config import ZenohOptions

    lat: list[float] = []
    names = {f"a{i}" for i in range(ns.agents)}

    def observe(delta) -> None:
        if delta.agent != ns.name and delta.seq % 5 == 0:
            lat.append((time.time_ns() - delta.time_ns) / 1e6)

    opts = ZenohOptions(mode="client", connect=(ROUTER,), recovery=not ns.no_recovery)
    with Agent(WORLD, ns.name, opts, join_timeout=30.0) as agent:
        agent.observe(observe)
        agent.wait_members(lambda m: names <= set(m.alive()), 300)
        emit(ready=True, pid=os.getpid())
        sys.stdin.readline()  # "go": every agent starts at once
        last: dict[int, list] = {}

        def step(i: int) -> None:
            k = i % OBJECTS
            new = _pose(ns.name, i)
            agent.assert_facts(add=new, remove=last.get(k, ()))
            last[k] = new

        me = os.getpid()
        c0, q0, t0 = _cpu_s(), _tree_cpu_s(me), time.monotonic()
        n = paced(ns.rate, ns.seconds, step)
        # cpu_s: the agent's process and its query process (fed every change); own_cpu_s: the first
        emit(wrote=n, seconds=time.monotonic() - t0, cpu_s=_tree_cpu_s(me) - q0, own_cpu_s=_cpu_s() - c0)
        want = json.loads(sys.stdin.readline())  # every writer's last seq, once all are done
        t1 = time.monotonic()
        try:
            agent.wait_for(lambda r: all(r.seq(w) >= s for w, s in want.items()), ns.settle)
        except AgentTimeout:
            pass  # reported as loss: the vv below falls short
        settle_s = time.monotonic() - t1
        d = agent.digest()
        st = agent.statistics()["counters"]
        emit(done=True, vv=d.vv, hashes=d.hashes, settle_s=settle_s, lat=lat[::max(1, len(lat) // 2000)],
              digest_bytes=len(d.to_msgpack()), cpu_total_s=_cpu_s() - c0,
              counters={k: v for k, v in st.items() if k.startswith(("sync.", "recovery.", "link.", "deltas."))})
        sys.stdin.readline()  # stay until every agent is done


def child_raw(ns: argparse.Namespace) -> None:
    import zenoh

    from pmk_net.transport.config import ZenohOptions, zenoh_config
    from pmk_net.vocab import graph_iri
    from pmk_net.wire import Delta

    names = [f"a{i}" for i in range(ns.agents)]
    n = int(ns.rate * ns.seconds)
    got = {w: 0 for w in names}
    lat: list[float] = []
    done = threading.Event()
    lock = threading.Lock()

    def on_sample(s) -> None:
        w = str(s.key_expr).rsplit("/", 1)[-1]
        sent = int.from_bytes(s.payload.to_bytes()[:8], "big")
        with lock:
            got[w] += 1
            if got[w] % 5 == 0:
                lat.append((time.time_ns() - sent) / 1e6)
            if all(got[x] >= n for x in names if x != ns.name):
                done.set()

    size = len(Delta(agent=ns.name, seq=1, time_ns=time.time_ns(), graph=graph_iri(WORLD, ns.name),
                     add=tuple(_pose(ns.name, 1)), remove=tuple(_pose(ns.name, 0))).to_msgpack())
    with zenoh.open(zenoh_config(ZenohOptions(mode="client", connect=(ROUTER,)))) as z:
        sub = z.declare_subscriber(RAW_KEY + "*", on_sample, allowed_origin=zenoh.Locality.REMOTE)
        pub = z.declare_publisher(RAW_KEY + ns.name, congestion_control=zenoh.CongestionControl.BLOCK,
                                  reliability=zenoh.Reliability.RELIABLE)
        emit(ready=True, pid=os.getpid())  # the parent lets the routes settle before "go"
        sys.stdin.readline()
        pad = b"\0" * max(0, size - 8)
        c0, t0 = _cpu_s(), time.monotonic()
        paced(ns.rate, ns.seconds, lambda i: pub.put(time.time_ns().to_bytes(8, "big") + pad))
        emit(wrote=n, seconds=time.monotonic() - t0, cpu_s=_cpu_s() - c0)
        sys.stdin.readline()
        t1 = time.monotonic()
        done.wait(ns.settle)
        with lock:
            vv = {**got, ns.name: n}
        emit(done=True, vv=vv, hashes={}, settle_s=time.monotonic() - t1, lat=lat[::max(1, len(lat) // 2000)],
              digest_bytes=0, cpu_total_s=_cpu_s() - c0, counters={}, size=size)
        sys.stdin.readline()
        for e in (sub, pub):
            e.undeclare()


# --- parent -------------------------------------------------------------------------------------------
def _bytes(hosts, iface: str) -> int:
    total = 0
    for h in hosts.names:
        out = subprocess.run([*hosts.run(h), "cat", f"/sys/class/net/{iface}/statistics/tx_bytes"],
                             capture_output=True, text=True, check=True)
        total += int(out.stdout)
    return total


def run_phase(kind: str, n: int, ns: argparse.Namespace, hosts, routers: list[int], seconds: float) -> dict:
    where = [hosts.names[i % len(hosts.names)] for i in range(n)]
    args = ["--agents", str(n), "--rate", str(ns.rate), "--seconds", str(seconds), "--settle", str(ns.settle)]
    args += ["--no-recovery"] if ns.no_recovery else []
    kids = [Child([*hosts.run(h), sys.executable, __file__, "child", kind, "--name", f"a{i}", *args])
            for i, h in enumerate(where)]
    try:
        pids = [k.read()["pid"] for k in kids]
        if kind == "raw":
            time.sleep(RAW_SETTLE)  # raw zenoh has no catch-up: every subscription must be routed first
        b0 = {i: _bytes(hosts, i) for i in ("eth0", "lo")}
        r0 = [_cpu_s(p) for p in routers]
        for k in kids:
            k.say()
        t0 = time.monotonic()
        wrote = [k.read() for k in kids]
        write_s = time.monotonic() - t0
        b1 = {i: _bytes(hosts, i) for i in ("eth0", "lo")}
        r1 = [_cpu_s(p) for p in routers]
        final = json.dumps({f"a{i}": w["wrote"] for i, w in enumerate(wrote)})
        for k in kids:
            k.say(final)
        done = [k.read() for k in kids]
        all_equal_s = time.monotonic() - t0 - seconds  # from the nominal end of the writing
    finally:
        for k in kids:
            k.end()
    finals = json.loads(final)
    lat = [x for d in done for x in d["lat"]]
    counters = [d["counters"] for d in done]
    return {"kind": kind, "agents": n, "hosts": len(hosts.names), "rate": ns.rate, "seconds": seconds,
            "when": time.strftime("%Y-%m-%d %H:%M"), "load": round(os.getloadavg()[0], 1),
            "achieved_per_s": round(sum(w["wrote"] / w["seconds"] for w in wrote), 1),
            "no_loss": all(d["vv"] == finals for d in done),
            "digests_equal": all(d["hashes"] == done[0]["hashes"] for d in done),
            "equal_after_s": round(max(d["settle_s"] for d in done), 3),
            "write_s": round(write_s, 1), "equal_after_nominal_end_s": round(all_equal_s, 2),
            "lat_p50_ms": round(pct(lat, 0.5), 2), "lat_p99_ms": round(pct(lat, 0.99), 2),
            "cpu_per_agent_per_s": round(sum(w["cpu_s"] for w in wrote) / n / write_s, 3),
            "own_cpu_per_agent_per_s": round(sum(w.get("own_cpu_s", w["cpu_s"]) for w in wrote) / n / write_s, 3),
            "router_cpu_per_s": round(sum(b - a for a, b in zip(r0, r1)) / write_s, 3),
            "bridge_bytes_per_agent_per_s": round((b1["eth0"] - b0["eth0"]) / n / write_s),
            "loopback_bytes_per_agent_per_s": round((b1["lo"] - b0["lo"]) / n / write_s),
            "digest_bytes": max(d["digest_bytes"] for d in done),
            "recovery_missed": sum(c.get("recovery.missed", 0) for c in counters),
            "log_fetches": sum(c.get("sync.log_fetches", 0) for c in counters),
            "short": {d_i: {w: s for w, s in finals.items() if d["vv"].get(w, 0) < s}
                      for d_i, d in enumerate(done) if d["vv"] != finals}}


def _show(r: dict, raw: dict | None) -> None:
    ratio = (lambda k: f" ({r[k] / raw[k]:.1f}x raw)" if raw and raw.get(k) else "")
    print(f"  {r['kind']:>5} N={r['agents']:>2}: loss {'none' if r['no_loss'] else 'YES ' + str(r['short'])}, "
          f"digests {'equal' if r['digests_equal'] else 'DIFFER'} {r['equal_after_s']:.2f} s after the slowest "
          f"writer stopped ({r['equal_after_nominal_end_s']:.1f} s after the {r['seconds']:g} s of writing should "
          f"have ended: it took {r['write_s']:.1f} s); {r['achieved_per_s']:.0f}/{r['agents'] * r['rate']:.0f} "
          f"deltas/s; latency p50 "
          f"{r['lat_p50_ms']:.1f} ms{ratio('lat_p50_ms')}, p99 {r['lat_p99_ms']:.1f} ms{ratio('lat_p99_ms')}; "
          f"CPU {r['cpu_per_agent_per_s']:.3f} s/s an agent{ratio('cpu_per_agent_per_s')} "
          f"(its own process {r.get('own_cpu_per_agent_per_s', float('nan')):.3f}), routers "
          f"{r['router_cpu_per_s']:.2f} s/s; bytes an agent a second: bridge {r['bridge_bytes_per_agent_per_s']:,}"
          f"{ratio('bridge_bytes_per_agent_per_s')}, loopback {r['loopback_bytes_per_agent_per_s']:,}; digest "
          f"{r['digest_bytes']} B; recovery missed {r['recovery_missed']}, log fetches {r['log_fetches']}",
          flush=True)


def plot(path: Path, rows: list[dict]) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    agents = [r for r in rows if r["kind"] == "agent"]
    raw = {r["agents"]: r for r in rows if r["kind"] == "raw"}
    ns_ = [r["agents"] for r in agents]
    fig, axes = plt.subplots(2, 2, figsize=(10, 7))
    panels = [("equal_after_nominal_end_s", "equal digests, s after the writing should have ended", False),
              ("lat_p99_ms", "delta latency (ms): p99 solid, p50 dashed", True),
              ("cpu_per_agent_per_s", "CPU an agent (s per s)", False),
              ("bridge_bytes_per_agent_per_s", "bytes an agent a second: bridge solid, loopback dashed", True)]
    for ax, (key, title, log) in zip(axes.flat, panels):
        ax.plot(ns_, [r[key] for r in agents], "o-", label="agents")
        if key in ("lat_p99_ms", "cpu_per_agent_per_s", "bridge_bytes_per_agent_per_s") and raw:
            ax.plot(ns_, [raw[n][key] if n in raw else float("nan") for n in ns_], "s-", alpha=0.6, label="raw zenoh")
        if key == "lat_p99_ms":
            ax.plot(ns_, [r["lat_p50_ms"] for r in agents], "o--", label="agents p50")
        if key == "bridge_bytes_per_agent_per_s":
            ax.plot(ns_, [r["loopback_bytes_per_agent_per_s"] for r in agents], "o--", label="agents, loopback")
        for r in agents:
            if r["seconds"] != agents[0]["seconds"] or r["achieved_per_s"] < 0.95 * r["agents"] * r["rate"]:
                ax.annotate(f"{r['seconds']:g} s, {r['achieved_per_s'] / r['agents']:.0f}/s", (r["agents"], r[key]),
                            fontsize=7, textcoords="offset points", xytext=(-40, -12))  # writers slowed or shortened
        ax.set_title(title, fontsize=9)
        ax.set_xlabel("agents N (over 4 hosts)")
        ax.set_xscale("log")
        ax.set_xticks(ns_, [str(n) for n in ns_])
        ax.minorticks_off()
        if log:
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=7)
    r0 = agents[0] if agents else {"rate": 0, "seconds": 0}
    fig.suptitle(f"bench/fleet.py: N agents x {r0['rate']:g} deltas/s for {r0['seconds']:g} s, 4 hosts, a router each",
                 fontsize=10)
    fig.tight_layout()
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=90)


def main() -> None:
    ap = argparse.ArgumentParser()
    sub = ap.add_subparsers(dest="cmd")
    ch = sub.add_parser("child")
    ch.add_argument("kind", choices=["agent", "raw"])
    ch.add_argument("--name", required=True)
    ch.add_argument("--agents", type=int, required=True)
    for p in (ap, ch):
        p.add_argument("--rate", type=float, default=50)
        p.add_argument("--seconds", type=float, default=60)
        p.add_argument("--settle", type=float, default=300, help="how long a replica may take to catch up (s)")
        p.add_argument("--no-recovery", action="store_true", help="plain publishers and subscribers (to compare)")
    ap.add_argument("--agents", default="2,5,10,20,40")
    ap.add_argument("--hosts", type=int, default=4)
    ap.add_argument("--raw-seconds", type=float, default=10)
    ap.add_argument("--plot", type=Path, default=None)
    ap.add_argument("--json", type=Path, default=None)
    ns = ap.parse_args()
    if ns.cmd == "child":
        return child_agent(ns) if ns.kind == "agent" else child_raw(ns)

    from netns import Hosts, unavailable

    why = unavailable()
    if why:
        sys.exit(f"bench/fleet.py needs network namespaces: {why}")
    rows: list[dict] = []
    earlier: list[dict] = []  # rows of other N from earlier runs into the same --json (one N a lock hold)
    if ns.json and ns.json.exists():
        earlier = json.loads(ns.json.read_text())["rows"]
    started = time.strftime("%Y-%m-%d %H:%M:%S")
    print(f"bench/fleet.py {started}, {os.cpu_count()} CPUs, load {os.getloadavg()[0]:.1f}; rate {ns.rate:g}/s, "
          f"{ns.seconds:g} s (raw {ns.raw_seconds:g} s), recovery {'off' if ns.no_recovery else 'on'}", flush=True)
    with Hosts([f"h{i}" for i in range(ns.hosts)]) as hosts:
        routers = []
        try:
            for i, h in enumerate(hosts.names):
                link = ["--connect", hosts.endpoint("h0")] if i else []
                r = Child([*hosts.run(h), sys.executable, "-m", "pmk_net.cli", "router", "--world", WORLD,
                           "--listen", "tcp/0.0.0.0:7447", *link])
                r.read()
                routers.append(r)
            rpids = [r.p.pid for r in routers]
            for n in [int(x) for x in ns.agents.split(",")]:
                raw = run_phase("raw", n, ns, hosts, rpids, ns.raw_seconds) if ns.raw_seconds > 0 else None
                if raw:
                    rows.append(raw)
                    _show(raw, None)
                res = run_phase("agent", n, ns, hosts, rpids, ns.seconds)
                rows.append(res)
                _show(res, raw)
                mine = {(r["kind"], r["agents"]) for r in rows}
                every = sorted([r for r in earlier if (r["kind"], r["agents"]) not in mine] + rows,
                               key=lambda r: (r["agents"], r["kind"]))
                if ns.json:
                    ns.json.parent.mkdir(parents=True, exist_ok=True)
                    ns.json.write_text(json.dumps({"started": started, "rows": every}, indent=1))
                if ns.plot:
                    plot(ns.plot, every)
        finally:
            for r in routers:
                r.p.terminate()
                r.p.wait(30)
                for s in (r.p.stdin, r.p.stdout):
                    s.close()


if __name__ == "__main__":
    main()

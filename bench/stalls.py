"""Stall benchmark (issue 13): how long a fleet takes to heal after one agent is SIGSTOPped for
5 s, 30 s or 120 s while the others write, judged by a plain zenoh client (tests/integration/
plain_watcher.py: nothing of pmk_net; it computes each writer's graph hash itself).

    python bench/stalls.py [--stalls 5,30,120] [--repeat 3] [--rate 50] [--no-recovery]

Two routers on 127.0.0.1 (r2 links to r1); agents a, b on r1, c on r2, the watcher on r1. Each
round: all three write R deltas/s, c is stopped for S s, resumed, writing stops at once; the
time from SIGCONT until every digest holds every writer's last seq with the watcher's hashes is
"healed". Also counted: log fetches (what zenoh's recovery did not bring back) and whether each
delta was applied once. ``--no-recovery`` runs the same with plain publishers and subscribers
(the digests and log/ alone), the comparison of docs/deployment.md; the baseline of the same
run is the time zenoh itself takes to re-link c to its router.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent.parent / "tests" / "integration"))

from fleet_lab import PREFIX, check_applied_once, fleet, start_writing, stop_writing, stopped  # noqa: E402

from pmk_net.transport.config import loopback_endpoint  # noqa: E402


def _relinked(agent, before: int, since: float, timeout: float = 30.0) -> float:
    """Seconds from ``since`` until the agent's link to its router came back (its own count)."""
    while time.monotonic() - since < timeout:
        if agent.cmd("state")["stats"]["counters"].get("link.router.up", 0) > before:
            return time.monotonic() - since
        time.sleep(0.02)  # another process's counter: poll its driver
    return float("nan")


def round_(f, stall_s: float, rate: float) -> dict:
    c = f.agents[2]
    ups = c.cmd("state")["stats"]["counters"].get("link.router.up", 0)
    start_writing(f.agents, rate)
    time.sleep(0.5)
    with stopped(c):
        time.sleep(stall_s)
    back = time.monotonic()
    final = stop_writing(f.agents)
    asked = time.monotonic()
    f.watch.send("wait", agents=["a", "b", "c"], writers=final, prefix=PREFIX, within=120)
    relink = _relinked(c, ups, back)
    out = f.watch.next(150)
    healed = round(asked - back + out["took"], 2)  # the watcher answers once the digests are equal
    try:
        states, once = check_applied_once(f.agents, final), True
    except AssertionError:
        states, once = [x.cmd("state") for x in f.agents], False
    fetches = sum(s["stats"]["counters"].get("sync.log_fetches", 0) for s in states) - sum(
        x["stats"]["counters"].get("sync.log_fetches", 0) for x in f.before)
    f.before = states
    return {"stall_s": stall_s, "healed": out["ok"], "healed_s": healed, "relinked_s": round(relink, 2),
            "applied_once": once, "log_fetches": fetches, "final": final}


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--stalls", default="5,30,120")
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--rate", type=float, default=50)
    ap.add_argument("--no-recovery", action="store_true")
    ap.add_argument("--json", type=Path, default=None)
    ns = ap.parse_args()
    extra = ["--no-recovery"] if ns.no_recovery else []
    print(f"bench/stalls.py {time.strftime('%Y-%m-%d %H:%M:%S')}, {os.cpu_count()} CPUs, load "
          f"{os.getloadavg()[0]:.1f}; recovery {'off' if ns.no_recovery else 'on'}, {ns.rate:g} deltas/s a writer",
          flush=True)
    rows = []
    with fleet(f"stallbench{os.getpid()}") as f:
        p1, p2 = loopback_endpoint(), loopback_endpoint()
        f.router("r1", p1)
        f.router("r2", p2, connect=[p1])
        f.agents = [f.agent("a", p1, (), *extra), f.agent("b", p1, (), *extra), f.agent("c", p2, (), *extra)]
        f.watch = f.watcher(p1)
        f.before = [x.cmd("state") for x in f.agents]
        for stall in [float(s) for s in ns.stalls.split(",")]:
            for i in range(ns.repeat):
                r = round_(f, stall, ns.rate)
                rows.append(r)
                print(f"  c stopped {stall:.0f} s (#{i + 1}): {'healed' if r['healed'] else 'NOT HEALED'} "
                      f"{r['healed_s']:.2f} s after SIGCONT (linked to its router again after {r['relinked_s']:.2f} s); "
                      f"each delta applied once: {r['applied_once']}; log fetches {r['log_fetches']}; vv {r['final']}",
                      flush=True)
    for stall in sorted({r["stall_s"] for r in rows}):
        rs = [r for r in rows if r["stall_s"] == stall]
        times = sorted(r["healed_s"] for r in rs if r["healed"])
        print(f"stall {stall:.0f} s: healed {len(times)} of {len(rs)}; healed after {times} s; "
              f"log fetches {[r['log_fetches'] for r in rs]}")
    if ns.json:
        ns.json.parent.mkdir(parents=True, exist_ok=True)
        ns.json.write_text(json.dumps(rows, indent=1))


if __name__ == "__main__":
    main()

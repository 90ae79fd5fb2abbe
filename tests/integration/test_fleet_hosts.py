"""Several hosts on one machine (issue 13): three network namespaces, yumi, tiago and ops, each
with its own router, joined by veth pairs to a bridge in a fourth namespace (tests/integration/
netns.py: addresses from 198.18.0.0/15, no route out, all removed afterwards).

    yumi  198.18.0.1  router ─┐
    tiago 198.18.0.2  router ─┼── ops 198.18.0.3: router (the base station), watcher, recorder
                              │
    every process is a client of its own host's router on tcp/127.0.0.1:7447 (pmk's default)

Needs root and iproute2 (CI has both); skipped with the reason where either is missing.
"""

from __future__ import annotations

import json
import signal
import subprocess
import sys
import time
from typing import Iterator

import pytest

from fleet_lab import PREFIX, Fleet, check_applied_once, fleet, recorded_seqs, start_writing, stop_writing, stopped
from netns import Hosts, unavailable
from pmk_net.lab.demo import Supervisor, check_served, client_args, shipped_scene

pytestmark = pytest.mark.slow

HOSTS = ["yumi", "tiago", "ops"]
LOCAL = "tcp/127.0.0.1:7447"
RATE = 50
PARTITION_S = 30.0
HEAL_S = 5.0


@pytest.fixture
def hosts() -> Iterator[Hosts]:
    why = unavailable()
    if why:
        pytest.skip(f"no network namespaces: {why}")
    h = Hosts(HOSTS)
    try:
        yield h.open()
    finally:
        h.close()


def _namespaces() -> set[str]:
    out = subprocess.run(["ip", "netns", "list"], capture_output=True, text=True, check=True).stdout
    return {line.split(" ")[0] for line in out.splitlines() if line.strip()}


def test_namespaces_go_even_when_a_test_fails_and_stale_ones_of_dead_runs_are_cleaned(hosts):
    from netns import PREFIX as NS_PREFIX

    stale = f"{NS_PREFIX}{4_194_303}-0-gone"  # above any pid this kernel hands out by default
    subprocess.run(["ip", "netns", "add", stale], check=True)
    other = Hosts(["x", "y"])
    with pytest.raises(RuntimeError, match="the test failed"):
        with other:
            assert stale not in _namespaces()  # opening cleaned it: its process is gone
            made = set(other.ns.values()) | {other.bridge}
            assert made <= _namespaces()
            raise RuntimeError("the test failed")
    assert not made & _namespaces()
    assert set(hosts.ns.values()) <= _namespaces()  # a live run's namespaces are not stale


def _routers(f: Fleet, hosts: Hosts) -> None:
    """A router per host on 0.0.0.0:7447; yumi's and tiago's link to ops (the base station)."""
    base = hosts.endpoint("ops")
    f.router("r-ops", "tcp/0.0.0.0:7447", prefix=hosts.run("ops"))
    for h in ("yumi", "tiago"):
        f.router(f"r-{h}", "tcp/0.0.0.0:7447", connect=[base], prefix=hosts.run(h))


def test_three_hosts_converge_and_heal_a_partition_and_a_stall_of_thirty_seconds(hosts, world):
    """Convergence across the hosts; then, for 30 s at once, tiago's host cut off the bridge
    while tiago and ops write, and the yumi agent SIGSTOPped (the plain watcher on ops judges);
    within 5 s of both coming back every digest holds every writer's last seq, each delta
    applied once, everyone alive again."""
    with fleet(world) as f:
        _routers(f, hosts)
        agents = [f.agent(h, LOCAL, prefix=hosts.run(h)) for h in HOSTS]
        yumi, tiago, ops = agents
        watch = f.watcher(LOCAL, prefix=hosts.run("ops"))
        names = [a.name for a in agents]
        start_writing(agents, RATE)
        time.sleep(2.0)
        final = stop_writing(agents)
        out = watch.cmd("wait", agents=names, writers=final, prefix=PREFIX, within=20)
        check_applied_once(agents, final)
        print(f"\nthree hosts: equal digests {out['took']} s after the writers stopped, vv {final}")

        start_writing(agents, RATE)
        time.sleep(0.5)
        hosts.cut("tiago")
        try:
            with stopped(yumi):
                time.sleep(PARTITION_S)
                during = {a.name: a.cmd("state")["vv"] for a in (tiago, ops)}
        finally:
            hosts.mend("tiago")
        back = time.monotonic()
        final = stop_writing(agents)
        out = watch.cmd("wait", agents=names, writers=final, prefix=PREFIX, within=30)
        healed = time.monotonic() - back
        states = check_applied_once(agents, final)
        # the partition was real: each side heard nothing of the other while it lasted
        cut_at = final["tiago"] - RATE * (PARTITION_S - 2)
        assert during["ops"].get("tiago", 0) < cut_at and during["tiago"].get("ops", 0) < final["ops"] - RATE * (
            PARTITION_S - 2), during
        assert set(watch.cmd("members")["alive"]) >= set(names)
        counters = [st["stats"]["counters"] for st in states]
        print(f"partition and stall of {PARTITION_S:.0f} s: equal digests {healed:.2f} s after the return "
              f"(watcher {out['took']} s); vv {final}; log fetches "
              f"{ {a.name: c.get('sync.log_fetches', 0) for a, c in zip(agents, counters)} }; "
              f"yumi relinked {counters[0].get('link.router.up', 0)} time(s)")
        # link.router.up counts the links made after the first (transport/link.py)
        assert counters[0].get("link.router.up", 0) >= 1, "yumi never lost its router: the stall proves less"
        assert healed <= HEAL_S


_TRUTH = """
import json, sys
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.simlink import SimClient
with SimClient(sys.argv[1], ZenohOptions(mode="client", connect=(sys.argv[2],))) as sim:
    print(json.dumps(sim.ground_truth()))
"""


def _ready(line: str) -> bool:
    return line.startswith("{") and bool(json.loads(line).get("ready"))


def test_serve_wine_with_its_processes_spread_over_three_hosts(hosts, world, tmp_path):
    """The demo's processes on three hosts: yumi runs the world and the YuMi agent, tiago the
    TIAGo agent, ops the recorder and a query client; each host its router. The task completes,
    the simulator shows the wine served, both agents answer a query asked from ops, and the
    recording made on ops holds every delta of both agents, none missing."""
    sup = Supervisor(echo=print)
    mcap = tmp_path / "spread.mcap"
    client = client_args(world, LOCAL)
    try:
        sup.start("r-ops", ["router", "--world", world, "--listen", "tcp/0.0.0.0:7447"], prefix=hosts.run("ops"))
        sup.wait_line("r-ops", _ready, 60)
        for h in ("yumi", "tiago"):
            sup.start(f"r-{h}", ["router", "--world", world, "--listen", "tcp/0.0.0.0:7447",
                                 "--connect", hosts.endpoint("ops")], prefix=hosts.run(h))
            sup.wait_line(f"r-{h}", _ready, 60)
        sup.start("world", ["sim", "--scene", str(shipped_scene("ioclab.toml")), *client], prefix=hosts.run("yumi"))
        sup.wait_line("world", _ready, 120)
        sup.start("record", ["record", *client, "-o", str(mcap)], prefix=hosts.run("ops"))
        sup.wait_line("record", lambda l: l.startswith("recording world"), 60)
        for robot in ("yumi", "tiago"):
            sup.start(robot, ["robot", robot, *client, "--task", "ServeWine"], prefix=hosts.run(robot))
        sup.wait_line("yumi", lambda l: "Q 1." in l, 300)  # both agents have joined by now
        asked = subprocess.run([*hosts.run("ops"), sys.executable, "-m", "pmk_net.cli", "query", "--world", world,
                                "--json", "--timeout", "20", "*", "perception"],
                               capture_output=True, text=True, timeout=60)
        assert asked.returncode == 0, asked.stderr[-2000:]
        answered = {r["agent"] for r in json.loads(asked.stdout) if "reply" in r}
        assert answered >= {"yumi", "tiago"}, asked.stdout[-2000:]
        assert sup.relay_until_exit({"yumi", "tiago"}, 600), "the robots did not finish within 600 s"
        codes = {r: sup.code(r) for r in ("yumi", "tiago")}
        assert codes == {"yumi": 0, "tiago": 0}, codes
        truth = subprocess.run([*hosts.run("ops"), sys.executable, "-c", _TRUTH, world, LOCAL],
                               capture_output=True, text=True, timeout=60)
        assert truth.returncode == 0, truth.stderr[-2000:]
        from pmk_net.knowledge.ontology import load_ontology
        from pmk_net.planning.tasks import load_task

        target = load_task(load_ontology(), "ServeWine").target_class  # what the task serves
        served, why = check_served(json.loads(truth.stdout), target)
        print(f"\nspread over three hosts: {why}")
        assert served, why
        rec = next(c for c in sup.children if c.name == "record")
        rec.proc.send_signal(signal.SIGINT)
        rec.proc.wait(30)
        seqs = recorded_seqs(mcap)
        for agent in ("yumi", "tiago"):
            got = set(seqs.get(agent, []))
            assert got and got == set(range(1, max(got) + 1)), (agent, sorted(set(range(1, max(got, default=0) + 1)) - got))
        print(f"recorded on ops: yumi 1..{max(seqs['yumi'])}, tiago 1..{max(seqs['tiago'])}, none missing")
    finally:
        sup.stop()
        sup.close()

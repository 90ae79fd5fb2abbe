"""Recording costs, each against a baseline measured in the same run:

1. agent delta throughput — a writer agent publishes N deltas (10 triples each) that a second
   agent applies — without and with ``pmk record`` on the world (all real processes, real zenoh);
2. rebuild — ``Recording.load`` + the state at the end with every writer's hash — against a raw
   read (every message's bytes) of the same MCAP file with the mcap library.

    .venv/bin/python bench/recording.py [--deltas 3000] [--rounds 3]
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from pmk_net.transport.config import free_port

PMK = [sys.executable, "-m", "pmk_net.cli"]



# --- child processes -----------------------------------------------------------------------
def child(role: str, world: str, connect: str, n: int) -> None:
    from rdflib import Literal, URIRef
    from rdflib.namespace import XSD

    from pmk_net.agent.runtime import Agent
    from pmk_net.transport.config import ZenohOptions
    from pmk_net.vocab import PMK as P, individual

    props = [P.positionX, P.positionY, P.positionZ, P.yaw, P.mass, P.width, P.depth, P.height, P.tagId, P.colour]
    with Agent(world, role, ZenohOptions(connect=(connect,)), digest_period=1.0) as agent:
        other = "reader" if role == "writer" else "writer"
        agent.wait_members(lambda m: other in m.alive(), 30)
        print("ready", flush=True)
        if role == "writer":
            sys.stdin.readline()  # go
            t0 = time.perf_counter()
            for i in range(n):
                s = URIRef(individual(world, f"obj{i % 50}"))
                agent.assert_facts(add=[(s, p, Literal(repr(i + k * 0.5), datatype=XSD.double))
                                        for k, p in enumerate(props)])
            print(json.dumps({"publish_s": time.perf_counter() - t0}), flush=True)
        else:
            agent.wait_for(lambda r: r.seq("writer") >= 1, 120)
            t0 = time.perf_counter()
            agent.wait_for(lambda r: r.seq("writer") >= n, 300)
            print(json.dumps({"apply_s": time.perf_counter() - t0}), flush=True)
        sys.stdin.readline()  # quit


def _spawn(*args: str) -> subprocess.Popen:
    return subprocess.Popen(list(args), stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True,
                            env={**os.environ, "PYTHONUNBUFFERED": "1"})


def _cpu_s(pid: int) -> float:
    """User + system CPU seconds of a process (Linux /proc)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def one_round(n: int, record_to: Path | None) -> dict[str, float]:
    import zenoh

    from pmk_net.transport.config import ZenohOptions, zenoh_config

    seed = f"tcp/127.0.0.1:{free_port()}"
    world = f"bench{os.getpid()}-{time.monotonic_ns() % 10**6}"
    with zenoh.open(zenoh_config(ZenohOptions(listen=(seed,)))):
        rec = None
        if record_to is not None:
            rec = _spawn(*PMK, "record", "--world", world, "--connect", seed, "-o", str(record_to))
            assert rec.stdout.readline().startswith("recording")
        me = [sys.executable, __file__, "--child"]
        reader = _spawn(*me, "reader", "--world", world, "--connect", seed, "--deltas", str(n))
        writer = _spawn(*me, "writer", "--world", world, "--connect", seed, "--deltas", str(n))
        for p in (reader, writer):
            assert p.stdout.readline().strip() == "ready"
        cpu0 = _cpu_s(rec.pid) if rec is not None else 0.0
        writer.stdin.write("go\n")
        writer.stdin.flush()
        out = {**json.loads(writer.stdout.readline()), **json.loads(reader.stdout.readline())}
        if rec is not None:
            out["recorder_cpu_s"] = _cpu_s(rec.pid) - cpu0
        for p in (writer, reader):
            p.stdin.write("quit\n")
            p.stdin.flush()
            p.wait(30)
        if rec is not None:
            rec.terminate()
            rec.wait(30)
    out["deltas_per_s"] = n / max(out["publish_s"], out["apply_s"])
    return out


# --- rebuild vs raw read ---------------------------------------------------------------------
def raw_read(path: Path) -> int:
    from mcap.reader import make_reader
    n = 0
    with open(path, "rb") as f:
        for _, _, m in make_reader(f).iter_messages(log_time_order=False):
            n += len(m.data) > 0
    return n


def raw_read_unpack(path: Path) -> int:
    import msgpack
    from mcap.reader import make_reader
    n = 0
    with open(path, "rb") as f:
        for _, _, m in make_reader(f).iter_messages(log_time_order=False):
            n += isinstance(msgpack.unpackb(m.data), dict)
    return n


def rebuild(path: Path) -> int:
    from pmk_net.recording.load import Recording
    from pmk_net.recording.rebuild import state_at
    rec = Recording.load(path)
    state_at(rec, rec.end)
    return len(rec.entries)


def rebuild_hashes(path: Path) -> int:
    from pmk_net.recording.load import Recording
    from pmk_net.recording.rebuild import state_at
    rec = Recording.load(path)
    state_at(rec, rec.end).hashes()
    return len(rec.entries)


def full_replica(path: Path) -> int:
    from pmk_net.knowledge.ontology import functional_properties
    from pmk_net.recording.load import Recording
    from pmk_net.recording.rebuild import state_at
    rec = Recording.load(path)
    state_at(rec, rec.end).replica(functional_properties())
    return len(rec.entries)


def best_of(fn, path: Path, k: int = 3) -> tuple[float, int]:
    times, n = [], 0
    for _ in range(k):
        t = time.perf_counter()
        n = fn(path)
        times.append(time.perf_counter() - t)
    return min(times), n


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--child", nargs=1)
    ap.add_argument("--world")
    ap.add_argument("--connect")
    ap.add_argument("--deltas", type=int, default=3000)
    ap.add_argument("--rounds", type=int, default=3)
    ns = ap.parse_args()
    if ns.child:
        return child(ns.child[0], ns.world, ns.connect, ns.deltas)
    print(f"# {platform.processor() or platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
    tmp = Path(tempfile.mkdtemp(prefix="pmk-bench-"))
    rounds = {"without recorder": [], "with recorder": []}
    for r in range(ns.rounds):  # alternate, so drift in the machine hits both alike
        rounds["without recorder"].append(one_round(ns.deltas, None))
        rounds["with recorder"].append(one_round(ns.deltas, tmp / f"run{r}.mcap"))
    med = {k: statistics.median(x["deltas_per_s"] for x in v) for k, v in rounds.items()}
    print(f"\n## agent delta throughput ({ns.deltas} deltas of 10 triples, writer -> reader agent, "
          f"median of {ns.rounds})")
    for k, v in med.items():
        each = ", ".join(f"{x['deltas_per_s']:.0f}" for x in rounds[k])
        print(f"{k:18s} {v:9.0f} deltas/s   (rounds: {each})")
    print(f"recorder cost: {100 * (1 - med['with recorder'] / med['without recorder']):.1f} % "
          f"(ratio {med['with recorder'] / med['without recorder']:.3f})")
    busy = [x["recorder_cpu_s"] / max(x["publish_s"], x["apply_s"]) for x in rounds["with recorder"]]
    print(f"recorder CPU while the deltas flowed: {100 * statistics.median(busy):.1f} % of one core "
          f"(rounds: {', '.join(f'{100 * b:.1f}' for b in busy)})")

    path = tmp / "run0.mcap"
    raw_s, n = best_of(raw_read, path, 5)
    print(f"\n## rebuild vs raw read of the same file ({n} messages, {path.stat().st_size / 1e6:.2f} MB, best of 5)")
    print(f"raw mcap read (mcap library)  {n / raw_s:9.0f} msg/s   1.00x")
    for label, fn, k in (("raw read + msgpack unpack", raw_read_unpack, 5),
                         ("rebuild: state at the end", rebuild, 5),
                         ("rebuild + every writer's hash", rebuild_hashes, 5),
                         ("rebuild + Replica (queries)", full_replica, 1)):
        s, m = best_of(fn, path, k)
        print(f"{label:29s} {m / s:9.0f} msg/s   {raw_s / s:.2f}x")


if __name__ == "__main__":
    main()

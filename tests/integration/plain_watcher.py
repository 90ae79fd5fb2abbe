"""A watcher written from PROTOCOL.md alone: plain zenoh and msgpack, nothing of pmk_net.

It is a client of one router and listens to every agent's digest (§6). On a command it waits
until the named agents' digests hold exactly the given version vector, and each writer's
graph hash equals the one it computes itself from what the writer was told to write.

    python plain_watcher.py tcp/127.0.0.1:PORT WORLD

Commands are JSON lines on stdin, each answered by one JSON line on stdout:

    {"op": "wait", "agents": ["a", "b"], "writers": {"a": 120, "b": 80},
     "prefix": "http://example.org/w/", "within": 20}
        -> {"ok": true, "took": 1.2}, once every agent's last digest has vv == writers and
           hashes[w] == the hash of {(<prefix><w>/<i>, pmk:mass, float(i)) : i < writers[w]}
    {"op": "members"}  -> {"ok": true, "alive": [...]} (liveliness tokens pmk/WORLD/agents/*)
    {"op": "quit"}
"""

from __future__ import annotations

import hashlib
import json
import sys
import threading
import time

import msgpack
import zenoh

MASS = "https://w3id.org/pmk-net/pmk#mass"
DOUBLE = "http://www.w3.org/2001/XMLSchema#double"


def graph_hash(prefix: str, writer: str, n: int) -> str:
    """§6: the sum mod 2^256 of the SHA-256 of each triple's canonical line."""
    total = 0
    for i in range(n):
        line = f'<{prefix}{writer}/{i}> <{MASS}> "{float(i)!r}"^^<{DOUBLE}> .'
        total += int.from_bytes(hashlib.sha256(line.encode("utf-8")).digest(), "big")
    return format(total % (1 << 256), "064x")


def session(endpoint: str) -> zenoh.Session:
    cfg = zenoh.Config()
    cfg.insert_json5("mode", '"client"')
    cfg.insert_json5("scouting/multicast/enabled", "false")
    cfg.insert_json5("connect/endpoints", json.dumps([endpoint]))
    return zenoh.open(cfg)


def main() -> None:
    endpoint, world = sys.argv[1], sys.argv[2]
    latest: dict[str, dict] = {}
    changed = threading.Condition()

    def on_digest(sample: zenoh.Sample) -> None:
        try:
            d = msgpack.unpackb(sample.payload.to_bytes(), raw=False)
        except Exception:  # not our business here: the agents count bad input themselves
            return
        with changed:
            latest[str(d.get("agent"))] = d
            changed.notify_all()

    with session(endpoint) as z:
        sub = z.declare_subscriber(f"pmk/{world}/digest/*", on_digest)
        print(json.dumps({"ok": True, "ready": True}), flush=True)
        for line in sys.stdin:
            cmd = json.loads(line)
            if cmd["op"] == "quit":
                break
            if cmd["op"] == "members":
                alive = sorted(str(r.ok.key_expr).rsplit("/", 1)[-1]
                               for r in z.liveliness().get(f"pmk/{world}/agents/*", timeout=2) if r.ok)
                print(json.dumps({"ok": True, "alive": alive}), flush=True)
                continue
            writers = {w: int(n) for w, n in cmd["writers"].items()}
            want = {w: graph_hash(cmd["prefix"], w, n) for w, n in writers.items() if n}
            vv = {w: n for w, n in writers.items() if n}
            t0, deadline = time.monotonic(), time.monotonic() + float(cmd.get("within", 20))

            def done() -> bool:
                return all(a in latest and latest[a]["vv"] == vv
                           and all(latest[a]["hashes"].get(w) == h for w, h in want.items())
                           for a in cmd["agents"])

            with changed:
                ok = changed.wait_for(done, timeout=max(0.0, deadline - time.monotonic()))
                shown = {a: {"vv": latest[a]["vv"]} for a in cmd["agents"] if a in latest}
            print(json.dumps({"ok": ok, "took": round(time.monotonic() - t0, 3), "digests": shown,
                              "expected": vv}), flush=True)
        sub.undeclare()


if __name__ == "__main__":
    main()

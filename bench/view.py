"""The Foxglove export's cost against a baseline measured in the same run: a raw read (every
message's bytes, with the mcap library) of the same recording.

The recording is made here: two writers perceive OBJECTS artifacts on a table and move one
each step (a pose delta), digests every 10 deltas, a 320x240 JPEG frame every 5 deltas.

    .venv/bin/python bench/view.py [--deltas 600] [--objects 12] [--rounds 3]
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import numpy as np


def make_recording(path: Path, deltas: int, objects: int) -> int:
    import cv2
    from rdflib import Literal, URIRef

    from pmk_net.knowledge.replica import Replica
    from pmk_net.recording.mcapio import RecordingWriter
    from pmk_net.transport import keys
    from pmk_net.vocab import IOC, PMK, RDF, individual
    from pmk_net.wire import Digest
    from pmk_net.wire.frames import PerceivedFrame, TagOutline

    world, rng = "bench", np.random.default_rng(1)
    writers = {w: Replica(world, w) for w in ("yumi", "tiago")}
    w = RecordingWriter(path, world=world)
    t, n = 1_800_000_000_000_000_000, 0
    ok, jpeg = cv2.imencode(".jpg", rng.integers(0, 255, (240, 320, 3), dtype=np.uint8))
    table = URIRef(individual(world, "mainTable"))
    first = writers["yumi"].commit(add=[(table, RDF.type, IOC.MainTable)] + [
        (table, p, Literal(v)) for p, v in zip((PMK.positionX, PMK.positionY, PMK.positionZ), (0.0, 0.0, 0.0))], time_ns=t)
    w.write(keys.delta(world, "yumi"), first.to_msgpack(), t + 1)
    for i in range(deltas):
        t += 50_000_000
        name, r = ("yumi", "tiago")[i % 2], writers[("yumi", "tiago")[i % 2]]
        s = URIRef(individual(world, f"can{i % objects:02d}"))
        x, y = rng.uniform(-0.4, 0.4, 2)
        old = [tr for tr in r.triples(name) if tr[0] == s and tr[1] != RDF.type]
        add = [(s, RDF.type, IOC.Can), (s, PMK.lastSeenNs, Literal(t))] + [
            (s, p, Literal(float(v))) for p, v in zip((PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw), (x, y, 0.765, 0.0))]
        d = r.commit(add=add, remove=old, time_ns=t)
        w.write(keys.delta(world, name), d.to_msgpack(), t + 1_000_000)
        n += 1
        if i % 10 == 9:
            for a, rep in writers.items():
                both = {k: v for k, v in rep.vv().items()}
                g = Digest(agent=a, time_ns=t, ontology="x", vv=both, hashes=rep.hashes())
                w.write(keys.digest(world, a), g.to_msgpack(), t + 2_000_000)
                n += 1
        if i % 5 == 4:
            f = PerceivedFrame(agent="yumi", camera="FixedCamera", sensor=str(IOC.FixedCamera), mount="world",
                               time_ns=t, width=320, height=240, K=(300.0, 0, 160, 0, 300.0, 120, 0, 0, 1),
                               camera2world=tuple(np.eye(4).ravel()), data=jpeg.tobytes(),
                               tags=(TagOutline(tag=5, corners=((1, 1), (9, 1), (9, 9), (1, 9))),))
            w.write(keys.frames(world, "yumi"), f.to_msgpack(), t + 3_000_000)
            n += 1
    w.finish()
    return n + 1


def raw_read(path: Path) -> int:
    from mcap.reader import make_reader
    with open(path, "rb") as f:
        return sum(len(m.data) for _, _, m in make_reader(f).iter_messages())


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--deltas", type=int, default=600)
    ap.add_argument("--objects", type=int, default=12)
    ap.add_argument("--rounds", type=int, default=3)
    ns = ap.parse_args()
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.recording.foxglove import export
    from pmk_net.recording.load import Recording

    onto = load_ontology()
    with tempfile.TemporaryDirectory() as tmp:
        src, out = Path(tmp) / "run.mcap", Path(tmp) / "fox.mcap"
        n = make_recording(src, ns.deltas, ns.objects)
        raw, exp = [], []
        for _ in range(ns.rounds):
            t0 = time.perf_counter()
            raw_read(src)
            raw.append(time.perf_counter() - t0)
            t0 = time.perf_counter()
            done = export(Recording.load(src), out, ontology=onto)
            exp.append(time.perf_counter() - t0)
        span = (Recording.load(src).end - Recording.load(src).start) / 1e9
        print(f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}")
        print(f"recording: {n} messages ({ns.deltas} deltas, {done.frames} frames), {span:.1f} s of run, "
              f"{src.stat().st_size / 1e6:.2f} MB; export {out.stat().st_size / 1e6:.2f} MB")
        print(f"raw read (baseline)      best {min(raw) * 1e3:8.1f} ms")
        print(f"pmk inspect --foxglove   best {min(exp) * 1e3:8.1f} ms  = {min(exp) / min(raw):6.1f} x raw read, "
              f"{min(exp) / span * 100:.1f} % of the run's duration")


if __name__ == "__main__":
    main()

"""Random layouts as the knowledge traffic a run would carry (for the Foxglove view's tests).

A layout is a table at a random place and heading with a few drinks standing on it at random
non-overlapping spots, and a robot base; its facts are what perception and the robot assert
(class, tag, pose, AABB, perceivedBy, lastSeenNs; the robot's own class and base pose). Its
geometry (each object's box centre and size) is computed here from the class sizes given below,
independently of pmk_net.view, for the tests to check against.
"""

from __future__ import annotations

import math
import random
from dataclasses import dataclass

from rdflib import Literal, URIRef

from pmk_net.knowledge.replica import Replica
from pmk_net.recording.mcapio import RecordingWriter
from pmk_net.transport import keys
from pmk_net.vocab import IOC, PMK, RDF, individual
from pmk_net.wire import Digest

#: (class, width, depth, height, round) as ontology/ioclab.ttl states them
CLASSES = {"WineGlass": (0.05, 0.05, 0.20, True), "Can": (0.055, 0.055, 0.15, True),
           "Cup": (0.08, 0.08, 0.095, True), "Box": (0.30, 0.30, 0.15, False)}
TABLE = ("MainTable", 0.895, 0.765, 0.765)
SENSOR = str(IOC.FixedCamera)


@dataclass(frozen=True)
class Placed:
    name: str
    cls: str
    position: tuple[float, float, float]  # bottom-face centre
    yaw: float
    size: tuple[float, float, float]
    round: bool

    @property
    def centre(self) -> tuple[float, float, float]:
        x, y, z = self.position
        return x, y, z + self.size[2] / 2

    def aabb(self) -> tuple[tuple[float, ...], tuple[float, ...]]:
        w, d, h = self.size
        if self.round:
            hx = hy = max(w, d) / 2
        else:
            c, s = abs(math.cos(self.yaw)), abs(math.sin(self.yaw))
            hx, hy = (w * c + d * s) / 2, (w * s + d * c) / 2
        x, y, z = self.position
        return (x - hx, y - hy, z), (x + hx, y + hy, z + h)


@dataclass(frozen=True)
class Layout:
    world: str
    objects: tuple[Placed, ...]
    robot: str
    base: tuple[float, float, float, float]  # x, y, z, yaw

    def placed(self, name: str) -> Placed:
        return next(o for o in self.objects if o.name == name)


def random_layout(seed: int, world: str = "vtest", n: int = 4) -> Layout:
    rng = random.Random(seed)
    tx, ty = rng.uniform(-1, 1), rng.uniform(-1, 1)
    table = Placed("mainTable", TABLE[0], (tx, ty, 0.0), 0.0, TABLE[1:], False)
    objs, taken = [table], []
    kinds = list(CLASSES)
    for i in range(n):
        cls = rng.choice(kinds)
        w, d, h, rnd = CLASSES[cls]
        for _ in range(200):
            x = tx + rng.uniform(-TABLE[1] / 2 + 0.2, TABLE[1] / 2 - 0.2)
            y = ty + rng.uniform(-TABLE[2] / 2 + 0.2, TABLE[2] / 2 - 0.2)
            if all(math.hypot(x - a, y - b) > 0.3 for a, b in taken):
                break
        taken.append((x, y))
        yaw = 0.0 if rnd else rng.uniform(-math.pi, math.pi)
        objs.append(Placed(f"{cls.lower()}{i:02d}", cls, (x, y, TABLE[3]), round(yaw, 4), (w, d, h), rnd))
    base = (tx + rng.uniform(-1, 1), ty - 1.2, 0.0, rng.uniform(-math.pi, math.pi))
    return Layout(world, tuple(objs), "tiago", base)


def object_facts(world: str, o: Placed, seen_ns: int) -> list[tuple]:
    s = URIRef(individual(world, o.name))
    lo, hi = o.aabb()
    values = (*o.position, o.yaw, *lo, *hi)
    preds = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw, PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ,
             PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ)
    return ([(s, RDF.type, IOC[o.cls])] + [(s, p, Literal(float(v))) for p, v in zip(preds, values)]
            + [(s, PMK.perceivedBy, URIRef(SENSOR)), (s, PMK.lastSeenNs, Literal(int(seen_ns)))])


def robot_facts(world: str, robot: str, base: tuple[float, float, float, float]) -> list[tuple]:
    s = URIRef(individual(world, robot))
    return [(s, RDF.type, IOC.TIAGo)] + [(s, p, Literal(float(v))) for p, v in
                                         zip((PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw), base)]


def write_run(path, layout: Layout, *, t0: int = 1_800_000_000_000_000_000, frames: list[bytes] = (),
              writer_name: str = "tiago") -> list[tuple[int, str, bytes, str]]:
    """The layout's traffic to an MCAP recording: the robot's facts, one delta per object,
    digests; ``frames`` (payloads on the robot's frames key) after the deltas."""
    r = Replica(layout.world, writer_name)
    items, t = [(t0, keys.agent_token(layout.world, writer_name), b"", "alive")], t0
    d = r.commit(add=robot_facts(layout.world, layout.robot, layout.base), time_ns=t + 1)
    items.append((t + 2_000_000, keys.delta(layout.world, writer_name), d.to_msgpack(), "put"))
    for o in layout.objects:
        t += 300_000_000
        d = r.commit(add=object_facts(layout.world, o, t), time_ns=t)
        items.append((t + 1_000_000, keys.delta(layout.world, writer_name), d.to_msgpack(), "put"))
    for payload in frames:
        t += 100_000_000
        items.append((t, keys.frames(layout.world, writer_name), payload, "put"))
    for k in range(3):
        t += 700_000_000
        g = Digest(agent=writer_name, time_ns=t, ontology="x", vv=r.vv(), hashes=r.hashes())
        items.append((t, keys.digest(layout.world, writer_name), g.to_msgpack(), "put"))
    w = RecordingWriter(path, world=layout.world)
    for item in items:
        w.write(item[1], item[2], item[0], item[3])
    w.finish()
    return items

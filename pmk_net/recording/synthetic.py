"""A synthetic writer: a plain :class:`Replica` that perceives made-up poses, publishes its
deltas and digests in phases, and replicates its peers' deltas — load for recording tests and
``bench/recording.py`` that crosses real zenoh sessions without the robot stack.

    python bench/synthetic_writer.py --world w --agent a --peer b --connect tcp/127.0.0.1:7447

Phases end at a barrier: after its phase's deltas a writer waits until it holds every peer's
deltas of that phase, publishes its digest, and waits for every peer's digest of the phase.
Each digest it publishes is also printed as one JSON line on stdout.
"""

from __future__ import annotations

import hashlib
import json
import queue
import random
import sys
import threading
import time

from rdflib import Literal, URIRef
from rdflib.namespace import RDF, XSD

from pmk_net.errors import PmkError
from pmk_net.knowledge.replica import Replica
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.vocab import PMK, individual
from pmk_net.wire.messages import Delta, Digest

__all__ = ["SyntheticWriter", "ONTOLOGY"]

#: stands in for the ontology release hash of real agents (a synthetic writer loads none)
ONTOLOGY = hashlib.sha256(b"pmk_net synthetic writer").hexdigest()
_SETTLE = 0.02  # a quiet gap after each barrier, so every phase has a moment with no traffic


class SyntheticWriter:
    def __init__(self, world: str, agent: str, peers: tuple[str, ...], opts: ZenohOptions, *,
                 objects: int = 8, seed: int = 0) -> None:
        self.world, self.agent, self.peers, self.opts = world, agent, peers, opts
        self.replica = Replica(world, agent, functional=[PMK.positionX, PMK.positionY, PMK.positionZ])
        self.rng = random.Random(f"{seed}:{agent}")
        self.objects = [URIRef(individual(world, f"{agent}-obj{i}")) for i in range(objects)]
        self.inbox: queue.SimpleQueue[tuple[str, bytes]] = queue.SimpleQueue()
        self.digests: dict[str, Digest] = {}
        self.rejected = 0

    def _deliver(self, key: str, payload: bytes, _t: int, kind: str) -> None:
        if kind == "put":
            self.inbox.put((key, payload))

    def observation(self, n: int) -> tuple[list, list]:
        """``n`` triples of new observations, and the ones they replace."""
        add, remove = [], []
        for _ in range(max(1, n // 3)):
            obj = self.rng.choice(self.objects)
            for p in (PMK.positionX, PMK.positionY, PMK.positionZ):
                for old in [t for t in self.replica.triples(self.agent) if t[0] == obj and t[1] == p]:
                    remove.append(old)
                add.append((obj, p, Literal(repr(round(self.rng.uniform(-1, 1), 6)), datatype=XSD.double)))
        obj = self.rng.choice(self.objects)
        add.append((obj, RDF.type, PMK.Artifact))
        add.append((obj, PMK.colour, Literal(self.rng.choice(["red", "clear", 'say "hi"\n']))))
        return add, remove

    def run(self, phases: int, deltas: int, triples: int, out=sys.stdout) -> Digest:
        from pmk_net.transport.tap import Tap, TapPublisher

        with Tap(self.world, self.opts, self._deliver) as tap, \
                TapPublisher(self.world, self.opts, session=tap.session) as pub:
            pub.alive(self.agent)
            # say hello until every peer has: a peer that joins later must hear it too
            while not all(p in self.digests for p in self.peers):
                self._publish_digest(pub, out)
                self._wait(lambda: all(p in self.digests for p in self.peers), timeout=0.25, fail=False)
            self._publish_digest(pub, out)
            for phase in range(phases):
                for _ in range(deltas):
                    add, remove = self.observation(triples)
                    d = self.replica.commit(add=add, remove=remove)
                    pub.put(keys.delta(self.world, self.agent), d.to_msgpack())
                    self._pump(block=False)
                end = (phase + 1) * deltas
                self._wait(lambda: all(self.replica.seq(p) >= end for p in self.peers))
                final = self._publish_digest(pub, out)
                team = (*self.peers, self.agent)
                self._wait(lambda: all(p in self.digests and all(self.digests[p].vv.get(q, 0) >= end
                                                                 for q in team) for p in self.peers))
                time.sleep(_SETTLE)
            pub.gone(self.agent)
            return final if phases else self._publish_digest(pub, out)

    def _publish_digest(self, pub, out) -> Digest:
        digest = self.replica.digest(ONTOLOGY)
        pub.put(keys.digest(self.world, self.agent), digest.to_msgpack())
        print(json.dumps({"agent": self.agent, "time_ns": digest.time_ns, "vv": digest.vv,
                          "hashes": digest.hashes}), file=out, flush=True)
        return digest

    def _wait(self, done, timeout: float = 60.0, fail: bool = True) -> None:
        deadline = time.monotonic() + timeout
        while not done():
            if time.monotonic() > deadline:
                if not fail:
                    return
                raise TimeoutError(f"{self.agent}: peers {self.peers} did not reach the barrier "
                                   f"(vv {self.replica.vv()})")
            self._pump(block=True)

    def _pump(self, block: bool) -> None:
        try:
            item = self.inbox.get(timeout=0.05) if block else self.inbox.get_nowait()
        except queue.Empty:
            return
        while True:
            self._handle(*item)
            try:
                item = self.inbox.get_nowait()
            except queue.Empty:
                return

    def _handle(self, key: str, payload: bytes) -> None:
        info = keys.parse(key)
        if info is None or info.agent == self.agent:
            return
        try:
            if info.kind == "delta":
                d = Delta.from_msgpack(payload)
                if d.agent != info.agent:
                    raise PmkError(f"delta of {d.agent} on the key of {info.agent}")
                self.replica.offer(d)
            elif info.kind == "digest":
                self.digests[info.agent] = Digest.from_msgpack(payload)
        except PmkError:
            self.rejected += 1


def write_run(path: str, world: str, *, seconds: float, rate: float = 200.0, writers: tuple[str, ...] = ("a", "b"),
              objects: int = 50, checkpoint_every: float | None = 30.0, start_ns: int = 1_800_000_000_000_000_000,
              seed: int = 0) -> dict[str, dict[str, str]]:
    """Write a recording of ``seconds`` of made-up traffic without zenoh: ``rate`` pose updates a
    second in all (a delta retracts an object's three functional positions and asserts new ones;
    the first sight of an object adds its type), each writer's digest every second. Returns
    each writer's last digest hashes, computed here independently of any rebuild (§6)."""
    from pmk_net.recording.checkpoint import Checkpointer
    from pmk_net.recording.mcapio import RecordingWriter
    from pmk_net.recording.wiredelta import WireDecoder
    from pmk_net.vocab import PROTOCOL_VERSION, graph_iri
    from pmk_net.wire.codec import MOD, hex256, pack

    rng = random.Random(seed)
    dec = WireDecoder()
    props = [str(PMK.positionX), str(PMK.positionY), str(PMK.positionZ)]
    state = {w: {"seq": 0, "pose": {}, "hash": 0} for w in writers}
    graphs = {w: graph_iri(world, w) for w in writers}
    things = {w: [individual(world, f"{w}-obj{k}") for k in range(objects)] for w in writers}
    delta_keys = {w: keys.delta(world, w) for w in writers}
    cps = Checkpointer(world, checkpoint_every) if checkpoint_every else None
    out = RecordingWriter(path, world=world, flush_every=1000, checkpoints=cps)
    n, step, next_digest = int(seconds * rate), int(1e9 / rate), start_ns + 1_000_000_000

    def hashed(triple: list) -> int:
        return dec.hash(dec.keys([triple], "synthetic")[0])

    for i in range(n):
        t = start_ns + i * step
        w = writers[i % len(writers)]
        st = state[w]
        obj = things[w][rng.randrange(objects)]
        old = st["pose"].get(obj)  # (the three triples, their hash)
        add = [[obj, p, round(rng.uniform(-1.0, 1.0), 6)] for p in props]
        h = sum(hashed(a) for a in add)
        st["hash"] += h - (old[1] if old else -hashed([obj, str(RDF.type), str(PMK.Artifact)]))
        remove = old[0] if old else []
        if old is None:
            add.append([obj, str(RDF.type), str(PMK.Artifact)])
        st["pose"][obj] = (add[:3], h)
        st["seq"] += 1
        msg = {"v": PROTOCOL_VERSION, "agent": w, "seq": st["seq"], "time_ns": t - 100_000,
               "graph": graphs[w], "add": add, "remove": remove}
        out.write(delta_keys[w], pack(msg), t)
        if t >= next_digest:
            next_digest += 1_000_000_000
            vv = {x: s["seq"] for x, s in sorted(state.items()) if s["seq"]}
            hashes = {x: hex256(s["hash"] % MOD) for x, s in sorted(state.items()) if s["seq"]}
            for x in writers:
                out.write(keys.digest(world, x), Digest(agent=x, time_ns=t, ontology=ONTOLOGY, vv=vv,
                                                         hashes=hashes).to_msgpack(), t + 1)
    out.finish()
    return {w: hex256(s["hash"] % MOD) for w, s in state.items() if s["seq"]}

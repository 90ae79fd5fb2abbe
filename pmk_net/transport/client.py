"""A client of a world that is not an agent: asks predicates, lists members, collects digests.

Used by ``pmk query`` and ``pmk world``, benchmarks and tests. It holds no replica.

    with Client("ioclab", ZenohOptions()) as c:
        for r in c.query("*", "sparql", {"query": "ASK { ?s ?p ?o }"}):
            print(r.agent, r.reply or r.error)
"""

from __future__ import annotations

import threading
import time
from dataclasses import dataclass
from typing import Any

import zenoh

from pmk_net.errors import ProtocolError
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.transport.link import open_session, settle
from pmk_net.vocab import check_name
from pmk_net.wire import Digest, QueryError, QueryReply, QueryRequest
from pmk_net.wire.codec import unpack

__all__ = ["Client", "Answered"]


@dataclass(frozen=True)
class Answered:
    """One agent's reply to a query: ``reply`` or ``error`` is set; ``key`` is the reply key."""

    agent: str
    key: str
    reply: QueryReply | None = None
    error: QueryError | None = None


def _agent_of_reply(key: str) -> str:
    return keys.chunk(key, -2) or "?"


class Client:
    def __init__(self, world: str, opts: ZenohOptions) -> None:
        self.world = check_name("world", world)
        self.opts = opts
        self.session: zenoh.Session | None = None

    def __enter__(self) -> "Client":
        self.session = open_session(self.opts)
        settle(self.session)
        return self

    def __exit__(self, *exc: object) -> None:
        if self.session is not None:
            self.session.close()
            self.session = None

    def query(self, agent: str, predicate: str, args: dict[str, Any] | None = None,
              timeout: float = 5.0) -> list[Answered]:
        """Ask ``agent`` (or ``*``) ``predicate``; one :class:`Answered` per replying agent.

        A query was once seen answered twice by the same agent in a fresh mesh (cause not
        pinned down; 600 gets of a reproduction had no duplicate): the first reply of each
        agent is kept."""
        key = keys.query(self.world, agent, predicate)
        payload = QueryRequest(args=dict(args or {})).to_msgpack()
        out: dict[str, Answered] = {}
        for reply in self.session.get(key, payload=payload, consolidation=zenoh.ConsolidationMode.NONE,
                                      timeout=timeout):
            answered = self._answered(reply)
            if answered.agent == "?" or answered.agent not in out:
                out[answered.agent if answered.agent != "?" else f"?{len(out)}"] = answered
        return sorted(out.values(), key=lambda a: a.agent)

    @staticmethod
    def _answered(reply: zenoh.Reply) -> Answered:
        if reply.ok is not None:
            key = str(reply.ok.key_expr)
            try:
                return Answered(_agent_of_reply(key), key, reply=QueryReply.from_msgpack(reply.ok.payload.to_bytes()))
            except ProtocolError as exc:
                return Answered(_agent_of_reply(key), key, error=QueryError(error="bad_request", message=f"bad reply: {exc}"))
        raw = reply.err.payload.to_bytes()
        replier = "?"
        try:
            err = QueryError.from_msgpack(raw)
            named = unpack(raw).get("agent")  # the optional field of docs/protocol.md, Extensions
            replier = named if isinstance(named, str) else replier
        except ProtocolError:
            err = QueryError(error="internal", message=raw.decode("utf-8", "replace"))
        return Answered(replier, "", error=err)

    def members(self, timeout: float = 2.0) -> list[str]:
        """The agents whose liveliness token is present now."""
        names = []
        for reply in self.session.liveliness().get(keys.agents_all(self.world), timeout=timeout):
            if reply.ok is not None:
                names.append(keys.last_chunk(str(reply.ok.key_expr)))
        return sorted(set(names))

    def digests(self, expect: set[str] | None = None, wait: float = 1.5) -> dict[str, Digest]:
        """Listen on ``digest/*`` for up to ``wait`` seconds (less once every ``expect``ed agent spoke)."""
        got: dict[str, Digest] = {}
        lock, done = threading.Lock(), threading.Event()

        def on_sample(sample: zenoh.Sample) -> None:
            try:
                d = Digest.from_msgpack(sample.payload.to_bytes())
            except ProtocolError:
                return
            with lock:
                got[d.agent] = d
                if expect is not None and expect <= set(got):
                    done.set()

        sub = self.session.declare_subscriber(keys.digest_all(self.world),
                                              zenoh.handlers.Callback(on_sample, indirect=False))
        try:
            done.wait(wait)
        finally:
            sub.undeclare()
        with lock:
            return dict(got)

    def wait_members(self, names: set[str], timeout: float = 10.0) -> bool:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if names <= set(self.members(timeout=1.0)):
                return True
            time.sleep(0.05)  # polling liveliness: there is no event for "all of these"
        return False

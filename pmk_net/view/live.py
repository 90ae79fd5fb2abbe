"""``pmk view``: join any world over zenoh (as a client or peer, like every pmk process) and serve
Foxglove's WebSocket with the same channels as the export (pmk_net/view/channels.py).

Zenoh's callbacks and the WebSocket server's listener only enqueue; one thread owns the feed
(its replicas, the Foxglove channels). The simulator's ground truth, which may take seconds to
come while the world runs an action, is asked on a thread of its own.
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from typing import Any, Callable

from foxglove.websocket import ServerListener

from pmk_net.recording.format import LIVELINESS, Entry, pack_liveliness
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions

__all__ = ["serve", "entry_of", "DEFAULT_PORT"]

log = logging.getLogger(__name__)

#: Foxglove's own default for a WebSocket data source
DEFAULT_PORT = 8765


def entry_of(key: str, payload: bytes, t: int, how: str) -> Entry | None:
    """What the tap saw (``how``: put, delete, alive, gone) as a recorded entry would be."""
    info = keys.parse(key)
    if info is None or how == "delete":
        return None
    if how in ("alive", "gone"):
        if info.kind != LIVELINESS or info.agent is None:
            return None
        return Entry(t, key, LIVELINESS, info.agent, None, pack_liveliness(info.agent, how == "alive", t))
    return Entry(t, key, info.kind, info.agent, info.predicate, payload)


class _Listener(ServerListener):
    """Foxglove's server listener (its other callbacks do nothing): a new subscriber gets the
    current scene at once."""

    def __init__(self, inbox: queue.SimpleQueue) -> None:
        self.inbox = inbox

    def on_subscribe(self, client: Any, channel: Any) -> None:
        self.inbox.put(("redraw", None))


def _truth_loop(watch: Any, inbox: queue.SimpleQueue, stop: threading.Event, every: float) -> None:
    while not stop.is_set():
        found = watch.truth()
        if found is not None:
            inbox.put(("truth", found))
        stop.wait(every)


def serve(world: str, opts: ZenohOptions, *, port: int = DEFAULT_PORT, host: str = "127.0.0.1",
          stop: threading.Event, ready: Callable[[int], None] | None = None, truth_every: float = 2.0,
          period: float = 0.5, keyframe: float = 2.0) -> None:
    """Serve the view of ``world`` on ``ws://host:port`` until ``stop`` is set; ``ready(port)``
    once the server listens and the world is tapped. Every ``keyframe`` seconds the current
    scenes are drawn again even when nothing changed, so that a client whose subscription the
    server took after its on-subscribe redraw still gets them (a live test saw no scene in 30 s
    once, the agent's facts all in before the client subscribed)."""
    import foxglove

    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.transport.watch import Watch
    from pmk_net.view.channels import Views
    from pmk_net.view.feed import ALL, Feed

    ontology = load_ontology()
    ctx = foxglove.Context()
    inbox: queue.SimpleQueue = queue.SimpleQueue()
    server = foxglove.start_server(name=f"pmk view {world}", host=host, port=port, context=ctx,
                                   server_listener=_Listener(inbox))
    done = threading.Event()
    try:
        with Watch(world, opts, lambda k, p, t, how: inbox.put(("msg", (k, p, t, how)))) as watch:
            info = watch.session.info  # a peer hears only the agents it has a direct link to
            log.info("joined %s as a zenoh %s: %d peer(s), %d router(s)", world, opts.mode,
                     len(list(info.peers_zid())), len(list(info.routers_zid())))
            views = Views(ctx)
            feed = Feed(world, views, ontology, fetch=watch.log, period_ns=int(period * 1e9))
            feed.draw(ALL, time.time_ns())  # the channel exists (advertised) from the start
            if truth_every > 0:
                threading.Thread(target=_truth_loop, args=(watch, inbox, done, truth_every),
                                 name="pmk-view-truth", daemon=True).start()
            if ready is not None:
                ready(server.port)
            next_key = time.monotonic() + keyframe
            while not stop.is_set():
                try:
                    what, item = inbox.get(timeout=period / 2)
                except queue.Empty:
                    what, item = None, None
                now = time.time_ns()
                feed.advance(now)
                if time.monotonic() >= next_key:  # a keyframe: every topic drawn again
                    next_key = time.monotonic() + keyframe
                    for topic in list(feed.topics):
                        feed.draw(topic, now)
                if what == "msg":
                    e = entry_of(*item)
                    if e is not None:
                        feed.take(e)
                elif what == "truth":
                    views.truth(item, now)
                elif what == "redraw":
                    for topic in list(feed.topics):
                        feed.draw(topic, now)
    finally:
        done.set()
        server.stop()

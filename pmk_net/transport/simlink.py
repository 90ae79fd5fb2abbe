"""The simulated world's own interface on Zenoh, outside the ``pmk/…`` knowledge keys.

The world process (``python -m pmk_net.sim.server``) owns pybullet and serves, under
``pmksim/<world>/``:

=====================  ================================================================
``frame/<camera>``     get → one rendered image (rgb bytes, K, camera2world, time_ns)
``act/<robot>``        get with ``{"action": {...}}`` → its result (``pmk_net.wire.actions``)
``state/<robot>``      get → the robot's proprioception (joints, tool poses, gripper)
``catalogue``          get → what agents may know a priori (no object positions)
``truth``              get → ground truth, for tests and benchmarks only
``alive``              liveliness token while the world serves
=====================  ================================================================

Payloads are msgpack maps with ``"v": 1``; errors are ``reply_err`` with
``{"v": 1, "error": code, "message": str}``. Zenoh callbacks only enqueue: the thread that owns
pybullet answers every request (:meth:`SimServer.serve`).
"""

from __future__ import annotations

import logging
import queue
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Mapping

import msgpack
import numpy as np
import zenoh

from pmk_net.errors import PmkError, ProtocolError, SimulationError
from pmk_net.geometry import Frame
from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions, zenoh_config
from pmk_net.transport.link import settle, undeclare_all
from pmk_net.vocab import check_name
from pmk_net.wire.actions import Action, ActionResult
from pmk_net.wire.world import Catalogue

__all__ = ["SimServer", "SimClient", "SimRequest", "encode_frame", "decode_frame", "KINDS"]

log = logging.getLogger(__name__)
KINDS = ("frame", "act", "state", "catalogue", "truth")
_TARGETED = {"frame", "act", "state"}
#: how long a client waits, by request kind (actions run physics for seconds)
TIMEOUTS = {"frame": 20.0, "act": 180.0, "state": 10.0, "catalogue": 10.0, "truth": 10.0}
MAX_REQUEST = 1 << 20


def _pack(obj: dict[str, Any]) -> bytes:
    return msgpack.packb({"v": 1, **obj}, use_bin_type=True)


def _unpack(raw: bytes) -> dict[str, Any]:
    try:
        obj = msgpack.unpackb(raw, raw=False)
    except Exception as exc:  # msgpack raises several unrelated types on garbage
        raise SimulationError(f"payload is not msgpack ({exc})") from None
    if not isinstance(obj, dict) or obj.get("v") != 1:
        raise SimulationError('payload must be a msgpack map with "v": 1')
    return obj


def encode_frame(frame: Frame) -> dict[str, Any]:
    return {"camera": frame.camera, "width": frame.width, "height": frame.height,
            "rgb": frame.rgb.tobytes(), "K": frame.K.flatten().tolist(),
            "camera2world": frame.camera2world.flatten().tolist(), "time_ns": frame.time_ns}


def decode_frame(obj: dict[str, Any]) -> Frame:
    try:
        w, h = int(obj["width"]), int(obj["height"])
        rgb = np.frombuffer(obj["rgb"], dtype=np.uint8).reshape(h, w, 3).copy()
        return Frame(rgb=rgb, K=np.array(obj["K"], dtype=float).reshape(3, 3),
                     camera2world=np.array(obj["camera2world"], dtype=float).reshape(4, 4),
                     camera=obj["camera"], time_ns=int(obj["time_ns"]))
    except (KeyError, TypeError, ValueError) as exc:
        raise SimulationError(f"malformed frame reply ({exc})") from None


@dataclass
class SimRequest:
    kind: str
    target: str | None
    args: dict[str, Any]
    _query: Any

    def reply(self, key: str, obj: dict[str, Any]) -> None:
        try:
            self._query.reply(key, _pack(obj))
        finally:
            self._query.drop()

    def fail(self, code: str, message: str) -> None:
        try:
            self._query.reply_err(_pack({"error": code, "message": message}))
        finally:
            self._query.drop()


class SimServer:
    """Serve one world's requests; ``handle(kind, target, args) -> dict`` runs in :meth:`serve`'s thread."""

    def __init__(self, world: str, opts: ZenohOptions,
                 handle: Callable[[str, str | None, dict[str, Any]], dict[str, Any]],
                 quick: Callable[[str, str | None, dict[str, Any]], dict[str, Any] | None] | None = None) -> None:
        """``quick``, when given, answers in zenoh's callback thread what needs no simulator
        step (e.g. a robot's state as the last finished request left it), or returns None to
        queue the request: a robot's state must not wait for another robot's long action."""
        self.world = check_name("world", world)
        self.opts, self.handle, self.quick = opts, handle, quick
        self.requests: "queue.Queue[SimRequest]" = queue.Queue()
        self.session: zenoh.Session | None = None
        self._entities: list[Any] = []
        self.served = 0
        self.rejected = 0

    def __enter__(self) -> "SimServer":
        s = self.session = zenoh.open(zenoh_config(self.opts))
        for kind in KINDS:
            key = keys.sim(self.world, kind, "*") if kind in _TARGETED else keys.sim(self.world, kind)
            self._entities.append(s.declare_queryable(key, zenoh.handlers.Callback(
                self._on_query(kind), indirect=False)))
        settle(s)
        self._entities.append(s.liveliness().declare_token(keys.sim(self.world, "alive")))
        return self

    def __exit__(self, *exc: object) -> None:
        undeclare_all(self._entities)
        self._entities.clear()
        if self.session is not None:
            self.session.close()
            self.session = None

    @property
    def zid(self) -> str:
        return str(self.session.info.zid()) if self.session else ""

    def _on_query(self, kind: str) -> Callable[[zenoh.Query], None]:
        def callback(query: zenoh.Query) -> None:
            key = str(query.key_expr)
            target = keys.last_chunk(key) if kind in _TARGETED else None
            raw = query.payload.to_bytes() if query.payload is not None else b""
            req = SimRequest(kind, target, {}, query)
            try:
                if len(raw) > MAX_REQUEST:
                    raise SimulationError(f"request of {len(raw)} bytes exceeds {MAX_REQUEST}")
                req.args = _unpack(raw) if raw else {}
            except SimulationError as exc:
                self.rejected += 1
                req.fail("bad_request", str(exc))
                return
            body = self.quick(kind, target, req.args) if self.quick is not None else None
            if body is not None:
                self.served += 1
                req.reply(keys.sim(self.world, kind, *([target] if target else [])), body)
                return
            self.requests.put(req)
        return callback

    def serve(self, stop: threading.Event, poll: float = 0.1) -> None:
        """Answer requests until ``stop`` is set (the caller's thread owns the simulator)."""
        while not stop.is_set():
            try:
                req = self.requests.get(timeout=poll)
            except queue.Empty:
                continue
            self.answer(req)

    def answer(self, req: SimRequest) -> None:
        key = keys.sim(self.world, req.kind, *([req.target] if req.target else []))
        try:
            body = self.handle(req.kind, req.target, req.args)
        except PmkError as exc:
            self.rejected += 1
            log.warning("rejected %s %s: %s", req.kind, req.target or "", exc)
            req.fail(getattr(exc, "code", "internal") if not isinstance(exc, SimulationError) else "bad_request",
                     str(exc))
            return
        except Exception as exc:  # a bug must not stop the world: report it and carry on
            self.rejected += 1
            log.exception("internal error on %s %s", req.kind, req.target or "")
            req.fail("internal", f"{type(exc).__name__}: {exc}")
            return
        self.served += 1
        req.reply(key, body)


class SimClient:
    """An agent's (or a test's) handle on a world process."""

    def __init__(self, world: str, opts: ZenohOptions | None = None, *, session: zenoh.Session | None = None) -> None:
        self.world = check_name("world", world)
        self.opts = opts or ZenohOptions()
        self._own = session is None
        self.session = session

    def __enter__(self) -> "SimClient":
        if self.session is None:
            self.session = zenoh.open(zenoh_config(self.opts))
            settle(self.session)
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def close(self) -> None:
        if self._own and self.session is not None:
            self.session.close()
            self.session = None

    def wait_ready(self, timeout: float = 30.0) -> bool:
        """Wait until the world's liveliness token is visible."""
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            for reply in self._s().liveliness().get(keys.sim(self.world, "alive"), timeout=1.0):
                if reply.ok is not None:
                    return True
            time.sleep(0.05)  # liveliness has no "appeared" event for a get; poll briefly
        return False

    def _s(self) -> zenoh.Session:
        if self.session is None:
            raise SimulationError("SimClient is not open (use it in a with block)")
        return self.session

    def _get(self, kind: str, target: str | None = None, args: dict[str, Any] | None = None) -> dict[str, Any]:
        key = keys.sim(self.world, kind, *([target] if target else []))
        timeout = TIMEOUTS[kind]
        for reply in self._s().get(key, payload=_pack(args or {}), timeout=timeout):
            if reply.ok is not None:
                return _unpack(reply.ok.payload.to_bytes())
            err = _unpack(reply.err.payload.to_bytes())
            raise SimulationError(f"world {self.world}: {kind} {target or ''}: {err.get('error')}: "
                                  f"{err.get('message')}")
        raise SimulationError(f"world {self.world}: no reply to {kind} {target or ''} within {timeout} s "
                              "(is the world process running?)")

    def frame(self, camera: str, *, width: int | None = None, height: int | None = None) -> Frame:
        args = {k: v for k, v in (("width", width), ("height", height)) if v is not None}
        return decode_frame(self._get("frame", camera, args)["frame"])

    def act(self, robot: str, action: Action | Mapping[str, Any]) -> ActionResult:
        """Have ``robot`` do ``action`` (``pmk_net.wire.actions``); a plain map goes as it is,
        for the world to judge. The world's reply as a record."""
        sent = action.to_dict() if isinstance(action, Action) else dict(action)
        try:
            return ActionResult.from_dict(self._get("act", robot, {"action": sent})["result"])
        except (KeyError, ProtocolError) as exc:
            raise SimulationError(f"world {self.world}: malformed action result ({exc})") from None

    def robot_state(self, robot: str) -> dict[str, Any]:
        return self._get("state", robot)["state"]

    def catalogue(self) -> Catalogue:
        """What an agent may know before looking (``pmk_net.wire.world``): no object positions."""
        try:
            return Catalogue.from_dict(self._get("catalogue")["catalogue"])
        except (KeyError, ProtocolError) as exc:
            raise SimulationError(f"world {self.world}: malformed catalogue ({exc})") from None

    def ground_truth(self) -> dict[str, Any]:
        """The simulator's true poses: for tests and benchmarks, never for an agent's knowledge."""
        return self._get("truth")["truth"]

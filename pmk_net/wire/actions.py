"""The actions a robot asks of the simulated world and the world's reply: pure records with
symmetric codecs (plain maps of msgpack types), like the pmk/1 records of ``messages.py``.

On ``pmksim/<world>/act/<robot>`` (``pmk_net.transport.simlink``) an action is the map
``to_dict()`` gives: ``"type"`` and the parameters, so a plain zenoh client sends one as it is.
The agent says *where*; the world (``pmk_net.sim.actions``) does *how*:

==========  =====================================================================================
move        ``arm``, ``position`` (tool point), ``approach`` (tool x axis) and ``closing``
            (optional), ``detour`` (false: straight tool lines or not at all)
home        ``arm``, ``checked`` (true: only by a joint-space way checked clear of everything,
            else refused and nothing moves)
gripper     ``arm``, ``open`` (bool)
look        ``camera``, ``target``, ``eye`` (optional; YuMi wrist camera or TIAGo head)
push        ``arm``, ``contact`` (point on the object's near side), ``direction``, ``distance``
grasp       ``arm``, ``mode`` ("lateral" | "top"), ``position`` (grasp point), ``approach``,
            ``closing`` (finger axis), ``width`` (what the fingers close on), ``lift``, ``slip``
place       ``arm``, ``position`` (the grasp point's place at release: for a cup taken by its rim,
            where its axis was aimed), ``retreat``
handover    ``position`` (tool point of the giving arm's place), ``grasp`` (the taking arm's
            grasp), ``from`` / ``to`` (the arms; right and left)
drive       ``pose`` ([x, y, yaw], TIAGo)
==========  =====================================================================================

An ``arm`` left out is the robot's only arm. A record checks its fields when it is made, so a
malformed request raises :class:`~pmk_net.errors.BadArguments` naming the field before anything
moves; keys a record does not know are ignored.

>>> g = Grasp(arm="right", position=(0.3, 0.4, 0.85), width=0.008, lift=0.12)
>>> g.to_dict()["type"], action_from_dict(g.to_dict()) == g
('grasp', True)
>>> action_from_dict({"type": "grasp", "position": [0, 0]})
Traceback (most recent call last):
...
pmk_net.errors.BadArguments: action 'grasp': 'position' must be 3 finite numbers, got [0, 0]
"""

from __future__ import annotations

import math
from dataclasses import MISSING, Field, dataclass, field, fields
from numbers import Real
from typing import Any, ClassVar, Mapping

from pmk_net.errors import BadArguments, ProtocolError

__all__ = [
    "Action", "Move", "Home", "Gripper", "Look", "Push", "Grasp", "Place", "Handover", "Drive",
    "ActionResult", "ACTIONS", "action_from_dict", "MODES",
]

Vec3 = tuple[float, float, float]
MODES = ("lateral", "top")


def _spec(kind: str, default: Any = MISSING, **how: Any) -> Any:
    """A field checked as ``kind`` (vec, number, flag, name, choice, grasp, names)."""
    return field(default=default, metadata={"kind": kind, **how})


def _wire(f: Field) -> str:
    return f.metadata.get("wire", f.name)


def _numbers(value: Any, sizes: tuple[int, ...]) -> tuple[float, ...] | None:
    if isinstance(value, (str, bytes, Mapping)):
        return None
    try:
        items = list(value)
    except TypeError:
        return None
    if len(items) not in sizes or not all(isinstance(v, Real) and not isinstance(v, bool) for v in items):
        return None
    try:
        out = tuple(float(v) for v in items)
    except OverflowError:  # an integer beyond any float
        return None
    return out if all(math.isfinite(v) for v in out) else None


_WHAT = {"vec": "[x, y, z]", "flag": "true or false"}


def _check(record: "_Record", f: Field, value: Any) -> Any:
    """``value`` as field ``f`` holds it (tuples of floats, floats), or the record's error."""
    kind, name = f.metadata["kind"], _wire(f)
    if value is None and f.default is None:
        return None
    if value is None and f.default is MISSING:
        raise record.error(f"missing {name!r} ({f.metadata.get('what') or _WHAT.get(kind, kind)})")
    if kind == "vec":
        sizes = f.metadata.get("sizes", (3,))
        out = _numbers(value, sizes)
        if out is None:
            n = " or ".join(map(str, sizes))
            raise record.error(f"{name!r} must be {n} finite numbers, got {value!r}")
        return out
    if kind == "number":
        lo, hi = f.metadata.get("lo", -math.inf), f.metadata.get("hi", math.inf)
        try:
            number = float(value) if isinstance(value, Real) and not isinstance(value, bool) else math.nan
        except OverflowError:  # an integer beyond any float
            number = math.nan
        if not (lo <= number <= hi and math.isfinite(number)):
            span = f" in [{lo}, {hi}]" if math.isfinite(hi) else f" >= {lo}" if math.isfinite(lo) else ""
            raise record.error(f"{name!r} must be a number{span}, got {value!r}")
        return number
    if kind == "flag":
        if not isinstance(value, bool):
            raise record.error(f"{name!r} must be true or false, got {value!r}")
        return value
    if kind == "name":
        if not isinstance(value, str):
            raise record.error(f"{name!r} must be {f.metadata['what']}, got {value!r}")
        return value
    if kind == "choice":
        choices = f.metadata["choices"]
        if value not in choices:
            raise record.error(f"{name!r} must be {' or '.join(map(repr, choices))}, got {value!r}")
        return value
    if kind == "names":
        if not isinstance(value, (list, tuple)) or not all(isinstance(v, str) for v in value):
            raise record.error(f"{name!r} must be a list of names, got {value!r}")
        return tuple(value)
    if kind == "grasp":
        if isinstance(value, Grasp):
            return value
        if isinstance(value, Mapping):
            try:
                return Grasp.from_dict({**value, "type": Grasp.TYPE})
            except BadArguments as exc:
                raise record.error(f"in {name!r}, {exc}") from None
        raise record.error(f"{name!r} must be {f.metadata['what']}, got {value!r}")
    raise AssertionError(f"field kind {kind!r}")  # pragma: no cover - a record's own definition


def _plain(value: Any) -> Any:
    if isinstance(value, tuple):
        return list(value)
    if isinstance(value, _Record):
        return value.to_dict()
    return value


@dataclass(frozen=True, kw_only=True)
class _Record:
    """Fields checked (and numbers made floats, points tuples) when a record is made."""

    def __post_init__(self) -> None:
        for f in fields(self):
            object.__setattr__(self, f.name, _check(self, f, getattr(self, f.name)))

    def error(self, what: str) -> Exception:  # each kind of record says whose field it is
        raise NotImplementedError

    def _items(self) -> dict[str, Any]:
        """The fields by their wire names; an optional field left out is not sent."""
        return {_wire(f): _plain(v) for f in fields(self) if (v := getattr(self, f.name)) is not None}

    @classmethod
    def _kwargs(cls, m: Mapping[str, Any]) -> dict[str, Any]:
        kw: dict[str, Any] = {}
        for f in fields(cls):
            if _wire(f) in m:
                kw[f.name] = m[_wire(f)]
            elif f.default is MISSING:
                kw[f.name] = None  # the record says it is missing, by name
        return kw


def _arm() -> Any:
    return _spec("name", None, what="an arm name")


@dataclass(frozen=True, kw_only=True)
class Action(_Record):
    """One action of a robot; ``TYPE`` is its ``"type"`` on the wire."""

    TYPE: ClassVar[str] = ""

    def error(self, what: str) -> BadArguments:
        return BadArguments(f"action {self.TYPE!r}: {what}")

    def to_dict(self) -> dict[str, Any]:
        return {"type": self.TYPE, **self._items()}

    @classmethod
    def from_dict(cls, m: Mapping[str, Any]) -> "Action":
        """This record from its map (``action_from_dict`` when the type is not known yet)."""
        if cls is Action:
            return action_from_dict(m)
        if not isinstance(m, Mapping) or m.get("type") != cls.TYPE:
            got = m.get("type") if isinstance(m, Mapping) else m
            raise BadArguments(f"expected a {cls.TYPE!r} action, got {got!r}")
        return cls(**cls._kwargs(m))


@dataclass(frozen=True, kw_only=True)
class Move(Action):
    TYPE: ClassVar[str] = "move"
    arm: str | None = _arm()
    position: Vec3 = _spec("vec")
    approach: Vec3 | None = _spec("vec", None)
    closing: Vec3 | None = _spec("vec", None)
    detour: bool = _spec("flag", True)


@dataclass(frozen=True, kw_only=True)
class Home(Action):
    TYPE: ClassVar[str] = "home"
    arm: str | None = _arm()
    checked: bool = _spec("flag", False)


@dataclass(frozen=True, kw_only=True)
class Gripper(Action):
    TYPE: ClassVar[str] = "gripper"
    arm: str | None = _arm()
    open: bool = _spec("flag")


@dataclass(frozen=True, kw_only=True)
class Look(Action):
    TYPE: ClassVar[str] = "look"
    camera: str | None = _spec("name", None, what="a camera id")
    target: Vec3 = _spec("vec")
    eye: Vec3 | None = _spec("vec", None)


@dataclass(frozen=True, kw_only=True)
class Push(Action):
    TYPE: ClassVar[str] = "push"
    arm: str | None = _arm()
    contact: Vec3 = _spec("vec")
    #: along the table: [dx, dy] or [dx, dy, dz] (dz is not used)
    direction: tuple[float, ...] = _spec("vec", sizes=(2, 3), what="[dx, dy]")
    distance: float = _spec("number", 0.1, lo=0.0, hi=0.5)


@dataclass(frozen=True, kw_only=True)
class Grasp(Action):
    TYPE: ClassVar[str] = "grasp"
    arm: str | None = _arm()
    mode: str = _spec("choice", "lateral", choices=MODES)
    position: Vec3 = _spec("vec")
    width: float = _spec("number", 0.0, lo=0.0, hi=0.2)
    lift: float = _spec("number", 0.2, lo=0.0, hi=0.5)
    approach: Vec3 | None = _spec("vec", None)
    closing: Vec3 | None = _spec("vec", None)
    #: fault injection: the object slides out of the fingers as the arm lifts
    slip: bool = _spec("flag", False)


@dataclass(frozen=True, kw_only=True)
class Place(Action):
    TYPE: ClassVar[str] = "place"
    arm: str | None = _arm()
    position: Vec3 = _spec("vec")
    retreat: float = _spec("number", 0.08, lo=0.0, hi=0.3)


@dataclass(frozen=True, kw_only=True)
class Handover(Action):
    """The giving arm places on a surface and goes home; the taking arm grasps from there."""

    TYPE: ClassVar[str] = "handover"
    position: Vec3 = _spec("vec")
    grasp: Grasp = _spec("grasp", what="the taking arm's grasp action")
    from_arm: str = _spec("name", "right", wire="from", what="an arm name")
    to_arm: str = _spec("name", "left", wire="to", what="an arm name")


@dataclass(frozen=True, kw_only=True)
class Drive(Action):
    TYPE: ClassVar[str] = "drive"
    pose: Vec3 = _spec("vec", what="[x, y, yaw]")


ACTIONS: dict[str, type[Action]] = {c.TYPE: c for c in (Move, Home, Gripper, Look, Push, Grasp, Place,
                                                       Handover, Drive)}


def action_from_dict(m: Any) -> Action:
    """The record of an action map (``m`` itself when it is one already).

    >>> action_from_dict({"type": "fly"})
    Traceback (most recent call last):
    ...
    pmk_net.errors.BadArguments: unknown action 'fly' (known: move, home, gripper, look, push, grasp, place, handover, drive)
    """
    if isinstance(m, Action):
        return m
    if not isinstance(m, Mapping) or m.get("type") not in ACTIONS:
        kind = m.get("type") if isinstance(m, Mapping) else m
        raise BadArguments(f"unknown action {kind!r} (known: {', '.join(ACTIONS)})")
    return ACTIONS[m["type"]].from_dict(m)


@dataclass(frozen=True, kw_only=True)
class ActionResult(_Record):
    """What the world says of an action, from the robot's own sensing (joint tracking, finger
    contacts), never from object ground truth. ``arm``, ``tcp_position`` and ``holding`` when
    an arm acted; ``camera`` of a look; ``base`` (and ``bumped``, what stopped it) of a drive;
    ``step`` of a handover ("place" or "grasp", the one that ended it)."""

    ok: bool = _spec("flag")
    reason: str = _spec("name", what="a sentence")
    action: str = _spec("name", what="an action type")
    robot: str = _spec("name", what="a robot id")
    arm: str | None = _arm()
    tcp_position: Vec3 | None = _spec("vec", None)
    holding: bool | None = _spec("flag", None)
    sim_seconds: float = _spec("number", 0.0, lo=0.0)
    camera: str | None = _spec("name", None, what="a camera id")
    base: Vec3 | None = _spec("vec", None, what="[x, y, yaw]")
    bumped: tuple[str, ...] | None = _spec("names", None)
    step: str | None = _spec("name", None, what="a step of the action")

    def error(self, what: str) -> ProtocolError:
        return ProtocolError(f"action result: {what}")

    def to_dict(self) -> dict[str, Any]:
        return self._items()

    @classmethod
    def from_dict(cls, m: Mapping[str, Any]) -> "ActionResult":
        if not isinstance(m, Mapping):
            raise ProtocolError(f"action result: expected a map, got {type(m).__name__}")
        return cls(**cls._kwargs(m))

"""The records the world process serves on ``pmksim/<world>/…`` that an agent may read: pure,
with symmetric codecs (plain maps of msgpack types), like the pmk/1 records.

The catalogue is what a lab knows of its things before any camera looks: identities, tags,
classes and sizes, where each robot's own base stands and where the customer waits, and the
cameras. It never holds where an object is.

>>> c = Catalogue(world="w", objects=(CatalogueObject(id="cup01", iri="https://w3id.org/pmk-net/world/w/cup01",
...     cls="Cup", class_iri="http://x/Cup", tag=3, tag_size=0.03, tag_offset=(0.0, 0.0, 0.1),
...     size=(0.08, 0.08, 0.1), shape="cup"),), robots=(), customer=(1.0, 2.0, 0.0), cameras=("c",))
>>> Catalogue.from_dict(c.to_dict()) == c
True
"""

from __future__ import annotations

from dataclasses import asdict, dataclass
from typing import Any, Mapping

from pmk_net.errors import ProtocolError

__all__ = ["Catalogue", "CatalogueObject", "CatalogueRobot"]

Vec3 = tuple[float, float, float]


def _get(entry: Mapping[str, Any], name: str, kind: type | tuple[type, ...], what: str) -> Any:
    if not isinstance(entry, Mapping):
        raise ProtocolError(f"catalogue: expected a map for {what}, got {type(entry).__name__}")
    if name not in entry:
        raise ProtocolError(f"catalogue: missing field '{name}' ({what})")
    value = entry[name]
    if not isinstance(value, kind) or (kind in (int, float, (int, float)) and isinstance(value, bool)):
        raise ProtocolError(f"catalogue: field '{name}' must be {what}, got {value!r}")
    return value


def _vec(entry: Mapping[str, Any], name: str) -> Vec3:
    value = _get(entry, name, (list, tuple), "three numbers")
    if len(value) != 3 or not all(isinstance(v, (int, float)) and not isinstance(v, bool) for v in value):
        raise ProtocolError(f"catalogue: field '{name}' must be three numbers, got {value!r}")
    return (float(value[0]), float(value[1]), float(value[2]))


def _num(entry: Mapping[str, Any], name: str) -> float:
    return float(_get(entry, name, (int, float), "a number"))


@dataclass(frozen=True, kw_only=True)
class CatalogueObject:
    """An artifact by identity: its tag and where the tag sits on it, its class and size
    (width, depth, height in metres) and shape — no pose."""

    id: str
    iri: str
    cls: str
    class_iri: str
    tag: int
    tag_size: float
    tag_offset: Vec3
    size: Vec3
    shape: str
    #: the outward normal of the face the tag is stuck on, object frame (+z: a top face)
    tag_normal: Vec3 = (0.0, 0.0, 1.0)

    @classmethod
    def from_dict(cls, m: Mapping[str, Any]) -> "CatalogueObject":
        return cls(id=_get(m, "id", str, "an object id"), iri=_get(m, "iri", str, "an IRI"),
                   cls=_get(m, "cls", str, "a class name"), class_iri=_get(m, "class_iri", str, "an IRI"),
                   tag=_get(m, "tag", int, "a tag id"), tag_size=_num(m, "tag_size"),
                   tag_offset=_vec(m, "tag_offset"), size=_vec(m, "size"),
                   shape=_get(m, "shape", str, "a shape name"),
                   tag_normal=_vec(m, "tag_normal") if "tag_normal" in m else (0.0, 0.0, 1.0))


@dataclass(frozen=True, kw_only=True)
class CatalogueRobot:
    """A robot of the lab, and where its base stands at the start (its own proprioception)."""

    id: str
    cls: str
    position: Vec3
    yaw: float

    @classmethod
    def from_dict(cls, m: Mapping[str, Any]) -> "CatalogueRobot":
        return cls(id=_get(m, "id", str, "a robot id"), cls=_get(m, "cls", str, "a robot class"),
                   position=_vec(m, "position"), yaw=_num(m, "yaw"))


@dataclass(frozen=True, kw_only=True)
class Catalogue:
    """What an agent may know before looking: identities, never object positions."""

    world: str
    objects: tuple[CatalogueObject, ...]
    robots: tuple[CatalogueRobot, ...]
    customer: Vec3
    cameras: tuple[str, ...]

    def by_tag(self, tag: int) -> CatalogueObject | None:
        return next((o for o in self.objects if o.tag == tag), None)

    def robot(self, ident: str) -> CatalogueRobot:
        for r in self.robots:
            if r.id == ident:
                return r
        raise ProtocolError(f"catalogue of world {self.world}: no robot {ident!r} "
                            f"(robots: {', '.join(r.id for r in self.robots) or 'none'})")

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, m: Mapping[str, Any]) -> "Catalogue":
        cameras = _get(m, "cameras", (list, tuple), "a list of camera ids")
        if not all(isinstance(c, str) for c in cameras):
            raise ProtocolError(f"catalogue: field 'cameras' must hold camera ids, got {cameras!r}")
        return cls(world=_get(m, "world", str, "a world name"),
                   objects=tuple(CatalogueObject.from_dict(o)
                                 for o in _get(m, "objects", (list, tuple), "a list of objects")),
                   robots=tuple(CatalogueRobot.from_dict(r)
                                for r in _get(m, "robots", (list, tuple), "a list of robots")),
                   customer=_vec(m, "customer"), cameras=tuple(cameras))

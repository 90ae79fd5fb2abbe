"""From tag poses to observations of individuals and the triples that assert them.

The caller gives what an agent may know before looking (``TaggedObject``: which tag id names
which individual of which class, the tag's size and mounting, the class's size) and the sensor
(``Sensor``: its IRI, algorithm and range, from the ontology). Object poses come only from the
image and the frame's ``camera2world`` — never from the simulator.

Mounting (docs/vocabulary.md): ``pmk:tagOffsetX/Y/Z`` is the tag centre from the centre of the
object's bottom face, in the object's frame, and ``pmk:tagNormalX/Y/Z`` the outward normal of
the face it is stuck on (default +z, a top face). The tag's rotation on the object is
``pmk_net.geometry.tag_mount(normal)``: on a top face its x runs along the object's x, on a side
wall its y points up. The object stands upright, so its yaw follows from the tag's rotation
and the mount, and its pose from the tag's through the offset.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any, Iterable, Mapping, Sequence

import numpy as np
from rdflib import Literal, URIRef

from pmk_net.errors import PerceptionError
from pmk_net.geometry import Frame, box_aabb, cylinder_aabb, rotation_z, tag_mount, yaw_of
from pmk_net.perception.detect import Rejection, TagDetector, TagPose
from pmk_net.vocab import PMK, RDF

__all__ = ["TAG_THICKNESS", "ROUND_M", "TaggedObject", "Sensor", "Observation", "Perception",
           "observe", "observation_triples", "POSE_PREDICATES", "ROUND_RAD"]

#: the tag plate's thickness: its face is this far above the mounting point
#: (the simulator's quads float as high: pmk_net.sim.tags.TAG_LIFT)
TAG_THICKNESS = 0.002
#: asserted positions are rounded to 0.1 mm and angles to 0.1 mrad: below what the cameras
#: resolve, and it keeps a still object's literals still
ROUND_M = 1e-4
ROUND_RAD = 1e-4
_ROUND_SHAPES = ("cylinder", "stemmedGlass", "cup")
#: properties that change when an object moves (replaced, never accumulated)
POSE_PREDICATES = (PMK.positionX, PMK.positionY, PMK.positionZ, PMK.yaw,
                   PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ,
                   PMK.aabbMaxX, PMK.aabbMaxY, PMK.aabbMaxZ)


@dataclass(frozen=True, kw_only=True)
class TaggedObject:
    """An individual known by its tag: ``size`` = (width, depth, height) in metres."""

    tag: int
    iri: str
    class_iri: str
    tag_size: float
    tag_offset: tuple[float, float, float]
    size: tuple[float, float, float]
    shape: str = "box"
    tag_normal: tuple[float, float, float] = (0.0, 0.0, 1.0)

    def __post_init__(self) -> None:
        if isinstance(self.tag, bool) or not isinstance(self.tag, int) or self.tag < 0:
            raise PerceptionError(f"{self.iri}: expected a non-negative int tag id, got "
                                  f"{self.tag!r}")
        if not self.tag_size > 0 or len(self.size) != 3 or not all(v > 0 for v in self.size):
            raise PerceptionError(f"{self.iri}: expected a positive tag size and size "
                                  f"(width, depth, height), got {self.tag_size!r}, {self.size!r}")
        if len(self.tag_offset) != 3:
            raise PerceptionError(f"{self.iri}: expected tag_offset (x, y, z), got "
                                  f"{self.tag_offset!r}")
        if len(self.tag_normal) != 3 or not math.isclose(
                math.hypot(*(float(v) for v in self.tag_normal)), 1.0, abs_tol=1e-3):
            raise PerceptionError(f"{self.iri}: expected tag_normal as a unit vector (x, y, z), "
                                  f"got {self.tag_normal!r}")

    @property
    def mount(self) -> np.ndarray:
        """The tag's rotation in the object's frame."""
        return tag_mount(self.tag_normal)

    @classmethod
    def of(cls, entry: Any, *, size: Sequence[float] | None = None,
           shape: str | None = None) -> "TaggedObject":
        """From any record with ``tag``, ``iri``, ``class_iri``, ``tag_size``, ``tag_offset``
        (and ``size``, ``shape`` unless given), e.g. a scene catalogue entry."""
        try:
            return cls(tag=entry.tag, iri=str(entry.iri), class_iri=str(entry.class_iri),
                       tag_size=float(entry.tag_size),
                       tag_offset=tuple(float(v) for v in entry.tag_offset),  # type: ignore
                       size=tuple(float(v) for v in (size if size is not None
                                                      else entry.size)),  # type: ignore
                       shape=shape if shape is not None else getattr(entry, "shape", "box"),
                       tag_normal=tuple(float(v) for v in getattr(  # type: ignore[arg-type]
                           entry, "tag_normal", (0.0, 0.0, 1.0))))
        except AttributeError as exc:
            raise PerceptionError(f"catalogue entry {entry!r}: missing {exc.name}") from None

    def object2world(self, tag2world: np.ndarray) -> tuple[np.ndarray, float]:
        """The bottom-face centre and yaw of the object carrying a tag at ``tag2world``."""
        yaw = yaw_of(tag2world[:3, :3] @ self.mount.T)
        face = np.asarray(self.tag_offset, float) + TAG_THICKNESS * np.asarray(self.tag_normal)
        return tag2world[:3, 3] - rotation_z(yaw) @ face, yaw

    def aabb(self, position: np.ndarray, yaw: float) -> tuple[np.ndarray, np.ndarray]:
        w, d, h = self.size
        if self.shape in _ROUND_SHAPES:
            return cylinder_aabb(position, max(w, d), h)
        return box_aabb(position, yaw, w, d, h)


@dataclass(frozen=True, kw_only=True)
class Sensor:
    """A camera as the ontology describes it: IRI, the algorithm it runs, its range (m)."""

    iri: str
    algorithm: str
    min_range: float
    max_range: float

    def __post_init__(self) -> None:
        if not 0 <= self.min_range < self.max_range:
            raise PerceptionError(f"sensor {self.iri}: expected 0 <= min_range < max_range, "
                                  f"got {self.min_range}, {self.max_range}")

    @classmethod
    def from_graph(cls, graph: Any, iri: str) -> "Sensor":
        """The sensor ``iri`` as an rdflib graph (the ontology) describes it:
        ``pmk:minRange``, ``pmk:maxRange``, ``pmk:usesAlgorithm`` (its own or its process's)."""
        s = URIRef(iri)
        lo, hi = graph.value(s, PMK.minRange), graph.value(s, PMK.maxRange)
        alg = graph.value(s, PMK.usesAlgorithm)
        for process in ([] if alg is not None else graph.objects(s, PMK.runsProcess)):
            alg = graph.value(process, PMK.usesAlgorithm) or alg
        if lo is None or hi is None or alg is None:
            missing = [n for n, v in (("minRange", lo), ("maxRange", hi), ("usesAlgorithm", alg))
                       if v is None]
            raise PerceptionError(f"sensor {iri}: the ontology gives no {', '.join(missing)}")
        return cls(iri=iri, algorithm=str(alg), min_range=float(lo), max_range=float(hi))

    @property
    def source(self) -> dict[str, str]:
        """The ``source`` of a delta built from this sensor's observations (PROTOCOL.md §4)."""
        return {"sensor": self.iri, "algorithm": self.algorithm}


@dataclass(frozen=True, kw_only=True)
class Observation:
    """One individual seen in one frame."""

    iri: str
    class_iri: str
    tag: int
    position: tuple[float, float, float]
    yaw: float
    aabb_min: tuple[float, float, float]
    aabb_max: tuple[float, float, float]
    sensor: str
    algorithm: str
    time_ns: int
    distance: float
    side_px: float


@dataclass(frozen=True)
class Perception:
    """What one frame gave: observations, tag poses (for pictures), and what was rejected."""

    observations: list[Observation]
    poses: list[TagPose]
    rejected: list[Rejection]


def observe(frame: Frame, detector: TagDetector, objects: Iterable[TaggedObject],
            sensor: Sensor) -> Perception:
    """Observations of every catalogued tag in ``frame`` that is in ``sensor``'s range.

    ``sensor`` is the ontology's description of the camera that took ``frame``; its IRI is
    what ``pmk:perceivedBy`` names.
    """
    by_tag = _by_tag(objects)
    poses, rejected = detector.poses(frame, {t: o.tag_size for t, o in by_tag.items()},
                                     mounts={t: o.mount for t, o in by_tag.items()})
    seen, kept = [], []
    for tp in poses:
        obj = by_tag[tp.detection.tag_id]
        if not sensor.min_range <= tp.distance <= sensor.max_range:
            rejected.append(Rejection(obj.tag, f"out of range: {tp.distance:.2f} m (range "
                                               f"{sensor.min_range:g}-{sensor.max_range:g} m)"))
            continue
        position, yaw = obj.object2world(tp.tag2world)
        lo, hi = obj.aabb(position, yaw)
        kept.append(tp)
        seen.append(Observation(
            iri=obj.iri, class_iri=obj.class_iri, tag=obj.tag, position=_r3(position),
            yaw=_r(yaw, ROUND_RAD), aabb_min=_r3(lo), aabb_max=_r3(hi), sensor=sensor.iri,
            algorithm=sensor.algorithm, time_ns=frame.time_ns, distance=tp.distance,
            side_px=tp.detection.side_px))
    return Perception(seen, kept, rejected)


def observation_triples(obs: Observation) -> list[tuple[URIRef, URIRef, Literal | URIRef]]:
    """The facts an observation asserts (docs/vocabulary.md), as rdflib terms."""
    s = URIRef(obs.iri)
    values = (*obs.position, obs.yaw, *obs.aabb_min, *obs.aabb_max)
    return ([(s, RDF.type, URIRef(obs.class_iri)), (s, PMK.tagId, Literal(obs.tag))]
            + [(s, p, Literal(float(v))) for p, v in zip(POSE_PREDICATES, values)]
            + [(s, PMK.perceivedBy, URIRef(obs.sensor)),
               (s, PMK.lastSeenNs, Literal(int(obs.time_ns)))])


def _by_tag(objects: Iterable[TaggedObject]) -> Mapping[int, TaggedObject]:
    by_tag: dict[int, TaggedObject] = {}
    for o in objects:
        if not isinstance(o, TaggedObject):
            raise PerceptionError(f"expected TaggedObject entries, got {type(o).__name__}")
        if o.tag in by_tag:
            raise PerceptionError(f"tag {o.tag} names both {by_tag[o.tag].iri} and {o.iri}")
        by_tag[o.tag] = o
    return by_tag


def _r(v: float, step: float) -> float:
    out = round(round(v / step) * step, 6)
    return 0.0 if out == 0 else out  # no -0.0 literals


def _r3(v: np.ndarray) -> tuple[float, float, float]:
    return tuple(_r(float(x), ROUND_M) for x in v)  # type: ignore[return-value]


def yaw_difference(a: float, b: float) -> float:
    """The smallest angle between two headings, radians.

    >>> round(yaw_difference(3.1, -3.1), 6)
    0.083185
    """
    d = (a - b) % (2 * math.pi)
    return min(d, 2 * math.pi - d)

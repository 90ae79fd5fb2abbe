"""Successive observations → the add/remove lists of a delta.

An object that leaves the view keeps everything last asserted about it (a missed frame is not
evidence that it is gone); an object that moved beyond a threshold has its pose replaced (old
values removed, new added); a still object only has ``pmk:lastSeenNs`` refreshed, at most every
``refresh_ns``. Thresholds are against the last *asserted* pose, so slow drift is caught too.

Views are fused by their distance: a camera's view from farther away than the one asserted,
differing from it by less than that view's own error (``noise_per_m`` of its distance, turns
under ``noise_turn_rad``), is the same pose seen worse, and does not replace it (the fixed
camera at 1 m is up to 7.6 mm off in depth; its next frame had put a glass the wrist camera
had just seen on the box's floor 8 mm higher again, on nothing: generated serve-wine seed 19).

>>> from pmk_net.perception.observe import Observation
>>> o = Observation(iri="urn:x:a", class_iri="urn:x:A", tag=1, position=(0.0, 0.0, 0.0),
...                 yaw=0.0, aabb_min=(0.0, 0.0, 0.0), aabb_max=(0.1, 0.1, 0.1),
...                 sensor="urn:x:cam", algorithm="urn:x:alg", time_ns=1, distance=1.0,
...                 side_px=30.0)
>>> t = Tracker()
>>> len(t.update([o]).add), t.update([o]).empty
(14, True)

An object in a robot's hand is seen by proprioception: :func:`carried` moves its last box to
where the hand puts it, and the same tracker turns that into the delta (so a later camera view
replaces it like any other):

>>> held = carried(o, (0.5, 0.0, 0.2), sensor="urn:x:gripper", time_ns=2)
>>> held.aabb_max, held.sensor, held.distance
((0.6, 0.1, 0.3), 'urn:x:gripper', 0.0)
>>> from pmk_net.vocab import short
>>> sorted(short(p) for _, p, _ in t.update([held]).add)
['aabbMaxX', 'aabbMaxZ', 'aabbMinX', 'aabbMinZ', 'lastSeenNs', 'perceivedBy', 'positionX', 'positionZ']
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Iterable

from rdflib import URIRef

from pmk_net.errors import PerceptionError
from pmk_net.perception.observe import Observation, observation_triples, yaw_difference

__all__ = ["Tracker", "TrackUpdate", "carried"]

Triple = tuple[URIRef, URIRef, object]


@dataclass
class TrackUpdate:
    """What to put in one delta: ``remove`` first, then ``add``; ``source`` for the delta."""

    add: list[Triple] = field(default_factory=list)
    remove: list[Triple] = field(default_factory=list)
    sensors: set[str] = field(default_factory=set)
    algorithms: set[str] = field(default_factory=set)

    @property
    def empty(self) -> bool:
        return not self.add and not self.remove

    @property
    def source(self) -> dict[str, str]:
        out: dict[str, str] = {}
        if len(self.sensors) == 1:
            out["sensor"] = next(iter(self.sensors))
        if len(self.algorithms) == 1:
            out["algorithm"] = next(iter(self.algorithms))
        if len(self.sensors) > 1:
            out["note"] = "sensors: " + ", ".join(sorted(self.sensors))
        return out


class Tracker:
    """The facts one agent has asserted from perception, and how each new frame changes them."""

    def __init__(self, *, min_move_m: float = 0.003, min_turn_rad: float = math.radians(2.0),
                 refresh_ns: int = 1_000_000_000, noise_per_m: float = 0.01,
                 noise_turn_rad: float = math.radians(5.0)) -> None:
        if min(min_move_m, min_turn_rad, refresh_ns, noise_per_m, noise_turn_rad) < 0:
            raise PerceptionError(f"tracker: expected non-negative thresholds, got "
                                  f"{min_move_m}, {min_turn_rad}, {refresh_ns}, {noise_per_m}, "
                                  f"{noise_turn_rad}")
        self.min_move_m, self.min_turn_rad, self.refresh_ns = min_move_m, min_turn_rad, refresh_ns
        self.noise_per_m, self.noise_turn_rad = noise_per_m, noise_turn_rad
        self._asserted: dict[str, Observation] = {}
        self._facts: dict[str, list[Triple]] = {}

    def known(self) -> dict[str, Observation]:
        """The last asserted observation of every individual seen so far."""
        return dict(self._asserted)

    def facts(self) -> set[Triple]:
        """Every triple currently asserted (what the agent's graph holds from perception)."""
        return {t for ts in self._facts.values() for t in ts}

    def update(self, observations: Iterable[Observation]) -> TrackUpdate:
        """The change that brings the asserted facts up to these observations."""
        out = TrackUpdate()
        for obs in _nearest_each(observations).values():
            before = self._asserted.get(obs.iri)
            if before is None or self._moved(before, obs) or before.class_iri != obs.class_iri:
                self._set(obs, out)
            elif (obs.sensor != before.sensor
                  or obs.time_ns - before.time_ns >= self.refresh_ns):
                # still: keep the asserted pose, say only who saw it and when
                self._set(replace(before, sensor=obs.sensor, algorithm=obs.algorithm,
                                  time_ns=obs.time_ns), out)
        return out

    def _moved(self, a: Observation, b: Observation) -> bool:
        d, turn = math.dist(a.position, b.position), yaw_difference(a.yaw, b.yaw)
        if 0 < a.distance < b.distance and d <= self.noise_per_m * b.distance \
                and turn <= self.noise_turn_rad:
            return False  # a farther camera's view of the pose a nearer one asserted
        return d > self.min_move_m or turn > self.min_turn_rad

    def _set(self, obs: Observation, out: TrackUpdate) -> None:
        new = observation_triples(obs)
        old = self._facts.get(obs.iri, [])
        out.remove.extend(t for t in old if t not in new)
        out.add.extend(t for t in new if t not in old)
        self._asserted[obs.iri] = obs
        self._facts[obs.iri] = new
        out.sensors.add(obs.sensor)
        out.algorithms.add(obs.algorithm)


def carried(last: Observation, position: tuple[float, float, float], *, sensor: str,
            time_ns: int) -> Observation:
    """``last`` moved, box and all, so that its reference point is at ``position``: where a
    gripper (``sensor``) holding it puts it. Held upright: the box keeps its extents and yaw."""
    if len(position) != 3 or not all(math.isfinite(float(v)) for v in position):
        raise PerceptionError(f"carried: expected a finite (x, y, z), got {position!r}")
    d = [float(p) - q for p, q in zip(position, last.position)]
    return replace(last, position=tuple(float(v) for v in position),
                   aabb_min=tuple(round(v + e, 6) for v, e in zip(last.aabb_min, d)),
                   aabb_max=tuple(round(v + e, 6) for v, e in zip(last.aabb_max, d)),
                   sensor=sensor, algorithm=sensor, time_ns=int(time_ns), distance=0.0,
                   side_px=0.0)


def _nearest_each(observations: Iterable[Observation]) -> dict[str, Observation]:
    """One observation per individual: the closest view wins (the most accurate pose)."""
    best: dict[str, Observation] = {}
    for obs in observations:
        if not isinstance(obs, Observation):
            raise PerceptionError(f"expected Observation, got {type(obs).__name__}")
        cur = best.get(obs.iri)
        if cur is None or obs.distance < cur.distance:
            best[obs.iri] = obs
    return best

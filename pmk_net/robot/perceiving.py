"""A robot's eyes: frames from the world, tags to observations, observations to its own deltas.

What an agent may know before looking is the scene's catalogue (tag id → individual and class)
and the class sizes in the ontology; every pose comes from an image. Each frame also says where
its camera was (a fixed camera's calibration, a moving one's forward kinematics): asserted as
the camera's ``pmk:eyeX/Y/Z``, ``pmk:viewX/Y/Z`` and ``pmk:imageRightX/Y/Z``, so that PMK's
``perception`` predicate can answer which camera covers what now.
"""

from __future__ import annotations

import dataclasses
import logging
from typing import Any, Callable, Protocol

from rdflib import Graph, Literal, URIRef

from pmk_net.geometry import Frame
from pmk_net.robot.knowing import own_values
from pmk_net.perception import Observation, Perception, Sensor, TagDetector, TaggedObject, Tracker, observe
from pmk_net.vocab import PMK, short
from pmk_net.wire.actions import Action, ActionResult

__all__ = ["WorldLink", "Knowledge", "Eyes"]

log = logging.getLogger(__name__)


class WorldLink(Protocol):
    """The simulated world as an agent reaches it (``SimClient`` or an in-process ``World``)."""

    def frame(self, camera: str) -> Any: ...
    def act(self, robot: str, action: Action) -> ActionResult: ...


class Knowledge(Protocol):
    """The agent's replica (``pmk_net.agent.runtime.Agent``)."""

    def assert_facts(self, add=(), remove=(), source=None) -> Any: ...
    def ask(self, predicate: str, args: dict | None = None) -> Any: ...


class Eyes:
    """The cameras one agent uses: ``cameras`` maps a world camera id to its sensor IRI, whose
    range and algorithm the ontology gives (:meth:`Sensor.from_graph`)."""

    def __init__(self, world: WorldLink, knowledge: Knowledge, ontology: Graph,
                 objects: list[TaggedObject], cameras: dict[str, str]) -> None:
        self.world, self.knowledge = world, knowledge
        self.objects = objects
        self.cameras = dict(cameras)
        self.sensors = {cam: Sensor.from_graph(ontology, iri) for cam, iri in cameras.items()}
        self.detector = TagDetector()
        self.tracker = Tracker()
        self.frames = 0
        self.camera_facts: dict[str, list] = {}
        #: each camera's own image size, as the ontology gives it (pmk:imageWidth/Height)
        self.sizes: dict[str, tuple[int, int]] = {}
        for cam, iri in cameras.items():
            w, h = (ontology.value(URIRef(iri), p) for p in (PMK.imageWidth, PMK.imageHeight))
            if w is not None and h is not None:
                self.sizes[cam] = (int(w), int(h))
        #: called with (frame, perception) after each look, e.g. to show it (robot/showing.py)
        self.on_frame: Callable[[Frame, Perception], None] | None = None

    def look(self, camera: str, scale: int = 1) -> dict[str, Observation]:
        """One frame of ``camera``: what it saw, asserted as this agent's facts. ``scale`` > 1
        asks for a frame that many times the camera's own size (a search look: small, far or
        oblique tags are found at twice the pixels)."""
        sensor = self.sensors[camera]
        size = self.sizes.get(camera)
        raw = (self.world.frame(camera, width=size[0] * scale, height=size[1] * scale)
               if scale > 1 and size else self.world.frame(camera))
        frame = dataclasses.replace(raw, camera=sensor.iri)
        self.frames += 1
        seen = observe(frame, self.detector, self.objects, sensor)
        self.assert_camera(sensor.iri, frame.camera2world)
        self.assert_observations(seen.observations)
        if self.on_frame is not None:
            self.on_frame(frame, seen)
        log.info("%s saw %s", camera, ", ".join(f"{short(o.iri)} {tuple(round(v, 3) for v in o.position)}"
                                              for o in seen.observations))
        return {o.iri: o for o in seen.observations}

    def assert_observations(self, observations: list[Observation]) -> None:
        """Through the tracker to this agent's facts: a camera's views or a hand's sense."""
        update = self.tracker.update(observations)
        if not update.empty:
            self.knowledge.assert_facts(add=update.add, remove=update.remove,
                                        source=_source(update.source))

    def assert_camera(self, sensor: str, camera2world: Any) -> None:
        """Where ``sensor`` took its last frame, replacing what was asserted before."""
        s = URIRef(sensor)
        values = [*camera2world[:3, 3], *camera2world[:3, 2], *camera2world[:3, 0]]
        props = [PMK.eyeX, PMK.eyeY, PMK.eyeZ, PMK.viewX, PMK.viewY, PMK.viewZ,
                 PMK.imageRightX, PMK.imageRightY, PMK.imageRightZ]
        new = [(s, p, Literal(round(float(v), 4) + 0.0)) for p, v in zip(props, values)]
        if sensor not in self.camera_facts:  # what a life before a restart asserted
            self.camera_facts[sensor] = [(s, p, o) for p in props
                                         for o in own_values(self.knowledge, p).get(sensor, [])]
        old = self.camera_facts[sensor]
        add, remove = [t for t in new if t not in old], [t for t in old if t not in new]
        if add or remove:
            self.knowledge.assert_facts(add=add, remove=remove)
        self.camera_facts[sensor] = new

    def covering(self, args: dict) -> list[dict]:
        """PMK's answer to which of the sensors covers ``args`` (artifact= or region=) now."""
        return list(self.knowledge.ask("perception", args).answers)

    def look_all(self, cameras: list[str] | None = None) -> dict[str, Observation]:
        out: dict[str, Observation] = {}
        for cam in cameras or list(self.cameras):
            for iri, obs in self.look(cam).items():
                if iri not in out or obs.distance < out[iri].distance:
                    out[iri] = obs
        return out


def _source(src: dict[str, str]) -> Any:
    from pmk_net.wire import Source
    return Source(**src) if src else None

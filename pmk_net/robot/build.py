"""Assemble one robot's mission from its configuration, the world's catalogue and the ontology."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from rdflib import Graph, Literal, URIRef

from pmk_net.robot.execution import Body, Executor
from pmk_net.robot.knowing import robot_facts
from pmk_net.robot.mission import Mission
from pmk_net.robot.perceiving import Eyes
from pmk_net.robot.showing import FrameShow
from pmk_net.perception import TaggedObject
from pmk_net.planning.tasks import load_task
from pmk_net.vocab import IOC, PMK, RDF, individual
from pmk_net.wire.world import Catalogue

__all__ = ["RobotConfig", "build_mission", "tagged_objects"]


@dataclass(frozen=True, kw_only=True)
class RobotConfig:
    """What is particular to a robot: its id and class, cameras (world id -> sensor IRI), which
    of them are fixed, the one it points, its arms (arm IRI -> the world's arm name)."""

    robot: str
    cls: str
    cameras: dict[str, str]
    fixed_cameras: tuple[str, ...] = ()
    look_camera: str | None = None
    arms: dict[str, str | None] = field(default_factory=dict)
    clearance: float = 0.35
    side_offset: float = 0.0


def tagged_objects(catalogue: Catalogue) -> list[TaggedObject]:
    """What perception needs of the catalogue: tag ids, individuals, classes and sizes."""
    return [TaggedObject.of(o) for o in catalogue.objects]


def _reach(onto: Graph, arms: dict[str, str | None]) -> tuple[float, float]:
    for arm in arms:
        for region in onto.objects(URIRef(arm), PMK.hasWorkspaceRegion):
            lo, hi = onto.value(region, PMK.minX), onto.value(region, PMK.maxX)
            if lo is not None and hi is not None:
                return float(lo), float(hi)
    return 0.3, 0.8


def build_mission(cfg: RobotConfig, *, catalogue: Catalogue, world_link: Any, knowledge: Any,
                  ontology: Graph, task: str, say: Callable[[str], None],
                  fault: Callable | None = None, max_replans: int = 2,
                  frames: Any = None) -> Mission:
    """``frames``, when given, is a frames publisher (``wanted()``, ``put(bytes)``,
    pmk_net.transport.frames): every perceived frame is shown on it (robot/showing.py)."""
    me = catalogue.robot(cfg.robot)
    mine = robot_facts(catalogue.world, cfg.robot, cfg.cls, me.position, me.yaw)
    the_task = load_task(ontology, task)
    if the_task.scope({str(IOC[cfg.cls])}).served:
        # where the customer waits is what the serving robot is told, like its own pose
        c = URIRef(individual(catalogue.world, "customer"))
        mine += [(c, RDF.type, IOC.Customer)] + [
            (c, p, Literal(float(v))) for p, v in
            zip((PMK.positionX, PMK.positionY, PMK.positionZ), catalogue.customer)]
    knowledge.assert_facts(add=mine)
    grippers = {a: str(g) for a in cfg.arms if (g := ontology.value(URIRef(a), PMK.hasGripper))}
    body = Body(robot=cfg.robot, arm_names=dict(cfg.arms), grippers=grippers,
                look_camera=cfg.look_camera, fixed_cameras=cfg.fixed_cameras,
                reach=_reach(ontology, cfg.arms), clearance=cfg.clearance,
                side_offset=cfg.side_offset, base=[me.position[0], me.position[1], me.yaw],
                base_z=me.position[2])
    look_sensor = cfg.cameras.get(cfg.look_camera or "")
    mount = ontology.value(URIRef(look_sensor), PMK.mountedOn) if look_sensor else None
    body.look_arm = str(mount) if mount is not None and str(mount) in cfg.arms else None
    eyes = Eyes(world_link, knowledge, ontology, tagged_objects(catalogue), cfg.cameras)
    if frames is not None:
        eyes.on_frame = FrameShow(frames, cfg.robot, eyes.objects, {cfg.cameras[c] for c in cfg.fixed_cameras})
    ex = Executor(world_link, knowledge, eyes, body, say, fault=fault)
    ex.pose_facts = [t for t in mine if t[0] == URIRef(individual(catalogue.world, cfg.robot))]
    return Mission(world=catalogue.world, robot=cfg.robot, robot_class=cfg.cls,
                   task=the_task, knowledge=knowledge, ontology=ontology,
                   executor=ex, say=say, max_replans=max_replans)


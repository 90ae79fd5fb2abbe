"""One robot's executor: its senses (the cameras, looking, proprioception of what the hands
hold), its arms (rest, recover, the tool points it last saw) and its base (odometry), for the
plan steps that :mod:`pmk_net.robot.steps` carries out and checks by perception.

:class:`StepFailed` lives there and is re-exported here.
"""

from __future__ import annotations

import logging
import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

from rdflib import Literal, URIRef

from pmk_net.robot import looking, moves, stating, steps
from pmk_net.robot.knowing import all_poses, pose_of
from pmk_net.robot.perceiving import Eyes, WorldLink
from pmk_net.robot.steps import StepFailed
from pmk_net.errors import PmkError
from pmk_net.perception import Observation
from pmk_net.perception.track import carried
from pmk_net.planning.model import Step
from pmk_net.planning.situation import Survey
from pmk_net.vocab import PMK, individual, short
from pmk_net.wire import actions as act

__all__ = ["StepFailed", "Executor", "Body"]

log = logging.getLogger(__name__)


@dataclass
class Body:
    """What is particular to one robot: its world id, arm names, look camera, base geometry."""

    robot: str
    arm_names: dict[str, str | None]
    grippers: dict[str, str]
    look_camera: str | None = None
    fixed_cameras: tuple[str, ...] = ()
    reach: tuple[float, float] = (0.3, 0.8)
    clearance: float = 0.35
    side_offset: float = 0.0
    base: list[float] = field(default_factory=lambda: [0.0, 0.0, 0.0])
    base_z: float = 0.0
    look_arm: str | None = None


class Executor:
    """Executes steps for one robot; ``say`` prints progress lines."""

    def __init__(self, world: WorldLink, knowledge: Any, eyes: Eyes, body: Body,
                 say: Callable[[str], None], *,
                 fault: Callable[[Step, act.Action], act.Action] | None = None) -> None:
        self.world, self.k, self.eyes, self.body, self.say = world, knowledge, eyes, body, say
        self.fault = fault or (lambda step, action: action)
        self.grasps: dict[str, tuple[dict, str]] = {}   # artifact -> (part, approach)
        self.held: dict[str, str] = {}                  # arm IRI -> artifact
        self.in_hand: dict[str, list[float]] = {}       # arm IRI -> held object's point, hand frame
        self.last_tcp: dict[str, list] = {}             # arm IRI -> its tool point, as it last said
        self.pose_facts: list = []                       # the robot's own pose triples
        state = world.robot_state(body.robot)
        #: where each arm's tool rests at the start, out of the way (its own proprioception)
        self.rest = {name: a.get("tcp_position") for name, a in (state.get("arms") or {}).items()}
        self.world_name = eyes.objects[0].iri.split("/world/")[1].split("/")[0] if eyes.objects else ""
        self.stations: dict[str, tuple[float, float, float]] = {}
        self.furniture: list = []   # boxes seen when the stations were chosen: drives go round
        self.looked: list[str] = []                      # where it looked, for the transcript

    # --- perception ------------------------------------------------------------------------
    def see(self, where: tuple[float, float, float] | None = None, want: str | None = None) -> dict:
        """The fixed cameras, and the look camera at ``where`` unless they saw ``want``."""
        return looking.see(self, where, want)

    def home(self, step: Step, tcp: list | None = None) -> None:
        """Take the free arm out of the cameras' view without sweeping the table: up, then
        over to above where it rested at the start, keeping the hand's orientation (the
        world's free moves, and its joint-space "home", avoid no obstacle)."""
        if step.arm in self.held:
            return
        self.stow(step.arm or "")

    def stow(self, arm: str) -> None:
        """:meth:`home` for ``arm`` (an arm IRI); a held object stays where it is."""
        name = self.body.arm_names.get(arm)
        if name is None or arm in self.held:
            return
        state = self.arm_state(name)
        here, rot = state.get("tcp_position"), state.get("tcp_rotation")
        rest = self.rest.get(name)
        if not here or not rot or state.get("holding"):
            return
        if not rest:
            self.recover(name)
            return
        if math.dist(here, rest) < 0.02:
            return
        res = None
        for move in moves.to_rest(name, here, rest, rot):
            res = self.world.act(self.body.robot, move)
            if not res.ok:  # on to the next: an arm left low over what it placed
                log.info("rest waypoint %s: %s", list(move.position), res.reason)  # sweeps it when it looks
        if res is not None and not res.ok:
            self.home_checked(name)

    def home_checked(self, name: str | None) -> bool:
        """The arm home by a way the world checks clear, or it stays where it is: for an arm that
        no straight line takes to its rest (left over what it set down it hides it from every
        camera: generated serve-coffee seed 15). Whether it went."""
        res = self.world.act(self.body.robot, act.Home(arm=name, checked=True))
        log.info("the %s arm %s", name, "went home by a way checked clear" if res.ok else f"stays: {res.reason}")
        return res.ok

    def recover(self, name: str | None, lift: bool = True) -> None:
        """After a restart, where an arm rested at the start is not known: raise the tool
        when ``lift`` (an action the dead agent asked for may have left it low over a table),
        then the world's joint-space home, and rest there from now on, as at a first start."""
        state = self.arm_state(name)
        here, rot = state.get("tcp_position"), state.get("tcp_rotation")
        if here and rot and lift:  # up, drawn back over the base: home then sweeps nothing
            for move in (moves.raised(name, here, rot), moves.retracted(name, here, self.body.base, rot)):
                self.world.act(self.body.robot, move)
        res = self.world.act(self.body.robot, act.Home(arm=name or None))
        log.info("home %s: %s", name, res.reason or "ok")
        self.rest[name or "arm"] = self.arm_state(name).get("tcp_position")

    def low_over_a_table(self, arm: str, above: float = 0.15) -> bool:
        """Whether the arm's tool is less than ``above`` m over a perceived surface under it:
        left there by an action that ended after its agent died (push, place, look)."""
        tcp = self.hand(arm).get("tcp_position")
        if not tcp:
            return False
        return any(p.lo[0] <= tcp[0] <= p.hi[0] and p.lo[1] <= tcp[1] <= p.hi[1]
                   and tcp[2] - p.hi[2] < above for p in all_poses(self.k).values())

    # --- what the hands hold: proprioception ------------------------------------------------
    def hand(self, arm: str) -> dict:
        """The arm's own state: tool point, tool rotation, whether its fingers hold something."""
        return self.arm_state(self.body.arm_names.get(arm))

    def arm_state(self, name: str | None) -> dict:
        """:meth:`hand` by the world's arm name (None: the robot's only arm)."""
        return self.world.robot_state(self.body.robot)["arms"].get(name or "arm") or {}

    def grip(self, arm: str, at) -> None:
        """Remember where the held object's reference point ``at`` (world) sits in the hand."""
        state = self.hand(arm)
        tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
        if tcp and rot:
            d = [float(a) - float(t) for a, t in zip(at, tcp)]
            self.in_hand[arm] = [sum(rot[r][c] * d[r] for r in range(3)) for c in range(3)]

    def feel(self) -> None:
        """Assert where each held object is as its hand implies (an observation by
        proprioception, through the same tracker as the cameras' views): the merged view then
        no longer shows a held object where a camera last saw it."""
        seen = []
        for arm, o in self.held.items():
            state, off, last = self.hand(arm), self.in_hand.get(arm), self.last_seen(o)
            tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
            if off is None or last is None or not tcp or not rot or not state.get("holding"):
                continue
            p = tuple(round(tcp[r] + sum(rot[r][c] * off[c] for c in range(3)), 3) for r in range(3))
            seen.append(carried(last, p, sensor=self.body.grippers.get(arm, arm), time_ns=time.time_ns()))
        if seen:
            self.eyes.assert_observations(seen)

    def last_seen(self, o: str) -> Observation | None:
        """What this agent last asserted of ``o``, or (after a restart) the merged view's pose."""
        known = self.eyes.tracker.known().get(o)
        if known is not None:
            return known
        entry = next((t for t in self.eyes.objects if t.iri == o), None)
        try:
            pose = pose_of(self.k, o)
        except PmkError:
            return None
        if entry is None:
            return None
        return Observation(iri=o, class_iri=entry.class_iri, tag=entry.tag, position=pose.position,
                           yaw=pose.yaw, aabb_min=pose.lo, aabb_max=pose.hi, sensor="", algorithm="",
                           time_ns=0, distance=0.0, side_px=0.0)

    def after_last_action(self) -> None:
        """Wait until the world has finished any action asked for before this agent started (a
        dead agent's last one runs on): a frame is served after it, while a robot's state is
        answered at once, as the last finished action left it."""
        camera = next(iter(self.eyes.cameras), None)
        for attempt in range(3):  # a frame waits at most 20 s; an action may take longer
            if camera is None:
                return
            try:
                self.world.frame(camera)
                return
            except PmkError as exc:
                log.info("waiting for the world's last action (%d): %s", attempt + 1, exc)
        self.world.frame(camera)

    def sync_base(self) -> None:
        """Where the base stands now (odometry): after a restart it may not be where it started."""
        state = self.world.robot_state(self.body.robot)
        pos, yaw = state.get("base_position"), state.get("base_yaw")
        if pos is None or yaw is None:
            return
        if math.dist(pos[:2], self.body.base[:2]) > 0.01 or abs(float(yaw) - self.body.base[2]) > 0.01:
            self.body.base = [float(pos[0]), float(pos[1]), float(yaw)]
            self.moved_base()

    def look_at(self, where) -> dict:
        return self.see(where)

    def find(self, o: str, near, region: str | None = None) -> dict:
        """Look until ``o`` is seen (``pmk_net.robot.looking.find``)."""
        last = self.last_seen(o)
        height = last.aabb_max[2] - last.aabb_min[2] if last is not None else 0.0
        return looking.find(self, lambda seen: o in seen, near=tuple(near), what=short(o),
                            region=region, height=height)

    # --- one step ---------------------------------------------------------------------------
    def run(self, step: Step, sv: Survey) -> str:
        """Carry out ``step``; the perceived outcome, or :class:`StepFailed`."""
        try:
            return stating.run(self, step, sv)  # its ``_<action>``, stated as facts
        finally:
            try:
                self.feel()
            except PmkError as exc:  # the step's own outcome, or its StepFailed, is what counts
                log.warning("after %s: the held objects' poses were not asserted: %s", step.pddl, exc)

    def perform(self, step: Step, action: act.Action) -> act.ActionResult:
        """Ask the world for ``action`` on behalf of ``step`` (the fault hook sees it first)."""
        action = self.fault(step, action)
        res = self.world.act(self.body.robot, action)
        if res.tcp_position and step.arm:
            self.last_tcp[step.arm] = list(res.tcp_position)
        log.info("%s -> %s", action.to_dict(), {"ok": res.ok, "reason": res.reason})
        return res

    def arm_name(self, step: Step) -> str | None:
        return self.body.arm_names.get(step.arm or "")

    # --- the steps (pmk_net.robot.steps), by the names stating.run calls ----------------------
    def _pick(self, step: Step, sv: Survey) -> str:
        return steps.pick(self, step, sv)

    def _place(self, step: Step, sv: Survey) -> str:
        return steps.place(self, step, sv)

    def _push(self, step: Step, sv: Survey) -> str:
        return steps.push(self, step, sv)

    def _navigate(self, step: Step, sv: Survey) -> str:
        return steps.navigate(self, step, sv)

    def _serve(self, step: Step, sv: Survey) -> str:
        return steps.serve(self, step, sv)

    # --- the mobile base ----------------------------------------------------------------------
    def moved_base(self) -> None:
        """Replace the robot's own pose facts by where its base now stands (odometry)."""
        old = [t for t in self.pose_facts if t[1] in (PMK.positionX, PMK.positionY, PMK.yaw)]
        s = URIRef(individual(self.world_name, self.body.robot))
        new = [(s, PMK.positionX, Literal(float(self.body.base[0]))),
               (s, PMK.positionY, Literal(float(self.body.base[1]))),
               (s, PMK.yaw, Literal(float(self.body.base[2])))]
        self.k.assert_facts(add=new, remove=old)
        self.pose_facts = [t for t in self.pose_facts if t not in old] + new

    def located_at(self, o: str, place: str) -> None:
        self.k.assert_facts(add=[(URIRef(o), PMK.locatedAt, URIRef(place))])

    def set_literal(self, s: str, p: URIRef, value: object) -> None:
        self.k.assert_facts(add=[(URIRef(s), p, Literal(value))])

"""Carry out plan steps in the world and check each one by perception, never by the world's word.

After every action the robot looks again and asserts what it saw; the step counts as done only
when the new facts show the expected change (lifted, standing in the region, out of the
region, at the customer). Otherwise it is a :class:`StepFailed`, which the robot's loop turns
into a replan or a clear stop.
"""

from __future__ import annotations

import itertools
import logging
import math
import time
from dataclasses import dataclass, field, replace
from typing import Any, Callable

from rdflib import Literal, URIRef

from pmk_net.robot import grasping, looking, moves, stating
from pmk_net.robot.knowing import all_poses, pose_of
from pmk_net.robot.perceiving import Eyes, WorldLink
from pmk_net.errors import PmkError
from pmk_net.perception import Observation
from pmk_net.perception.track import carried
from pmk_net.planning import execute as ex
from pmk_net.planning.model import Step
from pmk_net.planning.situation import Survey
from pmk_net.vocab import PMK, individual, short
from pmk_net.wire import actions as act

__all__ = ["StepFailed", "Executor", "Body"]

log = logging.getLogger(__name__)


class StepFailed(PmkError):
    """A step that did not come true; ``unreached`` (kind, tool point) when the arm found no pose."""
    def __init__(self, step: Step, why: str, unreached: tuple[str, tuple] | None = None) -> None:
        self.step, self.why, self.unreached = step, why, unreached
        super().__init__(f"{step.pddl}: {why}")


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
        for move in moves.to_rest(name, here, rest, rot):
            res = self.world.act(self.body.robot, move)
            if not res.ok:  # on to the next: an arm left low over what it placed
                log.info("rest waypoint %s: %s", list(move.position), res.reason)  # sweeps it when it looks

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
            self._moved_base()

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

    def _arm(self, step: Step) -> str | None:
        return self.body.arm_names.get(step.arm or "")

    def _pick(self, step: Step, sv: Survey) -> str:
        o = step.artifact or ""
        before = pose_of(self.k, o)
        part = ex.grasp_part(sv.constraints.get(o, {}), step.approach or "lateral")
        action = ex.grasp_action(self._arm(step), before, part, step.approach or "lateral")
        res, action = grasping.take(self, step, action, before, part, step.approach or "lateral")
        seen = self.see()
        obs = seen.get(o)
        if not res.ok:  # the robot's own sense of touch already says no
            raise StepFailed(step, f"the grasp failed: {res.reason}"
                                   + (f"; perception sees {short(o)} at z {obs.position[2]:.3f} m" if obs else
                                      f"; perception no longer sees {short(o)}"),
                             unreached=(action.mode, action.position) if ex.NO_POSE[0] in res.reason else None)
        if obs is not None and obs.position[2] < before.position[2] + 0.03:
            raise StepFailed(step, f"perception still sees {short(o)} at z {obs.position[2]:.3f} m "
                                   f"(before {before.position[2]:.3f} m): it was not lifted"
                                   + (f" (the arm reported: {res.reason})" if res.reason else ""))
        self.grasps[o] = (part, step.approach or "lateral")
        self.held[step.arm or ""] = o
        lifted = (before.position[0], before.position[1], before.position[2] + action.lift)
        self.grip(step.arm or "", obs.position if obs is not None else lifted)
        self._holds(step, o)
        return (f"{short(o)} lifted by the {short(step.arm)}" if obs is not None else
                f"{short(o)} no longer seen where it stood: held by the {short(step.arm)}")

    def carry(self, step: Step, to: list) -> None:
        """Lift the held object clear and travel high, the hand as it is, before the place
        descends: the world's free moves avoid no obstacle."""
        name = self._arm(step)
        state = self.arm_state(name)
        tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
        if not tcp or not rot:
            return
        for up, over in moves.carries(name, tcp, to, rot):
            if not self.world.act(self.body.robot, up).ok:
                continue
            res = self.world.act(self.body.robot, over)
            if res.ok:
                return
            log.info("carry at %.2f m: %s", over.position[2], res.reason)

    def _place(self, step: Step, sv: Survey) -> str:
        o, loc = step.artifact or "", step.location or ""
        if (centre := sv.centres.get(loc)) is None:
            raise StepFailed(step, f"no centre known for {short(loc)}")
        part, approach = self.grasps.get(o) or (ex.grasp_part(sv.constraints.get(o, {}), "lateral"), "lateral")
        action = ex.place_action(self._arm(step), centre, centre[2], part, approach)
        self.carry(step, list(action.position))
        self.feel()  # where it goes down: what a restart looks at if this agent dies now
        res = self.perform(step, action)
        if not res.ok and ex.NO_POSE[1] in res.reason:  # still held: PMK said the arm reaches there
            raise StepFailed(step, f"the place failed: {res.reason}",  # as PMK looks a place up (reach.place_way)
                             unreached=("top" if approach == "top" else "place", action.position))
        if not res.ok and "stuck" in res.reason:
            # open wide and let go before the arm moves on, or it drags the object along
            self.world.act(self.body.robot, act.Gripper(arm=self._arm(step), open=True))
        self.held.pop(step.arm or "", None)
        self._holds(step, None)
        self.home(step, res.tcp_position)
        obs = self.find(o, (centre[0], centre[1], centre[2] + looking.AIM_ABOVE), region=loc).get(o)
        if obs is None:
            raise StepFailed(step, f"after placing, no camera sees {short(o)} at {short(loc)}")
        half = sv.halves.get(loc, 0.05)
        dx, dy = obs.position[0] - centre[0], obs.position[1] - centre[1]
        dz = obs.position[2] - centre[2]
        if max(abs(dx), abs(dy)) > half + 0.01 or abs(dz) > 0.025:
            raise StepFailed(step, f"{short(o)} was seen at ({obs.position[0]:.3f}, {obs.position[1]:.3f}, "
                                   f"{obs.position[2]:.3f}), not standing in {short(loc)} at "
                                   f"({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f})")
        return f"{short(o)} stands in {short(loc)} (off by {math.hypot(dx, dy) * 1000:.0f} mm)"

    def _push(self, step: Step, sv: Survey) -> str:
        o, loc = step.artifact or "", step.location or ""
        before = pose_of(self.k, o)
        surface = pose_of(self.k, step.surface or "")
        centre, half = sv.centres[loc], sv.halves.get(loc, 0.05)
        regions = (sv.constraints.get(o, {}).get("manipulation_regions") or [{}])
        height = regions[0].get("height") or (before.hi[2] - before.lo[2]) / 3
        others = [pose_of(self.k, x) for x in sv.neighbours.get(o, [])]
        pushes = ex.push_plans(before, surface, region_centre=centre, region_half=half,
                               height=float(height), others=others, toward=self.body.base[:2])
        # the planned arm first, then any other free arm PMK says reaches the obstacle; the
        # world refuses an unreachable path before anything moves
        arms = [step.arm] + [a for a in sv.grasp_arms.get(o, []) if a != step.arm and a not in self.held]
        res: act.ActionResult | None = None
        for arm in arms:
            for push in pushes:
                res = self.perform(step, ex.push_action(self.body.arm_names.get(arm or ""), push))
                if res.ok or "reach" not in res.reason:
                    break
            if res is None or res.ok or "reach" not in res.reason:
                step = replace(step, arm=arm)
                break
        self.home(step, res.tcp_position if res is not None else None)
        obs = self.see(push.end(before) + (before.position[2],), want=o).get(o)
        if obs is None:
            raise StepFailed(step, f"after the push no camera sees {short(o)}")
        after = ex.Pose(position=obs.position, lo=obs.aabb_min, hi=obs.aabb_max)
        still = (abs(obs.position[0] - centre[0]) < half + before.radius - 0.002
                 and abs(obs.position[1] - centre[1]) < half + before.radius - 0.002)
        if still:
            raise StepFailed(step, f"{short(o)} is still over {short(loc)} at "
                                   f"({obs.position[0]:.3f}, {obs.position[1]:.3f})")
        if after.position[2] < surface.top - 0.02:
            raise StepFailed(step, f"{short(o)} fell off {short(step.surface)}")
        moved = math.dist(before.position[:2], obs.position[:2])
        return f"{short(o)} pushed {moved * 100:.1f} cm by the {short(step.arm)}, clear of {short(loc)}"

    def _holds(self, step: Step, o: str | None) -> None:
        if not (gripper := self.body.grippers.get(step.arm or "")):
            return
        g = URIRef(gripper)
        rows = self.k.ask("sparql", {"query": "SELECT ?o WHERE { <%s> <%s> ?o }" % (g, PMK.holds)}).answers
        self.k.assert_facts(add=[(g, PMK.holds, URIRef(o))] if o else [],
                            remove=[(g, PMK.holds, URIRef(r["o"])) for r in rows if isinstance(r.get("o"), str)])

    # --- the mobile base ----------------------------------------------------------------------
    def _navigate(self, step: Step, sv: Survey) -> str:
        to = step.target or ""
        pose = self.stations.get(to)
        if pose is None:
            raise StepFailed(step, f"no station known for {short(to)}")
        self.tuck()
        # round the furniture it knows of (a straight drive met tables: docs/benchmarks.md)
        legs = ex.route(self.body.base[:2], pose[:2], self.body.clearance, self.furniture)
        for (wx, wy), (nx, ny) in zip(legs, legs[1:]):
            res = self.perform(step, act.Drive(pose=(wx, wy, math.atan2(ny - wy, nx - wx))))
            if not res.ok:
                raise StepFailed(step, f"the base did not get round to ({wx:.2f}, {wy:.2f}): {res.reason}")
            self.body.base = list(res.base or (wx, wy, 0.0))
        res = self.perform(step, act.Drive(pose=pose))
        if not res.ok:
            raise StepFailed(step, f"the base did not get there: {res.reason}")
        self.body.base = list(res.base or pose)
        self._moved_base()
        return f"at {short(to)}: base ({self.body.base[0]:.2f}, {self.body.base[1]:.2f})"

    def tuck(self) -> None:
        """Draw a held object in, close above the base, before driving: turning with the arm
        out over a table would sweep it."""
        for arm, name in self.body.arm_names.items():
            if arm not in self.held:
                continue
            state = self.arm_state(name)
            tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
            if not tcp or not rot:
                continue
            for move in moves.tucks(name, self.body.base, tcp, rot):
                if self.world.act(self.body.robot, move).ok:
                    break

    def _serve(self, step: Step, sv: Survey) -> str:
        """Hold the drink out to the customer where the base now stands, and see it there."""
        o = step.artifact or ""
        name = self._arm(step)
        state = self.arm_state(name)
        tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
        if not tcp or not state.get("holding"):
            raise StepFailed(step, f"the gripper no longer holds {short(o)}")
        obs = None
        for where in itertools.chain([tuple(tcp)], self._presentations(name, rot)):
            obs = self.see(where, want=o).get(o)
            if obs is not None:
                break
        if obs is not None:
            if obs.position[2] < 0.3:
                raise StepFailed(step, f"{short(o)} is on the floor")
            return (f"{short(o)} held out at ({obs.position[0]:.2f}, {obs.position[1]:.2f}, "
                    f"{obs.position[2]:.2f}), seen by the head camera")
        # The tag faces up and the head looks down at the hand from close by: a glass held out
        # at the customer is often seen edge-on or tilted past the detector's plausibility
        # check. The hand's own sense (fingers closed on the object, not on air) still tells.
        now = self.arm_state(name)
        if not now.get("holding"):
            raise StepFailed(step, f"the gripper no longer holds {short(o)}")
        at = now.get("tcp_position") or tcp
        if at[2] < 0.3:
            raise StepFailed(step, f"the hand holding {short(o)} is down at {at[2]:.2f} m")
        return (f"{short(o)} held out at ({at[0]:.2f}, {at[1]:.2f}, {at[2]:.2f}) by the hand's "
                f"contact sense (the head camera did not get a plausible view of its tag)")

    def _presentations(self, name: str | None, rot: list | None):
        """Hold the drink out in front of the base, high enough for the head to see its tag
        (a sagging arm carries it below the head's tilt range); yields where it now is."""
        if not rot:
            return
        for move in moves.presentations(name, self.body.base, rot):
            if self.world.act(self.body.robot, move).ok:
                now = self.arm_state(name)
                if not now.get("holding"):
                    return
                yield tuple(now.get("tcp_position") or move.position)

    def _moved_base(self) -> None:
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

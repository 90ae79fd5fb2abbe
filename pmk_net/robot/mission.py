"""One robot's part of a task: wait for its turn in the shared knowledge, perceive, ask PMK,
plan, execute with checks, replan on a failure, and keep its progress as knowledge.

The same loop serves the YuMi and the TIAGo: which sub-tasks are its own, what it may do and
where it must get the drink come from the task ontology (``pmk:performedBy``…).
"""

from __future__ import annotations

import logging
import math
from dataclasses import dataclass
from typing import Any, Callable

from rdflib import Graph, URIRef

from pmk_net.robot import looking, resume
from pmk_net.robot.execution import Executor, StepFailed
from pmk_net.robot.knowing import all_poses, pose_of, rows, status_facts, task_ended
from pmk_net.robot.report import print_plan, print_transcript, step_line
from pmk_net.errors import MissingFact, NoPlan, PmkError
from pmk_net.planning import execute as ex
from pmk_net.planning.inquiry import Inquiry
from pmk_net.planning.session import Session, instances, prepare
from pmk_net.planning.tasks import Task, attribute
from pmk_net.vocab import IOC, PMK, individual, short

__all__ = ["Mission", "Outcome", "MAX_CORRECTIONS"]

log = logging.getLogger(__name__)

#: replans after a corrected reach, on top of the failures' own (each adds a fact: no loop)
MAX_CORRECTIONS = 4
#: an object whose perceived box reaches this low (m) stands on the floor
FLOOR_Z = 0.05
#: how far beyond an object's sides to look for its support (m)
SUPPORT_MARGIN = 0.10


@dataclass
class Outcome:
    ok: bool
    message: str
    replans: int = 0
    steps: int = 0


def beside(pose: Any, margin: float = SUPPORT_MARGIN) -> list[tuple[float, float, float]]:
    """Where to look for what holds an object besides its centre: the middle of each side of its
    perceived box, ``margin`` beyond it, at its bottom. What it stands on reaches past it, and
    its tag may be there (the mainTable's, behind a box that hid it from the fixed camera)."""
    (x0, y0, z0), (x1, y1, _) = pose.lo, pose.hi
    cx, cy = (x0 + x1) / 2, (y0 + y1) / 2
    return [(cx, y1 + margin, z0), (x1 + margin, cy, z0), (cx, y0 - margin, z0), (x0 - margin, cy, z0)]


class Mission:
    def __init__(self, *, world: str, robot: str, robot_class: str, task: Task, knowledge: Any,
                 ontology: Graph, executor: Executor, say: Callable[[str], None],
                 max_replans: int = 2, wait_turn: Callable[[Callable[[], bool], float], bool] | None = None) -> None:
        self.world, self.robot, self.cls, self.task = world, robot, robot_class, task
        self.k, self.onto, self.x, self.say = knowledge, ontology, executor, say
        self.scope = task.scope({str(IOC[robot_class])})
        self.max_replans = max_replans
        self.status: dict[str, str] = {}
        self.wait_turn = wait_turn
        self.place: str | None = None  # where a mobile base stands now, as a planning place
        self.prefer: str | None = None  # the target the previous robot's goal holds
        self.avoid: list = []  # base poses from which the arm found no pose

    def iri(self) -> str:
        return individual(self.world, self.robot)

    # --- knowledge of progress ---------------------------------------------------------------
    def set_status(self, iri: str, status: str) -> None:
        remove, add = status_facts(self.status, iri, status)
        self.k.assert_facts(add=add, remove=remove)

    def ask(self, predicate: str, args: dict) -> Any:
        return self.k.ask(predicate, args)

    # --- waiting for its turn ----------------------------------------------------------------
    def previous_goal(self) -> str | None:
        """The goal surface class of the sub-task just before this robot's first one."""
        subs = list(self.task.subtasks)
        if not self.scope.subtasks:
            return None
        first = subs.index(self.scope.subtasks[0])
        return next((st.goal_surface for st in reversed(subs[:first]) if st.goal_surface), None)

    def previous_subtasks(self) -> list:
        subs = list(self.task.subtasks)
        if not self.scope.subtasks:
            return []
        return subs[: subs.index(self.scope.subtasks[0])]

    def turn_has_come(self) -> bool:
        cls = self.previous_goal()
        if cls is None:
            return True
        known = resume.recall(self)
        # sub-tasks nobody keeps a status of (perceiving the scene) do not count
        before = [st for st in self.previous_subtasks() if st.iri in known]
        if before and all(known[st.iri] == "done" for st in before):
            self.say(f"  PMK: pmk:taskStatus of {', '.join(short(st.iri) for st in before)} is done "
                     f"in the shared knowledge: {short(self.robot)}'s turn")
            return True
        targets = instances(Inquiry(self.k.ask), self.world, self.task.target_class)
        surfaces = instances(Inquiry(self.k.ask), self.world, cls)
        for t in targets:
            for s in surfaces:
                if self.ask("spatial", {"subject": t, "relation": "on", "object": s}).answers:
                    self.prefer = t
                    self.say(f"  PMK: spatial(subject={short(t)}, relation=on, object={short(s)}) holds "
                             f"in the shared knowledge: {short(self.robot)}'s turn")
                    return True
        return False

    def task_ended(self) -> str | None:
        """"failed" or "done" when any robot's knowledge says so of this task."""
        return task_ended(self.k, self.task.iri)

    # --- perception before planning -----------------------------------------------------------
    def perceive(self) -> None:
        """Run the task's perceive steps whose sensor is one of this robot's cameras."""
        eyes = self.x.eyes
        for f in self.task.perceive_steps():
            sensors = [r["s"] for r in rows(self.k, "SELECT ?s WHERE { ?s pmk:observesArea <%s> }" % f.destination)]
            for cam, sensor in eyes.cameras.items():
                if sensor not in sensors:
                    continue
                self.say(f"  perceive {short(f.destination)} with {short(sensor)}")
                if cam in self.x.body.fixed_cameras:
                    eyes.look(cam)
                else:
                    self.scan(cam, f.destination or "")
        self.search(self.task.target_class)
        if self.x.body.look_arm:
            # the arm that pointed its camera may now be over a table the next step needs
            self.x.stow(self.x.body.look_arm)

    def scan(self, cam: str, cls: str) -> None:
        """Look around the camera's arm's workspace, outward, until an instance of ``cls`` is seen."""
        for target in self.scan_targets():
            seen = self.x.look_at(target)
            # seen now, not only known: after a restart the knowledge already has it
            if set(instances(Inquiry(self.k.ask), self.world, cls)) & set(seen):
                return
        self.say(f"  ! {short(cls)} not seen by {cam}")

    def search(self, cls: str) -> None:
        """Active perception: when no instance of ``cls`` (the task's target) is perceived, look
        for one over the workspace before any plan says it is missing; then, for each one seen
        on or in nothing perceived, look around it for what holds it."""
        if not cls:
            return
        if not instances(Inquiry(self.k.ask), self.world, cls):
            self.say(f"  no {short(cls)} perceived: looking for one")
            looking.find(self.x, lambda seen: bool(instances(Inquiry(self.k.ask), self.world, cls)),
                         what=f"a {short(cls)}")
        for o in instances(Inquiry(self.k.ask), self.world, cls):
            self.ground(o)

    def ground(self, o: str) -> None:
        """Look around ``o`` while it stands on or in nothing perceived, then the same for what
        holds it, up to the furniture on the floor: the plan needs each holder's own support
        (its regions are where a blocker can go). Generated serve-coffee seed 10: the cup seen by
        the wrist camera, the box it stood in never ("no spatial relation"); serve-wine seed 32:
        the glass in its box, the box on no table (the mainTable's tag crowded out of the fixed
        camera's view by the box's), and no free region for the blocker."""
        done: set[str] = set()
        while o and o not in done:
            done.add(o)
            try:
                pose = pose_of(self.k, o)
            except MissingFact:  # no pose yet: the plan says so
                return
            if pose.lo[2] <= FLOOR_Z:
                return  # furniture stands on the floor, which is no individual
            if self.held(o):
                return  # a hand holds it: it stands on nothing, and needs nothing to
            if not self.supported(o):
                self.say(f"  {short(o)} seen on or in nothing perceived: looking around it")
                looking.find(self.x, lambda seen: self.supported(o), near=tuple(pose.position),
                             around=beside(pose), what=f"what {short(o)} stands on or in")
                if not self.supported(o):  # say what it could be (serve-wine seed 32), as seen
                    looking.unseen_supports(self.x, pose_of(self.k, o))  # now: nearer views since
            why = self.doubt(o)
            if why:  # serve-wine seed 19: the glass on the unseen box's floor, "on the mainTable"
                self.say(f"  what {short(o)} stands on is in doubt: {why}")
                looking.settle(self.x, o, pose_of(self.k, o), why,
                               lambda: self.doubt(o) if self.supported(o) else "on or in nothing perceived",
                               containers=looking.unseen_containers(self.x, self.onto, but=o))
            o = self.holder(o)

    def held(self, o: str) -> bool:
        """A hand holds ``o``: one of this robot's, by its own account, or any gripper, as
        ``pmk:holds`` says. (Killed holding the glass, the restarted YuMi saw it in its hand on
        nothing, and looked around it until the TIAGo's wait ran out: test_serve_faults[31337].)"""
        return o in self.x.held.values() or bool(rows(self.k, "SELECT ?g WHERE { ?g pmk:holds <%s> }" % o))

    def holders(self, o: str) -> list[tuple[str, str]]:
        """(relation, holder) of what PMK says ``o`` is inside or on, containers first."""
        rel = {(r["relation"], r["object"]) for r in Inquiry(self.k.ask)("spatial", subject=o)
               if r.get("relation") in ("inside", "on") and r.get("object")}
        return sorted(rel, key=lambda ro: (ro[0] != "inside", ro[1]))

    def supported(self, o: str) -> bool:
        """PMK relates ``o`` to a surface or container it stands on or in."""
        return bool(self.holders(o))

    def doubt(self, o: str) -> str | None:
        """Why what PMK says ``o`` stands on is in doubt (robot/looking.support_doubt), or None."""
        on = [s for rel, s in self.holders(o) if rel == "on"]
        if not on:
            return None
        try:
            pose, supports = pose_of(self.k, o), [(s, pose_of(self.k, s)) for s in on]
        except MissingFact:
            return None
        return looking.support_doubt(pose, supports, looking.unseen_containers(self.x, self.onto, but=o))

    def holder(self, o: str) -> str | None:
        """The holder to ground next: ``o``'s container when it is inside one, else what it is on."""
        return next((obj for _, obj in self.holders(o)), None)

    def scan_targets(self) -> list[tuple[float, float, float]]:
        bx, by, yaw = self.x.body.base
        z = self.x.body.base_z
        out = []
        sensor = URIRef(self.x.eyes.cameras.get(self.x.body.look_camera or "", ""))
        arm = self.onto.value(sensor, PMK.mountedOn)
        regions = sorted(self.onto.objects(arm, PMK.hasWorkspaceRegion)) if arm is not None else []
        for region in regions:
            lim = [self.onto.value(region, p) for p in (PMK.minX, PMK.maxX, PMK.minY, PMK.maxY)]
            if any(v is None for v in lim):
                continue
            cx, cy = (float(lim[0]) + float(lim[1])) / 2, (float(lim[2]) + float(lim[3])) / 2
            for scale in (1.0, 1.5, 2.0):  # outward: what the arm sees beyond what it reaches
                x, y = cx, cy * scale
                out.append((bx + math.cos(yaw) * x - math.sin(yaw) * y,
                            by + math.sin(yaw) * x + math.cos(yaw) * y, z))
        return out

    # --- planning and execution ---------------------------------------------------------------
    def plan(self) -> Session:
        s = prepare(self.ask, self.task, world=self.world, robot=self.iri(),
                    robot_class=str(IOC[self.cls]), place=self.place, prefer=self.prefer)
        print_transcript(s.inquiry.transcript, self.say)
        print_plan(s.plan, self.say)
        if self.scope.mobile:
            self.stations(s)
        return s

    def stations(self, s: Session) -> None:
        """Where the base must stand for each navigate step (from perceived poses)."""
        drink = pose_of(self.k, s.target)
        furniture = [p for iri, p in all_poses(self.k).items() if iri != s.target]
        self.x.furniture = furniture   # what a drive goes round (execute.route)
        for st in s.plan.steps:
            if st.action != "navigate" or st.target is None:
                continue
            surface = st.target[: -len("-station")] if st.target.endswith("-station") else None
            if st.target in self.x.stations:
                continue
            if surface:
                self.x.stations[st.target] = ex.station(
                    drink.position, pose_of(self.k, surface), reach=self.x.body.reach,
                    clearance=self.x.body.clearance, start=self.x.body.base[:2],
                    side_offset=self.x.body.side_offset, obstacles=furniture, avoid=self.avoid)
            else:
                c = pose_of_point(self.k, st.target)
                here = ex.Pose(position=c, lo=(c[0] - 0.05, c[1] - 0.05, 0), hi=(c[0] + 0.05, c[1] + 0.05, 0.1))
                self.x.stations[st.target] = ex.station(
                    c, here, reach=self.x.body.reach, clearance=self.x.body.clearance,
                    start=self.x.body.base[:2], side_offset=self.x.body.side_offset,
                    obstacles=furniture)

    def run(self) -> Outcome:
        """Carry out this robot's sub-tasks; any error of the world or of PMK ends in a
        failed outcome that is also knowledge (pmk:taskStatus "failed")."""
        try:
            return self._run()
        except PmkError as exc:
            return self.fail(f"{type(exc).__name__}: {exc}", 0, 0)
        except Exception as exc:  # a bug of ours: still knowledge, so no other robot waits on us
            log.exception("the mission ended on an error")
            return self.fail(f"an internal error: {type(exc).__name__}: {exc}", 0, 0)

    def _run(self) -> Outcome:
        restarted = resume.seed_own(self)
        known = resume.recall(self)
        if restarted:
            self.say(f"  resuming: the knowledge says {resume.describe(self, known)}")
        why = resume.already_done(self, known)
        if why:
            self.say(f"  resuming: {why}; nothing left to do")
            return Outcome(True, f"done already ({why})")
        self.set_status(self.task.iri, "running")
        for st in self.scope.subtasks:
            if known.get(st.iri) != "done":
                self.set_status(st.iri, "pending")
        if restarted:
            self.x.after_last_action()
        self.x.sync_base()
        resume.feel_hands(self)
        if restarted:
            for arm, name in self.x.body.arm_names.items():
                if arm in self.x.held:
                    self.x.rest.pop(name or "arm", None)  # rest it where the world's home is, later
                else:
                    self.x.recover(name, lift=self.x.low_over_a_table(arm))
        self.perceive()
        resume.take_hands(self)
        why = resume.goal_reached(self)
        if why:
            self.say(f"  {'resuming: ' if restarted else ''}{why} in the shared knowledge: "
                     f"my part is done")
            return self.reached(why)
        replans, done, corrections = 0, 0, 0
        while True:
            try:
                s = self.plan()
            except (NoPlan, MissingFact) as exc:
                return self.fail(f"no plan: {exc}", replans, done)
            owners = attribute(self.scope, list(s.plan.steps), s.target,
                               done={i for i, v in self.status.items() if v == "done"})
            try:
                for i, (step, owner) in enumerate(zip(s.plan.steps, owners), 1):
                    self.set_status(owner, "running")
                    if self.scope.mobile and step.action == "pick":
                        self.x.look_at(pose_of(self.k, step.artifact or "").position)
                    outcome = self.x.run(step, s.survey)
                    if step.action == "navigate":
                        self.place = step.target
                    done += 1
                    self.say(f"  ✓ {step_line(i, step)}: {outcome}")
                    if owner not in owners[i:]:
                        self.set_status(owner, "done")
            except StepFailed as exc:
                self.say(f"  ✗ {step_line(i, exc.step)}: {exc.why}")
                self.set_status(owner, "failed")
                if self.correct(exc) and corrections < MAX_CORRECTIONS:
                    corrections += 1  # knowledge was wrong and now is not: not a replan's worth
                    self.say(f"  replanning with the corrected knowledge ({corrections}/{MAX_CORRECTIONS})")
                    continue
                if replans >= self.max_replans:
                    return self.fail(f"gave up after {replans} replans: {exc.why}", replans, done)
                replans += 1
                self.say(f"  replanning ({replans}/{self.max_replans}) from what perception shows now")
                self.perceive()  # look everywhere again: the failure may have moved things
                continue
            except PmkError as exc:
                return self.fail(f"{type(exc).__name__}: {exc}", replans, done)
            return self.succeed(s, replans, done)

    def correct(self, exc: StepFailed) -> bool:
        """An arm that found no pose where PMK said it reaches: that is knowledge now (a
        pmk:UnreachedPose in this agent's graph, which overrules the arm's map near the point),
        so the replan tries another arm or another way. True when it corrected something."""
        if exc.unreached is None or not exc.step.arm:
            return False
        for kind, p in [exc.unreached, *exc.more]:
            self.k.assert_facts(add=ex.unreached_facts(self.world, exc.step.arm, kind, p, exc.why))
            self.say(f"  PMK corrected: {short(exc.step.arm)} does not reach ({p[0]:.3f}, {p[1]:.3f}, "
                     f"{p[2]:.3f}) with a {kind} pose (pmk:UnreachedPose)")
        if self.scope.mobile and self.place in self.x.stations:
            # a mobile base tries another way: another side of the surface
            self.avoid.append(self.x.stations.pop(self.place))
            self.say(f"  not from base pose ({self.avoid[-1][0]:.2f}, {self.avoid[-1][1]:.2f}) again: "
                     "another side of the surface")
            self.place = None
        return True

    def succeed(self, s: Session, replans: int, done: int) -> Outcome:
        for st in self.scope.subtasks:
            self.set_status(st.iri, "done")
        place = ""
        if s.plan.goal.served:
            place = next((st.place for st in reversed(s.plan.steps) if st.action == "serve"), "") or ""
            self.x.located_at(s.target, place)
            self.set_status(self.task.iri, "done")
        goal = (f"{short(s.target)} served at {short(place)}" if s.plan.goal.served
                else f"{short(s.target)} on {short(s.plan.goal.surface)}")
        return Outcome(True, f"done: {goal}", replans, done)

    def reached(self, why: str) -> Outcome:
        """The goal already holds: the sub-tasks (and, for the last robot, the task) are done."""
        for st in self.scope.subtasks:
            self.set_status(st.iri, "done")
        if self.scope.served:
            self.set_status(self.task.iri, "done")
        return Outcome(True, f"done: {why}")

    def fail(self, why: str, replans: int, done: int) -> Outcome:
        self.set_status(self.task.iri, "failed")
        return Outcome(False, f"FAILED: {why}", replans, done)


def pose_of_point(knowledge: Any, iri: str) -> tuple[float, float, float]:
    found = {short(r["p"]): float(r["v"]) for r in rows(
        knowledge, "SELECT ?p ?v WHERE { <%s> ?p ?v }" % iri) if isinstance(r.get("v"), (int, float))}
    try:
        return found["positionX"], found["positionY"], found.get("positionZ", 0.0)
    except KeyError:
        raise MissingFact(short(iri), "position (pmk:positionX/Y)") from None


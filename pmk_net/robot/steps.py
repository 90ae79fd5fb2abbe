"""Carry out plan steps in the world and check each one by perception, never by the world's word.

After every action the robot looks again and asserts what it saw; the step counts as done only
when the new facts show the expected change (lifted, standing in the region, out of the
region, at the customer). Otherwise it is a :class:`StepFailed`, which the robot's loop turns
into a replan or a clear stop.

Each step is a function of the robot's :class:`~pmk_net.robot.execution.Executor` ``x`` (its
senses, its arms, its base); ``Executor._<action>`` calls it.
"""

from __future__ import annotations

import itertools
import logging
import math
from dataclasses import replace
from typing import Any, Sequence

from rdflib import URIRef

from pmk_net.errors import PmkError
from pmk_net.planning import execute as ex
from pmk_net.planning.model import Step
from pmk_net.planning.situation import Survey
from pmk_net.robot import grasping, looking, moves
from pmk_net.robot.knowing import all_poses, pose_of
from pmk_net.vocab import PMK, short
from pmk_net.wire import actions as act

__all__ = ["StepFailed", "PLACE_TRIES", "CARRY_TURNS", "pick", "carry", "travel", "place", "rising", "leave", "push", "holds", "navigate", "tuck", "serve",
           "presentations"]

log = logging.getLogger(__name__)


class StepFailed(PmkError):
    """A step that did not come true; ``unreached`` (kind, tool point) when the arm found no pose
    (and ``more`` such, when it tried several points)."""
    def __init__(self, step: Step, why: str, unreached: tuple[str, tuple] | None = None,
                 more: list | tuple = ()) -> None:
        self.step, self.why, self.unreached, self.more = step, why, unreached, list(more)
        super().__init__(f"{step.pddl}: {why}")


def pick(x: Any, step: Step, sv: Survey) -> str:
    o = step.artifact or ""
    before = pose_of(x.k, o)
    part = ex.grasp_part(sv.constraints.get(o, {}), step.approach or "lateral")
    action = ex.grasp_action(x.arm_name(step), before, part, step.approach or "lateral")
    res, action = grasping.take(x, step, action, before, part, step.approach or "lateral")
    seen = x.see()
    obs = seen.get(o)
    if not res.ok:  # the robot's own sense of touch already says no
        raise StepFailed(step, f"the grasp failed: {res.reason}"
                               + (f"; perception sees {short(o)} at z {obs.position[2]:.3f} m" if obs else
                                  f"; perception no longer sees {short(o)}"),
                         unreached=grasping.unreached(res, action))
    if obs is not None and obs.position[2] < before.position[2] + 0.03:
        raise StepFailed(step, f"perception still sees {short(o)} at z {obs.position[2]:.3f} m "
                               f"(before {before.position[2]:.3f} m): it was not lifted"
                               + (f" (the arm reported: {res.reason})" if res.reason else ""))
    x.grasps[o] = (part, step.approach or "lateral")
    x.held[step.arm or ""] = o
    lifted = (before.position[0], before.position[1], before.position[2] + action.lift)
    x.grip(step.arm or "", obs.position if obs is not None else lifted)
    holds(x, step, o)
    return (f"{short(o)} lifted by the {short(step.arm)}" if obs is not None else
            f"{short(o)} no longer seen where it stood: held by the {short(step.arm)}")


def carry(x: Any, step: Step, to: list) -> None:
    """Lift the held object clear and travel high, the hand as it is, before the place
    descends: the world's free moves avoid no obstacle."""
    name = x.arm_name(step)
    state = x.arm_state(name)
    tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
    if not tcp or not rot:
        return
    travel(x, name, tcp, rot, to, _over_the_way(x, step, tcp, to))


#: the hand's turns about the vertical (rad) tried for a carry at or above the clear height when
#: it does not solve as the grasp left the hand: a held drink turned so still stands (the place
#: turns the hand as it needs, sim/actions._place)
CARRY_TURNS = (0.4, -0.4, 0.8, -0.8, 1.2, -1.2)


def travel(x: Any, name: str | None, tcp: Sequence[float], rot: Sequence[Sequence[float]],
           to: Sequence[float], clear: float | None) -> bool:
    """The carry's moves (:func:`moves.carries`), up then over to above ``to``: those at or above
    ``clear`` (the lowest travel over what stands along the way) first, then the same with the
    hand turned about the vertical (:data:`CARRY_TURNS`), and only then the lower ones, which
    pass through what PMK has standing there. Before, a carry whose travel over the way did not
    solve straight went on lower: in the case scene (the plan's push had left the can on the
    glass's way to ST1), the glass, 8 cm below the hand, met the can's top, knocked it over, and
    was itself set down on its side against it (issue 12 (b), session 8). True: it got there."""
    pairs = moves.carries(name, tcp, to, rot, clear=clear)
    over = [(u, o) for u, o in pairs if clear is not None and o.position[2] >= clear - 1e-6]
    below = [(u, o) for u, o in pairs if (u, o) not in over]
    turned = [(u, replace(o, **moves.keeping(_turned(rot, t)))) for u, o in reversed(over) for t in CARRY_TURNS]
    for up, go in over + turned + below:
        if not x.world.act(x.body.robot, up).ok:
            continue
        res = x.world.act(x.body.robot, go)
        if res.ok:
            if go in below and over:
                log.info("carry at %.2f m, below the way's clear %.2f m", go.position[2], clear)
            return True
        log.info("carry at %.2f m (approach %s): %s", go.position[2], [round(v, 2) for v in go.approach or ()],
                 res.reason)
    return False


def _turned(rot: Sequence[Sequence[float]], t: float) -> list[list[float]]:
    """``rot`` (a tool rotation, rows) turned by ``t`` about the world's vertical."""
    c, s = math.cos(t), math.sin(t)
    return [[c * rot[0][k] - s * rot[1][k] for k in range(3)], [s * rot[0][k] + c * rot[1][k] for k in range(3)],
            [float(v) for v in rot[2]]]


def _over_the_way(x: Any, step: Step, tcp: Sequence[float], to: Sequence[float]) -> float | None:
    """The lowest travel of the tool that takes the held object over what PMK has standing along
    the carry's way (the case scene: the glass, hanging 8 cm below the hand, met the can the
    plan's push had left beside ST1, and knocked it over: test_serve_faults[31337])."""
    o = step.artifact or ""
    poses = all_poses(x.k)
    held = poses.get(o)
    part = (x.grasps.get(o) or ({},))[0]
    hang = float(part.get("height") or (held.hi[2] - held.lo[2] if held is not None else 0.0))
    radius = held.radius if held is not None else 0.04
    taken = set(x.held.values())
    boxes = [(p.lo, p.hi) for iri, p in poses.items() if iri not in taken and iri != o]
    return moves.clear_height(tcp, to, boxes, hang, radius)


#: at most this many points of a region are tried before the place fails (each refusal is the
#: world's, before anything moves: about a second each)
PLACE_TRIES = 8


def place(x: Any, step: Step, sv: Survey) -> str:
    """Set the held object down in the step's region: at the first of the points PMK found the
    arm reaching there with this hold (``robot-reachability-placement``), the next while the
    world finds no pose; every refused point is corrected knowledge when all are refused."""
    o, loc = step.artifact or "", step.location or ""
    if (centre := sv.centres.get(loc)) is None:
        raise StepFailed(step, f"no centre known for {short(loc)}")
    part, approach = x.grasps.get(o) or (ex.grasp_part(sv.constraints.get(o, {}), "lateral"), "lateral")
    points = (sv.points.get(o, {}).get(step.arm or "", {}).get(loc) or [centre])[:PLACE_TRIES]
    kind, refused = ("top" if approach == "top" else "place"), []
    for n, at in enumerate(points):
        action = ex.place_action(x.arm_name(step), at, at[2], part, approach)
        if n == 0:
            carry(x, step, list(action.position))
        x.feel()  # where it goes down: what a restart looks at if this agent dies now
        res = x.perform(step, action)
        if res.ok or ex.NO_POSE[1] not in res.reason:
            break
        refused.append((kind, action.position))  # still held: PMK said the arm reaches there
        if n + 1 < len(points):
            x.say(f"    no place pose at ({at[0]:.3f}, {at[1]:.3f}) in {short(loc)}; another point of it "
                  f"({n + 2}/{len(points)})")
    else:  # as PMK looks a place up (reach.place_way)
        raise StepFailed(step, f"the place failed at {len(refused)} point(s) of {short(loc)}: {res.reason}",
                         unreached=refused[0], more=refused[1:])
    if not res.ok and "stuck" in res.reason:
        # open wide and let go before the arm moves on, or it drags the object along
        x.world.act(x.body.robot, act.Gripper(arm=x.arm_name(step), open=True))
    elif x.hand(step.arm or "").get("holding"):
        # the hand's own sense, not the world's word: a place that did not let go leaves the
        # object held, and the replan must know it (competence seeds 3 and 25 serve-wine: the
        # hold forgotten, the next pick with that hand refused "already holds something" twice)
        raise StepFailed(step, f"the place did not let go: {short(o)} is still in the hand"
                               + (f" ({res.reason})" if not res.ok else ""))
    x.held.pop(step.arm or "", None)
    holds(x, step, None)
    leave(x, step, top=at[2] + _height(x, o))
    obs = x.find(o, (at[0], at[1], at[2] + looking.AIM_ABOVE), region=loc).get(o)
    if obs is None:
        raise StepFailed(step, f"after placing, no camera sees {short(o)} at {short(loc)}")
    half = sv.halves.get(loc, 0.05)
    dx, dy = obs.position[0] - centre[0], obs.position[1] - centre[1]
    dz = obs.position[2] - centre[2]
    if max(abs(dx), abs(dy)) > half + 0.01 or abs(dz) > 0.025:
        raise StepFailed(step, f"{short(o)} was seen at ({obs.position[0]:.3f}, {obs.position[1]:.3f}, "
                               f"{obs.position[2]:.3f}), not standing in {short(loc)} at "
                               f"({centre[0]:.3f}, {centre[1]:.3f}, {centre[2]:.3f})")
    return (f"{short(o)} stands in {short(loc)} ({math.hypot(dx, dy) * 1000:.0f} mm from its centre"
            + (f"; {len(refused)} point(s) of it refused first" if refused else "") + ")")


#: after a place, the free hand rises this far above the top of what it set down before it
#: moves anywhere else (m), each tried in turn
CLEAR_ABOVE = (0.08,)
#: the hand's approach pitched this much further down (rad) when it cannot rise as it is
PITCHES = (0.0, 0.35)


def _height(x: Any, o: str) -> float:
    """How tall ``o`` is, from its last perceived box (a drink's height, when nothing is known)."""
    try:
        pose = pose_of(x.k, o)
    except PmkError:
        return 0.2
    return float(pose.hi[2] - pose.lo[2]) or 0.2


def rising(name: str | None, tcp: Sequence[float], rot: Sequence[Sequence[float]], top: float) -> list[list[act.Move]]:
    """Ways for a hand that has just let go at ``tcp`` to rise straight up clear of ``top`` (the
    placed object's top): as it is, or first pitched further down about its closing axis in
    place (the arm may not rise with the hand as the place left it). Straight lines only
    (``detour: false``): the world's detour via home, this close to what was set down, swept it
    off the table (generated serve-wine seed 13: the glass knocked off ST1 before the look).

    >>> rot = [[0.0, 0.0, 1.0], [1.0, 0.0, 0.0], [0.0, 1.0, 0.0]]   # approach +y, level
    >>> ways = rising("right", [0.0, 0.3, 1.0], rot, top=1.05)
    >>> [m.position for m in ways[0]], ways[0][0].detour
    ([(0.0, 0.3, 1.13)], False)
    >>> [round(v, 3) for v in ways[1][0].approach], [m.position for m in ways[1]]
    ([0.0, 0.939, -0.343], [(0.0, 0.3, 1.0), (0.0, 0.3, 1.13)])
    """
    a, c = [r[0] for r in rot], [r[1] for r in rot]
    h = math.hypot(a[0], a[1])
    pitch0 = math.atan2(-a[2], h)
    out: list[list[act.Move]] = []
    for above in CLEAR_ABOVE:
        z = round(max(float(tcp[2]), top + above), 4)
        up = (float(tcp[0]), float(tcp[1]), z)
        for turn in PITCHES:
            if turn == 0.0:
                out.append([act.Move(arm=name, position=up, detour=False, **moves.keeping(rot))])
                continue
            if h < 1e-3 or pitch0 + turn > math.pi / 2 + 1e-6:
                continue  # already pointing down: nothing to pitch
            p = pitch0 + turn
            turned = (a[0] / h * math.cos(p), a[1] / h * math.cos(p), -math.sin(p))
            here = (float(tcp[0]), float(tcp[1]), float(tcp[2]))
            out.append([act.Move(arm=name, position=here, approach=turned, closing=tuple(c), detour=False),
                        act.Move(arm=name, position=up, approach=turned, closing=tuple(c), detour=False)])
    return out


def leave(x: Any, step: Step, top: float) -> None:
    """Take the hand that just placed away from what it set down without sweeping it: straight
    up clear of ``top`` first (:func:`rising`), then to its rest, out of the cameras' view, in
    straight lines only (the world's place already took it home when a clear way was found)."""
    name = x.arm_name(step)
    state = x.arm_state(name)
    tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
    if tcp and rot and not state.get("holding"):
        for way in rising(name, tcp, rot, top):
            done = 0
            while done < len(way) and x.world.act(x.body.robot, way[done]).ok:
                done += 1
            if done == len(way):
                break
            if done:  # turned in place, then could not rise: turn back
                x.world.act(x.body.robot, act.Move(arm=name, position=tuple(tcp), detour=False,
                                                   **moves.keeping(rot)))
        else:
            log.info("after the place, the %s hand found no straight way up clear of %.3f m", name, top)
    # to the rest in straight lines only: the world's detour home from here goes straight through
    # whatever it finds no way round (generated serve-wine seed 24: the glass thrown to the floor)
    now = x.arm_state(name)
    here, rot, rest = now.get("tcp_position"), now.get("tcp_rotation"), x.rest.get(name or "arm")
    if not here or not rot or not rest or math.dist(here, rest) < 0.02:
        return
    for move in moves.to_rest(name, here, rest, rot):
        if not x.world.act(x.body.robot, replace(move, detour=False)).ok:
            log.info("after the place, no straight way to the %s arm's rest", name)
            x.home_checked(name)
            return


#: how far (m) beyond the carried object's radius a pushed object should stay from the carry's way
CARRY_MARGIN = 0.05


def push(x: Any, step: Step, sv: Survey) -> str:
    o, loc = step.artifact or "", step.location or ""
    before = pose_of(x.k, o)
    surface = pose_of(x.k, step.surface or "")
    centre, half = sv.centres[loc], sv.halves.get(loc, 0.05)
    regions = (sv.constraints.get(o, {}).get("manipulation_regions") or [{}])
    height = regions[0].get("height") or (before.hi[2] - before.lo[2]) / 3
    others = [pose_of(x.k, n) for n in sv.neighbours.get(o, [])]
    # out of the way of the carry to come: the target, from where it stands to the region
    way = []
    if sv.target and sv.target != o:
        try:
            drink = pose_of(x.k, sv.target)
            way = [(drink.position[:2], centre[:2], drink.radius + CARRY_MARGIN)]
        except PmkError:
            pass  # not perceived yet: no way to keep clear of
    pushes = ex.push_plans(before, surface, region_centre=centre, region_half=half,
                           height=float(height), others=others, toward=x.body.base[:2], keep_clear=way)
    # each push best first, by the planned arm, then by any other free arm PMK says reaches the
    # obstacle (a push out of the carry's way by the other arm before one into it by this one);
    # the world refuses an unreachable path before anything moves
    arms = [step.arm] + [a for a in sv.grasp_arms.get(o, []) if a != step.arm and a not in x.held]
    res: act.ActionResult | None = None
    for push, arm in itertools.product(pushes, arms):
        res = x.perform(step, ex.push_action(x.body.arm_names.get(arm or ""), push))
        if res.ok or "reach" not in res.reason:
            step = replace(step, arm=arm)
            break
    x.home(step, res.tcp_position if res is not None else None)
    end = push.end(before) + (before.position[2],)
    obs = x.see(end, want=o).get(o)
    if obs is None:
        # not where the push should have left it: look for it around there and over the
        # workspace before saying it is lost (generated serve-coffee seed 27: one look at the
        # planned end saw nothing, three times, and the task gave up)
        obs = x.find(o, end).get(o)
    if obs is None:
        raise StepFailed(step, f"after the push no camera sees {short(o)}"
                               + (f" ({res.reason})" if res is not None and not res.ok else ""))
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


def holds(x: Any, step: Step, o: str | None) -> None:
    if not (gripper := x.body.grippers.get(step.arm or "")):
        return
    g = URIRef(gripper)
    rows = x.k.ask("sparql", {"query": "SELECT ?o WHERE { <%s> <%s> ?o }" % (g, PMK.holds)}).answers
    x.k.assert_facts(add=[(g, PMK.holds, URIRef(o))] if o else [],
                        remove=[(g, PMK.holds, URIRef(r["o"])) for r in rows if isinstance(r.get("o"), str)])


def navigate(x: Any, step: Step, sv: Survey) -> str:
    to = step.target or ""
    pose = x.stations.get(to)
    if pose is None:
        raise StepFailed(step, f"no station known for {short(to)}")
    tuck(x)
    # round the furniture it knows of (a straight drive met tables: docs/benchmarks.md)
    legs = ex.route(x.body.base[:2], pose[:2], x.body.clearance, x.furniture)
    for (wx, wy), (nx, ny) in zip(legs, legs[1:]):
        res = x.perform(step, act.Drive(pose=(wx, wy, math.atan2(ny - wy, nx - wx))))
        if not res.ok:
            raise StepFailed(step, f"the base did not get round to ({wx:.2f}, {wy:.2f}): {res.reason}")
        x.body.base = list(res.base or (wx, wy, 0.0))
    res = x.perform(step, act.Drive(pose=pose))
    if not res.ok:
        raise StepFailed(step, f"the base did not get there: {res.reason}")
    x.body.base = list(res.base or pose)
    x.moved_base()
    return f"at {short(to)}: base ({x.body.base[0]:.2f}, {x.body.base[1]:.2f})"


def tuck(x: Any) -> None:
    """Draw a held object in, close above the base, before driving: turning with the arm
    out over a table would sweep it."""
    for arm, name in x.body.arm_names.items():
        if arm not in x.held:
            continue
        state = x.arm_state(name)
        tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
        if not tcp or not rot:
            continue
        for move in moves.tucks(name, x.body.base, tcp, rot):
            if x.world.act(x.body.robot, move).ok:
                break


def serve(x: Any, step: Step, sv: Survey) -> str:
    """Hold the drink out to the customer where the base now stands, and see it there."""
    o = step.artifact or ""
    name = x.arm_name(step)
    state = x.arm_state(name)
    tcp, rot = state.get("tcp_position"), state.get("tcp_rotation")
    if not tcp or not state.get("holding"):
        raise StepFailed(step, f"the gripper no longer holds {short(o)}")
    obs = None
    for where in itertools.chain([tuple(tcp)], presentations(x, name, rot)):
        obs = x.see(where, want=o).get(o)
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
    now = x.arm_state(name)
    if not now.get("holding"):
        raise StepFailed(step, f"the gripper no longer holds {short(o)}")
    at = now.get("tcp_position") or tcp
    if at[2] < 0.3:
        raise StepFailed(step, f"the hand holding {short(o)} is down at {at[2]:.2f} m")
    return (f"{short(o)} held out at ({at[0]:.2f}, {at[1]:.2f}, {at[2]:.2f}) by the hand's "
            f"contact sense (the head camera did not get a plausible view of its tag)")


def presentations(x: Any, name: str | None, rot: list | None):
    """Hold the drink out in front of the base, high enough for the head to see its tag
    (a sagging arm carries it below the head's tilt range); yields where it now is."""
    if not rot:
        return
    for move in moves.presentations(name, x.body.base, rot):
        if x.world.act(x.body.robot, move).ok:
            now = x.arm_state(name)
            if not now.get("holding"):
                return
            yield tuple(now.get("tcp_position") or move.position)

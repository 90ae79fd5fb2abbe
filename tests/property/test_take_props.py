"""A grasp that closes on nothing (issue 12, item 6): the robot looks again, aims at where the
object is seen now, and tries a side of it away from the one that missed, saying so, before the
step fails to the replanner. One algorithm (``pmk_net.robot.grasping.take``) with a stand-in
for the executor: its world answers each grasp from a script; the checks are geometry computed
here (the angle between the missed side and every side the next grasp may take)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

from hypothesis import example, given, settings
from hypothesis import strategies as st

from pmk_net.planning import execute as ex
from pmk_net.robot.grasping import AWAY, LOOKS, take
from pmk_net.wire import actions as act

RIM = {"height": 0.095, "width": 0.005}
MISS = "the fingers closed on nothing (missed grasp)"


@dataclass
class Seen:
    position: tuple[float, float, float]
    aabb_min: tuple[float, float, float]
    aabb_max: tuple[float, float, float]
    yaw: float = 0.0


class Stand:
    """The executor's surface that ``take`` uses; every grasp misses on the side it aims at
    (the hand reported 5 cm out from the axis there), or at ``first`` for the world's own."""

    def __init__(self, base, cup, first, moves, misses=99):
        self.body = SimpleNamespace(base=list(base))
        self.cup, self.first, self.moves, self.misses = list(cup), first, list(moves), misses
        self.grasps: list[act.Grasp] = []
        self.lines: list[str] = []

    def perform(self, step, g: act.Grasp) -> act.ActionResult:
        self.grasps.append(g)
        if len(self.grasps) > self.misses:
            return act.ActionResult(ok=True, reason="", action="grasp", robot="r")
        side = self.first if g.closing is None else _near_end(g.closing, self.body.base, self.cup)
        tcp = [self.cup[0] + 0.05 * math.cos(side), self.cup[1] + 0.05 * math.sin(side), self.cup[2] + 0.1]
        return act.ActionResult(ok=False, reason=MISS, action="grasp", robot="r", tcp_position=tcp)

    def stow(self, arm):
        pass

    def see(self, where=None, want=None):
        if not self.moves:
            return {}
        dx, dy = self.moves.pop(0)
        self.cup[0] += dx
        self.cup[1] += dy
        p = tuple(self.cup)
        return {want: Seen(p, (p[0] - 0.04, p[1] - 0.04, p[2]), (p[0] + 0.04, p[1] + 0.04, p[2] + 0.095))}

    def say(self, line):
        self.lines.append(line)


def _start(base, cup, first, moves, misses=99):
    x = Stand(base, cup, first, moves, misses)
    obj = ex.Pose(position=tuple(cup), lo=(cup[0] - 0.04, cup[1] - 0.04, cup[2]), hi=(cup[0] + 0.04, cup[1] + 0.04, cup[2] + 0.095))
    g = ex.grasp_action("arm", obj, RIM, "top")
    step = SimpleNamespace(artifact="cup01", arm="arm-iri")
    return x, take(x, step, g, obj, RIM, "top")


def _near_end(closing, base, cup) -> float:
    """The end of the closing's line through the cup's axis nearer the base (the world's rim point)."""
    to = (base[0] - cup[0], base[1] - cup[1])
    sign = 1.0 if closing[0] * to[0] + closing[1] * to[1] >= 0 else -1.0
    return math.atan2(sign * closing[1], sign * closing[0])


def _candidate_sides(base, cup) -> list[list[float]]:
    """The rim points each top grasp it can try after a look may take (the world's rule, as
    above): for each heading the robot turns through (0, ±30, ±60 degrees about the line from
    the base), the end of its closing's line nearer the base, or both ends when about as near;
    and the point facing the base."""
    ahead = math.atan2(cup[1] - base[1], cup[0] - base[0])
    to = math.atan2(base[1] - cup[1], base[0] - cup[0])
    out = [[to]]
    for turn in (0, 30, -30, 60, -60):
        h = ahead + math.radians(turn)
        end = _near_end((-math.sin(h), math.cos(h), 0.0), base, cup)
        both = abs(_between(end + math.pi, to) - _between(end, to)) <= math.radians(20)
        out.append([end, end + math.pi] if both else [end])
    return out


def _between(a: float, b: float) -> float:
    return math.acos(max(-1.0, min(1.0, math.cos(a) * math.cos(b) + math.sin(a) * math.sin(b))))


bases = st.tuples(st.floats(-2, 2), st.floats(-2, 2), st.floats(-math.pi, math.pi))
cups = st.tuples(st.floats(-1, 1), st.floats(-1, 1), st.just(0.76))
nudges = st.lists(st.tuples(st.floats(-0.05, 0.05), st.floats(-0.05, 0.05)), min_size=LOOKS, max_size=LOOKS)


@settings(max_examples=60, deadline=None)
@given(bases, cups, st.floats(-math.pi, math.pi), nudges)
# found by a fresh clone's suite: after the second miss no side it can take is 45 degrees away
@example(base=(0.46875, 1.25, 0.0), cup=(0.0, 0.375, 0.76), first=1.875, moves=[(0.0, 0.0), (0.0, -0.03125)])
def test_after_a_miss_it_looks_again_and_tries_sides_away_from_every_missed_one(base, cup, first, moves):
    if math.dist(base[:2], cup[:2]) < 0.3:
        return
    x, (res, used) = _start(base, cup, first, moves)
    missed = [first]
    tried = x.grasps[1:]
    stopped = [line for line in x.lines if "no other side of it is" in line]
    if stopped:
        # it gave up early: then no side it could take is AWAY from every side that missed —
        # checked here against the world's rim points of every heading it turns through
        assert len(stopped) == 1 and len(tried) == len([l for l in x.lines if "rim point at" in l])
        seen_x = cup[0] + sum(m[0] for m in moves[:len(tried) + 1])
        seen_y = cup[1] + sum(m[1] for m in moves[:len(tried) + 1])
        for g in tried:
            missed.append(_near_end(g.closing, base, (g.position[0], g.position[1])))
        for ends in _candidate_sides(base, (seen_x, seen_y)):   # a grasp may take any of its ends
            assert any(_between(e, m) < AWAY + 1e-9 for e in ends for m in missed), (
                [math.degrees(e) for e in ends], [math.degrees(m) for m in missed])
        return
    assert len(tried) == LOOKS, "one grasp after each look (none out of reach here)"
    for k, g in enumerate(tried):
        # aimed where the cup is seen now, not where it was
        seen_x, seen_y = cup[0] + sum(m[0] for m in moves[:k + 1]), cup[1] + sum(m[1] for m in moves[:k + 1])
        assert math.isclose(g.position[0], seen_x, abs_tol=1e-9) and math.isclose(g.position[1], seen_y, abs_tol=1e-9)
        end = _near_end(g.closing, base, (seen_x, seen_y))
        to = math.atan2(base[1] - seen_y, base[0] - seen_x)
        ends = [end] if abs(_between(end + math.pi, to) - _between(end, to)) > math.radians(20) else [end, end + math.pi]
        for e in ends:   # the world's rim point: the end nearer the base, either when as near
            for m in missed:
                assert _between(e, m) >= AWAY - 1e-9, (math.degrees(e), math.degrees(m))
        missed.append(end)
    assert not res.ok and "closed on nothing" in res.reason and f"after {LOOKS} look(s)" in res.reason
    said = [line for line in x.lines if "closed on nothing" in line]
    assert len(said) == LOOKS and all("seen again" in line and "rim point at" in line for line in said)


def test_the_second_side_takes_the_cup_and_the_transcript_says_where():
    x, (res, used) = _start((0.0, 0.0, 0.0), (0.7, 0.0, 0.76), math.pi, [(0.01, 0.0)], misses=1)
    assert res.ok and len(x.grasps) == 2
    assert used is x.grasps[-1] and math.isclose(used.position[0], 0.71)
    assert any("the side at 180 deg" in line and "seen again at (0.710, 0.000, 0.760)" in line for line in x.lines)


def test_a_cup_no_camera_sees_after_the_miss_fails_the_step_at_once():
    x, (res, used) = _start((0.0, 0.0, 0.0), (0.7, 0.0, 0.76), math.pi, [])
    assert len(x.grasps) == 1 and not res.ok
    assert any("no camera sees cup01 now" in line for line in x.lines)

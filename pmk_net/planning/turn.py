"""How an arm turns an open box on its table by pushes (issue 12: "move the container").

A push on the outside of a wall, near one of its ends, turns the box about its centre as it
slides it away. Measured in one process (generated serve-wine seed 2, docs/planning.md "Turning
the box"): nine such pushes of the YuMi's free arms turned the box 73 degrees, the glass standing
in it all along, and slid it 0.42 m away from the robot. A push outward from the *inside* of a
wall near its other end would undo the slide (a couple); offered with ``inside=True``, it
knocked the glass over on that seed every time, so it is not the default. Only the walls facing
the robot are pushed (the far ones lie beyond the arms); an inside push keeps :data:`CLEAR` of
what stands in the box. Everything comes from the perceived box (its centre, yaw, half side,
wall thickness) and the perceived drink; no layout constant.

Two ways to turn it *in place* were probed (bench/turn.py; docs/planning.md): a pin's points
(:func:`pin_points`, one arm's fingers on the floor while the other pushes: it did not hold) and
two-handed couples (:func:`couples`, sim.turning.couple_turn: in place while the hands run true,
but their arcs leave the YuMi's reach within 2-12 degrees). Neither is a step of the mission yet.

>>> import math
>>> pushes = turn_pushes((0.0, 1.0), 0.0, 0.15, 0.01, math.pi / 2, (0.0, 0.0), avoid=[])
>>> [(tuple(round(v, 3) for v in c), tuple(round(v, 3) + 0.0 for v in d)) for c, d in pushes]
[((0.12, 0.845), (0.0, 1.0)), ((0.075, 0.845), (0.0, 1.0)), ((0.155, 1.12), (-1.0, 0.0)), ((0.155, 1.075), (-1.0, 0.0))]
>>> both = turn_pushes((0.0, 1.0), 0.0, 0.15, 0.01, -0.3, (0.0, 0.0), avoid=[], inside=True)
>>> [tuple(round(v, 3) for v in c) for c, _ in both]
[(-0.12, 0.845), (-0.075, 0.845), (0.12, 0.875), (0.075, 0.875), (0.155, 0.88), (0.155, 0.925), (0.125, 1.12), (0.125, 1.075)]
>>> all(_torque(c, d, (0.0, 1.0)) < 0 for c, d in both)       # every push turns it clockwise
True
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from pmk_net.errors import NoPlan

__all__ = ["turn_pushes", "pin_points", "couples", "GAP", "INNER", "END", "CLEAR", "ContainerTurn", "wanted_turn", "TurnFirst"]

#: how far outside a wall an outside push's contact lies, and the fingers' clearance from the
#: inner face on an inside push (m)
GAP, INNER = 0.005, 0.015
#: where along the wall a push meets it, as fractions of the half side from its middle (the
#: nearer the end the more it turns; nearer the middle when the arm cannot get to the end)
END = (0.8, 0.5)
#: how near (m, horizontally) an inside push may come to what stands in the box
CLEAR = 0.09


def _torque(contact, direction, centre) -> float:
    rx, ry = contact[0] - centre[0], contact[1] - centre[1]
    return rx * direction[1] - ry * direction[0]


def turn_pushes(centre, yaw: float, half: float, wall: float, angle: float, base, avoid,
                inside: bool = False) -> list:
    """Pushes (contact (x, y), direction (dx, dy)) that turn a square open box of half side
    ``half`` centred at ``centre`` (turned ``yaw``) towards ``angle`` (rad, + anticlockwise),
    the ones on the wall facing ``base`` most first; with ``inside``, also pushes outward from
    the inside of a wall (an outside push then an inside one on each wall), none whose contact
    comes within :data:`CLEAR` of a point of ``avoid``."""
    if half <= wall + INNER:
        raise ValueError(f"a box of half side {half} m and wall {wall} m leaves no room for the fingers")
    sign = 1.0 if angle > 0 else -1.0
    to = math.atan2(base[1] - centre[1], base[0] - centre[0])
    walls = sorted(range(4), key=lambda k: -math.cos(yaw + k * math.pi / 2 - to))[:2]
    out = []
    for k in walls:
        a = yaw + k * math.pi / 2
        n, t = (math.cos(a), math.sin(a)), (-math.sin(a), math.cos(a))
        pair = []
        for inward, depth in ((True, half + GAP),) + (((False, half - wall - INNER),) if inside else ()):
            d = (-n[0], -n[1]) if inward else n
            for s in (f * e for e in END for f in (1.0, -1.0)):
                c = (centre[0] + depth * n[0] + s * half * t[0], centre[1] + depth * n[1] + s * half * t[1])
                if sign * _torque(c, d, centre) <= 0:
                    continue
                if not inward and any(math.hypot(c[0] - p[0], c[1] - p[1]) < CLEAR for p in avoid):
                    continue
                pair.append((c, d))
        out += pair
    return out


def pin_points(centre, yaw: float, half: float, wall: float, drink) -> list:
    """Points on the floor of the box (as :func:`turn_pushes` takes it) where an arm's closed
    fingers may pin it while the other arm pushes: its centre, then further from ``drink`` along
    the line from it through the centre, none within :data:`CLEAR` of the drink nor within
    :data:`INNER` of a wall's inner face.

    >>> [tuple(round(v, 3) for v in p) for p in pin_points((0.0, 1.0), 0.0, 0.15, 0.01, (0.1, 0.9))]
    [(0.0, 1.0), (-0.027, 1.027), (-0.053, 1.053)]
    """
    ax, ay = drink[0] - centre[0], drink[1] - centre[1]
    r = math.hypot(ax, ay)
    u = (-ax / r, -ay / r) if r > 1e-9 else (-math.cos(yaw), -math.sin(yaw))
    room = half - wall - INNER
    c, s = math.cos(yaw), math.sin(yaw)
    out = []
    for f in (0.0, 0.3, 0.6):
        p = (centre[0] + f * room * u[0], centre[1] + f * room * u[1])
        lx, ly = c * (p[0] - centre[0]) + s * (p[1] - centre[1]), -s * (p[0] - centre[0]) + c * (p[1] - centre[1])
        if max(abs(lx), abs(ly)) <= room and math.hypot(p[0] - drink[0], p[1] - drink[1]) >= CLEAR:
            out.append(p)
    return out


def couples(centre, yaw: float, half: float, wall: float, angle: float, base, drink) -> list:
    """Pairs of pushes that together turn the box (as :func:`turn_pushes` takes it) towards
    ``angle`` without sliding it: equal and opposite pushes near opposite ends (a couple). First
    on the outsides of two opposite walls, both pushing in (no hand in the box); then on one wall
    facing ``base``, on its outside near one end pushing in and on its inside near the other end
    pushing out, the inside contact :data:`CLEAR` of ``drink``. Each push is (contact (x, y) on
    the wall's face, direction (dx, dy)); the contacts nearer the ends first.

    >>> pairs = couples((0.0, 1.0), 0.0, 0.15, 0.01, 1.0, (0.0, 0.0), (0.1, 0.9))
    >>> [[tuple(round(v, 3) + 0.0 for v in c + d) for c, d in pair] for pair in pairs][:2]
    [[(0.15, 1.12, -1.0, 0.0), (-0.15, 0.88, 1.0, 0.0)], [(-0.12, 1.15, 0.0, -1.0), (0.12, 0.85, 0.0, 1.0)]]
    >>> len(pairs), all(_torque(c, d, (0.0, 1.0)) > 0 for pair in pairs for c, d in pair)
    (6, True)
    >>> all(abs(sum(d[0] for _, d in pair)) + abs(sum(d[1] for _, d in pair)) < 1e-9 for pair in pairs)
    True
    """
    if half <= wall + INNER:
        raise ValueError(f"a box of half side {half} m and wall {wall} m leaves no room for the fingers")
    sign = 1.0 if angle > 0 else -1.0
    to = math.atan2(base[1] - centre[1], base[0] - centre[0])
    outer, inner = [], []
    for e in END:
        for k in range(2):
            a = yaw + k * math.pi / 2
            n, t = (math.cos(a), math.sin(a)), (-math.sin(a), math.cos(a))
            s = sign * e * half      # n x t is +z: this end turns the box the way asked
            outer.append([((centre[0] + half * n[0] + s * t[0], centre[1] + half * n[1] + s * t[1]), (-n[0], -n[1])),
                          ((centre[0] - half * n[0] - s * t[0], centre[1] - half * n[1] - s * t[1]), n)])
        for k in sorted(range(4), key=lambda k: -math.cos(yaw + k * math.pi / 2 - to))[:2]:
            a = yaw + k * math.pi / 2
            n, t = (math.cos(a), math.sin(a)), (-math.sin(a), math.cos(a))
            s = sign * e * half
            depth = half - wall
            c_in = (centre[0] + depth * n[0] - s * t[0], centre[1] + depth * n[1] - s * t[1])
            if math.hypot(c_in[0] - drink[0], c_in[1] - drink[1]) < CLEAR:
                continue
            inner.append([((centre[0] + half * n[0] + s * t[0], centre[1] + half * n[1] + s * t[1]), (-n[0], -n[1])),
                          (c_in, n)])
    return outer + inner


#: PMK's sentence (reasoning.reach.run_grasping) when no arm takes a drink in its container and a
#: turn of the container about its centre would let one
_TURN = re.compile(r"with (\S+) turned ([+-]\d+) deg about its centre the (\S+) would")


@dataclass(frozen=True)
class ContainerTurn:
    """A turn of the open ``container`` about its centre (``degrees``, + anticlockwise) after which
    PMK says ``arm`` takes ``artifact``: a step of the mission before the plan (robot/turning)."""
    artifact: str
    container: str
    degrees: float
    arm: str


def wanted_turn(artifact: str, answers: list, explanation: list) -> ContainerTurn | None:
    """The turn PMK's grasp answer for ``artifact`` asks for: only when it names no arm and says
    a turn of the container would let one (a slide is not offered: at a corner it never helps).

    >>> why = ["no arm takes wineglass01 clear of box01's walls; with box01 turned +90 deg about its "
    ...        "centre the ioc:YuMi_LeftArm would (planning.turn.TurnFirst: a turn before the plan)"]
    >>> wanted_turn("w:wineglass01", [], why)
    ContainerTurn(artifact='w:wineglass01', container='box01', degrees=90.0, arm='ioc:YuMi_LeftArm')
    >>> wanted_turn("w:wineglass01", [{"arm": "ioc:YuMi_RightArm"}], why) is None
    True
    """
    if answers:
        return None
    for line in explanation:
        m = _TURN.search(line)
        if m:
            return ContainerTurn(artifact, m.group(1), float(m.group(2)), m.group(3))
    return None


class TurnFirst(NoPlan):
    """No plan, because no arm takes the target where its container stands; ``turn`` says how
    the container would have to turn for one to (the mission turns it, looks again, replans)."""

    def __init__(self, goal: str, reason: str, turn: ContainerTurn) -> None:
        super().__init__(goal, reason)
        self.turn = turn

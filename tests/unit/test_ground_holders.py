"""Mission.ground: a target's holders are grounded up to the furniture on the floor — each one
seen on or in nothing perceived is looked around until what holds it is perceived (serve-wine
seed 32 of the competence batch: the glass in its box, the box on no table, and no free region
left for the blocker) — and an object a hand holds is never looked around (the restarted YuMi,
holding the glass, looked around it until the TIAGo gave up: test_serve_faults[31337]). The walk's logic, over generated chains, with PMK's spatial answers and
the looks as stand-ins (the looks themselves are real in the demo and the competence runs)."""

from __future__ import annotations

from types import SimpleNamespace

from hypothesis import given, settings
from hypothesis import strategies as st

from pmk_net.planning.execute import Pose
from pmk_net.robot import mission as mission_mod
from pmk_net.robot.mission import FLOOR_Z, Mission


def chains():
    """A chain target -> holder -> ... -> furniture; for each link whether PMK relates it at
    first, and whether a look around the lower one would reveal it."""
    return st.integers(1, 5).flatmap(lambda n: st.tuples(
        st.just(n), st.lists(st.tuples(st.sampled_from(["on", "inside"]), st.booleans(), st.booleans()),
                             min_size=n, max_size=n),
        st.booleans(),  # whether the top of the chain stands on the floor
        # which link a hand holds, if any, and whose account says so: the robot's own hand or
        # pmk:holds in the shared knowledge (a restarted YuMi holding the glass)
        st.one_of(st.none(), st.tuples(st.integers(0, n), st.sampled_from(["own", "pmk"])))))


@settings(max_examples=200, deadline=None)
@given(chains())
def test_each_unsupported_holder_up_the_chain_is_looked_around_once(chain):
    n, links, top_on_floor, hold = chain
    names = [f"o{i}" for i in range(n + 1)]  # o0 the target, o{n} the furniture
    related = {names[i]: (links[i][0], names[i + 1]) for i in range(n) if links[i][1]}
    revealed = {names[i]: (links[i][0], names[i + 1]) for i in range(n) if not links[i][1] and links[i][2]}
    looks: list[str] = []

    held = names[hold[0]] if hold else None

    def ask(predicate, args):
        if predicate == "sparql":  # who holds it, in the shared knowledge
            assert "holds" in args["query"]
            return [{"g": "urn:gripper"}] if hold and hold[1] == "pmk" and f"<{held}>" in args["query"] else []
        assert predicate == "spatial"
        o = args["subject"]
        if o in related:
            rel, obj = related[o]
            return [{"subject": o, "relation": rel, "object": obj}, {"subject": o, "relation": "left", "object": "x"}]
        return [{"subject": o, "relation": "right", "object": "x"}]

    def pose_of(k, o):
        z = 0.0 if (o == names[-1] and top_on_floor) else 0.2 + 0.1 * names.index(o)
        return Pose(position=(0.0, 0.0, z), lo=(0.0, 0.0, z), hi=(0.1, 0.1, z + 0.1))

    def find(x, want, *, near, what, around=()):
        o = what.split()[1]
        looks.append(o)
        lo, hi = pose_of(None, o).lo, pose_of(None, o).hi
        assert len(around) == 4, "each side of the object is looked at"
        for px, py, pz in around:  # beyond its box, at its bottom: where what holds it reaches
            assert not (lo[0] <= px <= hi[0] and lo[1] <= py <= hi[1]) and pz == lo[2]
        if o in revealed:
            related[o] = revealed[o]
        return {}

    m = Mission.__new__(Mission)
    own = {"urn:arm": held} if hold and hold[1] == "own" else {}
    m.k, m.x, m.say = SimpleNamespace(ask=ask), SimpleNamespace(held=own, eyes=SimpleNamespace(objects=[])), lambda line: None
    m.onto = None  # no container known: no support in doubt (tests/unit/test_support_doubt.py)
    old = mission_mod.pose_of, mission_mod.looking.find
    mission_mod.pose_of, mission_mod.looking.find = pose_of, find
    try:
        m.ground(names[0])
    finally:
        mission_mod.pose_of, mission_mod.looking.find = old

    # the independent account: walk the chain as far as PMK (after the looks) relates it
    want = []
    for i, o in enumerate(names):
        if i == n and top_on_floor:
            break
        if o == held:
            break  # a hand holds it: nothing to look for around it, nor above it
        if i < n and links[i][1]:
            continue
        want.append(o)
        if i == n or not links[i][2]:
            break  # nothing found around it: the walk cannot go higher
    assert looks == want, (links, top_on_floor, looks)
    assert FLOOR_Z < 0.2


def test_a_target_on_the_floor_is_never_looked_around():
    m = Mission.__new__(Mission)
    m.k, m.x, m.say = SimpleNamespace(ask=lambda p, a: []), SimpleNamespace(held={}, eyes=SimpleNamespace(objects=[])), lambda line: None
    m.onto = None
    looks = []
    old = mission_mod.pose_of, mission_mod.looking.find
    mission_mod.pose_of = lambda k, o: Pose(position=(0, 0, 0), lo=(0, 0, 0.0), hi=(1, 1, 0.7))
    mission_mod.looking.find = lambda *a, **kw: looks.append(a) or {}
    try:
        m.ground("table")
    finally:
        mission_mod.pose_of, mission_mod.looking.find = old
    assert looks == []

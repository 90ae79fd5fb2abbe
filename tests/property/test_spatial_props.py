"""Random scenes: the spatial predicate agrees with Table 1 computed independently here,
including the boundary cases at the tolerances.

"on" is Table 1's rule for the nearest support (docs/reasoning.md): on(a, b) does not hold
when a third box c stands between, i.e. holds a's footprint and has its bottom between b's top
and a's bottom (each within the contact tolerance): a glass in a box with a 1 cm floor is not
also on the table under the box."""

from __future__ import annotations

import itertools
import math

from hypothesis import given, settings, strategies as st
from rdflib import Graph, Literal, Namespace, URIRef

from pmk_net.reasoning import Context, answer
from pmk_net.vocab import PMK, RDF, RDFS, individual

WORLD = "props"
EX = Namespace("https://example.org/props#")
ONTO = Graph()
ONTO.add((EX.Crate, RDFS.subClassOf, PMK.Artifact))
CRATE = (0.25, 0.125, 0.0625)  # a class-level size, stated on the class (punning)
for p, v in zip((PMK.width, PMK.depth, PMK.height), CRATE):
    ONTO.add((EX.Crate, p, Literal(v)))

coord = st.floats(-1.0, 1.0, allow_nan=False).map(lambda v: round(v, 3))
length = st.floats(0.01, 0.6, allow_nan=False).map(lambda v: round(v, 3))
yaws = st.one_of(st.just(0.0), st.floats(-math.pi, math.pi, allow_nan=False))
tols = st.sampled_from([0.0, 0.001, 0.005, 0.01, 0.02])


@st.composite
def objects(draw):
    kind = draw(st.sampled_from(["box", "round", "class", "aabb"]))
    pos = (draw(coord), draw(coord), draw(st.sampled_from([0.0, 0.1, 0.2, 0.3])))
    if kind == "aabb":
        lo = (pos[0], pos[1], pos[2])
        return {"kind": kind, "aabb": lo + (lo[0] + draw(length), lo[1] + draw(length),
                                           lo[2] + draw(length))}
    size = {"box": (draw(length), draw(length), draw(length)), "class": CRATE}.get(kind)
    if kind == "round":
        d = draw(length)
        size = (d, d, draw(length))
    return {"kind": kind, "pos": pos, "yaw": draw(yaws), "size": size}


@st.composite
def scenes(draw, min_size=2, max_size=10):
    """Objects, some stacked on another (bottom at its top, give or take a little)."""
    objs = draw(st.lists(objects(), min_size=min_size, max_size=max_size))
    for i, o in enumerate(objs):
        if i and o["kind"] != "aabb" and draw(st.booleans()):
            under = box(draw(st.sampled_from(objs[:i])))
            jitter = draw(st.sampled_from([-0.02, -0.01, -0.005, 0.0, 0.005, 0.01, 0.02]))
            o["pos"] = ((under[0] + under[3]) / 2 + draw(st.sampled_from([0.0, 0.05, -0.1])),
                        (under[1] + under[4]) / 2, under[5] + jitter)
    return objs


def graph_of(objs) -> Graph:
    g = Graph()
    for i, o in enumerate(objs):
        s = URIRef(individual(WORLD, f"o{i}"))
        if o["kind"] == "aabb":
            g.add((s, RDF.type, PMK.Artifact))
            props = (PMK.aabbMinX, PMK.aabbMinY, PMK.aabbMinZ, PMK.aabbMaxX, PMK.aabbMaxY,
                     PMK.aabbMaxZ)
            for p, v in zip(props, o["aabb"]):
                g.add((s, p, Literal(float(v))))
            continue
        g.add((s, RDF.type, EX.Crate if o["kind"] == "class" else PMK.Artifact))
        for p, v in zip((PMK.positionX, PMK.positionY, PMK.positionZ), o["pos"]):
            g.add((s, p, Literal(float(v))))
        g.add((s, PMK.yaw, Literal(float(o["yaw"]))))
        if o["kind"] == "box":
            for p, v in zip((PMK.width, PMK.depth, PMK.height), o["size"]):
                g.add((s, p, Literal(float(v))))
        elif o["kind"] == "round":
            g.add((s, PMK.diameter, Literal(float(o["size"][0]))))
            g.add((s, PMK.height, Literal(float(o["size"][2]))))
    return g


def box(o) -> tuple:
    """The AABB: the four footprint corners turned by yaw (a disc keeps its extent)."""
    if o["kind"] == "aabb":
        return o["aabb"]
    w, d, h = o["size"]
    x, y, z = o["pos"]
    if o["kind"] == "round":
        return (x - w / 2, y - d / 2, z, x + w / 2, y + d / 2, z + h)
    c, s = math.cos(o["yaw"]), math.sin(o["yaw"])
    xs = [x + cx * c - cy * s for cx in (-w / 2, w / 2) for cy in (-d / 2, d / 2)]
    ys = [y + cx * s + cy * c for cx in (-w / 2, w / 2) for cy in (-d / 2, d / 2)]
    return (min(xs), min(ys), z, max(xs), max(ys), z + h)


def table1(A, B, tw, tc, to):
    """Truth of each relation, and the distance of the closest condition to its threshold."""
    margins = []

    def ge(a, b):  # a >= b, remembering how close it was
        margins.append(abs(a - b))
        return a >= b

    within = all(ge(A[k], B[k] - tw) and ge(B[k + 3] + tw, A[k + 3]) for k in (0, 1))
    over = [ge(B[k + 3] - to, A[k]) and A[k] != B[k + 3] - to and
            ge(A[k + 3] - to, B[k]) and B[k] != A[k + 3] - to for k in range(3)]
    on = within and ge(tc, abs(A[2] - B[5]))
    inside = within and over[2]
    right = over[1] and over[2] and ge(A[0], B[3] - tc)
    left = over[1] and over[2] and ge(B[0] + tc, A[3])
    return {"on": on, "inside": inside, "right": right, "left": left}, min(margins)


def stands_between(C, A, B, tw, tc):
    """Whether C holds A's footprint with its bottom from B's top down to A's bottom, and the
    distance of the closest condition to its threshold."""
    conds = [(A[k], C[k] - tw) for k in (0, 1)] + [(C[k + 3] + tw, A[k + 3]) for k in (0, 1)]
    conds += [(C[2], B[5] - tc), (A[2] + tc, C[2])]
    return all(x >= y for x, y in conds), min(abs(x - y) for x, y in conds)


def expected(objs, tw, tc, to, exact: bool):
    out, unsure = set(), set()
    boxes = [box(o) for o in objs]
    for i, j in itertools.permutations(range(len(objs)), 2):
        truth, margin = table1(boxes[i], boxes[j], tw, tc, to)
        if truth["on"]:
            for k in set(range(len(objs))) - {i, j}:
                held, m = stands_between(boxes[k], boxes[i], boxes[j], tw, tc)
                margin = min(margin, m)
                truth["on"] = truth["on"] and not held
        pair = (str(URIRef(individual(WORLD, f"o{i}"))), str(URIRef(individual(WORLD, f"o{j}"))))
        if not exact and margin < 1e-9:
            unsure.add(pair)  # a rounding ulp away from a threshold: either answer is right
            continue
        out |= {(pair[0], r, pair[1]) for r, holds in truth.items() if holds}
    return out, unsure


def got(objs, tw, tc, to, **args):
    ctx = Context(WORLD, ONTO, graph_of(objs))
    ans = answer(ctx, "spatial", {"tol_within": tw, "tol_contact": tc, "tol_overlap": to, **args})
    return {(a["subject"], a["relation"], a["object"]) for a in ans.answers}


@settings(max_examples=100, deadline=None)
@given(scenes(), tols, tols, tols)
def test_random_scenes_agree_with_table_1(objs, tw, tc, to):
    exact = all(o.get("yaw", 0.0) == 0.0 or o["kind"] == "round" for o in objs)
    want, unsure = expected(objs, tw, tc, to, exact)
    have = {t for t in got(objs, tw, tc, to) if (t[0], t[2]) not in unsure}
    assert have == want


@settings(max_examples=60, deadline=None)
@given(scenes(max_size=8), st.sampled_from(["on", "inside", "left", "right"]))
def test_filters_select_from_the_full_answer(objs, rel):
    full = got(objs, 0.01, 0.01, 0.01)
    subject = str(URIRef(individual(WORLD, "o0")))
    part = got(objs, 0.01, 0.01, 0.01, subject="o0", relation=rel)
    assert part == {t for t in full if t[0] == subject and t[1] == rel}


# Boundary cases on dyadic numbers (exact in binary), so "at the tolerance" is exact.
T = 2.0 ** -7           # the tolerance, 0.0078125 m
EPS = 2.0 ** -20


def _pair(dx=0.0, dz=0.0, yaw=0.0, size=(0.25, 0.25, 0.25)):
    base = {"kind": "box", "pos": (0.0, 0.0, 0.0), "yaw": 0.0, "size": (0.5, 0.5, 0.25)}
    top = {"kind": "box", "pos": (dx, 0.0, 0.25 + dz), "yaw": yaw, "size": size}
    return [top, base]


@given(st.sampled_from([-T - EPS, -T, 0.0, T, T + EPS]))
def test_on_at_the_contact_tolerance(gap):
    rels = got(_pair(dz=gap), T, T, T)
    want, _ = expected(_pair(dz=gap), T, T, T, exact=True)
    assert rels == want
    on = any(r == "on" for _, r, _ in rels)
    assert on is (abs(gap) <= T)


@given(st.sampled_from([0.125 - EPS, 0.125, 0.125 + T, 0.125 + T + EPS]))
def test_within_at_the_within_tolerance(dx):
    # the top box (0.25 wide) over the base (0.5 wide): it sticks out by dx - 0.125
    rels = got(_pair(dx=dx), T, T, T)
    assert rels == expected(_pair(dx=dx), T, T, T, exact=True)[0]
    assert any(r == "on" for _, r, _ in rels) is (dx - 0.125 <= T)


@given(st.sampled_from([0.375 - T - EPS, 0.375 - T, 0.375 - T + EPS, 0.375]))
def test_right_and_overlap_at_the_tolerances(dx):
    # side by side on the floor: the left box [-0.25, 0.25], the other [dx-0.125, dx+0.125]
    objs = [{"kind": "box", "pos": (dx, 0.0, 0.0), "yaw": 0.0, "size": (0.25, 0.25, 0.25)},
            {"kind": "box", "pos": (0.0, 0.0, 0.0), "yaw": 0.0, "size": (0.5, 0.5, 0.25)}]
    rels = got(objs, T, T, T)
    assert rels == expected(objs, T, T, T, exact=True)[0]
    right = (str(URIRef(individual(WORLD, "o0"))), "right", str(URIRef(individual(WORLD, "o1"))))
    assert (right in rels) is (dx - 0.125 >= 0.25 - T)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(*[st.floats(-1, 1)] * 3, *[st.floats(0, 0.5)] * 3), min_size=1,
                max_size=30), st.integers(1, 50), tols)
def test_pruned_pair_search_equals_the_full_matrices_in_any_block_size(rows, block, tol):
    import numpy as np
    from pmk_net.reasoning import geometry

    lo = np.array([r[:3] for r in rows])
    boxes = np.hstack([lo, lo + np.array([r[3:] for r in rows])])
    same = np.eye(len(rows), dtype=bool)
    t = geometry.Tolerances(tol, tol, tol)
    full = geometry.relation_matrices(boxes, boxes, t, same)
    i, j = geometry._meeting(boxes, boxes, t.within, same, block=block)
    whole_i, whole_j = geometry._meeting(boxes, boxes, t.within, same)
    assert sorted(zip(i.tolist(), j.tolist())) == sorted(zip(whole_i.tolist(), whole_j.tolist()))
    pairs = geometry.relation_pairs(boxes, boxes, t, same)
    for rel, m in full.items():
        assert set(zip(*(x.tolist() for x in pairs[rel]))) == set(map(tuple, np.argwhere(m).tolist()))


def _stack(c_bottom_dz=0.0, a_bottom_dz=T, c_height=0.125, c_wide=0.375):
    """A table (top 0.25), a box c over it and a glass a standing within c's footprint."""
    table = {"kind": "box", "pos": (0.0, 0.0, 0.0), "yaw": 0.0, "size": (0.5, 0.5, 0.25)}
    c = {"kind": "box", "pos": (0.0, 0.0, 0.25 + c_bottom_dz), "yaw": 0.0,
         "size": (c_wide, c_wide, c_height)}
    a = {"kind": "box", "pos": (0.0, 0.0, 0.25 + a_bottom_dz), "yaw": 0.0,
         "size": (0.0625, 0.0625, 0.25)}
    return [a, c, table]


@given(st.sampled_from([-T - EPS, -T, 0.0, T / 2, T]), st.sampled_from([0.0, T / 2, T]),
       st.sampled_from([0.125, T / 2]), st.sampled_from([0.375, 0.03125]))
def test_on_only_the_nearest_support(c_dz, a_dz, c_height, c_wide):
    objs = _stack(c_dz, a_dz, c_height, c_wide)
    rels = got(objs, T, T, T)
    assert rels == expected(objs, T, T, T, exact=True)[0]
    a, c, table = (str(URIRef(individual(WORLD, f"o{i}"))) for i in range(3))
    # c stands between when it rests on the table (its bottom no lower than the table's top
    # less the tolerance, no higher than the glass's bottom plus it) and holds the glass's footprint
    held = c_wide >= 0.0625 and -T <= c_dz <= a_dz + T
    assert ((a, "on", table) in rels) is (not held)
    if held and c_height > 2 * T:  # a deep box: the glass is inside it, and on nothing
        assert (a, "inside", c) in rels and not any(s == a and r == "on" for s, r, _ in rels)

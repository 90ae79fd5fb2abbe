"""The paper's DL definitions, as SPARQL, agree with the predicates on both case scenes."""

from __future__ import annotations

import pytest

from pmk_net.reasoning import answer
from pmk_net.reasoning.definitions import run_definition
from pmk_net.vocab import IOC
from test_reasoning_scene import CASE1, CASE2, context, w

CASES = pytest.mark.parametrize("objects", [CASE1, CASE2], ids=["wine", "coffee"])


@CASES
def test_run_fixed_node(objects):
    ctx = context(objects)
    rows = run_definition(ctx, "RunFixedNode", property=str(IOC.Location))
    by_pred = {(a["sensor"], p) for a in answer(ctx, "perception",
                                                {"property": str(IOC.Location)}).answers
               for p in a["process"]}
    assert {(r["sensor"], r["process"]) for r in rows} == by_pred
    fixed = [r for r in rows if r["sensor"] == str(IOC.FixedCamera)]
    assert fixed and fixed[0]["process"] == str(IOC.FixedCameraNode)


@CASES
def test_occupied_placement_region_candidates(objects):
    ctx = context(objects)
    rows = {(r["surface"], r["region"]) for r in run_definition(ctx, "OccupiedPlacementRegion")}
    some = answer(ctx, "occupied-placement-region", {}).answers
    assert {(a["surface"], a["region"]) for a in some} <= rows
    for surface, region in rows:
        one = answer(ctx, "occupied-placement-region", {"region": region}).answers
        assert surface in {a["surface"] for a in one}


@CASES
def test_pickup(objects):
    ctx = context(objects)
    drinks = [i for i, cls, *_ in objects if cls in ("WineGlass", "Can", "Cup")]
    for ident in drinks:
        rows = run_definition(ctx, "Pickup", artifact=str(w(ident)))
        pick, = answer(ctx, "feasible", {"artifact": ident, "action": "pick"}).answers
        assert {r["arm"] for r in rows} == set(pick["arms"]), ident
        assert {r["approach"][0] for r in rows} == set(pick["approaches"]), ident


@CASES
def test_manipulation_constraints(objects):
    ctx = context(objects)
    for ident, *_ in objects:
        rows = run_definition(ctx, "ManipulationConstraints", artifact=str(w(ident)))
        mc, = answer(ctx, "manipulation-constraints", {"artifact": ident}).answers
        for key in ("material", "mass", "friction", "damping", "restitution"):
            assert {r.get(key) for r in rows} == {mc[key]}, (ident, key)
        assert {r["region"] for r in rows if "region" in r} == \
            {m["region"] for m in mc["manipulation_regions"]}

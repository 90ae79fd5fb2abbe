"""Temporal context: Allen's before, after, meets and overlaps between validity intervals.

An interval is ``(start_ns, end_ns)``, end None while it still holds. ``a`` and ``b`` name
either a fact (``{"subject", "predicate", "object"?}``, the object a term of PROTOCOL.md §3)
whose intervals the replica's history keeps, or a spatial relation (``{"subject", "relation",
"object"}``): the intervals of the asserted pmk:on/inside/rightOf/leftOf fact when an agent
asserted it, else recomputed by replaying both artifacts' pose facts through time.

>>> allen((0, 5), (7, 9), 0), allen((0, 5), (5, 9), 0), allen((0, 6), (5, None), 0)
(['before'], ['meets'], ['overlaps'])
"""

from __future__ import annotations

import math
from typing import Callable

import numpy as np
from rdflib import Literal, URIRef

from pmk_net.errors import BadArguments, MissingFact
from pmk_net.knowledge.budget import Budget
from pmk_net.reasoning.args import Arg, resolve
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.geometry import RELATIONS, Tolerances, boxes_from_pose, relation_matrices
from pmk_net.reasoning.kb import Kb, to_float
from pmk_net.reasoning.scene import AABB_PROPS, POSE_PROPS, size_of
from pmk_net.reasoning.spatial import between
from pmk_net.vocab import IOC, OWL, PMK, RDF, RDFS, XSD

__all__ = ["SPEC", "ALLEN", "allen", "run", "prepare", "fact_intervals", "relation_intervals", "sizes_of"]

ALLEN = ("before", "after", "meets", "overlaps")
SPEC = {"a": Arg("spec", required=True), "b": Arg("spec", required=True),
        "relation": Arg("choice", choices=ALLEN), "tol_ns": Arg("number", default=0)}
#: where an agent asserts a spatial relation as a fact, its own intervals are used
REL_IRI = {"on": PMK.on, "inside": PMK.inside, "right": PMK.rightOf, "left": PMK.leftOf}
_PREFIX = {"pmk:": str(PMK), "ioc:": str(IOC), "rdf:": str(RDF), "rdfs:": str(RDFS),
           "owl:": str(OWL), "xsd:": str(XSD)}


def allen(a: tuple, b: tuple, tol: float) -> list[str]:
    """The relations among ALLEN that hold from interval a to interval b."""
    a0, a1 = a[0], math.inf if a[1] is None else a[1]
    b0, b1 = b[0], math.inf if b[1] is None else b[1]
    out = []
    if a1 < b0 - tol:
        out.append("before")
    if a0 > b1 + tol:
        out.append("after")
    if abs(a1 - b0) <= tol:
        out.append("meets")
    if a0 < b0 - tol and b0 < a1 - tol and a1 < b1 - tol:
        out.append("overlaps")
    return out


def fact_intervals(history, s, p, o) -> list[tuple]:
    """(triple, start_ns, end_ns) of every fact matching (s, p, o), None a wildcard; ``history``
    is a FactHistory or its :meth:`~FactHistory.snapshot`."""
    if history is None:
        raise MissingFact("this replica", "fact history (Context.history) for temporal "
                                          "reasoning")
    items = history.snapshot() if hasattr(history, "snapshot") else history
    # subjects and predicates are IRIs: str's own == (C) tells them apart as well as rdflib's
    # (Python) __eq__, at a tenth of the cost over a 200,000-interval history
    eq = str.__eq__
    out = [(f, a, b) for f, a, b in items
           if (s is None or eq(f[0], s)) and (p is None or eq(f[1], p)) and (o is None or f[2] == o)]
    return sorted(out, key=lambda t: (t[1], str(t[0])))


def _now(fn: Callable):
    return fn()


def sizes_of(kb: Kb, subjects) -> dict:
    """Each artifact's size, or the sentence saying what is missing (an artifact's size does
    not change through time): what the sweep reads of the knowledge base, read once."""
    cache: dict = {}
    return {x: size_of(kb, x, [{} for _ in range(4)], cache) for x in subjects}


def _box_at(kb: Kb, x, state: dict, sizes: dict):
    box = [to_float(state.get(p)) for p in AABB_PROPS]
    if all(v is not None for v in box):
        return np.array(box)
    pos = [to_float(state.get(p)) for p in POSE_PROPS]
    if any(v is None for v in pos):
        return None
    size = sizes[x]
    if isinstance(size, str):
        raise MissingFact(kb.name(x), size)
    return boxes_from_pose([pos], [to_float(state.get(PMK.yaw)) or 0.0], [size[0]],
                           [size[1]])[0]


def _other_box(kb: Kb, x, state: dict, sizes: dict):
    """A third artifact's box, or None when its pose or size is not known (then it is not
    between anything)."""
    try:
        return _box_at(kb, x, state, sizes)
    except MissingFact:
        return None


def relation_intervals(kb: Kb, history, s, rel: str, o, tol: Tolerances, budget: Budget | None = None,
                       on_loop: Callable | None = None) -> list[tuple]:
    """When ``s rel o`` held, replaying the artifacts' pose facts through time (for ``on``,
    every located artifact's: one standing between them, e.g. a box, makes it not hold, as
    in the spatial answer). One sweep over the pose facts' starts and ends in time order; a
    box is recomputed only when its artifact's pose changed. ``history`` is a FactHistory or
    its snapshot; ``budget`` is checked as the sweep goes; ``on_loop(fn)`` runs ``fn`` where
    the knowledge base may be read (the sizes, read once)."""
    props = set(POSE_PROPS + AABB_PROPS + (PMK.yaw,))
    events = []  # (time, 0 = an end / 1 = a start, subject, predicate, object)
    items = history.snapshot() if hasattr(history, "snapshot") else history
    for (x, p, v), a, b in items:
        if p in props and (rel == "on" or x in (s, o)):
            events.append((a, 1, x, p, v))
            if b is not None:
                events.append((b, 0, x, p, v))
    if budget is not None:
        budget.check()
    events.sort(key=lambda e: (e[0], e[1]))  # at one instant, what ends goes before what starts
    subjects = {e[2] for e in events}
    sizes = (on_loop or _now)(lambda: sizes_of(kb, subjects))
    state: dict = {}
    boxes: dict = {}
    out, start, i, steps = [], None, 0, 0
    while i < len(events):
        steps += 1
        if budget is not None and steps % 512 == 0:
            budget.check()
        t, changed = events[i][0], set()
        while i < len(events) and events[i][0] == t:
            _, starts, x, p, v = events[i]
            now = state.setdefault(x, {})
            if starts:
                now[p] = v
            elif now.get(p) == v:
                del now[p]
            changed.add(x)
            i += 1
        for x in changed:
            boxes[x] = (_box_at if x in (s, o) else _other_box)(kb, x, state[x], sizes)
        pair = [boxes.get(s), boxes.get(o)]
        holds = all(b is not None for b in pair) and bool(
            relation_matrices(pair[0][None, :], pair[1][None, :], tol)[rel][0, 0])
        if holds and rel == "on":
            rest = [b for x, b in boxes.items() if b is not None and x not in (s, o)]
            if rest:
                holds = between(np.array(pair + rest), np.array([0]), np.array([1]), tol)[0] < 0
        if holds and start is None:
            start = t
        elif not holds and start is not None:
            out.append(((s, URIRef(rel), o), start, t))
            start = None
    if start is not None:
        out.append(((s, URIRef(rel), o), start, None))
    return out


def _term(kb: Kb, world: str, v, name: str):
    """A term as PROTOCOL.md §3 writes it; also ``pmk:x`` and bare ids of the world."""
    if isinstance(v, bool) or isinstance(v, (int, float)):
        return Literal(v)
    if isinstance(v, list) and v and isinstance(v[0], str) and len(v) <= 3:
        if len(v) == 1 or (len(v) == 2 and v[1] == str(XSD.string)):
            return Literal(v[0])
        if len(v) == 2 and isinstance(v[1], str):
            return Literal(v[0], datatype=URIRef(v[1]))
        if len(v) == 3 and v[1] is None and isinstance(v[2], str):
            return Literal(v[0], lang=v[2])
    if not isinstance(v, str):
        raise BadArguments(f"temporal: {name!r} is not a term of PROTOCOL.md §3: {v!r}")
    for pre, ns in _PREFIX.items():
        if v.startswith(pre):
            return URIRef(ns + v[len(pre):])
    return resolve(v, world, kb, name, must_exist=False)


def _spec_of(ctx, kb: Kb, spec: object, name: str) -> tuple:
    """``("fact", s, p, o)`` or ``("relation", s, rel, o)``: what ``spec`` names, resolved."""
    if not isinstance(spec, dict) or "subject" not in spec:
        raise BadArguments(f"temporal: {name!r} must be a map with 'subject' and 'predicate' "
                           f"(a fact) or 'relation' and 'object' (a spatial relation)")
    extra = sorted(set(spec) - {"subject", "predicate", "object", "relation"})
    if extra:
        raise BadArguments(f"temporal: {name!r} has unknown keys {extra}")
    s = resolve(spec["subject"], ctx.world, kb, f"{name}.subject")
    if "relation" in spec:
        if spec["relation"] not in RELATIONS or "object" not in spec:
            raise BadArguments(f"temporal: {name!r}.relation must be one of "
                               f"{', '.join(RELATIONS)}, with an 'object'")
        return "relation", s, spec["relation"], resolve(spec["object"], ctx.world, kb, f"{name}.object")
    if "predicate" not in spec:
        raise BadArguments(f"temporal: {name!r} needs 'predicate' or 'relation'")
    p = _term(kb, ctx.world, spec["predicate"], f"{name}.predicate")
    o = _term(kb, ctx.world, spec["object"], f"{name}.object") if "object" in spec else None
    return "fact", s, p, o


def _intervals(kb: Kb, items: list, spec: tuple, budget: Budget | None, on_loop: Callable | None) -> list[tuple]:
    kind, s, x, o = spec
    if kind == "fact":
        return fact_intervals(items, s, x, o)
    asserted = fact_intervals(items, s, REL_IRI[x], o)
    return asserted or relation_intervals(kb, items, s, x, o, Tolerances(), budget, on_loop)


def _show(kb: Kb, iv: tuple) -> str:
    (s, p, o), a, b = iv
    return f"{kb.name(s)} {kb.name(p)} {kb.name(o)} [{a}, {'now' if b is None else b})"


def prepare(ctx, kb: Kb, args: dict) -> Callable[[Budget | None, Callable | None], Answer]:
    """Read what the answer needs now (the specs, a snapshot of the history) and return the
    work, ``job(budget, on_loop)``, which may run on another thread while the replica moves on."""
    if ctx.history is None:
        fact_intervals(None, None, None, None)  # raises MissingFact
    spec_a, spec_b = _spec_of(ctx, kb, args["a"], "a"), _spec_of(ctx, kb, args["b"], "b")
    h = ctx.history
    if spec_a[0] == spec_b[0] == "fact" and hasattr(h, "of"):  # two facts: their intervals only
        items = (h.of(spec_a[1], spec_a[2]), h.of(spec_b[1], spec_b[2]))
    else:
        items = (h.snapshot(),) * 2
    return lambda budget, on_loop: _answer(kb, args, items, spec_a, spec_b, budget, on_loop)


def run(ctx, kb: Kb, args: dict) -> Answer:
    return prepare(ctx, kb, args)(None, None)


def _answer(kb: Kb, args: dict, items: tuple, spec_a: tuple, spec_b: tuple, budget: Budget | None,
            on_loop: Callable | None) -> Answer:
    a = _intervals(kb, items[0], spec_a, budget, on_loop)
    b = _intervals(kb, items[1], spec_b, budget, on_loop)
    wanted = [args["relation"]] if args["relation"] else list(ALLEN)
    answers, lines = [], []
    for ia in a:
        if budget is not None:
            budget.check()
        for ib in b:
            for rel in allen(ia[1:], ib[1:], args["tol_ns"]):
                if rel in wanted:
                    answers.append({"a": {"start_ns": ia[1], "end_ns": ia[2]}, "relation": rel,
                                    "b": {"start_ns": ib[1], "end_ns": ib[2]}})
                    lines.append(f"{_show(kb, ia)} {rel} {_show(kb, ib)}")
    if not a or not b:
        lines.append(f"no interval for {'a' if not a else 'b'} in the history")
    elif not answers:
        lines.append("no pair of intervals is in the relation asked")
    return Answer(answers, lines)

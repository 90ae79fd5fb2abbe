"""The spatial situation (paper Table 1): on, inside, left, right between located artifacts.

"right" means greater world x: an observer facing +y has +x on the right (the authors'
Prolog orders by x and compares the y and z ranges). "on" is Table 1's rule for the nearest
support only: a on b is dropped when a third artifact stands between them (its footprint
holds a's, its bottom lies between b's top and a's bottom), e.g. a glass in a box whose 1 cm
floor is within the contact tolerance of the table is on nothing but inside the box
(docs/reasoning.md, "Which support a thing is on").

>>> from rdflib import Graph, Literal, URIRef
>>> from pmk_net.vocab import PMK
>>> g = Graph()
>>> for name, z in (("table", 0.0), ("cup", 0.7)):
...     x = URIRef(f"https://w3id.org/pmk-net/world/w/{name}")
...     for p, v in [(PMK.positionX, 0.0), (PMK.positionY, 0.0), (PMK.positionZ, z),
...                  (PMK.width, 1.0 - z), (PMK.depth, 1.0 - z), (PMK.height, 0.7)]:
...         _ = g.add((x, p, Literal(v)))
>>> [(a["subject"][-3:], a["relation"], a["object"][-5:])
...  for a in run(None, Kb(g, Graph(), "w"), {**{k: a.default for k, a in SPEC.items()}}).answers]
[('cup', 'on', 'table')]
"""

from __future__ import annotations

import numpy as np

from pmk_net.errors import MissingFact
from pmk_net.reasoning.args import Arg
from pmk_net.reasoning.context import Answer
from pmk_net.reasoning.geometry import RELATIONS, Tolerances, relation_pairs
from pmk_net.reasoning.kb import Kb
from pmk_net.reasoning.scene import Located, locate

__all__ = ["SPEC", "run", "EXPLAIN_LIMIT", "rows_of", "between"]

_T = Tolerances()
SPEC = {
    "subject": Arg("individual"),
    "relation": Arg("choice", choices=RELATIONS),
    "object": Arg("individual"),
    "tol_within": Arg("number", default=_T.within),
    "tol_contact": Arg("number", default=_T.contact),
    "tol_overlap": Arg("number", default=_T.overlap),
}
EXPLAIN_LIMIT = 100

RULES = {
    "on": "x and y ranges of the subject within the object's (±{w}), "
          "subject's bottom within {c} of the object's top, and no third artifact between "
          "(its x and y ranges holding the subject's, its bottom from the object's top − {c} "
          "up to the subject's bottom + {c})",
    "inside": "x and y ranges of the subject within the object's (±{w}), "
              "z ranges overlapping by more than {o}",
    "right": "subject's min x ≥ object's max x − {c}, y and z ranges overlapping by more than {o}",
    "left": "subject's max x ≤ object's min x + {c}, y and z ranges overlapping by more than {o}",
}


def _fmt(lo: float, hi: float) -> str:
    return f"[{lo:.3f}, {hi:.3f}]"


def _why(rel: str, a: np.ndarray, b: np.ndarray) -> str:
    xs = f"x {_fmt(a[0], a[3])} vs {_fmt(b[0], b[3])}"
    ys = f"y {_fmt(a[1], a[4])} vs {_fmt(b[1], b[4])}"
    if rel == "on":
        return f"{xs}, {ys}, bottom {a[2]:.3f} meets top {b[5]:.3f}"
    zs = f"z {_fmt(a[2], a[5])} vs {_fmt(b[2], b[5])}"
    return f"{xs}, {ys}, {zs}"


def between(boxes: np.ndarray, ii: np.ndarray, jj: np.ndarray, tol: Tolerances,
            block: int = 1 << 22) -> np.ndarray:
    """For each pair (``ii[k]`` on ``jj[k]``), the row of a third box standing between, or -1.

    c stands between a and b when a's x and y ranges lie within c's (± ``tol.within``) and
    b.max_z − ``tol.contact`` ≤ c.min_z ≤ a.min_z + ``tol.contact``: c rests on b (or higher)
    and a rests in or on c, so c, not b, is what a stands on. Pairs × boxes, a block at a time.

    >>> table, box, glass = [0, 0, 0, 1, 1, .765], [.2, .2, .765, .5, .5, .915], [.3, .3, .775, .35, .35, .975]
    >>> between(np.array([table, box, glass]), np.array([2, 1]), np.array([0, 0]), Tolerances()).tolist()
    [1, -1]
    """
    out = np.full(len(ii), -1, dtype=np.intp)
    rows = max(1, block // max(1, len(boxes)))
    C, tw, tc = boxes, tol.within, tol.contact
    for start in range(0, len(ii), rows):
        i, j = ii[start:start + rows], jj[start:start + rows]
        A, B = boxes[i], boxes[j]
        holds = ((A[:, 0, None] >= C[None, :, 0] - tw) & (A[:, 3, None] <= C[None, :, 3] + tw)
                 & (A[:, 1, None] >= C[None, :, 1] - tw) & (A[:, 4, None] <= C[None, :, 4] + tw)
                 & (C[None, :, 2] >= B[:, 5, None] - tc) & (C[None, :, 2] <= A[:, 2, None] + tc))
        k = np.arange(len(i))
        holds[k, i] = False
        holds[k, j] = False
        out[start:start + rows] = np.where(holds.any(axis=1), holds.argmax(axis=1), -1)
    return out


def rows_of(loc: Located, kb: Kb, iri, role: str) -> np.ndarray:
    """The row of one named individual, or MissingFact saying what it lacks."""
    if iri is None:
        return np.arange(len(loc.iris))
    idx = loc.index().get(iri)
    if idx is None:
        what = loc.skipped.get(iri) or _missing_pose(kb, iri)
        raise MissingFact(kb.name(iri), f"box for {role}: {what}")
    return np.array([idx])


def _nearest_supports(kb: Kb, loc: Located, pairs: list, tol: Tolerances, lines: list) -> list:
    """The on pairs with nothing between; each dropped one explained (up to a limit)."""
    if not pairs:
        return pairs
    ii, jj = (np.array(x, dtype=np.intp) for x in zip(*pairs))
    mid = between(loc.boxes, ii, jj, tol)
    dropped = [(a, b, c) for (a, b), c in zip(pairs, mid.tolist()) if c >= 0]
    for a, b, c in dropped[:EXPLAIN_LIMIT // 4]:
        lines.append(f"{kb.name(loc.iris[a])} not on {kb.name(loc.iris[b])}: "
                     f"{kb.name(loc.iris[c])} stands between (bottom {loc.boxes[c][2]:.3f}, "
                     f"top of {kb.name(loc.iris[b])} {loc.boxes[b][5]:.3f}, "
                     f"bottom of {kb.name(loc.iris[a])} {loc.boxes[a][2]:.3f})")
    return [p for p, c in zip(pairs, mid.tolist()) if c < 0]


def _missing_pose(kb: Kb, iri) -> str:
    located = locate(kb, only={iri})
    if located.skipped.get(iri):
        return located.skipped[iri]
    if located.iris:
        return "it is a robot, sensor or region, not an artifact"
    return "no pmk:positionX/Y/Z and no pmk:aabb* facts"


def run(ctx, kb: Kb, args: dict) -> Answer:
    tol = Tolerances(args["tol_within"], args["tol_contact"], args["tol_overlap"])
    loc = locate(kb)
    a_idx = rows_of(loc, kb, args["subject"], "subject")
    b_idx = rows_of(loc, kb, args["object"], "object")
    found = relation_pairs(loc.boxes[a_idx], loc.boxes[b_idx], tol)
    rels = [args["relation"]] if args["relation"] else list(RELATIONS)
    names = [str(i) for i in loc.iris]
    a_rows, b_rows = a_idx.tolist(), b_idx.tolist()
    lines = [f"{rel}(a, b): " + RULES[rel].format(w=tol.within, c=tol.contact, o=tol.overlap)
             for rel in rels]
    answers: list[dict] = []
    for rel in rels:
        ii, jj = found[rel]
        pairs = [(a_rows[i], b_rows[j]) for i, j in zip(ii.tolist(), jj.tolist())
                 if a_rows[i] != b_rows[j]]  # nothing is related to itself
        if rel == "on":
            pairs = _nearest_supports(kb, loc, pairs, tol, lines)
        for a, b in pairs[:max(0, EXPLAIN_LIMIT - len(answers))]:
            lines.append(f"{kb.name(loc.iris[a])} {rel} {kb.name(loc.iris[b])}: "
                         + _why(rel, loc.boxes[a], loc.boxes[b]))
        answers.extend({"subject": names[a], "relation": rel, "object": names[b]}
                       for a, b in pairs)
    if len(answers) > EXPLAIN_LIMIT:
        lines.append(f"... and {len(answers) - EXPLAIN_LIMIT} more relations")
    boxes_from = {"pose": 0, "aabb": 0}
    for h in loc.how:
        boxes_from[h] += 1
    lines.append(f"boxes of {len(loc.iris)} artifacts: {boxes_from['pose']} from pose and "
                 f"size, {boxes_from['aabb']} from asserted pmk:aabb*")
    for iri, why in sorted(loc.skipped.items(), key=lambda kv: str(kv[0]))[:20]:
        lines.append(f"left out {kb.name(iri)}: {why}")
    if not answers:
        lines.append("no pair satisfies the rule")
    return Answer(answers, lines)

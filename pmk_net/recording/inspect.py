"""Offline questions to a recording: the time ``--at`` names, the knowledge an agent held, the
difference between two states, a Turtle/TriG export, and any predicate asked of a rebuilt state.
"""

from __future__ import annotations

import re
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from pmk_net.errors import BadArguments
from pmk_net.recording.load import Recording
from pmk_net.recording.rebuild import State, state_at, state_at_vv
from pmk_net.wire.codec import Triple, canonical_line

__all__ = ["parse_at", "knowledge_of", "diff", "Diff", "write_rdf", "ask", "parse_args", "ask_from_checkpoint"]

_REL = re.compile(r"(start|end)?\s*([+-]\s*[0-9.]+(?:e[+-]?[0-9]+)?)?\s*s?\Z")


def parse_at(text: str | None, rec: Any) -> int:
    """A receive time (ns) from ``end``, ``start``, seconds since the start (``12.5``),
    ``end-2`` (seconds before the end), or absolute nanoseconds (``…ns``, or 16 digits or more);
    ``rec`` is anything with ``start`` and ``end`` (a Recording, a checkpoint Scan)."""
    if text is None or text.strip() == "":
        return rec.end
    text = text.strip().lower()
    if text.endswith("ns") and text[:-2].isdigit():
        return int(text[:-2])
    if text.isdigit() and len(text) >= 16:
        return int(text)
    try:
        return rec.start + round(float(text) * 1e9)
    except ValueError:
        pass
    m = _REL.match(text)
    if not m or not (m.group(1) or m.group(2)):
        raise BadArguments(f"cannot read the time {text!r} (expected end, start, seconds since the "
                           "start such as 12.5, end-2, or absolute ns)")
    base = rec.end if m.group(1) != "start" else rec.start
    return base + round(float((m.group(2) or "0").replace(" ", "")) * 1e9)


def knowledge_of(rec: Recording, who: str, t: int) -> State:
    """What agent ``who`` held at ``t``: the others' graphs at its last digest's vv, and its own
    graph to its last delta recorded by ``t`` (an agent applies its own deltas before it sends
    them, so its last digest may lag its own graph by up to a digest period)."""
    digest = rec.digests_at(t).get(who)
    if digest is None:
        raise BadArguments(f"{who} published no digest by that time (agents with digests: "
                           f"{', '.join(sorted({g.agent for _, g in rec.digests})) or 'none'})")
    vv = dict(digest.vv)
    own = [d.seq for log_time, d in rec.deltas.get(who, ()) if log_time <= t]
    if own:
        vv[who] = max(vv.get(who, 0), max(own))
    return state_at_vv(rec, vv)


def state_for(rec: Recording, spec: str, at: int) -> State:
    """``spec`` is an agent name (its knowledge at ``at``) or a time for :func:`parse_at`."""
    if spec in rec.agents():
        return knowledge_of(rec, spec, at)
    return state_at(rec, parse_at(spec, rec))


@dataclass
class Diff:
    added: dict[str, list[Triple]]
    removed: dict[str, list[Triple]]

    def lines(self) -> list[str]:
        out = []
        for writer in sorted(set(self.added) | set(self.removed)):
            out.append(f"# graph of {writer}")
            out += [f"- {canonical_line(t)}" for t in self.removed.get(writer, ())]
            out += [f"+ {canonical_line(t)}" for t in self.added.get(writer, ())]
        return out

    def __bool__(self) -> bool:
        return any(self.added.values()) or any(self.removed.values())


def diff(a: State, b: State) -> Diff:
    """What each writer's graph gained and lost from ``a`` to ``b`` (sorted for reading)."""
    added, removed = {}, {}
    for w in sorted(set(a.writers) | set(b.writers)):
        ta, tb = a.triples(w), b.triples(w)
        if tb - ta:
            added[w] = sorted(tb - ta, key=canonical_line)
        if ta - tb:
            removed[w] = sorted(ta - tb, key=canonical_line)
    return Diff(added, removed)


def write_rdf(state: State, path: str | Path, functional: Any = ()) -> str:
    """TriG of every writer's graph for ``.trig``; else Turtle of the merged view."""
    path = Path(path)
    if path.suffix.lower() in (".trig", ".nq"):
        fmt = "trig" if path.suffix.lower() == ".trig" else "nquads"
        state.dataset().serialize(destination=str(path), format=fmt)
        return fmt
    graph = state.replica(functional).merged.graph
    _bind(graph)
    graph.serialize(destination=str(path), format="turtle")
    return "turtle"


def _bind(graph: Any) -> None:
    from pmk_net.vocab import IOC, PMK
    graph.bind("pmk", PMK)
    graph.bind("ioc", IOC)


def parse_args(pairs: tuple[str, ...] | list[str]) -> dict[str, str]:
    """``key=value`` words as a query's arguments (strings, as selector parameters are)."""
    out = {}
    for p in pairs:
        if "=" not in p:
            raise BadArguments(f"query argument {p!r} is not of the form key=value")
        k, v = p.split("=", 1)
        if not k:
            raise BadArguments(f"query argument {p!r} has no name")
        out[k] = v
    return out


def ask(state: State, predicate: str, args: dict[str, Any]) -> dict[str, Any]:
    """Answer ``predicate`` from the rebuilt state as an agent holding it would."""
    from pmk_net.knowledge.ontology import functional_properties, load_ontology
    from pmk_net.reasoning import Context, answer

    ontology = load_ontology()
    replica = state.replica(functional_properties(ontology))
    ctx = Context(world=state.world, ontology=ontology, facts=replica.merged.graph, history=replica.history)
    result = answer(ctx, predicate, args)
    return {"predicate": predicate, "vv": replica.vv(), "answers": result.answers,
            "explanation": result.explanation}


def ask_from_checkpoint(path: str | Path, at: str | None, predicate: str, args: dict[str, Any]
                        ) -> tuple[dict[str, Any], int, int] | None:
    """``ask`` at the time ``at`` names, rebuilt from the last checkpoint before it without
    reading the file's earlier chunks; (result, t, start of the recording), or None when the
    file has no checkpoint at or before that time (then the whole file is read)."""
    from pmk_net.recording.checkpoint import scan, state_near

    sc = scan(path)
    if not sc.checkpoints:
        return None
    t = parse_at(at, sc)
    got = state_near(sc, t)
    if got is None:
        return None
    state, info = got
    result = ask(state, predicate, args)
    result["rebuilt_from"] = info
    return result, t, sc.start

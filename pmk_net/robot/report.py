"""The paper-style account of a run (PMK §5.9): the questions, PMK's answers, the plan, the result."""

from __future__ import annotations

from typing import Callable

from pmk_net.planning.inquiry import Exchange
from pmk_net.planning.model import Plan, Step
from pmk_net.vocab import short

__all__ = ["answer_line", "print_transcript", "step_line", "print_plan"]


def _names(values) -> str:
    return ", ".join(short(v) for v in values) or "none"


def answer_line(e: Exchange) -> str:
    """One line saying what PMK answered, in the words of the predicate."""
    a = e.answers
    if e.predicate == "perception":
        return "; ".join(f"{short(x['sensor'])} runs {short(x.get('algorithm'))}" for x in a) or "no sensor"
    if e.predicate == "spatial":
        return "; ".join(f"{short(x['subject'])} {x['relation']} {short(x['object'])}"
                         for x in a if x.get("relation") in ("on", "inside")) or "no relation"
    if e.predicate == "robot-reachability-grasping":
        return _names(x["arm"] for x in a)
    if e.predicate == "robot-reachability-placement":
        return _names(x.get("label") or x["region"] for x in a)
    if e.predicate == "placement-region":
        return "; ".join(f"{x.get('label') or short(x['region'])} on {short(x.get('surface'))}"
                         + (f" (occupied by {_names(x['occupied_by'])})" if x.get("occupied_by") else " (free)")
                         for x in a if x.get("tagged_for")) or _names(x["region"] for x in a)
    if e.predicate == "feasible":
        return "; ".join(f"{x['action']}: {'feasible' if x['feasible'] else 'infeasible'}"
                         + ("" if x["feasible"] else f" ({_why(x)})") for x in a)
    if e.predicate == "manipulation-constraints":
        x = a[0] if a else {}
        parts = "; ".join(f"grasp {short(p.get('part'))} at {p.get('height')} m, {'/'.join(p.get('approach') or [])}"
                          for p in x.get("grasp_parts") or [])
        pushes = "; ".join(f"push at {m.get('height')} m" for m in x.get("manipulation_regions") or [])
        return (f"material {short(x.get('material'))}, mass {x.get('mass')} kg, friction "
                f"{x.get('friction')}" + (f"; {parts}" if parts else "") + (f"; {pushes}" if pushes else ""))
    return f"{len(a)} answers"


def _why(x: dict) -> str:
    bad = [r for r in x.get("reasons", []) if ">" in r or "no " in r]
    return "; ".join(bad[:2]) or "see explanation"


def print_transcript(exchanges: list[Exchange], say: Callable[[str], None]) -> None:
    step = None
    for e in exchanges:
        if e.predicate == "sparql":
            continue
        if e.step != step:
            step = e.step
            say(f"  Q {step}")
        say(f"    {e.question} -> {answer_line(e)}")


def step_line(i: int, s: Step) -> str:
    if s.action == "navigate":
        return f"{i}. navigate {short(s.robot)} to {short(s.target)}"
    if s.action == "serve":
        return f"{i}. serve {short(s.artifact)} to the customer"
    how = f" ({s.approach} grasp)" if s.approach else ""
    where = {"pick": "from", "place": "at", "push": "out of"}[s.action]
    return f"{i}. {s.action} {short(s.artifact)} {where} {short(s.location)} on {short(s.surface)} with {short(s.arm)}{how}"


def print_plan(plan: Plan, say: Callable[[str], None]) -> None:
    say(f"  plan ({len(plan)} steps, pyperplan A* + FF, {plan.seconds * 1000:.0f} ms): goal {short(plan.goal.artifact)}"
        + (" served" if plan.goal.served else f" on {short(plan.goal.surface)}"))
    for i, s in enumerate(plan.steps, 1):
        say("    " + step_line(i, s))

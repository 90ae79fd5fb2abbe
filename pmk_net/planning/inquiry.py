"""Asking PMK its questions and keeping the transcript (question, arguments, answers, why).

``ask(predicate, args)`` is any callable returning a reasoning :class:`Answer`, a reply map of
PROTOCOL.md §5 (``{"answers": [...], "explanation": [...]}``) or a bare list of answers: the
local replica (``lambda p, a: reasoning.answer(ctx, p, a)``) or a Zenoh query both fit.

>>> inq = Inquiry(lambda p, a: {"answers": [{"robot": "r", "arm": "a"}], "explanation": ["x"]})
>>> inq("robot-reachability-grasping", artifact="o")
[{'robot': 'r', 'arm': 'a'}]
>>> inq.transcript[0].question
'robot-reachability-grasping(artifact=o)'
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Callable

from pmk_net.errors import BadArguments
from pmk_net.vocab import short

__all__ = ["Exchange", "Inquiry", "term", "SPARQL_PREFIXES"]

SPARQL_PREFIXES = ("PREFIX pmk: <https://w3id.org/pmk-net/pmk#>\n"
                   "PREFIX ioc: <https://w3id.org/pmk-net/ioclab#>\n"
                   "PREFIX rdf: <http://www.w3.org/1999/02/22-rdf-syntax-ns#>\n"
                   "PREFIX rdfs: <http://www.w3.org/2000/01/rdf-schema#>\n")


@dataclass(frozen=True)
class Exchange:
    predicate: str
    args: dict[str, Any]
    answers: list[dict]
    explanation: list[str] = field(default_factory=list)
    step: str = ""

    @property
    def question(self) -> str:
        # IRIs by their local names; other values (numbers, relation names) as they are
        shown = ", ".join(f"{k}={short(v) if '://' in str(v) else v}" for k, v in self.args.items()
                          if k != "query")
        return f"{self.predicate}({shown})"


def term(value: object) -> Any:
    """The Python value of a wire term (PROTOCOL.md §3): IRIs stay str, ``[lex…]`` gives lex."""
    if isinstance(value, (list, tuple)):
        if not value:
            raise BadArguments("an empty list is not a term")
        lex = value[0]
        if len(value) >= 2 and isinstance(value[1], str) and value[1].endswith(("#double", "#float", "#decimal")):
            return float(lex)
        if len(value) >= 2 and isinstance(value[1], str) and value[1].endswith(("#integer", "#int")):
            return int(lex)
        return lex
    return value


class Inquiry:
    """Ask PMK and remember every exchange, in order, tagged with the paper's step."""

    def __init__(self, ask: Callable[[str, dict], Any]) -> None:
        self._ask = ask
        self.transcript: list[Exchange] = []
        self.step = ""

    def __call__(self, predicate: str, **args: Any) -> list[dict]:
        reply = self._ask(predicate, args)
        answers, why = _unpack(reply)
        self.transcript.append(Exchange(predicate, dict(args), answers, why, self.step))
        return answers

    def sparql(self, body: str) -> list[dict[str, Any]]:
        """SELECT rows with their terms decoded; ``body`` is the query without prefixes."""
        rows = self("sparql", query=SPARQL_PREFIXES + body)
        return [{k: term(v) for k, v in row.items()} for row in rows]


def _unpack(reply: Any) -> tuple[list[dict], list[str]]:
    if isinstance(reply, list):
        return reply, []
    if isinstance(reply, dict):
        return list(reply.get("answers", [])), list(reply.get("explanation", []))
    answers = getattr(reply, "answers", None)
    if answers is None:
        raise BadArguments(f"a PMK reply has no answers: {type(reply).__name__}")
    return list(answers), list(getattr(reply, "explanation", []))

"""The errors of pmk_net. Each builds its message from its fields.

    PmkError
    ├── ProtocolError            a payload that breaks PROTOCOL.md (code ``bad_request``)
    │   ├── UnsupportedVersion   ``v`` is not 1
    │   ├── BadTerm              a term, triple or blank node that §3 forbids
    │   ├── WrongWriter          a delta on another writer's key or graph (§4, §7)
    │   └── PayloadTooLarge
    ├── BadName                  a world, agent or id that §1 does not allow
    ├── UnknownIndividual        (also a KeyError)   code ``unknown_individual``
    ├── UnknownPredicate         (also a KeyError)   code ``unknown_predicate``
    ├── BadArguments             (also a ValueError) code ``bad_request``
    ├── MissingFact              an individual lacks a fact a predicate needs
    ├── OntologyError            the ontology does not load or is inconsistent
    │   └── JavaMissing          HermiT needs a Java runtime
    ├── SceneError               a scene file with errors: file, entry and what was expected
    ├── SimulationError
    ├── TransportError           a zenoh session that cannot open (endpoint taken, nothing to connect)
    ├── GeometryError            (also a ValueError) an array of the wrong shape, a bad transform
    ├── PerceptionError          (also a ValueError) an image or catalogue perception cannot use
    └── NoPlan                   no sequence of actions reaches the goal (planning)
"""

from __future__ import annotations

__all__ = [
    "PmkError", "ProtocolError", "UnsupportedVersion", "BadTerm", "WrongWriter",
    "PayloadTooLarge", "BadName", "UnknownIndividual", "UnknownPredicate", "BadArguments",
    "MissingFact", "OntologyError", "JavaMissing", "SceneError", "SimulationError",
    "GeometryError", "PerceptionError", "NoPlan", "TransportError",
]


class PmkError(Exception):
    """Root of every error pmk_net raises on purpose."""

    #: the PROTOCOL.md §5 error code a query reply carries for this error
    code = "internal"


class ProtocolError(PmkError, ValueError):
    """A payload that breaks the wire protocol."""

    code = "bad_request"


class UnsupportedVersion(ProtocolError):
    def __init__(self, got: object, expected: int = 1) -> None:
        self.got, self.expected = got, expected
        super().__init__(f"unsupported protocol version {got!r} (expected {expected})")


class BadTerm(ProtocolError):
    def __init__(self, what: str, value: object) -> None:
        self.what, self.value = what, value
        shown = repr(value)
        if len(shown) > 120:
            shown = shown[:117] + "..."
        super().__init__(f"{what}: {shown}")


class WrongWriter(ProtocolError):
    def __init__(self, reason: str) -> None:
        self.reason = reason
        super().__init__(reason)


class PayloadTooLarge(ProtocolError):
    def __init__(self, size: int, limit: int) -> None:
        self.size, self.limit = size, limit
        super().__init__(f"payload of {size} bytes exceeds the limit of {limit} bytes")


class BadName(PmkError, ValueError):
    code = "bad_request"

    def __init__(self, kind: str, name: object) -> None:
        self.kind, self.name = kind, name
        super().__init__(f"invalid {kind} {name!r} (expected [a-z0-9][a-z0-9_-]*)"
                         if kind in ("world", "agent") else f"invalid {kind} {name!r}")


class UnknownIndividual(PmkError, KeyError):
    code = "unknown_individual"

    def __init__(self, iri: str, hint: str = "") -> None:
        self.iri, self.hint = iri, hint
        super().__init__(f"unknown individual {iri}" + (f" ({hint})" if hint else ""))

    def __str__(self) -> str:  # KeyError would quote the message
        return self.args[0]


class UnknownPredicate(PmkError, KeyError):
    code = "unknown_predicate"

    def __init__(self, name: str, known: list[str] | tuple[str, ...] = ()) -> None:
        self.name, self.known = name, tuple(known)
        super().__init__(f"unknown predicate {name!r}"
                         + (f" (known: {', '.join(sorted(known))})" if known else ""))

    def __str__(self) -> str:
        return self.args[0]


class BadArguments(PmkError, ValueError):
    code = "bad_request"


class MissingFact(PmkError, LookupError):
    code = "bad_request"

    def __init__(self, subject: str, what: str) -> None:
        self.subject, self.what = subject, what
        super().__init__(f"{subject} has no {what}")


class OntologyError(PmkError):
    pass


class JavaMissing(OntologyError):
    def __init__(self, detail: str = "") -> None:
        super().__init__(
            "the HermiT reasoner needs a Java runtime (Java 11 or newer) and none was found"
            + (f" ({detail})" if detail else "")
            + "; install one, e.g. `apt-get install default-jre-headless`, or put `java` on PATH")


class SceneError(PmkError, ValueError):
    def __init__(self, file: str, entry: str, expected: str) -> None:
        self.file, self.entry, self.expected = file, entry, expected
        super().__init__(f"{file}: {entry}: {expected}")


class SimulationError(PmkError):
    pass


class GeometryError(PmkError, ValueError):
    code = "bad_request"


class PerceptionError(PmkError, ValueError):
    code = "bad_request"


class NoPlan(PmkError):
    """The planner proved the goal unreachable from the situation PMK described."""

    def __init__(self, goal: str, reason: str) -> None:
        self.goal, self.reason = goal, reason
        super().__init__(f"no plan reaches {goal}: {reason}")


class TransportError(PmkError):
    """The zenoh session could not be opened with the given endpoints or configuration."""

    def __init__(self, what: str, detail: str) -> None:
        self.what, self.detail = what, detail
        super().__init__(f"{what}: {detail}")

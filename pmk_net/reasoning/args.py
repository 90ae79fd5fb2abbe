"""Checking and resolving the arguments of a predicate.

>>> spec = {"artifact": Arg("individual", required=True), "tol": Arg("number", default=0.01)}
>>> from rdflib import Graph
>>> from pmk_net.reasoning.kb import Kb
>>> check("feasible", spec, {"tol": "0.02", "artifact": "https://x.org/a"}, "w", None)["tol"]
0.02
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

from rdflib import URIRef

from pmk_net.errors import BadArguments, BadName, UnknownIndividual
from pmk_net.vocab import IOC, PMK, individual

__all__ = ["Arg", "check", "resolve"]

_PREFIXES = {"pmk:": str(PMK), "ioc:": str(IOC)}
_IRI = re.compile(r"[A-Za-z][A-Za-z0-9+.-]*:[^\s<>\"{}|\\^`]+\Z")


@dataclass(frozen=True)
class Arg:
    """One argument: ``kind`` is individual, choice, number, string, bool or spec (a map)."""

    kind: str
    required: bool = False
    choices: tuple[str, ...] = ()
    default: object = None
    must_exist: bool = True


def resolve(value: object, world: str, kb, name: str = "argument", must_exist: bool = True):
    """An IRI for ``value`` (an IRI, ``pmk:``/``ioc:`` name, or a bare id of ``world``),
    checked to be known."""
    if not isinstance(value, str) or not value:
        raise BadArguments(f"{name!r} must be an IRI or an id of world {world!r}, got {value!r}")
    prefix = value.split(":", 1)[0] + ":"
    if prefix in _PREFIXES:  # ioc:YuMi_LeftArm, as a person types it
        iri = URIRef(_PREFIXES[prefix] + value[len(prefix):])
    elif _IRI.match(value) and ("://" in value or value.startswith("urn:")):
        iri = URIRef(value)
    else:
        try:
            iri = URIRef(individual(world, value))
        except BadName as err:
            raise BadArguments(f"{name!r}: {err}") from None
    if must_exist and kb is not None and not kb.known(iri):
        raise UnknownIndividual(str(iri), f"argument {name!r}: nothing is known about it "
                                          f"in world {world!r}")
    return iri


def _number(pred: str, name: str, value: object) -> float:
    if isinstance(value, bool):
        raise BadArguments(f"{pred}: {name!r} must be a number, got {value!r}")
    try:
        out = float(value)  # selector parameters arrive as strings
    except (TypeError, ValueError):
        raise BadArguments(f"{pred}: {name!r} must be a number, got {value!r}") from None
    if not math.isfinite(out) or out < 0:
        raise BadArguments(f"{pred}: {name!r} must be a finite number >= 0, got {value!r}")
    return out


def _one(pred: str, name: str, spec: Arg, value: object, world: str, kb):
    if spec.kind == "individual":
        return resolve(value, world, kb, name, spec.must_exist)
    if spec.kind == "spec":
        if not isinstance(value, dict):
            raise BadArguments(f"{pred}: {name!r} must be a map, got {value!r}")
        return value
    if spec.kind == "number":
        return _number(pred, name, value)
    if spec.kind == "bool":
        if isinstance(value, bool):
            return value
        if str(value).lower() in ("true", "false"):
            return str(value).lower() == "true"
        raise BadArguments(f"{pred}: {name!r} must be true or false, got {value!r}")
    if not isinstance(value, str):
        raise BadArguments(f"{pred}: {name!r} must be a string, got {value!r}")
    if spec.kind == "choice" and value not in spec.choices:
        raise BadArguments(f"{pred}: {name!r} must be one of {', '.join(spec.choices)}; "
                           f"got {value!r}")
    return value


def check(pred: str, spec: dict[str, Arg], args: object, world: str, kb) -> dict:
    """Validated, resolved arguments (defaults filled in), or BadArguments naming the fault."""
    if args is None:
        args = {}
    if not isinstance(args, dict):
        raise BadArguments(f"{pred}: args must be a map, got {type(args).__name__}")
    unknown = sorted(str(k) for k in args if k not in spec)
    if unknown:
        raise BadArguments(f"{pred}: unknown argument(s) {', '.join(map(repr, unknown))} "
                           f"(expected: {', '.join(spec) or 'none'})")
    out = {}
    for name, s in spec.items():
        if name not in args or args[name] is None:
            if s.required:
                raise BadArguments(f"{pred}: missing required argument {name!r}")
            out[name] = s.default
            continue
        out[name] = _one(pred, name, s, args[name], world, kb)
    return out

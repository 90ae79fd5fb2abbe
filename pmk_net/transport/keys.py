"""Every Zenoh key expression of pmk_net is built here and nowhere else (PROTOCOL.md §2).

>>> delta("ioclab", "yumi")
'pmk/ioclab/delta/yumi'
>>> query("ioclab", "*", "spatial")
'pmk/ioclab/query/*/spatial'
>>> parse("pmk/ioclab/answers/tiago/feasible")
KeyInfo(world='ioclab', kind='answers', agent='tiago', predicate='feasible')
"""

from __future__ import annotations

import re
from typing import NamedTuple

from pmk_net.vocab import check_name

__all__ = [
    "KeyInfo", "ROOT", "SIM_ROOT", "world_all", "agent_token", "agents_all", "delta", "delta_all",
    "digest", "digest_all", "log", "snapshot", "query", "answers", "answers_all", "parse",
    "sim", "sim_all", "PREDICATE_RE", "last_chunk", "chunk", "frames", "frames_all", "FRAMES",
]

ROOT = "pmk"
#: the simulated world's own interface lives outside the knowledge keys (docs/architecture.md)
SIM_ROOT = "pmksim"
PREDICATE_RE = re.compile(r"[a-z][a-z0-9-]*\Z")
#: the kind of the perceived-frames extension (docs/protocol.md): camera images, not knowledge
FRAMES = "frames"
_KINDS_WITH_AGENT = {"agents", "delta", "digest", "log", "snapshot", FRAMES}


class KeyInfo(NamedTuple):
    world: str
    kind: str
    agent: str | None
    predicate: str | None


def _agent_or_star(agent: str) -> str:
    return agent if agent == "*" else check_name("agent", agent)


def _pred_or_star(predicate: str) -> str:
    if predicate != "*" and not PREDICATE_RE.match(predicate):
        raise ValueError(f"invalid predicate name {predicate!r} (expected kebab-case)")
    return predicate


def _base(world: str) -> str:
    return f"{ROOT}/{check_name('world', world)}"


def world_all(world: str) -> str:
    """Everything of one world: what a recorder subscribes to."""
    return f"{_base(world)}/**"


def agent_token(world: str, agent: str) -> str:
    return f"{_base(world)}/agents/{_agent_or_star(agent)}"


def agents_all(world: str) -> str:
    return agent_token(world, "*")


def delta(world: str, agent: str) -> str:
    return f"{_base(world)}/delta/{_agent_or_star(agent)}"


def delta_all(world: str) -> str:
    return delta(world, "*")


def digest(world: str, agent: str) -> str:
    return f"{_base(world)}/digest/{_agent_or_star(agent)}"


def digest_all(world: str) -> str:
    return digest(world, "*")


def log(world: str, agent: str) -> str:
    return f"{_base(world)}/log/{_agent_or_star(agent)}"


def snapshot(world: str, agent: str) -> str:
    return f"{_base(world)}/snapshot/{_agent_or_star(agent)}"


def query(world: str, agent: str, predicate: str) -> str:
    return f"{_base(world)}/query/{_agent_or_star(agent)}/{_pred_or_star(predicate)}"


def answers(world: str, agent: str, predicate: str) -> str:
    return f"{_base(world)}/answers/{_agent_or_star(agent)}/{_pred_or_star(predicate)}"


def answers_all(world: str) -> str:
    return f"{_base(world)}/answers/**"


def frames(world: str, agent: str) -> str:
    """The frames ``agent`` perceived, JPEG with their detections (an extension: no replica
    subscribes to it, and ``pmk record`` keeps it only with ``--frames``).

    >>> frames("ioclab", "yumi")
    'pmk/ioclab/frames/yumi'
    """
    return f"{_base(world)}/{FRAMES}/{_agent_or_star(agent)}"


def frames_all(world: str) -> str:
    return frames(world, "*")


def parse(key: str) -> KeyInfo | None:
    """Split a concrete knowledge key into its parts; None when it is not one of §2's keys."""
    parts = str(key).split("/")
    if len(parts) < 4 or parts[0] != ROOT:
        return None
    world, kind = parts[1], parts[2]
    try:
        check_name("world", world)
        if kind in _KINDS_WITH_AGENT and len(parts) == 4:
            return KeyInfo(world, kind, check_name("agent", parts[3]), None)
        if kind in ("query", "answers") and len(parts) == 5:
            _pred_or_star(parts[4])
            return KeyInfo(world, kind, check_name("agent", parts[3]), parts[4])
    except ValueError:
        return None
    return None


def sim(world: str, *parts: str) -> str:
    """A key of the simulated world's interface, e.g. ``sim("ioclab", "frame", "fixed_camera")``."""
    for part in parts:
        if part != "*" and not re.match(r"[A-Za-z0-9_-]+\Z", part):
            raise ValueError(f"invalid sim key part {part!r}")
    return "/".join((SIM_ROOT, check_name("world", world), *parts))


def sim_all(world: str) -> str:
    return f"{SIM_ROOT}/{check_name('world', world)}/**"


def last_chunk(key_expr: str) -> str:
    """The last chunk of a key expression (the predicate of a query key, the agent of others).

    >>> last_chunk("pmk/ioclab/query/*/sparql")
    'sparql'
    """
    return str(key_expr).rsplit("/", 1)[-1]


def chunk(key_expr: str, index: int) -> str | None:
    """Chunk ``index`` of a key expression, or None when it has fewer chunks.

    >>> chunk("pmk/ioclab/query/*/sparql", 3)
    '*'
    """
    parts = str(key_expr).split("/")
    return parts[index] if -len(parts) <= index < len(parts) else None

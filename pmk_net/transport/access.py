"""Zenoh access control for a world (PROTOCOL.md §7): each agent may publish only on its own
``delta/<agent>`` key; a session without credentials cannot connect at all.

The topology is a router that every agent and client connects to (no gossip mesh): zenoh's
user/password authentication identifies the side that opens a link to the side that accepts
it, so only links accepted by one place carry a trusted user name. The router holds the
dictionary of users and enforces, on what it receives, that a put on ``pmk/<world>/delta/<b>``
comes from user ``b``; users that are not agents (query clients, recorders) may publish no
delta at all. One limit of zenoh's rules, where an explicit deny always beats an allow: an
agent could still invent a writer name that no agent has.

    router = router_options(ZenohOptions(mode="router", listen=(ep,)), world="ioclab",
                            dictionary_file="users.txt", agents=["yumi", "tiago"])
    yumi = client_options(ZenohOptions(mode="client", connect=(ep,)), user="yumi", password="…")

>>> rules = access_control("lab", ["a", "b"], users=["a", "b", "rec"])
>>> [p["rules"] for p in rules["policies"]]
[['deny-delta-b'], ['deny-delta-a'], ['deny-delta-all']]
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Iterable

from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.vocab import check_name

__all__ = ["access_control", "router_options", "client_options", "write_dictionary"]


def access_control(world: str, agents: Iterable[str], users: Iterable[str] | None = None) -> dict[str, Any]:
    """The ``access_control`` section of a zenoh config for ``world``."""
    agents = sorted({check_name("agent", a) for a in agents})
    users = sorted(set(users) if users is not None else set(agents))
    deny = [{"id": f"deny-delta-{b}", "permission": "deny", "flows": ["ingress"], "messages": ["put", "delete"],
             "key_exprs": [keys.delta(world, b)]} for b in agents]
    deny.append({"id": "deny-delta-all", "permission": "deny", "flows": ["ingress"], "messages": ["put", "delete"],
                 "key_exprs": [keys.delta_all(world)]})
    subjects, policies = [], []
    for user in users:
        subjects.append({"id": f"user-{user}", "usernames": [user]})
        rules = [f"deny-delta-{b}" for b in agents if b != user] if user in agents else ["deny-delta-all"]
        policies.append({"id": f"policy-{user}", "rules": rules, "subjects": [f"user-{user}"]})
    return {"enabled": True, "default_permission": "allow", "rules": deny, "subjects": subjects,
            "policies": policies}


def write_dictionary(path: str | Path, credentials: dict[str, str]) -> Path:
    """Write zenoh's user/password dictionary (``user:password`` lines)."""
    for user, password in credentials.items():
        if ":" in user or "\n" in user or "\n" in password:
            raise ValueError(f"user {user!r}: names and passwords may hold no ':' or newline")
    path = Path(path)
    path.write_text("".join(f"{u}:{p}\n" for u, p in sorted(credentials.items())))
    path.chmod(0o600)
    return path


def router_options(opts: ZenohOptions, *, world: str, dictionary_file: str | Path, agents: Iterable[str],
                   users: Iterable[str] | None = None) -> ZenohOptions:
    """``opts`` as the world's router: it accepts only the dictionary's users and holds the
    access control of :func:`access_control` (users default to the dictionary's)."""
    if users is None:
        users = [line.split(":", 1)[0] for line in Path(dictionary_file).read_text().splitlines() if ":" in line]
    extra = (("transport/auth/usrpwd", {"dictionary_file": str(dictionary_file)}),
             ("access_control", access_control(world, agents, users)),
             ("scouting/gossip/enabled", False))
    return replace(opts, mode="router", extra=tuple(opts.extra) + extra)


def client_options(opts: ZenohOptions, *, user: str, password: str) -> ZenohOptions:
    """``opts`` authenticating as ``user``, connecting only where told (no gossip mesh, so that
    every link is one the router accepted)."""
    extra = (("transport/auth/usrpwd", {"user": user, "password": password}),
             ("scouting/gossip/enabled", False))
    return replace(opts, mode="client" if opts.mode == "peer" else opts.mode, extra=tuple(opts.extra) + extra)

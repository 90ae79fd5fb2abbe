"""Zenoh access control for a world (PROTOCOL.md §7): each agent may publish only on its own
``delta/<agent>`` key; a session without credentials cannot connect at all.

The topology is a router that every agent and client connects to (no gossip mesh): zenoh's
user/password authentication identifies the side that opens a link to the side that accepts
it, so only links accepted by one place carry a trusted user name. The router holds the
dictionary of users and an allow-list (``default_permission: deny``) of what each user may send
it: a put on ``pmk/<world>/delta/<b>`` (and on ``frames/<b>``, the camera images it perceived)
only from user ``b``; users that are not agents (query
clients, recorders) no delta at all; queryables and replies only on the user's own
``snapshot/<user>`` and ``query/<user>/*`` (and ``log/*``, which every holder serves); a
liveliness token only on ``agents/<user>``. Everything may be received. An allow-list, because
in zenoh's rules an explicit deny beats any allow: "deny every delta key but mine" cannot be
written, and with deny rules alone an agent could invent a writer name no agent has.

    router = router_options(ZenohOptions(mode="router", listen=(ep,)), world="ioclab",
                            dictionary_file="users.txt", agents=["yumi", "tiago"])
    yumi = client_options(ZenohOptions(mode="client", connect=(ep,)), user="yumi", password="…")

>>> acl = access_control("lab", ["a", "b"], users=["a", "b", "rec"])
>>> acl["default_permission"], [p["rules"][-1] for p in acl["policies"]]
('deny', ['own-a-token', 'own-b-token', 'own-rec-token'])
>>> own = {r["id"]: r["key_exprs"] for r in acl["rules"]}
>>> own["own-a-delta"] == [keys.delta("lab", "a"), keys.frames("lab", "a")], "own-rec-delta" in own
(True, False)
"""

from __future__ import annotations

from dataclasses import replace
from pathlib import Path
from typing import Any, Iterable

from pmk_net.transport import keys
from pmk_net.transport.config import ZenohOptions
from pmk_net.vocab import check_name

__all__ = ["access_control", "router_options", "client_options", "write_dictionary", "MESSAGES"]

#: every message kind zenoh 1.x access control filters
MESSAGES = ("put", "delete", "declare_subscriber", "query", "declare_queryable", "reply", "liveliness_token",
            "declare_liveliness_subscriber", "liveliness_query")
_READ = ("declare_subscriber", "query", "declare_liveliness_subscriber", "liveliness_query")


def _rule(rule_id: str, flows: list[str], messages: Iterable[str], key_exprs: list[str]) -> dict[str, Any]:
    return {"id": rule_id, "permission": "allow", "flows": flows, "messages": list(messages), "key_exprs": key_exprs}


def _own_rules(world: str, user: str, agent: bool) -> list[dict[str, Any]]:
    """What ``user`` alone may send: its delta key (agents only), its queryables, its token."""
    rules = []
    if agent:
        rules.append(_rule(f"own-{user}-delta", ["ingress"], ("put", "delete"),
                           [keys.delta(world, user), keys.frames(world, user)]))
    serve = [keys.snapshot(world, user), keys.query(world, user, "*")] if agent else []
    if serve:
        rules.append(_rule(f"own-{user}-serve", ["ingress"], ("declare_queryable", "reply"),
                           [*serve, keys.log(world, "*")]))
    rules.append(_rule(f"own-{user}-token", ["ingress"], ("liveliness_token",), [keys.agent_token(world, user)]))
    return rules


def access_control(world: str, agents: Iterable[str], users: Iterable[str] | None = None,
                   open_keys: Iterable[str] = ()) -> dict[str, Any]:
    """The ``access_control`` section of a zenoh config for ``world``; ``open_keys`` are key
    expressions outside the knowledge keys that every user may use freely (the sim link's)."""
    agents = sorted({check_name("agent", a) for a in agents})
    users = sorted(set(users) if users is not None else set(agents))
    everything = [keys.world_all(world)]
    common = [_rule("receive", ["egress"], MESSAGES, everything),
              _rule("read", ["ingress"], _READ, everything),
              _rule("shared-puts", ["ingress"], ("put",), [keys.digest_all(world), keys.answers_all(world)])]
    if open_keys:
        common.append(_rule("open", ["ingress", "egress"], MESSAGES, list(open_keys)))
    rules, subjects, policies = list(common), [], []
    for user in users:
        own = _own_rules(world, user, user in agents)
        rules += own
        subjects.append({"id": f"user-{user}", "usernames": [user]})
        policies.append({"id": f"policy-{user}", "subjects": [f"user-{user}"],
                         "rules": [r["id"] for r in common] + [r["id"] for r in own]})
    return {"enabled": True, "default_permission": "deny", "rules": rules, "subjects": subjects,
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
    access control of :func:`access_control` (users default to the dictionary's; the simulated
    world's keys stay open to them)."""
    if users is None:
        users = [line.split(":", 1)[0] for line in Path(dictionary_file).read_text().splitlines() if ":" in line]
    extra = (("transport/auth/usrpwd", {"dictionary_file": str(dictionary_file)}),
             ("access_control", access_control(world, agents, users, open_keys=(keys.sim_all(world),))),
             ("scouting/gossip/enabled", False))
    return replace(opts, mode="router", extra=tuple(opts.extra) + extra)


def client_options(opts: ZenohOptions, *, user: str, password: str) -> ZenohOptions:
    """``opts`` authenticating as ``user``, connecting only where told (no gossip mesh, so that
    every link is one the router accepted)."""
    extra = (("transport/auth/usrpwd", {"user": user, "password": password}),
             ("scouting/gossip/enabled", False))
    return replace(opts, mode="client" if opts.mode == "peer" else opts.mode, extra=tuple(opts.extra) + extra)

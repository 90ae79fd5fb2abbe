"""``pmk router``: a host's zenoh router (docs/deployment.md).

    pmk router                                            # tcp/127.0.0.1:7447, this host only
    pmk router --listen tcp/0.0.0.0:7447 --connect tcp/198.18.0.1:7447   # and a base station
    pmk router --users users.txt --agents yumi,tiago     # access control (PROTOCOL.md §7)

Prints one JSON line on stdout once it serves, ``{"ready": true, "router": zid, "listen": […],
"connect": […]}``, and serves until SIGINT or SIGTERM.
"""

from __future__ import annotations

import json
import logging
from typing import Any

import click

from pmk_net.cliopts import DEFAULT_ROUTER, stop_event, world_options

__all__ = ["router"]

log = logging.getLogger("pmk_net.router")


def _names(values: tuple[str, ...]) -> list[str]:
    return [n.strip() for v in values for n in v.split(",") if n.strip()]


@click.command()
@world_options(modes=("router",), default_mode="router", default_connect=False, auth=False,
               refused="pmk router is a router; agents and clients are started by their own commands")
@click.option("--users", "users_file", type=click.Path(exists=True, dir_okay=False), default=None,
              help="Access control: zenoh's user:password dictionary; only these users may link.")
@click.option("--agents", multiple=True, metavar="NAMES",
              help="Access control: the agents (comma-separated) that may write their own deltas.")
@click.option("--lease-ms", type=int, default=None, help="Zenoh lease in ms (pmk's default 1000).")
def router(world: str, zenoh_opts: Any, users_file: str | None, agents: tuple[str, ...], lease_ms: int | None) -> None:
    """Run a host's zenoh router: agents, the recorder and query clients of this host connect
    to it as clients; routers of other hosts connect to each other."""
    from dataclasses import replace

    from pmk_net.errors import PmkError
    from pmk_net.transport.access import router_options
    from pmk_net.transport.router import Router

    names = _names(agents)
    if bool(users_file) != bool(names):
        raise click.UsageError("access control needs both --users (who may link) and --agents (who may write)")
    opts = zenoh_opts
    if not opts.listen and not opts.config_file:
        opts = replace(opts, listen=(DEFAULT_ROUTER,))
    if lease_ms is not None:
        if lease_ms < 100:
            raise click.BadParameter(f"a lease of {lease_ms} ms is below zenoh's useful minimum (100)",
                                     param_hint="--lease-ms")
        opts = replace(opts, lease_ms=lease_ms)
    try:
        if users_file:
            opts = router_options(opts, world=world, dictionary_file=users_file, agents=names)
        with Router(opts) as r:
            click.echo(json.dumps({"ready": True, "router": r.zid, "world": world, "listen": list(r.endpoints),
                                   "connect": list(opts.connect), "access_control": bool(users_file)}))
            stop = stop_event()
            stop.wait()
            log.info("router %s stopping; linked now: %s", r.zid, r.sessions())
    except (PmkError, ValueError) as exc:
        raise click.ClickException(str(exc)) from None

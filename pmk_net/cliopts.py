"""The flags every ``pmk`` command shares: ``--world``, ``--mode``, ``--listen``, ``--connect``,
``--config``; and how a long-running command is stopped. Importing this loads no zenoh.

    @click.command()
    @world_options
    def agent(world, zenoh_opts): ...
"""

from __future__ import annotations

import functools
import os
import signal
import threading
from typing import Any, Callable

import click

__all__ = ["world_options", "DEFAULT_WORLD", "stop_event"]

DEFAULT_WORLD = os.environ.get("PMK_WORLD", "ioclab")


def world_options(fn: Callable[..., Any]) -> Callable[..., Any]:
    """Add the shared flags; the command receives ``world`` and ``zenoh_opts`` (ZenohOptions)."""

    @click.option("--world", default=DEFAULT_WORLD, show_default=True, help="The world (knowledge space) to join.")
    @click.option("--mode", type=click.Choice(["peer", "client", "router"]), default="peer", show_default=True,
                  help="Zenoh session mode.")
    @click.option("--listen", multiple=True, metavar="ENDPOINT", help="Zenoh endpoint to listen on, e.g. tcp/127.0.0.1:7447.")
    @click.option("--connect", multiple=True, metavar="ENDPOINT", help="Zenoh endpoint to connect to.")
    @click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None,
                  help="A zenoh JSON5 configuration file (flags override it).")
    @functools.wraps(fn)
    def wrapper(*args: Any, world: str, mode: str, listen: tuple[str, ...], connect: tuple[str, ...],
                config_file: str | None, **kwargs: Any) -> Any:
        from pmk_net.transport.config import ZenohOptions
        from pmk_net.vocab import check_name

        try:
            check_name("world", world)
            opts = ZenohOptions(mode=mode, listen=tuple(listen), connect=tuple(connect), config_file=config_file)
        except ValueError as exc:
            raise click.BadParameter(str(exc)) from exc
        return fn(*args, world=world, zenoh_opts=opts, **kwargs)

    return wrapper


def stop_event() -> threading.Event:
    """An event that SIGINT or SIGTERM sets: a long-running command runs until it is set."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop

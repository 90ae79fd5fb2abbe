"""The flags every ``pmk`` command shares: ``--world``, ``--mode``, ``--listen``, ``--connect``,
``--config``; and how a long-running command is stopped. Importing this loads no zenoh.

    @click.command()
    @world_options
    def agent(world, zenoh_opts): ...

A session is a client of its host's router unless told otherwise: ``--mode client`` with no
``--connect`` connects to ``tcp/127.0.0.1:7447`` (docs/deployment.md); given ``--listen`` and
no ``--mode``, it is a peer that others connect to (a seed). A command that cannot
honour a mode says so and stops before it opens anything (``modes=``); a command whose
``--listen`` and ``--connect`` mean something else (the lab's router, ``pmk up``) takes them
as given (``default_connect=False``).
"""

from __future__ import annotations

import functools
import os
import signal
import threading
from typing import Any, Callable

import click

__all__ = ["world_options", "DEFAULT_WORLD", "DEFAULT_ROUTER", "stop_event"]

DEFAULT_WORLD = os.environ.get("PMK_WORLD", "ioclab")
#: where a client finds its host's router (transport.config.DEFAULT_ROUTER, without loading zenoh)
DEFAULT_ROUTER = "tcp/127.0.0.1:7447"
ALL_MODES = ("peer", "client", "router")


def world_options(fn: Callable[..., Any] | None = None, *, modes: tuple[str, ...] = ALL_MODES,
                  default_mode: str = "client", default_connect: bool = True, auth: bool = True,
                  refused: str = "", whose: str = "") -> Any:
    """Add the shared flags; the command receives ``world`` and ``zenoh_opts`` (ZenohOptions).

    ``modes``: the modes the command can run in (another is refused, with ``refused`` as the
    reason); ``default_connect``: a client given no ``--connect`` connects to the host's router;
    ``auth``: the command takes ``--auth FILE`` (a ``user:password`` line) to authenticate to a
    router with access control (``pmk router --users``); ``whose``: whose endpoints and config
    the flags are when not the command's own session (``"the lab's router"``)."""
    if fn is None:
        return functools.partial(world_options, modes=modes, default_mode=default_mode,
                                 default_connect=default_connect, auth=auth, refused=refused, whose=whose)
    of = f" of {whose}" if whose else ""
    connect_help = f"Zenoh endpoint{of} to connect to" + (
        f" (a client's default: {DEFAULT_ROUTER}, the host's router)." if default_connect else ".")

    @click.option("--world", default=DEFAULT_WORLD, show_default=True, help="The world (knowledge space) to join.")
    @click.option("--mode", type=click.Choice(list(ALL_MODES)), default=None,
                  help=f"Zenoh session mode [default: {default_mode}"
                       + (", or peer with --listen" if default_mode == "client" and not whose else "")
                       + ", or the --config file's]"
                       + ("" if modes == ALL_MODES else f"; this command runs as {' or '.join(modes)} only") + ".")
    @click.option("--listen", multiple=True, metavar="ENDPOINT",
                  help=f"Zenoh endpoint{of} to listen on, e.g. tcp/127.0.0.1:7447.")
    @click.option("--connect", multiple=True, metavar="ENDPOINT", help=connect_help)
    @click.option("--config", "config_file", type=click.Path(dir_okay=False), default=None,
                  help=f"A zenoh JSON5 configuration file{of}, used instead of pmk's defaults (flags override it).")
    @functools.wraps(fn)
    def wrapper(*args: Any, world: str, mode: str | None, listen: tuple[str, ...], connect: tuple[str, ...],
                config_file: str | None, auth_file: str | None = None, **kwargs: Any) -> Any:
        from pmk_net.transport.config import ZenohOptions, file_mode
        from pmk_net.vocab import check_name

        try:
            check_name("world", world)
            if mode is None:
                named = file_mode(config_file) if config_file and not whose else None
                # a session told where to listen is one that others connect to: a peer (a
                # seed), as before routers; a client is told where its router is instead
                listener = "peer" if listen and not whose and default_mode == "client" else None
                mode = named or listener or default_mode
            if mode not in modes:
                raise click.UsageError(f"--mode {mode} is not possible here: "
                                       f"{refused or 'this command runs as ' + ' or '.join(modes)}")
            if mode == "client" and not connect and not config_file and default_connect:
                connect = (DEFAULT_ROUTER,)
            opts = ZenohOptions(mode=mode, listen=tuple(listen), connect=tuple(connect), config_file=config_file)
            if auth_file:
                opts = _authenticated(opts, auth_file)
        except (ValueError, FileNotFoundError) as exc:
            raise click.BadParameter(str(exc)) from exc
        return fn(*args, world=world, zenoh_opts=opts, **kwargs)

    if auth:
        wrapper = click.option("--auth", "auth_file", type=click.Path(exists=True, dir_okay=False), default=None,
                               help="A file holding 'user:password': authenticate to a router with access "
                                    "control.")(wrapper)
    return wrapper


def _authenticated(opts: Any, path: str) -> Any:
    from pathlib import Path

    from pmk_net.transport.access import client_options

    line = next((l for l in Path(path).read_text().splitlines() if l.strip()), "")
    user, sep, password = line.strip().partition(":")
    if not sep or not user or not password:
        raise ValueError(f"{path}: expected one line 'user:password'")
    if opts.mode == "router":
        raise ValueError("--auth authenticates a client or peer to a router; a router takes --users")
    return client_options(opts, user=user, password=password)


def stop_event() -> threading.Event:
    """An event that SIGINT or SIGTERM sets: a long-running command runs until it is set."""
    stop = threading.Event()
    for sig in (signal.SIGINT, signal.SIGTERM):
        signal.signal(sig, lambda *_: stop.set())
    return stop

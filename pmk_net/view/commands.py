"""``pmk view``: see what every robot of a world knows, live, in Foxglove or Lichtblick."""

from __future__ import annotations

import json
import sys
from typing import Any

import click

from pmk_net.cliopts import stop_event, world_options

__all__ = ["view"]


@click.command()
@world_options
@click.option("--port", default=8765, show_default=True, help="The WebSocket port (0: a free one).")
@click.option("--host", default="127.0.0.1", show_default=True, help="The address the WebSocket listens on.")
@click.option("--truth/--no-truth", default=True, show_default=True,
              help="Also show the simulator's ground truth on /truth (for comparison only).")
def view(world: str, zenoh_opts: Any, port: int, host: str, truth: bool) -> None:
    """Serve a world's beliefs, frames, images, log and plots on Foxglove's WebSocket.

    \b
    Open ws://127.0.0.1:PORT in Foxglove or Lichtblick (Open connection -> Foxglove WebSocket),
    then import the layout: python -c "import pmk_net.view as v; print(v.LAYOUT)"."""
    from pmk_net.view.live import serve

    if not 0 <= port <= 65535:
        raise click.BadParameter(f"expected a port 0-65535, got {port}", param_hint="--port")
    stop = stop_event()

    def ready(bound: int) -> None:  # the line a supervisor (pmk up / demo) waits for
        click.echo(json.dumps({"view": True, "world": world, "url": f"ws://{host}:{bound}", "port": bound}))
        sys.stdout.flush()

    try:
        serve(world, zenoh_opts, port=port, host=host, stop=stop, ready=ready, truth_every=2.0 if truth else 0)
    except Exception as exc:  # zenoh's and the server's own errors (port taken, no listener)
        raise click.ClickException(f"cannot serve the view of {world}: {type(exc).__name__}: {exc}") from None

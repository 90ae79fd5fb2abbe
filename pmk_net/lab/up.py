"""``pmk up``: the world, both robot agents and the recorder, perceiving and answering until Ctrl-C.

The same processes as ``pmk demo`` (pmk_net/lab/demo.py), the lab's router first, but the
robots only perceive the scene and answer queries: ask them with ``pmk query '*' spatial``
(a client of the router on ``tcp/127.0.0.1:7447``, ``--port`` otherwise). ``--listen`` and
``--connect`` are the router's: ``pmk up --listen tcp/0.0.0.0:7447`` lets other hosts in,
``--connect tcp/HOST:7447`` links this lab to another host's router (docs/deployment.md).
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import click

from pmk_net.cliopts import stop_event, world_options
from pmk_net.lab.demo import LAB_MODES, Supervisor, client_args, router_args, shipped_scene, start_lab

__all__ = ["up"]


@click.command()
@click.option("--scene", "scene_file", type=click.Path(exists=True, dir_okay=False), default=None,
              help="The scene file (scenes/ioclab.toml by default).")
@click.option("--logs", "log_dir", type=click.Path(file_okay=False), default="logs", show_default=True)
@click.option("--port", default=7447, show_default=True,
              help="The router's port on 127.0.0.1, where this host's clients connect (0: a free one).")
@click.option("--frames", is_flag=True, help="Also record the camera frames the agents perceived.")
@click.option("--foxglove", "view", type=int, is_flag=False, flag_value=8765, default=None, metavar="[PORT]",
              help="Also serve the live view on Foxglove's WebSocket (pmk view; port 8765 by default).")
@world_options(**LAB_MODES)
def up(scene_file: str | None, log_dir: str, port: int, frames: bool, view: int | None, world: str,
       zenoh_opts: Any) -> None:
    """Start the world, the agents and the recorder; perceive and answer until Ctrl-C."""
    from pmk_net.transport.config import free_port

    scene = Path(scene_file) if scene_file else shipped_scene("ioclab.toml")
    seed = f"tcp/127.0.0.1:{port or free_port()}"
    peer = client_args(world, seed)
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    mcap = Path(log_dir) / f"up-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
    stop = stop_event()
    sup = Supervisor()
    try:
        start_lab(sup, scene=scene, world=world, seed=seed, peer=peer, mcap=mcap, robot_args=["--idle"],
                  router=router_args(world, seed, zenoh_opts), frames=frames, view=view)
        click.echo(f"world {world} is up; its router listens on {', '.join((seed, *zenoh_opts.listen))}"
                   + (f" and links to {', '.join(zenoh_opts.connect)}" if zenoh_opts.connect else "")
                   + f"; recording to {mcap}. Try:\n"
                   f"  pmk query --world {world} --connect {seed} '*' spatial\nCtrl-C stops.")
        while not stop.is_set():
            try:
                who, line = sup.events.get(timeout=0.5)
            except Exception:
                continue
            if line is not None:
                sup.show(who, line)
    finally:
        sup.stop()
    click.echo(f"stopped; knowledge traffic in {mcap}")
    sys.exit(0)

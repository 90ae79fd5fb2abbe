"""``pmk up``: the world, both robot agents and the recorder, perceiving and answering until Ctrl-C.

The same processes as ``pmk demo`` (pmk_net/lab/demo.py), but the robots only perceive the
scene and answer queries: ask them with ``pmk query --connect <seed> '*' spatial``.
"""

from __future__ import annotations

import sys
import time
from pathlib import Path
from typing import Any

import click

from pmk_net.lab.demo import Supervisor, peer_args, shipped_scene, start_lab
from pmk_net.transport.config import free_port
from pmk_net.cliopts import stop_event, world_options

__all__ = ["up"]


@click.command()
@click.option("--scene", "scene_file", type=click.Path(exists=True, dir_okay=False), default=None,
              help="The scene file (scenes/ioclab.toml by default).")
@click.option("--logs", "log_dir", type=click.Path(file_okay=False), default="logs", show_default=True)
@click.option("--port", default=0, help="The seed port on 127.0.0.1 (a free one by default).")
@click.option("--frames", is_flag=True, help="Also record the camera frames the agents perceived.")
@click.option("--foxglove", "view", type=int, is_flag=False, flag_value=8765, default=None, metavar="[PORT]",
              help="Also serve the live view on Foxglove's WebSocket (pmk view; port 8765 by default).")
@world_options
def up(scene_file: str | None, log_dir: str, port: int, frames: bool, view: int | None, world: str,
       zenoh_opts: Any) -> None:
    """Start the world, the agents and the recorder; perceive and answer until Ctrl-C."""
    scene = Path(scene_file) if scene_file else shipped_scene("ioclab.toml")
    seed = f"tcp/127.0.0.1:{port or free_port()}"
    peer = peer_args(world, zenoh_opts.mode, seed)
    Path(log_dir).mkdir(parents=True, exist_ok=True)
    mcap = Path(log_dir) / f"up-{time.strftime('%Y%m%d-%H%M%S')}.mcap"
    stop = stop_event()
    sup = Supervisor()
    try:
        start_lab(sup, scene=scene, world=world, seed=seed, peer=peer, mcap=mcap, robot_args=["--idle"],
                  frames=frames, view=view)
        click.echo(f"world {world} is up; seed {seed}; recording to {mcap}. Try:\n"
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

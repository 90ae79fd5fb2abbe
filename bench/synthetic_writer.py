"""A synthetic writer as a process of its own (pmk_net.recording.synthetic): load for recording
tests and benchmarks that crosses real zenoh sessions without the robot stack.

    python bench/synthetic_writer.py --world w --agent a --peer b --connect tcp/127.0.0.1:7447
"""

from __future__ import annotations

import click

from pmk_net.cli import configure_logging
from pmk_net.cliopts import world_options
from pmk_net.recording.synthetic import SyntheticWriter
from pmk_net.transport.config import ZenohOptions


@click.command()
@world_options
@click.option("--agent", required=True)
@click.option("--peer", "peers", multiple=True, help="Another synthetic writer to wait for.")
@click.option("--phases", default=2, show_default=True)
@click.option("--deltas", default=50, show_default=True, help="Deltas per phase.")
@click.option("--triples", default=10, show_default=True, help="Triples per delta (about).")
@click.option("--seed", default=0)
def main(world: str, zenoh_opts: ZenohOptions, agent: str, peers: tuple[str, ...], phases: int,
         deltas: int, triples: int, seed: int) -> None:
    configure_logging()
    writer = SyntheticWriter(world, agent, peers, zenoh_opts, seed=seed)
    writer.run(phases, deltas, triples)


if __name__ == "__main__":
    main()

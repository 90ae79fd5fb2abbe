"""The ``pmk`` command: the only place that reads argv or configures logging.

Sub-commands live beside the code they drive (``pmk_net/<layer>/commands.py``) and are
imported only when invoked, so that ``pmk --help`` starts in a blink and loads no zenoh,
pybullet or cv2.
"""

from __future__ import annotations

import importlib
import logging
import os
import sys

import click

#: name -> (module, attribute, one-line purpose). Order is the order of ``pmk --help``.
COMMANDS: dict[str, tuple[str, str, str]] = {
    "demo": ("pmk_net.lab.demo", "demo", "Run a serve task end to end: world, YuMi, TIAGo and recorder."),
    "up": ("pmk_net.lab.up", "up", "Start the world, the agents and the recorder; perceive and answer until Ctrl-C."),
    "agent": ("pmk_net.agent.commands", "agent", "Run a knowledge agent (no robot) that replicates and answers queries."),
    "query": ("pmk_net.agent.commands", "query", "Ask one agent, or every agent ('*'), a PMK predicate."),
    "world": ("pmk_net.agent.commands", "world", "List a world's members, version vectors and whether digests agree."),
    "record": ("pmk_net.recording.commands", "record", "Record all knowledge traffic of a world to an MCAP file."),
    "replay": ("pmk_net.recording.commands", "replay", "Re-publish a recording onto a world."),
    "inspect": ("pmk_net.recording.commands", "inspect", "Summarise, picture, diff, export or query a recording offline."),
    "view": ("pmk_net.view.commands", "view", "Serve what every robot knows on Foxglove's WebSocket (live)."),
    "ontology": ("pmk_net.knowledge.commands", "ontology", "Check the PMK ontology with HermiT, or export it."),
    "scene": ("pmk_net.lab.scene", "scene", "Validate a scene file, or draw its camera frames and top view."),
    "robot": ("pmk_net.robot.run", "robot", "Run one robot's agent (pmk_net.robots entry points: yumi, tiago)."),
    "sim": ("pmk_net.sim.server", "server", "Serve a simulated world (pybullet) from a scene file."),
}


class LazyGroup(click.Group):
    def list_commands(self, ctx: click.Context) -> list[str]:
        return list(COMMANDS)

    def get_command(self, ctx: click.Context, name: str) -> click.Command | None:
        if name not in COMMANDS:
            return None
        module, attr, _ = COMMANDS[name]
        return getattr(importlib.import_module(module), attr)

    def format_commands(self, ctx: click.Context, formatter: click.HelpFormatter) -> None:
        with formatter.section("Commands"):
            formatter.write_dl([(name, purpose) for name, (_, _, purpose) in COMMANDS.items()])


@click.group(cls=LazyGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.option("-v", "--verbose", count=True, help="More log output (-vv for debug).")
@click.version_option(package_name="pmk_net")
def cli(verbose: int) -> None:
    """pmk — Perception and Manipulation Knowledge shared by robots over Zenoh."""
    configure_logging(verbose)


def configure_logging(verbose: int = 0) -> None:
    """The one logging set-up of every ``pmk`` process, on stderr. ``PMK_LOG_LEVEL`` (a number)
    overrides ``-v``; ``PMK_LOG_TAG`` names the process in each line (a lab's supervisor sets it
    to ``world``, ``yumi``, … for the children it starts)."""
    level = [logging.WARNING, logging.INFO, logging.DEBUG][min(verbose, 2)]
    level = int(os.environ.get("PMK_LOG_LEVEL", level)) if os.environ.get("PMK_LOG_LEVEL", "").isdigit() else level
    tag = os.environ.get("PMK_LOG_TAG", "")
    logging.basicConfig(level=level, format="%(asctime)s %(levelname).1s " + (f"{tag} " if tag else "")
                        + "%(name)s: %(message)s", stream=sys.stderr)


def main() -> None:
    cli(prog_name="pmk")


if __name__ == "__main__":
    main()

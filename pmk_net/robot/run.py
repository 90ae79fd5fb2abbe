"""``pmk robot NAME``, the entry point every robot agent shares: join the world's knowledge, reach
the simulated world, wait for this robot's turn (as the shared knowledge shows it), then carry
out its sub-tasks.

    pmk robot yumi --task ServeWine --connect tcp/127.0.0.1:7447

Prints the paper-style account on stdout; the last line is ``RESULT ok|failed: …``; exits 0 only
when this robot's part is done and checked by perception.
"""

from __future__ import annotations

import logging
import sys
import time
from typing import Any

import click

from pmk_net.cliopts import stop_event, world_options

__all__ = ["robot"]

log = logging.getLogger(__name__)


def _say(line: str) -> None:
    click.echo(line)
    sys.stdout.flush()


def _fault(kind: str | None, target_class: str):
    """A fault injected on purpose (tests): ``slip`` makes every grasp slip from the fingers."""
    if kind is None:
        return None
    if kind != "slip":
        raise click.BadParameter(f"unknown fault {kind!r} (known: slip)")

    from dataclasses import replace

    from pmk_net.wire.actions import Action, Grasp

    def inject(step, action: Action) -> Action:
        return replace(action, slip=True) if isinstance(action, Grasp) else action
    return inject


def _next_change(agent: Any, deadline: float) -> None:
    """Until the replica changes (any writer's delta applied), at most 5 s, or the deadline."""
    from pmk_net.agent.runtime import AgentTimeout
    seen = sum(agent.vv().values())
    try:
        agent.wait_for(lambda r, seen=seen: sum(r.vv().values()) > seen,
                       timeout=min(5.0, max(0.1, deadline - time.monotonic())))
    except AgentTimeout:
        pass


def _wait_turn(mission: Any, agent: Any, timeout: float) -> bool:
    """Until the previous sub-task's goal holds in the merged view, re-checked on every change."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if mission.turn_has_come():
            return True
        if mission.task_ended() == "failed":
            return False
        _next_change(agent, deadline)
    return False


def _linger(mission: Any, agent: Any, timeout: float) -> None:
    """Keep this replica in the world until the task is done or failed: the robot whose part
    comes later may crash and restart, and it takes its own graph back from the live replicas."""
    deadline = time.monotonic() + timeout
    said = False
    while time.monotonic() < deadline:
        status = mission.task_ended()
        if status:
            if said:
                _say(f"[{mission.robot}] the knowledge says the task is {status}")
            return
        if not said:
            _say(f"[{mission.robot}] my part is done; keeping the shared knowledge until the task is done")
            said = True
        _next_change(agent, deadline)


def _idle(mission: Any) -> None:
    stop = stop_event()
    mission.perceive()
    _say(f"[{mission.robot}] perceived the scene; answering queries until stopped")
    stop.wait()


@click.command()
@click.argument("name")
@world_options
@click.option("--task", default="ServeWine", show_default=True, help="The task of the ontology to do.")
@click.option("--turn-timeout", default=900.0, show_default=True, help="How long to wait for this robot's turn (s).")
@click.option("--fault", default=None, help="Inject a fault on purpose: 'slip' (every grasp slips).")
@click.option("--idle", is_flag=True, help="Only perceive the scene, then answer queries until stopped.")
@click.option("--frames/--no-frames", default=True, show_default=True,
              help="Show each perceived frame on frames/NAME while someone listens (pmk view, record --frames).")
def robot(name: str, world: str, zenoh_opts: Any, task: str, turn_timeout: float,
          fault: str | None, idle: bool, frames: bool) -> None:
    """Run robot NAME's agent: its replica, its eyes and its part of the task.

    The world process tells it the catalogue (tags, classes, sizes, its own base; never where
    an object is); every pose comes from its cameras."""
    from pmk_net.agent.runtime import Agent
    from pmk_net.errors import PmkError
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.planning.tasks import load_task
    from pmk_net.robot.build import build_mission
    from pmk_net.robot.registry import robot_config
    from pmk_net.transport.frames import FramePublisher
    from pmk_net.transport.simlink import SimClient

    try:
        cfg = robot_config(name)
        onto = load_ontology()
        the_task = load_task(onto, task)
    except PmkError as exc:
        raise click.ClickException(str(exc)) from None
    with Agent(world, cfg.robot, zenoh_opts, ontology=onto) as agent, SimClient(world, zenoh_opts) as sim:
        if not sim.wait_ready(30):
            raise click.ClickException(f"world {world}: no simulated world answers")
        try:
            catalogue = sim.catalogue()
            shown = FramePublisher(agent.link.session, world, cfg.robot) if frames else None
            mission = build_mission(cfg, catalogue=catalogue, world_link=sim, knowledge=agent, ontology=onto,
                                    task=task, say=_say, fault=_fault(fault, the_task.target_class),
                                    frames=shown)
        except PmkError as exc:
            raise click.ClickException(str(exc)) from None
        _say(f"[{cfg.robot}] joined world {world}; task {task}: "
             + ", ".join(st.label for st in mission.scope.subtasks))
        if idle:
            _idle(mission)
            return
        if not _wait_turn(mission, agent, turn_timeout):
            why = ("another robot reported the task failed (pmk:taskStatus)"
                   if mission.task_ended() == "failed"
                   else f"{cfg.robot}'s turn never came within {turn_timeout:.0f} s")
            _say(f"RESULT failed: {why}")
            sys.exit(2)
        out = mission.run()
        _say(f"RESULT {'ok' if out.ok else 'failed'}: {out.message} "
             f"({out.steps} steps, {out.replans} replans, {mission.x.eyes.frames} frames)")
        if out.ok:
            _linger(mission, agent, turn_timeout)
        agent.call(lambda: None)  # let the last deltas leave before the session closes
        time.sleep(0.5)  # give subscribers a moment for the final deltas (no ack in zenoh put)
    sys.exit(0 if out.ok else 1)

"""The YuMi's robot side on the real world, in one process: an executor for tests of the robot's
own arm moves (home, stow, leave after a place; no agent and no knowledge, each arm's rest where it
is at the start), and a whole mission over a local replica for tests of what it perceives."""

from __future__ import annotations

from pmk_net.robot.execution import Body, Executor
from pmk_net.vocab import IOC


def yumi_executor(world) -> Executor:
    """The YuMi's executor on ``world``: the world's actions, the arms' rests as at the agent's start."""
    x = Executor.__new__(Executor)
    x.world, x.held, x.say = world, {}, lambda line: None
    x.body = Body(robot="yumi", arm_names={str(IOC.YuMi_RightArm): "right", str(IOC.YuMi_LeftArm): "left"},
                  grippers={})
    x.rest = {n: a["tcp_position"] for n, a in world.robot_state("yumi")["arms"].items()}
    return x


def yumi_mission(scene, world, task: str = "ServeWine"):
    """The YuMi's mission for ``task`` on ``world`` over a local replica (knowledge, as an agent
    holds it, without zenoh): (mission, knowledge, transcript lines)."""
    from pmk_net.agents.yumi.config import CONFIG
    from pmk_net.knowledge.ontology import load_ontology
    from pmk_net.robot.build import build_mission
    from pmk_net.robot.knowing import LocalKnowledge

    onto = load_ontology()
    lines: list[str] = []
    k = LocalKnowledge(scene.world, onto)
    mission = build_mission(CONFIG, catalogue=scene.catalogue(), world_link=world, knowledge=k,
                            ontology=onto, task=task, say=lines.append)
    return mission, k, lines

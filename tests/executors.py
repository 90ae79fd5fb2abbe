"""An executor on the real world for one-process tests of the robot's own arm moves (home, stow,
leave after a place): no agent and no knowledge, each arm's rest where it is at the start."""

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

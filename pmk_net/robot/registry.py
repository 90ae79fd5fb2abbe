"""Which robots this installation knows: the ``pmk_net.robots`` entry-point group.

Each entry names a :class:`~pmk_net.robot.build.RobotConfig`; the YuMi and the TIAGo ship in
the wheel as ``pmk_net.agents.yumi`` and ``pmk_net.agents.tiago`` (``agents/`` in the
repository). A lab adds a robot by installing a distribution that declares one more entry:

    [project.entry-points."pmk_net.robots"]
    panda = "my_lab.panda:CONFIG"
"""

from __future__ import annotations

from importlib.metadata import entry_points
from typing import TYPE_CHECKING

from pmk_net.errors import BadArguments

if TYPE_CHECKING:
    from pmk_net.robot.build import RobotConfig

__all__ = ["GROUP", "known_robots", "robot_config"]

GROUP = "pmk_net.robots"


def known_robots() -> list[str]:
    """The names of the robots installed, sorted."""
    return sorted({ep.name for ep in entry_points(group=GROUP)})


def robot_config(name: str) -> "RobotConfig":
    """The configuration of robot ``name``; :class:`BadArguments` names the known ones."""
    from pmk_net.robot.build import RobotConfig

    found = [ep for ep in entry_points(group=GROUP) if ep.name == name]
    if not found:
        raise BadArguments(f"no robot {name!r} is installed (known: {', '.join(known_robots()) or 'none'}; "
                           f"a robot is an entry point of the {GROUP!r} group)")
    cfg = found[0].load()
    if not isinstance(cfg, RobotConfig) or cfg.robot != name:
        raise BadArguments(f"entry point {found[0].value!r} of robot {name!r} is not its RobotConfig")
    return cfg

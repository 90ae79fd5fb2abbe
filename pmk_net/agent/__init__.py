"""The agent runtime: one robot's (or service's) replica kept in step with the world.

``from pmk_net.agent import Agent`` loads zenoh; importing this package alone does not.
"""

from __future__ import annotations

from typing import Any

__all__ = ["Agent", "AgentTimeout"]


def __getattr__(name: str) -> Any:
    if name in __all__:
        from pmk_net.agent import runtime

        return getattr(runtime, name)
    raise AttributeError(f"module 'pmk_net.agent' has no attribute {name!r}")

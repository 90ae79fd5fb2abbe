"""Who is in the world: liveliness tokens seen, since when, and who departed.

>>> m = Membership("yumi")
>>> m.seen("tiago", True, 10); m.seen("tiago", False, 20)
>>> m.alive(), m.get("tiago").left_ns
(['yumi'], 20)
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, Iterable

__all__ = ["Member", "Membership"]


@dataclass
class Member:
    agent: str
    alive: bool
    since_ns: int
    left_ns: int | None = None

    def to_wire(self) -> dict[str, Any]:
        out: dict[str, Any] = {"agent": self.agent, "alive": self.alive, "since_ns": self.since_ns}
        if self.left_ns is not None:
            out["left_ns"] = self.left_ns
        return out


class Membership:
    """This agent counts as alive from its construction (its own token is declared on join)."""

    def __init__(self, me: str, now_ns: int = 0) -> None:
        self.me = me
        self.members: dict[str, Member] = {me: Member(me, True, now_ns)}

    def seen(self, agent: str, alive: bool, now_ns: int) -> None:
        m = self.members.get(agent)
        if alive:
            if m is None or not m.alive:
                self.members[agent] = Member(agent, True, now_ns)
        elif m is not None and m.alive and agent != self.me:
            m.alive, m.left_ns = False, now_ns

    def get(self, agent: str) -> Member | None:
        return self.members.get(agent)

    def alive(self) -> list[str]:
        return sorted(a for a, m in self.members.items() if m.alive)

    def absent(self, writers: Iterable[str]) -> list[str]:
        """The writers (of graphs held) that are not alive now: departed, or never seen."""
        return sorted(w for w in writers if not (w in self.members and self.members[w].alive))

    def describe_absent(self, writers: Iterable[str]) -> str | None:
        """One explanation line marking knowledge whose author is not present, or None."""
        absent = self.absent(writers)
        if not absent:
            return None
        parts = []
        for w in absent:
            m = self.members.get(w)
            parts.append(f"{w} (departed)" if m is not None else f"{w} (not a live member)")
        return "includes knowledge from agents not present now: " + ", ".join(parts)

    def to_wire(self) -> list[dict[str, Any]]:
        return [m.to_wire() for _, m in sorted(self.members.items())]

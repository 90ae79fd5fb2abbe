"""What an agent counts: traffic it handled and input it rejected, by reason.

>>> from pmk_net.errors import UnsupportedVersion
>>> s = Stats()
>>> s.reject("delta", UnsupportedVersion(2))
'delta/unsupported_version'
>>> s.to_wire()["rejected"]
{'delta/unsupported_version': 1}
"""

from __future__ import annotations

import logging
import re
from collections import Counter
from typing import Any

__all__ = ["Stats", "reason_of"]

log = logging.getLogger("pmk_net.agent")


def reason_of(exc: BaseException) -> str:
    """``UnsupportedVersion`` → ``unsupported_version``: the name a rejection is counted under."""
    return re.sub(r"(?<!^)(?=[A-Z])", "_", type(exc).__name__).lower()


class Stats:
    def __init__(self) -> None:
        self.counters: Counter[str] = Counter()
        self.rejected: Counter[str] = Counter()

    def count(self, name: str, n: int = 1) -> None:
        self.counters[name] += n

    def reject(self, where: str, exc: BaseException, reason: str | None = None) -> str:
        """Count and log one rejected input; return the key it was counted under."""
        key = f"{where}/{reason or reason_of(exc)}"
        self.rejected[key] += 1
        n = self.rejected[key]
        # a flood of bad input must not become a flood of log lines
        if n <= 10 or n & (n - 1) == 0:
            log.warning("rejected %s (%s, %d so far): %s", where, key, n, exc)
        return key

    def to_wire(self) -> dict[str, Any]:
        return {"counters": dict(sorted(self.counters.items())), "rejected": dict(sorted(self.rejected.items())),
                "rejected_total": sum(self.rejected.values())}

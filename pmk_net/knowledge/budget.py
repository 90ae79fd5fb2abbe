"""What a query may spend: a deadline, a number of rows, and a flag that cancels it.

Long work checks its budget as it goes (:meth:`Budget.check` every few thousand steps) and
stops with :class:`BudgetExceeded` — a ``timeout`` reply (docs/protocol.md, "Query budget").

>>> b = Budget(budget_ms=50, max_rows=3)
>>> b.rows_left(10)
3
>>> b.cancel(); b.check()
Traceback (most recent call last):
...
pmk_net.knowledge.budget.BudgetExceeded: the query was cancelled
"""

from __future__ import annotations

import threading
import time

from pmk_net.errors import PmkError

__all__ = ["Budget", "BudgetExceeded"]


class BudgetExceeded(PmkError, TimeoutError):
    """A query ran out of time or was cancelled: nothing it found so far is returned."""

    code = "timeout"


class Budget:
    """``budget_ms`` of wall time from now, at most ``max_rows`` answers; thread-safe."""

    def __init__(self, *, budget_ms: float, max_rows: int) -> None:
        self.budget_ms, self.max_rows = float(budget_ms), int(max_rows)
        self.started = time.monotonic()
        self.deadline = self.started + self.budget_ms / 1000.0
        self._cancelled = threading.Event()

    def cancel(self) -> None:
        self._cancelled.set()

    @property
    def cancelled(self) -> bool:
        return self._cancelled.is_set()

    def left(self) -> float:
        """Seconds left (0 once spent)."""
        return max(0.0, self.deadline - time.monotonic())

    def spent_ms(self) -> float:
        return (time.monotonic() - self.started) * 1000.0

    def check(self) -> None:
        """Raise :class:`BudgetExceeded` if the query was cancelled or its time is spent."""
        if self._cancelled.is_set():
            raise BudgetExceeded("the query was cancelled")
        if time.monotonic() > self.deadline:
            raise BudgetExceeded(f"the budget of {self.budget_ms:g} ms ran out")

    def rows_left(self, asked: int) -> int:
        return min(int(asked), self.max_rows)

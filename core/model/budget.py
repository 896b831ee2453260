"""How long a run may take, and how to end it early: the two things every long call of the
library is handed from its caller, in one form each.

`Deadline` is a point in time (`time.perf_counter()`), never a duration, so that it can be
passed down unchanged and shares out one budget: a phase that must leave room for what comes
after it gets `deadline.earlier(seconds)`. `Stop` is set from another thread or a signal
handler (the app's Stop button, the CLI's Ctrl-C) and remembers why.
"""
from __future__ import annotations

import math
import threading
import time
from dataclasses import dataclass


@dataclass(frozen=True)
class Deadline:
    at: float = math.inf
    """`time.perf_counter()` value by which the work must be done; inf: no deadline."""

    @classmethod
    def after(cls, seconds: float | None) -> Deadline:
        """`seconds` from now (None: never)."""
        return cls(math.inf if seconds is None else time.perf_counter() + seconds)

    @property
    def bounded(self) -> bool:
        return math.isfinite(self.at)

    def left(self) -> float:
        """Seconds until the deadline (negative once past it; inf without one)."""
        return self.at - time.perf_counter()

    def passed(self) -> bool:
        return time.perf_counter() >= self.at

    def earlier(self, seconds: float) -> Deadline:
        """The deadline of a phase that must leave `seconds` for what follows it."""
        return Deadline(self.at - seconds)

    def sooner(self, other: Deadline) -> Deadline:
        return self if self.at <= other.at else other


class Stop:
    """A request to end a run early: the evaluation under way finishes, nothing new starts,
    and the best plan found so far is verified and returned. `reason` says who asked
    ('SIGINT', 'SIGTERM', 'stopped' for the app's button)."""

    def __init__(self) -> None:
        self._event = threading.Event()
        self.reason = ""

    def set(self, reason: str = "stopped") -> None:
        if not self._event.is_set():
            self.reason = reason
        self._event.set()

    def is_set(self) -> bool:
        return self._event.is_set()

    def wait(self, timeout_s: float | None = None) -> bool:
        return self._event.wait(timeout_s)

"""When a pair of a sequence may finish: the one rule the evaluation, its optimistic bound,
the estimates, the conflict estimate and the sweeps share.

A pair (task, robot) is ready when its arm, free from its previous task, has done its
motions and dwells. It finishes then, but no earlier than

- the pair before it in the sequence, under the serial rule (the paper's serialized
  sequences: the order is also a finishing order), or
- the tasks the user's precedence puts before it, otherwise (the order then only says who
  is planned first).
"""
from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class FinishRule:
    serial: bool = True
    """Each pair finishes no earlier than the pair before it."""
    preds: tuple[tuple[int, ...], ...] = ()
    """Per task, the tasks the user's precedence puts right before it (used when not serial)."""

    def timeline(self, n_robots: int, *, free: Sequence[float] | None = None, done: dict[int, float] | None = None,
                 last: float = 0.0) -> Timeline:
        """A timeline starting with each arm free at `free` (default 0), the tasks `done` at
        their finish times, and the last pair finished at `last`."""
        return Timeline(self, list(free) if free is not None else [0.0] * n_robots, dict(done or {}), last)


INDEPENDENT = FinishRule(serial=False)
"""Every arm on its own: a pair waits for nothing but its arm (an arm's own tour)."""


class Timeline:
    """Pairs finishing one after another under a `FinishRule`: when each arm is free, when
    each task was done (free order; the serial rule needs only the latest finish), and the
    latest finish."""

    __slots__ = ("serial", "preds", "free", "done", "last")

    def __init__(self, rule: FinishRule, free: list[float], done: dict[int, float], last: float):
        self.serial, self.preds = rule.serial, rule.preds
        self.free, self.done, self.last = free, done, last

    def earliest(self, task: int) -> float:
        """The soonest `task`'s pair may finish, whenever its arm is ready."""
        if self.serial:
            return self.last
        if not self.preds or not self.preds[task]:
            return 0.0
        done = self.done
        return max((done[p] for p in self.preds[task] if p in done), default=0.0)

    def finish(self, task: int, robot: int, ready: float) -> float:
        """Record the pair (task, robot) ready at `ready`; returns when it finishes, which is
        also when its arm is free again. (A hot path of the search's polish: the serial rule
        needs only the last finish, so `done` is kept for free order alone.)"""
        if self.serial:
            f = ready if ready >= self.last else self.last
        else:
            e = self.earliest(task)
            f = ready if ready >= e else e
            self.done[task] = f
        self.free[robot] = f
        if f > self.last:
            self.last = f
        return f

    @property
    def makespan(self) -> float:
        return max(self.free) if self.free else 0.0


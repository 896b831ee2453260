"""The greedy and single-arm baselines planned, on the search's own workers when it has them.

A descent with workers sets the baselines off on them first and builds its estimate table
meanwhile, so that on a small budget the baselines cost the search what one round of
evaluations costs, not three (bin-2: greedy and two single arms took 6.5 s of a 30 s budget
one after the other). The greedy plan is always waited for: it is the plan a stop or a
failed search falls back on. A single arm not back by `single_until` is dropped and its
worker replaced, so that the search keeps at least half its budget. Every evaluation is a
function of its sequence alone, so where it runs changes no plan.
"""
from __future__ import annotations

import math
import time
from dataclasses import dataclass

from core.model.budget import Stop
from core.search.baselines import greedy_sequence, single_arm_sequences
from core.search.pools import Pending, Pool
from core.search.sequence import Evaluation, Pair, Problem, evaluate

SKIPPED_NOTE = "single-arm baseline skipped: it would have used more than half the time budget"


@dataclass(frozen=True)
class BaselinePlans:
    greedy: Evaluation | None
    """The greedy sequence planned (None: not asked for, or no greedy sequence exists)."""
    single: Evaluation | None
    """The best complete single-arm plan (None: not asked for, skipped or none complete)."""
    notes: tuple[str, ...] = ()


class Baselines:
    """`start` sets the baselines off (on `pool`, else nothing yet), `collect` returns them
    (planning them here first when there is no pool)."""

    def __init__(self, problem: Problem, *, greedy: bool, single: bool, stop: Stop, pool: Pool | None = None):
        self.problem, self.pool, self.stop = problem, pool, stop
        self.greedy_seq: tuple[Pair, ...] = greedy_sequence(problem)
        self._want_greedy = greedy and bool(self.greedy_seq)
        self._singles = single_arm_sequences(problem) if single else []
        self._pending: list[Pending] = []

    def start(self) -> Baselines:
        if self.pool is not None:
            seqs = ([self.greedy_seq] if self._want_greedy else []) + \
                ([] if self.stop.is_set() else self._singles)
            self._pending = [self.pool.submit((q, math.inf)) for q in seqs]
        return self

    def collect(self, single_until: float = math.inf) -> BaselinePlans:
        """The baselines; a single arm that would end (without a pool: by the greedy plan's
        time) or is not back by `single_until` (`time.perf_counter()` value) is skipped."""
        if self.pool is None:
            return self._serial(single_until)
        pending = list(self._pending)
        greedy = pending.pop(0).get()[0] if self._want_greedy else None
        singles, notes = [], []
        for p in pending:
            if self.stop.is_set():
                break
            got = p.get(max(0.0, single_until - time.perf_counter()) if math.isfinite(single_until) else None)
            if got is None:
                notes.append(SKIPPED_NOTE)
                self.pool.reset()
                break
            singles.append(got[0])
        return BaselinePlans(greedy, _best(singles), tuple(notes))

    def _serial(self, single_until: float) -> BaselinePlans:
        greedy = evaluate(self.problem, self.greedy_seq) if self._want_greedy else None
        singles, notes = [], []
        for seq in self._singles:
            if self.stop.is_set():
                break
            est = greedy.seconds if greedy is not None else 0.0
            if time.perf_counter() + est > single_until:
                notes.append(SKIPPED_NOTE)
                break
            singles.append(evaluate(self.problem, seq))
        return BaselinePlans(greedy, _best(singles), tuple(notes))


def _best(evs: list[Evaluation]) -> Evaluation | None:
    done = [e for e in evs if e.ok]
    return min(done, key=lambda e: e.makespan) if done else None

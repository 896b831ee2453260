"""Greedy descent with random restarts over serialized sequences, anytime.

Start from a random round-robin feasible sequence; propose neighbours (SwapRobot,
SwapTwoElements, ReverseSubtour with equal probability, rejected and redrawn when they
break feasibility or the user's precedence); accept a better one; restart from a new random
sequence when `patience` neighbours in a row brought nothing.

Two things go beyond the paper's method, both driven by `estimate` (a microsecond timing of
a sequence with collisions ignored, exact where the arms keep apart): a fresh random start
is first polished by a descent over estimates, and a neighbour whose estimate does not beat
the current makespan is skipped instead of planned (`SearchSettings.polish_iterations`,
`SearchSettings.screen`; 0 and False give the paper's search). Neighbours are proposed in
batches of `batch` from the one seeded random stream and evaluated (serially or on
`workers` processes) against the current makespan as the pruning bound; the best improving
one of a batch is taken. Nothing depends on timing or on the number of workers except how
far the search gets, so with an evaluation budget the result is identical for any workers.
"""
from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field, replace

import numpy as np

from core.model.budget import Deadline, Stop
from core.model.errors import CoreError
from core.search.conflicts import ConflictEstimate
from core.search.estimate import DurationTable, estimate
from core.search.moves import MOVES, neighbour, random_round_robin
from core.search.pools import Pool, make_pool
from core.search.sequence import CachedEvaluator, Evaluation, Pair, Problem
from core.search.sweep import Sweep, choose, every_sweep, probed_score
from core.search.turns import Turns, turn_starts

__all__ = ["MOVES", "Progress", "Search", "SearchResult", "SearchSettings", "neighbour", "random_round_robin"]


@dataclass(frozen=True)
class SearchSettings:
    max_evaluations: int | None = None
    """Evaluation budget (the reproducible one); None: only the deadline `Search` is given."""
    patience: int = 24
    """Neighbours in a row without improvement before a restart."""
    batch: int = 4
    """Neighbours proposed and evaluated together (fixed, so workers do not change results)."""
    workers: int = 1
    """Processes evaluating sequences in parallel on this machine (with `ray_address`: Ray
    actors; 1 there means one per CPU of the cluster)."""
    ray_address: str | None = None
    """Evaluate on Ray: 'local' starts an instance here, 'auto' or 'HOST:PORT' joins a
    cluster (`core.search.ray_pool`); None: this machine's processes."""
    max_restarts: int | None = None
    perturb_probability: float = 0.5
    """Chance that a restart perturbs the best sequence (a few random moves) instead of
    drawing a fresh random round-robin one (iterated local search)."""
    perturb_moves: int = 4
    screen: bool = True
    """Skip neighbours whose quick estimate (`estimate`: collisions ignored, the planner's
    direct-motion timing) does not beat the current makespan, instead of planning them. The
    estimate is exact where the arms keep apart and optimistic where they meet, so what it
    skips would almost never have been better; the planner's time goes to the rest."""
    screen_tries: int = 8
    """Neighbours drawn per evaluated one, at most, before the batch goes out smaller."""
    polish_iterations: int = 5000
    """A fresh random round-robin start is first improved by a descent over estimates with
    the same moves, this many neighbours long (0: the paper's plain random start). Where the
    arms keep apart the estimate is the makespan, so this alone often finds a plan better
    than hours of blind descent would."""
    rank_by_conflicts: bool = True
    """Of the neighbours drawn for a batch (`batch` x `screen_tries`, less the screened), plan
    the `batch` that `core.search.conflicts` (the estimate with the arms waiting for each
    other) ranks best, instead of the first drawn: where arms share the workspace the plain
    estimate hardly ranks at all (`benchmarks/bench_estimate.py`). Only with `screen`
    (without it a batch draws just `batch` neighbours), two arms or more and up to
    `rank_max_tasks` tasks (its cost grows with the pairs of motions that meet)."""
    rank_max_tasks: int = 40
    sweep_starts: int = 2
    """Structured starts (`core.search.sweep`: each arm sweeps its own region, all the same
    way) planned together with the first start, the best complete one starting the first
    descent; only those whose arms keep apart by the estimate's timeline (0: none)."""
    sweep_probes: int = 8
    """From `probe_min_tasks` tasks on, after the first batch and if the budget allows, of
    this many best sweeps by score (crowded ones and the other orders of arms level along
    an axis included) those not planned yet are planned over their first `probe_share` of
    pairs, and the `sweep_starts` best by `sweep.probed_score` planned in full where that
    score beats the first batch: crowding cannot tell which of two arms on one side should
    take the outer slab (0: no probes)."""
    probe_min_tasks: int = 40
    probe_share: float = 0.2
    first_starts: int = 2
    """The first batch plans at least this many starts (more polished random ones where the
    sweeps and turns give fewer), the best starting the first descent: bin picking has no
    sweep starts, and a first batch of one left a worker idle through the slowest, coldest
    evaluation of the search."""
    turn_starts: int = 2
    """From three arms on, the best few starts in which the arms take turns where their
    workspaces overlap (`core.search.turns`, ranked by their scheduled makespan) are planned
    in the first batch too: four arms around one drawing crowd each other in every sweep."""


@dataclass(frozen=True)
class Progress:
    """One line of the anytime log, after each evaluation."""

    wall_s: float
    evaluation: int
    restart: int
    current: float
    """Makespan of the current sequence of the descent [s]."""
    best: float
    """Best makespan so far [s]."""
    status: str
    """Of this evaluation: 'complete' | 'pruned' | 'failed'."""
    makespan: float
    """Of this evaluation (inf unless complete)."""
    cache_hit_rate: float
    pruned: int
    """Evaluations stopped early so far."""
    screened: int
    """Neighbours skipped on their estimate so far (never planned)."""
    seconds: float
    """Time this evaluation took."""


@dataclass
class SearchResult:
    best: Evaluation | None
    log: list[Progress] = field(default_factory=list)
    evaluations: int = 0
    restarts: int = 0
    stopped: str = ""
    """Why the search ended: 'time limit' | 'evaluation budget' | 'stopped' | 'restarts'."""
    complete: list[Evaluation] = field(default_factory=list)
    """The best few complete evaluations, best first (a fallback if the best fails verification)."""
    probes: list[tuple[Sweep, float]] = field(default_factory=list)
    """The sweeps planned over their first pairs after the first batch, each with its probed
    score (`sweep.probed_score`)."""
    probe_picks: list[tuple[Pair, ...]] = field(default_factory=list)
    """The probed sweeps then planned in full."""

    @property
    def seconds_per_sequence(self) -> list[float]:
        return [p.seconds for p in self.log]


class Search:
    """Anytime greedy descent; `run()` blocks, `stop()` (from another thread) ends it after
    the evaluation under way, keeping the best plan."""

    def __init__(self, problem: Problem, settings: SearchSettings = SearchSettings(), *, seed: int = 0,
                 callback: Callable[[Progress], None] | None = None, starts: tuple[tuple[Pair, ...], ...] = (),
                 stop: Stop | threading.Event | None = None, rival: tuple[Pair, ...] = (),
                 expected_s: float = 0.0, pool: Pool | None = None):
        """
        Args:
            starts: sequences the first descents start from (for instance the greedy one)
                before the random round-robin restarts.
            stop: shared with the caller; setting it is `stop()`.
            rival: a sequence (greedy's) the first descent starts from instead of its
                polished random start when the estimate says it is the better one (often
                so on drawings of a hundred dots and more, where random starts rarely beat
                greedy).
            expected_s: what one sequence is expected to take before any has been timed
                here (the greedy baseline's planning time): no sequence starts that would
                probably end after the deadline, the first ones included.
            pool: the workers to evaluate on (the caller's, who closes it; None: `run`
                makes one as `settings` say and closes it when done).
        """
        self.pool = pool
        self.expected_s = float(expected_s)
        self.deadline = Deadline()
        self.starts = tuple(s for s in starts if s and problem.feasible(tuple(s)))
        self.rival = tuple(rival) if rival and problem.feasible(tuple(rival)) else ()
        self.problem = problem
        self.settings = settings
        self.seed = seed
        self.callback = callback
        self._stop = stop if stop is not None else threading.Event()
        self.evaluator = CachedEvaluator(problem)
        self.table = DurationTable.build(problem) if settings.screen or settings.polish_iterations else None
        self.conflicts = (ConflictEstimate(problem) if settings.rank_by_conflicts and settings.screen
                          and problem.n_robots > 1 and problem.n_tasks <= settings.rank_max_tasks else None)
        self.screened = 0
        self._all_sweeps = None
        self._hits = 0
        self._lookups = 0

    def stop(self) -> None:
        self._stop.set()

    def run(self, deadline: Deadline = Deadline()) -> SearchResult:
        """Descend until `deadline` (no evaluation starts that would probably end after it),
        the evaluation budget, the restart limit or `stop()`, whichever comes first."""
        s = self.settings
        if not deadline.bounded and s.max_evaluations is None and s.max_restarts is None:
            raise CoreError("a search needs a deadline, an evaluation budget or a restart limit")
        self.deadline = deadline
        rng = np.random.default_rng([self.seed, 7])
        result = SearchResult(None)
        clock = time.perf_counter()
        pool = self.pool or make_pool(self.problem, workers=s.workers, ray_address=s.ray_address)
        best_ms, pruned = math.inf, 0
        try:
            while True:
                if s.max_restarts is not None and result.restarts > s.max_restarts:
                    result.stopped = "restarts"
                    break
                why = self._should_stop(result, clock)
                # a restart that fits no whole round goes on as the descent's rounds do (`_overtime_size`)
                late = why == "time limit" and result.evaluations > 0 and self._overtime_size(result, pool)
                if why and not late:
                    result.stopped = why
                    break
                firsts = list(dict.fromkeys(self._restart(result, rng) for _ in range(late or 1)))
                current = firsts[0]
                first_batch = result.evaluations == 0 and self.table is not None and s.sweep_starts > 0
                if first_batch:
                    firsts += [w.sequence for w in choose(self._sweeps(), s.sweep_starts) if w.sequence != current]
                    firsts += [t.sequence for t in self._turns() if t.sequence not in firsts]
                    firsts += self._fresh_starts(firsts, rng, s.first_starts - len(firsts))
                    if s.max_evaluations is not None:
                        firsts = firsts[: max(1, s.max_evaluations - result.evaluations)]
                evs = self._evaluate(firsts, math.inf, pool, until=self.deadline if late else None)
                for e in evs:
                    best_ms, pruned = self._record(result, e, clock, math.inf, best_ms, pruned)
                if late and len(evs) < len(firsts):  # the deadline came first
                    result.stopped = "time limit"
                    break
                if first_batch:
                    more = self._probed_sweeps(result, clock, pool, set(firsts), best_ms)
                    for e in more:
                        best_ms, pruned = self._record(result, e, clock, math.inf, best_ms, pruned)
                    evs += more
                ev = min(evs, key=lambda e: (not e.ok, e.makespan))
                current = ev.sequence
                if not ev.ok:
                    result.restarts += 1
                    continue
                current_ms = ev.makespan
                stall = 0
                while stall < s.patience:
                    size, overtime = self._batch_size(result, clock), False
                    if not size:
                        size = overtime = self._overtime_size(result, pool)
                        if not size:
                            break
                    cands, skipped = self._neighbours(current, current_ms, rng, size)
                    if not cands:
                        stall += s.batch
                        continue
                    budget_left = (s.max_evaluations - result.evaluations) if s.max_evaluations else len(cands)
                    cands = cands[: max(budget_left, 0)]
                    evs = self._evaluate(cands, current_ms, pool, until=self.deadline if overtime else None)
                    better = None
                    for e in evs:
                        best_ms, pruned = self._record(result, e, clock, current_ms, best_ms, pruned)
                        if e.ok and e.makespan < current_ms and (better is None or e.makespan < better.makespan):
                            better = e
                    if better is not None:
                        current, current_ms, stall = better.sequence, better.makespan, 0
                        self._mark_current(result, current_ms)
                    else:
                        stall += len(cands) + skipped // s.screen_tries
                    if overtime and len(evs) < len(cands):  # the deadline came first
                        result.stopped = "time limit"
                        break
                if result.stopped:
                    break
                result.restarts += 1
        finally:
            if pool is not None and pool is not self.pool:
                pool.close()
        return result

    # ------------------------------------------------------------------ helpers
    def _batch_size(self, result: SearchResult, clock: float) -> int:
        """How many neighbours the next batch plans: `batch`; when those would probably end
        after the deadline, one round of `workers` if that fits (the search's last round,
        instead of stopping a round early); 0: stop."""
        s = self.settings
        why = self._should_stop(result, clock, s.batch)
        if not why:
            return s.batch
        w = max(s.workers, 1)
        return w if why == "time limit" and w < s.batch and not self._should_stop(result, clock, w) else 0

    def _restart(self, result: SearchResult, rng) -> tuple[Pair, ...]:
        """Where the next descent starts: the next of `starts`; else the best sequence
        perturbed (with `perturb_probability`) or a fresh random one polished over estimates
        (the first of those: greedy's instead, when the estimate prefers it)."""
        s = self.settings
        if result.restarts < len(self.starts):
            return self.starts[result.restarts]
        if result.best is not None and rng.random() < s.perturb_probability:
            return self._perturbed(result.best.sequence, rng)
        current = self._polished(random_round_robin(self.problem, rng), rng)
        if (result.restarts == len(self.starts) and self.rival and self.table is not None
                and estimate(self.table, self.rival) < estimate(self.table, current)):
            current = self.rival
        return current

    def _fresh_starts(self, have: list[tuple[Pair, ...]], rng, n: int) -> list[tuple[Pair, ...]]:
        """Up to n more random round-robin starts polished over estimates, none of `have`."""
        out: list[tuple[Pair, ...]] = []
        for _ in range(4 * max(n, 0)):
            if len(out) >= n:
                break
            seq = self._polished(random_round_robin(self.problem, rng), rng)
            if seq not in have and seq not in out:
                out.append(seq)
        return out

    def _overtime_size(self, result: SearchResult, pool) -> int:
        """Where the time left fits no whole round (the longest recent evaluation would end
        after the deadline) but the typical one could still be back: one neighbour per
        worker, planned up to the deadline, whatever is back then kept and the rest
        dropped (the search ends then; the pool's close stops them). Only on workers
        and with a time limit alone (an evaluation budget stays reproducible); 0: none."""
        s = self.settings
        if pool is None or s.max_evaluations is not None or self._stop.is_set() or not self.deadline.bounded:
            return 0
        recent = sorted(_recent_seconds(result))
        typical = recent[len(recent) // 2] if recent else self.expected_s
        return max(s.workers, 1) if 0.0 < typical < self.deadline.left() else 0

    def _neighbours(self, current, current_ms, rng, size: int) -> tuple[list[tuple[Pair, ...]], int]:
        """Up to `size` neighbours worth planning, and how many were skipped on their estimate:
        the first drawn, or (`rank_by_conflicts`) the best ranked of all drawn."""
        s = self.settings
        cands: list[tuple[Pair, ...]] = []
        skipped = 0
        for _ in range(size * (s.screen_tries if s.screen else 1)):
            cand, _ = neighbour(self.problem, current, rng)
            if s.screen and estimate(self.table, cand) >= current_ms:
                skipped += 1
                continue
            cands.append(cand)
            if len(cands) == size and self.conflicts is None:
                break
        if self.conflicts is not None and len(cands) > size:
            cands = sorted(dict.fromkeys(cands), key=self.conflicts)[:size]  # stable: ties in draw order
        self.screened += skipped
        return cands, skipped

    def _polished(self, seq, rng):
        """Greedy descent over estimates (equal ones accepted, to drift along plateaus)."""
        if self.table is None or self.settings.polish_iterations <= 0:
            return seq
        best = estimate(self.table, seq)
        for _ in range(self.settings.polish_iterations):
            cand, _ = neighbour(self.problem, seq, rng)
            e = estimate(self.table, cand)
            if e <= best:
                seq, best = cand, e
        return seq

    def _perturbed(self, seq, rng):
        for _ in range(self.settings.perturb_moves):
            seq, _ = neighbour(self.problem, seq, rng)
        return seq

    def _should_stop(self, result: SearchResult, clock: float, upcoming: int = 1) -> str:
        """Why to stop before evaluating `upcoming` more sequences ('' to go on): also when
        they could end after the deadline (the longest of the recent evaluations, in rounds
        of `workers`), so the search ends within its budget."""
        s = self.settings
        if self._stop.is_set():
            return "stopped"
        if s.max_evaluations is not None and result.evaluations >= s.max_evaluations:
            return "evaluation budget"
        left = self.deadline.left()
        recent = _recent_seconds(result)
        rounds = -(-upcoming // max(s.workers, 1))
        expected = (max(recent) if recent else self.expected_s) * rounds
        if left <= 0 or (s.max_evaluations is None and expected > left):
            return "time limit"
        return ""

    def _probed_sweeps(self, result, clock, pool, tried: set, best: float) -> list[Evaluation]:
        """After the first batch, from `probe_min_tasks` tasks on and when the budget allows:
        of the `sweep_probes` best sweeps by score (crowded ones and the other orders of arms
        level along an axis included), those not planned yet planned over their first
        `probe_share` of pairs, and the `sweep_starts` best by `sweep.probed_score`, if below `best`,
        planned in full (see `sweep_probes`)."""
        s, pb = self.settings, self.problem
        if pb.n_tasks < s.probe_min_tasks or s.sweep_probes <= 0:
            return []
        cands = [w for w in choose(self._sweeps(), s.sweep_probes, crowded_share=None, ties=True)
                 if w.sequence not in tried]
        n = max(1, math.ceil(s.probe_share * pb.n_tasks))
        cost = math.ceil(len(cands) * s.probe_share) + s.sweep_starts  # in whole sequences
        if not cands or self._should_stop(result, clock, cost):
            return []
        probes = self._evaluate([w.sequence for w in cands], math.inf, pool, upto=n)
        if len(probes) < len(cands):  # stopped
            return []
        score = {w.sequence: probed_score(self.table, w, e.makespan, n) for w, e in zip(cands, probes)}
        result.probes = [(w, score[w.sequence]) for w in cands]
        picks = [w.sequence for w in sorted(cands, key=lambda w: score[w.sequence]) if score[w.sequence] < best]
        picks = picks[: s.sweep_starts]
        if s.max_evaluations is not None:
            picks = picks[: max(0, s.max_evaluations - result.evaluations)]
        if not picks or self._should_stop(result, clock, len(picks)):
            return []
        result.probe_picks = picks
        return self._evaluate(picks, math.inf, pool)

    def _turns(self) -> list[Turns]:
        """The turn-taking starts (`SearchSettings.turn_starts`), from three arms on."""
        if self.problem.n_robots < 3 or self.settings.turn_starts <= 0:
            return []
        return turn_starts(self.problem, self.table, self._sweeps(), self.settings.turn_starts,
                           rng=np.random.default_rng([self.seed, 11]), deadline=self.deadline)

    def _sweeps(self):
        """Every sweep start of the problem, made once per search (`sweep.every_sweep`)."""
        if self._all_sweeps is None:
            self._all_sweeps = every_sweep(self.problem, self.table)
        return self._all_sweeps

    def _evaluate(self, seqs, bound, pool, upto: int | None = None, until: Deadline | None = None) -> list[Evaluation]:
        """The evaluations of `seqs` against `bound`; with `until` (on a pool), those back by
        then, in order (the others are dropped)."""
        items = [(q, bound) if upto is None else (q, bound, upto) for q in seqs]
        if until is not None and pool is not None:
            pending = [pool.submit(item) for item in items]
            res = [r for r in (p.get(timeout=max(until.left(), 0.0)) for p in pending) if r is not None]
        elif pool is None:
            res = []
            for item in items:
                res.append(self.evaluator.evaluate(*item))
                if self._stop.is_set():
                    break
        else:
            res = pool.map(items)
        for _, h, l in res:
            self._hits += h
            self._lookups += l
        return [r[0] for r in res]

    def _record(self, result, ev, clock, current_ms, best_ms, pruned):
        result.evaluations += 1
        if ev.status == "pruned":
            pruned += 1
        if ev.ok:
            result.complete.append(ev)
            result.complete.sort(key=lambda e: e.makespan)
            del result.complete[5:]
            if ev.makespan < best_ms:
                best_ms = ev.makespan
                result.best = ev
        cur = ev.makespan if math.isinf(current_ms) else current_ms
        p = Progress(time.perf_counter() - clock, result.evaluations, result.restarts, cur, best_ms, ev.status,
                     ev.makespan, self._hits / self._lookups if self._lookups else 0.0, pruned, self.screened,
                     ev.seconds)
        result.log.append(p)
        if self.callback is not None:
            self.callback(p)
        return best_ms, pruned

    @staticmethod
    def _mark_current(result, current_ms):
        """A batch's accepted neighbour becomes the current sequence as of the batch's last
        log line (the lines are written as the evaluations come back)."""
        if result.log:
            result.log[-1] = replace(result.log[-1], current=current_ms)


INSTANT_S = 0.05
"""An evaluation this quick was pruned before it planned anything: it says nothing about
what the next one will take."""


def _recent_seconds(result: SearchResult) -> list[float]:
    """What the last 8 evaluations that planned something took [s]."""
    out = []
    for p in reversed(result.log):
        if p.seconds >= INSTANT_S:
            out.append(p.seconds)
            if len(out) == 8:
                break
    return out[::-1]
